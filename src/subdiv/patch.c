/* Regular patches and limit masks; see patch.h.
 *
 * Nothing here needs an ordering of faces around a vertex that covers the
 * whole vertex: regular corners and limit stencils are found by walking
 * from the face across manifold, smooth edges, which stays correct on
 * non-manifold meshes, where OpenSubdiv has made every non-manifold feature
 * infinitely sharp. */
#include "subdiv/patch.h"
#include "subdiv/dart.h"
#include "subdiv/refine.h"

#include <math.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static const double *pos(const pb_level *l, uint32_t v)
{
    return l->positions + 3 * (size_t)v;
}

static uint32_t face_vert(const pb_level *l, uint32_t f, uint32_t k)
{
    uint32_t n = pb_level_face_size(l, f);
    return l->face_verts[l->face_offsets[f] + k % n];
}

static uint32_t lead_edge(const pb_level *l, uint32_t f, uint32_t k)
{
    return l->face_edges[l->face_offsets[f] + k];
}

static uint32_t trail_edge(const pb_level *l, uint32_t f, uint32_t k)
{
    uint32_t n = pb_level_face_size(l, f);
    return l->face_edges[l->face_offsets[f] + (k + n - 1) % n];
}

static bool edge_is_sharp(const pb_level *l, uint32_t e)
{
    return pb_sharp_is_infinite(l->edge_sharpness[e]);
}

/* Sharp-edge count at v and whether any feature at v is semi-sharp. */
static int vertex_sharp_edges(const pb_level *l, uint32_t v, bool *semi)
{
    int count = 0;
    *semi = pb_sharp_is_semi(l->vert_sharpness[v]);
    for (uint32_t i = l->vert_edge_offsets[v]; i < l->vert_edge_offsets[v + 1]; i++) {
        float s = l->edge_sharpness[l->vert_edges[i]];
        if (pb_sharp_is_semi(s))
            *semi = true;
        count += s > 0.0f;
    }
    return count;
}

/* A step of a walk around vertex v: from face f (v at corner k) across edge e
 * (one of f's two edges at v) to the next face; returns the face and its
 * corner and the edge on its far side, or false at a sharp, boundary or
 * non-manifold edge. */
static bool walk_any(const pb_level *l, uint32_t v, uint32_t f, uint32_t e, bool cross_sharp,
                     uint32_t *out_f, uint32_t *out_k, uint32_t *out_far_edge)
{
    if (!cross_sharp && l->edge_sharpness[e] > 0.0f)
        return false;
    uint32_t g = pb_level_face_across(l, f, e);
    if (g == PB_INVALID_INDEX)
        return false;
    uint32_t k = pb_level_face_corner(l, g, v);
    if (k == PB_INVALID_INDEX)
        return false;
    *out_f = g;
    *out_k = k;
    *out_far_edge = lead_edge(l, g, k) == e ? trail_edge(l, g, k) : lead_edge(l, g, k);
    return true;
}

static bool walk(const pb_level *l, uint32_t v, uint32_t f, uint32_t e, uint32_t *out_f,
                 uint32_t *out_k, uint32_t *out_far_edge)
{
    return walk_any(l, v, f, e, false, out_f, out_k, out_far_edge);
}

/* The Sdc rule at v, or 0 when a feature at v is semi-sharp.  It reads every
 * edge at v, so pb_patch_gather asks it only once the walk around v has
 * found the quads a regular corner needs: at a vertex of high valence the
 * walk fails after a few steps. */
static int corner_rule(const pb_level *l, uint32_t v)
{
    bool semi;
    int sharp = vertex_sharp_edges(l, v, &semi);
    return semi ? 0 : pb_vertex_rule(l->vert_sharpness[v], sharp);
}

