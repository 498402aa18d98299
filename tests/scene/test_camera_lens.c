/* Production camera intrinsics (pb_camera_set_lens): film backs with each
 * film fit and aperture offsets, orthographic sizes, clipping, each against
 * hand-computed pixels; equality with the field-of-view form where the two
 * describe the same camera; the Jacobian and the pixel ray of an offset
 * film back; and every invalid lens. */
#include "paintbake/camera.h"

#include "test_util.h"

#include <math.h>

/* A camera at (0,0,10) looking at the origin with +Y up: world (X, Y, Z)
 * is camera-space (X, Y, Z - 10), at depth 10 - Z. */
static pb_camera placed(pb_projection projection)
{
    const double eye[3] = {0, 0, 10}, at[3] = {0, 0, 0}, up[3] = {0, 1, 0};
    pb_camera c;
    pb_error err;
    PB_CHECK(pb_camera_look_at(eye, at, up, projection,
                               projection == PB_PROJECTION_PERSPECTIVE ? 40 : 1, &c,
                               &err) == PB_OK);
    return c;
}

static pb_camera with_lens(pb_projection projection, const pb_camera_lens *lens)
{
    pb_camera c = placed(projection);
    pb_error err;
    pb_error_clear(&err);
    pb_result r = pb_camera_set_lens(&c, lens, &err);
    if (r != PB_OK)
        fprintf(stderr, "set_lens failed: %s\n", err.message);
    PB_CHECK(r == PB_OK);
    return c;
}

static void check_pixel(const pb_camera *c, uint32_t w, uint32_t h, double X, double Y, double Z,
                        double ex, double ey)
{
    const double P[3] = {X, Y, Z};
    double x, y, d;
    PB_CHECK(pb_camera_project(c, w, h, P, &x, &y, &d) == 1);
    PB_CHECK_NEAR(x, ex, 1e-9);
    PB_CHECK_NEAR(y, ey, 1e-9);
    PB_CHECK_NEAR(d, 10 - Z, 1e-12);
}

static pb_camera_lens film_back(double f, double hap, double vap, double hoff, double voff,
                                pb_film_fit fit)
{
    pb_camera_lens l = {0};
    l.model = PB_LENS_FILM_BACK;
    l.focal_length_mm = f;
    l.horizontal_aperture_mm = hap;
    l.vertical_aperture_mm = vap;
    l.horizontal_aperture_offset_mm = hoff;
    l.vertical_aperture_offset_mm = voff;
    l.film_fit = fit;
    return l;
}

/* f 50 mm, 36 x 24 mm on 360 x 240: 10 px per mm.  Point (1, 0.5) at depth
 * 10: f cx/d = 5 mm, f cy/d = 2.5 mm, so x = 180 + 50, y = 120 - 25. */
PB_TEST(film_back_matching_aspect)
{
    for (int fit = PB_FILM_FIT_FILL; fit <= PB_FILM_FIT_OVERSCAN; fit++) {
        pb_camera_lens l = film_back(50, 36, 24, 0, 0, (pb_film_fit)fit);
        pb_camera c = with_lens(PB_PROJECTION_PERSPECTIVE, &l);
        check_pixel(&c, 360, 240, 1, 0.5, 0, 230, 95);
        check_pixel(&c, 360, 240, 0, 0, -10, 180, 120);
    }
}

/* Offsets move the image on the film (USD's convention): x = W/2 + s (5 - 2),
 * y = H/2 - s (2.5 - (-1)). */
PB_TEST(film_back_offsets)
{
    pb_camera_lens l = film_back(50, 36, 24, 2, -1, PB_FILM_FIT_FILL);
    pb_camera c = with_lens(PB_PROJECTION_PERSPECTIVE, &l);
    check_pixel(&c, 360, 240, 1, 0.5, 0, 210, 85);
    check_pixel(&c, 360, 240, 0, 0, 0, 160, 110);
}

