/* The sampler's tile cache (src/sampler/tile_cache.c, compiled into this
 * program: it is private to the library) on a texture file of known
 * texels: the eviction order (least recently used first), the byte cap,
 * the direct bilinear read against the copy path and an independent
 * reference, and eight threads copying while a small cap evicts under them
 * (run under ThreadSanitizer by the tsan gate). */
#include "scene_fixture.h" /* first: it sets _POSIX_C_SOURCE */

#include "sampler/interp.h"
#include "sampler/tile_cache.h"
#include "test_util.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

enum { SIDE = 256, TILE = 32, TILES_X = SIDE / TILE, CHANNELS = 3 };
#define TILE_BYTES ((size_t)TILE * TILE * CHANNELS * sizeof(float))

/* Texel (x, y) channel c of level 0: distinct everywhere, exact in float. */
static float texel(uint32_t x, uint32_t y, uint32_t c)
{
    return (float)(x + SIDE * y) + 0.25f * (float)c;
}

typedef struct fixture {
    pb_texture *tex;
    pb_tile_cache *cache;
    pb_tile_source src;
} fixture;

/* One float level of SIDE x SIDE, TILE x TILE tiles (64 of them). */
static int open_fixture(size_t cap, fixture *fx)
{
    memset(fx, 0, sizeof *fx);
    char path[512];
    pt_path(path, sizeof path, pt_temp_dir(), "known.tif");
    float *pixels = malloc((size_t)SIDE * SIDE * CHANNELS * sizeof(float));
    for (uint32_t y = 0; y < SIDE; y++)
        for (uint32_t x = 0; x < SIDE; x++)
            for (uint32_t c = 0; c < CHANNELS; c++)
                pixels[((size_t)y * SIDE + x) * CHANNELS + c] = texel(x, y, c);
    pb_texture_desc d;
    memset(&d, 0, sizeof d);
    d.format = PB_TEXTURE_TIFF;
    d.layout = PB_TEXTURE_LAYOUT_MIPMAP;
    d.data = PB_TEXTURE_FLOAT;
    d.channel_count = CHANNELS;
    d.tile_width = d.tile_height = TILE;
    d.width = d.height = SIDE;
    d.level_count = 1;
    d.flags = PB_TEXTURE_WRITE_NO_SYNC;
    pb_error err;
    pb_texture_writer *w = NULL;
    int ok =
        pb_texture_writer_open(path, &d, &w, &err) == PB_OK &&
        pb_texture_writer_write_level(w, pixels, (size_t)SIDE * SIDE * CHANNELS, &err) == PB_OK &&
        pb_texture_writer_finish(w, &err) == PB_OK;
    pb_texture_writer_close(w);
    free(pixels);
    ok = ok && pb_texture_open(path, NULL, &fx->tex, &err) == PB_OK &&
         pb_tile_cache_create(cap, &fx->cache, &err) == PB_OK &&
         pb_tile_cache_add_source(fx->cache, fx->tex, false, &fx->src, &err) == PB_OK;
    if (!ok) {
        char buf[2048];
        fprintf(stderr, "fixture: %s\n", pb_error_format(&err, buf, sizeof buf));
    }
    PB_CHECK(ok);
    return ok;
}

static void close_fixture(fixture *fx)
{
    pb_tile_cache_destroy(fx->cache);
    pb_texture_close(fx->tex);
}

static const uint32_t identity[CHANNELS] = {0, 1, 2};

/* Copies texel (x, y) and checks it; 1 if the request was a miss. */
static int request(fixture *fx, uint32_t x, uint32_t y)
{
    pb_sampler_stats before, after;
    pb_tile_cache_stats(fx->cache, &before);
    float out[CHANNELS];
    const pb_tile_rect rect = {0, x, y, 1, 1, out};
    PB_CHECK(pb_tile_cache_copy_rects(fx->cache, &fx->src, &rect, 1, identity, CHANNELS, NULL) ==
             PB_OK);
    for (uint32_t c = 0; c < CHANNELS; c++)
        PB_CHECK(out[c] == texel(x, y, c));
    pb_tile_cache_stats(fx->cache, &after);
    PB_CHECK(after.misses + after.hits == before.misses + before.hits + 1);
    return after.misses > before.misses;
}

/* Tile t's first texel. */
static int request_tile(fixture *fx, uint32_t t)
{
    return request(fx, (t % TILES_X) * TILE, (t / TILES_X) * TILE);
}

