/* Private to libpaintbake: the one fork-join worker pool (parallel.c).
 *
 * pb_parallel_run() runs job(ctx, worker, i) for every i in [0, count) on
 * up to thread_count threads and returns when all have finished.  Workers
 * take the indices one at a time, in increasing order, from a shared
 * counter (jobs are heavy: a quad, a depth map), so a thread that gets
 * cheap jobs simply takes more of them.
 *
 * Errors: a failing job stops its worker, and no job after it in index
 * order is started; jobs before it still run to the end.  The error
 * returned is therefore that of the lowest failing index, whatever the
 * thread count.
 *
 * Monitor: without one, the calling thread is worker 0.  With one, the
 * calling thread runs no job: it sleeps until a worker ends or `period`
 * seconds pass and then calls monitor(monitor_ctx, err); a result other than PB_OK
 * cancels the run (no further job starts) and is what pb_parallel_run
 * returns.  That is how a caller reports progress and polls a flag only its
 * own thread may read.
 *
 * Each job must write outputs no other job writes; then the results do not
 * depend on the thread count. */
#ifndef PB_CORE_PARALLEL_H
#define PB_CORE_PARALLEL_H

#include "paintbake/core.h"

#include <stddef.h>

typedef pb_result (*pb_parallel_job_fn)(void *ctx, unsigned worker, size_t index, pb_error *err);
typedef pb_result (*pb_parallel_monitor_fn)(void *ctx, pb_error *err);

typedef struct pb_parallel {
    size_t count;          /* jobs 0 .. count - 1 */
    unsigned thread_count; /* 0 counts as 1; never more workers than jobs */
    pb_parallel_job_fn job;
    void *ctx;
    pb_parallel_monitor_fn monitor; /* NULL: the calling thread works too */
    void *monitor_ctx;
    double period;    /* the monitor's longest sleep, seconds */
    const char *name; /* prefixes the "cannot start a thread" message */
} pb_parallel;

/* How many workers (so how many per-worker states) a run of `count` jobs on
 * `thread_count` threads uses at most: worker indices are below this. */
unsigned pb_parallel_worker_count(size_t count, unsigned thread_count);

/* Runs the jobs; *out_workers (may be NULL) receives the workers that ran,
 * 0 .. *out_workers - 1 (fewer than planned when a thread cannot be started:
 * the others take its jobs; with a monitor and no thread at all, the run
 * fails). */
pb_result pb_parallel_run(const pb_parallel *p, unsigned *out_workers, pb_error *err);

#endif
