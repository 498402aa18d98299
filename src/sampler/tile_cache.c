/* The sampler's tile cache.
 *
 * Design: a chained hash table of decoded tiles plus one doubly linked LRU
 * list, both guarded by a single mutex.  The lock is held only to find
 * tiles (and pin them) and to unpin them, never while texels are copied
 * and never during file I/O: a hit is pinned under the lock, copied from
 * with the lock released (a decoded tile never changes), and unpinned
 * under the lock again; on a miss the tile is read into a fresh buffer
 * with the lock released, the caller's texels are copied from that buffer,
 * and the tile is then inserted (unless another thread inserted it
 * meanwhile) and the least recently used tiles are evicted until the total
 * is back under the cap.  Eviction may drop any tile: a pinned one leaves
 * the table and the byte count at once and is freed by its last unpin,
 * so the cap on the cache's bytes holds exactly after every call, even for
 * a cap smaller than one tile (such a tile is inserted and evicted at
 * once: every request is a miss, but correct); an evicted tile outlives
 * its eviction only while a copy in flight still reads it.
 *
 * Speed (bench/sampler, BENCHMARKS.md "Sampler"): an uncontended lock and
 * unlock costs about 5 ns here, a few percent of a point lookup; what a
 * hit costs beyond plain arrays is the work around the lock (hash, LRU,
 * copy) and the latency of dependent loads: the bucket, the record, the
 * texels (record and texels are one allocation: one dependent load fewer).
 * So the hot path is shaped for that rather than for lock freedom: a lookup hands
 * all its rectangles over at once (pb_tile_cache_copy_rects: the two levels
 * of a blended point, the rows of a grid), the lock is taken once for them,
 * every tile is found and its texels prefetched before any is copied, so
 * the misses overlap instead of following each other, and tile coordinates
 * use shifts, not divisions.  Coherent callers avoid the cache instead:
 * a grid fetches each level's whole block in one call, and point lookups
 * that stay in one quad are served from a per-thread copy of its blocks
 * (sampler.c, point_memo: a copy, so no tile is referenced outside the
 * lock and the cap still holds exactly).  The alternatives were weighed
 * and left out: a per-thread last-tile pointer does not help random
 * lookups (which rarely repeat a tile) and needs a way to know a
 * remembered tile is still alive; Ptex-style lock-free hits need reference counts or epochs, i.e.
 * atomic read-modify-writes per hit (no cheaper than this uncontended mutex) and deferred frees
 * (the cap would then hold only eventually); sharding by tile hash helps only a contended lock, and
 * contention could not be measured reliably on the 2-core machine these figures come from.  Those
 * remain the next step if a many-core profile shows the lock contended.
 */
#include "sampler/tile_cache.h"

#include "core/checked.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

/* One allocation per tile: the record, then its texels (so a hit's texel
 * address follows from the record's, one dependent load fewer). */
typedef struct tile_entry {
    uint32_t file, level, tx, ty;
    size_t bytes;
    uint32_t pins; /* calls copying from it outside the lock */
    int evicted;   /* out of the table while pinned: the last unpin frees it */
    struct tile_entry *hash_next;
    struct tile_entry *lru_prev, *lru_next; /* prev = more recently used */
    float data[];
} tile_entry;

struct pb_tile_cache {
    pthread_mutex_t lock;
    size_t cap, bytes, peak, count;
    uint64_t hits, misses, evictions;
    tile_entry **buckets;
    size_t bucket_mask;
    tile_entry *lru_head, *lru_tail; /* head = most recently used */
};

static size_t tile_hash(uint32_t file, uint32_t level, uint32_t tx, uint32_t ty)
{
    uint64_t h = 0x9e3779b97f4a7c15ull;
    h ^= file;
    h *= 0xff51afd7ed558ccdull;
    h ^= (uint64_t)level << 32 | tx;
    h *= 0xc4ceb9fe1a85ec53ull;
    h ^= ty;
    h *= 0xff51afd7ed558ccdull;
    h ^= h >> 33;
    return (size_t)h;
}

