/* Texture files (src/texture): round trips for every format x data type x
 * channel count, metadata, subimages, the two OpenEXRCore 3.1.5 writer bug
 * work-arounds, atomic writing, corrupt and foreign files, concurrent tile
 * reads, and OpenImageIO's iinfo agreeing on the mip levels.
 *
 * Expected values come from references written here, not from the code
 * under test: half rounding by frexp/ldexp arithmetic (round to nearest
 * even through rint), integer quantisation by lround, and box-filtered
 * levels by plain 2x2 averages. */
#define _POSIX_C_SOURCE 200809L
#include "paintbake/texture.h"
#include "test_util.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdint.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <unistd.h>

#ifndef PB_TEXTURE_TEST_DIR
#define PB_TEXTURE_TEST_DIR "."
#endif

/* ---- references ---- */

static float ref_half(float v)
{
    if (v == 0.0f)
        return v;
    double a = fabs((double)v), ulp;
    int e;
    frexp(a, &e); /* a in [2^(e-1), 2^e) */
    if (e - 1 >= -14)
        ulp = ldexp(1.0, e - 11);
    else
        ulp = ldexp(1.0, -24);
    double r = rint(a / ulp) * ulp;
    return (float)(v < 0 ? -r : r);
}

static float ref_value(float v, pb_texture_data data)
{
    switch (data) {
    case PB_TEXTURE_HALF:
        return ref_half(v);
    case PB_TEXTURE_FLOAT:
        return v;
    case PB_TEXTURE_UINT8: {
        double c = v < 0 ? 0 : v > 1 ? 1 : v;
        return (float)(lround(c * 255.0) / 255.0);
    }
    case PB_TEXTURE_UINT16: {
        double c = v < 0 ? 0 : v > 1 ? 1 : v;
        return (float)(lround(c * 65535.0) / 65535.0);
    }
    }
    return NAN;
}

/* Deterministic values; integers get a few out-of-range values to test
 * clamping, floats a wide range and a subnormal half. */
static float *make_level(uint32_t w, uint32_t h, uint32_t nc, uint32_t seed, pb_texture_data data)
{
    size_t n = (size_t)w * h * nc;
    float *p = malloc(n * sizeof(float) + 1);
    uint32_t x = seed * 2654435761u + 12345u;
    for (size_t i = 0; i < n; i++) {
        x = x * 1664525u + 1013904223u;
        double u = (x >> 8) / 16777216.0;
        if (data == PB_TEXTURE_UINT8 || data == PB_TEXTURE_UINT16)
            p[i] = (float)(u * 1.2 - 0.1);
        else
            p[i] = (float)((u - 0.3) * 10.0);
    }
    if (n > 3 && (data == PB_TEXTURE_HALF || data == PB_TEXTURE_FLOAT)) {
        p[1] = 3.0e-6f; /* a half subnormal */
        p[2] = -65504.0f;
        p[3] = 1.0f / 3.0f;
    }
    return p;
}

/* Each case works in its own directory (ctest runs cases in parallel, and
 * the atomicity checks look for stray temporary files). */
static char case_dir[512] = PB_TEXTURE_TEST_DIR;

static void test_path(char *out, size_t size, const char *name)
{
    int n = snprintf(out, size, "%s/%s", case_dir, name);
    if (n < 0 || (size_t)n >= size)
        abort();
}

static const char *fmt_ext(pb_texture_format f)
{
    return f == PB_TEXTURE_TIFF ? "tx" : "exr";
}

static void print_error(const pb_error *err)
{
    char buf[2048];
    fprintf(stderr, "  error: %s\n", pb_error_format(err, buf, sizeof buf));
}

/* No temporary files left in the test directory. */
static int stray_temp_files(void)
{
    DIR *d = opendir(case_dir);
    int n = 0;
    if (d == NULL)
        return -1;
    struct dirent *e;
    while ((e = readdir(d)) != NULL)
        if (strstr(e->d_name, ".pbtmp-") || strncmp(e->d_name, "tmp.", 4) == 0) {
            fprintf(stderr, "  stray file %s\n", e->d_name);
            n++;
        }
    closedir(d);
    return n;
}

/* Reads every level and compares with the reference values. */
static void check_levels(const char *path, float *const *levels, size_t supplied, uint32_t w,
                         uint32_t h, uint32_t nc, pb_texture_data data)
{
    pb_error err;
    pb_texture *t = NULL;
    pb_result r = pb_texture_open(path, NULL, &t, &err);
    PB_CHECK(r == PB_OK);
    if (r != PB_OK) {
        print_error(&err);
        return;
    }
    const pb_texture_info *in = pb_texture_get_info(t);
    PB_CHECK(in->channel_count == nc);
    PB_CHECK(in->data == data);
    PB_CHECK(in->version == PB_TEXTURE_FORMAT_VERSION);
    PB_CHECK(in->supplied_level_count == supplied);
    PB_CHECK(in->layout == PB_TEXTURE_LAYOUT_MIPMAP);
    for (size_t j = 0; j < supplied && j < in->level_count; j++) {
        pb_texture_size s = pb_texture_level_size(w, h, j);
        PB_CHECK(in->levels[j].width == s.width && in->levels[j].height == s.height);
        size_t n = (size_t)s.width * s.height * nc;
        float *got = malloc(n * sizeof(float));
        r = pb_texture_read_level(t, j, got, n, &err);
        PB_CHECK(r == PB_OK);
        if (r != PB_OK)
            print_error(&err);
        size_t bad = 0;
        for (size_t i = 0; r == PB_OK && i < n; i++) {
            float want = ref_value(levels[j][i], data);
            if (got[i] != want && bad++ < 3)
                fprintf(stderr, "  level %zu value %zu: got %.9g want %.9g (input %.9g)\n", j, i,
                        (double)got[i], (double)want, (double)levels[j][i]);
        }
        PB_CHECK(bad == 0);
        free(got);
    }
    pb_texture_close(t);
}

/* binary16 -> float, written from the IEEE layout (not the library's). */
static float test_half_value(uint16_t h)
{
    const int e = (h >> 10) & 31, m = h & 1023;
    float v = e == 0    ? ldexpf((float)m, -24)
              : e == 31 ? (m ? NAN : INFINITY)
                        : ldexpf((float)(m | 1024), e - 25);
    return (h & 0x8000) ? -v : v;
}

/* Every tile read in the file's type (pb_texture_read_tile_native) is,
 * once converted here, the float read bit for bit, edge padding included;
 * a buffer one byte short is refused. */
static void check_native_tiles(const char *path, pb_texture_data data)
{
    pb_texture *t = NULL;
    pb_error err;
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
    if (t == NULL)
        return;
    const pb_texture_info *in = pb_texture_get_info(t);
    const size_t values = (size_t)in->tile_width * in->tile_height * in->channel_count;
    const size_t elem = data == PB_TEXTURE_FLOAT ? 4 : data == PB_TEXTURE_UINT8 ? 1 : 2;
    const size_t bytes = values * elem;
    unsigned char *raw = malloc(bytes);
    float *want = malloc(values * sizeof(float)), *got = malloc(values * sizeof(float));
    size_t bad = 0;
    for (size_t j = 0; j < in->level_count; j++)
        for (uint32_t ty = 0; ty < in->levels[j].tiles_y; ty++)
            for (uint32_t tx = 0; tx < in->levels[j].tiles_x; tx++) {
                PB_CHECK(pb_texture_read_tile(t, j, tx, ty, want, values, &err) == PB_OK);
                PB_CHECK(pb_texture_read_tile_native(t, j, tx, ty, raw, bytes, &err) == PB_OK);
                for (size_t i = 0; i < values; i++) {
                    uint16_t u16;
                    switch (data) {
                    case PB_TEXTURE_FLOAT:
                        memcpy(&got[i], raw + 4 * i, 4);
                        break;
                    case PB_TEXTURE_HALF:
                        memcpy(&u16, raw + 2 * i, 2);
                        got[i] = test_half_value(u16);
                        break;
                    case PB_TEXTURE_UINT16:
                        memcpy(&u16, raw + 2 * i, 2);
                        got[i] = (float)(u16 / 65535.0);
                        break;
                    case PB_TEXTURE_UINT8:
                        got[i] = (float)(raw[i] / 255.0);
                        break;
                    }
                }
                bad += memcmp(want, got, values * sizeof(float)) != 0;
            }
    PB_CHECK(bad == 0);
    PB_CHECK(pb_texture_read_tile_native(t, 0, 0, 0, raw, bytes - 1, &err) ==
             PB_ERR_INVALID_ARGUMENT);
    PB_CHECK_STR_CONTAINS(err.message, "needed");
    free(raw);
    free(want);
    free(got);
    pb_texture_close(t);
}

