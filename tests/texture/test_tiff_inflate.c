/* The TIFF reader's own deflate decoder (src/texture/texture_tiff_inflate.c,
 * compiled into this program with the rest of the texture stage) against
 * libtiff's TIFFReadEncodedTile, the reference: every tile of every level
 * of files of each data type, 1 to 5 channels (the predictors' strides),
 * tile sizes 16 and 64, zip levels 1 and 9, decodes to the same bytes; an
 * uncompressed file is left to libtiff; a damaged tile is CORRUPT. */
#define _POSIX_C_SOURCE 200809L
#include "texture/texture_tiff_inflate.h"
#include "paintbake/texture.h"
#include "test_util.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { SIDE = 80, LEVELS = 3 };

/* Noisy, so that the predictors' differences wrap around, with smooth
 * stretches, so that deflate finds matches; in [0, 1] for the integer
 * types. */
static float value(uint32_t l, uint32_t x, uint32_t y, uint32_t c)
{
    const uint32_t h = (x * 73856093u) ^ (y * 19349663u) ^ (c * 83492791u) ^ (l * 2654435761u);
    const float noise = (float)(h % 1000u) / 1000.0f;
    return (x / 8 + y / 8 + c) % 3 == 0 ? 0.5f : noise;
}

static int write_file(const char *path, pb_texture_data data, uint32_t channels, uint32_t tile,
                      pb_texture_compression compression, int zip_level)
{
    float *levels[LEVELS];
    for (uint32_t l = 0; l < LEVELS; l++) {
        pb_texture_size s = pb_texture_level_size(SIDE, SIDE, l);
        levels[l] = malloc((size_t)s.width * s.height * channels * sizeof(float));
        for (uint32_t y = 0; levels[l] && y < s.height; y++)
            for (uint32_t x = 0; x < s.width; x++)
                for (uint32_t c = 0; c < channels; c++)
                    levels[l][((size_t)y * s.width + x) * channels + c] = value(l, x, y, c);
    }
    pb_texture_desc d = {0};
    d.format = PB_TEXTURE_TIFF;
    d.data = data;
    d.compression = compression;
    d.zip_level = zip_level;
    d.channel_count = channels;
    d.width = d.height = SIDE;
    d.level_count = LEVELS;
    d.tile_width = d.tile_height = tile;
    pb_error err;
    pb_result r = pb_texture_write(path, &d, (const float *const *)levels, &err);
    if (r != PB_OK)
        fprintf(stderr, "write %s: %s\n", path, err.message);
    for (uint32_t l = 0; l < LEVELS; l++)
        free(levels[l]);
    return r == PB_OK;
}

/* Tiles of `path` whose bytes differ from libtiff's (or that answer
 * `expect` otherwise); -1 when the file cannot be read. */
static long mismatches(const char *path, pb_tiff_inflate_status expect)
{
    TIFF *tif = TIFFOpen(path, "r");
    if (!tif)
        return -1;
    pb_tiff_inflater inf;
    memset(&inf, 0, sizeof inf);
    long bad = 0;
    do {
        const size_t bytes = (size_t)TIFFTileSize(tif);
        unsigned char *ours = malloc(bytes), *theirs = malloc(bytes);
        for (uint32_t t = 0; ours && theirs && t < TIFFNumberOfTiles(tif); t++) {
            const char *why = NULL;
            memset(ours, 0xa5, bytes);
            const pb_tiff_inflate_status st = pb_tiff_inflate_tile(tif, &inf, t, ours, bytes, &why);
            if (st != expect) {
                bad++;
                continue;
            }
            if (st == PB_TIFF_INFLATE_OK &&
                (TIFFReadEncodedTile(tif, t, theirs, (tmsize_t)bytes) != (tmsize_t)bytes ||
                 memcmp(ours, theirs, bytes) != 0))
                bad++;
        }
        free(ours);
        free(theirs);
    } while (TIFFReadDirectory(tif));
    pb_tiff_inflater_free(&inf);
    TIFFClose(tif);
    return bad;
}

