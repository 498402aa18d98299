/* Occlusion across the subdivs of an asset: one depth map per view holds
 * every subdiv of the pose, so a subdiv hides any other.  The scenes are
 * planes under an orthographic camera looking down -Z, whose shadows are
 * exact: a point of a far plane is hidden where its (x, y) lies under a
 * nearer plane, and the only soft zone is the percentage-closer box around
 * the shadow's edge (filter 3 depth-map pixels, 1.5 view pixels, plus the
 * rasteriser's tenth-of-a-pixel dilation), which the checks leave out. */
#include "paint_fixture.h"
#include "test_util.h"

static const double zero3[3] = {0, 0, 0};

/* 128 view pixels over 4 world units: 1 px = 1/32. */
#define VIEW_JSON                                                                                  \
    "{\"name\": \"front\", \"width\": 128, \"height\": 128, \"camera\": {\"projection\": "         \
    "\"orthographic\", \"eye\": [0,0,5], \"look_at\": [0,0,0], \"ortho_height\": 4}"
/* Points closer than this to a shadow edge are in the PCF box: 2 px. */
#define EDGE_MARGIN (2.0 / 32.0)

static const char *variables_json(void)
{
    return "\"variables\": [{\"name\": \"m\", \"channels\": 1, \"default\": [0]}]";
}

/* A subdiv with one pose "ref" whose one view "front" paints one.exr
 * (paints = 1) or nothing (paints = 0, or the subdiv is occluder_only). */
static void subdiv_json(char *out, size_t size, const char *name, const char *mesh, int paints,
                        int occluder_only)
{
    snprintf(out, size,
             "{\"name\": \"%s\", \"mesh\": \"%s\"%s, \"poses\": [{\"name\": \"ref\", \"views\": "
             "[" VIEW_JSON "%s}]}]}",
             name, mesh, occluder_only ? ", \"occluder_only\": true" : "",
             paints ? ", \"paint\": {\"m\": \"one.exr\"}" : "");
}

static pb_scene *asset_scene(const char *dir, const char *subdivs_json)
{
    float one = 1.0f;
    pt_write_image(dir, "one.exr", 128, 128, 1, pt_const_fn, &one, 0);
    char json[8192];
    snprintf(json, sizeof json, "{\"paintbake\": 1, %s,\n \"subdivs\": [%s],\n %s}\n",
             variables_json(), subdivs_json, pt_options("blend"));
    return pt_read_scene(dir, json);
}

/* Expected coverage of a point at (x, y): 0 or 1, or -1 in a soft zone. */
typedef double (*expect_fn)(const double *P);

/* Shades every quad of subdiv `s` at rate 8 and checks each point's
 * coverage and value against `expect`; returns the points checked. */
static size_t check_subdiv(const pb_scene *scene, const pb_shader *shader, size_t s,
                           expect_fn expect)
{
    const pb_subdiv *surface = scene->subdivs[s].poses[0].subdiv;
    const uint32_t rate = 8;
    pb_shader_workspace *ws = NULL;
    pb_dice_workspace *dws = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    PB_CHECK(pb_dice_workspace_create(&dws, NULL) == PB_OK);
    size_t count = pb_grid_point_count(rate, PB_SAMPLE_CENTERS), checked = 0;
    size_t n = pb_shader_grid_output_count(shader, 0, rate, PB_SAMPLE_CENTERS);
    double *P = calloc(count * 3, sizeof(double));
    float *out = calloc(n, sizeof(float));
    for (uint32_t ptex = 0; ptex < pb_subdiv_quad_count(surface); ptex++) {
        pb_error err;
        PB_CHECK(pb_shader_shade_grid(shader, s, ptex, rate, PB_SAMPLE_CENTERS, 0, ws, out, &err) ==
                 PB_OK);
        pb_grid grid = {P, NULL, NULL, NULL};
        PB_CHECK(pb_subdiv_dice(surface, ptex, rate, PB_SAMPLE_CENTERS, dws, &grid, NULL) == PB_OK);
        for (size_t k = 0; k < count; k++) {
            double want = expect(P + 3 * k);
            if (want < 0.0)
                continue;
            PB_CHECK_NEAR(out[2 * k + 1], want, 1e-6); /* coverage */
            PB_CHECK_NEAR(out[2 * k], want, 1e-6);     /* paint 1 or the default 0 */
            checked++;
        }
    }
    free(P);
    free(out);
    pb_dice_workspace_destroy(dws);
    pb_shader_workspace_destroy(ws);
    return checked;
}

