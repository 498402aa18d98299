/* Private to src/texture: the writer and reader objects shared by the
 * format-neutral part (texture.c) and the two back ends (texture_tiff.c,
 * texture_exr.c). */
#ifndef PB_TEXTURE_INTERNAL_H
#define PB_TEXTURE_INTERNAL_H

#include "paintbake/texture.h"

#include "core/texel.h"
#include "texture/texture_budget.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <string.h>
#include <sys/stat.h>

/* Written into every file; the reader accepts only this format name. */
#define PB_TEXTURE_FORMAT_NAME "paintbake-texture"
/* OpenEXR attribute prefix for our fields and the user metadata. */
#define PB_TEXTURE_EXR_PREFIX "paintbake:"

struct pb_texture_writer {
    char *path; /* the target */
    char *temp; /* the temporary file beside it */
    int fd;     /* of temp, or -1 */
    pb_texture_format format;
    pb_texture_layout layout;
    pb_texture_data data;
    pb_texture_compression compression; /* never DEFAULT here */
    int zip_level;                      /* 1..9 */
    bool sync;                          /* fsync the file and its directory */
    uint32_t channel_count;
    char channel_names[PB_TEXTURE_MAX_CHANNELS][PB_TEXTURE_MAX_CHANNEL_NAME + 1];
    uint32_t tile_width, tile_height;
    size_t supplied_count;  /* levels / images the caller writes */
    size_t total_count;     /* levels / images in the file */
    pb_texture_size *sizes; /* total_count */
    size_t next;            /* the next level the caller writes */
    bool failed, finished;
    float *last_level; /* EXR mipmap: copy of the last supplied level, for the coarser ones */
    void *backend;
};

struct pb_texture {
    char *path;
    pb_texture_info info;
    char channel_names[PB_TEXTURE_MAX_CHANNELS][PB_TEXTURE_MAX_CHANNEL_NAME + 1];
    const char *channel_ptrs[PB_TEXTURE_MAX_CHANNELS];
    pb_texture_level_info *levels;
    pb_texture_meta *meta; /* keys and strings each malloc'd */
    size_t meta_count;
    /* Per level / image: the CRC-32 of every tile, row-major, or NULL when
     * the file carries none (written before checksums existed). */
    uint32_t **tile_crc;
    char *tile_crc_text0; /* TIFF: the hex list of directory 0, from its description */
    void *backend;
    /* The file that was validated, as the back end's open saw it (has_identity
     * false when fstat failed): a descriptor opened later must name it. */
    struct stat identity;
    bool has_identity;
    /* With a budget (texture_budget.c): reads hold handles_lock shared;
     * closing and reopening the descriptors hold it exclusive.  handles_open
     * and the list links change under handles_lock exclusive and the
     * budget's lock both. */
    pb_texture_budget *budget;
    pthread_rwlock_t handles_lock;
    bool handles_open;
    _Atomic uint64_t last_read; /* the budget's clock at the last read */
    pb_texture *budget_prev, *budget_next;
};

/* The back end's tile read, and the same through t's budget (reopening
 * the descriptors if the budget closed them); pb_texture_leave_budget is
 * pb_texture_close's.  release / reopen: the back end's, for the budget. */
pb_result pb_texture_backend_read_tile(pb_texture *t, size_t level, uint32_t tile_x,
                                       uint32_t tile_y, void *out, bool native, pb_error *err);
void pb_texture_backend_release(pb_texture *t);
pb_result pb_texture_backend_reopen(pb_texture *t, pb_error *err);
pb_result pb_texture_budget_read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                      void *out, bool native, pb_error *err);
void pb_texture_leave_budget(pb_texture *t);

/* PB_OK when `fd` is the file t->identity describes (device, inode, size
 * and modification time); else PB_ERR_IO saying the file changed (also
 * when t has no identity or fstat fails). */
pb_result pb_texture_check_same_file(const pb_texture *t, int fd, pb_error *err);

/* The key of the per-tile checksums (a hex string of 8 digits per tile):
 * top-level in each TIFF directory's JSON description, attribute
 * paintbake:tile_crc32 of OpenEXR part 0 (docs/texture-files.md). */
#define PB_TEXTURE_CRC_KEY "tile_crc32"

/* Appends the 8 hex digits of crc to *text (grown with the writer's
 * bookkeeping); false when out of memory. */
bool pb_texture_crc_append(char **text, size_t *length, size_t *capacity, uint32_t crc);

/* Decodes `count` checksums from hex `text` into a malloc'd array for
 * t->tile_crc[level]; PB_ERR_CORRUPT naming the file and level if the list
 * is malformed or not one per tile. */
pb_result pb_texture_crc_decode(pb_texture *t, size_t level, const char *text, size_t count,
                                pb_error *err);

