/* The coverage report of a bake (coverage.h).
 *
 * Design.  The measure is taken from what the bake stores, not from the
 * shader, so a quad read back from an earlier bake (incremental, or a
 * merge of shards) counts exactly as when it was shaded: its finest level
 * is in the scratch either way, and the coverage values are rounded to the
 * stored data type before they are compared with 0.5.  That costs no pass
 * over the paint; only the quad's area is evaluated, on the base surface
 * (the subdiv's control mesh, not a pose).
 *
 * Area.  |dP/du x dP/dv| is taken at the cell centres of a grid of rate
 * AREA_MIN..AREA_MAX (the quad's own 2^K within those bounds) and held
 * constant over each cell; a texel's area is the integral of that over its
 * (u, v) box: the cell of the texel for centres, the cell around the
 * vertex, clipped to the quad, for vertices.  So the texel areas of a quad
 * sum to its area whatever K is, and a quad of K = 0 (one texel) is still
 * weighed by its area, not counted as one.  The per-quad records live in
 * slots of their quad, written by the one thread that stores it; the
 * totals are summed in ptex order, so they do not depend on the threads. */
#define _GNU_SOURCE
#include "bake/coverage.h"

#include "core/checked.h"
#include "texture/texture_texel.h"

#include <math.h>
#include <string.h>

enum { AREA_MIN = 16, AREA_MAX = 64 };

pb_result pb_bake_cover_init(bake_coverage *c, const bake_plan *plan, pb_error *err)
{
    memset(c, 0, sizeof *c);
    c->var_count = plan->var_count;
    c->sub_count = plan->sub_count;
    c->subs = pb_calloc_array(plan->sub_count ? plan->sub_count : 1, sizeof *c->subs);
    if (!c->subs)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory (coverage)");
    for (size_t s = 0; s < plan->sub_count; s++) {
        const size_t n = plan->subs[s].quad_count ? plan->subs[s].quad_count : 1;
        bake_coverage_subdiv *cs = &c->subs[s];
        cs->area = pb_calloc_array(n, sizeof *cs->area);
        cs->stored = pb_calloc_array(n, sizeof *cs->stored);
        cs->painted = pb_calloc_array(n, plan->var_count * sizeof *cs->painted);
        cs->reached = pb_calloc_array(n, plan->var_count * sizeof *cs->reached);
        if (!cs->area || !cs->stored || !cs->painted || !cs->reached)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory (coverage)");
    }
    return PB_OK;
}

void pb_bake_cover_free(bake_coverage *c)
{
    for (size_t s = 0; c->subs && s < c->sub_count; s++) {
        free(c->subs[s].area);
        free(c->subs[s].stored);
        free(c->subs[s].painted);
        free(c->subs[s].reached);
    }
    free(c->subs);
    memset(c, 0, sizeof *c);
}

/* A coverage value as the file stores it. */
static float stored_value(float value, pb_texture_data data)
{
    switch (data) {
    case PB_TEXTURE_HALF:
        return pb_half_to_float(pb_float_to_half(value));
    case PB_TEXTURE_UINT8:
        return pb_unorm8_to_float((uint8_t)pb_texture_quantize_uint(value, 255u));
    case PB_TEXTURE_UINT16:
        return pb_unorm16_to_float((uint16_t)pb_texture_quantize_uint(value, 65535u));
    case PB_TEXTURE_FLOAT:
        break;
    }
    return value;
}

/* The (u or v) extent of texel i of a block of side `side` at rate n. */
static void texel_span(uint32_t i, uint32_t n, int vertices, double *t0, double *t1)
{
    if (!vertices) {
        *t0 = (double)i / n;
        *t1 = (double)(i + 1) / n;
        return;
    }
    *t0 = i == 0 ? 0.0 : (i - 0.5) / n;
    *t1 = i == n ? 1.0 : (i + 0.5) / n;
}

/* The overlap of [t0, t1] with each cell x of a rate-`a` grid it meets:
 * first cell in *x0, lengths into w (at most a + 1 entries); the count. */
