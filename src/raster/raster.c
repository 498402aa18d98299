/* The micropolygon z-buffer rasteriser (raster.h has the scheme).
 *
 * Triangles are scan-converted with edge functions evaluated at pixel
 * centres in double precision; micropolygons are a pixel or so across, so
 * the bounding box of a triangle is a handful of pixels and per-pixel
 * evaluation is cheaper than setting up incremental stepping.  Depth (and
 * attributes) are interpolated perspective-correctly from barycentric
 * coordinates, so the value at a pixel centre is that of the triangle's
 * plane, not a screen-space blend.
 *
 * A surface wholly outside the view (its control hull behind the camera
 * or past an image edge) is skipped before any dicing.  Depth-map grids
 * have triangles a fraction of a pixel across, so the work is in the
 * triangle count: a triangle's pixel box comes first (a sliver that covers
 * no pixel centre stops there), a depth-only grid works out each vertex's
 * validity and 1/depth once instead of per triangle (together 5% on the
 * depth maps' grids), and a grid skips its blocks that provably change
 * nothing, being behind what is already drawn (below, "Hidden blocks").
 * Measured and not kept, as no faster or slower on those grids: edge
 * lengths worked out only where an edge function is negative, and a
 * product tested before the division at pixels whose depth cannot pass (an
 * extra branch per pixel each).
 */
#include "raster/raster_grid.h"

#include "core/struct_size.h"
#include "core/checked.h"

#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

void pb_raster_clear(pb_raster_target *target, const float *background)
{
    size_t count = (size_t)target->width * target->height;
    for (size_t i = 0; i < count; i++)
        target->depth[i] = INFINITY;
    if (target->attrs && target->attr_count) {
        for (size_t i = 0; i < count; i++)
            for (uint32_t c = 0; c < target->attr_count; c++)
                target->attrs[i * target->attr_count + c] = background ? background[c] : 0.0f;
    }
}

/* Plain comparisons: the coordinates are finite here, and libm's fmin/fmax
 * are calls (NaN rules) in this innermost setup. */
static inline double min3(double a, double b, double c)
{
    double m = a < b ? a : b;
    return m < c ? m : c;
}

static inline double max3(double a, double b, double c)
{
    double m = a > b ? a : b;
    return m > c ? m : c;
}

static int vertex_ok(const double *v)
{
    return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]) && v[2] > 0.0;
}

/* The edge function of a->b at (px, py) (positive on the inside of a
 * triangle with positive area).  It is evaluated from the lexicographically
 * smaller endpoint, so the two triangles sharing an edge get exactly
 * opposite values, and rounding can never leave a pixel centre on the edge
 * outside both (a crack) or inside both.  The endpoint order is settled once
 * per triangle; every pixel then does the same operations. */
typedef struct edge_setup {
    double px, py, dx, dy;
    int negate;
} edge_setup;

static inline edge_setup edge_prepare(const double *a, const double *b)
{
    int swap = a[0] > b[0] || (a[0] == b[0] && a[1] > b[1]);
    const double *p = swap ? b : a, *q = swap ? a : b;
    edge_setup e = {p[0], p[1], q[0] - p[0], q[1] - p[1], swap};
    return e;
}

static inline double edge_eval(const edge_setup *e, double px, double py)
{
    double v = e->dx * (py - e->py) - e->dy * (px - e->px);
    return e->negate ? -v : v;
}

/* sqrt, not hypot: coordinates are pixel positions, far from overflow. */
static inline double edge_length(const double *a, const double *b)
{
    double dx = b[0] - a[0], dy = b[1] - a[1];
    return sqrt(dx * dx + dy * dy);
}

/* Whether a pixel centre exactly on edge a->b (of a triangle with positive
 * area) belongs to this triangle: the neighbour across the edge walks it
 * b->a and gets the opposite answer, so exactly one of the two takes it. */
static int edge_owns_ties(const double *a, const double *b)
{
    double dx = b[0] - a[0], dy = b[1] - a[1];
    return dy > 0.0 || (dy == 0.0 && dx < 0.0);
}

/* The pixels whose centres may be covered by a triangle with vertices in
 * [min_x, max_x] x [min_y, max_y], grown by the target's dilation and
 * clamped to the target; 0 when there are none.  Monotonic in the box, so
 * the box of a block of triangles holds each triangle's pixels. */
