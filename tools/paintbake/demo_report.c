/* The demo's comparison of live and baked renders (demo_report.h). */
#include "demo_report.h"

#include "demo_draw.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static float display(float linear)
{
    float v = pb_linear_to_srgb(linear < 0 ? 0 : linear > 1 ? 1 : linear);
    return v < 0 ? 0 : v > 1 ? 1 : v;
}

static int covered(const pb_image *image, size_t p)
{
    return image->pixels[4 * p + 3] >= 0.5f;
}

void demo_compare_images(const pb_image *a, const pb_image *b, demo_compare *out)
{
    memset(out, 0, sizeof *out);
    const size_t n = (size_t)a->width * a->height;
    double sum2 = 0.0, sum = 0.0;
    for (size_t p = 0; p < n; p++) {
        if (!covered(a, p) || !covered(b, p))
            continue;
        for (int c = 0; c < 3; c++) {
            double d =
                fabs((double)display(a->pixels[4 * p + c]) - (double)display(b->pixels[4 * p + c]));
            sum += d;
            sum2 += d * d;
            out->max_diff = fmax(out->max_diff, d);
        }
        out->pixels++;
    }
    if (out->pixels == 0) {
        out->psnr_db = 0.0;
        return;
    }
    double mse = sum2 / (3.0 * (double)out->pixels);
    out->mean_diff = sum / (3.0 * (double)out->pixels);
    out->psnr_db = mse > 0 ? 10.0 * log10(1.0 / mse) : INFINITY;
}

static void heat_color(double t, float out[3])
{
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    out[0] = (float)fmin(1.0, 3.0 * t);
    out[1] = (float)fmin(1.0, fmax(0.0, 3.0 * t - 1.0));
    out[2] = (float)fmax(0.0, 3.0 * t - 2.0);
}

pb_result demo_heatmap(const pb_image *a, const pb_image *b, double full_scale, pb_image **out,
                       pb_error *err)
{
    pb_result r = pb_image_create(a->width, a->height, 3, out, err);
    if (r != PB_OK)
        return r;
    const size_t n = (size_t)a->width * a->height;
    for (size_t p = 0; p < n; p++) {
        float *o = (*out)->pixels + 3 * p;
        if (!covered(a, p) && !covered(b, p)) {
            o[0] = o[1] = o[2] = 0.18f;
            continue;
        }
        double d = 0.0;
        for (int c = 0; c < 3; c++)
            d = fmax(d, fabs((double)display(a->pixels[4 * p + c]) -
                             (double)display(b->pixels[4 * p + c])));
        /* A pixel only one image covers differs completely. */
        if (covered(a, p) != covered(b, p))
            d = full_scale;
        heat_color(d / full_scale, o);
    }
    return PB_OK;
}

static void put_panel(pb_image *sheet, const pb_image *panel, uint32_t x0, uint32_t y0, int linear)
{
    for (uint32_t y = 0; y < panel->height; y++)
        for (uint32_t x = 0; x < panel->width; x++) {
            const float *s = panel->pixels + ((size_t)y * panel->width + x) * panel->channels;
            float *d = sheet->pixels + ((size_t)(y0 + y) * sheet->width + (x0 + x)) * 3;
            for (int c = 0; c < 3; c++)
                d[c] = linear ? display(s[c]) : s[c];
        }
}

pb_result demo_sheet(const pb_image *live, const pb_image *baked, const pb_image *heat,
                     const char *const captions[3], double full_scale, pb_image **out,
                     pb_error *err)
{
    const uint32_t W = live->width, H = live->height;
    const int scale = W >= 480 ? 2 : 1;
    const uint32_t margin = 8u * (uint32_t)scale, text_h = DEMO_TEXT_HEIGHT * (uint32_t)scale;
    const uint32_t bar_h = 6u * (uint32_t)scale;
    const uint32_t width = 3 * W + 4 * margin;
    const uint32_t top = margin + text_h + margin / 2;
    const uint32_t bar_y = top + H + margin / 2;
    const uint32_t height = bar_y + bar_h + margin / 2 + text_h + margin;
    pb_result r = pb_image_create(width, height, 3, out, err);
    if (r != PB_OK)
        return r;
    pb_image *sheet = *out;
    const float bg[3] = {0.12f, 0.12f, 0.13f}, fg[3] = {0.92f, 0.92f, 0.90f};
    for (size_t p = 0; p < (size_t)width * height; p++)
        memcpy(sheet->pixels + 3 * p, bg, sizeof bg);
    const pb_image *panels[3] = {live, baked, heat};
    for (int i = 0; i < 3; i++) {
        uint32_t x0 = margin + (uint32_t)i * (W + margin);
        put_panel(sheet, panels[i], x0, top, i < 2);
        demo_text(sheet, (int)x0, (int)margin, scale, captions[i], fg);
    }
    /* The heat map's scale, under it. */
    const uint32_t x0 = margin + 2 * (W + margin);
    for (uint32_t x = 0; x < W; x++) {
        float c[3];
        heat_color((double)x / (double)(W - 1 ? W - 1 : 1), c);
        for (uint32_t y = 0; y < bar_h; y++)
            memcpy(sheet->pixels + ((size_t)(bar_y + y) * width + x0 + x) * 3, c, sizeof c);
    }
    char label[64];
    const int ty = (int)(bar_y + bar_h + margin / 2);
    demo_text(sheet, (int)x0, ty, scale, "0", fg);
    snprintf(label, sizeof label, "%.3g", full_scale);
    demo_text(sheet, (int)(x0 + W) - demo_text_width(label, scale), ty, scale, label, fg);
    const char *what = "ABS DIFFERENCE (SRGB 0-1)";
    demo_text(sheet, (int)(x0 + W / 2) - demo_text_width(what, scale) / 2, ty, scale, what, fg);
    return PB_OK;
}
