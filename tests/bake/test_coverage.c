/* The coverage report of a bake against analytic values: a plane one view
 * sees whole is 100% painted; a plane half outside the view's image about
 * 50%, within the width of one texel and of the image's edge; a quad hidden
 * behind the plane is the one quad unreached.  An incremental bake that
 * reuses some quads reports exactly what a full bake of the same inputs
 * does; a bake without the record (an older build's) still opens; a bad
 * record is refused naming the manifest and the JSON path; and `paintbake
 * bake` and `paintbake info` print the same lines. */
#define _GNU_SOURCE
#include "bake_fixture.h"

#include <paintbake/sampler.h>
#include <sys/wait.h>

/* At depth 5 a 30-degree view sees [-H, H] of the plane z = 0. */
#define HALF_VIEW (5.0 * 0.26794919243112270) /* 5 tan 15 degrees */
enum { IMAGE = 128 };

/* An n x n grid over [-1,1]^2 at z = 0 (faces 0 .. n^2-1), and with
 * `hidden` one more quad [-0.25,0.25]^2 at z = -1, behind the grid. */
static void write_mesh(const char *dir, int n, int hidden)
{
    char path[512];
    pt_path(path, sizeof path, dir, "plane.obj");
    FILE *f = fopen(path, "w");
    if (!f)
        exit(2);
    for (int j = 0; j <= n; j++)
        for (int i = 0; i <= n; i++)
            fprintf(f, "v %.17g %.17g 0\n", -1.0 + 2.0 * i / n, -1.0 + 2.0 * j / n);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            int v = j * (n + 1) + i + 1;
            fprintf(f, "f %d %d %d %d\n", v, v + 1, v + n + 2, v + n + 1);
        }
    if (hidden) {
        int v = (n + 1) * (n + 1) + 1;
        fprintf(f, "v -0.25 -0.25 -1\nv 0.25 -0.25 -1\nv 0.25 0.25 -1\nv -0.25 0.25 -1\n");
        fprintf(f, "f %d %d %d %d\n", v, v + 1, v + 2, v + 3);
    }
    fclose(f);
}

/* A view looking down -z from (x, 0, 5), painting Cs. */
static int put_view(char *json, size_t size, const char *name, double x)
{
    return snprintf(json, size,
                    "{\"name\": \"%s\", \"camera\": {\"eye\": [%.17g,0,5], \"look_at\": "
                    "[%.17g,0,0], \"up\": [0,1,0], \"fov_y_deg\": 30}, \"paint\": {\"Cs\": "
                    "\"paint.png\"}}",
                    name, x, x);
}

/* The plane scene with views at the x of eyes[0 .. count), max_resolution
 * 16; written into `dir` and read. */
static pb_scene *plane_scene(const char *dir, int n, int hidden, const double *eyes, int count)
{
    static const float grey[3] = {0.5f, 0.5f, 0.5f};
    write_mesh(dir, n, hidden);
    pt_write_image(dir, "paint.png", IMAGE, IMAGE, 3, pt_const_fn, grey, 1);
    char json[4096], views[2048];
    size_t used = 0;
    for (int i = 0; i < count; i++) {
        char name[16];
        snprintf(name, sizeof name, "v%d", i);
        if (i)
            used += (size_t)snprintf(views + used, sizeof views - used, ", ");
        used += (size_t)put_view(views + used, sizeof views - used, name, eyes[i]);
    }
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3}],"
             " \"subdivs\": [{\"name\": \"plane\", \"mesh\": \"plane.obj\", \"poses\": "
             "[{\"name\": \"ref\", \"views\": [%s]}]}],"
             " \"options\": {\"feather\": {\"start_deg\": 30, \"end_deg\": 70}, \"occlusion\": "
             "{\"bias\": 0.002, \"filter\": 3}, \"max_resolution\": 16}}",
             views);
    return pt_read_scene(dir, json);
}

/* Bakes `scene` into dir/name and reads its coverage (NULL on failure). */
static pb_bake_coverage *bake_with(const pb_scene *scene, const char *dir, const char *name,
                                   const pb_bake_options *options, pb_bake_stats *stats)
{
    char out[512];
    pt_path(out, sizeof out, dir, name);
    pb_bake_options o = *options;
    if (!scene || !bf_bake(scene, &o, out, stats))
        return NULL;
    pb_bake_coverage *c = NULL;
    pb_error err;
    if (pb_bake_coverage_read(out, &c, &err) != PB_OK) {
        char buf[2048];
        fprintf(stderr, "coverage: %s\n", pb_error_format(&err, buf, sizeof buf));
        return NULL;
    }
    return c;
}

