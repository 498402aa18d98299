/* The depth-map cache of incremental bakes (depth_cache.h).
 *
 * Design.  A touch-up changes a few paint pixels, yet the live shader would
 * render every view's depth map again, which dominates a small bake.  The
 * maps depend on geometry and cameras only, so an incremental bake keeps
 * each in OUT/.depth-cache/<key>.pbdepth, named by the hash of all its
 * inputs: every subdiv of the view's pose (index, control mesh, pose
 * positions), the camera and image size, the supersampling, the
 * rasteriser's version (PB_LIVE_DEPTH_VERSION) and the library's.  The
 * cache lives inside the bake directory, so it is written into the
 * temporary directory and committed by the same swap as the texture files;
 * the previous bake's files are read from OUT, and one taken is hard-linked
 * into the new bake (rewritten where links fail), so the new bake holds
 * exactly its own maps and stale ones disappear with the old bake.  The
 * output check (output_check.c) knows the folder, so it is never taken for
 * a user's file.
 *
 * A file is never trusted: it is taken only when its magic, version, key,
 * width, height, payload size and payload CRC all match and the payload
 * inflates to exactly width * height floats; anything else (a flipped
 * byte, a truncated file, another key) is rendered again and reported.
 * File layout, little-endian: "PBDEPTH\0", u32 version, u32 0, u64 key,
 * u32 width, u32 height, u64 payload bytes, u32 CRC-32 of the payload,
 * u32 0; then the payload: the floats' bytes split into 4 planes (byte 0
 * of every float, then byte 1, ...), which deflate packs far better than
 * interleaved floats, compressed by zlib (level 1: the cache must not
 * slow the full bake that writes it). */
#define _GNU_SOURCE
#include "bake/depth_cache.h"

#include "bake/run.h"
#include "core/atomic_file.h"
#include "core/checked.h"
#include "paint/live_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#define CACHE_MAGIC "PBDEPTH"
#define CACHE_VERSION 1u
#define HEADER_BYTES 48u
/* A map is at most 16384^2 floats (live_depth.c); its payload at most
 * compressBound of that. */
#define MAX_PAYLOAD (((uint64_t)1 << 32) + ((uint64_t)1 << 24))

typedef enum entry_state {
    ENTRY_UNUSED = 0,
    ENTRY_TAKEN,    /* read from the previous bake's file */
    ENTRY_RENDERED, /* rendered, written */
    ENTRY_WRITE_FAILED
} entry_state;

typedef struct cache_entry {
    uint64_t key;
    entry_state state;
    char note[160]; /* why the previous bake's file was not taken ("" when absent) */
} cache_entry;

struct bake_depth_cache {
    const pb_scene *scene;
    char *read_dir, *write_dir; /* the cache folders; read_dir NULL: none */
    size_t count;               /* scene->asset_view_count */
    cache_entry *entries;
    pb_live_depth_store store;
};

