/* Dirty regions (plan.h): for every quad and pose-view pair, the tiles of
 * the pair's paint images that shading the quad can read, at any level.
 *
 * Design.  An incremental bake re-shades a quad only where a tile it can
 * read changed, so the box must hold every pixel any lookup of the quad
 * touches: a bound, never an estimate.  It is built from the probe grid's
 * landing in the image (rate.c): the box of the projected probe points,
 * dilated by the reach of the widest lookup the quad makes.  Level 0
 * (one micropolygon for the whole quad) has the widest footprint; finer
 * levels divide it by their rate.  The anisotropic mip lookup
 * (src/image/mip.c) spreads its taps over major/2 either side of the point
 * and reads each bilinearly on the levels the minor axis picks (at most
 * ceil(log2 minor)), i.e. texels within 1.5 texels of the tap; a texel of
 * level L covers its
 * own t_L = W / width_L pixels plus what odd-sized reductions spread into
 * it (one finer texel either side per odd step).  The lookup's ellipse is
 * that of the two axes (mip.c), so a lookup reaches major/2 + 1.5 t_L +
 * s_L pixels, L = ceil(log2 minor).  The axes are those of the probe
 * points (rate.c); with the default probe rate 8 the shading points of
 * levels 0-2 (centres) or 0-3 (vertices) are probe points, and finer
 * levels have footprints at least 8 times narrower than level 0's, so a
 * margin of 5% (50% for other probe rates) covers interior points; the
 * surface bulging between probe points adds major/8, plus 2 pixels.  In
 * vertices mode the corners of a quad are shaded with the disc of the
 * longest ring edge around the vertex, i.e. the tangents of neighbouring
 * quads: there both axes also cover the largest tangent of every face
 * sharing a control vertex with the quad's face.  The occlusion
 * test's PCF box reads the depth map, not the paint; its support (filter
 * / 2 + 1 pixels) is added anyway, as a margin.  A quad partly behind the
 * camera can project anywhere: it reads the whole image.  A pair that does
 * not "see" the quad (docs/bake-format.md, section 1) reads nothing.
 *
 * Per level.  Level j's lookups are those of micropolygons 2^j times
 * smaller, so its box is the same construction with both axes (and the
 * corner discs, which are ring edges at that step) divided by 2^j; the
 * margins that do not shrink are kept whole (the 5% for interior points,
 * the bulge, the 2 pixels, the occlusion filter's support).  The levels
 * past the finest whose shading points are all probe points (2 centres, 3
 * vertices, with a probe rate that is a multiple of 8; else level 0) have
 * interior points whose axes the probes do not bound: they take that
 * level's box, whose axes are at least twice theirs.  Stored: level 0's
 * box and, for levels 1-3, 4-bit insets of each side from the level
 * before (bake_reads, plan.h: 16 bytes per quad and pair instead of 10),
 * so a paint change below only the wide lookups of the coarse levels
 * leaves the finer levels to the old bake (reuse.c). */
#include "bake/plan.h"

#include "core/checked.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* How far (pixels) a lookup whose ellipse has axes up to `major` and
 * `minor` reaches in a W x H image's pyramid (the halving rule of mip.c):
 * taps over major / 2 either side, bilinear on levels up to
 * ceil(log2 minor). */
static double lookup_reach(uint32_t W, uint32_t H, double major, double minor)
{
    int top = minor > 1.0 ? (int)ceil(log2(minor)) : 0;
    uint32_t w = W, h = H;
    double t = 1.0, spill = 0.0;
    for (int l = 0; l < top && (w > 1 || h > 1); l++) {
        int odd = (w > 1 && (w & 1u)) || (h > 1 && (h & 1u));
        if (odd)
            spill += t;
        w = w > 1 ? w / 2 : 1;
        h = h > 1 ? h / 2 : 1;
        double tx = (double)W / w, ty = (double)H / h;
        t = tx > ty ? tx : ty;
    }
    return 0.5 * major + 1.5 * t + spill;
}

