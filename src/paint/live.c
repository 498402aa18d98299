/* The live projection-paint backend of pb_shader (docs/live-paint.md has
 * the formulas this file implements).
 *
 * Work is ordered so that what does not depend on the variable is done once
 * per grid: each pose is diced once, and each pose-view pair's projection,
 * footprint, feather and visibility ("geometric weight") are computed once
 * and kept in the workspace, lazily, only for pairs that paint the variable
 * being shaded.  Shading another variable of the same grid right after
 * (same subdiv, face, rate and mode) reuses all of it and only does the
 * paint lookups and compositing.  Grids larger than one chunk are processed
 * in chunks of points (evaluated with pb_subdiv_eval), so a workspace stays
 * bounded for any rate; only single-chunk grids are cached across calls.
 *
 * Pairs that cannot paint a grid are dropped before any per-point work:
 * right after a pose is diced, the bound of its points (live_cull.c)
 * proves for each pair whether every point is behind the camera, outside
 * its image or turned away past the feather's end.  Such a pair would add
 * weight 0 everywhere, so the composite of the others is the same bits.
 */
#include "paint/live_internal.h"
#include "shader/shader_backend.h"

#include "core/struct_size.h"
#include "core/checked.h"

#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

/* Points per chunk: a 256 x 256 vertex grid (rate 256) fits in one. */
#define LIVE_CHUNK_POINTS ((size_t)257 * 257)

#define PB_PI 3.14159265358979323846

/* ---- per-thread workspace ------------------------------------------------ */

typedef struct live_ws {
    pb_dice_workspace *dice;
    size_t pose_slots, pair_slots;
    size_t capacity;           /* points per chunk allocated */
    double *geom;              /* pose_slots * capacity * 12: P, dPdu, dPdv, N */
    double *uv;                /* capacity * 2 (chunked path) */
    double *pair_xy;           /* pair_slots * capacity * 2: pixel position */
    float *pair_f;             /* pair_slots * capacity * 5: axis_u, axis_v, geometric weight */
    uint8_t *pose_done;        /* pose_slots */
    uint8_t *pair_done;        /* pair_slots: PAIR_TODO, PAIR_DONE or PAIR_CULLED */
    pb_live_bound *pose_bound; /* pose_slots: the bound of the pose's grid, once diced */
    double *accum;             /* capacity * (PB_SCENE_MAX_CHANNELS + 2) */
    /* the single-chunk grid whose data is cached */
    int cached;
    size_t key_subdiv;
    uint32_t key_ptex, key_rate;
    pb_sample_mode key_mode;
} live_ws;

static void live_ws_destroy(void *p)
{
    live_ws *ws = p;
    if (!ws)
        return;
    pb_dice_workspace_destroy(ws->dice);
    free(ws->geom);
    free(ws->uv);
    free(ws->pair_xy);
    free(ws->pair_f);
    free(ws->pose_done);
    free(ws->pair_done);
    free(ws->pose_bound);
    free(ws->accum);
    free(ws);
}

static pb_result live_ws_create(const void *impl, void **out, pb_error *err)
{
    const pb_live *live = impl;
    live_ws *ws = calloc(1, sizeof *ws);
    if (!ws)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    ws->pose_slots = live->max_poses ? live->max_poses : 1;
    ws->pair_slots = live->max_pairs ? live->max_pairs : 1;
    ws->pose_done = calloc(ws->pose_slots, 1);
    ws->pair_done = calloc(ws->pair_slots, 1);
    ws->pose_bound = calloc(ws->pose_slots, sizeof *ws->pose_bound);
    pb_result r = pb_dice_workspace_create(&ws->dice, err);
    if (r == PB_OK && (!ws->pose_done || !ws->pair_done || !ws->pose_bound))
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    if (r != PB_OK) {
        live_ws_destroy(ws);
        return r;
    }
    *out = ws;
    return PB_OK;
}

