/* Wavefront OBJ control meshes with OpenSubdiv's `t` tag lines.
 *
 * Design: the whole file is read into one NUL-terminated buffer (after a
 * size check against the limits) and scanned once with a cursor.  Three
 * files, one job each: obj_lexer.c scans lines, tokens and numbers (in
 * place, no per-token allocation), obj_tags.c reads the `t` lines, and this
 * file reads the `v` and `f` statements and builds the mesh.  Every face
 * and every tag item remembers its line, so an error pb_mesh_create_checked()
 * finds later ("crease 3 (vertices 4-9) is not an edge") is reported at the
 * line that defined the item.
 *
 * Statements: `v x y z [w ...]` (further numbers, such as vertex colours,
 * must be numbers and are ignored), `f` with `v`, `v/vt`, `v//vn`, `v/vt/vn`
 * references, positive (1-based; a reference to a vertex defined later in
 * the file is allowed, as OpenSubdiv's reader allows it) or negative
 * (relative to the vertices read so far).  `vt vn vp g o s usemtl mtllib l
 * p` and comments are skipped; other statements are skipped with a warning.
 * Blank lines, CRLF, tabs, trailing blanks, `#` comments after a statement
 * and `\` line continuation are accepted.
 *
 * Tags follow OpenSubdiv's regression harness (regression/common/
 * shape_utils.cpp Shape::tag::parseTag and far_utils.h): `t name nI/nF/nS`
 * then nI ints, nF floats and nS strings.  Tag indices are 0-based, as the
 * harness passes them to Far unchanged.  crease: vertex pairs (ints[j],
 * ints[j+1]) for j = 0, 2, 4...; the pair at int j has sharpness floats[j]
 * if there is more than one float, else floats[0] (far_utils.h indexes the
 * floats by the int position j, not by the pair number j/2).  corner: one
 * vertex per int with the same float rule.  hole: face indices.
 * interpolateboundary: 0 none, 1 edge-and-corner, 2 edge-only.
 * creasemethod: normal | chaikin.  smoothtriangles: catmark | smooth.
 * Other tags (vertexedit, edgeedit, faceedit, the face-varying ones) are
 * skipped with a warning.
 *
 * We are stricter than OpenSubdiv's harness, which silently drops a tag it
 * cannot parse and reads past the end of its float array when a crease or
 * corner has fewer floats than the rule above needs: a known tag that is
 * malformed (counts that do not parse, fewer or more values than announced,
 * an odd number of crease ints, missing sharpness values, a negative index,
 * an unknown string value, an int out of range) is an error at its line.
 */
#define _POSIX_C_SOURCE 200809L

#include "mesh/mesh_internal.h"
#include "mesh/obj_parser.h"

#include "core/struct_size.h"
#include "core/checked.h"
#include "core/names.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define PB_DEFAULT_MAX_VERTICES ((size_t)1 << 26)
#define PB_DEFAULT_MAX_FACES ((size_t)1 << 26)
#define PB_DEFAULT_MAX_FACE_VERTICES ((size_t)1 << 28)
#define PB_DEFAULT_MAX_FILE_BYTES ((size_t)1 << 31)

/* ---- statements ---- */

static pb_result parse_vertex(obj_parser *ps)
{
    if (ps->vertex_count >= ps->limits.max_vertices)
        return pb_obj_error(ps, PB_ERR_LIMIT, "more than %zu %s (the reader's limit)",
                            ps->limits.max_vertices,
                            pb_plural(ps->limits.max_vertices, "vertex", "vertices"));
    if (!pb_obj_array_reserve(&ps->positions, 3, sizeof(double)))
        return pb_obj_no_memory(ps);
    double *xyz = (double *)ps->positions.data + ps->positions.count;
    size_t n = 0;
    for (;;) {
        skip_blanks(ps);
        if (at_statement_end(ps))
            break;
        const char *token = ps->p;
        double value;
        pb_result r = pb_obj_parse_double(ps, &value);
        if (r != PB_OK)
            return r;
        if (n < 3) {
            if (!isfinite(value)) {
                char shown[TOKEN_SHOWN];
                return pb_obj_error(ps, PB_ERR_INVALID_INPUT,
                                    "non-finite vertex coordinate '%s' (NaN or infinite)",
                                    pb_obj_show_token(token, shown));
            }
            if (fabs(value) > PB_MESH_MAX_COORDINATE) {
                char shown[TOKEN_SHOWN];
                return pb_obj_error(ps, PB_ERR_INVALID_INPUT,
                                    "vertex coordinate '%s' is too large: the limit surface "
                                    "would overflow (coordinates up to %g are accepted)",
                                    pb_obj_show_token(token, shown), PB_MESH_MAX_COORDINATE);
            }
            xyz[n] = value;
        }
        n++;
    }
    if (n < 3)
        return pb_obj_error(ps, PB_ERR_PARSE, "vertex has %zu %s; 'v' needs x y z", n,
                            pb_plural(n, "coordinate", "coordinates"));
    ps->positions.count += 3;
    ps->vertex_count++;
    return PB_OK;
}