pb_result pb_tile_cache_create(size_t cap_bytes, pb_tile_cache **out, pb_error *err)
{
    *out = NULL;
    pb_tile_cache *c = calloc(1, sizeof *c);
    if (!c)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    c->cap = cap_bytes;
    /* About one bucket per 16 KiB of cap (a 64x64 one-channel half tile),
     * 256 .. 2^20 buckets. */
    size_t want = cap_bytes / 16384, n = 256;
    while (n < want && n < ((size_t)1 << 20))
        n <<= 1;
    c->buckets = calloc(n, sizeof(tile_entry *));
    if (!c->buckets) {
        free(c);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    }
    c->bucket_mask = n - 1;
    if (pthread_mutex_init(&c->lock, NULL) != 0) {
        free(c->buckets);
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
    for (tile_entry *e = cache->lru_head, *next; e; e = next) {
        next = e->lru_next;
        free(e);
    }
    pthread_mutex_destroy(&cache->lock);
    free(cache->buckets);
    free(cache);
}

static tile_entry *find_locked(pb_tile_cache *c, uint32_t file, uint32_t level, uint32_t tx,
                               uint32_t ty)
{
    tile_entry *e = c->buckets[tile_hash(file, level, tx, ty) & c->bucket_mask];
    while (e && !(e->file == file && e->level == level && e->tx == tx && e->ty == ty))
        e = e->hash_next;
    return e;
}

static void lru_unlink(pb_tile_cache *c, tile_entry *e)
{
    if (e->lru_prev)
        e->lru_prev->lru_next = e->lru_next;
    else
        c->lru_head = e->lru_next;
    if (e->lru_next)
        e->lru_next->lru_prev = e->lru_prev;
    else
        c->lru_tail = e->lru_prev;
    e->lru_prev = e->lru_next = NULL;
}

static void lru_push_front(pb_tile_cache *c, tile_entry *e)
{
    e->lru_prev = NULL;
    e->lru_next = c->lru_head;
    if (c->lru_head)
        c->lru_head->lru_prev = e;
    c->lru_head = e;
    if (!c->lru_tail)
        c->lru_tail = e;
}

static void evict_locked(pb_tile_cache *c)
{
    while (c->bytes > c->cap && c->lru_tail) {
        tile_entry *e = c->lru_tail;
        /* A false positive of the analyzer: every entry is unlinked from
         * the LRU list and its bucket before it is freed, so the tail is
         * never a freed entry. */
        lru_unlink(c, e); /* NOLINT(clang-analyzer-unix.Malloc): see above */
        tile_entry **p = &c->buckets[tile_hash(e->file, e->level, e->tx, e->ty) & c->bucket_mask];
        while (*p != e)
            p = &(*p)->hash_next;
        *p = e->hash_next;
        c->bytes -= e->bytes;
        c->count--;
        c->evictions++;
        if (e->pins)
            e->evicted = 1;
        else
            free(e);
    }
}

/* Copies the part of tile (tx, ty) inside the caller's rectangle. */
static void copy_from_tile(const float *tile, uint32_t tile_w, uint32_t tile_h,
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
        const float *src = tile + ((size_t)(y - tile_y0) * tile_w + (ax - tile_x0)) * channel_count;
        float *dst = out + ((size_t)(y - y0) * w + (ax - x0)) * map_count;
        if (identity) {
            const size_t n = (size_t)(bx - ax) * channel_count;
            for (size_t k = 0; k < n; k++)
                dst[k] = src[k];
            continue;
        }
        for (uint32_t x = ax; x < bx; x++, src += channel_count, dst += map_count)
            for (uint32_t c = 0; c < map_count; c++)
                dst[c] = src[map[c]];
    }
}

/* A tile that was not in the cache: read it with the lock released, copy
 * the caller's texels out of the fresh buffer, then insert it (unless
 * another thread did meanwhile) and evict down to the cap. */
static pb_result copy_missing(pb_tile_cache *cache, const pb_tile_source *src,
                              const pb_tile_rect *rect, uint32_t tx, uint32_t ty,
                              const uint32_t *map, uint32_t map_count, pb_error *err)
{
    const uint32_t tw = src->tile_width, th = src->tile_height, nc = src->channel_count;
    const uint32_t level = (uint32_t)rect->level;
    const size_t tile_values = (size_t)tw * th * nc, tile_bytes = tile_values * sizeof(float);
    tile_entry *fresh = malloc(sizeof *fresh + tile_bytes);
    if (!fresh)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0,
                            "sampler: out of memory reading a tile");
    pb_result r =
        pb_texture_read_tile(src->texture, rect->level, tx, ty, fresh->data, tile_values, err);
    if (r != PB_OK) {
        free(fresh);
        return r;
    }
    copy_from_tile(fresh->data, tw, th, nc, tx, ty, rect->x0, rect->y0, rect->w, rect->h, map,
                   map_count, rect->out);

    pthread_mutex_lock(&cache->lock);
    if (find_locked(cache, src->file_id, level, tx, ty)) {
        /* another thread read it meanwhile: keep theirs */
        free(fresh);
    } else {
        fresh->file = src->file_id;
        fresh->level = level;
        fresh->tx = tx;
        fresh->ty = ty;
        fresh->bytes = tile_bytes + sizeof *fresh;
        fresh->pins = 0;
        fresh->evicted = 0;
        size_t b = tile_hash(src->file_id, level, tx, ty) & cache->bucket_mask;
        fresh->hash_next = cache->buckets[b];
        cache->buckets[b] = fresh;
        lru_push_front(cache, fresh);
        cache->bytes += fresh->bytes;
        cache->count++;
        evict_locked(cache);
        if (cache->bytes > cache->peak)
            cache->peak = cache->bytes;
    }
    pthread_mutex_unlock(&cache->lock);
    return PB_OK;
}

/* The (rectangle, tile) pairs one call handles under one lock; more go in
 * further rounds. */
enum { BATCH = 16 };

typedef struct tile_visit {
    const pb_tile_rect *rect;
    uint32_t tx, ty;
    tile_entry *entry; /* NULL: a miss */
} tile_visit;

