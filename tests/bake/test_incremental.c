/* Incremental bakes against full ones: for each kind of change (a 16x16
 * patch of one paint image, a moved camera, a moved mesh, another
 * --max-res, a variable added or removed), an incremental bake over the
 * previous output gives the same bytes, every file and the manifest, as a
 * full bake of the new inputs into another directory, and a paint patch
 * re-shades only the few quads whose footprint covers it. */
#define _GNU_SOURCE
#include "bake_fixture.h"

#include <ftw.h>

enum { GRID = 32, FRONT = 512, CLOSE = 256 };

typedef struct inc_scene {
    double close_eye_x; /* the close-up view's camera */
    double bump;        /* z of the grid's centre vertex */
    int patch;          /* a 16x16 patch at (200, 200) of front.png */
    int third_variable; /* a variable "n" painted by the front view */
    int max_res;
    /* an occluder-only square of half side 0.2 at z = 1, x = blocker_x, in
     * the grid's pose: it hides part of the grid from the front view */
    int blocker;
    double blocker_x;
} inc_scene;

static double patched_paint(double x, double y, int c, const void *user)
{
    (void)user;
    if (x >= 200 && x < 216 && y >= 200 && y < 216)
        return c == 0 ? 0.9 : 0.05;
    return bf_paint_r(x, y, c, NULL);
}

static void write_mesh(const char *dir, double bump)
{
    char path[512];
    pt_path(path, sizeof path, dir, "grid.obj");
    FILE *f = fopen(path, "w");
    if (!f)
        exit(2);
    for (int j = 0; j <= GRID; j++)
        for (int i = 0; i <= GRID; i++)
            fprintf(f, "v %.17g %.17g %.17g\n", -1.0 + 2.0 * i / GRID, -1.0 + 2.0 * j / GRID,
                    i == GRID / 2 && j == GRID / 2 ? bump : 0.0);
    for (int j = 0; j < GRID; j++)
        for (int i = 0; i < GRID; i++) {
            int v = j * (GRID + 1) + i + 1;
            fprintf(f, "f %d %d %d %d\n", v, v + 1, v + GRID + 2, v + GRID + 1);
        }
    fclose(f);
}

/* The fixture's two-view scene on a finer grid (quads about 12 pixels
 * across in the front view), with the changes of `s`. */
static pb_scene *write_scene(const char *dir, const inc_scene *s)
{
    write_mesh(dir, s->bump);
    const double at[3] = {s->blocker_x, 0.0, 1.0};
    pt_write_grid_obj(dir, "blocker.obj", 2, 0.2, 0.0, at);
    pt_write_image(dir, "front.png", FRONT, FRONT, 3, s->patch ? patched_paint : bf_paint_r, NULL,
                   1);
    pt_write_image(dir, "front_m.exr", FRONT, FRONT, 1, bf_paint_m, NULL, 0);
    pt_write_image(dir, "close.png", CLOSE, CLOSE, 3, bf_paint_r, NULL, 1);
    char json[4096];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3, "
             "\"default\": [0.1, 0.2, 0.3]}, {\"name\": \"m\", \"channels\": 1}%s],\n"
             " \"subdivs\": [{\"name\": \"grid\", \"mesh\": \"grid.obj\", \"poses\": [{\"name\": "
             "\"ref\", \"views\": [\n"
             "  {\"name\": \"front\", \"camera\": {\"eye\": [0,0,5], \"look_at\": [0,0,0], "
             "\"up\": [0,1,0], \"fov_y_deg\": 30}, \"paint\": {\"Cs\": \"front.png\", \"m\": "
             "\"front_m.exr\"%s}},\n"
             "  {\"name\": \"close\", \"camera\": {\"eye\": [%.17g,0,5], \"look_at\": "
             "[%.17g,0,0], \"up\": [0,1,0], \"fov_y_deg\": 10}, \"paint\": {\"Cs\": "
             "\"close.png\"}}]}]}%s],\n"
             " \"options\": {\"feather\": {\"start_deg\": 30, \"end_deg\": 70}, \"occlusion\": "
             "{\"bias\": 0.002, \"filter\": 3}, \"composite\": \"blend\", \"max_resolution\": "
             "%d}}\n",
             s->third_variable ? ", {\"name\": \"n\", \"channels\": 1}" : "",
             s->third_variable ? ", \"n\": \"front_m.exr\"" : "", s->close_eye_x, s->close_eye_x,
             s->blocker ? ",\n  {\"name\": \"blocker\", \"mesh\": \"blocker.obj\", "
                          "\"occluder_only\": true, \"poses\": [{\"name\": \"ref\", "
                          "\"views\": []}]}"
                        : "",
             s->max_res);
    return pt_read_scene_file(pt_write_scene_json(dir, json));
}

static size_t tree_files;
static int count_file(const char *path, const struct stat *st, int type, struct FTW *ftw)
{
    (void)path, (void)st, (void)ftw;
    tree_files += type == FTW_F;
    return 0;
}

static size_t files_in(const char *dir)
{
    tree_files = 0;
    nftw(dir, count_file, 16, FTW_PHYS);
    return tree_files;
}

/* Bakes `before` fully, then `after` incrementally over it and fully into
 * another directory; 1 if both give the same files.  *stats: the
 * incremental bake's. */
