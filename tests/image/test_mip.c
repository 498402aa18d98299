/* Mip pyramids and the filtered lookup, against analytic references:
 * level sizes, exact area averages on odd sizes, whole-image footprints
 * returning the image average, 1-pixel footprints interpolating a smooth
 * function, anisotropic footprints averaging along their length only,
 * premultiplied alpha, clamp-to-edge borders, and concurrent lookups. */
#include "paintbake/image.h"

#include "test_util.h"

#include <pthread.h>
#include <stdint.h>

static const double PI = 3.14159265358979323846;

static pb_image *new_image(uint32_t w, uint32_t h, uint32_t nc)
{
    pb_image *img = NULL;
    pb_error err;
    if (pb_image_create(w, h, nc, &img, &err) != PB_OK)
        return NULL;
    return img;
}

static void fill_random(pb_image *img, uint32_t seed)
{
    size_t n = (size_t)img->width * img->height * img->channels;
    for (size_t i = 0; i < n; i++) {
        seed = seed * 1664525u + 1013904223u;
        img->pixels[i] = (float)(seed >> 8) / 16777216.0f;
    }
}

static double image_average(const pb_image *img, uint32_t c)
{
    double sum = 0;
    size_t n = (size_t)img->width * img->height;
    for (size_t i = 0; i < n; i++)
        sum += img->pixels[i * img->channels + c];
    return sum / (double)n;
}

static pb_mip_pyramid *new_mip(const pb_image *img, const pb_mip_options *opt)
{
    pb_mip_pyramid *mip = NULL;
    pb_error err;
    PB_CHECK(pb_mip_create(img, opt, &mip, &err) == PB_OK);
    return mip;
}

PB_TEST(level_sizes)
{
    struct {
        uint32_t w, h, levels;
    } cases[] = {{64, 64, 7}, {13, 7, 4}, {1, 1, 1}, {1, 9, 4}, {100, 3, 7}, {2, 2, 2}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        pb_image *img = new_image(cases[i].w, cases[i].h, 1);
        pb_mip_pyramid *mip = new_mip(img, NULL);
        PB_CHECK(pb_mip_level_count(mip) == cases[i].levels);
        uint32_t w = cases[i].w, h = cases[i].h;
        for (uint32_t l = 0; l < pb_mip_level_count(mip); l++) {
            uint32_t lw = 0, lh = 0;
            PB_CHECK(pb_mip_level(mip, l, &lw, &lh) != NULL);
            PB_CHECK(lw == w && lh == h);
            w = w > 1 ? w / 2 : 1;
            h = h > 1 ? h / 2 : 1;
        }
        uint32_t lw = 0, lh = 0;
        pb_mip_level(mip, pb_mip_level_count(mip) - 1, &lw, &lh);
        PB_CHECK(lw == 1 && lh == 1);
        PB_CHECK(pb_mip_level(mip, pb_mip_level_count(mip), NULL, NULL) == NULL);
        pb_mip_destroy(mip);
        pb_image_destroy(img);
    }
}

