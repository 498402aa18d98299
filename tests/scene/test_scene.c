/* Scene files: a valid scene loads with the values written and the
 * documented defaults; every class of bad input fails with an error naming
 * the scene file and the JSON path.
 *
 * Each case builds its fixture in a fresh temporary directory: tiny OBJ
 * meshes written as text and tiny PNG paint images written with
 * pb_image_write_png from exactly representable 8/16-bit values, so the
 * expected loaded values (and their sRGB linearisation, by the IEC 61966-2-1
 * formula written out here) are known independently of the reader. */
#define _DEFAULT_SOURCE /* sysconf(_SC_PHYS_PAGES) */
#define _POSIX_C_SOURCE 200809L

#include "paintbake/scene.h"

#include "test_util.h"
#include "../errors/hostile.h"

#include <stdarg.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

static char g_dir[256];

static void write_text(const char *name, const char *text)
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

/* An image whose value at (x, y, c) is ((x + 2y + 3c) % 16) * 17 / 255 (exact in 8 bits). */
static float pattern(uint32_t x, uint32_t y, uint32_t c)
{
    return (float)(((x + 2 * y + 3 * c) % 16) * 17) / 255.0f;
}

static void write_png(const char *name, uint32_t w, uint32_t h, uint32_t channels, int bits)
{
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_create(w, h, channels, &img, &err) == PB_OK);
    if (!img)
        return;
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++)
            for (uint32_t c = 0; c < channels; c++)
                img->pixels[((size_t)y * w + x) * channels + c] = pattern(x, y, c);
    char path[512];
    snprintf(path, sizeof path, "%s/%s", g_dir, name);
    pb_result r = pb_image_write_png(path, img, bits, 0, &err);
    if (r != PB_OK)
        fprintf(stderr, "write_png: %s\n", err.message);
    PB_CHECK(r == PB_OK);
    pb_image_destroy(img);
}

/* Two quads side by side: vertices 1..6, faces (1 2 5 4) (2 3 6 5). */
static const char *const PLANE_OBJ = "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\n"
                                     "f 1 2 5 4\nf 2 3 6 5\n";
static const char *const BENT_OBJ = "v 0 0 0\nv 1 0 0\nv 2 0 1\nv 0 1 0\nv 1 1 0\nv 2 1 1\n"
                                    "f 1 2 5 4\nf 2 3 6 5\n";
/* Same counts, but the second face is wound the other way. */
static const char *const FLIPPED_OBJ = "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\n"
                                       "f 1 2 5 4\nf 2 5 6 3\n";
static const char *const TRI_OBJ = "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\n"
                                   "f 1 2 5 4\nf 2 3 6\n";

/* The base valid scene: variables Cs (srgb, 3) and Ks (linear, 1, no
 * default); one subdiv with pose "ref" (the subdiv's mesh, two views: one
 * painting both variables from 4x2 images, one unpainted orthographic view
 * 64x32) and pose "bent" (its own mesh, a world_to_camera view painting Cs
 * with an alpha mask). */
static const char *const BASE_SCENE =
    "{ \"paintbake\": 1,\n"
    "  \"variables\": [ {\"name\": \"Cs\", \"channels\": 3, \"default\": [0.5, 0.25, 0.125],"
    " \"colorspace\": \"srgb\"},\n"
    "                 {\"name\": \"Ks\", \"channels\": 1} ],\n"
    "  \"subdivs\": [ { \"name\": \"plane\", \"mesh\": \"plane.obj\",\n"
    "      \"poses\": [ { \"name\": \"ref\",\n"
    "          \"views\": [ { \"name\": \"front\",\n"
    "              \"camera\": {\"eye\": [1,0.5,5], \"look_at\": [1,0.5,0], \"up\": [0,1,0],"
    " \"fov_y_deg\": 30},\n"
    "              \"paint\": {\"Cs\": \"paint/front_Cs.png\", \"Ks\": \"paint/front_Ks.png\"} },\n"
    "                     { \"name\": \"top\", \"width\": 64, \"height\": 32,\n"
    "              \"camera\": {\"projection\": \"orthographic\", \"eye\": [1,5,0.5],"
    " \"look_at\": [1,0,0.5], \"up\": [0,0,-1], \"ortho_height\": 2} } ] },\n"
    "                 { \"name\": \"bent\", \"mesh\": \"bent.obj\",\n"
    "          \"views\": [ { \"name\": \"front\",\n"
    "              \"camera\": {\"world_to_camera\": [1,0,0,-1, 0,1,0,-0.5, 0,0,1,-5, 0,0,0,1],"
    " \"fov_y_deg\": 40},\n"
    "              \"paint\": {\"Cs\": \"paint/bent_Cs.png\"} } ] } ] } ]\n"
    "}\n";

static void make_fixture(void)
{
    snprintf(g_dir, sizeof g_dir, "/tmp/pb_scene_test_XXXXXX");
    PB_CHECK(mkdtemp(g_dir) != NULL);
    char sub[300];
    snprintf(sub, sizeof sub, "%s/paint", g_dir);
    PB_CHECK(mkdir(sub, 0777) == 0);
    write_text("plane.obj", PLANE_OBJ);
    write_text("bent.obj", BENT_OBJ);
    write_text("flipped.obj", FLIPPED_OBJ);
    write_text("tri.obj", TRI_OBJ);
    write_png("paint/front_Cs.png", 4, 2, 3, 8);
    write_png("paint/front_Ks.png", 4, 2, 1, 16);
    write_png("paint/bent_Cs.png", 4, 2, 4, 8);
    write_png("paint/gray.png", 4, 2, 1, 8);
    write_png("paint/wide_Ks.png", 5, 2, 1, 8);
}

static void remove_fixture(void)
{
    static const char *const files[] = {"plane.obj",
                                        "bent.obj",
                                        "flipped.obj",
                                        "tri.obj",
                                        "scene.json",
                                        "paint/front_Cs.png",
                                        "paint/front_Ks.png",
                                        "paint/bent_Cs.png",
                                        "paint/gray.png",
                                        "paint/wide_Ks.png",
                                        NULL};
    char path[512];
    for (const char *const *f = files; *f; f++) {
        snprintf(path, sizeof path, "%s/%s", g_dir, *f);
        unlink(path);
    }
    snprintf(path, sizeof path, "%s/paint", g_dir);
    rmdir(path);
    rmdir(g_dir);
}

