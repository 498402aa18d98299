/* The `t` tag lines of the OBJ reader, read as OpenSubdiv's regression
 * harness reads them (regression/common/shape_utils.cpp
 * Shape::tag::parseTag and far_utils.h): `t name nI/nF/nS` then nI ints, nF
 * floats and nS strings, indices 0-based as the harness passes them to Far.
 * The rules of each tag and where we are stricter than the harness are in
 * obj_reader.c's opening comment. */
#include "mesh/obj_parser.h"

#include "core/names.h"

#include <stdint.h>

typedef enum tag_kind {
    TAG_UNKNOWN,
    TAG_CREASE,
    TAG_CORNER,
    TAG_HOLE,
    TAG_INTERPOLATE_BOUNDARY,
    TAG_CREASE_METHOD,
    TAG_SMOOTH_TRIANGLES
} tag_kind;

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
        if (!(*s >= '0' && *s <= '9') || !pb_obj_scan_integer(s, &counts[i], &s) ||
            counts[i] > INT32_MAX)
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
    if (!pb_obj_array_reserve(verts, per_item, sizeof(uint32_t)) ||
        (sharp && !pb_obj_array_reserve(sharp, 1, sizeof(float))) ||
        !pb_obj_array_reserve(lines, 1, sizeof(uint32_t)))
        return pb_obj_no_memory(ps);
    for (size_t i = 0; i < per_item; i++)
        ((uint32_t *)verts->data)[verts->count++] = (uint32_t)v[i];
    if (sharp)
        ((float *)sharp->data)[sharp->count++] = s;
    ((uint32_t *)lines->data)[lines->count++] = line_u32(ps->line);
    return PB_OK;
}

static pb_result interpret_tag(obj_parser *ps, tag_kind kind, const char *tag_name,
                               const long long counts[3], const char *string, size_t string_length);

