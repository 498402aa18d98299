/* The clock, progress reports and cancellation of a bake (run.h).
 *
 * Design.  Progress is reported, and the abort flag polled, on
 * pb_bake_run's thread only: the callback must never run on a worker, and
 * the flag may be a signal handler's sig_atomic_t, which other threads must
 * not read.  During a parallel phase that thread runs no job: the pool
 * wakes it when a worker ends or every 20 ms at most (wake-ups cost CPU
 * outside the paint evaluation: a 2 ms poll was 0.5% of a bake), and it
 * calls pb_bake_monitor.  A cancel fails the bake like any error, so the
 * usual path removes the temporary directory. */
#define _GNU_SOURCE
#include "bake/run.h"

#include <string.h>

double pb_bake_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

double pb_bake_cpu_seconds(clockid_t clock)
{
    struct timespec ts;
    if (clock_gettime(clock, &ts) != 0)
        return 0.0;
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

void pb_bake_progress_init(bake_progress *p, pb_bake_progress_fn fn, void *user)
{
    memset(p, 0, sizeof *p);
    p->fn = fn;
    p->user = user;
    p->start = pb_bake_now();
    atomic_init(&p->quads_done, 0);
    atomic_init(&p->micropolygons, 0);
}

void pb_bake_report(bake_progress *p, pb_bake_stage stage)
{
    p->stats.stage = stage;
    p->stats.quads_done = atomic_load(&p->quads_done);
    p->stats.micropolygons = (uint64_t)atomic_load(&p->micropolygons);
    p->stats.seconds = pb_bake_now() - p->start;
    if (p->fn)
        p->fn(p->user, &p->stats);
}

pb_result pb_bake_check_abort(const bake_progress *p, pb_error *err)
{
    if (!p->abort_flag || !*p->abort_flag)
        return PB_OK;
    return pb_error_set(err, PB_ERR_CANCELLED, p->out_dir, 0,
                        "bake cancelled (abort requested); the previous output is untouched");
}

void pb_bake_phase_begin(bake_progress *p, pb_bake_stage stage)
{
    p->stage = stage;
    p->last = pb_bake_now();
}

double pb_bake_monitor_period(const bake_progress *p)
{
    return p->interval < 0.02 ? p->interval : 0.02;
}

pb_result pb_bake_depth_progress(void *user, size_t maps_done, size_t map_count, pb_error *err)
{
    bake_progress *p = user;
    p->stats.depth_maps_done = maps_done;
    p->stats.depth_map_count = map_count;
    if (maps_done < map_count)
        return pb_bake_monitor(p, err);
    /* the last call: always shown, so the phase is seen to end complete */
    p->last = pb_bake_now();
    pb_bake_report(p, p->stage);
    return pb_bake_check_abort(p, err);
}

pb_result pb_bake_monitor(void *ctx, pb_error *err)
{
    bake_progress *p = ctx;
    pb_result r = pb_bake_check_abort(p, err);
    double t = pb_bake_now();
    if (t - p->last >= p->interval) {
        p->last = t;
        pb_bake_report(p, p->stage);
    }
    return r;
}
