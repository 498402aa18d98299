/* The sampler's tables (private): what pb_sampler_open takes over from the
 * strictly read manifest (src/manifest; immutable afterwards) and the
 * lazily opened texture files. */
#ifndef PB_SAMPLER_INTERNAL_H
#define PB_SAMPLER_INTERNAL_H

#include "manifest/manifest.h"
#include "paintbake/sampler.h"
#include "core/levels.h"
#include "sampler/tile_cache.h"
#include "texture/texture_budget.h"

#include <pthread.h>
#include <stdbool.h>
#include <stdatomic.h>

/* pb_sampler_file.point_kind: FLOAT4 or HALF4, or'd with WIDE where the
 * file's finest blocks are larger than its tiles. */
enum { PB_POINT_GENERAL = 0, PB_POINT_FLOAT4 = 1, PB_POINT_HALF4 = 2, PB_POINT_WIDE = 4 };

typedef struct pb_sampler_file {
    char *rel_path; /* as in the manifest */
    char *path;     /* directory + rel_path */
    size_t subdiv, variable;
    int32_t k;
    uint32_t quad_count, cols, rows;
    uint64_t bytes;
    pb_texture_size levels[PB_MAX_K + 1]; /* k + 1 per-quad levels, finest first */
    /* Lazily opened: state 0 = not yet, 1 = open (tex, map valid), 2 =
     * failed (open_error).  Written once under the sampler's open_lock,
     * published with release, read with acquire. */
    _Atomic int state;
    pb_texture *tex;
    pb_tile_source source;                 /* tex as the tile cache reads it */
    uint32_t map[PB_TEXTURE_MAX_CHANNELS]; /* manifest channel c -> file channel */
    const uint32_t *point_map;             /* map, or NULL where it is the identity */
    /* Which specialised point lookup reads it (sampler_point.c), chosen
     * once at the open: PB_POINT_FLOAT4 / PB_POINT_HALF4 for a centres
     * file of 4 channels in manifest order on power-of-two tiles, held as
     * float / half, with PB_POINT_WIDE where k > whole_block_j;
     * PB_POINT_GENERAL otherwise.  Set before state 1. */
    int point_kind;
    /* A quad's block of level j <= this (2^j texels from a multiple of
     * 2^j) lies in one tile: the log2 of the tiles' smaller side. */
    uint32_t whole_block_j;
    /* source's slots of each level l <= k, and that level's tiles per row,
     * in the file's record: a point lookup's tile slot is then one
     * dependent load nearer than through source's tables.  Set with
     * source. */
    pb_tile_slot *level_slots[PB_MAX_K + 1];
    uint32_t level_tiles_x[PB_MAX_K + 1];
    /* The error of a failed open, allocated only then: a pb_error is
     * ~1.8 KB, and a per-quad bake has a file per quad. */
    pb_error *open_error;
} pb_sampler_file;

/* The manifest's tables, used as they are. */
typedef pb_manifest_quad pb_sampler_quad_rec;
typedef pb_manifest_subdiv pb_sampler_subdiv;
typedef pb_manifest_variable pb_sampler_variable;

struct pb_sampler {
    char *dir; /* the bake directory */
    /* The directory as opened: the manifest and every texture file are
     * opened relative to it, so a handle reads only the bake it opened. */
    int dir_fd;
    char *manifest_path; /* dir/manifest.json */
    pb_sample_mode mode;
    int perquad;
    size_t variable_count, file_count, subdiv_count;
    pb_sampler_variable *variables;
    pb_sampler_file *files;
    pb_sampler_subdiv *subdivs;
    pb_manifest *manifest; /* owns variables and subdivs */
    pb_texture_open_options texture_options;
    pthread_mutex_t open_lock;
    _Atomic size_t files_open;
    pb_tile_cache *cache;
    pb_texture_budget *budget; /* the files holding descriptors */
    int compact_tiles;         /* options.compact_tiles: < 0 floats, 0 automatic, > 0 compact */
    size_t cache_cap;          /* the tile cache's cap in bytes */
    size_t float_bytes_opened; /* every tile of the files opened so far, as floats (open_lock) */
    uint64_t serial;           /* unique per pb_sampler_open in the process (sampler.c's memo) */
};

#endif