static void matches_libtiff(pb_texture_data data, const char *name)
{
    static const uint32_t tiles[] = {16, 64};
    static const int zip_levels[] = {1, 9};
    for (uint32_t channels = 1; channels <= 5; channels++)
        for (size_t ti = 0; ti < 2; ti++)
            for (size_t zi = 0; zi < 2; zi++) {
                char path[512];
                snprintf(path, sizeof path, "%s/inflate_%s_%u_%u_%d.tx", PB_TEXTURE_TEST_DIR, name,
                         (unsigned)channels, (unsigned)tiles[ti], zip_levels[zi]);
                PB_CHECK(write_file(path, data, channels, tiles[ti], PB_TEXTURE_COMPRESSION_ZIP,
                                    zip_levels[zi]));
                const long bad = mismatches(path, PB_TIFF_INFLATE_OK);
                if (bad != 0)
                    fprintf(stderr, "%s: %ld tiles differ from libtiff's\n", path, bad);
                PB_CHECK(bad == 0);
            }
}

PB_TEST(inflate_matches_libtiff_half)
{
    matches_libtiff(PB_TEXTURE_HALF, "half");
}
PB_TEST(inflate_matches_libtiff_float)
{
    matches_libtiff(PB_TEXTURE_FLOAT, "float");
}
PB_TEST(inflate_matches_libtiff_uint8)
{
    matches_libtiff(PB_TEXTURE_UINT8, "uint8");
}
PB_TEST(inflate_matches_libtiff_uint16)
{
    matches_libtiff(PB_TEXTURE_UINT16, "uint16");
}

/* An uncompressed file is libtiff's to read. */
PB_TEST(inflate_leaves_uncompressed_to_libtiff)
{
    char path[512];
    snprintf(path, sizeof path, "%s/inflate_none.tx", PB_TEXTURE_TEST_DIR);
    PB_CHECK(write_file(path, PB_TEXTURE_HALF, 4, 16, PB_TEXTURE_COMPRESSION_NONE, 0));
    PB_CHECK(mismatches(path, PB_TIFF_INFLATE_NOT_MINE) == 0);
}

/* A tile whose deflate data is overwritten after its zlib header (0xff: an
 * invalid block type) is CORRUPT, with a reason. */
PB_TEST(inflate_damaged_tile_is_corrupt)
{
    char path[512];
    snprintf(path, sizeof path, "%s/inflate_damaged.tx", PB_TEXTURE_TEST_DIR);
    PB_CHECK(write_file(path, PB_TEXTURE_HALF, 4, 16, PB_TEXTURE_COMPRESSION_ZIP, 6));
    TIFF *tif = TIFFOpen(path, "r");
    PB_CHECK(tif != NULL);
    if (!tif)
        return;
    uint64_t *offsets = NULL, *counts = NULL;
    PB_CHECK(TIFFGetField(tif, TIFFTAG_TILEOFFSETS, &offsets) == 1);
    PB_CHECK(TIFFGetField(tif, TIFFTAG_TILEBYTECOUNTS, &counts) == 1);
    const uint64_t offset = offsets ? offsets[0] : 0, count = counts ? counts[0] : 0;
    TIFFClose(tif);
    FILE *f = fopen(path, "r+b");
    PB_CHECK(f != NULL && count > 8);
    if (!f)
        return;
    unsigned char junk[4096];
    memset(junk, 0xff, sizeof junk);
    PB_CHECK(fseek(f, (long)offset + 2, SEEK_SET) == 0);
    PB_CHECK(fwrite(junk, 1, (size_t)count - 2, f) == (size_t)count - 2);
    fclose(f);
    tif = TIFFOpen(path, "r");
    PB_CHECK(tif != NULL);
    if (!tif)
        return;
    pb_tiff_inflater inf;
    memset(&inf, 0, sizeof inf);
    const size_t bytes = (size_t)TIFFTileSize(tif);
    unsigned char *out = malloc(bytes);
    const char *why = NULL;
    PB_CHECK(out &&
             pb_tiff_inflate_tile(tif, &inf, 0, out, bytes, &why) == PB_TIFF_INFLATE_CORRUPT);
    PB_CHECK(why != NULL);
    PB_CHECK(out && pb_tiff_inflate_tile(tif, &inf, 1, out, bytes, &why) == PB_TIFF_INFLATE_OK);
    free(out);
    pb_tiff_inflater_free(&inf);
    TIFFClose(tif);
}

/* The checksum function is zlib's CRC-32 (the files' tile_crc32 values). */
PB_TEST(tile_crc32_is_zlibs)
{
    PB_CHECK(pb_tiff_tile_crc32("123456789", 9) == 0xcbf43926u); /* the CRC-32 check value */
    PB_CHECK(pb_tiff_tile_crc32("", 0) == 0u);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