static void roundtrip(pb_texture_format format, pb_texture_data data)
{
    static const char *const names4[4] = {"Cs.r", "Cs.g", "Cs.b", "cov"};
    const uint32_t w = 37, h = 21;
    for (uint32_t nc = 1; nc <= 4; nc++) {
        size_t full = pb_texture_full_level_count(w, h);
        size_t supplied = format == PB_TEXTURE_EXR ? full : 4;
        float *levels[8];
        for (size_t j = 0; j < supplied; j++) {
            pb_texture_size s = pb_texture_level_size(w, h, j);
            levels[j] = make_level(s.width, s.height, nc, (uint32_t)(nc * 10 + j), data);
        }
        pb_texture_desc d = {0};
        d.format = format;
        d.data = data;
        d.channel_count = nc;
        d.channel_names = nc == 4 ? names4 : NULL;
        d.tile_width = 16;
        d.tile_height = 16;
        d.width = w;
        d.height = h;
        d.level_count = supplied;
        char path[512], name[64];
        snprintf(name, sizeof name, "rt_%d_%d_%u.%s", (int)format, (int)data, nc, fmt_ext(format));
        test_path(path, sizeof path, name);
        pb_error err;
        pb_result r = pb_texture_write(path, &d, (const float *const *)levels, &err);
        PB_CHECK(r == PB_OK);
        if (r != PB_OK)
            print_error(&err);
        else
            check_levels(path, levels, supplied, w, h, nc, data);
        if (r == PB_OK)
            check_native_tiles(path, data);
        if (nc == 4 && r == PB_OK) { /* names come back in the writer's order */
            pb_texture *t = NULL;
            if (pb_texture_open(path, NULL, &t, &err) == PB_OK) {
                const pb_texture_info *in = pb_texture_get_info(t);
                for (int c = 0; c < 4; c++)
                    PB_CHECK(strcmp(in->channel_names[c], names4[c]) == 0);
                /* an edge tile: valid texels set, the rest zero */
                float tile[16 * 16 * 4];
                PB_CHECK(pb_texture_read_tile(t, 0, 2, 1, tile, 16 * 16 * 4, &err) == PB_OK);
                PB_CHECK(tile[0] == ref_value(levels[0][(16 * w + 32) * 4], data));
                PB_CHECK(tile[(4 * 16 + 4) * 4 + 3] ==
                         ref_value(levels[0][(20 * w + 36) * 4 + 3], data));
                PB_CHECK(tile[(4 * 16 + 5) * 4] == 0.0f); /* column 37 */
                PB_CHECK(tile[(5 * 16) * 4] == 0.0f);     /* row 21 */
                pb_texture_close(t);
            }
        }
        for (size_t j = 0; j < supplied; j++)
            free(levels[j]);
    }
    PB_CHECK(stray_temp_files() == 0);
}

PB_TEST(roundtrip_tiff_half)
{
    roundtrip(PB_TEXTURE_TIFF, PB_TEXTURE_HALF);
}
PB_TEST(roundtrip_tiff_float)
{
    roundtrip(PB_TEXTURE_TIFF, PB_TEXTURE_FLOAT);
}
PB_TEST(roundtrip_tiff_uint8)
{
    roundtrip(PB_TEXTURE_TIFF, PB_TEXTURE_UINT8);
}
PB_TEST(roundtrip_tiff_uint16)
{
    roundtrip(PB_TEXTURE_TIFF, PB_TEXTURE_UINT16);
}
PB_TEST(roundtrip_exr_half)
{
    roundtrip(PB_TEXTURE_EXR, PB_TEXTURE_HALF);
}
PB_TEST(roundtrip_exr_float)
{
    roundtrip(PB_TEXTURE_EXR, PB_TEXTURE_FLOAT);
}

PB_TEST(half_reference_agrees)
{
    /* The reference itself, on values whose half is known. */
    PB_CHECK(ref_half(1.0f) == 1.0f);
    PB_CHECK(ref_half(65504.0f) == 65504.0f);
    PB_CHECK(ref_half(1.0f + 1.0f / 2048.0f) == 1.0f);                  /* tie -> even */
    PB_CHECK(ref_half(1.0f + 3.0f / 2048.0f) == 1.0f + 2.0f / 1024.0f); /* tie -> even */
    PB_CHECK(ref_half(5.9604645e-8f) == 5.9604645e-8f);                 /* smallest subnormal */
    PB_CHECK(ref_half(2.0e-8f) == 0.0f);
}

PB_TEST(exr_uint_refused)
{
    pb_texture_desc d = {0};
    d.format = PB_TEXTURE_EXR;
    d.data = PB_TEXTURE_UINT8;
    d.channel_count = 3;
    d.width = d.height = 8;
    d.level_count = 1;
    char path[512];
    test_path(path, sizeof path, "refused.exr");
    pb_texture_writer *w = NULL;
    pb_error err;
    PB_CHECK(pb_texture_writer_open(path, &d, &w, &err) == PB_ERR_UNSUPPORTED);
    PB_CHECK_STR_CONTAINS(err.message, "OpenEXR has no uint8");
    PB_CHECK(w == NULL);
    PB_CHECK(access(path, F_OK) != 0);
    PB_CHECK(stray_temp_files() == 0);
}

/* OpenEXR mipmaps go to 1x1: levels not supplied are 2x2 box averages. */
PB_TEST(exr_generated_levels)
{
    const uint32_t w = 40, h = 24, nc = 2;
    float *l0 = make_level(w, h, nc, 1, PB_TEXTURE_FLOAT);
    float *l1 = make_level(20, 12, nc, 2, PB_TEXTURE_FLOAT);
    const float *levels[2] = {l0, l1};
    pb_texture_desc d = {0};
    d.format = PB_TEXTURE_EXR;
    d.data = PB_TEXTURE_FLOAT;
    d.channel_count = nc;
    d.width = w;
    d.height = h;
    d.level_count = 2;
    d.tile_width = d.tile_height = 16;
    char path[512];
    test_path(path, sizeof path, "generated.exr");
    pb_error err;
    PB_CHECK(pb_texture_write(path, &d, levels, &err) == PB_OK);
    pb_texture *t = NULL;
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
    if (t == NULL)
        return;
    const pb_texture_info *in = pb_texture_get_info(t);
    PB_CHECK(in->level_count == 6); /* 40x24 20x12 10x6 5x3 2x1 1x1 */
    PB_CHECK(in->supplied_level_count == 2);
    PB_CHECK(in->levels[5].width == 1 && in->levels[5].height == 1);
    PB_CHECK(in->levels[4].width == 2 && in->levels[4].height == 1);
    float got2[10 * 6 * 2], got3[5 * 3 * 2];
    PB_CHECK(pb_texture_read_level(t, 2, got2, 10 * 6 * 2, &err) == PB_OK);
    PB_CHECK(pb_texture_read_level(t, 3, got3, 5 * 3 * 2, &err) == PB_OK);
    size_t bad = 0;
    for (uint32_t y = 0; y < 6; y++)
        for (uint32_t x = 0; x < 10; x++)
            for (uint32_t c = 0; c < nc; c++) {
                double sum = 0;
                for (int dy = 0; dy < 2; dy++)
                    for (int dx = 0; dx < 2; dx++)
                        sum += l1[((2 * y + dy) * 20 + 2 * x + dx) * nc + c];
                bad += got2[(y * 10 + x) * nc + c] != (float)(sum / 4);
            }
    for (uint32_t y = 0; y < 3; y++)
        for (uint32_t x = 0; x < 5; x++)
            for (uint32_t c = 0; c < nc; c++) {
                double sum = 0;
                for (int dy = 0; dy < 2; dy++)
                    for (int dx = 0; dx < 2; dx++)
                        sum += got2[((2 * y + dy) * 10 + 2 * x + dx) * nc + c];
                PB_CHECK_NEAR(got3[(y * 5 + x) * nc + c], sum / 4, 1e-6 * fabs(sum / 4));
            }
    PB_CHECK(bad == 0);
    pb_texture_close(t);
    free(l0);
    free(l1);
}

/* Bug 1 of OpenEXRCore 3.1.5: edge tiles of levels above 0 clipped to the
 * level-0 size.  100x70 with 16-texel tiles: every level has partial
 * tiles, and level 1 (50x35) ends in 2- and 3-texel-wide tiles. */
PB_TEST(exr_edge_tiles_above_level0)
{
    for (int dt = 0; dt < 2; dt++) {
        pb_texture_data data = dt ? PB_TEXTURE_FLOAT : PB_TEXTURE_HALF;
        const uint32_t w = 100, h = 70, nc = 3;
        size_t full = pb_texture_full_level_count(w, h);
        float *levels[8];
        for (size_t j = 0; j < full; j++) {
            pb_texture_size s = pb_texture_level_size(w, h, j);
            levels[j] = make_level(s.width, s.height, nc, (uint32_t)(j + 77), data);
        }
        pb_texture_desc d = {0};
        d.format = PB_TEXTURE_EXR;
        d.data = data;
        d.channel_count = nc;
        d.width = w;
        d.height = h;
        d.level_count = full;
        d.tile_width = d.tile_height = 16;
        char path[512];
        test_path(path, sizeof path, dt ? "edge_float.exr" : "edge_half.exr");
        pb_error err;
        PB_CHECK(pb_texture_write(path, &d, (const float *const *)levels, &err) == PB_OK);
        check_levels(path, levels, full, w, h, nc, data);
        for (size_t j = 0; j < full; j++)
            free(levels[j]);
    }
}

/* Bug 2 of OpenEXRCore 3.1.5: a ZIP chunk whose compressed size equals its
 * raw size (a 2x2 RGB half tile is 24 bytes) is stored as compressed but
 * read as raw.  Low-entropy 2x2 RGB tiles hit it: with the work-around
 * disabled, about 8% of these 300 patterns failed (checked by hand), so
 * the loop covers the case many times over. */
static void tiny_pattern(float px[12], int trial)
{
    uint32_t x = (uint32_t)trial * 2654435761u + 1u;
    int bits = 3 * (trial % 3 + 1);
    for (int i = 0; i < 12; i++) {
        x = x * 1664525u + 1013904223u;
        px[i] = (float)((x >> 20) % (1u << bits)) / 8.0f;
    }
}

