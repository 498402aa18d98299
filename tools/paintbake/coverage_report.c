/* Formatting a bake's coverage report (coverage_report.h), shared by
 * `bake` and `info` so that both print the same lines.  The share is
 * rounded down to a tenth of a percent, so "100.0%" means every texel is
 * painted and "0.0%" may still hide a painted sliver only when the share
 * is under 0.1%. */
#include "coverage_report.h"

#include "cli_library.h"
#include "commands.h"

#include <math.h>

void cli_print_coverage(FILE *out, const pb_bake_coverage *coverage)
{
    if (!coverage->recorded) {
        fprintf(out, "coverage: not recorded (a bake of an older paintbake)\n");
        return;
    }
    for (size_t i = 0; i < coverage->count; i++) {
        const pb_bake_coverage_entry *e = &coverage->entries[i];
        const double tenths = floor(e->painted_share * 1000.0);
        fprintf(out, "coverage %s %s: %.1f%% of area painted; %zu %s unreached", e->subdiv,
                e->variable, tenths / 10.0, e->unreached_count,
                e->unreached_count == 1 ? "quad" : "quads");
        if (e->unreached_count) {
            fprintf(out, " (face/quad");
            for (size_t q = 0; q < e->unreached_count && q < CLI_COVERAGE_NAMED; q++)
                fprintf(out, "%s %u/%u", q ? "," : "", (unsigned)e->unreached[q].face,
                        (unsigned)e->unreached[q].quad);
            if (e->unreached_count > CLI_COVERAGE_NAMED)
                fprintf(out, ", ...");
            fprintf(out, ")");
        }
        fprintf(out, "\n");
    }
}

int cli_print_bake_coverage(const char *out_dir)
{
    pb_error err;
    pb_bake_coverage *coverage = NULL;
    if (pb_bake_coverage_read(out_dir, &coverage, &err) != PB_OK)
        return cli_report_error(&err);
    cli_print_coverage(stdout, coverage);
    pb_bake_coverage_free(coverage);
    return CLI_EXIT_OK;
}
