/* bench_bake: how fast `paintbake bake` turns live paint into files.
 *
 * The scene is built in a temporary directory: a lumpy UV sphere (quads,
 * and triangle fans at the poles, so 3-quad faces too) in 2 poses (the
 * sphere, and the sphere twisted about its axis), each painted by 6 views
 * (+-x, +-y, +-z, W x W pixels, procedural PNG paint) with two variables,
 * Cs (3 channels) and Ks (1): the "6-view, 2-pose" case.  Each view
 * sees about half the sphere; the back half is occluded, so the depth-map
 * test does real work.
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
#include <paintbake/bake.h>
#include <paintbake/paintbake.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define PI 3.14159265358979323846

static void die(const char *what, const pb_error *err)
{
    char buf[2048];
    fprintf(stderr, "bench_bake: %s: %s\n", what, err ? pb_error_format(err, buf, sizeof buf) : "");
    exit(1);
}

/* twist != 0: the second pose, the sphere twisted about y by twist * y
 * radians (same topology). */
static void write_sphere(const char *path, int rows, int cols, double twist)
{
    FILE *f = fopen(path, "w");
    if (!f)
        die("cannot write the mesh", NULL);
    fprintf(f, "v 0 1 0\n");
    for (int i = 1; i < rows; i++)
        for (int j = 0; j < cols; j++) {
            double t = PI * i / rows, p = 2 * PI * j / cols;
            /* a little lumpy, so quads differ in size and K */
            double r = 1.0 + 0.05 * sin(3 * t) * cos(5 * p);
            double x = r * sin(t) * cos(p), y = r * cos(t), z = r * sin(t) * sin(p);
            double a = twist * y, ca = cos(a), sa = sin(a);
            fprintf(f, "v %.17g %.17g %.17g\n", ca * x - sa * z, y, sa * x + ca * z);
        }
    fprintf(f, "v 0 -1 0\n");
    const int south = 2 + (rows - 1) * cols;
#define V(i, j) (2 + ((i)-1) * cols + ((j) % cols))
    for (int j = 0; j < cols; j++)
        fprintf(f, "f 1 %d %d\n", V(1, j + 1), V(1, j));
    for (int i = 1; i < rows - 1; i++)
        for (int j = 0; j < cols; j++)
            fprintf(f, "f %d %d %d %d\n", V(i, j), V(i, j + 1), V(i + 1, j + 1), V(i + 1, j));
    for (int j = 0; j < cols; j++)
        fprintf(f, "f %d %d %d\n", V(rows - 1, j), V(rows - 1, j + 1), south);
#undef V
    fclose(f);
}

