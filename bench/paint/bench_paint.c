/* bench_paint: speed of live projection paint (pb_shader_shade_grid on the
 * live backend), in nanoseconds per micropolygon per pose-view pair: the
 * figure the baked sampler is compared against.
 *
 * The scene is built in a temporary directory: a torus of U x V quads
 * (self-occluding from the side), two poses (the torus, and the torus bent
 * and twisted), six views per pose (front, back, left, right, top, bottom,
 * perspective, SIZE x SIZE), each painting an RGBA variable "Cs" (srgb,
 * with an alpha mask: stripes, rings and a soft-edged mask, so lookups,
 * feathering and compositing all do real work) and a one-channel "Ks".
 * Every quad's grid is shaded at rate 2^K for Cs, once on one thread and
 * once on T threads (quads handed out by an atomic counter, one workspace
 * per thread), side by side in one run; the best of --repeat runs is kept.
 * Depth-map construction (pb_shader_create_live) is timed separately.
 *
 * usage: bench_paint [--level K] [--threads T] [--size SIZE] [--faces U V] [--repeat R]
 */
#define _POSIX_C_SOURCE 200809L
#include "bench_util.h"

#include <paintbake/image.h>
#include <paintbake/paint.h>
#include <paintbake/paintbake.h>
#include <paintbake/scene.h>

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define PI 3.14159265358979323846

/* Torus (R=1, r=0.4) of U x V quads; pose 1 bends it about the x axis and
 * twists it about y. */
static void write_torus(const char *path, int U, int V, int pose)
{
    FILE *f = fopen(path, "w");
    if (!f)
        pb_bench_die(path, NULL);
    for (int j = 0; j < V; j++)
        for (int i = 0; i < U; i++) {
            double a = 2 * PI * i / U, b = 2 * PI * j / V;
            double x = (1 + 0.4 * cos(b)) * cos(a), z = (1 + 0.4 * cos(b)) * sin(a),
                   y = 0.4 * sin(b);
            if (pose == 1) {
                double tw = 0.35 * x, c = cos(tw), s = sin(tw);
                double y2 = y + 0.25 * x * x, z2 = z;
                y = c * y2 - s * z2;
                z = s * y2 + c * z2;
            }
            fprintf(f, "v %.9g %.9g %.9g\n", x, y, z);
        }
    for (int j = 0; j < V; j++)
        for (int i = 0; i < U; i++) {
            int i1 = (i + 1) % U, j1 = (j + 1) % V;
            /* outward: counter-clockwise seen from outside */
            fprintf(f, "f %d %d %d %d\n", j * U + i + 1, j1 * U + i + 1, j1 * U + i1 + 1,
                    j * U + i1 + 1);
        }
    fclose(f);
}

static void write_paint(const char *path, uint32_t size, int view, int channels)
{
    pb_image *img = NULL;
    pb_error err;
    if (pb_image_create(size, size, (uint32_t)channels, &img, &err) != PB_OK)
        pb_bench_die("image", &err);
    for (uint32_t j = 0; j < size; j++)
        for (uint32_t i = 0; i < size; i++) {
            double x = (i + 0.5) / size, y = (j + 0.5) / size;
            double r = hypot(x - 0.5, y - 0.5);
            float *p = img->pixels + ((size_t)j * size + i) * (size_t)channels;
            double stripes = 0.5 + 0.5 * sin(2 * PI * (x * 23 + y * 7 + view));
            if (channels == 1) {
                p[0] = (float)(0.5 + 0.5 * cos(2 * PI * r * 17));
                continue;
            }
            p[0] = (float)stripes;
            p[1] = (float)(0.5 + 0.5 * cos(2 * PI * r * 11));
            p[2] = (float)((view + 1) / 7.0);
            double edge = fmin(fmin(x, 1 - x), fmin(y, 1 - y));
            p[3] = (float)fmin(1.0, edge * 12); /* soft mask toward the borders */
        }
    pb_error_clear(&err);
    pb_result r = channels == 4 ? pb_image_write_png(path, img, 8, 0, &err)
                                : pb_image_write_exr(path, img, 1, &err);
    if (r != PB_OK)
        pb_bench_die(path, &err);
    pb_image_destroy(img);
}

typedef struct shade_job {
    const pb_shader *shader;
    size_t quads, var;
    uint32_t rate;
    atomic_size_t next;
} shade_job;