PB_TEST(evicts_least_recently_used)
{
    fixture fx;
    if (!open_fixture(3 * TILE_BYTES, &fx))
        return;
    PB_CHECK(request_tile(&fx, 0) && request_tile(&fx, 1) && request_tile(&fx, 2));
    PB_CHECK(!request_tile(&fx, 0)); /* 0 is now newer than 1 and 2 */
    PB_CHECK(request_tile(&fx, 3));  /* evicts 1 */
    PB_CHECK(!request_tile(&fx, 0) && !request_tile(&fx, 2) && !request_tile(&fx, 3));
    PB_CHECK(request_tile(&fx, 1)); /* evicts one of 0, 2, 3: hit in one interval */
    pb_sampler_stats st;
    pb_tile_cache_stats(fx.cache, &st);
    PB_CHECK(st.tiles_cached == 3 && st.cache_bytes == 3 * TILE_BYTES && st.evictions == 2);
    PB_CHECK(!request_tile(&fx, 1));
    /* which of them went is not specified; one did (asking for it again may
     * evict a second) */
    const int gone = request_tile(&fx, 0) + request_tile(&fx, 2) + request_tile(&fx, 3);
    PB_CHECK(gone == 1 || gone == 2);
    close_fixture(&fx);
}

/* 64 tiles through a cap of 48, in order: exactly the last 48 stay (the
 * victims are selected in batches; the batch must not change the order). */
PB_TEST(keeps_the_newest_in_a_stream)
{
    fixture fx;
    if (!open_fixture(48 * TILE_BYTES, &fx))
        return;
    for (uint32_t t = 0; t < 64; t++)
        PB_CHECK(request_tile(&fx, t));
    /* 0..15 went first: asking for them again misses and evicts 16..31, the
     * oldest now (a hit in between would tie them all: not asked) */
    for (uint32_t t = 0; t < 16; t++)
        PB_CHECK(request_tile(&fx, t));
    for (uint32_t t = 32; t < 64; t++)
        PB_CHECK(!request_tile(&fx, t));
    for (uint32_t t = 0; t < 16; t++)
        PB_CHECK(!request_tile(&fx, t));
    pb_sampler_stats st;
    pb_tile_cache_stats(fx.cache, &st);
    PB_CHECK(st.tiles_cached == 48 && st.evictions == 32 && st.misses == 80);
    PB_CHECK(st.cache_peak == 48 * TILE_BYTES);
    close_fixture(&fx);
}

/* Evicted tiles wait for a reclaim (a system call) in batches of a
 * sixteenth of the cap: with 48 tiles, at most 3 wait after any call, and
 * some do (no read is running, so a reclaim frees all of them). */
PB_TEST(reclaims_in_batches)
{
    fixture fx;
    if (!open_fixture(48 * TILE_BYTES, &fx))
        return;
    pb_epoch_domain *readers = &pb_tile_cache_hot_part(fx.cache)->readers;
    size_t most = 0, waited = 0;
    for (uint32_t t = 0; t < 64; t++) {
        PB_CHECK(request_tile(&fx, t));
        const size_t waiting = pb_epoch_retired_count(readers);
        most = waiting > most ? waiting : most;
        waited += waiting > 0;
    }
    PB_CHECK(most > 0 && most < 48 / 16);
    PB_CHECK(waited >= 16 / 3);
    pb_sampler_stats st;
    pb_tile_cache_stats(fx.cache, &st);
    PB_CHECK(st.evictions == 16 && st.cache_bytes == 48 * TILE_BYTES);
    /* Batches of 3 tiles (48 / 16) freed after evictions 3, 6, ..., 15:
     * the 16th still waits, and is reported. */
    PB_CHECK(st.cache_retired == TILE_BYTES);
    close_fixture(&fx);
}

PB_TEST(cap_below_one_tile)
{
    fixture fx;
    if (!open_fixture(TILE_BYTES - 1, &fx))
        return;
    for (int i = 0; i < 3; i++)
        PB_CHECK(request_tile(&fx, 5)); /* correct, and a miss every time */
    pb_sampler_stats st;
    pb_tile_cache_stats(fx.cache, &st);
    PB_CHECK(st.tiles_cached == 0 && st.cache_bytes == 0 && st.cache_peak == 0);
    PB_CHECK(st.evictions == 3 && st.hits == 0);
    close_fixture(&fx);
}

/* The direct read, the copy path (a footprint across a tile border) and a
 * bilinear reference computed here from texel() agree bit for bit; both
 * levels of a two-footprint call land where they should. */