static inline int pixel_box(const pb_raster_target *target, double min_x, double max_x,
                            double min_y, double max_y, long *i0, long *i1, long *j0, long *j1)
{
    const double grow = target->dilate > 0.0 ? target->dilate : 0.0;
    min_x -= grow;
    max_x += grow;
    min_y -= grow;
    max_y += grow;
    /* pixel i is a candidate when its centre i+0.5 lies in [min, max] */
    /* a box with no pixel centre has none along x or none along y: x first,
     * and y is not worked out when x already has none */
    double fi0 = ceil(min_x - 0.5), fi1 = floor(max_x - 0.5);
    if (fi1 < 0.0 || fi0 > (double)target->width - 1.0 || fi0 > fi1)
        return 0;
    double fj0 = ceil(min_y - 0.5), fj1 = floor(max_y - 0.5);
    if (fj1 < 0.0 || fj0 > (double)target->height - 1.0 || fj0 > fj1)
        return 0;
    *i0 = fi0 < 0.0 ? 0 : (long)fi0;
    *j0 = fj0 < 0.0 ? 0 : (long)fj0;
    *i1 = fi1 > target->width - 1.0 ? (long)target->width - 1 : (long)fi1;
    *j1 = fj1 > target->height - 1.0 ? (long)target->height - 1 : (long)fj1;
    return 1;
}

/* The triangle rasteriser, for vertices already known valid, with r =
 * 1/depth of each vertex (perspective) or 1.  Attributes (nattr > 0) and
 * ids are optional. */
static inline void draw_triangle(pb_raster_target *target, const double *v0, const double *v1,
                                 const double *v2, double r0, double r1, double r2, const float *a0,
                                 const float *a1, const float *a2, uint32_t nattr, uint32_t *ids,
                                 uint32_t id)
{
    /* the pixel box first: it does not depend on the orientation, and a
     * micropolygon that covers no pixel centre needs nothing else */
    long i0, i1, j0, j1;
    if (!pixel_box(target, min3(v0[0], v1[0], v2[0]), max3(v0[0], v1[0], v2[0]),
                   min3(v0[1], v1[1], v2[1]), max3(v0[1], v1[1], v2[1]), &i0, &i1, &j0, &j1))
        return;
    double area = (v1[0] - v0[0]) * (v2[1] - v0[1]) - (v2[0] - v0[0]) * (v1[1] - v0[1]);
    if (!(area != 0.0))
        return;
    if (area < 0.0) { /* one orientation from here on */
        const double *tv = v1;
        v1 = v2;
        v2 = tv;
        const float *ta = a1;
        a1 = a2;
        a2 = ta;
        double tr = r1;
        r1 = r2;
        r2 = tr;
        area = -area;
    }
    const double grow = target->dilate > 0.0 ? target->dilate : 0.0;
    int own0 = 1, own1 = 1, own2 = 1;
    /* grown edges: accept a signed distance down to -grow (w / edge length) */
    double m0 = 0.0, m1 = 0.0, m2 = 0.0;
    if (grow > 0.0) {
        m0 = -grow * edge_length(v1, v2);
        m1 = -grow * edge_length(v2, v0);
        m2 = -grow * edge_length(v0, v1);
    } else {
        own0 = edge_owns_ties(v1, v2);
        own1 = edge_owns_ties(v2, v0);
        own2 = edge_owns_ties(v0, v1);
    }
    const double inv_area = 1.0 / area;
    const int persp = target->perspective;
    const edge_setup e0 = edge_prepare(v1, v2), e1 = edge_prepare(v2, v0),
                     e2 = edge_prepare(v0, v1);
    for (long j = j0; j <= j1; j++) {
        const double py = (double)j + 0.5;
        float *row = target->depth + (size_t)j * target->width;
        for (long i = i0; i <= i1; i++) {
            const double px = (double)i + 0.5;
            double w0 = edge_eval(&e0, px, py);
            double w1 = edge_eval(&e1, px, py);
            double w2 = edge_eval(&e2, px, py);
            if (grow > 0.0) {
                if (w0 < m0 || w1 < m1 || w2 < m2)
                    continue;
            } else {
                if (w0 < 0.0 || w1 < 0.0 || w2 < 0.0)
                    continue;
                if ((w0 == 0.0 && !own0) || (w1 == 0.0 && !own1) || (w2 == 0.0 && !own2))
                    continue;
            }
            double l0 = w0 * inv_area, l1 = w1 * inv_area, l2 = w2 * inv_area;
            double depth, q0 = l0, q1 = l1, q2 = l2;
            if (persp) {
                double inv = l0 * r0 + l1 * r1 + l2 * r2;
                depth = 1.0 / inv;
                q0 = l0 * r0 * depth;
                q1 = l1 * r1 * depth;
                q2 = l2 * r2 * depth;
            } else {
                depth = l0 * v0[2] + l1 * v1[2] + l2 * v2[2];
            }
            if (!((float)depth < row[i]))
                continue;
            row[i] = (float)depth;
            size_t pixel = (size_t)j * target->width + (size_t)i;
            if (ids)
                ids[pixel] = id;
            if (nattr) {
                float *out = target->attrs + pixel * nattr;
                for (uint32_t c = 0; c < nattr; c++)
                    out[c] = (float)(q0 * a0[c] + q1 * a1[c] + q2 * a2[c]);
            }
        }
    }
}

