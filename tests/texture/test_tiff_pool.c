/* The TIFF reader's pool of libtiff handles (src/texture/texture_tiff_read.c,
 * compiled into this program with the rest of the texture stage: the pool's
 * entry points are private to the library): handles added to a pool read
 * the same texels as the first, the pool stops at PB_TIFF_MAX_HANDLES, a
 * file replaced after the open is never read through a new handle, and four
 * threads reading every tile through a pool that grows under them see the
 * written texels (run under ThreadSanitizer by the tsan gate). */
#define _POSIX_C_SOURCE 200809L
#include "texture/texture_tiff.h"
#include "test_util.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { SIDE = 96, TILE = 16, CHANNELS = 3, LEVELS = 4 };

/* Texel (x, y) channel c of level l, offset by `seed`: distinct, exact. */
static float texel(uint32_t l, uint32_t x, uint32_t y, uint32_t c, float seed)
{
    return seed + (float)(l * 100000 + x + SIDE * y) + 0.25f * (float)c;
}

static void fixture_path(char *out, size_t size, const char *name)
{
    snprintf(out, size, "%s/%s", PB_TEXTURE_TEST_DIR, name);
}

/* A deflate TIFF mipmap of LEVELS levels whose texels are texel(.., seed). */
static int write_fixture(const char *path, float seed)
{
    float *levels[LEVELS];
    for (uint32_t l = 0; l < LEVELS; l++) {
        pb_texture_size s = pb_texture_level_size(SIDE, SIDE, l);
        levels[l] = malloc((size_t)s.width * s.height * CHANNELS * sizeof(float));
        for (uint32_t y = 0; y < s.height; y++)
            for (uint32_t x = 0; x < s.width; x++)
                for (uint32_t c = 0; c < CHANNELS; c++)
                    levels[l][((size_t)y * s.width + x) * CHANNELS + c] = texel(l, x, y, c, seed);
    }
    pb_texture_desc d = {0};
    d.format = PB_TEXTURE_TIFF;
    d.data = PB_TEXTURE_FLOAT;
    d.compression = PB_TEXTURE_COMPRESSION_ZIP;
    d.channel_count = CHANNELS;
    d.width = d.height = SIDE;
    d.level_count = LEVELS;
    d.tile_width = d.tile_height = TILE;
    pb_error err;
    pb_result r = pb_texture_write(path, &d, (const float *const *)levels, &err);
    for (uint32_t l = 0; l < LEVELS; l++)
        free(levels[l]);
    return r == PB_OK;
}

/* Texels of every tile of every level, from level `first` on (round), that
 * differ from texel(.., seed), read through handle `handle` of the pool, or
 * as readers do when it is -1. */
static size_t wrong_texels_on(pb_texture *t, int handle, float seed, uint32_t first)
{
    const pb_texture_info *in = pb_texture_get_info(t);
    float tile[TILE * TILE * CHANNELS];
    size_t wrong = 0;
    for (uint32_t ll = 0; ll < in->level_count; ll++) {
        uint32_t l = (first + ll) % (uint32_t)in->level_count;
        const pb_texture_level_info *li = in->levels + l;
        for (uint32_t ty = 0; ty < li->tiles_y; ty++)
            for (uint32_t tx = 0; tx < li->tiles_x; tx++) {
                pb_error err;
                pb_result r =
                    handle < 0
                        ? pb_texture_read_tile(t, l, tx, ty, tile, sizeof tile / sizeof *tile, &err)
                        : pb_texture_tiff_read_tile_on(t, (size_t)handle, l, tx, ty, tile, &err);
                if (r != PB_OK) {
                    wrong += TILE * TILE;
                    continue;
                }
                for (uint32_t y = 0; y < TILE && ty * TILE + y < li->height; y++)
                    for (uint32_t x = 0; x < TILE && tx * TILE + x < li->width; x++)
                        for (uint32_t c = 0; c < CHANNELS; c++)
                            wrong += tile[(y * TILE + x) * CHANNELS + c] !=
                                     texel(l, tx * TILE + x, ty * TILE + y, c, seed);
            }
    }
    return wrong;
}

