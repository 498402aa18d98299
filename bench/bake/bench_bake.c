/* bench_bake: how fast `paintbake bake` turns live paint into files.
 *
 * The scene (bench/common/bench_scene.h) is built in a temporary
 * directory: a lumpy UV sphere in 2 poses, each painted by 6 views (W x W
 * pixels) with two variables, Cs (3 channels) and Ks (1): the
 * "6-view, 2-pose" case.  --away-views N adds N views (split over the
 * poses) that look away from the sphere: with per-quad culling they should
 * cost the bake next to nothing.
 *
 * One run = pb_bake_run of the whole scene (atlas, TIFF, half by default).
 * Runs alternate 1 thread and T threads, repeat by repeat, so load from
 * other processes hits both; the best run of each is printed, with:
 *   mp_per_s     grid points shaded (each variable counted) per wall second
 *                of the whole bake;
 *   in_shade     the share of thread time inside pb_shader_shade_grid (the
 *                paint evaluation), over wall time x threads;
 *   outside      1 - in_shade - the live shader's setup (its depth maps, also
 *                paint evaluation), i.e. what the baker itself costs:
 *                resolution probe, copies, compression, file writing;
 *   bytes_per_texel  file bytes / texels stored (all levels, per channel set);
 * and parallel_efficiency = t(1) / (T * t(T)). */
#define _POSIX_C_SOURCE 200809L
#include "bench_scene.h"
#include "bench_util.h"

#include <paintbake/bake.h>
#include <paintbake/paintbake.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef struct run {
    double seconds, in_shade, setup_share, outside, mps, bytes_per_texel;
    double cpu_in_shade, cpu_setup, cpu_outside;
    pb_bake_stats stats;
} run;

static run bake_once(const pb_scene *scene, const pb_bake_options *base, unsigned threads,
                     const char *out)
{
    pb_bake_options o = *base;
    o.thread_count = threads;
    pb_bake_stats st;
    pb_error err;
    if (pb_bake_run(scene, &o, out, NULL, NULL, &st, &err) != PB_OK)
        pb_bench_die("bake", &err);
    run r;
    r.stats = st;
    r.seconds = st.seconds;
    r.in_shade = st.shade_grid_seconds / (st.seconds * threads);
    r.setup_share = st.setup_seconds / st.seconds;
    r.outside = 1.0 - r.in_shade - r.setup_share;
    r.mps = (double)st.micropolygons / st.seconds;
    r.bytes_per_texel = st.texels ? (double)st.bytes / (double)st.texels : 0.0;
    r.cpu_in_shade = st.shade_grid_cpu_seconds / st.cpu_seconds;
    r.cpu_setup = st.setup_cpu_seconds / st.cpu_seconds;
    r.cpu_outside = 1.0 - r.cpu_in_shade - r.cpu_setup;
    return r;
}

static void print_run(unsigned threads, const run *r)
{
    const pb_bake_stats *s = &r->stats;
    printf("threads=%u seconds=%.3f mp=%llu mp_per_s=%.4g in_shade=%.3f setup=%.3f "
           "outside=%.3f (setup %.3f s, rates %.3f s, plan %.3f s, shade stage %.3f s, manifest "
           "%.3f s; "
           "in shade_grid %.3f thread-s, writing files %.3f thread-s) "
           "files=%zu bytes=%llu "
           "texels=%llu bytes_per_texel=%.3f\n",
           threads, r->seconds, (unsigned long long)s->micropolygons, r->mps, r->in_shade,
           r->setup_share, r->outside, s->setup_seconds, s->rate_seconds, s->plan_seconds,
           s->shade_seconds, s->write_seconds, s->shade_grid_seconds, s->file_write_seconds,
           s->file_count, (unsigned long long)s->bytes, (unsigned long long)s->texels,
           r->bytes_per_texel);
    printf("  cpu: seconds=%.3f in_shade=%.3f setup=%.3f outside=%.3f\n", s->cpu_seconds,
           r->cpu_in_shade, r->cpu_setup, r->cpu_outside);
}

