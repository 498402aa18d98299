/* The sRGB transfer functions (IEC 61966-2-1), for paint images read as
 * sRGB and the PNG writer's encoding; odd-symmetric below 0, so that
 * out-of-gamut values survive a round trip. */
#include "paintbake/image.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>

float pb_srgb_to_linear(float v)
{
    if (v < 0.0f)
        return -pb_srgb_to_linear(-v);
    if (v <= 0.04045f)
        return v / 12.92f;
    return (float)pow((v + 0.055) / 1.055, 2.4);
}

float pb_linear_to_srgb(float v)
{
    if (v < 0.0f)
        return -pb_linear_to_srgb(-v);
    if (v <= 0.0031308f)
        return v * 12.92f;
    return (float)(1.055 * pow(v, 1.0 / 2.4) - 0.055);
}

void pb_image_srgb_to_linear(pb_image *image, uint32_t color_channels)
{
    if (image == NULL || image->pixels == NULL)
        return;
    uint32_t nc = image->channels;
    if (color_channels > nc)
        color_channels = nc;
    /* 8-bit-exact inputs are common; the formula is cheap enough per sample. */
    size_t count = (size_t)image->width * image->height;
    for (size_t i = 0; i < count; i++) {
        float *p = image->pixels + i * nc;
        for (uint32_t c = 0; c < color_channels; c++)
            p[c] = pb_srgb_to_linear(p[c]);
    }
}
