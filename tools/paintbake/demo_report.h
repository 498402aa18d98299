/* Comparing the demo's two renders (live and baked paint): PSNR, an
 * absolute-difference heat map and the side-by-side sheet.
 *
 * Renders are pb_render_run images (linear RGBA, alpha = coverage, the
 * background colour in RGB where alpha is 0).  Comparisons are made on the
 * displayed values, i.e. sRGB-encoded and clamped to [0, 1], as the PNGs
 * show them; the heat map and the sheet hold display values too (write them
 * with encode_srgb = 0). */
#ifndef CLI_DEMO_REPORT_H
#define CLI_DEMO_REPORT_H

#include <paintbake/image.h>
#include <stddef.h>

typedef struct demo_compare {
    double psnr_db;   /* 10 log10(1 / MSE) over covered pixels' RGB; INFINITY if equal */
    double max_diff;  /* largest |difference| of a channel */
    double mean_diff; /* mean |difference| over covered pixels' channels */
    size_t pixels;    /* pixels covered in both images (alpha >= 0.5) */
} demo_compare;

/* Images of the same size, 4 channels. */
void demo_compare_images(const pb_image *a, const pb_image *b, demo_compare *out);

/* RGB heat map of the largest channel difference: black 0, red, yellow,
 * white at `full_scale` and above; pixels neither image covers are grey. */
pb_result demo_heatmap(const pb_image *a, const pb_image *b, double full_scale, pb_image **out,
                       pb_error *err);

/* live | baked | heat side by side (RGB), each under its caption, with the
 * heat map's colour scale below it (labelled 0 and `full_scale`). */
pb_result demo_sheet(const pb_image *live, const pb_image *baked, const pb_image *heat,
                     const char *const captions[3], double full_scale, pb_image **out,
                     pb_error *err);

#endif
