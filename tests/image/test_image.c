/* Paint image reading and writing: round trips of every format, bit depth
 * and channel count we write; files written independently with libpng and
 * libtiff directly (16-bit normalisation, palette, separate planes,
 * min-is-white); tiled and mipmapped EXR written by OpenImageIO; our files
 * checked by OpenImageIO (oiiotool --info -v and --dumpdata); sRGB against
 * the formula; every truncation of a file of each format; hostile headers. */
#define _POSIX_C_SOURCE 200809L
#include "paintbake/image.h"

#include "test_util.h"

#include <png.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>

/* ---- helpers ---------------------------------------------------------- */

static const char *test_path(const char *name)
{
    static char buf[8][1024];
    static int slot;
    char *p = buf[slot++ % 8];
    snprintf(p, 1024, "%s/%s", PB_IMAGE_TEST_DIR, name);
    return p;
}

/* An exactly representable test value: k / denom for a pattern k. */
static float pattern(uint32_t x, uint32_t y, uint32_t c, uint32_t denom)
{
    uint32_t k = (x * 7u + y * 13u + c * 29u + x * y) % (denom + 1u);
    return (float)k / (float)denom;
}

static pb_image *make_image(uint32_t w, uint32_t h, uint32_t nc, uint32_t denom)
{
    pb_image *img = NULL;
    pb_error err;
    if (pb_image_create(w, h, nc, &img, &err) != PB_OK)
        return NULL;
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++)
            for (uint32_t c = 0; c < nc; c++)
                img->pixels[((size_t)y * w + x) * nc + c] = pattern(x, y, c, denom);
    return img;
}

/* Number of samples that differ (exact float comparison). */
static size_t count_differences(const pb_image *a, const pb_image *b)
{
    if (a->width != b->width || a->height != b->height || a->channels != b->channels)
        return (size_t)-1;
    size_t n = (size_t)a->width * a->height * a->channels, diff = 0;
    for (size_t i = 0; i < n; i++)
        if (a->pixels[i] != b->pixels[i]) {
            if (diff < 3)
                fprintf(stderr, "  sample %zu: %.9g != %.9g\n", i, a->pixels[i], b->pixels[i]);
            diff++;
        }
    return diff;
}

static long file_size(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return -1;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fclose(f);
    return n;
}

static unsigned char *slurp(const char *path, long *size)
{
    *size = file_size(path);
    if (*size < 0)
        return NULL;
    unsigned char *data = malloc((size_t)*size + 1);
    FILE *f = fopen(path, "rb");
    if (!f || !data || fread(data, 1, (size_t)*size, f) != (size_t)*size) {
        if (f)
            fclose(f);
        free(data);
        return NULL;
    }
    fclose(f);
    return data;
}

static int spit(const char *path, const unsigned char *data, size_t size)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return 0;
    int ok = fwrite(data, 1, size, f) == size;
    return fclose(f) == 0 && ok;
}

/* Reads `path` and checks it equals `expect` exactly. */
static void check_reads_as(const char *path, const pb_image *expect)
{
    pb_image *got = NULL;
    pb_error err;
    pb_result r = pb_image_read(path, NULL, &got, &err);
    if (r != PB_OK) {
        char buf[2048];
        fprintf(stderr, "  read failed: %s\n", pb_error_format(&err, buf, sizeof buf));
    }
    PB_CHECK(r == PB_OK);
    if (got) {
        PB_CHECK(got->width == expect->width && got->height == expect->height);
        PB_CHECK(got->channels == expect->channels);
        PB_CHECK(count_differences(got, expect) == 0);
    }
    pb_image_destroy(got);
}

/* Runs a shell command and returns its stdout (malloc'ed) or NULL. */
static char *run_capture(const char *cmd, int *status)
{
    FILE *p = popen(cmd, "r");
    if (!p)
        return NULL;
    size_t cap = 4096, len = 0;
    char *out = malloc(cap);
    size_t n;
    while (out && (n = fread(out + len, 1, cap - len - 1, p)) > 0) {
        len += n;
        if (cap - len < 2) {
            char *bigger = realloc(out, cap * 2);
            if (!bigger) {
                free(out);
                out = NULL;
                break;
            }
            out = bigger;
            cap *= 2;
        }
    }
    int st = pclose(p);
    if (status)
        *status = st;
    if (out)
        out[len] = '\0';
    return out;
}

static void require_oiiotool(void)
{
    int st = 0;
    char *out = run_capture("oiiotool --version 2>/dev/null", &st);
    int ok = out && st == 0 && out[0] != '\0';
    free(out);
    if (!ok) {
        fprintf(stderr, "SKIP: oiiotool (openimageio-tools) is not installed\n");
        exit(77);
    }
}

/* Pixel values of a file as oiiotool --dumpdata prints them, into `vals`
 * (w*h*nc floats).  Returns the number of values parsed. */
static size_t oiio_dump(const char *path, const char *options, float *vals, size_t max)
{
    char cmd[1400];
    snprintf(cmd, sizeof cmd, "oiiotool %s --dumpdata '%s' 2>&1", options, path);
    char *out = run_capture(cmd, NULL);
    if (!out)
        return 0;
    size_t n = 0;
    for (char *line = strtok(out, "\n"); line; line = strtok(NULL, "\n")) {
        char *colon = strstr(line, "Pixel (");
        if (!colon || !(colon = strchr(colon, ':')))
            continue;
        /* integer files print "0 29 58 (0 0.00044 0.00088)": take the normalised part */
        char *paren = strchr(colon, '(');
        char *p = paren ? paren + 1 : colon + 1, *end;
        for (;;) {
            double v = strtod(p, &end);
            if (end == p)
                break;
            if (n < max)
                vals[n] = (float)v;
            n++;
            p = end;
        }
    }
    free(out);
    return n;
}

static char *oiio_info(const char *path)
{
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "oiiotool --info -v '%s' 2>&1", path);
    return run_capture(cmd, NULL);
}

