/* Per-quad culling of pose-view pairs for the live shader.
 *
 * A quad is usually painted by a few of a scene's pose-view pairs; the
 * others are behind it, see it from the back, or do not have it in their
 * image.  Before a grid is shaded, each pair is tested against a bound of
 * the grid's own points (the ones that will be shaded, after dicing: no
 * estimate of the limit surface is involved): a sphere around the points
 * and a cone around their normals.  A pair is dropped only when the bound
 * proves compute_point (live.c) would give every point weight exactly 0:
 *   - behind: the sphere lies wholly at depth below the near limit (0, or
 *     the lens's near clip) or beyond the far clip, where the projection
 *     fails;
 *   - off-image: the sphere lies wholly on the outer side of a plane
 *     through an image edge (through the eye for a perspective camera), so
 *     every point in front of the camera projects outside [0,W] x [0,H];
 *   - back-facing: for a point P with normal N, the angle between N and the
 *     direction to the eye is at least angle(axis, eye - centre) - (the
 *     cone's half angle) - asin(radius / |eye - centre|); when that is past
 *     the feather's end angle for the whole bound, the feather is 0.
 * Margins (relative 1e-9) keep rounding on the safe side.  Occlusion is
 * not used: proving a whole quad hidden needs the depth map's values over
 * its footprint and is left to the per-point test.  Because culled pairs
 * contribute exactly 0 and the others are composited in the same order,
 * results are bit-identical with and without culling.
 */
#include "paint/live_internal.h"

#include <math.h>

#define PB_PI 3.14159265358979323846

static double dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double *a, const double *b, double *out)
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* The plane through the rays of pixel positions a and b, positive on the
 * side of the image centre's ray. */
static void edge_plane(const pb_camera *cam, uint32_t w, uint32_t h, double ax, double ay,
                       double bx, double by, double *plane)
{
    double oa[3], da[3], ob[3], db[3], oc[3], dc[3];
    pb_camera_pixel_ray(cam, w, h, ax, ay, oa, da);
    pb_camera_pixel_ray(cam, w, h, bx, by, ob, db);
    pb_camera_pixel_ray(cam, w, h, 0.5 * w, 0.5 * h, oc, dc);
    /* through oa, oa + da and ob + db: for a perspective camera oa = ob
     * (the eye), for an orthographic one da = db (forward) */
    double q[3] = {ob[0] + db[0] - oa[0], ob[1] + db[1] - oa[1], ob[2] + db[2] - oa[2]};
    double n[3];
    cross3(da, q, n);
    double len = sqrt(dot3(n, n));
    if (!(len > 0.0) || !isfinite(len)) {
        plane[0] = plane[1] = plane[2] = 0.0;
        plane[3] = INFINITY; /* never culls */
        return;
    }
    for (int k = 0; k < 3; k++)
        n[k] /= len;
    double o = -dot3(n, oa);
    double inside[3] = {oc[0] + dc[0], oc[1] + dc[1], oc[2] + dc[2]};
    double sign = dot3(n, inside) + o < 0.0 ? -1.0 : 1.0;
    plane[0] = sign * n[0];
    plane[1] = sign * n[1];
    plane[2] = sign * n[2];
    plane[3] = sign * o;
}

void pb_live_view_edge_planes(const pb_scene_view *v, double planes[4][4])
{
    const uint32_t w = v->width, h = v->height;
    const double W = (double)w, H = (double)h;
    edge_plane(&v->camera, w, h, 0.0, 0.0, 0.0, H, planes[0]); /* x = 0 */
    edge_plane(&v->camera, w, h, W, 0.0, W, H, planes[1]);     /* x = W */
    edge_plane(&v->camera, w, h, 0.0, 0.0, W, 0.0, planes[2]); /* y = 0 */
    edge_plane(&v->camera, w, h, 0.0, H, W, H, planes[3]);     /* y = H */
}

void pb_live_pair_edge_planes(pb_live_pair *pair)
{
    pb_live_view_edge_planes(pair->view, pair->edge_planes);
}

