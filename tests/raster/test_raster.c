/* The micropolygon rasteriser behind the occlusion depth maps: depths of
 * planes against analytic ray-plane intersections (perspective and
 * orthographic), nearest-wins, the shared-edge rule, and the views of one
 * surface drawn together the same bits as one by one, with and without the
 * skipping of hidden blocks. */
#include "raster/raster_grid.h"
#include "subdiv_meshes.h"
#include "test_util.h"

#include <paintbake/paintbake.h>
#include <paintbake/camera.h>

#include <dirent.h>
#include <pthread.h>
#include <string.h>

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

/* What the depth maps' whole-surface cull rests on: the limit surface lies
 * in the convex hull of its control points.  For every mesh of the subdiv
 * test data (creases, corners, boundaries, holes, n-gons, triangles under
 * both rules, darts, non-manifold, valences 2 to 64), every quad is diced at
 * rate 8 and each point is checked against the hull's support in 96 fixed
 * directions: dot(d, P) <= max over control points of dot(d, V). */
PB_TEST(limit_surface_inside_control_hull)
{
    DIR *dir = opendir(PB_TEST_DATA "/subdiv");
    PB_CHECK(dir != NULL);
    if (!dir)
        return;
    double dirs[96][3];
    for (int k = 0; k < 96; k++) { /* a spiral over the sphere */
        double z = 1.0 - (2.0 * k + 1.0) / 96.0, r = sqrt(1.0 - z * z), a = 2.39996323 * k;
        dirs[k][0] = r * cos(a);
        dirs[k][1] = r * sin(a);
        dirs[k][2] = z;
    }
    pb_dice_workspace *ws = NULL;
    PB_CHECK(pb_dice_workspace_create(&ws, NULL) == PB_OK);
    size_t meshes = 0, points = 0, outside = 0;
    double P[81 * 3];
    struct dirent *e;
    while ((e = readdir(dir)) != NULL) {
        pb_mesh *mesh;
        pb_subdiv *s;
        if (!pb_test_read_subdiv_mesh(e->d_name, &mesh, &s))
            continue;
        double support[96], scale = 0.0;
        for (int k = 0; k < 96; k++)
            support[k] = -INFINITY;
        for (size_t v = 0; v < mesh->vertex_count; v++) {
            const double *q = mesh->positions + 3 * v;
            scale = fmax(scale, fabs(q[0]) + fabs(q[1]) + fabs(q[2]));
            for (int k = 0; k < 96; k++)
                support[k] =
                    fmax(support[k], dirs[k][0] * q[0] + dirs[k][1] * q[1] + dirs[k][2] * q[2]);
        }
        for (uint32_t ptex = 0; ptex < pb_subdiv_quad_count(s); ptex++) {
            if (!pb_subdiv_ptex_has_surface(s, ptex))
                continue;
            pb_grid grid = {P, NULL, NULL, NULL};
            PB_CHECK(pb_subdiv_dice(s, ptex, 8, PB_SAMPLE_VERTICES, ws, &grid, NULL) == PB_OK);
            for (int i = 0; i < 81; i++, points++)
                for (int k = 0; k < 96; k++) {
                    double d = dirs[k][0] * P[3 * i] + dirs[k][1] * P[3 * i + 1] +
                               dirs[k][2] * P[3 * i + 2];
                    if (d > support[k] + 1e-12 * (scale + 1.0)) {
                        outside++;
                        break;
                    }
                }
        }
        meshes++;
        pb_subdiv_destroy(s);
        pb_mesh_destroy(mesh);
    }
    closedir(dir);
    pb_dice_workspace_destroy(ws);
    fprintf(stderr, "%zu meshes, %zu limit points, %zu outside the control hull\n", meshes, points,
            outside);
    PB_CHECK(meshes > 40);
    PB_CHECK(outside == 0);
}

/* Renders `s` twice: pb_raster_subdiv (the grid path depth maps take) and
 * the same grids (pb_raster_face_grid) drawn triangle by triangle through
 * pb_raster_triangle; the two must be the same bits. */
