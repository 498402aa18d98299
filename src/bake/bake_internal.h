/* Private to src/bake: the input hashes (hash.c) and the per-quad
 * resolution probe (rate.c) that the plan is built from. */
#ifndef PB_BAKE_INTERNAL_H
#define PB_BAKE_INTERNAL_H

#include "paintbake/bake.h"
#include "paintbake/paint.h"

#include "core/levels.h"

#include <stdint.h>

/* ---- hashes (hash.c) ------------------------------------------------------ */

uint64_t pb_bake_hash_u64(uint64_t hash, uint64_t value);
uint64_t pb_bake_hash_double(uint64_t hash, double value);
uint64_t pb_bake_hash_string(uint64_t hash, const char *text);
/* The scene-wide inputs of every quad's values: the evaluation options, the
 * variables, the live shader's options, the sample mode and data type. */
uint64_t pb_bake_hash_settings(const pb_scene *scene, pb_sample_mode sample, pb_texture_data data);
/* What a quad's hash holds of the settings (pb_bake_hash_settings less
 * the variables, which each variable's reuse checks on its own,
 * reuse.c). */
uint64_t pb_bake_hash_quad_settings(const pb_scene *scene, pb_sample_mode sample,
                                    pb_texture_data data);
/* A subdiv's control mesh: topology, tags and positions of the base mesh. */
uint64_t pb_bake_hash_mesh(const pb_subdiv *subdiv);
/* The pixels of one paint image (0 for NULL). */
uint64_t pb_bake_hash_image(const pb_image *image);
/* Per view of the asset (scene->asset_views, docs/scene-format.md,
 * "Assets"): the limit geometry its depth map holds, i.e. of every subdiv
 * in its pose the index, the control mesh and the pose's positions, into
 * (*out)[a], and how many subdivs those are into (*members)[a].  The
 * caller frees both. */
pb_result pb_bake_hash_asset_geometry(const pb_scene *scene, uint64_t **out, size_t **members,
                                      pb_error *err);
/* What the depth map of asset view `asset` is rendered from: its camera
 * and image size, and `asset_geometry` (its pb_bake_hash_asset_geometry). */
uint64_t pb_bake_hash_depth_inputs(const pb_scene *scene, size_t asset, uint64_t asset_geometry);
/* The index of the asset view that view `view` of pose `pose` of subdiv
 * `subdiv` belongs to (SIZE_MAX: none). */
size_t pb_bake_asset_view_of(const pb_scene *scene, size_t subdiv, size_t pose, size_t view);
/* A pose-view pair: the pose's positions, the camera and image size, the
 * hash of every variable's paint image (`image_hashes`, one per variable),
 * and `occluders`: the geometry of the other subdivs its view's depth map
 * holds, which can hide the subdiv (its asset view's
 * pb_bake_hash_asset_geometry when the view holds more than this subdiv,
 * else 0). */
uint64_t pb_bake_hash_pair(const pb_scene_pose *pose, const pb_scene_view *view,
                           size_t variable_count, const uint64_t *image_hashes, uint64_t occluders);
/* What every variable's shading of a pair reads besides its image: the
 * pose's positions, the camera, the image size and the occluders (as
 * above): the part of a pair that a quad's hash holds. */
uint64_t pb_bake_hash_pair_view(const pb_scene_pose *pose, const pb_scene_view *view,
                                uint64_t occluders);
/* What a pair's shading reads besides its paint pixels: the pose's
 * positions, the camera, the image size, the occluders (as above), and per
 * variable whether it has an image, of which size, channels and mask flag
 * (pb_bake_hash_pair less the pixels). */
uint64_t pb_bake_hash_pair_geometry(const pb_scene_pose *pose, const pb_scene_view *view,
                                    size_t variable_count, uint64_t occluders);
/* A quad's hash: the settings, the mesh, its K, its ptex id and the hash
 * of the pairs that see it.  The bake records it with the quad settings
 * and the pairs' view hashes (pb_bake_hash_quad_settings,
 * pb_bake_hash_pair_view); earlier builds recorded it with the whole
 * settings hash and pair hashes (pb_bake_probe_quad's out_seen_hash). */
uint64_t pb_bake_hash_quad(uint64_t settings_hash, uint64_t mesh_hash, uint32_t k, uint32_t ptex,
                           uint64_t seen_hash);
/* One hash per tile x tile block of `image`, row-major, into `out`
 * (ceil(width / tile) * ceil(height / tile) values). */
void pb_bake_hash_tiles(const pb_image *image, uint32_t tile, uint64_t *out);
/* 16 lower-case hex digits + NUL (read back by src/manifest). */
void pb_bake_hash_hex(uint64_t hash, char out[17]);

/* ---- resolution probe (rate.c) ------------------------------------------- */

typedef struct pb_bake_probe {
    uint32_t rate;
    size_t count;
    double *P, *dPdu, *dPdv, *N;
} pb_bake_probe;

/* Where the probe grid of a quad lands in one pair's image, for the
 * footprint of what its shading reads (footprint.c): the box of the
 * projections of every probe point in front of the camera, whether some
 * point is behind it, and the largest footprint there at rate 1: the
 * major and (anisotropy-clamped) minor axes of the mip lookup's ellipse,
 * and `tangent` = max(|J dP/du|, |J dP/dv|). */
typedef struct pb_bake_landing {
    float x0, y0, x1, y1;
    float major, minor, tangent;
    uint8_t in_front, behind, seen;
} pb_bake_landing;

pb_result pb_bake_probe_init(pb_bake_probe *probe, uint32_t rate, pb_error *err);
void pb_bake_probe_free(pb_bake_probe *probe);

/* The extent of pb_bake_quad_extent(), and which pose-view pairs "see" the
 * quad (conservatively: the bounding box of the projections of the probe
 * points in front of the camera and not facing away by more than ~100
 * degrees overlaps the image).  `pair_hashes` (NULL to skip) holds one hash per
 * pair in pose-major order; *out_seen_hash combines the hashes of the pairs
 * that see the quad, *out_seen_count counts them.  `out_landings` (NULL to
 * skip): one per pair, zeroed for the pairs that paint nothing. */
pb_result pb_bake_probe_quad(const pb_scene *scene, size_t subdiv_index, uint32_t ptex,
                             pb_bake_probe *probe, pb_dice_workspace *workspace,
                             const uint64_t *pair_hashes, double *out_extent,
                             uint64_t *out_seen_hash, uint32_t *out_seen_count,
                             pb_bake_landing *out_landings, pb_error *err);

#endif
