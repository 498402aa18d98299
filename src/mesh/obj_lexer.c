/* The scanner of the OBJ reader: lines, tokens, messages that show the
 * offending token, and numbers.
 *
 * Numbers are parsed in place: a correctly rounded fast path for the usual
 * short decimals, strtod for the rest.  The fast path reads the "C"
 * notation whatever the process locale (up to 19 significant digits and
 * exponents within +-22); the rare rest goes through strtod, which follows
 * LC_NUMERIC.  Arrays grow geometrically with overflow-checked sizes, so
 * there is no per-token allocation. */
#define _POSIX_C_SOURCE 200809L

#include "mesh/obj_parser.h"

#include "core/checked.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

bool pb_obj_array_reserve(obj_array *a, size_t extra, size_t size)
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

/* Moves to the start of the next line (a comment runs to the newline). */
void pb_obj_next_line(obj_parser *ps)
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
const char *pb_obj_show_token(const char *p, char out[TOKEN_SHOWN])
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
const char *pb_obj_nth_token(const char *p, size_t k, char out[TOKEN_SHOWN])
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
    return pb_obj_show_token(p, out);
}

pb_result pb_obj_error(obj_parser *ps, pb_result code, const char *format, ...)
{
    char message[PB_ERROR_MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    return pb_error_set(ps->err, code, ps->name, ps->line, "%s", message);
}

void pb_obj_warn(obj_parser *ps, long line, const char *format, ...)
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

pb_result pb_obj_no_memory(obj_parser *ps)
{
    return pb_obj_error(ps, PB_ERR_NO_MEMORY, "out of memory reading the mesh");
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
pb_result pb_obj_parse_double(obj_parser *ps, double *out)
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
            return pb_obj_error(ps, PB_ERR_PARSE, "unparsable number '%s'",
                                pb_obj_show_token(ps->p, shown));
        }
    }
    ps->p = end;
    return PB_OK;
}

/* An integer token: optional sign and decimal digits, up to +-2^62. */
bool pb_obj_scan_integer(const char *s, long long *out, const char **end)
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
