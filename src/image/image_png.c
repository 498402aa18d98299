/* PNG through libpng.
 *
 * libpng reports errors by calling an error function that must not return;
 * ours formats the message into the per-call state (reached through libpng's
 * error_ptr, so concurrent reads never share anything) and longjmps back to
 * the setjmp in the caller, which frees what was allocated and fills the
 * pb_error.  Warnings are dropped (the library never prints).  Resources that
 * live across the setjmp are held through volatile pointers.
 *
 * Reading expands everything to 8 or 16 bits per sample (palette -> RGB(A),
 * low-bit gray -> 8-bit, tRNS -> alpha) and normalises by 2^bits - 1.  The
 * header's size is checked against the pixel limit before the row buffer
 * is allocated.  Writing goes through core/atomic_file.h. */
#define _POSIX_C_SOURCE 200809L
#include "core/atomic_file.h"
#include "core/checked.h"
#include "core/names.h"
#include "image/image_backend.h"
#include "image/image_common.h"

#include <errno.h>
#include <math.h>
#include <png.h>
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef struct png_state {
    char message[512];
} png_state;

static void png_error_fn(png_structp png, png_const_charp msg)
{
    png_state *st = png_get_error_ptr(png);
    if (st)
        snprintf(st->message, sizeof st->message, "%s", msg ? msg : "unknown libpng error");
    png_longjmp(png, 1);
}

static void png_warning_fn(png_structp png, png_const_charp msg)
{
    (void)png;
    (void)msg;
}

/* libpng's own stdio writer says only "Write Error": ours gives the
 * operating system's reason (a full disk, a quota). */
static void png_write_data(png_structp png, png_bytep data, size_t length)
{
    FILE *f = png_get_io_ptr(png);
    if (fwrite(data, 1, length, f) != length)
        png_error(png, strerror(errno));
}

static void png_flush_data(png_structp png)
{
    FILE *f = png_get_io_ptr(png);
    if (fflush(f) != 0)
        png_error(png, strerror(errno));
}

