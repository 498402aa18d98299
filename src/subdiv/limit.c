/* Limit masks at a corner of a face, and at hubs; see limit.h.
 *
 * Nothing here needs an ordering of faces around a vertex that covers the
 * whole vertex: limit stencils are found by walking from the face across
 * manifold, smooth edges (pb_walk_around), which stays correct on
 * non-manifold meshes, where OpenSubdiv has made every non-manifold feature
 * infinitely sharp.  A fan's arrays are the caller's: on the stack, of
 * PB_MAX_FAN faces, for one corner; of the sector's size at a hub, where a
 * sector is read once per level and each face's corner is taken from what
 * was kept of it (the masks' sums, rotated to the face). */
#include "subdiv/limit.h"
#include "subdiv/dart.h"
#include "subdiv/patch.h"
#include "subdiv/refine.h"

#include <math.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* The fan of faces around v that contains `face`, bounded by sharp edges or
 * closed: edges[0..edge_count) and faces[0..face_count), counter-clockwise,
 * face i between edges i and i+1 (edges[face_count] == edges[0] when closed).
 * `face` is at index *face_index.  Returns false if the fan has more faces
 * than out->capacity. */
_Static_assert((int)PB_MAX_FAN <= (int)PB_DART_MAX_VALENCE, "dart rings fit fans");
typedef struct fan {
    uint32_t *faces, *corners, *edges; /* room for `capacity` faces */
    uint32_t capacity, face_count, face_index;
    bool closed;
    /* corner_levels' workspace, 2 capacity + 2 points each and capacity
     * values, or NULL where no corner's levels are taken */
    double (*ring)[3], (*next)[3], *fc;
} fan;

/* A fan of at most PB_MAX_FAN faces, on the stack. */
typedef struct fan_storage {
    uint32_t faces[PB_MAX_FAN], corners[PB_MAX_FAN], edges[PB_MAX_FAN + 1];
    double ring[2 * PB_MAX_FAN + 2][3], next[2 * PB_MAX_FAN + 2][3], fc[PB_MAX_FAN];
} fan_storage;

static fan stored_fan(fan_storage *s)
{
    return (fan){.faces = s->faces,
                 .corners = s->corners,
                 .edges = s->edges,
                 .capacity = PB_MAX_FAN,
                 .ring = s->ring,
                 .next = s->next,
                 .fc = s->fc};
}

static bool build_fan(const pb_level *l, uint32_t face, uint32_t corner, bool cross_sharp, fan *out)
{
    uint32_t v = pb_level_face_vert(l, face, corner);
    /* Walk clockwise (across leading edges) to the start of the fan. */
    uint32_t f = face, k = corner, steps = 0;
    out->closed = false;
    for (;;) {
        uint32_t g, gk, far;
        uint32_t e = pb_level_lead_edge(l, f, k);
        if (!pb_walk_around(l, v, f, e, cross_sharp, &g, &gk, &far))
            break;
        if (g == face) {
            out->closed = true;
            break;
        }
        f = g;
        k = gk;
        if (++steps >= out->capacity)
            return false;
    }
    /* Then counter-clockwise, across trailing edges. */
    out->face_count = 0;
    out->face_index = 0;
    for (;;) {
        if (out->face_count >= out->capacity)
            return false;
        if (f == face)
            out->face_index = out->face_count;
        out->faces[out->face_count] = f;
        out->corners[out->face_count] = k;
        out->edges[out->face_count] = pb_level_lead_edge(l, f, k);
        out->face_count++;
        uint32_t g, gk, far;
        uint32_t e = pb_level_trail_edge(l, f, k);
        out->edges[out->face_count] = e;
        if (!pb_walk_around(l, v, f, e, cross_sharp, &g, &gk, &far))
            break;
        if (out->closed && g == out->faces[0])
            break;
        f = g;
        k = gk;
    }
    return true;
}

bool pb_limit_ready(const pb_level *l, uint32_t face, uint32_t corner)
{
    uint32_t v = pb_level_face_vert(l, face, corner);
    bool semi;
    (void)pb_vertex_sharp_edges(l, v, &semi);
    if (semi)
        return false;
    for (uint32_t i = l->vert_face_offsets[v]; i < l->vert_face_offsets[v + 1]; i++)
        if (pb_level_face_size(l, l->vert_faces[i]) != 4)
            return false;
    return true;
}

