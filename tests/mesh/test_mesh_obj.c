/* The OBJ reader: the shared OpenSubdiv meshes (expected values read off
 * the files by hand), every index form and layout, tags, and one case per
 * error with its code, file name, line and message. */
#include "paintbake/mesh.h"
#include "test_util.h"

#include <stdbool.h>
#include <stdint.h>

/* ---- helpers ---- */

typedef struct warnings {
    int count;
    long line;
    char file[256];
    char message[512];
} warnings;

static void record_warning(void *user, const char *file, long line, const char *message)
{
    warnings *w = user;
    w->count++;
    w->line = line;
    snprintf(w->file, sizeof w->file, "%s", file ? file : "");
    snprintf(w->message, sizeof w->message, "%s", message);
}

static pb_mesh *parse_with(const char *text, warnings *w, const pb_mesh_limits *limits)
{
    pb_mesh_read_options options = {0};
    if (w != NULL) {
        memset(w, 0, sizeof *w);
        options.diagnostics.warning = record_warning;
        options.diagnostics.user = w;
    }
    if (limits != NULL)
        options.limits = *limits;
    pb_mesh *m = NULL;
    pb_error err;
    pb_error_clear(&err);
    pb_result r = pb_mesh_parse_obj(text, strlen(text), "test.obj", &options, &m, &err);
    PB_CHECK(r == PB_OK);
    if (r != PB_OK) {
        char buffer[2048];
        fprintf(stderr, "  unexpected error: %s\n", pb_error_format(&err, buffer, sizeof buffer));
    }
    return m;
}

static pb_mesh *parse_ok(const char *text)
{
    return parse_with(text, NULL, NULL);
}

/* Parses `size` bytes of `text` expecting `code` at `line` with `phrase`
 * (and a second phrase, if not NULL) in the message. */
static void expect_error_sized(const char *text, size_t size, const pb_mesh_limits *limits,
                               pb_result code, long line, const char *phrase, const char *phrase2)
{
    pb_mesh_read_options options = {0};
    if (limits != NULL)
        options.limits = *limits;
    pb_mesh *m = (pb_mesh *)1;
    pb_error err;
    pb_error_clear(&err);
    pb_result r = pb_mesh_parse_obj(text, size, "test.obj", &options, &m, &err);
    PB_CHECK(r == code);
    PB_CHECK(err.code == code);
    if (r != code)
        fprintf(stderr, "  result %d (%s), expected %d\n", (int)r, pb_result_string(r), (int)code);
    PB_CHECK(m == NULL);
    PB_CHECK(strcmp(err.file, "test.obj") == 0);
    PB_CHECK(err.line == line);
    if (err.line != line)
        fprintf(stderr, "  line %ld, expected %ld (%s)\n", err.line, line, err.message);
    PB_CHECK_STR_CONTAINS(err.message, phrase);
    if (phrase2 != NULL)
        PB_CHECK_STR_CONTAINS(err.message, phrase2);
}

static void expect_error(const char *text, pb_result code, long line, const char *phrase,
                         const char *phrase2)
{
    expect_error_sized(text, strlen(text), NULL, code, line, phrase, phrase2);
}

static pb_mesh *read_test_mesh(const char *name, warnings *w)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", PB_TEST_MESHES, name);
    pb_mesh_read_options options = {0};
    memset(w, 0, sizeof *w);
    options.diagnostics.warning = record_warning;
    options.diagnostics.user = w;
    pb_mesh *m = NULL;
    pb_error err;
    pb_error_clear(&err);
    pb_result r = pb_mesh_read_obj(path, &options, &m, &err);
    PB_CHECK(r == PB_OK);
    if (r != PB_OK) {
        char buffer[2048];
        fprintf(stderr, "  %s\n", pb_error_format(&err, buffer, sizeof buffer));
    }
    return m;
}

static bool face_is(const pb_mesh *m, size_t f, const uint32_t *expected, uint32_t n)
{
    if (f >= m->face_count || pb_mesh_face_size(m, f) != n)
        return false;
    for (uint32_t k = 0; k < n; k++)
        if (m->face_vertices[m->face_offsets[f] + k] != expected[k])
            return false;
    return true;
}

static bool all_faces_have_size(const pb_mesh *m, uint32_t n)
{
    for (size_t f = 0; f < m->face_count; f++)
        if (pb_mesh_face_size(m, f) != n)
            return false;
    return true;
}

static bool vertex_is(const pb_mesh *m, size_t v, double x, double y, double z)
{
    return v < m->vertex_count && m->positions[3 * v] == x && m->positions[3 * v + 1] == y &&
           m->positions[3 * v + 2] == z;
}

static bool default_settings_except(const pb_mesh *m, int boundary_tag, int method_tag,
                                    int triangles_tag)
{
    const pb_mesh_settings *s = &m->settings;
    return (boundary_tag || (s->boundary == PB_BOUNDARY_EDGE_AND_CORNER &&
                             !(m->settings_stated & PB_MESH_STATED_BOUNDARY))) &&
           (method_tag || (s->crease_method == PB_CREASE_UNIFORM &&
                           !(m->settings_stated & PB_MESH_STATED_CREASE_METHOD))) &&
           (triangles_tag || (s->triangles == PB_TRIANGLES_CATMARK &&
                              !(m->settings_stated & PB_MESH_STATED_TRIANGLES)));
}

/* ---- the shared meshes ---- */

PB_TEST(shared_cube)
{
    warnings w;
    pb_mesh *m = read_test_mesh("catmark_cube.obj", &w);
    if (!m)
        return;
    PB_CHECK(m->vertex_count == 8 && m->face_count == 6);
    PB_CHECK(all_faces_have_size(m, 4));
    PB_CHECK(vertex_is(m, 0, 0.0, -1.414214, 1.0));
    PB_CHECK(vertex_is(m, 7, 1.414214, 0.0, -1.0));
    PB_CHECK(face_is(m, 0, (const uint32_t[]){0, 1, 3, 2}, 4));
    PB_CHECK(face_is(m, 5, (const uint32_t[]){6, 0, 2, 4}, 4));
    PB_CHECK(m->crease_count == 0 && m->corner_count == 0 && m->hole_count == 0);
    PB_CHECK(default_settings_except(m, 0, 0, 0));
    PB_CHECK(w.count == 0);
    pb_mesh_destroy(m);
}

