/* The sampler as a pb_shader backend ("baked"): pb_shader_shade_grid on a
 * shader from pb_sampler_create_shader is pb_sampler_grid, so a renderer
 * switches between live and baked paint only by how it opens the shader.
 * The backend needs no per-thread scratch (lookups write straight into the
 * caller's grid), so its workspaces are empty.  The shader borrows the
 * sampler. */
#include "sampler/sampler_internal.h"

#include "shader/shader_backend.h"

#include <stdlib.h>

static void baked_destroy(void *impl)
{
    (void)impl; /* borrowed: the caller closes the sampler */
}

static pb_result baked_shade_grid(const void *impl, size_t subdiv, uint32_t ptex, uint32_t rate,
                                  pb_sample_mode mode, size_t variable, void *workspace, float *out,
                                  pb_error *err)
{
    (void)workspace;
    /* The sampler is internally synchronised; the shader interface passes it
     * as const only because a live shader is immutable. */
    return pb_sampler_grid((pb_sampler *)impl, subdiv, ptex, rate, mode, variable, out, err);
}

static const pb_shader_backend baked_backend = {
    "baked", baked_destroy, NULL, NULL, baked_shade_grid,
};

pb_result pb_sampler_create_shader(pb_sampler *s, pb_shader **out_shader, pb_error *err)
{
    if (!out_shader)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "sampler_create_shader: NULL output");
    *out_shader = NULL;
    if (!s)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "sampler_create_shader: NULL sampler");
    const char **subdiv_names = calloc(s->subdiv_count, sizeof *subdiv_names);
    size_t *quad_counts = calloc(s->subdiv_count, sizeof *quad_counts);
    const char **variable_names = calloc(s->variable_count, sizeof *variable_names);
    uint32_t *channels = calloc(s->variable_count, sizeof *channels);
    pb_result r = PB_OK;
    if (!subdiv_names || !quad_counts || !variable_names || !channels) {
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    } else {
        for (size_t i = 0; i < s->subdiv_count; i++) {
            subdiv_names[i] = s->subdivs[i].name;
            quad_counts[i] = s->subdivs[i].quad_count;
        }
        for (size_t v = 0; v < s->variable_count; v++) {
            variable_names[v] = s->variables[v].name;
            channels[v] = s->variables[v].channels;
        }
        pb_shader_info info = {s->subdiv_count,   subdiv_names,   quad_counts,
                               s->variable_count, variable_names, channels};
        r = pb_shader_create_backend(&baked_backend, s, &info, out_shader, err);
    }
    free(subdiv_names);
    free(quad_counts);
    free(variable_names);
    free(channels);
    return r;
}