/* Finds every visit's tile, prefetches its texels, updates the LRU and
 * pins the hits (caller holds the lock); the copies are then made with
 * the lock released (copy_pinned), so a thread waiting for texels to come
 * from memory does not hold the other threads up: with the copy under the
 * lock two threads of random lookups ran 3-6x slower each than one. */
static void find_hits_locked(pb_tile_cache *c, const pb_tile_source *src, tile_visit *visits,
                             size_t n)
{
    const uint32_t tw = src->tile_width, th = src->tile_height, nc = src->channel_count;
    for (size_t i = 0; i < n; i++) {
        tile_visit *v = &visits[i];
        v->entry = find_locked(c, src->file_id, (uint32_t)v->rect->level, v->tx, v->ty);
        if (!v->entry)
            continue;
        const uint32_t y = v->rect->y0 > v->ty * th ? v->rect->y0 - v->ty * th : 0;
        const uint32_t x = v->rect->x0 > v->tx * tw ? v->rect->x0 - v->tx * tw : 0;
        __builtin_prefetch(v->entry->data + ((size_t)y * tw + x) * nc);
        if (v->rect->h > 1 && y + 1 < th)
            __builtin_prefetch(v->entry->data + ((size_t)(y + 1) * tw + x) * nc);
        c->hits++;
        v->entry->pins++;
        if (c->lru_head != v->entry) {
            lru_unlink(c, v->entry);
            lru_push_front(c, v->entry);
        }
    }
}

/* A pinned tile's texels never change and it is not freed while pinned,
 * so it is read without the lock. */
static void copy_pinned(const pb_tile_source *src, const tile_visit *visits, size_t n,
                        const uint32_t *map, uint32_t map_count)
{
    for (size_t i = 0; i < n; i++) {
        const tile_visit *v = &visits[i];
        if (v->entry)
            copy_from_tile(v->entry->data, src->tile_width, src->tile_height, src->channel_count,
                           v->tx, v->ty, v->rect->x0, v->rect->y0, v->rect->w, v->rect->h, map,
                           map_count, v->rect->out);
    }
}

/* Drops the pins (caller holds the lock); a tile evicted meanwhile is
 * freed by its last unpin.  Its bytes left the cache's count when it was
 * evicted, so the cap holds on the cache's bytes after every call; such a
 * tile outlives its eviction only for the duration of the copy. */
static void unpin_locked(tile_visit *visits, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        tile_entry *e = visits[i].entry;
        if (e && --e->pins == 0 && e->evicted)
            free(e);
    }
}

void pb_tile_source_init(pb_tile_source *src, uint32_t file_id, pb_texture *texture)
{
    const pb_texture_info *info = pb_texture_get_info(texture);
    src->texture = texture;
    src->file_id = file_id;
    src->tile_width = info->tile_width;
    src->tile_height = info->tile_height;
    src->channel_count = info->channel_count;
    src->pow2 = (info->tile_width & (info->tile_width - 1)) == 0 &&
                (info->tile_height & (info->tile_height - 1)) == 0;
    src->shift_x = src->pow2 ? (uint32_t)__builtin_ctz(info->tile_width) : 0;
    src->shift_y = src->pow2 ? (uint32_t)__builtin_ctz(info->tile_height) : 0;
}

pb_result pb_tile_cache_copy_rects(pb_tile_cache *cache, const pb_tile_source *src,
                                   const pb_tile_rect *rects, size_t rect_count,
                                   const uint32_t *map, uint32_t map_count, pb_error *err)
{
    const uint32_t tw = src->tile_width, th = src->tile_height;
    /* Tiles are 64 x 64 by default: shifts instead of two divisions per
     * rectangle edge, which a point lookup would otherwise feel. */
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
        pthread_mutex_lock(&cache->lock);
        find_hits_locked(cache, src, visits, n);
        size_t misses = 0;
        for (size_t i = 0; i < n; i++)
            misses += visits[i].entry == NULL;
        cache->misses += misses;
        pthread_mutex_unlock(&cache->lock);
        copy_pinned(src, visits, n, map, map_count);
        pthread_mutex_lock(&cache->lock);
        unpin_locked(visits, n);
        pthread_mutex_unlock(&cache->lock);
        for (size_t i = 0; misses && i < n; i++)
            if (!visits[i].entry) {
                pb_result res = copy_missing(cache, src, visits[i].rect, visits[i].tx, visits[i].ty,
                                             map, map_count, err);
                if (res != PB_OK)
                    return res;
            }
        n = 0;
    }
#undef TILE_X
#undef TILE_Y
    return PB_OK;
}

void pb_tile_cache_stats(pb_tile_cache *cache, pb_sampler_stats *out)
{
    pthread_mutex_lock(&cache->lock);
    out->cache_bytes = cache->bytes;
    out->cache_cap = cache->cap;
    out->cache_peak = cache->peak;
    out->tiles_cached = cache->count;
    out->hits = cache->hits;
    out->misses = cache->misses;
    out->evictions = cache->evictions;
    pthread_mutex_unlock(&cache->lock);
}
