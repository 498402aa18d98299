/* The paint listing that `paintbake eval` (live paint) and `paintbake sample`
 * (baked paint) print: one writer over pb_shader_shade_grid, so the two
 * commands cannot drift apart and their outputs can be diffed line by line.
 *
 *   # paintbake paint: subdiv=NAME var=VAR channels=n rate=N mode=centers|vertices
 *   ptexface u v c_0 ... c_{n-1} coverage          (%.9g; ptex order, v outer, u inner)
 *   # hole ptexface P controlface F subquad k      (a quad without surface)
 */
#ifndef CLI_PAINT_OUTPUT_H
#define CLI_PAINT_OUTPUT_H

#include <paintbake/paint.h>

/* Says whether ptex face `ptex` has no surface (*out_hole = 1) and, for a
 * hole, its control face and quad id.  The live side asks the subdiv, the
 * baked side the manifest. */
typedef pb_result (*cli_paint_hole_fn)(void *user, uint32_t ptex, int *out_hole, uint32_t *out_face,
                                       uint32_t *out_quad, pb_error *err);

typedef struct cli_paint_listing {
    const pb_shader *shader;
    size_t subdiv, variable;
    uint32_t rate;
    pb_sample_mode mode;
    unsigned thread_count; /* formatting threads, each with its own workspace */
    cli_paint_hole_fn hole;
    void *hole_user;
    /* NULL: standard output.  Otherwise written atomically
     * (pb_output_file), so a failure (a bake that turns out damaged half
     * way) leaves an existing file untouched. */
    const char *output_path;
} cli_paint_listing;

/* Writes the listing; on failure fills `err` (nothing is left at
 * output_path that was not there before). */
pb_result cli_paint_listing_write(const cli_paint_listing *listing, pb_error *err);

#endif
