/* Progress of pb_bake_run on standard error, as `paintbake bake` and
 * `paintbake demo` show it: on a terminal one line rewritten in place about
 * five times a second, otherwise a plain line every five seconds (the first
 * after five), nothing when quiet. */
#ifndef CLI_BAKE_PROGRESS_H
#define CLI_BAKE_PROGRESS_H

#include <paintbake/bake.h>

typedef struct cli_bake_progress {
    const char *prefix; /* "paintbake bake": lines read "paintbake bake: shading: ..." */
    int tty, quiet;
    double last_print;
    int line_open;
} cli_bake_progress;

void cli_bake_progress_init(cli_bake_progress *progress, const char *prefix, int quiet);

/* A pb_bake_progress_fn; `user` is the cli_bake_progress. */
void cli_bake_progress_report(void *user, const pb_bake_stats *stats);

/* Clears the terminal line, if one is open. */
void cli_bake_progress_finish(cli_bake_progress *progress);

#endif
