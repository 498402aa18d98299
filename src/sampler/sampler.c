/* The runtime sampler (paintbake/sampler.h): opening a bake, its tables,
 * and its texture files.  The lookups are in sampler_point.c and
 * sampler_grid.c, what they share in sampler_lookup.h.
 *
 * pb_sampler_open reads the manifest strictly (src/manifest) and keeps its
 * tables, immutable from then on; texture files are opened on first use, once, under
 * open_lock, and published through an atomic state flag, so a lookup on an
 * open file whose tiles are cached takes no lock at all.  Every lookup reads
 * texels through the tile cache (tile_cache.c) inside the quad's own block
 * (rectangles for grids, a 2 x 2 footprint read in place for points), so it
 * never touches a neighbouring quad's slot.
 *
 * The exact cases are copies, not arithmetic: a power-of-two grid in the
 * bake's mode copies the level-j block into the output; a point on the
 * lattice of level j (fractions exactly 0) returns the one texel it falls
 * on.  Everything else is bilinear on the block's lattice (texel centres at
 * (i + 0.5) / 2^j for centers, vertices at i / 2^j for vertices), clamped
 * to the block, and, between two levels, a linear blend in log2(rate).
 * Interpolation is in float (interp.h: why there).  An interpolated grid
 * (sampler_grid.c) fetches its blocks once and does the lerps separably,
 * in the same order as a point lookup, so a grid is bit for bit its points
 * looked up one by one.
 *
 * Memory outside the cache's cap (sampler.h promises it is small and
 * fixed): each open file's table of 16 bytes per tile; each TIFF
 * descriptor's buffers (a tile in the file's type, one compressed tile and
 * one row for the deflate decode, and libtiff's); 64 bytes per thread that has looked up (its epoch
 * record); each thread that is reading a missing tile holds that one
 * tile's buffer for the duration of the read; a tile evicted while other
 * threads may still read it is freed once those reads have ended (at the
 * next miss after them); and each thread that makes point lookups keeps a
 * copy of the last quad's blocks (about 28 KB on the heap, freed when the
 * thread ends: sampler_point.c).  Tiles in the cache cost
 * tile_width x tile_height x channels x 4 bytes, or the file's type's size
 * per value when held compact (x 2 for a half file: tiles_as_float).
 *
 * Descriptors: beyond max_open_files the files read least recently close
 * their descriptors, keeping everything read at the open (info, tables),
 * and reopen on their next miss, after comparing device, inode, size and
 * modification time with the first open's.  A TIFF file read by several
 * threads at once may open up to 8 descriptors of its own, so that its
 * tiles decode in parallel (docs/texture-files.md).
 *
 * Locks: a cache hit takes no lock and writes nothing that other threads
 * write (an epoch announced in the thread's own record keeps the tile
 * alive while it is read, epoch.h); misses insert and evict under the
 * cache's one mutex, never held during file I/O (tile_cache.c); the lazy
 * open of a texture file takes open_lock.
 */
#define _POSIX_C_SOURCE 200809L
#include "sampler/sampler_lookup.h"

#include "core/struct_size.h"
#include "core/checked.h"
#include "core/find_name.h"
#include "core/names.h"
#include "core/open_beneath.h"
#include "texture/texture_at.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

enum { SAMPLER_DEFAULT_CACHE = 256u << 20 };

/* pb_sampler.serial: never 0 (0 marks an empty memo). */
static _Atomic uint64_t sampler_serials = 1;

static char *join_path(const char *a, const char *b)
{
    size_t na = strlen(a), nb = strlen(b);
    char *out = malloc(na + nb + 2);
    if (!out)
        return NULL;
    memcpy(out, a, na);
    out[na] = '/';
    memcpy(out + na + 1, b, nb + 1);
    return out;
}

/* Takes over the strictly read manifest's tables: the variables and
 * subdivs as they are, the files copied into records that also hold their
 * lazily opened texture. */
static pb_result adopt_manifest(pb_sampler *s, pb_manifest *m, pb_error *err)
{
    s->manifest = m;
    s->mode = m->vertices ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
    s->perquad = m->perquad;
    s->variable_count = m->variable_count;
    s->variables = m->variables;
    s->subdiv_count = m->subdiv_count;
    s->subdivs = m->subdivs;
    s->files = pb_calloc_array(m->file_count ? m->file_count : 1, sizeof *s->files);
    if (!s->files)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    s->file_count = m->file_count;
    for (size_t i = 0; i < m->file_count; i++) {
        pb_manifest_file *mf = &m->files[i];
        pb_sampler_file *f = &s->files[i];
        atomic_init(&f->state, 0);
        f->subdiv = mf->subdiv;
        f->variable = mf->variable;
        f->k = mf->k;
        f->quad_count = mf->quad_count;
        f->cols = mf->cols;
        f->rows = mf->rows;
        f->bytes = mf->bytes;
        memcpy(f->levels, mf->levels, sizeof f->levels);
        f->rel_path = mf->path;
        mf->path = NULL;
        if (!(f->path = join_path(s->dir, f->rel_path)))
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    }
    /* the records above are the files' only copy */
    free(m->files);
    m->files = NULL;
    m->file_count = 0;
    return PB_OK;
}

