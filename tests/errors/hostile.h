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

/* A PNG whose header (IHDR, 8-bit gray or RGBA by `channels` 1 or 4) is
 * whole and valid up to its first IDAT chunk, whose few bytes are not the
 * image: a reader that budgets from the header stops before them, one that
 * decodes allocates the whole image first. */
int pb_hostile_png_idat(const char *path, uint32_t width, uint32_t height, uint32_t channels);

/* A little-endian tiled TIFF, 8-bit RGBA, uncompressed, width x height in
 * tiles of `tile` x `tile` pixels, whose every tile entry points at the one
 * tile of zeros the file holds: a decompression bomb of a few hundred
 * kilobytes that decodes without error to width x height pixels. */
int pb_hostile_tiff_aliased(const char *path, uint32_t width, uint32_t height, uint32_t tile);

#endif
