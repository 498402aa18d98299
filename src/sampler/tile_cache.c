/* The sampler's tile cache.
 *
 * Design.  Every registered texture file has one slot per tile of every
 * level, in a flat table made when the file is opened (a few KB: the tile
 * grid of a bake is small), so finding a tile is an index, not a hash probe:
 * on random lookups the hash bucket and the entry record were two dependent
 * cache misses before the texels' own (bench/sampler, BENCHMARKS.md
 * "Sampler").  A slot holds an atomic pointer to the decoded texels.
 *
 * A hit takes no lock and writes nothing shared: inside an epoch read
 * (epoch.h: an announcement in the thread's own record) it loads the
 * pointer and copies.  Eviction, under the cache's mutex, swaps the pointer
 * to NULL and retires the texels; they are freed once no read that began
 * before the swap is still running (reclaims are batched: at most a
 * sixteenth of the cap, or one tile, waits for one), and their bytes leave
 * the cache's total at once.  So a tile is never freed while a copy reads it, and the cap on
 * the cache's bytes holds exactly after every call, even for a cap smaller
 * than one tile (such a tile is inserted and evicted at once: every request
 * a miss, but correct).  The lock is taken only by misses (to insert and
 * evict, never during file I/O, and outside any epoch read: the tile is read
 * into a fresh buffer first, the caller's texels are copied from it, then it
 * is inserted unless another thread did meanwhile).
 *
 * Order of eviction: least recently used first, at the resolution of the
 * cache's tick, which advances on every insertion: a hit stores the tick in
 * its slot (only when it changed, so repeated hits write nothing), and the
 * evictor takes the resident tile with the oldest tick.  Tiles hit between
 * two insertions share a tick (all newer than both insertions' tiles) and
 * are evicted in any order among themselves; that is the only departure
 * from an LRU list, whose relinking on every hit would need the lock.  The oldest sixteenth of the
 * resident tiles is selected at once and consumed over the next evictions (skipping any hit since),
 * so an eviction costs O(1) amortised, not a scan.
 *
 * Alternatives weighed: a chained hash table and an LRU list under one
 * mutex (an earlier design: two lock round trips and three dependent loads
 * per hit); a pin count in each slot (the one before this: an atomic add
 * per hit on a line every thread writes, see epoch.h); CLOCK / second
 * chance (what OpenImageIO's ImageCache does: cheaper still, but "least
 * recently used first out" only roughly).
 */
#include "sampler/tile_cache.h"

#include "core/checked.h"
#include "sampler/epoch.h"
#include "sampler/interp.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

typedef struct resident_tile {
    pb_tile_slot *slot;
    size_t bytes;
} resident_tile;

typedef struct victim {
    pb_tile_slot *slot;
    uint32_t last_use, age;
} victim;

typedef struct source_tables {
    pb_tile_slot *slots;
    size_t slot_count;
    size_t *level_first;
} source_tables;

struct pb_tile_cache {
    pb_tile_cache_hot hot; /* first (tile_cache.h): readers (own lock), tick */
    pthread_mutex_t lock;  /* everything below but misses */
    _Atomic uint64_t misses;
    size_t cap, bytes, peak;
    size_t retired_bytes; /* evicted since the last reclaim */
    uint64_t evictions;
    resident_tile *resident;
    victim *victims; /* [victim_next, victim_count): oldest first */
    size_t resident_count, resident_cap, victim_next, victim_count, victim_cap;
    source_tables *sources;
    size_t source_count, source_cap;
};

/* Grows *array to hold `need` elements (doubling); 0 when out of memory. */
static int reserve(void **array, size_t *cap, size_t need, size_t elem_size)
{
    return pb_grow_array(array, cap, need, elem_size, 16);
}

pb_result pb_tile_cache_create(size_t cap_bytes, pb_tile_cache **out, pb_error *err)
{
    *out = NULL;
    pb_tile_cache *c = calloc(1, sizeof *c);
    if (!c)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    c->cap = cap_bytes;
    atomic_init(&c->hot.tick, 0);
    atomic_init(&c->misses, 0);
    if (pb_epoch_init(&c->hot.readers, err) != PB_OK) {
        free(c);
        return PB_ERR_INTERNAL;
    }
    if (pthread_mutex_init(&c->lock, NULL) != 0) {
        pb_epoch_fini(&c->hot.readers);
        free(c);
        return pb_error_set(err, PB_ERR_INTERNAL, NULL, 0, "sampler: cannot create a mutex");
    }
    *out = c;
    return PB_OK;
}