/* Each edge of a face, with how many faces use it (quadratic; small meshes). */
static int count_edges_with_faces(const pb_mesh *m, int min_faces)
{
    int result = 0;
    for (size_t f = 0; f < m->face_count; f++) {
        uint32_t n = pb_mesh_face_size(m, f);
        for (uint32_t k = 0; k < n; k++) {
            uint32_t a = m->face_vertices[m->face_offsets[f] + k];
            uint32_t b = m->face_vertices[m->face_offsets[f] + (k + 1) % n];
            int uses = 0, first = 1;
            for (size_t g = 0; g < m->face_count; g++) {
                uint32_t ng = pb_mesh_face_size(m, g);
                for (uint32_t i = 0; i < ng; i++) {
                    uint32_t c = m->face_vertices[m->face_offsets[g] + i];
                    uint32_t d = m->face_vertices[m->face_offsets[g] + (i + 1) % ng];
                    if ((c == a && d == b) || (c == b && d == a)) {
                        uses++;
                        if (g < f || (g == f && i < k))
                            first = 0;
                    }
                }
            }
            result += first && uses >= min_faces;
        }
    }
    return result;
}

PB_TEST(shared_fan_nonmanifold)
{
    warnings w;
    pb_mesh *m = read_test_mesh("catmark_fan.obj", &w);
    if (!m)
        return;
    PB_CHECK(m->vertex_count == 22 && m->face_count == 13);
    PB_CHECK(all_faces_have_size(m, 4));
    PB_CHECK(vertex_is(m, 0, 0.0, 0.0, 1.0));
    PB_CHECK(vertex_is(m, 21, 1.0, -0.5, -1.0));
    PB_CHECK(face_is(m, 0, (const uint32_t[]){0, 1, 9, 2}, 4));
    PB_CHECK(face_is(m, 12, (const uint32_t[]){11, 10, 20, 21}, 4));
    /* catmark_fan has four non-manifold edges (three faces each). */
    PB_CHECK(count_edges_with_faces(m, 3) == 4);
    PB_CHECK(m->settings.boundary == PB_BOUNDARY_EDGE_AND_CORNER);
    PB_CHECK((m->settings_stated & PB_MESH_STATED_BOUNDARY));
    PB_CHECK(default_settings_except(m, 1, 0, 0));
    PB_CHECK(m->crease_count == 0 && m->corner_count == 0 && m->hole_count == 0);
    PB_CHECK(w.count == 0);
    pb_mesh_destroy(m);
}

PB_TEST(shared_pyramid_creases0)
{
    warnings w;
    pb_mesh *m = read_test_mesh("catmark_pyramid_creases0.obj", &w);
    if (!m)
        return;
    PB_CHECK(m->vertex_count == 5 && m->face_count == 5);
    for (int f = 0; f < 4; f++)
        PB_CHECK(pb_mesh_face_size(m, f) == 3);
    PB_CHECK(face_is(m, 4, (const uint32_t[]){4, 3, 2, 1}, 4));
    PB_CHECK(vertex_is(m, 0, 0.0, 0.0, 2.0));
    PB_CHECK(vertex_is(m, 4, -2.0, 0.0, 0.0));
    static const uint32_t creases[8] = {4, 3, 3, 2, 2, 1, 1, 4};
    PB_CHECK(m->crease_count == 4);
    for (size_t c = 0; c < m->crease_count && c < 4; c++) {
        PB_CHECK(m->crease_vertices[2 * c] == creases[2 * c]);
        PB_CHECK(m->crease_vertices[2 * c + 1] == creases[2 * c + 1]);
        PB_CHECK(m->crease_sharpness[c] == 3.0f);
    }
    PB_CHECK(m->corner_count == 0 && m->hole_count == 0);
    PB_CHECK(m->settings.boundary == PB_BOUNDARY_EDGE_ONLY);
    PB_CHECK((m->settings_stated & PB_MESH_STATED_BOUNDARY));
    PB_CHECK(default_settings_except(m, 1, 0, 0));
    pb_mesh_destroy(m);
}

PB_TEST(shared_smoothtris0)
{
    warnings w;
    pb_mesh *m = read_test_mesh("catmark_smoothtris0.obj", &w);
    if (!m)
        return;
    PB_CHECK(m->vertex_count == 42 && m->face_count == 80);
    PB_CHECK(all_faces_have_size(m, 3));
    PB_CHECK(vertex_is(m, 0, 0.951057, -1.0, -0.309017));
    PB_CHECK(vertex_is(m, 41, 0.0, 1.0, 0.0));
    PB_CHECK(face_is(m, 0, (const uint32_t[]){0, 1, 20}, 3));
    PB_CHECK(face_is(m, 79, (const uint32_t[]){39, 20, 41}, 3));
    PB_CHECK(m->settings.triangles == PB_TRIANGLES_CATMARK);
    PB_CHECK((m->settings_stated & PB_MESH_STATED_TRIANGLES));
    PB_CHECK(default_settings_except(m, 0, 0, 1));
    PB_CHECK(m->crease_count == 0 && m->corner_count == 0 && m->hole_count == 0);
    pb_mesh_destroy(m);
}