PB_TEST(box_filter_even_and_odd)
{
    /* 4x2 -> 2x1: plain 2x2 box. */
    pb_image *img = new_image(4, 2, 1);
    const float v[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    for (int i = 0; i < 8; i++)
        img->pixels[i] = v[i];
    pb_mip_pyramid *mip = new_mip(img, NULL);
    const float *l1 = pb_mip_level(mip, 1, NULL, NULL);
    PB_CHECK_NEAR(l1[0], (1 + 2 + 5 + 6) / 4.0, 1e-6);
    PB_CHECK_NEAR(l1[1], (3 + 4 + 7 + 8) / 4.0, 1e-6);
    pb_mip_destroy(mip);
    pb_image_destroy(img);

    /* 3x1 -> 1x1 is the mean; 5x1 -> 2x1 covers [0,2.5) and [2.5,5). */
    img = new_image(5, 1, 1);
    const float u[5] = {1, 2, 4, 8, 16};
    for (int i = 0; i < 5; i++)
        img->pixels[i] = u[i];
    mip = new_mip(img, NULL);
    l1 = pb_mip_level(mip, 1, NULL, NULL);
    PB_CHECK_NEAR(l1[0], (1 + 2 + 0.5 * 4) / 2.5, 1e-6);
    PB_CHECK_NEAR(l1[1], (0.5 * 4 + 8 + 16) / 2.5, 1e-6);
    pb_mip_destroy(mip);
    pb_image_destroy(img);

    /* Every level of odd-sized images keeps the image average. */
    uint32_t sizes[][2] = {{13, 7}, {31, 17}, {5, 45}, {64, 33}};
    for (size_t s = 0; s < 4; s++) {
        img = new_image(sizes[s][0], sizes[s][1], 3);
        fill_random(img, (uint32_t)s + 7);
        mip = new_mip(img, NULL);
        for (uint32_t l = 0; l < pb_mip_level_count(mip); l++) {
            uint32_t lw, lh;
            const float *t = pb_mip_level(mip, l, &lw, &lh);
            for (uint32_t c = 0; c < 3; c++) {
                double sum = 0;
                for (size_t i = 0; i < (size_t)lw * lh; i++)
                    sum += t[i * 3 + c];
                PB_CHECK_NEAR(sum / ((double)lw * lh), image_average(img, c), 2e-6);
            }
        }
        pb_mip_destroy(mip);
        pb_image_destroy(img);
    }
}

PB_TEST(whole_image_footprint_is_average)
{
    uint32_t sizes[][2] = {{64, 64}, {48, 20}, {37, 53}, {128, 16}};
    for (size_t s = 0; s < 4; s++) {
        uint32_t w = sizes[s][0], h = sizes[s][1];
        pb_image *img = new_image(w, h, 3);
        fill_random(img, 99u + (uint32_t)s);
        pb_mip_pyramid *mip = new_mip(img, NULL);
        float out[3];
        const double au[2] = {w, 0}, av[2] = {0, h};
        PB_CHECK(pb_mip_sample(mip, w / 2.0, h / 2.0, au, av, out) == 3);
        /* a footprint far larger than the image lands on the 1x1 level */
        float big[3];
        const double bu[2] = {1e4, 0}, bv[2] = {0, 1e4};
        pb_mip_sample(mip, w / 2.0, h / 2.0, bu, bv, big);
        for (uint32_t c = 0; c < 3; c++) {
            double avg = image_average(img, c);
            /* the taps land on texel centres of area-exact levels, so this is
             * exact (to float rounding) for odd sizes too */
            double tol = 1e-5;
            PB_CHECK_NEAR(out[c], avg, tol);
            PB_CHECK_NEAR(big[c], avg, 1e-5);
        }
        pb_mip_destroy(mip);
        pb_image_destroy(img);
    }
}

static double smooth(double x, double y)
{
    return 0.5 + 0.25 * sin(2 * PI * x / 64.0) * cos(2 * PI * y / 48.0) + 0.1 * x / 96.0;
}

PB_TEST(pixel_footprint_interpolates_smooth_image)
{
    uint32_t w = 96, h = 80;
    pb_image *img = new_image(w, h, 1);
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++)
            img->pixels[(size_t)y * w + x] = (float)smooth(x + 0.5, y + 0.5);
    pb_mip_pyramid *mip = new_mip(img, NULL);
    /* bilinear error <= h^2/8 * (|f_xx| + |f_yy|) ~ 0.25 * (2pi/48)^2 / 8 * 2 ~ 1.1e-3 */
    double max_err = 0;
    uint32_t s = 1;
    for (int i = 0; i < 2000; i++) {
        s = s * 1664525u + 1013904223u;
        double x = 1.0 + (s >> 8) / 16777216.0 * (w - 2);
        s = s * 1664525u + 1013904223u;
        double y = 1.0 + (s >> 8) / 16777216.0 * (h - 2);
        const double au[2] = {1, 0}, av[2] = {0, 1};
        float out;
        pb_mip_sample(mip, x, y, au, av, &out);
        double e = fabs(out - smooth(x, y));
        if (e > max_err)
            max_err = e;
    }
    fprintf(stderr, "  max error of 1-pixel lookups: %.3g\n", max_err);
    PB_CHECK(max_err < 1.5e-3);
    /* at pixel centres a point footprint returns the texel exactly */
    float out;
    const double zero[2] = {0, 0};
    pb_mip_sample(mip, 10.5, 20.5, zero, zero, &out);
    PB_CHECK(out == img->pixels[20 * w + 10]);
    pb_mip_destroy(mip);
    pb_image_destroy(img);
}

/* Stripes of width 1 pixel: vertical (varying in x) or horizontal. */
static pb_image *stripes(uint32_t n, int vertical)
{
    pb_image *img = new_image(n, n, 1);
    for (uint32_t y = 0; y < n; y++)
        for (uint32_t x = 0; x < n; x++)
            img->pixels[(size_t)y * n + x] = (float)((vertical ? x : y) & 1u);
    return img;
}