static inline double vertex_r(const pb_raster_target *target, const double *v)
{
    return target->perspective ? 1.0 / v[2] : 1.0;
}

/* pb_raster_triangle, also writing `id` into ids[pixel] (when ids is not
 * NULL) wherever it writes a depth. */
static void raster_triangle(pb_raster_target *target, const double *v0, const double *v1,
                            const double *v2, const float *a0, const float *a1, const float *a2,
                            uint32_t *ids, uint32_t id)
{
    if (!vertex_ok(v0) || !vertex_ok(v1) || !vertex_ok(v2))
        return;
    uint32_t nattr = target->attrs && a0 && a1 && a2 ? target->attr_count : 0;
    draw_triangle(target, v0, v1, v2, vertex_r(target, v0), vertex_r(target, v1),
                  vertex_r(target, v2), a0, a1, a2, nattr, ids, id);
}

void pb_raster_triangle(pb_raster_target *target, const double *v0, const double *v1,
                        const double *v2, const float *a0, const float *a1, const float *a2)
{
    raster_triangle(target, v0, v1, v2, a0, a1, a2, NULL, 0);
}

/* Hidden blocks.  A depth-only pixel is the minimum over the triangles
 * covering it, so a triangle changes nothing where every pixel it may touch
 * already holds a depth no greater than any it can write.  A grid is split
 * into blocks of BLOCK x BLOCK micropolygons, and before any of it is drawn
 * each block gets (a) the pixel box of its vertices, as draw_triangle
 * computes a triangle's (pixel_box), and the largest depth stored there,
 * and (b) a lower bound of every depth its triangles can write, rounding
 * and the dilation's extrapolation included (triangle_floor).  A block
 * whose bound is not below the box's largest depth writes nothing, now or
 * after the rest of the grid is drawn (stored depths only decrease), and is
 * skipped: the target is the same bits as when every block is drawn, and
 * the order of the triangles drawn is unchanged, so ids and attributes are
 * too.  What this skips is the surface behind what was drawn before it,
 * mostly the half facing away from the camera. */
enum { BLOCK = 8 };

static atomic_int hidden_culling_off, depth_grid_off;
/* The count of skipped blocks is a statistic: each thread keeps its own and
 * adds it to the total once per surface drawn (pb_raster_flush_counts), not
 * once per grid, so threads drawing maps side by side do not contend. */
static atomic_size_t hidden_blocks_skipped;
static _Thread_local size_t thread_blocks_skipped;

void pb_raster_set_hidden_culling(int enabled)
{
    atomic_store(&hidden_culling_off, !enabled);
}

void pb_raster_set_depth_grid(int enabled)
{
    atomic_store(&depth_grid_off, !enabled);
}

void pb_raster_flush_counts(void)
{
    if (thread_blocks_skipped)
        atomic_fetch_add_explicit(&hidden_blocks_skipped, thread_blocks_skipped,
                                  memory_order_relaxed);
    thread_blocks_skipped = 0;
}

size_t pb_raster_hidden_blocks_skipped(void)
{
    return atomic_load(&hidden_blocks_skipped) + thread_blocks_skipped;
}

/* A lower bound of the depth draw_triangle writes at any pixel for the
 * triangle v0 v1 v2 (all valid, computed area `area` != 0), or -INFINITY
 * when there is none.  A pixel it writes has barycentrics l_k = w_k / area
 * summing to 1 (up to rounding) with l_k >= -grow * |edge k| / |area|
 * (the dilation): so sum l_k r_k lies within r_max + E (r_max - r_min) and
 * r_max - (1 + E) (r_max - r_min), E the sum of those negative parts.  The
 * margins (1e-9 relative, and Delta for the sum's rounding, both from edge
 * lengths and the pixel offsets, which are at most the perimeter plus one)
 * are far above the rounding of the few operations involved. */