/* Grid cell of each local corner and its lead/trail directions (row, col). */
static const int corner_cell[4][2] = {{1, 1}, {1, 2}, {2, 2}, {2, 1}};
static const int lead_dir[4][2] = {{0, 1}, {1, 0}, {0, -1}, {-1, 0}};
static const int trail_dir[4][2] = {{1, 0}, {0, -1}, {-1, 0}, {0, 1}};

static void set_point(double g[4][4][3], int row, int col, const double *p)
{
    memcpy(g[row][col], p, 3 * sizeof(double));
}

bool pb_patch_gather(const pb_level *l, uint32_t face, int rotation, double out[4][4][3])
{
    if (pb_level_face_size(l, face) != 4)
        return false;
    double g[4][4][3];
    bool boundary[4]; /* per face edge k (corner k -> k+1) */
    for (uint32_t k = 0; k < 4; k++)
        boundary[k] = edge_is_sharp(l, lead_edge(l, face, k));
    for (uint32_t k = 0; k < 4; k++) {
        uint32_t v = face_vert(l, face, k);
        float vs = l->vert_sharpness[v];
        bool lead_sharp = boundary[k], trail_sharp = boundary[(k + 3) % 4];
        int r = corner_cell[k][0], c = corner_cell[k][1];
        set_point(g, r, c, pos(l, v));
        int lr = r - lead_dir[k][0], lc = c - lead_dir[k][1];
        int tr = r - trail_dir[k][0], tc = c - trail_dir[k][1];
        uint32_t f1, k1, e1, f2, k2, e2, f3, k3, e3;
        if (!lead_sharp && !trail_sharp) {
            /* Around v: across the trailing edge, then on, four quads in all. */
            if (!walk(l, v, face, trail_edge(l, face, k), &f1, &k1, &e1) ||
                !walk(l, v, f1, e1, &f2, &k2, &e2) || !walk(l, v, f2, e2, &f3, &k3, &e3) ||
                e3 != lead_edge(l, face, k) || f1 == face || f2 == face || f2 == f1 || f3 == face ||
                f3 == f1 || f3 == f2 || pb_level_face_size(l, f1) != 4 ||
                pb_level_face_size(l, f2) != 4 || pb_level_face_size(l, f3) != 4 ||
                corner_rule(l, v) != PB_RULE_SMOOTH)
                return false;
            set_point(g, lr, lc, pos(l, pb_level_edge_other(l, e1, v)));
            set_point(g, tr, tc, pos(l, pb_level_edge_other(l, e2, v)));
            set_point(g, lr - trail_dir[k][0], lc - trail_dir[k][1],
                      pos(l, face_vert(l, f2, k2 + 2)));
        } else if (lead_sharp != trail_sharp) {
            /* Two quads on this side of the crease. */
            uint32_t start = lead_sharp ? trail_edge(l, face, k) : lead_edge(l, face, k);
            if (vs != 0.0f || !walk(l, v, face, start, &f1, &k1, &e1) || f1 == face ||
                pb_level_face_size(l, f1) != 4 || !edge_is_sharp(l, e1) ||
                corner_rule(l, v) != PB_RULE_CREASE)
                return false;
            if (lead_sharp)
                set_point(g, lr, lc, pos(l, pb_level_edge_other(l, e1, v)));
            else
                set_point(g, tr, tc, pos(l, pb_level_edge_other(l, e1, v)));
        } else {
            if ((vs != 0.0f && !pb_sharp_is_infinite(vs)) || corner_rule(l, v) != PB_RULE_CORNER)
                return false;
        }
    }
    /* Phantom points across sharp edges: columns first, then rows. */
    bool bottom = boundary[0], right = boundary[1], top = boundary[2], left = boundary[3];
    for (int r = 0; r < 4; r++) {
        if ((r == 0 && bottom) || (r == 3 && top))
            continue;
        for (int c = 0; c < 3; c++) {
            if (left)
                g[r][0][c] = 2.0 * g[r][1][c] - g[r][2][c];
            if (right)
                g[r][3][c] = 2.0 * g[r][2][c] - g[r][1][c];
        }
    }
    for (int col = 0; col < 4; col++)
        for (int c = 0; c < 3; c++) {
            if (bottom)
                g[0][col][c] = 2.0 * g[1][col][c] - g[2][col][c];
            if (top)
                g[3][col][c] = 2.0 * g[2][col][c] - g[1][col][c];
        }
    /* Into the requested orientation. */
    for (int j = 0; j < 4; j++)
        for (int i = 0; i < 4; i++) {
            int col, row;
            switch (rotation & 3) {
            case 0:
                col = i;
                row = j;
                break;
            case 1:
                col = 3 - j;
                row = i;
                break;
            case 2:
                col = 3 - i;
                row = 3 - j;
                break;
            default:
                col = j;
                row = 3 - i;
                break;
            }
            memcpy(out[j][i], g[row][col], 3 * sizeof(double));
        }
    return true;
}