static pb_bake_coverage *bake_coverage(const pb_scene *scene, const char *dir, const char *name,
                                       uint32_t flags, pb_bake_stats *stats)
{
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.thread_count = 2;
    o.flags = flags;
    return bake_with(scene, dir, name, &o, stats);
}

PB_TEST(plane_fully_seen_is_all_painted)
{
    const char *dir = pt_temp_dir();
    const double eye = 0.0;
    pb_scene *scene = plane_scene(dir, 2, 0, &eye, 1);
    pb_bake_coverage *c = bake_coverage(scene, dir, "out", 0, NULL);
    PB_CHECK(c != NULL && c->recorded && c->count == 1);
    if (c && c->count == 1) {
        const pb_bake_coverage_entry *e = &c->entries[0];
        PB_CHECK(strcmp(e->subdiv, "plane") == 0 && strcmp(e->variable, "Cs") == 0);
        PB_CHECK_NEAR(e->area, 4.0, 4e-3); /* the limit surface of a flat 2 x 2 grid */
        PB_CHECK(e->painted_share == 1.0 && e->painted_area == e->area);
        PB_CHECK(e->unreached_count == 0);
    }
    pb_bake_coverage_free(c);
    pb_scene_destroy(scene);
}

PB_TEST(plane_half_outside_the_image_is_half_painted)
{
    const char *dir = pt_temp_dir();
    /* the image covers x in [0, 2H]: the half x > 0 of the plane */
    const double eye = HALF_VIEW;
    pb_scene *scene = plane_scene(dir, 4, 0, &eye, 1);
    pb_bake_coverage *c = bake_coverage(scene, dir, "out", 0, NULL);
    PB_CHECK(c != NULL && c->count == 1);
    if (c && c->count == 1) {
        const pb_bake_coverage_entry *e = &c->entries[0];
        /* Quads are 0.5 wide with K >= 3 where painted (2^3 texels at
         * least): the 0.5 threshold may fall one texel column (0.5 / 8
         * wide, 2 high) either side of x = 0, and the image's edge (its
         * mip footprint and the 3-texel occlusion filter) about 2 pixels
         * of 2H / 128 each side. */
        const double texel = 0.5 / 8.0, edge = 2.0 * (2.0 * HALF_VIEW / IMAGE);
        const double tol = (texel + edge) * 2.0 / 4.0;
        fprintf(stderr, "half: share %.6f (tolerance %.4f)\n", e->painted_share, tol);
        PB_CHECK_NEAR(e->painted_share, 0.5, tol);
        /* the 8 quads of x < 0 see no paint; the 8 of x > 0 all some */
        PB_CHECK(e->unreached_count == 8);
        for (size_t i = 0; i < e->unreached_count; i++)
            PB_CHECK(e->unreached[i].face % 4 < 2 && e->unreached[i].quad == 0 &&
                     e->unreached[i].ptex == e->unreached[i].face);
    }
    pb_bake_coverage_free(c);
    pb_scene_destroy(scene);
}

PB_TEST(quad_behind_the_plane_is_unreached)
{
    const char *dir = pt_temp_dir();
    const double eye = 0.0;
    pb_scene *scene = plane_scene(dir, 2, 1, &eye, 1);
    pb_bake_coverage *c = bake_coverage(scene, dir, "out", 0, NULL);
    PB_CHECK(c != NULL && c->count == 1);
    if (c && c->count == 1) {
        const pb_bake_coverage_entry *e = &c->entries[0];
        PB_CHECK(e->unreached_count == 1);
        PB_CHECK(e->unreached_count == 1 && e->unreached[0].ptex == 4 &&
                 e->unreached[0].face == 4 && e->unreached[0].quad == 0);
        PB_CHECK_NEAR(e->area, 4.25, 4.25e-3);
        PB_CHECK_NEAR(e->painted_share, 4.0 / 4.25, 1e-3);
    }
    pb_bake_coverage_free(c);
    pb_scene_destroy(scene);
}

/* Vertices (texels on the quad's corners, half and quarter cells at its
 * borders), the per-quad layout and uint8 data weigh the same area and find
 * the same quad unreached; one thread gives what two do. */
PB_TEST(vertices_perquad_uint8_weigh_the_same)
{
    const char *dir = pt_temp_dir();
    const double eye = 0.0;
    pb_scene *scene = plane_scene(dir, 2, 1, &eye, 1);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.sample = PB_SAMPLE_VERTICES;
    o.layout = PB_BAKE_LAYOUT_PERQUAD;
    o.data = PB_TEXTURE_UINT8;
    o.thread_count = 1;
    pb_bake_coverage *c = bake_with(scene, dir, "out", &o, NULL);
    PB_CHECK(c != NULL && c->count == 1);
    if (c && c->count == 1) {
        const pb_bake_coverage_entry *e = &c->entries[0];
        PB_CHECK_NEAR(e->area, 4.25, 4.25e-3);
        PB_CHECK_NEAR(e->painted_share, 4.0 / 4.25, 1e-3);
        PB_CHECK(e->unreached_count == 1 && e->unreached[0].ptex == 4);
    }
    pb_bake_coverage_free(c);
    pb_scene_destroy(scene);
}

