/* paintbake shader: the shading interface every paint backend implements.
 *
 * A pb_shader answers one question: the value of paint variable `variable`
 * on every micropolygon of a quad (ptex face) of subdiv `subdiv` diced at
 * rate n (centres or vertices, in pb_subdiv_dice order).  For each point it
 * writes the variable's channels and then its coverage (how much paint
 * landed there, 0..1); where nothing paints, the channels are the variable's
 * default.  A renderer opens a shader once and calls pb_shader_shade_grid()
 * per grid; whether the shader projects paint live (pb_shader_create_live,
 * paintbake/paint.h) or reads a bake (pb_sampler_create_shader,
 * paintbake/sampler.h) is decided only by how it was opened, never by the
 * calls, and both report the same errors for the same bad request.
 *
 * Ownership: the constructor's caller owns the shader and destroys it with
 * pb_shader_destroy after every workspace of it; names it returns are
 * borrowed and live as long as the shader.
 *
 * Threads: a pb_shader is immutable once created: any number of threads may
 * shade with it at once, each with its own pb_shader_workspace (a workspace
 * is used by one thread at a time).  What a backend borrows (the live
 * shader's scene, the baked shader's sampler) must outlive the shader.
 */
#ifndef PAINTBAKE_SHADER_H
#define PAINTBAKE_SHADER_H

#include "paintbake/core.h"
#include "paintbake/subdiv.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct pb_shader pb_shader;
typedef struct pb_shader_workspace pb_shader_workspace;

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

/* The index of the subdiv / variable called `name` into *out_index.  The
 * same shape as pb_scene_find_* and pb_sampler_find_*.  Errors:
 * PB_ERR_INVALID_ARGUMENT (NULL shader, name or out_index),
 * PB_ERR_NOT_FOUND "no subdiv named 'x' (the bake has: a, b)" ("the scene has" for
 * a live shader). */
PB_API pb_result pb_shader_find_subdiv(const pb_shader *shader, const char *name, size_t *out_index,
                                       pb_error *err);
PB_API pb_result pb_shader_find_variable(const pb_shader *shader, const char *name,
                                         size_t *out_index, pb_error *err);

/* Per-thread scratch for pb_shader_shade_grid, the caller's until
 * pb_shader_workspace_destroy (before the shader's destruction; accepts
 * NULL), used by one thread at a time.  It grows to the largest grid it has
 * shaded and keeps the last grid's geometry, so shading several variables
 * of the same grid one after another dices and projects it once.  Errors:
 * PB_ERR_INVALID_ARGUMENT (NULL), PB_ERR_NO_MEMORY. */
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

#ifdef __cplusplus
}
#endif
#endif
