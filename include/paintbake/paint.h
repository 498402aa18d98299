/* paintbake paint: the shading interface, and its live projection-paint
 * backend.
 *
 * A pb_shader answers one question: the value of paint variable `variable`
 * on every micropolygon of a quad (ptex face) of subdiv `subdiv` diced at
 * rate n (centres or vertices, in pb_subdiv_dice order).  For each point it
 * writes the variable's channels and then its coverage (how much paint
 * landed there, 0..1); where nothing paints, the channels are the variable's
 * default.  A renderer opens a shader once and calls pb_shader_shade_grid()
 * per grid; whether the shader projects paint live (pb_shader_create_live)
 * or reads a bake (the sampler's constructor) is decided only by how it was
 * opened, never by the calls.
 *
 * The live backend implements the projection paint of docs/live-paint.md:
 * for every pose-view pair that paints the variable, the micropolygon's
 * position in that pose is projected into the view, the paint is looked up
 * with a filtered anisotropic mip lookup whose footprint is the projected
 * micropolygon, occluded paint is blocked by a depth map of the pose,
 * feathered off toward silhouettes, weighted by the painter's alpha mask,
 * and all pairs are composited ("blend" or "over").
 *
 * Threads: a pb_shader is immutable once created: any number of threads may
 * shade with it at once, each with its own pb_shader_workspace (a workspace
 * is used by one thread at a time).  The live shader borrows the scene: the
 * scene must outlive it.
 */
#ifndef PAINTBAKE_PAINT_H
#define PAINTBAKE_PAINT_H

#include "paintbake/core.h"
#include "paintbake/scene.h"
#include "paintbake/subdiv.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct pb_shader pb_shader;
typedef struct pb_shader_workspace pb_shader_workspace;

/* Options of the live backend; zero-initialised (or NULL) = defaults. */
typedef struct pb_live_options {
    /* Depth maps are rendered at (view width x s) x (view height x s)
     * pixels; the scene's occlusion.filter counts depth-map pixels.  0 = 2;
     * 1..8. */
    uint32_t depth_supersample;
    /* Threads rendering the depth maps inside pb_shader_create_live (one
     * pose-view pair per task; the maps are identical for any count).
     * 0 = 1. */
    unsigned thread_count;
} pb_live_options;

/* Builds a live shader for every subdiv and variable of `scene` (borrowed;
 * it must outlive the shader): one depth map per pose-view pair that paints
 * at least one variable, rendered from the pose's limit surface.  The
 * scene's paint mip pyramids are used as loaded.  A scene read with
 * PB_SCENE_READ_NO_IMAGES yields a shader that paints nothing (every point
 * gets the default with coverage 0).  Errors: PB_ERR_INVALID_ARGUMENT (bad
 * option), PB_ERR_NO_MEMORY, PB_ERR_LIMIT (a depth map too large). */
PB_API pb_result pb_shader_create_live(const pb_scene *scene, const pb_live_options *options,
                                       pb_shader **out_shader, pb_error *err);

/* Frees a shader of any backend.  Accepts NULL.  Every workspace of the
 * shader must be destroyed first. */
PB_API void pb_shader_destroy(pb_shader *shader);

/* "live" or the baked backend's name. */
PB_API const char *pb_shader_backend_name(const pb_shader *shader);

/* What the shader knows: subdivs (by index, as in the scene), their quad
 * (ptex face) counts, and variables with their channel counts.  Names are
 * borrowed (valid while the shader lives).  Out-of-range indices give NULL
 * / 0. */
PB_API size_t pb_shader_subdiv_count(const pb_shader *shader);
PB_API const char *pb_shader_subdiv_name(const pb_shader *shader, size_t subdiv);
PB_API size_t pb_shader_quad_count(const pb_shader *shader, size_t subdiv);
PB_API size_t pb_shader_variable_count(const pb_shader *shader);
PB_API const char *pb_shader_variable_name(const pb_shader *shader, size_t variable);
PB_API uint32_t pb_shader_variable_channels(const pb_shader *shader, size_t variable);

/* Index of the subdiv / variable called `name`, or PB_ERR_NOT_FOUND with a
 * message naming it. */
PB_API pb_result pb_shader_find_subdiv(const pb_shader *shader, const char *name, size_t *out_index,
                                       pb_error *err);
PB_API pb_result pb_shader_find_variable(const pb_shader *shader, const char *name,
                                         size_t *out_index, pb_error *err);

/* Per-thread scratch for pb_shader_shade_grid.  It grows to the largest
 * grid it has shaded and keeps the last grid's geometry, so shading several
 * variables of the same grid one after another dices and projects it once. */
PB_API pb_result pb_shader_workspace_create(const pb_shader *shader,
                                            pb_shader_workspace **out_workspace, pb_error *err);
PB_API void pb_shader_workspace_destroy(pb_shader_workspace *workspace);

/* Floats pb_shader_shade_grid writes: points * (channels + 1). */
PB_API size_t pb_shader_grid_output_count(const pb_shader *shader, size_t variable, uint32_t rate,
                                          pb_sample_mode mode);

/* Shades the grid of ptex face `ptex` of subdiv `subdiv` at `rate`
 * (1..PB_MAX_DICE_RATE) in `mode` for variable `variable`: point k (in
 * pb_grid_point_uv order, row by row, v outer, u inner) gets out[k*(C+1) +
 * c] = channel c (C = the variable's channels) and out[k*(C+1) + C] = its
 * coverage.  `workspace` must be one of this shader's.  Errors:
 * PB_ERR_INVALID_ARGUMENT (NULL, bad rate, foreign workspace),
 * PB_ERR_NOT_FOUND (subdiv, variable or ptex face out of range, or a ptex
 * face without surface: a hole), PB_ERR_NO_MEMORY (the workspace could not
 * grow); `out` is then unspecified. */
PB_API pb_result pb_shader_shade_grid(const pb_shader *shader, size_t subdiv, uint32_t ptex,
                                      uint32_t rate, pb_sample_mode mode, size_t variable,
                                      pb_shader_workspace *workspace, float *out, pb_error *err);

/* Live backend only: the depth map of pose `pose`, view `view` of subdiv
 * `subdiv` (borrowed, row 0 at the top, view depth per pixel, +INFINITY
 * where no surface is), and its size; NULL when the shader is not live, an
 * index is out of range, or the pair paints nothing (no map was built). */
PB_API const float *pb_shader_live_depth_map(const pb_shader *shader, size_t subdiv, size_t pose,
                                             size_t view, uint32_t *out_width,
                                             uint32_t *out_height);

#ifdef __cplusplus
}
#endif
#endif
