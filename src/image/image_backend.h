/* The paint-image formats behind one table each, private to src/image.
 * pb_image_read (image.c) picks the table from the file's first bytes and
 * calls its reader; the writers are the public per-format functions of
 * include/paintbake/image.h, defined in each back end (their options
 * differ: PNG bit depth and sRGB, TIFF bits and tiling, OpenEXR half), and
 * all write through core/atomic_file.h.  A back end calls nothing of
 * image.c: what they share is in image_common.h. */
#ifndef PB_IMAGE_BACKEND_H
#define PB_IMAGE_BACKEND_H

#include "paintbake/image.h"

#include <stdbool.h>
#include <stddef.h>

typedef struct pb_image_backend {
    /* The first n (<= 8) bytes of a file are of this format. */
    bool (*is_magic)(const unsigned char *magic, size_t n);
    /* `max_pixels` is already resolved (never 0).  With `info_only` set the
     * reader stops after the header's checks, before it allocates a pixel:
     * it fills *info_only and leaves *out NULL (pb_image_read_info). */
    pb_result (*read)(const char *path, size_t max_pixels, pb_image_info *info_only, pb_image **out,
                      pb_error *err);
} pb_image_backend;

extern const pb_image_backend pb_image_png_backend;  /* image_png.c */
extern const pb_image_backend pb_image_tiff_backend; /* image_tiff.c */
extern const pb_image_backend pb_image_exr_backend;  /* image_exr.c */

#endif
