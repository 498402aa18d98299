/* Live projection paint: each case builds a tiny scene (OBJ +
 * analytic EXR/PNG paint + JSON) in a temporary directory and checks the
 * shaded values against analytic expectations: the paint function at the
 * projected point, feather weights from the smoothstep formula at known
 * angles, composited values worked out by hand, the sRGB curve. */
#include "paint_fixture.h"
#include "test_util.h"

#include "paint/live_internal.h" /* the culling test hooks */

#include <pthread.h>

static const double zero3[3] = {0, 0, 0};

/* ---- analytic paint ---------------------------------------------------- */

/* A smooth function of pixel coordinates (period 50 px in x, 70 px in y). */
static double smooth_fn(double x, double y, int c, const void *user)
{
    (void)c;
    (void)user;
    return 0.5 + 0.2 * sin(2 * PT_PI * x / 50.0) * cos(2 * PT_PI * y / 70.0) + 0.1 * x / 256.0;
}

/* Vertical stripes 2 px wide: 0 0 1 1 0 0 1 1 ... */
static double stripes_fn(double x, double y, int c, const void *user)
{
    (void)y;
    (void)c;
    (void)user;
    return ((int)floor(x) / 2) % 2 ? 1.0 : 0.0;
}

/* The frontal scene: a 4x4 grid over [-1,1]^2, one perspective view from
 * (0,0,5), fov 30, 256 x 256, painting one 1-channel linear variable "m". */
static pb_scene *frontal_scene(const char *dir, pt_image_fn fn, const char *extra_view_json)
{
    pt_write_grid_obj(dir, "grid.obj", 4, 1.0, 0.0, zero3);
    pt_write_image(dir, "front.exr", 256, 256, 1, fn, NULL, 0);
    char json[4096];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1, \"default\": "
             "[0.25]}],\n"
             " \"subdivs\": [{\"name\": \"grid\", \"mesh\": \"grid.obj\", \"poses\": [{\"name\": "
             "\"ref\", \"views\": [\n"
             "  {\"name\": \"front\", \"camera\": {\"eye\": [0,0,5], \"look_at\": [0,0,0], \"up\": "
             "[0,1,0], \"fov_y_deg\": 30},\n"
             "   \"paint\": {\"m\": \"front.exr\"}}%s]}]}],\n %s}\n",
             extra_view_json ? extra_view_json : "", pt_options("blend"));
    return pt_read_scene(dir, json);
}

/* Checks that every point of every face at `rate` equals fn at the
 * projection of the point's limit position, within tol, with coverage 1. */
static void check_frontal(const pb_scene *scene, const pb_shader *shader, uint32_t rate,
                          pb_sample_mode mode, pt_image_fn fn, double tol)
{
    const pb_subdiv *surface = scene->subdivs[0].poses[0].subdiv;
    const pb_scene_view *view = &scene->subdivs[0].poses[0].views[0];
    pb_shader_workspace *ws = NULL;
    pb_dice_workspace *dws = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    PB_CHECK(pb_dice_workspace_create(&dws, NULL) == PB_OK);
    size_t count = pb_grid_point_count(rate, mode);
    double *P = calloc(count * 3, sizeof(double));
    double worst = 0.0, worst_cov = 0.0;
    for (uint32_t ptex = 0; ptex < pb_subdiv_quad_count(surface); ptex++) {
        float *out = pt_shade(shader, ws, ptex, rate, mode, 0);
        PB_CHECK(out != NULL);
        if (!out)
            break;
        pb_grid grid = {P, NULL, NULL, NULL};
        PB_CHECK(pb_subdiv_dice(surface, ptex, rate, mode, dws, &grid, NULL) == PB_OK);
        for (size_t k = 0; k < count; k++) {
            double x, y;
            PB_CHECK(pb_camera_project(&view->camera, view->width, view->height, P + 3 * k, &x, &y,
                                       NULL));
            double e = fabs(out[2 * k] - fn(x, y, 0, NULL));
            worst = e > worst ? e : worst;
            double ec = fabs(out[2 * k + 1] - 1.0);
            worst_cov = ec > worst_cov ? ec : worst_cov;
        }
        free(out);
    }
    fprintf(stderr, "rate %u %s: largest error %.3g, coverage error %.3g\n", rate,
            mode == PB_SAMPLE_CENTERS ? "centers" : "vertices", worst, worst_cov);
    PB_CHECK(worst <= tol);
    PB_CHECK(worst_cov <= 1e-6);
    free(P);
    pb_dice_workspace_destroy(dws);
    pb_shader_workspace_destroy(ws);
}

PB_TEST(flat_frontal_analytic_centers)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = frontal_scene(dir, smooth_fn, NULL);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (shader) {
        /* mp footprint ~1.5 px: bilinear + filter error of a 50-px sinusoid */
        check_frontal(scene, shader, 32, PB_SAMPLE_CENTERS, smooth_fn, 4e-3);
        /* ~6 px footprint: trilinear filtering between the 4- and 8-texel
         * levels attenuates the 50-px sinusoid (amplitude 0.2) by up to ~20% */
        check_frontal(scene, shader, 8, PB_SAMPLE_CENTERS, smooth_fn, 4e-2);
    }
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

PB_TEST(flat_frontal_analytic_vertices)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = frontal_scene(dir, smooth_fn, NULL);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (shader) {
        check_frontal(scene, shader, 32, PB_SAMPLE_VERTICES, smooth_fn, 4e-3);
        /* 301^2 points: more than one chunk, evaluated in pieces */
        check_frontal(scene, shader, 300, PB_SAMPLE_VERTICES, smooth_fn, 2e-3);
    }
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* Paint of a pose is projected from the micropolygon's position in THAT
 * pose: the subdiv's mesh is the grid at the origin, pose "moved" has the
 * same grid shifted by (3, 0.5, -1) and a view aimed at it; pose "ref" has a
 * view that paints a constant but is blocked by nothing and sees the grid at
 * the origin.  Blend weights are 1 and 1, so the result is the average of
 * the constant and the function at the projection of the MOVED position. */
