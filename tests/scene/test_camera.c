/* Cameras: projections of known points to hand-computed pixels, the
 * Jacobian against its analytic form, the matrix form against the look-at
 * form, and every invalid input. */
#include "paintbake/camera.h"

#include "test_util.h"

static pb_camera look_at(double ex, double ey, double ez, double ax, double ay, double az,
                         double ux, double uy, double uz, pb_projection proj, double param)
{
    const double eye[3] = {ex, ey, ez}, at[3] = {ax, ay, az}, up[3] = {ux, uy, uz};
    pb_camera c;
    pb_error err;
    pb_error_clear(&err);
    pb_result r = pb_camera_look_at(eye, at, up, proj, param, &c, &err);
    if (r != PB_OK)
        fprintf(stderr, "look_at failed: %s\n", err.message);
    PB_CHECK(r == PB_OK);
    return c;
}

static void check_project(const pb_camera *c, uint32_t w, uint32_t h, double px, double py,
                          double pz, double ex, double ey, double edepth)
{
    const double P[3] = {px, py, pz};
    double x, y, d;
    PB_CHECK(pb_camera_project(c, w, h, P, &x, &y, &d) == 1);
    PB_CHECK_NEAR(x, ex, 1e-12);
    PB_CHECK_NEAR(y, ey, 1e-12);
    PB_CHECK_NEAR(d, edepth, 1e-12);
}

/* eye (0,0,5) looking at the origin, fov 90: f = (100/2)/tan(45) = 50 px
 * per unit at depth 1, so x = 50 + 50*X/depth, y = 50 - 50*Y/depth. */
PB_TEST(perspective_known_pixels)
{
    pb_camera c = look_at(0, 0, 5, 0, 0, 0, 0, 1, 0, PB_PROJECTION_PERSPECTIVE, 90);
    check_project(&c, 100, 100, 0, 0, 0, 50, 50, 5);
    check_project(&c, 100, 100, 1, 0, 0, 60, 50, 5);
    check_project(&c, 100, 100, 0, 1, 0, 50, 40, 5); /* +Y is up: smaller y */
    check_project(&c, 100, 100, 1, 1, -5, 55, 45, 10);
    check_project(&c, 100, 100, -5, 5, 0, 0, 0, 5); /* the top-left corner of the image */
    /* Non-square: fov is vertical, pixels square, centre at (100, 50). */
    check_project(&c, 200, 100, 1, 0, 0, 110, 50, 5);
    check_project(&c, 200, 100, 0, -1, 0, 100, 60, 5);
    /* fov 60, 300 high: f = 150 / tan(30deg) = 150*sqrt(3). */
    pb_camera c60 = look_at(0, 0, 5, 0, 0, 0, 0, 1, 0, PB_PROJECTION_PERSPECTIVE, 60);
    check_project(&c60, 300, 300, 0, 1, 0, 150, 150 - 150 * sqrt(3.0) / 5, 5);
}

/* Looking down -X from (5,0,0) with +Y up: camera +X is world -Z. */
PB_TEST(perspective_side_view)
{
    pb_camera c = look_at(5, 0, 0, 0, 0, 0, 0, 1, 0, PB_PROJECTION_PERSPECTIVE, 90);
    check_project(&c, 100, 100, 0, 0, -1, 60, 50, 5);
    check_project(&c, 100, 100, 0, 1, 0, 50, 40, 5);
    check_project(&c, 100, 100, 2, 0, 1, 50 - 50.0 / 3, 50, 3);
    PB_CHECK_NEAR(c.forward[0], -1, 1e-15);
    PB_CHECK_NEAR(c.right[2], -1, 1e-15);
    PB_CHECK_NEAR(c.up[1], 1, 1e-15);
}

/* up need not be perpendicular: it is orthogonalised. */
PB_TEST(up_is_orthogonalised)
{
    pb_camera c = look_at(0, 0, 5, 0, 0, 0, 0, 1, 3, PB_PROJECTION_PERSPECTIVE, 90);
    check_project(&c, 100, 100, 1, 1, 0, 60, 40, 5);
    PB_CHECK_NEAR(c.up[1], 1, 1e-15);
    PB_CHECK_NEAR(c.up[2], 0, 1e-15);
}

