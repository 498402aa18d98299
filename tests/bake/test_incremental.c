/* Incremental bakes against full ones: for each kind of change (a 16x16
 * patch of one paint image, a moved camera, a moved mesh, a moved
 * occluder, a lower or higher --max-res, a variable added or removed), in
 * both sample modes and both layouts, an incremental bake over the
 * previous output gives the same bytes, every file and the manifest, as a
 * full bake of the new inputs into another directory; a paint patch
 * re-shades only the few quads whose footprint covers it, for the one
 * variable painted; a variable added is the only one shaded, a variable
 * removed shades nothing, a higher --max-res shades only the new finer
 * levels (the grid points shaded are counted against the two bakes' K
 * per quad); and the
 * depth-map cache is taken where geometry and cameras are unchanged and
 * never when a file of it is damaged or stale. */
#define _GNU_SOURCE
#include "bake_fixture.h"

#include <dirent.h>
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
    int grid; /* quads per side of the grid */
} inc_scene;

static double patched_paint(double x, double y, int c, const void *user)
{
    (void)user;
    if (x >= 200 && x < 216 && y >= 200 && y < 216)
        return c == 0 ? 0.9 : 0.05;
    return bf_paint_r(x, y, c, NULL);
}

static void write_mesh(const char *dir, int n, double bump)
{
    char path[512];
    pt_path(path, sizeof path, dir, "grid.obj");
    FILE *f = fopen(path, "w");
    if (!f)
        exit(2);
    for (int j = 0; j <= n; j++)
        for (int i = 0; i <= n; i++)
            fprintf(f, "v %.17g %.17g %.17g\n", -1.0 + 2.0 * i / n, -1.0 + 2.0 * j / n,
                    i == n / 2 && j == n / 2 ? bump : 0.0);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            int v = j * (n + 1) + i + 1;
            fprintf(f, "f %d %d %d %d\n", v, v + 1, v + n + 2, v + n + 1);
        }
    fclose(f);
}

/* The fixture's two-view scene on a finer grid (at 32 x 32 quads, about
 * 12 pixels across in the front view), with the changes of `s`. */
static pb_scene *write_scene(const char *dir, const inc_scene *s)
{
    write_mesh(dir, s->grid, s->bump);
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
    (void)st, (void)ftw;
    tree_files += type == FTW_F && !strstr(path, "/" PB_BAKE_DEPTH_CACHE_FOLDER "/");
    return 0;
}

static size_t files_in(const char *dir)
{
    tree_files = 0;
    nftw(dir, count_file, 16, FTW_PHYS);
    return tree_files;
}

/* The K of every quad of the first subdiv of bake `out` into k[], by
 * ptex (at most n); how many. */
static size_t quad_ks(const char *out, int *k, size_t n)
{
    cJSON *root = bf_manifest(out);
    const cJSON *sd = cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(root, "subdivs"), 0);
    const cJSON *quads = cJSON_GetObjectItemCaseSensitive(sd, "quads");
    size_t count = 0;
    for (const cJSON *q = quads ? quads->child : NULL; q && count < n; q = q->next)
        k[count++] = bf_int(q, 3);
    cJSON_Delete(root);
    return count;
}

enum { MAX_QUADS = GRID * GRID };

/* The grid points a bake of `vars` variables shades when it shades, of
 * each quad whose K grew from was[] to now[], only the levels it did not
 * have. */
static uint64_t points_of_new_levels(const int *was, const int *now, size_t n, size_t vars,
                                     pb_sample_mode sample)
{
    uint64_t points = 0;
    for (size_t q = 0; q < n; q++)
        for (int j = was[q] + 1; j <= now[q]; j++)
            points += vars * pb_grid_point_count(1u << j, sample);
    return points;
}

/* The quads' K before and after the change of the last same_as_full. */
static int ks_before[MAX_QUADS], ks_after[MAX_QUADS];
static size_t ks_count;
static pb_bake_stats full_stats;