static void check_grid_path(const pb_subdiv *s, const pb_camera *cam, uint32_t w, uint32_t h,
                            double dilate)
{
    float *a = calloc((size_t)w * h, sizeof(float)), *b = calloc((size_t)w * h, sizeof(float));
    pb_raster_target ta = {w, h, a, NULL, 0, cam->projection == PB_PROJECTION_PERSPECTIVE, dilate};
    pb_raster_target tb = ta;
    tb.depth = b;
    pb_raster_options opt = {0};
    opt.mp_size = 2.0;
    opt.max_rate = 512;
    pb_raster_clear(&ta, NULL);
    pb_raster_clear(&tb, NULL);
    PB_CHECK(pb_raster_subdiv(s, cam, &ta, &opt, NULL) == PB_OK);
    pb_raster_scratch *scratch = NULL;
    PB_CHECK(pb_raster_scratch_create(&scratch, NULL) == PB_OK);
    for (uint32_t q = 0; scratch && q < pb_subdiv_quad_count(s); q++) {
        uint32_t rate = 0;
        if (!pb_subdiv_ptex_has_surface(s, q))
            continue;
        PB_CHECK(pb_raster_face_grid(s, q, cam, w, h, &opt, 0, scratch, &rate, NULL, NULL) ==
                 PB_OK);
        const size_t row = (size_t)rate + 1;
        const double *v = scratch->xyd;
        for (size_t j = 0; j < rate; j++)
            for (size_t i = 0; i < rate; i++) {
                size_t k00 = j * row + i, k10 = k00 + 1, k01 = k00 + row, k11 = k01 + 1;
                pb_raster_triangle(&tb, v + 3 * k00, v + 3 * k10, v + 3 * k11, NULL, NULL, NULL);
                pb_raster_triangle(&tb, v + 3 * k00, v + 3 * k11, v + 3 * k01, NULL, NULL, NULL);
            }
    }
    size_t covered = 0;
    for (size_t k = 0; k < (size_t)w * h; k++)
        covered += isfinite(a[k]);
    fprintf(stderr, "dilate %g: %zu pixels covered\n", dilate, covered);
    PB_CHECK(covered > (size_t)w * h / 20);
    PB_CHECK(memcmp(a, b, (size_t)w * h * sizeof(float)) == 0);
    pb_raster_scratch_destroy(scratch);
    free(a);
    free(b);
}

/* The subdiv test character (creases, corners, triangles and a hole),
 * or NULL after a failed check. */
static pb_subdiv *read_character(void)
{
    pb_mesh *mesh = NULL;
    pb_subdiv *s = NULL;
    PB_CHECK(pb_mesh_read_obj(PB_TEST_DATA "/subdiv/character.obj", NULL, &mesh, NULL) == PB_OK);
    PB_CHECK(mesh && pb_subdiv_create(mesh, &s, NULL) == PB_OK);
    pb_mesh_destroy(mesh);
    return s;
}

PB_TEST(grid_path_same_bits_as_triangles)
{
    pb_subdiv *s = read_character();
    if (!s)
        return;
    pb_camera persp, ortho, inside;
    const double eye[3] = {1.2, 1.4, 3.5}, at[3] = {0, 0.9, 0}, up[3] = {0, 1, 0};
    const double eye2[3] = {0.1, 1.0, 0.3}; /* among the geometry: a near plane cuts it */
    PB_CHECK(pb_camera_look_at(eye, at, up, PB_PROJECTION_PERSPECTIVE, 40, &persp, NULL) == PB_OK);
    PB_CHECK(pb_camera_look_at(eye, at, up, PB_PROJECTION_ORTHOGRAPHIC, 2.5, &ortho, NULL) ==
             PB_OK);
    PB_CHECK(pb_camera_look_at(eye2, at, up, PB_PROJECTION_PERSPECTIVE, 90, &inside, NULL) ==
             PB_OK);
    check_grid_path(s, &persp, 400, 300, 0.1);
    check_grid_path(s, &persp, 400, 300, 0.0);
    check_grid_path(s, &ortho, 256, 256, 0.1);
    check_grid_path(s, &inside, 256, 256, 0.1);
    pb_subdiv_destroy(s);
}

/* A camera looking away from a surface draws nothing (the whole-surface
 * cull), and one that has it just inside an image edge still draws it. */
