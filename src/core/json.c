/* The JSON helpers of every reader (core/json.h): one file reader, one
 * parse with its syntax-error position, one unknown/duplicate key check and
 * one set of typed getters, so the scene reader and the manifest reader
 * check a value the same way and name it the same way (file + JSON path).
 *
 * The path is a fixed buffer the cursor appends to and truncates back,
 * so a reader never builds path strings of its own; a path longer than
 * the pb_error's `where` field is cut there, which is all the error could
 * hold anyway. */
#define _POSIX_C_SOURCE 200809L
#define PB_JSON_FAIL_NO_MODEL /* the definitions below are the real ones */
#include "core/json.h"

#include <ctype.h>
#include <errno.h>
#include <stdbool.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

void pb_json_init(pb_json *j, const char *file, pb_json_wording wording, pb_error *err)
{
    memset(j, 0, sizeof *j);
    j->file = file;
    j->wording = wording;
    j->err = err;
}

/* ---- the file ------------------------------------------------------------ */

pb_result pb_json_read_file(const char *path, const char *noun, size_t max_bytes, char **out_text,
                            size_t *out_size, pb_error *err)
{
    *out_text = NULL;
    *out_size = 0;
    FILE *f = fopen(path, "rb");
    if (f == NULL) /* ENOMEM: fopen's own buffer, the file is fine */
        return pb_error_set_errno(err, errno, path, 0, "cannot open %s", noun);
    /* A regular file is read in one allocation of its size; anything else
     * (a pipe) grows by doubling.  Either way the cap is checked on what
     * is actually read, so a file that grows meanwhile cannot pass it. */
    struct stat st;
    size_t cap = 65536;
    if (fstat(fileno(f), &st) == 0 && S_ISREG(st.st_mode) && st.st_size >= 0) {
        if ((uint64_t)st.st_size > max_bytes) {
            fclose(f);
            return pb_error_set(err, PB_ERR_LIMIT, path, 0,
                                "%s is larger than the limit of %zu bytes", noun, max_bytes);
        }
        cap = (size_t)st.st_size + 1; /* + 1: EOF is seen without a second allocation */
    }
    if (cap > max_bytes + 1)
        cap = max_bytes + 1;
    size_t size = 0;
    char *text = malloc(cap + 1);
    pb_result r = text ? PB_OK : pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
    while (r == PB_OK) {
        if (size == cap) {
            if (cap > max_bytes) {
                r = pb_error_set(err, PB_ERR_LIMIT, path, 0,
                                 "%s is larger than the limit of %zu bytes", noun, max_bytes);
                break;
            }
            size_t ncap = cap * 2 > max_bytes + 1 ? max_bytes + 1 : cap * 2;
            char *t = realloc(text, ncap + 1);
            if (t == NULL) {
                r = pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
                break;
            }
            text = t;
            cap = ncap;
        }
        size_t got = fread(text + size, 1, cap - size, f);
        size += got;
        if (got == 0) {
            if (ferror(f))
                r = pb_error_set_errno(err, errno, path, 0, "cannot read %s", noun);
            break;
        }
    }
    fclose(f);
    if (r != PB_OK) {
        free(text);
        return r;
    }
    text[size] = '\0';
    *out_text = text;
    *out_size = size;
    return PB_OK;
}

/* ---- parsing ------------------------------------------------------------- */

/* What is wrong at the first error of `text`: cJSON gives only a position,
 * so the text is scanned again with the grammar's states (what may come
 * next: a value, a key, a ':', a ',' or a closing bracket) and the first
 * character that does not fit is described.  NULL when the scan finds
 * nothing wrong (cJSON refused something it alone minds). */
enum { JSON_NESTING_LIMIT = 1000 }; /* cJSON's CJSON_NESTING_LIMIT */

typedef enum {
    WANT_VALUE,
    WANT_VALUE_OR_CLOSE, /* just after '[' */
    WANT_KEY,
    WANT_KEY_OR_CLOSE, /* just after '{' */
    WANT_COLON,
    WANT_COMMA_OR_CLOSE,
    WANT_NOTHING /* the top-level value is complete */
} json_want;