/* The manifest, read from the directory as opened (s->dir_fd), never
 * through a symbolic link or from a FIFO.  bake_dir: the path the caller
 * gave when it names the directory (for the "no manifest" message). */
static pb_result read_manifest(pb_sampler *s, const char *bake_dir, pb_manifest **out,
                               pb_error *err)
{
    const char *slash = strrchr(s->manifest_path, '/');
    const char *name = bake_dir ? "manifest.json" : slash ? slash + 1 : s->manifest_path;
    int fd = -1;
    pb_error why;
    pb_error_clear(&why);
    pb_result r = pb_open_beneath(s->dir_fd, s->dir, name, s->manifest_path, &fd, &why);
    if (r != PB_OK) {
        struct stat st;
        if (bake_dir && fstatat(s->dir_fd, name, &st, AT_SYMLINK_NOFOLLOW) != 0 && errno == ENOENT)
            return pb_error_set(err, PB_ERR_IO, bake_dir, 0,
                                "not a bake directory: it has no manifest.json");
        if (err)
            *err = why;
        return r;
    }
    char *text = NULL;
    size_t size = 0;
    /* the cap pb_manifest_read applies */
    r = pb_read_fd_text(fd, s->manifest_path, "the manifest", (size_t)1 << 30, &text, &size, err);
    close(fd);
    if (r == PB_OK)
        r = pb_manifest_parse(s->manifest_path, text, size, 0, out, err);
    free(text);
    return r;
}