/* ---- PNG -------------------------------------------------------------- */

static void png_roundtrip(int bits)
{
    for (uint32_t nc = 1; nc <= 4; nc++) {
        uint32_t denom = bits == 16 ? 65535u : 255u;
        pb_image *img = make_image(37, 11, nc, denom);
        char name[64];
        snprintf(name, sizeof name, "rt_%d_%u.png", bits, nc);
        const char *path = test_path(name);
        pb_error err;
        PB_CHECK(pb_image_write_png(path, img, bits, 0, &err) == PB_OK);
        check_reads_as(path, img);
        pb_image_destroy(img);
    }
}

PB_TEST(png_roundtrip_8bit)
{
    png_roundtrip(8);
}
PB_TEST(png_roundtrip_16bit)
{
    png_roundtrip(16);
}

/* Writes a PNG with libpng directly (the independent writer). */
static int png_interlace = PNG_INTERLACE_NONE;

static int write_png_direct(const char *path, uint32_t w, uint32_t h, int depth, int color,
                            const unsigned char *rows, size_t rowbytes, const png_color *palette,
                            int palette_count, const unsigned char *trans, int trans_count)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return 0;
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png_create_info_struct(png);
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        fclose(f);
        return 0;
    }
    png_init_io(png, f);
    png_set_IHDR(png, info, w, h, depth, color, png_interlace, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    if (palette)
        png_set_PLTE(png, info, palette, palette_count);
    if (trans)
        png_set_tRNS(png, info, trans, trans_count, NULL);
    png_write_info(png, info);
    int passes = png_set_interlace_handling(png);
    for (int pass = 0; pass < passes; pass++)
        for (uint32_t y = 0; y < h; y++)
            png_write_row(png, rows + y * rowbytes);
    png_write_end(png, info);
    png_destroy_write_struct(&png, &info);
    return fclose(f) == 0;
}

PB_TEST(png_16bit_normalisation)
{
    /* Big-endian 16-bit gray: 65535 -> 1.0, 0 -> 0, 32768 -> 32768/65535, 1 -> 1/65535. */
    const unsigned char rows[8] = {0xff, 0xff, 0x00, 0x00, 0x80, 0x00, 0x00, 0x01};
    const char *path = test_path("norm16.png");
    PB_CHECK(write_png_direct(path, 4, 1, 16, PNG_COLOR_TYPE_GRAY, rows, 8, NULL, 0, NULL, 0));
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_read(path, NULL, &img, &err) == PB_OK);
    if (img) {
        PB_CHECK(img->channels == 1 && img->width == 4 && img->height == 1);
        PB_CHECK(img->pixels[0] == 1.0f);
        PB_CHECK(img->pixels[1] == 0.0f);
        PB_CHECK_NEAR(img->pixels[2], 32768.0 / 65535.0, 1e-7);
        PB_CHECK_NEAR(img->pixels[3], 1.0 / 65535.0, 1e-10);
    }
    pb_image_destroy(img);
}

PB_TEST(png_palette_and_low_bit_depth)
{
    /* 2-bit palette with transparency -> RGBA; 1-bit gray -> 0/1. */
    const png_color pal[3] = {{255, 0, 0}, {0, 128, 0}, {0, 0, 51}};
    const unsigned char trans[3] = {255, 0, 102};
    const unsigned char prow[1] = {(0 << 6) | (1 << 4) | (2 << 2) | 0}; /* indices 0,1,2,0 */
    const char *path = test_path("palette.png");
    PB_CHECK(write_png_direct(path, 4, 1, 2, PNG_COLOR_TYPE_PALETTE, prow, 1, pal, 3, trans, 3));
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_read(path, NULL, &img, &err) == PB_OK);
    if (img) {
        PB_CHECK(img->channels == 4);
        const float expect[16] = {
            1, 0, 0, 1, 0, 128 / 255.0f, 0, 0, 0, 0, 51 / 255.0f, 102 / 255.0f, 1, 0, 0, 1};
        for (int i = 0; i < 16; i++)
            PB_CHECK_NEAR(img->pixels[i], expect[i], 1e-7);
    }
    pb_image_destroy(img);

    const unsigned char grow[1] = {0xa0}; /* 1,0,1,0 */
    path = test_path("gray1.png");
    PB_CHECK(write_png_direct(path, 4, 1, 1, PNG_COLOR_TYPE_GRAY, grow, 1, NULL, 0, NULL, 0));
    PB_CHECK(pb_image_read(path, NULL, &img, &err) == PB_OK);
    if (img) {
        PB_CHECK(img->channels == 1);
        PB_CHECK(img->pixels[0] == 1.0f && img->pixels[1] == 0.0f && img->pixels[2] == 1.0f &&
                 img->pixels[3] == 0.0f);
    }
    pb_image_destroy(img);
}

PB_TEST(png_interlaced_16bit_rgba)
{
    enum { W = 11, H = 7 };
    unsigned char rows[H][W * 8];
    for (int y = 0; y < H; y++)
        for (int i = 0; i < W * 4; i++) {
            unsigned v = (unsigned)(y * 9157 + i * 1231) & 0xffffu;
            rows[y][2 * i] = (unsigned char)(v >> 8);
            rows[y][2 * i + 1] = (unsigned char)(v & 0xff);
        }
    const char *path = test_path("adam7.png");
    png_interlace = PNG_INTERLACE_ADAM7;
    int ok = write_png_direct(path, W, H, 16, PNG_COLOR_TYPE_RGB_ALPHA, &rows[0][0], W * 8, NULL, 0,
                              NULL, 0);
    png_interlace = PNG_INTERLACE_NONE;
    PB_CHECK(ok);
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_read(path, NULL, &img, &err) == PB_OK);
    if (img) {
        PB_CHECK(img->channels == 4 && img->width == W && img->height == H);
        size_t bad = 0;
        for (int y = 0; y < H; y++)
            for (int i = 0; i < W * 4; i++) {
                unsigned v = (unsigned)(y * 9157 + i * 1231) & 0xffffu;
                bad += img->pixels[y * W * 4 + i] != (float)v / 65535.0f;
            }
        PB_CHECK(bad == 0);
    }
    pb_image_destroy(img);
}

