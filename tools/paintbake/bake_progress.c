/* Bake progress on standard error (bake_progress.h).  The library calls
 * back on the baking thread; only this file decides what is shown.
 *
 * Every line names its phase first ("depth maps: 3/12 views", "shading:
 * ..."), so a long phase that has no count of its own still says what it is
 * doing.  On a terminal the line is rewritten about five times a second.  In
 * a log (not a terminal) a bake shorter than five seconds prints nothing;
 * after that, one line every five seconds and one as each phase starts, so
 * the log shows where the time went without a line per callback. */
#define _POSIX_C_SOURCE 200809L
#include "bake_progress.h"

#include "cli_text.h"
#include "cli_util.h"
#include "commands.h"

#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

void cli_bake_progress_init(cli_bake_progress *p, const char *prefix, int quiet)
{
    memset(p, 0, sizeof *p);
    p->prefix = prefix;
    p->tty = isatty(STDERR_FILENO);
    p->quiet = quiet;
    p->last_print = p->tty ? -1e9 : 0.0; /* plain lines: the first after 5 s */
    p->last_stage = PB_BAKE_STAGE_DONE;
}

static const char *stage_name(pb_bake_stage s)
{
    switch (s) {
    case PB_BAKE_STAGE_SETUP:
        return "setup";
    case PB_BAKE_STAGE_RATES:
        return "resolution";
    case PB_BAKE_STAGE_REUSE:
        return "reuse";
    case PB_BAKE_STAGE_SHADER:
        return "depth maps";
    case PB_BAKE_STAGE_SHADE:
        return "shading";
    case PB_BAKE_STAGE_WRITE:
        return "writing";
    default:
        return "done";
    }
}

/* Whether to print now: a terminal five times a second, a log every five
 * seconds and at each new phase once five seconds have passed. */
static int due(cli_bake_progress *p, const pb_bake_stats *s)
{
    const int new_stage = s->stage != p->last_stage;
    p->last_stage = s->stage;
    if (p->tty)
        return s->seconds - p->last_print >= 0.2;
    return s->seconds >= 5.0 && (new_stage || s->seconds - p->last_print >= 5.0);
}

void cli_bake_progress_report(void *user, const pb_bake_stats *s)
{
    cli_bake_progress *p = user;
    if (p->quiet || s->stage == PB_BAKE_STAGE_DONE)
        return;
    if (!due(p, s))
        return;
    p->last_print = s->seconds;
    const size_t total = s->quad_count - s->hole_count;
    char line[256];
    if (s->stage == PB_BAKE_STAGE_SHADE) {
        double shade_time =
            s->seconds - s->setup_seconds - s->rate_seconds - s->plan_seconds - s->reuse_seconds;
        double mps = shade_time > 0 ? (double)s->micropolygons / shade_time : 0.0;
        char eta[48] = "";
        if (mps > 0 && s->micropolygons_total >= s->micropolygons)
            snprintf(eta, sizeof eta, ", about %.0f s left",
                     (double)(s->micropolygons_total - s->micropolygons) / mps);
        snprintf(line, sizeof line, "%s: shading: %zu/%zu %s, %.3g Mmp/s%s", p->prefix,
                 s->quads_done, total, cli_plural(total, "quad", "quads"), mps * 1e-6, eta);
    } else if (s->stage == PB_BAKE_STAGE_SETUP) {
        snprintf(line, sizeof line, "%s: setup: hashing the inputs", p->prefix);
    } else if (s->stage == PB_BAKE_STAGE_SHADER && s->depth_map_count > 0) {
        snprintf(line, sizeof line, "%s: depth maps: %zu/%zu %s", p->prefix, s->depth_maps_done,
                 s->depth_map_count, cli_plural(s->depth_map_count, "view", "views"));
    } else if (s->stage == PB_BAKE_STAGE_SHADER) {
        snprintf(line, sizeof line, "%s: depth maps: starting", p->prefix);
    } else if (s->stage == PB_BAKE_STAGE_WRITE) {
        snprintf(line, sizeof line, "%s: writing: the manifest, then the swap into place",
                 p->prefix);
    } else {
        snprintf(line, sizeof line, "%s: %s: %zu %s", p->prefix, stage_name(s->stage), total,
                 cli_plural(total, "quad", "quads"));
    }
    if (p->tty) {
        fprintf(stderr, "\r%-79.79s", line);
        p->line_open = 1;
    } else {
        fprintf(stderr, "%s\n", line);
    }
    fflush(stderr);
}

void cli_bake_progress_finish(cli_bake_progress *p)
{
    if (p->line_open)
        fprintf(stderr, "\r%-79s\r", "");
    p->line_open = 0;
}

static volatile sig_atomic_t interrupted = 0;

static void on_signal(int sig)
{
    interrupted = sig;
}

void cli_bake_raise(int sig)
{
    if (sig) {
        signal(sig, SIG_DFL);
        raise(sig);
    }
}

int cli_bake_run_cancellable(const pb_scene *scene, pb_bake_options *options, const char *out_dir,
                             const char *prefix, int quiet, pb_bake_stats *stats, int *late_signal)
{
    pb_error err;
    pb_error_clear(&err);
    cli_bake_progress ps;
    cli_bake_progress_init(&ps, prefix, quiet);
    struct sigaction sa, old_int, old_term;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
    options->abort_flag = &interrupted;
    pb_result r = pb_bake_run(scene, options, out_dir, cli_bake_progress_report, &ps, stats, &err);
    sigaction(SIGINT, &old_int, NULL);
    sigaction(SIGTERM, &old_term, NULL);
    cli_bake_progress_finish(&ps);
    *late_signal = 0;
    if (r == PB_OK) {
        *late_signal = (int)interrupted;
        return CLI_EXIT_OK;
    }
    int status = cli_report_error(&err);
    if (interrupted) { /* cleaned up: now end as the signal asked */
        cli_bake_raise((int)interrupted);
        /* still here only if the signal is blocked: exit as a shell reports
         * a death by it, so a cancel is not read as bad input */
        if (r == PB_ERR_CANCELLED)
            status = 128 + (int)interrupted;
    }
    return status;
}
