/* Which views of the asset see any quad that receives paint
 * (pb_live_views_seen, paint.h): the check behind the "view sees no quad of
 * any subdiv" warning of `paintbake views`, `eval` and `bake`.
 *
 * It asks the per-quad culling probe of live paint (live_cull.c) about each
 * quad as a whole, so a view is called blind exactly when live paint would
 * cull it from every quad: one test, not a second one that could disagree.
 * Each quad is diced once per pose at REACH_RATE (its vertices, corners
 * included) and its bound tested against every view of that pose; a pose
 * stops as soon as all its views have seen something, so a scene whose
 * views all work costs a few quads per view.  The bound of the diced
 * points is widened by REACH_MARGIN of its radius because the limit surface
 * between them bulges a little past their sphere: a view at the edge of
 * seeing something is then counted as seeing it (the answer is only ever
 * wrong towards "seen", never a false warning).
 */
#include "paint/live_internal.h"

#include "core/checked.h"

#include <math.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>

#define REACH_RATE 4u
#define REACH_MARGIN 0.25

#define PB_PI 3.14159265358979323846

/* Whether view `a` of the asset paints pose `p` of subdiv `s`: a version-1
 * subdiv's pose may lack a view its neighbours' have. */
static int paints_pose(const pb_scene_asset_view *av, size_t s, size_t p)
{
    return av->pose_of_subdiv[s] == p && av->view_of_subdiv[s] != SIZE_MAX;
}

/* Tests every quad of pose `p` of subdiv `s` against the pose's views not
 * yet seen; stops when none is left. */
static pb_result probe_pose(const pb_scene *scene, size_t s, size_t p, double (*planes)[4][4],
                            double cos_end, pb_dice_workspace *ws, double *P, double *N,
                            uint8_t *seen, pb_error *err)
{
    const pb_scene_pose *pose = &scene->subdivs[s].poses[p];
    const size_t points = pb_grid_point_count(REACH_RATE, PB_SAMPLE_VERTICES);
    size_t left = 0;
    for (size_t a = 0; a < scene->asset_view_count; a++)
        left += !seen[a] && paints_pose(&scene->asset_views[a], s, p);
    const uint32_t quads = (uint32_t)pb_subdiv_quad_count(pose->subdiv);
    for (uint32_t q = 0; q < quads && left > 0; q++) {
        if (!pb_subdiv_ptex_has_surface(pose->subdiv, q))
            continue;
        pb_grid grid = {P, NULL, NULL, N};
        pb_result r =
            pb_subdiv_dice(pose->subdiv, q, REACH_RATE, PB_SAMPLE_VERTICES, ws, &grid, err);
        if (r != PB_OK)
            return r;
        pb_live_bound bound;
        pb_live_bound_points(P, N, points, NULL, 0, &bound);
        bound.radius *= 1.0 + REACH_MARGIN;
        for (size_t a = 0; a < scene->asset_view_count; a++) {
            const pb_scene_asset_view *av = &scene->asset_views[a];
            if (seen[a] || !paints_pose(av, s, p))
                continue;
            if (!pb_live_view_culled(av->view, (const double(*)[4])planes[a], cos_end, &bound)) {
                seen[a] = 1;
                left--;
            }
        }
    }
    return PB_OK;
}

pb_result pb_live_views_seen(const pb_scene *scene, uint8_t *out_seen, pb_error *err)
{
    if (!scene || !out_seen)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "NULL argument");
    const size_t count = scene->asset_view_count;
    memset(out_seen, 0, count);
    const size_t points = pb_grid_point_count(REACH_RATE, PB_SAMPLE_VERTICES);
    double(*planes)[4][4] = pb_calloc_array(count ? count : 1, sizeof *planes);
    double *P = pb_calloc_array(points * 3, sizeof *P);
    double *N = pb_calloc_array(points * 3, sizeof *N);
    pb_dice_workspace *ws = NULL;
    pb_result r = PB_OK;
    if (!planes || !P || !N)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    if (r == PB_OK)
        r = pb_dice_workspace_create(&ws, err);
    for (size_t a = 0; r == PB_OK && a < count; a++)
        pb_live_view_edge_planes(scene->asset_views[a].view, planes[a]);
    const double cos_end = cos(scene->options.feather_end_deg * (PB_PI / 180.0));
    for (size_t s = 0; r == PB_OK && s < scene->subdiv_count; s++) {
        const pb_scene_subdiv *sd = &scene->subdivs[s];
        for (size_t p = 0; r == PB_OK && p < sd->pose_count && !sd->occluder_only; p++)
            r = probe_pose(scene, s, p, planes, cos_end, ws, P, N, out_seen, err);
    }
    pb_dice_workspace_destroy(ws);
    free(planes);
    free(P);
    free(N);
    return r;
}