/* BASE_SCENE with up to two substring replacements (each must occur). */
static char *edited_scene(const char *from1, const char *to1, const char *from2, const char *to2)
{
    char *s = strdup(BASE_SCENE);
    const char *from[2] = {from1, from2}, *to[2] = {to1, to2};
    for (int k = 0; k < 2; k++) {
        if (from[k] == NULL)
            continue;
        char *at = strstr(s, from[k]);
        PB_CHECK(at != NULL);
        if (at == NULL)
            continue;
        size_t pre = (size_t)(at - s), fl = strlen(from[k]), tl = strlen(to[k]);
        char *t = malloc(strlen(s) - fl + tl + 1);
        memcpy(t, s, pre);
        memcpy(t + pre, to[k], tl);
        strcpy(t + pre + tl, at + fl);
        free(s);
        s = t;
    }
    return s;
}

static pb_result read_scene_text(const char *text, const pb_scene_read_options *opt, pb_scene **out,
                                 pb_error *err)
{
    write_text("scene.json", text);
    char path[512];
    snprintf(path, sizeof path, "%s/scene.json", g_dir);
    pb_error_clear(err);
    return pb_scene_read(path, opt, out, err);
}

/* Reads an edited BASE_SCENE expecting failure `code` with a formatted
 * message containing `fragment` (which starts with "scene.json: "). */
static void expect_error(const char *from1, const char *to1, const char *from2, const char *to2,
                         pb_result code, const char *fragment)
{
    make_fixture();
    char *text = edited_scene(from1, to1, from2, to2);
    pb_scene *scene = (pb_scene *)1;
    pb_error err;
    pb_result r = read_scene_text(text, NULL, &scene, &err);
    char buf[2048];
    pb_error_format(&err, buf, sizeof buf);
    if (r != code)
        fprintf(stderr, "got %s: %s\n", pb_result_string(r), buf);
    PB_CHECK(r == code);
    PB_CHECK(scene == NULL);
    PB_CHECK_STR_CONTAINS(buf, fragment);
    PB_CHECK_STR_CONTAINS(err.file, "scene.json");
    free(text);
    remove_fixture();
}

static double srgb_to_linear(double v)
{
    return v <= 0.04045 ? v / 12.92 : pow((v + 0.055) / 1.055, 2.4);
}

