/* Tiles encoded apart (pb_texture_tile_encoder and
 * pb_texture_writer_write_level_encoded): for both formats, both layouts,
 * every data type each format stores and each compression, a file written
 * from tiles encoded one at a time, in an order other than the file's and
 * from buffers of another row stride, is byte for byte the file the plain
 * writer makes of the same texels (which test_texture checks against
 * OpenImageIO and analytic values), and reads back those texels.  A bad
 * value is refused naming its texel in the level's coordinates. */
#define _POSIX_C_SOURCE 200809L
#include "paintbake/texture.h"
#include "test_util.h"
#include "texture_files.h"

#include <stdbool.h>
#include <stdint.h>

#ifndef PB_TEXTURE_TEST_DIR
#define PB_TEXTURE_TEST_DIR "."
#endif

enum { TILE = 16, CHANNELS = 3, PAD = 5 };

static char *path_of(const char *name, pb_texture_format format)
{
    char *p = malloc(512);
    snprintf(p, 512, "%s/encode_%s.%s", PB_TEXTURE_TEST_DIR, name,
             format == PB_TEXTURE_EXR ? "exr" : "tx");
    return p;
}

static pb_texture_desc describe(const tf_layout *lc, pb_texture_format format, pb_texture_data data,
                                pb_texture_compression compression)
{
    static const char *const names[CHANNELS] = {"Ks.r", "Ks.g", "coverage"};
    pb_texture_desc d;
    memset(&d, 0, sizeof d);
    d.format = format;
    d.layout = lc->layout;
    d.data = data;
    d.compression = compression;
    d.channel_count = CHANNELS;
    d.channel_names = names;
    d.tile_width = d.tile_height = TILE;
    d.level_count = lc->count;
    d.flags = PB_TEXTURE_WRITE_NO_SYNC;
    if (lc->layout == PB_TEXTURE_LAYOUT_MIPMAP) {
        d.width = lc->sizes[0].width;
        d.height = lc->sizes[0].height;
    } else {
        d.image_sizes = lc->sizes;
    }
    return d;
}

static float *level_texels(const tf_layout *lc, size_t j)
{
    const pb_texture_size s = lc->sizes[j];
    const size_t n = (size_t)s.width * s.height * CHANNELS;
    float *p = malloc(n * sizeof(float));
    for (size_t i = 0; i < n; i++)
        p[i] = tf_value(1, i + 977 * j);
    return p;
}

/* The stored tiles of every level, [level][tile row-major]. */
typedef struct stored {
    const tf_layout *lc;
    unsigned char *bytes[TF_MAX_LEVELS][64];
    size_t size[TF_MAX_LEVELS][64];
    uint32_t crc[TF_MAX_LEVELS][64];
} stored;

static pb_result fetch(void *ctx, size_t level, uint32_t tx, uint32_t ty,
                       const unsigned char **bytes, size_t *size, uint32_t *crc, pb_error *err)
{
    (void)err;
    const stored *st = ctx;
    const uint32_t tiles_x = (st->lc->sizes[level].width + TILE - 1) / TILE;
    const size_t i = (size_t)ty * tiles_x + tx;
    *bytes = st->bytes[level][i];
    *size = st->size[level][i];
    *crc = st->crc[level][i];
    return PB_OK;
}

static bool last_exr_mip(const pb_texture_desc *d, size_t j)
{
    return d->format == PB_TEXTURE_EXR && d->layout == PB_TEXTURE_LAYOUT_MIPMAP &&
           j + 1 == d->level_count;
}

/* Encodes every tile, last one first, each copied alone into a buffer
 * with rows PAD texels longer than the tile's. */