void pb_tile_cache_destroy(pb_tile_cache *cache)
{
    if (!cache)
        return;
    for (size_t i = 0; i < cache->source_count; i++) {
        source_tables *t = &cache->sources[i];
        for (size_t k = 0; k < t->slot_count; k++)
            free(atomic_load_explicit(&t->slots[k].data, memory_order_relaxed));
        free(t->slots);
        free(t->level_first);
    }
    pb_epoch_fini(&cache->hot.readers);
    pthread_mutex_destroy(&cache->lock);
    free(cache->sources);
    free(cache->resident);
    free(cache->victims);
    free(cache);
}

pb_result pb_tile_cache_add_source(pb_tile_cache *cache, pb_texture *texture, bool as_float,
                                   pb_tile_source *src, pb_error *err)
{
    const pb_texture_info *info = pb_texture_get_info(texture);
    size_t *first = malloc((info->level_count + 1) * sizeof *first);
    size_t n = 0;
    for (size_t l = 0; first && l < info->level_count; l++) {
        first[l] = n;
        n += (size_t)info->levels[l].tiles_x * info->levels[l].tiles_y;
    }
    size_t slot_bytes = 0;
    pb_tile_slot *slots =
        first && pb_mul_size(n ? n : 1, sizeof *slots, &slot_bytes) ? malloc(slot_bytes) : NULL;
    pthread_mutex_lock(&cache->lock);
    const int ok = slots && reserve((void **)&cache->sources, &cache->source_cap,
                                    cache->source_count + 1, sizeof *cache->sources);
    if (ok)
        cache->sources[cache->source_count++] = (source_tables){slots, n, first};
    pthread_mutex_unlock(&cache->lock);
    if (!ok) {
        free(slots);
        free(first);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    }
    first[info->level_count] = n;
    for (size_t k = 0; k < n; k++) {
        atomic_init(&slots[k].data, NULL);
        atomic_init(&slots[k].last_use, 0);
        slots[k].resident = 0;
    }
    src->texture = texture;
    src->tile_width = info->tile_width;
    src->tile_height = info->tile_height;
    src->channel_count = info->channel_count;
    src->storage = as_float ? PB_TEXTURE_FLOAT : info->data;
    src->value_bytes = (uint32_t)pb_texture_data_bytes(src->storage);
    src->pow2 = (info->tile_width & (info->tile_width - 1)) == 0 &&
                (info->tile_height & (info->tile_height - 1)) == 0;
    src->shift_x = src->pow2 ? (uint32_t)__builtin_ctz(info->tile_width) : 0;
    src->shift_y = src->pow2 ? (uint32_t)__builtin_ctz(info->tile_height) : 0;
    src->level_count = info->level_count;
    src->levels = info->levels;
    src->level_first = first;
    src->slots = slots;
    return PB_OK;
}

/* ---- the lock-free hit ------------------------------------------------ */

/* ---- insertion and eviction (the lock held) ---------------------------- */

static void evict_slot_locked(pb_tile_cache *c, pb_tile_slot *slot)
{
    const size_t at = slot->resident;
    c->bytes -= c->resident[at].bytes;
    c->retired_bytes += c->resident[at].bytes;
    c->resident[at] = c->resident[--c->resident_count];
    c->resident[at].slot->resident = (uint32_t)at;
    c->evictions++;
    pb_epoch_retire(&c->hot.readers, atomic_exchange(&slot->data, NULL));
}

static int older_first(const void *a, const void *b)
{
    const uint32_t x = ((const victim *)a)->age, y = ((const victim *)b)->age;
    return x < y ? 1 : x > y ? -1 : 0;
}

/* Reorders v[0, n) so that its k oldest come first, in any order:
 * quickselect with a three-way partition around a median of three (ties
 * are common: tiles hit between two insertions share a tick), O(n)
 * expected, where sorting all n cost O(n log n) calls of older_first, a
 * twentieth of a miss's time under a cap of a few hundred tiles. */
