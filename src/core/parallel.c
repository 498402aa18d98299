/* The fork-join worker pool of parallel.h, shared by the baker, the preview
 * renderer and the live shader's depth maps.
 *
 * Design.  One atomic counter hands out job indices in increasing order and
 * one atomic "lowest failing index" stops the hand-out past a failure.
 * Because indices are handed out in order, every job below a failing one
 * has already been taken when it fails, so stopping costs no extra work and
 * the lowest failure is known once all workers are joined.  Each worker
 * keeps its own error record (written by its thread only), so no lock is
 * held while a job runs; the monitored mode adds one mutex and condition
 * variable, only so that the calling thread wakes as soon as a worker ends.
 * Threads are created per run: the users run a handful of long phases, and
 * a persistent pool would add shutdown paths for no measurable gain. */
#define _POSIX_C_SOURCE 200809L
#include "core/parallel.h"

#include "core/checked.h"

#include <errno.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdlib.h>
#include <time.h>

typedef struct pool pool;

typedef struct pool_worker {
    pool *pool;
    unsigned index;
    size_t fail_index; /* SIZE_MAX: no job of this worker failed */
    pb_result result;
    pb_error err;
} pool_worker;

struct pool {
    const pb_parallel *p;
    atomic_size_t next;       /* the next index to hand out */
    atomic_size_t first_fail; /* the lowest failing index so far (SIZE_MAX: none) */
    atomic_int cancelled;     /* set by the monitor */
    /* monitored mode: a worker that ends signals `ended` */
    pthread_mutex_t lock;
    pthread_cond_t ended;
    unsigned ended_count;
};

unsigned pb_parallel_worker_count(size_t count, unsigned thread_count)
{
    if (thread_count < 1)
        thread_count = 1;
    if (count < thread_count)
        thread_count = count ? (unsigned)count : 1;
    return thread_count;
}

static void run_jobs(pool_worker *w)
{
    pool *pl = w->pool;
    const pb_parallel *p = pl->p;
    pb_error_clear(&w->err);
    for (;;) {
        size_t i = atomic_fetch_add(&pl->next, 1);
        if (i >= p->count || i > atomic_load(&pl->first_fail) || atomic_load(&pl->cancelled))
            break;
        pb_result r = p->job(p->ctx, w->index, i, &w->err);
        if (r == PB_OK)
            continue;
        w->result = r;
        w->fail_index = i;
        size_t seen = atomic_load(&pl->first_fail);
        while (i < seen && !atomic_compare_exchange_weak(&pl->first_fail, &seen, i)) {
        }
        break;
    }
}

static void *worker_main(void *arg)
{
    pool_worker *w = arg;
    run_jobs(w);
    if (w->pool->p->monitor) {
        pthread_mutex_lock(&w->pool->lock);
        w->pool->ended_count++;
        pthread_cond_signal(&w->pool->ended);
        pthread_mutex_unlock(&w->pool->lock);
    }
    return NULL;
}

/* The calling thread's side of a monitored run: sleeps until a worker ends
 * or the period passes, calls the monitor, until every worker has ended. */
static pb_result monitor_workers(pool *pl, unsigned started, pb_error *err)
{
    const pb_parallel *p = pl->p;
    pb_result cancel = PB_OK;
    pb_error e;
    pb_error_clear(&e);
    pthread_mutex_lock(&pl->lock);
    while (pl->ended_count < started) {
        struct timespec until;
        clock_gettime(CLOCK_REALTIME, &until);
        long ns = until.tv_nsec + (long)(p->period * 1e9);
        until.tv_sec += ns / 1000000000L;
        until.tv_nsec = ns % 1000000000L;
        (void)pthread_cond_timedwait(&pl->ended, &pl->lock, &until);
        pthread_mutex_unlock(&pl->lock);
        pb_result r = p->monitor(p->monitor_ctx, &e);
        if (r != PB_OK && cancel == PB_OK) {
            cancel = r;
            if (err)
                *err = e;
            atomic_store(&pl->cancelled, 1);
        }
        pthread_mutex_lock(&pl->lock);
    }
    pthread_mutex_unlock(&pl->lock);
    return cancel;
}

/* pthread_create's EAGAIN is glibc's word for a stack or thread-local block
 * it could not allocate as well as for the limit of threads (RLIMIT_NPROC,
 * threads-max), so it is said as both; ENOMEM and anything else as
 * pb_error_set_errno says them. */
static pb_result cannot_start_thread(const char *name, int e, pb_error *err)
{
    if (e == EAGAIN)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0,
                            "%s: cannot start a thread: out of memory or at the limit of "
                            "threads (Resource temporarily unavailable)",
                            name);
    return pb_error_set_errno(err, e, NULL, 0, "%s: cannot start a thread", name);
}

pb_result pb_parallel_run(const pb_parallel *p, unsigned *out_workers, pb_error *err)
{
    const char *name = p->name ? p->name : "parallel";
    if (out_workers)
        *out_workers = 0;
    const unsigned n = pb_parallel_worker_count(p->count, p->thread_count);
    pool pl;
    pl.p = p;
    atomic_init(&pl.next, 0);
    atomic_init(&pl.first_fail, SIZE_MAX);
    atomic_init(&pl.cancelled, 0);
    pl.ended_count = 0;
    pool_worker *workers = pb_calloc_array(n, sizeof *workers);
    pthread_t *threads = pb_calloc_array(n, sizeof *threads);
    if (!workers || !threads) {
        free(workers);
        free(threads);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "%s: out of memory (threads)", name);
    }
    for (unsigned i = 0; i < n; i++) {
        workers[i].pool = &pl;
        workers[i].index = i;
        workers[i].fail_index = SIZE_MAX;
        workers[i].result = PB_OK;
    }
    if (p->monitor) {
        pthread_mutex_init(&pl.lock, NULL);
        pthread_cond_init(&pl.ended, NULL);
    }
    /* Without a monitor the calling thread is worker 0.  A thread that
     * cannot be started only leaves its jobs to the others. */
    const unsigned first = p->monitor ? 0 : 1;
    unsigned started = first;
    int create_error = 0;
    for (; started < n; started++)
        if ((create_error =
                 pthread_create(&threads[started], NULL, worker_main, &workers[started])) != 0)
            break;
    pb_result cancel = PB_OK;
    if (!p->monitor)
        run_jobs(&workers[0]);
    else if (started > 0)
        cancel = monitor_workers(&pl, started, err);
    for (unsigned i = first; i < started; i++)
        pthread_join(threads[i], NULL);
    if (p->monitor) {
        pthread_mutex_destroy(&pl.lock);
        pthread_cond_destroy(&pl.ended);
    }
    pb_result r = cancel;
    if (p->monitor && started == 0)
        r = cannot_start_thread(name, create_error, err);
    if (r == PB_OK) {
        const pool_worker *failed = NULL;
        for (unsigned i = 0; i < started; i++)
            if (workers[i].result != PB_OK &&
                (!failed || workers[i].fail_index < failed->fail_index))
                failed = &workers[i];
        if (failed) {
            r = failed->result;
            if (err)
                *err = failed->err;
        }
    }
    if (out_workers)
        *out_workers = started;
    free(workers);
    free(threads);
    return r;
}
