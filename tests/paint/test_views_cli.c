/* `paintbake views`: one image per view of the asset with every subdiv in
 * it, and the object-id image beside it.  Two planes under an orthographic
 * camera looking down -Z (64 px over 4 units: 16 px a unit, so world
 * (x, y) is pixel (16 (x + 2), 16 (2 - y))): `far` at z = 0 over [-1,1]^2
 * and `near` at z = 1 over [0,1]^2, which hides a quarter of it.  The id
 * image holds near's id where both project, far's where only far does, and
 * 0 elsewhere; the combined image equals the per-subdiv images (the
 * --per-subdiv layout) wherever the other subdiv is absent; the PNGs are
 * checked against their header bytes (PNG's IHDR) as well as read back. */
#include "paint_fixture.h"
#include "test_util.h"

#include <paintbake/image.h>
#include <sys/stat.h>
#include <sys/wait.h>

static void write_scene(const char *dir, int near_occluder)
{
    const double zero[3] = {0, 0, 0}, near_offset[3] = {0.5, 0.5, 1.0};
    pt_write_grid_obj(dir, "far.obj", 4, 1.0, 0.0, zero);
    pt_write_grid_obj(dir, "near.obj", 2, 0.5, 0.0, near_offset);
    char json[2048];
    snprintf(json, sizeof json,
             "{\"paintbake\": 2, \"variables\": [{\"name\": \"m\", \"channels\": 1}],\n"
             " \"subdivs\": [{\"name\": \"far\", \"mesh\": \"far.obj\"},\n"
             "  {\"name\": \"near\", \"mesh\": \"near.obj\"%s}],\n"
             " \"poses\": [{\"name\": \"ref\", \"views\": [{\"name\": \"top\", \"width\": 64, "
             "\"height\": 64, \"camera\": {\"projection\": \"orthographic\", \"eye\": [0,0,5], "
             "\"look_at\": [0,0,0], \"ortho_height\": 4}}]}]}\n",
             near_occluder ? ", \"occluder_only\": true" : "");
    pt_write_scene_json(dir, json);
}