PB_TEST(anisotropic_footprint_filters_along_its_length)
{
    pb_image *vert = stripes(64, 1), *horiz = stripes(64, 0);
    pb_mip_pyramid *mv = new_mip(vert, NULL), *mh = new_mip(horiz, NULL);
    const double long_x[2] = {16, 0}, short_y[2] = {0, 1};
    float out;
    /* long along x over vertical stripes: averaged */
    for (double x = 20.5; x < 40; x += 3.7) {
        pb_mip_sample(mv, x, 30.5, long_x, short_y, &out);
        PB_CHECK_NEAR(out, 0.5, 0.02);
    }
    /* long along x over horizontal stripes: each row kept */
    pb_mip_sample(mh, 30.5, 30.5, long_x, short_y, &out);
    PB_CHECK_NEAR(out, 0.0, 1e-6);
    pb_mip_sample(mh, 30.5, 31.5, long_x, short_y, &out);
    PB_CHECK_NEAR(out, 1.0, 1e-6);
    /* the same footprint rotated by 90 degrees swaps the roles */
    const double long_y[2] = {0, 16}, short_x[2] = {1, 0};
    pb_mip_sample(mh, 30.5, 30.5, short_x, long_y, &out);
    PB_CHECK_NEAR(out, 0.5, 0.02);
    pb_mip_sample(mv, 31.5, 30.5, short_x, long_y, &out);
    PB_CHECK_NEAR(out, 1.0, 1e-6);
    /* axis order and sign do not matter */
    const double neg[2] = {0, -16};
    pb_mip_sample(mv, 31.5, 30.5, neg, short_x, &out);
    PB_CHECK_NEAR(out, 1.0, 1e-6);
    /* an isotropic 16-pixel footprint averages both */
    const double iso_u[2] = {16, 0}, iso_v[2] = {0, 16};
    pb_mip_sample(mv, 32, 32, iso_u, iso_v, &out);
    PB_CHECK_NEAR(out, 0.5, 0.02);
    pb_mip_sample(mh, 32, 32, iso_u, iso_v, &out);
    PB_CHECK_NEAR(out, 0.5, 0.02);
    /* a diagonal line footprint over a checkerboard along its own direction
     * (constant along the diagonal x - y) keeps the value */
    pb_image *diag = new_image(64, 64, 1);
    for (uint32_t y = 0; y < 64; y++)
        for (uint32_t x = 0; x < 64; x++)
            diag->pixels[y * 64 + x] = (float)(((x + 64 - y) / 8) & 1u);
    pb_mip_pyramid *md = new_mip(diag, NULL);
    const double along[2] = {10, 10}, across[2] = {0.5, -0.5};
    pb_mip_sample(md, 34.5, 30.5, along, across, &out); /* x - y = 4: inside band 0 */
    PB_CHECK_NEAR(out, 0.0, 1e-6);
    pb_mip_sample(md, 42.5, 30.5, along, across, &out); /* x - y = 12: band 1 */
    PB_CHECK_NEAR(out, 1.0, 1e-6);
    pb_mip_destroy(md);
    pb_image_destroy(diag);
    pb_mip_destroy(mv);
    pb_mip_destroy(mh);
    pb_image_destroy(vert);
    pb_image_destroy(horiz);
}

PB_TEST(coarse_footprints_do_not_alias)
{
    /* 1-pixel stripes seen through 2, 4, 8 ... pixel footprints at arbitrary
     * positions: never a point sample (which would give 0 or 1). */
    pb_image *vert = stripes(256, 1);
    pb_mip_pyramid *mip = new_mip(vert, NULL);
    for (double size = 2; size <= 128; size *= 1.5) {
        const double au[2] = {size, 0}, av[2] = {0, size};
        for (double x = 60.3; x < 190; x += 17.9) {
            float out;
            pb_mip_sample(mip, x, 100.7, au, av, &out);
            PB_CHECK_NEAR(out, 0.5, 0.13);
        }
    }
    pb_mip_destroy(mip);
    pb_image_destroy(vert);
}

