/* pb_mesh_topology_differs(): the check a pose mesh (scene reader) and
 * `paintbake render --mesh` pass before their positions pose a surface.
 * The expected messages are written out by hand from the meshes below.
 * pb_mesh_tags_differ(): the tags those callers warn about. */
#include "paintbake/mesh.h"
#include "test_util.h"

#include <stdint.h>

/* The 2 x 1 strip of quads (faces 0 1 4 3 and 1 2 5 4) and variants of it:
 *   3---4---5
 *   | 0 | 1 |
 *   0---1---2          */
static const double positions[] = {0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0, 1, 1, 0, 2, 1, 0, 3, 0, 0};
static const uint32_t strip_sizes[] = {4, 4};
static const uint32_t strip_verts[] = {0, 1, 4, 3, 1, 2, 5, 4};

static pb_mesh *make(size_t vertex_count, size_t face_count, const uint32_t *sizes,
                     const uint32_t *verts, const double *pos)
{
    pb_mesh_desc d = {0};
    d.vertex_count = vertex_count;
    d.positions = pos;
    d.face_count = face_count;
    d.face_sizes = sizes;
    d.face_vertices = verts;
    pb_mesh *m = NULL;
    pb_error err;
    pb_error_clear(&err);
    PB_CHECK(pb_mesh_create(&d, &m, &err) == PB_OK);
    if (m == NULL)
        fprintf(stderr, "  unexpected error: %s: %s\n", err.where, err.message);
    return m;
}

static pb_mesh *strip(void)
{
    return make(6, 2, strip_sizes, strip_verts, positions);
}

/* Expects `b` to differ from the strip with exactly `message`. */
static void expect_differs(pb_mesh *b, const char *message)
{
    pb_mesh *a = strip();
    if (a == NULL || b == NULL) {
        PB_CHECK(a != NULL && b != NULL);
        pb_mesh_destroy(a);
        pb_mesh_destroy(b);
        return;
    }
    char why[256];
    PB_CHECK(pb_mesh_topology_differs(a, b, "the subdiv's mesh", why, sizeof why) != 0);
    PB_CHECK(strcmp(why, message) == 0);
    if (strcmp(why, message) != 0)
        fprintf(stderr, "  why = '%s'\n  expected '%s'\n", why, message);
    pb_mesh_destroy(a);
    pb_mesh_destroy(b);
}

PB_TEST(identical_meshes_same)
{
    pb_mesh *a = strip(), *b = strip();
    char why[64] = "untouched";
    PB_CHECK(a && b && pb_mesh_topology_differs(a, b, "the subdiv's mesh", why, sizeof why) == 0);
    PB_CHECK(why[0] == '\0');
    PB_CHECK(a && pb_mesh_topology_differs(a, a, NULL, NULL, 0) == 0);
    pb_mesh_destroy(a);
    pb_mesh_destroy(b);
}

/* Positions and tags are not topology: a pose moves vertices, and takes
 * its surface's creases, corners and holes. */
PB_TEST(positions_and_tags_do_not_count)
{
    double moved[18];
    for (int i = 0; i < 18; i++)
        moved[i] = positions[i] * 2 + 1;
    const uint32_t crease[] = {1, 4};
    const float sharpness[] = {2.0f};
    const uint32_t hole[] = {1};
    pb_mesh_desc d = {0};
    d.vertex_count = 6;
    d.positions = moved;
    d.face_count = 2;
    d.face_sizes = strip_sizes;
    d.face_vertices = strip_verts;
    d.crease_count = 1;
    d.crease_vertices = crease;
    d.crease_sharpness = sharpness;
    d.corner_count = 1;
    d.corner_vertices = crease;
    d.corner_sharpness = sharpness;
    d.hole_count = 1;
    d.hole_faces = hole;
    pb_mesh_settings settings = pb_mesh_settings_default();
    settings.boundary = PB_BOUNDARY_EDGE_ONLY;
    d.settings = &settings;
    pb_mesh *a = strip(), *b = NULL;
    PB_CHECK(pb_mesh_create(&d, &b, NULL) == PB_OK);
    char why[64];
    PB_CHECK(a && b && pb_mesh_topology_differs(a, b, NULL, why, sizeof why) == 0);
    pb_mesh_destroy(a);
    pb_mesh_destroy(b);
}

PB_TEST(vertex_count_differs)
{
    /* vertex 6 is used by no face (allowed); the face count differs too,
     * and the vertex count, checked first, is what is reported */
    static const uint32_t sizes[] = {4, 4, 3};
    static const uint32_t verts[] = {0, 1, 4, 3, 1, 2, 5, 4, 1, 6, 2};
    expect_differs(make(7, 2, strip_sizes, strip_verts, positions),
                   "7 vertices, the subdiv's mesh has 6");
    expect_differs(make(7, 3, sizes, verts, positions), "7 vertices, the subdiv's mesh has 6");
}