static uint32_t span_cells(double t0, double t1, uint32_t a, uint32_t *x0, double *w)
{
    uint32_t first = (uint32_t)floor(t0 * a), last = (uint32_t)ceil(t1 * a);
    if (first >= a)
        first = a - 1;
    if (last > a)
        last = a;
    if (last <= first)
        last = first + 1;
    for (uint32_t x = first; x < last; x++) {
        const double lo = fmax(t0, (double)x / a), hi = fmin(t1, (double)(x + 1) / a);
        w[x - first] = hi > lo ? hi - lo : 0.0;
    }
    *x0 = first;
    return last - first;
}

/* |dP/du x dP/dv| at the cell centres of the rate-`a` grid of the quad. */
static pb_result area_density(const pb_subdiv *subdiv, uint32_t ptex, uint32_t a,
                              pb_dice_workspace *ws, double *density, pb_error *err)
{
    const size_t count = (size_t)a * a;
    double *d = pb_calloc_array(count, 6 * sizeof(double));
    pb_result r = d ? PB_OK : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    if (r == PB_OK) {
        const pb_grid grid = {NULL, d, d + 3 * count, NULL};
        r = pb_subdiv_dice(subdiv, ptex, a, PB_SAMPLE_CENTERS, ws, &grid, err);
    }
    for (size_t k = 0; r == PB_OK && k < count; k++) {
        const double *du = d + 3 * k, *dv = d + 3 * (count + k);
        const double x = du[1] * dv[2] - du[2] * dv[1], y = du[2] * dv[0] - du[0] * dv[2],
                     z = du[0] * dv[1] - du[1] * dv[0];
        const double len = sqrt(x * x + y * y + z * z);
        density[k] = isfinite(len) ? len : 0.0;
    }
    free(d);
    return r;
}

/* Variable v's finest-level block of the quad being measured, and the
 * floats from one of its rows to the next (from a quad's scratch). */
typedef const float *(*cover_block_fn)(const void *ctx, size_t v, size_t *row_stride);

static pb_result cover_blocks(bake_coverage *c, const bake_plan *plan, size_t s, uint32_t ptex,
                              pb_dice_workspace *ws, cover_block_fn block_of, const void *ctx,
                              pb_error *err)
{
    const bake_subdiv *bs = &plan->subs[s];
    const uint32_t k = (uint32_t)bs->quads[ptex].k, n = 1u << k;
    const int vertices = plan->o.sample == PB_SAMPLE_VERTICES;
    const uint32_t side = pb_bake_block_size(k, plan->o.sample);
    const uint32_t a = n < AREA_MIN ? AREA_MIN : n > AREA_MAX ? AREA_MAX : n;
    double *density = pb_calloc_array((size_t)a * a, sizeof(double));
    double *texel_area = pb_calloc_array((size_t)side * side, sizeof(double));
    double *wy = pb_calloc_array(2 * ((size_t)a + 2), sizeof(double)), *wx = wy + a + 2;
    pb_result r = density && texel_area && wy
                      ? area_density(bs->sd->subdiv, ptex, a, ws, density, err)
                      : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    double quad_area = 0.0;
    for (uint32_t j = 0; r == PB_OK && j < side; j++) {
        double v0, v1, u0, u1;
        uint32_t y0, x0;
        texel_span(j, n, vertices, &v0, &v1);
        const uint32_t ny = span_cells(v0, v1, a, &y0, wy);
        for (uint32_t i = 0; i < side; i++) {
            texel_span(i, n, vertices, &u0, &u1);
            const uint32_t nx = span_cells(u0, u1, a, &x0, wx);
            double sum = 0.0;
            for (uint32_t y = 0; y < ny; y++)
                for (uint32_t x = 0; x < nx; x++)
                    sum += wy[y] * wx[x] * density[(size_t)(y0 + y) * a + x0 + x];
            texel_area[(size_t)j * side + i] = sum;
            quad_area += sum;
        }
    }
    bake_coverage_subdiv *cs = &c->subs[s];
    for (size_t v = 0; r == PB_OK && v < plan->var_count; v++) {
        const uint32_t channels = plan->scene->variables[v].channels;
        size_t row_stride = 0;
        const float *block = block_of(ctx, v, &row_stride);
        double painted = 0.0;
        uint8_t reached = 0;
        for (size_t j = 0; j < side; j++)
            for (size_t i = 0; i < side; i++)
                if (stored_value(block[j * row_stride + i * (channels + 1) + channels],
                                 plan->store_data) > PB_BAKE_PAINTED_COVERAGE) {
                    painted += texel_area[j * side + i];
                    reached = 1;
                }
        cs->painted[(size_t)ptex * plan->var_count + v] = painted;
        cs->reached[(size_t)ptex * plan->var_count + v] = reached;
    }
    if (r == PB_OK) {
        cs->area[ptex] = quad_area;
        cs->stored[ptex] = 1;
    }
    free(density);
    free(texel_area);
    free(wy);
    return r;
}

