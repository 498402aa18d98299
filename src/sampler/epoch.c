/* Epoch-based reclamation (epoch.h explains the scheme and the choice). */
#define _GNU_SOURCE /* syscall() */
#include "sampler/epoch.h"

#include "core/checked.h"

#include <linux/membarrier.h>
#include <sched.h>
#include <stdlib.h>
#include <string.h>
#include <sys/syscall.h>
#include <unistd.h>

static _Atomic uint64_t next_serial = 1;

static long membarrier(int cmd)
{
#ifdef SYS_membarrier
    return syscall(SYS_membarrier, cmd, 0, 0);
#else
    (void)cmd;
    return -1;
#endif
}

/* Registration is per process and idempotent; a kernel without the command
 * (or a sandbox that filters the call) leaves readers on full fences. */
static int asymmetric_fences_available(void)
{
#if defined(__SANITIZE_THREAD__)
    return 0; /* TSan models the readers' barriers, not the kernel's */
#endif
    const long cmds = membarrier(MEMBARRIER_CMD_QUERY);
    if (cmds < 0 || !(cmds & MEMBARRIER_CMD_PRIVATE_EXPEDITED) ||
        !(cmds & MEMBARRIER_CMD_REGISTER_PRIVATE_EXPEDITED))
        return 0;
    return membarrier(MEMBARRIER_CMD_REGISTER_PRIVATE_EXPEDITED) == 0;
}

pb_result pb_epoch_init(pb_epoch_domain *d, pb_error *err)
{
    memset(d, 0, sizeof *d);
    atomic_init(&d->epoch, 1);
    d->serial = atomic_fetch_add(&next_serial, 1);
    d->asymmetric = asymmetric_fences_available();
    if (pthread_mutex_init(&d->lock, NULL) != 0)
        return pb_error_set(err, PB_ERR_INTERNAL, NULL, 0, "sampler: cannot create a mutex");
    return PB_OK;
}

void pb_epoch_fini(pb_epoch_domain *d)
{
    for (size_t i = 0; i < d->retired_count; i++)
        free(d->retired[i].ptr);
    free(d->retired);
    for (pb_epoch_reader *r = d->readers, *next; r; r = next) {
        next = r->next;
        free(r);
    }
    pthread_mutex_destroy(&d->lock);
}

/* A thread remembers its records of the last few domains (a process may
 * have several samplers open); serials, not addresses, so a domain freed
 * and another made at the same address is not mistaken for it. */
enum { REMEMBERED = 4 };
typedef struct reader_ref {
    uint64_t serial;
    pb_epoch_reader *reader;
} reader_ref;
static _Thread_local reader_ref remembered[REMEMBERED];
static _Thread_local unsigned remembered_next;

pb_epoch_reader *pb_epoch_reader_of(pb_epoch_domain *d)
{
    reader_ref *mine = remembered; /* one TLS address computation */
    for (unsigned i = 0; i < REMEMBERED; i++)
        if (mine[i].serial == d->serial)
            return mine[i].reader;
    const pthread_t self = pthread_self();
    pthread_mutex_lock(&d->lock);
    pb_epoch_reader *r = d->readers;
    while (r && !pthread_equal(r->thread, self))
        r = r->next; /* a record of ours forgotten, or of a thread that ended with this id */
    if (!r) {
        r = aligned_alloc(64, sizeof *r);
        if (r) {
            memset(r, 0, sizeof *r);
            atomic_init(&r->epoch, 0);
            atomic_init(&r->hits, 0);
            r->thread = self;
            r->next = d->readers;
            d->readers = r;
        }
    }
    pthread_mutex_unlock(&d->lock);
    if (r) {
        mine[remembered_next] = (reader_ref){d->serial, r};
        remembered_next = (remembered_next + 1) % REMEMBERED;
    }
    return r;
}

/* The oldest epoch a reader is inside (UINT64_MAX: none); lock held.  The
 * fence first: every announcement made before a reader's last load is then
 * visible here. */
static uint64_t oldest_reader_locked(pb_epoch_domain *d)
{
    /* Registered, the command cannot fail; if it ever did, a fence here
     * would not stand in for the readers' missing ones, so say "all busy". */
    if (d->asymmetric && membarrier(MEMBARRIER_CMD_PRIVATE_EXPEDITED) != 0)
        return 0;
    uint64_t oldest = UINT64_MAX;
    for (const pb_epoch_reader *r = d->readers; r; r = r->next) {
        const uint64_t e = atomic_load(&r->epoch);
        if (e != 0 && e < oldest)
            oldest = e;
    }
    return oldest;
}

void pb_epoch_retire(pb_epoch_domain *d, void *ptr)
{
    pthread_mutex_lock(&d->lock);
    const uint64_t now = atomic_load(&d->epoch);
    if (pb_grow_array((void **)&d->retired, &d->retired_cap, d->retired_count + 1,
                      sizeof *d->retired, 64)) {
        d->retired[d->retired_count++] = (pb_epoch_retired){ptr, now};
        pthread_mutex_unlock(&d->lock);
        return;
    }
    /* No memory for the list: wait for the readers instead.  They never
     * block inside a read, and the new epoch keeps late ones out. */
    atomic_fetch_add(&d->epoch, 1);
    while (oldest_reader_locked(d) <= now)
        sched_yield();
    pthread_mutex_unlock(&d->lock);
    free(ptr);
}

void pb_epoch_reclaim(pb_epoch_domain *d)
{
    pthread_mutex_lock(&d->lock);
    if (d->retired_count == 0) {
        pthread_mutex_unlock(&d->lock);
        return;
    }
    /* Readers that start from here announce a newer epoch than anything
     * retired so far, and see none of it (it was unlinked before). */
    atomic_fetch_add(&d->epoch, 1);
    const uint64_t oldest = oldest_reader_locked(d);
    size_t kept = 0;
    for (size_t i = 0; i < d->retired_count; i++) {
        if (d->retired[i].epoch >= oldest)
            d->retired[kept++] = d->retired[i];
        else
            free(d->retired[i].ptr);
    }
    d->retired_count = kept;
    pthread_mutex_unlock(&d->lock);
}

uint64_t pb_epoch_sum_hits(pb_epoch_domain *d)
{
    pthread_mutex_lock(&d->lock);
    uint64_t sum = 0;
    for (const pb_epoch_reader *r = d->readers; r; r = r->next)
        sum += atomic_load_explicit(&r->hits, memory_order_relaxed);
    pthread_mutex_unlock(&d->lock);
    return sum;
}

size_t pb_epoch_retired_count(pb_epoch_domain *d)
{
    pthread_mutex_lock(&d->lock);
    const size_t n = d->retired_count;
    pthread_mutex_unlock(&d->lock);
    return n;
}