static int run_views(const char *dir, const char *args)
{
    char cmd[2048];
    snprintf(cmd, sizeof cmd, "cd '%s' && '%s' views scene.json %s > views.txt 2>&1", dir,
             PB_CLI_PATH, args);
    int rc = system(cmd);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

static pb_image *read_image(const char *dir, const char *name)
{
    char path[512];
    pt_path(path, sizeof path, dir, name);
    pb_image *image = NULL;
    pb_error err;
    if (pb_image_read(path, NULL, &image, &err) != PB_OK)
        fprintf(stderr, "%s: %s\n", path, err.message);
    return image;
}

/* The bit depth and colour type of a PNG (IHDR bytes 24 and 25). */
static void png_format(const char *dir, const char *name, int *bits, int *color_type)
{
    char path[512];
    pt_path(path, sizeof path, dir, name);
    size_t size = 0;
    unsigned char *data = (unsigned char *)pt_read_file(path, &size);
    *bits = *color_type = -1;
    if (data && size > 26 && memcmp(data + 12, "IHDR", 4) == 0) {
        *bits = data[24];
        *color_type = data[25];
    }
    free(data);
}

/* The id at world (x, y). */
static uint32_t id_at(const pb_image *ids, double x, double y)
{
    uint32_t col = (uint32_t)(16.0 * (x + 2.0)), row = (uint32_t)(16.0 * (2.0 - y));
    return (uint32_t)lrintf(ids->pixels[(size_t)row * ids->width + col] * 65535.0f);
}

PB_TEST(object_id_names_the_nearest_subdiv)
{
    const char *dir = pt_temp_dir();
    write_scene(dir, 0);
    PB_CHECK(run_views(dir, "-o out --object-id") == 0);
    int bits = 0, type = 0;
    png_format(dir, "out/ref/top.id.png", &bits, &type);
    PB_CHECK(bits == 16 && type == 0); /* 16-bit gray */
    png_format(dir, "out/ref/top.png", &bits, &type);
    PB_CHECK(bits == 8 && type == 4); /* 8-bit gray + alpha */
    pb_image *ids = read_image(dir, "out/ref/top.id.png");
    PB_CHECK(ids != NULL && ids->channels == 1 && ids->width == 64 && ids->height == 64);
    if (!ids)
        return;
    PB_CHECK(id_at(ids, 0.5, 0.5) == 2); /* both project: near */
    PB_CHECK(id_at(ids, 0.9, 0.1) == 2);
    PB_CHECK(id_at(ids, -0.5, -0.5) == 1); /* only far */
    PB_CHECK(id_at(ids, 0.5, -0.5) == 1);
    PB_CHECK(id_at(ids, -0.5, 0.5) == 1);
    PB_CHECK(id_at(ids, 1.5, 1.5) == 0); /* nothing */
    PB_CHECK(id_at(ids, -1.5, 0.0) == 0);
    /* every pixel holds one of the three */
    for (size_t p = 0; p < (size_t)64 * 64; p++) {
        float id = ids->pixels[p] * 65535.0f;
        PB_CHECK(id == 0.0f || fabsf(id - 1.0f) < 1e-3f || fabsf(id - 2.0f) < 1e-3f);
    }
    pb_image_destroy(ids);

    char legend_path[512];
    pt_path(legend_path, sizeof legend_path, dir, "out/ref/top.id.json");
    char *legend = pt_read_file(legend_path, NULL);
    PB_CHECK(legend != NULL);
    if (legend) {
        PB_CHECK_STR_CONTAINS(legend, "{\"image\": \"top.id.png\", \"pose\": \"ref\", \"view\": "
                                      "\"top\", \"background\": 0,");
        PB_CHECK_STR_CONTAINS(legend, "{\"id\": 1, \"subdiv\": \"far\", \"occluder_only\": false}");
        PB_CHECK_STR_CONTAINS(legend,
                              "{\"id\": 2, \"subdiv\": \"near\", \"occluder_only\": false}");
    }
    free(legend);
}

PB_TEST(combined_image_equals_each_subdiv_where_alone)
{
    const char *dir = pt_temp_dir();
    write_scene(dir, 0);
    PB_CHECK(run_views(dir, "-o out") == 0);
    PB_CHECK(run_views(dir, "-o per --per-subdiv") == 0);
    char id_path[512];
    struct stat st;
    pt_path(id_path, sizeof id_path, dir, "out/ref/top.id.png");
    PB_CHECK(stat(id_path, &st) != 0); /* no id image without --object-id */
    pb_image *all = read_image(dir, "out/ref/top.png");
    pb_image *far = read_image(dir, "per/far/ref/top.png");
    pb_image *near = read_image(dir, "per/near/ref/top.png");
    PB_CHECK(all && far && near);
    if (!all || !far || !near)
        return;
    size_t far_only = 0, near_only = 0, empty = 0;
    for (size_t p = 0; p < (size_t)64 * 64; p++) {
        const float *a = all->pixels + 2 * p, *f = far->pixels + 2 * p, *n = near->pixels + 2 * p;
        if (n[1] == 0.0f && f[1] == 0.0f) {
            PB_CHECK(a[1] == 0.0f);
            empty++;
        } else if (n[1] == 0.0f) {
            PB_CHECK(a[0] == f[0] && a[1] == f[1]);
            far_only++;
        } else if (f[1] == 0.0f) {
            PB_CHECK(a[0] == n[0] && a[1] == n[1]);
            near_only++;
        }
    }
    /* far covers 32 x 32 pixels, near 16 x 16 of them; near is inside far */
    PB_CHECK(far_only >= 32 * 32 - 18 * 18 && empty >= 64 * 64 - 34 * 34);
    PB_CHECK(near_only == 0);
    /* where near hides far, the combined image is near's */
    const size_t both = (size_t)24 * 64 + 40; /* world (0.5, 0.5) */
    PB_CHECK(all->pixels[2 * both] == near->pixels[2 * both]);
    PB_CHECK(all->pixels[2 * both + 1] == 1.0f);
    pb_image_destroy(all);
    pb_image_destroy(far);
    pb_image_destroy(near);
}

/* An occluder is drawn flat grey (0.25 linear, sRGB-encoded), and is in the
 * id image and the legend like any subdiv. */
PB_TEST(occluder_is_flat_grey)
{
    const char *dir = pt_temp_dir();
    write_scene(dir, 1);
    PB_CHECK(run_views(dir, "-o out --object-id") == 0);
    pb_image *all = read_image(dir, "out/ref/top.png");
    pb_image *ids = read_image(dir, "out/ref/top.id.png");
    PB_CHECK(all && ids);
    if (all && ids) {
        const float grey = roundf(pb_linear_to_srgb(0.25f) * 255.0f) / 255.0f;
        size_t flat = 0;
        for (size_t p = 0; p < (size_t)64 * 64; p++)
            if (lrintf(ids->pixels[p] * 65535.0f) == 2 && all->pixels[2 * p + 1] == 1.0f) {
                PB_CHECK_NEAR(all->pixels[2 * p], grey, 1e-6);
                flat++;
            }
        PB_CHECK(flat >= 15 * 15);
        PB_CHECK(id_at(ids, 0.5, 0.5) == 2);
    }
    pb_image_destroy(all);
    pb_image_destroy(ids);
    char legend_path[512];
    pt_path(legend_path, sizeof legend_path, dir, "out/ref/top.id.json");
    char *legend = pt_read_file(legend_path, NULL);
    PB_CHECK(legend != NULL);
    if (legend)
        PB_CHECK_STR_CONTAINS(legend, "{\"id\": 2, \"subdiv\": \"near\", \"occluder_only\": true}");
    free(legend);
}

PB_TEST(object_id_with_per_subdiv_is_a_usage_error)
{
    const char *dir = pt_temp_dir();
    write_scene(dir, 0);
    PB_CHECK(run_views(dir, "-o out --object-id --per-subdiv") == 2);
    char out[512];
    struct stat st;
    pt_path(out, sizeof out, dir, "out");
    PB_CHECK(stat(out, &st) != 0);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
