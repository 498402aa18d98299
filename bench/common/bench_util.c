/* Bench helpers (bench_util.h). */
#define _POSIX_C_SOURCE 200809L
#include "bench_util.h"

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static const char *program = "bench";

void pb_bench_set_program(const char *name)
{
    program = name;
}

void pb_bench_die(const char *what, const pb_error *err)
{
    char buf[2048];
    fprintf(stderr, "%s: %s%s%s\n", program, what, err ? ": " : "",
            err ? pb_error_format(err, buf, sizeof buf) : "");
    exit(1);
}

static double clock_seconds(clockid_t clock)
{
    struct timespec ts;
    clock_gettime(clock, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

double pb_bench_wall_seconds(void)
{
    return clock_seconds(CLOCK_MONOTONIC);
}

double pb_bench_process_cpu_seconds(void)
{
    return clock_seconds(CLOCK_PROCESS_CPUTIME_ID);
}

double pb_bench_thread_cpu_seconds(void)
{
    return clock_seconds(CLOCK_THREAD_CPUTIME_ID);
}

void pb_bench_remove_dir(const char *dir)
{
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "%s: could not remove %s\n", program, dir);
}