/* Bakes `before` fully (as an incremental bake into an empty directory,
 * which keeps its depth maps), then `after` incrementally over it and
 * fully into another directory; 1 if both give the same files (the
 * incremental one's depth-map cache aside).  *stats: the incremental
 * bake's; full_stats the full one's, ks_before and ks_after the quads'
 * K. */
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
    o.flags = PB_BAKE_INCREMENTAL;
    pb_scene *scene = write_scene(dir, before);
    int ok = scene && bf_bake(scene, &o, out, stats);
    o.flags = 0;
    pb_scene_destroy(scene);
    ks_count = ok ? quad_ks(out, ks_before, MAX_QUADS) : 0;
    scene = write_scene(dir, after);
    ok = ok && scene && bf_bake(scene, &o, full, &full_stats);
    ok = ok && quad_ks(full, ks_after, MAX_QUADS) == ks_count;
    o.flags = PB_BAKE_INCREMENTAL;
    size_t would_shade = 0, would_reuse = 0;
    ok = ok && pb_bake_plan_reuse_count(scene, &o, out, &would_shade, &would_reuse, NULL) == PB_OK;
    ok = ok && bf_bake(scene, &o, out, stats);
    /* the count without shading is what the bake then does */
    PB_CHECK(!ok || (would_shade == stats->quads_shaded && would_reuse == stats->quads_reused));
    pb_scene_destroy(scene);
    if (!ok)
        return 0;
    fprintf(stderr,
            "incremental: %zu shaded, %zu reused of %zu; depth maps: %zu cached, %zu "
            "rendered\n",
            (size_t)stats->quads_shaded, (size_t)stats->quads_reused, (size_t)stats->quad_count,
            (size_t)stats->depth_maps_cached, (size_t)stats->depth_maps_rendered);
    return bakes_equal(out, full) && files_in(out) == files_in(full) &&
           stats->quads_shaded + stats->quads_reused == full_stats.quads_shaded;
}

static const inc_scene base = {0.5, 0.0, 0, 0, 16, 0, 0.0, GRID};

/* The per-quad layout writes a file per quad and variable: its cases bake
 * the grid at 16 x 16 quads, to keep the file count small. */
static inc_scene base_for(pb_bake_layout layout)
{
    inc_scene s = base;
    s.grid = layout == PB_BAKE_LAYOUT_PERQUAD ? 16 : GRID;
    return s;
}

static size_t baked_quads(const pb_bake_stats *st)
{
    return st->quad_count - st->hole_count;
}

/* The grid points of every level of the quad of the fewest among the
 * quads' K (ks_after) for one variable. */
static uint64_t fewest_points_per_quad(pb_sample_mode sample)
{
    uint64_t fewest = UINT64_MAX;
    for (size_t q = 0; q < ks_count; q++) {
        uint64_t points = 0;
        for (int j = 0; j <= ks_after[q]; j++)
            points += pb_grid_point_count(1u << j, sample);
        fewest = ks_after[q] >= 0 && points < fewest ? points : fewest;
    }
    return fewest;
}

/* A 16x16 patch of the front view's Cs re-shades a small part of the
 * 1024 quads, for Cs only (its m is unchanged), and of most of them only
 * the coarse levels, whose wide lookups alone reach it: fewer grid points
 * than the re-shaded quads' every level. */