static const char *scan_string(const char *text, size_t size, size_t *i)
{
    for ((*i)++; *i < size; (*i)++) {
        unsigned char c = (unsigned char)text[*i];
        if (c == '"')
            return NULL;
        if (c == '\\') {
            if (*i + 1 >= size)
                break;
            char e = text[++*i];
            if (e == 'u') {
                for (int k = 0; k < 4; k++)
                    if (*i + 1 >= size || !isxdigit((unsigned char)text[++*i]))
                        return "a \\u escape needs four hexadecimal digits";
            } else if (strchr("\"\\/bfnrt", e) == NULL || e == '\0') {
                return "invalid escape in a string (\\\", \\\\, \\/, \\b, \\f, \\n, \\r, \\t or "
                       "\\uXXXX)";
            }
        }
    }
    return "unterminated string (no closing '\"')";
}

static const char *expected_text(json_want want, char open)
{
    switch (want) {
    case WANT_VALUE:
        return "expected a value (a string, number, object, array, true, false or null)";
    case WANT_VALUE_OR_CLOSE:
        return "expected a value or ']'";
    case WANT_KEY:
        return "expected a key (a string in double quotes)";
    case WANT_KEY_OR_CLOSE:
        return "expected a key (a string in double quotes) or '}'";
    case WANT_COLON:
        return "expected ':' after the key";
    case WANT_COMMA_OR_CLOSE:
        return open == '{' ? "expected ',' or '}'" : "expected ',' or ']'";
    default:
        return "unexpected text after the JSON value";
    }
}

static const char *describe_syntax_error(const char *text, size_t size)
{
    char stack[JSON_NESTING_LIMIT + 1];
    size_t depth = 0, i = 0;
    json_want want = WANT_VALUE;
    if (size >= 3 && memcmp(text, "\xEF\xBB\xBF", 3) == 0)
        i = 3;
    for (; i < size; i++) {
        char c = text[i];
        if (c == ' ' || c == '\t' || c == '\n' || c == '\r')
            continue;
        if (c == '\0')
            return "a NUL byte in the text";
        char open = depth ? stack[depth - 1] : 0;
        bool value_done = false;
        if (want == WANT_VALUE || want == WANT_VALUE_OR_CLOSE) {
            if (c == '{' || c == '[') {
                if (depth == JSON_NESTING_LIMIT)
                    return "nested more than 1000 levels deep";
                stack[depth++] = c;
                want = c == '{' ? WANT_KEY_OR_CLOSE : WANT_VALUE_OR_CLOSE;
                continue;
            }
            if (c == ']' && want == WANT_VALUE_OR_CLOSE) {
                depth--;
                value_done = true;
            } else if (c == '"') {
                const char *e = scan_string(text, size, &i);
                if (e)
                    return e;
                value_done = true;
            } else if (c == '-' || isdigit((unsigned char)c)) {
                while (i + 1 < size && strchr("0123456789+-.eE", text[i + 1]) && text[i + 1])
                    i++;
                value_done = true;
            } else {
                static const char *const words[3] = {"true", "false", "null"};
                for (int w = 0; w < 3 && !value_done; w++) {
                    size_t n = strlen(words[w]);
                    if (size - i >= n && memcmp(text + i, words[w], n) == 0) {
                        i += n - 1;
                        value_done = true;
                    }
                }
                if (!value_done)
                    return expected_text(want, open);
            }
        } else if (want == WANT_KEY || want == WANT_KEY_OR_CLOSE) {
            if (c == '}' && want == WANT_KEY_OR_CLOSE) {
                depth--;
                value_done = true;
            } else if (c == '"') {
                const char *e = scan_string(text, size, &i);
                if (e)
                    return e;
                want = WANT_COLON;
                continue;
            } else {
                return expected_text(want, open);
            }
        } else if (want == WANT_COLON) {
            if (c != ':')
                return expected_text(want, open);
            want = WANT_VALUE;
            continue;
        } else if (want == WANT_COMMA_OR_CLOSE) {
            if (c == ',') {
                want = open == '{' ? WANT_KEY : WANT_VALUE;
                continue;
            }
            if (c != (open == '{' ? '}' : ']'))
                return expected_text(want, open);
            depth--;
            value_done = true;
        } else {
            return expected_text(want, open);
        }
        if (value_done)
            want = depth ? WANT_COMMA_OR_CLOSE : WANT_NOTHING;
    }
    if (want == WANT_NOTHING)
        return NULL;
    return want == WANT_VALUE && depth == 0 ? "the text is empty: expected a JSON value"
                                            : "unexpected end of the text";
}