PB_TEST(valid_scene_values)
{
    make_fixture();
    pb_scene *scene = NULL;
    pb_error err;
    pb_result r = read_scene_text(BASE_SCENE, NULL, &scene, &err);
    if (r != PB_OK) {
        char buf[2048];
        fprintf(stderr, "%s\n", pb_error_format(&err, buf, sizeof buf));
    }
    PB_CHECK(r == PB_OK);
    if (scene == NULL) {
        remove_fixture();
        return;
    }
    PB_CHECK_STR_CONTAINS(scene->path, "scene.json");
    PB_CHECK(scene->variable_count == 2);
    const pb_scene_variable *cs = &scene->variables[0], *ks = &scene->variables[1];
    PB_CHECK(strcmp(cs->name, "Cs") == 0 && cs->channels == 3);
    PB_CHECK(cs->colorspace == PB_COLORSPACE_SRGB);
    PB_CHECK_NEAR(cs->default_value[0], 0.5, 0);
    PB_CHECK_NEAR(cs->default_value[1], 0.25, 0);
    PB_CHECK_NEAR(cs->default_value[2], 0.125, 0);
    PB_CHECK_NEAR(cs->default_value[3], 0, 0);
    PB_CHECK(strcmp(ks->name, "Ks") == 0 && ks->channels == 1);
    PB_CHECK(ks->colorspace == PB_COLORSPACE_LINEAR); /* the default */
    PB_CHECK_NEAR(ks->default_value[0], 0, 0);        /* the default */

    /* Options: all defaults. */
    PB_CHECK_NEAR(scene->options.feather_start_deg, 60, 0);
    PB_CHECK_NEAR(scene->options.feather_end_deg, 85, 0);
    PB_CHECK_NEAR(scene->options.occlusion_bias, 0.002, 0);
    PB_CHECK(scene->options.occlusion_filter == 3);
    PB_CHECK(scene->options.composite == PB_COMPOSITE_BLEND);
    PB_CHECK(scene->options.max_resolution == 256);

    PB_CHECK(scene->subdiv_count == 1);
    const pb_scene_subdiv *sd = &scene->subdivs[0];
    PB_CHECK(strcmp(sd->name, "plane") == 0);
    PB_CHECK(strcmp(sd->mesh_file, "plane.obj") == 0);
    PB_CHECK_STR_CONTAINS(sd->mesh_path, "/plane.obj");
    PB_CHECK(strncmp(sd->mesh_path, g_dir, strlen(g_dir)) == 0);
    PB_CHECK(pb_subdiv_face_count(sd->subdiv) == 2);
    PB_CHECK(sd->pose_count == 2);
    PB_CHECK(pb_scene_view_pair_count(scene, 0) == 3);

    const pb_scene_pose *ref = &sd->poses[0], *bent = &sd->poses[1];
    PB_CHECK(strcmp(ref->name, "ref") == 0);
    PB_CHECK(strcmp(ref->mesh_file, "plane.obj") == 0); /* default: the subdiv's mesh */
    PB_CHECK(strcmp(bent->mesh_file, "bent.obj") == 0);
    PB_CHECK(pb_subdiv_quad_count(ref->subdiv) == 2 && pb_subdiv_quad_count(bent->subdiv) == 2);
    /* Each pose surface has its own positions: ptex 1's corner (u,v) = (1,0)
     * is control vertex 3, a sharp boundary corner, so its limit is the
     * vertex itself: (2,0,0) in plane.obj, (2,0,1) in bent.obj. */
    {
        pb_dice_workspace *ws = NULL;
        PB_CHECK(pb_dice_workspace_create(&ws, &err) == PB_OK);
        const double uv[2] = {1, 0};
        double P[3] = {-1, -1, -1};
        pb_grid g = {P, NULL, NULL, NULL};
        PB_CHECK(pb_subdiv_eval(ref->subdiv, 1, 1, uv, ws, &g, &err) == PB_OK);
        PB_CHECK_NEAR(P[0], 2, 1e-12);
        PB_CHECK_NEAR(P[1], 0, 1e-12);
        PB_CHECK_NEAR(P[2], 0, 1e-12);
        PB_CHECK(pb_subdiv_eval(bent->subdiv, 1, 1, uv, ws, &g, &err) == PB_OK);
        PB_CHECK_NEAR(P[0], 2, 1e-12);
        PB_CHECK_NEAR(P[1], 0, 1e-12);
        PB_CHECK_NEAR(P[2], 1, 1e-12);
        pb_dice_workspace_destroy(ws);
    }

    PB_CHECK(ref->view_count == 2 && bent->view_count == 1);
    const pb_scene_view *front = &ref->views[0], *top = &ref->views[1], *bf = &bent->views[0];
    PB_CHECK(strcmp(front->name, "front") == 0 && strcmp(top->name, "top") == 0);
    /* Size from the images. */
    PB_CHECK(front->width == 4 && front->height == 2);
    PB_CHECK(top->width == 64 && top->height == 32);
    PB_CHECK(bf->width == 4 && bf->height == 2);

    /* Cameras: the front camera at (1,0.5,5), fov 30, 4x2: (1,0.5,0) is the centre. */
    PB_CHECK(front->camera.projection == PB_PROJECTION_PERSPECTIVE);
    PB_CHECK_NEAR(front->camera.fov_y_deg, 30, 0);
    double x, y, d;
    const double centre[3] = {1, 0.5, 0};
    PB_CHECK(pb_camera_project(&front->camera, front->width, front->height, centre, &x, &y, &d));
    PB_CHECK_NEAR(x, 2, 1e-12);
    PB_CHECK_NEAR(y, 1, 1e-12);
    PB_CHECK_NEAR(d, 5, 1e-12);
    PB_CHECK(top->camera.projection == PB_PROJECTION_ORTHOGRAPHIC);
    PB_CHECK_NEAR(top->camera.ortho_height, 2, 0);
    /* Top: 16 px per unit, x = 32 + 16 (X - 1), y = 16 + 16 (Z - 0.5). */
    const double q[3] = {1.5, 0, 1};
    PB_CHECK(pb_camera_project(&top->camera, 64, 32, q, &x, &y, &d));
    PB_CHECK_NEAR(x, 40, 1e-12);
    PB_CHECK_NEAR(y, 24, 1e-12);
    PB_CHECK_NEAR(d, 5, 1e-12);
    PB_CHECK_NEAR(bf->camera.fov_y_deg, 40, 0);
    PB_CHECK_NEAR(bf->camera.eye[0], 1, 0);
    PB_CHECK_NEAR(bf->camera.eye[1], 0.5, 0);
    PB_CHECK_NEAR(bf->camera.eye[2], 5, 0);

    /* Paint: who paints what. */
    PB_CHECK(front->paint[0] != NULL && front->paint[1] != NULL);
    PB_CHECK(top->paint[0] == NULL && top->paint[1] == NULL);
    PB_CHECK(top->paint_paths[0] == NULL && top->paint_mips[0] == NULL);
    PB_CHECK(bf->paint[0] != NULL && bf->paint[1] == NULL);
    PB_CHECK(strcmp(front->paint_files[0], "paint/front_Cs.png") == 0);
    PB_CHECK_STR_CONTAINS(front->paint_paths[0], "/paint/front_Cs.png");
    PB_CHECK(front->paint_mips[0] != NULL && front->paint_mips[1] != NULL);
    PB_CHECK(bf->paint_mips[0] != NULL);
    PB_CHECK(front->paint_has_alpha[0] == 0 && front->paint_has_alpha[1] == 0);
    PB_CHECK(bf->paint_has_alpha[0] == 1);
    if (front->paint[0] && front->paint[1] && bf->paint[0]) {
        const pb_image *c3 = front->paint[0], *k1 = front->paint[1], *c4 = bf->paint[0];
        PB_CHECK(c3->channels == 3 && k1->channels == 1 && c4->channels == 4);
        PB_CHECK(pb_mip_channels(bf->paint_mips[0]) == 4);
        PB_CHECK(pb_mip_alpha_channel(bf->paint_mips[0]) == 3);
        PB_CHECK(pb_mip_alpha_channel(front->paint_mips[0]) == -1);
        for (uint32_t py = 0; py < 2; py++)
            for (uint32_t px = 0; px < 4; px++) {
                size_t i = (size_t)py * 4 + px;
                /* Cs is srgb: linearised colour channels. */
                for (uint32_t c = 0; c < 3; c++) {
                    PB_CHECK_NEAR(c3->pixels[i * 3 + c], srgb_to_linear(pattern(px, py, c)), 1e-6);
                    PB_CHECK_NEAR(c4->pixels[i * 4 + c], srgb_to_linear(pattern(px, py, c)), 1e-6);
                }
                /* ... but never the alpha mask. */
                PB_CHECK_NEAR(c4->pixels[i * 4 + 3], pattern(px, py, 3), 1e-6);
                /* Ks is linear: the stored 16-bit values. */
                PB_CHECK_NEAR(k1->pixels[i], pattern(px, py, 0), 1e-6);
            }
    }

    /* Lookups. */
    size_t idx = 99;
    PB_CHECK(pb_scene_find_variable(scene, "Ks", &idx, &err) == PB_OK && idx == 1);
    PB_CHECK(pb_scene_find_variable(scene, "Cs", &idx, &err) == PB_OK && idx == 0);
    PB_CHECK(pb_scene_find_subdiv(scene, "plane", &idx, &err) == PB_OK && idx == 0);
    PB_CHECK(pb_scene_find_variable(scene, "Kd", &idx, &err) == PB_ERR_NOT_FOUND);
    PB_CHECK(strcmp(err.message, "no variable named 'Kd' (the scene has: Cs, Ks)") == 0);
    PB_CHECK(pb_scene_find_subdiv(scene, "spot", &idx, NULL) == PB_ERR_NOT_FOUND);
    /* the shape every find-by-name call shares: NULL is the caller's fault */
    PB_CHECK(pb_scene_find_subdiv(scene, NULL, &idx, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(strcmp(err.message, "pb_scene_find_subdiv: NULL argument") == 0);
    PB_CHECK(pb_scene_find_variable(scene, "Cs", NULL, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(pb_scene_find_variable(NULL, "Cs", &idx, &err) == PB_ERR_INVALID_ARGUMENT);
    pb_scene_destroy(scene);
    pb_scene_destroy(NULL);
    remove_fixture();
}

PB_TEST(options_given)
{
    make_fixture();
    char *text =
        edited_scene("\n}\n",
                     ",\n  \"options\": { \"feather\": {\"start_deg\": 10, \"end_deg\": 90},"
                     " \"occlusion\": {\"bias\": 0.5, \"filter\": 5}, \"composite\": \"over\","
                     " \"max_resolution\": 1024 }\n}\n",
                     NULL, NULL);
    pb_scene *scene = NULL;
    pb_error err;
    PB_CHECK(read_scene_text(text, NULL, &scene, &err) == PB_OK);
    if (scene) {
        PB_CHECK_NEAR(scene->options.feather_start_deg, 10, 0);
        PB_CHECK_NEAR(scene->options.feather_end_deg, 90, 0);
        PB_CHECK_NEAR(scene->options.occlusion_bias, 0.5, 0);
        PB_CHECK(scene->options.occlusion_filter == 5);
        PB_CHECK(scene->options.composite == PB_COMPOSITE_OVER);
        PB_CHECK(scene->options.max_resolution == 1024);
    }
    pb_scene_destroy(scene);
    free(text);
    remove_fixture();
}

/* PB_SCENE_READ_NO_IMAGES: paint files are not opened (they may not exist
 * yet), but a view that takes its size from them is then an error. */
PB_TEST(no_images_flag)
{
    make_fixture();
    pb_scene_read_options opt;
    memset(&opt, 0, sizeof opt);
    opt.flags = PB_SCENE_READ_NO_IMAGES;
    char *text = edited_scene("\"name\": \"front\",\n              \"camera\": {\"eye\": [1,",
                              "\"name\": \"front\", \"width\": 8, \"height\": 4,\n"
                              "              \"camera\": {\"eye\": [1,",
                              "paint/front_Ks.png", "paint/not_painted_yet.png");
    pb_scene *scene = NULL;
    pb_error err;
    PB_CHECK(read_scene_text(text, &opt, &scene, &err) == PB_ERR_INVALID_INPUT);
    char buf[2048];
    PB_CHECK_STR_CONTAINS(pb_error_format(&err, buf, sizeof buf),
                          "scene.json: subdivs[0].poses[1].views[0]: width and height are "
                          "required when paint images are not read");
    free(text);
    text = edited_scene("\"name\": \"front\",\n              \"camera\": {\"eye\": [1,",
                        "\"name\": \"front\", \"width\": 8, \"height\": 4,\n"
                        "              \"camera\": {\"eye\": [1,",
                        "\"name\": \"front\",\n              \"camera\": {\"world",
                        "\"name\": \"front\", \"width\": 8, \"height\": 4,\n"
                        "              \"camera\": {\"world");
    PB_CHECK(read_scene_text(text, &opt, &scene, &err) == PB_OK);
    if (scene) {
        const pb_scene_view *v = &scene->subdivs[0].poses[0].views[0];
        PB_CHECK(v->width == 8 && v->height == 4);
        PB_CHECK(v->paint[0] == NULL && v->paint[1] == NULL);
        PB_CHECK_STR_CONTAINS(v->paint_paths[1], "paint/front_Ks.png");
    }
    pb_scene_destroy(scene);
    free(text);
    remove_fixture();
}

static int g_warnings;
static char g_warning[1024];

static void count_warning(void *user, const char *file, long line, const char *message)
{
    (void)user;
    (void)line;
    g_warnings++;
    snprintf(g_warning, sizeof g_warning, "%s: %s", file, message);
}

/* A pose mesh's own tags are ignored (the subdiv's apply), with a warning. */
PB_TEST(pose_tags_warning)
{
    make_fixture();
    char text[1024];
    snprintf(text, sizeof text, "%st crease 2/1/0 1 4 3\n", BENT_OBJ);
    write_text("bent.obj", text);
    pb_scene_read_options opt;
    memset(&opt, 0, sizeof opt);
    opt.diagnostics.warning = count_warning;
    g_warnings = 0;
    pb_scene *scene = NULL;
    pb_error err;
    PB_CHECK(read_scene_text(BASE_SCENE, &opt, &scene, &err) == PB_OK);
    PB_CHECK(g_warnings == 1);
    PB_CHECK_STR_CONTAINS(g_warning, "scene.json: subdivs[0].poses[1].mesh: the subdivision tags");
    PB_CHECK_STR_CONTAINS(g_warning, "of pose mesh 'bent.obj' differ from the subdiv's mesh "
                                     "'plane.obj'; a pose uses the subdiv's tags");
    pb_scene_destroy(scene);
    remove_fixture();
}

/* A shared OpenSubdiv mesh with a pose that scales it by 2 about the
 * origin: the limit surface is a fixed linear combination of the control
 * points, so every limit point of the pose is exactly twice the base's. */
PB_TEST(shared_mesh_scaled_pose)
{
    make_fixture();
    char path[512];
    snprintf(path, sizeof path, "%s/catmark_cube.obj", PB_TEST_MESHES);
    pb_mesh *cube = NULL;
    pb_error err;
    PB_CHECK(pb_mesh_read_obj(path, NULL, &cube, &err) == PB_OK);
    if (cube == NULL) {
        remove_fixture();
        return;
    }
    snprintf(path, sizeof path, "%s/cube2.obj", g_dir);
    FILE *f = fopen(path, "wb");
    for (size_t i = 0; i < cube->vertex_count; i++)
        fprintf(f, "v %.17g %.17g %.17g\n", 2 * cube->positions[3 * i],
                2 * cube->positions[3 * i + 1], 2 * cube->positions[3 * i + 2]);
    for (size_t fi = 0; fi < cube->face_count; fi++) {
        fputc('f', f);
        for (uint32_t k = cube->face_offsets[fi]; k < cube->face_offsets[fi + 1]; k++)
            fprintf(f, " %u", cube->face_vertices[k] + 1);
        fputc('\n', f);
    }
    fclose(f);
    char text[2048];
    snprintf(text, sizeof text,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3}],\n"
             " \"subdivs\": [{\"name\": \"cube\", \"mesh\": \"%s/catmark_cube.obj\",\n"
             "   \"poses\": [{\"name\": \"ref\", \"views\": []},\n"
             "             {\"name\": \"big\", \"mesh\": \"cube2.obj\", \"views\": []}]}]}\n",
             PB_TEST_MESHES);
    pb_scene *scene = NULL;
    pb_result r = read_scene_text(text, NULL, &scene, &err);
    if (r != PB_OK) {
        char buf[2048];
        fprintf(stderr, "%s\n", pb_error_format(&err, buf, sizeof buf));
    }
    PB_CHECK(r == PB_OK);
    if (scene) {
        const pb_scene_subdiv *sd = &scene->subdivs[0];
        PB_CHECK(sd->mesh_file[0] == '/');
        PB_CHECK(strcmp(sd->mesh_file, sd->mesh_path) == 0); /* absolute: not re-rooted */
        pb_dice_workspace *ws = NULL;
        PB_CHECK(pb_dice_workspace_create(&ws, &err) == PB_OK);
        enum { RATE = 4 };
        double Pb[3 * RATE * RATE], Pp[3 * RATE * RATE];
        pb_grid gb = {Pb, NULL, NULL, NULL}, gp = {Pp, NULL, NULL, NULL};
        size_t quads = pb_subdiv_quad_count(sd->subdiv);
        PB_CHECK(quads == 6);
        for (uint32_t q = 0; q < quads; q++) {
            PB_CHECK(pb_subdiv_dice(sd->poses[0].subdiv, q, RATE, PB_SAMPLE_CENTERS, ws, &gb,
                                    &err) == PB_OK);
            PB_CHECK(pb_subdiv_dice(sd->poses[1].subdiv, q, RATE, PB_SAMPLE_CENTERS, ws, &gp,
                                    &err) == PB_OK);
            for (size_t i = 0; i < 3 * RATE * RATE; i++)
                PB_CHECK_NEAR(Pp[i], 2 * Pb[i], 1e-12);
        }
        pb_dice_workspace_destroy(ws);
    }
    pb_scene_destroy(scene);
    pb_mesh_destroy(cube);
    unlink(path);
    remove_fixture();
}

/* ---- bad input, one case per class ---------------------------------------- */

PB_TEST(error_unknown_key_top)
{
    expect_error("\"paintbake\": 1,", "\"paintbake\": 1, \"variabels\": [],", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "scene.json: variabels: unknown key (allowed here: paintbake, variables, "
                 "subdivs, options)");
}

PB_TEST(error_unknown_key_nested)
{
    expect_error("\"fov_y_deg\": 40", "\"fov_y_deg\": 40, \"fov\": 40", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[1].views[0].camera.fov: unknown key");
}

PB_TEST(error_duplicate_key)
{
    expect_error("\"channels\": 3,", "\"channels\": 3, \"channels\": 3,", NULL, NULL,
                 PB_ERR_INVALID_INPUT, "scene.json: variables[0].channels: duplicate key");
}

PB_TEST(error_wrong_type)
{
    expect_error("\"channels\": 1", "\"channels\": \"1\"", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: variables[1].channels: must be a number, got a string");
}

PB_TEST(error_wrong_type_array_element)
{
    expect_error("\"look_at\": [1,0.5,0]", "\"look_at\": [1,null,0]", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[0].views[0].camera.look_at[1]: must be a number, "
                 "got null");
}

PB_TEST(error_missing_key)
{
    expect_error("\"mesh\": \"plane.obj\",", "", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].mesh: required key is missing");
}

PB_TEST(error_version)
{
    expect_error("\"paintbake\": 1,", "\"paintbake\": 3, \"newkey\": 0,", NULL, NULL,
                 PB_ERR_VERSION,
                 "scene.json: paintbake: unsupported scene version 3 (this build reads versions 1 "
                 "and 2)");
}

PB_TEST(error_missing_version)
{
    expect_error("\"paintbake\": 1,", "", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: paintbake: required key is missing");
}

PB_TEST(error_missing_mesh_file)
{
    expect_error("\"mesh\": \"plane.obj\"", "\"mesh\": \"meshes/nope.obj\"", NULL, NULL, PB_ERR_IO,
                 "scene.json: subdivs[0].mesh: cannot open 'meshes/nope.obj' "
                 "(resolved to '/tmp/pb_scene_test_");
}

PB_TEST(error_missing_pose_mesh_file)
{
    expect_error("\"mesh\": \"bent.obj\"", "\"mesh\": \"nope.obj\"", NULL, NULL, PB_ERR_IO,
                 "scene.json: subdivs[0].poses[1].mesh: cannot open 'nope.obj'");
}

PB_TEST(error_missing_image_file)
{
    expect_error("paint/front_Ks.png", "paint/nope.png", NULL, NULL, PB_ERR_IO,
                 "scene.json: subdivs[0].poses[0].views[0].paint.Ks: cannot open "
                 "'paint/nope.png' (resolved to '/tmp/pb_scene_test_");
}

PB_TEST(error_bad_mesh_passes_on_line)
{
    make_fixture();
    write_text("broken.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 7\n");
    char *text = edited_scene("\"mesh\": \"plane.obj\"", "\"mesh\": \"broken.obj\"", NULL, NULL);
    pb_scene *scene = NULL;
    pb_error err;
    PB_CHECK(read_scene_text(text, NULL, &scene, &err) != PB_OK);
    char buf[2048];
    pb_error_format(&err, buf, sizeof buf);
    PB_CHECK_STR_CONTAINS(buf, "scene.json: subdivs[0].mesh: ");
    PB_CHECK_STR_CONTAINS(buf, "broken.obj:4");
    char path[512];
    snprintf(path, sizeof path, "%s/broken.obj", g_dir);
    unlink(path);
    free(text);
    remove_fixture();
}

PB_TEST(error_duplicate_variable)
{
    expect_error("{\"name\": \"Ks\"", "{\"name\": \"Cs\"", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: variables[1].name: duplicate variable name 'Cs' (also variables[0])");
}

PB_TEST(error_duplicate_subdiv)
{
    expect_error("\"subdivs\": [ {",
                 "\"subdivs\": [ {\"name\": \"plane\", \"mesh\": \"plane.obj\","
                 " \"poses\": [{\"name\": \"ref\", \"views\": []}]}, {",
                 NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[1].name: duplicate subdiv name 'plane' (also subdivs[0])");
}

PB_TEST(error_duplicate_pose)
{
    expect_error("\"name\": \"bent\"", "\"name\": \"ref\"", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[1].name: duplicate pose name 'ref' in this "
                 "subdiv (also poses[0])");
}

PB_TEST(error_duplicate_view)
{
    expect_error("\"name\": \"top\"", "\"name\": \"front\"", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[0].views[1].name: duplicate view name 'front' in "
                 "this pose (also views[0])");
}

PB_TEST(error_bad_name)
{
    expect_error("\"name\": \"plane\"", "\"name\": \"my plane\"", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].name: 'my plane': names use only");
}

PB_TEST(error_unknown_variable)
{
    expect_error("\"Ks\": \"paint/front_Ks.png\"", "\"Kd\": \"paint/front_Ks.png\"", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[0].views[0].paint.Kd: unknown variable 'Kd' (the "
                 "scene's variables: Cs, Ks)");
}

PB_TEST(error_image_sizes_disagree)
{
    expect_error("paint/front_Ks.png", "paint/wide_Ks.png", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[0].views[0].paint.Ks: image 'paint/wide_Ks.png' "
                 "(resolved to");
    expect_error("paint/front_Ks.png", "paint/wide_Ks.png", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "is 5x2 but paint.Cs ('paint/front_Cs.png') is 4x2: all images of a view must "
                 "have the same size");
}

PB_TEST(error_image_size_differs_from_view)
{
    expect_error("{ \"name\": \"front\",", "{ \"name\": \"front\", \"width\": 4, \"height\": 3,",
                 NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[0].views[0].paint.Cs: image 'paint/front_Cs.png'");
    expect_error("{ \"name\": \"front\",", "{ \"name\": \"front\", \"width\": 4, \"height\": 3,",
                 NULL, NULL, PB_ERR_INVALID_INPUT, "is 4x2 but the view's width x height is 4x3");
}

PB_TEST(error_channel_mismatch)
{
    expect_error("\"Ks\": \"paint/front_Ks.png\"", "\"Ks\": \"paint/front_Cs.png\"", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[0].views[0].paint.Ks: image "
                 "'paint/front_Cs.png'");
    expect_error("\"Ks\": \"paint/front_Ks.png\"", "\"Ks\": \"paint/front_Cs.png\"", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "has 3 channels; variable 'Ks' needs 1 (or 2 with an alpha mask)");
    expect_error("\"Cs\": \"paint/bent_Cs.png\"", "\"Cs\": \"paint/gray.png\"", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[1].views[0].paint.Cs: image "
                 "'paint/gray.png'");
}

PB_TEST(error_topology_mismatch)
{
    expect_error("\"mesh\": \"bent.obj\"", "\"mesh\": \"flipped.obj\"", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[1].mesh: pose mesh 'flipped.obj' (resolved to");
    expect_error("\"mesh\": \"bent.obj\"", "\"mesh\": \"flipped.obj\"", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "does not have the topology of the subdiv's mesh 'plane.obj' (resolved to");
    expect_error("\"mesh\": \"bent.obj\"", "\"mesh\": \"flipped.obj\"", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "face 1 (0-based) differs: its vertex 1 is 4, in the subdiv's mesh 2");
    expect_error("\"mesh\": \"bent.obj\"", "\"mesh\": \"tri.obj\"", NULL, NULL,
                 PB_ERR_INVALID_INPUT, "face 1 has 3 vertices, in the subdiv's mesh 4");
}

/* The documented example message, exactly: pose 1 gets four views. */
PB_TEST(error_fov_out_of_range)
{
    const char *views =
        "\"views\": [ {\"name\": \"a\", \"width\": 8, \"height\": 8, \"camera\": {\"eye\": [0,0,5],"
        " \"look_at\": [0,0,0], \"fov_y_deg\": 30}},\n"
        "  {\"name\": \"b\", \"width\": 8, \"height\": 8, \"camera\": {\"eye\": [0,0,5],"
        " \"look_at\": [0,0,0], \"fov_y_deg\": 30}},\n"
        "  {\"name\": \"c\", \"width\": 8, \"height\": 8, \"camera\": {\"eye\": [0,0,5],"
        " \"look_at\": [0,0,0], \"fov_y_deg\": 30}},\n"
        "  {\"name\": \"d\", \"width\": 8, \"height\": 8, \"camera\": {\"eye\": [0,0,5],"
        " \"look_at\": [0,0,0], \"fov_y_deg\": 180}} ] } ] } ]\n}\n";
    char *bent = strstr(BASE_SCENE, "\"mesh\": \"bent.obj\",");
    PB_CHECK(bent != NULL);
    const char *tail = bent + strlen("\"mesh\": \"bent.obj\",");
    char *text = malloc(strlen(BASE_SCENE) + strlen(views) + 1);
    size_t pre = (size_t)(tail - BASE_SCENE);
    memcpy(text, BASE_SCENE, pre);
    strcpy(text + pre, views);
    make_fixture();
    pb_scene *scene = NULL;
    pb_error err;
    PB_CHECK(read_scene_text(text, NULL, &scene, &err) == PB_ERR_INVALID_INPUT);
    char buf[2048];
    PB_CHECK_STR_CONTAINS(pb_error_format(&err, buf, sizeof buf),
                          "scene.json: subdivs[0].poses[1].views[3].camera.fov_y_deg: must be in "
                          "(0,180)");
    PB_CHECK(strcmp(err.where, "subdivs[0].poses[1].views[3].camera.fov_y_deg") == 0);
    free(text);
    remove_fixture();
}

PB_TEST(error_camera_forms)
{
    expect_error("\"fov_y_deg\": 30", "\"fov_y_deg\": 30, \"ortho_height\": 2", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[0].views[0].camera.ortho_height: only an "
                 "orthographic camera has ortho_height");
    expect_error("\"ortho_height\": 2", "\"ortho_height\": 0", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[0].views[1].camera.ortho_height: must be > 0");
    expect_error("\"look_at\": [1,0.5,0]", "\"look_at\": [1,0.5,5]", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[0].views[0].camera.look_at: must differ from eye");
    expect_error("\"up\": [0,0,-1]", "\"up\": [0,2,0]", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[0].views[1].camera.up: up is parallel to the view "
                 "direction");
    expect_error(", \"up\": [0,0,-1]", "", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[0].views[1].camera.up: up is parallel to the view "
                 "direction (look_at - eye) (up defaults to [0,1,0]: give an up for this camera)");
    expect_error("\"world_to_camera\": [1,0,0,-1,", "\"world_to_camera\": [2,0,0,-1,", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[1].views[0].camera.world_to_camera: "
                 "world_to_camera is not a rigid transform");
    expect_error("\"world_to_camera\": [1,0,0,-1,",
                 "\"eye\": [0,0,1], \"world_to_camera\": "
                 "[1,0,0,-1,",
                 NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[1].views[0].camera.eye: cannot be combined with "
                 "world_to_camera");
    expect_error("0,0,1,-5, 0,0,0,1]", "0,0,1,-5, 0,0,0]", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "camera.world_to_camera: must have 16 numbers, got 15");
    expect_error("\"projection\": \"orthographic\"", "\"projection\": \"ortho\"", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[0].views[1].camera.projection: must be "
                 "\"perspective\" or \"orthographic\", got \"ortho\"");
}

PB_TEST(error_view_without_size)
{
    expect_error("\"width\": 64, \"height\": 32,", "\"width\": 64,", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[0].views[1]: a view that paints no image must "
                 "give width and height");
    expect_error("\"width\": 64,", "\"width\": 0,", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: subdivs[0].poses[0].views[1].width: must be in [1,65536], got 0");
}

PB_TEST(error_view_too_large)
{
    expect_error("\"width\": 64, \"height\": 32,", "\"width\": 65536, \"height\": 65536,", NULL,
                 NULL, PB_ERR_LIMIT,
                 "scene.json: subdivs[0].poses[0].views[1]: width x height (65536x65536) is more "
                 "than 268435456 pixels");
}

PB_TEST(error_variable_values)
{
    expect_error("\"channels\": 3,", "\"channels\": 5,", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: variables[0].channels: must be in [1,4], got 5");
    expect_error("\"channels\": 3,", "\"channels\": 2.5,", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: variables[0].channels: must be an integer, got 2.5");
    expect_error("[0.5, 0.25, 0.125]", "[0.5, 0.25]", NULL, NULL, PB_ERR_INVALID_INPUT,
                 "scene.json: variables[0].default: must have 3 numbers, got 2");
    expect_error(
        "\"srgb\"", "\"sRGB\"", NULL, NULL, PB_ERR_INVALID_INPUT,
        "scene.json: variables[0].colorspace: must be \"linear\" or \"srgb\", got \"sRGB\"");
}

PB_TEST(error_options)
{
    expect_error(
        "\n}\n", ", \"options\": {\"feather\": {\"start_deg\": 85, \"end_deg\": 60}}\n}\n", NULL,
        NULL, PB_ERR_INVALID_INPUT,
        "scene.json: options.feather.end_deg: must be greater than start_deg (85), got 60");
    expect_error("\n}\n", ", \"options\": {\"feather\": {\"end_deg\": 95}}\n}\n", NULL, NULL,
                 PB_ERR_INVALID_INPUT, "scene.json: options.feather.end_deg: must be in (0,90]");
    expect_error("\n}\n", ", \"options\": {\"occlusion\": {\"filter\": 4}}\n}\n", NULL, NULL,
                 PB_ERR_INVALID_INPUT, "scene.json: options.occlusion.filter: must be odd, got 4");
    expect_error("\n}\n", ", \"options\": {\"occlusion\": {\"bias\": -1}}\n}\n", NULL, NULL,
                 PB_ERR_INVALID_INPUT, "scene.json: options.occlusion.bias: must be >= 0");
    expect_error("\n}\n", ", \"options\": {\"max_resolution\": 300}\n}\n", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "scene.json: options.max_resolution: must be a power of two, got 300");
    expect_error("\n}\n", ", \"options\": {\"composite\": \"add\"}\n}\n", NULL, NULL,
                 PB_ERR_INVALID_INPUT,
                 "scene.json: options.composite: must be \"blend\" or \"over\", got \"add\"");
    expect_error("\n}\n", ", \"options\": {\"feather\": {\"start\": 3}}\n}\n", NULL, NULL,
                 PB_ERR_INVALID_INPUT, "scene.json: options.feather.start: unknown key");
}

PB_TEST(error_json_syntax_line)
{
    /* A missing comma at the start of line 5 (the `"poses"` line). */
    expect_error("\"mesh\": \"plane.obj\",", "\"mesh\": \"plane.obj\"", NULL, NULL, PB_ERR_PARSE,
                 "scene.json:5: JSON syntax error at line 5, column 7");
    expect_error("\n}\n", "\n", NULL, NULL, PB_ERR_PARSE, "JSON syntax error at line");
    expect_error("\n}\n", "\n} x\n", NULL, NULL, PB_ERR_PARSE,
                 "scene.json:15: JSON syntax error at line 15, column 3");
    /* Columns count characters, not bytes ("\xc3\xa9" is one). */
    expect_error("\"name\": \"plane\", ", "\"name\": \"pl\xc3\xa9ne\" ", NULL, NULL, PB_ERR_PARSE,
                 "scene.json:4: JSON syntax error at line 4, column 34");
}

PB_TEST(utf8_bom_accepted)
{
    make_fixture();
    size_t n = strlen(BASE_SCENE);
    char *text = malloc(n + 4);
    memcpy(text, "\xEF\xBB\xBF", 3);
    memcpy(text + 3, BASE_SCENE, n + 1);
    pb_scene *scene = NULL;
    pb_error err;
    PB_CHECK(read_scene_text(text, NULL, &scene, &err) == PB_OK);
    pb_scene_destroy(scene);
    free(text);
    remove_fixture();
}

PB_TEST(error_not_an_object)
{
    make_fixture();
    pb_scene *scene = NULL;
    pb_error err;
    PB_CHECK(read_scene_text("[1, 2]", NULL, &scene, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.message, "the scene must be a JSON object, got an array");
    remove_fixture();
}

PB_TEST(error_file_limits)
{
    make_fixture();
    pb_scene_read_options opt;
    memset(&opt, 0, sizeof opt);
    opt.max_file_bytes = 100;
    pb_scene *scene = NULL;
    pb_error err;
    PB_CHECK(read_scene_text(BASE_SCENE, &opt, &scene, &err) == PB_ERR_LIMIT);
    PB_CHECK_STR_CONTAINS(err.message, "larger than the limit of 100 bytes");
    PB_CHECK(scene == NULL);
    char path[512];
    snprintf(path, sizeof path, "%s/missing.json", g_dir);
    PB_CHECK(pb_scene_read(path, NULL, &scene, &err) == PB_ERR_IO);
    PB_CHECK_STR_CONTAINS(err.file, "missing.json");
    PB_CHECK(pb_scene_read(NULL, NULL, &scene, &err) == PB_ERR_INVALID_ARGUMENT);
    remove_fixture();
}

/* The worked example of docs/scene-format.md loads as documented. */
PB_TEST(docs_example_loads)
{
    char path[512];
    snprintf(path, sizeof path, "%s/scene-format.md", PB_DOCS_DIR);
    FILE *f = fopen(path, "rb");
    PB_CHECK(f != NULL);
    if (f == NULL)
        return;
    static char doc[65536];
    size_t n = fread(doc, 1, sizeof doc - 1, f);
    fclose(f);
    doc[n] = '\0';
    char *start = strstr(doc, "```json\n");
    PB_CHECK(start != NULL);
    if (start == NULL)
        return;
    start += strlen("```json\n");
    char *end = strstr(start, "```");
    PB_CHECK(end != NULL);
    if (end == NULL)
        return;
    *end = '\0';
    make_fixture();
    write_png("paint/front_Cs.png", 8, 4, 3, 8);
    pb_image *ks = NULL;
    pb_error err;
    PB_CHECK(pb_image_create(8, 4, 1, &ks, &err) == PB_OK);
    snprintf(path, sizeof path, "%s/paint/front_Ks.exr", g_dir);
    PB_CHECK(pb_image_write_exr(path, ks, 1, &err) == PB_OK);
    pb_image_destroy(ks);
    pb_scene *scene = NULL;
    pb_result r = read_scene_text(start, NULL, &scene, &err);
    char buf[2048];
    if (r != PB_OK)
        fprintf(stderr, "%s\n", pb_error_format(&err, buf, sizeof buf));
    PB_CHECK(r == PB_OK);
    if (scene) {
        const pb_scene_pose *pose = &scene->subdivs[0].poses[0];
        PB_CHECK(pose->view_count == 2);
        PB_CHECK(pose->views[0].width == 8 && pose->views[0].height == 4);
        PB_CHECK(pose->views[1].width == 512 && pose->views[1].height == 256);
        PB_CHECK(pose->views[0].paint[1] != NULL && pose->views[0].paint[1]->channels == 1);
        PB_CHECK_NEAR(scene->variables[0].default_value[2], 0.5, 0);
    }
    pb_scene_destroy(scene);
    unlink(path);
    remove_fixture();
}

/* Every proper prefix of a valid scene is rejected cleanly (syntax error
 * with a line inside the file), never read past its end (ASan builds). */
PB_TEST(every_prefix_fails_cleanly)
{
    make_fixture();
    size_t n = strlen(BASE_SCENE);
    char *text = malloc(n + 1);
    long lines = 1;
    for (size_t i = 0; i < n; i++)
        lines += BASE_SCENE[i] == '\n';
    for (size_t len = 0; len + 1 < n; len++) { /* the last byte is a newline */
        memcpy(text, BASE_SCENE, len);
        text[len] = '\0';
        pb_scene *scene = (pb_scene *)1;
        pb_error err;
        pb_result r = read_scene_text(text, NULL, &scene, &err);
        if (r != PB_ERR_PARSE || scene != NULL || err.line < 1 || err.line > lines) {
            fprintf(stderr, "prefix %zu: %s line %ld: %s\n", len, pb_result_string(r), err.line,
                    err.message);
            PB_CHECK(0);
            break;
        }
    }
    free(text);
    remove_fixture();
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}

/* The paint memory budget's default is half the physical memory: a scene of
 * N views of an 8192x8192 RGBA header (never decoded), N just enough to pass
 * half of this machine's memory, is refused from the headers with the
 * figures computed here independently: per view the float image (2^26
 * pixels x 16 bytes), its pyramid (16 bytes x sum of 4^k for k = 0..13) and
 * a 16384x16384 float depth map (supersampled 2x). */
PB_TEST(hardening_paint_budget_default)
{
    make_fixture();
    char png[512];
    snprintf(png, sizeof png, "%s/paint/big.png", g_dir);
    PB_CHECK(pb_hostile_png_idat(png, 8192, 8192, 4) == 0);
    const double per_view = 67108864.0 * 16 + 16.0 * (268435456.0 - 1) / 3 + 268435456.0 * 4;
    const double half = (double)sysconf(_SC_PHYS_PAGES) * (double)sysconf(_SC_PAGESIZE) / 2;
    size_t views = (size_t)(half / per_view) + 1;
    PB_CHECK(views < 4096);
    size_t size = 512 + views * 200;
    char *text = malloc(size);
    PB_CHECK(text != NULL);
    if (!text)
        return;
    size_t n =
        (size_t)snprintf(text, size,
                         "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": "
                         "3}],\n \"subdivs\": [{\"name\": \"plane\", \"mesh\": \"plane.obj\", "
                         "\"poses\": [{\"name\": \"ref\", \"views\": [\n");
    for (size_t v = 0; v < views && n < size; v++)
        n += (size_t)snprintf(text + n, size - n,
                              "%s{\"name\": \"v%zu\", \"camera\": {\"eye\": [0,0,5], \"look_at\": "
                              "[0,0,0], \"up\": [0,1,0], \"fov_y_deg\": 30}, \"paint\": {\"Cs\": "
                              "\"paint/big.png\"}}\n",
                              v ? "," : "", v);
    if (n < size)
        snprintf(text + n, size - n, "]}]}]}\n");
    pb_scene *scene = NULL;
    pb_error err;
    PB_CHECK(read_scene_text(text, NULL, &scene, &err) == PB_ERR_LIMIT);
    PB_CHECK(scene == NULL);
    char want[256], buf[2048];
    pb_error_format(&err, buf, sizeof buf);
    if (views > 1)
        snprintf(want, sizeof want, "paint needs %.1f GB for %zu views", views * per_view / 1e9,
                 views);
    else
        snprintf(want, sizeof want, "paint needs %.1f GB, over", per_view / 1e9);
    PB_CHECK_STR_CONTAINS(buf, want);
    snprintf(want, sizeof want,
             "over the paint memory budget of %.1f GB (--paint-memory, default half the physical "
             "memory)",
             half / 1e9);
    PB_CHECK_STR_CONTAINS(buf, want);
    snprintf(want, sizeof want, "scene.json: subdivs[0].poses[0].views[%zu]", views - 1);
    PB_CHECK_STR_CONTAINS(buf, want);
    /* the same scene with the budget off reads its headers and fails only in the pixels */
    pb_scene_read_options opt;
    memset(&opt, 0, sizeof opt);
    opt.paint_memory = SIZE_MAX;
    opt.flags = 0;
    PB_CHECK(read_scene_text(text, &opt, &scene, &err) != PB_ERR_LIMIT);
    pb_scene_destroy(scene);
    free(text);
    remove(png);
    remove_fixture();
}
