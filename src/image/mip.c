/* Mip pyramids and the anisotropic filtered lookup.
 *
 * Build: each level halves each size (rounding down, never below 1) and every
 * coarse texel is the exact area average of the finer texels under it.  The
 * filter is separable: along one axis, coarse texel i of m covers the fine
 * interval [i*n/m, (i+1)*n/m) of n texels, and each fine texel weighs by its
 * overlap with that interval.  For even n that is the 2-tap box; for odd n
 * it spreads over 3 (or 4) texels with fractional weights, so odd sizes get
 * no half-texel shift and every level keeps the image's exact average.
 * With alpha, colour is premultiplied first, so masked-out paint (alpha 0,
 * arbitrary colour) cannot bleed into the coarse levels.
 *
 * Lookup: the footprint parallelogram spanned by the two axis vectors is
 * replaced by the ellipse with the same second moments (eigen-decomposition
 * of a a^T + b b^T; for an axis-aligned rectangle the two widths are its
 * sides).  The minor width picks the level (trilinear between two levels),
 * clamped so major/minor <= max_anisotropy; along the major axis n =
 * ceil(major / minor) trilinear taps, evenly spaced over the major width,
 * are averaged, which is a box over the footprint's length convolved with a
 * texel-wide tent.  Below one texel the lookup is bilinear on level 0.
 * The pyramid is immutable after creation; the lookup reads it only and
 * uses the stack, so any number of threads may sample one pyramid. */
#include "paintbake/image.h"

#include "core/struct_size.h"
#include "core/checked.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_LEVELS = 34 };

typedef struct mip_level {
    uint32_t width, height;
    double scale_x, scale_y; /* level texels per level-0 pixel */
    float *texels;
} mip_level;

struct pb_mip_pyramid {
    uint32_t width, height, channels, level_count;
    int alpha; /* alpha channel index or -1 */
    double max_anisotropy;
    mip_level levels[MAX_LEVELS];
};

/* Resamples `count` lines of n samples (stride `step` floats between samples,
 * `line_step` between lines, nc channels per sample) down to m samples.
 * dst uses the same layout with its own strides. */
static void downsample_axis(const float *src, size_t n, size_t src_step, size_t src_line,
                            float *dst, size_t m, size_t dst_step, size_t dst_line, size_t count,
                            uint32_t nc)
{
    double ratio = (double)n / (double)m;
    for (size_t i = 0; i < m; i++) {
        double lo = (double)i * ratio, hi = (double)(i + 1) * ratio;
        size_t j0 = (size_t)floor(lo), j1 = (size_t)ceil(hi);
        if (j1 > n)
            j1 = n;
        for (size_t line = 0; line < count; line++) {
            float acc[4] = {0, 0, 0, 0};
            for (size_t j = j0; j < j1; j++) {
                double a = lo > (double)j ? lo : (double)j;
                double b = hi < (double)(j + 1) ? hi : (double)(j + 1);
                double wgt = (b - a) / ratio;
                if (wgt <= 0.0)
                    continue;
                const float *s = src + line * src_line + j * src_step;
                for (uint32_t c = 0; c < nc; c++)
                    acc[c] += (float)(wgt * s[c]);
            }
            float *d = dst + line * dst_line + i * dst_step;
            for (uint32_t c = 0; c < nc; c++)
                d[c] = acc[c];
        }
    }
}

