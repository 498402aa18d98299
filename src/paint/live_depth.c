/* Occlusion for live paint: a depth map per view of the asset, rendered by
 * the micropolygon rasteriser from the limit surface of every subdiv in the
 * pose, and a percentage-closer visibility test against it.  One map for all
 * subdivs is what makes the teeth behind the lips receive none of the lips'
 * paint; the pairs of every subdiv in the view share it, so the maps cost
 * one rasterisation of the asset per view whatever the subdiv count.
 *
 * Why a receiver plane: with a plain PCF test, the taps around a point on a
 * tilted surface see the surface itself nearer or farther than the point's
 * own depth, and a tilted surface would shadow itself by half the kernel at
 * any bias small enough to keep real occluders.  So each tap compares the
 * depth map with the depth of the point's tangent plane at that tap (its
 * screen-space depth gradient comes from the projected dP/du, dP/dv), and
 * the bias only has to cover the tessellation of the depth map, i.e. how far
 * a micropolygon's flat triangles stray from the curved limit surface.
 *
 * Maps are rendered one pair per job of the worker pool (core/parallel.h);
 * each map is written by one job, so the maps are the same for any thread
 * count, and a failure reports the first failing pair whatever the count.
 * A caller's store of finished maps (pb_live_depth_store, a bake's
 * depth-map cache) is asked for each map first and given each map
 * rendered.
 */
#include "paint/live_internal.h"

#include "core/checked.h"
#include "core/parallel.h"
#include "paintbake/raster.h"

#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>

/* The depth-map side limit is the scene's (the scene reader checks it from
 * the paint images' headers). */
#define PB_LIVE_MAX_DEPTH_SIDE PB_SCENE_MAX_DEPTH_SIDE
/* Texels a PCF box of the largest filter (31) touches along one axis. */
#define PB_LIVE_MAX_TAPS 33

pb_result pb_live_render_depth(const pb_scene *scene, pb_live_depth_map *map, uint32_t supersample,
                               pb_error *err)
{
    const pb_scene_view *view = map->asset->view;
    uint64_t w = (uint64_t)view->width * supersample, h = (uint64_t)view->height * supersample;
    if (w > PB_LIVE_MAX_DEPTH_SIDE || h > PB_LIVE_MAX_DEPTH_SIDE)
        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0,
                            "view '%s': a %llux%llu depth map is over the %u-pixel limit",
                            view->name, (unsigned long long)w, (unsigned long long)h,
                            PB_LIVE_MAX_DEPTH_SIDE);
    map->depth = pb_calloc_array((size_t)w * (size_t)h, sizeof(float));
    if (!map->depth)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory for a depth map");
    map->depth_width = (uint32_t)w;
    map->depth_height = (uint32_t)h;
    pb_raster_target target = {0};
    target.width = map->depth_width;
    target.height = map->depth_height;
    target.depth = map->depth;
    target.perspective = view->camera.projection == PB_PROJECTION_PERSPECTIVE;
    /* Closes T-junction slivers (about h^2 / (8 R) wide, h = 2 px, R the
     * curvature radius in pixels) for R down to ~5 px; silhouettes grow by a
     * tenth of a depth-map pixel, far below what the PCF box spreads. */
    target.dilate = 0.1;
    pb_raster_clear(&target, NULL);
    pb_raster_options options = {0};
    /* Two depth-map pixels per micropolygon edge: a flat triangle that size
     * strays from the curved surface by about h^2 / (8 radius), far below
     * any useful bias, and it is four times fewer triangles than one pixel. */
    options.mp_size = 2.0;
    options.max_rate = 512;
    for (size_t s = 0; s < scene->subdiv_count; s++) {
        size_t pose = map->asset->pose_of_subdiv[s];
        if (pose == SIZE_MAX)
            continue;
        pb_result r = pb_raster_subdiv(scene->subdivs[s].poses[pose].subdiv, &view->camera, &target,
                                       &options, err);
        if (r != PB_OK)
            return r;
    }
    return PB_OK;
}

typedef struct depth_job {
    const pb_scene *scene;
    pb_live_depth_map **maps;
    size_t count;
    uint32_t supersample;
    const pb_live_options *options;
    atomic_size_t done;               /* maps finished, for the progress callback */
    const pb_live_depth_store *store; /* NULL: render every map */
} depth_job;

/* The hand-off to a store of finished maps (pb_live_depth_store): a map it
 * has is taken instead of rendered, a rendered map is given to it. */
static pb_result render_map(void *ctx, unsigned worker, size_t i, pb_error *err)
{
    (void)worker;
    depth_job *job = ctx;
    pb_live_depth_map *map = job->maps[i];
    const pb_live_depth_store *store = job->store;
    const size_t asset = (size_t)(map->asset - job->scene->asset_views);
    const uint64_t w = (uint64_t)map->asset->view->width * job->supersample,
                   h = (uint64_t)map->asset->view->height * job->supersample;
    if (store && store->take && w <= PB_LIVE_MAX_DEPTH_SIDE && h <= PB_LIVE_MAX_DEPTH_SIDE) {
        float *depth = pb_calloc_array((size_t)w * (size_t)h, sizeof(float));
        if (depth && store->take(store->user, asset, (uint32_t)w, (uint32_t)h, depth)) {
            map->depth = depth;
            map->depth_width = (uint32_t)w;
            map->depth_height = (uint32_t)h;
            atomic_fetch_add(&job->done, 1);
            return PB_OK;
        }
        free(depth);
    }
    pb_result r = pb_live_render_depth(job->scene, map, job->supersample, err);
    if (r == PB_OK && store && store->give)
        store->give(store->user, asset, map->depth_width, map->depth_height, map->depth);
    atomic_fetch_add(&job->done, 1);
    return r;
}

