/* pb_bake_status_check against what an incremental bake then does: the
 * changes it names (a paint patch in a known 32x32 tile, a moved mesh) and
 * its count of quads to re-shade equal to the quads the incremental bake
 * shades; the inputs-only mode; its errors. */
#define _GNU_SOURCE
#include "bake_fixture.h"

enum { GRID = 16, FRONT = 256, CLOSE = 128, MAX_RES = 16, FRONT_TILES = 64 /* of 32x32 */ };

/* bf_paint_r with an 8x8 patch at (40, 40): inside tile (1, 1) only. */
static double patched_paint(double x, double y, int c, const void *user)
{
    if (x >= 40 && x < 48 && y >= 40 && y < 48)
        return c == 0 ? 0.9 : 0.05;
    return bf_paint_r(x, y, c, user);
}

typedef struct status_case {
    const char *dir;
    char out[600];
    pb_bake_options o;
} status_case;

/* The fixture's scene baked into dir/out. */
static int setup(status_case *c)
{
    c->dir = pt_temp_dir();
    snprintf(c->out, sizeof c->out, "%s/out", c->dir);
    memset(&c->o, 0, sizeof c->o);
    c->o.thread_count = 2;
    pb_scene *scene = pt_read_scene_file(bf_write_scene(c->dir, GRID, FRONT, CLOSE, 0.0, MAX_RES));
    pb_bake_stats st;
    int ok = scene && bf_bake(scene, &c->o, c->out, &st);
    pb_scene_destroy(scene);
    return ok;
}

static pb_scene *read_again(const status_case *c)
{
    char path[700];
    snprintf(path, sizeof path, "%s/scene.json", c->dir);
    return pt_read_scene_file(path);
}

static int status_of(const pb_scene *scene, const char *out, uint32_t flags, pb_bake_status *st)
{
    pb_bake_status_options so;
    memset(&so, 0, sizeof so);
    so.flags = flags;
    so.thread_count = 2;
    pb_error err;
    pb_result r = pb_bake_status_check(scene, out, &so, st, &err);
    if (r != PB_OK) {
        char buf[2048];
        fprintf(stderr, "status: %s\n", pb_error_format(&err, buf, sizeof buf));
    }
    return r == PB_OK;
}

/* The quads an incremental bake of `scene` over the case's bake shades. */
static size_t incremental_shades(status_case *c, const pb_scene *scene)
{
    c->o.flags = PB_BAKE_INCREMENTAL;
    pb_bake_stats st;
    PB_CHECK(bf_bake(scene, &c->o, c->out, &st));
    return st.quads_shaded;
}

PB_TEST(up_to_date)
{
    status_case c;
    PB_CHECK(setup(&c));
    pb_scene *scene = read_again(&c);
    pb_bake_status st = {0};
    PB_CHECK(scene && status_of(scene, c.out, 0, &st));
    PB_CHECK(st.up_to_date && st.change_count == 0 && st.quads_counted);
    PB_CHECK_NEAR(st.quad_count, (size_t)(GRID * GRID), 0);
    PB_CHECK_NEAR(st.quads_to_shade, 0, 0);
    pb_bake_status_free(&st);
    pb_scene_destroy(scene);
}

/* A patch inside one tile of the front view's Cs: that change alone, and
 * the count the incremental bake then shades. */
PB_TEST(paint_patch)
{
    status_case c;
    PB_CHECK(setup(&c));
    pt_write_image(c.dir, "front.png", FRONT, FRONT, 3, patched_paint, NULL, 1);
    pb_scene *scene = read_again(&c);
    pb_bake_status st = {0};
    PB_CHECK(scene && status_of(scene, c.out, 0, &st));
    PB_CHECK(!st.up_to_date);
    PB_CHECK_NEAR(st.change_count, 1, 0);
    static const pb_bake_change none;
    const pb_bake_change *ch = st.change_count ? &st.changes[0] : &none;
    PB_CHECK(ch->kind == PB_BAKE_CHANGE_PAINT && ch->pose && ch->view && ch->variable);
    PB_CHECK_STR_CONTAINS(ch->pose, "ref");
    PB_CHECK_STR_CONTAINS(ch->view, "front");
    PB_CHECK_STR_CONTAINS(ch->variable, "Cs");
    PB_CHECK_STR_CONTAINS(ch->subdiv, "grid");
    PB_CHECK_NEAR(ch->tiles, 1, 0);
    PB_CHECK_NEAR(ch->tile_count, FRONT_TILES, 0);
    PB_CHECK(st.quads_to_shade > 0 && st.quads_to_shade < GRID * GRID / 4);
    pb_bake_status inputs;
    PB_CHECK(status_of(scene, c.out, PB_BAKE_STATUS_INPUTS_ONLY, &inputs));
    PB_CHECK(!inputs.up_to_date && !inputs.quads_counted && inputs.change_count == 1);
    PB_CHECK(inputs.change_count && inputs.changes[0].kind == PB_BAKE_CHANGE_PAINT &&
             inputs.changes[0].tiles == 1);
    PB_CHECK_NEAR(incremental_shades(&c, scene), st.quads_to_shade, 0);
    pb_bake_status_free(&inputs);
    pb_bake_status_free(&st);
    PB_CHECK(status_of(scene, c.out, 0, &st) && st.up_to_date);
    pb_bake_status_free(&st);
    pb_scene_destroy(scene);
}

