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
 * The limit surface of a pose does not depend on the view, so the maps are
 * rendered in runs of maps that show the same poses, one run per worker of
 * the pool (core/parallel.h), each run tessellating every quad once for all
 * its maps (pb_raster_subdiv_views: the coarse grid that picks the rates,
 * and one fine grid per distinct rate).  Each map keeps its own rates and
 * gets exactly the depths it would alone, and is written by one job, so the
 * maps are the same for any thread count.
 * A caller's store of finished maps (pb_live_depth_store, a bake's
 * depth-map cache) is asked for each map first and given each map
 * rendered.
 */
#include "paint/live_internal.h"

#include "core/checked.h"
#include "core/parallel.h"
#include "raster/raster_grid.h"

#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>

/* The depth-map side limit is the scene's (the scene reader checks it from
 * the paint images' headers). */
#define PB_LIVE_MAX_DEPTH_SIDE PB_SCENE_MAX_DEPTH_SIDE
/* Texels a PCF box of the largest filter (31) touches along one axis. */
#define PB_LIVE_MAX_TAPS 33

/* Allocates and clears map->depth at the view's size times `supersample`. */
static pb_result prepare_map(pb_live_depth_map *map, uint32_t supersample, pb_raster_target *target,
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
    *target = (pb_raster_target){0};
    target->width = map->depth_width;
    target->height = map->depth_height;
    target->depth = map->depth;
    target->perspective = view->camera.projection == PB_PROJECTION_PERSPECTIVE;
    /* Closes T-junction slivers (about h^2 / (8 R) wide, h = 2 px, R the
     * curvature radius in pixels) for R down to ~5 px; silhouettes grow by a
     * tenth of a depth-map pixel, far below what the PCF box spreads. */
    target->dilate = 0.1;
    pb_raster_clear(target, NULL);
    return PB_OK;
}

/* Renders the maps maps[0..count) together: for every subdiv, the maps
 * that see the same pose of it share that pose's tessellation
 * (pb_raster_subdiv_views), and each map gets the depths it would get
 * alone. */
static pb_result render_group(const pb_scene *scene, pb_live_depth_map *const *maps, size_t count,
                              uint32_t supersample, pb_error *err)
{
    pb_raster_target *targets = pb_calloc_array(count, sizeof *targets);
    pb_raster_target *group = pb_calloc_array(count, sizeof *group);
    pb_camera *cameras = pb_calloc_array(count, sizeof *cameras);
    pb_result r = targets && group && cameras
                      ? PB_OK
                      : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    for (size_t k = 0; r == PB_OK && k < count; k++)
        r = prepare_map(maps[k], supersample, &targets[k], err);
    pb_raster_options options = {0};
    /* Two depth-map pixels per micropolygon edge: a flat triangle that size
     * strays from the curved surface by about h^2 / (8 radius), far below
     * any useful bias, and it is four times fewer triangles than one pixel. */
    options.mp_size = 2.0;
    options.max_rate = 512;
    for (size_t s = 0; r == PB_OK && s < scene->subdiv_count; s++)
        for (size_t k = 0; r == PB_OK && k < count; k++) {
            size_t pose = maps[k]->asset->pose_of_subdiv[s];
            int first = pose != SIZE_MAX;
            for (size_t e = 0; first && e < k; e++)
                first = maps[e]->asset->pose_of_subdiv[s] != pose;
            if (!first)
                continue;
            size_t n = 0; /* the maps showing this pose: copies of their targets */
            for (size_t e = k; e < count; e++)
                if (maps[e]->asset->pose_of_subdiv[s] == pose) {
                    cameras[n] = maps[e]->asset->view->camera;
                    group[n++] = targets[e];
                }
            r = pb_raster_subdiv_views(scene->subdivs[s].poses[pose].subdiv, n, cameras, group,
                                       &options, err);
        }
    free(targets);
    free(group);
    free(cameras);
    return r;
}

pb_result pb_live_render_depth(const pb_scene *scene, pb_live_depth_map *map, uint32_t supersample,
                               pb_error *err)
{
    return render_group(scene, &map, 1, supersample, err);
}