static void select_oldest(victim *v, size_t n, size_t k)
{
    size_t lo = 0, hi = n; /* the boundary k lies inside [lo, hi) */
    while (k > lo && k < hi) {
        const uint32_t a = v[lo].age, b = v[lo + (hi - lo) / 2].age, c = v[hi - 1].age;
        const uint32_t pivot = a < b ? (b < c ? b : a < c ? c : a) : (a < c ? a : b < c ? c : b);
        size_t older = lo, i = lo, younger = hi;
        while (i < younger) { /* [lo, older) older, [older, i) equal, [younger, hi) younger */
            const victim t = v[i];
            if (t.age > pivot) {
                v[i++] = v[older];
                v[older++] = t;
            } else if (t.age < pivot) {
                v[i] = v[--younger];
                v[younger] = t;
            } else {
                i++;
            }
        }
        if (k <= older)
            hi = older;
        else if (k >= younger)
            lo = younger;
        else
            return; /* the boundary falls among equals */
    }
}

/* The oldest sixteenth (at least 16) of the resident tiles, oldest first. */
static void refill_victims_locked(pb_tile_cache *c)
{
    const uint32_t now = atomic_load_explicit(&c->hot.tick, memory_order_relaxed);
    const size_t n = c->resident_count;
    for (size_t i = 0; i < n; i++) {
        pb_tile_slot *s = c->resident[i].slot;
        const uint32_t last = atomic_load_explicit(&s->last_use, memory_order_relaxed);
        c->victims[i] = (victim){s, last, now - last};
    }
    const size_t k = n / 16 > 16 ? n / 16 : 16;
    c->victim_next = 0;
    c->victim_count = k < n ? k : n;
    select_oldest(c->victims, n, c->victim_count);
    qsort(c->victims, c->victim_count, sizeof *c->victims, older_first);
}

static void evict_to_cap_locked(pb_tile_cache *c)
{
    size_t skipped = 0;
    while (c->bytes > c->cap && c->resident_count > 0) {
        if (c->victim_next == c->victim_count)
            refill_victims_locked(c);
        const victim v = c->victims[c->victim_next++];
        if (!atomic_load_explicit(&v.slot->data, memory_order_relaxed))
            continue; /* evicted since it was selected */
        /* Hit since it was selected: younger than it was, keep it -- unless
         * hits keep racing the selection, then evict anyway (progress). */
        if (atomic_load_explicit(&v.slot->last_use, memory_order_relaxed) != v.last_use &&
            skipped++ < c->resident_count + 16)
            continue;
        evict_slot_locked(c, v.slot);
    }
}

/* Inserts a freshly read tile unless another thread did meanwhile, then
 * evicts down to the cap. */
static void insert(pb_tile_cache *c, pb_tile_slot *slot, void *fresh, size_t bytes)
{
    pthread_mutex_lock(&c->lock);
    const size_t need = c->resident_count + 1;
    if (atomic_load_explicit(&slot->data, memory_order_relaxed) ||
        !reserve((void **)&c->resident, &c->resident_cap, need, sizeof *c->resident)) {
        pthread_mutex_unlock(&c->lock);
        free(fresh); /* theirs is kept (or no room to track it: not cached) */
        return;
    }
    if (!reserve((void **)&c->victims, &c->victim_cap, c->resident_cap, sizeof *c->victims)) {
        pthread_mutex_unlock(&c->lock);
        free(fresh);
        return;
    }
    /* The tile gets an odd tick, the hits after it the next even one: a
     * tile hit since the last insertion is newer than that insertion. */
    const uint32_t now = atomic_load_explicit(&c->hot.tick, memory_order_relaxed) + 2;
    atomic_store_explicit(&c->hot.tick, now, memory_order_relaxed);
    atomic_store_explicit(&slot->last_use, now - 1, memory_order_relaxed);
    slot->resident = (uint32_t)c->resident_count;
    c->resident[c->resident_count++] = (resident_tile){slot, bytes};
    c->bytes += bytes;
    atomic_store_explicit(&slot->data, fresh, memory_order_release);
    evict_to_cap_locked(c);
    if (c->bytes > c->peak)
        c->peak = c->bytes;
    /* A reclaim costs a system call (epoch.h), so evicted tiles wait for
     * one until they come to a sixteenth of the cap (at a cap under 16
     * tiles, every eviction reclaims, as before). */
    const int reclaim = c->retired_bytes >= c->cap / 16;
    if (reclaim)
        c->retired_bytes = 0;
    pthread_mutex_unlock(&c->lock);
    if (reclaim)
        pb_epoch_reclaim(&c->hot.readers);
}

