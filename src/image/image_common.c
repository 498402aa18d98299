/* Paint images, what every back end shares (image_common.h): the image
 * object, allocated only with checked sizes.  Every reader gets the
 * resolved pixel limit and calls pb_image_alloc() only after the header's
 * width, height and channel count have been checked, so a hostile header
 * never reaches malloc.  Below the back ends: it calls none of them. */
#include "image/image_common.h"

#include "core/checked.h"

#include <errno.h>
#include <stdlib.h>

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

pb_result pb_image_open_failed(const char *path, pb_error *err)
{
    return pb_error_set_errno(err, errno, path, 0, "cannot open");
}