PB_TEST(shared_tent)
{
    warnings w;
    pb_mesh *m = read_test_mesh("catmark_tent.obj", &w);
    if (!m)
        return;
    PB_CHECK(m->vertex_count == 16 && m->face_count == 9);
    PB_CHECK(all_faces_have_size(m, 4));
    PB_CHECK(vertex_is(m, 0, 0.0, -1.697056, 0.0));
    PB_CHECK(vertex_is(m, 15, 0.0, 1.697056, 0.0));
    PB_CHECK(face_is(m, 0, (const uint32_t[]){0, 1, 5, 4}, 4));
    PB_CHECK(face_is(m, 8, (const uint32_t[]){10, 11, 15, 14}, 4));
    PB_CHECK(m->settings.boundary == PB_BOUNDARY_EDGE_ONLY);
    PB_CHECK((m->settings_stated & PB_MESH_STATED_BOUNDARY));
    PB_CHECK(default_settings_except(m, 1, 0, 0));
    PB_CHECK(m->crease_count == 0 && m->corner_count == 0 && m->hole_count == 0);
    pb_mesh_destroy(m);
}

PB_TEST(shared_torus)
{
    warnings w;
    pb_mesh *m = read_test_mesh("catmark_torus.obj", &w);
    if (!m)
        return;
    PB_CHECK(m->vertex_count == 32 && m->face_count == 32);
    PB_CHECK(all_faces_have_size(m, 4));
    PB_CHECK(vertex_is(m, 0, 1.250520, -0.353553, 0.517982));
    PB_CHECK(vertex_is(m, 31, 1.250520, 0.353553, -0.517982));
    PB_CHECK(face_is(m, 0, (const uint32_t[]){4, 5, 1, 0}, 4));
    PB_CHECK(face_is(m, 31, (const uint32_t[]){3, 0, 28, 31}, 4));
    PB_CHECK(count_edges_with_faces(m, 3) == 0);
    PB_CHECK(count_edges_with_faces(m, 1) == 64); /* closed genus-1 quad mesh: E = 2F */
    PB_CHECK(default_settings_except(m, 0, 0, 0));
    PB_CHECK(m->crease_count == 0 && m->corner_count == 0 && m->hole_count == 0);
    pb_mesh_destroy(m);
}

/* ---- index forms and layout ---- */

#define QUAD_VERTS "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"

PB_TEST(index_forms_give_same_faces)
{
    static const char *const forms[] = {
        QUAD_VERTS "f 1 2 3 4\n",
        QUAD_VERTS "vt 0 0\nf 1/1 2/1 3/1 4/1\n",
        QUAD_VERTS "vn 0 0 1\nf 1//1 2//1 3//1 4//1\n",
        QUAD_VERTS "vt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1 4/1/1\n",
        QUAD_VERTS "f -4 -3 -2 -1\n",
        QUAD_VERTS "f -4/-1 -3/-1/-1 3//-1 4\n",
        "f 1 2 3 4\n" QUAD_VERTS, /* positive indices may refer forward */
    };
    for (size_t i = 0; i < sizeof forms / sizeof forms[0]; i++) {
        pb_mesh *m = parse_ok(forms[i]);
        PB_CHECK(m && m->face_count == 1 && m->vertex_count == 4);
        PB_CHECK(m && face_is(m, 0, (const uint32_t[]){0, 1, 2, 3}, 4));
        if (m && !face_is(m, 0, (const uint32_t[]){0, 1, 2, 3}, 4))
            fprintf(stderr, "  form %zu differs\n", i);
        pb_mesh_destroy(m);
    }
}

PB_TEST(negative_indices_are_relative)
{
    pb_mesh *m = parse_ok(QUAD_VERTS "f -4 -3 -2 -1\nv 0 0 1\nv 1 0 1\nv 1 1 1\n"
                                     "f -3 -2 -1\nf -7 -6 -1\n");
    if (!m)
        return;
    PB_CHECK(m->vertex_count == 7 && m->face_count == 3);
    PB_CHECK(face_is(m, 0, (const uint32_t[]){0, 1, 2, 3}, 4));
    PB_CHECK(face_is(m, 1, (const uint32_t[]){4, 5, 6}, 3));
    PB_CHECK(face_is(m, 2, (const uint32_t[]){0, 1, 6}, 3));
    pb_mesh_destroy(m);
}

PB_TEST(layout_crlf_tabs_comments_continuation)
{
    const char *text = "# header\r\n"
                       "\r\n"
                       "v\t0 0 0   \r\n"
                       "v 1.5e0 -0 +0.25 1.0\r\n" /* w is ignored */
                       "v 1 1 0 0.5 0.5 0.5  # vertex colours are ignored\n"
                       "   \t \n"
                       "v .5 \\\n"
                       "  1 0\n"
                       "f 1 2 \\\r\n"
                       "  3 4 # a quad\n"
                       "f 1 3 4";
    warnings w;
    pb_mesh *m = parse_with(text, &w, NULL);
    if (!m)
        return;
    PB_CHECK(m->vertex_count == 4 && m->face_count == 2);
    PB_CHECK(vertex_is(m, 1, 1.5, 0.0, 0.25));
    PB_CHECK(vertex_is(m, 3, 0.5, 1.0, 0.0));
    PB_CHECK(face_is(m, 0, (const uint32_t[]){0, 1, 2, 3}, 4));
    PB_CHECK(face_is(m, 1, (const uint32_t[]){0, 2, 3}, 3));
    PB_CHECK(w.count == 0);
    pb_mesh_destroy(m);
}

PB_TEST(numbers_exact)
{
    /* Fast-path and strtod-path numbers both match strtod exactly. */
    const char *text = "v 0.1 -123.456 1e-5\n"
                       "v 3.141592653589793238462643 1e150 4.9e-324\n"
                       "v 0.000000000000000000000000001 12345678901234567890 -0.0\n"
                       "f 1 2 3\n";
    pb_mesh *m = parse_ok(text);
    if (!m)
        return;
    PB_CHECK(vertex_is(m, 0, 0.1, -123.456, 1e-5));
    PB_CHECK(vertex_is(m, 1, 3.141592653589793238462643, 1e150, 4.9e-324));
    PB_CHECK(vertex_is(m, 2, 1e-27, 12345678901234567890.0, 0.0));
    PB_CHECK(m && signbit(m->positions[8]));
    pb_mesh_destroy(m);
}

