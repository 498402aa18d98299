/* The preview renderer (paintbake/render.h): REYES in its plainest form.
 *
 * Per quad: choose the rate from the quad's projected size
 * (pb_raster_face_rate, which also culls quads off screen or behind the
 * eye), dice the geometry's grid vertices, project them, shade the same
 * vertices through the pb_shader (which finds the paint from its own
 * reference poses, the Pref of a renderer), light them, and rasterise the
 * grid with the colour as an interpolated attribute.  Shading vertices, not
 * centres, gives every micropolygon corner a value to interpolate, so
 * neighbouring micropolygons of a grid join without seams.
 *
 * The worker pool (core/parallel.h) hands quads out in increasing ptex
 * order, so each thread meets its quads in increasing ptex order.  Each has its own depth, owner
 * (ptex id) and colour buffers; a pixel is written only by a strictly nearer depth, so within a
 * thread the first quad to reach the nearest depth keeps the pixel.  Merging the threads' buffers
 * by (depth, ptex id) therefore gives exactly what a single thread drawing every quad in ptex order
 * gives, whatever the split: the image is identical for any thread count.
 *
 * A failing quad stops the render; quads before it in ptex order are still
 * completed by the other threads (the pool's rule), so the error reported
 * is that of the first failing quad, again whatever the thread count.
 */
#define _POSIX_C_SOURCE 200809L
#include "paintbake/render.h"

#include "core/struct_size.h"
#include "core/checked.h"
#include "core/names.h"
#include "core/parallel.h"
#include "paintbake/bake.h"
#include "paintbake/raster.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

typedef struct render_job {
    const pb_subdiv *geometry;
    const pb_shader *shader;
    size_t subdiv, variable;
    pb_render_options o; /* defaults resolved */
    uint32_t channels;
    size_t quad_count;
} render_job;

typedef struct render_thread {
    render_job *job;
    pb_raster_target target;
    uint32_t *ids;
    pb_dice_workspace *dice_ws;
    pb_shader_workspace *shade_ws;
    double *geom; /* P then N, 3 doubles per point each */
    double *xyd;
    float *shaded, *rgb;
    size_t capacity; /* points the scratch arrays hold */
    pb_render_stats stats;
} render_thread;

static pb_result grow_scratch(render_thread *t, size_t points, pb_error *err)
{
    if (points <= t->capacity)
        return PB_OK;
    free(t->geom);
    free(t->xyd);
    free(t->shaded);
    free(t->rgb);
    t->geom = pb_calloc_array(points, 6 * sizeof(double));
    t->xyd = pb_calloc_array(points, 3 * sizeof(double));
    t->shaded = pb_calloc_array(points, (t->job->channels + 1) * sizeof(float));
    t->rgb = pb_calloc_array(points, 3 * sizeof(float));
    t->capacity = points;
    if (!t->geom || !t->xyd || !t->shaded || !t->rgb) {
        t->capacity = 0;
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "render: out of memory (grid)");
    }
    return PB_OK;
}

static int all_backfacing(const pb_camera *camera, size_t count, const pb_grid *grid)
{
    for (size_t k = 0; k < count; k++) {
        double dir[3];
        pb_camera_direction_to_eye(camera, grid->P + 3 * k, dir);
        const double *n = grid->N + 3 * k;
        if (n[0] * dir[0] + n[1] * dir[1] + n[2] * dir[2] > 0.0)
            return 0;
    }
    return 1;
}

/* Shaded channels -> lit linear RGB per vertex. */
static void light_grid(const render_job *job, size_t count, const pb_grid *grid, const float *in,
                       float *rgb)
{
    const uint32_t stride = job->channels + 1;
    const int lit = job->o.lighting == PB_RENDER_LIT;
    const double ambient = job->o.ambient;
    for (size_t k = 0; k < count; k++) {
        const float *v = in + k * stride;
        float c0 = v[0], c1 = job->channels >= 3 ? v[1] : v[0],
              c2 = job->channels >= 3 ? v[2] : v[0];
        if (job->o.show_coverage && !(v[job->channels] > PB_BAKE_PAINTED_COVERAGE)) {
            c0 = c2 = 1.0f; /* unpainted: magenta */
            c1 = 0.0f;
        }
        float scale = 1.0f;
        if (lit) {
            double dir[3];
            pb_camera_direction_to_eye(&job->o.camera, grid->P + 3 * k, dir);
            const double *n = grid->N + 3 * k;
            double c = fabs(n[0] * dir[0] + n[1] * dir[1] + n[2] * dir[2]);
            /* a NaN normal (a degenerate point) is lit fully rather than poisoning the pixel */
            scale = (float)(ambient + (1.0 - ambient) * (c <= 1.0 ? c : 1.0));
        }
        rgb[3 * k] = c0 * scale;
        rgb[3 * k + 1] = c1 * scale;
        rgb[3 * k + 2] = c2 * scale;
    }
}

