/* Paint images: allocation with checked sizes, format dispatch by magic
 * bytes, the sRGB transfer functions, and the atomic-write helpers the
 * per-format writers share.
 *
 * Every reader gets the resolved pixel limit and calls pb_image_alloc() only
 * after the header's width, height and channel count have been checked, so a
 * hostile header never reaches malloc.  Writers write a temporary file beside
 * the target (same directory, hence same file system) and rename it, so a
 * failed write never leaves a partial file under the final name. */
#define _POSIX_C_SOURCE 200809L
#include "image/image_internal.h"

#include "core/struct_size.h"
#include "core/checked.h"
#include "core/names.h"

#include <errno.h>
#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

pb_result pb_image_alloc(const char *path, uint32_t width, uint32_t height, uint32_t channels,
                         size_t max_pixels, pb_image **out, pb_error *err)
{
    *out = NULL;
    if (width == 0 || height == 0)
        return pb_error_set(err, PB_ERR_PARSE, path, 0, "image has zero size (%ux%u)", width,
                            height);
    if (channels < 1 || channels > 4)
        return pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0,
                            "image has %u channels; 1 to 4 are supported", channels);
    size_t pixels, samples, bytes;
    if (!pb_mul_size(width, height, &pixels) || pixels > max_pixels ||
        !pb_mul_size(pixels, channels, &samples) || !pb_mul_size(samples, sizeof(float), &bytes))
        return pb_error_set(err, PB_ERR_LIMIT, path, 0,
                            "image of %ux%u pixels is over the limit of %zu pixels", width, height,
                            max_pixels);
    pb_image *img = calloc(1, sizeof *img);
    float *px = img ? calloc(samples, sizeof(float)) : NULL;
    if (px == NULL) {
        free(img);
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory for a %ux%ux%u image",
                            width, height, channels);
    }
    img->width = width;
    img->height = height;
    img->channels = channels;
    img->pixels = px;
    *out = img;
    return PB_OK;
}

pb_result pb_image_create(uint32_t width, uint32_t height, uint32_t channels, pb_image **out_image,
                          pb_error *err)
{
    if (out_image == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "out_image is NULL");
    if (width == 0 || height == 0 || channels < 1 || channels > 4) {
        *out_image = NULL;
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "bad image size %ux%u with %u channels (need >= 1x1, 1..4 channels)",
                            width, height, channels);
    }
    return pb_image_alloc(NULL, width, height, channels, SIZE_MAX, out_image, err);
}

void pb_image_destroy(pb_image *image)
{
    if (image == NULL)
        return;
    free(image->pixels);
    free(image);
}

typedef enum image_format { FORMAT_UNKNOWN, FORMAT_PNG, FORMAT_TIFF, FORMAT_EXR } image_format;

static image_format detect_format(const unsigned char *m, size_t n)
{
    static const unsigned char png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (n >= 8 && memcmp(m, png, 8) == 0)
        return FORMAT_PNG;
    if (n >= 4 && ((m[0] == 'I' && m[1] == 'I' && (m[2] == 42 || m[2] == 43) && m[3] == 0) ||
                   (m[0] == 'M' && m[1] == 'M' && m[2] == 0 && (m[3] == 42 || m[3] == 43))))
        return FORMAT_TIFF;
    if (n >= 4 && m[0] == 0x76 && m[1] == 0x2f && m[2] == 0x31 && m[3] == 0x01)
        return FORMAT_EXR;
    return FORMAT_UNKNOWN;
}

pb_result pb_image_read(const char *path, const pb_image_read_options *options,
                        pb_image **out_image, pb_error *err)
{
    if (out_image == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0, "out_image is NULL");
    *out_image = NULL;
    if (path == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "path is NULL");
    if (PB_CHECK_OPTIONS(options, pb_image_read_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    size_t max_pixels =
        options && options->max_pixels ? options->max_pixels : PB_IMAGE_DEFAULT_MAX_PIXELS;
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot open: %s", strerror(errno));
    unsigned char magic[8];
    size_t n = fread(magic, 1, sizeof magic, f);
    int read_error = ferror(f);
    fclose(f);
    if (read_error)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot read");
    switch (detect_format(magic, n)) {
    case FORMAT_PNG:
        return pb_image_read_png(path, max_pixels, out_image, err);
    case FORMAT_TIFF:
        return pb_image_read_tiff(path, max_pixels, out_image, err);
    case FORMAT_EXR:
        return pb_image_read_exr(path, max_pixels, out_image, err);
    case FORMAT_UNKNOWN:
        break;
    }
    if (n < 8)
        return pb_error_set(err, PB_ERR_PARSE, path, 0,
                            "file too short (%zu %s) to be a PNG, TIFF or OpenEXR image", n,
                            pb_plural(n, "byte", "bytes"));
    return pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0,
                        "not a PNG, TIFF or OpenEXR image (unknown magic bytes)");
}

float pb_srgb_to_linear(float v)
{
    if (v < 0.0f)
        return -pb_srgb_to_linear(-v);
    if (v <= 0.04045f)
        return v / 12.92f;
    return (float)pow((v + 0.055) / 1.055, 2.4);
}

float pb_linear_to_srgb(float v)
{
    if (v < 0.0f)
        return -pb_linear_to_srgb(-v);
    if (v <= 0.0031308f)
        return v * 12.92f;
    return (float)(1.055 * pow(v, 1.0 / 2.4) - 0.055);
}

void pb_image_srgb_to_linear(pb_image *image, uint32_t color_channels)
{
    if (image == NULL || image->pixels == NULL)
        return;
    uint32_t nc = image->channels;
    if (color_channels > nc)
        color_channels = nc;
    /* 8-bit-exact inputs are common; the formula is cheap enough per sample. */
    size_t count = (size_t)image->width * image->height;
    for (size_t i = 0; i < count; i++) {
        float *p = image->pixels + i * nc;
        for (uint32_t c = 0; c < color_channels; c++)
            p[c] = pb_srgb_to_linear(p[c]);
    }
}

char *pb_image_temp_path(const char *path)
{
    static atomic_uint counter;
    unsigned serial = atomic_fetch_add(&counter, 1u);
    size_t len = strlen(path), size;
    if (!pb_add_size(len, 64, &size))
        return NULL;
    char *temp = malloc(size);
    if (temp)
        snprintf(temp, size, "%s.tmp%ld.%u", path, (long)getpid(), serial);
    return temp;
}

pb_result pb_image_commit(const char *temp, const char *path, pb_result status, pb_error *err)
{
    if (status != PB_OK) {
        remove(temp);
        return status;
    }
    if (rename(temp, path) != 0) {
        int e = errno;
        remove(temp);
        return pb_error_set(err, PB_ERR_IO, path, 0,
                            "cannot rename the temporary file into place: %s", strerror(e));
    }
    return PB_OK;
}
