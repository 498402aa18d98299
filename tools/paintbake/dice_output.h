/* The text output of `paintbake dice`, shared with `paintbake demo`.
 *
 * Format (docs/subdiv-conventions.md, "The dice output"):
 *   # paintbake dice: boundary=..(source) creasemethod=..(source) triangles=..(source) rate=N
 * mode=M ptexface u v Px Py Pz dPdu_x dPdu_y dPdu_z dPdv_x dPdv_y dPdv_z      (%.9g) # hole
 * ptexface P controlface F subquad k                           (no surface) quads in ptex order,
 * points row by row (v outer, u inner).  The map form prints the same header with mode=map, then
 * "ptexface face quad" for every ptex face, holes included. */
#ifndef CLI_DICE_OUTPUT_H
#define CLI_DICE_OUTPUT_H

#include <paintbake/paintbake.h>
#include <stdio.h>

typedef struct cli_dice_stats {
    size_t quads;  /* ptex faces diced */
    size_t holes;  /* ptex faces without surface */
    size_t points; /* data lines */
} cli_dice_stats;

/* Where a setting shown in the header came from: the library's default, a
 * tag of the OBJ file (pb_mesh.settings_stated) or an option of the command. */
typedef enum cli_setting_source {
    CLI_SETTING_DEFAULT = 0,
    CLI_SETTING_TAG,
    CLI_SETTING_COMMAND_LINE
} cli_setting_source;

typedef struct cli_setting_sources {
    cli_setting_source boundary, crease_method, triangles;
} cli_setting_sources;

/* Names used in the header and on the command line. */
const char *cli_boundary_name(pb_boundary_interp boundary);
const char *cli_crease_method_name(pb_crease_method method);
const char *cli_triangle_rule_name(pb_triangle_rule rule);
const char *cli_setting_source_name(cli_setting_source source);

/* Writes the "# paintbake dice: ..." header line: the settings of the
 * subdiv's mesh, each with its source from `sources`; `mode_name` is
 * "centers", "vertices" or "map"; rate 0 leaves the rate out. */
pb_result cli_dice_write_header(FILE *out, const pb_subdiv *subdiv,
                                const cli_setting_sources *sources, uint32_t rate,
                                const char *mode_name, pb_error *err);

/* Writes the header and every quad's grid, formatting on `thread_count`
 * threads (the output is identical for any count).  `stats` may be NULL. */
pb_result cli_dice_write(FILE *out, const pb_subdiv *subdiv, const cli_setting_sources *sources,
                         uint32_t rate, pb_sample_mode mode, unsigned thread_count,
                         cli_dice_stats *stats, pb_error *err);

/* Writes the header and the "ptexface face quad" map. */
pb_result cli_dice_write_map(FILE *out, const pb_subdiv *subdiv, const cli_setting_sources *sources,
                             pb_error *err);

#endif
