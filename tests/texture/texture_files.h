/* What the texture tests that compare whole files share: deterministic
 * texel values and a byte-for-byte comparison of two files. */
#ifndef PB_TESTS_TEXTURE_FILES_H
#define PB_TESTS_TEXTURE_FILES_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Deterministic values in [0, 1) (every data type stores them), varied by
 * `seed` so that two versions of a level differ in every texel. */
static inline float tf_value(uint32_t seed, size_t i)
{
    uint32_t x = (uint32_t)i * 2654435761u + seed * 40503u + 12345u;
    x ^= x >> 13;
    x *= 1664525u;
    return (float)((x >> 8) / 16777216.0);
}

static inline unsigned char *tf_slurp(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *b = malloc(n > 0 ? (size_t)n : 1);
    *size = fread(b, 1, (size_t)n, f);
    fclose(f);
    return b;
}

/* Files a and b hold the same bytes (else says so on stderr). */
static inline bool tf_same_bytes(const char *a, const char *b)
{
    size_t na = 0, nb = 0;
    unsigned char *x = tf_slurp(a, &na), *y = tf_slurp(b, &nb);
    bool same = x && y && na == nb && memcmp(x, y, na) == 0;
    if (!same)
        fprintf(stderr, "  %s (%zu bytes) and %s (%zu bytes) differ\n", a, na, b, nb);
    free(x);
    free(y);
    return same;
}

#endif
