/* The sampler's tile cache.
 *
 * Design: a chained hash table of decoded tiles plus one doubly linked LRU
 * list, both guarded by a single mutex (a first version: simple and easy to
 * show correct; Ptex-style lock-free hits are future work).  The lock is
 * held only to find a tile and copy texels out of it, never during file
 * I/O: on a miss the tile is read into a fresh buffer with the lock
 * released, the caller's texels are copied from that buffer, and the tile
 * is then inserted (unless another thread inserted it meanwhile) and the
 * least recently used tiles are evicted until the total is back under the
 * cap.  Because texels are copied out under the lock, no tile is ever in
 * use outside it, so eviction may drop any tile and the cap holds exactly
 * after every call, even for a cap smaller than one tile (such a tile is
 * inserted and evicted at once: every request is a miss, but correct).
 */
#include "sampler/tile_cache.h"

#include "core/checked.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

typedef struct tile_entry {
    uint32_t file, level, tx, ty;
    float *data;
    size_t bytes;
    struct tile_entry *hash_next;
    struct tile_entry *lru_prev, *lru_next; /* prev = more recently used */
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
        free(e->data);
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
        free(e->data);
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
    for (uint32_t y = ay; y < by; y++) {
        const float *src = tile + ((size_t)(y - tile_y0) * tile_w + (ax - tile_x0)) * channel_count;
        float *dst = out + ((size_t)(y - y0) * w + (ax - x0)) * map_count;
        for (uint32_t x = ax; x < bx; x++, src += channel_count, dst += map_count)
            for (uint32_t c = 0; c < map_count; c++)
                dst[c] = src[map[c]];
    }
}

pb_result pb_tile_cache_copy(pb_tile_cache *cache, uint32_t file_id, pb_texture *texture,
                             size_t level, uint32_t x0, uint32_t y0, uint32_t w, uint32_t h,
                             const uint32_t *map, uint32_t map_count, float *out, pb_error *err)
{
    const pb_texture_info *info = pb_texture_get_info(texture);
    const uint32_t tw = info->tile_width, th = info->tile_height, nc = info->channel_count;
    if (w == 0 || h == 0)
        return PB_OK;
    size_t tile_values = (size_t)tw * th * nc, tile_bytes = tile_values * sizeof(float);
    for (uint32_t ty = y0 / th; ty <= (y0 + h - 1) / th; ty++)
        for (uint32_t tx = x0 / tw; tx <= (x0 + w - 1) / tw; tx++) {
            pthread_mutex_lock(&cache->lock);
            tile_entry *e = find_locked(cache, file_id, (uint32_t)level, tx, ty);
            if (e) {
                cache->hits++;
                lru_unlink(cache, e);
                lru_push_front(cache, e);
                copy_from_tile(e->data, tw, th, nc, tx, ty, x0, y0, w, h, map, map_count, out);
                pthread_mutex_unlock(&cache->lock);
                continue;
            }
            cache->misses++;
            pthread_mutex_unlock(&cache->lock);

            float *data = malloc(tile_bytes);
            tile_entry *fresh = calloc(1, sizeof *fresh);
            if (!data || !fresh) {
                free(data);
                free(fresh);
                return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0,
                                    "sampler: out of memory reading a tile");
            }
            pb_result r = pb_texture_read_tile(texture, level, tx, ty, data, tile_values, err);
            if (r != PB_OK) {
                free(data);
                free(fresh);
                return r;
            }
            copy_from_tile(data, tw, th, nc, tx, ty, x0, y0, w, h, map, map_count, out);

            pthread_mutex_lock(&cache->lock);
            if (find_locked(cache, file_id, (uint32_t)level, tx, ty)) {
                /* another thread read it meanwhile: keep theirs */
                free(data);
                free(fresh);
            } else {
                fresh->file = file_id;
                fresh->level = (uint32_t)level;
                fresh->tx = tx;
                fresh->ty = ty;
                fresh->data = data;
                fresh->bytes = tile_bytes + sizeof *fresh;
                size_t b = tile_hash(file_id, (uint32_t)level, tx, ty) & cache->bucket_mask;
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
        }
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