static pb_result draw_quad(render_thread *t, uint32_t ptex, pb_error *err)
{
    render_job *job = t->job;
    const pb_render_options *o = &job->o;
    pb_render_stats *st = &t->stats;
    if (!pb_subdiv_ptex_has_surface(job->geometry, ptex)) {
        st->quads_holes++;
        return PB_OK;
    }
    double t0 = now_seconds();
    uint32_t rate = 0;
    pb_result r = pb_raster_face_rate(job->geometry, ptex, &o->camera, o->width, o->height,
                                      o->mp_size, o->max_rate, t->dice_ws, &rate, err);
    if (r != PB_OK)
        return r;
    if (rate == 0) {
        st->quads_culled++;
        st->dice_seconds += now_seconds() - t0;
        return PB_OK;
    }
    size_t count = pb_grid_point_count(rate, PB_SAMPLE_VERTICES);
    if ((r = grow_scratch(t, count, err)) != PB_OK)
        return r;
    pb_grid grid = {t->geom, NULL, NULL, t->geom + 3 * count};
    if (o->lighting == PB_RENDER_UNLIT && !o->cull_backfaces)
        grid.N = NULL; /* nothing needs it */
    if ((r = pb_subdiv_dice(job->geometry, ptex, rate, PB_SAMPLE_VERTICES, t->dice_ws, &grid,
                            err)) != PB_OK)
        return r;
    if (o->cull_backfaces && all_backfacing(&o->camera, count, &grid)) {
        st->quads_backfacing++;
        st->dice_seconds += now_seconds() - t0;
        return PB_OK;
    }
    for (size_t k = 0; k < count; k++) {
        double *v = t->xyd + 3 * k;
        if (!pb_camera_project(&o->camera, o->width, o->height, grid.P + 3 * k, &v[0], &v[1],
                               &v[2]))
            v[2] = -1.0; /* the rasteriser drops triangles with such a vertex */
    }
    double t1 = now_seconds();
    r = pb_shader_shade_grid(job->shader, job->subdiv, ptex, rate, PB_SAMPLE_VERTICES,
                             job->variable, t->shade_ws, t->shaded, err);
    double t2 = now_seconds();
    if (r != PB_OK)
        return r;
    light_grid(job, count, &grid, t->shaded, t->rgb);
    pb_raster_grid_ids(&t->target, rate, t->xyd, t->rgb, t->ids, ptex);
    double t3 = now_seconds();
    st->dice_seconds += t1 - t0;
    st->shade_seconds += t2 - t1;
    st->raster_seconds += t3 - t2;
    st->quads_drawn++;
    st->points_shaded += count;
    if (st->min_rate == 0 || rate < st->min_rate)
        st->min_rate = rate;
    if (rate > st->max_rate_used)
        st->max_rate_used = rate;
    if ((rate & (rate - 1)) == 0)
        st->power_of_two_grids++;
    return PB_OK;
}

/* A job of the pool: quad `q` on worker `worker`'s buffers. */
static pb_result render_quad(void *ctx, unsigned worker, size_t q, pb_error *err)
{
    render_thread *t = (render_thread *)ctx + worker;
    pb_result r = draw_quad(t, (uint32_t)q, err);
    if (r == PB_OK)
        return PB_OK;
    char inner[sizeof err->where];
    memcpy(inner, err->where, sizeof inner);
    if (inner[0])
        pb_error_set_where(err, "ptex face %zu: %s", q, inner);
    else
        pb_error_set_where(err, "ptex face %zu", q);
    return r;
}