static void put_u32(unsigned char *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

static void put_u64(unsigned char *p, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

static uint32_t get_u32(const unsigned char *p)
{
    uint32_t v = 0;
    for (int i = 3; i >= 0; i--)
        v = v << 8 | p[i];
    return v;
}

static uint64_t get_u64(const unsigned char *p)
{
    uint64_t v = 0;
    for (int i = 7; i >= 0; i--)
        v = v << 8 | p[i];
    return v;
}

/* The file of `key` in cache folder `dir` (NULL: none, or out of memory). */
static char *entry_path(const char *dir, uint64_t key)
{
    if (!dir)
        return NULL;
    char hex[17];
    pb_bake_hash_hex(key, hex);
    size_t n = strlen(dir) + 1 + 16 + sizeof PB_BAKE_DEPTH_CACHE_EXT;
    char *path = malloc(n);
    if (path)
        snprintf(path, n, "%s/%s%s", dir, hex, PB_BAKE_DEPTH_CACHE_EXT);
    return path;
}

int pb_bake_depth_cache_is_name(const char *name)
{
    return strlen(name) == 16 + strlen(PB_BAKE_DEPTH_CACHE_EXT) &&
           strspn(name, "0123456789abcdef") == 16 &&
           strcmp(name + 16, PB_BAKE_DEPTH_CACHE_EXT) == 0;
}

/* ---- reading -------------------------------------------------------------- */

/* Reads the whole file at `path` (at most HEADER_BYTES + MAX_PAYLOAD);
 * NULL with a note on failure. */
static unsigned char *read_whole(const char *path, size_t *size, char *note, size_t note_size)
{
    int fd = open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0) {
        if (errno != ENOENT)
            snprintf(note, note_size, "cannot open: %s", strerror(errno));
        return NULL;
    }
    struct stat st;
    unsigned char *data = NULL;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) ||
        (uint64_t)st.st_size > HEADER_BYTES + MAX_PAYLOAD) {
        snprintf(note, note_size, "not a regular file of a plausible size");
    } else if ((data = malloc((size_t)st.st_size + 1)) == NULL) {
        snprintf(note, note_size, "out of memory");
    } else {
        size_t got = 0;
        while (got < (size_t)st.st_size) {
            ssize_t n = read(fd, data + got, (size_t)st.st_size - got);
            if (n <= 0)
                break;
            got += (size_t)n;
        }
        if (got != (size_t)st.st_size) {
            snprintf(note, note_size, "cannot read");
            free(data);
            data = NULL;
        }
        *size = got;
    }
    close(fd);
    return data;
}

/* Fills `depth` from the file of entry `e` when every field matches;
 * otherwise a note says why. */
static int take_file(const char *path, uint64_t key, uint32_t width, uint32_t height, float *depth,
                     char *note, size_t note_size)
{
    size_t size = 0;
    unsigned char *data = read_whole(path, &size, note, note_size);
    if (!data)
        return 0;
    const size_t raw = (size_t)width * height * sizeof(float);
    int ok = 0;
    if (size < HEADER_BYTES || memcmp(data, CACHE_MAGIC, sizeof CACHE_MAGIC) != 0)
        snprintf(note, note_size, "not a depth-map cache file (bad magic or truncated header)");
    else if (get_u32(data + 8) != CACHE_VERSION)
        snprintf(note, note_size, "cache format version %u, not %u", (unsigned)get_u32(data + 8),
                 CACHE_VERSION);
    else if (get_u64(data + 16) != key)
        snprintf(note, note_size, "made from other inputs (its hash is not its name's)");
    else if (get_u32(data + 24) != width || get_u32(data + 28) != height)
        snprintf(note, note_size, "holds a %ux%u map, not %ux%u", (unsigned)get_u32(data + 24),
                 (unsigned)get_u32(data + 28), (unsigned)width, (unsigned)height);
    else if (get_u64(data + 32) != size - HEADER_BYTES)
        snprintf(note, note_size, "truncated or extended: %zu payload bytes, the header says %llu",
                 size - HEADER_BYTES, (unsigned long long)get_u64(data + 32));
    else if ((uint32_t)crc32(0L, data + HEADER_BYTES, (uInt)(size - HEADER_BYTES)) !=
             get_u32(data + 40))
        snprintf(note, note_size, "damaged: the payload's CRC-32 does not match");
    else {
        unsigned char *planes = malloc(raw ? raw : 1);
        uLongf out = (uLongf)raw;
        if (!planes)
            snprintf(note, note_size, "out of memory");
        else if (uncompress(planes, &out, data + HEADER_BYTES, (uLong)(size - HEADER_BYTES)) !=
                     Z_OK ||
                 out != raw)
            snprintf(note, note_size, "damaged: the payload does not inflate to the map");
        else {
            const size_t n = (size_t)width * height;
            unsigned char *bytes = (unsigned char *)depth;
            for (size_t i = 0; i < n; i++)
                for (size_t b = 0; b < sizeof(float); b++)
                    bytes[i * sizeof(float) + b] = planes[b * n + i];
            ok = 1;
        }
        free(planes);
    }
    free(data);
    return ok;
}