PB_TEST(each_pose_projects_its_own_positions)
{
    const char *dir = pt_temp_dir();
    const double shift[3] = {3, 0.5, -1};
    pt_write_grid_obj(dir, "grid.obj", 4, 1.0, 0.0, zero3);
    pt_write_grid_obj(dir, "moved.obj", 4, 1.0, 0.0, shift);
    pt_write_image(dir, "moved.exr", 256, 256, 1, smooth_fn, NULL, 0);
    float k = 0.2f;
    pt_write_image(dir, "ref.exr", 256, 256, 1, pt_const_fn, &k, 0);
    char json[4096];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1}],\n"
             " \"subdivs\": [{\"name\": \"g\", \"mesh\": \"grid.obj\", \"poses\": [\n"
             "  {\"name\": \"ref\", \"views\": [{\"name\": \"a\", \"camera\": {\"eye\": "
             "[0,0,5], \"look_at\": [0,0,0], \"fov_y_deg\": 30}, \"paint\": {\"m\": "
             "\"ref.exr\"}}]},\n"
             "  {\"name\": \"moved\", \"mesh\": \"moved.obj\", \"views\": [{\"name\": \"b\", "
             "\"camera\": {\"eye\": [3,0.5,4], \"look_at\": [3,0.5,-1], \"fov_y_deg\": 30}, "
             "\"paint\": {\"m\": \"moved.exr\"}}]}]}],\n %s}\n",
             pt_options("blend"));
    pb_scene *scene = pt_read_scene(dir, json);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (!shader)
        return;
    const pb_subdiv *moved = scene->subdivs[0].poses[1].subdiv;
    const pb_scene_view *view = &scene->subdivs[0].poses[1].views[0];
    pb_shader_workspace *ws = NULL;
    pb_dice_workspace *dws = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    PB_CHECK(pb_dice_workspace_create(&dws, NULL) == PB_OK);
    double P[32 * 32 * 3], worst = 0;
    for (uint32_t ptex = 0; ptex < 16; ptex++) {
        float *out = pt_shade(shader, ws, ptex, 32, PB_SAMPLE_CENTERS, 0);
        pb_grid grid = {P, NULL, NULL, NULL};
        PB_CHECK(pb_subdiv_dice(moved, ptex, 32, PB_SAMPLE_CENTERS, dws, &grid, NULL) == PB_OK);
        for (size_t i = 0; out && i < 32 * 32; i++) {
            double x, y;
            PB_CHECK(pb_camera_project(&view->camera, view->width, view->height, P + 3 * i, &x, &y,
                                       NULL));
            double want = 0.5 * (smooth_fn(x, y, 0, NULL) + (double)k);
            double e = fabs(out[2 * i] - want);
            worst = e > worst ? e : worst;
            PB_CHECK_NEAR(out[2 * i + 1], 1.0, 1e-6);
        }
        free(out);
    }
    fprintf(stderr, "largest error %.3g\n", worst);
    PB_CHECK(worst < 2.5e-3);
    PB_CHECK(pb_shader_live_depth_map(shader, 0, 1, 0, NULL, NULL) != NULL);
    pb_dice_workspace_destroy(dws);
    pb_shader_workspace_destroy(ws);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* Coarse rates must come out filtered: 2-px stripes seen through a ~47-px
 * (rate 1) or ~24-px (rate 2) micropolygon average to about 0.5, where a
 * point sample would give 0 or 1. */
PB_TEST(coarse_rate_is_filtered)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = frontal_scene(dir, stripes_fn, NULL);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (!shader)
        return;
    pb_shader_workspace *ws = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    for (uint32_t rate = 1; rate <= 2; rate++)
        for (uint32_t ptex = 0; ptex < 16; ptex++) {
            float *out = pt_shade(shader, ws, ptex, rate, PB_SAMPLE_CENTERS, 0);
            PB_CHECK(out != NULL);
            for (size_t k = 0; out && k < (size_t)rate * rate; k++)
                PB_CHECK_NEAR(out[2 * k], 0.5, 0.1);
            free(out);
        }
    pb_shader_workspace_destroy(ws);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* The depth map of the frontal grid: the plane z=0 seen from z=5 has view
 * depth 5 at every covered pixel; 2x supersampled. */