static bool encode_all(const char *path, const pb_texture_desc *d, const tf_layout *lc, stored *st)
{
    pb_texture_tile_encoder *e = NULL;
    pb_error err;
    bool ok = pb_texture_tile_encoder_open(path, d, &e, &err) == PB_OK;
    const size_t row = (size_t)(TILE + PAD) * CHANNELS;
    float *tile = malloc(row * TILE * sizeof(float));
    for (size_t j = 0; ok && j < lc->count; j++) {
        if (last_exr_mip(d, j))
            continue;
        const pb_texture_size s = lc->sizes[j];
        float *p = level_texels(lc, j);
        const uint32_t tx_n = (s.width + TILE - 1) / TILE, ty_n = (s.height + TILE - 1) / TILE;
        for (size_t k = (size_t)tx_n * ty_n; ok && k-- > 0;) {
            const uint32_t tx = (uint32_t)(k % tx_n), ty = (uint32_t)(k / tx_n);
            for (size_t i = 0; i < row * TILE; i++)
                tile[i] = NAN; /* past the level's edge: never read */
            for (uint32_t y = 0; y < TILE && ty * TILE + y < s.height; y++)
                for (uint32_t x = 0; x < TILE && tx * TILE + x < s.width; x++)
                    memcpy(tile + y * row + (size_t)x * CHANNELS,
                           p + (((size_t)ty * TILE + y) * s.width + tx * TILE + x) * CHANNELS,
                           CHANNELS * sizeof(float));
            const unsigned char *bytes = NULL;
            size_t size = 0;
            ok = pb_texture_tile_encode(e, j, tx, ty, tile, row, &bytes, &size, &st->crc[j][k],
                                        &err) == PB_OK;
            if (ok) {
                st->bytes[j][k] = malloc(size ? size : 1);
                memcpy(st->bytes[j][k], bytes, size);
                st->size[j][k] = size;
            }
        }
        free(p);
    }
    if (!ok)
        fprintf(stderr, "  %s: %s (%s)\n", path, err.message, err.where);
    free(tile);
    pb_texture_tile_encoder_close(e);
    return ok;
}

static bool write_encoded(const char *path, const pb_texture_desc *d, const tf_layout *lc,
                          stored *st)
{
    pb_texture_writer *w = NULL;
    pb_error err;
    pb_result r = pb_texture_writer_open(path, d, &w, &err);
    for (size_t j = 0; r == PB_OK && j < lc->count; j++) {
        if (!last_exr_mip(d, j)) {
            r = pb_texture_writer_write_level_encoded(w, fetch, st, &err);
            continue;
        }
        float *p = level_texels(lc, j);
        r = pb_texture_writer_write_level(
            w, p, (size_t)lc->sizes[j].width * lc->sizes[j].height * CHANNELS, &err);
        free(p);
    }
    if (r == PB_OK)
        r = pb_texture_writer_finish(w, &err);
    if (r != PB_OK)
        fprintf(stderr, "  %s: %s (%s)\n", path, err.message, err.where);
    pb_texture_writer_close(w);
    return r == PB_OK;
}

/* Level 0 reads back the texels written, as the stored type holds them. */
static bool reads_back(const char *encoded, const char *whole)
{
    pb_texture *a = NULL, *b = NULL;
    bool same = pb_texture_open(encoded, NULL, &a, NULL) == PB_OK &&
                pb_texture_open(whole, NULL, &b, NULL) == PB_OK;
    const pb_texture_info *ia = same ? pb_texture_get_info(a) : NULL;
    for (size_t j = 0; same && j < ia->level_count; j++) {
        const size_t n = (size_t)ia->levels[j].width * ia->levels[j].height * CHANNELS;
        float *x = malloc(n * sizeof(float)), *y = malloc(n * sizeof(float));
        same = pb_texture_read_level(a, j, x, n, NULL) == PB_OK &&
               pb_texture_read_level(b, j, y, n, NULL) == PB_OK &&
               memcmp(x, y, n * sizeof(float)) == 0;
        free(x);
        free(y);
    }
    pb_texture_close(a);
    pb_texture_close(b);
    return same;
}

