/* paintbake image: paint images (PNG, TIFF, OpenEXR) in float, sRGB
 * conversion, and mip pyramids with an anisotropic filtered lookup.
 *
 * A pb_image is plain data: width x height pixels of 1 to 4 float channels,
 * row-major, row 0 = the TOP row of the picture, channels interleaved.
 * Channel convention (what the readers produce): 1 = Y (gray), 2 = Y + alpha,
 * 3 = RGB, 4 = RGBA; alpha, when present, is the last channel, and colour is
 * always straight (not premultiplied by alpha), whatever the file stored.  Integer files
 * are normalised to [0,1] (v / (2^bits - 1)); float files are returned as
 * stored.  The readers never convert colour: call pb_image_srgb_to_linear()
 * for `colorspace: srgb` variables (before building the mip pyramid).
 *
 * A pb_mip_pyramid is built once from an image and is immutable afterwards:
 * share it across any number of threads; pb_mip_sample() never allocates,
 * never fails and writes into the caller's buffer.
 *
 * Ownership: images and pyramids the library makes are the caller's
 * (pb_image_destroy, pb_mip_destroy); a pyramid copies its image; level
 * pointers it returns are borrowed from it.
 *
 * Threads: every function here is reentrant.  Errors of libpng, libtiff and
 * OpenEXRCore are routed into the caller's pb_error through per-file
 * handlers (libpng error_ptr, libtiff 4.5 TIFFOpenOptions handlers,
 * OpenEXRCore's context error handler); no global handler is installed and
 * nothing is printed.
 */
#ifndef PAINTBAKE_IMAGE_H
#define PAINTBAKE_IMAGE_H

#include "paintbake/core.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Pixels in an image when pb_image_read_options.max_pixels is 0 (2^28). */
#define PB_IMAGE_DEFAULT_MAX_PIXELS ((size_t)1 << 28)

/* A float image (plain data; the caller may read and write the pixels). */
typedef struct pb_image {
    uint32_t width, height;
    uint32_t channels; /* 1..4; see the channel convention above */
    float *pixels;     /* width * height * channels floats, row 0 = top */
} pb_image;

/* Options of pb_image_read(); zero-initialised (or NULL) = defaults. */
typedef struct pb_image_read_options {
    size_t struct_size; /* sizeof(pb_image_read_options), or 0 for this version's (core.h) */
    size_t
        max_pixels; /* width * height above this is PB_ERR_LIMIT; 0 = PB_IMAGE_DEFAULT_MAX_PIXELS */
} pb_image_read_options;

/* Reads a PNG, TIFF or OpenEXR file, told apart by its magic bytes (not the
 * extension), into a new image.
 * - PNG: 1/2/4/8/16-bit gray, gray+alpha, RGB, RGBA, palette (expanded to
 *   RGB or RGBA when it has transparency), tRNS expanded to alpha.  Gamma and
 *   ICC chunks are ignored (no colour conversion).
 * - TIFF: 8/16-bit unsigned integer or 32-bit IEEE float samples, 1-4
 *   samples per pixel, striped or tiled, contiguous or separate planes;
 *   minisblack/rgb photometric (miniswhite is inverted), ExtraSamples alpha
 *   (associated alpha is divided out, so the image holds straight colour).
 *   First directory only (level 0 of a .tx mip chain).
 * - OpenEXR: scanline or tiled (level 0 of a mip/rip map), half/float/uint
 *   channels (uint is normalised by 2^32-1), mapped by NAME: R,G,B(,A) -> RGB(A);
 *   Y(,A) -> gray(+alpha); a single channel of any name -> gray; A alone ->
 *   gray; other channels are ignored.  With alpha, colour is divided by
 *   alpha (OpenEXR stores it premultiplied; pixels with alpha 0 keep the stored
 *   colour).  Unmatched channel sets and subsampled
 *   channels are PB_ERR_UNSUPPORTED.  The data window is the image (its
 *   origin is ignored); the display window is ignored.
 * Errors name the file in err->file: PB_ERR_IO (cannot open/read),
 * PB_ERR_PARSE (truncated or corrupt data; err->where may say which
 * row/strip/tile/chunk), PB_ERR_UNSUPPORTED (a valid but unhandled layout),
 * PB_ERR_LIMIT (too large, checked from the header before any pixel
 * allocation), PB_ERR_NO_MEMORY.  On failure *out is set to NULL. */