static pb_result check_options(const pb_subdiv *geometry, const pb_shader *shader, size_t subdiv,
                               size_t variable, const pb_render_options *in, pb_render_options *o,
                               pb_error *err)
{
    if (!geometry || !shader || !in)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "render: NULL argument");
    *o = *in;
    const char *owner = strcmp(pb_shader_backend_name(shader), "baked") == 0 ? "bake" : "scene";
    if (subdiv >= pb_shader_subdiv_count(shader))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "render: subdiv %zu out of range (the %s has %zu)", subdiv, owner,
                            pb_shader_subdiv_count(shader));
    if (variable >= pb_shader_variable_count(shader))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "render: variable %zu out of range (the %s has %zu)", variable, owner,
                            pb_shader_variable_count(shader));
    size_t quads = pb_subdiv_quad_count(geometry), want = pb_shader_quad_count(shader, subdiv);
    if (quads != want)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "render: the geometry has %zu %s, subdiv '%s' of the shader %zu", quads,
                            pb_plural(quads, "quad", "quads"),
                            pb_shader_subdiv_name(shader, subdiv), want);
    if (o->width == 0 || o->height == 0)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "render: image size %ux%u (width and height must be >= 1)",
                            (unsigned)o->width, (unsigned)o->height);
    if (o->width > PB_RENDER_MAX_SIZE || o->height > PB_RENDER_MAX_SIZE ||
        (size_t)o->width * o->height > PB_RENDER_MAX_PIXELS)
        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0,
                            "render: image size %ux%u is over the limit (sides <= %u, "
                            "at most %zu pixels)",
                            (unsigned)o->width, (unsigned)o->height, PB_RENDER_MAX_SIZE,
                            PB_RENDER_MAX_PIXELS);
    if (!(o->mp_size >= 0.0) || !isfinite(o->mp_size))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "render: mp_size must be a finite number >= 0");
    if (o->mp_size == 0.0)
        o->mp_size = 1.0;
    if (o->max_rate > PB_MAX_DICE_RATE)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "render: max_rate %u is over %u",
                            (unsigned)o->max_rate, (unsigned)PB_MAX_DICE_RATE);
    if (o->max_rate == 0)
        o->max_rate = 256;
    if (o->lighting != PB_RENDER_LIT && o->lighting != PB_RENDER_UNLIT)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "render: unknown lighting");
    if (o->ambient == PB_RENDER_AMBIENT_NONE)
        o->ambient = 0.0;
    else if (!(o->ambient >= 0.0 && o->ambient <= 1.0))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "render: ambient must be in [0, 1]");
    else if (o->ambient == 0.0)
        o->ambient = 0.2;
    const pb_camera *c = &o->camera;
    int cam_ok = c->world_to_camera[15] == 1.0 && c->camera_to_world[15] == 1.0;
    if (c->projection == PB_PROJECTION_PERSPECTIVE)
        cam_ok = cam_ok && c->fov_y_deg > 0.0 && c->fov_y_deg < 180.0;
    else if (c->projection == PB_PROJECTION_ORTHOGRAPHIC)
        cam_ok = cam_ok && c->ortho_height > 0.0 && isfinite(c->ortho_height);
    else
        cam_ok = 0;
    if (!cam_ok)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "render: the camera is not set (build it with pb_camera_look_at)");
    if (o->thread_count == 0)
        o->thread_count = 1;
    return PB_OK;
}

static void free_thread(render_thread *t)
{
    free(t->geom);
    free(t->xyd);
    free(t->shaded);
    free(t->rgb);
    free(t->target.depth);
    free(t->target.attrs);
    free(t->ids);
    pb_dice_workspace_destroy(t->dice_ws);
    pb_shader_workspace_destroy(t->shade_ws);
}

static pb_result init_thread(render_thread *t, render_job *job, pb_error *err)
{
    size_t pixels = (size_t)job->o.width * job->o.height;
    t->job = job;
    t->target.width = job->o.width;
    t->target.height = job->o.height;
    t->target.depth = pb_calloc_array(pixels, sizeof(float));
    t->target.attrs = pb_calloc_array(pixels, 3 * sizeof(float));
    t->target.attr_count = 3;
    t->target.perspective = job->o.camera.projection == PB_PROJECTION_PERSPECTIVE;
    t->ids = pb_calloc_array(pixels, sizeof(uint32_t));
    if (!t->target.depth || !t->target.attrs || !t->ids)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0,
                            "render: out of memory (%zu-pixel buffers)", pixels);
    pb_raster_clear(&t->target, job->o.background);
    pb_result r = pb_dice_workspace_create(&t->dice_ws, err);
    if (r == PB_OK)
        r = pb_shader_workspace_create(job->shader, &t->shade_ws, err);
    return r;
}

