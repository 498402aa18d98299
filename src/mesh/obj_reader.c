/* Wavefront OBJ control meshes with OpenSubdiv's `t` tag lines.
 *
 * Design: the whole file is read into one NUL-terminated buffer (after a
 * size check against the limits) and scanned once with a cursor; numbers
 * are parsed in place (a correctly rounded fast path for the usual short
 * decimals, strtod for the rest), and the arrays grow geometrically with
 * overflow-checked sizes, so there is no per-token allocation.  Every face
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
 *
 * Numbers use the "C" notation whatever the process locale for the fast
 * path (up to 19 significant digits and exponents within +-22); the rare
 * rest goes through strtod, which follows LC_NUMERIC.
 */
#define _POSIX_C_SOURCE 200809L

#include "mesh/mesh_internal.h"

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

enum { TOKEN_SHOWN = 64 };

/* A growable array: `count` elements of the caller's type in `data`. */
typedef struct obj_array {
    void *data;
    size_t count;
    size_t capacity;
} obj_array;

/* Makes room for `extra` more elements of `size` bytes; false on overflow
 * or out of memory (the array is then unchanged). */
static bool array_reserve(obj_array *a, size_t extra, size_t size)
{
    size_t need;
    if (!pb_add_size(a->count, extra, &need))
        return false;
    /* (data is never NULL once capacity > 0; the test says so to the analyzer) */
    if (need <= a->capacity && a->data != NULL)
        return true;
    size_t capacity = a->capacity ? a->capacity : 64;
    while (capacity < need) {
        if (capacity > SIZE_MAX / 2)
            return false;
        capacity *= 2;
    }
    void *data = pb_realloc_array(a->data, capacity, size);
    if (data == NULL)
        return false;
    a->data = data;
    a->capacity = capacity;
    return true;
}

typedef struct obj_parser {
    const char *name;
    const char *p; /* cursor into a NUL-terminated buffer */
    const char *text;
    long line;
    pb_error *err;
    pb_mesh_limits limits;
    pb_diagnostics diagnostics;

    obj_array positions;    /* double, 3 per vertex */
    obj_array face_sizes;   /* uint32_t */
    obj_array face_lines;   /* uint32_t */
    obj_array face_verts;   /* uint32_t, 0-based */
    obj_array crease_verts; /* uint32_t, 2 per crease */
    obj_array crease_sharp; /* float */
    obj_array crease_lines; /* uint32_t */
    obj_array corner_verts; /* uint32_t */
    obj_array corner_sharp; /* float */
    obj_array corner_lines; /* uint32_t */
    obj_array hole_faces;   /* uint32_t */
    obj_array hole_lines;   /* uint32_t */
    obj_array tag_ints;     /* long long, scratch for one tag */
    obj_array tag_floats;   /* float, scratch for one tag */
    size_t vertex_count;
    uint32_t max_index; /* largest 0-based vertex index a face used */
    bool any_index;
    pb_mesh_settings settings;
} obj_parser;

/* ---- characters and tokens ---- */

