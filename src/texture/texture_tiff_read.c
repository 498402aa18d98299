/* Texture files, the TIFF back end: reading (the format and the checksums
 * are described in texture_tiff.c).
 *
 * A libtiff handle is not thread-safe (a directory switch and a tile decode
 * share its buffers), so each handle has a mutex, and a file has a small pool
 * of handles: render threads that miss the cache on the same file inflate in
 * parallel instead of queueing on one lock (inflate is most of a miss).  The
 * first handle is opened and validated by pb_texture_tiff_open; another is
 * opened only when a reader finds every handle busy, up to
 * PB_TIFF_MAX_HANDLES, and only while the path still names the file that was
 * validated (same device, inode, size and modification time), so a bake
 * replaced by a rename after the open goes on being read, consistently, from
 * the file that was opened.  A descriptor budget (texture_budget.c) may
 * close every handle (release) and open the first again (reopen), under
 * the same check.  A handle stays on the last directory it read, so
 * reads within a level do not reparse directories.  A handle whose libtiff
 * state broke on a failed allocation (core/tiff_io.h) says out of memory
 * and is opened anew by its next read.
 *
 * Why a pool of libtiff handles and not our own pread of the raw tiles
 * (which would need no locks): directories and byte orders stay libtiff's
 * work, and a file costs descriptors only while it is contended.  The
 * inflate of a deflate tile and its predictor are ours, though
 * (texture_tiff_inflate.c: a cache miss is mostly that decode), and so is
 * finding its bytes: the open, which reads every directory anyway, keeps
 * each level's tile offsets and sizes (tiff_level_index), and a read
 * takes the tile's stored bytes with one pread into the handle's buffer,
 * whatever directory the handle is on.  libtiff reads the tiles this
 * decoder does not know.
 *
 * Nothing is read from a mapping of the file (core/tiff_io.c): a file cut
 * short in place under an open reader (`cp` onto it, rsync --inplace)
 * makes a read come back short, said as a truncated tile naming the file,
 * tile and level, where a mapping's page past the new end is SIGBUS; a
 * tile rewritten in place fails its checksum. */
#define _POSIX_C_SOURCE 200809L
#include "texture/texture_tiff.h"

#include "core/checked.h"
#include "core/names.h"
#include "core/tiff_io.h"
#include "texture/texture_copy.h"
#include "texture/texture_integrity.h"
#include "texture/texture_levels.h"
#include "texture/texture_meta.h"
#include "texture/texture_tiff_inflate.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <unistd.h>

typedef struct tiff_handle {
    pthread_mutex_t lock; /* guards everything below */
    TIFF *tif;
    pb_tiff_state st;
    size_t current_dir;
    unsigned char *tile;
    pb_tiff_inflater inflater; /* deflate tiles (texture_tiff_inflate.c) */
} tiff_handle;

/* Where a level's tiles are stored, read from its directory at the open:
 * a deflate tile's stored bytes are then read at their offset and
 * inflated, with no directory switch (a miss on another level than the
 * handle's last one used to reparse that directory: an eighth of a miss's
 * time on random levels) and no libtiff call.  `fast` 0: through libtiff. */
typedef struct tiff_level_index {
    pb_tiff_tile_layout layout;
    uint64_t *offset;
    uint32_t *stored; /* 0: not indexed (impossible, or over 4 GiB): libtiff says why */
    int fast;
} tiff_level_index;

typedef struct tiff_reader {
    tiff_handle *handles[PB_TIFF_MAX_HANDLES];
    tiff_level_index *index; /* one per level */
    size_t index_count;
    _Atomic size_t handle_count; /* handles[0 .. count) are published */
    _Atomic bool no_more;        /* the file changed or a handle failed to open */
    _Atomic size_t next_wait;    /* spreads waiters over the busy handles */
    pthread_mutex_t grow_lock;   /* one thread opens a handle at a time */
    size_t max_alloc, tile_bytes;
} tiff_reader;

