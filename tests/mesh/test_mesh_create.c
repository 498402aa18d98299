/* pb_mesh_create(): validation through the description API.  Expected
 * values are written out by hand from the descriptions below (and, for
 * what is accepted, from what OpenSubdiv's Far factory accepts). */
#include "paintbake/mesh.h"
#include "test_util.h"

#include <stdint.h>

/* A 2 x 1 strip of quads:
 *   3---4---5
 *   | 0 | 1 |
 *   0---1---2          */
static const double strip_positions[] = {0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0, 1, 1, 0, 2, 1, 0};
static const uint32_t strip_sizes[] = {4, 4};
static const uint32_t strip_verts[] = {0, 1, 4, 3, 1, 2, 5, 4};

static pb_mesh_desc strip_desc(void)
{
    pb_mesh_desc d = {0};
    d.vertex_count = 6;
    d.positions = strip_positions;
    d.face_count = 2;
    d.face_sizes = strip_sizes;
    d.face_vertices = strip_verts;
    return d;
}

/* Runs pb_mesh_create on `d`, expecting failure with `code`. */
static void expect_error(const pb_mesh_desc *d, pb_result code, const char *where,
                         const char *phrase)
{
    pb_mesh *m = (pb_mesh *)1;
    pb_error err;
    pb_error_clear(&err);
    pb_result r = pb_mesh_create(d, &m, &err);
    PB_CHECK(r == code);
    PB_CHECK(err.code == code);
    PB_CHECK(m == NULL);
    PB_CHECK(err.line == 0);
    if (where != NULL)
        PB_CHECK(strcmp(err.where, where) == 0);
    if (where != NULL && strcmp(err.where, where) != 0)
        fprintf(stderr, "  where = '%s', expected '%s'\n", err.where, where);
    PB_CHECK_STR_CONTAINS(err.message, phrase);
}

static pb_mesh *expect_ok(const pb_mesh_desc *d)
{
    pb_mesh *m = NULL;
    pb_error err;
    pb_error_clear(&err);
    pb_result r = pb_mesh_create(d, &m, &err);
    PB_CHECK(r == PB_OK);
    if (r != PB_OK)
        fprintf(stderr, "  unexpected error: %s: %s\n", err.where, err.message);
    return m;
}

PB_TEST(strip_copied_exactly)
{
    pb_mesh_desc d = strip_desc();
    pb_mesh *m = expect_ok(&d);
    if (!m)
        return;
    PB_CHECK(m->vertex_count == 6);
    PB_CHECK(m->face_count == 2);
    PB_CHECK(m->face_offsets[0] == 0 && m->face_offsets[1] == 4 && m->face_offsets[2] == 8);
    PB_CHECK(pb_mesh_face_size(m, 0) == 4 && pb_mesh_face_size(m, 1) == 4);
    for (int i = 0; i < 8; i++)
        PB_CHECK(m->face_vertices[i] == strip_verts[i]);
    for (int i = 0; i < 18; i++)
        PB_CHECK(m->positions[i] == strip_positions[i]);
    PB_CHECK(m->positions != strip_positions);
    PB_CHECK(m->crease_count == 0 && m->corner_count == 0 && m->hole_count == 0);
    pb_mesh_destroy(m);
}

PB_TEST(zero_settings_mean_defaults)
{
    pb_mesh_desc d = strip_desc();
    pb_mesh *m = expect_ok(&d);
    if (!m)
        return;
    PB_CHECK(m->settings.boundary == PB_BOUNDARY_EDGE_AND_CORNER);
    PB_CHECK(m->settings.crease_method == PB_CREASE_UNIFORM);
    PB_CHECK(m->settings.triangles == PB_TRIANGLES_CATMARK);
    PB_CHECK(m->settings_stated == 0);
    pb_mesh_destroy(m);
}