/* 0 for x < edge - margin, 1 for x > edge + margin, -1 between. */
static double step_at(double x, double edge)
{
    if (x < edge - EDGE_MARGIN)
        return 0.0;
    if (x > edge + EDGE_MARGIN)
        return 1.0;
    return -1.0;
}

static double far_behind_left_half(const double *P)
{
    return step_at(P[0], 0.0);
}

static double fully_covered(const double *P)
{
    (void)P;
    return 1.0;
}

static double never_covered(const double *P)
{
    (void)P;
    return 0.0;
}

/* The near plane: one quad over x in [-1.5, 0], y in [-1.5, 1.5] at z = 1,
 * hiding the left half of the far 4x4 grid over [-1, 1]^2 at z = 0. */
static void write_two_planes(const char *dir)
{
    pt_write_grid_obj(dir, "far.obj", 4, 1.0, 0.0, zero3);
    pt_write_text(dir, "near.obj",
                  "v -1.5 -1.5 1\nv 0 -1.5 1\nv 0 1.5 1\nv -1.5 1.5 1\nf 1 2 3 4\n");
}

/* The two planes in different subdivs: the far plane's left half (quads 0,
 * 1, 4, 5, ... all of columns 0 and 1) gets nothing, its right half all,
 * and the near plane all. */
