/* Writes the generated inputs of the bad-input catalogue into a directory
 * (run_case.sh calls it in each case's scratch copy of inputs/): hostile
 * image headers that are better made by a program than checked in.
 *   scene/huge.png      PNG claiming 2^31-1 x 2^31-1 RGBA
 *   scene/big.png       PNG 16384 x 16385: one row over the 2^28-pixel limit
 *   scene/huge.tif      TIFF claiming 2^31 x 2^31
 *   scene/huge.exr      OpenEXR data window 2^31-1 x 2^31-1
 *   scene/overflow.exr  OpenEXR data window wider than int32 */
#include "hostile.h"

#include <stdint.h>
#include <stdio.h>

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: errors_make_inputs DIR\n");
        return 2;
    }
    char p[4096];
    int bad = 0;
    snprintf(p, sizeof p, "%s/scene/huge.png", argv[1]);
    bad |= pb_hostile_png(p, 0x7fffffffu, 0x7fffffffu);
    snprintf(p, sizeof p, "%s/scene/big.png", argv[1]);
    bad |= pb_hostile_png(p, 16384, 16385);
    snprintf(p, sizeof p, "%s/scene/huge.tif", argv[1]);
    bad |= pb_hostile_tiff(p, 0x80000000u, 0x80000000u);
    snprintf(p, sizeof p, "%s/scene/huge.exr", argv[1]);
    bad |= pb_hostile_exr(p, 0, 0, 0x7ffffffe, 0x7ffffffe);
    snprintf(p, sizeof p, "%s/scene/overflow.exr", argv[1]);
    bad |= pb_hostile_exr(p, INT32_MIN + 1, 0, INT32_MAX - 1, 0);
    /* The decompression bombs of the paint budget (catalogue: hardening.*). */
    snprintf(p, sizeof p, "%s/scene/bomb.tif", argv[1]);
    bad |= pb_hostile_tiff_aliased(p, 8192, 8192, 128);
    snprintf(p, sizeof p, "%s/scene/wide.png", argv[1]);
    bad |= pb_hostile_png_idat(p, 4096, 4096, 4);
    snprintf(p, sizeof p, "%s/scene/tall.png", argv[1]);
    bad |= pb_hostile_png_idat(p, 1, 1u << 28, 4);
    if (bad)
        fprintf(stderr, "errors_make_inputs: cannot write into %s\n", argv[1]);
    return bad;
}