/* ortho_height 4 on 100 px: 25 px per unit, depth does not scale. */
PB_TEST(orthographic_known_pixels)
{
    pb_camera c = look_at(0, 0, 5, 0, 0, 0, 0, 1, 0, PB_PROJECTION_ORTHOGRAPHIC, 4);
    check_project(&c, 100, 100, 0, 0, 0, 50, 50, 5);
    check_project(&c, 100, 100, 1, 0, 0, 75, 50, 5);
    check_project(&c, 100, 100, 0, 1, 3, 50, 25, 2);
    check_project(&c, 100, 100, 1, 0, -20, 75, 50, 25);
    check_project(&c, 200, 100, -2, -2, 0, 50, 100, 5); /* bottom-left corner region */
    const double P[3] = {3, 1, 0};
    double dir[3];
    PB_CHECK(pb_camera_direction_to_eye(&c, P, dir) == 1);
    PB_CHECK_NEAR(dir[0], 0, 0);
    PB_CHECK_NEAR(dir[1], 0, 0);
    PB_CHECK_NEAR(dir[2], 1, 0);
}

PB_TEST(behind_camera_does_not_project)
{
    pb_camera c = look_at(0, 0, 5, 0, 0, 0, 0, 1, 0, PB_PROJECTION_PERSPECTIVE, 90);
    const double P[3] = {0, 0, 6}, Q[3] = {1, 1, 5};
    double x = 0, y = 0, d = 0;
    PB_CHECK(pb_camera_project(&c, 100, 100, P, &x, &y, &d) == 0);
    PB_CHECK(isnan(x) && isnan(y));
    PB_CHECK_NEAR(d, -1, 1e-15);
    PB_CHECK(pb_camera_project(&c, 100, 100, Q, &x, &y, &d) == 0);
    pb_camera o = look_at(0, 0, 5, 0, 0, 0, 0, 1, 0, PB_PROJECTION_ORTHOGRAPHIC, 4);
    PB_CHECK(pb_camera_project(&o, 100, 100, P, &x, &y, &d) == 0);
}

/* The analytic Jacobian at (1,0,0) of the fov-90 camera at z=5: x = 50 +
 * 50 X/(5-Z), y = 50 - 50 Y/(5-Z), depth = 5 - Z. */
PB_TEST(perspective_jacobian)
{
    pb_camera c = look_at(0, 0, 5, 0, 0, 0, 0, 1, 0, PB_PROJECTION_PERSPECTIVE, 90);
    const double P[3] = {1, 0.5, 0};
    double J[9];
    PB_CHECK(pb_camera_project_jacobian(&c, 100, 100, P, J) == 1);
    const double expect[9] = {10, 0, 50.0 * 1 / 25, 0, -10, -50.0 * 0.5 / 25, 0, 0, -1};
    for (int i = 0; i < 9; i++)
        PB_CHECK_NEAR(J[i], expect[i], 1e-12);
    const double dP[3] = {0.1, 0.2, 1};
    double dxy[2];
    PB_CHECK(pb_camera_project_vector(&c, 100, 100, P, dP, dxy) == 1);
    PB_CHECK_NEAR(dxy[0], 1 + 2, 1e-12);
    PB_CHECK_NEAR(dxy[1], -2 - 1, 1e-12);
    const double behind[3] = {0, 0, 7};
    PB_CHECK(pb_camera_project_jacobian(&c, 100, 100, behind, J) == 0);
    PB_CHECK(J[0] == 0 && J[8] == 0);
}

PB_TEST(orthographic_jacobian)
{
    /* Looking down -Y from above, image up = world -Z. */
    pb_camera c = look_at(0, 5, 0, 0, 0, 0, 0, 0, -1, PB_PROJECTION_ORTHOGRAPHIC, 2);
    const double P[3] = {0.3, 0, 0.2};
    double J[9];
    PB_CHECK(pb_camera_project_jacobian(&c, 64, 32, P, J) == 1);
    /* 16 px per unit; x = 32 + 16 X, y = 16 + 16 Z, depth = 5 - Y. */
    const double expect[9] = {16, 0, 0, 0, 0, 16, 0, -1, 0};
    for (int i = 0; i < 9; i++)
        PB_CHECK_NEAR(J[i], expect[i], 1e-12);
    check_project(&c, 64, 32, 0.5, 1, 0.25, 40, 20, 4);
}