pb_result pb_obj_parse_tag(obj_parser *ps)
{
    long line = ps->line;
    char shown[TOKEN_SHOWN];
    skip_blanks(ps);
    if (at_statement_end(ps))
        return pb_obj_error(ps, PB_ERR_PARSE, "tag line without a name ('t name nI/nF/nS ...')");
    const char *name = ps->p;
    size_t name_length = (size_t)(token_end(name) - name);
    char tag_name[TOKEN_SHOWN];
    pb_obj_show_token(name, tag_name);
    ps->p += name_length;
    tag_kind kind = tag_kind_of(name, name_length);
    if (kind == TAG_UNKNOWN) {
        /* The caller skips the rest of the statement. */
        pb_obj_warn(ps, line, "tag '%s' is not supported and was ignored", tag_name);
        return PB_OK;
    }

    skip_blanks(ps);
    long long counts[3];
    const char *end;
    if (at_statement_end(ps) || !scan_tag_counts(ps->p, counts, &end))
        return pb_obj_error(ps, PB_ERR_PARSE,
                            "tag '%s': bad value counts '%s' (expected nI/nF/nS, e.g. 2/1/0)",
                            tag_name, at_statement_end(ps) ? "" : pb_obj_show_token(ps->p, shown));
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
                return pb_obj_error(ps, PB_ERR_PARSE,
                                    "tag '%s' announces %lld %s but has only %lld", tag_name,
                                    counts[k], counts[k] == 1 ? kinds_one[k] : kinds[k], i);
            if (k == 0) {
                long long v;
                if (!pb_obj_scan_integer(ps->p, &v, &end) || !is_delimiter(end))
                    return pb_obj_error(ps, PB_ERR_PARSE, "tag '%s': unparsable integer '%s'",
                                        tag_name, pb_obj_show_token(ps->p, shown));
                if (v < INT32_MIN || v > INT32_MAX)
                    return pb_obj_error(ps, PB_ERR_INVALID_INPUT,
                                        "tag '%s': integer '%s' out of range", tag_name,
                                        pb_obj_show_token(ps->p, shown));
                if (!pb_obj_array_reserve(&ps->tag_ints, 1, sizeof(long long)))
                    return pb_obj_no_memory(ps);
                ((long long *)ps->tag_ints.data)[ps->tag_ints.count++] = v;
                ps->p = end;
            } else if (k == 1) {
                double v;
                pb_result r = pb_obj_parse_double(ps, &v);
                if (r != PB_OK)
                    return r;
                if (!pb_obj_array_reserve(&ps->tag_floats, 1, sizeof(float)))
                    return pb_obj_no_memory(ps);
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
        return pb_obj_error(ps, PB_ERR_PARSE,
                            "tag '%s' has more values than its counts %lld/%lld/%lld announce: "
                            "'%s'",
                            tag_name, counts[0], counts[1], counts[2],
                            pb_obj_show_token(ps->p, shown));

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
            return pb_obj_error(ps, PB_ERR_PARSE,
                                "crease tag has %zu %s; it needs pairs of vertex indices", n_ints,
                                pb_plural(n_ints, "int", "ints"));
        if (n_ints > 0 && n_floats == 0)
            return pb_obj_error(ps, PB_ERR_PARSE, "%s tag has no sharpness value", tag_name);
        /* OpenSubdiv's rule: the item starting at int j takes floats[j] if
         * there is more than one float, else floats[0]. */
        if (n_floats > 1 && n_ints > 0 && n_ints - per_item >= n_floats)
            return pb_obj_error(ps, PB_ERR_PARSE,
                                "%s tag has %zu sharpness values for %zu ints; OpenSubdiv takes "
                                "the value at each item's first int position, so it needs 1 "
                                "value or at least %zu",
                                tag_name, n_floats, n_ints, n_ints - per_item + 1);
        for (size_t j = 0; j < n_ints; j++)
            if (ints[j] < 0)
                return pb_obj_error(ps, PB_ERR_INVALID_INPUT,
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
                return pb_obj_error(ps, PB_ERR_INVALID_INPUT,
                                    "hole tag: face index %lld out of range (tag indices are "
                                    "0-based)",
                                    ints[j]);
            r = push_item(ps, &ps->hole_faces, 1, ints + j, NULL, 0.0f, &ps->hole_lines);
        }
        break;
    case TAG_INTERPOLATE_BOUNDARY:
        if (n_ints != 1)
            return pb_obj_error(ps, PB_ERR_PARSE,
                                "interpolateboundary tag needs exactly 1 int (it has %zu)", n_ints);
        if (ints[0] < 0 || ints[0] > 2)
            return pb_obj_error(ps, PB_ERR_INVALID_INPUT,
                                "interpolateboundary %lld out of range: expected 0 (none), 1 "
                                "(edge and corner) or 2 (edge only)",
                                ints[0]);
        ps->settings.boundary = (pb_boundary_interp)ints[0];
        ps->settings_stated |= PB_MESH_STATED_BOUNDARY;
        break;
    case TAG_CREASE_METHOD:
    case TAG_SMOOTH_TRIANGLES: {
        bool method = kind == TAG_CREASE_METHOD;
        const char *a = method ? "normal" : "catmark", *b = method ? "chaikin" : "smooth";
        if (counts[2] != 1)
            return pb_obj_error(ps, PB_ERR_PARSE, "%s tag needs exactly 1 string (it has %lld)",
                                tag_name, counts[2]);
        int value = token_is(string, string_length, a)   ? 0
                    : token_is(string, string_length, b) ? 1
                                                         : -1;
        if (value < 0)
            return pb_obj_error(ps, PB_ERR_INVALID_INPUT, "%s '%s': expected %s or %s", tag_name,
                                pb_obj_show_token(string, shown), a, b);
        if (method) {
            ps->settings.crease_method = value ? PB_CREASE_CHAIKIN : PB_CREASE_UNIFORM;
            ps->settings_stated |= PB_MESH_STATED_CREASE_METHOD;
        } else {
            ps->settings.triangles = value ? PB_TRIANGLES_SMOOTH : PB_TRIANGLES_CATMARK;
            ps->settings_stated |= PB_MESH_STATED_TRIANGLES;
        }
        break;
    }
    case TAG_UNKNOWN:
        break;
    }
    return r;
}
