/* pb_shader: the polymorphic shading interface (paintbake/shader.h).
 *
 * A shader is a backend vtable plus the facts every backend shares (subdiv
 * and variable names, quad counts, channel counts).  Requests are checked
 * here once, so backends shade only valid ones, and a renderer gets the same
 * errors from live and baked paint.  A workspace remembers its shader, so
 * handing one shader's workspace to another is caught instead of corrupting
 * memory.
 */
#include "shader/shader_backend.h"

#include "core/checked.h"
#include "core/find_name.h"
#include "core/names.h"

#include <stdlib.h>
#include <string.h>

struct pb_shader {
    const pb_shader_backend *backend;
    void *impl;
    size_t subdiv_count;
    char **subdiv_names;
    size_t *quad_counts;
    size_t variable_count;
    char **variable_names;
    uint32_t *variable_channels;
};

struct pb_shader_workspace {
    const pb_shader *shader;
    void *impl;
};

static char *copy_string(const char *s)
{
    size_t n = strlen(s ? s : "") + 1;
    char *copy = malloc(n);
    if (copy)
        memcpy(copy, s ? s : "", n);
    return copy;
}

static void free_strings(char **strings, size_t count)
{
    if (!strings)
        return;
    for (size_t i = 0; i < count; i++)
        free(strings[i]);
    free(strings);
}

void pb_shader_destroy(pb_shader *shader)
{
    if (!shader)
        return;
    if (shader->backend && shader->backend->destroy)
        shader->backend->destroy(shader->impl);
    free_strings(shader->subdiv_names, shader->subdiv_count);
    free_strings(shader->variable_names, shader->variable_count);
    free(shader->quad_counts);
    free(shader->variable_channels);
    free(shader);
}

pb_result pb_shader_create_backend(const pb_shader_backend *backend, void *impl,
                                   const pb_shader_info *info, pb_shader **out_shader,
                                   pb_error *err)
{
    *out_shader = NULL;
    pb_shader *s = calloc(1, sizeof *s);
    if (!s) {
        backend->destroy(impl);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "shader: out of memory");
    }
    s->backend = backend;
    s->impl = impl;
    s->subdiv_count = info->subdiv_count;
    s->variable_count = info->variable_count;
    s->subdiv_names = pb_calloc_array(info->subdiv_count, sizeof(char *));
    s->quad_counts = pb_calloc_array(info->subdiv_count, sizeof(size_t));
    s->variable_names = pb_calloc_array(info->variable_count, sizeof(char *));
    s->variable_channels = pb_calloc_array(info->variable_count, sizeof(uint32_t));
    int ok = s->subdiv_names && s->quad_counts && s->variable_names && s->variable_channels;
    for (size_t i = 0; ok && i < info->subdiv_count; i++) {
        s->subdiv_names[i] = copy_string(info->subdiv_names[i]);
        s->quad_counts[i] = info->quad_counts[i];
        ok = s->subdiv_names[i] != NULL;
    }
    for (size_t i = 0; ok && i < info->variable_count; i++) {
        s->variable_names[i] = copy_string(info->variable_names[i]);
        s->variable_channels[i] = info->variable_channels[i];
        ok = s->variable_names[i] != NULL;
    }
    if (!ok) {
        pb_shader_destroy(s);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "shader: out of memory");
    }
    *out_shader = s;
    return PB_OK;
}

const void *pb_shader_backend_impl(const pb_shader *shader, const pb_shader_backend *backend)
{
    return shader && shader->backend == backend ? shader->impl : NULL;
}

const char *pb_shader_backend_name(const pb_shader *shader)
{
    return shader ? shader->backend->name : NULL;
}

size_t pb_shader_subdiv_count(const pb_shader *shader)
{
    return shader ? shader->subdiv_count : 0;
}

const char *pb_shader_subdiv_name(const pb_shader *shader, size_t subdiv)
{
    return shader && subdiv < shader->subdiv_count ? shader->subdiv_names[subdiv] : NULL;
}

size_t pb_shader_quad_count(const pb_shader *shader, size_t subdiv)
{
    return shader && subdiv < shader->subdiv_count ? shader->quad_counts[subdiv] : 0;
}

size_t pb_shader_variable_count(const pb_shader *shader)
{
    return shader ? shader->variable_count : 0;
}