static bake_reads tiles_of(double x0, double y0, double x1, double y1, uint32_t W, uint32_t H,
                           uint32_t cols, uint32_t rows)
{
    bake_reads none = {1, 0, 0, 0, {0}, 0};
    x0 = fmax(x0, 0.0), y0 = fmax(y0, 0.0);
    x1 = fmin(x1, (double)W), y1 = fmin(y1, (double)H);
    if (!(x0 <= x1 && y0 <= y1) || cols == 0 || rows == 0)
        return none;
    uint32_t tx0 = (uint32_t)(x0 / PB_BAKE_TILE), ty0 = (uint32_t)(y0 / PB_BAKE_TILE);
    uint32_t tx1 = (uint32_t)(x1 / PB_BAKE_TILE), ty1 = (uint32_t)(y1 / PB_BAKE_TILE);
    tx1 = tx1 >= cols ? cols - 1 : tx1;
    ty1 = ty1 >= rows ? rows - 1 : ty1;
    tx0 = tx0 > tx1 ? tx1 : tx0;
    ty0 = ty0 > ty1 ? ty1 : ty0;
    return (bake_reads){(uint16_t)tx0, (uint16_t)ty0, (uint16_t)tx1, (uint16_t)ty1, {0}, 0};
}

/* How many tiles `inner` (a box inside `outer`) is inside `outer` on each
 * side, 4 bits each (bake_reads.shrink); 0 where `inner` is empty or not
 * inside, so that the stored box is never smaller than `inner`. */
static uint16_t nested_shrink(bake_reads outer, bake_reads inner)
{
    if (outer.tx0 > outer.tx1 || inner.tx0 > inner.tx1 || inner.tx0 < outer.tx0 ||
        inner.ty0 < outer.ty0 || inner.tx1 > outer.tx1 || inner.ty1 > outer.ty1)
        return 0;
    const unsigned d[4] = {(unsigned)(inner.tx0 - outer.tx0), (unsigned)(inner.ty0 - outer.ty0),
                           (unsigned)(outer.tx1 - inner.tx1), (unsigned)(outer.ty1 - inner.ty1)};
    unsigned s = 0;
    for (unsigned i = 0; i < 4; i++)
        s |= (d[i] < 15u ? d[i] : 15u) << (4 * i);
    return (uint16_t)s;
}

/* Vertices mode: per face and pair, the largest tangent of any face that
 * shares a control vertex with it (into *out, face_count * P). */