PB_TEST(surface_cull_only_when_off_target)
{
    pb_subdiv *s = tilted_plane(1.0, 0, 0);
    PB_CHECK(s != NULL);
    if (!s)
        return;
    float depth[64 * 64];
    pb_raster_target target = {64, 64, depth, NULL, 0, 1, 0.1};
    pb_camera away, edge;
    const double eye[3] = {0, 0, 4}, out[3] = {0, 0, 8}, up[3] = {0, 1, 0};
    const double at_edge[3] = {2.05, 0, 0}; /* the square's right edge a little inside */
    PB_CHECK(pb_camera_look_at(eye, out, up, PB_PROJECTION_PERSPECTIVE, 40, &away, NULL) == PB_OK);
    PB_CHECK(pb_camera_look_at(eye, at_edge, up, PB_PROJECTION_PERSPECTIVE, 40, &edge, NULL) ==
             PB_OK);
    pb_raster_clear(&target, NULL);
    PB_CHECK(pb_raster_subdiv(s, &away, &target, NULL, NULL) == PB_OK);
    size_t drawn = 0;
    for (int k = 0; k < 64 * 64; k++)
        drawn += isfinite(depth[k]);
    PB_CHECK(drawn == 0);
    pb_raster_clear(&target, NULL);
    PB_CHECK(pb_raster_subdiv(s, &edge, &target, NULL, NULL) == PB_OK);
    for (int k = 0; k < 64 * 64; k++)
        drawn += isfinite(depth[k]);
    fprintf(stderr, "edge view: %zu pixels drawn\n", drawn);
    PB_CHECK(drawn > 20);
    pb_subdiv_destroy(s);
}

/* The centre of the mesh's bounding box into `at`; returns the box's
 * largest side (at least 1e-3). */
static double mesh_box(const pb_mesh *mesh, double *at)
{
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t v = 0; v < mesh->vertex_count; v++)
        for (int c = 0; c < 3; c++) {
            lo[c] = fmin(lo[c], mesh->positions[3 * v + c]);
            hi[c] = fmax(hi[c], mesh->positions[3 * v + c]);
        }
    double r = 1e-3;
    for (int c = 0; c < 3; c++) {
        at[c] = 0.5 * (lo[c] + hi[c]);
        r = fmax(r, hi[c] - lo[c]);
    }
    return r;
}

/* 1 when a[0..n) and b[0..n) are the same bits (-0 and +0 differ). */
static int same_bits(const float *a, const float *b, size_t n)
{
    for (size_t k = 0; k < n; k++) {
        uint32_t x, y;
        memcpy(&x, &a[k], sizeof x);
        memcpy(&y, &b[k], sizeof y);
        if (x != y)
            return 0;
    }
    return 1;
}

/* pb_raster_subdiv_views (one tessellation shared by several views, as the
 * live shader's depth maps are drawn) against pb_raster_subdiv view by view,
 * over every subdiv test mesh (irregular vertices, creases, n-gons, holes,
 * boundaries): each target must get the same bits.  The views: four around
 * the mesh at two sizes (so the rates differ), a copy of the first (so a
 * quad's rate repeats), an orthographic one, one inside the bound (the near
 * plane cuts the surface) and one looking away (culled whole). */