static pb_result live_ws_reserve(live_ws *ws, size_t points, pb_error *err)
{
    if (points <= ws->capacity)
        return PB_OK;
    free(ws->geom);
    free(ws->uv);
    free(ws->pair_xy);
    free(ws->pair_f);
    free(ws->accum);
    ws->cached = 0;
    ws->capacity = 0;
    size_t geom_count, xy_count, f_count;
    int ok = pb_mul_size(ws->pose_slots, points * 12, &geom_count) &&
             pb_mul_size(ws->pair_slots, points * 2, &xy_count) &&
             pb_mul_size(ws->pair_slots, points * 5, &f_count);
    ws->geom = ok ? pb_calloc_array(geom_count, sizeof(double)) : NULL;
    ws->uv = pb_calloc_array(points * 2, sizeof(double));
    ws->pair_xy = ok ? pb_calloc_array(xy_count, sizeof(double)) : NULL;
    ws->pair_f = ok ? pb_calloc_array(f_count, sizeof(float)) : NULL;
    ws->accum = pb_calloc_array(points * (PB_SCENE_MAX_CHANNELS + 2), sizeof(double));
    if (!ws->geom || !ws->uv || !ws->pair_xy || !ws->pair_f || !ws->accum)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0,
                            "out of memory for a shading workspace of %zu points", points);
    ws->capacity = points;
    return PB_OK;
}

/* ---- the per-point formulas ---------------------------------------------- */

double pb_live_feather(const pb_live *live, double cos_angle)
{
    if (!(cos_angle > 0.0))
        return 0.0; /* back-facing or edge-on (or NaN) */
    if (cos_angle >= live->cos_start)
        return 1.0;
    if (cos_angle <= live->cos_end)
        return 0.0;
    double angle = acos(cos_angle > 1.0 ? 1.0 : cos_angle) * (180.0 / PB_PI);
    double t =
        (angle - live->feather_start_deg) / (live->feather_end_deg - live->feather_start_deg);
    t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
    return 1.0 - t * t * (3.0 - 2.0 * t);
}

static double dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* A ring of edge tangents (dP/d(edge parameter) at a shared corner) that
 * replaces a point's own footprint by an isotropic one. */
typedef struct corner_ring {
    const double *tangents; /* count * 3 */
    size_t count;
} corner_ring;

/* Projection, footprint and geometric weight of one point (P, N, and the
 * micropolygon edges du = dP/du * step, dv) in one pair's view.  With a
 * ring, the footprint is the disc whose radius is the longest projected
 * ring edge at this step: the same for every quad around a shared corner. */
static void compute_point(const pb_live *live, const pb_live_pair *pair, const double *p,
                          const double *n, const double *Du, const double *Dv, double step,
                          const corner_ring *ring, double *pxy, float *pf)
{
    const pb_scene_view *view = pair->view;
    const pb_camera *cam = &view->camera;
    double W = (double)view->width, H = (double)view->height;
    pxy[0] = pxy[1] = 0.0;
    pf[0] = pf[1] = pf[2] = pf[3] = pf[4] = 0.0f;
    double x, y, depth;
    /* TODO(camera owner): pixel_scale() in camera.c calls tan() on every
     * projection and Jacobian (about 9% of live shading time in
     * bench_paint); caching the focal scale in pb_camera would remove it. */
    if (!pb_camera_project(cam, view->width, view->height, p, &x, &y, &depth))
        return;
    if (!(x >= 0.0 && x <= W && y >= 0.0 && y <= H))
        return; /* outside the image: no paint */
    double dir[3];
    pb_camera_direction_to_eye(cam, p, dir);
    double feather = pb_live_feather(live, dot3(n, dir));
    if (feather <= 0.0)
        return;
    double J[9];
    pb_camera_project_jacobian(cam, view->width, view->height, p, J);
    double du[3] = {Du[0] * step, Du[1] * step, Du[2] * step};
    double dv[3] = {Dv[0] * step, Dv[1] * step, Dv[2] * step};
    double au[2] = {dot3(J, du), dot3(J + 3, du)}, av[2] = {dot3(J, dv), dot3(J + 3, dv)};
    double ddu = dot3(J + 6, du), ddv = dot3(J + 6, dv);
    /* the tangent plane's depth gradient per pixel: g . au = ddu, g . av = ddv */
    double det = au[0] * av[1] - au[1] * av[0];
    double gx = 0.0, gy = 0.0;
    double scale = au[0] * au[0] + au[1] * au[1] + av[0] * av[0] + av[1] * av[1];
    if (fabs(det) > 1e-9 * scale && scale > 0.0) {
        gx = (ddu * av[1] - ddv * au[1]) / det;
        gy = (au[0] * ddv - av[0] * ddu) / det;
        if (!isfinite(gx) || !isfinite(gy))
            gx = gy = 0.0;
    }
    double vis =
        pb_live_visibility(pair, live->supersample, x, y, depth, gx, gy, live->bias, live->filter);
    double w = feather * vis;
    if (w <= 0.0)
        return;
    if (ring) {
        double r = 0.0;
        for (size_t i = 0; i < ring->count; i++) {
            const double *t = ring->tangents + 3 * i;
            double tx = dot3(J, t) * step, ty = dot3(J + 3, t) * step;
            r = fmax(r, sqrt(tx * tx + ty * ty));
        }
        au[0] = r;
        au[1] = 0.0;
        av[0] = 0.0;
        av[1] = r;
    }
    pxy[0] = x;
    pxy[1] = y;
    pf[0] = (float)au[0];
    pf[1] = (float)au[1];
    pf[2] = (float)av[0];
    pf[3] = (float)av[1];
    pf[4] = (float)w;
}

