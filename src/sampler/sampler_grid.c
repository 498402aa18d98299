/* Grid lookups (pb_sampler_grid): a whole quad at rate n in one call.  A
 * power-of-two rate in the bake's mode is a copy of the stored block;
 * anything else is interpolated separably (below), bit for bit what the
 * point lookups give.  What it shares with them is in sampler_lookup.h. */
#include "sampler/sampler_lookup.h"

static int power_of_two_level(uint32_t rate, int32_t *out_j)
{
    if (rate == 0 || (rate & (rate - 1)) != 0)
        return 0;
    int32_t j = 0;
    while ((1u << j) < rate)
        j++;
    *out_j = j;
    return 1;
}

/* An interpolated grid.  u depends on the column only and v on the row
 * only, so the lattice positions are computed once per column and once
 * per row; per output row each level's two lattice rows are lerped once
 * into vrow (the row at v), and a point is then one lerp per level between
 * two vrow entries and one between the levels, with no branch.  The texels
 * come from the cache in one call per grid when both levels' blocks fit in
 * BLOCKS_FLOATS (K <= 5, and K = 6 for one level of up to 3 channels), so
 * the lock is taken once per grid and each tile found once;
 * larger blocks are fetched in bands of rows, as many as fit.  Grids
 * up to GRID_SIDE points wide from blocks up to GRID_SIDE texels wide (K <=
 * 8); larger ones go point by point.  About 45 KB of stack. */

typedef struct grid_col {
    uint32_t o0, o1; /* offsets of the two lattice columns in vrow */
    float f;
} grid_col;

typedef struct grid_level {
    int32_t j;
    uint32_t b;
    size_t row_floats; /* b * stride, never 0 */
    grid_col cols[GRID_SIDE];
    float vrow[GRID_SIDE * MAX_STRIDE];
} grid_level;

/* One output row; `stride` and `two` are constants where it is inlined
 * (grid_row_any), so the channel loop unrolls and the branch folds. */
static inline __attribute__((always_inline)) void
grid_row(const grid_level *lv, uint32_t n, uint32_t stride, int two, float t, float *out)
{
    const float *v0 = lv[0].vrow, *v1 = lv[1].vrow;
    for (uint32_t col = 0; col < n; col++, out += stride) {
        /* pointers first: with o0 + c in uint32_t the compiler must allow
         * for a wrap and loads the channels one by one */
        const grid_col c0 = lv[0].cols[col], c1 = lv[two ? 1 : 0].cols[col];
        const float *a0 = v0 + c0.o0, *a1 = v0 + c0.o1, *b0 = v1 + c1.o0, *b1 = v1 + c1.o1;
        if (stride == 4) { /* one vector (interp.h): the same operations per lane */
            pb_float4 a = pb_load4(a0) + (pb_load4(a1) - pb_load4(a0)) * c0.f;
            if (two) {
                const pb_float4 b = pb_load4(b0) + (pb_load4(b1) - pb_load4(b0)) * c1.f;
                a = a + (b - a) * t;
            }
            __builtin_memcpy(out, &a, sizeof a);
            continue;
        }
        for (uint32_t c = 0; c < stride; c++) {
            float a = pb_lerpf(a0[c], a1[c], c0.f);
            if (two)
                a = pb_lerpf(a, pb_lerpf(b0[c], b1[c], c1.f), t);
            out[c] = a;
        }
    }
}

static void grid_row_any(const grid_level *lv, uint32_t n, uint32_t stride, int two, float t,
                         float *out)
{
    switch (stride * 2 + (two ? 1 : 0)) {
    case 4:
        grid_row(lv, n, 2, 0, t, out);
        break;
    case 5:
        grid_row(lv, n, 2, 1, t, out);
        break;
    case 6:
        grid_row(lv, n, 3, 0, t, out);
        break;
    case 7:
        grid_row(lv, n, 3, 1, t, out);
        break;
    case 8:
        grid_row(lv, n, 4, 0, t, out);
        break;
    case 9:
        grid_row(lv, n, 4, 1, t, out);
        break;
    case 10:
        grid_row(lv, n, 5, 0, t, out);
        break;
    case 11:
        grid_row(lv, n, 5, 1, t, out);
        break;
    default:
        grid_row(lv, n, stride, two, t, out);
        break;
    }
}

