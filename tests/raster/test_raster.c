/* The micropolygon rasteriser behind the occlusion depth maps: depths of
 * planes against analytic ray-plane intersections (perspective and
 * orthographic), nearest-wins, and the shared-edge rule. */
#include "paintbake/raster.h"
#include "test_util.h"

#include <paintbake/paintbake.h>
#include <paintbake/camera.h>

#define PI 3.14159265358979323846

/* A flat 3x3 grid over [-h,h]^2 tilted by `tilt` degrees about y, centred
 * at z = z0; its plane is through (0,0,z0) with normal (sin t, 0, cos t). */
static pb_subdiv *tilted_plane(double h, double tilt_deg, double z0)
{
    char text[4096];
    size_t n = 0;
    double t = tilt_deg * PI / 180.0;
    for (int j = 0; j <= 3; j++)
        for (int i = 0; i <= 3; i++) {
            double x = h * (-1 + 2.0 * i / 3), y = h * (-1 + 2.0 * j / 3);
            n += (size_t)snprintf(text + n, sizeof text - n, "v %.17g %.17g %.17g\n", x * cos(t), y,
                                  -x * sin(t) + z0);
        }
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < 3; i++) {
            int v = j * 4 + i + 1;
            n += (size_t)snprintf(text + n, sizeof text - n, "f %d %d %d %d\n", v, v + 1, v + 5,
                                  v + 4);
        }
    pb_mesh *mesh = NULL;
    pb_subdiv *s = NULL;
    if (pb_mesh_parse_obj(text, n, "plane", NULL, &mesh, NULL) != PB_OK ||
        pb_subdiv_create(mesh, &s, NULL) != PB_OK)
        return NULL;
    pb_mesh_destroy(mesh);
    return s;
}

/* Renders `s` and compares every covered pixel with the plane's analytic
 * depth; pixels whose ray hits the plane well inside the square must be
 * covered. */
static void check_plane(const pb_camera *cam, uint32_t w, uint32_t h, double half, double tilt,
                        double z0)
{
    pb_subdiv *s = tilted_plane(half, tilt, z0);
    PB_CHECK(s != NULL);
    if (!s)
        return;
    float *depth = calloc((size_t)w * h, sizeof(float));
    pb_raster_target target = {w,  h, depth, NULL, 0, cam->projection == PB_PROJECTION_PERSPECTIVE,
                               0.0};
    pb_raster_clear(&target, NULL);
    PB_CHECK(pb_raster_subdiv(s, cam, &target, NULL, NULL) == PB_OK);
    double t = tilt * PI / 180.0, nrm[3] = {sin(t), 0, cos(t)}, base[3] = {0, 0, z0};
    double u_axis[3] = {cos(t), 0, -sin(t)};
    size_t covered = 0, must = 0;
    double worst = 0;
    for (uint32_t j = 0; j < h; j++)
        for (uint32_t i = 0; i < w; i++) {
            double o[3], d[3];
            pb_camera_pixel_ray(cam, w, h, i + 0.5, j + 0.5, o, d);
            double denom = d[0] * nrm[0] + d[1] * nrm[1] + d[2] * nrm[2];
            double tt = ((base[0] - o[0]) * nrm[0] + (base[1] - o[1]) * nrm[1] +
                         (base[2] - o[2]) * nrm[2]) /
                        denom;
            double hit[3] = {o[0] + tt * d[0], o[1] + tt * d[1], o[2] + tt * d[2]};
            double pu = (hit[0] - base[0]) * u_axis[0] + (hit[2] - base[2]) * u_axis[2];
            double pv = hit[1];
            double want =
                tt * (d[0] * cam->forward[0] + d[1] * cam->forward[1] + d[2] * cam->forward[2]);
            float got = depth[(size_t)j * w + i];
            if (isfinite(got)) {
                covered++;
                double e = fabs(got - want) / want;
                worst = e > worst ? e : worst;
            }
            if (fabs(pu) < half * 0.95 && fabs(pv) < half * 0.95) {
                must++;
                PB_CHECK(isfinite(got));
            }
        }
    fprintf(stderr, "covered %zu pixels (%zu required), worst relative depth error %.3g\n", covered,
            must, worst);
    PB_CHECK(must > 200);
    PB_CHECK(worst < 1e-5);
    free(depth);
    pb_subdiv_destroy(s);
}