/* A general camera: the Jacobian agrees with central differences of the
 * projection (step 1e-5, error O(h^2)). */
PB_TEST(jacobian_matches_differences)
{
    pb_camera c = look_at(3, 2, 4, -0.5, 0.25, 0.1, 0.2, 1, -0.3, PB_PROJECTION_PERSPECTIVE, 50);
    pb_camera o = look_at(3, 2, 4, -0.5, 0.25, 0.1, 0.2, 1, -0.3, PB_PROJECTION_ORTHOGRAPHIC, 3);
    const pb_camera *cams[2] = {&c, &o};
    const double P[3] = {0.3, -0.2, 0.7};
    for (int k = 0; k < 2; k++) {
        double J[9];
        PB_CHECK(pb_camera_project_jacobian(cams[k], 320, 240, P, J) == 1);
        for (int j = 0; j < 3; j++) {
            double a[3] = {P[0], P[1], P[2]}, b[3] = {P[0], P[1], P[2]};
            const double h = 1e-5;
            a[j] += h;
            b[j] -= h;
            double xa, ya, da, xb, yb, db;
            pb_camera_project(cams[k], 320, 240, a, &xa, &ya, &da);
            pb_camera_project(cams[k], 320, 240, b, &xb, &yb, &db);
            PB_CHECK_NEAR(J[0 + j], (xa - xb) / (2 * h), 1e-5);
            PB_CHECK_NEAR(J[3 + j], (ya - yb) / (2 * h), 1e-5);
            PB_CHECK_NEAR(J[6 + j], (da - db) / (2 * h), 1e-8);
        }
    }
}

PB_TEST(direction_to_eye)
{
    pb_camera c = look_at(0, 0, 5, 0, 0, 0, 0, 1, 0, PB_PROJECTION_PERSPECTIVE, 90);
    const double P[3] = {3, 0, 1};
    double d[3];
    PB_CHECK(pb_camera_direction_to_eye(&c, P, d) == 1);
    PB_CHECK_NEAR(d[0], -0.6, 1e-15);
    PB_CHECK_NEAR(d[1], 0, 1e-15);
    PB_CHECK_NEAR(d[2], 0.8, 1e-15);
    const double E[3] = {0, 0, 5};
    PB_CHECK(pb_camera_direction_to_eye(&c, E, d) == 0);
    PB_CHECK_NEAR(d[2], 1, 0);
}

PB_TEST(pixel_ray_hits_projected_point)
{
    pb_camera c = look_at(0, 0, 5, 0, 0, 0, 0, 1, 0, PB_PROJECTION_PERSPECTIVE, 90);
    double o[3], d[3];
    pb_camera_pixel_ray(&c, 100, 100, 60, 40, o, d);
    /* Through (1,1,0): direction (1,1,-5)/sqrt(27). */
    double s = 1 / sqrt(27.0);
    PB_CHECK_NEAR(o[2], 5, 0);
    PB_CHECK_NEAR(d[0], s, 1e-15);
    PB_CHECK_NEAR(d[1], s, 1e-15);
    PB_CHECK_NEAR(d[2], -5 * s, 1e-15);
    pb_camera oc = look_at(0, 0, 5, 0, 0, 0, 0, 1, 0, PB_PROJECTION_ORTHOGRAPHIC, 4);
    pb_camera_pixel_ray(&oc, 100, 100, 75, 25, o, d);
    PB_CHECK_NEAR(o[0], 1, 1e-15);
    PB_CHECK_NEAR(o[1], 1, 1e-15);
    PB_CHECK_NEAR(o[2], 5, 1e-15);
    PB_CHECK_NEAR(d[2], -1, 0);
}

