/* Live-paint test helpers: the scene builders (tests/scene_fixture.h)
 * plus a live shader, one shaded grid and the standard options block. */
#ifndef PB_TESTS_PAINT_FIXTURE_H
#define PB_TESTS_PAINT_FIXTURE_H

#include "scene_fixture.h"

#include <paintbake/paint.h>

/* Writes `json` as DIR/scene.json and reads it (NULL on failure). */
static inline pb_scene *pt_read_scene(const char *dir, const char *json)
{
    return pt_read_scene_file(pt_write_scene_json(dir, json));
}

static inline pb_shader *pt_live(const pb_scene *scene)
{
    pb_shader *shader = NULL;
    pb_error err;
    if (!scene)
        return NULL;
    if (pb_shader_create_live(scene, NULL, &shader, &err) != PB_OK) {
        char buf[2048];
        fprintf(stderr, "shader: %s\n", pb_error_format(&err, buf, sizeof buf));
        return NULL;
    }
    return shader;
}

/* Shades one grid into a new array (points * (channels + 1)). */
static inline float *pt_shade(const pb_shader *shader, pb_shader_workspace *ws, uint32_t ptex,
                              uint32_t rate, pb_sample_mode mode, size_t var)
{
    size_t n = pb_shader_grid_output_count(shader, var, rate, mode);
    float *out = calloc(n ? n : 1, sizeof(float));
    pb_error err;
    if (pb_shader_shade_grid(shader, 0, ptex, rate, mode, var, ws, out, &err) != PB_OK) {
        char buf[2048];
        fprintf(stderr, "shade: %s\n", pb_error_format(&err, buf, sizeof buf));
        free(out);
        return NULL;
    }
    return out;
}

/* The standard options block: feather 30..70 degrees, given bias/filter,
 * composite mode. */
static inline const char *pt_options(const char *composite)
{
    static char buf[256];
    snprintf(buf, sizeof buf,
             "\"options\": {\"feather\": {\"start_deg\": 30, \"end_deg\": 70}, "
             "\"occlusion\": {\"bias\": 0.002, \"filter\": 3}, \"composite\": \"%s\"}",
             composite);
    return buf;
}

#endif