PB_TEST(png_encode_srgb)
{
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_create(3, 1, 2, &img, &err) == PB_OK);
    const float lin[3] = {0.0f, 0.214041144f, 1.0f}; /* sRGB 0, 0.5, 1 */
    for (int i = 0; i < 3; i++) {
        img->pixels[2 * i] = lin[i];
        img->pixels[2 * i + 1] = 0.5f; /* alpha is not encoded */
    }
    const char *path = test_path("srgb.png");
    PB_CHECK(pb_image_write_png(path, img, 8, 1, &err) == PB_OK);
    pb_image *got = NULL;
    PB_CHECK(pb_image_read(path, NULL, &got, &err) == PB_OK);
    if (got) {
        PB_CHECK(got->pixels[0] == 0.0f);
        PB_CHECK(got->pixels[2] == 128.0f / 255.0f); /* 0.5 * 255 + 0.5 = 128 */
        PB_CHECK(got->pixels[4] == 1.0f);
        PB_CHECK(got->pixels[1] == 128.0f / 255.0f);
    }
    pb_image_destroy(img);
    pb_image_destroy(got);
}

/* ---- TIFF ------------------------------------------------------------- */

static void tiff_roundtrip(int bits, int tiled)
{
    for (uint32_t nc = 1; nc <= 4; nc++) {
        uint32_t denom = bits == 16 ? 65535u : bits == 8 ? 255u : 1000u;
        pb_image *img = make_image(37, 21, nc, denom);
        if (bits == 32) /* floats outside [0,1] survive too */
            img->pixels[0] = -3.25f, img->pixels[1] = 1e6f;
        char name[64];
        snprintf(name, sizeof name, "rt_%d_%d_%u.tif", bits, tiled, nc);
        const char *path = test_path(name);
        pb_error err;
        PB_CHECK(pb_image_write_tiff(path, img, bits, tiled, &err) == PB_OK);
        check_reads_as(path, img);
        pb_image_destroy(img);
    }
}

PB_TEST(tiff_roundtrip_8bit_strips)
{
    tiff_roundtrip(8, 0);
}
PB_TEST(tiff_roundtrip_8bit_tiles)
{
    tiff_roundtrip(8, 1);
}
PB_TEST(tiff_roundtrip_16bit_strips)
{
    tiff_roundtrip(16, 0);
}
PB_TEST(tiff_roundtrip_16bit_tiles)
{
    tiff_roundtrip(16, 1);
}
PB_TEST(tiff_roundtrip_float_strips)
{
    tiff_roundtrip(32, 0);
}
PB_TEST(tiff_roundtrip_float_tiles)
{
    tiff_roundtrip(32, 1);
}

/* Writes a TIFF with libtiff directly: separate planes (one sample per
 * plane) when `separate`, tiles of 16x16 when `tiled`. */
static const char *tiff_direct_mode = "w";
static uint16_t tiff_direct_extra = EXTRASAMPLE_UNASSALPHA;

static int write_tiff_direct(const char *path, const pb_image *img, int bits, int separate,
                             int tiled, int photometric)
{
    TIFF *tif = TIFFOpen(path, tiff_direct_mode);
    if (!tif)
        return 0;
    uint32_t w = img->width, h = img->height, nc = img->channels;
    TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, w);
    TIFFSetField(tif, TIFFTAG_IMAGELENGTH, h);
    TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)nc);
    TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, (uint16_t)bits);
    TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT,
                 (uint16_t)(bits == 32 ? SAMPLEFORMAT_IEEEFP : SAMPLEFORMAT_UINT));
    TIFFSetField(tif, TIFFTAG_PLANARCONFIG,
                 (uint16_t)(separate ? PLANARCONFIG_SEPARATE : PLANARCONFIG_CONTIG));
    TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, (uint16_t)photometric);
    TIFFSetField(tif, TIFFTAG_COMPRESSION, (uint16_t)COMPRESSION_LZW);
    if (nc == 2 || nc == 4) {
        uint16_t extra = tiff_direct_extra;
        TIFFSetField(tif, TIFFTAG_EXTRASAMPLES, (uint16_t)1, &extra);
    }
    uint32_t bw = tiled ? 16 : w, bh = tiled ? 16 : 3;
    if (tiled) {
        TIFFSetField(tif, TIFFTAG_TILEWIDTH, bw);
        TIFFSetField(tif, TIFFTAG_TILELENGTH, bh);
    } else {
        TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, bh);
    }
    uint32_t spp = separate ? 1 : nc, planes = separate ? nc : 1;
    size_t bps = (size_t)bits / 8;
    unsigned char *buf = calloc((size_t)bw * bh * spp, bps);
    int ok = buf != NULL;
    for (uint32_t p = 0; p < planes && ok; p++)
        for (uint32_t y0 = 0; y0 < h && ok; y0 += bh)
            for (uint32_t x0 = 0; x0 < w && ok; x0 += bw) {
                uint32_t rows = tiled ? bh : (y0 + bh > h ? h - y0 : bh);
                memset(buf, 0, (size_t)bw * bh * spp * bps);
                for (uint32_t y = 0; y < rows && y0 + y < h; y++)
                    for (uint32_t x = 0; x < bw && x0 + x < w; x++)
                        for (uint32_t s = 0; s < spp; s++) {
                            uint32_t c = separate ? p : s;
                            float v = img->pixels[((size_t)(y0 + y) * w + x0 + x) * nc + c];
                            size_t o = (((size_t)y * bw + x) * spp + s) * bps;
                            if (bits == 8) {
                                buf[o] = (unsigned char)(v * 255.0f + 0.5f);
                            } else if (bits == 16) {
                                uint16_t q = (uint16_t)(v * 65535.0f + 0.5f);
                                memcpy(buf + o, &q, 2);
                            } else {
                                memcpy(buf + o, &v, 4);
                            }
                        }
                if (tiled) {
                    ok = TIFFWriteTile(tif, buf, x0, y0, 0, (uint16_t)p) >= 0;
                } else {
                    uint32_t strip = p * ((h + bh - 1) / bh) + y0 / bh;
                    ok = TIFFWriteEncodedStrip(tif, strip, buf, (tmsize_t)(w * rows * spp * bps)) >=
                         0;
                }
            }
    free(buf);
    TIFFClose(tif);
    return ok;
}

