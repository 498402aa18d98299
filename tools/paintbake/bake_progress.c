/* Bake progress on standard error (bake_progress.h).  The library calls
 * back on the baking thread; only this file decides what is shown. */
#define _POSIX_C_SOURCE 200809L
#include "bake_progress.h"

#include "cli_text.h"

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

void cli_bake_progress_report(void *user, const pb_bake_stats *s)
{
    cli_bake_progress *p = user;
    if (p->quiet || s->stage == PB_BAKE_STAGE_DONE)
        return;
    if (s->seconds - p->last_print < (p->tty ? 0.2 : 5.0))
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
        snprintf(line, sizeof line, "%s: hashing the inputs", p->prefix);
    } else if (s->stage == PB_BAKE_STAGE_SHADER) {
        snprintf(line, sizeof line, "%s: building the live shader's depth maps", p->prefix);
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
