/* The sampler's interpolation arithmetic (private), shared by its grid and
 * point paths (sampler_grid.c, sampler_point.c) and the tile cache's direct
 * bilinear read (tile_cache.c), so every path computes an interpolated
 * value with the same float operations in the same order: a grid is bit
 * for bit its points.
 *
 * Interpolation is in float: the texels are half, uint16 or float, so float
 * keeps a result within a few float ulps, below the precision of every
 * stored type but float itself (where it is a few ulps). */
#ifndef PB_SAMPLER_INTERP_H
#define PB_SAMPLER_INTERP_H

#include <stdint.h>

static inline float pb_lerpf(float a, float b, float w)
{
    return a + (b - a) * w;
}

/* Bilinear, across the two lattice rows first (at fy), then between the two
 * columns (at fx): t00 at (x0, y0), t10 (x1, y0), t01 (x0, y1), t11 (x1, y1);
 * out[c] from channel map[c] of each texel (map NULL: channel c). */
static inline void pb_bilerp(const float *t00, const float *t10, const float *t01, const float *t11,
                             float fx, float fy, const uint32_t *map, uint32_t count, float *out)
{
    for (uint32_t c = 0; c < count; c++) {
        const uint32_t k = map ? map[c] : c;
        out[c] = pb_lerpf(pb_lerpf(t00[k], t01[k], fy), pb_lerpf(t10[k], t11[k], fy), fx);
    }
}

/* pb_bilerp of four channels without a map, the operations of the four in
 * one vector (GCC / Clang vector extensions: SSE on x86-64, NEON on arm64);
 * each lane is the scalar sequence, so the same bits. */
typedef float pb_float4 __attribute__((vector_size(16)));

static inline pb_float4 pb_load4(const float *p)
{
    pb_float4 v;
    __builtin_memcpy(&v, p, sizeof v);
    return v;
}

static inline void pb_bilerp4(const float *t00, const float *t10, const float *t01,
                              const float *t11, float fx, float fy, float *out)
{
    const pb_float4 a = pb_load4(t00), b = pb_load4(t01), c = pb_load4(t10), d = pb_load4(t11);
    const pb_float4 l = a + (b - a) * fy, r = c + (d - c) * fy, v = l + (r - l) * fx;
    __builtin_memcpy(out, &v, sizeof v);
}

#endif