static pb_result check_directory(pb_texture *t, TIFF *tif, size_t dir,
                                 const pb_texture_limits *limits, pb_error *err)
{
    uint32_t w = 0, h = 0, tw = 0, th = 0;
    uint16_t spp = 0, bps = 0, fmt = SAMPLEFORMAT_UINT, planar = PLANARCONFIG_CONTIG;
    const char *texformat = NULL;
    pb_result r = PB_OK;
#define BAD(code, ...)                                                                             \
    do {                                                                                           \
        r = pb_error_set(err, code, t->path, 0, __VA_ARGS__);                                      \
        pb_error_set_where(err, "%s %zu (TIFF directory %zu)",                                     \
                           t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP ? "level" : "image", dir,    \
                           dir);                                                                   \
        return r;                                                                                  \
    } while (0)
    if (!TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &w) || !TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &h))
        BAD(PB_ERR_CORRUPT, "the directory has no image size");
    if (!TIFFIsTiled(tif) || !TIFFGetField(tif, TIFFTAG_TILEWIDTH, &tw) ||
        !TIFFGetField(tif, TIFFTAG_TILELENGTH, &th))
        BAD(PB_ERR_INVALID_INPUT, "the image is not tiled");
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &spp);
    TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &bps);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &fmt);
    TIFFGetFieldDefaulted(tif, TIFFTAG_PLANARCONFIG, &planar);
    if (w < 1 || h < 1 || w > limits->max_width || h > limits->max_height)
        BAD(PB_ERR_LIMIT, "image of %ux%u is over the limit of %ux%u", w, h, limits->max_width,
            limits->max_height);
    if (tw < 16 || th < 16 || tw % 16 || th % 16 || tw > 4096 || th > 4096)
        BAD(PB_ERR_CORRUPT, "tile size %ux%u", tw, th);
    if (dir == 0) {
        t->info.tile_width = tw;
        t->info.tile_height = th;
    } else if (tw != t->info.tile_width || th != t->info.tile_height) {
        BAD(PB_ERR_CORRUPT, "tile size %ux%u differs from level 0's %ux%u", tw, th,
            t->info.tile_width, t->info.tile_height);
    }
    if (spp != t->info.channel_count)
        BAD(PB_ERR_CORRUPT, "%u %s per pixel for %u named %s", spp,
            pb_plural(spp, "sample", "samples"), t->info.channel_count,
            pb_plural(t->info.channel_count, "channel", "channels"));
    bool fp = t->info.data == PB_TEXTURE_HALF || t->info.data == PB_TEXTURE_FLOAT;
    if (bps != 8 * pb_texture_data_bytes(t->info.data) ||
        fmt != (fp ? SAMPLEFORMAT_IEEEFP : SAMPLEFORMAT_UINT))
        BAD(PB_ERR_CORRUPT, "%u-bit samples of format %u, but the description says %s", bps, fmt,
            pb_texture_data_name(t->info.data));
    if (planar != PLANARCONFIG_CONTIG)
        BAD(PB_ERR_CORRUPT, "separate planes");
    uint16_t compression = COMPRESSION_NONE;
    TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &compression);
    if (compression != COMPRESSION_NONE && compression != COMPRESSION_ADOBE_DEFLATE)
        BAD(PB_ERR_CORRUPT, "compression %u: paintbake writes none or deflate", compression);
    if (dir == 0)
        t->info.compression = compression == COMPRESSION_NONE ? PB_TEXTURE_COMPRESSION_NONE
                                                              : PB_TEXTURE_COMPRESSION_ZIP;
    int has_texformat = TIFFGetField(tif, TIFFTAG_PIXAR_TEXTUREFORMAT, &texformat);
    if (t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP) {
        if (!has_texformat || texformat == NULL || strcmp(texformat, "Plain Texture") != 0)
            BAD(PB_ERR_CORRUPT, "a mipmap level without the \"Plain Texture\" tag");
        pb_texture_size want =
            pb_texture_level_size(t->levels[0].width ? t->levels[0].width : w,
                                  t->levels[0].height ? t->levels[0].height : h, dir);
        if (dir > 0 && (w != want.width || h != want.height))
            BAD(PB_ERR_CORRUPT, "level of %ux%u: the mip chain needs %ux%u", w, h, want.width,
                want.height);
    } else if (has_texformat) {
        BAD(PB_ERR_CORRUPT, "a subimage with the texture-format tag");
    }
    size_t expect = (size_t)tw * th * spp * (bps / 8);
    if ((uint64_t)TIFFTileSize64(tif) != expect)
        BAD(PB_ERR_CORRUPT, "tile of %llu bytes, %zu expected",
            (unsigned long long)TIFFTileSize64(tif), expect);
    pb_texture_level_info *li = t->levels + dir;
    li->width = w;
    li->height = h;
    li->tiles_x = (w + tw - 1) / tw;
    li->tiles_y = (h + th - 1) / th;
    if ((uint64_t)TIFFNumberOfTiles(tif) != (uint64_t)li->tiles_x * li->tiles_y)
        BAD(PB_ERR_CORRUPT, "%u %s for %ux%u tiles", (unsigned)TIFFNumberOfTiles(tif),
            pb_plural(TIFFNumberOfTiles(tif), "tile", "tiles"), li->tiles_x, li->tiles_y);
    /* checksums: directory 0's came with the main description */
    const size_t tiles = (size_t)li->tiles_x * li->tiles_y;
    if (dir == 0) {
        if (t->tile_crc_text0)
            return pb_texture_crc_decode(t, 0, t->tile_crc_text0, tiles, err);
        return pb_texture_crc_absent(t, 0, err);
    }
    /* A file is written with checksums in every directory or in none (from
     * before checksums): directory 0 says which, and a later directory
     * whose checksums are missing or unreadable is damaged, never "a file
     * without checksums" (its tiles would then read unchecked). */
    const bool want_crc = t->tile_crc_text0 != NULL;
    const char *description = NULL;
    if (!TIFFGetField(tif, TIFFTAG_IMAGEDESCRIPTION, &description) || description == NULL) {
        if (want_crc)
            BAD(PB_ERR_CORRUPT, "no ImageDescription, so no tile checksums, where level 0 has "
                                "them: the directory is damaged");
        return PB_OK;
    }
    if (strlen(description) > limits->max_metadata_bytes)
        BAD(PB_ERR_LIMIT, "description of %zu bytes is over the limit", strlen(description));
    errno = 0;
    cJSON *root = cJSON_Parse(description);
    if (root == NULL && errno == ENOMEM)
        BAD(PB_ERR_NO_MEMORY, "out of memory reading the tile checksums");
    const cJSON *crc = root ? cJSON_GetObjectItemCaseSensitive(root, PB_TEXTURE_CRC_KEY) : NULL;
    if ((crc != NULL && !cJSON_IsString(crc)) || (crc == NULL) == want_crc) {
        cJSON_Delete(root);
        if (want_crc)
            BAD(PB_ERR_CORRUPT,
                "the tile checksums are missing or unreadable (ImageDescription %s), where level "
                "0 has them: the directory is damaged",
                root == NULL ? "is not JSON" : "has no string " PB_TEXTURE_CRC_KEY);
        BAD(PB_ERR_CORRUPT, "tile checksums where level 0 has none: the file is damaged");
    }
    r = crc ? pb_texture_crc_decode(t, dir, crc->valuestring, tiles, err) : PB_OK;
    cJSON_Delete(root);
