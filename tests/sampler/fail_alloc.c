/* A test-only allocator for LD_PRELOAD: with PB_FAIL_ALLOC=N in the
 * environment, the N-th call (from 1) of malloc, calloc or realloc fails as
 * an exhausted heap does (NULL, errno ENOMEM), and every other call is
 * glibc's.  With PB_FAIL_ALLOC_COUNT=1 the count of calls is printed to
 * stderr at exit, so a sweep knows how far to go.  oom_sweep.sh uses it to
 * fail each allocation of a CLI run in turn.  With PB_FAIL_ALLOC_OVER=BYTES
 * every call for more than BYTES fails instead: the same allocations fail
 * on every build, which the error catalogue's out-of-memory entries need
 * (tests/errors/run_case.sh). */
#define _GNU_SOURCE
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

void *__libc_malloc(size_t size);
void *__libc_calloc(size_t count, size_t size);
void *__libc_realloc(void *p, size_t size);

void *malloc(size_t size);
void *calloc(size_t count, size_t size);
void *realloc(void *p, size_t size);

static long fail_at = -2; /* -2: not read yet; -1: never */
static long calls;
static size_t fail_over; /* 0: no size fails */

static void report(void)
{
    char line[64];
    int n = snprintf(line, sizeof line, "fail_alloc: %ld calls\n", calls);
    if (n > 0)
        (void)!write(2, line, (size_t)n);
}

static int should_fail(size_t size)
{
    if (fail_at == -2) {
        fail_at = -1; /* getenv does not allocate */
        const char *v = getenv("PB_FAIL_ALLOC");
        if (v)
            fail_at = strtol(v, NULL, 10);
        const char *o = getenv("PB_FAIL_ALLOC_OVER");
        if (o)
            fail_over = strtoul(o, NULL, 10);
        const char *c = getenv("PB_FAIL_ALLOC_COUNT");
        if (c && c[0] == '1')
            atexit(report);
    }
    long n = __atomic_add_fetch(&calls, 1, __ATOMIC_RELAXED);
    if (n != fail_at && (fail_over == 0 || size <= fail_over))
        return 0;
    errno = ENOMEM;
    return 1;
}

void *malloc(size_t size)
{
    return should_fail(size) ? NULL : __libc_malloc(size);
}

void *calloc(size_t count, size_t size)
{
    return should_fail(count > 0 && size > SIZE_MAX / count ? SIZE_MAX : count * size)
               ? NULL
               : __libc_calloc(count, size);
}

void *realloc(void *p, size_t size)
{
    return should_fail(size) ? NULL : __libc_realloc(p, size);
}
