/* Stored sample values to and from float, format-neutral: IEEE binary16
 * and the unsigned normalised integers.  One definition for every reader
 * and writer (the texture files, the sampler's tile cache, which holds
 * tiles as stored), so that every path turns a stored value into the same
 * float.  The texture types' dispatch over these is texture/texture_texel.h. */
#ifndef PB_CORE_TEXEL_H
#define PB_CORE_TEXEL_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

/* IEEE binary16 conversions, round to nearest even. */
static inline uint16_t pb_float_to_half(float f)
{
    uint32_t x;
    memcpy(&x, &f, 4);
    uint32_t sign = (x >> 16) & 0x8000u;
    uint32_t mag = x & 0x7fffffffu;
    if (mag >= 0x7f800000u) /* inf or nan */
        return (uint16_t)(sign | 0x7c00u | (mag > 0x7f800000u ? 0x200u : 0u));
    if (mag >= 0x477ff000u) /* rounds to >= 65520: overflow */
        return (uint16_t)(sign | 0x7c00u);
    if (mag < 0x38800000u) { /* below the smallest normal half: subnormal or zero */
        if (mag < 0x33000000u)
            return (uint16_t)sign;
        uint32_t e = mag >> 23;
        uint32_t m = (mag & 0x7fffffu) | 0x800000u;
        uint32_t shift = 126u - e; /* 14..24 */
        uint32_t half_m = m >> shift;
        uint32_t rem = m & ((1u << shift) - 1u), mid = 1u << (shift - 1u);
        if (rem > mid || (rem == mid && (half_m & 1u)))
            half_m++;
        return (uint16_t)(sign | half_m);
    }
    uint32_t h = ((mag - 0x38000000u) >> 13);
    uint32_t rem = mag & 0x1fffu;
    if (rem > 0x1000u || (rem == 0x1000u && (h & 1u)))
        h++;
    return (uint16_t)(sign | h);
}

/* Without branches, so that loops of it vectorise (tests/texture checks all
 * 65,536 inputs against the IEEE definition): normal and infinite / NaN
 * values by rebiasing the exponent, subnormals (m * 2^-24) by an exact
 * integer-to-float conversion and multiplication whose result is a normal
 * float, so a renderer's denormals-are-zero mode does not change it. */
static inline float pb_half_to_float(uint16_t h)
{
    const uint32_t sign = (uint32_t)(h & 0x8000u) << 16;
    const uint32_t em = h & 0x7fffu;
    /* masks, not branches or ?: (which gcc 12 keeps as control flow) */
    const uint32_t inf_nan = 0u - (uint32_t)(em >= 0x7c00u);
    const uint32_t subnormal = 0u - (uint32_t)(em < 0x400u);
    const uint32_t normal = (em << 13) + 0x38000000u + (0x38000000u & inf_nan); /* + 112, 255 */
    const float sub = (float)(int32_t)em * 0x1p-24f; /* signed: a vector conversion */
    uint32_t sub_bits;
    memcpy(&sub_bits, &sub, 4);
    const uint32_t x = (sub_bits & subnormal) | (normal & ~subnormal) | sign;
    float f;
    memcpy(&f, &x, 4);
    return f;
}

/* The unsigned integer types hold v / max; the division (in double) is the
 * definition, kept as it was written first so that values never change. */
static inline float pb_unorm8_to_float(uint8_t v)
{
    return (float)(v / 255.0);
}

static inline float pb_unorm16_to_float(uint16_t v)
{
    return (float)(v / 65535.0);
}

#endif
