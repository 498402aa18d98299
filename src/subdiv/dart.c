/* Dart limit position and normal; see dart.h. */
#include "subdiv/dart.h"

#include <math.h>
#include <stdbool.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static void axpy(double *y, double a, const double *x)
{
    y[0] += a * x[0];
    y[1] += a * x[1];
    y[2] += a * x[2];
}

static void cross(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* A dart's vertex takes the smooth rule but its sharp edge's edge
 * point is a midpoint, and that one row changes the subdivision matrix of
 * the 1-ring (v, e_j, d_j, j counted from the sharp edge): Sdc's smooth
 * limit masks are not its eigenvectors.  Its spectrum splits by the mirror
 * symmetry through the sharp edge.  The antisymmetric modes never see that
 * row (they vanish on v and e_0), so the smooth tangent across the edge,
 * sum 4 sin(j t) e_j + (sin(j t) + sin((j+1) t)) d_j / (4 lambda - 1), is
 * exact.  The symmetric modes change: the limit position and the tangent
 * along the edge are the dart matrix's own left eigenvectors for 1 and for
 * its largest symmetric eigenvalue (0.4621 at valence 3 against the smooth
 * 0.4101, 0.5264 against 0.5500 at valence 5), found by power iteration on
 * the weights.  Applying smooth masks many levels down instead converges in
 * exact arithmetic but not in floating point: at valence 3 the ring is
 * 0.46^n of the mesh while the cross tangent is a (0.41/0.46)^n part of it. */
enum { PB_DART_POSITION_ITERATIONS = 2000, PB_DART_TANGENT_ITERATIONS = 200000 };

static void dart_face_add(double *out, uint32_t n, uint32_t j, double w)
{
    w *= 0.25;
    out[0] += w;
    out[1 + j] += w;
    out[1 + (j + 1) % n] += w;
    out[1 + n + j] += w;
}

/* out = w M, M the dart's 1-ring subdivision matrix (rows: new points). */
static void dart_left_apply(uint32_t n, const double *w, double *out)
{
    memset(out, 0, (1 + 2 * (size_t)n) * sizeof(double));
    double nn = 1.0 / ((double)n * n);
    out[0] += w[0] * (n - 2.0) / n;
    for (uint32_t j = 0; j < n; j++) {
        out[1 + j] += w[0] * nn;
        dart_face_add(out, n, j, w[0] * nn);
    }
    out[0] += 0.5 * w[1];
    out[1] += 0.5 * w[1];
    for (uint32_t j = 1; j < n; j++) {
        out[0] += 0.25 * w[1 + j];
        out[1 + j] += 0.25 * w[1 + j];
        dart_face_add(out, n, j - 1, 0.25 * w[1 + j]);
        dart_face_add(out, n, j, 0.25 * w[1 + j]);
    }
    for (uint32_t j = 0; j < n; j++)
        dart_face_add(out, n, j, w[1 + n + j]);
}

/* Iterates w <- w M until it stops changing; `tangent`: keeps w symmetric
 * and summing to 0 (which removes the eigenvalue 1), normalised. */
static void dart_left_eigenvector(uint32_t n, double *w, bool tangent, int max_iterations)
{
    double next[PB_DART_MAX_RING];
    size_t count = 1 + 2 * (size_t)n;
    double last_change = HUGE_VAL;
    for (int it = 0; it < max_iterations; it++) {
        dart_left_apply(n, w, next);
        double scale = 1.0;
        if (tangent) {
            double sum = 0.0;
            for (size_t i = 0; i < count; i++)
                sum += next[i];
            next[0] -= sum;
            for (uint32_t j = 1; 2 * j <= n; j++) {
                double a = 0.5 * (next[1 + j] + next[1 + n - j]);
                next[1 + j] = next[1 + n - j] = a;
            }
            for (uint32_t j = 0; 2 * j < n; j++) {
                double a = 0.5 * (next[1 + n + j] + next[1 + n + (n - 1 - j)]);
                next[1 + n + j] = next[1 + n + (n - 1 - j)] = a;
            }
            double norm = 0.0;
            for (size_t i = 0; i < count; i++)
                norm += next[i] * next[i];
            scale = norm > 0.0 ? 1.0 / sqrt(norm) : 0.0;
        }
        double change = 0.0;
        for (size_t i = 0; i < count; i++) {
            next[i] *= scale;
            change = fmax(change, fabs(next[i] - w[i]));
            w[i] = next[i];
        }
        /* Done at rounding level, where the change stops shrinking. */
        if (change <= 1e-15 || (change < 1e-11 && change >= last_change))
            break;
        last_change = change;
    }
}

void pb_dart_limit(uint32_t n, const double *const *pts, double P[3], double N[3])
{
    if (n < 2 || n > PB_DART_MAX_VALENCE) {
        memcpy(P, pts[0], 3 * sizeof(double));
        if (N)
            memset(N, 0, 3 * sizeof(double));
        return;
    }
    size_t count = 1 + 2 * (size_t)n;
    double w[PB_DART_MAX_RING];
    /* Position: from the smooth mask, which is close. */
    double fw = 1.0 / ((double)n * (n + 5.0));
    w[0] = 1.0 - n * 5.0 * fw;
    for (uint32_t j = 0; j < n; j++) {
        w[1 + j] = 4.0 * fw;
        w[1 + n + j] = fw;
    }
    dart_left_eigenvector(n, w, false, PB_DART_POSITION_ITERATIONS);
    memset(P, 0, 3 * sizeof(double));
    for (size_t i = 0; i < count; i++)
        axpy(P, w[i], pts[i]);
    if (!N || n < 3)
        return;
    /* Along the sharp edge: from e_0 - v. */
    memset(w, 0, count * sizeof(double));
    w[0] = -1.0;
    w[1] = 1.0;
    dart_left_eigenvector(n, w, true, PB_DART_TANGENT_ITERATIONS);
    double along[3] = {0, 0, 0}, across[3] = {0, 0, 0};
    for (size_t i = 0; i < count; i++)
        axpy(along, w[i], pts[i]);
    double theta = 2.0 * M_PI / n;
    double lambda =
        5.0 / 16.0 + (cos(theta) + cos(0.5 * theta) * sqrt(2.0 * (9.0 + cos(theta)))) / 16.0;
    double face_scale = 1.0 / (4.0 * lambda - 1.0);
    for (uint32_t j = 0; j < n; j++) {
        axpy(across, 4.0 * sin(j * theta), pts[1 + j]);
        axpy(across, face_scale * (sin(j * theta) + sin((j + 1) * theta)), pts[1 + n + j]);
    }
    cross(along, across, N);
}