static double triangle_floor(const double *v0, const double *v1, const double *v2, double r0,
                             double r1, double r2, double area, double grow, int perspective)
{
    const double len = fabs(v1[0] - v0[0]) + fabs(v1[1] - v0[1]) + fabs(v2[0] - v1[0]) +
                       fabs(v2[1] - v1[1]) + fabs(v0[0] - v2[0]) + fabs(v0[1] - v2[1]);
    const double inv_area = 1.0 / fabs(area), reach = len + 1.0;
    const double delta = 1e-9 * len * (reach + len) * inv_area + 1e-12;
    const double spread = (grow + 1e-9 * reach) * len * inv_area;
    const double sum = 1.0 + delta + 2.0 * spread;
    if (perspective) {
        const double lo = min3(r0, r1, r2), hi = max3(r0, r1, r2), range = hi - lo;
        double inv_hi = hi * (1.0 + delta) + spread * range + 1e-9 * sum * hi;
        double inv_lo = hi * (1.0 - delta) - (1.0 + delta + spread) * range - 1e-9 * sum * hi;
        if (!(inv_lo > 0.0) || !(inv_hi < INFINITY))
            return -INFINITY; /* the interpolated 1/depth may reach 0 */
        return (1.0 / inv_hi) * (1.0 - 1e-9);
    }
    const double lo = min3(v0[2], v1[2], v2[2]), hi = max3(v0[2], v1[2], v2[2]);
    const double d = lo - delta * lo - spread * (hi - lo) - 1e-9 * sum * hi;
    return d == d ? d : -INFINITY;
}

/* 1 when the micropolygons [ci0, ci1) x [cj0, cj1) of the grid cannot
 * change the target (no triangle can write a depth below what is stored
 * anywhere it may draw). */
static int block_hidden(const pb_raster_target *target, size_t row, const double *xyd, size_t ci0,
                        size_t ci1, size_t cj0, size_t cj1)
{
    double r[(BLOCK + 1) * (BLOCK + 1)];
    unsigned char ok[(BLOCK + 1) * (BLOCK + 1)];
    double min_x = INFINITY, max_x = -INFINITY, min_y = INFINITY, max_y = -INFINITY;
    const size_t side = ci1 - ci0 + 1;
    for (size_t j = cj0; j <= cj1; j++)
        for (size_t i = ci0; i <= ci1; i++) {
            const double *v = xyd + 3 * (j * row + i);
            const size_t at = (j - cj0) * side + (i - ci0);
            ok[at] = (unsigned char)vertex_ok(v);
            if (!ok[at])
                continue;
            r[at] = vertex_r(target, v);
            min_x = v[0] < min_x ? v[0] : min_x;
            max_x = v[0] > max_x ? v[0] : max_x;
            min_y = v[1] < min_y ? v[1] : min_y;
            max_y = v[1] > max_y ? v[1] : max_y;
        }
    long i0, i1, j0, j1;
    if (!(min_x <= max_x) || !pixel_box(target, min_x, max_x, min_y, max_y, &i0, &i1, &j0, &j1))
        return 1; /* no triangle can reach a pixel centre */
    float stored = -INFINITY;
    for (long j = j0; j <= j1; j++) {
        const float *line = target->depth + (size_t)j * target->width;
        for (long i = i0; i <= i1; i++)
            stored = line[i] > stored ? line[i] : stored;
        if (stored == INFINITY)
            return 0;
    }
    const double grow = target->dilate > 0.0 ? target->dilate : 0.0;
    for (size_t j = 0; j + 1 < cj1 - cj0 + 1; j++)
        for (size_t i = 0; i + 1 < side; i++) {
            const size_t k00 = j * side + i, k10 = k00 + 1, k01 = k00 + side, k11 = k01 + 1;
            const size_t g00 = (cj0 + j) * row + ci0 + i;
            const double *p00 = xyd + 3 * g00, *p10 = p00 + 3, *p01 = p00 + 3 * row, *p11 = p01 + 3;
            /* the two triangles of pb_raster_grid_ids, with draw_triangle's area */
            const size_t tri[2][3] = {{k00, k10, k11}, {k00, k11, k01}};
            const double *pts[2][3] = {{p00, p10, p11}, {p00, p11, p01}};
            for (int t = 0; t < 2; t++) {
                const size_t a = tri[t][0], b = tri[t][1], c = tri[t][2];
                if (!ok[a] || !ok[b] || !ok[c])
                    continue;
                const double *v0 = pts[t][0], *v1 = pts[t][1], *v2 = pts[t][2];
                double area = (v1[0] - v0[0]) * (v2[1] - v0[1]) - (v2[0] - v0[0]) * (v1[1] - v0[1]);
                if (!(area != 0.0))
                    continue;
                double floor_depth =
                    triangle_floor(v0, v1, v2, r[a], r[b], r[c], area, grow, target->perspective);
                if (!((float)floor_depth >= stored))
                    return 0;
            }
        }
    return 1;
}

