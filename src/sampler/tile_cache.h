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

/* Copies texels [x0, x0 + w) x [y0, y0 + h) of `level` of `texture` (whose
 * cache id is `file_id`) into `out`: texel (x, y) goes to
 * out[((y - y0) * w + (x - x0)) * map_count + c] = file channel map[c].
 * The rectangle must lie inside the level.  Tiles missing from the cache
 * are read with pb_texture_read_tile outside the lock. */
pb_result pb_tile_cache_copy(pb_tile_cache *cache, uint32_t file_id, pb_texture *texture,
                             size_t level, uint32_t x0, uint32_t y0, uint32_t w, uint32_t h,
                             const uint32_t *map, uint32_t map_count, float *out, pb_error *err);

/* Fills the cache fields of `out` (cache_bytes ... evictions). */
void pb_tile_cache_stats(pb_tile_cache *cache, pb_sampler_stats *out);

#endif
