/* The per-quad resolution estimate: dice the quad coarsely (the probe grid)
 * in every pose, project into every view of that pose, and take the longest
 * projected parametric derivative.  dP/du projected into the image is the
 * number of paint pixels the whole quad spans along u near that point, so
 * it is directly the dicing rate at which one micropolygon edge spans one
 * pixel.  Using the exact derivative (the camera's Jacobian) instead of
 * finite differences of the probe grid makes the estimate independent of
 * the probe rate for affine cases (a plane facing the camera) and exact in
 * the hand-computed test.  The probe grid only has to be fine enough to see
 * where on the quad the derivative peaks. */
#include "bake/bake_internal.h"
#include "core/checked.h"

#include <math.h>
#include <stdlib.h>

pb_result pb_bake_probe_init(pb_bake_probe *probe, uint32_t rate, pb_error *err)
{
    probe->rate = rate;
    probe->count = pb_grid_point_count(rate, PB_SAMPLE_VERTICES);
    probe->P = pb_calloc_array(probe->count * 12, sizeof(double));
    if (!probe->P)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory (probe grid)");
    probe->dPdu = probe->P + 3 * probe->count;
    probe->dPdv = probe->P + 6 * probe->count;
    probe->N = probe->P + 9 * probe->count;
    return PB_OK;
}

void pb_bake_probe_free(pb_bake_probe *probe)
{
    if (probe) {
        free(probe->P);
        probe->P = NULL;
    }
}

static int view_paints(const pb_scene *scene, const pb_scene_view *view)
{
    for (size_t v = 0; v < scene->variable_count; v++)
        if (view->paint && view->paint[v])
            return 1;
    return 0;
}

static double dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* The projections a and b of dP/du and dP/dv at P into the view, from one
 * Jacobian (the products pb_camera_project_vector forms, in its order), and
 * their lengths. */
static void project_axes(const pb_scene_view *view, const double *P, const double *dPdu,
                         const double *dPdv, double a[2], double b[2], double len[2])
{
    double J[9];
    pb_camera_project_jacobian(&view->camera, view->width, view->height, P, J);
    a[0] = J[0] * dPdu[0] + J[1] * dPdu[1] + J[2] * dPdu[2];
    a[1] = J[3] * dPdu[0] + J[4] * dPdu[1] + J[5] * dPdu[2];
    b[0] = J[0] * dPdv[0] + J[1] * dPdv[1] + J[2] * dPdv[2];
    b[1] = J[3] * dPdv[0] + J[4] * dPdv[1] + J[5] * dPdv[2];
    len[0] = hypot(a[0], a[1]);
    len[1] = hypot(b[0], b[1]);
}

/* Adds one projected probe point to its pair's landing: the axes of the
 * ellipse of the rate-1 footprint (a, b: the projected dP/du, dP/dv; la, lb
 * their lengths) as the mip lookup computes them (src/image/mip.c: the
 * second moments a a^T + b b^T), its minor axis clamped at a sixteenth of
 * the major (the lookup's largest anisotropy). */
static void land_point(const double a[2], const double b[2], double la, double lb, double x,
                       double y, pb_bake_landing *land)
{
    double A = a[0] * a[0] + b[0] * b[0], B = a[0] * a[1] + b[0] * b[1];
    double C = a[1] * a[1] + b[1] * b[1];
    double mean = 0.5 * (A + C), half = 0.5 * (A - C), d = sqrt(half * half + B * B);
    double major = sqrt(mean + d), minor = mean - d > 0.0 ? sqrt(mean - d) : 0.0;
    minor = minor > major / 16.0 ? minor : major / 16.0;
    double t = la > lb ? la : lb;
    if (!isfinite(x) || !isfinite(y) || !isfinite(major) || !isfinite(t)) {
        land->behind = 1; /* treated as reaching anywhere */
        return;
    }
    land->in_front = 1;
    land->x0 = fminf(land->x0, (float)x);
    land->y0 = fminf(land->y0, (float)y);
    land->x1 = fmaxf(land->x1, (float)x);
    land->y1 = fmaxf(land->y1, (float)y);
    land->major = fmaxf(land->major, (float)major);
    land->minor = fmaxf(land->minor, (float)minor);
    land->tangent = fmaxf(land->tangent, (float)t);
}

