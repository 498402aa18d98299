/* Private to src/texture: the writer and reader objects, the data every
 * part of the layer shares (texture.c, the helpers below the back ends,
 * the back ends behind texture_backend.h).  Declarations of functions live
 * in the header of the file that defines them. */
#ifndef PB_TEXTURE_INTERNAL_H
#define PB_TEXTURE_INTERNAL_H

#include "paintbake/texture.h"

#include "core/atomic_file.h"
#include "texture/texture_budget.h"
#include "texture/texture_texel.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <string.h>
#include <sys/stat.h>

/* Written into every file; the reader accepts only this format name. */
#define PB_TEXTURE_FORMAT_NAME "paintbake-texture"
/* OpenEXR attribute prefix for our fields and the user metadata. */
#define PB_TEXTURE_EXR_PREFIX "paintbake:"

struct pb_texture_backend;

struct pb_texture_writer {
    char *path;          /* the target */
    pb_atomic_file file; /* the temporary beside it, renamed over path at the finish */
    const struct pb_texture_backend *ops; /* picked from format once, at the open */
    pb_texture_format format;
    pb_texture_layout layout;
    pb_texture_data data;
    pb_texture_compression compression; /* never DEFAULT here */
    int zip_level;                      /* 1..9 */
    uint32_t channel_count;
    char channel_names[PB_TEXTURE_MAX_CHANNELS][PB_TEXTURE_MAX_CHANNEL_NAME + 1];
    uint32_t tile_width, tile_height;
    size_t supplied_count;  /* levels / images the caller writes */
    size_t total_count;     /* levels / images in the file */
    pb_texture_size *sizes; /* total_count */
    size_t next;            /* the next level the caller writes */
    bool failed, finished;
    float *last_level; /* EXR mipmap: copy of the last supplied level, for the coarser ones */
    void *backend;     /* the back end's writer state */
};

struct pb_texture {
    char *path; /* what messages call the file */
    /* Where the file is opened, at the open and at every reopen
     * (core/open_beneath.h): rel_path under dir_fd, the directory of the
     * bake a sampler opened (borrowed: it outlives the texture), or
     * AT_FDCWD and the path itself for pb_texture_open.  dir_path: the
     * directory's own path (borrowed, or NULL), to tell a moved bake. */
    int dir_fd;
    const char *dir_path;
    char *rel_path;
    int first_fd; /* the descriptor of the open, until the back end takes it (else -1) */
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
    const struct pb_texture_backend *ops; /* picked from the magic number once, at the open */
    void *backend;                        /* the back end's reader state */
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

/* The key of the per-tile checksums (a hex string of 8 digits per tile):
 * top-level in each TIFF directory's JSON description, attribute
 * paintbake:tile_crc32 of OpenEXR part 0 (docs/texture-files.md). */
#define PB_TEXTURE_CRC_KEY "tile_crc32"

/* Resolved reader limits. */
typedef struct pb_texture_limits {
    uint32_t max_width, max_height;
    size_t max_metadata_bytes;
} pb_texture_limits;

#endif