/* Folds the other threads' buffers into thread 0's by (depth, ptex id). */
static void merge_buffers(render_thread *threads, unsigned count)
{
    pb_raster_target *dst = &threads[0].target;
    size_t pixels = (size_t)dst->width * dst->height;
    for (unsigned i = 1; i < count; i++) {
        const render_thread *src = &threads[i];
        for (size_t p = 0; p < pixels; p++) {
            float d = src->target.depth[p];
            if (d < dst->depth[p] ||
                (d == dst->depth[p] && d < INFINITY && src->ids[p] < threads[0].ids[p])) {
                dst->depth[p] = d;
                threads[0].ids[p] = src->ids[p];
                memcpy(dst->attrs + 3 * p, src->target.attrs + 3 * p, 3 * sizeof(float));
            }
        }
    }
}

static void add_stats(pb_render_stats *sum, const pb_render_stats *s)
{
    sum->dice_seconds += s->dice_seconds;
    sum->shade_seconds += s->shade_seconds;
    sum->raster_seconds += s->raster_seconds;
    sum->quads_drawn += s->quads_drawn;
    sum->quads_culled += s->quads_culled;
    sum->quads_backfacing += s->quads_backfacing;
    sum->quads_holes += s->quads_holes;
    sum->points_shaded += s->points_shaded;
    sum->power_of_two_grids += s->power_of_two_grids;
    if (s->min_rate && (sum->min_rate == 0 || s->min_rate < sum->min_rate))
        sum->min_rate = s->min_rate;
    if (s->max_rate_used > sum->max_rate_used)
        sum->max_rate_used = s->max_rate_used;
}

pb_result pb_render_run(const pb_subdiv *geometry, const pb_shader *shader, size_t subdiv,
                        size_t variable, const pb_render_options *options, pb_image **out_image,
                        pb_render_stats *stats, pb_error *err)
{
    double start = now_seconds();
    if (!out_image)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "render: NULL out_image");
    *out_image = NULL;
    if (PB_CHECK_OPTIONS(options, pb_render_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    render_job job;
    memset(&job, 0, sizeof job);
    pb_result r = check_options(geometry, shader, subdiv, variable, options, &job.o, err);
    if (r != PB_OK)
        return r;
    job.geometry = geometry;
    job.shader = shader;
    job.subdiv = subdiv;
    job.variable = variable;
    job.channels = pb_shader_variable_channels(shader, variable);
    job.quad_count = pb_subdiv_quad_count(geometry);

    unsigned n = pb_parallel_worker_count(job.quad_count, job.o.thread_count);
    render_thread *threads = pb_calloc_array(n, sizeof *threads);
    pb_image *image = NULL;
    if (!threads)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "render: out of memory (threads)");
    for (unsigned i = 0; i < n && r == PB_OK; i++)
        r = init_thread(&threads[i], &job, err);
    if (r == PB_OK)
        r = pb_image_create(job.o.width, job.o.height, 4, &image, err);
    if (r != PB_OK)
        goto done;

    pb_parallel pool = {0};
    pool.count = job.quad_count;
    pool.thread_count = n;
    pool.job = render_quad;
    pool.ctx = threads;
    pool.name = "render";
    unsigned started = 0;
    r = pb_parallel_run(&pool, &started, err);
    if (r != PB_OK)
        goto done;

    double merge_start = now_seconds();
    merge_buffers(threads, started);
    pb_render_stats sum;
    memset(&sum, 0, sizeof sum);
    for (unsigned i = 0; i < started; i++)
        add_stats(&sum, &threads[i].stats);
    const pb_raster_target *t0 = &threads[0].target;
    size_t pixels = (size_t)job.o.width * job.o.height;
    for (size_t p = 0; p < pixels; p++) {
        float *px = image->pixels + 4 * p;
        memcpy(px, t0->attrs + 3 * p, 3 * sizeof(float));
        px[3] = t0->depth[p] < INFINITY ? 1.0f : 0.0f;
        sum.pixels_covered += t0->depth[p] < INFINITY;
    }
    sum.raster_seconds += now_seconds() - merge_start;
    sum.threads_used = started;
    sum.wall_seconds = now_seconds() - start;
    if (stats)
        *stats = sum;
    *out_image = image;
    image = NULL;

done:
    if (threads)
        for (unsigned i = 0; i < n; i++)
            free_thread(&threads[i]);
    free(threads);
    pb_image_destroy(image);
    return r;
}
