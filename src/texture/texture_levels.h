/* Level and tile geometry shared by the texture writer, the reader and the
 * back ends (texture_levels.c; pb_texture_full_level_count and
 * pb_texture_level_size are public, in paintbake/texture.h). */
#ifndef PB_TEXTURE_LEVELS_H
#define PB_TEXTURE_LEVELS_H

#include "paintbake/texture.h"

#include <stdint.h>

/* The part of the tile at (x0, y0) that lies inside a level of `level`
 * texels: tile_width x tile_height but at the right and bottom edges. */
static inline pb_texture_size pb_texture_tile_extent(pb_texture_size level, uint32_t tile_width,
                                                     uint32_t tile_height, uint32_t x0, uint32_t y0)
{
    pb_texture_size s = {level.width - x0 < tile_width ? level.width - x0 : tile_width,
                         level.height - y0 < tile_height ? level.height - y0 : tile_height};
    return s;
}

/* Area box filter from s to d (d no larger than s on each axis): texel x of
 * d averages source columns [x*sw/dw, (x+1)*sw/dw).  The OpenEXR levels a
 * caller does not supply are made with it. */
void pb_texture_box_filter(const float *src, pb_texture_size s, float *dst, pb_texture_size d,
                           uint32_t channel_count);

#endif