PB_TEST(plane_depth_perspective)
{
    pb_camera cam;
    const double eye[3] = {0.3, 0.2, 4}, at[3] = {0, 0, 0}, up[3] = {0, 1, 0};
    PB_CHECK(pb_camera_look_at(eye, at, up, PB_PROJECTION_PERSPECTIVE, 35, &cam, NULL) == PB_OK);
    check_plane(&cam, 96, 80, 1.0, 40, -0.5);
    check_plane(&cam, 96, 80, 1.0, 0, 0.5);
}

PB_TEST(plane_depth_orthographic)
{
    pb_camera cam;
    const double eye[3] = {1, 0.5, 4}, at[3] = {0, 0, 0}, up[3] = {0, 1, 0};
    PB_CHECK(pb_camera_look_at(eye, at, up, PB_PROJECTION_ORTHOGRAPHIC, 3, &cam, NULL) == PB_OK);
    check_plane(&cam, 64, 64, 1.0, 55, 0);
}

PB_TEST(nearest_surface_wins)
{
    pb_camera cam;
    const double eye[3] = {0, 0, 5}, at[3] = {0, 0, 0}, up[3] = {0, 1, 0};
    PB_CHECK(pb_camera_look_at(eye, at, up, PB_PROJECTION_PERSPECTIVE, 30, &cam, NULL) == PB_OK);
    pb_subdiv *near = tilted_plane(0.5, 0, 1), *far = tilted_plane(1, 0, 0);
    PB_CHECK(near && far);
    if (!near || !far)
        return;
    float depth[64 * 64];
    pb_raster_target target = {64, 64, depth, NULL, 0, 1, 0.0};
    for (int order = 0; order < 2; order++) {
        pb_raster_clear(&target, NULL);
        PB_CHECK(pb_raster_subdiv(order ? near : far, &cam, &target, NULL, NULL) == PB_OK);
        PB_CHECK(pb_raster_subdiv(order ? far : near, &cam, &target, NULL, NULL) == PB_OK);
        PB_CHECK_NEAR(depth[32 * 64 + 32], 4.0, 1e-5); /* centre: the near square */
        PB_CHECK_NEAR(depth[32 * 64 + 10], 5.0, 1e-5); /* beside it: the far one */
    }
    pb_subdiv_destroy(near);
    pb_subdiv_destroy(far);
}

/* A curved closed surface (the limit of the shared torus) diced at rates
 * that differ between neighbouring quads: the T-junctions between grids
 * must not open cracks, i.e. no pixel inside the silhouette may read as
 * empty or as a surface much farther than all four of its neighbours. */