static uint32_t be32(const unsigned char *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

static pb_result read_png(const char *path, size_t max_pixels, pb_image_info *info_only,
                          pb_image **out, pb_error *err)
{
    *out = NULL;
    png_state st = {{0}};
    FILE *volatile f = fopen(path, "rb");
    if (f == NULL)
        return pb_image_open_failed(path, err);
    /* The size check comes before libpng parses anything: IHDR is the first
     * chunk (signature, length, "IHDR", width, height), and a hostile size
     * is PB_ERR_LIMIT whatever the rest of the file holds. */
    unsigned char head[24];
    if (fread(head, 1, sizeof head, f) == sizeof head && memcmp(head + 12, "IHDR", 4) == 0) {
        uint32_t hw = be32(head + 16), hh = be32(head + 20);
        size_t hp;
        if (!pb_mul_size(hw, hh, &hp) || hp > max_pixels) {
            fclose(f);
            return pb_error_set(err, PB_ERR_LIMIT, path, 0,
                                "PNG of %ux%u pixels is over the limit of %zu pixels", hw, hh,
                                max_pixels);
        }
    }
    rewind(f);
    png_structp volatile png =
        png_create_read_struct(PNG_LIBPNG_VER_STRING, &st, png_error_fn, png_warning_fn);
    png_infop volatile info = png ? png_create_info_struct(png) : NULL;
    png_bytep volatile data = NULL;
    png_bytepp volatile rows = NULL;
    pb_image *volatile img = NULL;
    volatile pb_result status = PB_ERR_PARSE;
    if (info == NULL) {
        png_structp p = png;
        png_destroy_read_struct(&p, NULL, NULL);
        fclose(f);
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory creating a PNG reader");
    }
    if (setjmp(png_jmpbuf(png))) {
        /* libpng's and zlib's words for a failed allocation: not damage */
        if (status == PB_ERR_PARSE &&
            (strstr(st.message, "ut of memory") || strstr(st.message, "insufficient memory")))
            status = pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory reading PNG: %s",
                                  st.message);
        if (status == PB_ERR_PARSE)
            pb_error_set(err, PB_ERR_PARSE, path, 0, "corrupt or truncated PNG: %s", st.message);
        goto done;
    }
    png_init_io(png, f);
    /* PNG's own maximum, so that our pixel limit (checked below) decides and
     * reports PB_ERR_LIMIT rather than libpng's generic error. */
    png_set_user_limits(png, 0x7fffffffu, 0x7fffffffu);
    /* Ancillary chunks (text, ICC...) may claim any size: cap what libpng
     * allocates for one chunk before it reads it. */
    png_set_chunk_malloc_max(png, (png_alloc_size_t)16 << 20);
    /* Paint needs no text or ICC chunks: skip them unread. */
    static const png_byte skipped[] = "tEXt\0zTXt\0iTXt\0iCCP\0sPLT\0";
    png_set_keep_unknown_chunks(png, PNG_HANDLE_CHUNK_NEVER, skipped, 5);
    png_read_info(png, info);
    png_uint_32 w = 0, h = 0;
    int depth = 0, color = 0, interlace = 0;
    png_get_IHDR(png, info, &w, &h, &depth, &color, &interlace, NULL, NULL);
    size_t pixels;
    if (!pb_mul_size(w, h, &pixels) || pixels > max_pixels) {
        status = pb_error_set(err, PB_ERR_LIMIT, path, 0,
                              "PNG of %ux%u pixels is over the limit of %zu pixels", (unsigned)w,
                              (unsigned)h, max_pixels);
        goto done;
    }
    png_set_expand(png);
    if (interlace != PNG_INTERLACE_NONE)
        png_set_interlace_handling(png);
    png_read_update_info(png, info);
    uint32_t channels = png_get_channels(png, info);
    int bits = png_get_bit_depth(png, info);
    size_t rowbytes = png_get_rowbytes(png, info), total;
    if ((bits != 8 && bits != 16) || channels < 1 || channels > 4 ||
        rowbytes != (size_t)w * channels * (size_t)(bits / 8)) {
        status = pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0,
                              "PNG layout not handled (%u %s of %d bits after expansion)", channels,
                              pb_plural(channels, "channel", "channels"), bits);
        goto done;
    }
    if (info_only) {
        info_only->width = w;
        info_only->height = h;
        info_only->channels = channels;
        status = PB_OK;
        goto done;
    }
    pb_image *allocated = NULL;
    pb_result r = pb_image_alloc(path, w, h, channels, max_pixels, &allocated, err);
    img = allocated;
    if (r != PB_OK) {
        status = r;
        goto done;
    }
    /* An interlaced file needs every row at once (its passes refine them all);
     * any other is decoded one row at a time, so reading costs the float
     * image and one row, not the whole file's samples besides. */
    int whole = interlace != PNG_INTERLACE_NONE;
    size_t held = whole ? h : 1;
    if (!pb_mul_size(rowbytes, held, &total) || (data = malloc(total)) == NULL ||
        (rows = pb_calloc_array(held, sizeof *rows)) == NULL) {
        status = pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory reading PNG");
        goto done;
    }
    for (size_t y = 0; y < held; y++)
        rows[y] = data + y * rowbytes;
    if (whole)
        png_read_image(png, rows);
    size_t row_samples = (size_t)w * channels;
    for (size_t y = 0; y < h; y++) {
        const png_byte *row = whole ? rows[y] : data;
        if (!whole)
            png_read_row(png, data, NULL);
        float *px = img->pixels + y * row_samples;
        if (bits == 8) {
            for (size_t i = 0; i < row_samples; i++)
                px[i] = (float)row[i] / 255.0f;
        } else {
            for (size_t i = 0; i < row_samples; i++)
                px[i] = (float)((row[2 * i] << 8) | row[2 * i + 1]) / 65535.0f;
        }
    }
    png_read_end(png, NULL);
    status = PB_OK;
done : {
    png_structp p = png;
    png_infop i = info;
    png_destroy_read_struct(&p, &i, NULL);
}
    free(rows);
    free(data);
    fclose(f);
    if (status != PB_OK) {
        pb_image_destroy(img);
        return status;
    }
    *out = img;
    return PB_OK;
}

static unsigned quantise(float v, unsigned max)
{
    if (!(v > 0.0f))
        return 0;
    if (v >= 1.0f)
        return max;
    return (unsigned)floor((double)v * max + 0.5);
}