PB_TEST(ignored_statements_no_warning)
{
    const char *text = "mtllib scene.mtl\no thing\ng group\ns 1\nusemtl red\n"
                       "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nvp 0.5\n"
                       "l 1 2\np 3\nf 1 2 3\ns off\n";
    warnings w;
    pb_mesh *m = parse_with(text, &w, NULL);
    PB_CHECK(m && m->face_count == 1);
    PB_CHECK(w.count == 0);
    pb_mesh_destroy(m);
}

PB_TEST(unknown_statement_warns)
{
    warnings w;
    pb_mesh *m = parse_with("v 0 0 0\nv 1 0 0\nv 0 1 0\ncstype bspline\nf 1 2 3\n", &w, NULL);
    PB_CHECK(m && m->face_count == 1);
    PB_CHECK(w.count == 1 && w.line == 4);
    PB_CHECK(strcmp(w.file, "test.obj") == 0);
    PB_CHECK_STR_CONTAINS(w.message, "cstype");
    pb_mesh_destroy(m);
}

PB_TEST(unknown_tags_warn)
{
    const char *text = QUAD_VERTS "f 1 2 3 4\n"
                                  "t vertexedit 6/3/3 1 3 0 0 0 1 0.1 0.2 0.3 value add P\n"
                                  "t edgeedit 1/0/0 2\n"
                                  "t faceedit 0/0/0\n"
                                  "t something_else 1/0/0 x y z\n";
    warnings w;
    pb_mesh *m = parse_with(text, &w, NULL);
    PB_CHECK(m && m->face_count == 1 && m->crease_count == 0);
    PB_CHECK(w.count == 4);
    PB_CHECK(w.line == 9 && strcmp(w.file, "test.obj") == 0);
    PB_CHECK_STR_CONTAINS(w.message, "something_else");
    pb_mesh_destroy(m);
    m = parse_with(QUAD_VERTS "t vertexedit 0/0/0\nf 1 2 3 4\n", &w, NULL);
    PB_CHECK(m && w.count == 1 && w.line == 5);
    PB_CHECK_STR_CONTAINS(w.message, "vertexedit");
    pb_mesh_destroy(m);
}

PB_TEST(text_size_bounds_the_parse)
{
    /* Only text_size bytes are read: the broken face after them is never seen. */
    static const char text[] = QUAD_VERTS "f 1 2 3\nf 1 2";
    pb_mesh *m = NULL;
    pb_error err;
    PB_CHECK(pb_mesh_parse_obj(text, sizeof text - 1 - 6, NULL, NULL, &m, &err) == PB_OK);
    PB_CHECK(m && m->face_count == 1);
    pb_mesh_destroy(m);
    PB_CHECK(pb_mesh_parse_obj(text, sizeof text - 1, NULL, NULL, &m, &err) ==
             PB_ERR_INVALID_INPUT);
    PB_CHECK(strcmp(err.file, "<memory>") == 0 && err.line == 6);
}

PB_TEST(large_grid_parses)
{
    /* 300 x 300 quads with every index form in turn: exercises array growth. */
    enum { N = 300 };
    size_t cap = (size_t)(N + 1) * (N + 1) * 40 + (size_t)N * N * 80;
    char *text = malloc(cap);
    PB_CHECK(text != NULL);
    if (!text)
        return;
    size_t n = 0;
    for (int j = 0; j <= N; j++)
        for (int i = 0; i <= N; i++)
            n += (size_t)snprintf(text + n, cap - n, "v %d %d %g\n", i, j, 0.25 * ((i + j) % 4));
    for (int j = 0; j < N; j++)
        for (int i = 0; i < N; i++) {
            int v = j * (N + 1) + i + 1, nv = (N + 1) * (N + 1);
            int c[4] = {v, v + 1, v + N + 2, v + N + 1};
            switch ((i + j) % 4) {
            case 0:
                n += (size_t)snprintf(text + n, cap - n, "f %d %d %d %d\n", c[0], c[1], c[2], c[3]);
                break;
            case 1:
                n += (size_t)snprintf(text + n, cap - n, "f %d/1 %d/2 %d/3 %d/4\n", c[0], c[1],
                                      c[2], c[3]);
                break;
            case 2:
                n += (size_t)snprintf(text + n, cap - n, "f %d//1 %d//1 %d//1 %d//1\n", c[0], c[1],
                                      c[2], c[3]);
                break;
            default:
                n += (size_t)snprintf(text + n, cap - n, "f %d/1/1 %d %d//1 %d/1\n", c[0] - nv - 1,
                                      c[1] - nv - 1, c[2] - nv - 1, c[3]);
                break;
            }
        }
    pb_mesh *m = NULL;
    pb_error err;
    PB_CHECK(pb_mesh_parse_obj(text, n, "grid.obj", NULL, &m, &err) == PB_OK);
    free(text);
    if (!m)
        return;
    PB_CHECK(m->vertex_count == (size_t)(N + 1) * (N + 1));
    PB_CHECK(m->face_count == (size_t)N * N);
    PB_CHECK(all_faces_have_size(m, 4));
    bool faces_ok = true;
    for (int j = 0; j < N; j++)
        for (int i = 0; i < N; i++) {
            uint32_t v = (uint32_t)(j * (N + 1) + i);
            uint32_t c[4] = {v, v + 1, v + N + 2, v + N + 1};
            faces_ok = faces_ok && face_is(m, (size_t)j * N + i, c, 4);
        }
    PB_CHECK(faces_ok);
    PB_CHECK(vertex_is(m, (size_t)(N + 1) * (N + 1) - 1, N, N, 0.25 * ((2 * N) % 4)));
    pb_mesh_destroy(m);
}

/* ---- tags ---- */

