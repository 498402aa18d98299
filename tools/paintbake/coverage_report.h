/* The coverage lines that `paintbake bake` ends with and `paintbake info
 * OUT` shows (coverage_report.c). */
#ifndef PB_CLI_COVERAGE_REPORT_H
#define PB_CLI_COVERAGE_REPORT_H

#include <paintbake/bake.h>
#include <stdio.h>

/* Quads named on a line; the rest are counted. */
#define CLI_COVERAGE_NAMED 8

/* One line per subdiv and variable:
 *   coverage SUBDIV VAR: 87.3% of area painted; 12 quads unreached (face/quad 3/0, 3/1, ...)
 * or, for a bake without the record, one line saying so. */
void cli_print_coverage(FILE *out, const pb_bake_coverage *coverage);

/* The same lines for the bake in OUT_DIR, read from its manifest, on
 * standard output (after a bake or a merge, and in `info OUT`).  Returns a CLI exit status
 * (the error reported when the manifest cannot be read). */
int cli_print_bake_coverage(const char *out_dir);

#endif