/* Projection, footprint and geometric weight of `count` points of one pose
 * (geom: P, dPdu, dPdv, N blocks of `stride` * 3), grid points start ..
 * start + count - 1 of ptex face `ptex`, in one pair's view.  In vertices
 * mode (`c`: the subdiv's corners; NULL for centres) the grid's corner
 * points are shaded from their key's data instead (pb_live_corners), so
 * that every quad around a corner agrees. */
static void compute_pair(const pb_live *live, const pb_live_corners *c, const pb_live_pair *pair,
                         const double *geom, size_t count, size_t stride, uint32_t ptex,
                         uint32_t rate, size_t start, double *xy, float *f)
{
    const double *P = geom, *Du = geom + 3 * stride, *Dv = geom + 6 * stride,
                 *N = geom + 9 * stride;
    const double step = 1.0 / (double)rate;
    for (size_t k = 0; k < count; k++)
        compute_point(live, pair, P + 3 * k, N + 3 * k, Du + 3 * k, Dv + 3 * k, step, NULL,
                      xy + 2 * k, f + 5 * k);
    if (!c || !c->corner_key)
        return;
    /* grid indices of the corners (0,0) (1,0) (1,1) (0,1) */
    const size_t side = (size_t)rate + 1;
    const size_t index[4] = {0, rate, side * side - 1, side * rate};
    for (int k = 0; k < 4; k++) {
        const uint32_t key = c->corner_key[(size_t)ptex * 4 + (size_t)k];
        if (key == UINT32_MAX || index[k] < start || index[k] >= start + count)
            continue;
        const double *g = c->key_geom + (pair->pose * c->key_count + key) * 12;
        const corner_ring ring = {c->tangents +
                                      (pair->pose * c->tan_total + c->tan_offsets[key]) * 3,
                                  c->tan_offsets[key + 1] - c->tan_offsets[key]};
        const size_t at = index[k] - start;
        compute_point(live, pair, g, g + 3, g + 6, g + 9, step, &ring, xy + 2 * at, f + 5 * at);
    }
}

/* ---- culling ------------------------------------------------------------- */

enum { PAIR_TODO = 0, PAIR_DONE = 1, PAIR_CULLED = 2 };

/* The bound of the points compute_pair shades for one pose: the chunk's
 * diced points and, in vertices mode (`c`; NULL for centres), the corner
 * keys' data that replaces the grid's own at ptex corners. */
static void bound_pose_points(const pb_live_corners *c, size_t pose, const double *geom,
                              size_t count, size_t stride, uint32_t ptex, uint32_t rate,
                              size_t start, pb_live_bound *out)
{
    const double *extra[4];
    size_t extra_count = 0;
    if (c && c->corner_key) {
        const size_t side = (size_t)rate + 1;
        const size_t index[4] = {0, rate, side * side - 1, side * rate};
        for (int k = 0; k < 4; k++) {
            const uint32_t key = c->corner_key[(size_t)ptex * 4 + (size_t)k];
            if (key != UINT32_MAX && index[k] >= start && index[k] < start + count)
                extra[extra_count++] = c->key_geom + (pose * c->key_count + key) * 12;
        }
    }
    pb_live_bound_points(geom, geom + 9 * stride, count, extra, extra_count, out);
}