pb_result pb_mip_create(const pb_image *image, const pb_mip_options *options,
                        pb_mip_pyramid **out_mip, pb_error *err)
{
    if (out_mip == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "out_mip is NULL");
    *out_mip = NULL;
    if (image == NULL || image->pixels == NULL || image->width == 0 || image->height == 0 ||
        image->channels < 1 || image->channels > 4)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_mip_create: image is NULL, empty or has a bad channel count");
    if (PB_CHECK_OPTIONS(options, pb_mip_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    pb_mip_options opt = options ? *options : (pb_mip_options){.alpha = PB_MIP_ALPHA_AUTO};
    uint32_t nc = image->channels;
    int alpha = -1;
    switch (opt.alpha) {
    case PB_MIP_ALPHA_AUTO:
        alpha = (nc == 2 || nc == 4) ? (int)nc - 1 : -1;
        break;
    case PB_MIP_ALPHA_NONE:
        alpha = -1;
        break;
    case PB_MIP_ALPHA_LAST:
        if (nc < 2)
            return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                                "pb_mip_create: PB_MIP_ALPHA_LAST needs 2 or more channels");
        alpha = (int)nc - 1;
        break;
    default:
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_mip_create: unknown alpha mode %d", (int)opt.alpha);
    }
    if (opt.max_anisotropy == 0.0f)
        opt.max_anisotropy = 16.0f;
    if (!(opt.max_anisotropy >= 1.0f) || opt.max_anisotropy > 1024.0f)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_mip_create: max_anisotropy %g must be in [1, 1024]",
                            (double)opt.max_anisotropy);

    pb_mip_pyramid *mip = calloc(1, sizeof *mip);
    if (mip == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory for a mip pyramid");
    mip->width = image->width;
    mip->height = image->height;
    mip->channels = nc;
    mip->alpha = alpha;
    mip->max_anisotropy = opt.max_anisotropy;

    float *scratch = NULL;
    uint32_t w = image->width, h = image->height;
    for (uint32_t l = 0; l < MAX_LEVELS; l++) {
        mip_level *lv = mip->levels + l;
        lv->width = w;
        lv->height = h;
        lv->scale_x = (double)w / image->width;
        lv->scale_y = (double)h / image->height;
        size_t samples;
        if (!pb_mul_size((size_t)w * h, nc, &samples) ||
            (lv->texels = pb_calloc_array(samples, sizeof(float))) == NULL)
            goto no_memory;
        mip->level_count = l + 1;
        if (l == 0) {
            memcpy(lv->texels, image->pixels, samples * sizeof(float));
            if (alpha >= 0)
                for (size_t i = 0; i < (size_t)w * h; i++) {
                    float *p = lv->texels + i * nc;
                    for (uint32_t c = 0; c < nc; c++)
                        if ((int)c != alpha)
                            p[c] *= p[alpha];
                }
        } else {
            const mip_level *up = lv - 1;
            /* horizontal: up (uw x uh) -> scratch (w x uh); vertical: scratch -> lv (w x h) */
            float *tmp = pb_realloc_array(scratch, (size_t)w * up->height, nc * sizeof(float));
            if (tmp == NULL)
                goto no_memory;
            scratch = tmp;
            downsample_axis(up->texels, up->width, nc, (size_t)up->width * nc, scratch, w, nc,
                            (size_t)w * nc, up->height, nc);
            downsample_axis(scratch, up->height, (size_t)w * nc, nc, lv->texels, h, (size_t)w * nc,
                            nc, w, nc);
        }
        if (w == 1 && h == 1)
            break;
        w = w > 1 ? w / 2 : 1;
        h = h > 1 ? h / 2 : 1;
    }
    free(scratch);
    *out_mip = mip;
    return PB_OK;
no_memory:
    free(scratch);
    pb_mip_destroy(mip);
    return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory for a mip pyramid");
}

void pb_mip_destroy(pb_mip_pyramid *mip)
{
    if (mip == NULL)
        return;
    for (uint32_t l = 0; l < mip->level_count; l++)
        free(mip->levels[l].texels);
    free(mip);
}

uint32_t pb_mip_width(const pb_mip_pyramid *mip)
{
    return mip ? mip->width : 0;
}
uint32_t pb_mip_height(const pb_mip_pyramid *mip)
{
    return mip ? mip->height : 0;
}
uint32_t pb_mip_channels(const pb_mip_pyramid *mip)
{
    return mip ? mip->channels : 0;
}
uint32_t pb_mip_level_count(const pb_mip_pyramid *mip)
{
    return mip ? mip->level_count : 0;
}
int pb_mip_alpha_channel(const pb_mip_pyramid *mip)
{
    return mip ? mip->alpha : -1;
}

const float *pb_mip_level(const pb_mip_pyramid *mip, uint32_t level, uint32_t *out_width,
                          uint32_t *out_height)
{
    if (mip == NULL || level >= mip->level_count)
        return NULL;
    if (out_width)
        *out_width = mip->levels[level].width;
    if (out_height)
        *out_height = mip->levels[level].height;
    return mip->levels[level].texels;
}

static uint32_t clamp_index(double i, uint32_t n)
{
    if (!(i > 0.0)) /* also NaN */
        return 0;
    if (i >= (double)(n - 1))
        return n - 1;
    return (uint32_t)i;
}

/* Bilinear tap of one level at level-0 position (x, y), clamp-to-edge,
 * accumulated into acc with weight wgt. */
static void bilinear(const pb_mip_pyramid *mip, uint32_t level, double x, double y, double wgt,
                     double *acc)
{
    const mip_level *lv = mip->levels + level;
    uint32_t nc = mip->channels;
    double fx = x * lv->scale_x - 0.5, fy = y * lv->scale_y - 0.5;
    double x0f = floor(fx), y0f = floor(fy);
    double tx = fx - x0f, ty = fy - y0f;
    uint32_t x0 = clamp_index(x0f, lv->width), x1 = clamp_index(x0f + 1.0, lv->width);
    uint32_t y0 = clamp_index(y0f, lv->height), y1 = clamp_index(y0f + 1.0, lv->height);
    const float *r0 = lv->texels + (size_t)y0 * lv->width * nc;
    const float *r1 = lv->texels + (size_t)y1 * lv->width * nc;
    double w00 = (1 - tx) * (1 - ty) * wgt, w10 = tx * (1 - ty) * wgt;
    double w01 = (1 - tx) * ty * wgt, w11 = tx * ty * wgt;
    for (uint32_t c = 0; c < nc; c++)
        acc[c] += w00 * r0[x0 * nc + c] + w10 * r0[x1 * nc + c] + w01 * r1[x0 * nc + c] +
                  w11 * r1[x1 * nc + c];
}

int pb_mip_sample(const pb_mip_pyramid *mip, double x, double y, const double axis_u[2],
                  const double axis_v[2], float *out)
{
    if (mip == NULL || out == NULL)
        return 0;
    uint32_t nc = mip->channels;
    double acc[4] = {0, 0, 0, 0};
    double au[2] = {axis_u ? axis_u[0] : 0.0, axis_u ? axis_u[1] : 0.0};
    double av[2] = {axis_v ? axis_v[0] : 0.0, axis_v ? axis_v[1] : 0.0};
    if (!isfinite(x) || !isfinite(y) || !isfinite(au[0]) || !isfinite(au[1]) || !isfinite(av[0]) ||
        !isfinite(av[1])) {
        for (uint32_t c = 0; c < nc; c++)
            out[c] = 0.0f;
        return (int)nc;
    }
    /* A footprint wider than any image reads the coarsest level; bounding it
     * keeps the moments below finite overflow. */
    double widest = fmax(fmax(fabs(au[0]), fabs(au[1])), fmax(fabs(av[0]), fabs(av[1])));
    if (widest > 1e9) {
        double shrink = 1e9 / widest;
        au[0] *= shrink, au[1] *= shrink, av[0] *= shrink, av[1] *= shrink;
    }
    /* Second moments of the parallelogram: M = a a^T + b b^T. */
    double A = au[0] * au[0] + av[0] * av[0];
    double B = au[0] * au[1] + av[0] * av[1];
    double C = au[1] * au[1] + av[1] * av[1];
    double mean = 0.5 * (A + C), half_diff = 0.5 * (A - C);
    double d = sqrt(half_diff * half_diff + B * B);
    double l1 = mean + d, l2 = mean - d;
    if (l2 < 0.0)
        l2 = 0.0;
    double major = sqrt(l1), minor = sqrt(l2);
    double ex = 1.0, ey = 0.0; /* unit major direction */
    if (fabs(B) > 1e-300) {
        ex = l1 - C;
        ey = B;
        double len = sqrt(ex * ex + ey * ey);
        if (len > 0.0) {
            ex /= len;
            ey /= len;
        } else {
            ex = 1.0;
            ey = 0.0;
        }
    } else if (C > A) {
        ex = 0.0;
        ey = 1.0;
    }
    if (minor < major / mip->max_anisotropy)
        minor = major / mip->max_anisotropy;

    /* Level of detail from the minor width, in level-0 pixels. */
    double lod = minor > 1.0 ? log2(minor) : 0.0;
    double max_lod = (double)(mip->level_count - 1);
    if (lod > max_lod)
        lod = max_lod;
    uint32_t l0 = (uint32_t)floor(lod);
    double lt = lod - (double)l0;
    uint32_t l1i = l0 + 1 < mip->level_count ? l0 + 1 : l0;

    uint32_t taps = 1;
    double spacing = minor > 1.0 ? minor : 1.0; /* taps at most a texel apart on level l0 */
    if (major > spacing) {
        double n = ceil(major / spacing - 1e-9);
        taps = n < 1.0 ? 1u : n > 1024.0 ? 1024u : (uint32_t)n;
    }
    double wtap = 1.0 / taps;
    for (uint32_t k = 0; k < taps; k++) {
        double t = ((k + 0.5) / taps - 0.5) * major;
        double px = x + t * ex, py = y + t * ey;
        if (lt > 0.0 && l1i != l0) {
            bilinear(mip, l0, px, py, wtap * (1.0 - lt), acc);
            bilinear(mip, l1i, px, py, wtap * lt, acc);
        } else {
            bilinear(mip, l0, px, py, wtap, acc);
        }
    }
    if (mip->alpha >= 0) {
        double a = acc[mip->alpha];
        for (uint32_t c = 0; c < nc; c++)
            if ((int)c != mip->alpha)
                out[c] = a > 1e-12 ? (float)(acc[c] / a) : 0.0f;
        out[mip->alpha] = (float)a;
    } else {
        for (uint32_t c = 0; c < nc; c++)
            out[c] = (float)acc[c];
    }
    return (int)nc;
}
