/* Epoch-based reclamation for the tile cache's lock-free hits (private).
 *
 * A reader announces, in a record of its own thread, the domain's epoch
 * when it starts reading shared memory, and clears it when done; memory
 * unlinked from the shared structure is retired with the epoch of that
 * moment and freed once no reader announces that epoch or an older one.
 * So a hit writes only its own thread's cache line: with a count in each
 * tile, as before, every hit on a tile that another thread had hit moved
 * that line between cores, and two threads of random lookups ran 1.4-2x
 * slower each than one (bench_sampler --threads 2, BENCHMARKS.md).
 *
 * The announcement must be visible before the reader's next load (a
 * store-load order, which x86 does not keep by itself).  Where the kernel
 * offers membarrier(MEMBARRIER_CMD_PRIVATE_EXPEDITED) the reader needs only
 * a compiler barrier and the reclaimer pays the fence for everyone, once
 * per reclaim (a system call; reclaims follow evictions, which follow tile
 * reads costing far more); elsewhere (and under ThreadSanitizer, which
 * cannot see membarrier) the reader takes a full barrier, still on its own
 * line.  This is the asymmetric fence of userspace RCU (liburcu's
 * "memb" flavour).  liburcu itself was not used: it asks every thread to
 * register and unregister, which a renderer calling the sampler from its
 * own threads does not do for us; records here are made on a thread's
 * first lookup and reused by later threads. */
#ifndef PB_SAMPLER_EPOCH_H
#define PB_SAMPLER_EPOCH_H

#include "paintbake/core.h"

#include <pthread.h>
#include <stdalign.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

typedef struct pb_epoch_reader {
    alignas(64) _Atomic uint64_t epoch; /* when the current read began; 0: none */
    _Atomic uint64_t hits;              /* written by its thread only (the cache's hits) */
    uint32_t depth;                     /* nested enters, its thread only */
    pthread_t thread;
    struct pb_epoch_reader *next;
} pb_epoch_reader;

typedef struct pb_epoch_retired {
    void *ptr;
    uint64_t epoch;
} pb_epoch_retired;

typedef struct pb_epoch_domain {
    _Atomic uint64_t epoch; /* from 1 */
    uint64_t serial;        /* unique in the process: thread records are found by it */
    int asymmetric;         /* membarrier available: readers fence for the compiler only */
    pthread_mutex_t lock;   /* the lists below */
    pb_epoch_reader *readers;
    pb_epoch_retired *retired;
    size_t retired_count, retired_cap;
} pb_epoch_domain;

pb_result pb_epoch_init(pb_epoch_domain *d, pb_error *err);
/* No reader may be inside; frees everything retired and every record. */
void pb_epoch_fini(pb_epoch_domain *d);

/* The calling thread's record in `d`, made on its first call (NULL: out of
 * memory). */
pb_epoch_reader *pb_epoch_reader_of(pb_epoch_domain *d);

/* The reads inside must be sequentially consistent loads (plain loads on
 * x86) for the store-load order to hold without the asymmetric fence. */
static inline __attribute__((always_inline)) void pb_epoch_enter(pb_epoch_domain *d,
                                                                 pb_epoch_reader *r)
{
    if (r->depth++ > 0)
        return;
    const uint64_t now = atomic_load_explicit(&d->epoch, memory_order_acquire);
    if (d->asymmetric) {
        atomic_store_explicit(&r->epoch, now, memory_order_release);
        atomic_signal_fence(memory_order_seq_cst); /* the compiler's part of the fence */
    } else {
        atomic_exchange(&r->epoch, now); /* a full barrier, on the reader's own line */
    }
}

/* Release: the reads inside happen before a reclaimer that sees 0 frees. */
static inline __attribute__((always_inline)) void pb_epoch_leave(pb_epoch_reader *r)
{
    if (--r->depth == 0)
        atomic_store_explicit(&r->epoch, 0, memory_order_release);
}

/* `ptr` (malloc'd, already unreachable for new readers) is freed once
 * every reader that might still see it has left.  The caller must not be
 * inside a read. */
void pb_epoch_retire(pb_epoch_domain *d, void *ptr);

/* Frees what no reader can still see; cheap when nothing is retired. */
void pb_epoch_reclaim(pb_epoch_domain *d);

/* The sum of the records' hits. */
uint64_t pb_epoch_sum_hits(pb_epoch_domain *d);

/* How many retired blocks wait for readers (tests). */
size_t pb_epoch_retired_count(pb_epoch_domain *d);

#endif