/* ---- copies ------------------------------------------------------------ */

/* Copies the part of tile (tx, ty), held as `type`, inside the caller's
 * rectangle, as floats. */
static void copy_from_tile(const void *tile, pb_texture_data type, uint32_t tile_w, uint32_t tile_h,
                           uint32_t channel_count, uint32_t tx, uint32_t ty, uint32_t x0,
                           uint32_t y0, uint32_t w, uint32_t h, const uint32_t *map,
                           uint32_t map_count, float *out)
{
    uint32_t tile_x0 = tx * tile_w, tile_y0 = ty * tile_h;
    uint32_t ax = x0 > tile_x0 ? x0 : tile_x0, ay = y0 > tile_y0 ? y0 : tile_y0;
    uint32_t bx = x0 + w < tile_x0 + tile_w ? x0 + w : tile_x0 + tile_w;
    uint32_t by = y0 + h < tile_y0 + tile_h ? y0 + h : tile_y0 + tile_h;
    /* The baker writes the manifest's channel order, so the map is usually
     * the identity and a row is one contiguous run (a grid copies whole
     * block rows: this matters there). */
    int identity = map_count == channel_count;
    for (uint32_t c = 0; identity && c < map_count; c++)
        identity = map[c] == c;
    for (uint32_t y = ay; y < by; y++) {
        const size_t first = ((size_t)(y - tile_y0) * tile_w + (ax - tile_x0)) * channel_count;
        float *dst = out + ((size_t)(y - y0) * w + (ax - x0)) * map_count;
        if (identity) {
            pb_texels_to_float(tile, type, first, (size_t)(bx - ax) * channel_count, dst);
            continue;
        }
        for (size_t at = first; at < first + (size_t)(bx - ax) * channel_count;
             at += channel_count, dst += map_count)
            for (uint32_t c = 0; c < map_count; c++)
                dst[c] = pb_texel_to_float(tile, type, at + map[c]);
    }
}

/* A tile that was not in the cache: read it into a fresh buffer, copy the
 * caller's texels out of it, then offer it to the cache. */
static pb_result copy_missing(pb_tile_cache *cache, const pb_tile_source *src, pb_tile_slot *slot,
                              const pb_tile_rect *rect, uint32_t tx, uint32_t ty,
                              const uint32_t *map, uint32_t map_count, pb_error *err)
{
    const uint32_t tw = src->tile_width, th = src->tile_height, nc = src->channel_count;
    const size_t tile_values = (size_t)tw * th * nc, tile_bytes = tile_values * src->value_bytes;
    atomic_fetch_add_explicit(&cache->misses, 1, memory_order_relaxed);
    void *fresh = malloc(tile_bytes);
    if (!fresh)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0,
                            "sampler: out of memory reading a tile");
    pb_result r =
        src->storage == PB_TEXTURE_FLOAT
            ? pb_texture_read_tile(src->texture, rect->level, tx, ty, fresh, tile_values, err)
            : pb_texture_read_tile_native(src->texture, rect->level, tx, ty, fresh, tile_bytes,
                                          err);
    if (r != PB_OK) {
        free(fresh);
        return r;
    }
    copy_from_tile(fresh, src->storage, tw, th, nc, tx, ty, rect->x0, rect->y0, rect->w, rect->h,
                   map, map_count, rect->out);
    insert(cache, slot, fresh, tile_bytes);
    return PB_OK;
}

/* The (rectangle, tile) pairs found in one epoch read; more go in further
 * rounds. */
enum { BATCH = 16 };

typedef struct tile_visit {
    const pb_tile_rect *rect;
    uint32_t tx, ty;
    pb_tile_slot *slot;
    const void *data; /* the cached texels; NULL: a miss */
} tile_visit;

/* Finds every visit's tile and prefetches the texels it will copy first,
 * so the memory latencies of a batch overlap instead of following each
 * other (inside an epoch read of r). */