/* ---- shading ------------------------------------------------------------- */

static pb_result live_shade_grid(const void *impl, size_t subdiv, uint32_t ptex, uint32_t rate,
                                 pb_sample_mode mode, size_t variable, void *workspace, float *out,
                                 pb_error *err)
{
    const pb_live *live = impl;
    live_ws *ws = workspace;
    const pb_live_subdiv *ls = &live->subdivs[subdiv];
    const pb_scene_variable *var = &live->scene->variables[variable];
    const uint32_t C = var->channels;
    if (!pb_subdiv_ptex_has_surface(ls->scene->subdiv, ptex))
        return pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0,
                            "subdiv '%s': ptex face %u has no surface (a hole)", ls->scene->name,
                            ptex);
    const size_t total = pb_grid_point_count(rate, mode);
    const size_t chunk = total < LIVE_CHUNK_POINTS ? total : LIVE_CHUNK_POINTS;
    const int single = total <= LIVE_CHUNK_POINTS;
    pb_result r = live_ws_reserve(ws, chunk, err);
    const pb_live_corners *corners = NULL;
    if (r == PB_OK && mode == PB_SAMPLE_VERTICES)
        r = pb_live_corners_get(ls, &corners, err);
    if (r != PB_OK)
        return r;
    const size_t *vp = ls->var_pairs + ls->var_pair_offsets[variable];
    const size_t vp_count = ls->var_pair_offsets[variable + 1] - ls->var_pair_offsets[variable];
    const size_t cap = ws->capacity;

    int reuse = single && ws->cached && ws->key_subdiv == subdiv && ws->key_ptex == ptex &&
                ws->key_rate == rate && ws->key_mode == mode;
    if (!reuse) {
        memset(ws->pose_done, 0, ws->pose_slots);
        memset(ws->pair_done, 0, ws->pair_slots);
        ws->cached = 0;
    }

    for (size_t start = 0; start < total; start += chunk) {
        size_t count = total - start < chunk ? total - start : chunk;
        if (!single) {
            memset(ws->pose_done, 0, ws->pose_slots);
            memset(ws->pair_done, 0, ws->pair_slots);
            for (size_t k = 0; k < count; k++)
                pb_grid_point_uv(rate, mode, start + k, &ws->uv[2 * k], &ws->uv[2 * k + 1]);
        }
        double *acc = ws->accum; /* per point: C channel sums, weight sum, transmittance */
        const size_t A = C + 2;
        for (size_t k = 0; k < count; k++) {
            for (uint32_t c = 0; c < C; c++)
                acc[k * A + c] = 0.0;
            acc[k * A + C] = 0.0;
            acc[k * A + C + 1] = 1.0;
        }
        for (size_t q = 0; q < vp_count; q++) {
            size_t pi = vp[q];
            const pb_live_pair *pair = &ls->pairs[pi];
            if (ws->pair_done[pi] == PAIR_CULLED)
                continue;
            double *geom = ws->geom + pair->pose * cap * 12;
            if (!ws->pose_done[pair->pose]) {
                pb_grid grid = {geom, geom + 3 * cap, geom + 6 * cap, geom + 9 * cap};
                r = single
                        ? pb_subdiv_dice(pair->surface, ptex, rate, mode, ws->dice, &grid, err)
                        : pb_subdiv_eval(pair->surface, ptex, count, ws->uv, ws->dice, &grid, err);
                if (r != PB_OK)
                    return r;
                bound_pose_points(corners, pair->pose, geom, count, cap, ptex, rate, start,
                                  &ws->pose_bound[pair->pose]);
                ws->pose_done[pair->pose] = 1;
            }
            double *xy = ws->pair_xy + pi * cap * 2;
            float *f = ws->pair_f + pi * cap * 5;
            if (ws->pair_done[pi] == PAIR_TODO) {
                if (!live->no_cull &&
                    pb_live_pair_culled(live, pair, &ws->pose_bound[pair->pose])) {
                    ws->pair_done[pi] = PAIR_CULLED; /* weight 0 at every point */
                    if (live->count_culls)
                        atomic_fetch_add_explicit(&((pb_live *)live)->culled, 1,
                                                  memory_order_relaxed);
                    continue;
                }
                compute_pair(live, corners, pair, geom, count, cap, ptex, rate, start, xy, f);
                ws->pair_done[pi] = PAIR_DONE;
            }
            const pb_mip_pyramid *mip = pair->view->paint_mips[variable];
            const int has_alpha = pair->view->paint_has_alpha[variable] != 0;
            /* a test's hook sees the pair's lookups in the order they are
             * made, before them: none reads the other's results */
            for (size_t k = 0; live->lookup_hook && k < count; k++) {
                if ((double)f[5 * k + 4] <= 0.0)
                    continue;
                double au[2] = {f[5 * k], f[5 * k + 1]}, av[2] = {f[5 * k + 2], f[5 * k + 3]};
                live->lookup_hook(live->lookup_user, mip, xy[2 * k], xy[2 * k + 1], au, av);
            }
            for (size_t k = 0; k < count; k++) {
                double wg = (double)f[5 * k + 4];
                if (wg <= 0.0)
                    continue;
                float texel[PB_SCENE_MAX_CHANNELS + 1];
                const double au[2] = {f[5 * k], f[5 * k + 1]}, av[2] = {f[5 * k + 2], f[5 * k + 3]};
                pb_mip_sample(mip, xy[2 * k], xy[2 * k + 1], au, av, texel);
                double alpha = has_alpha ? (double)texel[C] : 1.0;
                alpha = alpha < 0.0 ? 0.0 : (alpha > 1.0 ? 1.0 : alpha);
                double w = wg * alpha;
                if (w <= 0.0)
                    continue;
                double *a = acc + k * A;
                if (live->composite == PB_COMPOSITE_OVER) {
                    for (uint32_t c = 0; c < C; c++)
                        a[c] = a[c] * (1.0 - w) + (double)texel[c] * w;
                } else {
                    for (uint32_t c = 0; c < C; c++)
                        a[c] += (double)texel[c] * w;
                    a[C] += w;
                }
                a[C + 1] *= 1.0 - w;
            }
        }
        float *o = out + start * (C + 1);
        for (size_t k = 0; k < count; k++) {
            const double *a = acc + k * A;
            double trans = a[C + 1], cov = 1.0 - trans;
            for (uint32_t c = 0; c < C; c++) {
                double d = var->default_value[c], v;
                if (live->composite == PB_COMPOSITE_OVER)
                    v = a[c] + d * trans;
                else
                    v = a[C] > 0.0 ? (a[c] / a[C]) * cov + d * trans : d;
                o[k * (C + 1) + c] = (float)v;
            }
            o[k * (C + 1) + C] = (float)cov;
        }
    }
    if (single) {
        ws->cached = 1;
        ws->key_subdiv = subdiv;
        ws->key_ptex = ptex;
        ws->key_rate = rate;
        ws->key_mode = mode;
    }
    return PB_OK;
}

