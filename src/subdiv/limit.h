/* Limit masks: the limit position, tangents and normal at an irregular
 * vertex of a level (Sdc::Scheme<CATMARK> limit and tangent masks), or,
 * where those are not the limit (darts, valence 2, sharp corners with several
 * faces), what docs/subdiv-conventions.md "Irregular corners" describes.
 *
 * At a hub (subdiv/hub.h) the masks read the whole fan of the vertex, so
 * evaluating every face's corner there on its own costs the fan's size per
 * face; pb_hub_limit reads the fan once per level instead, and gives each
 * face's corner from it. */
#ifndef PB_SUBDIV_LIMIT_H
#define PB_SUBDIV_LIMIT_H

#include "subdiv/level.h"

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

/* What the limit masks need at vertex `vertex` of `level`, read once: its
 * rule, its sectors (the fans between sharp edges) and, for a sector of more
 * than PB_MAX_FAN faces, the sums its masks take (the smooth tangents' two
 * Fourier sums, a crease's limit normal, a corner sector's points after the
 * corner levels), so that each face's corner costs O(1).  In `arena`; NULL
 * when out of memory.  `level_index` as for pb_limit_eval. */
typedef struct pb_hub_limit pb_hub_limit;
pb_hub_limit *pb_hub_limit_create(const pb_level *level, uint32_t vertex, int level_index,
                                  pb_arena *arena);

/* pb_limit_ready at the vertex. */
bool pb_hub_limit_ready(const pb_hub_limit *hub);

/* pb_limit_eval at corner `corner` of `face`, whose vertex is the hub's.  In
 * a sector of at most PB_MAX_FAN faces the values are pb_limit_eval's, bit
 * for bit; in a larger one the sums run in the sector's order, not in the
 * face's, and the smooth tangents are rotated from the Fourier sums, so the
 * values differ from the masks summed for the face by rounding. */
void pb_hub_limit_eval(const pb_hub_limit *hub, const pb_level *level, uint32_t face,
                       uint32_t corner, double P[3], double d_lead[3], double d_trail[3],
                       double N[3]);

#endif
