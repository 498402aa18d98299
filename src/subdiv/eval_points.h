/* What the adaptive evaluation does with its points, shared by subdiv.c
 * and the cached trees of dice_cache.c, which must give the same bits: the
 * split of a square's points into its quadrants, the corner a point is on,
 * evaluating the points of a regular square, and writing evaluated points
 * into a caller's pb_grid. */
#ifndef PB_SUBDIV_EVAL_POINTS_H
#define PB_SUBDIV_EVAL_POINTS_H

#include "paintbake/subdiv.h"
#include "subdiv/patch.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

static inline void pb_swap_idx(uint32_t *a, uint32_t *b)
{
    uint32_t t = *a;
    *a = *b;
    *b = t;
}

/* Points of idx[0..count) whose coordinate `axis` is below `split` moved
 * to the front; returns how many. */
static inline size_t pb_partition_points(uint32_t *idx, size_t count, const double *uv, int axis,
                                         double split)
{
    size_t lo = 0;
    for (size_t i = 0; i < count; i++)
        if (uv[2 * idx[i] + axis] < split)
            pb_swap_idx(&idx[lo++], &idx[i]);
    return lo;
}

typedef struct pb_quadrant {
    uint32_t *idx;
    size_t count;
    double u, v;
} pb_quadrant;

/* The points idx[0..count) of the square at (u0, v0) split into its
 * quadrants of side `half`, in domain order 00, 10, 11, 01. */
static inline void pb_split_quadrants(const double *uv, uint32_t *idx, size_t count, double u0,
                                      double v0, double half, pb_quadrant quads[4])
{
    size_t bottom = pb_partition_points(idx, count, uv, 1, v0 + half);
    size_t bl = pb_partition_points(idx, bottom, uv, 0, u0 + half);
    size_t tl = pb_partition_points(idx + bottom, count - bottom, uv, 0, u0 + half);
    quads[0] = (pb_quadrant){idx, bl, u0, v0};
    quads[1] = (pb_quadrant){idx + bl, bottom - bl, u0 + half, v0};
    quads[2] = (pb_quadrant){idx + bottom + tl, count - bottom - tl, u0 + half, v0 + half};
    quads[3] = (pb_quadrant){idx + bottom, tl, u0, v0 + half};
}

/* The corner of the square [u0,u0+h]x[v0,v0+h] that (u,v) is exactly on,
 * 0..3 in domain order, or -1. */
static inline int pb_square_corner(double u, double v, double u0, double v0, double h)
{
    if (u == u0 && v == v0)
        return 0;
    if (u == u0 + h && v == v0)
        return 1;
    if (u == u0 + h && v == v0 + h)
        return 2;
    if (u == u0 && v == v0 + h)
        return 3;
    return -1;
}

/* Writes point i: P and its derivatives, and the unit normal (N_given, or
 * the cross product of the derivatives when NULL). */
static inline void pb_grid_store(const pb_grid *out, size_t i, const double P[3],
                                 const double du[3], const double dv[3], const double *N_given)
{
    if (out->P)
        memcpy(out->P + 3 * i, P, 3 * sizeof(double));
    if (out->dPdu)
        memcpy(out->dPdu + 3 * i, du, 3 * sizeof(double));
    if (out->dPdv)
        memcpy(out->dPdv + 3 * i, dv, 3 * sizeof(double));
    if (out->N) {
        double n[3];
        if (N_given) {
            memcpy(n, N_given, sizeof n);
        } else {
            n[0] = du[1] * dv[2] - du[2] * dv[1];
            n[1] = du[2] * dv[0] - du[0] * dv[2];
            n[2] = du[0] * dv[1] - du[1] * dv[0];
        }
        double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        if (len > 0.0) {
            n[0] /= len;
            n[1] /= len;
            n[2] /= len;
        }
        memcpy(out->N + 3 * i, n, sizeof n);
    }
}

/* Evaluates the points idx[0..count) of the regular square [u0,u0+h] x
 * [v0,v0+h] whose gathered patch is g, and stores them: the patch's
 * derivatives are along the square's unit domain, so both are divided by h. */
static inline void pb_patch_points(double g[4][4][3], const double *uv, const uint32_t *idx,
                                   size_t count, double u0, double v0, double h, const pb_grid *out)
{
    for (size_t i = 0; i < count; i++) {
        uint32_t p = idx[i];
        double P[3], du[3], dv[3];
        pb_patch_eval(g, (uv[2 * p] - u0) / h, (uv[2 * p + 1] - v0) / h, P, du, dv);
        for (int c = 0; c < 3; c++) {
            du[c] /= h;
            dv[c] /= h;
        }
        pb_grid_store(out, p, P, du, dv, NULL);
    }
}

/* The derivatives along the square's u and v at its corner q (0..3 in
 * domain order 00, 10, 11, 01), from the limit masks' derivatives along the
 * corner's leading and trailing edges, for a square of side h. */
static inline void pb_corner_derivatives(int q, double h, const double d_lead[3],
                                         const double d_trail[3], double du[3], double dv[3])
{
    for (int c = 0; c < 3; c++) {
        switch (q) {
        case 0:
            du[c] = d_lead[c];
            dv[c] = d_trail[c];
            break;
        case 1:
            dv[c] = d_lead[c];
            du[c] = -d_trail[c];
            break;
        case 2:
            du[c] = -d_lead[c];
            dv[c] = -d_trail[c];
            break;
        default:
            dv[c] = -d_lead[c];
            du[c] = d_trail[c];
            break;
        }
        du[c] /= h;
        dv[c] /= h;
    }
}

#endif