/* ---- writing -------------------------------------------------------------- */

static int write_file(const char *path, uint64_t key, uint32_t width, uint32_t height,
                      const float *depth)
{
    const size_t n = (size_t)width * height, raw = n * sizeof(float);
    const uLong bound = compressBound((uLong)raw);
    unsigned char *planes = malloc(raw ? raw : 1);
    unsigned char *file = malloc(HEADER_BYTES + (size_t)bound);
    int ok = 0;
    uLongf packed = bound;
    if (planes && file) {
        const unsigned char *bytes = (const unsigned char *)depth;
        for (size_t i = 0; i < n; i++)
            for (size_t b = 0; b < sizeof(float); b++)
                planes[b * n + i] = bytes[i * sizeof(float) + b];
        ok = compress2(file + HEADER_BYTES, &packed, planes, (uLong)raw, 1) == Z_OK;
    }
    free(planes);
    if (ok) {
        memset(file, 0, HEADER_BYTES);
        memcpy(file, CACHE_MAGIC, sizeof CACHE_MAGIC);
        put_u32(file + 8, CACHE_VERSION);
        put_u64(file + 16, key);
        put_u32(file + 24, width);
        put_u32(file + 28, height);
        put_u64(file + 32, (uint64_t)packed);
        put_u32(file + 40, (uint32_t)crc32(0L, file + HEADER_BYTES, (uInt)packed));
        pb_atomic_file f;
        if (pb_atomic_file_open(&f, path, "depth-map cache file", false, NULL) != PB_OK) {
            ok = 0;
        } else {
            size_t done = 0;
            const size_t total = HEADER_BYTES + (size_t)packed;
            ssize_t w = 1;
            while (w > 0 && done < total) {
                w = write(f.fd, file + done, total - done);
                done += w > 0 ? (size_t)w : 0;
            }
            ok = pb_atomic_file_end(&f, done == total ? PB_OK : PB_ERR_IO, NULL) == PB_OK;
        }
    }
    free(file);
    return ok;
}

/* ---- the store ------------------------------------------------------------ */

static int cache_take(void *user, size_t asset, uint32_t width, uint32_t height, float *depth)
{
    bake_depth_cache *c = user;
    if (asset >= c->count || !c->read_dir)
        return 0;
    cache_entry *e = &c->entries[asset];
    char *old = entry_path(c->read_dir, e->key);
    int ok = old && take_file(old, e->key, width, height, depth, e->note, sizeof e->note);
    if (ok) {
        e->state = ENTRY_TAKEN;
        /* into the new bake: a link of the same bytes, or written anew */
        char *now = entry_path(c->write_dir, e->key);
        if (!now || (link(old, now) != 0 && errno != EEXIST &&
                     !write_file(now, e->key, width, height, depth)))
            e->state = ENTRY_WRITE_FAILED;
        free(now);
    }
    free(old);
    return ok;
}

static void cache_give(void *user, size_t asset, uint32_t width, uint32_t height,
                       const float *depth)
{
    bake_depth_cache *c = user;
    if (asset >= c->count)
        return;
    cache_entry *e = &c->entries[asset];
    char *now = entry_path(c->write_dir, e->key);
    e->state =
        now && write_file(now, e->key, width, height, depth) ? ENTRY_RENDERED : ENTRY_WRITE_FAILED;
    free(now);
}

static void cache_free(bake_depth_cache *c)
{
    if (!c)
        return;
    free(c->read_dir);
    free(c->write_dir);
    free(c->entries);
    free(c);
}