void pb_bspline_basis(double t, double b[4], double d[4])
{
    double s = 1.0 - t, t2 = t * t, t3 = t2 * t;
    b[0] = s * s * s / 6.0;
    b[1] = (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0;
    b[2] = (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0;
    b[3] = t3 / 6.0;
    d[0] = -0.5 * s * s;
    d[1] = 1.5 * t2 - 2.0 * t;
    d[2] = -1.5 * t2 + t + 0.5;
    d[3] = 0.5 * t2;
}

void pb_patch_eval(double g[4][4][3], double u, double v, double P[3], double dPdu[3],
                   double dPdv[3])
{
    double bu[4], du[4], bv[4], dv[4];
    pb_bspline_basis(u, bu, du);
    pb_bspline_basis(v, bv, dv);
    for (int c = 0; c < 3; c++) {
        double p = 0, pu = 0, pv = 0;
        for (int j = 0; j < 4; j++) {
            double row = 0, rowd = 0;
            for (int i = 0; i < 4; i++) {
                row += bu[i] * g[j][i][c];
                rowd += du[i] * g[j][i][c];
            }
            p += bv[j] * row;
            pu += bv[j] * rowd;
            pv += dv[j] * row;
        }
        P[c] = p;
        dPdu[c] = pu;
        dPdv[c] = pv;
    }
}

/* The fan of faces around v that contains `face`, bounded by sharp edges or
 * closed: edges[0..edge_count) and faces[0..face_count), counter-clockwise,
 * face i between edges i and i+1 (edges[face_count] == edges[0] when closed).
 * `face` is at index *face_index.  Returns false if the fan is too large. */
_Static_assert((int)PB_MAX_FAN <= (int)PB_DART_MAX_VALENCE, "dart rings fit fans");
typedef struct fan {
    uint32_t faces[PB_MAX_FAN], corners[PB_MAX_FAN], edges[PB_MAX_FAN + 1];
    uint32_t face_count, face_index;
    bool closed;
} fan;

static bool build_fan(const pb_level *l, uint32_t face, uint32_t corner, bool cross_sharp, fan *out)
{
    uint32_t v = face_vert(l, face, corner);
    /* Walk clockwise (across leading edges) to the start of the fan. */
    uint32_t f = face, k = corner, steps = 0;
    out->closed = false;
    for (;;) {
        uint32_t g, gk, far;
        uint32_t e = lead_edge(l, f, k);
        if (!walk_any(l, v, f, e, cross_sharp, &g, &gk, &far))
            break;
        if (g == face) {
            out->closed = true;
            break;
        }
        f = g;
        k = gk;
        if (++steps >= PB_MAX_FAN)
            return false;
    }
    /* Then counter-clockwise, across trailing edges. */
    out->face_count = 0;
    out->face_index = 0;
    for (;;) {
        if (out->face_count >= PB_MAX_FAN)
            return false;
        if (f == face)
            out->face_index = out->face_count;
        out->faces[out->face_count] = f;
        out->corners[out->face_count] = k;
        out->edges[out->face_count] = lead_edge(l, f, k);
        out->face_count++;
        uint32_t g, gk, far;
        uint32_t e = trail_edge(l, f, k);
        out->edges[out->face_count] = e;
        if (!walk_any(l, v, f, e, cross_sharp, &g, &gk, &far))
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
    uint32_t v = face_vert(l, face, corner);
    bool semi;
    (void)vertex_sharp_edges(l, v, &semi);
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
        axpy(t, 4.0 * ci, pos(l, pb_level_edge_other(l, fn->edges[i], v)));
        axpy(t, face_scale * (ci + ci1), pos(l, face_vert(l, fn->faces[i], fn->corners[i] + 2)));
    }
    /* Scale so that a regular vertex gives the B-spline derivative. */
    t[0] /= 12.0;
    t[1] /= 12.0;
    t[2] /= 12.0;
}

/* The limit normal of a crease vertex with k >= 3 faces on the face's side.
 * Sdc's tangent masks for that case are those of Biermann et al.'s modified
 * boundary rules, not of plain Catmull-Clark, so the cross tangent is found
 * as the dominant non-crease eigenvector of the span's own subdivision
 * matrix, by power iteration on the span's points (v, e_0..e_k, d_0..d_k-1)
 * relative to their limit, renormalised each step.  The crease direction is
 * exact (the crease is a cubic B-spline); crossing with it removes that
 * component, and the rest converges as (mu2/mu1)^n, mu1 = (2 + cos(pi/k))/4.
 * A corner's sector (`corner`: the vertex stays fixed) is iterated
 * `corner_levels` times instead (see pb_limit_eval). */
enum { PB_SPAN_ITERATIONS = 400 };

static void crease_span_normal(const pb_level *l, const fan *fn, uint32_t v, bool corner,
                               int corner_levels, const double along[3], double N[3])
{
    /* For a corner (the vertex stays fixed) every edge of the sector moves
     * by exactly 1/2 per level, so the points are scaled by 2 instead of
     * renormalised, and the face's normal is that of its own two edges
     * after `corner_levels` levels. */
    uint32_t k = fn->face_count;
    double ring[2 * PB_MAX_FAN + 2][3], next[2 * PB_MAX_FAN + 2][3];
    /* Layout: [0] = v, [1 .. k+1] = e_0..e_k, [k+2 .. 2k+1] = d_0..d_k-1. */
    memcpy(ring[0], pos(l, v), sizeof ring[0]);
    for (uint32_t i = 0; i <= k; i++)
        memcpy(ring[1 + i], pos(l, pb_level_edge_other(l, fn->edges[i], v)), sizeof ring[0]);
    for (uint32_t i = 0; i < k; i++)
        memcpy(ring[k + 2 + i], pos(l, face_vert(l, fn->faces[i], fn->corners[i] + 2)),
               sizeof ring[0]);
    uint32_t count = 2 * k + 2;
    int iterations = corner ? corner_levels : PB_SPAN_ITERATIONS;
    if (corner)
        for (uint32_t i = count; i-- > 0;)
            for (int c = 0; c < 3; c++)
                ring[i][c] -= ring[0][c];
    for (int it = 0; it < iterations; it++) {
        for (int c = 0; c < 3; c++) {
            double lim = corner ? ring[0][c]
                                : (2.0 / 3.0) * ring[0][c] + (ring[1][c] + ring[k + 1][c]) / 6.0;
            for (uint32_t i = 0; i < count; i++)
                ring[i][c] -= lim;
        }
        for (int c = 0; c < 3; c++) {
            double fc[PB_MAX_FAN];
            for (uint32_t j = 0; j < k; j++)
                fc[j] = 0.25 * (ring[0][c] + ring[1 + j][c] + ring[2 + j][c] + ring[k + 2 + j][c]);
            next[0][c] =
                corner ? ring[0][c] : 0.75 * ring[0][c] + 0.125 * (ring[1][c] + ring[k + 1][c]);
            next[1][c] = 0.5 * (ring[0][c] + ring[1][c]);
            next[k + 1][c] = 0.5 * (ring[0][c] + ring[k + 1][c]);
            for (uint32_t i = 1; i < k; i++)
                next[1 + i][c] = 0.25 * (ring[0][c] + ring[1 + i][c]) + 0.25 * (fc[i - 1] + fc[i]);
            for (uint32_t j = 0; j < k; j++)
                next[k + 2 + j][c] = fc[j];
        }
        double scale = 0.0;
        for (uint32_t i = 0; i < count; i++)
            for (int c = 0; c < 3; c++)
                scale = fmax(scale, fabs(next[i][c]));
        if (!(scale > 0.0))
            break;
        if (corner)
            scale = 0.5;
        for (uint32_t i = 0; i < count; i++)
            for (int c = 0; c < 3; c++)
                ring[i][c] = next[i][c] / scale;
    }
    if (corner) {
        cross(ring[1 + fn->face_index], ring[2 + fn->face_index], N);
        return;
    }
    double best = -1.0;
    for (uint32_t i = 1; i < count; i++) {
        double n[3];
        cross(along, ring[i], n);
        double len = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
        /* Interior points lie inward of the crease: keep their orientation. */
        if (len > best) {
            best = len;
            memcpy(N, n, sizeof n);
        }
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
    pts[0] = pos(l, v);
    for (uint32_t j = 0; j < n; j++) {
        uint32_t i = (s + j) % n;
        pts[1 + j] = pos(l, pb_level_edge_other(l, fn->edges[i], v));
        pts[1 + n + j] = pos(l, face_vert(l, fn->faces[i], fn->corners[i] + 2));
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
    const double *lead = pos(l, pb_level_edge_other(l, fn->edges[i], v));
    const double *trail = pos(l, pb_level_edge_other(l, fn->edges[i + 1], v));
    const double *own = pos(l, face_vert(l, fn->faces[i], fn->corners[i] + 2));
    const double *other = pos(l, face_vert(l, fn->faces[o], fn->corners[o] + 2));
    double a[3], b[3];
    for (int c = 0; c < 3; c++) {
        a[c] = lead[c] - trail[c];
        b[c] = own[c] - other[c];
    }
    cross(a, b, N);
}

/* The smooth rule (and a dart's, whose fan goes across its one sharp edge)
 * at a vertex with the closed fan `fn` of n >= 2 faces. */
static void smooth_limit(const pb_level *l, uint32_t v, int rule, const fan *fn, double P[3],
                         double d_lead[3], double d_trail[3], double N[3])
{
    const double *pv = pos(l, v);
    uint32_t n = fn->face_count;
    double fw = n == 4 ? 1.0 / 36.0 : 1.0 / ((double)n * (n + 5.0));
    double ew = n == 4 ? 1.0 / 9.0 : 4.0 * fw;
    double vw = n == 4 ? 4.0 / 9.0 : 1.0 - n * (ew + fw);
    axpy(P, vw, pv);
    for (uint32_t i = 0; i < n; i++) {
        axpy(P, ew, pos(l, pb_level_edge_other(l, fn->edges[i], v)));
        axpy(P, fw, pos(l, face_vert(l, fn->faces[i], fn->corners[i] + 2)));
    }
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
    const double *pv = pos(l, v);
    /* The crease's two sharp edges: the ends of this fan, and the limit
     * curve between them; tangents of the span holding the face. */
    uint32_t k = fn->face_count;
    const double *a = pos(l, pb_level_edge_other(l, fn->edges[0], v));
    const double *b = pos(l, pb_level_edge_other(l, fn->edges[k], v));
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
        axpy(across, 4.0 / 6.0, pos(l, pb_level_edge_other(l, fn->edges[1], v)));
        axpy(across, 1.0 / 6.0, pos(l, face_vert(l, fn->faces[0], fn->corners[0] + 2)));
        axpy(across, 1.0 / 6.0, pos(l, face_vert(l, fn->faces[1], fn->corners[1] + 2)));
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
                axpy(across, 4.0 * si * denom, pos(l, pb_level_edge_other(l, fn->edges[i], v)));
            axpy(across, (si + si1) * denom,
                 pos(l, face_vert(l, fn->faces[i], fn->corners[i] + 2)));
        }
    }
    cross(along, across, N);
    if (k == 1) {
        const double *d = pos(l, face_vert(l, fn->faces[0], fn->corners[0] + 2));
        double inward[3], side[3];
        for (int c = 0; c < 3; c++)
            inward[c] = d[c] - pv[c];
        cross(along, inward, side);
        if (N[0] * side[0] + N[1] * side[1] + N[2] * side[2] < 0.0)
            for (int c = 0; c < 3; c++)
                N[c] = -N[c];
    }
    if (k > 2) {
        /* Orient like the chord normal of the span's end edges. */
        double chord[3], ea[3], eb[3];
        for (int c = 0; c < 3; c++) {
            ea[c] = a[c] - pv[c];
            eb[c] = b[c] - pv[c];
        }
        cross(ea, eb, chord);
        double fallback[3] = {N[0], N[1], N[2]};
        crease_span_normal(l, fn, v, false, 0, along, N);
        double dot = N[0] * fallback[0] + N[1] * fallback[1] + N[2] * fallback[2];
        if (dot < 0.0)
            for (int c = 0; c < 3; c++)
                N[c] = -N[c];
        (void)chord;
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
    const double *pv = pos(l, v);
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
        const double *a = pos(l, pb_level_edge_other(l, fn->edges[0], v));
        const double *b = pos(l, pb_level_edge_other(l, fn->edges[fn->face_count], v));
        for (int c = 0; c < 3; c++) {
            ea[c] = a[c] - pv[c];
            eb[c] = b[c] - pv[c];
        }
        cross(ea, eb, N);
        if (fn->face_count > 1) {
            int levels = PB_SHARP_CORNER_LEVEL - level_index;
            crease_span_normal(l, fn, v, true, levels > 0 ? levels : 0, ea, N);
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

void pb_limit_eval(const pb_level *l, uint32_t face, uint32_t corner, int level_index, double P[3],
                   double d_lead[3], double d_trail[3], double N[3])
{
    uint32_t v = face_vert(l, face, corner);
    const double *pv = pos(l, v);
    bool semi;
    int sharp = vertex_sharp_edges(l, v, &semi);
    int rule = pb_vertex_rule(l->vert_sharpness[v], sharp);
    const double *next = pos(l, face_vert(l, face, corner + 1));
    const double *prev = pos(l, face_vert(l, face, corner + 3));
    fan fn;
    /* A dart's fan goes across its one sharp edge: it takes the smooth masks. */
    bool have_fan = build_fan(l, face, corner, rule == PB_RULE_DART, &fn);
    memset(P, 0, 3 * sizeof(double));
    for (int c = 0; c < 3; c++) {
        d_lead[c] = next[c] - pv[c];
        d_trail[c] = prev[c] - pv[c];
    }
    if ((rule == PB_RULE_SMOOTH || rule == PB_RULE_DART) && have_fan && fn.closed &&
        fn.face_count >= 2)
        smooth_limit(l, v, rule, &fn, P, d_lead, d_trail, N);
    else if (rule == PB_RULE_CREASE && have_fan && !fn.closed)
        crease_limit(l, v, &fn, P, d_lead, d_trail, N);
    else
        corner_limit(l, v, have_fan, &fn, level_index, P, d_lead, d_trail, N);
    normalize(N);
}