PB_TEST(tiff_separate_planes_written_by_libtiff)
{
    struct {
        int bits, tiled;
        uint32_t nc;
    } cases[] = {{8, 0, 3}, {16, 0, 4}, {32, 0, 2}, {8, 1, 4}, {16, 1, 3}, {32, 1, 4}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        uint32_t denom = cases[i].bits == 16 ? 65535u : cases[i].bits == 8 ? 255u : 4096u;
        pb_image *img = make_image(35, 19, cases[i].nc, denom);
        char name[64];
        snprintf(name, sizeof name, "sep_%d_%d_%u.tif", cases[i].bits, cases[i].tiled, cases[i].nc);
        const char *path = test_path(name);
        int photo = cases[i].nc >= 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK;
        PB_CHECK(write_tiff_direct(path, img, cases[i].bits, 1, cases[i].tiled, photo));
        check_reads_as(path, img);
        /* and the same contiguous, written by libtiff, little and big endian */
        PB_CHECK(write_tiff_direct(path, img, cases[i].bits, 0, cases[i].tiled, photo));
        check_reads_as(path, img);
        tiff_direct_mode = "wb";
        PB_CHECK(write_tiff_direct(path, img, cases[i].bits, 1, cases[i].tiled, photo));
        tiff_direct_mode = "w";
        check_reads_as(path, img);
        pb_image_destroy(img);
    }
}

PB_TEST(tiff_16bit_normalisation_and_miniswhite)
{
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_create(3, 1, 1, &img, &err) == PB_OK);
    img->pixels[0] = 1.0f;
    img->pixels[1] = 0.0f;
    img->pixels[2] = 32768.0f / 65535.0f;
    const char *path = test_path("norm16.tif");
    PB_CHECK(write_tiff_direct(path, img, 16, 0, 0, PHOTOMETRIC_MINISBLACK));
    pb_image *got = NULL;
    PB_CHECK(pb_image_read(path, NULL, &got, &err) == PB_OK);
    if (got) {
        PB_CHECK(got->pixels[0] == 1.0f); /* 65535 */
        PB_CHECK(got->pixels[1] == 0.0f);
        PB_CHECK_NEAR(got->pixels[2], 32768.0 / 65535.0, 1e-7);
    }
    pb_image_destroy(got);
    /* min-is-white: stored 65535 means black */
    PB_CHECK(write_tiff_direct(path, img, 16, 0, 0, PHOTOMETRIC_MINISWHITE));
    PB_CHECK(pb_image_read(path, NULL, &got, &err) == PB_OK);
    if (got) {
        PB_CHECK(got->pixels[0] == 0.0f);
        PB_CHECK(got->pixels[1] == 1.0f);
    }
    pb_image_destroy(got);
    pb_image_destroy(img);
}

PB_TEST(tiff_associated_alpha_is_divided_out)
{
    /* Stored premultiplied (0.25, 0.125, 0.5) with alpha 0.5 -> straight (0.5, 0.25, 1). */
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_create(2, 1, 4, &img, &err) == PB_OK);
    const float stored[8] = {0.25f, 0.125f, 0.5f, 0.5f, 0.0f, 0.0f, 0.0f, 0.0f};
    memcpy(img->pixels, stored, sizeof stored);
    const char *path = test_path("assoc.tif");
    tiff_direct_extra = EXTRASAMPLE_ASSOCALPHA;
    PB_CHECK(write_tiff_direct(path, img, 32, 0, 0, PHOTOMETRIC_RGB));
    tiff_direct_extra = EXTRASAMPLE_UNASSALPHA;
    pb_image *got = NULL;
    PB_CHECK(pb_image_read(path, NULL, &got, &err) == PB_OK);
    if (got) {
        const float expect[8] = {0.5f, 0.25f, 1.0f, 0.5f, 0.0f, 0.0f, 0.0f, 0.0f};
        for (int i = 0; i < 8; i++)
            PB_CHECK(got->pixels[i] == expect[i]);
    }
    pb_image_destroy(got);
    pb_image_destroy(img);
}

/* ---- OpenEXR ---------------------------------------------------------- */

static void exr_roundtrip(int half, uint32_t w, uint32_t h)
{
    for (uint32_t nc = 1; nc <= 4; nc++) {
        /* k/1024 with k <= 2048 is exact in half */
        pb_image *img = make_image(w, h, nc, half ? 1024u : 1000u);
        if (!half)
            img->pixels[0] = -7.125e-3f, img->pixels[nc] = 12345.678f;
        if (nc == 2 || nc == 4) /* powers of two: premultiplying is exact, even in half */
            for (size_t i = 0; i < (size_t)w * h; i++)
                img->pixels[i * nc + nc - 1] = 1.0f / (float)(1u << (i % 4));
        char name[64];
        snprintf(name, sizeof name, "rt_%s_%ux%u_%u.exr", half ? "half" : "float", w, h, nc);
        const char *path = test_path(name);
        pb_error err;
        PB_CHECK(pb_image_write_exr(path, img, half, &err) == PB_OK);
        check_reads_as(path, img);
        pb_image_destroy(img);
    }
}