pb_result pb_bake_depth_cache_open(const pb_scene *scene, const char *read_dir,
                                   const char *write_dir, bake_depth_cache **out, pb_error *err)
{
    *out = NULL;
    bake_depth_cache *c = calloc(1, sizeof *c);
    if (!c)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    c->scene = scene;
    c->count = scene->asset_view_count;
    c->entries = pb_calloc_array(c->count ? c->count : 1, sizeof *c->entries);
    c->write_dir = pb_bake_format("%s/%s", write_dir, PB_BAKE_DEPTH_CACHE_DIR);
    c->read_dir = read_dir ? pb_bake_format("%s/%s", read_dir, PB_BAKE_DEPTH_CACHE_DIR) : NULL;
    uint64_t *geometry = NULL;
    size_t *members = NULL;
    pb_result r = c->entries && c->write_dir && (!read_dir || c->read_dir)
                      ? pb_bake_hash_asset_geometry(scene, &geometry, &members, err)
                      : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    for (size_t a = 0; r == PB_OK && a < c->count; a++) {
        uint64_t key = pb_bake_hash_depth_inputs(scene, a, geometry[a]);
        key = pb_bake_hash_string(key, pb_version_string());
        key = pb_bake_hash_u64(key, PB_LIVE_DEPTH_VERSION);
        c->entries[a].key = pb_bake_hash_u64(key, PB_BAKE_DEPTH_SUPERSAMPLE);
    }
    free(geometry);
    free(members);
    if (r == PB_OK && mkdir(c->write_dir, 0777) != 0 && errno != EEXIST)
        r = pb_error_set(err, PB_ERR_IO, c->write_dir, 0, "cannot create the depth-map cache: %s",
                         strerror(errno));
    if (r != PB_OK) {
        cache_free(c);
        return r;
    }
    c->store.take = cache_take;
    c->store.give = cache_give;
    c->store.user = c;
    *out = c;
    return PB_OK;
}

const pb_live_depth_store *pb_bake_depth_cache_store(const bake_depth_cache *c)
{
    return c ? &c->store : NULL;
}

/* The asset view's name in notes: "view 'front' of pose 'ref'". */
static void describe(const pb_scene *scene, size_t a, char *out, size_t size)
{
    const pb_scene_asset_view *av = &scene->asset_views[a];
    snprintf(out, size, "view '%s' of pose '%s'", av->view_name, av->pose_name);
}

void pb_bake_depth_cache_close(bake_depth_cache *c, int shader_built, pb_bake_stats *stats,
                               const pb_diagnostics *diag)
{
    if (!c)
        return;
    for (size_t a = 0; a < c->count; a++) {
        cache_entry *e = &c->entries[a];
        if (!shader_built && c->read_dir) { /* nothing rendered or read: carry the files over */
            char *old = entry_path(c->read_dir, e->key), *now = entry_path(c->write_dir, e->key);
            if (old && now)
                (void)link(old, now);
            free(old);
            free(now);
            continue;
        }
        stats->depth_maps_cached += e->state == ENTRY_TAKEN;
        stats->depth_maps_rendered += e->state == ENTRY_RENDERED || e->state == ENTRY_WRITE_FAILED;
        char what[160], message[400];
        describe(c->scene, a, what, sizeof what);
        if (diag && diag->warning && e->note[0] && e->state != ENTRY_TAKEN) {
            char *path = entry_path(c->read_dir, e->key);
            snprintf(message, sizeof message,
                     "depth-map cache: %s not used (%s): the depth map of %s was rendered again",
                     path ? path : PB_BAKE_DEPTH_CACHE_DIR, e->note, what);
            diag->warning(diag->user, NULL, 0, message);
            free(path);
        }
        if (diag && diag->warning && e->state == ENTRY_WRITE_FAILED) {
            snprintf(message, sizeof message,
                     "depth-map cache: cannot write the depth map of %s (the next incremental "
                     "bake renders it again)",
                     what);
            diag->warning(diag->user, NULL, 0, message);
        }
    }
    cache_free(c);
}