PB_TEST(tag_settings)
{
    static const struct {
        const char *tag;
        pb_boundary_interp boundary;
        pb_crease_method method;
        pb_triangle_rule triangles;
    } cases[] = {
        {"t interpolateboundary 1/0/0 0\n", PB_BOUNDARY_NONE, PB_CREASE_UNIFORM,
         PB_TRIANGLES_CATMARK},
        {"t interpolateboundary 1/0/0 1\n", PB_BOUNDARY_EDGE_AND_CORNER, PB_CREASE_UNIFORM,
         PB_TRIANGLES_CATMARK},
        {"t interpolateboundary 1/0/0 2\n", PB_BOUNDARY_EDGE_ONLY, PB_CREASE_UNIFORM,
         PB_TRIANGLES_CATMARK},
        {"t creasemethod 0/0/1 chaikin\n", PB_BOUNDARY_EDGE_AND_CORNER, PB_CREASE_CHAIKIN,
         PB_TRIANGLES_CATMARK},
        {"t creasemethod 0/0/1 normal\n", PB_BOUNDARY_EDGE_AND_CORNER, PB_CREASE_UNIFORM,
         PB_TRIANGLES_CATMARK},
        {"t smoothtriangles 0/0/1 smooth\n", PB_BOUNDARY_EDGE_AND_CORNER, PB_CREASE_UNIFORM,
         PB_TRIANGLES_SMOOTH},
        {"t interpolateboundary 1/0/0 0\nt interpolateboundary 1/0/0 2\n", PB_BOUNDARY_EDGE_ONLY,
         PB_CREASE_UNIFORM, PB_TRIANGLES_CATMARK},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char text[512];
        snprintf(text, sizeof text, "%sf 1 2 3 4\n%s", QUAD_VERTS, cases[i].tag);
        pb_mesh *m = parse_ok(text);
        if (!m)
            continue;
        PB_CHECK(m->settings.boundary == cases[i].boundary);
        PB_CHECK(m->settings.crease_method == cases[i].method);
        PB_CHECK(m->settings.triangles == cases[i].triangles);
        int b = strstr(cases[i].tag, "interpolateboundary") != NULL;
        int c = strstr(cases[i].tag, "creasemethod") != NULL;
        int t = strstr(cases[i].tag, "smoothtriangles") != NULL;
        PB_CHECK(!!(m->settings_stated & PB_MESH_STATED_BOUNDARY) == b);
        PB_CHECK(!!(m->settings_stated & PB_MESH_STATED_CREASE_METHOD) == c);
        PB_CHECK(!!(m->settings_stated & PB_MESH_STATED_TRIANGLES) == t);
        pb_mesh_destroy(m);
    }
}

/* A 2 x 1 strip: vertices 0 1 2 along the bottom, 3 4 5 along the top. */
#define STRIP "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\nf 1 2 5 4\nf 2 3 6 5\n"

PB_TEST(crease_sharpness_rule)
{
    /* One float: every pair takes floats[0]. */
    pb_mesh *m = parse_ok(STRIP "t crease 4/1/0 0 1 1 2 2.5\n");
    if (m) {
        PB_CHECK(m->crease_count == 2);
        PB_CHECK(m->crease_vertices[0] == 0 && m->crease_vertices[1] == 1);
        PB_CHECK(m->crease_vertices[2] == 1 && m->crease_vertices[3] == 2);
        PB_CHECK(m->crease_sharpness[0] == 2.5f && m->crease_sharpness[1] == 2.5f);
    }
    pb_mesh_destroy(m);
    /* Several floats: the pair at int j takes floats[j] (far_utils.h), so
     * with ints 0 1 1 2 the second pair (j = 2) takes the third float. */
    m = parse_ok(STRIP "t crease 4/3/0 0 1 1 2 1.0 9.0 2.0\n");
    if (m) {
        PB_CHECK(m->crease_count == 2);
        PB_CHECK(m->crease_sharpness[0] == 1.0f && m->crease_sharpness[1] == 2.0f);
    }
    pb_mesh_destroy(m);
    /* Negative clamps to 0; 10 and above (infinite) are kept as written. */
    m = parse_ok(STRIP "t crease 2/1/0 4 1 -2\nt crease 2/1/0 3 4 10\nt crease 2/1/0 2 5 "
                       "15.5\n");
    if (m) {
        PB_CHECK(m->crease_count == 3);
        PB_CHECK(m->crease_sharpness[0] == 0.0f);
        PB_CHECK(m->crease_sharpness[1] == 10.0f);
        PB_CHECK(m->crease_sharpness[2] == 15.5f);
    }
    pb_mesh_destroy(m);
}

PB_TEST(crease_repeated_edge_last_wins)
{
    pb_mesh *m = parse_ok(STRIP "t crease 2/1/0 1 4 1.0\nt crease 2/1/0 4 1 3.0\n");
    if (m) {
        PB_CHECK(m->crease_count == 1);
        PB_CHECK(m->crease_vertices[0] == 1 && m->crease_vertices[1] == 4);
        PB_CHECK(m->crease_sharpness[0] == 3.0f);
    }
    pb_mesh_destroy(m);
}

PB_TEST(corner_tags)
{
    pb_mesh *m = parse_ok(STRIP "t corner 2/2/0 0 2 1.5 2.5\nt corner 2/1/0 3 5 4\n");
    if (!m)
        return;
    PB_CHECK(m->corner_count == 4);
    static const uint32_t v[] = {0, 2, 3, 5};
    static const float s[] = {1.5f, 2.5f, 4.0f, 4.0f};
    for (size_t i = 0; i < 4 && i < m->corner_count; i++)
        PB_CHECK(m->corner_vertices[i] == v[i] && m->corner_sharpness[i] == s[i]);
    pb_mesh_destroy(m);
}

PB_TEST(hole_tags_sorted_unique)
{
    pb_mesh *m = parse_ok(STRIP "t hole 3/0/0 1 0 1\nt hole 1/0/0 1\n");
    if (!m)
        return;
    PB_CHECK(m->hole_count == 2);
    PB_CHECK(m->hole_faces[0] == 0 && m->hole_faces[1] == 1);
    pb_mesh_destroy(m);
}

