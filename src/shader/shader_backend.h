/* The backend side of pb_shader (private): a small vtable, so the live
 * projection-paint evaluator (live.c) and the baked sampler are two
 * implementations behind the same public calls of paintbake/shader.h.
 *
 * shader.c owns the common part: the names and channel counts it reports,
 * argument checking (indices, rate, workspace ownership), and the
 * workspace wrapper.  A backend only shades valid requests.
 */
#ifndef PB_SHADER_SHADER_BACKEND_H
#define PB_SHADER_SHADER_BACKEND_H

#include "paintbake/shader.h"

typedef struct pb_shader_backend {
    const char *name; /* "live", "baked" */
    /* Frees the backend's state (impl).  Called once, by pb_shader_destroy. */
    void (*destroy)(void *impl);
    /* Per-thread scratch; may set *out to NULL when none is needed. */
    pb_result (*workspace_create)(const void *impl, void **out_workspace, pb_error *err);
    void (*workspace_destroy)(void *workspace);
    /* Shades one grid.  Arguments are already checked: subdiv, variable in
     * range, ptex < quad count, rate in 1..PB_MAX_DICE_RATE, out not NULL.
     * The backend checks that the face has a surface (PB_ERR_NOT_FOUND). */
    pb_result (*shade_grid)(const void *impl, size_t subdiv, uint32_t ptex, uint32_t rate,
                            pb_sample_mode mode, size_t variable, void *workspace, float *out,
                            pb_error *err);
} pb_shader_backend;

/* What the common layer reports (all copied by pb_shader_create_backend). */
typedef struct pb_shader_info {
    size_t subdiv_count;
    const char *const *subdiv_names; /* subdiv_count */
    const size_t *quad_counts;       /* subdiv_count */
    size_t variable_count;
    const char *const *variable_names; /* variable_count */
    const uint32_t *variable_channels; /* variable_count, each 1..4 */
} pb_shader_info;

/* Wraps backend state `impl` into a shader.  On failure impl is destroyed
 * with backend->destroy, so the caller never has to. */
pb_result pb_shader_create_backend(const pb_shader_backend *backend, void *impl,
                                   const pb_shader_info *info, pb_shader **out_shader,
                                   pb_error *err);

/* The backend state of a shader if it is of backend `backend`, else NULL. */
const void *pb_shader_backend_impl(const pb_shader *shader, const pb_shader_backend *backend);

#endif
