/* Catmull-Clark refinement of one level into the next, with OpenSubdiv's
 * Sdc rules: smooth, dart, crease and corner vertices, semi-sharp creases
 * (uniform or Chaikin decay) with fractional transition weights, and the
 * optional "smooth triangle" edge weights. */
#ifndef PB_SUBDIV_REFINE_H
#define PB_SUBDIV_REFINE_H

#include "subdiv/level.h"

typedef struct pb_refine_options {
    int chaikin; /* crease method: 0 uniform, 1 Chaikin */
    int smooth_triangles;
} pb_refine_options;

/* Child vertex numbering: face points [0, F), edge points [F, F+E), vertex
 * points [F+E, F+E+V).  Child face k of parent face f (its corner k) is
 * child face parent->face_offsets[f] + k, with corners (vertex point of
 * corner k, edge point of edge k, face point, edge point of edge k-1). */
bool pb_level_refine(const pb_level *parent, const pb_refine_options *options, pb_arena *arena,
                     pb_level *child);

/* pb_level_refine, and the two scratch maps pb_level_extract_ring takes for
 * the child, of its vertex and face counts and filled with PB_INVALID_INDEX,
 * from the same arena: the step each level of an adaptive evaluation takes
 * before extracting a quadrant's ring.  On failure both maps are NULL. */
bool pb_level_refine_for_rings(const pb_level *parent, const pb_refine_options *options,
                               pb_arena *arena, pb_level *child, uint32_t **vert_map,
                               uint32_t **face_map);

/* Sdc rules, shared with the limit masks. */
enum { PB_RULE_SMOOTH = 1, PB_RULE_DART = 2, PB_RULE_CREASE = 4, PB_RULE_CORNER = 8 };
int pb_vertex_rule(float vertex_sharpness, int sharp_edge_count);
float pb_decrement_sharpness(float s);

#endif