/* ---- errors ---- */

PB_TEST(err_unparsable_number)
{
    expect_error("v 0 0 0\nv 1 2 x3\n", PB_ERR_PARSE, 2, "unparsable number", "'x3'");
    expect_error("v 0 0 0\nv 1 2 3.5.6\n", PB_ERR_PARSE, 2, "unparsable number", "'3.5.6'");
    expect_error("v 0 0 0\nv 1,5 2 3\n", PB_ERR_PARSE, 2, "unparsable number", "'1,5'");
    expect_error("v 0 0 0\nv 1 0x10 3\n", PB_ERR_PARSE, 2, "unparsable number", "'0x10'");
    expect_error("v 0 0 0\nv 1 2 -\n", PB_ERR_PARSE, 2, "unparsable number", "'-'");
}

PB_TEST(err_missing_coordinate)
{
    expect_error("v 0 0\n", PB_ERR_PARSE, 1, "coordinates", NULL);
}

PB_TEST(err_nonfinite_coordinate)
{
    expect_error("v 0 0 0\n\nv nan 0 0\n", PB_ERR_INVALID_INPUT, 3, "non-finite", "'nan'");
    expect_error("v 0 -inf 0\n", PB_ERR_INVALID_INPUT, 1, "non-finite", "'-inf'");
    expect_error("v 0 0 1e400\n", PB_ERR_INVALID_INPUT, 1, "non-finite", "'1e400'");
}

PB_TEST(err_coordinate_near_1e308)
{
    /* Accepted once, the limit surface overflowed and dice printed NaN. */
    expect_error("v 0 0 0\nv 1e308 0 0\n", PB_ERR_INVALID_INPUT, 2, "too large", "'1e308'");
    expect_error("v 0 -2e150 0\n", PB_ERR_INVALID_INPUT, 1, "too large", "'-2e150'");
    pb_mesh *m = NULL;
    pb_error err;
    const char *ok = "v 1e150 0 0\nv 0 -1e150 0\nv 0 0 1e150\nf 1 2 3\n";
    PB_CHECK(pb_mesh_parse_obj(ok, strlen(ok), "ok.obj", NULL, &m, &err) == PB_OK);
    pb_mesh_destroy(m);
}

PB_TEST(err_index_zero)
{
    expect_error(QUAD_VERTS "f 1 0 3\n", PB_ERR_INVALID_INPUT, 5, "index 0", "'0'");
    expect_error(QUAD_VERTS "f 1 2 0/1/1\n", PB_ERR_INVALID_INPUT, 5, "index 0", "'0/1/1'");
}

PB_TEST(err_index_out_of_range)
{
    expect_error(QUAD_VERTS "f 1 2 3\nf 1 2 9/1\n", PB_ERR_INVALID_INPUT, 6, "out of range",
                 "'9/1'");
    expect_error(QUAD_VERTS "f 1 2 99999999999999999999\n", PB_ERR_INVALID_INPUT, 5, "out of range",
                 "99999999999999999999");
}

PB_TEST(err_index_out_of_range_reports_face)
{
    pb_mesh *m = (pb_mesh *)1;
    pb_error err;
    const char *text = QUAD_VERTS "f 1 2 3\nf 1 2 \\\n 3 7//2\n";
    PB_CHECK(pb_mesh_parse_obj(text, strlen(text), "x.obj", NULL, &m, &err) ==
             PB_ERR_INVALID_INPUT);
    PB_CHECK(err.line == 6 && strcmp(err.where, "face 1") == 0);
    PB_CHECK_STR_CONTAINS(err.message, "'7//2'");
    PB_CHECK(m == NULL);
}

PB_TEST(err_negative_index_before_start)
{
    expect_error(QUAD_VERTS "f -1 -2 -5\n", PB_ERR_INVALID_INPUT, 5, "before the first vertex",
                 "'-5'");
    expect_error("f -1 -2 -3\n" QUAD_VERTS, PB_ERR_INVALID_INPUT, 1, "before the first vertex",
                 "'-1'");
}

PB_TEST(err_face_too_small)
{
    expect_error(QUAD_VERTS "f 1 2 3\nf 1 2\n", PB_ERR_INVALID_INPUT, 6, "at least 3", NULL);
    expect_error(QUAD_VERTS "f\n", PB_ERR_INVALID_INPUT, 5, "at least 3", NULL);
}

PB_TEST(err_face_repeated_vertex)
{
    expect_error(QUAD_VERTS "f 1 2 3 -4\n", PB_ERR_INVALID_INPUT, 5, "repeats vertex 1", "'-4'");
}

PB_TEST(err_large_face_repeated_vertex)
{
    /* Faces over 16 vertices are checked by pb_mesh_create, mapped back here. */
    char text[4096];
    size_t n = 0;
    for (int i = 0; i < 20; i++)
        n += (size_t)snprintf(text + n, sizeof text - n, "v %d %d 0\n", i, i * i);
    n += (size_t)snprintf(text + n, sizeof text - n, "\nf");
    for (int i = 0; i < 20; i++)
        n += (size_t)snprintf(text + n, sizeof text - n, " %d", i == 17 ? 3 : i + 1);
    snprintf(text + n, sizeof text - n, "\n");
    pb_mesh *m = (pb_mesh *)1;
    pb_error err;
    PB_CHECK(pb_mesh_parse_obj(text, strlen(text), "big.obj", NULL, &m, &err) ==
             PB_ERR_INVALID_INPUT);
    PB_CHECK(err.line == 22 && strcmp(err.file, "big.obj") == 0);
    PB_CHECK(strcmp(err.where, "face 0") == 0);
    PB_CHECK_STR_CONTAINS(err.message, "repeats vertex");
}