static void check_case(const char *name, const tf_layout *lc, pb_texture_format format,
                       pb_texture_data data, pb_texture_compression compression)
{
    const pb_texture_desc d = describe(lc, format, data, compression);
    char buf[160];
    snprintf(buf, sizeof buf, "%s_%d_%d_whole", name, (int)data, (int)compression);
    char *whole = path_of(buf, format);
    snprintf(buf, sizeof buf, "%s_%d_%d_encoded", name, (int)data, (int)compression);
    char *encoded = path_of(buf, format);
    const float *levels[TF_MAX_LEVELS];
    for (size_t j = 0; j < lc->count; j++)
        levels[j] = level_texels(lc, j);
    PB_CHECK(pb_texture_write(whole, &d, levels, NULL) == PB_OK);
    for (size_t j = 0; j < lc->count; j++)
        free((void *)levels[j]);
    stored *st = calloc(1, sizeof *st);
    st->lc = lc;
    PB_CHECK(encode_all(encoded, &d, lc, st));
    PB_CHECK(write_encoded(encoded, &d, lc, st));
    PB_CHECK(tf_same_bytes(encoded, whole));
    PB_CHECK(reads_back(encoded, whole));
    for (size_t j = 0; j < TF_MAX_LEVELS; j++)
        for (size_t i = 0; i < 64; i++)
            free(st->bytes[j][i]);
    free(st);
    free(whole);
    free(encoded);
}

PB_TEST(tiff_mipmap)
{
    tf_each_tiff_case("tiff_mip", &TF_MIPMAP, check_case);
}

PB_TEST(tiff_subimages)
{
    tf_each_tiff_case("tiff_sub", &TF_SUBIMAGES, check_case);
}

PB_TEST(exr_mipmap)
{
    tf_each_exr_case("exr_mip", &TF_MIPMAP, check_case);
}

PB_TEST(exr_subimages)
{
    tf_each_exr_case("exr_sub", &TF_SUBIMAGES, check_case);
}

/* A value a half cannot hold is refused naming its texel in the level
 * (tile (2, 1) of level 1, texel (3, 4) of the tile: (35, 20)). */
PB_TEST(bad_value_named)
{
    const pb_texture_desc d =
        describe(&TF_MIPMAP, PB_TEXTURE_TIFF, PB_TEXTURE_HALF, PB_TEXTURE_COMPRESSION_ZIP);
    pb_texture_tile_encoder *e = NULL;
    pb_error err;
    PB_CHECK(pb_texture_tile_encoder_open("bad.tx", &d, &e, &err) == PB_OK);
    float tile[TILE * TILE * CHANNELS];
    for (size_t i = 0; i < TILE * TILE * CHANNELS; i++)
        tile[i] = 0.5f;
    tile[(4 * TILE + 3) * CHANNELS + 1] = 1e6f;
    const unsigned char *bytes = NULL;
    size_t size = 0;
    uint32_t crc = 0;
    PB_CHECK(pb_texture_tile_encode(e, 1, 2, 1, tile, TILE * CHANNELS, &bytes, &size, &crc, &err) ==
             PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.message, "channel Ks.g at texel (35, 20)");
    PB_CHECK_STR_CONTAINS(err.where, "level 1");
    PB_CHECK(pb_texture_tile_encode(e, 4, 0, 0, tile, TILE * CHANNELS, &bytes, &size, &crc, &err) ==
             PB_ERR_INVALID_ARGUMENT);
    pb_texture_tile_encoder_close(e);
}

/* The last level of an OpenEXR mipmap, which the coarser levels are
 * filtered from, is not taken as encoded tiles. */
PB_TEST(exr_last_level_refused)
{
    const pb_texture_desc d =
        describe(&TF_MIPMAP, PB_TEXTURE_EXR, PB_TEXTURE_HALF, PB_TEXTURE_COMPRESSION_ZIP);
    char *path = path_of("refused", PB_TEXTURE_EXR);
    stored *st = calloc(1, sizeof *st);
    st->lc = &TF_MIPMAP;
    PB_CHECK(encode_all(path, &d, &TF_MIPMAP, st));
    pb_texture_writer *w = NULL;
    pb_error err;
    PB_CHECK(pb_texture_writer_open(path, &d, &w, &err) == PB_OK);
    for (size_t j = 0; j + 1 < TF_MIPMAP.count; j++)
        PB_CHECK(pb_texture_writer_write_level_encoded(w, fetch, st, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_write_level_encoded(w, fetch, st, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK_STR_CONTAINS(err.message, "filtered");
    pb_texture_writer_close(w);
    for (size_t j = 0; j < TF_MAX_LEVELS; j++)
        for (size_t i = 0; i < 64; i++)
            free(st->bytes[j][i]);
    free(st);
    free(path);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