int main(int argc, char **argv)
{
    pb_bench_set_program("bench_bake");
    int rows = 24, cols = 48, repeat = 3, poses = 2, away = 0;
    uint32_t size = 512, max_res = 32;
    unsigned threads = 2;
    pb_bake_options base;
    memset(&base, 0, sizeof base);
    /* Ranges: the sphere needs 3 bands of 3 quads, and 4096 x 4096 keeps
     * its vertex numbers in an int; the library checks that max-res is a
     * power of two (0 = the scene's). */
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has_value = i + 1 < argc;
        if (has_value && !strcmp(a, "--rows"))
            rows = (int)pb_bench_option_long(a, argv[++i], 3, 4096);
        else if (has_value && !strcmp(a, "--cols"))
            cols = (int)pb_bench_option_long(a, argv[++i], 3, 4096);
        else if (has_value && !strcmp(a, "--size"))
            size = (uint32_t)pb_bench_option_long(a, argv[++i], 16, 8192);
        else if (has_value && !strcmp(a, "--max-res"))
            max_res = (uint32_t)pb_bench_option_long(a, argv[++i], 0, PB_MAX_DICE_RATE);
        else if (has_value && !strcmp(a, "--poses"))
            poses = (int)pb_bench_option_long(a, argv[++i], 1, 2);
        else if (has_value && !strcmp(a, "--away-views"))
            away = (int)pb_bench_option_long(a, argv[++i], 0, 120);
        else if (has_value && !strcmp(a, "--threads"))
            threads = (unsigned)pb_bench_option_long(a, argv[++i], 1, 1024);
        else if (has_value && !strcmp(a, "--repeat"))
            repeat = (int)pb_bench_option_long(a, argv[++i], 1, 1000);
        else if (!strcmp(a, "--vertices"))
            base.sample = PB_SAMPLE_VERTICES;
        else if (!strcmp(a, "--float"))
            base.data = PB_TEXTURE_FLOAT;
        else if (!strcmp(a, "--exr"))
            base.format = PB_TEXTURE_EXR;
        else if (!strcmp(a, "--no-compression"))
            base.compression = PB_TEXTURE_COMPRESSION_NONE;
        else if (!strcmp(a, "--perquad"))
            base.layout = PB_BAKE_LAYOUT_PERQUAD;
        else if (has_value && !strcmp(a, "--zip-level"))
            base.zip_level = (int)pb_bench_option_long(a, argv[++i], 1, 9);
        else {
            int help = !strcmp(a, "--help");
            fprintf(help ? stdout : stderr,
                    "usage: bench_bake [--rows R] [--cols C] [--size W] [--max-res N] "
                    "[--poses 1|2] [--away-views N] [--threads T] [--repeat N]\n"
                    "                  [--vertices] [--float] [--exr] [--perquad] "
                    "[--no-compression] [--zip-level 1..9]\n");
            return help ? 0 : 2;
        }
    }
    base.max_resolution = max_res;

    char dir[] = "/tmp/pb_bench_bake_XXXXXX";
    if (!mkdtemp(dir))
        pb_bench_die("mkdtemp", NULL);
    char path[512], out[512];
    /* --away-views N: N more views in all, split over the poses */
    int away_per_pose = (away + poses - 1) / poses;
    pb_bench_write_sphere_scene_away(dir, rows, cols, size, poses, 0, away_per_pose);
    snprintf(path, sizeof path, "%s/scene.json", dir);
    pb_scene *scene = NULL;
    pb_error err;
    if (pb_scene_read(path, NULL, &scene, &err) != PB_OK)
        pb_bench_die("scene", &err);
    snprintf(out, sizeof out, "%s/out", dir);

    printf("# scene: UV sphere %dx%d, %zu quads, %d pose(s) x (6 + %d away) views %ux%u, "
           "Cs(3)+Ks(1), max_res %u, %s %s %s %s, zip level %d; best of %d\n",
           rows, cols, pb_subdiv_quad_count(scene->subdivs[0].subdiv), poses, away_per_pose, size,
           size, max_res, base.layout == PB_BAKE_LAYOUT_PERQUAD ? "perquad" : "atlas",
           base.format == PB_TEXTURE_EXR ? "exr" : "tiff",
           base.data == PB_TEXTURE_FLOAT ? "float" : "half",
           base.sample == PB_SAMPLE_VERTICES ? "vertices" : "centers",
           base.zip_level ? base.zip_level : PB_TEXTURE_DEFAULT_ZIP_LEVEL, repeat);
    run best1, bestT;
    memset(&best1, 0, sizeof best1);
    memset(&bestT, 0, sizeof bestT);
    for (int r = 0; r < repeat; r++) {
        run a = bake_once(scene, &base, 1, out);
        if (r == 0 || a.seconds < best1.seconds)
            best1 = a;
        if (threads > 1) {
            run b = bake_once(scene, &base, threads, out);
            if (r == 0 || b.seconds < bestT.seconds)
                bestT = b;
        }
    }
    print_run(1, &best1);
    if (threads > 1) {
        print_run(threads, &bestT);
        printf("parallel_efficiency=%.3f (wall: t1 %.3f s / (%u x t%u %.3f s)); "
               "cpu_efficiency=%.3f (cpu1 %.3f s / cpu%u %.3f s)\n",
               best1.seconds / (threads * bestT.seconds), best1.seconds, threads, threads,
               bestT.seconds, best1.stats.cpu_seconds / bestT.stats.cpu_seconds,
               best1.stats.cpu_seconds, threads, bestT.stats.cpu_seconds);
    }
    pb_scene_destroy(scene);
    pb_bench_remove_dir(dir);
    return 0;
}
