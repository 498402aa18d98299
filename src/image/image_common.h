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

/* The error of an fopen or open of `path` that failed (errno): out of
 * memory (PB_ERR_NO_MEMORY: stdio's buffer) said as that, else the OS's
 * reason (PB_ERR_IO). */
pb_result pb_image_open_failed(const char *path, pb_error *err);

#endif