/* One face corner "v", "v/vt", "v//vn" or "v/vt/vn": the vertex index, as
 * written, into *index. */
static bool scan_face_corner(const char *s, long long *index, const char **end)
{
    long long unused;
    if (!pb_obj_scan_integer(s, index, &s))
        return false;
    if (*s == '/') {
        s++;
        if (*s == '/') {
            if (!pb_obj_scan_integer(s + 1, &unused, &s))
                return false;
        } else {
            if (!pb_obj_scan_integer(s, &unused, &s))
                return false;
            if (*s == '/' && !pb_obj_scan_integer(s + 1, &unused, &s))
                return false;
        }
    }
    *end = s;
    return is_delimiter(s);
}

static pb_result parse_face(obj_parser *ps)
{
    if (ps->face_sizes.count >= ps->limits.max_faces)
        return pb_obj_error(ps, PB_ERR_LIMIT, "more than %zu %s (the reader's limit)",
                            ps->limits.max_faces, pb_plural(ps->limits.max_faces, "face", "faces"));
    const char *start = ps->p;
    long line = ps->line;
    size_t first = ps->face_verts.count;
    size_t n = 0;
    for (;;) {
        skip_blanks(ps);
        if (at_statement_end(ps))
            break;
        char shown[TOKEN_SHOWN];
        long long v;
        const char *end;
        if (!scan_face_corner(ps->p, &v, &end))
            return pb_obj_error(ps, PB_ERR_PARSE,
                                "bad face vertex '%s' (expected v, v/vt, v//vn or v/vt/vn)",
                                pb_obj_show_token(ps->p, shown));
        uint32_t index;
        if (v == 0) {
            return pb_obj_error(ps, PB_ERR_INVALID_INPUT,
                                "vertex index 0 in '%s': OBJ indices start at 1",
                                pb_obj_show_token(ps->p, shown));
        } else if (v > 0) {
            if (v > (long long)UINT32_MAX - 1)
                return pb_obj_error(ps, PB_ERR_INVALID_INPUT,
                                    "vertex index '%s' out of range (the file has %zu %s so far)",
                                    pb_obj_show_token(ps->p, shown), ps->vertex_count,
                                    pb_plural(ps->vertex_count, "vertex", "vertices"));
            index = (uint32_t)(v - 1);
            if (!ps->any_index || index > ps->max_index)
                ps->max_index = index;
            ps->any_index = true;
        } else {
            if ((unsigned long long)(-v) > ps->vertex_count)
                return pb_obj_error(ps, PB_ERR_INVALID_INPUT,
                                    "relative vertex index '%s' out of range: it reaches before "
                                    "the first vertex (%zu %s so far)",
                                    pb_obj_show_token(ps->p, shown), ps->vertex_count,
                                    pb_plural(ps->vertex_count, "vertex", "vertices"));
            index = (uint32_t)((long long)ps->vertex_count + v);
        }
        if (ps->face_verts.count >= ps->limits.max_face_vertices)
            return pb_obj_error(ps, PB_ERR_LIMIT,
                                "more than %zu face-vertices in all (the reader's limit)",
                                ps->limits.max_face_vertices);
        if (!pb_obj_array_reserve(&ps->face_verts, 1, sizeof(uint32_t)))
            return pb_obj_no_memory(ps);
        ((uint32_t *)ps->face_verts.data)[ps->face_verts.count++] = index;
        n++;
        ps->p = end;
    }
    if (n < 3)
        return pb_obj_error(ps, PB_ERR_INVALID_INPUT, "face has %zu %s; a face needs at least 3", n,
                            pb_plural(n, "vertex", "vertices"));
    /* Small faces are checked here, to show the tokens; larger ones by
     * pb_mesh_create_checked(), which reports them at this line too. */
    const uint32_t *fv = (const uint32_t *)ps->face_verts.data + first;
    if (n <= 16) {
        for (size_t i = 1; i < n; i++)
            for (size_t j = 0; j < i; j++)
                if (fv[i] == fv[j]) {
                    char a[TOKEN_SHOWN], b[TOKEN_SHOWN];
                    return pb_obj_error(ps, PB_ERR_INVALID_INPUT,
                                        "face repeats vertex %u ('%s' and '%s'): a face may use "
                                        "a vertex only once",
                                        fv[i] + 1, pb_obj_nth_token(start, j, a),
                                        pb_obj_nth_token(start, i, b));
                }
    }
    if (n > UINT32_MAX)
        return pb_obj_error(ps, PB_ERR_LIMIT, "face has too many vertices");
    if (!pb_obj_array_reserve(&ps->face_sizes, 1, sizeof(uint32_t)) ||
        !pb_obj_array_reserve(&ps->face_lines, 1, sizeof(uint32_t)))
        return pb_obj_no_memory(ps);
    ((uint32_t *)ps->face_sizes.data)[ps->face_sizes.count++] = (uint32_t)n;
    ((uint32_t *)ps->face_lines.data)[ps->face_lines.count++] = line_u32(line);
    return PB_OK;
}