PB_TEST(exr_roundtrip_half)
{
    exr_roundtrip(1, 37, 45);
}
PB_TEST(exr_roundtrip_float)
{
    exr_roundtrip(0, 37, 45);
}
PB_TEST(exr_roundtrip_tiny) /* chunks whose zlib output is not smaller than the data */
{
    exr_roundtrip(1, 1, 1);
    exr_roundtrip(1, 2, 2);
    exr_roundtrip(0, 3, 1);
}

PB_TEST(exr_straight_alpha)
{
    /* Arbitrary alpha: the file holds colour * alpha (oiio_reads_our_exr
     * checks the stored values), and reading gives the straight colour back
     * to within float rounding. */
    pb_image *img = make_image(9, 5, 4, 1000);
    const char *path = test_path("alpha.exr");
    pb_error err;
    PB_CHECK(pb_image_write_exr(path, img, 0, &err) == PB_OK);
    pb_image *got = NULL;
    PB_CHECK(pb_image_read(path, NULL, &got, &err) == PB_OK);
    if (got) {
        size_t bad = 0;
        for (size_t i = 0; i < 9 * 5 * 4; i++) {
            float a = img->pixels[(i / 4) * 4 + 3];
            if (a > 0.0f)
                bad += fabsf(got->pixels[i] - img->pixels[i]) > 1e-6f * (1.0f + 1.0f / a);
        }
        PB_CHECK(bad == 0);
    }
    pb_image_destroy(got);
    pb_image_destroy(img);
}

PB_TEST(exr_noise_roundtrip) /* incompressible chunks: stored raw */
{
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_create(64, 40, 3, &img, &err) == PB_OK);
    uint32_t s = 12345;
    for (size_t i = 0; i < (size_t)64 * 40 * 3; i++) {
        s = s * 1664525u + 1013904223u;
        img->pixels[i] = (float)(s >> 8) / 16777216.0f;
    }
    const char *path = test_path("noise.exr");
    PB_CHECK(pb_image_write_exr(path, img, 0, &err) == PB_OK);
    check_reads_as(path, img);
    pb_image_destroy(img);
}

/* ---- checks by OpenImageIO ------------------------------------------- */

PB_TEST(oiio_reads_our_exr)
{
    require_oiiotool();
    pb_image *img = make_image(19, 7, 4, 1024);
    for (size_t i = 0; i < 19 * 7; i++)
        img->pixels[i * 4 + 3] = 1.0f / (float)(1u << (i % 3));
    const char *path = test_path("oiio_check.exr");
    pb_error err;
    PB_CHECK(pb_image_write_exr(path, img, 1, &err) == PB_OK);
    char *info = oiio_info(path);
    PB_CHECK_STR_CONTAINS(info, "19 x    7, 4 channel, half openexr");
    PB_CHECK_STR_CONTAINS(info, "channel list: R, G, B, A");
    free(info);
    float vals[19 * 7 * 4];
    PB_CHECK(oiio_dump(path, "", vals, 19 * 7 * 4) == 19 * 7 * 4);
    size_t bad = 0;
    for (size_t i = 0; i < 19 * 7 * 4; i++) { /* OIIO shows the stored, premultiplied colour */
        float a = img->pixels[(i / 4) * 4 + 3];
        float expect = i % 4 == 3 ? a : img->pixels[i] * a;
        bad += fabsf(vals[i] - expect) > 1e-6f;
    }
    PB_CHECK(bad == 0);
    pb_image_destroy(img);

    img = make_image(5, 3, 2, 1000);
    PB_CHECK(pb_image_write_exr(path, img, 0, &err) == PB_OK);
    info = oiio_info(path);
    PB_CHECK_STR_CONTAINS(info, "5 x    3, 2 channel, float openexr");
    PB_CHECK_STR_CONTAINS(info, "channel list: Y, A");
    free(info);
    pb_image_destroy(img);
}

PB_TEST(oiio_reads_our_tiff_and_png)
{
    require_oiiotool();
    pb_image *img = make_image(21, 18, 3, 65535);
    const char *path = test_path("oiio_check.tif");
    pb_error err;
    PB_CHECK(pb_image_write_tiff(path, img, 16, 1, &err) == PB_OK);
    char *info = oiio_info(path);
    PB_CHECK_STR_CONTAINS(info, "21 x   18, 3 channel, uint16 tiff");
    PB_CHECK_STR_CONTAINS(info, "tile size: 16 x 16");
    free(info);
    float vals[21 * 18 * 3];
    PB_CHECK(oiio_dump(path, "", vals, 21 * 18 * 3) == 21 * 18 * 3);
    size_t bad = 0;
    for (size_t i = 0; i < 21 * 18 * 3; i++)
        bad += fabsf(vals[i] - img->pixels[i]) > 1e-6f;
    PB_CHECK(bad == 0);

    PB_CHECK(pb_image_write_tiff(path, img, 32, 0, &err) == PB_OK);
    info = oiio_info(path);
    PB_CHECK_STR_CONTAINS(info, "21 x   18, 3 channel, float tiff");
    free(info);
    pb_image_destroy(img);

    img = make_image(6, 4, 4, 255);
    path = test_path("oiio_check.png");
    PB_CHECK(pb_image_write_png(path, img, 8, 0, &err) == PB_OK);
    info = oiio_info(path);
    PB_CHECK_STR_CONTAINS(info, "6 x    4, 4 channel, uint8 png");
    free(info);
    /* OIIO premultiplies PNG colour on read unless asked for the stored values */
    float pv[6 * 4 * 4];
    PB_CHECK(oiio_dump(path, "--iconfig oiio:UnassociatedAlpha 1", pv, 6 * 4 * 4) == 6 * 4 * 4);
    bad = 0;
    for (size_t i = 0; i < 6 * 4 * 4; i++)
        bad += fabsf(pv[i] - img->pixels[i]) > 1e-6f;
    PB_CHECK(bad == 0);
    pb_image_destroy(img);
}

