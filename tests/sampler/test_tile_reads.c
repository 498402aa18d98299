/* The tile reads a cache miss makes (src/texture/texture_tiff_read.c: a
 * deflate tile's stored bytes read with one pread at the offset found in a
 * table of every level's tile offsets made at the open, with no directory
 * switch), against libtiff's TIFFReadEncodedTile on the same file, the
 * reference: tiles asked for in an order that changes level on every read,
 * in the file's type and as floats, edge tiles included; a damaged tile is
 * refused by name and its neighbours still read. */
#include "scene_fixture.h" /* first: it sets _POSIX_C_SOURCE */

#include "paintbake/texture.h"
#include "test_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>

enum { SIDE = 100, TILE = 16, LEVELS = 4, CHANNELS = 4 };

/* Noise with smooth stretches (deflate finds matches, the predictor's
 * differences wrap around); in [0, 1]. */
static float value(uint32_t l, uint32_t x, uint32_t y, uint32_t c)
{
    const uint32_t h = (x * 73856093u) ^ (y * 19349663u) ^ (c * 83492791u) ^ (l * 2654435761u);
    return (x / 8 + y / 8 + c) % 3 == 0 ? 0.5f : (float)(h % 1000u) / 1000.0f;
}

static int write_file(const char *path)
{
    float *levels[LEVELS];
    int ok = 1;
    for (uint32_t l = 0; l < LEVELS; l++) {
        const pb_texture_size s = pb_texture_level_size(SIDE, SIDE, l);
        levels[l] = malloc((size_t)s.width * s.height * CHANNELS * sizeof(float));
        ok = ok && levels[l];
        for (uint32_t y = 0; levels[l] && y < s.height; y++)
            for (uint32_t x = 0; x < s.width; x++)
                for (uint32_t c = 0; c < CHANNELS; c++)
                    levels[l][((size_t)y * s.width + x) * CHANNELS + c] = value(l, x, y, c);
    }
    pb_texture_desc d;
    memset(&d, 0, sizeof d);
    d.format = PB_TEXTURE_TIFF;
    d.layout = PB_TEXTURE_LAYOUT_MIPMAP;
    d.data = PB_TEXTURE_HALF;
    d.compression = PB_TEXTURE_COMPRESSION_ZIP;
    d.channel_count = CHANNELS;
    d.width = d.height = SIDE;
    d.level_count = LEVELS;
    d.tile_width = d.tile_height = TILE;
    d.flags = PB_TEXTURE_WRITE_NO_SYNC;
    pb_error err;
    const pb_result r =
        ok ? pb_texture_write(path, &d, (const float *const *)levels, &err) : PB_ERR_NO_MEMORY;
    if (r != PB_OK && ok)
        fprintf(stderr, "write %s: %s\n", path, err.message);
    for (uint32_t l = 0; l < LEVELS; l++)
        free(levels[l]);
    return r == PB_OK;
}

/* The (level, tile) reads, level changing on every one: for each tile
 * index, every level that has it, finest and coarsest in turn. */
typedef struct tile_ref {
    uint32_t level, tx, ty;
} tile_ref;

static size_t interleaved(tile_ref *refs, size_t cap)
{
    size_t n = 0;
    for (uint32_t i = 0; i < 64; i++)
        for (uint32_t k = 0; k < LEVELS; k++) {
            const uint32_t l = k % 2 ? LEVELS - 1 - k / 2 : k / 2;
            const pb_texture_size s = pb_texture_level_size(SIDE, SIDE, l);
            const uint32_t tiles_x = (s.width + TILE - 1) / TILE;
            const uint32_t tiles_y = (s.height + TILE - 1) / TILE;
            if (i < tiles_x * tiles_y && n < cap)
                refs[n++] = (tile_ref){l, i % tiles_x, i / tiles_x};
        }
    return n;
}

/* libtiff's tile `r`, the texels outside the level's image set to 0 (the
 * reader's contract for edge tiles). */
static int libtiff_tile(TIFF *tif, tile_ref r, uint16_t *out)
{
    const size_t bytes = (size_t)TILE * TILE * CHANNELS * sizeof(uint16_t);
    if (!TIFFSetDirectory(tif, (tdir_t)r.level))
        return 0;
    const uint32_t index = TIFFComputeTile(tif, r.tx * TILE, r.ty * TILE, 0, 0);
    if (TIFFReadEncodedTile(tif, index, out, (tmsize_t)bytes) != (tmsize_t)bytes)
        return 0;
    const pb_texture_size s = pb_texture_level_size(SIDE, SIDE, r.level);
    for (uint32_t y = 0; y < TILE; y++)
        for (uint32_t x = 0; x < TILE; x++)
            if (r.tx * TILE + x >= s.width || r.ty * TILE + y >= s.height)
                memset(out + ((size_t)y * TILE + x) * CHANNELS, 0, CHANNELS * sizeof(uint16_t));
    return 1;
}