/* ---- construction ---------------------------------------------------------- */

static void live_destroy(void *impl)
{
    pb_live *live = impl;
    if (!live)
        return;
    for (size_t s = 0; live->subdivs && s < live->subdiv_count; s++) {
        pb_live_subdiv *ls = &live->subdivs[s];
        pb_live_corners_destroy(ls);
        free(ls->pairs);
        free(ls->var_pair_offsets);
        free(ls->var_pairs);
    }
    free(live->subdivs);
    for (size_t a = 0; live->depth_maps && a < live->depth_map_count; a++)
        free(live->depth_maps[a].depth);
    free(live->depth_maps);
    free(live);
}

static const pb_shader_backend live_backend = {
    "live", live_destroy, live_ws_create, live_ws_destroy, live_shade_grid,
};

/* The asset view (depth map) of view v of pose p of subdiv s. */
static size_t find_asset_view(const pb_scene *scene, size_t s, size_t p, size_t v)
{
    for (size_t a = 0; a < scene->asset_view_count; a++)
        if (scene->asset_views[a].pose_of_subdiv[s] == p &&
            scene->asset_views[a].view_of_subdiv[s] == v)
            return a;
    return SIZE_MAX; /* not reached: every view is a member of one asset view */
}

static pb_result build_subdiv(pb_live *live, size_t subdiv_index, pb_live_subdiv *ls, pb_error *err)
{
    const pb_scene_subdiv *sd = &live->scene->subdivs[subdiv_index];
    const size_t V = live->scene->variable_count;
    ls->scene = sd;
    size_t pairs = 0;
    /* An occluder's poses go into the depth maps but it is shaded by no pair. */
    for (size_t p = 0; p < sd->pose_count && !sd->occluder_only; p++)
        pairs += sd->poses[p].view_count;
    ls->pair_count = pairs;
    ls->pairs = pb_calloc_array(pairs ? pairs : 1, sizeof *ls->pairs);
    ls->var_pair_offsets = pb_calloc_array(V + 1, sizeof(size_t));
    size_t vp_total;
    if (!pb_mul_size(pairs, V, &vp_total))
        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0, "too many views");
    ls->var_pairs = pb_calloc_array(vp_total ? vp_total : 1, sizeof(size_t));
    if (!ls->pairs || !ls->var_pair_offsets || !ls->var_pairs)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    size_t i = 0;
    for (size_t p = 0; p < sd->pose_count && !sd->occluder_only; p++) {
        for (size_t v = 0; v < sd->poses[p].view_count; v++, i++) {
            pb_live_pair *pair = &ls->pairs[i];
            pair->asset = find_asset_view(live->scene, subdiv_index, p, v);
            if (pair->asset == SIZE_MAX)
                return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                                    "live shader: the scene has no asset view of view '%s'",
                                    sd->poses[p].views[v].name);
            pair->pose = p;
            pair->view_index = v;
            pair->view = &sd->poses[p].views[v];
            pair->surface = sd->poses[p].subdiv;
            pb_live_pair_edge_planes(pair);
            for (size_t var = 0; var < V; var++)
                if (pair->view->paint_mips && pair->view->paint_mips[var])
                    pair->paints = 1;
        }
    }
    size_t n = 0;
    for (size_t var = 0; var < V; var++) {
        ls->var_pair_offsets[var] = n;
        for (size_t q = 0; q < pairs; q++)
            if (ls->pairs[q].view->paint_mips && ls->pairs[q].view->paint_mips[var])
                ls->var_pairs[n++] = q;
    }
    ls->var_pair_offsets[V] = n;
    if (sd->pose_count > live->max_poses)
        live->max_poses = sd->pose_count;
    if (pairs > live->max_pairs)
        live->max_pairs = pairs;
    return pb_live_corners_init(ls, err);
}