PB_TEST(exr_tiny_levels_zip)
{
    static const pb_texture_compression comps[] = {PB_TEXTURE_COMPRESSION_ZIP,
                                                   PB_TEXTURE_COMPRESSION_ZIPS};
    char path[512];
    test_path(path, sizeof path, "tiny.exr");
    for (size_t ci = 0; ci < 2; ci++) {
        size_t bad = 0;
        for (int trial = 0; trial < 300; trial++) {
            /* a lone 2x2 RGB half image */
            float px[12];
            tiny_pattern(px, trial);
            pb_texture_size s2 = {2, 2};
            pb_texture_desc d = {0};
            d.format = PB_TEXTURE_EXR;
            d.layout = PB_TEXTURE_LAYOUT_SUBIMAGES;
            d.channel_count = 3;
            d.level_count = 1;
            d.image_sizes = &s2;
            d.compression = comps[ci];
            const float *one[1] = {px};
            pb_error err;
            PB_CHECK(pb_texture_write(path, &d, one, &err) == PB_OK);
            pb_texture *t = NULL;
            PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
            float got[64 * 64 * 3];
            if (t == NULL || pb_texture_read_tile(t, 0, 0, 0, got, 64 * 64 * 3, &err) != PB_OK) {
                bad++;
            } else {
                for (int y = 0; y < 2; y++)
                    for (int i = 0; i < 6; i++)
                        bad += got[y * 64 * 3 + i] != px[y * 6 + i];
            }
            pb_texture_close(t);
            /* and as the 2x2 level of an 8x8 mipmap */
            if (trial % 10 == 0) {
                float *levels[4];
                for (size_t j = 0; j < 4; j++) {
                    pb_texture_size s = pb_texture_level_size(8, 8, j);
                    levels[j] = make_level(s.width, s.height, 3, (uint32_t)(trial + (int)j),
                                           PB_TEXTURE_HALF);
                }
                memcpy(levels[2], px, sizeof px);
                pb_texture_desc dm = {0};
                dm.format = PB_TEXTURE_EXR;
                dm.channel_count = 3;
                dm.width = dm.height = 8;
                dm.level_count = 4;
                dm.compression = comps[ci];
                PB_CHECK(pb_texture_write(path, &dm, (const float *const *)levels, &err) == PB_OK);
                check_levels(path, levels, 4, 8, 8, 3, PB_TEXTURE_HALF);
                for (size_t j = 0; j < 4; j++)
                    free(levels[j]);
            }
        }
        PB_CHECK(bad == 0);
    }
}

static void subimages(pb_texture_format format)
{
    static const pb_texture_size sizes[4] = {{9, 9}, {17, 17}, {33, 33}, {5, 3}};
    const uint32_t nc = 3;
    float *imgs[4];
    for (int j = 0; j < 4; j++)
        imgs[j] = make_level(sizes[j].width, sizes[j].height, nc, (uint32_t)j, PB_TEXTURE_HALF);
    pb_texture_desc d = {0};
    d.format = format;
    d.layout = PB_TEXTURE_LAYOUT_SUBIMAGES;
    d.channel_count = nc;
    d.level_count = 4;
    d.image_sizes = sizes;
    d.tile_width = 16;
    d.tile_height = 32;
    char path[512], name[64];
    snprintf(name, sizeof name, "sub.%s", fmt_ext(format));
    test_path(path, sizeof path, name);
    pb_error err;
    pb_result r = pb_texture_write(path, &d, (const float *const *)imgs, &err);
    PB_CHECK(r == PB_OK);
    if (r != PB_OK)
        print_error(&err);
    pb_texture *t = NULL;
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
    if (t) {
        const pb_texture_info *in = pb_texture_get_info(t);
        PB_CHECK(in->layout == PB_TEXTURE_LAYOUT_SUBIMAGES);
        PB_CHECK(in->level_count == 4 && in->supplied_level_count == 4);
        PB_CHECK(in->tile_width == 16 && in->tile_height == 32);
        for (int j = 0; j < 4; j++) {
            PB_CHECK(in->levels[j].width == sizes[j].width);
            PB_CHECK(in->levels[j].height == sizes[j].height);
            size_t n = (size_t)sizes[j].width * sizes[j].height * nc, bad = 0;
            float *got = malloc(n * sizeof(float));
            PB_CHECK(pb_texture_read_level(t, (size_t)j, got, n, &err) == PB_OK);
            for (size_t i = 0; i < n; i++)
                bad += got[i] != ref_half(imgs[j][i]);
            PB_CHECK(bad == 0);
            free(got);
        }
        pb_texture_close(t);
    }
    for (int j = 0; j < 4; j++)
        free(imgs[j]);
}

PB_TEST(subimages_tiff)
{
    subimages(PB_TEXTURE_TIFF);
}
PB_TEST(subimages_exr)
{
    subimages(PB_TEXTURE_EXR);
}