static bool statement_ignored(const char *word, size_t length)
{
    static const char *const ignored[] = {"vt", "vn",     "vp",     "g", "o",
                                          "s",  "usemtl", "mtllib", "l", "p"};
    for (size_t i = 0; i < sizeof ignored / sizeof ignored[0]; i++)
        if (token_is(word, length, ignored[i]))
            return true;
    return false;
}

static pb_result parse_statements(obj_parser *ps)
{
    for (;;) {
        skip_blanks(ps);
        char c = *ps->p;
        if (c == '\0')
            return PB_OK;
        if (c == '\n' || c == '#') {
            pb_obj_next_line(ps);
            continue;
        }
        const char *word = ps->p;
        size_t length = (size_t)(token_end(word) - word);
        ps->p += length;
        pb_result r = PB_OK;
        if (length == 1 && word[0] == 'v') {
            r = parse_vertex(ps);
        } else if (length == 1 && word[0] == 'f') {
            r = parse_face(ps);
        } else if (length == 1 && word[0] == 't') {
            r = pb_obj_parse_tag(ps);
        } else if (!statement_ignored(word, length)) {
            char shown[TOKEN_SHOWN];
            pb_obj_warn(ps, ps->line, "statement '%s' is not supported and was ignored",
                        pb_obj_show_token(word, shown));
        }
        if (r != PB_OK)
            return r;
        pb_obj_next_line(ps);
    }
}

/* Sets the file and line of an error pb_mesh_create_checked() reported. */
static void locate(obj_parser *ps, long line)
{
    if (ps->err == NULL)
        return;
    snprintf(ps->err->file, sizeof ps->err->file, "%s", ps->name);
    ps->err->line = line;
}

/* Start of 1-based line `line` in the text (for messages only). */
static const char *line_start(const obj_parser *ps, long line)
{
    const char *p = ps->text;
    for (long l = 1; l < line; l++) {
        const char *nl = strchr(p, '\n');
        if (nl == NULL)
            break;
        p = nl + 1;
    }
    return p;
}

/* A positive index may name a vertex defined later in the file; the ones
 * that name no vertex at all are found here, once every vertex is known. */
static pb_result check_forward_references(obj_parser *ps)
{
    if (!ps->any_index || ps->max_index < ps->vertex_count)
        return PB_OK;
    const uint32_t *fv = ps->face_verts.data;
    const uint32_t *sizes = ps->face_sizes.data;
    const uint32_t *lines = ps->face_lines.data;
    size_t offset = 0;
    for (size_t f = 0; f < ps->face_sizes.count; f++) {
        for (uint32_t k = 0; k < sizes[f]; k++) {
            if (fv[offset + k] >= ps->vertex_count) {
                char shown[TOKEN_SHOWN];
                /* The corner's token: skip the 'f' keyword, then k tokens
                 * (a face may continue over several lines). */
                const char *p = line_start(ps, lines[f]);
                while (is_blank(*p))
                    p++;
                p = token_end(p);
                ps->line = lines[f];
                pb_result r = pb_obj_error(ps, PB_ERR_INVALID_INPUT,
                                           "vertex index '%s' out of range: the file has %zu "
                                           "%s",
                                           pb_obj_nth_token(p, k, shown), ps->vertex_count,
                                           pb_plural(ps->vertex_count, "vertex", "vertices"));
                pb_error_set_where(ps->err, "face %zu", f);
                return r;
            }
        }
        offset += sizes[f];
    }
    return PB_OK;
}