PB_TEST(premultiplied_alpha)
{
    /* Left half masked out (alpha 0) with garbage red paint; right half blue, alpha 1. */
    pb_image *img = new_image(32, 32, 4);
    for (uint32_t y = 0; y < 32; y++)
        for (uint32_t x = 0; x < 32; x++) {
            float *p = img->pixels + ((size_t)y * 32 + x) * 4;
            if (x < 16)
                p[0] = 1, p[1] = 0, p[2] = 0, p[3] = 0;
            else
                p[0] = 0, p[1] = 0, p[2] = 1, p[3] = 1;
        }
    pb_mip_pyramid *mip = new_mip(img, NULL);
    PB_CHECK(pb_mip_alpha_channel(mip) == 3);
    float out[4];
    const double au[2] = {32, 0}, av[2] = {0, 32};
    pb_mip_sample(mip, 16, 16, au, av, out);
    PB_CHECK_NEAR(out[0], 0.0, 1e-6);
    PB_CHECK_NEAR(out[2], 1.0, 1e-6);
    PB_CHECK_NEAR(out[3], 0.5, 1e-6);
    /* fully masked: colour 0, alpha 0 */
    const double one[2] = {1, 0}, onev[2] = {0, 1};
    pb_mip_sample(mip, 4.5, 4.5, one, onev, out);
    PB_CHECK(out[0] == 0.0f && out[3] == 0.0f);
    /* without alpha handling the red leaks in */
    pb_mip_options opt = {.alpha = PB_MIP_ALPHA_NONE};
    pb_mip_pyramid *plain = new_mip(img, &opt);
    PB_CHECK(pb_mip_alpha_channel(plain) == -1);
    pb_mip_sample(plain, 16, 16, au, av, out);
    PB_CHECK_NEAR(out[0], 0.5, 1e-6);
    pb_mip_destroy(plain);
    pb_mip_destroy(mip);
    pb_image_destroy(img);
}

PB_TEST(clamp_to_edge_and_bad_input)
{
    pb_image *img = new_image(8, 4, 1);
    fill_random(img, 5);
    pb_mip_pyramid *mip = new_mip(img, NULL);
    const double au[2] = {0.5, 0}, av[2] = {0, 0.5};
    float out;
    pb_mip_sample(mip, -10, 1.5, au, av, &out); /* left of the image: column 0 */
    PB_CHECK_NEAR(out, img->pixels[1 * 8 + 0], 1e-6);
    pb_mip_sample(mip, 3.5, 100, au, av, &out); /* below: last row */
    PB_CHECK_NEAR(out, img->pixels[3 * 8 + 3], 1e-6);
    pb_mip_sample(mip, NAN, 1, au, av, &out);
    PB_CHECK(out == 0.0f);
    const double inf[2] = {INFINITY, 0};
    pb_mip_sample(mip, 1, 1, inf, av, &out);
    PB_CHECK(out == 0.0f);
    pb_mip_sample(mip, 1.5, 1.5, NULL, NULL, &out); /* NULL axes = point */
    PB_CHECK_NEAR(out, img->pixels[1 * 8 + 1], 1e-6);
    pb_mip_destroy(mip);

    pb_mip_pyramid *bad = NULL;
    pb_error err;
    PB_CHECK(pb_mip_create(NULL, NULL, &bad, &err) == PB_ERR_INVALID_ARGUMENT);
    pb_mip_options opt = {.alpha = PB_MIP_ALPHA_AUTO, .max_anisotropy = 0.5f};
    PB_CHECK(pb_mip_create(img, &opt, &bad, &err) == PB_ERR_INVALID_ARGUMENT);
    opt = (pb_mip_options){.alpha = PB_MIP_ALPHA_LAST};
    PB_CHECK(pb_mip_create(img, &opt, &bad, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(bad == NULL);
    pb_mip_destroy(NULL);
    pb_image_destroy(img);
}

typedef struct thread_job {
    const pb_mip_pyramid *mip;
    float *out;
    int count;
} thread_job;

static void *sample_many(void *arg)
{
    thread_job *job = arg;
    for (int i = 0; i < job->count; i++) {
        double s = 1.0 + (i % 37);
        const double au[2] = {s, 0.3 * s}, av[2] = {-0.2, 1.0};
        pb_mip_sample(job->mip, (i * 7) % 128 + 0.25, (i * 13) % 64 + 0.75, au, av, job->out + i);
    }
    return NULL;
}

PB_TEST(concurrent_lookups_match_serial)
{
    pb_image *img = new_image(128, 64, 1);
    fill_random(img, 77);
    pb_mip_pyramid *mip = new_mip(img, NULL);
    enum { N = 20000 };
    static float serial[N], a[N], b[N];
    thread_job js = {mip, serial, N}, ja = {mip, a, N}, jb = {mip, b, N};
    sample_many(&js);
    pthread_t ta, tb;
    PB_CHECK(pthread_create(&ta, NULL, sample_many, &ja) == 0);
    PB_CHECK(pthread_create(&tb, NULL, sample_many, &jb) == 0);
    pthread_join(ta, NULL);
    pthread_join(tb, NULL);
    PB_CHECK(memcmp(serial, a, sizeof a) == 0);
    PB_CHECK(memcmp(serial, b, sizeof b) == 0);
    pb_mip_destroy(mip);
    pb_image_destroy(img);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