static void write_paint(const char *path, uint32_t size, uint32_t channels, int seed)
{
    pb_image *img = NULL;
    pb_error err;
    if (pb_image_create(size, size, channels, &img, &err) != PB_OK)
        die("image", &err);
    for (uint32_t y = 0; y < size; y++)
        for (uint32_t x = 0; x < size; x++)
            for (uint32_t c = 0; c < channels; c++)
                img->pixels[((size_t)y * size + x) * channels + c] =
                    (float)(0.5 + 0.45 * sin((x + 13.0 * seed) / (9.0 + c)) *
                                      cos((y + 7.0 * c) / (11.0 + seed)));
    if (pb_image_write_png(path, img, 8, 0, &err) != PB_OK)
        die("png", &err);
    pb_image_destroy(img);
}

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
        die("bake", &err);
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
    int rows = 24, cols = 48, repeat = 3, poses = 2;
    uint32_t size = 512, max_res = 32;
    unsigned threads = 2;
    pb_bake_options base;
    memset(&base, 0, sizeof base);
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--rows") && i + 1 < argc)
            rows = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--cols") && i + 1 < argc)
            cols = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--size") && i + 1 < argc)
            size = (uint32_t)atoi(argv[++i]);
        else if (!strcmp(argv[i], "--max-res") && i + 1 < argc)
            max_res = (uint32_t)atoi(argv[++i]);
        else if (!strcmp(argv[i], "--poses") && i + 1 < argc)
            poses = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--threads") && i + 1 < argc)
            threads = (unsigned)atoi(argv[++i]);
        else if (!strcmp(argv[i], "--repeat") && i + 1 < argc)
            repeat = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--vertices"))
            base.sample = PB_SAMPLE_VERTICES;
        else if (!strcmp(argv[i], "--float"))
            base.data = PB_TEXTURE_FLOAT;
        else if (!strcmp(argv[i], "--exr"))
            base.format = PB_TEXTURE_EXR;
        else if (!strcmp(argv[i], "--no-compression"))
            base.compression = PB_TEXTURE_COMPRESSION_NONE;
        else if (!strcmp(argv[i], "--perquad"))
            base.layout = PB_BAKE_LAYOUT_PERQUAD;
        else {
            printf("usage: bench_bake [--rows R] [--cols C] [--size W] [--max-res N] "
                   "[--threads T] [--repeat N] [--vertices] [--float] [--exr] [--perquad]\n"
                   "                  [--no-compression]\n");
            return strcmp(argv[i], "--help") ? 2 : 0;
        }
    }
    if (rows < 3 || cols < 3 || size < 16 || threads < 1 || repeat < 1 || poses < 1 || poses > 2)
        return 2;
    base.max_resolution = max_res;

    char dir[] = "/tmp/pb_bench_bake_XXXXXX";
    if (!mkdtemp(dir))
        die("mkdtemp", NULL);
    char path[512], out[512], json[8192];
    snprintf(path, sizeof path, "%s/sphere.obj", dir);
    write_sphere(path, rows, cols, 0.0);
    snprintf(path, sizeof path, "%s/twisted.obj", dir);
    write_sphere(path, rows, cols, 0.6);
    static const char *names[6] = {"px", "nx", "py", "ny", "pz", "nz"};
    static const double eyes[6][3] = {{4, 0, 0},  {-4, 0, 0}, {0, 4, 0},
                                      {0, -4, 0}, {0, 0, 4},  {0, 0, -4}};
    size_t n = (size_t)snprintf(json, sizeof json,
                                "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", "
                                "\"channels\": 3}, {\"name\": \"Ks\", \"channels\": 1}],\n"
                                " \"subdivs\": [{\"name\": \"sphere\", \"mesh\": \"sphere.obj\", "
                                "\"poses\": [\n");
    for (int pose = 0; pose < poses; pose++) {
        n += (size_t)snprintf(json + n, sizeof json - n, "%s{\"name\": \"%s\", %s\"views\": [\n",
                              pose ? "]}, " : "", pose ? "twisted" : "ref",
                              pose ? "\"mesh\": \"twisted.obj\", " : "");
        for (int v = 0; v < 6; v++) {
            char cs[600], ks[600];
            snprintf(cs, sizeof cs, "%s/%s%d_Cs.png", dir, names[v], pose);
            snprintf(ks, sizeof ks, "%s/%s%d_Ks.png", dir, names[v], pose);
            write_paint(cs, size, 3, v + 20 * pose);
            write_paint(ks, size, 1, v + 10 + 20 * pose);
            int updown = v == 2 || v == 3;
            n +=
                (size_t)snprintf(json + n, sizeof json - n,
                                 "  %s{\"name\": \"%s\", \"camera\": {\"eye\": [%g,%g,%g], "
                                 "\"look_at\": [0,0,0], \"up\": [0,%d,%d], \"fov_y_deg\": 35}, "
                                 "\"paint\": {\"Cs\": \"%s%d_Cs.png\", \"Ks\": \"%s%d_Ks.png\"}}\n",
                                 v ? "," : "", names[v], eyes[v][0], eyes[v][1], eyes[v][2],
                                 updown ? 0 : 1, updown ? 1 : 0, names[v], pose, names[v], pose);
        }
    }
    snprintf(json + n, sizeof json - n, "]}]}]}\n");
    snprintf(path, sizeof path, "%s/scene.json", dir);
    FILE *f = fopen(path, "w");
    if (!f || fputs(json, f) < 0 || fclose(f) != 0)
        die("scene", NULL);
    pb_scene *scene = NULL;
    pb_error err;
    if (pb_scene_read(path, NULL, &scene, &err) != PB_OK)
        die("scene", &err);
    snprintf(out, sizeof out, "%s/out", dir);

    printf("# scene: UV sphere %dx%d, %zu quads, %d pose(s) x 6 views %ux%u, Cs(3)+Ks(1), max_res "
           "%u, %s %s %s %s; best of %d\n",
           rows, cols, pb_subdiv_quad_count(scene->subdivs[0].subdiv), poses, size, size, max_res,
           base.layout == PB_BAKE_LAYOUT_PERQUAD ? "perquad" : "atlas",
           base.format == PB_TEXTURE_EXR ? "exr" : "tiff",
           base.data == PB_TEXTURE_FLOAT ? "float" : "half",
           base.sample == PB_SAMPLE_VERTICES ? "vertices" : "centers", repeat);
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
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "bench_bake: could not remove %s\n", dir);
    return 0;
}
