/* bench_point_c: point lookups through the C API, timed, for comparison with
 * the Python module's vectorised Sampler.point (bench_point.py) and as the
 * reference the Python tests compare it with bit for bit.
 *
 *   bench_point_c BAKE SUBDIV VAR LOOKUPS [--repeat R] [--out VALUES]
 *
 * LOOKUPS is a file of records of six little-endian 8-byte fields (int64
 * face, int64 quad, float64 u, v, du, dv), the layout numpy writes for a
 * structured array; the program looks each up with pb_sampler_point in file
 * order, R times after one untimed pass that warms the tile cache (as the
 * Python side does), and prints `c_seconds=S c_cpu_seconds=T lookups=N`:
 * the fastest pass in wall time and in this thread's CPU time (which a
 * loaded machine distorts less).  VALUES receives the float32 results of the last pass, N x
 * (channels + 1), for a bitwise comparison.  The loop is the plainest one a
 * C caller writes, which is what the Python module's loop must match.
 */
#define _POSIX_C_SOURCE 200809L
#include <paintbake/sampler.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct lookup {
    int64_t face, quad;
    double u, v, du, dv;
} lookup;

static double clock_seconds(clockid_t clock)
{
    struct timespec t;
    clock_gettime(clock, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static lookup *read_lookups(const char *path, size_t *out_count)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "bench_point_c: %s: cannot open\n", path);
        return NULL;
    }
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fseek(f, 0, SEEK_SET);
    size_t count = size > 0 ? (size_t)size / sizeof(lookup) : 0;
    lookup *lookups = malloc(count ? count * sizeof *lookups : 1);
    if (!lookups || fread(lookups, sizeof *lookups, count, f) != count) {
        fprintf(stderr, "bench_point_c: %s: cannot read %zu lookups\n", path, count);
        free(lookups);
        fclose(f);
        return NULL;
    }
    fclose(f);
    *out_count = count;
    return lookups;
}

static int run_pass(pb_sampler *sampler, size_t subdiv, size_t variable, const lookup *lookups,
                    size_t count, size_t width, float *out)
{
    pb_error err;
    pb_error_clear(&err);
    for (size_t i = 0; i < count; i++) {
        const lookup *l = &lookups[i];
        if (pb_sampler_point(sampler, subdiv, (uint32_t)l->face, (uint32_t)l->quad, variable, l->u,
                             l->v, l->du, l->dv, out + i * width, &err) != PB_OK) {
            char text[2048];
            fprintf(stderr, "bench_point_c: lookup %zu: %s\n", i,
                    pb_error_format(&err, text, sizeof text));
            return -1;
        }
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 5) {
        fprintf(stderr, "usage: bench_point_c BAKE SUBDIV VAR LOOKUPS [--repeat R] "
                        "[--out VALUES]\n");
        return 2;
    }
    int repeat = 3;
    const char *out_path = NULL;
    for (int i = 5; i + 1 < argc; i += 2) {
        if (strcmp(argv[i], "--repeat") == 0)
            repeat = (int)strtol(argv[i + 1], NULL, 10);
        else if (strcmp(argv[i], "--out") == 0)
            out_path = argv[i + 1];
    }
    if (repeat < 1)
        repeat = 1;
    size_t count = 0;
    lookup *lookups = read_lookups(argv[4], &count);
    if (!lookups)
        return 1;
    pb_error err;
    pb_error_clear(&err);
    pb_sampler *sampler = NULL;
    size_t subdiv = 0, variable = 0;
    char text[2048];
    if (pb_sampler_open(argv[1], NULL, &sampler, &err) != PB_OK ||
        pb_sampler_find_subdiv(sampler, argv[2], &subdiv, &err) != PB_OK ||
        pb_sampler_find_variable(sampler, argv[3], &variable, &err) != PB_OK) {
        fprintf(stderr, "bench_point_c: %s\n", pb_error_format(&err, text, sizeof text));
        pb_sampler_close(sampler);
        free(lookups);
        return 1;
    }
    const size_t width = pb_sampler_variable_channels(sampler, variable) + 1;
    float *out = malloc((count ? count : 1) * width * sizeof *out);
    int status = out ? 0 : 1;
    double best = -1, best_cpu = -1;
    for (int pass = 0; pass <= repeat && status == 0; pass++) {
        const double start = clock_seconds(CLOCK_MONOTONIC);
        const double start_cpu = clock_seconds(CLOCK_THREAD_CPUTIME_ID);
        if (run_pass(sampler, subdiv, variable, lookups, count, width, out) != 0)
            status = 1;
        const double seconds = clock_seconds(CLOCK_MONOTONIC) - start;
        const double cpu = clock_seconds(CLOCK_THREAD_CPUTIME_ID) - start_cpu;
        if (pass > 0 && (best < 0 || seconds < best))
            best = seconds;
        if (pass > 0 && (best_cpu < 0 || cpu < best_cpu))
            best_cpu = cpu;
    }
    if (status == 0 && out_path) {
        FILE *f = fopen(out_path, "wb");
        if (!f || fwrite(out, sizeof *out, count * width, f) != count * width) {
            fprintf(stderr, "bench_point_c: %s: cannot write\n", out_path);
            status = 1;
        }
        if (f && fclose(f) != 0)
            status = 1;
    }
    if (status == 0)
        printf("c_seconds=%.6f c_cpu_seconds=%.6f lookups=%zu\n", best, best_cpu, count);
    free(out);
    free(lookups);
    pb_sampler_close(sampler);
    return status;
}
