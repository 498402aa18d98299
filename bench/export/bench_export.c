/* bench_export BAKE [--scene SCENE] [--repeat N] [--zip N]: exports BAKE to
 * Ptex N times (default 3) into a scratch directory and prints, for the
 * best run, the export's wall and CPU seconds, faces and texels per
 * second, the bytes of the .ptx files against the bake's atlas files (both
 * per stored texel), and the process's peak resident memory.  Typical:
 *
 *     paintbake demo --fast demo && bench_export demo/bake --scene demo/scene.json
 *
 * One line at the end is machine-readable:
 *   export: seconds=S scene_seconds=R cpu_seconds=C faces=F texels=T ptex_bytes=P bake_bytes=B
 * ratio=P/B
 */
#define _POSIX_C_SOURCE 200809L
#include "bench_util.h"

#include <paintbake/export.h>
#include <paintbake/sampler.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

/* The bake's files as the manifest records them. */
static unsigned long long bake_bytes(const char *bake)
{
    pb_sampler *s = NULL;
    pb_error err;
    if (pb_sampler_open(bake, NULL, &s, &err) != PB_OK)
        pb_bench_die("cannot open the bake", &err);
    unsigned long long total = 0;
    for (size_t i = 0; i < pb_sampler_file_count(s); i++) {
        pb_sampler_file_info f;
        if (pb_sampler_get_file(s, i, &f, &err) == PB_OK)
            total += f.bytes;
    }
    pb_sampler_close(s);
    return total;
}

int main(int argc, char **argv)
{
    pb_bench_set_program("bench_export");
    const char *bake = NULL;
    pb_export_ptex_options o;
    memset(&o, 0, sizeof o);
    long repeat = 3;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--scene") == 0 && i + 1 < argc)
            o.scene_path = argv[++i];
        else if (strcmp(argv[i], "--repeat") == 0 && i + 1 < argc)
            repeat = pb_bench_option_long("--repeat", argv[++i], 1, 100);
        else if (strcmp(argv[i], "--zip") == 0 && i + 1 < argc)
            o.zip_level = (int)pb_bench_option_long("--zip", argv[++i], 1, 9);
        else if (argv[i][0] != '-' && !bake)
            bake = argv[i];
        else
            pb_bench_usage_error("usage: bench_export BAKE [--scene SCENE] [--repeat N] [--zip N]");
    }
    if (!bake)
        pb_bench_usage_error("usage: bench_export BAKE [--scene SCENE] [--repeat N] [--zip N]");
    char dir[] = "/tmp/pb_bench_export_XXXXXX";
    if (!mkdtemp(dir))
        pb_bench_die("cannot make a scratch directory", NULL);
    char out[64];
    snprintf(out, sizeof out, "%s/ptex", dir);
    pb_export_ptex_stats best, stats;
    memset(&best, 0, sizeof best);
    double best_wall = 1e300, best_cpu = 0;
    for (long r = 0; r < repeat; r++) {
        pb_error err;
        double cpu0 = pb_bench_process_cpu_seconds();
        if (pb_export_ptex(bake, out, &o, &stats, &err) != PB_OK)
            pb_bench_die("export failed", &err);
        double cpu = pb_bench_process_cpu_seconds() - cpu0;
        if (stats.seconds < best_wall) {
            best_wall = stats.seconds;
            best_cpu = cpu;
            best = stats;
        }
    }
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    unsigned long long bb = bake_bytes(bake);
    printf("bake:   %s: %llu bytes in its texture files, %.3f bytes per stored texel\n", bake, bb,
           best.texels ? (double)bb / (double)best.texels : 0.0);
    printf("ptex:   %zu files, %zu faces (%zu constant), %llu texels, %llu bytes, %.3f bytes per "
           "texel (%.3fx the bake)\n",
           best.files, best.faces, best.constant_faces, (unsigned long long)best.texels,
           (unsigned long long)best.bytes,
           best.texels ? (double)best.bytes / (double)best.texels : 0.0,
           bb ? (double)best.bytes / (double)bb : 0.0);
    printf("time:   best of %ld: %.3f s wall (%.3f s of it reading the scene), %.3f s CPU, %.0f "
           "faces/s, %.2f Mtexels/s (CPU)\n",
           repeat, best_wall, best.scene_seconds, best_cpu, (double)best.faces / best_wall,
           best_cpu > 0 ? (double)best.texels / best_cpu * 1e-6 : 0.0);
    printf("memory: peak RSS %.1f MB\n", (double)ru.ru_maxrss / 1024.0);
    printf("export: seconds=%.4f scene_seconds=%.4f cpu_seconds=%.4f faces=%zu texels=%llu "
           "ptex_bytes=%llu "
           "bake_bytes=%llu ratio=%.3f\n",
           best_wall, best.scene_seconds, best_cpu, best.faces, (unsigned long long)best.texels,
           (unsigned long long)best.bytes, bb, bb ? (double)best.bytes / (double)bb : 0.0);
    pb_bench_remove_dir(dir);
    return 0;
}