static void check_patch(pb_sample_mode sample, pb_bake_layout layout)
{
    inc_scene after = base;
    after.patch = 1;
    pb_bake_stats st;
    memset(&st, 0, sizeof st);
    PB_CHECK(same_as_full(&base, &after, sample, layout, &st));
    PB_CHECK(st.quads_shaded > 0 && st.quads_shaded <= baked_quads(&st) / 10);
    PB_CHECK(st.quad_variables_shaded == st.quads_shaded);
    const uint64_t every_level = (uint64_t)st.quads_shaded * fewest_points_per_quad(sample);
    fprintf(stderr, "patch: %llu grid points shaded, %llu for every level of the re-shaded quads\n",
            (unsigned long long)st.micropolygons, (unsigned long long)every_level);
    PB_CHECK(st.micropolygons < every_level);
    /* geometry and cameras unchanged: both depth maps come from the cache */
    PB_CHECK(st.depth_maps_cached == 2 && st.depth_maps_rendered == 0);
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

/* The other kinds of change, and what each must redo. */
typedef enum change_kind {
    CAMERA_MOVED,     /* the close-up camera: what it saw or sees is re-shaded */
    MESH_MOVED,       /* a vertex: the surface and both depth maps change */
    OCCLUDER_MOVED,   /* another subdiv of the pose: what it hid or hides (the
                       * pair's hash holds every subdiv its depth map holds) */
    MAX_RES_LOWERED,  /* every quad keeps the levels it had (level j does not
                       * depend on K): nothing is shaded, no depth map needed */
    MAX_RES_RAISED,   /* the quads whose K grows shade only their new levels */
    VARIABLE_ADDED,   /* every quad is shaded, for the new variable only */
    VARIABLE_REMOVED, /* nothing is shaded; its files are gone (same_as_full
                       * counts them) */
    CHANGE_KINDS
} change_kind;

enum { ALL_SHADED, NONE_SHADED, MOSTLY_REUSED, PARTLY_REUSED, SOME_SHADED };

static const struct {
    int shading;
    size_t maps_cached, maps_rendered;
} expected[CHANGE_KINDS] = {
    {MOSTLY_REUSED, 1, 1}, /* the front view's map from the cache */
    {ALL_SHADED, 0, 2},    /* the cached maps are stale */
    {SOME_SHADED, 0, 2},   {NONE_SHADED, 0, 0}, {PARTLY_REUSED, 2, 0},
    {ALL_SHADED, 2, 0},    {NONE_SHADED, 0, 0},
};

static void check_change(change_kind kind, pb_sample_mode sample, pb_bake_layout layout)
{
    inc_scene before = base_for(layout), after = before;
    switch (kind) {
    case CAMERA_MOVED:
        after.close_eye_x = 0.55;
        break;
    case MESH_MOVED:
        after.bump = 0.05;
        break;
    case OCCLUDER_MOVED:
        before.blocker = after.blocker = 1;
        before.blocker_x = -0.5;
        after.blocker_x = -0.3;
        break;
    case MAX_RES_LOWERED:
        before.max_res = 32; /* the close view's quads at K = 5, 4 once lowered */
        break;
    case MAX_RES_RAISED: /* the close view's quads grow, the front view's stay */
        before.max_res = before.grid == GRID ? 16 : 32;
        after.max_res = 2 * before.max_res;
        break;
    case VARIABLE_ADDED:
        after.third_variable = 1;
        break;
    default:
        before.third_variable = 1;
        break;
    }
    pb_bake_stats st;
    PB_CHECK(same_as_full(&before, &after, sample, layout, &st));
    const size_t all = baked_quads(&st);
    switch (expected[kind].shading) {
    case ALL_SHADED:
        PB_CHECK(st.quads_shaded == all && st.quads_reused == 0);
        break;
    case NONE_SHADED:
        PB_CHECK(st.quads_shaded == 0 && st.quads_reused == all);
        break;
    case MOSTLY_REUSED:
        PB_CHECK(st.quads_shaded > 0 && st.quads_reused > all / 2);
        break;
    case PARTLY_REUSED:
        PB_CHECK(st.quads_shaded > 0 && st.quads_reused > 0);
        break;
    default:
        PB_CHECK(st.quads_shaded > 0);
        break;
    }
    PB_CHECK(st.depth_maps_cached == expected[kind].maps_cached &&
             st.depth_maps_rendered == expected[kind].maps_rendered);
    const size_t vars = kind == VARIABLE_ADDED ? 3 : 2;
    if (kind == VARIABLE_ADDED) { /* Cs and m reused: n alone, at every level */
        PB_CHECK(st.quad_variables_shaded == all);
        PB_CHECK(st.micropolygons * vars == full_stats.micropolygons);
    } else if (kind == MAX_RES_RAISED) { /* the levels above the old K only */
        PB_CHECK(st.quad_variables_shaded == vars * st.quads_shaded);
        PB_CHECK(st.micropolygons ==
                 points_of_new_levels(ks_before, ks_after, ks_count, vars, sample));
        PB_CHECK(st.micropolygons > 0 && st.micropolygons < full_stats.micropolygons);
    } else if (expected[kind].shading == NONE_SHADED) {
        PB_CHECK(st.quad_variables_shaded == 0 && st.micropolygons == 0);
    }
}

PB_TEST(camera_moved_centers_atlas)
{
    check_change(CAMERA_MOVED, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(camera_moved_centers_perquad)
{
    check_change(CAMERA_MOVED, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(camera_moved_vertices_atlas)
{
    check_change(CAMERA_MOVED, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(camera_moved_vertices_perquad)
{
    check_change(CAMERA_MOVED, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(mesh_moved_centers_atlas)
{
    check_change(MESH_MOVED, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(mesh_moved_centers_perquad)
{
    check_change(MESH_MOVED, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(mesh_moved_vertices_atlas)
{
    check_change(MESH_MOVED, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(mesh_moved_vertices_perquad)
{
    check_change(MESH_MOVED, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(occluder_moved_centers_atlas)
{
    check_change(OCCLUDER_MOVED, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(occluder_moved_centers_perquad)
{
    check_change(OCCLUDER_MOVED, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(occluder_moved_vertices_atlas)
{
    check_change(OCCLUDER_MOVED, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(occluder_moved_vertices_perquad)
{
    check_change(OCCLUDER_MOVED, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(max_res_lowered_centers_atlas)
{
    check_change(MAX_RES_LOWERED, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(max_res_lowered_centers_perquad)
{
    check_change(MAX_RES_LOWERED, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(max_res_lowered_vertices_atlas)
{
    check_change(MAX_RES_LOWERED, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(max_res_lowered_vertices_perquad)
{
    check_change(MAX_RES_LOWERED, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(max_res_raised_centers_atlas)
{
    check_change(MAX_RES_RAISED, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(max_res_raised_centers_perquad)
{
    check_change(MAX_RES_RAISED, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(max_res_raised_vertices_atlas)
{
    check_change(MAX_RES_RAISED, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(max_res_raised_vertices_perquad)
{
    check_change(MAX_RES_RAISED, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(variable_added_centers_atlas)
{
    check_change(VARIABLE_ADDED, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(variable_added_centers_perquad)
{
    check_change(VARIABLE_ADDED, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(variable_added_vertices_atlas)
{
    check_change(VARIABLE_ADDED, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(variable_added_vertices_perquad)
{
    check_change(VARIABLE_ADDED, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(variable_removed_centers_atlas)
{
    check_change(VARIABLE_REMOVED, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(variable_removed_centers_perquad)
{
    check_change(VARIABLE_REMOVED, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_PERQUAD);
}

PB_TEST(variable_removed_vertices_atlas)
{
    check_change(VARIABLE_REMOVED, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(variable_removed_vertices_perquad)
{
    check_change(VARIABLE_REMOVED, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_PERQUAD);
}

/* ---- a manifest of another build ------------------------------------------ */

/* Rewrites OUT's manifest with every quad hash replaced by `hash` (NULL:
 * kept) and, with drop_images, the pairs' image hashes left out: what a bake by
 * another build, whose hashes this one cannot compare, looks like.  The
 * coverage records' per-quad figures are left out too, as an earlier build
 * wrote none (and cJSON would print them rounded: it does not keep every
 * digit of a double), so reused quads are measured from their texels. */
static int rewrite_manifest(const char *out, const char *hash, int drop_images)
{
    cJSON *root = bf_manifest(out);
    const cJSON *sd;
    cJSON_ArrayForEach(sd, cJSON_GetObjectItemCaseSensitive(root, "subdivs"))
    {
        cJSON *q;
        cJSON_ArrayForEach(q, cJSON_GetObjectItemCaseSensitive(sd, "quads"))
        {
            if (hash && cJSON_IsString(cJSON_GetArrayItem(q, 6)))
                cJSON_ReplaceItemInArray(q, 6, cJSON_CreateString(hash));
        }
        cJSON *pair;
        cJSON_ArrayForEach(pair, cJSON_GetObjectItemCaseSensitive(sd, "pairs"))
        {
            if (drop_images)
                cJSON_DeleteItemFromObjectCaseSensitive(pair, "image_hashes");
        }
        cJSON *cover;
        cJSON_ArrayForEach(cover, cJSON_GetObjectItemCaseSensitive(sd, "coverage"))
        {
            cJSON_DeleteItemFromObjectCaseSensitive(cover, "quad_area");
            cJSON_DeleteItemFromObjectCaseSensitive(cover, "quad_painted");
        }
    }
    char path[700];
    snprintf(path, sizeof path, "%s/manifest.json", out);
    char *text = root ? cJSON_Print(root) : NULL;
    FILE *f = text ? fopen(path, "w") : NULL;
    int ok = f && fputs(text, f) >= 0;
    if (f)
        ok &= fclose(f) == 0;
    free(text);
    cJSON_Delete(root);
    return ok;
}

/* Quad hashes this build did not write: nothing is reused, everything is
 * shaded, and the bake is still a full one byte for byte.  Without the
 * pairs' image hashes (and with the quad hashes kept), a paint patch is
 * still found by the tiles: the same quads are shaded as with them. */
static void check_foreign_manifest(int drop_images)
{
    const char *dir = pt_temp_dir();
    char out[600], full[600];
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(full, sizeof full, "%s/full", dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.thread_count = 2;
    o.flags = PB_BAKE_INCREMENTAL;
    inc_scene after = base;
    after.patch = drop_images;
    pb_scene *scene = write_scene(dir, &base);
    pb_bake_stats st, with_images;
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    pb_scene_destroy(scene);
    scene = write_scene(dir, &after);
    if (drop_images) { /* the count with the image hashes, for comparison */
        size_t reuse = 0;
        PB_CHECK(pb_bake_plan_reuse_count(scene, &o, out, &with_images.quads_shaded, &reuse,
                                          NULL) == PB_OK);
    }
    PB_CHECK(rewrite_manifest(out, drop_images ? NULL : "0123456789abcdef", drop_images));
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    const size_t all = baked_quads(&st);
    if (drop_images)
        PB_CHECK(st.quads_shaded > 0 && st.quads_shaded == with_images.quads_shaded);
    else
        PB_CHECK(st.quads_shaded == all && st.quads_reused == 0 &&
                 st.quad_variables_shaded == 2 * all);
    o.flags = 0;
    PB_CHECK(scene && bf_bake(scene, &o, full, &st));
    PB_CHECK(bakes_equal(out, full));
    pb_scene_destroy(scene);
}

PB_TEST(foreign_quad_hashes_shade_everything)
{
    check_foreign_manifest(0);
}

PB_TEST(no_image_hashes_uses_tiles)
{
    check_foreign_manifest(1);
}

/* ---- the depth-map cache ------------------------------------------------- */

/* The path of the first depth-map cache file of bake `out` (by name), and
 * how many there are. */
static size_t first_cache_file(const char *out, char *path, size_t size)
{
    char dir[700];
    snprintf(dir, sizeof dir, "%s/%s", out, PB_BAKE_DEPTH_CACHE_FOLDER);
    DIR *d = opendir(dir);
    const struct dirent *e;
    char best[256] = "";
    size_t n = 0;
    while (d && (e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.')
            continue;
        n++;
        if (!best[0] || strcmp(e->d_name, best) < 0)
            snprintf(best, sizeof best, "%s", e->d_name);
    }
    if (d)
        closedir(d);
    snprintf(path, size, "%s/%s", dir, best);
    return n;
}

typedef struct notes {
    int count;
    char last[512];
} notes;

static void take_note(void *user, const char *file, long line, const char *message)
{
    (void)file, (void)line;
    notes *n = user;
    n->count++;
    snprintf(n->last, sizeof n->last, "%s", message);
    fprintf(stderr, "note: %s\n", message);
}

typedef enum damage { FLIP_BYTE, TRUNCATE, WRONG_HASH } damage;

/* An incremental bake keeps its depth maps; one cache file is damaged;
 * the next incremental bake (of a paint patch, so quads are shaded)
 * renders that map again (with a note naming the reason), never takes it,
 * and still equals a full bake; the file is then sound again. */
static void check_damaged_cache(damage how, const char *reason)
{
    const char *dir = pt_temp_dir();
    char out[600], full[600], full_patched[600], file[1400];
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(full, sizeof full, "%s/full", dir);
    snprintf(full_patched, sizeof full_patched, "%s/full_patched", dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.thread_count = 2;
    inc_scene patched = base;
    patched.patch = 1;
    pb_scene *scene = write_scene(dir, &patched), *before = NULL;
    pb_bake_stats st;
    PB_CHECK(scene && bf_bake(scene, &o, full_patched, &st));
    pb_scene_destroy(scene);
    scene = write_scene(dir, &base);
    PB_CHECK(scene && bf_bake(scene, &o, full, &st));
    o.flags = PB_BAKE_INCREMENTAL;
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    PB_CHECK(st.depth_maps_rendered == 2 && st.depth_maps_cached == 0);
    PB_CHECK(first_cache_file(out, file, sizeof file) == 2);
    size_t size = 0;
    unsigned char *bytes = (unsigned char *)pt_read_file(file, &size);
    PB_CHECK(bytes && size > 64);
    if (!bytes || size <= 64) {
        free(bytes);
        pb_scene_destroy(scene);
        return;
    }
    if (how == FLIP_BYTE)
        bytes[size / 2] ^= 0x10;
    else if (how == WRONG_HASH)
        bytes[16] ^= 0x01; /* the key in the header, not the file's name */
    else
        size -= 100;
    FILE *f = fopen(file, "wb");
    PB_CHECK(f && fwrite(bytes, 1, size, f) == size);
    if (f)
        fclose(f);
    free(bytes);
    before = scene;
    scene = write_scene(dir, &patched);
    notes n = {0, ""};
    o.diagnostics.warning = take_note;
    o.diagnostics.user = &n;
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    PB_CHECK(st.depth_maps_rendered == 1 && st.depth_maps_cached == 1);
    PB_CHECK(n.count == 1 && strstr(n.last, reason) && strstr(n.last, "rendered again"));
    PB_CHECK(bakes_equal(out, full_patched));
    n.count = 0;
    pb_scene_destroy(scene);
    pb_scene_destroy(before);
    scene = write_scene(dir, &base);
    PB_CHECK(scene && bf_bake(scene, &o, out, &st)); /* rewritten: taken now */
    PB_CHECK(st.quads_shaded > 0 && st.depth_maps_cached == 2 && n.count == 0);
    PB_CHECK(bakes_equal(out, full));
    pb_scene_destroy(scene);
}

PB_TEST(depth_cache_flipped_byte_rebuilt)
{
    check_damaged_cache(FLIP_BYTE, "CRC-32");
}

PB_TEST(depth_cache_truncated_rebuilt)
{
    check_damaged_cache(TRUNCATE, "truncated");
}

PB_TEST(depth_cache_wrong_hash_rebuilt)
{
    check_damaged_cache(WRONG_HASH, "other inputs");
}

/* A moved mesh makes every cached map stale: rendered again, and the new
 * bake's cache holds only the new maps (as a fresh bake's would). */
PB_TEST(depth_cache_stale_after_mesh_moved)
{
    const char *dir = pt_temp_dir();
    char out[600], fresh[600], a[1400], b[1400];
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(fresh, sizeof fresh, "%s/fresh", dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.thread_count = 2;
    o.flags = PB_BAKE_INCREMENTAL;
    pb_scene *scene = write_scene(dir, &base);
    pb_bake_stats st;
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    pb_scene_destroy(scene);
    inc_scene moved = base;
    moved.bump = 0.05;
    scene = write_scene(dir, &moved);
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    PB_CHECK(st.depth_maps_rendered == 2 && st.depth_maps_cached == 0);
    PB_CHECK(scene && bf_bake(scene, &o, fresh, &st));
    PB_CHECK(first_cache_file(out, a, sizeof a) == 2 && first_cache_file(fresh, b, sizeof b) == 2);
    PB_CHECK(strcmp(strrchr(a, '/'), strrchr(b, '/')) == 0);
    PB_CHECK(files_equal(a, b));
    pb_scene_destroy(scene);
}

/* Every quad reused: no depth map is rendered or read, and the cache is
 * carried over into the new bake whole. */
PB_TEST(depth_cache_kept_when_nothing_shaded)
{
    const char *dir = pt_temp_dir();
    char out[600], a[1400];
    snprintf(out, sizeof out, "%s/out", dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.thread_count = 2;
    o.flags = PB_BAKE_INCREMENTAL;
    pb_scene *scene = write_scene(dir, &base);
    pb_bake_stats st;
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    PB_CHECK(st.quads_shaded == 0 && st.depth_maps_cached == 0 && st.depth_maps_rendered == 0);
    PB_CHECK(first_cache_file(out, a, sizeof a) == 2);
    inc_scene patched = base;
    patched.patch = 1;
    pb_scene_destroy(scene);
    scene = write_scene(dir, &patched);
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    PB_CHECK(st.quads_shaded > 0 && st.depth_maps_cached == 2);
    pb_scene_destroy(scene);
}

/* The cache folder is the bake's, yet a user's file put into it is not:
 * the next bake refuses to replace OUT and names it. */
PB_TEST(depth_cache_stray_file_refused)
{
    const char *dir = pt_temp_dir();
    char out[600], path[1400];
    snprintf(out, sizeof out, "%s/out", dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.thread_count = 2;
    o.flags = PB_BAKE_INCREMENTAL;
    pb_scene *scene = write_scene(dir, &base);
    pb_bake_stats st;
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    o.flags = 0; /* a full bake replaces a bake with its cache */
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    o.flags = PB_BAKE_INCREMENTAL;
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    snprintf(path, sizeof path, "%s/%s/notes.txt", out, PB_BAKE_DEPTH_CACHE_FOLDER);
    FILE *f = fopen(path, "w");
    PB_CHECK(f != NULL);
    if (f)
        fclose(f);
    pb_error err;
    PB_CHECK(pb_bake_run(scene, &o, out, NULL, NULL, &st, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(strstr(err.message, ".depth-cache/notes.txt") != NULL);
    pb_scene_destroy(scene);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