pb_result pb_sampler_open(const char *path, const pb_sampler_options *options,
                          pb_sampler **out_sampler, pb_error *err)
{
    if (!out_sampler)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "sampler_open: NULL output");
    *out_sampler = NULL;
    if (!path || !path[0])
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "sampler_open: no path");
    if (PB_CHECK_OPTIONS(options, pb_sampler_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    pb_sampler *s = calloc(1, sizeof *s);
    if (!s)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    s->dir_fd = -1;
    if (pthread_mutex_init(&s->open_lock, NULL) != 0) {
        free(s);
        return pb_error_set(err, PB_ERR_INTERNAL, NULL, 0, "sampler: cannot create a mutex");
    }
    atomic_init(&s->files_open, 0);
    s->serial = atomic_fetch_add(&sampler_serials, 1);
    if (options) {
        s->texture_options = options->texture;
        s->compact_tiles = options->compact_tiles;
    }

    /* A directory, or the manifest inside one. */
    struct stat st;
    memset(&st, 0, sizeof st);
    pb_result r = PB_OK;
    const size_t path_size = strlen(path) + 1;
    if (stat(path, &st) == 0 && S_ISDIR(st.st_mode)) {
        s->dir = malloc(path_size);
        if (s->dir)
            memcpy(s->dir, path, path_size);
        s->manifest_path = join_path(path, "manifest.json");
    } else {
        /* the directory part of the manifest's path: ".", "/" or "a/b" */
        const char *slash = strrchr(path, '/');
        const char *dir = slash ? path : ".";
        size_t n = slash ? (size_t)(slash - path) : 1;
        if (slash && n == 0) {
            dir = "/";
            n = 1;
        }
        s->dir = malloc(n + 1);
        if (s->dir) {
            memcpy(s->dir, dir, n);
            s->dir[n] = '\0';
        }
        s->manifest_path = malloc(path_size);
        if (s->manifest_path)
            memcpy(s->manifest_path, path, path_size);
    }
    if (!s->dir || !s->manifest_path) {
        pb_sampler_close(s);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    }
    pb_manifest *manifest = NULL;
    r = pb_open_dir(s->dir, &s->dir_fd, err);
    if (r == PB_OK)
        r = read_manifest(s, S_ISDIR(st.st_mode) ? path : NULL, &manifest, err);
    if (r == PB_OK)
        r = adopt_manifest(s, manifest, err);
    if (r == PB_OK) {
        size_t cap =
            options && options->cache_bytes ? options->cache_bytes : (size_t)SAMPLER_DEFAULT_CACHE;
        s->cache_cap = cap;
        r = pb_tile_cache_create(cap, &s->cache, err);
    }
    if (r == PB_OK)
        r = pb_texture_budget_create(options ? options->max_open_files : 0, &s->budget, err);
    if (r != PB_OK) {
        pb_sampler_close(s);
        return r;
    }
    *out_sampler = s;
    return PB_OK;
}

void pb_sampler_close(pb_sampler *s)
{
    if (!s)
        return;
    for (size_t i = 0; i < s->file_count; i++) {
        pb_texture_close(s->files[i].tex);
        free(s->files[i].open_error);
        free(s->files[i].path);
        free(s->files[i].rel_path);
    }
    free(s->files);
    pb_manifest_destroy(s->manifest); /* the variables and subdivs */
    pb_tile_cache_destroy(s->cache);
    pb_texture_budget_destroy(s->budget); /* after the files' close */
    pthread_mutex_destroy(&s->open_lock);
    if (s->dir_fd >= 0) /* after the files': they open relative to it */
        close(s->dir_fd);
    free(s->dir);
    free(s->manifest_path);
    free(s);
}

/* ---- accessors -------------------------------------------------------- */

pb_sample_mode pb_sampler_sample_mode(const pb_sampler *s)
{
    return s ? s->mode : PB_SAMPLE_CENTERS;
}

size_t pb_sampler_subdiv_count(const pb_sampler *s)
{
    return s ? s->subdiv_count : 0;
}

const char *pb_sampler_subdiv_name(const pb_sampler *s, size_t subdiv)
{
    return s && subdiv < s->subdiv_count ? s->subdivs[subdiv].name : NULL;
}

size_t pb_sampler_quad_count(const pb_sampler *s, size_t subdiv)
{
    return s && subdiv < s->subdiv_count ? s->subdivs[subdiv].quad_count : 0;
}

size_t pb_sampler_variable_count(const pb_sampler *s)
{
    return s ? s->variable_count : 0;
}

const char *pb_sampler_variable_name(const pb_sampler *s, size_t variable)
{
    return s && variable < s->variable_count ? s->variables[variable].name : NULL;
}

uint32_t pb_sampler_variable_channels(const pb_sampler *s, size_t variable)
{
    return s && variable < s->variable_count ? s->variables[variable].channels : 0;
}

pb_result pb_sampler_find_subdiv(const pb_sampler *s, const char *name, size_t *out_index,
                                 pb_error *err)
{
    if (!s)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_sampler_find_subdiv: NULL argument");
    return pb_find_name("pb_sampler_find_subdiv", s->subdivs, s->subdiv_count, sizeof s->subdivs[0],
                        offsetof(pb_sampler_subdiv, name), "subdiv", "bake", s->manifest_path, name,
                        out_index, err);
}

pb_result pb_sampler_find_variable(const pb_sampler *s, const char *name, size_t *out_index,
                                   pb_error *err)
{
    if (!s)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_sampler_find_variable: NULL argument");
    return pb_find_name("pb_sampler_find_variable", s->variables, s->variable_count,
                        sizeof s->variables[0], offsetof(pb_sampler_variable, name), "variable",
                        "bake", s->manifest_path, name, out_index, err);
}

pb_result pb_sampler_get_quad(const pb_sampler *s, size_t subdiv, uint32_t ptex,
                              pb_sampler_quad *out, pb_error *err)
{
    if (!s || !out)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "get_quad: NULL argument");
    if (subdiv >= s->subdiv_count)
        return pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                            "subdiv %zu: the bake has %zu", subdiv, s->subdiv_count);
    const pb_sampler_subdiv *sd = &s->subdivs[subdiv];
    if (ptex >= sd->quad_count)
        return pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                            "ptex face %u of subdiv '%s': it has %zu", (unsigned)ptex, sd->name,
                            sd->quad_count);
    out->face = sd->quads[ptex].face;
    out->quad = sd->quads[ptex].quad;
    out->k = sd->quads[ptex].k;
    return PB_OK;
}

pb_result pb_sampler_ptex(const pb_sampler *s, size_t subdiv, uint32_t face, uint32_t quad,
                          uint32_t *out_ptex, pb_error *err)
{
    if (!s || !out_ptex)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "sampler_ptex: NULL argument");
    return ptex_of(s, subdiv, face, quad, out_ptex, err);
}

size_t pb_sampler_grid_output_count(const pb_sampler *s, size_t variable, uint32_t rate,
                                    pb_sample_mode mode)
{
    if (!s || variable >= s->variable_count || rate == 0 || rate > PB_MAX_DICE_RATE ||
        (mode != PB_SAMPLE_CENTERS && mode != PB_SAMPLE_VERTICES))
        return 0;
    return pb_grid_point_count(rate, mode) * (s->variables[variable].channels + 1);
}

