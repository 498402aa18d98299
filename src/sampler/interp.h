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

/* The same on texels already in vectors (tiles held as half). */
static inline void pb_bilerp4v(pb_float4 t00, pb_float4 t10, pb_float4 t01, pb_float4 t11, float fx,
                               float fy, float *out)
{
    const pb_float4 l = t00 + (t01 - t00) * fy, r = t10 + (t11 - t10) * fy, v = l + (r - l) * fx;
    __builtin_memcpy(out, &v, sizeof v);
}

static inline void pb_bilerp4(const float *t00, const float *t10, const float *t01,
                              const float *t11, float fx, float fy, float *out)
{
    pb_bilerp4v(pb_load4(t00), pb_load4(t10), pb_load4(t01), pb_load4(t11), fx, fy, out);
}

/* Four binary16 values to floats at once: core/texel.h's pb_half_to_float
 * lane by lane (the same masks and the same exact conversion), so the same
 * bits as the scalar path. */
typedef uint16_t pb_u16x4 __attribute__((vector_size(8)));
typedef uint32_t pb_u32x4 __attribute__((vector_size(16)));
typedef int32_t pb_i32x4 __attribute__((vector_size(16)));

static inline pb_float4 pb_half4_to_float4(const void *p)
{
    pb_u16x4 h;
    __builtin_memcpy(&h, p, sizeof h);
    /* bits in unsigned lanes; signed only to compare and convert (< 2^15) */
    const pb_u32x4 x = __builtin_convertvector(h, pb_u32x4);
    const pb_u32x4 sign = (x & 0x8000u) << 16, em = x & 0x7fffu;
    const pb_i32x4 em_signed = (pb_i32x4)em;
    const pb_u32x4 inf_nan = (pb_u32x4)(em_signed >= 0x7c00); /* all ones or 0 per lane */
    const pb_u32x4 subnormal = (pb_u32x4)(em_signed < 0x400);
    const pb_u32x4 normal = (em << 13) + 0x38000000u + (0x38000000u & inf_nan);
    const pb_float4 sub = __builtin_convertvector(em_signed, pb_float4) * 0x1p-24f;
    pb_u32x4 sub_bits;
    __builtin_memcpy(&sub_bits, &sub, sizeof sub_bits);
    const pb_u32x4 bits = (sub_bits & subnormal) | (normal & ~subnormal) | sign;
    pb_float4 f;
    __builtin_memcpy(&f, &bits, sizeof f);
    return f;
}

#endif
