/* The descriptor budget (texture_budget.h).
 *
 * The budget keeps the textures holding descriptors in a list, in no
 * order: a read stores the budget's clock in its texture without taking
 * the budget's lock, and an eviction scans the list for the oldest.  A
 * scan costs what a reopen costs (a few hundred textures at most), and
 * reopens are what the cap makes rare, so the common read stays one
 * shared lock and two atomics.
 *
 * Lock order: a texture's handles_lock, then the budget's lock.  An
 * eviction holds the budget's lock and only try-locks a victim's
 * handles_lock, so it never waits for a read: a texture being read is
 * skipped and the cap is passed for as long as the reads last. */
#define _POSIX_C_SOURCE 200809L
#include "texture/texture_budget.h"

#include "texture/texture_backend.h"

#include <stdint.h>
#include <stdlib.h>
#include <sys/resource.h>

struct pb_texture_budget {
    pthread_mutex_t lock;
    pb_texture *open; /* the textures holding descriptors */
    size_t open_count, cap;
    _Atomic uint64_t clock;
};

/* Victims tried per eviction before the cap is left passed. */
enum { MAX_SKIPPED = 8 };

size_t pb_texture_budget_default(void)
{
    struct rlimit rl;
    size_t limit = 1024; /* the common soft limit, if the query fails */
    if (getrlimit(RLIMIT_NOFILE, &rl) == 0)
        limit =
            rl.rlim_cur == RLIM_INFINITY || rl.rlim_cur > SIZE_MAX ? SIZE_MAX : (size_t)rl.rlim_cur;
    size_t share = limit / 8;
    return share < 16 ? 16 : share > 512 ? 512 : share;
}

pb_result pb_texture_budget_create(size_t max_open, pb_texture_budget **out, pb_error *err)
{
    *out = NULL;
    pb_texture_budget *b = calloc(1, sizeof *b);
    if (b == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    if (pthread_mutex_init(&b->lock, NULL) != 0) {
        free(b);
        return pb_error_set(err, PB_ERR_INTERNAL, NULL, 0, "cannot create a mutex");
    }
    b->cap = max_open ? max_open : pb_texture_budget_default();
    *out = b;
    return PB_OK;
}

void pb_texture_budget_destroy(pb_texture_budget *b)
{
    if (b == NULL)
        return;
    pthread_mutex_destroy(&b->lock);
    free(b);
}

size_t pb_texture_budget_open_count(pb_texture_budget *b)
{
    pthread_mutex_lock(&b->lock);
    size_t n = b->open_count;
    pthread_mutex_unlock(&b->lock);
    return n;
}

size_t pb_texture_budget_cap(const pb_texture_budget *b)
{
    return b->cap;
}

/* ---- the list (the budget's lock held) ---- */

static void link_open(pb_texture_budget *b, pb_texture *t)
{
    t->budget_prev = NULL;
    t->budget_next = b->open;
    if (b->open)
        b->open->budget_prev = t;
    b->open = t;
    b->open_count++;
}

static void unlink_open(pb_texture_budget *b, pb_texture *t)
{
    if (t->budget_prev)
        t->budget_prev->budget_next = t->budget_next;
    else
        b->open = t->budget_next;
    if (t->budget_next)
        t->budget_next->budget_prev = t->budget_prev;
    t->budget_prev = t->budget_next = NULL;
    b->open_count--;
}

static void touch(pb_texture_budget *b, pb_texture *t)
{
    atomic_store_explicit(&t->last_read,
                          atomic_fetch_add_explicit(&b->clock, 1, memory_order_relaxed) + 1,
                          memory_order_relaxed);
}

/* Closes the descriptors of the textures read least recently while more
 * than the cap hold some; never `keep`'s (the caller's, just opened). */
static void enforce(pb_texture_budget *b, const pb_texture *keep)
{
    const pb_texture *skipped[MAX_SKIPPED];
    size_t skipped_count = 0;
    pthread_mutex_lock(&b->lock);
    while (b->open_count > b->cap && skipped_count < MAX_SKIPPED) {
        pb_texture *victim = NULL;
        uint64_t oldest = UINT64_MAX;
        for (pb_texture *t = b->open; t; t = t->budget_next) {
            bool skip = t == keep;
            for (size_t i = 0; i < skipped_count && !skip; i++)
                skip = skipped[i] == t;
            uint64_t when = atomic_load_explicit(&t->last_read, memory_order_relaxed);
            if (!skip && when < oldest) {
                oldest = when;
                victim = t;
            }
        }
        if (victim == NULL)
            break;
        if (pthread_rwlock_trywrlock(&victim->handles_lock) != 0) {
            skipped[skipped_count++] = victim; /* being read */
            continue;
        }
        victim->ops->release(victim);
        victim->handles_open = false;
        unlink_open(b, victim);
        pthread_rwlock_unlock(&victim->handles_lock);
    }
    pthread_mutex_unlock(&b->lock);
}

pb_result pb_texture_join_budget(pb_texture *t, pb_texture_budget *b, pb_error *err)
{
    if (pthread_rwlock_init(&t->handles_lock, NULL) != 0)
        return pb_error_set(err, PB_ERR_INTERNAL, t->path, 0, "cannot create a lock");
    t->budget = b;
    t->handles_open = true;
    touch(b, t);
    pthread_mutex_lock(&b->lock);
    link_open(b, t);
    pthread_mutex_unlock(&b->lock);
    enforce(b, t);
    return PB_OK;
}

void pb_texture_leave_budget(pb_texture *t)
{
    pb_texture_budget *b = t->budget;
    pthread_mutex_lock(&b->lock);
    if (t->handles_open)
        unlink_open(b, t);
    pthread_mutex_unlock(&b->lock);
    pthread_rwlock_destroy(&t->handles_lock);
    t->budget = NULL;
}

pb_result pb_texture_budget_read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                      void *out, bool native, pb_error *err)
{
    pb_texture_budget *b = t->budget;
    bool reopened = false;
    pthread_rwlock_rdlock(&t->handles_lock);
    while (!t->handles_open) {
        pthread_rwlock_unlock(&t->handles_lock);
        pthread_rwlock_wrlock(&t->handles_lock);
        if (!t->handles_open) {
            pb_result r = t->ops->reopen(t, err);
            if (r != PB_OK) {
                pthread_rwlock_unlock(&t->handles_lock);
                pb_error_set_where(err, "tile (%u, %u), level %zu", tile_x, tile_y, level);
                return r;
            }
            touch(b, t);
            pthread_mutex_lock(&b->lock);
            link_open(b, t);
            t->handles_open = true;
            pthread_mutex_unlock(&b->lock);
            reopened = true;
        }
        /* shared again; the budget may close it in between, hence the loop */
        pthread_rwlock_unlock(&t->handles_lock);
        pthread_rwlock_rdlock(&t->handles_lock);
    }
    touch(b, t);
    pb_result r = pb_texture_backend_read(t, level, tile_x, tile_y, out, native, err);
    pthread_rwlock_unlock(&t->handles_lock);
    if (reopened)
        enforce(b, t);
    return r;
}