static pb_result build_mesh(obj_parser *ps, pb_mesh **out_mesh)
{
    if (ps->face_sizes.count == 0)
        return pb_error_set(ps->err, PB_ERR_INVALID_INPUT, ps->name, 0,
                            "empty mesh: no faces (%zu %s)", ps->vertex_count,
                            pb_plural(ps->vertex_count, "vertex", "vertices"));
    if (ps->expect_vertex_count != 0 && ps->vertex_count != ps->expect_vertex_count)
        return pb_error_set(ps->err, PB_ERR_INVALID_INPUT, ps->name, 0, "%zu %s, but %s has %zu",
                            ps->vertex_count, pb_plural(ps->vertex_count, "vertex", "vertices"),
                            ps->expect_name ? ps->expect_name : "the mesh it poses",
                            ps->expect_vertex_count);
    pb_result r = check_forward_references(ps);
    if (r != PB_OK)
        return r;
    pb_mesh_desc desc = {
        .vertex_count = ps->vertex_count,
        .positions = ps->positions.data,
        .face_count = ps->face_sizes.count,
        .face_sizes = ps->face_sizes.data,
        .face_vertices = ps->face_verts.data,
        .crease_count = ps->crease_sharp.count,
        .crease_vertices = ps->crease_verts.data,
        .crease_sharpness = ps->crease_sharp.data,
        .corner_count = ps->corner_sharp.count,
        .corner_vertices = ps->corner_verts.data,
        .corner_sharpness = ps->corner_sharp.data,
        .hole_count = ps->hole_faces.count,
        .hole_faces = ps->hole_faces.data,
        .settings = &ps->settings,
    };
    pb_mesh_fault fault;
    pb_mesh_adopt adopt = {ps->positions.data, ps->face_verts.data};
    r = pb_mesh_create_checked(&desc, out_mesh, ps->err, &fault, &adopt);
    if (adopt.positions == NULL)
        ps->positions.data = NULL;
    if (adopt.face_vertices == NULL)
        ps->face_verts.data = NULL;
    if (r == PB_OK) {
        (*out_mesh)->settings_stated = ps->settings_stated;
        return PB_OK;
    }
    const obj_array *lines = NULL;
    switch (fault.kind) {
    case PB_MESH_FAULT_FACE:
        lines = &ps->face_lines;
        break;
    case PB_MESH_FAULT_CREASE:
        lines = &ps->crease_lines;
        break;
    case PB_MESH_FAULT_CORNER:
        lines = &ps->corner_lines;
        break;
    case PB_MESH_FAULT_HOLE:
        lines = &ps->hole_lines;
        break;
    case PB_MESH_FAULT_VERTEX:
    case PB_MESH_FAULT_NONE:
        break;
    }
    locate(ps, lines && fault.index < lines->count
                   ? (long)((const uint32_t *)lines->data)[fault.index]
                   : 0);
    return r;
}

static void parser_free(obj_parser *ps)
{
    obj_array *arrays[] = {&ps->positions,    &ps->face_sizes,   &ps->face_lines,
                           &ps->face_verts,   &ps->crease_verts, &ps->crease_sharp,
                           &ps->crease_lines, &ps->corner_verts, &ps->corner_sharp,
                           &ps->corner_lines, &ps->hole_faces,   &ps->hole_lines,
                           &ps->tag_ints,     &ps->tag_floats};
    for (size_t i = 0; i < sizeof arrays / sizeof arrays[0]; i++)
        free(arrays[i]->data);
}

static pb_mesh_limits resolve_limits(const pb_mesh_read_options *options)
{
    pb_mesh_limits l = {0};
    if (options != NULL)
        l = options->limits;
    if (l.max_vertices == 0)
        l.max_vertices = PB_DEFAULT_MAX_VERTICES;
    if (l.max_faces == 0)
        l.max_faces = PB_DEFAULT_MAX_FACES;
    if (l.max_face_vertices == 0)
        l.max_face_vertices = PB_DEFAULT_MAX_FACE_VERTICES;
    if (l.max_file_bytes == 0)
        l.max_file_bytes = PB_DEFAULT_MAX_FILE_BYTES;
    return l;
}