pb_result pb_shader_create_live(const pb_scene *scene, const pb_live_options *options,
                                pb_shader **out_shader, pb_error *err)
{
    if (!out_shader)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "live shader: NULL argument");
    *out_shader = NULL;
    if (!scene)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "live shader: NULL scene");
    if (PB_CHECK_OPTIONS(options, pb_live_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    pb_live_options opt = options ? *options : (pb_live_options){0};
    if (opt.depth_supersample == 0)
        opt.depth_supersample = PB_SCENE_DEFAULT_DEPTH_SUPERSAMPLE;
    if (opt.depth_supersample > 8)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "live shader: depth_supersample %u is out of range 1..8",
                            opt.depth_supersample);
    const pb_scene_options *so = &scene->options;
    if (!(so->feather_start_deg >= 0.0 && so->feather_start_deg < so->feather_end_deg &&
          so->feather_end_deg <= 90.0) ||
        !(so->occlusion_bias >= 0.0) || so->occlusion_filter < 1)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "live shader: the scene's feather/occlusion options are out of range");

    pb_live *live = calloc(1, sizeof *live);
    if (!live)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    live->scene = scene;
    live->supersample = opt.depth_supersample;
    live->depth_store = opt.depth_store;
    live->feather_start_deg = so->feather_start_deg;
    live->feather_end_deg = so->feather_end_deg;
    live->cos_start = cos(so->feather_start_deg * (PB_PI / 180.0));
    live->cos_end = cos(so->feather_end_deg * (PB_PI / 180.0));
    live->bias = so->occlusion_bias;
    live->filter = so->occlusion_filter;
    live->composite = so->composite;
    live->subdiv_count = scene->subdiv_count;
    live->subdivs =
        pb_calloc_array(scene->subdiv_count ? scene->subdiv_count : 1, sizeof *live->subdivs);
    live->depth_map_count = scene->asset_view_count;
    live->depth_maps = pb_calloc_array(scene->asset_view_count ? scene->asset_view_count : 1,
                                       sizeof *live->depth_maps);
    for (size_t a = 0; live->depth_maps && a < scene->asset_view_count; a++)
        live->depth_maps[a].asset = &scene->asset_views[a];
    pb_result r = live->subdivs && live->depth_maps
                      ? PB_OK
                      : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    for (size_t s = 0; r == PB_OK && s < scene->subdiv_count; s++)
        r = build_subdiv(live, s, &live->subdivs[s], err);
    if (r == PB_OK)
        r = pb_live_render_depth_maps(live, &opt, err);
    if (r != PB_OK) {
        live_destroy(live);
        return r;
    }

    /* the facts the common layer reports */
    const char **subdiv_names = pb_calloc_array(scene->subdiv_count + 1, sizeof(char *));
    size_t *quad_counts = pb_calloc_array(scene->subdiv_count + 1, sizeof(size_t));
    const char **var_names = pb_calloc_array(scene->variable_count + 1, sizeof(char *));
    uint32_t *channels = pb_calloc_array(scene->variable_count + 1, sizeof(uint32_t));
    if (!subdiv_names || !quad_counts || !var_names || !channels) {
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
        live_destroy(live);
    } else {
        for (size_t s = 0; s < scene->subdiv_count; s++) {
            subdiv_names[s] = scene->subdivs[s].name;
            quad_counts[s] = pb_subdiv_quad_count(scene->subdivs[s].subdiv);
        }
        for (size_t v = 0; v < scene->variable_count; v++) {
            var_names[v] = scene->variables[v].name;
            channels[v] = scene->variables[v].channels;
        }
        pb_shader_info info = {scene->subdiv_count,   subdiv_names, quad_counts,
                               scene->variable_count, var_names,    channels};
        r = pb_shader_create_backend(&live_backend, live, &info, out_shader, err);
    }
    free(subdiv_names);
    free(quad_counts);
    free(var_names);
    free(channels);
    return r;
}

