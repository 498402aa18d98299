/* Regular bicubic B-spline patches and limit masks.
 *
 * A quad of a level is a regular patch when each of its corners is a smooth
 * valence-4 vertex, a regular crease or boundary vertex (two faces on the
 * quad's side of an infinitely sharp line) or a corner (infinitely sharp
 * vertex, or more than two sharp edges), with no semi-sharp feature at any
 * corner: then its limit surface is exactly the bicubic B-spline of its 16
 * control points, points across sharp edges being reflected ("phantom")
 * points.  Elsewhere the evaluator refines; at an irregular vertex itself it
 * uses the limit masks (Sdc::Scheme<CATMARK> limit and tangent masks), or,
 * where those are not the limit (darts, valence 2, sharp corners with several
 * faces), what docs/subdiv-conventions.md "Irregular corners" describes. */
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

/* Whether corner vertex `corner` of face `face` can be evaluated with limit
 * masks: no semi-sharp feature left at it, quads all around. */
bool pb_limit_ready(const pb_level *level, uint32_t face, uint32_t corner);

/* At an infinitely sharp corner whose sector holds several faces, OpenSubdiv
 * (Far's Gregory end caps, hence Bfr) takes the face's own edge directions at
 * its deepest level as the tangents; paintbake does the same at Bfr's highest
 * approximation level (docs/subdiv-conventions.md, "Irregular corners"). */
enum { PB_SHARP_CORNER_LEVEL = 10 };

/* Limit position, the derivatives along the face's leading edge (toward
 * corner+1) and trailing edge (toward corner-1) in the level's own parameter
 * scale, and the limit normal, at corner `corner` of `face`.  `level_index` is
 * the subdivision level of `level` counted from the control mesh (n-gon sub-quads
 * are level 1). */
void pb_limit_eval(const pb_level *level, uint32_t face, uint32_t corner, int level_index,
                   double P[3], double d_lead[3], double d_trail[3], double N[3]);

#endif
