/* Paint images: pb_image_read picks the format's back end by the file's
 * magic bytes and hands it the resolved pixel limit (image_backend.h).
 * Writers are per format (image_png.c, image_tiff.c, image_exr.c); every
 * one writes a temporary file beside the target and renames it
 * (core/atomic_file.h), so a failed write never leaves a partial file
 * under the final name. */
#include "image/image_backend.h"
#include "image/image_common.h"

#include "core/struct_size.h"
#include "core/checked.h"
#include "core/names.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

static const pb_image_backend *const backends[] = {&pb_image_png_backend, &pb_image_tiff_backend,
                                                   &pb_image_exr_backend};

/* pb_image_read and pb_image_read_info: one path through the back ends, so
 * the header a budget is computed from is checked exactly as the decoder
 * checks it. */
static pb_result read_image(const char *path, const pb_image_read_options *options,
                            pb_image_info *info_only, pb_image **out_image, pb_error *err)
{
    *out_image = NULL;
    if (path == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "path is NULL");
    if (PB_CHECK_OPTIONS(options, pb_image_read_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    size_t max_pixels =
        options && options->max_pixels ? options->max_pixels : PB_IMAGE_DEFAULT_MAX_PIXELS;
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return pb_image_open_failed(path, err);
    unsigned char magic[8];
    size_t n = fread(magic, 1, sizeof magic, f);
    int read_error = ferror(f);
    fclose(f);
    if (read_error)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot read");
    for (size_t i = 0; i < sizeof backends / sizeof backends[0]; i++)
        if (backends[i]->is_magic(magic, n))
            return backends[i]->read(path, max_pixels, info_only, out_image, err);
    if (n < 8)
        return pb_error_set(err, PB_ERR_PARSE, path, 0,
                            "file too short (%zu %s) to be a PNG, TIFF or OpenEXR image", n,
                            pb_plural(n, "byte", "bytes"));
    return pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0,
                        "not a PNG, TIFF or OpenEXR image (unknown magic bytes)");
}

pb_result pb_image_read(const char *path, const pb_image_read_options *options,
                        pb_image **out_image, pb_error *err)
{
    if (out_image == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0, "out_image is NULL");
    return read_image(path, options, NULL, out_image, err);
}

pb_result pb_image_read_info(const char *path, const pb_image_read_options *options,
                             pb_image_info *out_info, pb_error *err)
{
    if (out_info == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0, "out_info is NULL");
    memset(out_info, 0, sizeof *out_info);
    pb_image *none = NULL;
    return read_image(path, options, out_info, &none, err);
}