PB_TEST(err_bad_face_token)
{
    expect_error(QUAD_VERTS "f 1/ 2 3\n", PB_ERR_PARSE, 5, "bad face vertex", "'1/'");
    expect_error(QUAD_VERTS "f 1 2 3//\n", PB_ERR_PARSE, 5, "bad face vertex", "'3//'");
    expect_error(QUAD_VERTS "f 1 2 a\n", PB_ERR_PARSE, 5, "bad face vertex", "'a'");
    expect_error(QUAD_VERTS "f 1 2 3/1/1/1\n", PB_ERR_PARSE, 5, "bad face vertex", "'3/1/1/1'");
}

PB_TEST(err_crease_not_an_edge)
{
    /* 0-4 is a diagonal of face 0. */
    pb_mesh *m = (pb_mesh *)1;
    pb_error err;
    const char *text = STRIP "t crease 2/1/0 0 1 1\n# comment\nt crease 4/1/0 1 2 0 4 2\n";
    PB_CHECK(pb_mesh_parse_obj(text, strlen(text), "test.obj", NULL, &m, &err) ==
             PB_ERR_INVALID_INPUT);
    PB_CHECK(err.line == 11 && strcmp(err.file, "test.obj") == 0);
    PB_CHECK(strcmp(err.where, "crease 2 (vertices 0-4)") == 0);
    PB_CHECK_STR_CONTAINS(err.message, "not an edge of any face");
    PB_CHECK(m == NULL);
}

PB_TEST(err_crease_vertex_out_of_range)
{
    expect_error(STRIP "t crease 2/1/0 5 6 1\n", PB_ERR_INVALID_INPUT, 9, "vertex 6 out of range",
                 NULL);
    expect_error(STRIP "t crease 2/1/0 -1 0 1\n", PB_ERR_INVALID_INPUT, 9, "out of range", "-1");
}

PB_TEST(err_corner_and_hole_out_of_range)
{
    expect_error(STRIP "t corner 1/1/0 6 1\n", PB_ERR_INVALID_INPUT, 9, "vertex 6 out of range",
                 NULL);
    expect_error(STRIP "t hole 1/0/0 0\nt hole 2/0/0 1 2\n", PB_ERR_INVALID_INPUT, 10,
                 "face index 2 out of range", NULL);
}

PB_TEST(err_nan_sharpness)
{
    expect_error(STRIP "\nt crease 2/1/0 0 1 nan\n", PB_ERR_INVALID_INPUT, 10, "NaN", NULL);
    expect_error(STRIP "t corner 1/1/0 0 nan\n", PB_ERR_INVALID_INPUT, 9, "NaN", NULL);
}

PB_TEST(err_tag_bad_counts)
{
    expect_error(STRIP "t crease 2/1 0 1 1\n", PB_ERR_PARSE, 9, "bad value counts", "'2/1'");
    expect_error(STRIP "t crease\n", PB_ERR_PARSE, 9, "bad value counts", NULL);
    expect_error(STRIP "t crease -2/1/0 0 1 1\n", PB_ERR_PARSE, 9, "bad value counts", NULL);
    expect_error(STRIP "t crease 9999999999/1/0 0 1 1\n", PB_ERR_PARSE, 9, "bad value counts",
                 NULL);
    expect_error(STRIP "t\n", PB_ERR_PARSE, 9, "without a name", NULL);
}

PB_TEST(err_tag_too_few_values)
{
    expect_error(STRIP "t crease 2/1/0 0\n", PB_ERR_PARSE, 9, "announces 2 ints but has only 1",
                 NULL);
    expect_error(STRIP "t crease 2/1/0 0 1\n", PB_ERR_PARSE, 9, "announces 1 float but has only 0",
                 NULL);
    /* A huge announced count is not allocated up front. */
    expect_error(STRIP "t hole 2147483647/0/0 0 1\n", PB_ERR_PARSE, 9, "announces 2147483647",
                 NULL);
    expect_error(STRIP "t creasemethod 0/0/1\n", PB_ERR_PARSE, 9, "announces 1 string but", NULL);
}

PB_TEST(err_tag_too_many_values)
{
    expect_error(STRIP "t crease 2/1/0 0 1 1.0 2.0\n", PB_ERR_PARSE, 9, "more values", "'2.0'");
}

PB_TEST(err_tag_bad_values)
{
    expect_error(STRIP "t crease 2/1/0 0 one 1\n", PB_ERR_PARSE, 9, "unparsable integer", "'one'");
    expect_error(STRIP "t crease 2/1/0 0 1 sharp\n", PB_ERR_PARSE, 9, "unparsable number",
                 "'sharp'");
    expect_error(STRIP "t crease 3/1/0 0 1 2 1\n", PB_ERR_PARSE, 9, "pairs", NULL);
    expect_error(STRIP "t crease 2/0/0 0 1\n", PB_ERR_PARSE, 9, "no sharpness", NULL);
    /* Two floats for two pairs: OpenSubdiv would read floats[2], past the end. */
    expect_error(STRIP "t crease 4/2/0 0 1 1 2 1 2\n", PB_ERR_PARSE, 9, "at least 3", NULL);
    expect_error(STRIP "t corner 3/2/0 0 1 2 1 2\n", PB_ERR_PARSE, 9, "at least 3", NULL);
    expect_error(STRIP "t crease 2/1/0 0 4294967296 1\n", PB_ERR_INVALID_INPUT, 9, "out of range",
                 "4294967296");
}

PB_TEST(err_tag_unknown_string)
{
    expect_error(STRIP "t creasemethod 0/0/1 fancy\n", PB_ERR_INVALID_INPUT, 9, "'fancy'",
                 "normal or chaikin");
    expect_error(STRIP "t smoothtriangles 0/0/1 loop\n", PB_ERR_INVALID_INPUT, 9, "'loop'",
                 "catmark or smooth");
}

PB_TEST(err_tag_int_out_of_range)
{
    expect_error(STRIP "t interpolateboundary 1/0/0 3\n", PB_ERR_INVALID_INPUT, 9, "3 out of range",
                 NULL);
    expect_error(STRIP "t interpolateboundary 2/0/0 1 1\n", PB_ERR_PARSE, 9, "exactly 1 int", NULL);
}