PB_TEST(depth_map_of_flat_grid)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = frontal_scene(dir, smooth_fn, NULL);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (!shader)
        return;
    uint32_t w = 0, h = 0;
    const float *depth = pb_shader_live_depth_map(shader, 0, 0, 0, &w, &h);
    PB_CHECK(depth != NULL);
    PB_CHECK(w == 512 && h == 512);
    /* the grid spans +-1 at depth 5: +-1/(5 tan 15deg) of the half height */
    double half_px = 256.0 / (5.0 * tan(15.0 * PT_PI / 180.0));
    size_t inside = 0, outside = 0;
    for (uint32_t j = 0; depth && j < h; j++)
        for (uint32_t i = 0; i < w; i++) {
            double dx = fabs(i + 0.5 - 256.0), dy = fabs(j + 0.5 - 256.0);
            float d = depth[(size_t)j * w + i];
            if (dx < half_px - 1 && dy < half_px - 1) {
                PB_CHECK_NEAR(d, 5.0, 1e-5);
                inside++;
            } else if (dx > half_px + 1 || dy > half_px + 1) {
                PB_CHECK(isinf(d));
                outside++;
            }
        }
    PB_CHECK(inside > 100000 && outside > 10000);
    /* at supersample 1 the map has the view's size, and paint is unchanged
     * where nothing is occluded */
    pb_live_options opt = {0};
    opt.depth_supersample = 1;
    pb_shader *one = NULL;
    PB_CHECK(pb_shader_create_live(scene, &opt, &one, NULL) == PB_OK);
    PB_CHECK(pb_shader_live_depth_map(one, 0, 0, 0, &w, &h) != NULL && w == 256 && h == 256);
    if (one)
        check_frontal(scene, one, 16, PB_SAMPLE_CENTERS, smooth_fn, 1e-2);
    pb_shader_destroy(one);
    opt.depth_supersample = 9;
    pb_error err;
    PB_CHECK(pb_shader_create_live(scene, &opt, &one, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(one == NULL);
    PB_CHECK(pb_shader_live_depth_map(shader, 0, 0, 1, &w, &h) == NULL); /* no view 1 */
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* ---- occlusion --------------------------------------------------------- */

PB_TEST(hidden_quad_gets_no_paint)
{
    const char *dir = pt_temp_dir();
    /* face 0: front quad at z=1; face 1: the same square at z=0, hidden
     * behind it; face 2: a quad at z=0 beside them, visible. */
    pt_write_text(dir, "quads.obj",
                  "v -0.5 -0.5 1\nv 0.5 -0.5 1\nv 0.5 0.5 1\nv -0.5 0.5 1\n"
                  "v -0.5 -0.5 0\nv 0.5 -0.5 0\nv 0.5 0.5 0\nv -0.5 0.5 0\n"
                  "v 0.8 -0.25 0\nv 1.3 -0.25 0\nv 1.3 0.25 0\nv 0.8 0.25 0\n"
                  "f 1 2 3 4\nf 5 6 7 8\nf 9 10 11 12\n");
    float one = 1.0f;
    pt_write_image(dir, "one.exr", 128, 128, 1, pt_const_fn, &one, 0);
    char json[4096];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1, \"default\": "
             "[0]}],\n \"subdivs\": [{\"name\": \"q\", \"mesh\": \"quads.obj\", \"poses\": "
             "[{\"name\": \"ref\", \"views\": [\n"
             "  {\"name\": \"front\", \"camera\": {\"eye\": [0,0,5], \"look_at\": [0,0,0], "
             "\"fov_y_deg\": 40}, \"paint\": {\"m\": \"one.exr\"}}]}]}],\n %s}\n",
             pt_options("blend"));
    pb_scene *scene = pt_read_scene(dir, json);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (!shader)
        return;
    pb_shader_workspace *ws = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    const double want[3] = {1.0, 0.0, 1.0};
    for (uint32_t ptex = 0; ptex < 3; ptex++) {
        float *out = pt_shade(shader, ws, ptex, 8, PB_SAMPLE_CENTERS, 0);
        PB_CHECK(out != NULL);
        for (size_t k = 0; out && k < 64; k++) {
            PB_CHECK_NEAR(out[2 * k + 1], want[ptex], 1e-6); /* coverage */
            PB_CHECK_NEAR(out[2 * k], want[ptex], 1e-6);     /* paint 1 or default 0 */
        }
        free(out);
    }
    pb_shader_workspace_destroy(ws);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* ---- feathering ---------------------------------------------------------- */

static double expected_feather(double angle, double start, double end)
{
    if (angle <= start)
        return 1.0;
    if (angle >= end)
        return 0.0;
    double t = (angle - start) / (end - start);
    return 1.0 - t * t * (3.0 - 2.0 * t);
}

/* A grid tilted by a known angle under an orthographic camera (so the angle
 * is the same at every point): coverage = the feather weight. */
PB_TEST(feather_weights_at_known_angles)
{
    const double tilts[] = {0, 29.999, 40, 50, 60, 69.999, 75, 80};
    const double want[] = {1.0, 1.0, 0.84375, 0.5, 0.15625, 0.0, 0.0, 0.0};
    for (size_t t = 0; t < sizeof tilts / sizeof tilts[0]; t++) {
        const char *dir = pt_temp_dir();
        pt_write_grid_obj(dir, "tilt.obj", 2, 1.0, tilts[t], zero3);
        float one = 1.0f;
        pt_write_image(dir, "one.exr", 64, 64, 1, pt_const_fn, &one, 0);
        char json[4096];
        snprintf(json, sizeof json,
                 "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1}],\n"
                 " \"subdivs\": [{\"name\": \"t\", \"mesh\": \"tilt.obj\", \"poses\": "
                 "[{\"name\": \"ref\", \"views\": [\n"
                 "  {\"name\": \"front\", \"camera\": {\"projection\": \"orthographic\", "
                 "\"eye\": [0,0,5], \"look_at\": [0,0,0], \"ortho_height\": 3},\n"
                 "   \"paint\": {\"m\": \"one.exr\"}}]}]}],\n %s}\n",
                 pt_options("blend"));
        pb_scene *scene = pt_read_scene(dir, json);
        pb_shader *shader = pt_live(scene);
        PB_CHECK(shader != NULL);
        if (!shader)
            continue;
        PB_CHECK_NEAR(want[t], expected_feather(tilts[t], 30, 70), 1e-3);
        pb_shader_workspace *ws = NULL;
        PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
        for (uint32_t ptex = 0; ptex < 4; ptex++) {
            float *out = pt_shade(shader, ws, ptex, 4, PB_SAMPLE_CENTERS, 0);
            PB_CHECK(out != NULL);
            for (size_t k = 0; out && k < 16; k++)
                PB_CHECK_NEAR(out[2 * k + 1], expected_feather(tilts[t], 30, 70), 1e-5);
            free(out);
        }
        pb_shader_workspace_destroy(ws);
        pb_shader_destroy(shader);
        pb_scene_destroy(scene);
    }
}

/* A closed convex surface (the shared catmark cube) seen from an oblique
 * camera: no self-occlusion "acne" where the surface faces the camera (coverage
 * is the feather weight wherever the surface faces the camera) and nothing on the far
 * side.  This is what the receiver-plane PCF and the bias are for. */
PB_TEST(convex_surface_has_no_self_occlusion)
{
    const char *dir = pt_temp_dir();
    float one = 1.0f;
    pt_write_image(dir, "one.exr", 256, 256, 1, pt_const_fn, &one, 0);
    char json[4096];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1}],\n"
             " \"subdivs\": [{\"name\": \"cube\", \"mesh\": \"%s/catmark_cube.obj\", "
             "\"poses\": [{\"name\": \"ref\", \"views\": [\n"
             "  {\"name\": \"oblique\", \"camera\": {\"eye\": [2,1.5,6], \"look_at\": [0,0,0], "
             "\"fov_y_deg\": 30}, \"paint\": {\"m\": \"one.exr\"}}]}]}],\n %s}\n",
             PB_TEST_MESHES, pt_options("blend"));
    pb_scene *scene = pt_read_scene(dir, json);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (!shader)
        return;
    const pb_subdiv *surface = scene->subdivs[0].poses[0].subdiv;
    const pb_camera *cam = &scene->subdivs[0].poses[0].views[0].camera;
    pb_shader_workspace *ws = NULL;
    pb_dice_workspace *dws = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    PB_CHECK(pb_dice_workspace_create(&dws, NULL) == PB_OK);
    enum { R = 16 };
    double P[R * R * 3], N[R * R * 3];
    size_t front = 0, back = 0;
    for (uint32_t ptex = 0; ptex < pb_subdiv_quad_count(surface); ptex++) {
        float *out = pt_shade(shader, ws, ptex, R, PB_SAMPLE_CENTERS, 0);
        pb_grid grid = {P, NULL, NULL, N};
        PB_CHECK(pb_subdiv_dice(surface, ptex, R, PB_SAMPLE_CENTERS, dws, &grid, NULL) == PB_OK);
        for (size_t k = 0; out && k < R * R; k++) {
            double d[3];
            pb_camera_direction_to_eye(cam, P + 3 * k, d);
            double c = N[3 * k] * d[0] + N[3 * k + 1] * d[1] + N[3 * k + 2] * d[2];
            if (c > 0.0) {
                /* visibility 1: coverage is the feather weight alone */
                double want = expected_feather(acos(c) * 180 / PT_PI, 30, 70);
                PB_CHECK_NEAR(out[2 * k + 1], want, 1e-4);
                front += want > 0.0;
            } else if (c < -0.02) {
                PB_CHECK(out[2 * k + 1] == 0.0f);
                back++;
            }
        }
        free(out);
    }
    fprintf(stderr, "%zu front-facing, %zu back-facing points\n", front, back);
    PB_CHECK(front > 300 && back > 300);
    pb_dice_workspace_destroy(dws);
    pb_shader_workspace_destroy(ws);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