PB_TEST(no_cracks_between_quads)
{
    pb_mesh *mesh = NULL;
    pb_subdiv *s = NULL;
    PB_CHECK(pb_mesh_read_obj(PB_TEST_MESHES "/catmark_torus.obj", NULL, &mesh, NULL) == PB_OK);
    PB_CHECK(mesh && pb_subdiv_create(mesh, &s, NULL) == PB_OK);
    pb_mesh_destroy(mesh);
    if (!s)
        return;
    pb_camera cam;
    const double eye[3] = {0.5, 3, 4}, at[3] = {0, 0, 0}, up[3] = {0, 1, 0};
    PB_CHECK(pb_camera_look_at(eye, at, up, PB_PROJECTION_PERSPECTIVE, 40, &cam, NULL) == PB_OK);
    const uint32_t W = 640, H = 480;
    float *depth = calloc((size_t)W * H, sizeof(float));
    pb_raster_target target = {W, H, depth, NULL, 0, 1, 0.0};
    pb_raster_options opt = {0};
    opt.mp_size = 2.0;
    /* exact edges: the slivers are there (this setup has some) ... */
    pb_raster_clear(&target, NULL);
    PB_CHECK(pb_raster_subdiv(s, &cam, &target, &opt, NULL) == PB_OK);
    size_t exact_holes = 0;
    for (uint32_t j = 1; j + 1 < H; j++)
        for (uint32_t i = 1; i + 1 < W; i++) {
            float d = depth[(size_t)j * W + i];
            int deeper = 1;
            const float n[4] = {depth[(size_t)j * W + i - 1], depth[(size_t)j * W + i + 1],
                                depth[(size_t)(j - 1) * W + i], depth[(size_t)(j + 1) * W + i]};
            for (int k = 0; k < 4; k++)
                deeper = deeper && isfinite(n[k]) && d > n[k] + 0.05f;
            exact_holes += deeper;
        }
    fprintf(stderr, "exact edges: %zu crack pixels\n", exact_holes);
    /* ... and growing triangles by a tenth of a pixel, as depth maps do, closes them */
    target.dilate = 0.1;
    pb_raster_clear(&target, NULL);
    PB_CHECK(pb_raster_subdiv(s, &cam, &target, &opt, NULL) == PB_OK);
    /* the rates really differ between quads */
    pb_dice_workspace *ws = NULL;
    PB_CHECK(pb_dice_workspace_create(&ws, NULL) == PB_OK);
    uint32_t lo = UINT32_MAX, hi = 0;
    for (uint32_t q = 0; q < pb_subdiv_quad_count(s); q++) {
        uint32_t r = 0;
        PB_CHECK(pb_raster_face_rate(s, q, &cam, W, H, 2.0, 256, ws, &r, NULL) == PB_OK);
        lo = r && r < lo ? r : lo;
        hi = r > hi ? r : hi;
    }
    PB_CHECK(hi > lo);
    size_t holes = 0, covered = 0;
    for (uint32_t j = 1; j + 1 < H; j++)
        for (uint32_t i = 1; i + 1 < W; i++) {
            float d = depth[(size_t)j * W + i];
            float n[4] = {depth[(size_t)j * W + i - 1], depth[(size_t)j * W + i + 1],
                          depth[(size_t)(j - 1) * W + i], depth[(size_t)(j + 1) * W + i]};
            if (isfinite(d))
                covered++;
            int deeper = 1;
            for (int k = 0; k < 4; k++)
                deeper = deeper && isfinite(n[k]) && d > n[k] + 0.05f;
            holes += deeper;
        }
    fprintf(stderr, "rates %u..%u, %zu pixels covered, %zu crack pixels\n", lo, hi, covered, holes);
    PB_CHECK(covered > 50000);
    PB_CHECK(holes == 0);
    pb_dice_workspace_destroy(ws);
    free(depth);
    pb_subdiv_destroy(s);
}

/* Two triangles sharing an edge through pixel centres: each centre on the
 * edge is taken by exactly one of them. */
PB_TEST(shared_edge_pixels_drawn_once)
{
    const double a[3] = {0.5, 0.5, 1}, b[3] = {10.5, 0.5, 1}, c[3] = {10.5, 10.5, 1},
                 d[3] = {0.5, 10.5, 1};
    const double a2[3] = {0.5, 0.5, 2}, b2[3] = {10.5, 0.5, 2}, c2[3] = {10.5, 10.5, 2},
                 d2[3] = {0.5, 10.5, 2};
    float first[16 * 16], second[16 * 16];
    pb_raster_target t1 = {16, 16, first, NULL, 0, 0, 0.0}, t2 = {16, 16, second, NULL, 0, 0, 0.0};
    pb_raster_clear(&t1, NULL);
    pb_raster_clear(&t2, NULL);
    /* t1: lower-right triangle near (depth 1); t2: upper-left triangle near */
    pb_raster_triangle(&t1, a2, c2, d2, NULL, NULL, NULL);
    pb_raster_triangle(&t1, a, b, c, NULL, NULL, NULL);
    pb_raster_triangle(&t2, a2, b2, c2, NULL, NULL, NULL);
    pb_raster_triangle(&t2, a, c, d, NULL, NULL, NULL);
    for (int i = 1; i < 10; i++) {
        int took1 = first[i * 16 + i] == 1.0f, took2 = second[i * 16 + i] == 1.0f;
        PB_CHECK(took1 + took2 == 1);
    }
    for (int j = 0; j < 16; j++)
        for (int i = 0; i < 16; i++)
            PB_CHECK(!(first[j * 16 + i] == 1.0f && second[j * 16 + i] == 1.0f));
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
