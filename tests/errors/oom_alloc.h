/* An in-process allocator for out-of-memory tests (oom_alloc.c): a test
 * program linked with it has its own malloc, calloc and realloc, which
 * take the place of the C library's for every caller in the process
 * (libpaintbake, libtiff, OpenEXRCore, glibc's own fopen and strdup) and
 * pass on to them.  While `pb_oom_armed` is set each call is counted in
 * `pb_oom_calls`, and the one numbered `pb_oom_fail_at` (from 1) fails as
 * an exhausted heap does: NULL, errno ENOMEM.  A sweep runs an operation
 * once to count its allocations, then once per allocation with that one
 * failing. */
#ifndef PB_TESTS_ERRORS_OOM_ALLOC_H
#define PB_TESTS_ERRORS_OOM_ALLOC_H

extern int pb_oom_armed;
extern long pb_oom_calls, pb_oom_fail_at;

#endif