PB_TEST(back_facing_gets_none)
{
    const char *dir = pt_temp_dir();
    pt_write_grid_obj(dir, "grid.obj", 2, 1.0, 0.0, zero3);
    float one = 1.0f;
    pt_write_image(dir, "one.exr", 64, 64, 1, pt_const_fn, &one, 0);
    char json[4096];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1, \"default\": "
             "[0.3]}],\n \"subdivs\": [{\"name\": \"g\", \"mesh\": \"grid.obj\", \"poses\": "
             "[{\"name\": \"ref\", \"views\": [\n"
             "  {\"name\": \"behind\", \"camera\": {\"eye\": [0,0,-5], \"look_at\": [0,0,0], "
             "\"fov_y_deg\": 40}, \"paint\": {\"m\": \"one.exr\"}}]}]}],\n %s}\n",
             pt_options("blend"));
    pb_scene *scene = pt_read_scene(dir, json);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (!shader)
        return;
    pb_shader_workspace *ws = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    for (uint32_t ptex = 0; ptex < 4; ptex++) {
        float *out = pt_shade(shader, ws, ptex, 4, PB_SAMPLE_VERTICES, 0);
        PB_CHECK(out != NULL);
        for (size_t k = 0; out && k < 25; k++) {
            PB_CHECK(out[2 * k + 1] == 0.0f);
            PB_CHECK_NEAR(out[2 * k], 0.3, 1e-7);
        }
        free(out);
    }
    pb_shader_workspace_destroy(ws);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* A narrow camera sees only the middle of the grid: points projecting
 * outside the image get no paint, points inside get all of it. */
PB_TEST(outside_image_gets_none)
{
    const char *dir = pt_temp_dir();
    pt_write_grid_obj(dir, "grid.obj", 4, 1.0, 0.0, zero3);
    float one = 1.0f;
    pt_write_image(dir, "one.exr", 64, 64, 1, pt_const_fn, &one, 0);
    char json[4096];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1}],\n"
             " \"subdivs\": [{\"name\": \"g\", \"mesh\": \"grid.obj\", \"poses\": "
             "[{\"name\": \"ref\", \"views\": [\n"
             "  {\"name\": \"narrow\", \"camera\": {\"eye\": [0,0,5], \"look_at\": [0,0,0], "
             "\"fov_y_deg\": 10}, \"paint\": {\"m\": \"one.exr\"}}]}]}],\n %s}\n",
             pt_options("blend"));
    pb_scene *scene = pt_read_scene(dir, json);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (!shader)
        return;
    const pb_subdiv *surface = scene->subdivs[0].poses[0].subdiv;
    pb_shader_workspace *ws = NULL;
    pb_dice_workspace *dws = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    PB_CHECK(pb_dice_workspace_create(&dws, NULL) == PB_OK);
    double half = 5.0 * tan(5.0 * PT_PI / 180.0); /* the image's half extent at z=0 */
    size_t in = 0, out_count = 0;
    double P[64 * 3];
    for (uint32_t ptex = 0; ptex < 16; ptex++) {
        float *out = pt_shade(shader, ws, ptex, 8, PB_SAMPLE_CENTERS, 0);
        pb_grid grid = {P, NULL, NULL, NULL};
        PB_CHECK(pb_subdiv_dice(surface, ptex, 8, PB_SAMPLE_CENTERS, dws, &grid, NULL) == PB_OK);
        for (size_t k = 0; out && k < 64; k++) {
            double m = fmax(fabs(P[3 * k]), fabs(P[3 * k + 1]));
            if (m < half * 0.97) {
                PB_CHECK_NEAR(out[2 * k + 1], 1.0, 1e-6);
                in++;
            } else if (m > half * 1.03) {
                PB_CHECK(out[2 * k + 1] == 0.0f);
                out_count++;
            }
        }
        free(out);
    }
    PB_CHECK(in > 50 && out_count > 500);
    pb_dice_workspace_destroy(dws);
    pb_shader_workspace_destroy(ws);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* ---- compositing ----------------------------------------------------------- */

/* Views of a flat grid (3x3 quads over [-1,1]^2) with orthographic cameras:
 * "front" from +z (feather 1), "side" from 50 degrees off the normal
 * (feather 0.5), "front2"/"front3" frontal again.  Every view paints a
 * constant (value, alpha) or (value). */