const float *pb_shader_live_depth_map(const pb_shader *shader, size_t subdiv, size_t pose,
                                      size_t view, uint32_t *out_width, uint32_t *out_height)
{
    const pb_live *live = pb_shader_backend_impl(shader, &live_backend);
    if (!live || subdiv >= live->subdiv_count)
        return NULL;
    const pb_live_subdiv *ls = &live->subdivs[subdiv];
    for (size_t i = 0; i < ls->pair_count; i++) {
        const pb_live_pair *pair = &ls->pairs[i];
        if (pair->pose == pose && pair->view_index == view) {
            if (!pair->depth)
                return NULL;
            if (out_width)
                *out_width = pair->depth_width;
            if (out_height)
                *out_height = pair->depth_height;
            return pair->depth;
        }
    }
    return NULL;
}

void pb_shader_live_set_culling(const pb_shader *shader, int enabled)
{
    pb_live *live = (pb_live *)pb_shader_backend_impl(shader, &live_backend);
    if (live) {
        live->no_cull = !enabled;
        live->count_culls = 1;
    }
}

size_t pb_shader_live_culled_count(const pb_shader *shader)
{
    const pb_live *live = pb_shader_backend_impl(shader, &live_backend);
    return live ? atomic_load(&((pb_live *)live)->culled) : 0;
}

void pb_shader_live_set_lookup_hook(const pb_shader *shader, pb_live_lookup_fn fn, void *user)
{
    pb_live *live = (pb_live *)pb_shader_backend_impl(shader, &live_backend);
    if (live) {
        live->lookup_hook = fn;
        live->lookup_user = user;
    }
}