static pb_result syntax_error(pb_json *j, const char *text, size_t text_size, const char *at)
{
    size_t offset = at != NULL && at >= text && at <= text + text_size ? (size_t)(at - text) : 0;
    long line = 1, column = 1;
    for (size_t i = 0; i < offset; i++) {
        if (text[i] == '\n') {
            line++;
            column = 1;
        } else if (((unsigned char)text[i] & 0xC0) != 0x80) {
            column++; /* columns count characters: UTF-8 continuation bytes are not one */
        }
    }
    if (j->wording == PB_JSON_MUST_BE) {
        const char *what = describe_syntax_error(text, text_size);
        return pb_error_set(j->err, PB_ERR_PARSE, j->file, line,
                            "JSON syntax error at line %ld, column %ld: %s", line, column,
                            what ? what : "not valid JSON here");
    }
    return pb_error_set(j->err, PB_ERR_PARSE, j->file, line, "not valid JSON");
}

pb_result pb_json_parse(pb_json *j, const char *text, size_t text_size, int strict,
                        cJSON **out_root)
{
    *out_root = NULL;
    const char *end = NULL;
    cJSON *root = NULL;
    errno = 0; /* cJSON fails an allocation as it fails a syntax error: errno tells */
    if (strict) {
        const char *nul = memchr(text, '\0', text_size);
        if (nul != NULL)
            return syntax_error(j, text, text_size, nul);
        /* A UTF-8 byte order mark, as some editors write, is not JSON; skip it. */
        size_t skip = text_size >= 3 && memcmp(text, "\xEF\xBB\xBF", 3) == 0 ? 3 : 0;
        /* text_size + 1: cJSON requires the terminating NUL inside the length
         * to accept the document as complete (require_null_terminated). */
        root = cJSON_ParseWithLengthOpts(text + skip, text_size - skip + 1, &end, 1);
    } else {
        root = cJSON_ParseWithOpts(text, &end, 0);
    }
    if (root == NULL && errno == ENOMEM)
        return pb_error_set(j->err, PB_ERR_NO_MEMORY, j->file, 0, "out of memory parsing the JSON");
    if (root == NULL)
        return syntax_error(j, text, text_size, end);
    *out_root = root;
    return PB_OK;
}

/* ---- the path and the errors --------------------------------------------- */

/* Records n more characters written at the end of the path (snprintf's
 * count: a truncated write stops at the buffer's end). */
static void grow(pb_json *j, int n)
{
    if (n > 0)
        j->len = j->len + (size_t)n < sizeof j->path ? j->len + (size_t)n : sizeof j->path - 1;
}

size_t pb_json_push_key(pb_json *j, const char *key)
{
    size_t old = j->len;
    if (j->len < sizeof j->path)
        grow(j,
             snprintf(j->path + j->len, sizeof j->path - j->len, "%s%s", j->len ? "." : "", key));
    return old;
}

size_t pb_json_push_index(pb_json *j, size_t index)
{
    size_t old = j->len;
    if (j->len < sizeof j->path)
        grow(j, snprintf(j->path + j->len, sizeof j->path - j->len, "[%zu]", index));
    return old;
}

void pb_json_pop(pb_json *j, size_t mark)
{
    j->len = mark;
    j->path[mark] = '\0';
}

pb_result pb_json_vfail(pb_error *err, pb_result code, const char *file, const char *where,
                        const char *format, va_list args)
{
    char message[PB_ERROR_MESSAGE_SIZE];
    vsnprintf(message, sizeof message, format, args);
    pb_error_set(err, code, file, 0, "%s", message);
    pb_error_set_where(err, "%s", where);
    return code;
}

