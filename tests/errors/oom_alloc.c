/* The in-process allocator of oom_alloc.h.  The C library's allocator is
 * looked up at the first call (dlsym: ISO C has no object-to-function
 * cast, hence the copies); a call made by dlsym itself meanwhile gets no
 * memory, which glibc's lookup copes with. */
#define _GNU_SOURCE
#include "oom_alloc.h"

#include <dlfcn.h>
#include <errno.h>
#include <stddef.h>
#include <string.h>

void *malloc(size_t size);
void *calloc(size_t count, size_t size);
void *realloc(void *p, size_t size);

int pb_oom_armed;
long pb_oom_calls, pb_oom_fail_at;

static int should_fail(void)
{
    if (!pb_oom_armed)
        return 0;
    /* atomic: a bake's worker thread allocates beside its monitor */
    if (__atomic_add_fetch(&pb_oom_calls, 1, __ATOMIC_RELAXED) != pb_oom_fail_at)
        return 0;
    errno = ENOMEM;
    return 1;
}

typedef void *(*malloc_fn)(size_t);
typedef void *(*calloc_fn)(size_t, size_t);
typedef void *(*realloc_fn)(void *, size_t);
static malloc_fn next_malloc;
static calloc_fn next_calloc;
static realloc_fn next_realloc;
static int finding;

static void find_next(void)
{
    if (next_malloc || finding)
        return;
    finding = 1;
    void *m = dlsym(RTLD_NEXT, "malloc"), *c = dlsym(RTLD_NEXT, "calloc"),
         *r = dlsym(RTLD_NEXT, "realloc");
    memcpy(&next_calloc, &c, sizeof c);
    memcpy(&next_realloc, &r, sizeof r);
    memcpy(&next_malloc, &m, sizeof m);
    finding = 0;
}

void *malloc(size_t size)
{
    find_next();
    return should_fail() || !next_malloc ? NULL : next_malloc(size);
}

void *calloc(size_t count, size_t size)
{
    find_next();
    return should_fail() || !next_calloc ? NULL : next_calloc(count, size);
}

void *realloc(void *p, size_t size)
{
    find_next();
    return should_fail() || !next_realloc ? NULL : next_realloc(p, size);
}
