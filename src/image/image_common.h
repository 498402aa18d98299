/* What the paint-image back ends share, below them (image_common.c):
 * allocation of an image whose size has been checked against the limit.
 * Private to src/image. */
#ifndef PB_IMAGE_COMMON_H
#define PB_IMAGE_COMMON_H

#include "paintbake/image.h"

#include <stddef.h>
#include <stdint.h>

/* Allocates an image whose size has been checked against the limit
 * (errors name `path`, which may be NULL). */
pb_result pb_image_alloc(const char *path, uint32_t width, uint32_t height, uint32_t channels,
                         size_t max_pixels, pb_image **out, pb_error *err);

#endif