static int same_coverage(const pb_bake_coverage *a, const pb_bake_coverage *b)
{
    if (!a || !b || a->count != b->count)
        return 0;
    for (size_t i = 0; i < a->count; i++) {
        const pb_bake_coverage_entry *x = &a->entries[i], *y = &b->entries[i];
        if (x->area != y->area || x->painted_area != y->painted_area ||
            x->unreached_count != y->unreached_count)
            return 0;
        for (size_t q = 0; q < x->unreached_count; q++)
            if (x->unreached[q].ptex != y->unreached[q].ptex)
                return 0;
    }
    return 1;
}

PB_TEST(incremental_reports_what_a_full_bake_does)
{
    const char *dir = pt_temp_dir();
    /* first the left view only; then a second view paints x > 0.5, so the
     * quads of x < 0 are reused and the others shaded again */
    const double eyes[2] = {-HALF_VIEW, HALF_VIEW + 0.5};
    pb_scene *first = plane_scene(dir, 4, 1, eyes, 1);
    pb_bake_coverage *before = bake_coverage(first, dir, "inc", 0, NULL);
    pb_scene_destroy(first);
    pb_scene *second = plane_scene(dir, 4, 1, eyes, 2);
    pb_bake_stats stats;
    memset(&stats, 0, sizeof stats);
    pb_bake_coverage *inc = bake_coverage(second, dir, "inc", PB_BAKE_INCREMENTAL, &stats);
    pb_bake_coverage *full = bake_coverage(second, dir, "full", 0, NULL);
    fprintf(stderr, "incremental: %zu reused, %zu shaded\n", stats.quads_reused,
            stats.quads_shaded);
    PB_CHECK(stats.quads_reused > 0 && stats.quads_shaded > 0);
    PB_CHECK(before && full && full->count == 1 &&
             full->entries[0].painted_area > before->entries[0].painted_area);
    PB_CHECK(same_coverage(inc, full));
    char a[512], b[512];
    pt_path(a, sizeof a, dir, "inc");
    pt_path(b, sizeof b, dir, "full");
    PB_CHECK(bakes_equal(a, b)); /* the manifests, their coverage tables included */
    pb_bake_coverage_free(before);
    pb_bake_coverage_free(inc);
    pb_bake_coverage_free(full);
    pb_scene_destroy(second);
}

/* Rewrites out/manifest.json with `edit` applied to subdiv 0's parsed object. */
static void edit_manifest(const char *out, void (*edit)(cJSON *subdiv))
{
    cJSON *root = bf_manifest(out);
    PB_CHECK(root != NULL);
    if (!root)
        return;
    edit(cJSON_GetArrayItem(cJSON_GetObjectItem(root, "subdivs"), 0));
    char *text = cJSON_Print(root);
    pt_write_text(out, "manifest.json", text);
    free(text);
    cJSON_Delete(root);
}

static void drop_coverage(cJSON *subdiv)
{
    cJSON_DeleteItemFromObject(subdiv, "coverage");
}

static void paint_too_much(cJSON *subdiv)
{
    cJSON *rec = cJSON_GetArrayItem(cJSON_GetObjectItem(subdiv, "coverage"), 0);
    cJSON_ReplaceItemInObject(rec, "painted_area", cJSON_CreateNumber(99.0));
}

static void unreached_unordered(cJSON *subdiv)
{
    cJSON *rec = cJSON_GetArrayItem(cJSON_GetObjectItem(subdiv, "coverage"), 0);
    const int ids[2] = {3, 1};
    cJSON_ReplaceItemInObject(rec, "unreached", cJSON_CreateIntArray(ids, 2));
}

PB_TEST(bake_without_the_record_still_opens)
{
    const char *dir = pt_temp_dir();
    const double eye = 0.0;
    pb_scene *scene = plane_scene(dir, 2, 0, &eye, 1);
    pb_bake_coverage *c = bake_coverage(scene, dir, "out", 0, NULL);
    pb_bake_coverage_free(c);
    char out[512];
    pt_path(out, sizeof out, dir, "out");
    edit_manifest(out, drop_coverage);
    pb_sampler *s = NULL;
    pb_error err;
    PB_CHECK(pb_sampler_open(out, NULL, &s, &err) == PB_OK);
    pb_sampler_close(s);
    c = NULL;
    PB_CHECK(pb_bake_coverage_read(out, &c, &err) == PB_OK && c && !c->recorded && c->count == 0);
    pb_bake_coverage_free(c);
    /* an incremental bake over it reuses every quad and records coverage again */
    pb_bake_stats stats;
    c = bake_coverage(scene, dir, "out", PB_BAKE_INCREMENTAL, &stats);
    PB_CHECK(c && c->recorded && c->count == 1 && c->entries[0].painted_share == 1.0);
    PB_CHECK(stats.quads_reused == 4 && stats.quads_shaded == 0);
    pb_bake_coverage_free(c);
    pb_scene_destroy(scene);
}

