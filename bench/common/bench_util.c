/* Bench helpers (bench_util.h). */
/* nftw and its FTW_DEPTH / FTW_PHYS flags are XSI, beyond plain POSIX. */
#define _XOPEN_SOURCE 700
#include "bench_util.h"

#include <ctype.h>
#include <errno.h>
#include <ftw.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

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

void pb_bench_usage_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "%s: ", program);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    exit(2);
}

/* strtol and strtod skip leading white space; an option value with any is
 * a typo, not a number. */
static int starts_with_space(const char *text)
{
    return isspace((unsigned char)text[0]) != 0;
}

long pb_bench_option_long(const char *name, const char *text, long min, long max)
{
    char *end = NULL;
    errno = 0;
    long value = starts_with_space(text) ? 0 : strtol(text, &end, 10);
    if (end == NULL || end == text || *end != '\0')
        pb_bench_usage_error("%s: '%s' is not a whole number", name, text);
    if (errno == ERANGE || value < min || value > max)
        pb_bench_usage_error("%s: '%s' is out of range %ld..%ld", name, text, min, max);
    return value;
}

double pb_bench_option_double(const char *name, const char *text, double min, double max)
{
    char *end = NULL;
    errno = 0;
    double value = starts_with_space(text) ? 0.0 : strtod(text, &end);
    if (end == NULL || end == text || *end != '\0')
        pb_bench_usage_error("%s: '%s' is not a number", name, text);
    if (!isfinite(value) || (errno == ERANGE && value != 0.0) || value < min || value > max)
        pb_bench_usage_error("%s: '%s' is out of range %g..%g", name, text, min, max);
    return value;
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

double pb_bench_rss_mb(void)
{
    /* statm is one line, "size resident shared ..." in pages; read as text
     * and parsed with strtol (fscanf's %ld has undefined behaviour on
     * overflow). */
    char line[256];
    FILE *f = fopen("/proc/self/statm", "r");
    if (!f)
        return 0.0;
    const char *ok = fgets(line, sizeof line, f);
    fclose(f);
    if (!ok)
        return 0.0;
    char *end = NULL;
    errno = 0;
    if (strtol(line, &end, 10) < 0 || end == line || *end != ' ') /* total size: skipped */
        return 0.0;
    const char *resident_text = end;
    long resident = strtol(resident_text, &end, 10);
    if (end == resident_text || errno == ERANGE || resident < 0)
        return 0.0;
    return (double)resident * (double)sysconf(_SC_PAGESIZE) / (1024.0 * 1024.0);
}

static int remove_entry(const char *path, const struct stat *st, int type, struct FTW *ftw)
{
    (void)st, (void)type, (void)ftw;
    if (remove(path) != 0)
        fprintf(stderr, "%s: could not remove %s\n", program, path);
    return 0; /* keep going: remove what can be removed */
}

void pb_bench_remove_dir(const char *dir)
{
    /* nftw, not system("rm -rf ..."): no shell to quote the path for.
     * FTW_DEPTH visits a directory after its entries, so it is empty when
     * removed; FTW_PHYS removes a symbolic link instead of following it. */
    if (nftw(dir, remove_entry, 16, FTW_DEPTH | FTW_PHYS) != 0)
        fprintf(stderr, "%s: could not remove %s\n", program, dir);
}