/* Writes through a stream on a copy of the temporary's descriptor (fclose
 * closes the copy; the atomic file keeps its own for the commit). */
static pb_result write_png_file(const pb_atomic_file *file, const pb_image *image, int bit_depth,
                                int encode_srgb, pb_error *err)
{
    const char *path = file->path;
    png_state st = {{0}};
    int fd = pb_atomic_file_dup(file, err);
    if (fd < 0)
        return PB_ERR_IO;
    FILE *volatile f = fdopen(fd, "wb");
    if (f == NULL) {
        int e = errno;
        close(fd);
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot write the PNG file: %s", strerror(e));
    }
    png_structp volatile png =
        png_create_write_struct(PNG_LIBPNG_VER_STRING, &st, png_error_fn, png_warning_fn);
    png_infop volatile info = png ? png_create_info_struct(png) : NULL;
    png_bytep volatile row = NULL;
    volatile pb_result status = PB_ERR_IO;
    if (info == NULL) {
        png_structp p = png;
        png_destroy_write_struct(&p, NULL);
        fclose(f);
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory creating a PNG writer");
    }
    if (setjmp(png_jmpbuf(png))) {
        pb_error_set(err, PB_ERR_IO, path, 0, "writing PNG failed: %s", st.message);
        goto done;
    }
    uint32_t nc = image->channels, w = image->width, h = image->height;
    static const int types[5] = {0, PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA,
                                 PNG_COLOR_TYPE_RGB, PNG_COLOR_TYPE_RGB_ALPHA};
    uint32_t color_channels = (nc == 2 || nc == 4) ? nc - 1 : nc;
    size_t bytes = (size_t)(bit_depth / 8);
    row = pb_calloc_array((size_t)w * nc, bytes);
    if (row == NULL) {
        status = pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory writing PNG");
        goto done;
    }
    png_set_write_fn(png, f, png_write_data, png_flush_data);
    png_set_IHDR(png, info, w, h, bit_depth, types[nc], PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (encode_srgb)
        png_set_sRGB(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
    png_write_info(png, info);
    unsigned max = bit_depth == 16 ? 65535u : 255u;
    for (uint32_t y = 0; y < h; y++) {
        const float *src = image->pixels + (size_t)y * w * nc;
        for (size_t i = 0; i < (size_t)w * nc; i++) {
            float v = src[i];
            if (encode_srgb && (uint32_t)(i % nc) < color_channels)
                v = pb_linear_to_srgb(v);
            unsigned q = quantise(v, max);
            if (bit_depth == 16) {
                row[2 * i] = (png_byte)(q >> 8);
                row[2 * i + 1] = (png_byte)(q & 0xff);
            } else {
                row[i] = (png_byte)q;
            }
        }
        png_write_row(png, row);
    }
    png_write_end(png, info);
    status = PB_OK;
done : {
    png_structp p = png;
    png_infop i = info;
    png_destroy_write_struct(&p, &i);
}
    free(row);
    if (fclose(f) != 0 && status == PB_OK)
        status =
            pb_error_set(err, PB_ERR_IO, path, 0, "cannot write the PNG file: %s", strerror(errno));
    return status;
}

pb_result pb_image_write_png(const char *path, const pb_image *image, int bit_depth,
                             int encode_srgb, pb_error *err)
{
    if (path == NULL || image == NULL || image->pixels == NULL || image->channels < 1 ||
        image->channels > 4 || image->width == 0 || image->height == 0)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0, "bad image or path");
    if (bit_depth != 8 && bit_depth != 16)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0,
                            "PNG bit depth %d (8 or 16 expected)", bit_depth);
    pb_atomic_file file;
    pb_result r = pb_atomic_file_open(&file, path, "PNG file", true, err);
    if (r != PB_OK)
        return r;
    r = write_png_file(&file, image, bit_depth, encode_srgb, err);
    return pb_atomic_file_end(&file, r, err);
}

static bool is_png(const unsigned char *m, size_t n)
{
    static const unsigned char signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    return n >= 8 && memcmp(m, signature, 8) == 0;
}

const pb_image_backend pb_image_png_backend = {.is_magic = is_png, .read = read_png};