static void metadata(pb_texture_format format)
{
    size_t big = 100000;
    char *table = malloc(big + 1);
    static const char pattern[] = "{\"quads\": [[0, 1, 2]], \n\t\"k\\\": 7} ";
    for (size_t i = 0; i < big; i++)
        table[i] = pattern[i % (sizeof pattern - 1)];
    table[big] = '\0';
    pb_texture_meta meta[6] = {
        {"quad_table", PB_TEXTURE_META_STRING, table, 0},
        {"levels", PB_TEXTURE_META_INT, NULL, 7},
        {"min", PB_TEXTURE_META_INT, NULL, INT32_MIN},
        {"max", PB_TEXTURE_META_INT, NULL, INT32_MAX},
        {"subdiv.name", PB_TEXTURE_META_STRING, "body_\xc3\xa9t\xc3\xa9", 0},
        {"empty", PB_TEXTURE_META_STRING, "", 0},
    };
    float *l0 = make_level(4, 4, 1, 3, PB_TEXTURE_HALF);
    const float *levels[1] = {l0};
    pb_texture_desc d = {0};
    d.format = format;
    d.channel_count = 1;
    d.width = d.height = 4;
    d.level_count = 1;
    d.meta = meta;
    d.meta_count = 6;
    char path[512], name[64];
    snprintf(name, sizeof name, "meta.%s", fmt_ext(format));
    test_path(path, sizeof path, name);
    pb_error err;
    PB_CHECK(pb_texture_write(path, &d, levels, &err) == PB_OK);
    pb_texture *t = NULL;
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
    if (t) {
        PB_CHECK(pb_texture_get_info(t)->meta_count == 6);
        const pb_texture_meta *m = pb_texture_find_meta(t, "quad_table");
        PB_CHECK(m && m->type == PB_TEXTURE_META_STRING && strcmp(m->string_value, table) == 0);
        m = pb_texture_find_meta(t, "levels");
        PB_CHECK(m && m->type == PB_TEXTURE_META_INT && m->int_value == 7);
        m = pb_texture_find_meta(t, "min");
        PB_CHECK(m && m->type == PB_TEXTURE_META_INT && m->int_value == INT32_MIN);
        m = pb_texture_find_meta(t, "max");
        PB_CHECK(m && m->type == PB_TEXTURE_META_INT && m->int_value == INT32_MAX);
        m = pb_texture_find_meta(t, "subdiv.name");
        PB_CHECK(m && strcmp(m->string_value, "body_\xc3\xa9t\xc3\xa9") == 0);
        m = pb_texture_find_meta(t, "empty");
        PB_CHECK(m && m->type == PB_TEXTURE_META_STRING && m->string_value[0] == '\0');
        PB_CHECK(pb_texture_find_meta(t, "version") == NULL);
        PB_CHECK(pb_texture_find_meta(t, "nothere") == NULL);
        pb_texture_close(t);
    }
    /* The limit on metadata holds. */
    pb_texture_open_options o = {0};
    o.max_metadata_bytes = 1000;
    t = NULL;
    pb_result lr = pb_texture_open(path, &o, &t, &err);
    PB_CHECK(lr == PB_ERR_LIMIT);
    if (lr != PB_ERR_LIMIT)
        fprintf(stderr, "  limit case returned %d (%s)\n", (int)lr, err.message);
    PB_CHECK(t == NULL);
    /* Refused keys. */
    pb_texture_meta bad[3] = {{"version", PB_TEXTURE_META_INT, NULL, 1},
                              {"has space", PB_TEXTURE_META_INT, NULL, 1},
                              {"a_key_of_21_characters", PB_TEXTURE_META_INT, NULL, 1}};
    for (int i = 0; i < 3; i++) {
        d.meta = bad + i;
        d.meta_count = 1;
        PB_CHECK(pb_texture_write(path, &d, levels, &err) == PB_ERR_INVALID_ARGUMENT);
    }
    pb_texture_meta dup[2] = {{"a", PB_TEXTURE_META_INT, NULL, 1},
                              {"a", PB_TEXTURE_META_INT, NULL, 2}};
    d.meta = dup;
    d.meta_count = 2;
    PB_CHECK(pb_texture_write(path, &d, levels, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK_STR_CONTAINS(err.message, "twice");
    free(l0);
    free(table);
}

PB_TEST(metadata_tiff)
{
    metadata(PB_TEXTURE_TIFF);
}
PB_TEST(metadata_exr)
{
    metadata(PB_TEXTURE_EXR);
}

PB_TEST(compression_exr_all)
{
    static const pb_texture_compression comps[] = {
        PB_TEXTURE_COMPRESSION_NONE, PB_TEXTURE_COMPRESSION_RLE, PB_TEXTURE_COMPRESSION_ZIPS,
        PB_TEXTURE_COMPRESSION_ZIP, PB_TEXTURE_COMPRESSION_PIZ};
    for (size_t ci = 0; ci < 5; ci++)
        for (int dt = 0; dt < 2; dt++) {
            pb_texture_data data = dt ? PB_TEXTURE_FLOAT : PB_TEXTURE_HALF;
            const uint32_t w = 45, h = 19, nc = 4;
            size_t full = pb_texture_full_level_count(w, h);
            float *levels[8];
            for (size_t j = 0; j < full; j++) {
                pb_texture_size s = pb_texture_level_size(w, h, j);
                levels[j] = make_level(s.width, s.height, nc, (uint32_t)(ci * 10 + j), data);
            }
            pb_texture_desc d = {0};
            d.format = PB_TEXTURE_EXR;
            d.data = data;
            d.compression = comps[ci];
            d.channel_count = nc;
            d.width = w;
            d.height = h;
            d.level_count = full;
            d.tile_width = d.tile_height = 32;
            char path[512];
            test_path(path, sizeof path, "comp.exr");
            pb_error err;
            PB_CHECK(pb_texture_write(path, &d, (const float *const *)levels, &err) == PB_OK);
            check_levels(path, levels, full, w, h, nc, data);
            pb_texture *t = NULL;
            PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
            PB_CHECK(t && pb_texture_get_info(t)->compression == comps[ci]);
            pb_texture_close(t);
            for (size_t j = 0; j < full; j++)
                free(levels[j]);
        }
}

PB_TEST(compression_tiff_none)
{
    const uint32_t w = 33, h = 17, nc = 2;
    float *levels[3];
    for (size_t j = 0; j < 3; j++) {
        pb_texture_size s = pb_texture_level_size(w, h, j);
        levels[j] = make_level(s.width, s.height, nc, (uint32_t)j, PB_TEXTURE_UINT16);
    }
    pb_texture_desc d = {0};
    d.format = PB_TEXTURE_TIFF;
    d.data = PB_TEXTURE_UINT16;
    d.compression = PB_TEXTURE_COMPRESSION_NONE;
    d.channel_count = nc;
    d.width = w;
    d.height = h;
    d.level_count = 3;
    d.tile_width = d.tile_height = 16;
    char path[512];
    test_path(path, sizeof path, "none.tx");
    pb_error err;
    PB_CHECK(pb_texture_write(path, &d, (const float *const *)levels, &err) == PB_OK);
    check_levels(path, levels, 3, w, h, nc, PB_TEXTURE_UINT16);
    pb_texture *t = NULL;
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
    PB_CHECK(t && pb_texture_get_info(t)->compression == PB_TEXTURE_COMPRESSION_NONE);
    pb_texture_close(t);
    d.compression = PB_TEXTURE_COMPRESSION_PIZ;
    PB_CHECK(pb_texture_write(path, &d, (const float *const *)levels, &err) == PB_ERR_UNSUPPORTED);
    PB_CHECK_STR_CONTAINS(err.message, "only for OpenEXR");
    for (size_t j = 0; j < 3; j++)
        free(levels[j]);
}

PB_TEST(compression_names)
{
    pb_texture_compression c = PB_TEXTURE_COMPRESSION_NONE;
    pb_error err;
    PB_CHECK(pb_texture_compression_parse("zip", PB_TEXTURE_TIFF, &c, &err) == PB_OK &&
             c == PB_TEXTURE_COMPRESSION_ZIP);
    PB_CHECK(pb_texture_compression_parse("deflate", PB_TEXTURE_TIFF, &c, &err) == PB_OK &&
             c == PB_TEXTURE_COMPRESSION_ZIP);
    PB_CHECK(pb_texture_compression_parse("piz", PB_TEXTURE_EXR, &c, &err) == PB_OK &&
             c == PB_TEXTURE_COMPRESSION_PIZ);
    PB_CHECK(pb_texture_compression_parse("piz", PB_TEXTURE_TIFF, &c, &err) == PB_ERR_UNSUPPORTED);
    PB_CHECK(pb_texture_compression_parse("dwaa", PB_TEXTURE_EXR, &c, &err) == PB_ERR_UNSUPPORTED);
    PB_CHECK_STR_CONTAINS(err.message, "lossy");
    PB_CHECK(pb_texture_compression_parse("b44", PB_TEXTURE_EXR, &c, &err) == PB_ERR_UNSUPPORTED);
    PB_CHECK(pb_texture_compression_parse("pxr24", PB_TEXTURE_EXR, &c, &err) == PB_ERR_UNSUPPORTED);
    PB_CHECK(pb_texture_compression_parse("zstd", PB_TEXTURE_EXR, &c, &err) ==
             PB_ERR_INVALID_ARGUMENT);
}

PB_TEST(invalid_descriptions)
{
    float px[64 * 3] = {0};
    const float *levels[1] = {px};
    char path[512];
    test_path(path, sizeof path, "invalid.tx");
    pb_error err;
    pb_texture_desc base = {0};
    base.channel_count = 3;
    base.width = base.height = 8;
    base.level_count = 1;
    pb_texture_desc d = base;
    d.tile_width = 20;
    PB_CHECK(pb_texture_write(path, &d, levels, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK_STR_CONTAINS(err.message, "multiple of 16");
    d = base;
    d.level_count = 5; /* 8x8 has 4 levels */
    PB_CHECK(pb_texture_write(path, &d, levels, &err) == PB_ERR_INVALID_ARGUMENT);
    d = base;
    d.channel_count = 0;
    PB_CHECK(pb_texture_write(path, &d, levels, &err) == PB_ERR_INVALID_ARGUMENT);
    d = base;
    const char *const dup[3] = {"R", "G", "R"};
    d.channel_names = dup;
    PB_CHECK(pb_texture_write(path, &d, levels, &err) == PB_ERR_INVALID_ARGUMENT);
    const char *const comma[3] = {"R", "G,B", "A"};
    d.channel_names = comma;
    PB_CHECK(pb_texture_write(path, &d, levels, &err) == PB_ERR_INVALID_ARGUMENT);
    d = base;
    d.layout = PB_TEXTURE_LAYOUT_SUBIMAGES; /* no sizes */
    PB_CHECK(pb_texture_write(path, &d, levels, &err) == PB_ERR_INVALID_ARGUMENT);
    d = base;
    d.width = 0;
    PB_CHECK(pb_texture_write(path, &d, levels, &err) == PB_ERR_INVALID_ARGUMENT);
    /* a level of the wrong size */
    pb_texture_writer *w = NULL;
    PB_CHECK(pb_texture_writer_open(path, &base, &w, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_write_level(w, px, 63 * 3, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK_STR_CONTAINS(err.where, "level 0");
    PB_CHECK(pb_texture_writer_finish(w, &err) != PB_OK); /* failed writers stay failed */
    pb_texture_writer_close(w);
    PB_CHECK(access(path, F_OK) != 0);
    /* finish before every level */
    d = base;
    d.level_count = 2;
    PB_CHECK(pb_texture_writer_open(path, &d, &w, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_write_level(w, px, 64 * 3, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_finish(w, &err) == PB_ERR_INVALID_ARGUMENT);
    pb_texture_writer_close(w);
    PB_CHECK(access(path, F_OK) != 0);
    PB_CHECK(stray_temp_files() == 0);
    pb_texture_writer_close(NULL);
    pb_texture_close(NULL);
}

/* ---- atomicity ---- */

static unsigned char *slurp(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *p = malloc((size_t)n + 1);
    *size = fread(p, 1, (size_t)n, f);
    fclose(f);
    return p;
}

static void spit(const char *path, const unsigned char *p, size_t n)
{
    FILE *f = fopen(path, "wb");
    if (f) {
        fwrite(p, 1, n, f);
        fclose(f);
    }
}

static void write_simple(const char *path, pb_texture_format format, uint32_t seed)
{
    const uint32_t w = 40, h = 30, nc = 3;
    size_t full = pb_texture_full_level_count(w, h);
    float *levels[8];
    for (size_t j = 0; j < full; j++) {
        pb_texture_size s = pb_texture_level_size(w, h, j);
        levels[j] = make_level(s.width, s.height, nc, seed + (uint32_t)j, PB_TEXTURE_HALF);
        /* smooth, so deflate really compresses */
        for (size_t i = 0; i < (size_t)s.width * s.height * nc; i++)
            levels[j][i] = (float)((i / nc) % 7) * 0.125f + (float)(i % nc);
    }
    pb_texture_desc d = {0};
    d.format = format;
    d.channel_count = nc;
    d.width = w;
    d.height = h;
    d.level_count = full;
    d.tile_width = d.tile_height = 16;
    pb_error err;
    PB_CHECK(pb_texture_write(path, &d, (const float *const *)levels, &err) == PB_OK);
    for (size_t j = 0; j < full; j++)
        free(levels[j]);
}

static void atomic_bad_level(pb_texture_format format)
{
    char path[512], name[64];
    snprintf(name, sizeof name, "atomic.%s", fmt_ext(format));
    test_path(path, sizeof path, name);
    write_simple(path, format, 1);
    size_t before_n = 0, after_n = 0;
    unsigned char *before = slurp(path, &before_n);
    /* a second write that fails on level 1 (a NaN), after level 0 went out */
    pb_texture_desc d = {0};
    d.format = format;
    d.channel_count = 3;
    d.width = 40;
    d.height = 30;
    d.level_count = 3;
    float *l0 = make_level(40, 30, 3, 9, PB_TEXTURE_HALF);
    float *l1 = make_level(20, 15, 3, 9, PB_TEXTURE_HALF);
    l1[7 * 3 + 1] = NAN;
    pb_texture_writer *w = NULL;
    pb_error err;
    PB_CHECK(pb_texture_writer_open(path, &d, &w, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_write_level(w, l0, 40 * 30 * 3, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_write_level(w, l1, 20 * 15 * 3, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.where, "level 1");
    PB_CHECK_STR_CONTAINS(err.message, "texel (7, 0)");
    PB_CHECK(pb_texture_writer_finish(w, &err) != PB_OK);
    pb_texture_writer_close(w);
    /* half overflow fails the same way */
    l1[7 * 3 + 1] = 1.0e6f;
    PB_CHECK(pb_texture_writer_open(path, &d, &w, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_write_level(w, l0, 40 * 30 * 3, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_write_level(w, l1, 20 * 15 * 3, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.message, "half");
    pb_texture_writer_close(w);
    /* closed without finish after every level */
    l1[7 * 3 + 1] = 0.5f;
    float *l2 = make_level(10, 7, 3, 9, PB_TEXTURE_HALF);
    PB_CHECK(pb_texture_writer_open(path, &d, &w, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_write_level(w, l0, 40 * 30 * 3, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_write_level(w, l1, 20 * 15 * 3, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_write_level(w, l2, 10 * 7 * 3, &err) == PB_OK);
    pb_texture_writer_close(w);
    unsigned char *after = slurp(path, &after_n);
    PB_CHECK(before && after && before_n == after_n && memcmp(before, after, before_n) == 0);
    PB_CHECK(stray_temp_files() == 0);
    /* and a successful rewrite does replace it */
    PB_CHECK(pb_texture_writer_open(path, &d, &w, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_write_level(w, l0, 40 * 30 * 3, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_write_level(w, l1, 20 * 15 * 3, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_write_level(w, l2, 10 * 7 * 3, &err) == PB_OK);
    PB_CHECK(pb_texture_writer_finish(w, &err) == PB_OK);
    pb_texture_writer_close(w);
    free(after);
    after = slurp(path, &after_n);
    PB_CHECK(after && (after_n != before_n || memcmp(before, after, before_n) != 0));
    PB_CHECK(stray_temp_files() == 0);
    free(before);
    free(after);
    free(l0);
    free(l1);
    free(l2);
}

PB_TEST(atomic_bad_level_tiff)
{
    atomic_bad_level(PB_TEXTURE_TIFF);
}
PB_TEST(atomic_bad_level_exr)
{
    atomic_bad_level(PB_TEXTURE_EXR);
}

PB_TEST(atomic_unwritable_dir)
{
    float px[16 * 3] = {0};
    const float *levels[1] = {px};
    pb_texture_desc d = {0};
    d.channel_count = 3;
    d.width = d.height = 4;
    d.level_count = 1;
    pb_error err;
    char missing[600];
    test_path(missing, sizeof missing, "no/such/dir/x.tx");
    PB_CHECK(pb_texture_write(missing, &d, levels, &err) == PB_ERR_IO);
    PB_CHECK_STR_CONTAINS(err.message, "temporary file");
    PB_CHECK_STR_CONTAINS(err.file, "x.tx");
    if (geteuid() == 0) {
        fprintf(stderr, "  running as root: the read-only directory case is skipped\n");
        return;
    }
    char dir[512], path[600];
    test_path(dir, sizeof dir, "readonly");
    mkdir(dir, 0755);
    chmod(dir, 0755);
    snprintf(path, sizeof path, "%s/x.tx", dir);
    write_simple(path, PB_TEXTURE_TIFF, 3);
    size_t n0 = 0, n1 = 0;
    unsigned char *before = slurp(path, &n0);
    chmod(dir, 0555);
    PB_CHECK(pb_texture_write(path, &d, levels, &err) == PB_ERR_IO);
    chmod(dir, 0755);
    unsigned char *after = slurp(path, &n1);
    PB_CHECK(before && after && n0 == n1 && memcmp(before, after, n0) == 0);
    free(before);
    free(after);
}

/* ---- corrupt and foreign files ---- */

static void corrupt_tiles(pb_texture_format format)
{
    char path[512], name[64];
    snprintf(name, sizeof name, "corrupt.%s", fmt_ext(format));
    test_path(path, sizeof path, name);
    write_simple(path, format, 5);
    size_t n = 0;
    unsigned char *good = slurp(path, &n);
    pb_error err;
    pb_texture *t = NULL;
    /* Truncations at every eighth of the file: never a crash, always an
     * error naming the file, at open or at a tile. */
    for (int k = 0; k < 8; k++) {
        size_t cut = n * (size_t)k / 8;
        spit(path, good, cut);
        pb_result r = pb_texture_open(path, NULL, &t, &err);
        if (r == PB_OK) {
            const pb_texture_info *in = pb_texture_get_info(t);
            pb_result rr = PB_OK;
            for (size_t j = 0; j < in->level_count && rr == PB_OK; j++) {
                float *buf = malloc((size_t)in->levels[j].width * in->levels[j].height * 3 * 4);
                rr = pb_texture_read_level(
                    t, j, buf, (size_t)in->levels[j].width * in->levels[j].height * 3, &err);
                free(buf);
            }
            PB_CHECK(rr == PB_ERR_CORRUPT);
            PB_CHECK_STR_CONTAINS(err.where, "tile (");
            PB_CHECK_STR_CONTAINS(err.where, "level");
            pb_texture_close(t);
            t = NULL;
        } else {
            PB_CHECK(r == PB_ERR_PARSE || r == PB_ERR_CORRUPT || r == PB_ERR_INVALID_INPUT);
        }
        PB_CHECK_STR_CONTAINS(err.file, name);
    }
    /* Damaged bytes inside the first level's tile data. */
    unsigned char *bad = malloc(n);
    memcpy(bad, good, n);
    size_t at = format == PB_TEXTURE_TIFF ? 40 : n / 2;
    for (size_t i = 0; i < 24; i++)
        bad[at + i] ^= 0x5a;
    spit(path, bad, n);
    pb_result r = pb_texture_open(path, NULL, &t, &err);
    if (r == PB_OK) {
        const pb_texture_info *in = pb_texture_get_info(t);
        float tile[16 * 16 * 3];
        int failures = 0;
        for (size_t j = 0; j < in->level_count; j++)
            for (uint32_t ty = 0; ty < in->levels[j].tiles_y; ty++)
                for (uint32_t tx = 0; tx < in->levels[j].tiles_x; tx++)
                    if (pb_texture_read_tile(t, j, tx, ty, tile, 16 * 16 * 3, &err) != PB_OK) {
                        failures++;
                        PB_CHECK(err.code == PB_ERR_CORRUPT);
                        PB_CHECK_STR_CONTAINS(err.where, "tile (");
                    }
        PB_CHECK(failures > 0);
        pb_texture_close(t);
    } else {
        PB_CHECK(r == PB_ERR_PARSE || r == PB_ERR_CORRUPT);
    }
    free(bad);
    free(good);
}

PB_TEST(corrupt_tiff)
{
    corrupt_tiles(PB_TEXTURE_TIFF);
}
PB_TEST(corrupt_exr)
{
    corrupt_tiles(PB_TEXTURE_EXR);
}

/* Random damage anywhere in the file (header, directories, chunk tables,
 * tile data): open and every tile read either succeed or fail with an error
 * naming the file; never a crash or an out-of-bounds access (this case is
 * worth most under the ASan build). */
static void random_damage(pb_texture_format format)
{
    char path[512], name[64];
    snprintf(name, sizeof name, "damage.%s", fmt_ext(format));
    test_path(path, sizeof path, name);
    write_simple(path, format, 6);
    size_t n = 0;
    unsigned char *good = slurp(path, &n);
    unsigned char *bad = malloc(n);
    uint32_t x = 12345;
    int opened = 0, failed_reads = 0;
    for (int iter = 0; iter < 300; iter++) {
        memcpy(bad, good, n);
        int flips = 1 + iter % 4;
        for (int k = 0; k < flips; k++) {
            x = x * 1664525u + 1013904223u;
            size_t at = (iter % 3 == 0) ? (x >> 8) % (n < 600 ? n : 600) : (x >> 8) % n;
            x = x * 1664525u + 1013904223u;
            bad[at] ^= (unsigned char)(1u + (x >> 24) % 255u);
        }
        spit(path, bad, n);
        pb_error err;
        pb_texture *t = NULL;
        pb_result r = pb_texture_open(path, NULL, &t, &err);
        if (r != PB_OK) {
            PB_CHECK(t == NULL);
            PB_CHECK(err.file[0] != '\0');
            continue;
        }
        opened++;
        const pb_texture_info *in = pb_texture_get_info(t);
        size_t per = (size_t)in->tile_width * in->tile_height * in->channel_count;
        float *tile = malloc(per * sizeof(float));
        for (size_t j = 0; j < in->level_count; j++)
            for (uint32_t ty = 0; ty < in->levels[j].tiles_y; ty++)
                for (uint32_t tx = 0; tx < in->levels[j].tiles_x; tx++)
                    if (pb_texture_read_tile(t, j, tx, ty, tile, per, &err) != PB_OK) {
                        failed_reads++;
                        PB_CHECK_STR_CONTAINS(err.where, "tile (");
                    }
        free(tile);
        pb_texture_close(t);
    }
    fprintf(stderr, "  %d of 300 damaged files opened, %d tile reads failed\n", opened,
            failed_reads);
    free(bad);
    free(good);
}

PB_TEST(random_damage_tiff)
{
    random_damage(PB_TEXTURE_TIFF);
}
PB_TEST(random_damage_exr)
{
    random_damage(PB_TEXTURE_EXR);
}

PB_TEST(foreign_files)
{
    char path[512];
    pb_error err;
    pb_texture *t = NULL;
    test_path(path, sizeof path, "garbage.tx");
    spit(path, (const unsigned char *)"hello world, not an image", 25);
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_ERR_PARSE);
    spit(path, (const unsigned char *)"", 0);
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_ERR_PARSE);
    PB_CHECK_STR_CONTAINS(err.message, "truncated");
    test_path(path, sizeof path, "does-not-exist.tx");
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_ERR_IO);
    /* A valid tiled TIFF that we did not write. */
    test_path(path, sizeof path, "foreign.tif");
    TIFF *tif = TIFFOpen(path, "w");
    PB_CHECK(tif != NULL);
    if (tif) {
        unsigned char tile[16 * 16] = {0};
        TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, 16);
        TIFFSetField(tif, TIFFTAG_IMAGELENGTH, 16);
        TIFFSetField(tif, TIFFTAG_TILEWIDTH, 16);
        TIFFSetField(tif, TIFFTAG_TILELENGTH, 16);
        TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, 8);
        TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 1);
        TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
        TIFFSetField(tif, TIFFTAG_SOFTWARE, "someone else");
        TIFFWriteEncodedTile(tif, 0, tile, sizeof tile);
        TIFFClose(tif);
        PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_ERR_INVALID_INPUT);
        PB_CHECK_STR_CONTAINS(err.message, "not a paintbake texture");
    }
    PB_CHECK(t == NULL);
}

/* A future version is refused, not misread. */
/* Rewrites the format version a file's bytes record (TIFF: the JSON of the
 * first ImageDescription; OpenEXR: the int attribute paintbake:version) to
 * the one digit `to`, in place; returns how many places it rewrote. */
static int set_format_version(unsigned char *p, size_t n, pb_texture_format format, int to)
{
    int patched = 0;
    if (format == PB_TEXTURE_TIFF) {
        static const char key[] = "\"version\":";
        for (size_t i = 0; p && i + sizeof key < n; i++)
            if (memcmp(p + i, key, sizeof key - 1) == 0 && p[i + sizeof key - 1] >= '0' &&
                p[i + sizeof key - 1] <= '9') {
                p[i + sizeof key - 1] = (unsigned char)('0' + to);
                patched++;
            }
    } else {
        static const char key[] = "paintbake:version\0int"; /* name, type, size, value */
        for (size_t i = 0; p && i + sizeof key + 8 < n; i++)
            if (memcmp(p + i, key, sizeof key) == 0) {
                p[i + sizeof key + 4] = (unsigned char)to;
                patched++;
            }
    }
    return patched;
}

PB_TEST(unknown_version)
{
    char path[512];
    pb_error err;
    pb_texture *t = NULL;
    size_t n = 0;
    const pb_texture_format formats[2] = {PB_TEXTURE_TIFF, PB_TEXTURE_EXR};
    for (int f = 0; f < 2; f++) {
        test_path(path, sizeof path, f == 0 ? "version.tx" : "version.exr");
        write_simple(path, formats[f], 2);
        unsigned char *p = slurp(path, &n);
        PB_CHECK(set_format_version(p, n, formats[f], 9) == 1);
        spit(path, p, n);
        PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_ERR_VERSION);
        PB_CHECK_STR_CONTAINS(err.message, "version 9: this build reads versions 1 to 2");
        free(p);
        PB_CHECK(t == NULL);
    }
}

PB_TEST(size_limits)
{
    char path[512];
    pb_error err;
    pb_texture *t = NULL;
    pb_texture_open_options o = {0};
    o.max_width = 39;
    for (int f = 0; f < 2; f++) {
        test_path(path, sizeof path, f ? "limit.exr" : "limit.tx");
        write_simple(path, f ? PB_TEXTURE_EXR : PB_TEXTURE_TIFF, 4); /* 40x30 */
        pb_result r = pb_texture_open(path, &o, &t, &err);
        PB_CHECK(r == (f ? PB_ERR_PARSE : PB_ERR_LIMIT) || r == PB_ERR_LIMIT);
        PB_CHECK(t == NULL);
        o.max_width = 40;
        PB_CHECK(pb_texture_open(path, &o, &t, &err) == PB_OK);
        if (t) { /* out-of-range tile requests */
            float tile[16 * 16 * 3];
            PB_CHECK(pb_texture_read_tile(t, 0, 3, 0, tile, 16 * 16 * 3, &err) ==
                     PB_ERR_INVALID_ARGUMENT);
            PB_CHECK(pb_texture_read_tile(t, 9, 0, 0, tile, 16 * 16 * 3, &err) ==
                     PB_ERR_INVALID_ARGUMENT);
            PB_CHECK(pb_texture_read_tile(t, 0, 0, 0, tile, 16 * 16 * 3 - 1, &err) ==
                     PB_ERR_INVALID_ARGUMENT);
        }
        pb_texture_close(t);
        t = NULL;
        o.max_width = 39;
    }
}

/* ---- concurrent tile reads on one handle ---- */

typedef struct reader_job {
    pb_texture *t;
    int order;
    float *out; /* every tile of every level, concatenated */
    int failures;
} reader_job;

static size_t tile_floats(const pb_texture_info *in)
{
    return (size_t)in->tile_width * in->tile_height * in->channel_count;
}

static void *reader_thread(void *arg)
{
    reader_job *job = arg;
    const pb_texture_info *in = pb_texture_get_info(job->t);
    size_t per = tile_floats(in);
    for (int round = 0; round < 20; round++) {
        size_t slot = 0;
        for (size_t jj = 0; jj < in->level_count; jj++) {
            size_t j = job->order ? in->level_count - 1 - jj : jj;
            size_t base = 0;
            for (size_t k = 0; k < j; k++)
                base += (size_t)in->levels[k].tiles_x * in->levels[k].tiles_y;
            for (uint32_t i = 0; i < in->levels[j].tiles_x * in->levels[j].tiles_y; i++) {
                uint32_t tx = i % in->levels[j].tiles_x, ty = i / in->levels[j].tiles_x;
                pb_error err;
                if (pb_texture_read_tile(job->t, j, tx, ty, job->out + (base + i) * per, per,
                                         &err) != PB_OK)
                    job->failures++;
                slot++;
            }
        }
        (void)slot;
    }
    return NULL;
}

static void concurrent(pb_texture_format format)
{
    char path[512], name[64];
    snprintf(name, sizeof name, "threads.%s", fmt_ext(format));
    test_path(path, sizeof path, name);
    const uint32_t w = 200, h = 90, nc = 4;
    size_t count = format == PB_TEXTURE_EXR ? pb_texture_full_level_count(w, h) : 5;
    float *levels[10];
    for (size_t j = 0; j < count; j++) {
        pb_texture_size s = pb_texture_level_size(w, h, j);
        levels[j] = make_level(s.width, s.height, nc, (uint32_t)j, PB_TEXTURE_FLOAT);
    }
    pb_texture_desc d = {0};
    d.format = format;
    d.data = PB_TEXTURE_FLOAT;
    d.channel_count = nc;
    d.width = w;
    d.height = h;
    d.level_count = count;
    d.tile_width = d.tile_height = 16;
    pb_error err;
    PB_CHECK(pb_texture_write(path, &d, (const float *const *)levels, &err) == PB_OK);
    pb_texture *t = NULL;
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
    if (t == NULL)
        return;
    const pb_texture_info *in = pb_texture_get_info(t);
    size_t tiles = 0;
    for (size_t j = 0; j < in->level_count; j++)
        tiles += (size_t)in->levels[j].tiles_x * in->levels[j].tiles_y;
    enum { THREADS = 4 };
    reader_job jobs[THREADS];
    pthread_t th[THREADS];
    for (int i = 0; i < THREADS; i++) {
        jobs[i] = (reader_job){t, i & 1, calloc(tiles * tile_floats(in), sizeof(float)), 0};
        pthread_create(&th[i], NULL, reader_thread, &jobs[i]);
    }
    for (int i = 0; i < THREADS; i++)
        pthread_join(th[i], NULL);
    /* every thread saw the written texels */
    size_t per = tile_floats(in), base = 0, bad = 0;
    for (size_t j = 0; j < in->level_count; j++) {
        const pb_texture_level_info *li = in->levels + j;
        for (uint32_t i = 0; i < li->tiles_x * li->tiles_y; i++) {
            uint32_t tx = i % li->tiles_x, ty = i / li->tiles_x;
            for (uint32_t y = 0; y < 16 && ty * 16 + y < li->height; y++)
                for (uint32_t x = 0; x < 16 && tx * 16 + x < li->width; x++)
                    for (uint32_t c = 0; c < nc; c++) {
                        float want =
                            levels[j][((size_t)(ty * 16 + y) * li->width + tx * 16 + x) * nc + c];
                        for (int k = 0; k < THREADS; k++)
                            bad += jobs[k].out[(base + i) * per + (y * 16 + x) * nc + c] != want;
                    }
        }
        base += (size_t)li->tiles_x * li->tiles_y;
    }
    PB_CHECK(bad == 0);
    for (int i = 0; i < THREADS; i++) {
        PB_CHECK(jobs[i].failures == 0);
        free(jobs[i].out);
    }
    pb_texture_close(t);
    for (size_t j = 0; j < count; j++)
        free(levels[j]);
}

PB_TEST(concurrent_reads_tiff)
{
    concurrent(PB_TEXTURE_TIFF);
}
PB_TEST(concurrent_reads_exr)
{
    concurrent(PB_TEXTURE_EXR);
}

/* ---- OpenImageIO's iinfo agrees on the mip levels ---- */

static int iinfo_available(void)
{
    return system("iinfo --help > /dev/null 2>&1") == 0;
}

/* Runs `tool paths...` (one process: OpenImageIO's tools start slowly)
 * and returns its output (malloc'd), or NULL if it failed. */
static char *run_tool(const char *tool, const char *const *paths, size_t count)
{
    size_t cap = 256;
    for (size_t i = 0; i < count; i++)
        cap += strlen(paths[i]) + 3;
    char *cmd = malloc(cap);
    snprintf(cmd, cap, "%s", tool);
    for (size_t i = 0; i < count; i++) {
        size_t len = strlen(cmd);
        snprintf(cmd + len, cap - len, " '%s'", paths[i]);
    }
    strncat(cmd, " 2>&1", cap - strlen(cmd) - 1);
    FILE *p = popen(cmd, "r");
    if (p == NULL) {
        free(cmd);
        return NULL;
    }
    size_t out_cap = 1 << 16, len = 0, got;
    char *out = malloc(out_cap);
    while ((got = fread(out + len, 1, out_cap - 1 - len, p)) > 0) {
        len += got;
        if (len + 1 >= out_cap) {
            out_cap *= 2;
            out = realloc(out, out_cap);
        }
    }
    out[len] = '\0';
    int rc = pclose(p);
    if (rc != 0) {
        fprintf(stderr, "  %s exited %d:\n%s\n", cmd, rc, out);
        free(out);
        out = NULL;
    }
    free(cmd);
    return out;
}

/* The part of a multi-file report about paths[i]: from its name to the
 * next file's. */
static char *tool_section(const char *out, const char *const *paths, size_t count, size_t i)
{
    const char *from = out ? strstr(out, paths[i]) : NULL;
    if (from == NULL)
        return NULL;
    const char *to = i + 1 < count ? strstr(from + strlen(paths[i]), paths[i + 1]) : NULL;
    size_t n = to ? (size_t)(to - from) : strlen(from);
    char *s = malloc(n + 1);
    memcpy(s, from, n);
    s[n] = '\0';
    return s;
}

static void expect_levels_line(const char *section, uint32_t w, uint32_t h, size_t count)
{
    char want[1024] = "MIP-map levels:";
    for (size_t j = 0; j < count; j++) {
        pb_texture_size s = pb_texture_level_size(w, h, j);
        size_t len = strlen(want);
        snprintf(want + len, sizeof want - len, " %ux%u", s.width, s.height);
    }
    const char *line = section ? strstr(section, "MIP-map levels:") : NULL;
    PB_CHECK(line != NULL);
    if (line) {
        const char *end = strchr(line, '\n');
        size_t n = end ? (size_t)(end - line) : strlen(line);
        bool same = n == strlen(want) && strncmp(line, want, n) == 0;
        PB_CHECK(same);
        if (!same)
            fprintf(stderr, "  got  \"%.*s\"\n  want \"%s\"\n", (int)n, line, want);
    }
}

PB_TEST(oiio_iinfo_mip_levels)
{
    if (!iinfo_available()) {
        fprintf(stderr, "  iinfo (openimageio-tools) not installed: skipped\n");
        exit(77);
    }
    static const struct {
        uint32_t w, h;
        size_t tiff_levels;
    } cases[] = {{37, 21, 4}, {64, 64, 7}, {256, 32, 3}, {2, 1, 2}, {130, 7, 8}, {1024, 512, 6}};
    enum { MAX_FILES = 64 };
    char paths[MAX_FILES][512];
    const char *path_ptrs[MAX_FILES];
    uint32_t ws[MAX_FILES], hs[MAX_FILES];
    size_t counts[MAX_FILES], files = 0;
    pb_texture_format formats[MAX_FILES];
    for (size_t ci = 0; ci < sizeof cases / sizeof cases[0]; ci++)
        for (int f = 0; f < 2; f++)
            for (int dt = 0; dt < 4; dt++) {
                pb_texture_format format = f ? PB_TEXTURE_EXR : PB_TEXTURE_TIFF;
                pb_texture_data data = (pb_texture_data)dt;
                if (format == PB_TEXTURE_EXR && dt >= 2)
                    continue;
                uint32_t w = cases[ci].w, h = cases[ci].h, nc = 1 + (uint32_t)(ci % 4);
                size_t full = pb_texture_full_level_count(w, h);
                size_t supplied = f ? (full < 2 ? full : 2) : cases[ci].tiff_levels;
                float *levels[12];
                for (size_t j = 0; j < supplied; j++) {
                    pb_texture_size s = pb_texture_level_size(w, h, j);
                    levels[j] = make_level(s.width, s.height, nc, (uint32_t)j, data);
                }
                pb_texture_desc d = {0};
                d.format = format;
                d.data = data;
                d.channel_count = nc;
                d.width = w;
                d.height = h;
                d.level_count = supplied;
                char name[64];
                snprintf(name, sizeof name, "iinfo_%zu_%d.%s", ci, dt, fmt_ext(format));
                test_path(paths[files], sizeof paths[files], name);
                pb_error err;
                PB_CHECK(pb_texture_write(paths[files], &d, (const float *const *)levels, &err) ==
                         PB_OK);
                for (size_t j = 0; j < supplied; j++)
                    free(levels[j]);
                path_ptrs[files] = paths[files];
                ws[files] = w;
                hs[files] = h;
                counts[files] = f ? full : supplied;
                formats[files] = format;
                files++;
            }
    static const char *const tools[2] = {"iinfo -v", "oiiotool --info -v"};
    for (int k = 0; k < 2; k++) {
        char *out = run_tool(tools[k], path_ptrs, files);
        PB_CHECK(out != NULL);
        for (size_t i = 0; out && i < files; i++) {
            char *section = tool_section(out, path_ptrs, files, i);
            PB_CHECK(section != NULL);
            expect_levels_line(section, ws[i], hs[i], counts[i]);
            if (section && formats[i] == PB_TEXTURE_TIFF)
                PB_CHECK_STR_CONTAINS(section, "textureformat: \"Plain Texture\"");
            if (section)
                PB_CHECK_STR_CONTAINS(section, "paintbake");
            free(section);
        }
        free(out);
    }
}

PB_TEST(oiio_iinfo_subimages)
{
    if (!iinfo_available()) {
        fprintf(stderr, "  iinfo (openimageio-tools) not installed: skipped\n");
        exit(77);
    }
    for (int f = 0; f < 2; f++) {
        pb_texture_format format = f ? PB_TEXTURE_EXR : PB_TEXTURE_TIFF;
        subimages(format);
        char path[512], name[64];
        snprintf(name, sizeof name, "sub.%s", fmt_ext(format));
        test_path(path, sizeof path, name);
        const char *one[1] = {path};
        char *out = run_tool("iinfo -v", one, 1);
        PB_CHECK_STR_CONTAINS(
            out, "4 subimages: 9x9 [h,h,h], 17x17 [h,h,h], 33x33 [h,h,h], 5x3 [h,h,h]");
        PB_CHECK(out == NULL || strstr(out, "MIP-map") == NULL);
        free(out);
    }
}

/* A TIFF written with checksums keeps each level's in that directory's
 * ImageDescription: damage to a later directory's description must not
 * turn the level into "a file from before checksums" (its tiles would read
 * unchecked); the open fails naming the file and level. */
static void damage_crc_description(const char *find, size_t at, char to, const char *says)
{
    char path[512];
    test_path(path, sizeof path, "crc_desc.tx");
    write_simple(path, PB_TEXTURE_TIFF, 3);
    size_t n = 0;
    unsigned char *p = slurp(path, &n);
    PB_CHECK(p != NULL);
    if (!p)
        return;
    /* the first directory's description holds more keys: this is level 1's */
    unsigned char *hit = NULL;
    for (size_t i = 0; i + strlen(find) <= n && !hit; i++)
        if (memcmp(p + i, find, strlen(find)) == 0)
            hit = p + i;
    PB_CHECK(hit != NULL);
    if (hit) {
        hit[at] = (unsigned char)to;
        spit(path, p, n);
        pb_texture *t = NULL;
        pb_error err;
        PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_ERR_CORRUPT);
        PB_CHECK_STR_CONTAINS(err.message, says);
        PB_CHECK_STR_CONTAINS(err.where, "level 1");
        PB_CHECK_STR_CONTAINS(err.file, "crc_desc.tx");
        pb_texture_close(t);
    }
    free(p);
}

PB_TEST(tile_crc_damaged_description_unparsable_tiff)
{
    damage_crc_description("{\"tile_crc32\":\"", 0, '[', "is not JSON");
}

PB_TEST(tile_crc_damaged_description_no_key_tiff)
{
    damage_crc_description("{\"tile_crc32\":\"", 10, 'X', "has no string tile_crc32");
}

int main(int argc, char **argv)
{
    mkdir(PB_TEXTURE_TEST_DIR, 0755);
    int n = snprintf(case_dir, sizeof case_dir, "%s/%s", PB_TEXTURE_TEST_DIR,
                     argc > 1 ? argv[1] : "all");
    if (n < 0 || (size_t)n >= sizeof case_dir)
        return 2;
    mkdir(case_dir, 0755);
    return pb_test_main(argc, argv);
}

/* ---- per-tile checksums ---- */

/* Renames every tile-checksum key in a file's bytes (same length), as if
 * the file had been written without checksums; returns how many. */
static size_t strip_checksums(unsigned char *bytes, size_t n)
{
    size_t renamed = 0;
    for (size_t i = 0; i + 10 <= n; i++)
        if (memcmp(bytes + i, "tile_crc32", 10) == 0) {
            memcpy(bytes + i, "tile_xxx32", 10);
            renamed++;
        }
    return renamed;
}

/* Uncompressed tiles decode whatever their bytes are, so only the tile
 * checksums can catch silent damage.  Tile (1, 0) of level 0 holds a
 * constant (0.375 = half 0x3600) found by its bytes; 64 bytes of it are
 * flipped.  Reading that tile must fail with PB_ERR_CORRUPT naming the
 * file, level and tile; the other tiles still read.  With the checksum key
 * renamed (a file from before checksums, same byte length) the file opens
 * and the damaged tile reads, with wrong values: the damage would have
 * gone unnoticed without the checksums. */
static void checksum_catches(pb_texture_format format)
{
    char path[512], name[64];
    snprintf(name, sizeof name, "crc.%s", fmt_ext(format));
    test_path(path, sizeof path, name);
    const uint32_t w = 64, h = 32, nc = 3;
    size_t full = pb_texture_full_level_count(w, h);
    float *levels[8];
    for (size_t j = 0; j < full; j++) {
        pb_texture_size s = pb_texture_level_size(w, h, j);
        levels[j] = malloc((size_t)s.width * s.height * nc * sizeof(float));
        for (uint32_t y = 0; y < s.height; y++)
            for (uint32_t x = 0; x < s.width; x++)
                for (uint32_t c = 0; c < nc; c++)
                    levels[j][((size_t)y * s.width + x) * nc + c] =
                        j == 0 && x >= 16 && x < 32 && y < 16
                            ? 0.375f
                            : 1.0f + (float)((x + 2 * y + c) % 5) * 0.125f;
    }
    pb_texture_desc d = {0};
    d.format = format;
    d.channel_count = nc;
    d.width = w;
    d.height = h;
    d.level_count = format == PB_TEXTURE_TIFF ? full : 1;
    d.tile_width = d.tile_height = 16;
    d.compression = PB_TEXTURE_COMPRESSION_NONE;
    pb_error err;
    PB_CHECK(pb_texture_write(path, &d, (const float *const *)levels, &err) == PB_OK);
    for (size_t j = 0; j < full; j++)
        free(levels[j]);
    size_t n = 0;
    unsigned char *bytes = slurp(path, &n);
    PB_CHECK(bytes != NULL);
    if (!bytes)
        return;
    size_t at = 0, run = 0;
    for (size_t i = 0; i + 1 < n && run < 64; i += run ? 2 : 1) {
        if (bytes[i] == 0x00 && bytes[i + 1] == 0x36) {
            if (run == 0)
                at = i;
            run += 2;
        } else {
            run = 0;
        }
    }
    PB_CHECK(run >= 64);
    for (size_t i = 0; i < 64; i++)
        bytes[at + i] ^= 0x01;
    spit(path, bytes, n);
    pb_texture *t = NULL;
    float tile[16 * 16 * 3];
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
    if (t) {
        pb_error_clear(&err);
        PB_CHECK(pb_texture_read_tile(t, 0, 1, 0, tile, 16 * 16 * 3, &err) == PB_ERR_CORRUPT);
        PB_CHECK_STR_CONTAINS(err.file, name);
        PB_CHECK_STR_CONTAINS(err.where, "tile (1, 0), level 0");
        PB_CHECK_STR_CONTAINS(err.message, "CRC-32");
        fprintf(stderr, "  %s: %s: %s\n", err.file, err.where, err.message);
        PB_CHECK(pb_texture_read_tile(t, 0, 0, 0, tile, 16 * 16 * 3, &err) == PB_OK);
        PB_CHECK(pb_texture_read_tile(t, 0, 2, 1, tile, 16 * 16 * 3, &err) == PB_OK);
        pb_texture_close(t);
        t = NULL;
    }
    /* the same damaged file without checksums, as a version-1 file from
     * before checksums: reads, wrongly */
    PB_CHECK(strip_checksums(bytes, n) == (format == PB_TEXTURE_TIFF ? full : 1));
    PB_CHECK(set_format_version(bytes, n, format, 1) == 1);
    spit(path, bytes, n);
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
    if (t) {
        PB_CHECK(pb_texture_read_tile(t, 0, 1, 0, tile, 16 * 16 * 3, &err) == PB_OK);
        size_t wrong = 0;
        for (size_t i = 0; i < 16 * 16 * 3; i++)
            wrong += tile[i] != 0.375f;
        PB_CHECK(wrong >= 16);
        pb_texture_close(t);
    }
    free(bytes);
}

PB_TEST(tile_checksum_tiff)
{
    checksum_catches(PB_TEXTURE_TIFF);
}
PB_TEST(tile_checksum_exr)
{
    checksum_catches(PB_TEXTURE_EXR);
}

/* Zip-compressed TIFF tile (found through libtiff's tile offsets): 64
 * bytes flipped in the middle of the deflate stream fail the read with
 * PB_ERR_CORRUPT, whether inflate notices or only the checksum does. */
PB_TEST(tile_checksum_tiff_zip)
{
    char path[512];
    test_path(path, sizeof path, "crczip.tx");
    write_simple(path, PB_TEXTURE_TIFF, 9);
    TIFF *tif = TIFFOpen(path, "r");
    PB_CHECK(tif != NULL);
    if (!tif)
        return;
    uint64_t *offsets = NULL, *counts = NULL;
    PB_CHECK(TIFFGetField(tif, TIFFTAG_TILEOFFSETS, &offsets) == 1);
    PB_CHECK(TIFFGetField(tif, TIFFTAG_TILEBYTECOUNTS, &counts) == 1);
    uint64_t offset = offsets ? offsets[1] : 0, count = counts ? counts[1] : 0;
    TIFFClose(tif);
    size_t n = 0;
    unsigned char *bytes = slurp(path, &n);
    PB_CHECK(bytes && count > 80 && offset + count <= n);
    if (!bytes || count <= 80 || offset + count > n) {
        free(bytes);
        return;
    }
    for (size_t i = 0; i < 64; i++)
        bytes[offset + (count - 64) / 2 + i] ^= 0x10;
    spit(path, bytes, n);
    free(bytes);
    pb_texture *t = NULL;
    pb_error err;
    float tile[16 * 16 * 3];
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
    if (!t)
        return;
    PB_CHECK(pb_texture_read_tile(t, 0, 1, 0, tile, 16 * 16 * 3, &err) == PB_ERR_CORRUPT);
    PB_CHECK_STR_CONTAINS(err.where, "tile (1, 0), level 0");
    PB_CHECK(pb_texture_read_tile(t, 0, 0, 0, tile, 16 * 16 * 3, &err) == PB_OK);
    pb_texture_close(t);
}

/* zip_level reaches both writers (level 9 files are smaller than level 1
 * files of the same smooth image, and both read back the same values), a
 * level out of 0..9 and unknown flags are refused, and NO_SYNC writes a
 * complete file. */
static size_t file_size(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 ? (size_t)st.st_size : 0;
}

static void zip_levels(pb_texture_format format)
{
    const uint32_t w = 128, h = 128, nc = 3;
    float *level = malloc((size_t)w * h * nc * sizeof(float));
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++)
            for (uint32_t c = 0; c < nc; c++)
                level[((size_t)y * w + x) * nc + c] =
                    (float)(sin(x * 0.05 + c) * cos(y * 0.07) * 0.5 + 0.5);
    const float *levels[1] = {level};
    pb_texture_desc d = {0};
    d.format = format;
    d.channel_count = nc;
    d.width = w;
    d.height = h;
    d.level_count = 1;
    pb_error err;
    char path[3][512], name[64];
    static const int zip[3] = {1, 9, 1};
    for (int i = 0; i < 3; i++) {
        snprintf(name, sizeof name, "zip%d_%d.%s", zip[i], i, fmt_ext(format));
        test_path(path[i], sizeof path[i], name);
        d.zip_level = zip[i];
        d.flags = i == 2 ? PB_TEXTURE_WRITE_NO_SYNC : 0;
        PB_CHECK(pb_texture_write(path[i], &d, levels, &err) == PB_OK);
    }
    size_t s1 = file_size(path[0]), s9 = file_size(path[1]);
    fprintf(stderr, "  %s: zip level 1 %zu bytes, level 9 %zu bytes\n", fmt_ext(format), s1, s9);
    PB_CHECK(s9 > 0 && s9 < s1);
    PB_CHECK(file_size(path[2]) == s1); /* NO_SYNC: the same bytes */
    float *back[3];
    for (int i = 0; i < 3; i++) {
        back[i] = malloc((size_t)w * h * nc * sizeof(float));
        pb_texture *t = NULL;
        PB_CHECK(pb_texture_open(path[i], NULL, &t, &err) == PB_OK);
        PB_CHECK(t && pb_texture_read_level(t, 0, back[i], (size_t)w * h * nc, &err) == PB_OK);
        pb_texture_close(t);
    }
    PB_CHECK(memcmp(back[0], back[1], (size_t)w * h * nc * sizeof(float)) == 0);
    PB_CHECK(memcmp(back[0], back[2], (size_t)w * h * nc * sizeof(float)) == 0);
    for (int i = 0; i < 3; i++)
        free(back[i]);
    d.zip_level = 10;
    d.flags = 0;
    PB_CHECK(pb_texture_write(path[0], &d, levels, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK_STR_CONTAINS(err.message, "zip level 10");
    d.zip_level = 0;
    d.flags = 0x80;
    PB_CHECK(pb_texture_write(path[0], &d, levels, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK_STR_CONTAINS(err.message, "unknown writer flags");
    free(level);
}

PB_TEST(zip_levels_tiff)
{
    zip_levels(PB_TEXTURE_TIFF);
}
PB_TEST(zip_levels_exr)
{
    zip_levels(PB_TEXTURE_EXR);
}

/* A file of the current format version never reads without its tile
 * checksums: with every checksum key gone (a damaged or rewritten
 * description), overlapping or damaged tiles would read back wrong values
 * without an error.  The open fails naming the file and the level; the same
 * bytes marked version 1 (from before checksums) still open. */
static void refuses_without_checksums(pb_texture_format format, const char *says)
{
    char path[512];
    test_path(path, sizeof path, format == PB_TEXTURE_TIFF ? "nocrc.tx" : "nocrc.exr");
    write_simple(path, format, 3);
    size_t n = 0;
    unsigned char *bytes = slurp(path, &n);
    PB_CHECK(bytes != NULL);
    if (!bytes)
        return;
    PB_CHECK(strip_checksums(bytes, n) >= 1);
    spit(path, bytes, n);
    pb_texture *t = NULL;
    pb_error err;
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_ERR_CORRUPT);
    PB_CHECK(t == NULL);
    PB_CHECK_STR_CONTAINS(err.file, format == PB_TEXTURE_TIFF ? "nocrc.tx" : "nocrc.exr");
    PB_CHECK_STR_CONTAINS(err.message, says);
    pb_texture_close(t);
    t = NULL;
    PB_CHECK(set_format_version(bytes, n, format, 1) == 1);
    spit(path, bytes, n);
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
    if (t) {
        PB_CHECK(pb_texture_get_info(t)->version == 1);
        float tile[16 * 16 * 3];
        PB_CHECK(pb_texture_read_tile(t, 0, 0, 0, tile, sizeof tile / sizeof tile[0], &err) ==
                 PB_OK);
    }
    pb_texture_close(t);
    free(bytes);
}

PB_TEST(hardening_crc_stripped_tiff)
{
    refuses_without_checksums(
        PB_TEXTURE_TIFF,
        "level 0 carries no tile checksums, which texture format version 2 requires");
}

PB_TEST(hardening_crc_stripped_exr)
{
    refuses_without_checksums(
        PB_TEXTURE_EXR,
        "the file carries no tile checksums, which texture format version 2 requires");
}
