/* One surface into many depth maps, tessellated once (raster_grid.h).
 *
 * The limit surface of a pose does not depend on the view, so its
 * tessellation can be shared; what does depend on the view is the rate
 * each quad is diced at (its projected size), and today's depths come from
 * exactly those rates.  So the sharing keeps every view's rate and shares
 * what is the same bits anyway:
 *   - the coarse 8 x 8 grid the rates are measured on (one dicing of the
 *     quad, not one per view);
 *   - the fine grid of a rate several views ask for (one dicing per
 *     distinct rate);
 *   - for a face that is not one regular B-spline patch, the adaptive
 *     refinement of its neighbourhood, which costs far more than its
 *     points: the points of every distinct rate are evaluated in one
 *     pb_subdiv_eval call (each point's value depends on its (u,v) only, so
 *     it is the same bits as in pb_subdiv_dice at its own rate).
 * The projection and the rasterisation stay per view, quad by quad in the
 * order pb_raster_subdiv draws them, so every target gets exactly its
 * pb_raster_subdiv depths.
 *
 * Memory: the buffers hold one quad's grids (the distinct rates of one
 * quad, batched under a cap), independent of the quad count.
 */
#include "raster/raster_grid.h"

#include "core/checked.h"

#include <stdlib.h>

/* Points evaluated by one pb_subdiv_eval call at most (24 MiB of P, 16 of
 * uv); a single rate's grid (at most 513^2 points) always fits. */
#define VIEWS_BATCH_POINTS ((size_t)1 << 20)

typedef struct views_buffers {
    pb_dice_workspace *dice;
    uint32_t *rates;    /* per target: the quad's rate, 0 = culled or off target */
    uint32_t *distinct; /* the distinct non-zero rates of the quad */
    double *P, *uv, *xyd;
    size_t capacity; /* points P, uv and xyd hold */
} views_buffers;

static int grow(views_buffers *b, size_t points)
{
    if (points <= b->capacity && b->P && b->uv && b->xyd)
        return 1;
    free(b->P);
    free(b->uv);
    free(b->xyd);
    b->P = pb_calloc_array(points, 3 * sizeof(double));
    b->uv = pb_calloc_array(points, 2 * sizeof(double));
    b->xyd = pb_calloc_array(points, 3 * sizeof(double));
    b->capacity = b->P && b->uv && b->xyd ? points : 0;
    return b->capacity != 0;
}

/* Projects one grid into every target that diced the quad at `rate` and
 * draws it there. */
static void draw_rate(views_buffers *b, size_t count, const pb_camera *cameras,
                      pb_raster_target *targets, uint32_t rate, const double *P)
{
    size_t points = pb_grid_point_count(rate, PB_SAMPLE_VERTICES);
    for (size_t k = 0; k < count; k++) {
        if (b->rates[k] != rate)
            continue;
        const pb_raster_target *t = &targets[k];
        for (size_t i = 0; i < points; i++) {
            double *v = b->xyd + 3 * i;
            if (!pb_camera_project(&cameras[k], t->width, t->height, P + 3 * i, &v[0], &v[1],
                                   &v[2]))
                v[2] = -1.0;
        }
        pb_raster_grid(&targets[k], rate, b->xyd, NULL);
    }
}

/* The fine grids of one quad at its distinct rates, drawn into the targets
 * that asked for each.  A regular face is diced rate by rate (cheap per
 * call); any other face has the points of as many rates as fit a batch
 * evaluated together, so its neighbourhood is refined once per batch. */