PB_TEST(views_same_bits_as_one_by_one)
{
    DIR *dir = opendir(PB_TEST_DATA "/subdiv");
    PB_CHECK(dir != NULL);
    if (!dir)
        return;
    enum { VIEWS = 8, SIDE = 96 };
    float *one = calloc((size_t)VIEWS * SIDE * SIDE, sizeof(float));
    float *shared = calloc((size_t)VIEWS * SIDE * SIDE, sizeof(float));
    PB_CHECK(one && shared);
    size_t meshes = 0, covered = 0, differ = 0;
    struct dirent *e;
    while (one && shared && (e = readdir(dir)) != NULL) {
        pb_mesh *mesh;
        pb_subdiv *s;
        if (!pb_test_read_subdiv_mesh(e->d_name, &mesh, &s))
            continue;
        double at[3], r = mesh_box(mesh, at);
        const double up[3] = {0.0, 1.0, 0.0};
        pb_camera cams[VIEWS];
        pb_raster_target targets[VIEWS];
        for (int k = 0; k < VIEWS; k++) {
            double a = 0.9 + 1.7 * k, dist = k == 6 ? 0.05 : 2.2;
            double eye[3] = {at[0] + dist * r * cos(a), at[1] + 0.7 * r * (k % 3 - 1) + 0.01,
                             at[2] + dist * r * sin(a)};
            double look[3] = {at[0], at[1], at[2]};
            if (k == 7) /* away from the mesh */
                for (int c = 0; c < 3; c++)
                    look[c] = eye[c] + (eye[c] - at[c]);
            if (k == 4) /* the first view again */
                cams[k] = cams[0];
            else
                PB_CHECK(pb_camera_look_at(eye, look, up,
                                           k == 5 ? PB_PROJECTION_ORTHOGRAPHIC
                                                  : PB_PROJECTION_PERSPECTIVE,
                                           k == 5 ? 1.5 * r : 40.0, &cams[k], NULL) == PB_OK);
            uint32_t side = k % 2 ? SIDE : SIDE / 2;
            pb_raster_target t = {side, side, one + (size_t)k * SIDE * SIDE,
                                  NULL, 0,    cams[k].projection == PB_PROJECTION_PERSPECTIVE,
                                  0.1};
            targets[k] = t;
            targets[k].depth = shared + (size_t)k * SIDE * SIDE;
            pb_raster_clear(&t, NULL);
            pb_raster_clear(&targets[k], NULL);
            pb_raster_options opt = {0};
            opt.mp_size = 2.0;
            opt.max_rate = 512;
            PB_CHECK(pb_raster_subdiv(s, &cams[k], &t, &opt, NULL) == PB_OK);
        }
        pb_raster_options opt = {0};
        opt.mp_size = 2.0;
        opt.max_rate = 512;
        PB_CHECK(pb_raster_subdiv_views(s, VIEWS, cams, targets, &opt, NULL) == PB_OK);
        for (size_t k = 0; k < (size_t)VIEWS * SIDE * SIDE; k++) {
            covered += isfinite(one[k]);
            differ += !same_bits(&one[k], &shared[k], 1);
        }
        meshes++;
        pb_subdiv_destroy(s);
        pb_mesh_destroy(mesh);
    }
    closedir(dir);
    fprintf(stderr, "%zu meshes, %zu pixels covered, %zu differ\n", meshes, covered, differ);
    PB_CHECK(meshes > 40);
    PB_CHECK(covered > 100000);
    PB_CHECK(differ == 0);
    free(one);
    free(shared);
}

/* The skipping of hidden blocks and the depth-only grid path (raster.c)
 * must not change a bit.  Every subdiv test mesh (open meshes, holes,
 * non-manifold edges, creases, n-gons) is drawn by pb_raster_subdiv_views
 * with the switch under test on and off, after an occluder (a tilted plane
 * through the mesh's middle, which cuts it) into the same targets, seen by
 * views all round it at two sizes, an orthographic one, one close to the
 * surface, one inside the mesh's bound (the near plane cuts it) and one
 * just outside it; dilated (as the depth maps are) and with exact edges.
 * Every float is compared. */
static void draw_with_occluder(const pb_subdiv *s, const pb_subdiv *occluder, size_t count,
                               const pb_camera *cams, pb_raster_target *targets, void (*set)(int),
                               int on)
{
    pb_raster_options opt = {0};
    opt.mp_size = 2.0;
    opt.max_rate = 512;
    set(on);
    for (size_t k = 0; k < count; k++)
        pb_raster_clear(&targets[k], NULL);
    PB_CHECK(pb_raster_subdiv_views(occluder, count, cams, targets, &opt, NULL) == PB_OK);
    PB_CHECK(pb_raster_subdiv_views(s, count, cams, targets, &opt, NULL) == PB_OK);
    set(1);
}

/* Draws every subdiv test mesh as above with `set` on and off; the pixels
 * covered and the blocks skipped (with `set` on) go to *covered and
 * *skipped; returns how many floats differ. */