/* Which blocks of the grid are hidden (block_hidden), all decided before
 * anything of it is drawn, row by row of blocks, into `small` when it is
 * big enough, else into an allocation the caller frees; NULL when the
 * skipping is off (or memory is short): draw every block. */
static unsigned char *hidden_blocks(const pb_raster_target *target, uint32_t rate,
                                    const double *xyd, unsigned char *small, size_t small_size)
{
    const size_t blocks = ((size_t)rate + BLOCK - 1) / BLOCK, row = (size_t)rate + 1;
    if (atomic_load(&hidden_culling_off))
        return NULL;
    unsigned char *hidden = blocks * blocks <= small_size ? small : calloc(blocks * blocks, 1);
    if (!hidden)
        return NULL;
    memset(hidden, 0, blocks * blocks);
    size_t skipped = 0;
    for (size_t bj = 0; bj < blocks; bj++)
        for (size_t bi = 0; bi < blocks; bi++) {
            const size_t ci0 = bi * BLOCK, cj0 = bj * BLOCK;
            const size_t ci1 = ci0 + BLOCK < rate ? ci0 + BLOCK : rate;
            const size_t cj1 = cj0 + BLOCK < rate ? cj0 + BLOCK : rate;
            hidden[bj * blocks + bi] =
                (unsigned char)block_hidden(target, row, xyd, ci0, ci1, cj0, cj1);
            skipped += hidden[bj * blocks + bi];
        }
    thread_blocks_skipped += skipped;
    return hidden;
}

void pb_raster_grid(pb_raster_target *target, uint32_t rate, const double *xyd, const float *attrs)
{
    pb_raster_grid_ids(target, rate, xyd, attrs, NULL, 0);
}

/* The longest grid row depth_grid keeps two rows of on the stack: the
 * depth maps' largest rate (live_depth.c) plus one; longer rows take the
 * per-triangle path, the same bits. */
enum { DEPTH_GRID_ROW = 513 };

/* Vertex validity and 1/depth of grid row j, as raster_triangle works them
 * out for each triangle (the same bits), once per vertex instead of once
 * per triangle around it. */
static void row_vertices(const pb_raster_target *target, const double *xyd, size_t row, size_t j,
                         double *r, unsigned char *ok)
{
    for (size_t i = 0; i < row; i++) {
        const double *v = xyd + 3 * (j * row + i);
        ok[i] = (unsigned char)vertex_ok(v);
        r[i] = ok[i] ? vertex_r(target, v) : 0.0;
    }
}

/* pb_raster_grid_ids for a depth-only grid (no attributes, no ids, a row
 * of at most DEPTH_GRID_ROW vertices): the same triangles in the same
 * order through the same draw_triangle, with the per-vertex part done once
 * per vertex and the attribute work compiled out (measured 3-4% faster on
 * the depth maps' grids than the per-triangle loop below). */
static void depth_grid(pb_raster_target *target, uint32_t rate, const double *xyd,
                       const unsigned char *hidden)
{
    const size_t row = (size_t)rate + 1, blocks = ((size_t)rate + BLOCK - 1) / BLOCK;
    double r[2][DEPTH_GRID_ROW];
    unsigned char ok[2][DEPTH_GRID_ROW];
    row_vertices(target, xyd, row, 0, r[0], ok[0]);
    for (size_t j = 0; j < rate; j++) {
        const double *r0 = r[j & 1], *r1 = r[(j + 1) & 1];
        const unsigned char *ok0 = ok[j & 1], *ok1 = ok[(j + 1) & 1];
        row_vertices(target, xyd, row, j + 1, r[(j + 1) & 1], ok[(j + 1) & 1]);
        for (size_t i = 0; i < rate; i++) {
            if (hidden && hidden[(j / BLOCK) * blocks + i / BLOCK])
                continue;
            const double *p00 = xyd + 3 * (j * row + i), *p10 = p00 + 3, *p01 = p00 + 3 * row,
                         *p11 = p01 + 3;
            if (!ok0[i] || !ok1[i + 1])
                continue; /* both triangles have k00 and k11 */
            if (ok0[i + 1])
                draw_triangle(target, p00, p10, p11, r0[i], r0[i + 1], r1[i + 1], NULL, NULL, NULL,
                              0, NULL, 0);
            if (ok1[i])
                draw_triangle(target, p00, p11, p01, r0[i], r1[i + 1], r1[i], NULL, NULL, NULL, 0,
                              NULL, 0);
        }
    }
}

