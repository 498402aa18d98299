/* Scenes and image comparisons for the preview renderer's tests.
 *
 * The flat scene: a 4 x 4 quad grid over [-1,1]^2 at z = 0 (normal +z),
 * one pose, one perspective view from (0,0,5) looking straight at it, and a
 * 128 x 128 paint image of smooth ramps and waves (linear colour space, so
 * the loaded paint is the PNG's values / 255).  Seen from its own view the
 * grid covers pixels ~16..112 in x and y, with background all around. */
#ifndef PB_TESTS_RENDER_FIXTURE_H
#define PB_TESTS_RENDER_FIXTURE_H

#include "paint/paint_fixture.h"
#include "test_util.h"

#include <paintbake/render.h>

enum { RF_SIZE = 128 };

/* Features from 10 to 60 paint pixels across, and ramps that tell a flip or
 * a shift of the image apart. */
static double rf_paint(double x, double y, int c, const void *user)
{
    (void)user;
    switch (c) {
    case 0:
        return 0.15 + 0.5 * x / RF_SIZE + 0.2 * sin(x / 6.0);
    case 1:
        return 0.2 + 0.4 * y / RF_SIZE + 0.25 * cos(y / 5.0 + 0.3);
    default:
        return 0.5 + 0.3 * sin((x + 2.0 * y) / 9.0);
    }
}

/* Writes the flat scene into `dir` (grid.obj, paint.png, scene.json with
 * variables Cs (3 channels, default 0.1 0.2 0.3) and m (1 channel, painted
 * with the paint's red)); returns the scene path (pt_write_scene_json). */
static const char *rf_write_flat_scene(const char *dir)
{
    const double zero[3] = {0, 0, 0};
    pt_write_grid_obj(dir, "grid.obj", 4, 1.0, 0.0, zero);
    pt_write_image(dir, "paint.png", RF_SIZE, RF_SIZE, 3, rf_paint, NULL, 1);
    pt_write_image(dir, "m.png", RF_SIZE, RF_SIZE, 1, rf_paint, NULL, 1);
    return pt_write_scene_json(
        dir, "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3, "
             "\"default\": [0.1, 0.2, 0.3]}, {\"name\": \"m\", \"channels\": 1}],\n"
             " \"subdivs\": [{\"name\": \"grid\", \"mesh\": \"grid.obj\", \"poses\": "
             "[{\"name\": \"ref\", \"views\": [\n"
             "  {\"name\": \"front\", \"camera\": {\"eye\": [0,0,5], \"look_at\": [0,0,0], "
             "\"up\": [0,1,0], \"fov_y_deg\": 30}, \"paint\": {\"Cs\": \"paint.png\", "
             "\"m\": \"m.png\"}}]}]}],\n"
             " \"options\": {\"feather\": {\"start_deg\": 60, \"end_deg\": 85}, "
             "\"occlusion\": {\"bias\": 0.002, \"filter\": 3}, \"max_resolution\": 256}}\n");
}

static pb_image *rf_render(const pb_subdiv *geometry, const pb_shader *shader, size_t variable,
                           const pb_render_options *o, pb_render_stats *stats)
{
    pb_image *image = NULL;
    pb_error err;
    if (pb_render_run(geometry, shader, 0, variable, o, &image, stats, &err) != PB_OK) {
        char buf[2048];
        fprintf(stderr, "render: %s\n", pb_error_format(&err, buf, sizeof buf));
        return NULL;
    }
    return image;
}

/* Pixel (i, j) is `margin` or more pixels inside the covered region of `a`
 * (every pixel within that distance covered). */
static int rf_inside(const pb_image *a, uint32_t i, uint32_t j, int margin)
{
    for (int dj = -margin; dj <= margin; dj++)
        for (int di = -margin; di <= margin; di++) {
            long x = (long)i + di, y = (long)j + dj;
            if (x < 0 || y < 0 || x >= (long)a->width || y >= (long)a->height)
                return 0;
            if (a->pixels[((size_t)y * a->width + (size_t)x) * 4 + 3] != 1.0f)
                return 0;
        }
    return 1;
}

/* PSNR (peak 1) and max error of the first 3 channels of RGBA image `a`
 * against `b` (b_channels per pixel; 1 channel is compared with all three)
 * over the pixels `margin` inside a's covered region; *count gets their
 * number. */
static double rf_psnr(const pb_image *a, const float *b, uint32_t b_channels, int margin,
                      double *max_error, size_t *count)
{
    double sum = 0.0, worst = 0.0;
    size_t n = 0;
    for (uint32_t j = 0; j < a->height; j++)
        for (uint32_t i = 0; i < a->width; i++) {
            if (!rf_inside(a, i, j, margin))
                continue;
            size_t p = (size_t)j * a->width + i;
            for (uint32_t c = 0; c < 3; c++) {
                double d = (double)a->pixels[p * 4 + c] -
                           (double)b[p * b_channels + (b_channels == 1 ? 0 : c)];
                sum += d * d;
                worst = fmax(worst, fabs(d));
            }
            n++;
        }
    if (max_error)
        *max_error = worst;
    if (count)
        *count = n;
    double mse = n ? sum / (3.0 * (double)n) : 1.0;
    return mse > 0.0 ? 10.0 * log10(1.0 / mse) : 999.0;
}

static size_t rf_covered(const pb_image *a)
{
    size_t n = 0;
    for (size_t p = 0; p < (size_t)a->width * a->height; p++)
        n += a->pixels[p * 4 + 3] == 1.0f;
    return n;
}

#endif