const char *pb_shader_variable_name(const pb_shader *shader, size_t variable)
{
    return shader && variable < shader->variable_count ? shader->variable_names[variable] : NULL;
}

uint32_t pb_shader_variable_channels(const pb_shader *shader, size_t variable)
{
    return shader && variable < shader->variable_count ? shader->variable_channels[variable] : 0;
}

/* What a user calls the shader's names: a baked shader's are the bake's,
 * a live one's the scene's. */
static const char *names_owner(const pb_shader *shader)
{
    return strcmp(shader->backend->name, "baked") == 0 ? "bake" : "scene";
}

pb_result pb_shader_find_subdiv(const pb_shader *shader, const char *name, size_t *out_index,
                                pb_error *err)
{
    if (!shader)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_shader_find_subdiv: NULL argument");
    return pb_find_name("pb_shader_find_subdiv", shader->subdiv_names, shader->subdiv_count,
                        sizeof *shader->subdiv_names, 0, "subdiv", names_owner(shader), NULL, name,
                        out_index, err);
}

pb_result pb_shader_find_variable(const pb_shader *shader, const char *name, size_t *out_index,
                                  pb_error *err)
{
    if (!shader)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_shader_find_variable: NULL argument");
    return pb_find_name("pb_shader_find_variable", shader->variable_names, shader->variable_count,
                        sizeof *shader->variable_names, 0, "variable", names_owner(shader), NULL,
                        name, out_index, err);
}

pb_result pb_shader_workspace_create(const pb_shader *shader, pb_shader_workspace **out_workspace,
                                     pb_error *err)
{
    if (!out_workspace)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "shader: NULL argument");
    *out_workspace = NULL;
    if (!shader)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "shader: NULL shader");
    pb_shader_workspace *ws = calloc(1, sizeof *ws);
    if (!ws)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "shader: out of memory");
    ws->shader = shader;
    if (shader->backend->workspace_create) {
        pb_result r = shader->backend->workspace_create(shader->impl, &ws->impl, err);
        if (r != PB_OK) {
            free(ws);
            return r;
        }
    }
    *out_workspace = ws;
    return PB_OK;
}

void pb_shader_workspace_destroy(pb_shader_workspace *workspace)
{
    if (!workspace)
        return;
    if (workspace->impl && workspace->shader->backend->workspace_destroy)
        workspace->shader->backend->workspace_destroy(workspace->impl);
    free(workspace);
}

size_t pb_shader_grid_output_count(const pb_shader *shader, size_t variable, uint32_t rate,
                                   pb_sample_mode mode)
{
    if (!shader || variable >= shader->variable_count || rate < 1 || rate > PB_MAX_DICE_RATE)
        return 0;
    return pb_grid_point_count(rate, mode) * (shader->variable_channels[variable] + 1);
}

pb_result pb_shader_shade_grid(const pb_shader *shader, size_t subdiv, uint32_t ptex, uint32_t rate,
                               pb_sample_mode mode, size_t variable, pb_shader_workspace *workspace,
                               float *out, pb_error *err)
{
    if (!shader || !workspace || !out)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "shade_grid: NULL argument");
    if (workspace->shader != shader)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "shade_grid: the workspace belongs to another shader");
    if (rate < 1 || rate > PB_MAX_DICE_RATE)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "shade_grid: rate %u is out of range 1..%u", rate,
                            (unsigned)PB_MAX_DICE_RATE);
    if (mode != PB_SAMPLE_CENTERS && mode != PB_SAMPLE_VERTICES)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "shade_grid: bad sample mode");
    if (subdiv >= shader->subdiv_count)
        return pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0, "shade_grid: no subdiv %zu (%zu)",
                            subdiv, shader->subdiv_count);
    if (variable >= shader->variable_count)
        return pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0, "shade_grid: no variable %zu (%zu)",
                            variable, shader->variable_count);
    if (ptex >= shader->quad_counts[subdiv])
        return pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0,
                            "shade_grid: subdiv '%s' has no ptex face %u (%zu %s)",
                            shader->subdiv_names[subdiv], ptex, shader->quad_counts[subdiv],
                            pb_plural(shader->quad_counts[subdiv], "face", "faces"));
    return shader->backend->shade_grid(shader->impl, subdiv, ptex, rate, mode, variable,
                                       workspace->impl, out, err);
}