static void *shade_worker(void *p)
{
    shade_job *job = p;
    pb_shader_workspace *ws = NULL;
    pb_error err;
    if (pb_shader_workspace_create(job->shader, &ws, &err) != PB_OK)
        pb_bench_die("workspace", &err);
    float *out =
        malloc(pb_shader_grid_output_count(job->shader, job->var, job->rate, PB_SAMPLE_CENTERS) *
               sizeof(float));
    for (;;) {
        size_t q = atomic_fetch_add(&job->next, 1);
        if (q >= job->quads)
            break;
        if (pb_shader_shade_grid(job->shader, 0, (uint32_t)q, job->rate, PB_SAMPLE_CENTERS,
                                 job->var, ws, out, &err) != PB_OK)
            pb_bench_die("shade", &err);
    }
    free(out);
    pb_shader_workspace_destroy(ws);
    return NULL;
}

/* Wall seconds of one pass; *cpu gets the CPU seconds all threads used. */
static double run(const pb_shader *shader, size_t quads, size_t var, uint32_t rate,
                  unsigned threads, double *cpu)
{
    shade_job job;
    job.shader = shader;
    job.quads = quads;
    job.var = var;
    job.rate = rate;
    atomic_init(&job.next, 0);
    pthread_t tid[64];
    double t0 = pb_bench_wall_seconds(), c0 = pb_bench_process_cpu_seconds();
    for (unsigned t = 1; t < threads; t++)
        pthread_create(&tid[t], NULL, shade_worker, &job);
    shade_worker(&job);
    for (unsigned t = 1; t < threads; t++)
        pthread_join(tid[t], NULL);
    *cpu = pb_bench_process_cpu_seconds() - c0;
    return pb_bench_wall_seconds() - t0;
}