static void find_batch(pb_tile_cache *c, pb_epoch_reader *r, const pb_tile_source *src,
                       tile_visit *visits, size_t n)
{
    const uint32_t tw = src->tile_width, th = src->tile_height, nc = src->channel_count;
    for (size_t i = 0; i < n; i++) {
        tile_visit *v = &visits[i];
        const size_t level = v->rect->level;
        v->slot = pb_tile_slot_of(src, level, v->tx, v->ty);
        v->data = pb_tile_hit(c, r, v->slot);
        if (!v->data)
            continue;
        const uint32_t y = v->rect->y0 > v->ty * th ? v->rect->y0 - v->ty * th : 0;
        const uint32_t x = v->rect->x0 > v->tx * tw ? v->rect->x0 - v->tx * tw : 0;
        const unsigned char *texels = v->data;
        __builtin_prefetch(texels + ((size_t)y * tw + x) * nc * src->value_bytes);
        if (v->rect->h > 1 && y + 1 < th)
            __builtin_prefetch(texels + ((size_t)(y + 1) * tw + x) * nc * src->value_bytes);
    }
}

pb_result pb_tile_cache_copy_rects(pb_tile_cache *cache, const pb_tile_source *src,
                                   const pb_tile_rect *rects, size_t rect_count,
                                   const uint32_t *map, uint32_t map_count, pb_error *err)
{
    pb_epoch_reader *reader = pb_epoch_reader_of(&cache->hot.readers);
    if (!reader)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    const uint32_t tw = src->tile_width, th = src->tile_height;
    /* The baker's tiles are powers of two (16 to 64 on a side): shifts
     * instead of two divisions per rectangle edge, which a point lookup
     * would otherwise feel. */
    const int pow2 = src->pow2;
    const uint32_t sx = src->shift_x, sy = src->shift_y;
#define TILE_X(x) (pow2 ? (x) >> sx : (x) / tw)
#define TILE_Y(y) (pow2 ? (y) >> sy : (y) / th)
    tile_visit visits[BATCH];
    size_t n = 0, r = 0;
    uint32_t tx = 0, ty = 0;
    int started = 0;
    /* Walks (rect, ty, tx) in order, BATCH visits at a time. */
    while (r < rect_count) {
        const pb_tile_rect *rect = &rects[r];
        if (rect->w == 0 || rect->h == 0) {
            r++;
            continue;
        }
        if (!started) {
            tx = TILE_X(rect->x0);
            ty = TILE_Y(rect->y0);
            started = 1;
        }
        visits[n].rect = rect;
        visits[n].tx = tx;
        visits[n].ty = ty;
        n++;
        if (++tx > TILE_X(rect->x0 + rect->w - 1)) {
            tx = TILE_X(rect->x0);
            if (++ty > TILE_Y(rect->y0 + rect->h - 1)) {
                r++;
                started = 0;
            }
        }
        if (n < BATCH && r < rect_count)
            continue;
        pb_epoch_enter(&cache->hot.readers, reader);
        find_batch(cache, reader, src, visits, n);
        size_t misses = 0;
        for (size_t i = 0; i < n; i++) {
            const tile_visit *v = &visits[i];
            if (!v->data) {
                misses++;
                continue;
            }
            copy_from_tile(v->data, src->storage, tw, th, src->channel_count, v->tx, v->ty,
                           v->rect->x0, v->rect->y0, v->rect->w, v->rect->h, map, map_count,
                           v->rect->out);
        }
        pb_epoch_leave(reader); /* before any miss: file I/O is not inside a read */
        for (size_t i = 0; misses && i < n; i++)
            if (!visits[i].data) {
                pb_result res = copy_missing(cache, src, visits[i].slot, visits[i].rect,
                                             visits[i].tx, visits[i].ty, map, map_count, err);
                if (res != PB_OK)
                    return res;
            }
        n = 0;
    }
#undef TILE_X
#undef TILE_Y
    return PB_OK;
}

/* One footprint through the general path: its (up to) 2 x 2 texels copied,
 * then interpolated like the direct read. */