/* 36 x 24 mm on a square 360 x 360 image: the width fits at 10 px/mm, the
 * height at 15.  fill and vertical take 15, horizontal and overscan 10. */
PB_TEST(film_back_fits)
{
    const struct {
        pb_film_fit fit;
        double s;
    } cases[4] = {{PB_FILM_FIT_FILL, 15},
                  {PB_FILM_FIT_HORIZONTAL, 10},
                  {PB_FILM_FIT_VERTICAL, 15},
                  {PB_FILM_FIT_OVERSCAN, 10}};
    for (int i = 0; i < 4; i++) {
        pb_camera_lens l = film_back(50, 36, 24, 0, 0, cases[i].fit);
        pb_camera c = with_lens(PB_PROJECTION_PERSPECTIVE, &l);
        check_pixel(&c, 360, 360, 1, 0.5, 0, 180 + 5 * cases[i].s, 180 - 2.5 * cases[i].s);
    }
    /* A wide image (720 x 240): the width fits at 20 px/mm, the height at 10. */
    pb_camera_lens fill = film_back(50, 36, 24, 0, 0, PB_FILM_FIT_FILL);
    pb_camera cf = with_lens(PB_PROJECTION_PERSPECTIVE, &fill);
    check_pixel(&cf, 720, 240, 1, 0.5, 0, 360 + 100, 120 - 50);
    pb_camera_lens over = film_back(50, 36, 24, 0, 0, PB_FILM_FIT_OVERSCAN);
    pb_camera co = with_lens(PB_PROJECTION_PERSPECTIVE, &over);
    check_pixel(&co, 720, 240, 1, 0.5, 0, 360 + 50, 120 - 25);
}

/* Apertures not given take USD's defaults, 20.955 x 15.2908 mm. */
PB_TEST(film_back_default_apertures)
{
    pb_camera_lens l = film_back(50, 0, 0, 0, 0, PB_FILM_FIT_HORIZONTAL);
    pb_camera c = with_lens(PB_PROJECTION_PERSPECTIVE, &l);
    double s = 1000 / 20.955;
    check_pixel(&c, 1000, 700, 1, 0.5, 0, 500 + s * 5, 350 - s * 2.5);
}

/* A film back with a vertical fit is a field-of-view camera with
 * tan(fov/2) = (v_aperture / 2) / f, at any image size. */
PB_TEST(film_back_equals_field_of_view)
{
    pb_camera_lens l = film_back(35, 36, 24, 0, 0, PB_FILM_FIT_VERTICAL);
    pb_camera c = with_lens(PB_PROJECTION_PERSPECTIVE, &l);
    double fov = 2 * atan(12.0 / 35.0) * 180 / 3.14159265358979323846;
    PB_CHECK_NEAR(c.fov_y_deg, fov, 1e-12);
    const double eye[3] = {0, 0, 10}, at[3] = {0, 0, 0}, up[3] = {0, 1, 0};
    pb_camera f;
    pb_error err;
    PB_CHECK(pb_camera_look_at(eye, at, up, PB_PROJECTION_PERSPECTIVE, fov, &f, &err) == PB_OK);
    const double pts[3][3] = {{1, 0.5, 0}, {-2, 1.5, 3}, {0.3, -4, -7}};
    const uint32_t sizes[3][2] = {{640, 480}, {480, 640}, {1920, 817}};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double xa, ya, xb, yb;
            PB_CHECK(pb_camera_project(&c, sizes[j][0], sizes[j][1], pts[i], &xa, &ya, NULL));
            PB_CHECK(pb_camera_project(&f, sizes[j][0], sizes[j][1], pts[i], &xb, &yb, NULL));
            PB_CHECK_NEAR(xa, xb, 1e-9);
            PB_CHECK_NEAR(ya, yb, 1e-9);
        }
}