static size_t differ_switched(void (*set)(int), size_t *covered, size_t *skipped)
{
    *covered = *skipped = 0;
    DIR *dir = opendir(PB_TEST_DATA "/subdiv");
    PB_CHECK(dir != NULL);
    if (!dir)
        return 1;
    enum { VIEWS = 9, SIDE = 128 };
    float *on = calloc((size_t)VIEWS * SIDE * SIDE, sizeof(float));
    float *off = calloc((size_t)VIEWS * SIDE * SIDE, sizeof(float));
    PB_CHECK(on && off);
    size_t meshes = 0, differ = 0;
    struct dirent *e;
    while (on && off && (e = readdir(dir)) != NULL) {
        pb_mesh *mesh;
        pb_subdiv *s;
        if (!pb_test_read_subdiv_mesh(e->d_name, &mesh, &s))
            continue;
        double at[3], r = mesh_box(mesh, at);
        pb_subdiv *occluder = tilted_plane(0.3 * r, 35.0, at[2]);
        PB_CHECK(occluder != NULL);
        const double up[3] = {0.0, 1.0, 0.0};
        pb_camera cams[VIEWS];
        pb_raster_target on_t[VIEWS], off_t[VIEWS];
        for (int k = 0; k < VIEWS; k++) {
            /* 0-3 all round, 4 orthographic, 5 close, 6 inside, 7 at the bound, 8 far */
            const double dists[VIEWS] = {2.2, 2.2, 2.2, 2.2, 2.2, 0.8, 0.05, 0.55, 6.0};
            double a = 0.9 + 1.7 * k, dist = dists[k];
            double eye[3] = {at[0] + dist * r * cos(a), at[1] + 0.7 * r * (k % 3 - 1) + 0.01,
                             at[2] + dist * r * sin(a)};
            PB_CHECK(pb_camera_look_at(
                         eye, at, up,
                         k == 4 ? PB_PROJECTION_ORTHOGRAPHIC : PB_PROJECTION_PERSPECTIVE,
                         k == 4 ? 1.5 * r : (k == 6 ? 100.0 : 40.0), &cams[k], NULL) == PB_OK);
            uint32_t side = k % 2 ? SIDE : SIDE / 2;
            pb_raster_target t = {side,
                                  side,
                                  on + (size_t)k * SIDE * SIDE,
                                  NULL,
                                  0,
                                  cams[k].projection == PB_PROJECTION_PERSPECTIVE,
                                  k == 3 ? 0.0 : 0.1};
            on_t[k] = off_t[k] = t;
            off_t[k].depth = off + (size_t)k * SIDE * SIDE;
        }
        const size_t skipped_before = pb_raster_hidden_blocks_skipped();
        draw_with_occluder(s, occluder ? occluder : s, VIEWS, cams, on_t, set, 1);
        *skipped += pb_raster_hidden_blocks_skipped() - skipped_before;
        draw_with_occluder(s, occluder ? occluder : s, VIEWS, cams, off_t, set, 0);
        for (size_t k = 0; k < (size_t)VIEWS * SIDE * SIDE; k++) {
            *covered += isfinite(on[k]);
            differ += !same_bits(&on[k], &off[k], 1);
        }
        meshes++;
        pb_subdiv_destroy(occluder);
        pb_subdiv_destroy(s);
        pb_mesh_destroy(mesh);
    }
    closedir(dir);
    fprintf(stderr, "%zu meshes, %zu pixels covered, %zu blocks skipped, %zu differ\n", meshes,
            *covered, *skipped, differ);
    PB_CHECK(meshes > 40);
    free(on);
    free(off);
    return differ;
}

PB_TEST(hidden_culling_same_bits)
{
    size_t covered, skipped;
    PB_CHECK(differ_switched(pb_raster_set_hidden_culling, &covered, &skipped) == 0);
    PB_CHECK(covered > 100000);
    PB_CHECK(skipped > 1000); /* the skipping is exercised */
}

/* The depth-only grid path against the grid drawn triangle by triangle. */
PB_TEST(depth_grid_same_bits)
{
    size_t covered, skipped;
    PB_CHECK(differ_switched(pb_raster_set_depth_grid, &covered, &skipped) == 0);
    PB_CHECK(covered > 100000);
}

/* The count of skipped blocks is kept per thread and added to the total
 * when a surface is done: a count read on another thread sees it then. */
