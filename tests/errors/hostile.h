/* Writers of hostile files: well-formed headers that claim absurd sizes,
 * for the resource-limit tests (test_limits.c) and the bad-input catalogue
 * (make_inputs.c).  Each returns 0 on success. */
#ifndef PB_TESTS_HOSTILE_H
#define PB_TESTS_HOSTILE_H

#include <stdint.h>

/* A PNG with only IHDR (width x height, 8-bit RGBA, correct CRC) and IEND:
 * no pixel data at all. */
int pb_hostile_png(const char *path, uint32_t width, uint32_t height);

/* A 1x1 8-bit gray PNG whose first chunk after IHDR is a tEXt chunk that
 * claims `text_length` bytes but holds a dozen: a reader that lets libpng
 * allocate ancillary chunks at their claimed size (libpng's default chunk
 * limit is unlimited in Debian's build) allocates and clears that much. */
int pb_hostile_png_text(const char *path, uint32_t text_length);

/* A little-endian baseline TIFF, 8-bit gray, one strip whose 16 bytes of
 * data exist, but claiming width x height pixels. */
int pb_hostile_tiff(const char *path, uint32_t width, uint32_t height);

/* A scanline OpenEXR header (one HALF channel "Y", no compression) with the
 * data window (xmin, ymin)-(xmax, ymax), followed by a short offset table. */
int pb_hostile_exr(const char *path, int32_t xmin, int32_t ymin, int32_t xmax, int32_t ymax);

#endif