PB_TEST(face_count_differs)
{
    /* one face: vertices 2 and 5 are left unused, so the counts of
     * vertices agree; the singular is "1 face" */
    expect_differs(make(6, 1, strip_sizes, strip_verts, positions),
                   "1 face, the subdiv's mesh has 2");
}

PB_TEST(face_size_differs)
{
    static const uint32_t sizes[] = {4, 3};
    static const uint32_t verts[] = {0, 1, 4, 3, 1, 2, 5};
    expect_differs(make(6, 2, sizes, verts, positions),
                   "face 1 has 3 vertices, in the subdiv's mesh 4");
}

PB_TEST(vertex_index_differs)
{
    /* face 1's third corner is vertex 3 instead of 5 (5 left unused) */
    static const uint32_t verts[] = {0, 1, 4, 3, 1, 2, 3, 4};
    expect_differs(make(6, 2, strip_sizes, verts, positions),
                   "face 1 (0-based) differs: its vertex 2 is 3, in the subdiv's mesh 5");
    /* the same corners, rotated: another face to a subdivision surface */
    static const uint32_t rotated[] = {1, 4, 3, 0, 1, 2, 5, 4};
    expect_differs(make(6, 2, strip_sizes, rotated, positions),
                   "face 0 (0-based) differs: its vertex 0 is 1, in the subdiv's mesh 0");
}

PB_TEST(default_name_and_truncation)
{
    static const uint32_t sizes[] = {4, 3};
    static const uint32_t verts[] = {0, 1, 4, 3, 1, 2, 5};
    pb_mesh *a = strip(), *b = make(6, 2, sizes, verts, positions);
    if (a && b) {
        char why[64];
        PB_CHECK(pb_mesh_topology_differs(a, b, NULL, why, sizeof why) != 0);
        PB_CHECK(strcmp(why, "face 1 has 3 vertices, in the other mesh 4") == 0);
        char small[8];
        memset(small, 'x', sizeof small);
        PB_CHECK(pb_mesh_topology_differs(a, b, NULL, small, sizeof small) != 0);
        PB_CHECK(strcmp(small, "face 1 ") == 0);
        PB_CHECK(pb_mesh_topology_differs(a, b, NULL, NULL, 0) != 0);
    }
    pb_mesh_destroy(a);
    pb_mesh_destroy(b);
}

/* The strip with tags: crease edges (pairs of vertices) with sharpness,
 * corners with sharpness, holes, settings. */
typedef struct tags {
    size_t creases;
    uint32_t crease_vertices[6];
    float crease_sharpness[3];
    size_t corners;
    uint32_t corner_vertices[2];
    float corner_sharpness[2];
    size_t holes;
    uint32_t hole_faces[2];
    pb_mesh_settings settings;
} tags;

static pb_mesh *tagged(const tags *t)
{
    pb_mesh_desc d = {0};
    d.vertex_count = 6;
    d.positions = positions;
    d.face_count = 2;
    d.face_sizes = strip_sizes;
    d.face_vertices = strip_verts;
    d.crease_count = t->creases;
    d.crease_vertices = t->crease_vertices;
    d.crease_sharpness = t->crease_sharpness;
    d.corner_count = t->corners;
    d.corner_vertices = t->corner_vertices;
    d.corner_sharpness = t->corner_sharpness;
    d.hole_count = t->holes;
    d.hole_faces = t->hole_faces;
    d.settings = &t->settings;
    pb_mesh *m = NULL;
    PB_CHECK(pb_mesh_create(&d, &m, NULL) == PB_OK);
    return m;
}

/* The tags every case starts from: creases 0-1 (sharpness 2) and 4-5 (3),
 * corners 0 (1) and 2 (4), hole 1, default settings. */
static tags base_tags(void)
{
    /* past the counts: a third crease 1-4 (0.5) and a second hole 0, for
     * the cases that raise a count */
    tags t = {2,      {0, 1, 4, 5, 1, 4},        {2.0f, 3.0f, 0.5f}, 2, {0, 2}, {1.0f, 4.0f}, 1,
              {1, 0}, pb_mesh_settings_default()};
    return t;
}

/* Expects pb_mesh_tags_differ(base, t) to be `expected`, either way round. */
static void expect_tags(const tags *t, int expected, const char *what)
{
    tags b = base_tags();
    pb_mesh *ma = tagged(&b), *mb = tagged(t);
    if (ma && mb) {
        int ab = pb_mesh_tags_differ(ma, mb) != 0, ba = pb_mesh_tags_differ(mb, ma) != 0;
        if (ab != expected || ba != expected)
            fprintf(stderr, "  %s: differ %d / %d, expected %d\n", what, ab, ba, expected);
        PB_CHECK(ab == expected && ba == expected);
        /* tags are not topology */
        PB_CHECK(pb_mesh_topology_differs(ma, mb, NULL, NULL, 0) == 0);
    }
    pb_mesh_destroy(ma);
    pb_mesh_destroy(mb);
}