void pb_raster_grid_ids(pb_raster_target *target, uint32_t rate, const double *xyd,
                        const float *attrs, uint32_t *ids, uint32_t id)
{
    size_t row = (size_t)rate + 1;
    uint32_t na = target->attr_count;
    /* which blocks are hidden, all decided before anything is drawn */
    unsigned char hidden_small[64 * 64];
    const size_t blocks = ((size_t)rate + BLOCK - 1) / BLOCK;
    unsigned char *hidden = hidden_blocks(target, rate, xyd, hidden_small, sizeof hidden_small);
    if (!atomic_load(&depth_grid_off) && !ids && !(attrs && target->attrs && na) &&
        row <= DEPTH_GRID_ROW) {
        depth_grid(target, rate, xyd, hidden);
    } else {
        for (size_t j = 0; j < rate; j++) {
            for (size_t i = 0; i < rate; i++) {
                if (hidden && hidden[(j / BLOCK) * blocks + i / BLOCK])
                    continue;
                size_t k00 = j * row + i, k10 = k00 + 1, k01 = k00 + row, k11 = k01 + 1;
                const float *a00 = attrs ? attrs + k00 * na : NULL;
                const float *a10 = attrs ? attrs + k10 * na : NULL;
                const float *a01 = attrs ? attrs + k01 * na : NULL;
                const float *a11 = attrs ? attrs + k11 * na : NULL;
                raster_triangle(target, xyd + 3 * k00, xyd + 3 * k10, xyd + 3 * k11, a00, a10, a11,
                                ids, id);
                raster_triangle(target, xyd + 3 * k00, xyd + 3 * k11, xyd + 3 * k01, a00, a11, a01,
                                ids, id);
            }
        }
    }
    if (hidden != hidden_small)
        free(hidden); /* (free(NULL) when the skipping is off) */
}

pb_result pb_raster_face_rate(const pb_subdiv *subdiv, uint32_t ptex, const pb_camera *camera,
                              uint32_t width, uint32_t height, double mp_size, uint32_t max_rate,
                              pb_dice_workspace *workspace, uint32_t *out_rate, pb_error *err)
{
    double P[PB_RASTER_COARSE_POINTS * 3];
    *out_rate = 0;
    pb_grid grid = {P, NULL, NULL, NULL};
    pb_result r = pb_subdiv_dice(subdiv, ptex, PB_RASTER_COARSE_RATE, PB_SAMPLE_VERTICES, workspace,
                                 &grid, err);
    if (r != PB_OK)
        return r;
    *out_rate = pb_raster_rate_of_coarse(P, camera, width, height, mp_size, max_rate);
    return PB_OK;
}

uint32_t pb_raster_rate_of_coarse(const double *P, const pb_camera *camera, uint32_t width,
                                  uint32_t height, double mp_size, uint32_t max_rate)
{
    enum { N = PB_RASTER_COARSE_RATE + 1 };
    double xy[N * N * 2];
    int ok[N * N];
    if (mp_size <= 0.0)
        mp_size = 1.0;
    if (max_rate == 0)
        max_rate = 256;
    int any_ok = 0, any_behind = 0;
    double min_x = INFINITY, min_y = INFINITY, max_x = -INFINITY, max_y = -INFINITY;
    for (int k = 0; k < N * N; k++) {
        ok[k] =
            pb_camera_project(camera, width, height, P + 3 * k, &xy[2 * k], &xy[2 * k + 1], NULL);
        if (ok[k]) {
            any_ok = 1;
            min_x = fmin(min_x, xy[2 * k]);
            max_x = fmax(max_x, xy[2 * k]);
            min_y = fmin(min_y, xy[2 * k + 1]);
            max_y = fmax(max_y, xy[2 * k + 1]);
        } else {
            any_behind = 1;
        }
    }
    if (!any_ok)
        return 0;
    /* Between the coarse samples the surface may bulge out: pad the box. */
    double margin = 0.25 * fmax(max_x - min_x, max_y - min_y) + 2.0;
    if (!any_behind && (max_x + margin < 0.0 || max_y + margin < 0.0 ||
                        min_x - margin > (double)width || min_y - margin > (double)height))
        return 0;
    double len_u = 0.0, len_v = 0.0;
    for (int a = 0; a < N; a++) {
        double su = 0.0, sv = 0.0;
        for (int b = 0; b + 1 < N; b++) {
            int ku0 = a * N + b, ku1 = ku0 + 1; /* along u in row a */
            int kv0 = b * N + a, kv1 = kv0 + N; /* along v in column a */
            if (ok[ku0] && ok[ku1])
                su += hypot(xy[2 * ku1] - xy[2 * ku0], xy[2 * ku1 + 1] - xy[2 * ku0 + 1]);
            if (ok[kv0] && ok[kv1])
                sv += hypot(xy[2 * kv1] - xy[2 * kv0], xy[2 * kv1 + 1] - xy[2 * kv0 + 1]);
        }
        len_u = fmax(len_u, su);
        len_v = fmax(len_v, sv);
    }
    double want = ceil(fmax(len_u, len_v) / mp_size);
    if (any_behind && want < 16.0)
        want = 16.0;
    if (!(want >= 1.0))
        want = 1.0;
    return want > (double)max_rate ? max_rate : (uint32_t)want;
}

