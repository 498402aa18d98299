/* Texel values stored as a texture file's data type (pb_texture_data) to
 * float: the dispatch over core/texel.h's conversions, shared by the texture
 * reader and writer and by the sampler's tile cache. */
#ifndef PB_TEXTURE_TEXEL_H
#define PB_TEXTURE_TEXEL_H

#include "paintbake/texture.h"

#include "core/texel.h"

#include <stddef.h>
#include <stdint.h>
#include <string.h>

/* Bytes per stored sample. */
static inline size_t pb_texture_data_bytes(pb_texture_data data)
{
    return data == PB_TEXTURE_FLOAT ? 4 : data == PB_TEXTURE_UINT8 ? 1 : 2;
}

/* The value a float becomes once stored as an unsigned type of maximum
 * `max` (rounded, clamped to [0, max]); read back as v / max. */
static inline uint32_t pb_texture_quantize_uint(float v, uint32_t max)
{
    if (!(v > 0.0f))
        return 0;
    if (v >= 1.0f)
        return max;
    return (uint32_t)((double)v * max + 0.5);
}

/* Value i of `data`, stored as `type`, as a float. */
static inline float pb_texel_to_float(const void *data, pb_texture_data type, size_t i)
{
    const unsigned char *p = data;
    uint16_t u16;
    float f;
    switch (type) {
    case PB_TEXTURE_HALF:
        memcpy(&u16, p + 2 * i, 2);
        return pb_half_to_float(u16);
    case PB_TEXTURE_UINT16:
        memcpy(&u16, p + 2 * i, 2);
        return pb_unorm16_to_float(u16);
    case PB_TEXTURE_UINT8:
        return pb_unorm8_to_float(p[i]);
    case PB_TEXTURE_FLOAT:
        break;
    }
    memcpy(&f, p + 4 * i, 4);
    return f;
}

/* n values of `data` from value `first`, to out[0 .. n). */
static inline void pb_texels_to_float(const void *data, pb_texture_data type, size_t first,
                                      size_t n, float *out)
{
    switch (type) { /* one loop per type: the switch is not in the loop */
    case PB_TEXTURE_HALF:
        for (size_t i = 0; i < n; i++)
            out[i] = pb_texel_to_float(data, PB_TEXTURE_HALF, first + i);
        break;
    case PB_TEXTURE_UINT16:
        for (size_t i = 0; i < n; i++)
            out[i] = pb_texel_to_float(data, PB_TEXTURE_UINT16, first + i);
        break;
    case PB_TEXTURE_UINT8:
        for (size_t i = 0; i < n; i++)
            out[i] = pb_texel_to_float(data, PB_TEXTURE_UINT8, first + i);
        break;
    case PB_TEXTURE_FLOAT:
        memcpy(out, (const float *)data + first, n * sizeof(float));
        break;
    }
}

#endif