#undef BAD
    return r;
}

/* A failed pb_tiff_set_directory said as out of memory or as damage. */
static pb_result directory_error(pb_texture *t, pb_tiff_state *st, pb_error *err)
{
    const pb_result code = pb_tiff_out_of_memory(st) ? PB_ERR_NO_MEMORY : PB_ERR_CORRUPT;
    return pb_error_set(err, code, t->path, 0, "%s: %s",
                        code == PB_ERR_NO_MEMORY ? "out of memory reading the TIFF directory"
                                                 : "cannot read the TIFF directory",
                        pb_tiff_message(st));
}

static void free_handle(tiff_handle *h)
{
    if (h == NULL)
        return;
    pb_tiff_close(h->tif, &h->st);
    pb_tiff_inflater_free(&h->inflater);
    pthread_mutex_destroy(&h->lock);
    free(h->tile);
    free(h);
}

static tiff_handle *new_handle(void)
{
    tiff_handle *h = calloc(1, sizeof *h);
    if (h == NULL)
        return NULL;
    if (pthread_mutex_init(&h->lock, NULL) != 0) {
        free(h);
        return NULL;
    }
    return h;
}

/* The tiles past which a level is left to libtiff rather than indexed
 * (12 bytes a tile; a bake's levels have a few thousand). */
enum { MAX_INDEXED_TILES = 1 << 22 };