/* Parses `text`, which holds `size` bytes and a NUL at text[size]. */
static pb_result parse_buffer(const char *text, size_t size, const char *name,
                              const pb_mesh_read_options *options, pb_mesh **out_mesh,
                              pb_error *err)
{
    const char *nul = memchr(text, '\0', size);
    if (nul != NULL) {
        long line = 1;
        for (const char *p = text; p < nul; p++)
            line += *p == '\n';
        return pb_error_set(err, PB_ERR_PARSE, name, line,
                            "embedded NUL byte at offset %zu: not a text OBJ file",
                            (size_t)(nul - text));
    }
    obj_parser ps;
    memset(&ps, 0, sizeof ps);
    ps.settings = pb_mesh_settings_default();
    ps.name = name;
    ps.text = text;
    ps.p = text;
    ps.line = 1;
    ps.err = err;
    ps.limits = resolve_limits(options);
    if (options != NULL) {
        ps.diagnostics = options->diagnostics;
        ps.expect_vertex_count = options->expect_vertex_count;
        ps.expect_name = options->expect_name;
    }
    pb_result r = parse_statements(&ps);
    if (r == PB_OK)
        r = build_mesh(&ps, out_mesh);
    parser_free(&ps);
    return r;
}

pb_result pb_mesh_parse_obj(const char *text, size_t text_size, const char *name,
                            const pb_mesh_read_options *options, pb_mesh **out_mesh, pb_error *err)
{
    if (out_mesh == NULL || (text == NULL && text_size != 0))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, name, 0,
                            "pb_mesh_parse_obj: text and out_mesh must not be NULL");
    *out_mesh = NULL;
    if (PB_CHECK_OPTIONS(options, pb_mesh_read_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    if (name == NULL)
        name = "<memory>";
    pb_mesh_limits limits = resolve_limits(options);
    if (text_size > limits.max_file_bytes)
        return pb_error_set(err, PB_ERR_LIMIT, name, 0,
                            "file too large: %zu bytes, over the limit of %zu", text_size,
                            limits.max_file_bytes);
    size_t bytes;
    char *copy = pb_add_size(text_size, 1, &bytes) ? malloc(bytes) : NULL;
    if (copy == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, name, 0, "out of memory for %zu bytes of text",
                            text_size);
    if (text_size > 0)
        memcpy(copy, text, text_size);
    copy[text_size] = '\0';
    pb_result r = parse_buffer(copy, text_size, name, options, out_mesh, err);
    free(copy);
    return r;
}

pb_result pb_mesh_read_obj(const char *path, const pb_mesh_read_options *options,
                           pb_mesh **out_mesh, pb_error *err)
{
    if (out_mesh == NULL || path == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0,
                            "pb_mesh_read_obj: path and out_mesh must not be NULL");
    *out_mesh = NULL;
    if (PB_CHECK_OPTIONS(options, pb_mesh_read_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    pb_mesh_limits limits = resolve_limits(options);
    FILE *file = fopen(path, "rb");
    if (file == NULL)
        return pb_error_set_errno(err, errno, path, 0,
                                  "cannot open the file"); /* ENOMEM: fopen's */

    /* A regular file is read into a buffer of its size (one allocation);
     * anything else, or a file that grows, in doubling chunks.  Reading stops
     * one byte past the limit to tell "too large" from "at the limit". */
    char *buffer = NULL;
    size_t size = 0, capacity = 0, hint = 0;
    pb_result r = PB_OK;
    struct stat st;
    if (fstat(fileno(file), &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
        if ((uint64_t)st.st_size > (uint64_t)limits.max_file_bytes) {
            fclose(file);
            return pb_error_set(err, PB_ERR_LIMIT, path, 0,
                                "file too large: %llu bytes, over the limit of %zu",
                                (unsigned long long)st.st_size, limits.max_file_bytes);
        }
        hint = (size_t)st.st_size + 2;
    }
    for (;;) {
        if (capacity - size < 2) {
            size_t grown = capacity == 0              ? (hint ? hint : (size_t)1 << 16)
                           : capacity <= SIZE_MAX / 2 ? capacity * 2
                                                      : 0;
            char *b = grown > capacity ? realloc(buffer, grown) : NULL;
            if (b == NULL) {
                r = pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory reading the file");
                break;
            }
            buffer = b;
            capacity = grown;
        }
        size_t want = capacity - size - 1;
        size_t remaining = limits.max_file_bytes - size;
        if (remaining < want)
            want = remaining + 1;
        size_t got = fread(buffer + size, 1, want, file);
        size += got;
        if (size > limits.max_file_bytes) {
            r = pb_error_set(err, PB_ERR_LIMIT, path, 0,
                             "file too large: over the limit of %zu bytes", limits.max_file_bytes);
            break;
        }
        if (got < want) {
            if (ferror(file))
                r = pb_error_set_errno(err, errno, path, 0, "cannot read the file");
            break;
        }
    }
    fclose(file);
    if (r == PB_OK) {
        buffer[size] = '\0';
        r = parse_buffer(buffer, size, path, options, out_mesh, err);
    }
    free(buffer);
    return r;
}
