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

/* Marks the functions below that exit, so that compilers and the static
 * analysers know a failed check does not fall through.  In C, the GNU
 * attribute with no #ifdef __GNUC__ around it: cppcheck 2.10 defines no
 * __GNUC__ and does not read C11's _Noreturn, so either way it took every
 * pb_bench_die for a call that returns (a "null dereference" after each
 * failed fopen).  The bench programs are built by gcc or clang only. */
#ifdef __cplusplus
#define PB_BENCH_NORETURN [[noreturn]]
#else
#define PB_BENCH_NORETURN __attribute__((noreturn))
#endif

/* Prints "PROGRAM: WHAT" and, with an error, ": " and the formatted error
 * on standard error; exits 1. */
PB_BENCH_NORETURN void pb_bench_die(const char *what, const pb_error *err);

/* Prints "PROGRAM: " and the formatted message on standard error; exits 2,
 * the usage status. */
PB_BENCH_NORETURN void pb_bench_usage_error(const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 1, 2)))
#endif
    ;

/* The value TEXT of option NAME ("--rows") as a whole decimal number (an
 * optional sign, digits, nothing before or after them) within [min, max];
 * anything else is a usage error ("bench_bake: --rows: 'x' is not a whole
 * number", "... '2' is out of range 3..4096").  atoi took "12x" for 12 and
 * "x" for 0. */
long pb_bench_option_long(const char *name, const char *text, long min, long max);

/* The same for a finite floating-point number (strtod syntax, whole
 * string). */
double pb_bench_option_double(const char *name, const char *text, double min, double max);

/* Seconds on CLOCK_MONOTONIC: wall time between two calls. */
double pb_bench_wall_seconds(void);

/* CPU seconds of the whole process (user + system, all threads): for
 * one-thread runs, the time the work took with the other processes on the
 * machine taken out. */
double pb_bench_process_cpu_seconds(void);

/* CPU seconds of the calling thread: a loop on one thread, on a machine
 * shared with other jobs, without the time they take the core away. */
double pb_bench_thread_cpu_seconds(void);

/* Resident set size of the process in MB, from /proc/self/statm; 0 where
 * it cannot be read. */
double pb_bench_rss_mb(void);

/* Removes DIR and everything below it (symbolic links are removed, never
 * followed); a failure is a warning (the result printed stands), not an
 * error. */
void pb_bench_remove_dir(const char *dir);

#ifdef __cplusplus
}
#endif

#endif