void pb_sampler_get_stats(const pb_sampler *s, pb_sampler_stats *out)
{
    if (!out)
        return;
    memset(out, 0, sizeof *out);
    if (!s)
        return;
    pb_tile_cache_stats(s->cache, out);
    out->files_open = atomic_load(&s->files_open);
    out->files_with_descriptors = pb_texture_budget_open_count(s->budget);
    out->max_open_files = pb_texture_budget_cap(s->budget);
}

const char *pb_sampler_layout_name(const pb_sampler *s)
{
    return s ? (s->perquad ? "perquad" : "atlas") : NULL;
}

size_t pb_sampler_file_count(const pb_sampler *s)
{
    return s ? s->file_count : 0;
}

pb_result pb_sampler_get_file(const pb_sampler *s, size_t index, pb_sampler_file_info *out,
                              pb_error *err)
{
    if (!s || !out)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "get_file: NULL argument");
    if (index >= s->file_count)
        return pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                            "file %zu: the bake has %zu", index, s->file_count);
    const pb_sampler_file *f = &s->files[index];
    out->path = f->rel_path;
    out->subdiv = f->subdiv;
    out->variable = f->variable;
    out->k = (uint32_t)f->k;
    out->quad_count = f->quad_count;
    out->cols = f->cols;
    out->rows = f->rows;
    out->bytes = f->bytes;
    out->level_count = (size_t)f->k + 1;
    out->levels = f->levels;
    return PB_OK;
}

/* ---- texture files ------------------------------------------------------ */

/* Whether a newly opened file's tiles are held as floats (caller holds
 * open_lock).  Automatic (compact_tiles 0): while every tile of the files
 * opened so far, this one's included, fits the cap as floats; beyond that
 * the file's own type, so that a cap below the bake holds two (four) times
 * as many tiles: under a cap of a quarter of the finest level's tiles,
 * half tiles took the misses of random lookups from 0.71 to 0.46 per
 * lookup and their time by 1.7x (BENCHMARKS.md, "Sampler").  A value is
 * the same float either way. */
static bool tiles_as_float(pb_sampler *s, const pb_texture_info *info)
{
    if (s->compact_tiles != 0)
        return s->compact_tiles < 0;
    const size_t tile = (size_t)info->tile_width * info->tile_height * info->channel_count;
    size_t tiles = 0;
    for (size_t l = 0; l < info->level_count; l++)
        tiles += (size_t)info->levels[l].tiles_x * info->levels[l].tiles_y;
    size_t bytes = 0;
    if (!pb_mul_size(tiles, tile * sizeof(float), &bytes) ||
        !pb_add_size(s->float_bytes_opened, bytes, &s->float_bytes_opened))
        s->float_bytes_opened = SIZE_MAX;
    return s->float_bytes_opened <= s->cache_cap;
}

/* Opens file `index` and checks it against the manifest (caller holds
 * open_lock). */