int main(int argc, char **argv)
{
    pb_bench_set_program("bench_paint");
    unsigned level = 4, threads = 2, repeat = 3;
    uint32_t size = 512;
    int U = 32, V = 16;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--level") && i + 1 < argc)
            level = (unsigned)pb_bench_option_long(a, argv[++i], 0, 8);
        else if (!strcmp(a, "--threads") && i + 1 < argc)
            threads = (unsigned)pb_bench_option_long(a, argv[++i], 1, 64); /* tid[64] */
        else if (!strcmp(a, "--size") && i + 1 < argc)
            size = (uint32_t)pb_bench_option_long(a, argv[++i], 16, 8192);
        else if (!strcmp(a, "--repeat") && i + 1 < argc)
            repeat = (unsigned)pb_bench_option_long(a, argv[++i], 1, 1000);
        else if (!strcmp(a, "--faces") && i + 2 < argc) {
            U = (int)pb_bench_option_long(a, argv[++i], 3, 4096);
            V = (int)pb_bench_option_long(a, argv[++i], 3, 4096);
        } else {
            int help = !strcmp(a, "--help");
            fprintf(help ? stdout : stderr, "usage: bench_paint [--level K] [--threads T] "
                                            "[--size SIZE] [--faces U V] [--repeat R]\n");
            return help ? 0 : 2;
        }
    }

    char dir[] = "/tmp/pb_bench_paint_XXXXXX";
    if (!mkdtemp(dir))
        pb_bench_die("mkdtemp", NULL);
    char path[512];
    snprintf(path, sizeof path, "%s/torus.obj", dir);
    write_torus(path, U, V, 0);
    snprintf(path, sizeof path, "%s/torus_bent.obj", dir);
    write_torus(path, U, V, 1);
    static const char *names[6] = {"front", "back", "left", "right", "top", "bottom"};
    static const double eyes[6][3] = {{0, 0, 5}, {0, 0, -5}, {-5, 0, 0},
                                      {5, 0, 0}, {0, 5, 0},  {0, -5, 0}};
    static const double ups[6][3] = {{0, 1, 0}, {0, 1, 0},  {0, 1, 0},
                                     {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
    char json[16384];
    size_t n = (size_t)snprintf(json, sizeof json,
                                "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", "
                                "\"channels\": 3, \"default\": [0.5,0.5,0.5], \"colorspace\": "
                                "\"srgb\"}, {\"name\": \"Ks\", \"channels\": 1}],\n"
                                " \"subdivs\": [{\"name\": \"torus\", \"mesh\": \"torus.obj\", "
                                "\"poses\": [\n");
    for (int pose = 0; pose < 2; pose++) {
        n += (size_t)snprintf(
            json + n, sizeof json - n, "%s  {\"name\": \"%s\", \"mesh\": \"%s\", \"views\": [\n",
            pose ? ",\n" : "", pose ? "bent" : "ref", pose ? "torus_bent.obj" : "torus.obj");
        for (int v = 0; v < 6; v++) {
            char cs[64], ks[64];
            snprintf(cs, sizeof cs, "p%d_%s_Cs.png", pose, names[v]);
            snprintf(ks, sizeof ks, "p%d_%s_Ks.exr", pose, names[v]);
            snprintf(path, sizeof path, "%s/%s", dir, cs);
            write_paint(path, size, v + 6 * pose, 4);
            snprintf(path, sizeof path, "%s/%s", dir, ks);
            write_paint(path, size, v + 6 * pose, 1);
            n += (size_t)snprintf(json + n, sizeof json - n,
                                  "%s    {\"name\": \"%s\", \"camera\": {\"eye\": [%g,%g,%g], "
                                  "\"look_at\": [0,0,0], \"up\": [%g,%g,%g], \"fov_y_deg\": 35}, "
                                  "\"paint\": {\"Cs\": \"%s\", \"Ks\": \"%s\"}}\n",
                                  v ? "," : "", names[v], eyes[v][0], eyes[v][1], eyes[v][2],
                                  ups[v][0], ups[v][1], ups[v][2], cs, ks);
        }
        n += (size_t)snprintf(json + n, sizeof json - n, "  ]}");
    }
    snprintf(json + n, sizeof json - n, "]}]}\n");
    snprintf(path, sizeof path, "%s/scene.json", dir);
    FILE *f = fopen(path, "w");
    if (!f || fputs(json, f) < 0 || fclose(f) != 0)
        pb_bench_die(path, NULL);

    pb_error err;
    pb_scene *scene = NULL;
    if (pb_scene_read(path, NULL, &scene, &err) != PB_OK)
        pb_bench_die("scene", &err);
    size_t pairs = pb_scene_view_pair_count(scene, 0);
    pb_live_options opt;
    memset(&opt, 0, sizeof opt);
    pb_shader *shader = NULL;
    double setup1 = 0, setupT = 0;
    for (int pass = 0; pass < 2; pass++) {
        opt.thread_count = pass ? threads : 1;
        pb_shader_destroy(shader);
        shader = NULL;
        double t0 = pb_bench_wall_seconds();
        if (pb_shader_create_live(scene, &opt, &shader, &err) != PB_OK)
            pb_bench_die("shader", &err);
        *(pass ? &setupT : &setup1) = pb_bench_wall_seconds() - t0;
    }
    size_t quads = pb_shader_quad_count(shader, 0);
    uint32_t rate = 1u << level;
    size_t mps = quads * (size_t)rate * rate;
    double best1 = INFINITY, bestT = INFINITY, cpu1 = INFINITY, cpuT = INFINITY;
    for (unsigned r = 0; r < repeat; r++) {
        double c1, cT;
        double t1 = run(shader, quads, 0, rate, 1, &c1);
        double tT = run(shader, quads, 0, rate, threads, &cT);
        best1 = t1 < best1 ? t1 : best1;
        bestT = tT < bestT ? tT : bestT;
        cpu1 = c1 < cpu1 ? c1 : cpu1;
        cpuT = cT < cpuT ? cT : cpuT;
    }
    double ns1 = best1 * 1e9 / ((double)mps * (double)pairs);
    double nsT = bestT * 1e9 / ((double)mps * (double)pairs);
    printf("bench_paint: torus %d x %d quads (%zu ptex faces), 2 poses x 6 views = %zu pose-view "
           "pairs, %ux%u paint images\n",
           U, V, quads, pairs, size, size);
    printf("variable Cs (RGB + alpha mask, srgb), level %u (rate %u, centers): %zu micropolygons "
           "per pass, best of %u\n",
           level, rate, mps, repeat);
    printf("depth maps (pb_shader_create_live, %ux supersampled): 1 thread %.3f s, %u threads "
           "%.3f s\n",
           2u, setup1, threads, setupT);
    printf("%-28s %14s %14s\n", "", "1 thread", "threads");
    printf("%-28s %14.3f %14.3f   (%u threads)\n", "seconds per pass", best1, bestT, threads);
    printf("%-28s %14.1f %14.1f\n", "ns per micropolygon", best1 * 1e9 / (double)mps,
           bestT * 1e9 / (double)mps);
    printf("%-28s %14.2f %14.2f\n", "ns per mp per pose-view pair", ns1, nsT);
    printf("%-28s %14.2f %14.2f   (CPU time of all threads: robust to a loaded machine)\n",
           "CPU ns per mp per pair", cpu1 * 1e9 / ((double)mps * (double)pairs),
           cpuT * 1e9 / ((double)mps * (double)pairs));
    printf("speedup %.2fx on %u threads\n", best1 / bestT, threads);
    printf("live_ns_per_mp_per_pair_1t=%.2f live_ns_per_mp_per_pair_%ut=%.2f\n", ns1, threads, nsT);

    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
    pb_bench_remove_dir(dir);
    return 0;
}