PB_TEST(bilinear_direct_and_across_tiles)
{
    fixture fx;
    if (!open_fixture((size_t)1 << 24, &fx))
        return;
    const uint32_t channel_map[CHANNELS] = {2, 0, 1}; /* a permuted map, as a file may have */
    const uint32_t xs[] = {0, 5, TILE - 1, TILE, 2 * TILE - 1, SIDE - 2};
    size_t checked = 0;
    for (size_t a = 0; a < sizeof xs / sizeof xs[0]; a++)
        for (size_t b = 0; b < sizeof xs / sizeof xs[0]; b++) {
            const uint32_t x0 = xs[a], y0 = xs[b];
            const pb_tile_bilinear fp[2] = {{0, x0, x0 + 1, y0, y0 + 1, 0.375f, 0.8125f},
                                            {0, x0, x0, y0, y0 + 1, 0.0f, 0.5f}};
            float out[2 * CHANNELS];
            PB_CHECK(pb_tile_cache_bilinear(fx.cache, pb_tile_cache_reader(fx.cache), &fx.src, fp,
                                            2, channel_map, CHANNELS, out, NULL) == PB_OK);
            for (size_t e = 0; e < 2; e++)
                for (uint32_t c = 0; c < CHANNELS; c++) {
                    const uint32_t k = channel_map[c];
                    const float t00 = texel(fp[e].x0, fp[e].y0, k),
                                t10 = texel(fp[e].x1, fp[e].y0, k);
                    const float t01 = texel(fp[e].x0, fp[e].y1, k),
                                t11 = texel(fp[e].x1, fp[e].y1, k);
                    const float want = pb_lerpf(pb_lerpf(t00, t01, fp[e].fy),
                                                pb_lerpf(t10, t11, fp[e].fy), fp[e].fx);
                    PB_CHECK(out[e * CHANNELS + c] == want);
                    checked++;
                }
        }
    PB_CHECK(checked == 36 * 2 * CHANNELS);
    close_fixture(&fx);
}

/* Eight threads copy random rectangles (some across tile borders) and
 * bilinear footprints through a cap of two tiles, so tiles are evicted
 * while other threads copy from them; every value must be right. */
typedef struct worker {
    fixture *fx;
    uint64_t seed;
    size_t wrong;
} worker;

static uint32_t next_random(uint64_t *s, uint32_t n)
{
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    return (uint32_t)((*s >> 33) % n);
}

static void *copy_worker(void *p)
{
    worker *w = p;
    float out[4 * 4 * CHANNELS];
    for (int i = 0; i < 4000; i++) {
        const uint32_t x = next_random(&w->seed, SIDE - 4), y = next_random(&w->seed, SIDE - 4);
        const uint32_t cw = 1 + next_random(&w->seed, 4), ch = 1 + next_random(&w->seed, 4);
        const pb_tile_rect rect = {0, x, y, cw, ch, out};
        if (pb_tile_cache_copy_rects(w->fx->cache, &w->fx->src, &rect, 1, identity, CHANNELS,
                                     NULL) != PB_OK) {
            w->wrong++;
            continue;
        }
        for (uint32_t yy = 0; yy < ch; yy++)
            for (uint32_t xx = 0; xx < cw; xx++)
                for (uint32_t c = 0; c < CHANNELS; c++)
                    w->wrong += out[(yy * cw + xx) * CHANNELS + c] != texel(x + xx, y + yy, c);
        const pb_tile_bilinear fp = {0, x, x + 1, y, y + 1, 0.0f, 0.0f};
        if (pb_tile_cache_bilinear(w->fx->cache, pb_tile_cache_reader(w->fx->cache), &w->fx->src,
                                   &fp, 1, NULL /* identity */, CHANNELS, out, NULL) != PB_OK)
            w->wrong++;
        else
            for (uint32_t c = 0; c < CHANNELS; c++)
                w->wrong += out[c] != texel(x, y, c);
    }
    return NULL;
}