pb_result pb_json_fail(pb_json *j, pb_result code, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    pb_json_vfail(j->err, code, j->file, j->path, format, args);
    va_end(args);
    return code;
}

pb_result pb_json_fail_at(pb_json *j, const char *key, pb_result code, const char *format, ...)
{
    size_t old = pb_json_push_key(j, key);
    va_list args;
    va_start(args, format);
    pb_json_vfail(j->err, code, j->file, j->path, format, args);
    va_end(args);
    pb_json_pop(j, old);
    return code;
}

const char *pb_json_type_name(const cJSON *v)
{
    if (cJSON_IsNumber(v))
        return "a number";
    if (cJSON_IsString(v))
        return "a string";
    if (cJSON_IsArray(v))
        return "an array";
    if (cJSON_IsObject(v))
        return "an object";
    if (cJSON_IsBool(v))
        return "a boolean";
    if (cJSON_IsNull(v))
        return "null";
    return "an invalid value";
}

/* ---- keys ---------------------------------------------------------------- */

/* A key as the error path shows it: the manifest reader has always cut it
 * at 100 characters. */
static const char *shown_key(const pb_json *j, const cJSON *m, char *buf, size_t size)
{
    const char *key = m->string ? m->string : "?";
    if (j->wording != PB_JSON_EXPECTED)
        return key;
    snprintf(buf, size, "%.100s", key);
    return buf;
}

pb_result pb_json_check_unique(pb_json *j, const cJSON *obj, const cJSON *m)
{
    for (const cJSON *p = obj->child; p != m && m->string; p = p->next)
        if (p->string && strcmp(p->string, m->string) == 0) {
            char buf[128];
            return pb_json_fail_at(j, shown_key(j, m, buf, sizeof buf), PB_ERR_INVALID_INPUT,
                                   "duplicate key");
        }
    return PB_OK;
}

pb_result pb_json_check_keys(pb_json *j, const cJSON *obj, const char *const *allowed)
{
    for (const cJSON *m = obj->child; m != NULL; m = m->next) {
        int known = 0;
        for (const char *const *a = allowed; *a != NULL && !known && m->string; a++)
            known = strcmp(*a, m->string) == 0;
        if (known) {
            pb_result r = pb_json_check_unique(j, obj, m);
            if (r != PB_OK)
                return r;
            continue;
        }
        char buf[128];
        const char *key = shown_key(j, m, buf, sizeof buf);
        char list[256];
        size_t used = 0;
        list[0] = '\0';
        for (const char *const *a = allowed; *a != NULL; a++) {
            int n = snprintf(list + used, sizeof list - used, "%s%s", a == allowed ? "" : ", ", *a);
            if (n < 0 || (size_t)n >= sizeof list - used)
                break;
            used += (size_t)n;
        }
        return pb_json_fail_at(j, key, PB_ERR_INVALID_INPUT, "unknown key (allowed here: %s)",
                               list);
    }
    return PB_OK;
}

pb_result pb_json_check_object(pb_json *j, const cJSON *v, const char *const *allowed)
{
    pb_result r = pb_json_value_object(j, v);
    return r == PB_OK ? pb_json_check_keys(j, v, allowed) : r;
}

/* ---- values -------------------------------------------------------------- */

/* "required key is missing" / "missing <noun>" */
static pb_result missing(pb_json *j, const char *noun)
{
    if (j->wording == PB_JSON_MUST_BE)
        return pb_json_fail(j, PB_ERR_INVALID_INPUT, "required key is missing");
    return pb_json_fail(j, PB_ERR_INVALID_INPUT, "missing %s", noun);
}

/* "must be an array, got a string" / "expected an array" */
static pb_result wrong_type(pb_json *j, const cJSON *v, const char *article_noun)
{
    if (j->wording == PB_JSON_MUST_BE)
        return pb_json_fail(j, PB_ERR_INVALID_INPUT, "must be %s, got %s", article_noun,
                            pb_json_type_name(v));
    return pb_json_fail(j, PB_ERR_INVALID_INPUT, "expected %s", article_noun);
}