/* Indexes level `dir`, the current directory of `tif` (checked). */
static pb_result index_level(pb_texture *t, tiff_reader *tr, TIFF *tif, size_t dir, pb_error *err)
{
    tiff_level_index *ix = &tr->index[dir];
    const size_t tiles = (size_t)t->levels[dir].tiles_x * t->levels[dir].tiles_y;
    const size_t tile_bytes = (size_t)t->info.tile_width * t->info.tile_height *
                              t->info.channel_count * pb_texture_data_bytes(t->info.data);
    if (tiles > MAX_INDEXED_TILES ||
        pb_tiff_inflate_layout(tif, tile_bytes, &ix->layout) != PB_TIFF_INFLATE_OK)
        return PB_OK;
    ix->offset = pb_calloc_array(tiles, sizeof *ix->offset);
    ix->stored = pb_calloc_array(tiles, sizeof *ix->stored);
    if (ix->offset == NULL || ix->stored == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    for (size_t i = 0; i < tiles; i++) {
        const uint64_t bytes = TIFFGetStrileByteCount(tif, (uint32_t)i);
        ix->offset[i] = TIFFGetStrileOffset(tif, (uint32_t)i);
        ix->stored[i] = bytes <= UINT32_MAX ? (uint32_t)bytes : 0;
    }
    ix->fast = 1;
    return PB_OK;
}

pb_result pb_texture_tiff_open(pb_texture *t, const pb_texture_limits *limits, pb_error *err)
{
    tiff_reader *tr = calloc(1, sizeof *tr);
    if (tr == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    if (pthread_mutex_init(&tr->grow_lock, NULL) != 0) {
        free(tr);
        return pb_error_set(err, PB_ERR_INTERNAL, t->path, 0, "cannot create a mutex");
    }
    t->backend = tr;
    tiff_handle *h = new_handle();
    if (h == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    tr->handles[0] = h;
    atomic_store_explicit(&tr->handle_count, 1, memory_order_release);
    if (!pb_add_size(limits->max_metadata_bytes, (size_t)1 << 28, &tr->max_alloc))
        tr->max_alloc = SIZE_MAX / 2;
    errno = 0;
    h->tif = pb_tiff_fdopen(t->first_fd, t->path, "r", &h->st, tr->max_alloc);
    if (h->tif == NULL && pb_tiff_out_of_memory(&h->st))
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory opening the TIFF");
    if (h->tif == NULL)
        return pb_error_set(err, PB_ERR_PARSE, t->path, 0, "corrupt or truncated TIFF: %s",
                            pb_tiff_message(&h->st));
    t->first_fd = -1; /* TIFFClose closes it */
    TIFF *tif = h->tif;
    t->has_identity = fstat(h->st.fd, &t->identity) == 0;
    if (!t->has_identity)
        atomic_store(&tr->no_more, true); /* one handle, then */
    /* libtiff drops a tag it had no memory for and goes on: say so first */
    if (pb_tiff_out_of_memory(&h->st))
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory opening the TIFF");
    const char *software = NULL, *description = NULL;
    if (!TIFFGetField(tif, TIFFTAG_SOFTWARE, &software) || software == NULL ||
        strncmp(software, "paintbake", 9) != 0)
        return pb_error_set(err, PB_ERR_INVALID_INPUT, t->path, 0,
                            "not a paintbake texture (Software is \"%s\")",
                            software ? software : "");
    if (!TIFFGetField(tif, TIFFTAG_IMAGEDESCRIPTION, &description) || description == NULL)
        return pb_error_set(err, PB_ERR_INVALID_INPUT, t->path, 0,
                            "not a paintbake texture: no ImageDescription");
    if (strlen(description) > limits->max_metadata_bytes)
        return pb_error_set(err, PB_ERR_LIMIT, t->path, 0,
                            "description of %zu bytes is over the limit of %zu",
                            strlen(description), limits->max_metadata_bytes);
    pb_result r = pb_texture_parse_json(t, description, err);
    if (r != PB_OK)
        return r;
    h->st.has_error = 0;
    errno = 0;
    tdir_t dirs = TIFFNumberOfDirectories(tif);
    if (h->st.has_error && pb_tiff_out_of_memory(&h->st))
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0,
                            "out of memory reading the TIFF directory chain");
    if (h->st.has_error)
        return pb_error_set(err, PB_ERR_CORRUPT, t->path, 0, "corrupt TIFF directory chain: %s",
                            pb_tiff_message(&h->st));
    if (dirs < 1 || dirs > PB_TEXTURE_MAX_IMAGES)
        return pb_error_set(err, PB_ERR_LIMIT, t->path, 0, "%u TIFF directories: 1 to %d allowed",
                            (unsigned)dirs, PB_TEXTURE_MAX_IMAGES);
    if ((size_t)dirs != t->info.supplied_level_count)
        return pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                            "%u TIFF directories, but the description says %zu %s (truncated?)",
                            (unsigned)dirs, t->info.supplied_level_count,
                            t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP ? "levels" : "images");
    t->levels = pb_calloc_array(dirs, sizeof *t->levels);
    if (t->levels == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    t->info.level_count = dirs;
    t->tile_crc = pb_calloc_array(dirs, sizeof *t->tile_crc);
    tr->index = pb_calloc_array(dirs, sizeof *tr->index);
    if (t->tile_crc == NULL || tr->index == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    tr->index_count = dirs;
    for (size_t d = 0; d < dirs; d++) {
        h->st.has_error = 0;
        errno = 0;
        if (d > 0 && !pb_tiff_set_directory(tif, &h->st, (tdir_t)d)) {
            const pb_result code = directory_error(t, &h->st, err);
            pb_error_set_where(err, "level %zu", d);
            return code;
        }
        if (t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP && d > 0 &&
            pb_texture_full_level_count(t->levels[0].width, t->levels[0].height) <= d)
            return pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                                "more mip levels than a %ux%u image has", t->levels[0].width,
                                t->levels[0].height);
        r = check_directory(t, tif, d, limits, err);
        if (r == PB_OK)
            r = index_level(t, tr, tif, d, err);
        if (r != PB_OK && r != PB_ERR_NO_MEMORY && pb_tiff_out_of_memory(&h->st))
            return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0,
                                "out of memory reading the TIFF directory of level %zu", d);
        if (r != PB_OK)
            return r;
    }
    h->current_dir = dirs - 1;
    tr->tile_bytes = (size_t)t->info.tile_width * t->info.tile_height * t->info.channel_count *
                     pb_texture_data_bytes(t->info.data);
    h->tile = malloc(tr->tile_bytes);
    if (h->tile == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    return PB_OK;
}

/* Opens h->tif on the validated file, on no directory yet. */
static pb_result open_tif(pb_texture *t, const tiff_reader *tr, tiff_handle *h, pb_error *err)
{
    int fd = -1;
    pb_result r = pb_texture_open_again(t, &fd, err);
    h->st.has_error = 0;
    errno = 0;
    /* "h": the header only, no directory 0: the first read sets its own */
    if (r == PB_OK && !(h->tif = pb_tiff_fdopen(fd, t->path, "rh", &h->st, tr->max_alloc))) {
        close(fd);
        r = pb_tiff_out_of_memory(&h->st)
                ? pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory opening the TIFF")
                : pb_error_set(err, PB_ERR_IO, t->path, 0, "cannot open the file again: %s",
                               pb_tiff_message(&h->st));
    }
    h->current_dir = (size_t)-1;
    return r;
}

/* A new handle on the validated file, on no directory yet. */
static pb_result open_another(pb_texture *t, tiff_reader *tr, tiff_handle **out, pb_error *err)
{
    tiff_handle *h = new_handle();
    if (h == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    pb_result r = open_tif(t, tr, h, err);
    if (r == PB_OK && !(h->tile = malloc(tr->tile_bytes)))
        r = pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    if (r != PB_OK) {
        free_handle(h);
        return r;
    }
    *out = h;
    return PB_OK;
}

/* Adds a handle to the pool (the caller holds grow_lock), locked for the
 * caller when `locked`.  A failure stops the pool growing: the handles
 * already open go on serving reads. */
static pb_result grow(pb_texture *t, tiff_reader *tr, bool locked, tiff_handle **out, pb_error *err)
{
    size_t n = atomic_load_explicit(&tr->handle_count, memory_order_relaxed);
    if (n >= PB_TIFF_MAX_HANDLES)
        return pb_error_set(err, PB_ERR_LIMIT, t->path, 0, "%zu handles open: the most there are",
                            n);
    if (atomic_load_explicit(&tr->no_more, memory_order_relaxed))
        return pb_error_set(err, PB_ERR_IO, t->path, 0,
                            "an earlier handle failed to open: no more are opened");
    tiff_handle *h = NULL;
    pb_result r = open_another(t, tr, &h, err);
    if (r != PB_OK) {
        atomic_store_explicit(&tr->no_more, true, memory_order_relaxed);
        return r;
    }
    if (locked)
        pthread_mutex_lock(&h->lock);
    tr->handles[n] = h;
    atomic_store_explicit(&tr->handle_count, n + 1, memory_order_release);
    *out = h;
    return PB_OK;
}

pb_result pb_texture_tiff_add_handle(pb_texture *t, pb_error *err)
{
    tiff_reader *tr = t->backend;
    tiff_handle *h = NULL;
    pthread_mutex_lock(&tr->grow_lock);
    pb_result r = grow(t, tr, false, &h, err);
    pthread_mutex_unlock(&tr->grow_lock);
    return r;
}

size_t pb_texture_tiff_handle_count(const pb_texture *t)
{
    tiff_reader *tr = t->backend;
    return atomic_load_explicit(&tr->handle_count, memory_order_acquire);
}

/* A handle of the pool, locked: a free one, else a new one, else wait for
 * one (spread round robin, so waiters do not pile onto handle 0); NULL
 * when the pool is released. */
static tiff_handle *acquire(pb_texture *t, tiff_reader *tr)
{
    size_t n = atomic_load_explicit(&tr->handle_count, memory_order_acquire);
    for (size_t i = 0; i < n; i++)
        if (pthread_mutex_trylock(&tr->handles[i]->lock) == 0)
            return tr->handles[i];
    if (n < PB_TIFF_MAX_HANDLES && !atomic_load_explicit(&tr->no_more, memory_order_relaxed) &&
        pthread_mutex_trylock(&tr->grow_lock) == 0) {
        tiff_handle *h = NULL;
        if (atomic_load_explicit(&tr->handle_count, memory_order_relaxed) == n)
            (void)grow(t, tr, true, &h, NULL); /* else another thread just added one */
        pthread_mutex_unlock(&tr->grow_lock);
        if (h)
            return h;
        n = atomic_load_explicit(&tr->handle_count, memory_order_acquire);
    }
    if (n == 0)
        return NULL; /* released, and a read came without reopening: a bug */
    tiff_handle *h =
        tr->handles[atomic_fetch_add_explicit(&tr->next_wait, 1, memory_order_relaxed) % n];
    pthread_mutex_lock(&h->lock);
    return h;
}

static void convert_rows(const pb_texture *t, const unsigned char *tile, uint32_t cw, uint32_t ch,
                         float *out)
{
    uint32_t nc = t->info.channel_count, tw = t->info.tile_width, th = t->info.tile_height;
    memset(out, 0, (size_t)tw * th * nc * sizeof(float));
    for (uint32_t y = 0; y < ch; y++) {
        size_t row = (size_t)y * tw * nc;
        pb_texels_to_float(tile, t->info.data, row, (size_t)cw * nc, out + row);
    }
}

/* Sets the texels of a tile held as stored to 0 outside the image (the
 * valid part is cw x ch). */
static void zero_outside(const pb_texture *t, uint32_t cw, uint32_t ch, unsigned char *tile)
{
    const size_t texel = (size_t)t->info.channel_count * pb_texture_data_bytes(t->info.data);
    const size_t row = (size_t)t->info.tile_width * texel;
    for (uint32_t y = 0; cw < t->info.tile_width && y < ch; y++)
        memset(tile + y * row + cw * texel, 0, (t->info.tile_width - cw) * texel);
    memset(tile + ch * row, 0, (t->info.tile_height - ch) * row);
}

/* Drops a handle whose libtiff state broke (core/tiff_io.h) and opens it
 * anew; a no-op for a sound one. */
static pb_result renew_if_broken(pb_texture *t, tiff_handle *h, pb_error *err)
{
    if (h->tif && !h->st.broken)
        return PB_OK;
    pb_tiff_close(h->tif, &h->st);
    h->tif = NULL;
    return open_tif(t, t->backend, h, err);
}

/* A tile through libtiff: the level's directory made current, then our
 * inflate (*fast) or, for a layout it does not know, libtiff's decode (*n
 * bytes).  An error here is the directory's. */
static pb_result libtiff_read(pb_texture *t, tiff_handle *h, size_t level, uint32_t tile_x,
                              uint32_t tile_y, unsigned char *tile, pb_tiff_inflate_status *fast,
                              tmsize_t *n, const char **why, pb_error *err)
{
    const tiff_reader *tr = t->backend;
    if (h->current_dir != level) {
        if (!pb_tiff_set_directory(h->tif, &h->st, (tdir_t)level)) {
            h->current_dir = (size_t)-1;
            const pb_result code = directory_error(t, &h->st, err);
            pb_error_set_where(err, "tile (%u, %u), level %zu", tile_x, tile_y, level);
            return code;
        }
        h->current_dir = level;
    }
    const uint32_t index =
        TIFFComputeTile(h->tif, tile_x * t->info.tile_width, tile_y * t->info.tile_height, 0, 0);
    *fast = pb_tiff_inflate_tile(h->tif, &h->inflater, index, tile, tr->tile_bytes, why);
    if (*fast == PB_TIFF_INFLATE_NOT_MINE)
        *n = TIFFReadEncodedTile(h->tif, index, tile, (tmsize_t)tr->tile_bytes);
    return PB_OK;
}

/* Reads a tile through `h`, which the caller has locked. */
static pb_result read_locked(pb_texture *t, tiff_handle *h, size_t level, uint32_t tile_x,
                             uint32_t tile_y, void *out, bool native, pb_error *err)
{
    tiff_reader *tr = t->backend;
    const pb_texture_level_info *li = t->levels + level;
    uint32_t tw = t->info.tile_width, th = t->info.tile_height;
    uint32_t x0 = tile_x * tw, y0 = tile_y * th;
    const pb_texture_size part =
        pb_texture_tile_extent((pb_texture_size){li->width, li->height}, tw, th, x0, y0);
    const uint32_t cw = part.width, ch = part.height;
    pb_result r = renew_if_broken(t, h, err);
    if (r != PB_OK)
        return r;
    h->st.has_error = 0;
    errno = 0; /* libtiff's failures say nothing of their cause but through errno */
    /* a native read decodes straight into the caller's buffer */
    unsigned char *tile = native ? out : h->tile;
    const char *why = NULL;
    const tiff_level_index *ix = &tr->index[level];
    const size_t at = (size_t)tile_y * li->tiles_x + tile_x;
    pb_tiff_inflate_status fast = PB_TIFF_INFLATE_NOT_MINE;
    if (ix->fast && ix->stored[at])
        fast = pb_tiff_inflate_at(&ix->layout, &h->inflater, h->st.fd, ix->offset[at],
                                  ix->stored[at], tile, &why);
    tmsize_t n = (tmsize_t)tr->tile_bytes;
    if (fast == PB_TIFF_INFLATE_NOT_MINE) {
        r = libtiff_read(t, h, level, tile_x, tile_y, tile, &fast, &n, &why, err);
        if (r != PB_OK)
            return r;
    }
    if (fast == PB_TIFF_INFLATE_NO_MEMORY || fast == PB_TIFF_INFLATE_CORRUPT ||
        n != (tmsize_t)tr->tile_bytes || h->st.has_error) {
        const pb_result code = fast == PB_TIFF_INFLATE_NO_MEMORY || pb_tiff_out_of_memory(&h->st)
                                   ? PB_ERR_NO_MEMORY
                                   : PB_ERR_CORRUPT;
        pb_error_set(err, code, t->path, 0, "%s: %s",
                     code == PB_ERR_NO_MEMORY ? "out of memory reading a TIFF tile"
                                              : "corrupt or truncated TIFF tile",
                     why && !h->st.has_error ? why : pb_tiff_message(&h->st));
        pb_error_set_where(err, "tile (%u, %u), level %zu", tile_x, tile_y, level);
        return code;
    }
    r = pb_texture_crc_check(t, level, tile_x, tile_y, pb_tiff_tile_crc32(tile, tr->tile_bytes),
                             err);
    if (r == PB_OK && native)
        zero_outside(t, cw, ch, tile);
    else if (r == PB_OK)
        convert_rows(t, tile, cw, ch, out);
    return r;
}

static pb_result read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y, void *out,
                           bool native, pb_error *err)
{
    tiff_handle *h = acquire(t, t->backend);
    if (h == NULL)
        return pb_error_set(err, PB_ERR_INTERNAL, t->path, 0, "the file's handles are closed");
    pb_result r = read_locked(t, h, level, tile_x, tile_y, out, native, err);
    pthread_mutex_unlock(&h->lock);
    return r;
}

pb_result pb_texture_tiff_read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                    float *out, pb_error *err)
{
    return read_tile(t, level, tile_x, tile_y, out, false, err);
}

pb_result pb_texture_tiff_read_tile_native(pb_texture *t, size_t level, uint32_t tile_x,
                                           uint32_t tile_y, void *out, pb_error *err)
{
    return read_tile(t, level, tile_x, tile_y, out, true, err);
}

pb_result pb_texture_tiff_read_tile_on(pb_texture *t, size_t handle, size_t level, uint32_t tile_x,
                                       uint32_t tile_y, float *out, pb_error *err)
{
    tiff_reader *tr = t->backend;
    if (handle >= atomic_load_explicit(&tr->handle_count, memory_order_acquire))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, t->path, 0, "no handle %zu", handle);
    tiff_handle *h = tr->handles[handle];
    pthread_mutex_lock(&h->lock);
    pb_result r = read_locked(t, h, level, tile_x, tile_y, out, false, err);
    pthread_mutex_unlock(&h->lock);
    return r;
}