static void cross(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static void normalize(double n[3])
{
    double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (len > 0.0) {
        n[0] /= len;
        n[1] /= len;
        n[2] /= len;
    }
}

static void axpy(double *y, double a, const double *x)
{
    y[0] += a * x[0];
    y[1] += a * x[1];
    y[2] += a * x[2];
}

/* Smooth-rule tangent along edge `along` of a closed fan of n quads
 * (Sdc assignSmoothLimitTangentMasks, rotated), in unit parameter scale. */
static void smooth_tangent(const pb_level *l, uint32_t v, const fan *fn, uint32_t along,
                           double t[3])
{
    uint32_t n = fn->face_count;
    t[0] = t[1] = t[2] = 0.0;
    double theta = 2.0 * M_PI / n;
    double lambda =
        5.0 / 16.0 + (cos(theta) + cos(0.5 * theta) * sqrt(2.0 * (9.0 + cos(theta)))) / 16.0;
    double face_scale = 1.0 / (4.0 * lambda - 1.0); /* 1 for n = 4 */
    for (uint32_t i = 0; i < n; i++) {
        uint32_t r = (i + n - along) % n;
        double ci = cos(r * theta), ci1 = cos((r + 1) * theta);
        axpy(t, 4.0 * ci, pb_level_pos(l, pb_level_edge_other(l, fn->edges[i], v)));
        axpy(t, face_scale * (ci + ci1),
             pb_level_pos(l, pb_level_face_vert(l, fn->faces[i], fn->corners[i] + 2)));
    }
    /* Scale so that a regular vertex gives the B-spline derivative. */
    t[0] /= 12.0;
    t[1] /= 12.0;
    t[2] /= 12.0;
}

/* The cross tangent of a crease span of k >= 3 faces, `fn` (v, its sharp
 * edges' far ends e_0 and e_k, interior edges e_1..e_k-1, face far points
 * d_0..d_k-1).  Sdc's tangent masks for that case are those of Biermann et
 * al.'s modified boundary rules, not of plain Catmull-Clark, so the cross
 * tangent is taken from the span's own subdivision matrix: its dominant
 * eigenvalue below 1 is the smooth rule's at valence 2k,
 * mu = (5 + c + sqrt((5 + c)^2 - 16)) / 16 with c = cos(pi/k), above the
 * crease's own 1/2, and the limit surface leaves v along crease x (w . x),
 * w the left eigenvector of mu.  On the interior points w is a sine wave
 * that vanishes on the sharp edges: s_i = sin(i pi/k) on e_i and
 * (s_i + s_i+1) / (4 (4 mu - 1)) on d_i; on e_0 and e_k it is what the
 * crease rows of the matrix leave, and on v minus the sum of the rest (so
 * the sum runs over the points' offsets from v).  The weights are closed
 * forms of O(1) conditioning at every valence; iterating the matrix instead
 * converges as the ratio of its two largest such eigenvalues, 1 - O(1/k^2),
 * and 400 steps left a 100-face span 0.018 rad off. */
static void crease_cross_tangent(const pb_level *l, const fan *fn, uint32_t v, double across[3])
{
    uint32_t k = fn->face_count;
    double theta = M_PI / k, c = cos(theta);
    double mu = (5.0 + c + sqrt((5.0 + c) * (5.0 + c) - 16.0)) / 16.0;
    double face_weight = 1.0 / (4.0 * (4.0 * mu - 1.0));
    /* w on e_0 and e_k (equal by symmetry) from the rows of e_0, e_k and
     * v: (mu - 1/2) w_e = w_v / 8 + g_0 / 4 and (mu - 3/4) w_v = 2 w_e / 2
     * + sum_i s_i / 4 + sum_j g_j / 4, with g_j = 4 mu w_d_j the weight
     * the face point f_j passes on. */
    double sine_sum = 0.0;
    for (uint32_t i = 1; i < k; i++)
        sine_sum += sin(i * theta);
    double g0 = 4.0 * mu * face_weight * sin(theta);
    double rest = 0.25 * sine_sum * (1.0 + 8.0 * mu * face_weight);
    double half = mu - 0.5;
    double w_v = (g0 / (4.0 * half) + rest) / ((mu - 0.75) - 1.0 / (8.0 * half));
    double w_e = (w_v / 8.0 + g0 / 4.0) / half;
    const double *pv = pb_level_pos(l, v);
    across[0] = across[1] = across[2] = 0.0;
    for (uint32_t i = 0; i <= k; i++) {
        double w = (i == 0 || i == k) ? w_e : sin(i * theta);
        const double *e = pb_level_pos(l, pb_level_edge_other(l, fn->edges[i], v));
        for (int q = 0; q < 3; q++)
            across[q] += w * (e[q] - pv[q]);
    }
    for (uint32_t i = 0; i < k; i++) {
        double w = (sin(i * theta) + sin((i + 1) * theta)) * face_weight;
        const double *d = pb_level_pos(l, pb_level_face_vert(l, fn->faces[i], fn->corners[i] + 2));
        for (int q = 0; q < 3; q++)
            across[q] += w * (d[q] - pv[q]);
    }
}

/* The points of a corner's sector (v, e_0..e_k, d_0..d_k-1, in fn->ring)
 * relative to v after `levels` levels with v fixed.  Every edge of the
 * sector moves by exactly 1/2 per level, so the points are scaled by 2 each
 * level, and the face's normal is that of its own two edges after those
 * levels (see corner_limit). */
static void corner_levels(const pb_level *l, const fan *fn, uint32_t v, int levels)
{
    uint32_t k = fn->face_count;
    double(*ring)[3] = fn->ring, (*next)[3] = fn->next, *fc = fn->fc;
    /* Layout: [0] = v, [1 .. k+1] = e_0..e_k, [k+2 .. 2k+1] = d_0..d_k-1. */
    memcpy(ring[0], pb_level_pos(l, v), sizeof ring[0]);
    for (uint32_t i = 0; i <= k; i++)
        memcpy(ring[1 + i], pb_level_pos(l, pb_level_edge_other(l, fn->edges[i], v)),
               sizeof ring[0]);
    for (uint32_t i = 0; i < k; i++)
        memcpy(ring[k + 2 + i],
               pb_level_pos(l, pb_level_face_vert(l, fn->faces[i], fn->corners[i] + 2)),
               sizeof ring[0]);
    uint32_t count = 2 * k + 2;
    for (uint32_t i = count; i-- > 0;)
        for (int c = 0; c < 3; c++)
            ring[i][c] -= ring[0][c];
    for (int it = 0; it < levels; it++) {
        for (int c = 0; c < 3; c++) {
            for (uint32_t j = 0; j < k; j++)
                fc[j] = 0.25 * (ring[0][c] + ring[1 + j][c] + ring[2 + j][c] + ring[k + 2 + j][c]);
            next[0][c] = ring[0][c];
            next[1][c] = 0.5 * (ring[0][c] + ring[1][c]);
            next[k + 1][c] = 0.5 * (ring[0][c] + ring[k + 1][c]);
            for (uint32_t i = 1; i < k; i++)
                next[1 + i][c] = 0.25 * (ring[0][c] + ring[1 + i][c]) + 0.25 * (fc[i - 1] + fc[i]);
            for (uint32_t j = 0; j < k; j++)
                next[k + 2 + j][c] = fc[j];
        }
        for (uint32_t i = 0; i < count; i++)
            for (int c = 0; c < 3; c++)
                ring[i][c] = 2.0 * next[i][c];
    }
}

/* Limit position and (unoriented, unless N is NULL) normal of a dart; `fn`
 * is its closed fan (see subdiv/dart.h). */
static void dart_limit(const pb_level *l, uint32_t v, const fan *fn, double P[3], double N[3])
{
    uint32_t n = fn->face_count, s = 0;
    for (uint32_t i = 0; i < n; i++)
        if (l->edge_sharpness[fn->edges[i]] > 0.0f)
            s = i;
    const double *pts[2 * PB_MAX_FAN + 1];
    pts[0] = pb_level_pos(l, v);
    for (uint32_t j = 0; j < n; j++) {
        uint32_t i = (s + j) % n;
        pts[1 + j] = pb_level_pos(l, pb_level_edge_other(l, fn->edges[i], v));
        pts[1 + n + j] = pb_level_pos(l, pb_level_face_vert(l, fn->faces[i], fn->corners[i] + 2));
    }
    pb_dart_limit(n, pts, P, N);
}

/* A valence-2 interior vertex: its 1-ring matrix has eigenvalues 1/4 (e_0 -
 * e_1), 1/4 (d_0 - d_1) and -1/4 (e_0 + e_1 - 2v), so the limit surface has
 * no tangent plane there in general (the last mode flips sign every level).
 * The normal given is that of the two 1/4 modes, the plane the surface has
 * when the third coefficient lies in it (a vertex on a straight edge). */
static void valence2_normal(const pb_level *l, uint32_t v, const fan *fn, double N[3])
{
    uint32_t i = fn->face_index, o = 1 - i;
    const double *lead = pb_level_pos(l, pb_level_edge_other(l, fn->edges[i], v));
    const double *trail = pb_level_pos(l, pb_level_edge_other(l, fn->edges[i + 1], v));
    const double *own = pb_level_pos(l, pb_level_face_vert(l, fn->faces[i], fn->corners[i] + 2));
    const double *other = pb_level_pos(l, pb_level_face_vert(l, fn->faces[o], fn->corners[o] + 2));
    double a[3], b[3];
    for (int c = 0; c < 3; c++) {
        a[c] = lead[c] - trail[c];
        b[c] = own[c] - other[c];
    }
    cross(a, b, N);
}

/* The smooth rule (and a dart's, whose fan goes across its one sharp edge)
 * at a vertex with the closed fan `fn` of n >= 2 faces. */
/* The smooth rule's limit position, added to P (zero on entry). */
static void smooth_position(const pb_level *l, uint32_t v, const fan *fn, double P[3])
{
    uint32_t n = fn->face_count;
    double fw = n == 4 ? 1.0 / 36.0 : 1.0 / ((double)n * (n + 5.0));
    double ew = n == 4 ? 1.0 / 9.0 : 4.0 * fw;
    double vw = n == 4 ? 4.0 / 9.0 : 1.0 - n * (ew + fw);
    axpy(P, vw, pb_level_pos(l, v));
    for (uint32_t i = 0; i < n; i++) {
        axpy(P, ew, pb_level_pos(l, pb_level_edge_other(l, fn->edges[i], v)));
        axpy(P, fw, pb_level_pos(l, pb_level_face_vert(l, fn->faces[i], fn->corners[i] + 2)));
    }
}

static void smooth_limit(const pb_level *l, uint32_t v, int rule, const fan *fn, double P[3],
                         double d_lead[3], double d_trail[3], double N[3])
{
    uint32_t n = fn->face_count;
    smooth_position(l, v, fn, P);
    if (n == 2) {
        /* The smooth position mask is exact at valence 2 too (it is a
         * left eigenvector of that ring's matrix); the tangent masks'
         * scale 1/(4 lambda - 1) is not defined there. */
        valence2_normal(l, v, fn, N);
        if (rule == PB_RULE_DART)
            dart_limit(l, v, fn, P, NULL);
    } else {
        smooth_tangent(l, v, fn, fn->face_index, d_lead);
        smooth_tangent(l, v, fn, (fn->face_index + 1) % n, d_trail);
        cross(d_lead, d_trail, N);
        if (rule == PB_RULE_DART) {
            double smooth_n[3] = {N[0], N[1], N[2]};
            dart_limit(l, v, fn, P, N);
            if (N[0] * smooth_n[0] + N[1] * smooth_n[1] + N[2] * smooth_n[2] < 0.0)
                for (int c = 0; c < 3; c++)
                    N[c] = -N[c];
            /* Tangents: the smooth ones, into the dart's tangent plane. */
            double nn = N[0] * N[0] + N[1] * N[1] + N[2] * N[2];
            if (nn > 0.0) {
                double a = (d_lead[0] * N[0] + d_lead[1] * N[1] + d_lead[2] * N[2]) / nn;
                double b = (d_trail[0] * N[0] + d_trail[1] * N[1] + d_trail[2] * N[2]) / nn;
                axpy(d_lead, -a, N);
                axpy(d_trail, -b, N);
            }
        }
    }
}

/* The crease rule at a vertex whose open fan `fn` (bounded by the crease's
 * two sharp edges) holds the face. */
static void crease_limit(const pb_level *l, uint32_t v, const fan *fn, double P[3],
                         double d_lead[3], double d_trail[3], double N[3])
{
    const double *pv = pb_level_pos(l, v);
    /* The crease's two sharp edges: the ends of this fan, and the limit
     * curve between them; tangents of the span holding the face. */
    uint32_t k = fn->face_count;
    const double *a = pb_level_pos(l, pb_level_edge_other(l, fn->edges[0], v));
    const double *b = pb_level_pos(l, pb_level_edge_other(l, fn->edges[k], v));
    double along[3], across[3] = {0, 0, 0};
    for (int c = 0; c < 3; c++) {
        P[c] = (2.0 / 3.0) * pv[c] + (1.0 / 6.0) * (a[c] + b[c]);
        along[c] = 0.5 * (a[c] - b[c]);
    }
    if (k == 1) {
        /* One face between the two sharp edges (a valence-1 boundary
         * corner under edge-only, or one side of a crease): the sector's
         * matrix has a Jordan block at 1/4, the curvature mode of the
         * crease feeding the face's far point, so the face's normals turn
         * toward the crease curve's osculating plane as 1/level (Bfr's at
         * 2^-k inside: angle x k about constant).  That plane, spanned by
         * the crease tangent and a + b - 2v (Sdc's mask), is the limit;
         * its sign follows the curvature, so it is oriented by the face. */
        for (int c = 0; c < 3; c++)
            across[c] = 3.0 * (a[c] + b[c]) - 6.0 * pv[c];
    } else if (k == 2) {
        axpy(across, -4.0 / 6.0, pv);
        axpy(across, -1.0 / 6.0, a);
        axpy(across, -1.0 / 6.0, b);
        axpy(across, 4.0 / 6.0, pb_level_pos(l, pb_level_edge_other(l, fn->edges[1], v)));
        axpy(across, 1.0 / 6.0,
             pb_level_pos(l, pb_level_face_vert(l, fn->faces[0], fn->corners[0] + 2)));
        axpy(across, 1.0 / 6.0,
             pb_level_pos(l, pb_level_face_vert(l, fn->faces[1], fn->corners[1] + 2)));
    } else {
        double theta = M_PI / k, ct = cos(theta), st = sin(theta);
        double denom = 1.0 / (k * (3.0 + ct));
        double R = (ct + 1.0) / st;
        axpy(across, 4.0 * R * (ct - 1.0) * denom, pv);
        axpy(across, -R * (1.0 + 2.0 * ct) * denom, a);
        axpy(across, -R * (1.0 + 2.0 * ct) * denom, b);
        for (uint32_t i = 0; i < k; i++) {
            double si = sin(i * theta), si1 = sin((i + 1) * theta);
            if (i > 0)
                axpy(across, 4.0 * si * denom,
                     pb_level_pos(l, pb_level_edge_other(l, fn->edges[i], v)));
            axpy(across, (si + si1) * denom,
                 pb_level_pos(l, pb_level_face_vert(l, fn->faces[i], fn->corners[i] + 2)));
        }
    }
    cross(along, across, N);
    if (k == 1) {
        const double *d = pb_level_pos(l, pb_level_face_vert(l, fn->faces[0], fn->corners[0] + 2));
        double inward[3], side[3];
        for (int c = 0; c < 3; c++)
            inward[c] = d[c] - pv[c];
        cross(along, inward, side);
        if (N[0] * side[0] + N[1] * side[1] + N[2] * side[2] < 0.0)
            for (int c = 0; c < 3; c++)
                N[c] = -N[c];
    }
    if (k > 2) {
        /* Orient like the normal of Sdc's (Biermann et al.'s) masks. */
        double sdc_normal[3] = {N[0], N[1], N[2]};
        crease_cross_tangent(l, fn, v, across);
        cross(along, across, N);
        if (N[0] * sdc_normal[0] + N[1] * sdc_normal[1] + N[2] * sdc_normal[2] < 0.0)
            for (int c = 0; c < 3; c++)
                N[c] = -N[c];
    }
    if (k == 2 && fn->face_index == 0) {
        memcpy(d_lead, along, sizeof along);
        memcpy(d_trail, across, sizeof across);
    } else if (k == 2) {
        for (int c = 0; c < 3; c++)
            d_trail[c] = -along[c];
        memcpy(d_lead, across, sizeof across);
    }
}

/* The corner rule, and every vertex the other rules do not take: `fn` is
 * the face's sector when have_fan. */
static void corner_limit(const pb_level *l, uint32_t v, bool have_fan, const fan *fn,
                         int level_index, double P[3], const double d_lead[3],
                         const double d_trail[3], double N[3])
{
    const double *pv = pb_level_pos(l, v);
    /* A corner: the limit curves of the sharp edges bounding the face's
     * sector leave the vertex along those edges.  With several faces in
     * the sector each face's normal is that of its own two edges after
     * PB_SHARP_CORNER_LEVEL levels, as OpenSubdiv evaluates it (Far's
     * Gregory end cap at a sharp corner points its edge derivatives at
     * the neighbouring patch corners, "approximating these for now",
     * catmarkPatchBuilder.cpp, and Bfr refines to that level).  The
     * exact limit differs: the sector's matrix has a Jordan block at 1/2
     * (boundary edges and interior modes share the eigenvalue), so every
     * face's edge directions turn toward the sum of the two boundary
     * tangents as 1/level and all faces end in the plane of the boundary
     * tangents, a plane reached only absurdly deep (2^-1000 of the face
     * leaves 0.15 rad) and ill-conditioned where the boundary is straight.
     * OpenSubdiv's value is the one its surface shows around the vertex. */
    memcpy(P, pv, 3 * sizeof(double));
    if (have_fan && !fn->closed) {
        double ea[3], eb[3];
        const double *a = pb_level_pos(l, pb_level_edge_other(l, fn->edges[0], v));
        const double *b = pb_level_pos(l, pb_level_edge_other(l, fn->edges[fn->face_count], v));
        for (int c = 0; c < 3; c++) {
            ea[c] = a[c] - pv[c];
            eb[c] = b[c] - pv[c];
        }
        cross(ea, eb, N);
        if (fn->face_count > 1) {
            int levels = PB_SHARP_CORNER_LEVEL - level_index;
            corner_levels(l, fn, v, levels > 0 ? levels : 0);
            cross(fn->ring[1 + fn->face_index], fn->ring[2 + fn->face_index], N);
            /* Same side as the face's own corner. */
            double own[3];
            cross(d_lead, d_trail, own);
            if (N[0] * own[0] + N[1] * own[1] + N[2] * own[2] < 0.0)
                for (int c = 0; c < 3; c++)
                    N[c] = -N[c];
        }
    } else {
        cross(d_lead, d_trail, N);
    }
}

/* P zeroed, the derivatives set to the face's own edges at the corner. */
static void start_corner(const pb_level *l, uint32_t face, uint32_t corner, double P[3],
                         double d_lead[3], double d_trail[3])
{
    const double *pv = pb_level_pos(l, pb_level_face_vert(l, face, corner));
    const double *next = pb_level_pos(l, pb_level_face_vert(l, face, corner + 1));
    const double *prev = pb_level_pos(l, pb_level_face_vert(l, face, corner + 3));
    memset(P, 0, 3 * sizeof(double));
    for (int c = 0; c < 3; c++) {
        d_lead[c] = next[c] - pv[c];
        d_trail[c] = prev[c] - pv[c];
    }
}

/* pb_limit_eval with the vertex's Sdc rule known. */
static void limit_with_rule(const pb_level *l, uint32_t face, uint32_t corner, int level_index,
                            int rule, double P[3], double d_lead[3], double d_trail[3], double N[3])
{
    uint32_t v = pb_level_face_vert(l, face, corner);
    fan_storage storage;
    fan fn = stored_fan(&storage);
    /* A dart's fan goes across its one sharp edge: it takes the smooth masks. */
    bool have_fan = build_fan(l, face, corner, rule == PB_RULE_DART, &fn);
    start_corner(l, face, corner, P, d_lead, d_trail);
    if ((rule == PB_RULE_SMOOTH || rule == PB_RULE_DART) && have_fan && fn.closed &&
        fn.face_count >= 2)
        smooth_limit(l, v, rule, &fn, P, d_lead, d_trail, N);
    else if (rule == PB_RULE_CREASE && have_fan && !fn.closed)
        crease_limit(l, v, &fn, P, d_lead, d_trail, N);
    else
        corner_limit(l, v, have_fan, &fn, level_index, P, d_lead, d_trail, N);
    normalize(N);
}

void pb_limit_eval(const pb_level *l, uint32_t face, uint32_t corner, int level_index, double P[3],
                   double d_lead[3], double d_trail[3], double N[3])
{
    uint32_t v = pb_level_face_vert(l, face, corner);
    bool semi;
    int sharp = pb_vertex_sharp_edges(l, v, &semi);
    limit_with_rule(l, face, corner, level_index, pb_vertex_rule(l->vert_sharpness[v], sharp), P,
                    d_lead, d_trail, N);
}

/* How a sector of a hub is evaluated (pb_hub_limit_create). */
enum hub_kind {
    HUB_PER_FACE, /* at most PB_MAX_FAN faces: limit_with_rule */
    HUB_SMOOTH,   /* P and the tangents' Fourier sums */
    HUB_CREASE,   /* P and N */
    HUB_CORNER,   /* the sector's points after the corner levels */
    HUB_OWN       /* P the vertex, N that of the face's own edges */
};

typedef struct hub_sector {
    enum hub_kind kind;
    fan fn;
    double P[3], N[3];
    double cos_sum[3], sin_sum[3]; /* HUB_SMOOTH */
} hub_sector;

struct pb_hub_limit {
    uint32_t vertex;
    int rule, level_index;
    bool ready;
    uint32_t *sector_of, *slot; /* per face of the level: its sector, its place in it */
    hub_sector *sectors;
};

/* The smooth tangent along edge `along` of a big closed fan is
 * sum_i cos((i - along) theta) x_i (smooth_tangent), that is
 * cos(along theta) sum_i cos(i theta) x_i + sin(along theta) sum_i
 * sin(i theta) x_i: two sums over the fan, then O(1) per face. */
static void fourier_sums(const pb_level *l, uint32_t v, hub_sector *s)
{
    const fan *fn = &s->fn;
    uint32_t n = fn->face_count;
    double theta = 2.0 * M_PI / n;
    double lambda =
        5.0 / 16.0 + (cos(theta) + cos(0.5 * theta) * sqrt(2.0 * (9.0 + cos(theta)))) / 16.0;
    double face_scale = 1.0 / (4.0 * lambda - 1.0);
    for (uint32_t i = 0; i < n; i++) {
        double ci = cos(i * theta), ci1 = cos((i + 1) * theta);
        double si = sin(i * theta), si1 = sin((i + 1) * theta);
        const double *e = pb_level_pos(l, pb_level_edge_other(l, fn->edges[i], v));
        const double *d = pb_level_pos(l, pb_level_face_vert(l, fn->faces[i], fn->corners[i] + 2));
        axpy(s->cos_sum, 4.0 * ci, e);
        axpy(s->cos_sum, face_scale * (ci + ci1), d);
        axpy(s->sin_sum, 4.0 * si, e);
        axpy(s->sin_sum, face_scale * (si + si1), d);
    }
}

static void rotated_tangent(const hub_sector *s, uint32_t along, double t[3])
{
    double a = along * (2.0 * M_PI / s->fn.face_count), c = cos(a), sn = sin(a);
    for (int k = 0; k < 3; k++)
        t[k] = (c * s->cos_sum[k] + sn * s->sin_sum[k]) / 12.0;
}

/* A big sector's fan, in arrays of its own size, and what its kind keeps. */
static bool prepare_sector(const pb_level *l, const pb_hub_limit *h, const fan *scratch,
                           pb_arena *arena, hub_sector *s)
{
    uint32_t k = scratch->face_count;
    s->fn = *scratch;
    s->fn.capacity = k;
    s->fn.face_index = 0;
    s->fn.faces = pb_arena_alloc(arena, sizeof(uint32_t) * k);
    s->fn.corners = pb_arena_alloc(arena, sizeof(uint32_t) * k);
    s->fn.edges = pb_arena_alloc(arena, sizeof(uint32_t) * (k + 1));
    if (!s->fn.faces || !s->fn.corners || !s->fn.edges)
        return false;
    memcpy(s->fn.faces, scratch->faces, sizeof(uint32_t) * k);
    memcpy(s->fn.corners, scratch->corners, sizeof(uint32_t) * k);
    memcpy(s->fn.edges, scratch->edges, sizeof(uint32_t) * (k + 1));
    uint32_t v = h->vertex;
    bool closed = s->fn.closed;
    if ((h->rule == PB_RULE_SMOOTH) && closed) {
        s->kind = HUB_SMOOTH;
        smooth_position(l, v, &s->fn, s->P);
        fourier_sums(l, v, s);
        return true;
    }
    if (closed) {
        /* corner_limit without its sector's edges, and a dart's matrix is
         * not analysed beyond PB_DART_MAX_VALENCE (dart.h) */
        s->kind = HUB_OWN;
        return true;
    }
    if (h->rule == PB_RULE_CREASE) {
        /* With more than two faces crease_limit leaves the derivatives to
         * the face's edges, and reads no face of its own. */
        double d_lead[3], d_trail[3];
        s->kind = HUB_CREASE;
        crease_limit(l, v, &s->fn, s->P, d_lead, d_trail, s->N);
        return true;
    }
    s->fn.ring = pb_arena_alloc(arena, sizeof(double[3]) * (2 * (size_t)k + 2));
    s->fn.next = pb_arena_alloc(arena, sizeof(double[3]) * (2 * (size_t)k + 2));
    s->fn.fc = pb_arena_alloc(arena, sizeof(double) * k);
    if (!s->fn.ring || !s->fn.next || !s->fn.fc)
        return false;
    s->kind = HUB_CORNER;
    int levels = PB_SHARP_CORNER_LEVEL - h->level_index;
    corner_levels(l, &s->fn, v, levels > 0 ? levels : 0);
    return true;
}

/* Splits the faces around h->vertex into sectors, then prepares the big
 * ones, built again from their first face (a sector's place is known only
 * once all are found, and most hubs have one). */
static bool find_sectors(const pb_level *l, pb_hub_limit *h, pb_arena *arena)
{
    uint32_t v = h->vertex, first = l->vert_face_offsets[v];
    uint32_t valence = l->vert_face_offsets[v + 1] - first, count = 0;
    bool cross_sharp = h->rule == PB_RULE_DART;
    h->sector_of = pb_arena_alloc(arena, sizeof(uint32_t) * (l->face_count ? l->face_count : 1));
    h->slot = pb_arena_alloc(arena, sizeof(uint32_t) * (l->face_count ? l->face_count : 1));
    uint32_t *starts = pb_arena_alloc(arena, sizeof(uint32_t) * (valence ? valence : 1));
    fan scratch = {.faces = pb_arena_alloc(arena, sizeof(uint32_t) * (valence + 1)),
                   .corners = pb_arena_alloc(arena, sizeof(uint32_t) * (valence + 1)),
                   .edges = pb_arena_alloc(arena, sizeof(uint32_t) * (valence + 2)),
                   .capacity = valence + 1};
    if (!h->sector_of || !h->slot || !starts || !scratch.faces || !scratch.corners ||
        !scratch.edges)
        return false;
    memset(h->sector_of, 0xff, sizeof(uint32_t) * l->face_count);
    for (uint32_t i = first; i < first + valence; i++) {
        uint32_t f = l->vert_faces[i];
        if (h->sector_of[f] != PB_INVALID_INDEX)
            continue;
        uint32_t corner = pb_level_face_corner(l, f, v);
        if (corner == PB_INVALID_INDEX || !build_fan(l, f, corner, cross_sharp, &scratch))
            continue; /* left to pb_limit_eval */
        for (uint32_t j = 0; j < scratch.face_count; j++) {
            h->sector_of[scratch.faces[j]] = count;
            h->slot[scratch.faces[j]] = j;
        }
        starts[count++] = f;
    }
    h->sectors = pb_arena_alloc(arena, sizeof(hub_sector) * (count ? count : 1));
    if (!h->sectors)
        return false;
    for (uint32_t i = 0; i < count; i++) {
        hub_sector *s = &h->sectors[i];
        s->kind = HUB_PER_FACE;
        uint32_t f = starts[i];
        /* the same walk as above, so the same places */
        if (!build_fan(l, f, pb_level_face_corner(l, f, v), cross_sharp, &scratch))
            return false;
        if (scratch.face_count > PB_MAX_FAN && !prepare_sector(l, h, &scratch, arena, s))
            return false;
    }
    return true;
}

pb_hub_limit *pb_hub_limit_create(const pb_level *l, uint32_t vertex, int level_index,
                                  pb_arena *arena)
{
    pb_hub_limit *h = pb_arena_alloc(arena, sizeof *h);
    if (!h)
        return NULL;
    bool semi;
    int sharp = pb_vertex_sharp_edges(l, vertex, &semi);
    h->vertex = vertex;
    h->rule = pb_vertex_rule(l->vert_sharpness[vertex], sharp);
    h->level_index = level_index;
    h->ready = !semi;
    for (uint32_t i = l->vert_face_offsets[vertex];
         h->ready && i < l->vert_face_offsets[vertex + 1]; i++)
        h->ready = pb_level_face_size(l, l->vert_faces[i]) == 4;
    if (h->ready && !find_sectors(l, h, arena))
        return NULL;
    return h;
}

bool pb_hub_limit_ready(const pb_hub_limit *h)
{
    return h->ready;
}

void pb_hub_limit_eval(const pb_hub_limit *h, const pb_level *l, uint32_t face, uint32_t corner,
                       double P[3], double d_lead[3], double d_trail[3], double N[3])
{
    uint32_t sector = h->sector_of[face];
    if (sector == PB_INVALID_INDEX) {
        pb_limit_eval(l, face, corner, h->level_index, P, d_lead, d_trail, N);
        return;
    }
    const hub_sector *s = &h->sectors[sector];
    uint32_t j = h->slot[face];
    if (s->kind == HUB_PER_FACE || s->fn.corners[j] != corner) {
        limit_with_rule(l, face, corner, h->level_index, h->rule, P, d_lead, d_trail, N);
        return;
    }
    start_corner(l, face, corner, P, d_lead, d_trail);
    switch (s->kind) {
    case HUB_SMOOTH:
        memcpy(P, s->P, sizeof s->P);
        rotated_tangent(s, j, d_lead);
        rotated_tangent(s, (j + 1) % s->fn.face_count, d_trail);
        cross(d_lead, d_trail, N);
        break;
    case HUB_CREASE:
        memcpy(P, s->P, sizeof s->P);
        memcpy(N, s->N, sizeof s->N);
        break;
    case HUB_CORNER: {
        /* corner_limit's sector normal, oriented by the face's own corner */
        double own[3];
        memcpy(P, pb_level_pos(l, h->vertex), 3 * sizeof(double));
        cross(s->fn.ring[1 + j], s->fn.ring[2 + j], N);
        cross(d_lead, d_trail, own);
        if (N[0] * own[0] + N[1] * own[1] + N[2] * own[2] < 0.0)
            for (int c = 0; c < 3; c++)
                N[c] = -N[c];
        break;
    }
    default:
        memcpy(P, pb_level_pos(l, h->vertex), 3 * sizeof(double));
        cross(d_lead, d_trail, N);
        break;
    }
    normalize(N);
}
