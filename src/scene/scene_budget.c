/* The paint memory budget of a scene: what its paint will take once loaded,
 * computed from the images' headers (pb_image_read_info) before any pixel
 * is decoded.
 *
 * Why from the headers: a few kilobytes of compressed file (a PNG of one
 * repeated row, a tiled TIFF whose tiles all point at one tile) decode to
 * gigabytes of float pixels, and every view of a scene adds its images,
 * their pyramids and its depth map, so the per-image pixel limit alone
 * lets a dozen views ask for far more than the machine has.  Adding the
 * figures up first turns that into one message before minutes of decoding.
 *
 * The default budget is half the physical memory, read with sysconf (no
 * environment is read), so every caller of the library is protected the
 * same way without choosing a figure; SIZE_MAX turns the budget off.
 */
#define _DEFAULT_SOURCE /* sysconf(_SC_PHYS_PAGES) */
#include "scene/scene_budget.h"

#include <stdint.h>
#include <stdio.h>
#include <unistd.h>

static size_t add_sat(size_t a, size_t b)
{
    return a > SIZE_MAX - b ? SIZE_MAX : a + b;
}

static size_t mul_sat(size_t a, size_t b)
{
    return a != 0 && b > SIZE_MAX / a ? SIZE_MAX : a * b;
}

size_t pb_scene_paint_image_bytes(uint32_t width, uint32_t height, uint32_t channels)
{
    size_t texel = mul_sat(channels, sizeof(float));
    size_t bytes = mul_sat(mul_sat(width, height), texel); /* the decoded image */
    /* The pyramid (image/mip.c): a copy of level 0, then each size halved,
     * rounding down but never below 1, down to 1x1. */
    uint32_t w = width, h = height;
    for (;;) {
        bytes = add_sat(bytes, mul_sat(mul_sat(w, h), texel));
        if (w <= 1 && h <= 1)
            break;
        w = w > 1 ? w / 2 : 1;
        h = h > 1 ? h / 2 : 1;
    }
    return bytes;
}

size_t pb_scene_depth_map_bytes(uint32_t width, uint32_t height, uint32_t supersample)
{
    return mul_sat(mul_sat(mul_sat(width, supersample), mul_sat(height, supersample)),
                   sizeof(float));
}

size_t pb_scene_default_paint_memory(void)
{
    long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
    if (pages <= 0 || page <= 0)
        return SIZE_MAX; /* unknown: no budget rather than a guessed one */
    return mul_sat((size_t)pages, (size_t)page) / 2;
}

const char *pb_scene_format_bytes(size_t bytes, char *buf, size_t size)
{
    double b = (double)bytes;
    if (b >= 1e9)
        snprintf(buf, size, "%.1f GB", b / 1e9);
    else if (b >= 1e6)
        snprintf(buf, size, "%.1f MB", b / 1e6);
    else
        snprintf(buf, size, "%.1f kB", b / 1e3);
    return buf;
}
