/* Regular patches; see patch.h.
 *
 * Nothing here needs an ordering of faces around a vertex that covers the
 * whole vertex: regular corners are found by walking from the face across
 * manifold, smooth edges, which stays correct on
 * non-manifold meshes, where OpenSubdiv has made every non-manifold feature
 * infinitely sharp. */
#include "subdiv/patch.h"
#include "subdiv/refine.h"

#include <string.h>

static bool edge_is_sharp(const pb_level *l, uint32_t e)
{
    return pb_sharp_is_infinite(l->edge_sharpness[e]);
}

/* Sharp-edge count at v and whether any feature at v is semi-sharp. */
int pb_vertex_sharp_edges(const pb_level *l, uint32_t v, bool *semi)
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
bool pb_walk_around(const pb_level *l, uint32_t v, uint32_t f, uint32_t e, bool cross_sharp,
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
    *out_far_edge = pb_level_lead_edge(l, g, k) == e ? pb_level_trail_edge(l, g, k)
                                                     : pb_level_lead_edge(l, g, k);
    return true;
}

static bool walk(const pb_level *l, uint32_t v, uint32_t f, uint32_t e, uint32_t *out_f,
                 uint32_t *out_k, uint32_t *out_far_edge)
{
    return pb_walk_around(l, v, f, e, false, out_f, out_k, out_far_edge);
}

/* The Sdc rule at v, or 0 when a feature at v is semi-sharp.  It reads every
 * edge at v, so pb_patch_gather asks it only once the walk around v has
 * found the quads a regular corner needs: at a vertex of high valence the
 * walk fails after a few steps. */
static int corner_rule(const pb_level *l, uint32_t v)
{
    bool semi;
    int sharp = pb_vertex_sharp_edges(l, v, &semi);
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
        boundary[k] = edge_is_sharp(l, pb_level_lead_edge(l, face, k));
    for (uint32_t k = 0; k < 4; k++) {
        uint32_t v = pb_level_face_vert(l, face, k);
        float vs = l->vert_sharpness[v];
        bool lead_sharp = boundary[k], trail_sharp = boundary[(k + 3) % 4];
        int r = corner_cell[k][0], c = corner_cell[k][1];
        set_point(g, r, c, pb_level_pos(l, v));
        int lr = r - lead_dir[k][0], lc = c - lead_dir[k][1];
        int tr = r - trail_dir[k][0], tc = c - trail_dir[k][1];
        uint32_t f1, k1, e1, f2, k2, e2, f3, k3, e3;
        if (!lead_sharp && !trail_sharp) {
            /* Around v: across the trailing edge, then on, four quads in all. */
            if (!walk(l, v, face, pb_level_trail_edge(l, face, k), &f1, &k1, &e1) ||
                !walk(l, v, f1, e1, &f2, &k2, &e2) || !walk(l, v, f2, e2, &f3, &k3, &e3) ||
                e3 != pb_level_lead_edge(l, face, k) || f1 == face || f2 == face || f2 == f1 ||
                f3 == face || f3 == f1 || f3 == f2 || pb_level_face_size(l, f1) != 4 ||
                pb_level_face_size(l, f2) != 4 || pb_level_face_size(l, f3) != 4 ||
                corner_rule(l, v) != PB_RULE_SMOOTH)
                return false;
            set_point(g, lr, lc, pb_level_pos(l, pb_level_edge_other(l, e1, v)));
            set_point(g, tr, tc, pb_level_pos(l, pb_level_edge_other(l, e2, v)));
            set_point(g, lr - trail_dir[k][0], lc - trail_dir[k][1],
                      pb_level_pos(l, pb_level_face_vert(l, f2, k2 + 2)));
        } else if (lead_sharp != trail_sharp) {
            /* Two quads on this side of the crease. */
            uint32_t start =
                lead_sharp ? pb_level_trail_edge(l, face, k) : pb_level_lead_edge(l, face, k);
            if (vs != 0.0f || !walk(l, v, face, start, &f1, &k1, &e1) || f1 == face ||
                pb_level_face_size(l, f1) != 4 || !edge_is_sharp(l, e1) ||
                corner_rule(l, v) != PB_RULE_CREASE)
                return false;
            if (lead_sharp)
                set_point(g, lr, lc, pb_level_pos(l, pb_level_edge_other(l, e1, v)));
            else
                set_point(g, tr, tc, pb_level_pos(l, pb_level_edge_other(l, e1, v)));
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