static pb_result draw_quad(const pb_subdiv *subdiv, uint32_t ptex, size_t count,
                           const pb_camera *cameras, pb_raster_target *targets, size_t distinct,
                           views_buffers *b, pb_error *err)
{
    const int regular = pb_subdiv_ptex_is_regular(subdiv, ptex);
    for (size_t first = 0; first < distinct;) {
        size_t last = first + 1,
               total = pb_grid_point_count(b->distinct[first], PB_SAMPLE_VERTICES);
        while (!regular && last < distinct &&
               total + pb_grid_point_count(b->distinct[last], PB_SAMPLE_VERTICES) <=
                   VIEWS_BATCH_POINTS)
            total += pb_grid_point_count(b->distinct[last++], PB_SAMPLE_VERTICES);
        if (!grow(b, total))
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "raster: out of memory");
        pb_grid grid = {b->P, NULL, NULL, NULL};
        pb_result r;
        if (regular) {
            r = pb_subdiv_dice(subdiv, ptex, b->distinct[first], PB_SAMPLE_VERTICES, b->dice, &grid,
                               err);
        } else {
            size_t at = 0;
            for (size_t d = first; d < last; d++) {
                size_t n = pb_grid_point_count(b->distinct[d], PB_SAMPLE_VERTICES);
                for (size_t i = 0; i < n; i++, at++)
                    pb_grid_point_uv(b->distinct[d], PB_SAMPLE_VERTICES, i, &b->uv[2 * at],
                                     &b->uv[2 * at + 1]);
            }
            r = pb_subdiv_eval(subdiv, ptex, total, b->uv, b->dice, &grid, err);
        }
        if (r != PB_OK)
            return r;
        size_t at = 0;
        for (size_t d = first; d < last; d++) {
            draw_rate(b, count, cameras, targets, b->distinct[d], b->P + 3 * at);
            at += pb_grid_point_count(b->distinct[d], PB_SAMPLE_VERTICES);
        }
        first = last;
    }
    return PB_OK;
}

/* The rate of the quad in every target (from one coarse grid) and the
 * distinct non-zero ones, in order of first appearance; returns how many. */
static pb_result quad_rates(const pb_subdiv *subdiv, uint32_t ptex, size_t count,
                            const pb_camera *cameras, pb_raster_target *targets,
                            const unsigned char *active, const pb_raster_options *opt,
                            views_buffers *b, size_t *out_distinct, pb_error *err)
{
    double coarse[PB_RASTER_COARSE_POINTS * 3];
    pb_grid grid = {coarse, NULL, NULL, NULL};
    *out_distinct = 0;
    pb_result r = pb_subdiv_dice(subdiv, ptex, PB_RASTER_COARSE_RATE, PB_SAMPLE_VERTICES, b->dice,
                                 &grid, err);
    if (r != PB_OK)
        return r;
    size_t distinct = 0;
    for (size_t k = 0; k < count; k++) {
        uint32_t rate =
            active[k] ? pb_raster_rate_of_coarse(coarse, &cameras[k], targets[k].width,
                                                 targets[k].height, opt->mp_size, opt->max_rate)
                      : 0;
        b->rates[k] = rate;
        size_t d = 0;
        while (rate && d < distinct && b->distinct[d] != rate)
            d++;
        if (rate && d == distinct)
            b->distinct[distinct++] = rate;
    }
    *out_distinct = distinct;
    return PB_OK;
}

pb_result pb_raster_subdiv_views(const pb_subdiv *subdiv, size_t count, const pb_camera *cameras,
                                 pb_raster_target *targets, const pb_raster_options *options,
                                 pb_error *err)
{
    pb_raster_options opt;
    if (pb_raster_options_resolve(options, &opt, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    for (size_t k = 0; k < count; k++)
        if (targets[k].attrs && targets[k].attr_count)
            return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                                "raster: several views at once draw depth only");
    views_buffers b = {0};
    unsigned char *active = pb_calloc_array(count ? count : 1, 1);
    b.rates = pb_calloc_array(count ? count : 1, sizeof *b.rates);
    b.distinct = pb_calloc_array(count ? count : 1, sizeof *b.distinct);
    pb_result r = PB_OK;
    if (!active || !b.rates || !b.distinct)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "raster: out of memory");
    else
        r = pb_dice_workspace_create(&b.dice, err);
    size_t live = 0;
    for (size_t k = 0; r == PB_OK && k < count; k++) {
        active[k] =
            !pb_raster_surface_off_target(subdiv, &cameras[k], targets[k].width, targets[k].height);
        live += active[k];
    }
    size_t quads = live ? pb_subdiv_quad_count(subdiv) : 0;
    for (size_t q = 0; q < quads && r == PB_OK; q++) {
        uint32_t ptex = (uint32_t)q;
        if (!pb_subdiv_ptex_has_surface(subdiv, ptex))
            continue;
        size_t distinct;
        r = quad_rates(subdiv, ptex, count, cameras, targets, active, &opt, &b, &distinct, err);
        if (r == PB_OK && distinct)
            r = draw_quad(subdiv, ptex, count, cameras, targets, distinct, &b, err);
    }
    pb_dice_workspace_destroy(b.dice);
    free(b.P);
    free(b.uv);
    free(b.xyd);
    free(b.rates);
    free(b.distinct);
    free(active);
    pb_raster_flush_counts();
    return r;
}
