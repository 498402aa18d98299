/* The sampler's tile cache (private): decoded texture tiles of the files
 * registered with it, bounded in bytes, the least recently used out first.
 * Hits take no lock (tile_cache.c explains how). */
#ifndef PB_SAMPLER_TILE_CACHE_H
#define PB_SAMPLER_TILE_CACHE_H

#include "paintbake/sampler.h"
#include "paintbake/texture.h"

#include "texture/texture_texel.h"
#include "sampler/epoch.h"
#include "sampler/interp.h"

#include <stdbool.h>

typedef struct pb_tile_cache pb_tile_cache;

/* One tile's place in the cache.  Exposed, with what a hit reads of the
 * cache, so that a point lookup can make its hit inline (sampler_point.c). */
typedef struct pb_tile_slot {
    _Atomic(void *) data;      /* the tile in its source's storage type; NULL: not cached */
    _Atomic uint32_t last_use; /* the cache's tick at the last hit or insertion */
    uint32_t resident;         /* index in the resident list while cached (cache lock) */
} pb_tile_slot;

/* The part of the cache a hit reads: the first member of pb_tile_cache
 * (tile_cache.c), so a cache pointer converts to it. */
typedef struct pb_tile_cache_hot {
    pb_epoch_domain readers; /* the hits' protection (epoch.h) */
    _Atomic uint32_t tick;   /* advances by 2 per insertion */
} pb_tile_cache_hot;

static inline pb_tile_cache_hot *pb_tile_cache_hot_part(pb_tile_cache *cache)
{
    return (pb_tile_cache_hot *)(void *)cache;
}

pb_result pb_tile_cache_create(size_t cap_bytes, pb_tile_cache **out, pb_error *err);
/* No copy may be running.  Frees every tile and every source's slots. */
void pb_tile_cache_destroy(pb_tile_cache *cache);

/* A texture file as the cache sees it: the tile geometry, the type its
 * tiles are held in, and one slot per tile of every level (owned by the
 * cache), kept beside the file's record so that a hit reads nothing from
 * the texture.  Filled once by pb_tile_cache_add_source; immutable
 * afterwards. */
typedef struct pb_tile_source {
    pb_texture *texture;
    uint32_t tile_width, tile_height, channel_count;
    pb_texture_data storage;   /* the file's type, or FLOAT (pb_tile_cache_add_source) */
    uint32_t value_bytes;      /* of one stored value */
    uint32_t shift_x, shift_y; /* log2 of the tile size when pow2 */
    int pow2;
    size_t level_count;
    const pb_texture_level_info *levels; /* the texture's */
    const size_t *level_first;           /* slot of each level's tile (0, 0) */
    pb_tile_slot *slots;
} pb_tile_source;

static inline pb_tile_slot *pb_tile_slot_of(const pb_tile_source *src, size_t level, uint32_t tx,
                                            uint32_t ty)
{
    return &src->slots[src->level_first[level] + (size_t)ty * src->levels[level].tiles_x + tx];
}

/* The slot's texels (NULL: not cached), counted as a hit of `reader`'s
 * thread; the caller is inside an epoch read of the cache's readers until
 * it has read them.  The tick is stored only when it changed, so repeated
 * hits write nothing shared. */
static inline const void *pb_tile_hit(pb_tile_cache *cache, pb_epoch_reader *reader,
                                      pb_tile_slot *slot)
{
    const void *data = atomic_load(&slot->data); /* seq_cst: epoch.h */
    if (!data)
        return NULL;
    atomic_store_explicit(&reader->hits,
                          atomic_load_explicit(&reader->hits, memory_order_relaxed) + 1,
                          memory_order_relaxed);
    const uint32_t now =
        atomic_load_explicit(&pb_tile_cache_hot_part(cache)->tick, memory_order_relaxed);
    if (atomic_load_explicit(&slot->last_use, memory_order_relaxed) != now)
        atomic_store_explicit(&slot->last_use, now, memory_order_relaxed);
    return data;
}

/* Registers an open texture (which must outlive the cache's use of it),
 * its tiles held in the file's own type (half tiles take half the bytes of
 * float ones, so a cap holds twice as many) or, when `as_float`, as 32-bit
 * floats (no conversion per lookup): PB_ERR_NO_MEMORY is the only
 * failure. */
pb_result pb_tile_cache_add_source(pb_tile_cache *cache, pb_texture *texture, bool as_float,
                                   pb_tile_source *src, pb_error *err);

/* The four texels' values (channel map[c], or c when map is NULL) as floats,
 * for a type given as a constant. */
static inline __attribute__((always_inline)) void
pb_tile_gather_stored(const void *row0, const void *row1, size_t dx, pb_texture_data type,
                      const uint32_t *map, uint32_t count, float t[4][16])
{
    for (uint32_t c = 0; c < count; c++) {
        const size_t k = map ? map[c] : c;
        t[0][c] = pb_texel_to_float(row0, type, k);
        t[1][c] = pb_texel_to_float(row0, type, dx + k);
        t[2][c] = pb_texel_to_float(row1, type, k);
        t[3][c] = pb_texel_to_float(row1, type, dx + k);
    }
}

