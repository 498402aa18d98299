/* Regular bicubic B-spline patches.
 *
 * A quad of a level is a regular patch when each of its corners is a smooth
 * valence-4 vertex, a regular crease or boundary vertex (two faces on the
 * quad's side of an infinitely sharp line) or a corner (infinitely sharp
 * vertex, or more than two sharp edges), with no semi-sharp feature at any
 * corner: then its limit surface is exactly the bicubic B-spline of its 16
 * control points, points across sharp edges being reflected ("phantom")
 * points.  Elsewhere the evaluator refines; at an irregular vertex itself it
 * uses the limit masks (subdiv/limit.h). */
#ifndef PB_SUBDIV_PATCH_H
#define PB_SUBDIV_PATCH_H

#include "subdiv/level.h"

/* The largest fan of faces around a vertex that the limit masks take (a
 * bound for their stack arrays); evaluation shares its work between the
 * faces around a larger vertex or n-gon (subdiv/hub.h). */
enum { PB_MAX_FAN = 256 };

/* Gathers the 16 control points of face `face` of `level`, if it is a regular
 * patch, into grid[j][i] (j along v, i along u) in the orientation where local
 * corner `rotation` of the face is (0,0) and u runs toward corner rotation+1. */
bool pb_patch_gather(const pb_level *level, uint32_t face, int rotation, double grid[4][4][3]);

/* Uniform cubic B-spline basis values and derivatives at t. */
void pb_bspline_basis(double t, double b[4], double d[4]);

/* Evaluates a gathered patch at (u,v) in [0,1]^2. */
void pb_patch_eval(double grid[4][4][3], double u, double v, double P[3], double dPdu[3],
                   double dPdv[3]);

/* Sharp-edge count at vertex v (edges of any positive sharpness), and in
 * *semi whether any feature at v is semi-sharp.  Reads every edge at v. */
int pb_vertex_sharp_edges(const pb_level *level, uint32_t v, bool *semi);

/* A step of a walk around vertex v: from face f (v at one of its corners)
 * across edge e (one of f's two edges at v) to the next face; gives that
 * face, v's corner in it and its edge at v on the far side.  False at a
 * boundary or non-manifold edge, and at a sharp one unless cross_sharp. */
bool pb_walk_around(const pb_level *level, uint32_t v, uint32_t f, uint32_t e, bool cross_sharp,
                    uint32_t *out_f, uint32_t *out_k, uint32_t *out_far_edge);

#endif