void pb_texture_tiff_release(pb_texture *t)
{
    tiff_reader *tr = t->backend;
    size_t n = atomic_load_explicit(&tr->handle_count, memory_order_acquire);
    atomic_store_explicit(&tr->handle_count, 0, memory_order_relaxed);
    for (size_t i = 0; i < n; i++) {
        free_handle(tr->handles[i]);
        tr->handles[i] = NULL;
    }
}

pb_result pb_texture_tiff_reopen(pb_texture *t, pb_error *err)
{
    tiff_reader *tr = t->backend;
    tiff_handle *h = NULL;
    pb_result r = open_another(t, tr, &h, err);
    if (r != PB_OK)
        return r;
    tr->handles[0] = h;
    atomic_store_explicit(&tr->no_more, false, memory_order_relaxed);
    atomic_store_explicit(&tr->handle_count, 1, memory_order_release);
    return PB_OK;
}

void pb_texture_tiff_close(pb_texture *t)
{
    tiff_reader *tr = t->backend;
    if (tr == NULL)
        return;
    size_t n = atomic_load_explicit(&tr->handle_count, memory_order_acquire);
    for (size_t i = 0; i < n; i++)
        free_handle(tr->handles[i]);
    for (size_t i = 0; i < tr->index_count; i++) {
        free(tr->index[i].offset);
        free(tr->index[i].stored);
    }
    free(tr->index);
    pthread_mutex_destroy(&tr->grow_lock);
    free(tr);
    t->backend = NULL;
}

