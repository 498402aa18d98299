/* Fuzz target: the paint-image loader (PNG, TIFF, OpenEXR, told apart by
 * magic bytes) and, on what it accepts, the mip pyramid and a few filtered
 * lookups.
 *
 * pb_image_read() takes a path, so the bytes are written to a scratch file
 * first.  The pixel limit is lowered to 2^20 so an accepted image cannot
 * make the harness slow or large (the default, 2^28, is the reader's
 * production limit; the header checks are the same code either way).  The
 * codecs themselves (libpng, libtiff, OpenEXRCore) are not instrumented:
 * what is fuzzed is our code around them (header checks, the error routing
 * out of setjmp/longjmp and the libtiff/OpenEXR handlers, strip/tile/chunk
 * decoding and conversion), under ASan and UBSan. */
#include "fuzz_target.h"

#include <paintbake/image.h>

#include <math.h>
#include <stdlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = pb_fuzz_write("image", data, size);
    pb_image_read_options options = {0};
    options.max_pixels = (size_t)1 << 20;
    pb_image *image = NULL;
    pb_error err;
    pb_result r = pb_image_read(path, &options, &image, &err);
    pb_fuzz_note("image", r, &err);
    if (r != PB_OK) {
        if (image)
            abort(); /* the contract: *out is NULL on failure */
        return 0;
    }
    if (image->width == 0 || image->height == 0 || image->channels < 1 || image->channels > 4)
        abort();
    /* Touch every pixel, so a short fill shows under ASan/MSan. */
    size_t samples = (size_t)image->width * image->height * image->channels;
    volatile float sum = 0.0f;
    for (size_t i = 0; i < samples; i++)
        sum += image->pixels[i];
    (void)sum;

    pb_mip_pyramid *mip = NULL;
    if (pb_mip_create(image, NULL, &mip, &err) == PB_OK) {
        float out[4];
        const double small[2] = {0.25, 0.0}, big_u[2] = {40.0, 3.0}, big_v[2] = {-2.0, 9.0};
        const double zero[2] = {0.0, 0.0};
        double w = image->width, h = image->height;
        pb_mip_sample(mip, 0.5 * w, 0.5 * h, small, small, out);
        pb_mip_sample(mip, 0.1 * w, 0.9 * h, big_u, big_v, out);
        pb_mip_sample(mip, -3.0, w + 7.0, zero, zero, out);
        pb_mip_sample(mip, NAN, 1.0, big_u, big_v, out);
        pb_mip_sample(mip, 1.0, 1.0, (const double[2]){1e300, 0.0}, big_v, out);
    }
    pb_mip_destroy(mip);
    pb_image_destroy(image);
    return 0;
}