PB_TEST(explicit_settings_kept)
{
    pb_mesh_desc d = strip_desc();
    const pb_mesh_settings settings = {PB_BOUNDARY_NONE, PB_CREASE_CHAIKIN, PB_TRIANGLES_SMOOTH};
    d.settings = &settings;
    pb_mesh *m = expect_ok(&d);
    if (!m)
        return;
    PB_CHECK(m->settings.boundary == PB_BOUNDARY_NONE);
    PB_CHECK(m->settings.crease_method == PB_CREASE_CHAIKIN);
    PB_CHECK(m->settings.triangles == PB_TRIANGLES_SMOOTH);
    pb_mesh_destroy(m);
}

PB_TEST(err_invalid_setting)
{
    pb_mesh_desc d = strip_desc();
    pb_mesh_settings settings = pb_mesh_settings_default();
    settings.boundary = (pb_boundary_interp)7;
    d.settings = &settings;
    expect_error(&d, PB_ERR_INVALID_INPUT, "settings", "boundary");
}

PB_TEST(err_null_arguments)
{
    pb_mesh_desc d = strip_desc();
    pb_error err;
    PB_CHECK(pb_mesh_create(NULL, &(pb_mesh *){NULL}, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(pb_mesh_create(&d, NULL, &err) == PB_ERR_INVALID_ARGUMENT);
    d.positions = NULL;
    expect_error(&d, PB_ERR_INVALID_ARGUMENT, "", "positions");
    d = strip_desc();
    d.crease_count = 1;
    expect_error(&d, PB_ERR_INVALID_ARGUMENT, "", "crease");
    pb_mesh_destroy(NULL);
}

PB_TEST(err_empty_mesh)
{
    pb_mesh_desc d = strip_desc();
    d.face_count = 0;
    expect_error(&d, PB_ERR_INVALID_INPUT, "", "no faces");
    d = strip_desc();
    d.vertex_count = 0;
    expect_error(&d, PB_ERR_INVALID_INPUT, "", "no vertices");
}

PB_TEST(err_vertex_index_out_of_range)
{
    static const uint32_t verts[] = {0, 1, 4, 3, 1, 2, 6, 4};
    pb_mesh_desc d = strip_desc();
    d.face_vertices = verts;
    expect_error(&d, PB_ERR_INVALID_INPUT, "face 1", "vertex index 6 out of range");
}

PB_TEST(err_face_too_small)
{
    static const uint32_t sizes[] = {4, 2, 2};
    pb_mesh_desc d = strip_desc();
    d.face_count = 3;
    d.face_sizes = sizes;
    expect_error(&d, PB_ERR_INVALID_INPUT, "face 1", "face 1 has 2 vertices");
}

PB_TEST(err_face_repeats_vertex)
{
    static const uint32_t verts[] = {0, 1, 4, 3, 1, 2, 5, 1};
    pb_mesh_desc d = strip_desc();
    d.face_vertices = verts;
    expect_error(&d, PB_ERR_INVALID_INPUT, "face 1", "repeats vertex 1");
}

/* Faces above 16 vertices take the per-vertex stamp path. */
PB_TEST(err_large_face_repeats_vertex)
{
    enum { N = 40 };
    double positions[3 * N];
    uint32_t verts[N], sizes[1] = {N};
    for (int i = 0; i < N; i++) {
        positions[3 * i] = cos(i * 6.283185307179586 / N);
        positions[3 * i + 1] = sin(i * 6.283185307179586 / N);
        positions[3 * i + 2] = 0;
        verts[i] = (uint32_t)i;
    }
    pb_mesh_desc d = {0};
    d.vertex_count = N;
    d.positions = positions;
    d.face_count = 1;
    d.face_sizes = sizes;
    d.face_vertices = verts;
    pb_mesh *m = expect_ok(&d);
    PB_CHECK(m && pb_mesh_face_size(m, 0) == N);
    pb_mesh_destroy(m);
    verts[33] = 7;
    expect_error(&d, PB_ERR_INVALID_INPUT, "face 0", "repeats vertex 7");
}

PB_TEST(err_nonfinite_coordinate)
{
    double positions[18];
    memcpy(positions, strip_positions, sizeof positions);
    positions[7] = NAN;
    pb_mesh_desc d = strip_desc();
    d.positions = positions;
    expect_error(&d, PB_ERR_INVALID_INPUT, "vertex 2", "non-finite");
    positions[7] = -INFINITY;
    expect_error(&d, PB_ERR_INVALID_INPUT, "vertex 2", "non-finite");
}

PB_TEST(err_coordinate_near_1e308)
{
    double positions[18];
    memcpy(positions, strip_positions, sizeof positions);
    positions[7] = -1e308;
    pb_mesh_desc d = strip_desc();
    d.positions = positions;
    expect_error(&d, PB_ERR_INVALID_INPUT, "vertex 2", "too large");
}

PB_TEST(creases_merged_and_clamped)
{
    /* Edge 1-4 is shared by both faces; 4-1 names the same edge. */
    static const uint32_t cv[] = {1, 4, 0, 1, 4, 1, 2, 5};
    static const float cs[] = {2.0f, -3.0f, 4.5f, 12.0f};
    pb_mesh_desc d = strip_desc();
    d.crease_count = 4;
    d.crease_vertices = cv;
    d.crease_sharpness = cs;
    pb_mesh *m = expect_ok(&d);
    if (!m)
        return;
    PB_CHECK(m->crease_count == 3);
    PB_CHECK(m->crease_vertices[0] == 1 && m->crease_vertices[1] == 4);
    PB_CHECK(m->crease_sharpness[0] == 4.5f); /* the later value wins */
    PB_CHECK(m->crease_vertices[2] == 0 && m->crease_vertices[3] == 1);
    PB_CHECK(m->crease_sharpness[1] == 0.0f); /* negative clamps to 0 */
    PB_CHECK(m->crease_vertices[4] == 2 && m->crease_vertices[5] == 5);
    PB_CHECK(m->crease_sharpness[2] == 12.0f); /* infinite, kept as given */
    pb_mesh_destroy(m);
}

PB_TEST(err_crease_not_an_edge)
{
    /* 0-4 is a diagonal of face 0, not an edge. */
    static const uint32_t cv[] = {0, 1, 0, 4};
    static const float cs[] = {1.0f, 1.0f};
    pb_mesh_desc d = strip_desc();
    d.crease_count = 2;
    d.crease_vertices = cv;
    d.crease_sharpness = cs;
    expect_error(&d, PB_ERR_INVALID_INPUT, "crease 1 (vertices 0-4)", "not an edge of any face");
}

PB_TEST(err_crease_self_loop)
{
    static const uint32_t cv[] = {3, 3};
    static const float cs[] = {1.0f};
    pb_mesh_desc d = strip_desc();
    d.crease_count = 1;
    d.crease_vertices = cv;
    d.crease_sharpness = cs;
    expect_error(&d, PB_ERR_INVALID_INPUT, "crease 0 (vertices 3-3)", "not an edge");
}

PB_TEST(err_crease_vertex_out_of_range)
{
    static const uint32_t cv[] = {5, 6};
    static const float cs[] = {1.0f};
    pb_mesh_desc d = strip_desc();
    d.crease_count = 1;
    d.crease_vertices = cv;
    d.crease_sharpness = cs;
    expect_error(&d, PB_ERR_INVALID_INPUT, "crease 0 (vertices 5-6)", "vertex 6 out of range");
}

PB_TEST(err_crease_nan_sharpness)
{
    static const uint32_t cv[] = {0, 1};
    static const float cs[] = {NAN};
    pb_mesh_desc d = strip_desc();
    d.crease_count = 1;
    d.crease_vertices = cv;
    d.crease_sharpness = cs;
    expect_error(&d, PB_ERR_INVALID_INPUT, "crease 0 (vertices 0-1)", "NaN");
}

PB_TEST(corners_merged_and_clamped)
{
    static const uint32_t cv[] = {0, 5, 0};
    static const float cs[] = {1.0f, -1.0f, 3.0f};
    pb_mesh_desc d = strip_desc();
    d.corner_count = 3;
    d.corner_vertices = cv;
    d.corner_sharpness = cs;
    pb_mesh *m = expect_ok(&d);
    if (!m)
        return;
    PB_CHECK(m->corner_count == 2);
    PB_CHECK(m->corner_vertices[0] == 0 && m->corner_sharpness[0] == 3.0f);
    PB_CHECK(m->corner_vertices[1] == 5 && m->corner_sharpness[1] == 0.0f);
    pb_mesh_destroy(m);
}

PB_TEST(err_corner_bad)
{
    static const uint32_t cv[] = {0, 6};
    static const float cs[] = {1.0f, 1.0f};
    pb_mesh_desc d = strip_desc();
    d.corner_count = 2;
    d.corner_vertices = cv;
    d.corner_sharpness = cs;
    expect_error(&d, PB_ERR_INVALID_INPUT, "corner 1 (vertex 6)", "out of range");
    static const float nan_cs[] = {NAN, 1.0f};
    static const uint32_t ok_cv[] = {0, 1};
    d.corner_vertices = ok_cv;
    d.corner_sharpness = nan_cs;
    expect_error(&d, PB_ERR_INVALID_INPUT, "corner 0 (vertex 0)", "NaN");
}

PB_TEST(holes_sorted_unique)
{
    static const uint32_t holes[] = {1, 0, 1, 1};
    pb_mesh_desc d = strip_desc();
    d.hole_count = 4;
    d.hole_faces = holes;
    pb_mesh *m = expect_ok(&d);
    if (!m)
        return;
    PB_CHECK(m->hole_count == 2);
    PB_CHECK(m->hole_faces[0] == 0 && m->hole_faces[1] == 1);
    pb_mesh_destroy(m);
}

PB_TEST(err_hole_out_of_range)
{
    static const uint32_t holes[] = {1, 2};
    pb_mesh_desc d = strip_desc();
    d.hole_count = 2;
    d.hole_faces = holes;
    expect_error(&d, PB_ERR_INVALID_INPUT, "hole 1 (face 2)", "out of range");
}

PB_TEST(err_counts_overflow)
{
    pb_mesh_desc d = strip_desc();
    d.vertex_count = SIZE_MAX / 2;
    expect_error(&d, PB_ERR_LIMIT, NULL, "vertices");
    d = strip_desc();
    d.vertex_count = (size_t)UINT32_MAX + 1;
    expect_error(&d, PB_ERR_LIMIT, NULL, "uint32");
    d = strip_desc();
    d.face_count = SIZE_MAX;
    expect_error(&d, PB_ERR_LIMIT, NULL, "faces");
    /* Face sizes whose sum overflows uint32: caught before any vertex is read. */
    static const uint32_t sizes[] = {0x80000000u, 0x80000000u};
    d = strip_desc();
    d.face_sizes = sizes;
    expect_error(&d, PB_ERR_LIMIT, "face 1", "overflow");
    d = strip_desc();
    d.crease_count = SIZE_MAX / 4;
    d.crease_vertices = strip_verts;
    d.crease_sharpness = (const float *)strip_positions;
    expect_error(&d, PB_ERR_LIMIT, NULL, "creases");
}

/* Non-manifold topology OpenSubdiv accepts: all are valid meshes. */
PB_TEST(nonmanifold_edge_three_faces)
{
    /* Three quads around the edge 0-1. */
    static const double p[] = {0, 0,  0, 1, 0,  0, 0, 1, 0, 1, 1, 0,
                               0, -1, 0, 1, -1, 0, 0, 0, 1, 1, 0, 1};
    static const uint32_t sizes[] = {4, 4, 4};
    static const uint32_t verts[] = {0, 1, 3, 2, 1, 0, 4, 5, 0, 1, 7, 6};
    static const uint32_t cv[] = {1, 0};
    static const float cs[] = {2.0f};
    pb_mesh_desc d = {0};
    d.vertex_count = 8;
    d.positions = p;
    d.face_count = 3;
    d.face_sizes = sizes;
    d.face_vertices = verts;
    d.crease_count = 1;
    d.crease_vertices = cv;
    d.crease_sharpness = cs;
    pb_mesh *m = expect_ok(&d);
    PB_CHECK(m && m->face_count == 3 && m->crease_count == 1);
    pb_mesh_destroy(m);
}

PB_TEST(nonmanifold_edge_same_direction)
{
    /* Two quads both use 0->1 in the same direction (inconsistent orientation). */
    static const double p[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 1, -1, 0, 0, -1, 0};
    static const uint32_t sizes[] = {4, 4};
    static const uint32_t verts[] = {0, 1, 2, 3, 0, 1, 4, 5};
    pb_mesh_desc d = {0};
    d.vertex_count = 6;
    d.positions = p;
    d.face_count = 2;
    d.face_sizes = sizes;
    d.face_vertices = verts;
    pb_mesh *m = expect_ok(&d);
    PB_CHECK(m && m->face_count == 2);
    pb_mesh_destroy(m);
}

PB_TEST(nonmanifold_bowtie_vertex)
{
    /* Two fans (here two triangles) meeting only at vertex 0; vertex 5 unused. */
    static const double p[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0, 9, 9, 9};
    static const uint32_t sizes[] = {3, 3};
    static const uint32_t verts[] = {0, 1, 2, 0, 3, 4};
    pb_mesh_desc d = {0};
    d.vertex_count = 6;
    d.positions = p;
    d.face_count = 2;
    d.face_sizes = sizes;
    d.face_vertices = verts;
    pb_mesh *m = expect_ok(&d);
    PB_CHECK(m && m->vertex_count == 6);
    pb_mesh_destroy(m);
}

/* The crease check is hashed: a 1000 x 1000 grid with a crease on every
 * horizontal edge validates quickly (quadratic would take hours). */
PB_TEST(many_creases_on_large_grid)
{
    enum { N = 1000 };
    size_t nv = (size_t)(N + 1) * (N + 1), nf = (size_t)N * N, nc = (size_t)N * (N + 1);
    double *p = calloc(nv * 3, sizeof *p);
    uint32_t *sizes = malloc(nf * sizeof *sizes), *fv = malloc(nf * 4 * sizeof *fv);
    uint32_t *cv = malloc(nc * 2 * sizeof *cv);
    float *cs = malloc(nc * sizeof *cs);
    PB_CHECK(p && sizes && fv && cv && cs);
    if (!(p && sizes && fv && cv && cs))
        return;
    for (size_t j = 0; j <= N; j++)
        for (size_t i = 0; i <= N; i++) {
            p[3 * (j * (N + 1) + i)] = (double)i;
            p[3 * (j * (N + 1) + i) + 1] = (double)j;
        }
    for (size_t j = 0, f = 0; j < N; j++)
        for (size_t i = 0; i < N; i++, f++) {
            uint32_t v = (uint32_t)(j * (N + 1) + i);
            sizes[f] = 4;
            fv[4 * f] = v;
            fv[4 * f + 1] = v + 1;
            fv[4 * f + 2] = v + N + 2;
            fv[4 * f + 3] = v + N + 1;
        }
    for (size_t j = 0, c = 0; j <= N; j++)
        for (size_t i = 0; i < N; i++, c++) {
            cv[2 * c] = (uint32_t)(j * (N + 1) + i + 1);
            cv[2 * c + 1] = (uint32_t)(j * (N + 1) + i);
            cs[c] = (float)(c % 7);
        }
    pb_mesh_desc d = {0};
    d.vertex_count = nv;
    d.positions = p;
    d.face_count = nf;
    d.face_sizes = sizes;
    d.face_vertices = fv;
    d.crease_count = nc;
    d.crease_vertices = cv;
    d.crease_sharpness = cs;
    pb_mesh *m = expect_ok(&d);
    PB_CHECK(m && m->crease_count == nc && m->face_offsets[nf] == 4 * nf);
    PB_CHECK(m && m->crease_sharpness[nc - 1] == (float)((nc - 1) % 7));
    pb_mesh_destroy(m);
    /* One vertical crease across a diagonal makes it fail, naming that crease. */
    cv[2 * 12345] = 0;
    cv[2 * 12345 + 1] = N + 2;
    char where[64];
    snprintf(where, sizeof where, "crease 12345 (vertices 0-%d)", N + 2);
    expect_error(&d, PB_ERR_INVALID_INPUT, where, "not an edge");
    free(p);
    free(sizes);
    free(fv);
    free(cv);
    free(cs);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