typedef struct pt_view_spec {
    const char *name;
    double angle_deg;   /* camera direction, about the y axis */
    float value, alpha; /* alpha < 0: no alpha channel */
} pt_view_spec;

static pb_scene *composite_scene(const char *dir, const pt_view_spec *views, size_t count,
                                 const char *composite, double default_value)
{
    pt_write_grid_obj(dir, "grid.obj", 3, 1.0, 0.0, zero3);
    char list[4096] = "";
    for (size_t i = 0; i < count; i++) {
        char file[64];
        snprintf(file, sizeof file, "%s.exr", views[i].name);
        float px[2] = {views[i].value, views[i].alpha};
        pt_write_image(dir, file, 64, 64, views[i].alpha < 0 ? 1 : 2, pt_const_fn, px, 0);
        double a = views[i].angle_deg * PT_PI / 180.0;
        char one[512];
        snprintf(one, sizeof one,
                 "%s  {\"name\": \"%s\", \"camera\": {\"projection\": \"orthographic\", \"eye\": "
                 "[%.17g, 0, %.17g], \"look_at\": [0,0,0], \"ortho_height\": 3}, \"paint\": "
                 "{\"m\": \"%s\"}}\n",
                 i ? "," : "", views[i].name, 5 * sin(a), 5 * cos(a), file);
        strncat(list, one, sizeof list - strlen(list) - 1);
    }
    char json[8192];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1, \"default\": "
             "[%.17g]}],\n \"subdivs\": [{\"name\": \"g\", \"mesh\": \"grid.obj\", \"poses\": "
             "[{\"name\": \"ref\", \"views\": [\n%s]}]}],\n %s}\n",
             default_value, list, pt_options(composite));
    return pt_read_scene(dir, json);
}

/* Every centre of every face of the composite scene equals (value, cov). */
static void check_uniform(pb_scene *scene, double value, double coverage, double tol)
{
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (!shader)
        return;
    pb_shader_workspace *ws = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    for (uint32_t ptex = 0; ptex < 9; ptex++) {
        float *out = pt_shade(shader, ws, ptex, 4, PB_SAMPLE_CENTERS, 0);
        PB_CHECK(out != NULL);
        for (size_t k = 0; out && k < 16; k++) {
            PB_CHECK_NEAR(out[2 * k], value, tol);
            PB_CHECK_NEAR(out[2 * k + 1], coverage, tol);
        }
        free(out);
    }
    pb_shader_workspace_destroy(ws);
    pb_shader_destroy(shader);
}

PB_TEST(two_views_blend_by_weight)
{
    /* w_front = alpha 0.6, w_side = feather(50 deg) = 0.5 */
    const pt_view_spec views[] = {{"front", 0, 0.2f, 0.6f}, {"side", 50, 0.8f, -1}};
    pb_scene *scene = composite_scene(pt_temp_dir(), views, 2, "blend", 0.1);
    double wa = 0.6f, wb = 0.5, ca = 0.2f, cb = 0.8f;
    double cov = 1 - (1 - wa) * (1 - wb);
    double paint = (wa * ca + wb * cb) / (wa + wb);
    check_uniform(scene, paint * cov + 0.1 * (1 - cov), cov, 1e-5);
    pb_scene_destroy(scene);
}

PB_TEST(over_in_file_order)
{
    const pt_view_spec ab[] = {{"front", 0, 0.2f, 0.6f}, {"side", 50, 0.8f, -1}};
    const pt_view_spec ba[] = {{"side", 50, 0.8f, -1}, {"front", 0, 0.2f, 0.6f}};
    double wa = 0.6f, wb = 0.5, ca = 0.2f, cb = 0.8f, d = 0.1;
    double cov = 1 - (1 - wa) * (1 - wb);
    /* each view laid over the result so far, starting from the default */
    double v_ab = (d * (1 - wa) + ca * wa) * (1 - wb) + cb * wb;
    double v_ba = (d * (1 - wb) + cb * wb) * (1 - wa) + ca * wa;
    PB_CHECK(fabs(v_ab - v_ba) > 0.1); /* the order matters in this setup */
    pb_scene *scene = composite_scene(pt_temp_dir(), ab, 2, "over", d);
    check_uniform(scene, v_ab, cov, 1e-5);
    pb_scene_destroy(scene);
    scene = composite_scene(pt_temp_dir(), ba, 2, "over", d);
    check_uniform(scene, v_ba, cov, 1e-5);
    pb_scene_destroy(scene);
}

PB_TEST(coverage_is_one_minus_product)
{
    const pt_view_spec views[] = {
        {"a", 0, 1.0f, 0.5f}, {"b", 0, 0.0f, 0.25f}, {"c", 0, 0.5f, 0.2f}};
    pb_scene *scene = composite_scene(pt_temp_dir(), views, 3, "blend", 0.0);
    double cov = 1 - 0.5 * 0.75 * 0.8; /* 0.7 */
    double paint = (0.5 * 1.0 + 0.25 * 0.0 + 0.2f * 0.5) / (0.5 + 0.25 + (double)0.2f);
    check_uniform(scene, paint * cov, cov, 1e-5);
    pb_scene_destroy(scene);
}

/* An alpha mask that is 0 on the left half of the image and 1 on the
 * right: paint only on the right (away from the mask's edge). */
static double half_mask_fn(double x, double y, int c, const void *user)
{
    (void)y;
    (void)user;
    return c == 0 ? 0.9 : (x < 32.0 ? 0.0 : 1.0);
}