PB_TEST(exr_tiled_and_mipmapped_written_by_oiio)
{
    require_oiiotool();
    pb_image *img = make_image(45, 30, 3, 1024);
    const char *src = test_path("oiio_src.exr");
    const char *tiled = test_path("oiio_tiled.exr");
    const char *tex = test_path("oiio_tex.exr");
    pb_error err;
    PB_CHECK(pb_image_write_exr(src, img, 1, &err) == PB_OK);
    char cmd[4096];
    snprintf(cmd, sizeof cmd,
             "oiiotool '%s' --tile 16 16 -o '%s' 2>&1 && oiiotool '%s' -otex '%s' 2>&1", src, tiled,
             src, tex);
    int st = 0;
    free(run_capture(cmd, &st));
    PB_CHECK(st == 0);
    char *info = oiio_info(tex);
    PB_CHECK_STR_CONTAINS(info, "MIP-map levels");
    free(info);
    check_reads_as(tiled, img);
    check_reads_as(tex, img);

    /* a data window not at the origin; one channel of another name; an
     * unsupported channel set */
    const char *moved = test_path("oiio_origin.exr");
    const char *single = test_path("oiio_single.exr");
    const char *uv = test_path("oiio_uv.exr");
    const char *extra = test_path("oiio_rgbz.exr");
    snprintf(cmd, sizeof cmd,
             "oiiotool '%s' --origin +10+20 -o '%s' 2>&1 && oiiotool '%s' --ch Z=G -o '%s' 2>&1 && "
             "oiiotool '%s' --ch U=R,V=G -o '%s' 2>&1 && oiiotool '%s' --ch R,G,B,Z=G -o '%s' 2>&1",
             src, moved, src, single, src, uv, src, extra);
    free(run_capture(cmd, &st));
    PB_CHECK(st == 0);
    check_reads_as(moved, img);
    check_reads_as(extra, img); /* an extra channel is ignored (Core 3.1.5 crashed on it) */
    pb_image *g = NULL;
    PB_CHECK(pb_image_read(single, NULL, &g, &err) == PB_OK);
    if (g) {
        PB_CHECK(g->channels == 1);
        size_t bad = 0;
        for (size_t i = 0; i < (size_t)45 * 30; i++)
            bad += g->pixels[i] != img->pixels[i * 3 + 1];
        PB_CHECK(bad == 0);
    }
    pb_image_destroy(g);
    PB_CHECK(pb_image_read(uv, NULL, &g, &err) == PB_ERR_UNSUPPORTED);
    PB_CHECK_STR_CONTAINS(err.message, "U,V");
    PB_CHECK(strcmp(err.file, uv) == 0);
    pb_image_destroy(img);
}

/* ---- sRGB ------------------------------------------------------------- */

static double srgb_to_linear_ref(double v)
{
    return v <= 0.04045 ? v / 12.92 : pow((v + 0.055) / 1.055, 2.4);
}

PB_TEST(srgb_formula)
{
    PB_CHECK(pb_srgb_to_linear(0.0f) == 0.0f);
    PB_CHECK_NEAR(pb_srgb_to_linear(1.0f), 1.0, 1e-7);
    PB_CHECK_NEAR(pb_srgb_to_linear(0.5f), 0.214041140, 1e-7);
    PB_CHECK_NEAR(pb_srgb_to_linear(0.04045f), 0.04045 / 12.92, 1e-9);
    PB_CHECK_NEAR(pb_srgb_to_linear(0.02f), 0.02 / 12.92, 1e-9);
    PB_CHECK_NEAR(pb_linear_to_srgb(0.18f), 0.461356129, 1e-6);
    PB_CHECK_NEAR(pb_linear_to_srgb(0.0031308f), 0.0031308 * 12.92, 1e-8);
    PB_CHECK_NEAR(pb_linear_to_srgb(1.0f), 1.0, 1e-7);
    for (int k = 0; k <= 255; k++) {
        float v = (float)k / 255.0f;
        PB_CHECK_NEAR(pb_srgb_to_linear(v), srgb_to_linear_ref(v), 2e-7);
        PB_CHECK_NEAR(pb_linear_to_srgb(pb_srgb_to_linear(v)), v, 2e-6);
    }
    /* in place, alpha untouched */
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_create(2, 1, 4, &img, &err) == PB_OK);
    for (int i = 0; i < 8; i++)
        img->pixels[i] = 0.5f;
    pb_image_srgb_to_linear(img, 3);
    PB_CHECK_NEAR(img->pixels[0], 0.214041140, 1e-7);
    PB_CHECK_NEAR(img->pixels[6], 0.214041140, 1e-7);
    PB_CHECK(img->pixels[3] == 0.5f && img->pixels[7] == 0.5f);
    pb_image_destroy(img);
}

/* ---- errors ----------------------------------------------------------- */

/* Every truncation of `path` fails cleanly with the file name, or (at most
 * `max_accepted` times) reads the exact original pixels; a few byte
 * corruptions never crash and fail with the file name if they fail. */
