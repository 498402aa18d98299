/* What the texture tests that compare whole files share: deterministic
 * texel values, a byte-for-byte comparison of two files, and the matrix of
 * layouts, data types and compressions every writer path is run through. */
#ifndef PB_TESTS_TEXTURE_FILES_H
#define PB_TESTS_TEXTURE_FILES_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "paintbake/texture.h"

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

enum { TF_MAX_LEVELS = 8 };

/* A file's layout and the size of each of its levels or images. */
typedef struct tf_layout {
    pb_texture_layout layout;
    size_t count;
    pb_texture_size sizes[TF_MAX_LEVELS];
} tf_layout;

/* Sizes that leave partial tiles at every level (tiles of 16). */
static const tf_layout TF_MIPMAP = {
    PB_TEXTURE_LAYOUT_MIPMAP, 4, {{100, 70}, {50, 35}, {25, 17}, {12, 8}}};
static const tf_layout TF_SUBIMAGES = {
    PB_TEXTURE_LAYOUT_SUBIMAGES, 3, {{65, 65}, {33, 33}, {17, 17}}};

typedef void (*tf_check_fn)(const char *name, const tf_layout *lc, pb_texture_format format,
                            pb_texture_data data, pb_texture_compression compression);

/* Every TIFF data type, deflated and not. */
static inline void tf_each_tiff_case(const char *name, const tf_layout *lc, tf_check_fn check)
{
    static const pb_texture_data types[] = {PB_TEXTURE_HALF, PB_TEXTURE_FLOAT, PB_TEXTURE_UINT8,
                                            PB_TEXTURE_UINT16};
    for (size_t t = 0; t < sizeof types / sizeof types[0]; t++) {
        check(name, lc, PB_TEXTURE_TIFF, types[t], PB_TEXTURE_COMPRESSION_ZIP);
        check(name, lc, PB_TEXTURE_TIFF, types[t], PB_TEXTURE_COMPRESSION_NONE);
    }
}

/* Every OpenEXR compression, half and float. */
static inline void tf_each_exr_case(const char *name, const tf_layout *lc, tf_check_fn check)
{
    static const pb_texture_compression compressions[] = {
        PB_TEXTURE_COMPRESSION_ZIP, PB_TEXTURE_COMPRESSION_NONE, PB_TEXTURE_COMPRESSION_ZIPS,
        PB_TEXTURE_COMPRESSION_RLE, PB_TEXTURE_COMPRESSION_PIZ};
    for (size_t c = 0; c < sizeof compressions / sizeof compressions[0]; c++) {
        check(name, lc, PB_TEXTURE_EXR, PB_TEXTURE_HALF, compressions[c]);
        check(name, lc, PB_TEXTURE_EXR, PB_TEXTURE_FLOAT, compressions[c]);
    }
}

#endif