static bool is_blank(char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

/* Length of a `\` line continuation at p (backslash, optional CR, LF), or 0. */
static size_t continuation_length(const char *p)
{
    if (p[0] != '\\')
        return 0;
    if (p[1] == '\n')
        return 2;
    if (p[1] == '\r' && p[2] == '\n')
        return 3;
    return 0;
}

static bool is_delimiter(const char *p)
{
    return *p == '\0' || *p == '\n' || is_blank(*p) || continuation_length(p) != 0;
}

static const char *token_end(const char *p)
{
    while (!is_delimiter(p))
        p++;
    return p;
}

/* Skips blanks and line continuations, counting lines. */
static void skip_blanks(obj_parser *ps)
{
    for (;;) {
        size_t n;
        if (is_blank(*ps->p)) {
            ps->p++;
        } else if ((n = continuation_length(ps->p)) != 0) {
            ps->p += n;
            ps->line++;
        } else {
            return;
        }
    }
}

/* After skip_blanks(): true at the end of the statement (newline, end of
 * text, or a comment). */
static bool at_statement_end(const obj_parser *ps)
{
    return *ps->p == '\0' || *ps->p == '\n' || *ps->p == '#';
}

/* Moves to the start of the next line (a comment runs to the newline). */
static void next_line(obj_parser *ps)
{
    /* Fast path for skipped statements (vt, vn...): a line with no
     * continuation and no comment. */
    const char *nl = strchr(ps->p, '\n');
    if (nl != NULL && (nl == ps->p || nl[-1] != '\\') &&
        !(nl - ps->p >= 2 && nl[-1] == '\r' && nl[-2] == '\\') &&
        memchr(ps->p, '#', (size_t)(nl - ps->p)) == NULL) {
        ps->p = nl + 1;
        ps->line++;
        return;
    }
    for (;;) {
        size_t n;
        char c = *ps->p;
        if (c == '\0')
            return;
        if (c == '\n') {
            ps->p++;
            ps->line++;
            return;
        }
        if (c == '#') {
            const char *eol = strchr(ps->p, '\n');
            ps->p = eol ? eol : ps->p + strlen(ps->p);
        } else if ((n = continuation_length(ps->p)) != 0) {
            ps->p += n;
            ps->line++;
        } else {
            ps->p++;
        }
    }
}

/* Copies the token at p into `out` for a message, shortened with "...". */
static const char *show_token(const char *p, char out[TOKEN_SHOWN])
{
    size_t n = (size_t)(token_end(p) - p);
    if (n >= TOKEN_SHOWN - 4) {
        memcpy(out, p, TOKEN_SHOWN - 4);
        memcpy(out + TOKEN_SHOWN - 4, "...", 4);
    } else {
        memcpy(out, p, n);
        out[n] = '\0';
    }
    return out;
}

/* The k-th (0-based) blank-separated token after `p`, for messages. */
static const char *nth_token(const char *p, size_t k, char out[TOKEN_SHOWN])
{
    for (;;) {
        for (;;) {
            size_t n = continuation_length(p);
            if (is_blank(*p))
                p++;
            else if (n != 0)
                p += n;
            else
                break;
        }
        if (k == 0 || *p == '\0' || *p == '\n')
            break;
        p = token_end(p);
        k--;
    }
    return show_token(p, out);
}

static pb_result parse_error(obj_parser *ps, pb_result code, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static pb_result parse_error(obj_parser *ps, pb_result code, const char *format, ...)
{
    char message[PB_ERROR_MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    return pb_error_set(ps->err, code, ps->name, ps->line, "%s", message);
}

static void warn(obj_parser *ps, long line, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static void warn(obj_parser *ps, long line, const char *format, ...)
{
    if (ps->diagnostics.warning == NULL)
        return;
    char message[512];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    ps->diagnostics.warning(ps->diagnostics.user, ps->name, line, message);
}

static pb_result no_memory(obj_parser *ps)
{
    return parse_error(ps, PB_ERR_NO_MEMORY, "out of memory reading the mesh");
}

static uint32_t line_u32(long line)
{
    return line > (long)UINT32_MAX ? UINT32_MAX : (uint32_t)line;
}

/* ---- numbers ---- */

static const double pow10_exact[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                       1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                       1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/* A decimal with at most 19 significant digits whose value is an integer
 * below 2^53 times 10^e, |e| <= 22, is one correctly rounded operation on
 * exact doubles (Clinger's fast path).  Returns false to ask for strtod. */
static bool parse_double_fast(const char *s, double *out, const char **end)
{
    bool negative = false;
    if (*s == '+' || *s == '-')
        negative = *s++ == '-';
    uint64_t mantissa = 0;
    int digits = 0, exponent = 0;
    bool any = false;
    while (*s >= '0' && *s <= '9') {
        if (digits < 19) {
            mantissa = mantissa * 10 + (uint64_t)(*s - '0');
            if (mantissa != 0)
                digits++;
        } else {
            return false;
        }
        any = true;
        s++;
    }
    if (*s == '.') {
        s++;
        while (*s >= '0' && *s <= '9') {
            if (digits >= 19)
                return false;
            mantissa = mantissa * 10 + (uint64_t)(*s - '0');
            if (mantissa != 0)
                digits++;
            exponent--;
            any = true;
            s++;
        }
    }
    if (!any)
        return false;
    if (*s == 'e' || *s == 'E') {
        s++;
        bool exp_negative = false;
        if (*s == '+' || *s == '-')
            exp_negative = *s++ == '-';
        if (!(*s >= '0' && *s <= '9'))
            return false;
        int e = 0;
        while (*s >= '0' && *s <= '9') {
            if (e > 1000)
                return false;
            e = e * 10 + (*s++ - '0');
        }
        exponent += exp_negative ? -e : e;
    }
    if (mantissa > (UINT64_C(1) << 53) || exponent < -22 || exponent > 22)
        return false;
    double value = (double)mantissa;
    value = exponent < 0 ? value / pow10_exact[-exponent] : value * pow10_exact[exponent];
    *out = negative ? -value : value;
    *end = s;
    return true;
}

/* Parses the number token at the cursor (which is not at a statement end). */
static pb_result parse_double(obj_parser *ps, double *out)
{
    const char *end = NULL;
    if (!parse_double_fast(ps->p, out, &end) || !is_delimiter(end)) {
        char *e = NULL;
        *out = strtod(ps->p, &e);
        end = e;
        /* strtod also takes hexadecimal ("0x1p3"), which OBJ does not have. */
        if (end == ps->p || !is_delimiter(end) || memchr(ps->p, 'x', (size_t)(end - ps->p)) ||
            memchr(ps->p, 'X', (size_t)(end - ps->p))) {
            char shown[TOKEN_SHOWN];
            return parse_error(ps, PB_ERR_PARSE, "unparsable number '%s'",
                               show_token(ps->p, shown));
        }
    }
    ps->p = end;
    return PB_OK;
}

/* An integer token: optional sign and decimal digits, up to +-2^62. */
static bool scan_integer(const char *s, long long *out, const char **end)
{
    bool negative = false;
    if (*s == '+' || *s == '-')
        negative = *s++ == '-';
    if (!(*s >= '0' && *s <= '9'))
        return false;
    unsigned long long v = 0;
    while (*s >= '0' && *s <= '9') {
        if (v > (1ULL << 62) / 10)
            v = (1ULL << 62); /* saturate: reported as out of range */
        else
            v = v * 10 + (unsigned long long)(*s - '0');
        s++;
    }
    if (v > (1ULL << 62))
        v = 1ULL << 62;
    *out = negative ? -(long long)v : (long long)v;
    *end = s;
    return true;
}

/* ---- statements ---- */

static pb_result parse_vertex(obj_parser *ps)
{
    if (ps->vertex_count >= ps->limits.max_vertices)
        return parse_error(ps, PB_ERR_LIMIT, "more than %zu %s (the reader's limit)",
                           ps->limits.max_vertices,
                           pb_plural(ps->limits.max_vertices, "vertex", "vertices"));
    if (!array_reserve(&ps->positions, 3, sizeof(double)))
        return no_memory(ps);
    double *xyz = (double *)ps->positions.data + ps->positions.count;
    size_t n = 0;
    for (;;) {
        skip_blanks(ps);
        if (at_statement_end(ps))
            break;
        const char *token = ps->p;
        double value;
        pb_result r = parse_double(ps, &value);
        if (r != PB_OK)
            return r;
        if (n < 3) {
            if (!isfinite(value)) {
                char shown[TOKEN_SHOWN];
                return parse_error(ps, PB_ERR_INVALID_INPUT,
                                   "non-finite vertex coordinate '%s' (NaN or infinite)",
                                   show_token(token, shown));
            }
            xyz[n] = value;
        }
        n++;
    }
    if (n < 3)
        return parse_error(ps, PB_ERR_PARSE, "vertex has %zu %s; 'v' needs x y z", n,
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
    if (!scan_integer(s, index, &s))
        return false;
    if (*s == '/') {
        s++;
        if (*s == '/') {
            if (!scan_integer(s + 1, &unused, &s))
                return false;
        } else {
            if (!scan_integer(s, &unused, &s))
                return false;
            if (*s == '/' && !scan_integer(s + 1, &unused, &s))
                return false;
        }
    }
    *end = s;
    return is_delimiter(s);
}

static pb_result parse_face(obj_parser *ps)
{
    if (ps->face_sizes.count >= ps->limits.max_faces)
        return parse_error(ps, PB_ERR_LIMIT, "more than %zu %s (the reader's limit)",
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
            return parse_error(ps, PB_ERR_PARSE,
                               "bad face vertex '%s' (expected v, v/vt, v//vn or v/vt/vn)",
                               show_token(ps->p, shown));
        uint32_t index;
        if (v == 0) {
            return parse_error(ps, PB_ERR_INVALID_INPUT,
                               "vertex index 0 in '%s': OBJ indices start at 1",
                               show_token(ps->p, shown));
        } else if (v > 0) {
            if (v > (long long)UINT32_MAX - 1)
                return parse_error(ps, PB_ERR_INVALID_INPUT,
                                   "vertex index '%s' out of range (the file has %zu %s so far)",
                                   show_token(ps->p, shown), ps->vertex_count,
                                   pb_plural(ps->vertex_count, "vertex", "vertices"));
            index = (uint32_t)(v - 1);
            if (!ps->any_index || index > ps->max_index)
                ps->max_index = index;
            ps->any_index = true;
        } else {
            if ((unsigned long long)(-v) > ps->vertex_count)
                return parse_error(ps, PB_ERR_INVALID_INPUT,
                                   "relative vertex index '%s' out of range: it reaches before "
                                   "the first vertex (%zu %s so far)",
                                   show_token(ps->p, shown), ps->vertex_count,
                                   pb_plural(ps->vertex_count, "vertex", "vertices"));
            index = (uint32_t)((long long)ps->vertex_count + v);
        }
        if (ps->face_verts.count >= ps->limits.max_face_vertices)
            return parse_error(ps, PB_ERR_LIMIT,
                               "more than %zu face-vertices in all (the reader's limit)",
                               ps->limits.max_face_vertices);
        if (!array_reserve(&ps->face_verts, 1, sizeof(uint32_t)))
            return no_memory(ps);
        ((uint32_t *)ps->face_verts.data)[ps->face_verts.count++] = index;
        n++;
        ps->p = end;
    }
    if (n < 3)
        return parse_error(ps, PB_ERR_INVALID_INPUT, "face has %zu %s; a face needs at least 3", n,
                           pb_plural(n, "vertex", "vertices"));
    /* Small faces are checked here, to show the tokens; larger ones by
     * pb_mesh_create_checked(), which reports them at this line too. */
    const uint32_t *fv = (const uint32_t *)ps->face_verts.data + first;
    if (n <= 16) {
        for (size_t i = 1; i < n; i++)
            for (size_t j = 0; j < i; j++)
                if (fv[i] == fv[j]) {
                    char a[TOKEN_SHOWN], b[TOKEN_SHOWN];
                    return parse_error(ps, PB_ERR_INVALID_INPUT,
                                       "face repeats vertex %u ('%s' and '%s'): a face may use "
                                       "a vertex only once",
                                       fv[i] + 1, nth_token(start, j, a), nth_token(start, i, b));
                }
    }
    if (n > UINT32_MAX)
        return parse_error(ps, PB_ERR_LIMIT, "face has too many vertices");
    if (!array_reserve(&ps->face_sizes, 1, sizeof(uint32_t)) ||
        !array_reserve(&ps->face_lines, 1, sizeof(uint32_t)))
        return no_memory(ps);
    ((uint32_t *)ps->face_sizes.data)[ps->face_sizes.count++] = (uint32_t)n;
    ((uint32_t *)ps->face_lines.data)[ps->face_lines.count++] = line_u32(line);
    return PB_OK;
}

typedef enum tag_kind {
    TAG_UNKNOWN,
    TAG_CREASE,
    TAG_CORNER,
    TAG_HOLE,
    TAG_INTERPOLATE_BOUNDARY,
    TAG_CREASE_METHOD,
    TAG_SMOOTH_TRIANGLES
} tag_kind;

static bool token_is(const char *token, size_t length, const char *word)
{
    return strlen(word) == length && memcmp(token, word, length) == 0;
}

static tag_kind tag_kind_of(const char *name, size_t length)
{
    if (token_is(name, length, "crease"))
        return TAG_CREASE;
    if (token_is(name, length, "corner"))
        return TAG_CORNER;
    if (token_is(name, length, "hole"))
        return TAG_HOLE;
    if (token_is(name, length, "interpolateboundary"))
        return TAG_INTERPOLATE_BOUNDARY;
    if (token_is(name, length, "creasemethod"))
        return TAG_CREASE_METHOD;
    if (token_is(name, length, "smoothtriangles"))
        return TAG_SMOOTH_TRIANGLES;
    return TAG_UNKNOWN;
}

/* "nI/nF/nS" with three non-negative ints. */
static bool scan_tag_counts(const char *s, long long counts[3], const char **end)
{
    for (int i = 0; i < 3; i++) {
        if (!(*s >= '0' && *s <= '9') || !scan_integer(s, &counts[i], &s) || counts[i] > INT32_MAX)
            return false;
        if (i < 2 && *s++ != '/')
            return false;
    }
    *end = s;
    return is_delimiter(s);
}

/* Appends one crease/corner/hole item with the tag's line. */
static pb_result push_item(obj_parser *ps, obj_array *verts, size_t per_item, const long long *v,
                           obj_array *sharp, float s, obj_array *lines)
{
    if (!array_reserve(verts, per_item, sizeof(uint32_t)) ||
        (sharp && !array_reserve(sharp, 1, sizeof(float))) ||
        !array_reserve(lines, 1, sizeof(uint32_t)))
        return no_memory(ps);
    for (size_t i = 0; i < per_item; i++)
        ((uint32_t *)verts->data)[verts->count++] = (uint32_t)v[i];
    if (sharp)
        ((float *)sharp->data)[sharp->count++] = s;
    ((uint32_t *)lines->data)[lines->count++] = line_u32(ps->line);
    return PB_OK;
}

static pb_result interpret_tag(obj_parser *ps, tag_kind kind, const char *tag_name,
                               const long long counts[3], const char *string, size_t string_length);

static pb_result parse_tag(obj_parser *ps)
{
    long line = ps->line;
    char shown[TOKEN_SHOWN];
    skip_blanks(ps);
    if (at_statement_end(ps))
        return parse_error(ps, PB_ERR_PARSE, "tag line without a name ('t name nI/nF/nS ...')");
    const char *name = ps->p;
    size_t name_length = (size_t)(token_end(name) - name);
    char tag_name[TOKEN_SHOWN];
    show_token(name, tag_name);
    ps->p += name_length;
    tag_kind kind = tag_kind_of(name, name_length);
    if (kind == TAG_UNKNOWN) {
        /* The caller skips the rest of the statement. */
        warn(ps, line, "tag '%s' is not supported and was ignored", tag_name);
        return PB_OK;
    }

    skip_blanks(ps);
    long long counts[3];
    const char *end;
    if (at_statement_end(ps) || !scan_tag_counts(ps->p, counts, &end))
        return parse_error(ps, PB_ERR_PARSE,
                           "tag '%s': bad value counts '%s' (expected nI/nF/nS, e.g. 2/1/0)",
                           tag_name, at_statement_end(ps) ? "" : show_token(ps->p, shown));
    ps->p = end;

    ps->tag_ints.count = 0;
    ps->tag_floats.count = 0;
    static const char *const kinds[3] = {"ints", "floats", "strings"};
    static const char *const kinds_one[3] = {"int", "float", "string"};
    const char *string = NULL;
    size_t string_length = 0;
    for (int k = 0; k < 3; k++) {
        for (long long i = 0; i < counts[k]; i++) {
            skip_blanks(ps);
            if (at_statement_end(ps))
                return parse_error(ps, PB_ERR_PARSE, "tag '%s' announces %lld %s but has only %lld",
                                   tag_name, counts[k], counts[k] == 1 ? kinds_one[k] : kinds[k],
                                   i);
            if (k == 0) {
                long long v;
                if (!scan_integer(ps->p, &v, &end) || !is_delimiter(end))
                    return parse_error(ps, PB_ERR_PARSE, "tag '%s': unparsable integer '%s'",
                                       tag_name, show_token(ps->p, shown));
                if (v < INT32_MIN || v > INT32_MAX)
                    return parse_error(ps, PB_ERR_INVALID_INPUT,
                                       "tag '%s': integer '%s' out of range", tag_name,
                                       show_token(ps->p, shown));
                if (!array_reserve(&ps->tag_ints, 1, sizeof(long long)))
                    return no_memory(ps);
                ((long long *)ps->tag_ints.data)[ps->tag_ints.count++] = v;
                ps->p = end;
            } else if (k == 1) {
                double v;
                pb_result r = parse_double(ps, &v);
                if (r != PB_OK)
                    return r;
                if (!array_reserve(&ps->tag_floats, 1, sizeof(float)))
                    return no_memory(ps);
                ((float *)ps->tag_floats.data)[ps->tag_floats.count++] = (float)v;
            } else {
                if (string == NULL) {
                    string = ps->p;
                    string_length = (size_t)(token_end(ps->p) - ps->p);
                }
                ps->p = token_end(ps->p);
            }
        }
    }
    skip_blanks(ps);
    if (!at_statement_end(ps))
        return parse_error(ps, PB_ERR_PARSE,
                           "tag '%s' has more values than its counts %lld/%lld/%lld announce: "
                           "'%s'",
                           tag_name, counts[0], counts[1], counts[2], show_token(ps->p, shown));

    long current_line = ps->line;
    ps->line = line; /* items of this tag are reported at its first line */
    pb_result r = interpret_tag(ps, kind, tag_name, counts, string, string_length);
    ps->line = current_line;
    return r;
}

static pb_result interpret_tag(obj_parser *ps, tag_kind kind, const char *tag_name,
                               const long long counts[3], const char *string, size_t string_length)
{
    char shown[TOKEN_SHOWN];
    const long long *ints = ps->tag_ints.data;
    const float *floats = ps->tag_floats.data;
    size_t n_ints = ps->tag_ints.count, n_floats = ps->tag_floats.count;
    pb_result r = PB_OK;
    switch (kind) {
    case TAG_CREASE:
    case TAG_CORNER: {
        bool crease = kind == TAG_CREASE;
        size_t per_item = crease ? 2 : 1;
        if (crease && n_ints % 2 != 0)
            return parse_error(ps, PB_ERR_PARSE,
                               "crease tag has %zu %s; it needs pairs of vertex indices", n_ints,
                               pb_plural(n_ints, "int", "ints"));
        if (n_ints > 0 && n_floats == 0)
            return parse_error(ps, PB_ERR_PARSE, "%s tag has no sharpness value", tag_name);
        /* OpenSubdiv's rule: the item starting at int j takes floats[j] if
         * there is more than one float, else floats[0]. */
        if (n_floats > 1 && n_ints > 0 && n_ints - per_item >= n_floats)
            return parse_error(ps, PB_ERR_PARSE,
                               "%s tag has %zu sharpness values for %zu ints; OpenSubdiv takes "
                               "the value at each item's first int position, so it needs 1 "
                               "value or at least %zu",
                               tag_name, n_floats, n_ints, n_ints - per_item + 1);
        for (size_t j = 0; j < n_ints; j++)
            if (ints[j] < 0)
                return parse_error(ps, PB_ERR_INVALID_INPUT,
                                   "%s tag: vertex index %lld out of range (tag indices are "
                                   "0-based)",
                                   tag_name, ints[j]);
        for (size_t j = 0; j + per_item <= n_ints && r == PB_OK; j += per_item) {
            float s = n_floats > 1 ? floats[j] : floats[0];
            if (crease)
                r = push_item(ps, &ps->crease_verts, 2, ints + j, &ps->crease_sharp, s,
                              &ps->crease_lines);
            else
                r = push_item(ps, &ps->corner_verts, 1, ints + j, &ps->corner_sharp, s,
                              &ps->corner_lines);
        }
        break;
    }
    case TAG_HOLE:
        for (size_t j = 0; j < n_ints && r == PB_OK; j++) {
            if (ints[j] < 0)
                return parse_error(ps, PB_ERR_INVALID_INPUT,
                                   "hole tag: face index %lld out of range (tag indices are "
                                   "0-based)",
                                   ints[j]);
            r = push_item(ps, &ps->hole_faces, 1, ints + j, NULL, 0.0f, &ps->hole_lines);
        }
        break;
    case TAG_INTERPOLATE_BOUNDARY:
        if (n_ints != 1)
            return parse_error(ps, PB_ERR_PARSE,
                               "interpolateboundary tag needs exactly 1 int (it has %zu)", n_ints);
        if (ints[0] < 0 || ints[0] > 2)
            return parse_error(ps, PB_ERR_INVALID_INPUT,
                               "interpolateboundary %lld out of range: expected 0 (none), 1 "
                               "(edge and corner) or 2 (edge only)",
                               ints[0]);
        ps->settings.boundary = (pb_boundary_interp)ints[0];
        ps->settings.boundary_source = PB_SETTING_TAG;
        break;
    case TAG_CREASE_METHOD:
    case TAG_SMOOTH_TRIANGLES: {
        bool method = kind == TAG_CREASE_METHOD;
        const char *a = method ? "normal" : "catmark", *b = method ? "chaikin" : "smooth";
        if (counts[2] != 1)
            return parse_error(ps, PB_ERR_PARSE, "%s tag needs exactly 1 string (it has %lld)",
                               tag_name, counts[2]);
        int value = token_is(string, string_length, a)   ? 0
                    : token_is(string, string_length, b) ? 1
                                                         : -1;
        if (value < 0)
            return parse_error(ps, PB_ERR_INVALID_INPUT, "%s '%s': expected %s or %s", tag_name,
                               show_token(string, shown), a, b);
        if (method) {
            ps->settings.crease_method = value ? PB_CREASE_CHAIKIN : PB_CREASE_UNIFORM;
            ps->settings.crease_method_source = PB_SETTING_TAG;
        } else {
            ps->settings.triangles = value ? PB_TRIANGLES_SMOOTH : PB_TRIANGLES_CATMARK;
            ps->settings.triangles_source = PB_SETTING_TAG;
        }
        break;
    }
    case TAG_UNKNOWN:
        break;
    }
    return r;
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
            next_line(ps);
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
            r = parse_tag(ps);
        } else if (!statement_ignored(word, length)) {
            char shown[TOKEN_SHOWN];
            warn(ps, ps->line, "statement '%s' is not supported and was ignored",
                 show_token(word, shown));
        }
        if (r != PB_OK)
            return r;
        next_line(ps);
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
                pb_result r = parse_error(ps, PB_ERR_INVALID_INPUT,
                                          "vertex index '%s' out of range: the file has %zu "
                                          "%s",
                                          nth_token(p, k, shown), ps->vertex_count,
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
        .settings = ps->settings,
    };
    pb_mesh_fault fault;
    pb_mesh_adopt adopt = {ps->positions.data, ps->face_verts.data};
    r = pb_mesh_create_checked(&desc, out_mesh, ps->err, &fault, &adopt);
    if (adopt.positions == NULL)
        ps->positions.data = NULL;
    if (adopt.face_vertices == NULL)
        ps->face_verts.data = NULL;
    if (r == PB_OK)
        return PB_OK;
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
    ps.name = name;
    ps.text = text;
    ps.p = text;
    ps.line = 1;
    ps.err = err;
    ps.limits = resolve_limits(options);
    if (options != NULL)
        ps.diagnostics = options->diagnostics;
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

static pb_result io_error(pb_error *err, const char *path, const char *what, int error_number)
{
    char reason[256];
    if (strerror_r(error_number, reason, sizeof reason) != 0)
        snprintf(reason, sizeof reason, "error %d", error_number);
    return pb_error_set(err, PB_ERR_IO, path, 0, "cannot %s the file: %s", what, reason);
}

pb_result pb_mesh_read_obj(const char *path, const pb_mesh_read_options *options,
                           pb_mesh **out_mesh, pb_error *err)
{
    if (out_mesh == NULL || path == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0,
                            "pb_mesh_read_obj: path and out_mesh must not be NULL");
    *out_mesh = NULL;
    pb_mesh_limits limits = resolve_limits(options);
    FILE *file = fopen(path, "rb");
    if (file == NULL)
        return io_error(err, path, "open", errno);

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
                r = io_error(err, path, "read", errno);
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