PB_TEST(alpha_mask_scales_weight)
{
    const char *dir = pt_temp_dir();
    pt_write_grid_obj(dir, "grid.obj", 4, 1.0, 0.0, zero3);
    pt_write_image(dir, "masked.exr", 64, 64, 2, half_mask_fn, NULL, 0);
    char json[4096];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1, \"default\": "
             "[0.1]}],\n \"subdivs\": [{\"name\": \"g\", \"mesh\": \"grid.obj\", \"poses\": "
             "[{\"name\": \"ref\", \"views\": [\n"
             "  {\"name\": \"front\", \"camera\": {\"projection\": \"orthographic\", \"eye\": "
             "[0,0,5], \"look_at\": [0,0,0], \"ortho_height\": 3}, \"paint\": {\"m\": "
             "\"masked.exr\"}}]}]}],\n %s}\n",
             pt_options("blend"));
    pb_scene *scene = pt_read_scene(dir, json);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (!shader)
        return;
    const pb_subdiv *surface = scene->subdivs[0].poses[0].subdiv;
    pb_shader_workspace *ws = NULL;
    pb_dice_workspace *dws = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    PB_CHECK(pb_dice_workspace_create(&dws, NULL) == PB_OK);
    double P[64 * 3];
    size_t left = 0, right = 0;
    for (uint32_t ptex = 0; ptex < 16; ptex++) {
        float *out = pt_shade(shader, ws, ptex, 8, PB_SAMPLE_CENTERS, 0);
        pb_grid grid = {P, NULL, NULL, NULL};
        PB_CHECK(pb_subdiv_dice(surface, ptex, 8, PB_SAMPLE_CENTERS, dws, &grid, NULL) == PB_OK);
        for (size_t k = 0; out && k < 64; k++) {
            double px = P[3 * k] / 3.0 * 64.0; /* pixels from the image centre */
            if (px < -2.0) {
                PB_CHECK_NEAR(out[2 * k + 1], 0.0, 1e-6);
                PB_CHECK_NEAR(out[2 * k], 0.1, 1e-6);
                left++;
            } else if (px > 2.0) {
                PB_CHECK_NEAR(out[2 * k + 1], 1.0, 1e-6);
                PB_CHECK_NEAR(out[2 * k], 0.9, 1e-6);
                right++;
            } else {
                PB_CHECK(out[2 * k + 1] >= 0.0f && out[2 * k + 1] <= 1.0f);
            }
        }
        free(out);
    }
    PB_CHECK(left > 400 && right > 400);
    pb_dice_workspace_destroy(dws);
    pb_shader_workspace_destroy(ws);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

static double srgb_decode(double v)
{
    return v <= 0.04045 ? v / 12.92 : pow((v + 0.055) / 1.055, 2.4);
}

PB_TEST(srgb_linearised_end_to_end)
{
    const char *dir = pt_temp_dir();
    pt_write_grid_obj(dir, "grid.obj", 2, 1.0, 0.0, zero3);
    const float codes[3] = {128.0f / 255, 64.0f / 255, 200.0f / 255};
    pt_write_image(dir, "cs.png", 64, 64, 3, pt_const_fn, codes, 1);
    char json[4096];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3, "
             "\"default\": [0,0,0], \"colorspace\": \"srgb\"}],\n \"subdivs\": [{\"name\": \"g\", "
             "\"mesh\": \"grid.obj\", \"poses\": [{\"name\": \"ref\", \"views\": [\n"
             "  {\"name\": \"front\", \"camera\": {\"eye\": [0,0,5], \"look_at\": [0,0,0], "
             "\"fov_y_deg\": 40}, \"paint\": {\"Cs\": \"cs.png\"}}]}]}],\n %s}\n",
             pt_options("blend"));
    pb_scene *scene = pt_read_scene(dir, json);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (!shader)
        return;
    pb_shader_workspace *ws = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    const int code[3] = {128, 64, 200};
    for (uint32_t ptex = 0; ptex < 4; ptex++) {
        float *out = pt_shade(shader, ws, ptex, 4, PB_SAMPLE_CENTERS, 0);
        PB_CHECK(out != NULL);
        for (size_t k = 0; out && k < 16; k++) {
            for (int c = 0; c < 3; c++)
                PB_CHECK_NEAR(out[4 * k + c], srgb_decode(code[c] / 255.0), 1e-5);
            PB_CHECK_NEAR(out[4 * k + 3], 1.0, 1e-6);
        }
        free(out);
    }
    pb_shader_workspace_destroy(ws);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* A variable a view does not paint keeps its default with coverage 0, and
 * shading two variables of the same grid in turn (which reuses the grid's
 * projection) gives the same values as a fresh workspace. */
PB_TEST(unpainted_variable_and_reuse)
{
    const char *dir = pt_temp_dir();
    pt_write_grid_obj(dir, "grid.obj", 2, 1.0, 0.0, zero3);
    pt_write_image(dir, "front.exr", 256, 256, 1, smooth_fn, NULL, 0);
    float k[1] = {0.75f};
    pt_write_image(dir, "k.exr", 256, 256, 1, pt_const_fn, k, 0);
    char json[4096];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1}, {\"name\": "
             "\"k\", \"channels\": 1}, {\"name\": \"unused\", \"channels\": 2, \"default\": "
             "[0.5, 0.25]}],\n \"subdivs\": [{\"name\": \"g\", \"mesh\": \"grid.obj\", \"poses\": "
             "[{\"name\": \"ref\", \"views\": [\n"
             "  {\"name\": \"front\", \"camera\": {\"eye\": [0,0,5], \"look_at\": [0,0,0], "
             "\"fov_y_deg\": 30}, \"paint\": {\"m\": \"front.exr\", \"k\": \"k.exr\"}}]}]}],\n "
             "%s}\n",
             pt_options("blend"));
    pb_scene *scene = pt_read_scene(dir, json);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (!shader)
        return;
    pb_shader_workspace *ws = NULL, *fresh = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    float *u = pt_shade(shader, ws, 1, 8, PB_SAMPLE_CENTERS, 2);
    for (size_t i = 0; u && i < 64; i++) {
        PB_CHECK(u[3 * i] == 0.5f && u[3 * i + 1] == 0.25f && u[3 * i + 2] == 0.0f);
    }
    float *m1 = pt_shade(shader, ws, 1, 8, PB_SAMPLE_CENTERS, 0);
    float *k1 = pt_shade(shader, ws, 1, 8, PB_SAMPLE_CENTERS, 1);
    float *m2 = pt_shade(shader, ws, 1, 8, PB_SAMPLE_CENTERS, 0);
    PB_CHECK(pb_shader_workspace_create(shader, &fresh, NULL) == PB_OK);
    float *k2 = pt_shade(shader, fresh, 1, 8, PB_SAMPLE_CENTERS, 1);
    PB_CHECK(m1 && k1 && m2 && k2);
    if (m1 && k1 && m2 && k2) {
        PB_CHECK(memcmp(m1, m2, 128 * sizeof(float)) == 0);
        PB_CHECK(memcmp(k1, k2, 128 * sizeof(float)) == 0);
        for (size_t i = 0; i < 64; i++)
            PB_CHECK_NEAR(k1[2 * i], 0.75, 1e-6);
    }
    free(u);
    free(m1);
    free(k1);
    free(m2);
    free(k2);
    pb_shader_workspace_destroy(fresh);
    pb_shader_workspace_destroy(ws);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* ---- threads ----------------------------------------------------------- */