static pb_result grid_interpolated(pb_sampler *s, const quad_ref *q, uint32_t rate,
                                   pb_sample_mode mode, float *out, pb_error *err)
{
    double t;
    const int32_t j0 = rate_levels(q->rec->k, (double)rate, &t);
    const int level_count = t > 0.0 ? 2 : 1;
    const uint32_t per_row = mode == PB_SAMPLE_VERTICES ? rate + 1 : rate;
    const uint32_t stride = q->stride;
    grid_level lv[2];
    float scratch[BLOCKS_FLOATS];
    size_t need = 0;
    for (int e = 0; e < level_count; e++) {
        lv[e].j = j0 + e;
        lv[e].b = block_side(s, lv[e].j);
        lv[e].row_floats = (size_t)lv[e].b * stride;
        if (lv[e].row_floats == 0) /* said for the division of a band by it */
            return pb_error_set(err, PB_ERR_INTERNAL, NULL, 0, "sampler: an empty block row");
        need += lv[e].row_floats * lv[e].b;
        for (uint32_t col = 0; col < per_row; col++) {
            double u, v;
            pb_grid_point_uv(rate, mode, col, &u, &v);
            const lattice_pos p = lattice_at(s, lv[e].j, u);
            lv[e].cols[col] = (grid_col){p.i0 * stride, p.i1 * stride, p.f};
        }
    }
    /* whole blocks: level e's at blocks[e]; else two rows per level */
    const int whole = need <= BLOCKS_FLOATS;
    const float *blocks[2] = {scratch, scratch};
    /* else level e holds lattice rows [band_lo, band_lo + band_n) */
    uint32_t band_lo[2] = {0, 0}, band_n[2] = {0, 0};
    if (whole) {
        pb_tile_rect rects[2];
        float *at = scratch;
        for (int e = 0; e < level_count; e++) {
            rects[e] = block_rect(s, q, lv[e].j, 0, 0, lv[e].b, lv[e].b, at);
            blocks[e] = at;
            at += (size_t)lv[e].b * lv[e].b * stride;
        }
        pb_result r = copy_rects(s, q, rects, (size_t)level_count, err);
        if (r != PB_OK)
            return r;
    }
    for (uint32_t row = 0; row < per_row; row++) {
        double u, v;
        pb_grid_point_uv(rate, mode, (size_t)row * per_row, &u, &v);
        lattice_pos y[2];
        const float *r0[2], *r1[2];
        pb_tile_rect rects[4];
        size_t rect_count = 0;
        for (int e = 0; e < level_count; e++) {
            y[e] = lattice_at(s, lv[e].j, v);
            const size_t row_floats = lv[e].row_floats;
            if (whole) {
                r0[e] = blocks[e] + y[e].i0 * row_floats;
                r1[e] = blocks[e] + y[e].i1 * row_floats;
                continue;
            }
            float *slot = scratch + (size_t)e * (BLOCKS_FLOATS / 2);
            if (y[e].i0 < band_lo[e] || y[e].i1 >= band_lo[e] + band_n[e]) {
                /* as many rows from i0 down as fit: rows are read in
                 * order, so one cache call serves several output rows */
                const uint32_t fit = (uint32_t)((BLOCKS_FLOATS / 2) / row_floats);
                band_lo[e] = y[e].i0;
                band_n[e] = fit < lv[e].b - y[e].i0 ? fit : lv[e].b - y[e].i0;
                rects[rect_count++] =
                    block_rect(s, q, lv[e].j, 0, band_lo[e], lv[e].b, band_n[e], slot);
            }
            r0[e] = slot + (y[e].i0 - band_lo[e]) * row_floats;
            r1[e] = slot + (y[e].i1 - band_lo[e]) * row_floats;
        }
        if (rect_count) {
            pb_result r = copy_rects(s, q, rects, rect_count, err);
            if (r != PB_OK)
                return r;
        }
        for (int e = 0; e < level_count; e++) {
            const size_t row_floats = lv[e].row_floats;
            const float *a = r0[e], *b = r1[e];
            const float f = y[e].f;
            float *vr = lv[e].vrow;
            for (size_t x = 0; x < row_floats; x++)
                vr[x] = pb_lerpf(a[x], b[x], f);
        }
        grid_row_any(lv, per_row, stride, level_count == 2, (float)t,
                     out + (size_t)row * per_row * stride);
    }
    return PB_OK;
}

pb_result pb_sampler_grid(pb_sampler *s, size_t subdiv, uint32_t ptex, uint32_t rate,
                          pb_sample_mode mode, size_t variable, float *out, pb_error *err)
{
    if (!s || !out)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "sampler_grid: NULL argument");
    if (rate == 0 || rate > PB_MAX_DICE_RATE)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "sampler_grid: rate %u outside 1..%u", (unsigned)rate,
                            (unsigned)PB_MAX_DICE_RATE);
    if (mode != PB_SAMPLE_CENTERS && mode != PB_SAMPLE_VERTICES)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "sampler_grid: bad mode");
    quad_ref q;
    pb_result r = resolve(s, subdiv, ptex, variable, &q, err);
    if (r != PB_OK)
        return r;
    int32_t j;
    if (mode == s->mode && power_of_two_level(rate, &j) && j <= q.rec->k) {
        const uint32_t b = block_side(s, j);
        return copy_block_rect(s, &q, j, 0, 0, b, b, out, err);
    }
    const uint32_t per_row = mode == PB_SAMPLE_VERTICES ? rate + 1 : rate;
    if (block_side(s, q.rec->k) <= GRID_SIDE && per_row <= GRID_SIDE)
        return grid_interpolated(s, &q, rate, mode, out, err);
    const size_t points = pb_grid_point_count(rate, mode);
    for (size_t p = 0; p < points; p++) {
        double u, v;
        pb_grid_point_uv(rate, mode, p, &u, &v);
        r = pb_sampler_point_at(s, &q, u, v, (double)rate, out + p * q.stride, err);
        if (r != PB_OK)
            return r;
    }
    return PB_OK;
}
