/* Production cameras in scene files: each intrinsics form (film back with
 * its fits and offsets, orthographic width, clipping) read from JSON
 * projects a point to the hand-computed pixel, with either placement;
 * every bad key fails naming the scene file and the key's JSON path. */
#define _POSIX_C_SOURCE 200809L

#include "paintbake/scene.h"

#include "test_util.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char g_dir[256];

static void write_file(const char *name, const char *text)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", g_dir, name);
    FILE *f = fopen(path, "wb");
    PB_CHECK(f != NULL);
    if (f) {
        fputs(text, f);
        fclose(f);
    }
}

/* Reads a scene whose one unpainted 360 x 240 view has `camera` (a JSON
 * object's members); returns the result and fills *out or err. */
static pb_result read_camera(const char *camera, pb_camera *out, pb_error *err)
{
    snprintf(g_dir, sizeof g_dir, "/tmp/pb_scene_cam_XXXXXX");
    PB_CHECK(mkdtemp(g_dir) != NULL);
    write_file("plane.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
    char scene[2048];
    snprintf(
        scene, sizeof scene,
        "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3}],\n"
        " \"subdivs\": [{\"name\": \"plane\", \"mesh\": \"plane.obj\", \"poses\": [\n"
        "   {\"name\": \"ref\", \"views\": [{\"name\": \"cam\", \"width\": 360, \"height\": 240,\n"
        "     \"camera\": {%s}}]}]}]}\n",
        camera);
    write_file("scene.json", scene);
    char path[512];
    snprintf(path, sizeof path, "%s/scene.json", g_dir);
    pb_scene *s = NULL;
    pb_error_clear(err);
    pb_result r = pb_scene_read(path, NULL, &s, err);
    if (r == PB_OK)
        *out = s->subdivs[0].poses[0].views[0].camera;
    pb_scene_destroy(s);
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    PB_CHECK(system(cmd) == 0);
    return r;
}

static void check_pixel(const char *camera, double X, double Y, double Z, double ex, double ey)
{
    pb_camera c;
    pb_error err;
    pb_result r = read_camera(camera, &c, &err);
    if (r != PB_OK)
        fprintf(stderr, "%s: %s\n", camera, err.message);
    PB_CHECK(r == PB_OK);
    if (r != PB_OK)
        return;
    const double P[3] = {X, Y, Z};
    double x, y;
    PB_CHECK(pb_camera_project(&c, 360, 240, P, &x, &y, NULL) == 1);
    PB_CHECK_NEAR(x, ex, 1e-9);
    PB_CHECK_NEAR(y, ey, 1e-9);
}

#define LOOK "\"eye\": [0,0,10], \"look_at\": [0,0,0]"

/* f 50 mm, 36 x 24 mm on 360 x 240: 10 px/mm; (1, 0.5) at depth 10 ->
 * (180 + 50, 120 - 25).  With offsets 2 and -1 mm: (210, 85). */
PB_TEST(film_back_look_at)
{
    check_pixel(LOOK ", \"focal_length_mm\": 50, \"horizontal_aperture_mm\": 36,"
                     " \"vertical_aperture_mm\": 24",
                1, 0.5, 0, 230, 95);
    check_pixel(LOOK ", \"focal_length_mm\": 50, \"horizontal_aperture_mm\": 36,"
                     " \"vertical_aperture_mm\": 24, \"horizontal_aperture_offset_mm\": 2,"
                     " \"vertical_aperture_offset_mm\": -1",
                1, 0.5, 0, 210, 85);
}

/* The same film back with the matrix placement (identity rotation, eye at
 * z = 10) gives the same pixels. */
PB_TEST(film_back_world_to_camera)
{
    check_pixel("\"world_to_camera\": [1,0,0,0, 0,1,0,0, 0,0,1,-10, 0,0,0,1],"
                " \"focal_length_mm\": 50, \"horizontal_aperture_mm\": 36,"
                " \"vertical_aperture_mm\": 24",
                1, 0.5, 0, 230, 95);
}

/* 36 x 36 mm on 360 x 240: the width fits at 10 px/mm, the height at
 * 6.667: fill takes 10, overscan and vertical 6.667. */
PB_TEST(film_fits)
{
    check_pixel(LOOK ", \"focal_length_mm\": 50, \"horizontal_aperture_mm\": 36,"
                     " \"vertical_aperture_mm\": 36",
                1, 0.5, 0, 230, 95);
    check_pixel(LOOK ", \"focal_length_mm\": 50, \"horizontal_aperture_mm\": 36,"
                     " \"vertical_aperture_mm\": 36, \"film_fit\": \"overscan\"",
                1, 0.5, 0, 180 + 5 * 240.0 / 36, 120 - 2.5 * 240.0 / 36);
    check_pixel(LOOK ", \"focal_length_mm\": 50, \"horizontal_aperture_mm\": 36,"
                     " \"vertical_aperture_mm\": 36, \"film_fit\": \"horizontal\"",
                1, 0.5, 0, 230, 95);
}

/* ortho_width 4 on 360 wide: 90 px per unit. */
PB_TEST(ortho_width)
{
    check_pixel("\"projection\": \"orthographic\", " LOOK ", \"ortho_width\": 4", 1, 0.5, 3, 270,
                75);
}

PB_TEST(clipping)
{
    pb_camera c;
    pb_error err;
    PB_CHECK(read_camera(LOOK ", \"fov_y_deg\": 40, \"near_clip\": 6, \"far_clip\": 20", &c,
                         &err) == PB_OK);
    const double near[3] = {0, 0, 5}, in[3] = {0, 0, 0};
    PB_CHECK(pb_camera_project(&c, 360, 240, near, NULL, NULL, NULL) == 0);
    PB_CHECK(pb_camera_project(&c, 360, 240, in, NULL, NULL, NULL) == 1);
}

static void check_bad(const char *camera, const char *where, const char *message)
{
    pb_camera c;
    pb_error err;
    PB_CHECK(read_camera(camera, &c, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.where, where);
    PB_CHECK_STR_CONTAINS(err.message, message);
    PB_CHECK_STR_CONTAINS(err.file, "scene.json");
}

PB_TEST(bad_cameras)
{
    check_bad(LOOK ", \"focal_length_mm\": 50, \"fov_y_deg\": 40", "camera.fov_y_deg",
              "cannot be combined with focal_length_mm");
    check_bad(LOOK ", \"focal_length_mm\": 0", "camera.focal_length_mm", "must be > 0");
    check_bad(LOOK ", \"fov_y_deg\": 40, \"horizontal_aperture_mm\": 36",
              "camera.horizontal_aperture_mm", "only a film-back camera");
    check_bad(LOOK ", \"focal_length_mm\": 50, \"film_fit\": \"stretch\"", "camera.film_fit",
              "must be \"fill\"");
    check_bad(LOOK ", \"fov_y_deg\": 40, \"film_fit\": \"fill\"", "camera.film_fit",
              "only a film back or an ortho_width camera");
    check_bad(LOOK ", \"fov_y_deg\": 40, \"ortho_width\": 2", "camera.ortho_width",
              "only an orthographic camera has ortho_width");
    check_bad("\"projection\": \"orthographic\", " LOOK ", \"focal_length_mm\": 50",
              "camera.focal_length_mm", "only a perspective camera has focal_length_mm");
    check_bad(LOOK ", \"fov_y_deg\": 40, \"near_clip\": -1", "camera.near_clip", "must be >= 0");
    check_bad(LOOK ", \"fov_y_deg\": 40, \"near_clip\": 5, \"far_clip\": 5", "camera.far_clip",
              "must be greater than near_clip");
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