/* The world_to_camera form equals the look-at form of the same camera. */
PB_TEST(matrix_equals_look_at)
{
    /* eye (5,0,0) looking at the origin: rows right (0,0,-1), up (0,1,0),
     * back (1,0,0); translation -R*eye = (0,0,-5). */
    const double m[16] = {0, 0, -1, 0, 0, 1, 0, 0, 1, 0, 0, -5, 0, 0, 0, 1};
    pb_camera a;
    pb_error err;
    PB_CHECK(pb_camera_from_matrix(m, PB_PROJECTION_PERSPECTIVE, 40, &a, &err) == PB_OK);
    pb_camera b = look_at(5, 0, 0, 0, 0, 0, 0, 1, 0, PB_PROJECTION_PERSPECTIVE, 40);
    for (int i = 0; i < 16; i++) {
        PB_CHECK_NEAR(a.world_to_camera[i], b.world_to_camera[i], 1e-15);
        PB_CHECK_NEAR(a.camera_to_world[i], b.camera_to_world[i], 1e-15);
    }
    for (int i = 0; i < 3; i++) {
        PB_CHECK_NEAR(a.eye[i], b.eye[i], 1e-15);
        PB_CHECK_NEAR(a.forward[i], b.forward[i], 1e-15);
    }
    const double pts[3][3] = {{0.2, 0.4, -0.3}, {1, -1, 2}, {-2, 0.5, 0.5}};
    for (int k = 0; k < 3; k++) {
        double xa, ya, da, xb, yb, db;
        PB_CHECK(pb_camera_project(&a, 640, 480, pts[k], &xa, &ya, &da) == 1);
        PB_CHECK(pb_camera_project(&b, 640, 480, pts[k], &xb, &yb, &db) == 1);
        PB_CHECK_NEAR(xa, xb, 1e-12);
        PB_CHECK_NEAR(ya, yb, 1e-12);
        PB_CHECK_NEAR(da, db, 1e-12);
    }
}

static void check_bad_look_at(const double eye[3], const double at[3], const double up[3],
                              pb_projection proj, double param, const char *fragment)
{
    pb_camera c;
    pb_error err;
    pb_error_clear(&err);
    PB_CHECK(pb_camera_look_at(eye, at, up, proj, param, &c, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.message, fragment);
}

PB_TEST(invalid_look_at)
{
    const double e[3] = {0, 0, 5}, o[3] = {0, 0, 0}, y[3] = {0, 1, 0}, z[3] = {0, 0, 2},
                 zero[3] = {0, 0, 0};
    check_bad_look_at(e, o, y, PB_PROJECTION_PERSPECTIVE, 0, "fov_y_deg must be in (0,180)");
    check_bad_look_at(e, o, y, PB_PROJECTION_PERSPECTIVE, 180, "fov_y_deg must be in (0,180)");
    check_bad_look_at(e, o, y, PB_PROJECTION_PERSPECTIVE, NAN, "fov_y_deg must be in (0,180)");
    check_bad_look_at(e, o, y, PB_PROJECTION_ORTHOGRAPHIC, 0, "ortho_height must be");
    check_bad_look_at(e, e, y, PB_PROJECTION_PERSPECTIVE, 30, "eye and look_at are the same");
    check_bad_look_at(e, o, z, PB_PROJECTION_PERSPECTIVE, 30, "up is parallel");
    check_bad_look_at(e, o, zero, PB_PROJECTION_PERSPECTIVE, 30, "up is the zero vector");
}

PB_TEST(invalid_matrix)
{
    pb_camera c;
    pb_error err;
    const double scaled[16] = {2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -5, 0, 0, 0, 1};
    PB_CHECK(pb_camera_from_matrix(scaled, PB_PROJECTION_PERSPECTIVE, 30, &c, &err) ==
             PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.message, "not a rigid transform");
    const double row[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -5, 0, 0, 1, 1};
    PB_CHECK(pb_camera_from_matrix(row, PB_PROJECTION_PERSPECTIVE, 30, &c, &err) ==
             PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.message, "last row must be 0 0 0 1");
    const double mirror[16] = {-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -5, 0, 0, 0, 1};
    PB_CHECK(pb_camera_from_matrix(mirror, PB_PROJECTION_PERSPECTIVE, 30, &c, &err) ==
             PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.message, "reflection");
    /* Within tolerance: 1e-7 off orthonormal is accepted. */
    const double near[16] = {1 + 1e-7, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -5, 0, 0, 0, 1};
    PB_CHECK(pb_camera_from_matrix(near, PB_PROJECTION_PERSPECTIVE, 30, &c, &err) == PB_OK);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
