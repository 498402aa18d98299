/* The text output of `paintbake dice`, shared with `paintbake demo`.
 *
 * Format (docs/subdiv-conventions.md, "The dice output"):
 *   # paintbake dice: boundary=..(source) creasemethod=..(source) triangles=..(source) rate=N
 * mode=M ptexface u v Px Py Pz dPdu_x dPdu_y dPdu_z dPdv_x dPdv_y dPdv_z      (%.9g) # hole
 * ptexface P controlface F subquad k                           (no surface) quads in ptex order,
 * points row by row (v outer, u inner).  The map form prints the same header with mode=map, then
 * "ptexface face quad" for every ptex face, holes included. */
#ifndef PB_TOOLS_DICE_OUTPUT_H
#define PB_TOOLS_DICE_OUTPUT_H

#include <paintbake/paintbake.h>
#include <stdio.h>

typedef struct pb_dice_stats {
    size_t quads;  /* ptex faces diced */
    size_t holes;  /* ptex faces without surface */
    size_t points; /* data lines */
} pb_dice_stats;

/* Names used in the header and on the command line. */
const char *pb_boundary_name(pb_boundary_interp boundary);
const char *pb_crease_method_name(pb_crease_method method);
const char *pb_triangle_rule_name(pb_triangle_rule rule);
const char *pb_setting_source_name(pb_setting_source source);

/* Writes the "# paintbake dice: ..." header line; `mode_name` is "centers",
 * "vertices" or "map"; rate 0 leaves the rate out. */
pb_result pb_dice_write_header(FILE *out, const pb_subdiv *subdiv, uint32_t rate,
                               const char *mode_name, pb_error *err);

/* Writes the header and every quad's grid, formatting on `thread_count`
 * threads (the output is identical for any count).  `stats` may be NULL. */
pb_result pb_dice_write(FILE *out, const pb_subdiv *subdiv, uint32_t rate, pb_sample_mode mode,
                        unsigned thread_count, pb_dice_stats *stats, pb_error *err);

/* Writes the header and the "ptexface face quad" map. */
pb_result pb_dice_write_map(FILE *out, const pb_subdiv *subdiv, pb_error *err);

#endif