static size_t wrong_texels(pb_texture *t, float seed, uint32_t first)
{
    return wrong_texels_on(t, -1, seed, first);
}

/* Writes fixture `name` with `seed` and opens it (NULL after a failed check). */
static pb_texture *open_fixture(const char *name, float seed, char *path, size_t path_size)
{
    fixture_path(path, path_size, name);
    PB_CHECK(write_fixture(path, seed));
    pb_texture *t = NULL;
    pb_error err;
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
    return t;
}

PB_TEST(added_handles_read_the_same_texels)
{
    char path[512];
    pb_error err;
    pb_texture *t = open_fixture("pool.tif", 0.0f, path, sizeof path);
    if (t == NULL)
        return;
    PB_CHECK(pb_texture_tiff_handle_count(t) == 1);
    PB_CHECK(wrong_texels(t, 0.0f, 0) == 0);
    for (size_t n = 2; n <= PB_TIFF_MAX_HANDLES; n++) {
        PB_CHECK(pb_texture_tiff_add_handle(t, &err) == PB_OK);
        PB_CHECK(pb_texture_tiff_handle_count(t) == n);
    }
    PB_CHECK(pb_texture_tiff_add_handle(t, &err) == PB_ERR_LIMIT);
    PB_CHECK(pb_texture_tiff_handle_count(t) == PB_TIFF_MAX_HANDLES);
    for (int h = 0; h < PB_TIFF_MAX_HANDLES; h++) /* a new handle reads no directory first */
        PB_CHECK(wrong_texels_on(t, h, 0.0f, (uint32_t)(h + 1) % LEVELS) == 0);
    PB_CHECK(wrong_texels(t, 0.0f, 1) == 0);
    pb_texture_close(t);
}

PB_TEST(replaced_file_is_not_reopened)
{
    char path[512];
    pb_error err;
    pb_texture *t = open_fixture("pool_replaced.tif", 0.0f, path, sizeof path);
    if (t == NULL)
        return;
    PB_CHECK(write_fixture(path, 0.5f)); /* written beside it, renamed over it */
    PB_CHECK(pb_texture_tiff_add_handle(t, &err) == PB_ERR_IO);
    PB_CHECK_STR_CONTAINS(err.message, "the file changed since it was opened");
    PB_CHECK(pb_texture_tiff_handle_count(t) == 1);
    PB_CHECK(pb_texture_tiff_add_handle(t, &err) == PB_ERR_IO); /* and no later attempt */
    PB_CHECK_STR_CONTAINS(err.message, "no more are opened");
    PB_CHECK(wrong_texels(t, 0.0f, 0) == 0); /* still the file that was opened */
    pb_texture_close(t);
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
    if (t) {
        PB_CHECK(wrong_texels(t, 0.5f, 0) == 0);
        pb_texture_close(t);
    }
}

typedef struct reader_job {
    pb_texture *t;
    size_t wrong;
    uint32_t first;
} reader_job;

static void *reader(void *arg)
{
    reader_job *job = arg;
    for (int round = 0; round < 10; round++)
        job->wrong += wrong_texels(job->t, 0.0f, (job->first + (uint32_t)round) % LEVELS);
    return NULL;
}

PB_TEST(threads_read_through_a_growing_pool)
{
    char path[512];
    pb_texture *t = open_fixture("pool_threads.tif", 0.0f, path, sizeof path);
    if (t == NULL)
        return;
    enum { THREADS = 4 };
    reader_job jobs[THREADS];
    pthread_t th[THREADS];
    for (int i = 0; i < THREADS; i++) {
        jobs[i] = (reader_job){t, 0, (uint32_t)i};
        PB_CHECK(pthread_create(&th[i], NULL, reader, &jobs[i]) == 0);
    }
    for (int i = 0; i < THREADS; i++) {
        pthread_join(th[i], NULL);
        PB_CHECK(jobs[i].wrong == 0);
    }
    /* Whether the threads overlapped is up to the scheduler: only the cap. */
    size_t n = pb_texture_tiff_handle_count(t);
    PB_CHECK(n >= 1 && n <= PB_TIFF_MAX_HANDLES);
    pb_texture_close(t);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