static int same_as_full(const inc_scene *before, const inc_scene *after, pb_sample_mode sample,
                        pb_bake_layout layout, pb_bake_stats *stats)
{
    const char *dir = pt_temp_dir();
    char out[600], full[600];
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(full, sizeof full, "%s/full", dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.sample = sample;
    o.layout = layout;
    o.thread_count = 2;
    pb_scene *scene = write_scene(dir, before);
    int ok = scene && bf_bake(scene, &o, out, stats);
    pb_scene_destroy(scene);
    scene = write_scene(dir, after);
    pb_bake_stats full_stats;
    ok = ok && scene && bf_bake(scene, &o, full, &full_stats);
    o.flags = PB_BAKE_INCREMENTAL;
    size_t would_shade = 0, would_reuse = 0;
    ok = ok && pb_bake_plan_reuse_count(scene, &o, out, &would_shade, &would_reuse, NULL) == PB_OK;
    ok = ok && bf_bake(scene, &o, out, stats);
    /* the count without shading is what the bake then does */
    PB_CHECK(!ok || (would_shade == stats->quads_shaded && would_reuse == stats->quads_reused));
    pb_scene_destroy(scene);
    if (!ok)
        return 0;
    fprintf(stderr, "incremental: %zu shaded, %zu reused of %zu\n", (size_t)stats->quads_shaded,
            (size_t)stats->quads_reused, (size_t)stats->quad_count);
    return bakes_equal(out, full) && files_in(out) == files_in(full) &&
           stats->quads_shaded + stats->quads_reused == full_stats.quads_shaded;
}

static const inc_scene base = {0.5, 0.0, 0, 0, 16, 0, 0.0};

/* A 16x16 patch re-shades a small part of the 1024 quads. */
static void check_patch(pb_sample_mode sample, pb_bake_layout layout)
{
    inc_scene after = base;
    after.patch = 1;
    pb_bake_stats st;
    PB_CHECK(same_as_full(&base, &after, sample, layout, &st));
    PB_CHECK(st.quads_shaded > 0 && st.quads_shaded <= GRID * GRID / 10);
}

PB_TEST(patch_centers_atlas)
{
    check_patch(PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(patch_centers_perquad)
{
    check_patch(PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(patch_vertices_atlas)
{
    check_patch(PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(patch_vertices_perquad)
{
    check_patch(PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_PERQUAD);
}

/* The close-up camera moves: what it saw or sees is re-shaded, the rest of
 * the grid is reused. */
PB_TEST(camera_moved)
{
    inc_scene after = base;
    after.close_eye_x = 0.55;
    pb_bake_stats st;
    PB_CHECK(same_as_full(&base, &after, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS, &st));
    PB_CHECK(st.quads_shaded > 0 && st.quads_reused > GRID * GRID / 2);
}

/* A moved vertex changes the surface and the depth maps (occlusion):
 * every quad is shaded again, in both sample modes. */
PB_TEST(mesh_moved)
{
    inc_scene after = base;
    after.bump = 0.05;
    pb_bake_stats st;
    PB_CHECK(same_as_full(&base, &after, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS, &st));
    PB_CHECK(st.quads_shaded == GRID * GRID && st.quads_reused == 0);
    PB_CHECK(same_as_full(&base, &after, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS, &st));
    PB_CHECK(st.quads_shaded == GRID * GRID);
}

/* A lower --max-res: quads whose K did not change are reused. */
PB_TEST(max_res_lowered)
{
    inc_scene before = base, after = base;
    before.max_res = 32; /* the close view's quads at K = 5, 4 once lowered */
    pb_bake_stats st;
    PB_CHECK(same_as_full(&before, &after, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS, &st));
    PB_CHECK(st.quads_reused > GRID * GRID / 2 && st.quads_shaded > 0);
    PB_CHECK(same_as_full(&after, &before, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS, &st));
    PB_CHECK(st.quads_reused > GRID * GRID / 2 && st.quads_shaded > 0);
}

/* A variable added, then removed: the same files as a full bake, none
 * left over from the old one. */
PB_TEST(variable_added_and_removed)
{
    inc_scene more = base;
    more.third_variable = 1;
    pb_bake_stats st;
    PB_CHECK(same_as_full(&base, &more, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS, &st));
    PB_CHECK(same_as_full(&more, &base, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS, &st));
}

/* Another subdiv of the pose moves: the front view's depth map changes,
 * so the grid's quads it hid or now hides are shaded again (the pair's
 * hash holds the geometry of every subdiv its depth map holds), and the
 * result is the full bake's. */
static void check_occluder(pb_sample_mode sample, pb_bake_layout layout)
{
    inc_scene before = base, after = base;
    before.blocker = after.blocker = 1;
    before.blocker_x = -0.5;
    after.blocker_x = -0.3;
    pb_bake_stats st;
    PB_CHECK(same_as_full(&before, &after, sample, layout, &st));
    PB_CHECK(st.quads_shaded > 0);
}

PB_TEST(occluder_moved_centers_atlas)
{
    check_occluder(PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(occluder_moved_centers_perquad)
{
    check_occluder(PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(occluder_moved_vertices_atlas)
{
    check_occluder(PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(occluder_moved_vertices_perquad)
{
    check_occluder(PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_PERQUAD);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