typedef struct scratch_blocks {
    const bake_plan *plan;
    const quad_scratch *qs;
    uint32_t k;
} scratch_blocks;

static const float *scratch_block(const void *ctx, size_t v, size_t *row_stride)
{
    const scratch_blocks *sb = ctx;
    const uint32_t side = pb_bake_block_size(sb->k, sb->plan->o.sample);
    *row_stride = (size_t)side * (sb->plan->scene->variables[v].channels + 1);
    return pb_bake_scratch_block(sb->qs, v, sb->k);
}

pb_result pb_bake_cover_quad(bake_coverage *c, const bake_plan *plan, size_t s, uint32_t ptex,
                             const quad_scratch *qs, pb_error *err)
{
    const scratch_blocks sb = {plan, qs, (uint32_t)plan->subs[s].quads[ptex].k};
    return cover_blocks(c, plan, s, ptex, qs->dice, scratch_block, &sb, err);
}

pb_result pb_bake_cover_totals(const bake_coverage *c, const bake_plan *plan, size_t s, size_t v,
                               bake_coverage_total *out, pb_error *err)
{
    memset(out, 0, sizeof *out);
    const bake_coverage_subdiv *cs = &c->subs[s];
    const size_t quads = plan->subs[s].quad_count, V = plan->var_count;
    out->quad_count = quads;
    out->quad_area = pb_calloc_array(quads ? quads : 1, sizeof *out->quad_area);
    out->quad_painted = pb_calloc_array(quads ? quads : 1, sizeof *out->quad_painted);
    if (!out->quad_area || !out->quad_painted)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory (coverage)");
    size_t unreached = 0;
    for (size_t q = 0; q < quads; q++) {
        const int stored = cs->stored[q], reached = stored && cs->reached[q * V + v];
        out->quad_area[q] = stored ? cs->area[q] : 0.0;
        out->quad_painted[q] = reached ? cs->painted[q * V + v] : -1.0;
        if (stored) {
            out->area += cs->area[q];
            out->painted_area += cs->painted[q * V + v];
            unreached += !cs->reached[q * V + v];
        }
    }
    if (!unreached)
        return PB_OK;
    out->unreached = pb_calloc_array(unreached, sizeof *out->unreached);
    if (!out->unreached)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory (coverage)");
    for (size_t q = 0; q < quads; q++)
        if (cs->stored[q] && !cs->reached[q * V + v])
            out->unreached[out->unreached_count++] = (uint32_t)q;
    return PB_OK;
}

int pb_bake_cover_old_available(const pb_manifest_subdiv *os, size_t var_count)
{
    for (size_t v = 0; os && os->coverage && v < var_count; v++)
        if (!os->coverage[v].quad_area || !os->coverage[v].quad_painted)
            return 0;
    return os && os->coverage;
}

void pb_bake_cover_from_old(bake_coverage *c, const bake_plan *plan, size_t s, uint32_t ptex,
                            const pb_manifest_subdiv *os)
{
    bake_coverage_subdiv *cs = &c->subs[s];
    const size_t V = plan->var_count;
    for (size_t v = 0; v < V; v++) {
        const double painted = os->coverage[v].quad_painted[ptex];
        cs->painted[(size_t)ptex * V + v] = painted >= 0.0 ? painted : 0.0;
        cs->reached[(size_t)ptex * V + v] = painted >= 0.0;
    }
    cs->area[ptex] = os->coverage[0].quad_area[ptex];
    cs->stored[ptex] = 1;
}