PB_TEST(threads_evict_under_each_other)
{
    fixture fx;
    if (!open_fixture(2 * TILE_BYTES, &fx))
        return;
    enum { THREADS = 8 };
    pthread_t tid[THREADS];
    worker w[THREADS];
    for (int t = 0; t < THREADS; t++) {
        w[t] = (worker){&fx, 0x9e3779b97f4a7c15ull * (uint64_t)(t + 1), 0};
        PB_CHECK(pthread_create(&tid[t], NULL, copy_worker, &w[t]) == 0);
    }
    size_t wrong = 0;
    for (int t = 0; t < THREADS; t++) {
        pthread_join(tid[t], NULL);
        wrong += w[t].wrong;
    }
    PB_CHECK(wrong == 0);
    pb_sampler_stats st;
    pb_tile_cache_stats(fx.cache, &st);
    fprintf(stderr, "8 threads, cap 2 tiles: %llu hits, %llu misses, %llu evictions, peak %zu\n",
            (unsigned long long)st.hits, (unsigned long long)st.misses,
            (unsigned long long)st.evictions, st.cache_peak);
    PB_CHECK(st.cache_peak <= 2 * TILE_BYTES && st.cache_bytes <= 2 * TILE_BYTES);
    PB_CHECK(st.evictions > 0 && st.hits > 0);
    /* no read is running now: the next miss frees everything retired */
    request_tile(&fx, 63);
    request_tile(&fx, 62);
    request_tile(&fx, 61);
    PB_CHECK(pb_epoch_retired_count(&pb_tile_cache_hot_part(fx.cache)->readers) == 0);
    close_fixture(&fx);
}

/* The reclamation itself: a block retired while a read is running waits
 * for that read; one retired with no read running is freed at once (ASan
 * would report a block freed under a reader, or one leaked). */
PB_TEST(epoch_waits_for_readers)
{
    pb_epoch_domain d;
    PB_CHECK(pb_epoch_init(&d, NULL) == PB_OK);
    pb_epoch_reader *r = pb_epoch_reader_of(&d);
    PB_CHECK(r != NULL && pb_epoch_reader_of(&d) == r); /* one record per thread */
    if (!r)
        return;
    pb_epoch_enter(&d, r);
    pb_epoch_enter(&d, r); /* nested: still one read */
    int *seen = malloc(sizeof *seen);
    *seen = 7;
    pb_epoch_retire(&d, seen);
    pb_epoch_reclaim(&d);
    PB_CHECK(pb_epoch_retired_count(&d) == 1 && *seen == 7); /* still readable */
    pb_epoch_leave(r);
    pb_epoch_reclaim(&d);
    PB_CHECK(pb_epoch_retired_count(&d) == 1); /* the outer read still runs */
    pb_epoch_leave(r);
    pb_epoch_reclaim(&d);
    PB_CHECK(pb_epoch_retired_count(&d) == 0);
    pb_epoch_retire(&d, malloc(16));
    pb_epoch_reclaim(&d);
    PB_CHECK(pb_epoch_retired_count(&d) == 0);
    pb_epoch_fini(&d);
}

/* binary16 -> float from the IEEE layout, independent of core/texel.h. */
static float ieee_half(uint16_t h)
{
    const int e = (h >> 10) & 31, m = h & 1023;
    const float v = e == 0    ? ldexpf((float)m, -24)
                    : e == 31 ? (m ? NAN : INFINITY)
                              : ldexpf((float)(m | 1024), e - 25);
    return (h & 0x8000) ? -v : v;
}

/* Tiles held as half are turned into floats by the branch-free scalar
 * conversion (copies) and by its four-lane vector form (a point lookup's
 * in-place read): every one of the 65,536 bit patterns gives the IEEE
 * value (NaNs: a NaN, its payload kept) and both forms the same bits. */
PB_TEST(half_conversions_exhaustive)
{
    size_t wrong = 0, differ = 0;
    for (uint32_t h = 0; h < 65536; h += 4) {
        const uint16_t in[4] = {(uint16_t)h, (uint16_t)(h + 1), (uint16_t)(h + 2),
                                (uint16_t)(h + 3)};
        const pb_float4 v = pb_half4_to_float4(in);
        float lanes[4];
        memcpy(lanes, &v, sizeof lanes);
        for (int k = 0; k < 4; k++) {
            const float scalar = pb_half_to_float(in[k]), want = ieee_half(in[k]);
            uint32_t a, b;
            memcpy(&a, &scalar, 4);
            memcpy(&b, &lanes[k], 4);
            differ += a != b;
            if (isnan(want))
                wrong += !isnan(scalar) || (a & 0x7fffffu) != (uint32_t)(in[k] & 0x3ffu) << 13;
            else
                wrong += memcmp(&scalar, &want, 4) != 0;
        }
    }
    PB_CHECK(wrong == 0);
    PB_CHECK(differ == 0);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