/* ortho_width 4 on 200 x 100: 50 px per unit; ortho_height 4: 25; both 4 x 4
 * on 200 x 100: fill 50, overscan 25. */
PB_TEST(ortho_sizes)
{
    pb_camera_lens l = {0};
    l.model = PB_LENS_ORTHO_SIZE;
    l.ortho_width = 4;
    pb_camera cw = with_lens(PB_PROJECTION_ORTHOGRAPHIC, &l);
    check_pixel(&cw, 200, 100, 1, 0.5, 3, 150, 25);
    l.ortho_width = 0;
    l.ortho_height = 4;
    pb_camera ch = with_lens(PB_PROJECTION_ORTHOGRAPHIC, &l);
    check_pixel(&ch, 200, 100, 1, 0.5, 3, 125, 37.5);
    PB_CHECK_NEAR(ch.ortho_height, 4, 0);
    l.ortho_width = 4;
    pb_camera cf = with_lens(PB_PROJECTION_ORTHOGRAPHIC, &l);
    check_pixel(&cf, 200, 100, 1, 0.5, 3, 150, 25);
    l.film_fit = PB_FILM_FIT_OVERSCAN;
    pb_camera co = with_lens(PB_PROJECTION_ORTHOGRAPHIC, &l);
    check_pixel(&co, 200, 100, 1, 0.5, 3, 125, 37.5);
    /* ortho_height alone equals the constructor's ortho_height form. */
    const double eye[3] = {0, 0, 10}, at[3] = {0, 0, 0}, up[3] = {0, 1, 0};
    pb_camera o;
    pb_error err;
    PB_CHECK(pb_camera_look_at(eye, at, up, PB_PROJECTION_ORTHOGRAPHIC, 4, &o, &err) == PB_OK);
    check_pixel(&o, 200, 100, 1, 0.5, 3, 125, 37.5);
}

/* Depths outside [near, far] do not project, for any model. */
PB_TEST(clipping)
{
    pb_camera_lens l = {0};
    l.near_clip = 6;
    l.far_clip = 20;
    pb_camera c = with_lens(PB_PROJECTION_PERSPECTIVE, &l);
    const double in[3] = {0, 0, 0}, near[3] = {0, 0, 5}, far[3] = {0, 0, -15};
    const double at_near[3] = {0, 0, 4}, at_far[3] = {0, 0, -10};
    double x, y, d;
    PB_CHECK(pb_camera_project(&c, 100, 100, in, &x, &y, &d) == 1);
    PB_CHECK(pb_camera_project(&c, 100, 100, near, &x, &y, &d) == 0);
    PB_CHECK(isnan(x));
    PB_CHECK_NEAR(d, 5, 0);
    PB_CHECK(pb_camera_project(&c, 100, 100, far, &x, &y, &d) == 0);
    PB_CHECK(pb_camera_project(&c, 100, 100, at_near, &x, &y, &d) == 1);
    PB_CHECK(pb_camera_project(&c, 100, 100, at_far, &x, &y, &d) == 1);
    /* No clipping by default: any depth > 0 projects. */
    pb_camera n = placed(PB_PROJECTION_PERSPECTIVE);
    const double close[3] = {0, 0, 9.999};
    PB_CHECK(pb_camera_project(&n, 100, 100, close, &x, &y, &d) == 1);
}

/* An offset film back on a mismatched aspect: the Jacobian agrees with
 * central differences, and the pixel ray through a projected point passes
 * through it. */