/* PB_OK when v is present and of its type (`is_type`), else the missing or
 * wrong-type error. */
static pb_result typed(pb_json *j, const cJSON *v, int is_type, const char *noun,
                       const char *article_noun)
{
    if (v == NULL)
        return missing(j, noun);
    return is_type ? PB_OK : wrong_type(j, v, article_noun);
}

pb_result pb_json_value_object(pb_json *j, const cJSON *v)
{
    return typed(j, v, cJSON_IsObject(v), "object", "an object");
}

pb_result pb_json_value_string(pb_json *j, const cJSON *v, const char **out)
{
    pb_result r = typed(j, v, cJSON_IsString(v) && v->valuestring != NULL, "string", "a string");
    if (r == PB_OK)
        *out = v->valuestring;
    return r;
}

pb_result pb_json_value_array(pb_json *j, const cJSON *v, size_t *out_count)
{
    pb_result r = typed(j, v, cJSON_IsArray(v), "array", "an array");
    if (r == PB_OK && out_count)
        *out_count = (size_t)cJSON_GetArraySize(v);
    return r;
}

pb_result pb_json_value_number(pb_json *j, const cJSON *v, double *out)
{
    pb_result r = typed(j, v, cJSON_IsNumber(v), "number", "a number");
    if (r == PB_OK)
        *out = v->valuedouble;
    return r;
}

pb_result pb_json_value_finite(pb_json *j, const cJSON *v, double *out)
{
    double d = 0.0;
    pb_result r = pb_json_value_number(j, v, &d);
    if (r != PB_OK)
        return r;
    if (!isfinite(d))
        return j->wording == PB_JSON_MUST_BE
                   ? pb_json_fail(j, PB_ERR_INVALID_INPUT, "must be a finite number")
                   : pb_json_fail(j, PB_ERR_INVALID_INPUT, "expected a finite number");
    *out = d;
    return PB_OK;
}

pb_result pb_json_value_int(pb_json *j, const cJSON *v, int64_t lo, int64_t hi, int64_t *out)
{
    if (j->wording == PB_JSON_EXPECTED) {
        if (v == NULL)
            return missing(j, "integer");
        if (!cJSON_IsNumber(v) || !isfinite(v->valuedouble) ||
            v->valuedouble != floor(v->valuedouble))
            return pb_json_fail(j, PB_ERR_INVALID_INPUT, "expected an integer");
        if (v->valuedouble < (double)lo || v->valuedouble > (double)hi)
            return pb_json_fail(j, PB_ERR_INVALID_INPUT, "%.17g is outside [%lld, %lld]",
                                v->valuedouble, (long long)lo, (long long)hi);
        *out = (int64_t)v->valuedouble;
        return PB_OK;
    }
    double d = 0.0;
    pb_result r = pb_json_value_finite(j, v, &d);
    if (r != PB_OK)
        return r;
    if (d != floor(d))
        return pb_json_fail(j, PB_ERR_INVALID_INPUT, "must be an integer, got %.17g", d);
    if (d < (double)lo || d > (double)hi)
        return pb_json_fail(j, PB_ERR_INVALID_INPUT, "must be in [%lld,%lld], got %.17g",
                            (long long)lo, (long long)hi, d);
    *out = (int64_t)d;
    return PB_OK;
}

/* ---- members ------------------------------------------------------------- */

/* Member `key` of obj; NULL when absent.  *stop is set when the absence
 * ends the getter: PB_OK (optional) or the "missing" error. */
static const cJSON *member(pb_json *j, const cJSON *obj, const char *key, int required,
                           const char *noun, int *present, pb_result *stop)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(obj, key);
    if (present)
        *present = v != NULL;
    *stop = PB_OK;
    if (v == NULL && required) {
        size_t old = pb_json_push_key(j, key);
        *stop = missing(j, noun);
        pb_json_pop(j, old);
    }
    return v;
}

/* The checks of one member's value, behind one signature: `spec` is what
 * the check needs besides the value (a range, a count), `out` its result. */