PB_API pb_result pb_image_read(const char *path, const pb_image_read_options *options,
                               pb_image **out_image, pb_error *err);

/* What pb_image_read would deliver, from the file's header alone. */
typedef struct pb_image_info {
    uint32_t width, height;
    uint32_t channels; /* after the reader's expansion (palette, tRNS), 1..4 */
} pb_image_info;

/* Reads and checks the header of a file as pb_image_read does (the same
 * errors for the same header: the pixel limit, an unsupported layout, a
 * damaged header) and stops before it allocates or decodes a pixel, so a
 * caller can budget the memory of many images before reading any.  A file
 * whose header passes may still fail pb_image_read in its pixel data. */
PB_API pb_result pb_image_read_info(const char *path, const pb_image_read_options *options,
                                    pb_image_info *out_info, pb_error *err);

/* A new zero-filled image into *out_image (the caller destroys it).
 * channels 1..4, width and height >= 1, else PB_ERR_INVALID_ARGUMENT;
 * PB_ERR_LIMIT when the size overflows, PB_ERR_NO_MEMORY. */
PB_API pb_result pb_image_create(uint32_t width, uint32_t height, uint32_t channels,
                                 pb_image **out_image, pb_error *err);

/* Frees an image and its pixels.  Accepts NULL. */
PB_API void pb_image_destroy(pb_image *image);

/* The IEC 61966-2-1 sRGB transfer function and its inverse (exact formula,
 * with the linear segment; inputs outside [0,1] are extended by odd
 * symmetry below 0 and by the power curve above 1). */
PB_API float pb_srgb_to_linear(float v);
PB_API float pb_linear_to_srgb(float v);

/* Converts the first `color_channels` channels of every pixel from sRGB to
 * linear, in place; the others (alpha) are untouched.  color_channels is
 * clamped to image->channels. */
PB_API void pb_image_srgb_to_linear(pb_image *image, uint32_t color_channels);

/* Writers.  Each writes to a temporary file beside `path` and renames it
 * into place, so `path` is either the complete new file or untouched.
 * Values are clamped to [0,1] for integer formats and rounded to nearest.
 * The image is only read.  Errors name the file: PB_ERR_INVALID_ARGUMENT
 * (NULL, a bit depth or channel count the format does not take), PB_ERR_IO
 * (the file cannot be written; the temporary file is removed),
 * PB_ERR_NO_MEMORY.
 *
 * PNG: bit_depth 8 or 16; gray / gray+alpha / RGB / RGBA by channel count.
 * encode_srgb != 0 applies pb_linear_to_srgb to the colour channels (not
 * alpha) before quantising, and marks the file with an sRGB chunk. */
PB_API pb_result pb_image_write_png(const char *path, const pb_image *image, int bit_depth,
                                    int encode_srgb, pb_error *err);

/* OpenEXR, scanline, ZIP compression; half != 0 stores HALF, else FLOAT.
 * Channels named Y / Y,A / R,G,B / R,G,B,A by channel count; with alpha the
 * colour is stored premultiplied, as OpenEXR expects (values are not clamped). */
PB_API pb_result pb_image_write_exr(const char *path, const pb_image *image, int half,
                                    pb_error *err);

/* TIFF (mostly for tests and demos): bits 8 or 16 (unsigned integer) or 32
 * (IEEE float); tiled != 0 writes 16x16 tiles, else strips; contiguous
 * planes, deflate compression, ExtraSamples = unassociated alpha for 2 and
 * 4 channels. */
PB_API pb_result pb_image_write_tiff(const char *path, const pb_image *image, int bits, int tiled,
                                     pb_error *err);

/* ---- mip pyramid and filtered lookup ---------------------------------- */

typedef struct pb_mip_pyramid pb_mip_pyramid;

typedef enum pb_mip_alpha {
    PB_MIP_ALPHA_AUTO = 0, /* the last channel is alpha when channels is 2 or 4 (default) */
    PB_MIP_ALPHA_NONE = 1, /* no alpha: all channels filtered alike */
    PB_MIP_ALPHA_LAST = 2  /* the last channel is alpha (channels >= 2) */
} pb_mip_alpha;

