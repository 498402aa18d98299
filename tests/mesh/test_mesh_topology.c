/* pb_mesh_topology_differs(): the check a pose mesh (scene reader) and
 * `paintbake render --mesh` pass before their positions pose a surface.
 * The expected messages are written out by hand from the meshes below. */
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
    d.settings.boundary = PB_BOUNDARY_EDGE_ONLY;
    d.settings.boundary_source = PB_SETTING_TAG;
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

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