static void check_truncations(const char *path, const char *name, const pb_image *original,
                              size_t max_accepted)
{
    long size = 0;
    unsigned char *data = slurp(path, &size);
    PB_CHECK(data != NULL && size > 16);
    if (!data)
        return;
    const char *cut = test_path(name);
    size_t failures = 0, wrong_file = 0, accepted = 0, accepted_wrong = 0;
    for (long len = 0; len < size; len++) {
        PB_CHECK(spit(cut, data, (size_t)len));
        pb_image *img = NULL;
        pb_error err;
        pb_error_clear(&err);
        pb_result r = pb_image_read(cut, NULL, &img, &err);
        if (r == PB_OK) {
            /* only acceptable when nothing the image needs was cut (libtiff
             * drops an incomplete trailing tag such as Software) */
            accepted++;
            if (count_differences(img, original) != 0) {
                fprintf(stderr, "  truncated to %ld of %ld bytes read wrong pixels\n", len, size);
                accepted_wrong++;
            }
        } else {
            failures++;
            if (strcmp(err.file, cut) != 0 || err.message[0] == '\0')
                wrong_file++;
            PB_CHECK(img == NULL);
            PB_CHECK(r == PB_ERR_PARSE || r == PB_ERR_UNSUPPORTED);
        }
        pb_image_destroy(img);
    }
    fprintf(stderr, "  %zu of %ld truncations failed, %zu were read with every pixel intact\n",
            failures, size, accepted);
    PB_CHECK(accepted_wrong == 0);
    PB_CHECK(wrong_file == 0);
    PB_CHECK(failures + accepted == (size_t)size);
    PB_CHECK(accepted <= max_accepted);
    /* one example message, for the log */
    {
        PB_CHECK(spit(cut, data, (size_t)size * 2 / 3));
        pb_image *img = NULL;
        pb_error err;
        char buf[2048];
        PB_CHECK(pb_image_read(cut, NULL, &img, &err) != PB_OK);
        fprintf(stderr, "  e.g. %s\n", pb_error_format(&err, buf, sizeof buf));
        PB_CHECK_STR_CONTAINS(buf, name);
    }
    /* corruptions: every byte in turn; must not crash, a failure names the file */
    for (long at = 0; at < size; at++) {
        unsigned char saved = data[at];
        data[at] ^= 0x5a;
        PB_CHECK(spit(cut, data, (size_t)size));
        data[at] = saved;
        pb_image *img = NULL;
        pb_error err;
        if (pb_image_read(cut, NULL, &img, &err) != PB_OK)
            PB_CHECK(strcmp(err.file, cut) == 0);
        pb_image_destroy(img);
    }
    free(data);
}

PB_TEST(png_truncated_and_corrupt)
{
    pb_image *img = make_image(13, 9, 3, 255);
    const char *path = test_path("trunc_src.png");
    pb_error err;
    PB_CHECK(pb_image_write_png(path, img, 16, 0, &err) == PB_OK);
    check_truncations(path, "trunc.png", img, 0);
    pb_image_destroy(img);
}

PB_TEST(tiff_truncated_and_corrupt)
{
    pb_image *img = make_image(13, 9, 3, 65535);
    const char *path = test_path("trunc_src.tif");
    pb_error err;
    PB_CHECK(pb_image_write_tiff(path, img, 16, 0, &err) == PB_OK);
    check_truncations(path, "trunc.tif", img, 16);
    PB_CHECK(pb_image_write_tiff(path, img, 32, 1, &err) == PB_OK);
    check_truncations(path, "trunc_tiled.tif", img, 16);
    pb_image_destroy(img);
}

PB_TEST(exr_truncated_and_corrupt)
{
    pb_image *img = make_image(13, 37, 4, 1024);
    const char *path = test_path("trunc_src.exr");
    pb_error err;
    PB_CHECK(pb_image_write_exr(path, img, 1, &err) == PB_OK);
    check_truncations(path, "trunc.exr", img, 0);
    pb_image_destroy(img);
}

PB_TEST(missing_and_unknown_files)
{
    pb_image *img = NULL;
    pb_error err;
    const char *missing = test_path("does_not_exist.png");
    PB_CHECK(pb_image_read(missing, NULL, &img, &err) == PB_ERR_IO);
    PB_CHECK(strcmp(err.file, missing) == 0);
    PB_CHECK(img == NULL);
    const char *junk = test_path("junk.png");
    PB_CHECK(spit(junk, (const unsigned char *)"GIF89a this is not a paint image", 32));
    PB_CHECK(pb_image_read(junk, NULL, &img, &err) == PB_ERR_UNSUPPORTED);
    PB_CHECK(strcmp(err.file, junk) == 0);
    PB_CHECK_STR_CONTAINS(err.message, "not a PNG, TIFF or OpenEXR");
}

static uint32_t crc32_bytes(const unsigned char *p, size_t n)
{
    uint32_t crc = 0xffffffffu;
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        for (int k = 0; k < 8; k++)
            crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

static void put_be32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v >> 24), p[1] = (unsigned char)(v >> 16);
    p[2] = (unsigned char)(v >> 8), p[3] = (unsigned char)v;
}

PB_TEST(png_oversized_header)
{
    /* signature + IHDR of 100000 x 100000 RGBA16 (a 320 GB float image) + IEND */
    unsigned char f[8 + 25 + 12] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    unsigned char *ihdr = f + 8;
    put_be32(ihdr, 13);
    memcpy(ihdr + 4, "IHDR", 4);
    put_be32(ihdr + 8, 100000);
    put_be32(ihdr + 12, 100000);
    ihdr[16] = 16, ihdr[17] = 6, ihdr[18] = 0, ihdr[19] = 0, ihdr[20] = 0;
    put_be32(ihdr + 21, crc32_bytes(ihdr + 4, 17));
    unsigned char *iend = f + 33;
    put_be32(iend, 0);
    memcpy(iend + 4, "IEND", 4);
    put_be32(iend + 8, crc32_bytes(iend + 4, 4));
    const char *path = test_path("huge.png");
    PB_CHECK(spit(path, f, sizeof f));
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_read(path, NULL, &img, &err) == PB_ERR_LIMIT);
    PB_CHECK(strcmp(err.file, path) == 0);
    PB_CHECK_STR_CONTAINS(err.message, "100000x100000");
    /* and a small real file over a small limit */
    pb_image *small = make_image(40, 30, 1, 255);
    PB_CHECK(pb_image_write_png(path, small, 8, 0, &err) == PB_OK);
    pb_image_read_options opt = {.max_pixels = 1199};
    PB_CHECK(pb_image_read(path, &opt, &img, &err) == PB_ERR_LIMIT);
    opt.max_pixels = 1200;
    PB_CHECK(pb_image_read(path, &opt, &img, &err) == PB_OK);
    pb_image_destroy(img);
    pb_image_destroy(small);
}

static void put_le16(unsigned char *p, uint16_t v)
{
    p[0] = (unsigned char)v, p[1] = (unsigned char)(v >> 8);
}
static void put_le32(unsigned char *p, uint32_t v)
{
    put_le16(p, (uint16_t)v);
    put_le16(p + 2, (uint16_t)(v >> 16));
}