static pb_result open_file_locked(pb_sampler *s, pb_sampler_file *f, pb_error *err)
{
    pb_texture *tex = NULL;
    pb_result r =
        pb_texture_open_at(s->dir_fd, s->dir, f->rel_path, f->path, &s->texture_options, &tex, err);
    if (r != PB_OK)
        return r;
    const pb_texture_info *info = pb_texture_get_info(tex);
    const pb_sampler_variable *var = &s->variables[f->variable];
    const uint32_t nc = var->channels + 1;
    const pb_texture_layout want_layout =
        s->mode == PB_SAMPLE_VERTICES ? PB_TEXTURE_LAYOUT_SUBIMAGES : PB_TEXTURE_LAYOUT_MIPMAP;
    if (info->layout != want_layout)
        r = pb_error_set(err, PB_ERR_INVALID_INPUT, f->path, 0, "a %s file in a %s bake",
                         info->layout == PB_TEXTURE_LAYOUT_MIPMAP ? "mipmap" : "subimages",
                         s->mode == PB_SAMPLE_VERTICES ? "vertices" : "centers");
    else if (info->channel_count != nc)
        r = pb_error_set(
            err, PB_ERR_INVALID_INPUT, f->path, 0,
            "%u %s; variable '%s' needs %u (channels + coverage)", (unsigned)info->channel_count,
            pb_plural(info->channel_count, "channel", "channels"), var->name, (unsigned)nc);
    else if (info->supplied_level_count < (size_t)f->k + 1 || info->level_count < (size_t)f->k + 1)
        r = pb_error_set(err, PB_ERR_INVALID_INPUT, f->path, 0,
                         "%zu %s; the manifest says K = %d (K + 1 levels)",
                         info->supplied_level_count,
                         pb_plural(info->supplied_level_count, "level", "levels"), (int)f->k);
    for (int32_t l = 0; r == PB_OK && l <= f->k; l++)
        if (info->levels[l].width != f->levels[l].width ||
            info->levels[l].height != f->levels[l].height) {
            r = pb_error_set(err, PB_ERR_INVALID_INPUT, f->path, 0,
                             "level %d is %u x %u; the manifest says %u x %u", (int)l,
                             (unsigned)info->levels[l].width, (unsigned)info->levels[l].height,
                             (unsigned)f->levels[l].width, (unsigned)f->levels[l].height);
            pb_error_set_where(err, "level %d", (int)l);
        }
    for (uint32_t c = 0; r == PB_OK && c < nc; c++) {
        uint32_t found = nc;
        for (uint32_t fc = 0; fc < nc; fc++)
            if (info->channel_names && info->channel_names[fc] &&
                strcmp(info->channel_names[fc], var->channel_names[c]) == 0)
                found = fc;
        if (found == nc)
            r = pb_error_set(err, PB_ERR_INVALID_INPUT, f->path, 0,
                             "no channel '%s' (variable '%s')", var->channel_names[c], var->name);
        f->map[c] = found;
    }
    if (r != PB_OK) {
        pb_texture_close(tex);
        return r;
    }
    f->point_map = NULL; /* the baker writes the manifest's order: usually the identity */
    for (uint32_t c = 0; c < nc; c++)
        if (f->map[c] != c)
            f->point_map = f->map;
    r = pb_tile_cache_add_source(s->cache, tex, tiles_as_float(s, info), &f->source, err);
    if (r == PB_OK)
        r = pb_texture_join_budget(tex, s->budget, err);
    for (int32_t l = 0; r == PB_OK && l <= f->k; l++) { /* k < level_count: checked above */
        f->level_slots[l] = f->source.slots + f->source.level_first[l];
        f->level_tiles_x[l] = f->source.levels[l].tiles_x;
    }
    f->point_kind = PB_POINT_GENERAL;
    if (r == PB_OK && s->mode == PB_SAMPLE_CENTERS && nc == 4 && !f->point_map && f->source.pow2 &&
        (f->source.storage == PB_TEXTURE_FLOAT || f->source.storage == PB_TEXTURE_HALF))
        f->point_kind = f->source.storage == PB_TEXTURE_FLOAT ? PB_POINT_FLOAT4 : PB_POINT_HALF4;
    f->whole_block_j =
        f->source.shift_x < f->source.shift_y ? f->source.shift_x : f->source.shift_y;
    if (f->point_kind && (uint32_t)f->k > f->whole_block_j)
        f->point_kind |= PB_POINT_WIDE;
    if (r != PB_OK) {
        pb_texture_close(tex);
        return r;
    }
    f->tex = tex;
    return PB_OK;
}

/* file_ready's first use of a file, and its failures.  A failure is kept
 * (state 2) only once its error has a heap copy to replay; without memory
 * for one the file stays unopened and the next lookup tries again. */
pb_result pb_sampler_file_open_slow(pb_sampler *s, pb_sampler_file *f, int state,
                                    pb_sampler_file **out, pb_error *err)
{
    if (state == 0) {
        pb_error failure;
        pb_error_clear(&failure);
        pb_result r = PB_OK;
        pthread_mutex_lock(&s->open_lock);
        state = atomic_load_explicit(&f->state, memory_order_relaxed);
        if (state == 0) {
            r = open_file_locked(s, f, &failure);
            if (r == PB_OK) {
                state = 1;
                atomic_fetch_add(&s->files_open, 1);
            } else {
                if (failure.file[0] == '\0')
                    snprintf(failure.file, sizeof failure.file, "%s", f->path);
                /* out of memory passes: the next lookup tries again */
                f->open_error = r == PB_ERR_NO_MEMORY ? NULL : malloc(sizeof *f->open_error);
                if (f->open_error) {
                    *f->open_error = failure;
                    state = 2;
                }
            }
            atomic_store_explicit(&f->state, state, memory_order_release);
        }
        pthread_mutex_unlock(&s->open_lock);
        if (state == 0) {
            if (err)
                *err = failure;
            return r;
        }
    }
    if (state != 1) {
        if (err)
            *err = *f->open_error;
        return f->open_error->code != PB_OK ? f->open_error->code : PB_ERR_IO;
    }
    *out = f;
    return PB_OK;
}