/* PB_ERR_CORRUPT naming the file, level and tile, if crc differs from the
 * stored checksum (none stored: PB_OK). */
pb_result pb_texture_crc_check(const pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                               uint32_t crc, pb_error *err);

/* ---- texture.c: shared by the back ends ---- */

/* The JSON text stored in a TIFF's ImageDescription (malloc'd), from the
 * writer's settings and the user metadata. */
char *pb_texture_describe_json(const pb_texture_writer *w, const pb_texture_meta *meta,
                               size_t meta_count);

/* Parses that JSON into t (version, layout, data name, channels,
 * supplied levels, metadata).  Errors name t->path. */
pb_result pb_texture_parse_json(pb_texture *t, const char *text, pb_error *err);

/* Appends a copy of one metadata entry to t->meta. */
pb_result pb_texture_add_meta(pb_texture *t, const char *key, pb_texture_meta_type type,
                              const char *string_value, int32_t int_value, pb_error *err);

/* Sets t->info.channel_names from a ','-separated list; false if malformed. */
bool pb_texture_set_channels(pb_texture *t, const char *list);

/* True for a key the layer reserves for its own fields. */
bool pb_texture_meta_key_reserved(const char *key);

const char *pb_texture_data_name(pb_texture_data data);
const char *pb_texture_layout_name(pb_texture_layout layout);

/* The value a float becomes once stored as `data` and read back. */
static inline uint32_t pb_texture_quantize_uint(float v, uint32_t max)
{
    if (!(v > 0.0f))
        return 0;
    if (v >= 1.0f)
        return max;
    return (uint32_t)((double)v * max + 0.5);
}

/* Resolved reader limits. */
typedef struct pb_texture_limits {
    uint32_t max_width, max_height;
    size_t max_metadata_bytes;
} pb_texture_limits;

/* ---- back ends ----
 * begin: the temporary file w->temp is open as w->fd; write the header (and
 * take ownership of w->fd).  write: level `level` (< w->total_count), tightly
 * packed floats already validated.  end: when commit, complete the file and
 * fsync it (if w->sync); always release the back end and close the
 * descriptor. */
pb_result pb_texture_tiff_begin(pb_texture_writer *w, const pb_texture_meta *meta,
                                size_t meta_count, pb_error *err);
pb_result pb_texture_tiff_write(pb_texture_writer *w, size_t level, const float *pixels,
                                pb_error *err);
pb_result pb_texture_tiff_end(pb_texture_writer *w, bool commit, pb_error *err);
pb_result pb_texture_exr_begin(pb_texture_writer *w, const pb_texture_meta *meta, size_t meta_count,
                               pb_error *err);
pb_result pb_texture_exr_write(pb_texture_writer *w, size_t level, const float *pixels,
                               pb_error *err);
pb_result pb_texture_exr_end(pb_texture_writer *w, bool commit, pb_error *err);

/* open: fill t->info (except the pointers texture.c sets), t->levels,
 * t->meta.  read_tile: `out` holds tile_width * tile_height * channels
 * floats, or values of the file's type when `native`, in the order of
 * t->info.channel_names. */
pb_result pb_texture_tiff_open(pb_texture *t, const pb_texture_limits *limits, pb_error *err);
pb_result pb_texture_tiff_read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                    void *out, bool native, pb_error *err);
void pb_texture_tiff_close(pb_texture *t);
/* The TIFF reader's pool of libtiff handles (texture_tiff_read.c): reads add
 * handles as they need them; the tests add them and read through each. */
#define PB_TIFF_MAX_HANDLES 8
pb_result pb_texture_tiff_add_handle(pb_texture *t, pb_error *err);
size_t pb_texture_tiff_handle_count(const pb_texture *t);
pb_result pb_texture_tiff_read_tile_on(pb_texture *t, size_t handle, size_t level, uint32_t tile_x,
                                       uint32_t tile_y, float *out, pb_error *err);
pb_result pb_texture_exr_open(pb_texture *t, const pb_texture_limits *limits, pb_error *err);
pb_result pb_texture_exr_read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                   void *out, bool native, pb_error *err);
void pb_texture_exr_close(pb_texture *t);
/* Closing and reopening a back end's descriptors (a budget's eviction),
 * keeping everything read at the open.  release: no read is running.
 * reopen: PB_ERR_IO when the file cannot be opened or is no longer the one
 * that was opened. */
void pb_texture_tiff_release(pb_texture *t);
pb_result pb_texture_tiff_reopen(pb_texture *t, pb_error *err);
void pb_texture_exr_release(pb_texture *t);
pb_result pb_texture_exr_reopen(pb_texture *t, pb_error *err);

#endif
