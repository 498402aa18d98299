/* The sampler's tile cache (private): decoded texture tiles keyed by
 * (file id, level, tile x, tile y), bounded in bytes, least recently used
 * out first.  Internally synchronised by one mutex. */
#ifndef PB_SAMPLER_TILE_CACHE_H
#define PB_SAMPLER_TILE_CACHE_H

#include "paintbake/sampler.h"
#include "paintbake/texture.h"

typedef struct pb_tile_cache pb_tile_cache;

pb_result pb_tile_cache_create(size_t cap_bytes, pb_tile_cache **out, pb_error *err);
void pb_tile_cache_destroy(pb_tile_cache *cache);

/* A texture file as the cache sees it: its id (the sampler's file index)
 * and the tile geometry, kept beside the file's record so that a hit reads
 * nothing from the texture.  Filled once by pb_tile_source_init. */
typedef struct pb_tile_source {
    pb_texture *texture;
    uint32_t file_id;
    uint32_t tile_width, tile_height, channel_count;
    uint32_t shift_x, shift_y; /* log2 of the tile size when pow2 */
    int pow2;
} pb_tile_source;

void pb_tile_source_init(pb_tile_source *src, uint32_t file_id, pb_texture *texture);

/* One rectangle of pb_tile_cache_copy_rects: texels [x0, x0 + w) x
 * [y0, y0 + h) of `level` (inside the level) go to
 * out[((y - y0) * w + (x - x0)) * map_count + c] = file channel map[c]. */
typedef struct pb_tile_rect {
    size_t level;
    uint32_t x0, y0, w, h;
    float *out;
} pb_tile_rect;

/* Copies `rect_count` rectangles of `src`.  The hits of a batch of them
 * are found and copied under one lock (so a point lookup that reads two
 * levels takes it once); missing tiles are read with pb_texture_read_tile
 * outside the lock. */
pb_result pb_tile_cache_copy_rects(pb_tile_cache *cache, const pb_tile_source *src,
                                   const pb_tile_rect *rects, size_t rect_count,
                                   const uint32_t *map, uint32_t map_count, pb_error *err);

/* Fills the cache fields of `out` (cache_bytes ... evictions). */
void pb_tile_cache_stats(pb_tile_cache *cache, pb_sampler_stats *out);

#endif