static pb_result bilinear_copied(pb_tile_cache *cache, const pb_tile_source *src,
                                 const pb_tile_bilinear *f, const uint32_t *map, uint32_t map_count,
                                 float *out, pb_error *err)
{
    static const uint32_t identity[PB_TEXTURE_MAX_CHANNELS] = {0, 1, 2,  3,  4,  5,  6,  7,
                                                               8, 9, 10, 11, 12, 13, 14, 15};
    float t[4 * PB_TEXTURE_MAX_CHANNELS];
    const uint32_t w = f->x1 - f->x0 + 1, h = f->y1 - f->y0 + 1;
    const pb_tile_rect rect = {f->level, f->x0, f->y0, w, h, t};
    pb_result r =
        pb_tile_cache_copy_rects(cache, src, &rect, 1, map ? map : identity, map_count, err);
    if (r != PB_OK)
        return r;
    const float *t00 = t, *t10 = t + (size_t)(w - 1) * map_count;
    const float *t01 = t + (size_t)(h - 1) * w * map_count,
                *t11 = t01 + (size_t)(w - 1) * map_count;
    pb_bilerp(t00, t10, t01, t11, f->fx, f->fy, NULL, map_count, out);
    return PB_OK;
}

pb_tile_reader *pb_tile_cache_reader(pb_tile_cache *cache)
{
    return pb_epoch_reader_of(&cache->hot.readers);
}

pb_result pb_tile_cache_bilinear(pb_tile_cache *cache, pb_tile_reader *reader,
                                 const pb_tile_source *src, const pb_tile_bilinear *fp, size_t n,
                                 const uint32_t *map, uint32_t map_count, float *out, pb_error *err)
{
    if (n > 2)
        return pb_error_set(err, PB_ERR_INTERNAL, NULL, 0, "tile cache: %zu footprints", n);
    const uint32_t tw = src->tile_width, th = src->tile_height, nc = src->channel_count;
    const unsigned char *rows[2][2] = {{NULL, NULL}, {NULL, NULL}};
    const size_t vb = src->value_bytes;
    /* Both levels' tiles first, so their texels come from memory together. */
    pb_epoch_enter(&cache->hot.readers, reader);
    for (size_t e = 0; e < n; e++) {
        const pb_tile_bilinear *f = &fp[e];
        const uint32_t tx = src->pow2 ? f->x0 >> src->shift_x : f->x0 / tw;
        const uint32_t ty = src->pow2 ? f->y0 >> src->shift_y : f->y0 / th;
        const uint32_t tx1 = src->pow2 ? f->x1 >> src->shift_x : f->x1 / tw;
        const uint32_t ty1 = src->pow2 ? f->y1 >> src->shift_y : f->y1 / th;
        if (tx1 != tx || ty1 != ty)
            continue; /* across a tile border: the general path */
        pb_tile_slot *slot = pb_tile_slot_of(src, f->level, tx, ty);
        const unsigned char *data = pb_tile_hit(cache, reader, slot);
        if (!data)
            continue; /* a miss: the general path reads the tile */
        const size_t row = (size_t)tw * nc, x = (size_t)(f->x0 - tx * tw) * nc;
        rows[e][0] = data + ((f->y0 - ty * th) * row + x) * vb;
        rows[e][1] = data + ((f->y1 - ty * th) * row + x) * vb;
        __builtin_prefetch(rows[e][0]);
        __builtin_prefetch(rows[e][1]);
    }
    for (size_t e = 0; e < n; e++) {
        if (!rows[e][0])
            continue;
        const size_t dx = (size_t)(fp[e].x1 - fp[e].x0) * nc;
        pb_tile_bilerp_stored(rows[e][0], rows[e][1], dx, src->storage, fp[e].fx, fp[e].fy, map,
                              map_count, out + e * map_count);
    }
    pb_epoch_leave(reader);
    for (size_t e = 0; e < n; e++)
        if (!rows[e][0]) {
            pb_result r =
                bilinear_copied(cache, src, &fp[e], map, map_count, out + e * map_count, err);
            if (r != PB_OK)
                return r;
        }
    return PB_OK;
}

void pb_tile_cache_stats(pb_tile_cache *cache, pb_sampler_stats *out)
{
    pthread_mutex_lock(&cache->lock);
    out->cache_bytes = cache->bytes;
    out->cache_cap = cache->cap;
    out->cache_peak = cache->peak;
    out->tiles_cached = cache->resident_count;
    out->misses = atomic_load_explicit(&cache->misses, memory_order_relaxed);
    out->evictions = cache->evictions;
    out->cache_retired = cache->retired_bytes;
    pthread_mutex_unlock(&cache->lock);
    out->hits = pb_epoch_sum_hits(&cache->hot.readers);
}