typedef pb_result (*value_check)(pb_json *j, const cJSON *v, const void *spec, void *out);

/* Member `key` of obj through `check`, with the key on the path: PB_OK when
 * absent and optional, the "missing" error when absent and required. */
static pb_result checked_member(pb_json *j, const cJSON *obj, const char *key, int required,
                                const char *noun, int *present, value_check check, const void *spec,
                                void *out)
{
    pb_result r;
    const cJSON *v = member(j, obj, key, required, noun, present, &r);
    if (v == NULL)
        return r;
    size_t old = pb_json_push_key(j, key);
    r = check(j, v, spec, out);
    pb_json_pop(j, old);
    return r;
}

static pb_result check_string(pb_json *j, const cJSON *v, const void *spec, void *out)
{
    (void)spec;
    return pb_json_value_string(j, v, out);
}

/* spec: the count's destination (or NULL); out: the array's item. */
static pb_result check_array(pb_json *j, const cJSON *v, const void *spec, void *out)
{
    pb_result r = pb_json_value_array(j, v, (size_t *)spec);
    if (r == PB_OK)
        *(const cJSON **)out = v;
    return r;
}

static pb_result check_finite(pb_json *j, const cJSON *v, const void *spec, void *out)
{
    (void)spec;
    return pb_json_value_finite(j, v, out);
}

static pb_result check_int(pb_json *j, const cJSON *v, const void *spec, void *out)
{
    const int64_t *range = spec;
    return pb_json_value_int(j, v, range[0], range[1], out);
}

pb_result pb_json_string(pb_json *j, const cJSON *obj, const char *key, int required,
                         const char **out)
{
    *out = NULL;
    return checked_member(j, obj, key, required, "string", NULL, check_string, NULL, out);
}

pb_result pb_json_array(pb_json *j, const cJSON *obj, const char *key, int required,
                        const cJSON **out, size_t *out_count)
{
    *out = NULL;
    if (out_count)
        *out_count = 0;
    return checked_member(j, obj, key, required, "array", NULL, check_array, out_count, out);
}

pb_result pb_json_finite(pb_json *j, const cJSON *obj, const char *key, int required, double *out,
                         int *present)
{
    return checked_member(j, obj, key, required, "number", present, check_finite, NULL, out);
}

pb_result pb_json_int(pb_json *j, const cJSON *obj, const char *key, int required, int64_t lo,
                      int64_t hi, int64_t *out, int *present)
{
    const int64_t range[2] = {lo, hi};
    return checked_member(j, obj, key, required, "integer", present, check_int, range, out);
}

/* spec: the count the array must have; out: its numbers. */
static pb_result check_finites(pb_json *j, const cJSON *v, const void *spec, void *out)
{
    size_t count = *(const size_t *)spec;
    double *numbers = out;
    if (!cJSON_IsArray(v))
        return j->wording == PB_JSON_MUST_BE
                   ? pb_json_fail(j, PB_ERR_INVALID_INPUT,
                                  "must be an array of %zu numbers, got %s", count,
                                  pb_json_type_name(v))
                   : pb_json_fail(j, PB_ERR_INVALID_INPUT, "expected an array of %zu numbers",
                                  count);
    if ((size_t)cJSON_GetArraySize(v) != count)
        return pb_json_fail(j, PB_ERR_INVALID_INPUT, "must have %zu numbers, got %zu", count,
                            (size_t)cJSON_GetArraySize(v));
    pb_result r = PB_OK;
    size_t i = 0;
    for (const cJSON *e = v->child; e != NULL && r == PB_OK; e = e->next, i++) {
        size_t old = pb_json_push_index(j, i);
        r = pb_json_value_finite(j, e, &numbers[i]);
        pb_json_pop(j, old);
    }
    return r;
}

pb_result pb_json_finites(pb_json *j, const cJSON *obj, const char *key, int required, size_t count,
                          double *out, int *present)
{
    return checked_member(j, obj, key, required, "array", present, check_finites, &count, out);
}

char *pb_json_strdup(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d)
        memcpy(d, s, n);
    return d;
}