/* pb_bilerp (interp.h) of a 2 x 2 footprint read in place from a tile held
 * as `type`: row0 and row1 point at the (x0, y) texels of the two rows, dx
 * values further are the x1 ones; out[c] = channel map[c] (map NULL:
 * channel c), c < count <= 16.  Float tiles are read directly (the common
 * strides as constants, four channels in one vector); other types are
 * turned into floats (core/texel.h) first, so the arithmetic is the same
 * on the same floats: the same bits either way. */
static inline __attribute__((always_inline)) void
pb_tile_bilerp_stored(const void *row0, const void *row1, size_t dx, pb_texture_data type, float fx,
                      float fy, const uint32_t *map, uint32_t count, float *out)
{
    if (type == PB_TEXTURE_FLOAT) {
        const float *a = row0, *b = row1;
        if (map)
            pb_bilerp(a, a + dx, b, b + dx, fx, fy, map, count, out);
        else if (count == 4)
            pb_bilerp4(a, a + dx, b, b + dx, fx, fy, out);
        else if (count == 2)
            pb_bilerp(a, a + dx, b, b + dx, fx, fy, NULL, 2, out);
        else
            pb_bilerp(a, a + dx, b, b + dx, fx, fy, NULL, count, out);
        return;
    }
    if (type == PB_TEXTURE_HALF && !map && count == 4) { /* the default bake's Cs + coverage */
        const uint16_t *a = row0, *b = row1;
        pb_bilerp4v(pb_half4_to_float4(a), pb_half4_to_float4(a + dx), pb_half4_to_float4(b),
                    pb_half4_to_float4(b + dx), fx, fy, out);
        return;
    }
    float t[4][16];
    if (type == PB_TEXTURE_HALF) /* a constant type in each call: no switch per value */
        pb_tile_gather_stored(row0, row1, dx, PB_TEXTURE_HALF, map, count, t);
    else if (type == PB_TEXTURE_UINT16)
        pb_tile_gather_stored(row0, row1, dx, PB_TEXTURE_UINT16, map, count, t);
    else
        pb_tile_gather_stored(row0, row1, dx, PB_TEXTURE_UINT8, map, count, t);
    if (count == 4)
        pb_bilerp4(t[0], t[1], t[2], t[3], fx, fy, out);
    else
        pb_bilerp(t[0], t[1], t[2], t[3], fx, fy, NULL, count, out);
}

/* One rectangle of pb_tile_cache_copy_rects: texels [x0, x0 + w) x
 * [y0, y0 + h) of `level` (inside the level) go to
 * out[((y - y0) * w + (x - x0)) * map_count + c] = file channel map[c]. */
typedef struct pb_tile_rect {
    size_t level;
    uint32_t x0, y0, w, h;
    float *out;
} pb_tile_rect;

/* Copies `rect_count` rectangles of `src`: the tiles of a batch of them
 * are pinned together, their texels prefetched, then copied (so a point
 * lookup that reads two levels waits for memory once); missing tiles are
 * read with pb_texture_read_tile outside the cache's lock. */
pb_result pb_tile_cache_copy_rects(pb_tile_cache *cache, const pb_tile_source *src,
                                   const pb_tile_rect *rects, size_t rect_count,
                                   const uint32_t *map, uint32_t map_count, pb_error *err);

/* A bilinear footprint on one level: texels x0 | x1 by y0 | y1 (inside
 * the level; x1 == x0 or y1 == y0 where the point is on a lattice line or
 * clamped) and the weights of x1 and y1. */
typedef struct pb_tile_bilinear {
    size_t level;
    uint32_t x0, x1, y0, y1;
    float fx, fy;
} pb_tile_bilinear;

/* The calling thread's reader record (NULL: out of memory), which
 * pb_tile_cache_bilinear takes from the caller: a point lookup keeps it
 * beside its other per-thread state instead of finding it again. */
typedef pb_epoch_reader pb_tile_reader;
pb_tile_reader *pb_tile_cache_reader(pb_tile_cache *cache);

/* out[e * map_count + c] = the bilinear value (interp.h's pb_bilerp) of
 * footprint e < n, file channel map[c] (map NULL: channel c).  A point
 * lookup's case: when the
 * four texels lie in one cached tile (nearly always) they are read in place,
 * without copying; otherwise through pb_tile_cache_copy_rects.  n <= 2. */
pb_result pb_tile_cache_bilinear(pb_tile_cache *cache, pb_tile_reader *reader,
                                 const pb_tile_source *src, const pb_tile_bilinear *fp, size_t n,
                                 const uint32_t *map, uint32_t map_count, float *out,
                                 pb_error *err);

/* Fills the cache fields of `out` (cache_bytes ... evictions). */
void pb_tile_cache_stats(pb_tile_cache *cache, pb_sampler_stats *out);

#endif