typedef struct thread_arg {
    const pb_shader *shader;
    uint32_t first, step, faces, rate;
    float *out; /* faces * grid floats */
    size_t grid_floats;
    int failed;
} thread_arg;

static void *shade_faces(void *p)
{
    thread_arg *a = p;
    pb_shader_workspace *ws = NULL;
    if (pb_shader_workspace_create(a->shader, &ws, NULL) != PB_OK) {
        a->failed = 1;
        return NULL;
    }
    for (uint32_t f = a->first; f < a->faces; f += a->step)
        for (size_t var = 0; var < 1; var++)
            if (pb_shader_shade_grid(a->shader, 0, f, a->rate, PB_SAMPLE_CENTERS, var, ws,
                                     a->out + f * a->grid_floats, NULL) != PB_OK)
                a->failed = 1;
    pb_shader_workspace_destroy(ws);
    return NULL;
}

PB_TEST(threads_equal_single_thread)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = frontal_scene(dir, smooth_fn, NULL);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (!shader)
        return;
    const uint32_t faces = 16, rate = 13;
    size_t gf = pb_shader_grid_output_count(shader, 0, rate, PB_SAMPLE_CENTERS);
    float *one = calloc(faces * gf, sizeof(float)), *two = calloc(faces * gf, sizeof(float));
    thread_arg single = {shader, 0, 1, faces, rate, one, gf, 0};
    shade_faces(&single);
    thread_arg a = {shader, 0, 2, faces, rate, two, gf, 0},
               b = {shader, 1, 2, faces, rate, two, gf, 0};
    pthread_t ta, tb;
    pthread_create(&ta, NULL, shade_faces, &a);
    pthread_create(&tb, NULL, shade_faces, &b);
    pthread_join(ta, NULL);
    pthread_join(tb, NULL);
    PB_CHECK(!single.failed && !a.failed && !b.failed);
    PB_CHECK(memcmp(one, two, faces * gf * sizeof(float)) == 0);
    /* and the depth maps do not depend on how many threads built them */
    pb_live_options opt = {0};
    opt.thread_count = 2;
    pb_shader *shader2 = NULL;
    PB_CHECK(pb_shader_create_live(scene, &opt, &shader2, NULL) == PB_OK);
    uint32_t w1, h1, w2, h2;
    const float *d1 = pb_shader_live_depth_map(shader, 0, 0, 0, &w1, &h1);
    const float *d2 = pb_shader_live_depth_map(shader2, 0, 0, 0, &w2, &h2);
    PB_CHECK(d1 && d2 && w1 == w2 && h1 == h2);
    if (d1 && d2)
        PB_CHECK(memcmp(d1, d2, (size_t)w1 * h1 * sizeof(float)) == 0);
    pb_shader_destroy(shader2);
    free(one);
    free(two);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* ---- errors -------------------------------------------------------------- */

/* Per-quad culling of pose-view pairs: a torus painted by views all round
 * it (so each quad faces some and turns away from others), one close up
 * (most quads off its image), one looking away and one with a near clip
 * beyond the torus, and two orthographic ones (one framing the torus, one
 * seeing a part of it).  Every quad, in both sample modes, both composite
 * modes, must shade to the same bits with culling on and off, and culling
 * must really drop pairs. */