static void check_refused(void (*edit)(cJSON *subdiv), const char *where, const char *message)
{
    const char *dir = pt_temp_dir();
    const double eye = HALF_VIEW;
    pb_scene *scene = plane_scene(dir, 2, 0, &eye, 1);
    pb_bake_coverage_free(bake_coverage(scene, dir, "out", 0, NULL));
    pb_scene_destroy(scene);
    char out[512];
    pt_path(out, sizeof out, dir, "out");
    edit_manifest(out, edit);
    pb_sampler *s = NULL;
    pb_error err;
    PB_CHECK(pb_sampler_open(out, NULL, &s, &err) == PB_ERR_INVALID_INPUT);
    char buf[2048];
    pb_error_format(&err, buf, sizeof buf);
    fprintf(stderr, "refused: %s\n", buf);
    PB_CHECK_STR_CONTAINS(buf, "manifest.json");
    PB_CHECK_STR_CONTAINS(err.where, where);
    PB_CHECK_STR_CONTAINS(err.message, message);
    pb_bake_coverage *c = NULL;
    PB_CHECK(pb_bake_coverage_read(out, &c, &err) == PB_ERR_INVALID_INPUT && c == NULL);
}

PB_TEST(painted_area_over_area_is_refused)
{
    check_refused(paint_too_much, "subdivs[0].coverage[0].painted_area",
                  "painted_area 99 is not in [0, area");
}

PB_TEST(unreached_out_of_order_is_refused)
{
    check_refused(unreached_unordered, "subdivs[0].coverage[0].unreached[1]",
                  "ptex 1 after 3: unreached quads are listed in ascending order");
}

/* Runs `paintbake ARGS` in `dir`; its standard output, and the status. */
static char *run_cli(const char *dir, const char *args, int *status)
{
    char out[512], cmd[2048];
    pt_path(out, sizeof out, dir, "cli.txt");
    snprintf(cmd, sizeof cmd, "cd '%s' && '%s' %s > '%s'", dir, PB_CLI_PATH, args, out);
    int rc = system(cmd);
    *status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    return pt_read_file(out, NULL);
}

PB_TEST(bake_and_info_print_the_report)
{
    const char *dir = pt_temp_dir();
    const double eye = 0.0;
    pb_scene_destroy(plane_scene(dir, 2, 1, &eye, 1));
    int status = -1;
    char *bake = run_cli(dir, "bake scene.json -o out --quiet", &status);
    PB_CHECK(status == 0 && bake != NULL);
    char *info = run_cli(dir, "info out", &status);
    PB_CHECK(status == 0 && info != NULL);
    if (bake && info) {
        /* the summary line first, unchanged, then one line per subdiv and variable */
        PB_CHECK(strncmp(bake, "baked 5 quads (5 shaded, 0 reused, 0 holes)", 43) == 0);
        const char *line = "coverage plane Cs: 94.1% of area painted; 1 quad unreached "
                           "(face/quad 4/0)\n";
        PB_CHECK_STR_CONTAINS(bake, line);
        PB_CHECK_STR_CONTAINS(info, line);
        const char *nl = strchr(bake, '\n');
        PB_CHECK(nl && strcmp(nl + 1, line) == 0);
    }
    free(bake);
    free(info);
}

PB_TEST(report_names_the_first_quads_then_counts)
{
    const char *dir = pt_temp_dir();
    const double eye = HALF_VIEW;
    pb_scene_destroy(plane_scene(dir, 4, 1, &eye, 1));
    int status = -1;
    char *bake = run_cli(dir, "bake scene.json -o out --quiet", &status);
    PB_CHECK(status == 0 && bake != NULL);
    /* 2 of 4.25 painted: 47.05...%, rounded down; 9 unreached, 8 named */
    if (bake)
        PB_CHECK_STR_CONTAINS(bake, "coverage plane Cs: 47.0% of area painted; 9 quads unreached "
                                    "(face/quad 0/0, 1/0, 4/0, 5/0, 8/0, 9/0, 12/0, 13/0, ...)\n");
    free(bake);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
