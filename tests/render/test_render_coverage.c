/* `paintbake render --coverage` (pb_render_options.show_coverage): on a
 * plane whose one view paints the half x > 0, the render from straight in
 * front is magenta at known points of the half x < 0 and the paint at
 * known points of the other half, with the live paint and with the bake,
 * and through the command; without it the unpainted half is the default. */
#define _GNU_SOURCE
#include "paint/paint_fixture.h"
#include "test_util.h"

#include <paintbake/bake.h>
#include <paintbake/render.h>
#include <paintbake/sampler.h>
#include <sys/wait.h>

#define HALF_VIEW (5.0 * 0.26794919243112270) /* 5 tan 15 degrees */

static const float grey[3] = {0.5f, 0.5f, 0.5f};

/* The 4 x 4 plane of [-1,1]^2 at z = 0, painted grey by one view from
 * (HALF_VIEW, 0, 5) that sees x in [0, 2 HALF_VIEW]; Cs defaults to
 * (0.1, 0.2, 0.3). */
static pb_scene *half_scene(const char *dir)
{
    const double zero[3] = {0, 0, 0};
    pt_write_grid_obj(dir, "plane.obj", 4, 1.0, 0.0, zero);
    pt_write_image(dir, "paint.exr", 128, 128, 3, pt_const_fn, grey, 0);
    char json[2048];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3, "
             "\"default\": [0.1, 0.2, 0.3]}], \"subdivs\": [{\"name\": \"plane\", \"mesh\": "
             "\"plane.obj\", \"poses\": [{\"name\": \"ref\", \"views\": [{\"name\": \"right\", "
             "\"camera\": {\"eye\": [%.17g,0,5], \"look_at\": [%.17g,0,0], \"up\": [0,1,0], "
             "\"fov_y_deg\": 30}, \"paint\": {\"Cs\": \"paint.exr\"}}]}]}], \"options\": "
             "{\"max_resolution\": 32}}",
             HALF_VIEW, HALF_VIEW);
    return pt_read_scene(dir, json);
}

/* Straight in front, from (0, 0, 5): world x maps to pixel 64 + 64 x / H. */
static pb_render_options front(int show_coverage)
{
    pb_render_options o;
    memset(&o, 0, sizeof o);
    const double eye[3] = {0, 0, 5}, at[3] = {0, 0, 0}, up[3] = {0, 1, 0};
    PB_CHECK(pb_camera_look_at(eye, at, up, PB_PROJECTION_PERSPECTIVE, 30.0, &o.camera, NULL) ==
             PB_OK);
    o.width = o.height = 128;
    o.lighting = PB_RENDER_UNLIT;
    o.thread_count = 2;
    o.show_coverage = show_coverage;
    return o;
}

static pb_image *render(const pb_subdiv *geometry, const pb_shader *shader,
                        const pb_render_options *o)
{
    pb_image *image = NULL;
    pb_error err;
    if (pb_render_run(geometry, shader, 0, 0, o, &image, NULL, &err) != PB_OK) {
        char buf[2048];
        fprintf(stderr, "render: %s\n", pb_error_format(&err, buf, sizeof buf));
        return NULL;
    }
    return image;
}

static const float *pixel_at(const pb_image *img, double x, double y)
{
    const uint32_t i = (uint32_t)(64.0 + 64.0 * x / HALF_VIEW);
    const uint32_t j = (uint32_t)(64.0 - 64.0 * y / HALF_VIEW);
    return img->pixels + ((size_t)j * img->width + i) * img->channels;
}

/* Magenta at x = -0.9, -0.5, -0.1 and the paint at 0.1, 0.5, 0.9 (y = 0,
 * +-0.6), or the default where unpainted when !show. */
static void check_image(const pb_image *img, int show)
{
    static const double xs[6] = {-0.9, -0.5, -0.1, 0.1, 0.5, 0.9}, ys[3] = {0.0, 0.6, -0.6};
    for (int a = 0; a < 6; a++)
        for (int b = 0; b < 3; b++) {
            const float *p = pixel_at(img, xs[a], ys[b]);
            const int painted = xs[a] > 0.0;
            const float want[3] = {painted ? grey[0]
                                   : show  ? 1.0f
                                           : 0.1f,
                                   painted ? grey[1]
                                   : show  ? 0.0f
                                           : 0.2f,
                                   painted ? grey[2]
                                   : show  ? 1.0f
                                           : 0.3f};
            int ok = p[3] == 1.0f;
            for (int c = 0; c < 3; c++)
                ok &= fabs(p[c] - want[c]) <= 2e-3;
            if (!ok)
                fprintf(stderr, "at (%g, %g): %g %g %g %g, expected %g %g %g\n", xs[a], ys[b], p[0],
                        p[1], p[2], p[3], want[0], want[1], want[2]);
            PB_CHECK(ok);
        }
}

PB_TEST(live_unpainted_is_magenta)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = half_scene(dir);
    pb_shader *live = pt_live(scene);
    PB_CHECK(live != NULL);
    if (!live)
        return;
    for (int show = 0; show <= 1; show++) {
        pb_render_options o = front(show);
        pb_image *img = render(scene->subdivs[0].subdiv, live, &o);
        PB_CHECK(img != NULL);
        if (img)
            check_image(img, show);
        pb_image_destroy(img);
    }
    pb_shader_destroy(live);
    pb_scene_destroy(scene);
}

PB_TEST(baked_unpainted_is_magenta)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = half_scene(dir);
    char out[512];
    pt_path(out, sizeof out, dir, "out");
    pb_bake_options bo;
    memset(&bo, 0, sizeof bo);
    bo.data = PB_TEXTURE_FLOAT;
    pb_error err;
    PB_CHECK(scene && pb_bake_run(scene, &bo, out, NULL, NULL, NULL, &err) == PB_OK);
    pb_sampler *s = NULL;
    pb_shader *baked = NULL;
    PB_CHECK(pb_sampler_open(out, NULL, &s, &err) == PB_OK &&
             pb_sampler_create_shader(s, &baked, &err) == PB_OK);
    if (baked) {
        pb_render_options o = front(1);
        pb_image *img = render(scene->subdivs[0].subdiv, baked, &o);
        PB_CHECK(img != NULL);
        if (img)
            check_image(img, 1);
        pb_image_destroy(img);
    }
    pb_shader_destroy(baked);
    pb_sampler_close(s);
    pb_scene_destroy(scene);
}

PB_TEST(command_draws_coverage)
{
    const char *dir = pt_temp_dir();
    pb_scene_destroy(half_scene(dir));
    char cmd[2048];
    snprintf(cmd, sizeof cmd,
             "cd '%s' && '%s' render scene.json --subdiv plane --var Cs --live --camera "
             "0,0,5,0,0,0,0,1,0,30 --width 128 --height 128 --unlit --coverage -o cov.exr "
             ">out.txt 2>err.txt",
             dir, PB_CLI_PATH);
    int st = system(cmd);
    PB_CHECK(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    char path[600];
    pt_path(path, sizeof path, dir, "cov.exr");
    pb_image *img = NULL;
    PB_CHECK(pb_image_read(path, NULL, &img, NULL) == PB_OK);
    if (img) {
        /* half floats: the paint's 0.5 and magenta's 0 and 1 are exact */
        const float *p = pixel_at(img, -0.5, 0.0), *q = pixel_at(img, 0.5, 0.0);
        PB_CHECK(p[0] == 1.0f && p[1] == 0.0f && p[2] == 1.0f);
        PB_CHECK(fabs(q[0] - 0.5) <= 2e-3 && q[0] == q[1] && q[1] == q[2]);
    }
    pb_image_destroy(img);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