pb_result pb_raster_scratch_create(pb_raster_scratch **out, pb_error *err)
{
    pb_raster_scratch *s = calloc(1, sizeof *s);
    if (!s)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "raster: out of memory");
    pb_result r = pb_dice_workspace_create(&s->dice, err);
    if (r != PB_OK) {
        free(s);
        return r;
    }
    *out = s;
    return PB_OK;
}

void pb_raster_scratch_destroy(pb_raster_scratch *s)
{
    if (!s)
        return;
    pb_dice_workspace_destroy(s->dice);
    free(s->geom);
    free(s->xyd);
    free(s);
}

pb_result pb_raster_options_resolve(const pb_raster_options *options, pb_raster_options *out,
                                    pb_error *err)
{
    if (PB_CHECK_OPTIONS(options, pb_raster_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    *out = options ? *options : (pb_raster_options){0};
    if (out->mp_size <= 0.0)
        out->mp_size = 1.0;
    if (out->max_rate == 0)
        out->max_rate = 256;
    if (out->max_rate > PB_MAX_DICE_RATE)
        out->max_rate = PB_MAX_DICE_RATE;
    return PB_OK;
}

pb_result pb_raster_face_grid(const pb_subdiv *subdiv, uint32_t ptex, const pb_camera *camera,
                              uint32_t width, uint32_t height, const pb_raster_options *options,
                              int derivatives, pb_raster_scratch *s, uint32_t *out_rate,
                              pb_grid *out_grid, pb_error *err)
{
    pb_raster_options opt;
    if (pb_raster_options_resolve(options, &opt, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    *out_rate = 0;
    uint32_t rate;
    pb_result r = pb_raster_face_rate(subdiv, ptex, camera, width, height, opt.mp_size,
                                      opt.max_rate, s->dice, &rate, err);
    if (r != PB_OK || rate == 0)
        return r;
    size_t count = pb_grid_point_count(rate, PB_SAMPLE_VERTICES);
    if (count > s->capacity || s->xyd == NULL) { /* (the NULL test is for the analyzer) */
        free(s->geom);
        free(s->xyd);
        s->capacity = 0;
        s->geom = pb_calloc_array(count, 12 * sizeof(double));
        s->xyd = pb_calloc_array(count, 3 * sizeof(double));
        if (!s->geom || !s->xyd)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "raster: out of memory");
        s->capacity = count;
    }
    pb_grid grid = {s->geom, s->geom + 3 * count, s->geom + 6 * count, s->geom + 9 * count};
    if (!derivatives)
        grid.dPdu = grid.dPdv = grid.N = NULL;
    r = pb_subdiv_dice(subdiv, ptex, rate, PB_SAMPLE_VERTICES, s->dice, &grid, err);
    if (r != PB_OK)
        return r;
    for (size_t k = 0; k < count; k++) {
        double *v = s->xyd + 3 * k;
        if (!pb_camera_project(camera, width, height, grid.P + 3 * k, &v[0], &v[1], &v[2]))
            v[2] = -1.0;
    }
    if (out_grid)
        *out_grid = grid;
    *out_rate = rate;
    return PB_OK;
}

/* Where a point is for a camera, as far as drawing goes. */
enum {
    SIDE_BEHIND = 1,
    SIDE_BEYOND = 2,
    SIDE_LEFT = 4,
    SIDE_RIGHT = 8,
    SIDE_TOP = 16,
    SIDE_BOTTOM = 32
};

static unsigned point_sides(const pb_camera *unclipped, const pb_camera_lens *lens, uint32_t w,
                            uint32_t h, const double *p)
{
    double x, y, d;
    pb_camera_project(unclipped, w, h, p, &x, &y, &d);
    const double tol = 1e-9 * (fabs(d) + 1.0), near = lens->near_clip > 0.0 ? lens->near_clip : 0.0;
    unsigned sides = 0;
    if (d < near - tol)
        sides |= SIDE_BEHIND;
    if (lens->far_clip > 0.0 && d > lens->far_clip + tol)
        sides |= SIDE_BEYOND;
    if (d > tol) {
        sides |= x < -1e-6 ? SIDE_LEFT : 0;
        sides |= x > (double)w + 1e-6 ? SIDE_RIGHT : 0;
        sides |= y < -1e-6 ? SIDE_TOP : 0;
        sides |= y > (double)h + 1e-6 ? SIDE_BOTTOM : 0;
    }
    return sides;
}

/* 1 when no point of the surface can reach a pixel of a width x height
 * target.  The limit surface lies in the convex hull of its control
 * points (the Catmull-Clark masks, and the crease and boundary rules, all
 * weigh with non-negative weights summing to 1), and each of the regions
 * "nearer than the near limit", "beyond the far clip" and "in front of the
 * camera and left of the image" (likewise right, above, below) is convex:
 * when every control point is in one of them, the whole surface is, and
 * none of its triangles covers a pixel centre (the tolerances are far above
 * rounding and far below the half pixel to the first centre).  A view
 * looking away from the object then costs a pass over the control points
 * instead of a coarse dicing of every quad. */
int pb_raster_surface_off_target(const pb_subdiv *subdiv, const pb_camera *camera, uint32_t w,
                                 uint32_t h)
{
    const pb_mesh *mesh = pb_subdiv_mesh(subdiv);
    const double *positions = pb_subdiv_positions(subdiv);
    if (!mesh || !positions || mesh->vertex_count == 0)
        return 0;
    pb_camera unclipped = *camera; /* x, y for any point in front */
    unclipped.lens.near_clip = 0.0;
    unclipped.lens.far_clip = 0.0;
    unsigned all = ~0u;
    for (size_t v = 0; v < mesh->vertex_count && all; v++)
        all &= point_sides(&unclipped, &camera->lens, w, h, positions + 3 * v);
    return all != 0;
}

pb_result pb_raster_subdiv(const pb_subdiv *subdiv, const pb_camera *camera,
                           pb_raster_target *target, const pb_raster_options *options,
                           pb_error *err)
{
    const int shade = options && options->shade;
    if (!shade && target->attrs && target->attr_count)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "raster: a target with attributes needs a shade function");
    uint32_t na = shade ? target->attr_count : 0;
    if (pb_raster_surface_off_target(subdiv, camera, target->width, target->height))
        return PB_OK;
    pb_raster_scratch *s = NULL;
    pb_result r = pb_raster_scratch_create(&s, err);
    if (r != PB_OK)
        return r;
    float *attrs = NULL;
    size_t attr_capacity = 0;
    size_t quads = pb_subdiv_quad_count(subdiv);
    for (size_t q = 0; q < quads && r == PB_OK; q++) {
        uint32_t ptex = (uint32_t)q, rate;
        if (!pb_subdiv_ptex_has_surface(subdiv, ptex))
            continue;
        pb_grid grid;
        r = pb_raster_face_grid(subdiv, ptex, camera, target->width, target->height, options, shade,
                                s, &rate, &grid, err);
        if (r != PB_OK || rate == 0)
            continue;
        size_t count = pb_grid_point_count(rate, PB_SAMPLE_VERTICES);
        if (na && (count > attr_capacity || !attrs)) {
            free(attrs);
            attrs = pb_calloc_array(count, na * sizeof(float));
            attr_capacity = attrs ? count : 0;
            if (!attrs) {
                r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "raster: out of memory");
                break;
            }
        }
        if (na)
            options->shade(options->shade_user, count, &grid, attrs);
        pb_raster_grid(target, rate, s->xyd, na ? attrs : NULL);
    }
    free(attrs);
    pb_raster_scratch_destroy(s);
    pb_raster_flush_counts();
    return r;
}
