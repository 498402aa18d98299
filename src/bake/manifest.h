/* Private to src/bake: writing the bake manifest (OUT/manifest.json,
 * docs/bake-format.md) as a stream (the quad table can be large).  It is
 * read back, for incremental bakes, by the one manifest reader,
 * manifest/manifest.h (leniently: PB_MANIFEST_LENIENT). */
#ifndef PB_BAKE_MANIFEST_H
#define PB_BAKE_MANIFEST_H

#include "bake/bake_internal.h"
#include "manifest/manifest.h"

#include <stdio.h>

/* One texture file of a bake. */
typedef struct pb_bake_file {
    char *path; /* relative to the output directory */
    size_t subdiv, variable;
    uint32_t k, group;
    uint32_t ptex; /* per-quad layout: its quad; UINT32_MAX for an atlas */
    uint32_t quad_count, cols, rows;
    size_t level_count;                        /* the per-quad levels stored: k + 1 */
    pb_texture_size level_sizes[PB_MAX_K + 1]; /* level l holds rate 2^(k-l) */
    uint64_t bytes;
} pb_bake_file;

typedef struct pb_bake_manifest_input {
    const pb_scene *scene;
    const pb_bake_options *options; /* resolved */
    uint64_t settings_hash;
    const pb_bake_file *files;
    size_t file_count;
    const char *const *const *channel_names; /* [variable][channel], C + 1 each */
} pb_bake_manifest_input;

typedef struct pb_bake_manifest_quad {
    uint32_t ptex, face, quad;
    int32_t k; /* -1: a hole */
    uint32_t col, row;
    uint64_t hash;
    size_t *files; /* per variable */
    size_t file_count;
} pb_bake_manifest_quad;

/* Writes `s` as a JSON string (quoted, escaped). */
void pb_bake_json_string(FILE *f, const char *s);

/* The pose-view pairs of a subdiv, as the manifest lists them. */
typedef struct pb_bake_manifest_pairs {
    const uint64_t *hashes;       /* [pair] */
    const uint64_t *image_hashes; /* [pair * V + v], 0 for none */
    const uint64_t *geometry;     /* [pair] */
    const uint32_t *tile_cols, *tile_rows;
    const uint64_t *const *tile_hashes; /* [pair * V + v], NULL for none */
    uint32_t tile_size;
} pb_bake_manifest_pairs;

/* A subdiv's coverage of one variable (bake/coverage.h): the surface area
 * of the quads in the bake, the area of their painted texels, and the
 * ptex ids of the quads without one, ascending. */
typedef struct pb_bake_manifest_coverage {
    double area, painted_area;
    size_t unreached_count;
    uint32_t *unreached;
    /* per quad (quad_count, by ptex), or NULL: its area and painted area
     * (-1: no painted texel), for the next incremental bake */
    size_t quad_count;
    double *quad_area, *quad_painted;
} pb_bake_manifest_coverage;

typedef struct pb_bake_manifest_writer pb_bake_manifest_writer;

pb_result pb_bake_manifest_begin(const char *path, const pb_bake_manifest_input *in,
                                 pb_bake_manifest_writer **out, pb_error *err);
pb_result pb_bake_manifest_subdiv_begin(pb_bake_manifest_writer *w, const pb_scene_subdiv *sd,
                                        size_t quad_count, uint64_t mesh_hash,
                                        const pb_bake_manifest_pairs *pairs, pb_error *err);
pb_result pb_bake_manifest_quad_write(pb_bake_manifest_writer *w, const pb_bake_manifest_quad *q,
                                      pb_error *err);
/* Ends the subdiv's quads; `coverage` (one per variable, or NULL for
 * none) is its "coverage" table. */
pb_result pb_bake_manifest_subdiv_end(pb_bake_manifest_writer *w,
                                      const pb_bake_manifest_coverage *coverage, pb_error *err);
/* Completes, fsyncs and renames the file into place; *out_bytes its size. */
pb_result pb_bake_manifest_finish(pb_bake_manifest_writer *w, uint64_t *out_bytes, pb_error *err);
/* Frees the writer, removing the unfinished file.  Accepts NULL. */
void pb_bake_manifest_abort(pb_bake_manifest_writer *w);

#endif
