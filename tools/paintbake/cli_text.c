/* Text buffers and number formatting of the subcommands (see cli_text.h).
 *
 * Formatting text is the slow part of commands that print millions of
 * numbers (snprintf "%.9g" costs more than evaluating the point), so "%.9g"
 * has its own exact formatter, checked byte for byte against printf by the
 * tests. */
#include "cli_text.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- text buffers ------------------------------------------------------ */

void cli_text_free(cli_text *text)
{
    free(text->data);
    memset(text, 0, sizeof *text);
}

char *cli_text_reserve(cli_text *text, size_t extra)
{
    if (text->failed)
        return NULL;
    if (extra > SIZE_MAX - text->size) {
        text->failed = 1;
        return NULL;
    }
    size_t need = text->size + extra;
    if (need > text->capacity) {
        size_t capacity = text->capacity ? text->capacity : 4096;
        while (capacity < need)
            capacity = capacity > SIZE_MAX / 2 ? need : capacity * 2;
        char *data = realloc(text->data, capacity);
        if (data == NULL) {
            text->failed = 1;
            return NULL;
        }
        text->data = data;
        text->capacity = capacity;
    }
    return text->data + text->size;
}

void cli_text_append(cli_text *text, const char *bytes, size_t count)
{
    char *p = cli_text_reserve(text, count);
    if (p) {
        memcpy(p, bytes, count);
        text->size += count;
    }
}

void cli_text_printf(cli_text *text, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    char small[256];
    int n = vsnprintf(small, sizeof small, format, ap);
    va_end(ap);
    if (n < 0) {
        text->failed = 1;
        return;
    }
    if ((size_t)n < sizeof small) {
        cli_text_append(text, small, (size_t)n);
        return;
    }
    char *p = cli_text_reserve(text, (size_t)n + 1);
    if (p == NULL)
        return;
    va_start(ap, format);
    vsnprintf(p, (size_t)n + 1, format, ap);
    va_end(ap);
    text->size += (size_t)n;
}

void cli_text_u32(cli_text *text, uint32_t value)
{
    char digits[10];
    int n = 0;
    do {
        digits[n++] = (char)('0' + value % 10);
        value /= 10;
    } while (value);
    char *p = cli_text_reserve(text, (size_t)n);
    if (p == NULL)
        return;
    for (int i = 0; i < n; i++)
        p[i] = digits[n - 1 - i];
    text->size += (size_t)n;
}

/* Powers of ten exact in x87 long double (5^27 < 2^64). */
static const long double exact_pow10[28] = {1e0L,  1e1L,  1e2L,  1e3L,  1e4L,  1e5L,  1e6L,
                                            1e7L,  1e8L,  1e9L,  1e10L, 1e11L, 1e12L, 1e13L,
                                            1e14L, 1e15L, 1e16L, 1e17L, 1e18L, 1e19L, 1e20L,
                                            1e21L, 1e22L, 1e23L, 1e24L, 1e25L, 1e26L, 1e27L};

/* |x| * 10^k with one rounding when 10^|k| is exact; 0 if it is not. */
static int scale_pow10(double a, int k, long double *out)
{
    if (k > 27 || k < -27)
        return 0;
    *out = k >= 0 ? (long double)a * exact_pow10[k] : (long double)a / exact_pow10[-k];
    return 1;
}

int cli_format_g9(char *p, double x)
{
    /* printf's "%.9g" without printf's arbitrary-precision path: the 9
     * significant digits come from |x| * 10^(8-e) in long double (64-bit
     * mantissa, one rounding, so the scaled value is within 1e-10 of exact).
     * When that leaves any doubt about the rounding of the 9th digit (a tie
     * or near-tie), or the platform's long double is no wider than double,
     * or the exponent is far out, it falls back to snprintf: the result is
     * always byte-identical to printf's. */
    double a = fabs(x);
    if (LDBL_MANT_DIG < 64 || !(a >= 1e-15 && a < 1e15))
        return snprintf(p, 32, "%.9g", x);
    int binary_exponent;
    (void)frexp(a, &binary_exponent);                                /* a in [2^(be-1), 2^be) */
    int e = (int)floor((binary_exponent - 1) * 0.30102999566398120); /* log10(2): e or e-1 */
    long double y = 0.0L;
    for (int attempt = 0; attempt < 3; attempt++) {
        if (!scale_pow10(a, 8 - e, &y))
            return snprintf(p, 32, "%.9g", x);
        if (y < 1e8L)
            e--;
        else if (y >= 1e9L)
            e++;
        else
            break;
    }
    if (!(y >= 1e8L && y < 1e9L))
        return snprintf(p, 32, "%.9g", x);
    long double whole = floorl(y);
    long double frac = y - whole;
    if (frac > 0.5L - 1e-6L && frac < 0.5L + 1e-6L)
        return snprintf(p, 32, "%.9g", x);
    uint32_t digits = (uint32_t)whole + (frac > 0.5L ? 1u : 0u);
    if (digits >= 1000000000u) {
        digits /= 10;
        e++;
    }
    char d[9];
    for (int i = 8; i >= 0; i--) {
        d[i] = (char)('0' + digits % 10);
        digits /= 10;
    }
    int last = 8; /* last significant digit kept (trailing zeros dropped) */
    while (last > 0 && d[last] == '0')
        last--;
    int n = 0;
    if (x < 0)
        p[n++] = '-';
    if (e < -4 || e >= 9) {
        p[n++] = d[0];
        if (last > 0) {
            p[n++] = '.';
            for (int i = 1; i <= last; i++)
                p[n++] = d[i];
        }
        p[n++] = 'e';
        p[n++] = e < 0 ? '-' : '+';
        int ae = e < 0 ? -e : e;
        if (ae >= 100)
            p[n++] = (char)('0' + ae / 100);
        p[n++] = (char)('0' + ae / 10 % 10);
        p[n++] = (char)('0' + ae % 10);
    } else if (e >= 0) {
        for (int i = 0; i <= e; i++)
            p[n++] = d[i];
        if (last > e) {
            p[n++] = '.';
            for (int i = e + 1; i <= last; i++)
                p[n++] = d[i];
        }
    } else {
        p[n++] = '0';
        p[n++] = '.';
        for (int i = 0; i < -e - 1; i++)
            p[n++] = '0';
        for (int i = 0; i <= last; i++)
            p[n++] = d[i];
    }
    p[n] = '\0';
    return n;
}

void cli_text_g9(cli_text *text, double value)
{
    /* "%.9g" is at most 16 characters for a double ("-1.23456789e-308"). */
    char *p = cli_text_reserve(text, 32);
    if (p == NULL)
        return;
    int n = cli_format_g9(p, value);
    if (n > 0 && n < 32)
        text->size += (size_t)n;
    else
        text->failed = 1;
}