pb_result pb_bake_probe_quad(const pb_scene *scene, size_t subdiv_index, uint32_t ptex,
                             pb_bake_probe *probe, pb_dice_workspace *workspace,
                             const uint64_t *pair_hashes, double *out_extent,
                             uint64_t *out_seen_hash, uint32_t *out_seen_count,
                             pb_bake_landing *out_landings, pb_error *err)
{
    const pb_scene_subdiv *sd = &scene->subdivs[subdiv_index];
    double extent = 0.0;
    uint64_t seen_hash = PB_BAKE_HASH_INIT;
    uint32_t seen_count = 0;
    size_t pair = 0;
    const pb_grid grid = {probe->P, probe->dPdu, probe->dPdv, probe->N};
    for (size_t p = 0; p < sd->pose_count; p++) {
        const pb_scene_pose *pose = &sd->poses[p];
        int diced = 0;
        for (size_t vi = 0; vi < pose->view_count; vi++, pair++) {
            const pb_scene_view *view = &pose->views[vi];
            pb_bake_landing *land = out_landings ? &out_landings[pair] : NULL;
            if (land)
                *land =
                    (pb_bake_landing){INFINITY, INFINITY, -INFINITY, -INFINITY, 0, 0, 0, 0, 0, 0};
            if (!view_paints(scene, view))
                continue;
            if (!diced) {
                pb_result r = pb_subdiv_dice(pose->subdiv, ptex, probe->rate, PB_SAMPLE_VERTICES,
                                             workspace, &grid, err);
                if (r != PB_OK)
                    return r;
                diced = 1;
            }
            const double W = (double)view->width, H = (double)view->height;
            /* "sees": the box of the probe points in front of the camera
             * and not facing away by more than ~100 degrees overlaps the
             * image.  The box also covers slivers between probe points. */
            double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
            for (size_t k = 0; k < probe->count; k++) {
                const double *P = probe->P + 3 * k;
                double x, y, depth;
                if (!pb_camera_project(&view->camera, view->width, view->height, P, &x, &y,
                                       &depth)) {
                    if (land)
                        land->behind = 1;
                    continue;
                }
                /* the projected derivatives and their lengths serve the
                 * landing and the extent */
                double a[2] = {0.0, 0.0}, b[2] = {0.0, 0.0}, len[2] = {0.0, 0.0};
                const double *du = probe->dPdu + 3 * k, *dv = probe->dPdv + 3 * k;
                if (land) {
                    project_axes(view, P, du, dv, a, b, len);
                    land_point(a, b, len[0], len[1], x, y, land);
                }
                double dir[3];
                pb_camera_direction_to_eye(&view->camera, P, dir);
                double c = dot3(probe->N + 3 * k, dir);
                if (c > -0.2) {
                    x0 = x < x0 ? x : x0;
                    x1 = x > x1 ? x : x1;
                    y0 = y < y0 ? y : y0;
                    y1 = y > y1 ? y : y1;
                }
                if (!(c > 0.0 && x >= 0.0 && x <= W && y >= 0.0 && y <= H))
                    continue;
                if (!land)
                    project_axes(view, P, du, dv, a, b, len);
                double e = len[0] > len[1] ? len[0] : len[1];
                if (isfinite(e) && e > extent)
                    extent = e;
            }
            int seen = x0 <= W && x1 >= 0.0 && y0 <= H && y1 >= 0.0;
            if (land)
                land->seen = (uint8_t)seen;
            if (seen) {
                seen_count++;
                seen_hash = pb_bake_hash_u64(seen_hash, pair);
                if (pair_hashes)
                    seen_hash = pb_bake_hash_u64(seen_hash, pair_hashes[pair]);
            }
        }
    }
    *out_extent = extent;
    if (out_seen_hash)
        *out_seen_hash = seen_hash;
    if (out_seen_count)
        *out_seen_count = seen_count;
    return PB_OK;
}

pb_result pb_bake_quad_extent(const pb_scene *scene, size_t subdiv_index, uint32_t ptex,
                              uint32_t probe_rate, pb_dice_workspace *workspace, double *out_extent,
                              pb_error *err)
{
    if (!scene || !workspace || !out_extent)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_bake_quad_extent: NULL argument");
    if (probe_rate == 0)
        probe_rate = PB_BAKE_DEFAULT_PROBE_RATE;
    if (probe_rate > 64)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_bake_quad_extent: probe rate %u is out of range 1..64",
                            (unsigned)probe_rate);
    if (subdiv_index >= scene->subdiv_count)
        return pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0, "bake: no subdiv %zu", subdiv_index);
    const pb_subdiv *base = scene->subdivs[subdiv_index].subdiv;
    if (!pb_subdiv_ptex_has_surface(base, ptex))
        return pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0,
                            "bake: ptex face %u of subdiv '%s' has no surface", (unsigned)ptex,
                            scene->subdivs[subdiv_index].name);
    pb_bake_probe probe;
    pb_result r = pb_bake_probe_init(&probe, probe_rate, err);
    if (r != PB_OK)
        return r;
    r = pb_bake_probe_quad(scene, subdiv_index, ptex, &probe, workspace, NULL, out_extent, NULL,
                           NULL, NULL, err);
    pb_bake_probe_free(&probe);
    return r;
}

uint32_t pb_bake_level_for_extent(double extent, uint32_t max_resolution)
{
    uint32_t max_k = 0;
    while (max_k < PB_MAX_K && (1u << (max_k + 1)) <= max_resolution)
        max_k++;
    if (!(extent > 1.0))
        return 0;
    uint32_t k = 0;
    while (k < max_k && (double)(1u << k) < extent)
        k++;
    return k;
}