PB_TEST(near_subdiv_shadows_far_subdiv)
{
    const char *dir = pt_temp_dir();
    write_two_planes(dir);
    char far[1024], near[1024], both[2100];
    subdiv_json(far, sizeof far, "far", "far.obj", 1, 0);
    subdiv_json(near, sizeof near, "near", "near.obj", 1, 0);
    snprintf(both, sizeof both, "%s,\n%s", far, near);
    pb_scene *scene = asset_scene(dir, both);
    PB_CHECK(scene != NULL);
    if (!scene)
        return;
    PB_CHECK((scene->asset_view_count) == (1));
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (shader) {
        size_t n = check_subdiv(scene, shader, 0, far_behind_left_half);
        PB_CHECK(n >= 16 * 64 - 4 * 2 * 8); /* all but the points near the edge x = 0 */
        PB_CHECK((check_subdiv(scene, shader, 1, fully_covered)) == (64));
    }
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* The near subdiv has the pose but no view of that name: it still hides
 * the far one (a view is a view of the whole asset). */
PB_TEST(subdiv_without_the_view_still_occludes)
{
    const char *dir = pt_temp_dir();
    write_two_planes(dir);
    char far[1024], both[2100];
    subdiv_json(far, sizeof far, "far", "far.obj", 1, 0);
    snprintf(both, sizeof both,
             "%s,\n{\"name\": \"near\", \"mesh\": \"near.obj\", \"poses\": [{\"name\": \"ref\", "
             "\"views\": []}]}",
             far);
    pb_scene *scene = asset_scene(dir, both);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (shader)
        PB_CHECK(check_subdiv(scene, shader, 0, far_behind_left_half) > 0);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* An occluder_only subdiv hides what is behind it and receives nothing. */
PB_TEST(occluder_only_hides_and_gets_no_paint)
{
    const char *dir = pt_temp_dir();
    write_two_planes(dir);
    char far[1024], near[1024], both[2100];
    subdiv_json(far, sizeof far, "far", "far.obj", 1, 0);
    subdiv_json(near, sizeof near, "hand", "near.obj", 0, 1);
    snprintf(both, sizeof both, "%s,\n%s", far, near);
    pb_scene *scene = asset_scene(dir, both);
    PB_CHECK(scene != NULL && scene->subdivs[1].occluder_only == 1);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (shader) {
        PB_CHECK(check_subdiv(scene, shader, 0, far_behind_left_half) > 0);
        PB_CHECK((check_subdiv(scene, shader, 1, never_covered)) == (64));
    }
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* Views of one name in one pose must share camera and size; an occluder
 * must not paint.  Each is an error naming the member. */
PB_TEST(asset_view_errors)
{
    const char *dir = pt_temp_dir();
    write_two_planes(dir);
    float one = 1.0f;
    pt_write_image(dir, "one.exr", 128, 128, 1, pt_const_fn, &one, 0);
    char far[1024], near[1024], json[4096];
    subdiv_json(far, sizeof far, "far", "far.obj", 1, 0);
    subdiv_json(near, sizeof near, "near", "near.obj", 1, 0);
    char *moved = strstr(near, "[0,0,5]");
    if (moved)
        memcpy(moved, "[0,1,5]", 7);
    snprintf(json, sizeof json, "{\"paintbake\": 1, %s, \"subdivs\": [%s, %s]}", variables_json(),
             far, near);
    pb_scene *scene = NULL;
    pb_error err;
    PB_CHECK(pb_scene_read(pt_write_scene_json(dir, json), NULL, &scene, &err) ==
             PB_ERR_INVALID_INPUT);
    PB_CHECK(strcmp(err.where, "subdivs[1].poses[0].views[0]") == 0);
    PB_CHECK(strstr(err.message, "another camera than in subdiv 'far'") != NULL);

    subdiv_json(near, sizeof near, "near", "near.obj", 1, 1);
    snprintf(json, sizeof json, "{\"paintbake\": 1, %s, \"subdivs\": [%s, %s]}", variables_json(),
             far, near);
    PB_CHECK(pb_scene_read(pt_write_scene_json(dir, json), NULL, &scene, &err) ==
             PB_ERR_INVALID_INPUT);
    PB_CHECK(strcmp(err.where, "subdivs[1].poses[0].views[0].paint") == 0);
    PB_CHECK(strstr(err.message, "occluder_only and receives no paint") != NULL);

    snprintf(
        json, sizeof json,
        "{\"paintbake\": 1, %s, \"subdivs\": [%s, {\"name\": \"n\", \"mesh\": "
        "\"near.obj\", \"occluder_only\": 1, \"poses\": [{\"name\": \"ref\", \"views\": []}]}]}",
        variables_json(), far);
    PB_CHECK(pb_scene_read(pt_write_scene_json(dir, json), NULL, &scene, &err) ==
             PB_ERR_INVALID_INPUT);
    PB_CHECK(strcmp(err.where, "subdivs[1].occluder_only") == 0);
}

/* A thin strip (x in [0.25, 0.5], z = 0.05) between the far plane (z = 0)
 * and a front plane (z = 0.1) over x in [0.75, 1.5]: 0.05 apart, 25 times
 * the bias.  The far plane is painted only where neither hides it; the strip
 * everywhere but under the front plane (nowhere: they do not overlap). */
static double far_between_strip_and_front(const double *P)
{
    double a = step_at(P[0], 0.25), b = step_at(P[0], 0.5), c = step_at(P[0], 0.75);
    if (a < 0.0 || b < 0.0 || c < 0.0)
        return -1.0;
    if (a == 0.0)
        return 1.0; /* left of the strip */
    if (b == 0.0)
        return 0.0; /* under the strip */
    return c == 0.0 ? 1.0 : 0.0;
}

PB_TEST(thin_object_between_two_surfaces)
{
    const char *dir = pt_temp_dir();
    pt_write_grid_obj(dir, "far.obj", 8, 1.0, 0.0, zero3);
    pt_write_text(
        dir, "strip.obj",
        "v 0.25 -1.5 0.05\nv 0.5 -1.5 0.05\nv 0.5 1.5 0.05\nv 0.25 1.5 0.05\nf 1 2 3 4\n");
    pt_write_text(dir, "front.obj",
                  "v 0.75 -1.5 0.1\nv 1.5 -1.5 0.1\nv 1.5 1.5 0.1\nv 0.75 1.5 0.1\nf 1 2 3 4\n");
    char far[1024], strip[1024], front[1024], all[3200];
    subdiv_json(far, sizeof far, "far", "far.obj", 1, 0);
    subdiv_json(strip, sizeof strip, "strip", "strip.obj", 1, 0);
    subdiv_json(front, sizeof front, "front", "front.obj", 1, 0);
    snprintf(all, sizeof all, "%s,\n%s,\n%s", far, strip, front);
    pb_scene *scene = asset_scene(dir, all);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (shader) {
        PB_CHECK(check_subdiv(scene, shader, 0, far_between_strip_and_front) > 64 * 40);
        PB_CHECK((check_subdiv(scene, shader, 1, fully_covered)) == (64));
        PB_CHECK((check_subdiv(scene, shader, 2, fully_covered)) == (64));
    }
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* The two planes as a version-2 scene: the view is given once at the top
 * level, the near plane's pose mesh moved 0 in x (its own mesh) and the far
 * plane's pose mesh a copy of its mesh; one paint image, read once, paints
 * both, and the occlusion is the version-1 one. */
PB_TEST(version2_views_of_the_asset)
{
    const char *dir = pt_temp_dir();
    write_two_planes(dir);
    pt_write_grid_obj(dir, "far_ref.obj", 4, 1.0, 0.0, zero3);
    float one = 1.0f;
    pt_write_image(dir, "one.exr", 128, 128, 1, pt_const_fn, &one, 0);
    char json[4096];
    snprintf(json, sizeof json,
             "{\"paintbake\": 2, %s,\n \"subdivs\": [{\"name\": \"far\", \"mesh\": \"far.obj\"}, "
             "{\"name\": \"near\", \"mesh\": \"near.obj\"}, {\"name\": \"hand\", \"mesh\": "
             "\"near.obj\", \"occluder_only\": true}],\n"
             " \"poses\": [{\"name\": \"ref\", \"meshes\": {\"far\": \"far_ref.obj\"}, \"views\": "
             "[" VIEW_JSON ", \"paint\": {\"m\": \"one.exr\"}}]}],\n %s}\n",
             variables_json(), pt_options("blend"));
    pb_scene *scene = pt_read_scene(dir, json);
    PB_CHECK(scene != NULL);
    if (!scene)
        return;
    PB_CHECK(scene->version == 2);
    PB_CHECK(scene->subdivs[0].pose_count == 1 && scene->subdivs[2].pose_count == 1);
    PB_CHECK(strcmp(scene->subdivs[0].poses[0].mesh_file, "far_ref.obj") == 0);
    PB_CHECK(strcmp(scene->subdivs[1].poses[0].mesh_file, "near.obj") == 0);
    const pb_scene_view *a = &scene->subdivs[0].poses[0].views[0];
    const pb_scene_view *b = &scene->subdivs[1].poses[0].views[0];
    PB_CHECK(a->paint_owner == NULL && b->paint_owner == a);
    PB_CHECK(b->paint_mips == a->paint_mips && b->width == 128 && b->height == 128);
    PB_CHECK(scene->subdivs[2].poses[0].view_count == 0);
    PB_CHECK(scene->asset_view_count == 1);
    PB_CHECK(scene->asset_views[0].pose_of_subdiv[2] == 0);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (shader) {
        PB_CHECK(check_subdiv(scene, shader, 0, far_behind_left_half) >= 16 * 64 - 4 * 2 * 8);
        PB_CHECK(check_subdiv(scene, shader, 1, fully_covered) == 64);
        PB_CHECK(check_subdiv(scene, shader, 2, never_covered) == 64);
    }
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

static void expect_v2_error(const char *dir, const char *subdivs, const char *poses,
                            const char *where, const char *message)
{
    char json[4096];
    snprintf(json, sizeof json, "{\"paintbake\": 2, %s, \"subdivs\": [%s], \"poses\": [%s]}",
             variables_json(), subdivs, poses);
    pb_scene *scene = NULL;
    pb_error err;
    pb_result r = pb_scene_read(pt_write_scene_json(dir, json), NULL, &scene, &err);
    if (r != PB_OK)
        fprintf(stderr, "%s: %s\n", err.where, err.message);
    PB_CHECK(r == (strstr(message, "cannot open") ? PB_ERR_IO : PB_ERR_INVALID_INPUT));
    PB_CHECK(scene == NULL);
    PB_CHECK(strcmp(err.where, where) == 0);
    PB_CHECK_STR_CONTAINS(err.message, message);
}

PB_TEST(version2_errors)
{
    const char *dir = pt_temp_dir();
    write_two_planes(dir);
    float one = 1.0f;
    pt_write_image(dir, "one.exr", 128, 128, 1, pt_const_fn, &one, 0);
    const char *far = "{\"name\": \"far\", \"mesh\": \"far.obj\"}";
    expect_v2_error(dir, far,
                    "{\"name\": \"ref\", \"meshes\": {\"teeth\": \"far.obj\"}, \"views\": []}",
                    "poses[0].meshes.teeth", "no subdiv named 'teeth'");
    expect_v2_error(dir, far, "{\"name\": \"ref\", \"meshes\": [], \"views\": []}",
                    "poses[0].meshes", "must be an object mapping subdiv names");
    expect_v2_error(dir, "{\"name\": \"far\", \"mesh\": \"far.obj\", \"poses\": []}",
                    "{\"name\": \"ref\", \"views\": []}", "subdivs[0].poses", "unknown key");
    expect_v2_error(dir, far,
                    "{\"name\": \"ref\", \"views\": [{\"name\": \"v\", \"camera\": {\"eye\": "
                    "[0,0,5], \"look_at\": [0,0,0], \"fov_y_deg\": 30}, \"paint\": {\"m\": "
                    "\"missing.exr\"}}]}",
                    "poses[0].views[0].paint.m", "cannot open 'missing.exr'");
    expect_v2_error(dir, far,
                    "{\"name\": \"ref\", \"meshes\": {\"far\": \"near.obj\"}, \"views\": []}",
                    "poses[0].meshes.far", "near.obj: 4 vertices, but the subdiv's mesh 'far.obj'");
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
