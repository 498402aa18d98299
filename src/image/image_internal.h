/* Private: the per-format readers and writers behind include/paintbake/image.h. */
#ifndef PB_PAINT_IMAGE_INTERNAL_H
#define PB_PAINT_IMAGE_INTERNAL_H

#include "paintbake/image.h"

#include <stdio.h>

/* Readers: `max_pixels` is already resolved (never 0). */
pb_result pb_image_read_png(const char *path, size_t max_pixels, pb_image **out, pb_error *err);
pb_result pb_image_read_tiff(const char *path, size_t max_pixels, pb_image **out, pb_error *err);
pb_result pb_image_read_exr(const char *path, size_t max_pixels, pb_image **out, pb_error *err);

/* Allocates an image whose size has been checked against the limit. */
pb_result pb_image_alloc(const char *path, uint32_t width, uint32_t height, uint32_t channels,
                         size_t max_pixels, pb_image **out, pb_error *err);

/* A temporary file name beside `path` for an atomic write; NULL on overflow
 * or no memory.  The caller frees it. */
char *pb_image_temp_path(const char *path);

/* Renames the temp file onto path, or removes it on failure. */
pb_result pb_image_commit(const char *temp, const char *path, pb_result status, pb_error *err);

#endif