static void tiff_entry(unsigned char *e, uint16_t tag, uint16_t type, uint32_t value)
{
    put_le16(e, tag);
    put_le16(e + 2, type);
    put_le32(e + 4, 1);
    if (type == 3)
        put_le16(e + 8, (uint16_t)value), put_le16(e + 10, 0);
    else
        put_le32(e + 8, value);
}

PB_TEST(tiff_oversized_header)
{
    const uint32_t sizes[2] = {70000u, 0xffffffffu}; /* 4.9e9 pixels; and an overflowing product */
    for (int k = 0; k < 2; k++) {
        unsigned char f[8 + 2 + 10 * 12 + 4 + 16] = {'I', 'I', 42, 0};
        put_le32(f + 4, 8);
        put_le16(f + 8, 10);
        unsigned char *e = f + 10;
        tiff_entry(e + 0 * 12, 256, 4, sizes[k]);      /* ImageWidth */
        tiff_entry(e + 1 * 12, 257, 4, sizes[k]);      /* ImageLength */
        tiff_entry(e + 2 * 12, 258, 3, 16);            /* BitsPerSample */
        tiff_entry(e + 3 * 12, 259, 3, 1);             /* Compression none */
        tiff_entry(e + 4 * 12, 262, 3, 1);             /* MinIsBlack */
        tiff_entry(e + 5 * 12, 273, 4, sizeof f - 16); /* StripOffsets */
        tiff_entry(e + 6 * 12, 277, 3, 1);             /* SamplesPerPixel */
        tiff_entry(e + 7 * 12, 278, 4, sizes[k]);      /* RowsPerStrip */
        tiff_entry(e + 8 * 12, 279, 4, 16);            /* StripByteCounts */
        tiff_entry(e + 9 * 12, 284, 3, 1);             /* PlanarConfig */
        put_le32(e + 10 * 12, 0);                      /* no next IFD */
        const char *path = test_path("huge.tif");
        PB_CHECK(spit(path, f, sizeof f));
        pb_image *img = NULL;
        pb_error err;
        pb_result r = pb_image_read(path, NULL, &img, &err);
        if (r != PB_ERR_LIMIT)
            fprintf(stderr, "  got %s: %s\n", pb_result_string(r), err.message);
        PB_CHECK(r == PB_ERR_LIMIT);
        PB_CHECK(strcmp(err.file, path) == 0);
        PB_CHECK(img == NULL);
    }
}

PB_TEST(exr_oversized_header)
{
    /* A valid file whose dataWindow is patched to 200000 x 200000. */
    pb_image *small = make_image(8, 8, 1, 1024);
    const char *path = test_path("huge.exr");
    pb_error err;
    PB_CHECK(pb_image_write_exr(path, small, 1, &err) == PB_OK);
    long size = 0;
    unsigned char *data = slurp(path, &size);
    PB_CHECK(data != NULL);
    if (!data) {
        pb_image_destroy(small);
        return;
    }
    static const char key[] = "dataWindow\0box2i";
    unsigned char *at = NULL;
    for (long i = 0; i + (long)sizeof key < size; i++)
        if (memcmp(data + i, key, sizeof key) == 0) {
            at = data + i + sizeof key + 4; /* skip the attribute size */
            break;
        }
    PB_CHECK(at != NULL);
    if (at) {
        put_le32(at + 8, 199999);  /* xMax */
        put_le32(at + 12, 199999); /* yMax */
        PB_CHECK(spit(path, data, (size_t)size));
        pb_image *img = NULL;
        pb_result r = pb_image_read(path, NULL, &img, &err);
        if (r != PB_ERR_LIMIT)
            fprintf(stderr, "  got %s: %s\n", pb_result_string(r), err.message);
        PB_CHECK(r == PB_ERR_LIMIT);
        PB_CHECK(strcmp(err.file, path) == 0);
        PB_CHECK(img == NULL);
    }
    free(data);
    /* and a real file over a small limit */
    PB_CHECK(pb_image_write_exr(path, small, 1, &err) == PB_OK);
    pb_image_read_options opt = {.max_pixels = 63};
    pb_image *img = NULL;
    PB_CHECK(pb_image_read(path, &opt, &img, &err) == PB_ERR_LIMIT);
    pb_image_destroy(small);
}

PB_TEST(writers_are_atomic)
{
    /* A failing write leaves neither the target nor a temporary file. */
    pb_image *img = make_image(4, 4, 3, 255);
    pb_error err;
    const char *path = test_path("no_such_dir/out.png");
    PB_CHECK(pb_image_write_png(path, img, 8, 0, &err) == PB_ERR_IO);
    PB_CHECK(strcmp(err.file, path) == 0);
    PB_CHECK(pb_image_write_exr(test_path("no_such_dir/out.exr"), img, 1, &err) == PB_ERR_IO);
    PB_CHECK(pb_image_write_tiff(test_path("no_such_dir/out.tif"), img, 8, 0, &err) == PB_ERR_IO);
    PB_CHECK(pb_image_write_png(test_path("bad_depth.png"), img, 12, 0, &err) ==
             PB_ERR_INVALID_ARGUMENT);
    /* overwriting an existing file replaces it whole */
    const char *ok = test_path("atomic.png");
    PB_CHECK(pb_image_write_png(ok, img, 8, 0, &err) == PB_OK);
    pb_image *other = make_image(7, 2, 1, 255);
    PB_CHECK(pb_image_write_png(ok, other, 8, 0, &err) == PB_OK);
    check_reads_as(ok, other);
    int st = 0;
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "ls -a '%s' | grep -c 'atomic\\.png\\..*tmp' || true",
             PB_IMAGE_TEST_DIR);
    char *out = run_capture(cmd, &st);
    PB_CHECK(out && atoi(out) == 0);
    free(out);
    pb_image_destroy(other);
    pb_image_destroy(img);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