typedef struct depth_job {
    const pb_scene *scene;
    pb_live_depth_map **maps;
    size_t count, jobs;
    uint32_t supersample;
    const pb_live_options *options;
    atomic_size_t done;               /* maps finished, for the progress callback */
    const pb_live_depth_store *store; /* NULL: render every map */
} depth_job;

/* The hand-off to a store of finished maps (pb_live_depth_store): 1 when
 * the store had the map, which is then taken instead of rendered. */
static int take_stored(const depth_job *job, pb_live_depth_map *map)
{
    const pb_live_depth_store *store = job->store;
    const uint64_t w = (uint64_t)map->asset->view->width * job->supersample,
                   h = (uint64_t)map->asset->view->height * job->supersample;
    if (!store || !store->take || w > PB_LIVE_MAX_DEPTH_SIDE || h > PB_LIVE_MAX_DEPTH_SIDE)
        return 0;
    float *depth = pb_calloc_array((size_t)w * (size_t)h, sizeof(float));
    const size_t asset = (size_t)(map->asset - job->scene->asset_views);
    if (depth && store->take(store->user, asset, (uint32_t)w, (uint32_t)h, depth)) {
        map->depth = depth;
        map->depth_width = (uint32_t)w;
        map->depth_height = (uint32_t)h;
        return 1;
    }
    free(depth);
    return 0;
}

/* Job i: its run of maps, less those the store has, rendered together and
 * given to the store. */
static pb_result render_chunk(void *ctx, unsigned worker, size_t i, pb_error *err)
{
    (void)worker;
    depth_job *job = ctx;
    const size_t begin = job->count * i / job->jobs, end = job->count * (i + 1) / job->jobs;
    pb_live_depth_map **todo = pb_calloc_array(end - begin + 1, sizeof(pb_live_depth_map *));
    if (!todo)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    size_t n = 0;
    for (size_t m = begin; m < end; m++)
        if (take_stored(job, job->maps[m]))
            atomic_fetch_add(&job->done, 1);
        else
            todo[n++] = job->maps[m];
    pb_result r = n ? render_group(job->scene, todo, n, job->supersample, err) : PB_OK;
    for (size_t m = 0; r == PB_OK && job->store && job->store->give && m < n; m++) {
        const size_t asset = (size_t)(todo[m]->asset - job->scene->asset_views);
        job->store->give(job->store->user, asset, todo[m]->depth_width, todo[m]->depth_height,
                         todo[m]->depth);
    }
    atomic_fetch_add(&job->done, n);
    free(todo);
    return r;
}
/* Orders maps by the poses they show (subdiv by subdiv), so that a run of
 * maps sharing tessellations is contiguous. */
static int same_or_before(const pb_live_depth_map *a, const pb_live_depth_map *b, size_t subdivs)
{
    for (size_t s = 0; s < subdivs; s++)
        if (a->asset->pose_of_subdiv[s] != b->asset->pose_of_subdiv[s])
            return a->asset->pose_of_subdiv[s] < b->asset->pose_of_subdiv[s];
    return 1;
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
    for (size_t a = 0; a < live->depth_map_count; a++) {
        if (!live->depth_maps[a].paints)
            continue;
        size_t at = count++; /* insertion sort: a stable order by pose */
        while (at > 0 && !same_or_before(maps[at - 1], &live->depth_maps[a], live->subdiv_count)) {
            maps[at] = maps[at - 1];
            at--;
        }
        maps[at] = &live->depth_maps[a];
    }

    /* One run of maps per thread: a map is written by one job, and its
     * depths do not depend on which maps share its job, so the maps are the
     * same for any thread count; more maps per job share more tessellation. */
    depth_job job = {live->scene, maps, count, 1, live->supersample, options, 0, live->depth_store};
    atomic_init(&job.done, 0);
    const unsigned thread_count = options->thread_count;
    job.jobs = thread_count > 1 ? thread_count : 1;
    if (job.jobs > count)
        job.jobs = count ? count : 1;
    pb_parallel pool = {0};
    pool.count = count ? job.jobs : 0;
    pool.thread_count = thread_count;
    pool.job = render_chunk;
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