PB_TEST(film_back_jacobian_and_ray)
{
    pb_camera_lens l = film_back(42, 30, 20, 1.5, -0.75, PB_FILM_FIT_FILL);
    pb_camera c = placed(PB_PROJECTION_PERSPECTIVE);
    const double eye[3] = {3, 2, 4}, at[3] = {-0.5, 0.25, 0.1}, up[3] = {0.2, 1, -0.3};
    pb_error err;
    PB_CHECK(pb_camera_look_at(eye, at, up, PB_PROJECTION_PERSPECTIVE, 50, &c, &err) == PB_OK);
    PB_CHECK(pb_camera_set_lens(&c, &l, &err) == PB_OK);
    const double P[3] = {0.3, -0.2, 0.7};
    double J[9];
    PB_CHECK(pb_camera_project_jacobian(&c, 400, 300, P, J) == 1);
    for (int j = 0; j < 3; j++) {
        double a[3] = {P[0], P[1], P[2]}, b[3] = {P[0], P[1], P[2]};
        const double h = 1e-5;
        a[j] += h;
        b[j] -= h;
        double xa, ya, xb, yb;
        pb_camera_project(&c, 400, 300, a, &xa, &ya, NULL);
        pb_camera_project(&c, 400, 300, b, &xb, &yb, NULL);
        PB_CHECK_NEAR(J[0 + j], (xa - xb) / (2 * h), 1e-4);
        PB_CHECK_NEAR(J[3 + j], (ya - yb) / (2 * h), 1e-4);
    }
    double x, y, d;
    PB_CHECK(pb_camera_project(&c, 400, 300, P, &x, &y, &d) == 1);
    double o[3], dir[3];
    pb_camera_pixel_ray(&c, 400, 300, x, y, o, dir);
    double t = d / (dir[0] * c.forward[0] + dir[1] * c.forward[1] + dir[2] * c.forward[2]);
    for (int i = 0; i < 3; i++)
        PB_CHECK_NEAR(o[i] + t * dir[i], P[i], 1e-9);
}

static void check_bad(pb_projection projection, pb_camera_lens l, const char *message)
{
    pb_camera c = placed(projection), before = c;
    pb_error err;
    pb_error_clear(&err);
    PB_CHECK(pb_camera_set_lens(&c, &l, &err) != PB_OK);
    PB_CHECK_STR_CONTAINS(err.message, message);
    PB_CHECK(memcmp(&c, &before, sizeof c) == 0);
}

PB_TEST(invalid_lens)
{
    pb_camera_lens fb = film_back(50, 36, 24, 0, 0, PB_FILM_FIT_FILL);
    pb_camera_lens l = fb;
    l.focal_length_mm = 0;
    check_bad(PB_PROJECTION_PERSPECTIVE, l, "focal_length_mm must be a finite number > 0");
    l = fb;
    l.horizontal_aperture_mm = -1;
    check_bad(PB_PROJECTION_PERSPECTIVE, l, "horizontal_aperture_mm must be");
    l = fb;
    l.vertical_aperture_mm = INFINITY;
    check_bad(PB_PROJECTION_PERSPECTIVE, l, "vertical_aperture_mm must be");
    l = fb;
    l.vertical_aperture_offset_mm = NAN;
    check_bad(PB_PROJECTION_PERSPECTIVE, l, "vertical_aperture_offset_mm must be finite");
    check_bad(PB_PROJECTION_ORTHOGRAPHIC, fb, "a film back is for a perspective camera");
    pb_camera_lens o = {0};
    o.model = PB_LENS_ORTHO_SIZE;
    check_bad(PB_PROJECTION_ORTHOGRAPHIC, o, "needs ortho_width or ortho_height");
    o.ortho_width = 2;
    check_bad(PB_PROJECTION_PERSPECTIVE, o, "an ortho size is for an orthographic camera");
    pb_camera_lens clip = {0};
    clip.near_clip = -1;
    check_bad(PB_PROJECTION_PERSPECTIVE, clip, "near_clip must be a finite number >= 0");
    clip.near_clip = 5;
    clip.far_clip = 5;
    check_bad(PB_PROJECTION_PERSPECTIVE, clip, "far_clip must be greater than near_clip");
    pb_camera_lens fit = fb;
    fit.film_fit = (pb_film_fit)9;
    check_bad(PB_PROJECTION_PERSPECTIVE, fit, "unknown film fit");
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
