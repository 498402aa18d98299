/* Progress of pb_bake_run on standard error, as `paintbake bake` and
 * `paintbake demo` show it, each line naming its phase ("depth maps: 3/12
 * views", "shading: ..."): on a terminal one line rewritten in place about
 * five times a second, otherwise a plain line every five seconds and at
 * each new phase (none in the first five seconds), nothing when quiet. */
#ifndef CLI_BAKE_PROGRESS_H
#define CLI_BAKE_PROGRESS_H

#include <paintbake/bake.h>

typedef struct cli_bake_progress {
    const char *prefix; /* "paintbake bake": lines read "paintbake bake: shading: ..." */
    int tty, quiet;
    double last_print;
    pb_bake_stage last_stage; /* of the last report */
    int line_open;
} cli_bake_progress;

void cli_bake_progress_init(cli_bake_progress *progress, const char *prefix, int quiet);

/* A cli_bake_progress_fn; `user` is the cli_bake_progress. */
void cli_bake_progress_report(void *user, const pb_bake_stats *stats);

/* Clears the terminal line, if one is open. */
void cli_bake_progress_finish(cli_bake_progress *progress);

/* pb_bake_run as `paintbake bake` and `paintbake merge` run it: progress on
 * standard error as above, and SIGINT / SIGTERM turned into a cancellation
 * (options->abort_flag): the bake removes its temporary files, then the
 * process ends by that signal.  Returns CLI_EXIT_OK with *stats filled, or
 * the exit status after printing the error.  On success *late_signal is a
 * signal that came too late to cancel (0 if none): the caller prints its
 * summary, then calls cli_bake_raise(*late_signal). */
int cli_bake_run_cancellable(const pb_scene *scene, pb_bake_options *options, const char *out_dir,
                             const char *prefix, int quiet, pb_bake_stats *stats, int *late_signal);

/* Ends the process by `sig` (default action) when it is non-zero. */
void cli_bake_raise(int sig);

#endif