PB_TEST(tags_same)
{
    tags t = base_tags();
    expect_tags(&t, 0, "identical");
    pb_mesh *a = tagged(&t), *plain = strip(), *plain2 = strip();
    PB_CHECK(a && pb_mesh_tags_differ(a, a) == 0);
    PB_CHECK(plain && plain2 && pb_mesh_tags_differ(plain, plain2) == 0);
    PB_CHECK(a && plain && pb_mesh_tags_differ(a, plain) != 0);
    pb_mesh_destroy(a);
    pb_mesh_destroy(plain);
    pb_mesh_destroy(plain2);
    /* the default settings spelled out are the defaults */
    t.settings.boundary = PB_BOUNDARY_EDGE_AND_CORNER;
    t.settings.crease_method = PB_CREASE_UNIFORM;
    t.settings.triangles = PB_TRIANGLES_CATMARK;
    expect_tags(&t, 0, "defaults given as values");
}

/* Creases and corners are sets: listed in another order, a crease's edge
 * the other way round, the surface is the same. */
PB_TEST(tags_order_does_not_count)
{
    tags t = base_tags();
    const uint32_t creases[] = {5, 4, 1, 0};
    const float crease_sharpness[] = {3.0f, 2.0f};
    memcpy(t.crease_vertices, creases, sizeof creases);
    memcpy(t.crease_sharpness, crease_sharpness, sizeof crease_sharpness);
    t.corner_vertices[0] = 2;
    t.corner_vertices[1] = 0;
    t.corner_sharpness[0] = 4.0f;
    t.corner_sharpness[1] = 1.0f;
    expect_tags(&t, 0, "reordered");
    /* the same prefix, then the rest reordered */
    tags u = base_tags();
    u.creases = 3;
    tags v = u;
    const uint32_t rest[] = {0, 1, 4, 1, 5, 4};
    const float rest_sharpness[] = {2.0f, 0.5f, 3.0f};
    memcpy(v.crease_vertices, rest, sizeof rest);
    memcpy(v.crease_sharpness, rest_sharpness, sizeof rest_sharpness);
    pb_mesh *a = tagged(&u), *b = tagged(&v);
    PB_CHECK(a && b && pb_mesh_tags_differ(a, b) == 0);
    /* ... but not the same edges with their sharpness swapped */
    v.crease_sharpness[1] = 3.0f;
    v.crease_sharpness[2] = 0.5f;
    pb_mesh *c = tagged(&v);
    PB_CHECK(a && c && pb_mesh_tags_differ(a, c) != 0);
    pb_mesh_destroy(a);
    pb_mesh_destroy(b);
    pb_mesh_destroy(c);
}

PB_TEST(tags_differ)
{
    tags t = base_tags();
    t.crease_sharpness[1] = 3.5f;
    expect_tags(&t, 1, "crease sharpness");
    t = base_tags();
    t.crease_vertices[2] = 1; /* 4-5 -> 1-2 */
    t.crease_vertices[3] = 2;
    expect_tags(&t, 1, "crease edge");
    t = base_tags();
    t.creases = 3; /* adds 1-4 */
    expect_tags(&t, 1, "a crease more");
    t = base_tags();
    t.creases = 1;
    expect_tags(&t, 1, "a crease fewer");
    t = base_tags();
    t.corner_vertices[1] = 5;
    expect_tags(&t, 1, "corner vertex");
    t = base_tags();
    t.corner_sharpness[0] = 1.5f;
    expect_tags(&t, 1, "corner sharpness");
    t = base_tags();
    t.corners = 1;
    expect_tags(&t, 1, "a corner fewer");
    t = base_tags();
    t.hole_faces[0] = 0;
    expect_tags(&t, 1, "hole face");
    t = base_tags();
    t.holes = 2; /* faces 1 and 0 */
    expect_tags(&t, 1, "a hole more");
    t = base_tags();
    t.holes = 0;
    expect_tags(&t, 1, "no hole");
    t = base_tags();
    t.settings.boundary = PB_BOUNDARY_EDGE_ONLY;
    expect_tags(&t, 1, "boundary");
    t = base_tags();
    t.settings.crease_method = PB_CREASE_CHAIKIN;
    expect_tags(&t, 1, "crease method");
    t = base_tags();
    t.settings.triangles = PB_TRIANGLES_SMOOTH;
    expect_tags(&t, 1, "triangles");
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