pb_result pb_texture_tiff_read_raw(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                   pb_texture_raw_tile *raw, pb_error *err)
{
    tiff_handle *h = acquire(t, t->backend);
    if (h == NULL)
        return pb_error_set(err, PB_ERR_INTERNAL, t->path, 0, "the file's handles are closed");
    pb_result r = renew_if_broken(t, h, err);
    if (r != PB_OK) {
        pthread_mutex_unlock(&h->lock);
        return r;
    }
    h->st.has_error = 0;
    errno = 0;
    bool ok = h->current_dir == level || pb_tiff_set_directory(h->tif, &h->st, (tdir_t)level);
    h->current_dir = ok ? level : (size_t)-1;
    const uint32_t index = ok ? TIFFComputeTile(h->tif, tile_x * t->info.tile_width,
                                                tile_y * t->info.tile_height, 0, 0)
                              : 0;
    const uint64_t stored = ok ? TIFFGetStrileByteCount(h->tif, index) : 0;
    ok = ok && stored > 0 && stored <= ((uint64_t)1 << 31) &&
         pb_texture_raw_reserve(raw, (size_t)stored) &&
         TIFFReadRawTile(h->tif, index, raw->bytes, (tmsize_t)stored) == (tmsize_t)stored &&
         !h->st.has_error;
    raw->size = ok ? (size_t)stored : 0;
    if (ok) {
        pthread_mutex_unlock(&h->lock);
        return PB_OK;
    }
    const pb_result code = pb_tiff_out_of_memory(&h->st) ? PB_ERR_NO_MEMORY : PB_ERR_CORRUPT;
    pb_error_set(err, code, t->path, 0, "%s: %s",
                 code == PB_ERR_NO_MEMORY ? "out of memory reading a TIFF tile's stored bytes"
                                          : "cannot read a TIFF tile's stored bytes",
                 pb_tiff_message(&h->st));
    pthread_mutex_unlock(&h->lock);
    pb_error_set_where(err, "tile (%u, %u), level %zu", tile_x, tile_y, level);
    return code;
}