/* Options of pb_mip_create(); zero-initialised (or NULL) = defaults. */
typedef struct pb_mip_options {
    size_t struct_size; /* sizeof(pb_mip_options), or 0 for this version's (core.h) */
    pb_mip_alpha alpha;
    float max_anisotropy; /* ratio of footprint major/minor axis honoured; 0 = 16; >= 1 */
} pb_mip_options;

/* Builds the pyramid of `image` (copied: the image may be destroyed
 * afterwards).  Level 0 is the image; each next level halves each size,
 * rounding down but never below 1, to 1x1 (levels = 1 + floor(log2(max(w,
 * h)))).  Each coarse texel is the exact area average of the finer texels
 * under it (separable box: 2x2 for even sizes, fractional overlap weights
 * across 3 texels for odd sizes), so every level has the image's average.
 * With alpha, colour channels are stored premultiplied by alpha, so paint
 * from fully masked texels never bleeds into the result; see pb_mip_sample. */
PB_API pb_result pb_mip_create(const pb_image *image, const pb_mip_options *options,
                               pb_mip_pyramid **out_mip, pb_error *err);

/* Frees a pyramid.  Accepts NULL. */
PB_API void pb_mip_destroy(pb_mip_pyramid *mip);

/* Size of level 0, channel count, level count, and whether a channel is alpha
 * (the alpha channel index, or -1). */
PB_API uint32_t pb_mip_width(const pb_mip_pyramid *mip);
PB_API uint32_t pb_mip_height(const pb_mip_pyramid *mip);
PB_API uint32_t pb_mip_channels(const pb_mip_pyramid *mip);
PB_API uint32_t pb_mip_level_count(const pb_mip_pyramid *mip);
PB_API int pb_mip_alpha_channel(const pb_mip_pyramid *mip);

/* The texels of one level (borrowed; premultiplied colour when there is an
 * alpha channel), and its size.  NULL when level is out of range. */
PB_API const float *pb_mip_level(const pb_mip_pyramid *mip, uint32_t level, uint32_t *out_width,
                                 uint32_t *out_height);

/* Filtered lookup.  (x, y) is a position in level-0 pixel units: x right,
 * y DOWN, pixel (i, j)'s centre at (i + 0.5, j + 0.5), so the image covers
 * [0, width] x [0, height].  axis_u and axis_v are the footprint's two axis
 * vectors in the same pixel units (the projected dP/du*du and dP/dv*dv, i.e.
 * the micropolygon's edges); the footprint is the parallelogram they span,
 * centred at (x, y).  Either may be zero, degenerate or NULL (= zero).
 *
 * Filter: the parallelogram is turned into its ellipse (via the axis vectors'
 * covariance); the level is chosen so the MINOR axis covers about one texel;
 * along the major axis n = ceil(major / max(minor, 1)) trilinear taps (at
 * most max_anisotropy, default 16) are spread evenly over the major width and
 * averaged with equal weights; a footprint more anisotropic than that has
 * its minor width raised to major / max_anisotropy (blurs, never aliases).
 * Widths: for an axis-aligned rectangle footprint they are its two sides;
 * in general they are sqrt of the eigenvalues of a a^T + b b^T.
 * A footprint below one texel is bilinear on level 0 (interpolates).  Very
 * large footprints land on the 1x1 level, which is the image average.
 *
 * Borders: texel addressing is clamp-to-edge at every level; a footprint
 * partly or wholly outside [0,width] x [0,height] sees the edge texels
 * repeated.  The lookup never reports "outside": the caller decides whether
 * a point is in the image.
 *
 * Output: all channels into out[0 .. pb_mip_channels()-1].  With alpha, the
 * colour channels are UN-premultiplied (filtered premultiplied colour /
 * filtered alpha, 0 where the filtered alpha is below 1e-12) and out[alpha]
 * is the filtered alpha, so a caller weighs the returned colour by alpha.
 * A NaN/Inf position or axis gives 0 for every channel.  Returns the channel
 * count (0 only when mip or out is NULL).
 * Thread-safe, no allocation. */
PB_API int pb_mip_sample(const pb_mip_pyramid *mip, double x, double y, const double axis_u[2],
                         const double axis_v[2], float *out);

#ifdef __cplusplus
}
#endif
#endif