static void check_culling(const char *composite)
{
    const char *dir = pt_temp_dir();
    pt_write_image(dir, "s.exr", 128, 128, 1, smooth_fn, NULL, 0);
    char views[4096];
    size_t n = 0;
    static const double eyes[6][3] = {{4, 0.5, 0},  {-4, 0.3, 0.2}, {0, 4, 0.1},
                                      {0.2, -4, 0}, {0.3, 0, 4},    {0, 0.4, -4}};
    for (int v = 0; v < 6; v++)
        n += (size_t)snprintf(views + n, sizeof views - n,
                              "%s{\"name\": \"v%d\", \"camera\": {\"eye\": [%g,%g,%g], "
                              "\"look_at\": [0,0,0], \"up\": [0,0.3,1], \"fov_y_deg\": 40}, "
                              "\"paint\": {\"m\": \"s.exr\"}}\n",
                              v ? "," : "", v, eyes[v][0], eyes[v][1], eyes[v][2]);
    n += (size_t)snprintf(
        views + n, sizeof views - n,
        ",{\"name\": \"close\", \"camera\": {\"eye\": [1.6,0.3,1.6], "
        "\"look_at\": [1,0,1], \"fov_y_deg\": 25}, \"paint\": {\"m\": \"s.exr\"}}\n"
        ",{\"name\": \"away\", \"camera\": {\"eye\": [0,0,3], "
        "\"look_at\": [0,0,6], \"fov_y_deg\": 40}, \"paint\": {\"m\": \"s.exr\"}}\n"
        ",{\"name\": \"clipped\", \"camera\": {\"eye\": [0,1,5], "
        "\"look_at\": [0,0,0], \"fov_y_deg\": 40}, "
        "\"paint\": {\"m\": \"s.exr\"}}\n"
        ",{\"name\": \"ortho\", \"camera\": {\"projection\": \"orthographic\", "
        "\"eye\": [3,2,3], \"look_at\": [0,0,0], \"ortho_height\": 3}, "
        "\"paint\": {\"m\": \"s.exr\"}}\n"
        ",{\"name\": \"ortho_side\", \"camera\": {\"projection\": \"orthographic\", "
        "\"eye\": [0.8,0,5], \"look_at\": [0.8,0,0], \"ortho_height\": 1}, "
        "\"paint\": {\"m\": \"s.exr\"}}\n");
    char json[8192];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1}],\n"
             " \"subdivs\": [{\"name\": \"torus\", \"mesh\": \"%s/catmark_torus.obj\", "
             "\"poses\": [{\"name\": \"ref\", \"views\": [\n%s]}]}],\n %s}\n",
             PB_TEST_MESHES, views, pt_options(composite));
    pb_scene *scene = pt_read_scene(dir, json);
    PB_CHECK(scene && scene->subdivs[0].poses[0].view_count == 11);
    if (scene) /* the scene format has no lens yet: clip beyond the torus by hand */
        scene->subdivs[0].poses[0].views[8].camera.lens.near_clip = 9.0;
    pb_shader *culled = pt_live(scene), *full = pt_live(scene);
    PB_CHECK(culled && full);
    if (!culled || !full) {
        pb_shader_destroy(culled);
        pb_shader_destroy(full);
        pb_scene_destroy(scene);
        return;
    }
    pb_shader_live_set_culling(culled, 1);
    pb_shader_live_set_culling(full, 0);
    pb_shader_workspace *wc = NULL, *wf = NULL;
    PB_CHECK(pb_shader_workspace_create(culled, &wc, NULL) == PB_OK);
    PB_CHECK(pb_shader_workspace_create(full, &wf, NULL) == PB_OK);
    const pb_subdiv *surface = scene->subdivs[0].poses[0].subdiv;
    size_t grids = 0, differ = 0, painted = 0;
    for (int mode = 0; mode < 2; mode++) {
        pb_sample_mode m = mode ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
        for (uint32_t ptex = 0; ptex < pb_subdiv_quad_count(surface); ptex++) {
            uint32_t rate = 1u + ptex % 9;
            size_t count = pb_shader_grid_output_count(culled, 0, rate, m);
            float *a = pt_shade(culled, wc, ptex, rate, m, 0);
            float *b = pt_shade(full, wf, ptex, rate, m, 0);
            PB_CHECK(a && b);
            if (a && b) {
                differ += memcmp(a, b, count * sizeof(float)) != 0;
                for (size_t k = 1; k < count; k += 2)
                    painted += a[k] > 0.0f;
            }
            grids++;
            free(a);
            free(b);
        }
    }
    size_t dropped = pb_shader_live_culled_count(culled);
    fprintf(stderr, "%s: %zu grids, %zu differ, %zu points painted, %zu of %zu pairs culled\n",
            composite, grids, differ, painted, dropped, grids * 11);
    PB_CHECK(differ == 0);
    PB_CHECK(painted > 1000);
    /* the away and clipped views always, the close one mostly, and the
     * views a quad turns away from */
    PB_CHECK(dropped > grids * 3);
    PB_CHECK(pb_shader_live_culled_count(full) == 0);
    pb_shader_workspace_destroy(wc);
    pb_shader_workspace_destroy(wf);
    pb_shader_destroy(culled);
    pb_shader_destroy(full);
    pb_scene_destroy(scene);
}

PB_TEST(culling_is_bit_identical_blend)
{
    check_culling("blend");
}

PB_TEST(culling_is_bit_identical_over)
{
    check_culling("over");
}

PB_TEST(shade_errors)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = frontal_scene(dir, smooth_fn, NULL);
    pb_shader *shader = pt_live(scene), *other = pt_live(scene);
    PB_CHECK(shader && other);
    if (!shader || !other)
        return;
    PB_CHECK(strcmp(pb_shader_backend_name(shader), "live") == 0);
    PB_CHECK(pb_shader_subdiv_count(shader) == 1 && pb_shader_quad_count(shader, 0) == 16);
    PB_CHECK(pb_shader_variable_channels(shader, 0) == 1);
    size_t idx = 99;
    pb_error err;
    PB_CHECK(pb_shader_find_variable(shader, "m", &idx, &err) == PB_OK && idx == 0);
    PB_CHECK(pb_shader_find_variable(shader, "Cs", &idx, &err) == PB_ERR_NOT_FOUND);
    PB_CHECK_STR_CONTAINS(err.message, "no variable named 'Cs' (the scene has: m");
    PB_CHECK(pb_shader_find_subdiv(shader, NULL, &idx, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(strcmp(err.message, "pb_shader_find_subdiv: NULL argument") == 0);
    PB_CHECK(pb_shader_find_variable(NULL, "m", &idx, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(pb_shader_find_subdiv(shader, "grid", &idx, &err) == PB_OK && idx == 0);
    pb_shader_workspace *ws = NULL, *ows = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    PB_CHECK(pb_shader_workspace_create(other, &ows, NULL) == PB_OK);
    float out[2 * 16];
    PB_CHECK(pb_shader_shade_grid(shader, 0, 16, 4, PB_SAMPLE_CENTERS, 0, ws, out, &err) ==
             PB_ERR_NOT_FOUND);
    PB_CHECK(pb_shader_shade_grid(shader, 1, 0, 4, PB_SAMPLE_CENTERS, 0, ws, out, &err) ==
             PB_ERR_NOT_FOUND);
    PB_CHECK(pb_shader_shade_grid(shader, 0, 0, 4, PB_SAMPLE_CENTERS, 1, ws, out, &err) ==
             PB_ERR_NOT_FOUND);
    PB_CHECK(pb_shader_shade_grid(shader, 0, 0, 0, PB_SAMPLE_CENTERS, 0, ws, out, &err) ==
             PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(pb_shader_shade_grid(shader, 0, 0, 4, PB_SAMPLE_CENTERS, 0, ows, out, &err) ==
             PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(pb_shader_shade_grid(shader, 0, 0, 4, PB_SAMPLE_CENTERS, 0, ws, out, &err) == PB_OK);
    pb_shader_workspace_destroy(ws);
    pb_shader_workspace_destroy(ows);
    pb_shader_destroy(other);
    pb_shader_destroy(shader);
    pb_shader_destroy(NULL);
    pb_shader_workspace_destroy(NULL);
    pb_scene_destroy(scene);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