void pb_live_bound_points(const double *P, const double *N, size_t count,
                          const double *const *extra, size_t extra_count, pb_live_bound *out)
{
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    double sum[3] = {0.0, 0.0, 0.0};
    int finite = 1;
    for (size_t k = 0; k < count + extra_count; k++) {
        const double *p = k < count ? P + 3 * k : extra[k - count];
        const double *n = k < count ? N + 3 * k : extra[k - count] + 3;
        for (int a = 0; a < 3; a++) {
            finite = finite && isfinite(p[a]) && isfinite(n[a]);
            lo[a] = p[a] < lo[a] ? p[a] : lo[a];
            hi[a] = p[a] > hi[a] ? p[a] : hi[a];
            sum[a] += n[a];
        }
    }
    out->radius = INFINITY;
    out->half_angle = 2.0 * PB_PI;
    out->centre[0] = out->centre[1] = out->centre[2] = 0.0;
    out->axis[0] = out->axis[1] = out->axis[2] = 0.0;
    if (!finite || count + extra_count == 0)
        return; /* no bound: nothing is culled */
    double r2 = 0.0, len = sqrt(dot3(sum, sum));
    for (int a = 0; a < 3; a++) {
        out->centre[a] = 0.5 * (lo[a] + hi[a]);
        out->axis[a] = len > 0.0 ? sum[a] / len : 0.0;
    }
    double min_cos = 1.0;
    for (size_t k = 0; k < count + extra_count; k++) {
        const double *p = k < count ? P + 3 * k : extra[k - count];
        const double *n = k < count ? N + 3 * k : extra[k - count] + 3;
        double d[3] = {p[0] - out->centre[0], p[1] - out->centre[1], p[2] - out->centre[2]};
        double dd = dot3(d, d);
        r2 = dd > r2 ? dd : r2;
        /* the normals are unit up to rounding; the cosine against the axis
         * is taken over their length so a short one cannot hide */
        double nl = sqrt(dot3(n, n));
        double c = nl > 0.0 ? dot3(n, out->axis) / nl : -1.0;
        min_cos = c < min_cos ? c : min_cos;
    }
    out->radius = sqrt(r2) * (1.0 + 1e-12);
    if (len > 0.0)
        out->half_angle = acos(min_cos < -1.0 ? -1.0 : (min_cos > 1.0 ? 1.0 : min_cos)) + 1e-9;
}

int pb_live_pair_culled(const pb_live *live, const pb_live_pair *pair, const pb_live_bound *b)
{
    return pb_live_view_culled(pair->view, (const double(*)[4])pair->edge_planes, live->cos_end, b);
}

int pb_live_view_culled(const pb_scene_view *view, const double (*edge_planes)[4], double cos_end,
                        const pb_live_bound *b)
{
    const pb_camera *cam = &view->camera;
    const double rho = b->radius;
    if (!(rho < INFINITY))
        return 0;
    double cc[3];
    pb_camera_to_camera_space(cam, b->centre, cc);
    const double depth = -cc[2];
    const double tol = 1e-9 * (fabs(depth) + rho + 1.0);
    /* behind, or outside the clipping range: the projection fails */
    const double near = cam->lens.near_clip > 0.0 ? cam->lens.near_clip : 0.0;
    if (depth + rho < near - tol)
        return 1;
    if (cam->lens.far_clip > 0.0 && depth - rho > cam->lens.far_clip + tol)
        return 1;
    /* outside an edge of the image */
    for (int e = 0; e < 4; e++) {
        const double *pl = edge_planes[e];
        if (dot3(pl, b->centre) + pl[3] < -rho - tol)
            return 1;
    }
    /* turned away: feather 0 at cos(angle to the eye) <= max(cos_end, 0) */
    if (!(b->half_angle < PB_PI))
        return 0;
    double to_eye[3], spread = 0.0;
    if (cam->projection == PB_PROJECTION_PERSPECTIVE) {
        double v[3] = {cam->eye[0] - b->centre[0], cam->eye[1] - b->centre[1],
                       cam->eye[2] - b->centre[2]};
        double l = sqrt(dot3(v, v));
        if (!(l > rho * (1.0 + 1e-9) + tol))
            return 0; /* the eye may be inside the sphere */
        for (int a = 0; a < 3; a++)
            to_eye[a] = v[a] / l;
        spread = asin(rho / l);
    } else {
        for (int a = 0; a < 3; a++)
            to_eye[a] = -cam->forward[a];
    }
    double c = dot3(b->axis, to_eye);
    double angle = acos(c < -1.0 ? -1.0 : (c > 1.0 ? 1.0 : c));
    double least = angle - b->half_angle - spread - 1e-9;
    if (!(least > 0.0))
        return 0;
    if (least >= PB_PI)
        return 1;
    double threshold = cos_end > 0.0 ? cos_end : 0.0;
    return cos(least) < threshold - 1e-9;
}
