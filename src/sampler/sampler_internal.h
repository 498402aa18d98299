/* The sampler's tables (private): what pb_sampler_open builds from a
 * manifest (immutable afterwards) and the lazily opened texture files. */
#ifndef PB_SAMPLER_INTERNAL_H
#define PB_SAMPLER_INTERNAL_H

#include "paintbake/sampler.h"
#include "core/levels.h"
#include "sampler/tile_cache.h"
#include "texture/texture_budget.h"

#include <pthread.h>
#include <stdbool.h>
#include <stdatomic.h>

enum {
    PB_SAMPLER_MANIFEST_VERSION = 1 /* the "paintbake_bake" version this build reads */
};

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
    pb_error open_error;
} pb_sampler_file;

typedef struct pb_sampler_quad_rec {
    uint32_t face, quad;
    int32_t k; /* -1: hole */
    uint32_t col, row;
} pb_sampler_quad_rec;

typedef struct pb_sampler_subdiv {
    char *name;
    size_t face_count, quad_count;
    pb_sampler_quad_rec *quads; /* quad_count, by ptex id */
    uint32_t *quad_files;       /* quad_count * variable_count file indices */
    uint32_t *face_first;       /* face_count: ptex of quad 0 of each face */
    uint32_t *face_quads;       /* face_count: quads of each face */
} pb_sampler_subdiv;

typedef struct pb_sampler_variable {
    char *name;
    uint32_t channels; /* C, 1..4; files hold C + 1 (coverage last) */
    char *channel_names[5];
    float default_value[4];
} pb_sampler_variable;

struct pb_sampler {
    char *dir;           /* the bake directory */
    char *manifest_path; /* dir/manifest.json */
    pb_sample_mode mode;
    int perquad;
    size_t variable_count, file_count, subdiv_count;
    pb_sampler_variable *variables;
    pb_sampler_file *files;
    pb_sampler_subdiv *subdivs;
    pb_texture_open_options texture_options;
    pthread_mutex_t open_lock;
    _Atomic size_t files_open;
    pb_tile_cache *cache;
    pb_texture_budget *budget; /* the files holding descriptors */
    bool compact_tiles;        /* options.compact_tiles */
    uint64_t serial;           /* unique per pb_sampler_open in the process (sampler.c's memo) */
};

/* Parses and validates dir/manifest.json into `s` (private to sampler.c
 * and manifest parsing). */
pb_result pb_sampler_parse_manifest(pb_sampler *s, const char *text, pb_error *err);

#endif
