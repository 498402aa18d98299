/* What every bench program needs and none should write again: clocks,
 * a fatal error that names the program, and a scratch directory removed at
 * the end.  Benchmarks are not the library: these print and exit. */
#ifndef PB_BENCH_UTIL_H
#define PB_BENCH_UTIL_H

#include <paintbake/core.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Names the program in pb_bench_die's messages ("bench_bake: ..."); main
 * calls it first. */
void pb_bench_set_program(const char *name);

/* Prints "PROGRAM: WHAT" and, with an error, ": " and the formatted error
 * on standard error; exits 1.  Marked noreturn so that compilers and the
 * static analysers know a failed check does not fall through. */
#if defined(__GNUC__)
__attribute__((noreturn))
#endif
void pb_bench_die(const char *what, const pb_error *err);

/* Seconds on CLOCK_MONOTONIC: wall time between two calls. */
double pb_bench_wall_seconds(void);

/* CPU seconds of the whole process (user + system, all threads): for
 * one-thread runs, the time the work took with the other processes on the
 * machine taken out. */
double pb_bench_process_cpu_seconds(void);

/* CPU seconds of the calling thread: a loop on one thread, on a machine
 * shared with other jobs, without the time they take the core away. */
double pb_bench_thread_cpu_seconds(void);

/* Removes DIR and everything below it; a failure is a warning (the result
 * printed stands), not an error. */
void pb_bench_remove_dir(const char *dir);

#ifdef __cplusplus
}
#endif

#endif