/* IEEE 754 binary16 (finite: the file's values are in [0, 1]). */
static float half_bits(uint16_t h)
{
    const int exponent = (h >> 10) & 31, mantissa = h & 1023;
    const float v = exponent == 0 ? ldexpf((float)mantissa, -24)
                                  : ldexpf((float)(mantissa | 1024), exponent - 25);
    return h & 0x8000 ? -v : v;
}

PB_TEST(levels_in_turn_match_libtiff)
{
    char path[512];
    pt_path(path, sizeof path, pt_temp_dir(), "levels_in_turn.tx");
    PB_CHECK(write_file(path));
    pb_texture *tex = NULL;
    pb_error err;
    PB_CHECK(pb_texture_open(path, NULL, &tex, &err) == PB_OK);
    TIFF *tif = TIFFOpen(path, "r");
    PB_CHECK(tif != NULL);
    if (!tex || !tif) {
        pb_texture_close(tex);
        return;
    }
    tile_ref refs[64 * LEVELS];
    const size_t n = interleaved(refs, sizeof refs / sizeof refs[0]);
    PB_CHECK(n == 49 + 16 + 4 + 1); /* levels of 100, 50, 25, 12 texels a side */
    enum { VALUES = TILE * TILE * CHANNELS };
    uint16_t ours[VALUES], theirs[VALUES];
    float as_float[VALUES];
    size_t same = 0, floats_same = 0;
    for (size_t i = 0; i < n; i++) {
        memset(ours, 0xa5, sizeof ours);
        const pb_result r = pb_texture_read_tile_native(tex, refs[i].level, refs[i].tx, refs[i].ty,
                                                        ours, sizeof ours, &err);
        const pb_result rf = pb_texture_read_tile(tex, refs[i].level, refs[i].tx, refs[i].ty,
                                                  as_float, VALUES, &err);
        if (r != PB_OK || rf != PB_OK || !libtiff_tile(tif, refs[i], theirs))
            continue;
        same += memcmp(ours, theirs, sizeof ours) == 0;
        /* as floats: the binary16 values exactly, whose bits libtiff gave */
        size_t k = 0;
        while (k < VALUES && as_float[k] == half_bits(theirs[k]))
            k++;
        floats_same += k == VALUES;
    }
    PB_CHECK(same == n && floats_same == n);
    TIFFClose(tif);
    pb_texture_close(tex);
}

PB_TEST(damaged_tile_refused_by_name)
{
    char path[512];
    pt_path(path, sizeof path, pt_temp_dir(), "damaged_tile.tx");
    PB_CHECK(write_file(path));
    /* one byte in the middle of level 1's tile (2, 1) */
    TIFF *tif = TIFFOpen(path, "r");
    PB_CHECK(tif != NULL && TIFFSetDirectory(tif, 1));
    if (!tif)
        return;
    const uint32_t index = TIFFComputeTile(tif, 2 * TILE, 1 * TILE, 0, 0);
    const uint64_t at = TIFFGetStrileOffset(tif, index) + TIFFGetStrileByteCount(tif, index) / 2;
    TIFFClose(tif);
    FILE *f = fopen(path, "r+b");
    PB_CHECK(f != NULL);
    if (!f)
        return;
    int byte = -1;
    if (fseek(f, (long)at, SEEK_SET) == 0)
        byte = fgetc(f);
    PB_CHECK(byte >= 0 && fseek(f, (long)at, SEEK_SET) == 0 && fputc(byte ^ 0x5a, f) != EOF);
    fclose(f);
    pb_texture *tex = NULL;
    pb_error err;
    PB_CHECK(pb_texture_open(path, NULL, &tex, &err) == PB_OK);
    if (!tex)
        return;
    uint16_t tile[TILE * TILE * CHANNELS];
    PB_CHECK(pb_texture_read_tile_native(tex, 1, 2, 1, tile, sizeof tile, &err) == PB_ERR_CORRUPT);
    char buf[2048];
    PB_CHECK_STR_CONTAINS(pb_error_format(&err, buf, sizeof buf), "damaged_tile.tx");
    PB_CHECK_STR_CONTAINS(pb_error_format(&err, buf, sizeof buf), "tile (2, 1), level 1");
    /* the same tile again, then its neighbours on other levels */
    PB_CHECK(pb_texture_read_tile_native(tex, 1, 2, 1, tile, sizeof tile, &err) == PB_ERR_CORRUPT);
    PB_CHECK(pb_texture_read_tile_native(tex, 0, 2, 1, tile, sizeof tile, &err) == PB_OK);
    PB_CHECK(pb_texture_read_tile_native(tex, 1, 1, 1, tile, sizeof tile, &err) == PB_OK);
    PB_CHECK(pb_texture_read_tile_native(tex, 2, 0, 0, tile, sizeof tile, &err) == PB_OK);
    pb_texture_close(tex);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