typedef struct count_job {
    const pb_subdiv *s;
    pb_camera cam;
    float *depth;
} count_job;

static void *draw_counted(void *user)
{
    count_job *job = user;
    pb_raster_target t = {64, 64, job->depth, NULL, 0, 1, 0.1};
    pb_raster_options opt = {0};
    opt.mp_size = 2.0;
    pb_raster_clear(&t, NULL);
    for (int pass = 0; pass < 2; pass++) /* the second pass is wholly hidden by the first */
        PB_CHECK(pb_raster_subdiv_views(job->s, 1, &job->cam, &t, &opt, NULL) == PB_OK);
    return NULL;
}

PB_TEST(hidden_blocks_counted_across_threads)
{
    pb_subdiv *s = read_character();
    if (!s)
        return;
    count_job job = {s, {0}, calloc(64 * 64, sizeof(float))};
    const double eye[3] = {1.2, 1.4, 3.5}, at[3] = {0, 0.9, 0}, up[3] = {0, 1, 0};
    PB_CHECK(pb_camera_look_at(eye, at, up, PB_PROJECTION_PERSPECTIVE, 40, &job.cam, NULL) ==
             PB_OK);
    const size_t before = pb_raster_hidden_blocks_skipped();
    pthread_t thread;
    PB_CHECK(job.depth && pthread_create(&thread, NULL, draw_counted, &job) == 0);
    if (job.depth)
        pthread_join(thread, NULL);
    PB_CHECK(pb_raster_hidden_blocks_skipped() - before > 10);
    free(job.depth);
    pb_subdiv_destroy(s);
}

/* Attributes for the shaded case below: the point's position. */
static void shade_position(void *user, size_t count, const pb_grid *grid, float *out)
{
    (void)user;
    for (size_t i = 0; i < 3 * count; i++)
        out[i] = (float)grid->P[i];
}

/* With attributes the first triangle to reach a depth keeps the pixel, so
 * the order of drawing matters: skipping hidden blocks keeps it, and the
 * attributes are the same bits too. */
PB_TEST(hidden_culling_same_attributes)
{
    pb_subdiv *s = read_character();
    if (!s)
        return;
    enum { W = 200, H = 150 };
    pb_camera cam;
    const double eye[3] = {1.2, 1.4, 3.5}, at[3] = {0, 0.9, 0}, up[3] = {0, 1, 0};
    PB_CHECK(pb_camera_look_at(eye, at, up, PB_PROJECTION_PERSPECTIVE, 40, &cam, NULL) == PB_OK);
    float *depth[2] = {calloc((size_t)W * H, sizeof(float)), calloc((size_t)W * H, sizeof(float))};
    float *attrs[2] = {calloc((size_t)W * H * 3, sizeof(float)),
                       calloc((size_t)W * H * 3, sizeof(float))};
    const size_t skipped_before = pb_raster_hidden_blocks_skipped();
    PB_CHECK(depth[0] && depth[1] && attrs[0] && attrs[1]);
    for (int cull = 0; cull < 2 && depth[0] && depth[1] && attrs[0] && attrs[1]; cull++) {
        pb_raster_target t = {W, H, depth[cull], attrs[cull], 3, 1, 0.0};
        pb_raster_options opt = {0};
        opt.mp_size = 2.0;
        opt.shade = shade_position;
        pb_raster_clear(&t, NULL);
        pb_raster_set_hidden_culling(cull);
        PB_CHECK(pb_raster_subdiv(s, &cam, &t, &opt, NULL) == PB_OK);
        pb_raster_set_hidden_culling(1);
    }
    fprintf(stderr, "%zu blocks skipped\n", pb_raster_hidden_blocks_skipped() - skipped_before);
    PB_CHECK(pb_raster_hidden_blocks_skipped() - skipped_before > 10);
    if (depth[0] && depth[1] && attrs[0] && attrs[1]) {
        PB_CHECK(same_bits(depth[0], depth[1], (size_t)W * H));
        PB_CHECK(same_bits(attrs[0], attrs[1], (size_t)W * H * 3));
    }
    for (int cull = 0; cull < 2; cull++) {
        free(depth[cull]);
        free(attrs[cull]);
    }
    pb_subdiv_destroy(s);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