static pb_result ring_tangents(const bake_subdiv *bs, float **out, pb_error *err)
{
    const size_t P = bs->pair_count;
    const pb_mesh *m = pb_subdiv_mesh(bs->sd->subdiv);
    float *face = pb_calloc_array(m->face_count * P + 1, sizeof(float));
    float *vert = pb_calloc_array(m->vertex_count * P + 1, sizeof(float));
    float *ring = pb_calloc_array(m->face_count * P + 1, sizeof(float));
    if (!face || !vert || !ring) {
        free(face), free(vert), free(ring);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    for (size_t q = 0; q < bs->quad_count; q++)
        for (size_t p = 0; p < P; p++) {
            float *f = &face[bs->quads[q].face * P + p];
            *f = fmaxf(*f, bs->landings[q * P + p].tangent);
        }
    for (size_t f = 0; f < m->face_count; f++)
        for (uint32_t i = m->face_offsets[f]; i < m->face_offsets[f + 1]; i++)
            for (size_t p = 0; p < P; p++) {
                float *v = &vert[m->face_vertices[i] * P + p];
                *v = fmaxf(*v, face[f * P + p]);
            }
    for (size_t f = 0; f < m->face_count; f++)
        for (uint32_t i = m->face_offsets[f]; i < m->face_offsets[f + 1]; i++)
            for (size_t p = 0; p < P; p++) {
                float *r = &ring[f * P + p];
                *r = fmaxf(*r, vert[m->face_vertices[i] * P + p]);
            }
    free(face);
    free(vert);
    *out = ring;
    return PB_OK;
}

static pb_result subdiv_footprints(const bake_plan *b, bake_subdiv *bs, pb_error *err)
{
    const size_t P = bs->pair_count;
    bs->reads = pb_calloc_array(bs->quad_count * P + 1, sizeof *bs->reads);
    if (!bs->reads)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    float *ring = NULL;
    if (b->o.sample == PB_SAMPLE_VERTICES && P) {
        pb_result r = ring_tangents(bs, &ring, err);
        if (r != PB_OK)
            return r;
    }
    const double pcf = 0.5 * (double)b->scene->options.occlusion_filter + 1.0;
    /* the levels whose shading points are probe points (rate <= 4 centres,
     * <= 8 vertices, with a probe rate that is a multiple of 8) need no
     * margin for interior derivatives; finer levels have footprints 8
     * times narrower than level 0's */
    const double sigma = b->o.probe_rate % 8 == 0 ? 1.05 : 1.5;
    /* the finest level whose shading points are all probe points: its
     * footprint bounds the finer levels', at least twice narrower */
    const uint32_t finest_probed = b->o.probe_rate % 8 != 0            ? 0u
                                   : b->o.sample == PB_SAMPLE_VERTICES ? 3u
                                                                       : 2u;
    size_t pair = 0;
    for (size_t pose = 0; pose < bs->sd->pose_count; pose++)
        for (size_t vi = 0; vi < bs->sd->poses[pose].view_count; vi++, pair++) {
            const pb_scene_view *view = &bs->sd->poses[pose].views[vi];
            const uint32_t W = view->width, H = view->height;
            for (size_t q = 0; q < bs->quad_count; q++) {
                const pb_bake_landing *land = &bs->landings[q * P + pair];
                bake_reads *rd = &bs->reads[q * P + pair];
                *rd = (bake_reads){1, 0, 0, 0, {0}, 0};
                if (bs->quads[q].k < 0 || !land->seen)
                    continue;
                if (land->behind || !land->in_front) {
                    *rd = tiles_of(0, 0, W, H, W, H, bs->tile_cols[pair], bs->tile_rows[pair]);
                    rd->seen = 1;
                    continue;
                }
                double major = sigma * land->major, minor = sigma * land->minor;
                if (ring) {
                    double disc = sigma * ring[bs->quads[q].face * P + pair];
                    major = fmax(major, disc);
                    minor = fmax(minor, disc);
                }
                const double margin = land->major / 8.0 + pcf + 2.0;
                for (uint32_t j = 0; j < PB_BAKE_READ_LEVELS; j++) {
                    const double step = ldexp(1.0, -(int)(j < finest_probed ? j : finest_probed));
                    const double R = lookup_reach(W, H, major * step, minor * step) + margin;
                    bake_reads box =
                        tiles_of(land->x0 - R, land->y0 - R, land->x1 + R, land->y1 + R, W, H,
                                 bs->tile_cols[pair], bs->tile_rows[pair]);
                    if (j == 0)
                        *rd = box;
                    else
                        rd->shrink[j - 1] = nested_shrink(pb_bake_reads_level(*rd, j - 1), box);
                }
                rd->seen = 1;
            }
        }
    free(ring);
    free(bs->landings); /* only the reads are kept */
    bs->landings = NULL;
    return PB_OK;
}

pb_result pb_bake_plan_footprints(bake_plan *plan, pb_error *err)
{
    for (size_t s = 0; s < plan->sub_count; s++) {
        pb_result r = subdiv_footprints(plan, &plan->subs[s], err);
        if (r != PB_OK)
            return r;
    }
    return PB_OK;
}

void pb_bake_plan_drop_reads(bake_plan *plan)
{
    for (size_t s = 0; s < plan->sub_count; s++) {
        free(plan->subs[s].reads);
        plan->subs[s].reads = NULL;
    }
}