PB_TEST(err_empty_mesh)
{
    expect_error("", PB_ERR_INVALID_INPUT, 0, "no faces", NULL);
    expect_error("# nothing\n\n", PB_ERR_INVALID_INPUT, 0, "no faces", NULL);
    expect_error(QUAD_VERTS, PB_ERR_INVALID_INPUT, 0, "no faces", NULL);
    /* Faces but no vertices: the (forward) indices name no vertex. */
    expect_error("f 1 2 3\n", PB_ERR_INVALID_INPUT, 1, "out of range", "'1'");
}

PB_TEST(err_limits)
{
    pb_mesh_limits l = {0};
    l.max_vertices = 3;
    const char *text = QUAD_VERTS "f 1 2 3\n";
    expect_error_sized(text, strlen(text), &l, PB_ERR_LIMIT, 4, "more than 3 vertices", NULL);
    l = (pb_mesh_limits){0};
    l.max_faces = 1;
    text = QUAD_VERTS "f 1 2 3\nf 1 3 4\n";
    expect_error_sized(text, strlen(text), &l, PB_ERR_LIMIT, 6,
                       "more than 1 face (the reader's limit)", NULL);
    l = (pb_mesh_limits){0};
    l.max_face_vertices = 6;
    text = QUAD_VERTS "f 1 2 3 4\nf 1 3 4\n";
    expect_error_sized(text, strlen(text), &l, PB_ERR_LIMIT, 6, "more than 6 face-vertices", NULL);
    l = (pb_mesh_limits){0};
    l.max_file_bytes = 10;
    expect_error_sized(text, strlen(text), &l, PB_ERR_LIMIT, 0, "too large", NULL);
}

PB_TEST(err_embedded_nul)
{
    static const char text[] = "v 0 0 0\nv 1 0 0\nv 0 1\0 0\nf 1 2 3\n";
    expect_error_sized(text, sizeof text - 1, NULL, PB_ERR_PARSE, 3, "NUL", NULL);
}

PB_TEST(err_line_numbers_after_continuation)
{
    expect_error("v 0 0 0\nv 1 \\\n 0 0\nv 0 1 0\nv 1 1 \\\n\\\n x\n", PB_ERR_PARSE, 7,
                 "unparsable number", "'x'");
}

/* Options carry their size: 0 and sizeof mean this version's struct; any
 * other size is refused by both readers before anything is read, with the
 * struct named, so a caller built against other headers fails clearly. */
PB_TEST(read_options_struct_size)
{
    static const char text[] = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n";
    pb_mesh_read_options options = {0};
    pb_mesh *m = NULL;
    pb_error err;
    PB_CHECK(pb_mesh_parse_obj(text, sizeof text - 1, "tri.obj", &options, &m, &err) == PB_OK);
    PB_CHECK(m && m->face_count == 1);
    pb_mesh_destroy(m);
    options.struct_size = sizeof options;
    PB_CHECK(pb_mesh_parse_obj(text, sizeof text - 1, "tri.obj", &options, &m, &err) == PB_OK);
    pb_mesh_destroy(m);
    const size_t bad[] = {1, sizeof options - 1, sizeof options + 8};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        options.struct_size = bad[i];
        m = (pb_mesh *)1;
        PB_CHECK(pb_mesh_parse_obj(text, sizeof text - 1, "tri.obj", &options, &m, &err) ==
                 PB_ERR_INVALID_ARGUMENT);
        PB_CHECK(m == NULL);
        PB_CHECK_STR_CONTAINS(err.message, "pb_mesh_read_options.struct_size");
        PB_CHECK(strcmp(err.where, "pb_mesh_read_options.struct_size") == 0);
        /* the file reader checks before it opens the file */
        PB_CHECK(pb_mesh_read_obj("/nonexistent/none.obj", &options, &m, &err) ==
                 PB_ERR_INVALID_ARGUMENT);
    }
}

PB_TEST(read_obj_errors)
{
    pb_mesh *m = (pb_mesh *)1;
    pb_error err;
    PB_CHECK(pb_mesh_read_obj("/nonexistent/dir/none.obj", NULL, &m, &err) == PB_ERR_IO);
    PB_CHECK(m == NULL);
    PB_CHECK(strcmp(err.file, "/nonexistent/dir/none.obj") == 0 && err.line == 0);
    PB_CHECK_STR_CONTAINS(err.message, "No such file");
    PB_CHECK(pb_mesh_read_obj(PB_TEST_MESHES, NULL, &m, &err) == PB_ERR_IO); /* a directory */

    char path[1024];
    snprintf(path, sizeof path, "%s/catmark_cube.obj", PB_TEST_MESHES);
    pb_mesh_read_options options = {0};
    options.limits.max_file_bytes = 1000; /* the file has 1527 bytes */
    PB_CHECK(pb_mesh_read_obj(path, &options, &m, &err) == PB_ERR_LIMIT);
    PB_CHECK(strcmp(err.file, path) == 0);
    PB_CHECK_STR_CONTAINS(err.message, "too large");
    options.limits.max_file_bytes = 1527; /* exactly at the limit is fine */
    PB_CHECK(pb_mesh_read_obj(path, &options, &m, &err) == PB_OK);
    PB_CHECK(m && m->face_count == 6);
    pb_mesh_destroy(m);

    snprintf(path, sizeof path, "%s/mesh/bad_crease.obj", PB_TEST_DATA);
    PB_CHECK(pb_mesh_read_obj(path, NULL, &m, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK(strcmp(err.file, path) == 0 && err.line == 14);
    PB_CHECK_STR_CONTAINS(err.message, "not an edge of any face");
    PB_CHECK(pb_mesh_read_obj(NULL, NULL, &m, &err) == PB_ERR_INVALID_ARGUMENT);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