/* The pool's monitor, on the calling thread: the caller's callback. */
static pb_result report_maps(void *ctx, pb_error *err)
{
    depth_job *job = ctx;
    return job->options->progress(job->options->progress_user, atomic_load(&job->done), job->count,
                                  err);
}

pb_result pb_live_render_depth_maps(pb_live *live, const pb_live_options *options, pb_error *err)
{
    pb_live_depth_map **maps = pb_calloc_array(live->depth_map_count ? live->depth_map_count : 1,
                                               sizeof(pb_live_depth_map *));
    if (!maps)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    for (size_t s = 0; s < live->subdiv_count; s++)
        for (size_t p = 0; p < live->subdivs[s].pair_count; p++)
            if (live->subdivs[s].pairs[p].paints)
                live->depth_maps[live->subdivs[s].pairs[p].asset].paints = 1;
    size_t count = 0;
    for (size_t a = 0; a < live->depth_map_count; a++)
        if (live->depth_maps[a].paints)
            maps[count++] = &live->depth_maps[a];

    depth_job job = {live->scene, maps, count, live->supersample, options, 0, live->depth_store};
    atomic_init(&job.done, 0);
    pb_parallel pool = {0};
    pool.count = count;
    pool.thread_count = options->thread_count;
    pool.job = render_map;
    pool.ctx = &job;
    pool.name = "depth maps";
    if (options->progress) {
        pool.monitor = report_maps;
        pool.monitor_ctx = &job;
        pool.period = options->progress_period > 0.0 ? options->progress_period : 0.1;
    }
    pb_result r = pb_parallel_run(&pool, NULL, err);
    if (r == PB_OK && options->progress)
        r = options->progress(options->progress_user, count, count, err);
    free(maps);
    for (size_t s = 0; r == PB_OK && s < live->subdiv_count; s++)
        for (size_t p = 0; p < live->subdivs[s].pair_count; p++) {
            pb_live_pair *pair = &live->subdivs[s].pairs[p];
            const pb_live_depth_map *map = &live->depth_maps[pair->asset];
            pair->depth = map->depth;
            pair->depth_width = map->depth_width;
            pair->depth_height = map->depth_height;
        }
    return r;
}

/* The overlap of texel [i, i+1) with the box [lo, hi), for the few texels
 * i0..i1 the box touches, and the texel indices clamped to the map. */
static int box_weights(double lo, double hi, long size, long *index, double *weight, double *offset,
                       double centre)
{
    long i0 = (long)floor(lo), i1 = (long)floor(hi);
    int n = 0;
    for (long i = i0; i <= i1 && n < PB_LIVE_MAX_TAPS; i++) {
        double a = (double)i > lo ? (double)i : lo, b = (double)i + 1.0 < hi ? (double)i + 1.0 : hi;
        if (b <= a)
            continue;
        weight[n] = b - a;
        offset[n] = (double)i + 0.5 - centre;
        index[n] = i < 0 ? 0 : (i >= size ? size - 1 : i);
        n++;
    }
    return n;
}

double pb_live_visibility(const pb_live_pair *pair, uint32_t supersample, double x, double y,
                          double depth, double gx, double gy, double bias, uint32_t filter)
{
    double s = (double)supersample;
    double xs = x * s, ys = y * s;
    double half = 0.5 * (double)filter;
    long ix[PB_LIVE_MAX_TAPS], iy[PB_LIVE_MAX_TAPS];
    double wx[PB_LIVE_MAX_TAPS], wy[PB_LIVE_MAX_TAPS], ox[PB_LIVE_MAX_TAPS], oy[PB_LIVE_MAX_TAPS];
    int nx = box_weights(xs - half, xs + half, (long)pair->depth_width, ix, wx, ox, xs);
    int ny = box_weights(ys - half, ys + half, (long)pair->depth_height, iy, wy, oy, ys);
    /* depth change per depth-map pixel */
    gx /= s;
    gy /= s;
    const float *map = pair->depth;
    const size_t w = pair->depth_width;
    double visible = 0.0;
    for (int b = 0; b < ny; b++) {
        const float *row = map + (size_t)iy[b] * w;
        double base = depth + gy * oy[b];
        double sum = 0.0;
        for (int a = 0; a < nx; a++) {
            double receiver = base + gx * ox[a];
            if (receiver <= (double)row[ix[a]] + bias)
                sum += wx[a];
        }
        visible += sum * wy[b];
    }
    double v = visible / ((double)filter * (double)filter);
    return v > 1.0 ? 1.0 : v;
}
