/* Level geometry of texture files (texture_levels.h): the mip chain's
 * level count and sizes (each level halves the one above, rounding down,
 * as OpenEXR's ROUND_DOWN and maketx do) and the box filter that makes
 * the levels a caller does not supply.  Below the back ends: it calls
 * nothing of the layer. */
#include "texture/texture_levels.h"

#include <stddef.h>

size_t pb_texture_full_level_count(uint32_t width, uint32_t height)
{
    if (width == 0 || height == 0)
        return 0;
    uint32_t m = width > height ? width : height;
    size_t n = 1;
    while (m > 1) {
        m >>= 1;
        n++;
    }
    return n;
}

pb_texture_size pb_texture_level_size(uint32_t width, uint32_t height, size_t level)
{
    pb_texture_size s = {width, height};
    for (size_t j = 0; j < level && (s.width > 1 || s.height > 1); j++) {
        s.width = s.width > 1 ? s.width >> 1 : 1;
        s.height = s.height > 1 ? s.height >> 1 : 1;
    }
    return s;
}

void pb_texture_box_filter(const float *src, pb_texture_size s, float *dst, pb_texture_size d,
                           uint32_t nc)
{
    for (uint32_t y = 0; y < d.height; y++) {
        uint32_t y0 = (uint32_t)((uint64_t)y * s.height / d.height);
        uint32_t y1 = (uint32_t)((uint64_t)(y + 1) * s.height / d.height);
        if (y1 <= y0)
            y1 = y0 + 1;
        for (uint32_t x = 0; x < d.width; x++) {
            uint32_t x0 = (uint32_t)((uint64_t)x * s.width / d.width);
            uint32_t x1 = (uint32_t)((uint64_t)(x + 1) * s.width / d.width);
            if (x1 <= x0)
                x1 = x0 + 1;
            double scale = 1.0 / ((double)(x1 - x0) * (y1 - y0));
            for (uint32_t c = 0; c < nc; c++) {
                double sum = 0.0;
                for (uint32_t yy = y0; yy < y1; yy++)
                    for (uint32_t xx = x0; xx < x1; xx++)
                        sum += src[((size_t)yy * s.width + xx) * nc + c];
                dst[((size_t)y * d.width + x) * nc + c] = (float)(sum * scale);
            }
        }
    }
}