/* A moved control mesh: the mesh named, every quad re-shaded. */
PB_TEST(mesh_moved)
{
    status_case c;
    PB_CHECK(setup(&c));
    const double offset[3] = {0, 0, 0.01};
    pt_write_grid_obj(c.dir, "grid.obj", GRID, 1.0, 0.0, offset);
    pb_scene *scene = read_again(&c);
    pb_bake_status st = {0};
    PB_CHECK(scene && status_of(scene, c.out, 0, &st));
    PB_CHECK(st.change_count >= 1 && st.changes[0].kind == PB_BAKE_CHANGE_MESH);
    PB_CHECK_STR_CONTAINS(st.change_count ? st.changes[0].file : NULL, "grid.obj");
    for (size_t i = 1; i < st.change_count; i++) /* the pose is the mesh: its pairs moved */
        PB_CHECK(st.changes[i].kind == PB_BAKE_CHANGE_VIEW_GEOMETRY);
    PB_CHECK_NEAR(st.quads_to_shade, (size_t)(GRID * GRID), 0);
    PB_CHECK_NEAR(incremental_shades(&c, scene), st.quads_to_shade, 0);
    pb_bake_status_free(&st);
    pb_scene_destroy(scene);
}

/* `text` with "width" and "height" `side` given to view `view`, into out;
 * 0 if it has no such view. */
static int with_size(char *out, size_t size, const char *text, const char *view, int side)
{
    char key[64];
    snprintf(key, sizeof key, "{\"name\": \"%s\"", view);
    const char *at = strstr(text, key);
    if (!at)
        return 0;
    snprintf(out, size, "%.*s{\"width\": %d, \"height\": %d, %s", (int)(at - text), text, side,
             side, at + 1);
    return 1;
}

/* Errors: a scene read without its images, a directory without a bake. */
PB_TEST(errors)
{
    status_case c;
    PB_CHECK(setup(&c));
    char path[700];
    snprintf(path, sizeof path, "%s/scene.json", c.dir);
    size_t size = 0;
    char *text = pt_read_file(path, &size), once[8192], twice[8192];
    /* the views sized, so that the scene reads without its images */
    int sized = text && with_size(once, sizeof once, text, "front", FRONT) &&
                with_size(twice, sizeof twice, once, "close", CLOSE);
    PB_CHECK(sized);
    free(text);
    pt_write_text(c.dir, "scene.json", sized ? twice : "");
    pb_scene_read_options ro;
    memset(&ro, 0, sizeof ro);
    ro.flags = PB_SCENE_READ_NO_IMAGES;
    pb_scene *bare = NULL;
    pb_error err;
    PB_CHECK(pb_scene_read(path, &ro, &bare, &err) == PB_OK);
    pb_bake_status st;
    PB_CHECK(pb_bake_status_check(bare, c.out, NULL, &st, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK_STR_CONTAINS(err.message, "without its paint images");
    pb_scene_destroy(bare);
    pb_scene *scene = read_again(&c);
    PB_CHECK(pb_bake_status_check(scene, c.dir, NULL, &st, &err) == PB_ERR_IO);
    PB_CHECK_STR_CONTAINS(err.file, "manifest.json");
    PB_CHECK(st.change_count == 0 && st.changes == NULL);
    char *recorded = NULL;
    PB_CHECK(pb_bake_recorded_scene(c.out, &recorded, &err) == PB_OK);
    PB_CHECK(recorded && strcmp(recorded, path) == 0); /* as given to the scene reader */
    free(recorded);
    pb_scene_destroy(scene);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
