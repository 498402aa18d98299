/* bench_depth: how fast the live shader's occlusion depth maps are made,
 * against the floor of a plain triangle z-buffer on the same triangles.
 *
 * Every pose-view pair of a scene (bench_bake's sphere scene by default, or
 * --scene FILE.json, e.g. the demo's) is tessellated once, exactly as the
 * depth maps are (pb_raster_face_grid: a rate per quad from its projected
 * size, 2 depth-map pixels per micropolygon edge, vertices projected), and
 * the triangle lists are kept.  Then, repeat by repeat and side by side in
 * one run, on one thread:
 *   tessellate  pb_raster_face_grid over every quad of every map;
 *   general     the same triangles through pb_raster_triangle one by one;
 *   grid        pb_raster_grid on the grids (what the depth maps call; the
 *               same triangle routine, so it must write the same bits);
 *   grid_nocull the same with the skipping of hidden blocks off
 *               (pb_raster_set_hidden_culling), for what that skipping saves;
 *   floor       the simplest z-buffer loop that is still correct for these
 *               triangles: per triangle its pixel box, three edge functions
 *               per pixel centre, 1/depth interpolated, a depth test;
 *   live        pb_shader_create_live (all the depth maps as a bake makes
 *               them: tessellation and rasterisation), on 1 and T threads.
 * The one-thread parts are timed in thread CPU seconds (the machine may be
 * shared), the live shader in wall and process CPU seconds.
 * It prints the best time of each, grid/floor (the ratio the depth maps are
 * judged by), and checks that grid and general wrote the same bits.
 *
 * usage: bench_depth [--scene FILE.json] [--rows R --cols C --size W] [--repeat N]
 *                    [--threads T] [--supersample S]
 */
#define _POSIX_C_SOURCE 200809L
#include "bench_scene.h"
#include "bench_util.h"

#include "../../src/raster/raster_grid.h" /* private: the bench links the exported calls */

#include <paintbake/paint.h>
#include <paintbake/paintbake.h>
#include <paintbake/scene.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef struct map {
    uint32_t width, height;
    int perspective;
    size_t first_grid, grid_count;
    float *depth, *check;
} map;

typedef struct tessellation {
    size_t grids, grid_cap;
    uint32_t *rates;
    size_t *offsets; /* into xyd, in vertices */
    double *xyd;
    size_t vertices, vertex_cap;
    size_t triangles;
} tessellation;

static void add_grid(tessellation *t, uint32_t rate, const double *xyd)
{
    size_t n = ((size_t)rate + 1) * ((size_t)rate + 1);
    if (t->grids == t->grid_cap) {
        t->grid_cap = t->grid_cap ? 2 * t->grid_cap : 1024;
        t->rates = realloc(t->rates, t->grid_cap * sizeof *t->rates);
        t->offsets = realloc(t->offsets, t->grid_cap * sizeof *t->offsets);
    }
    if (t->vertices + n > t->vertex_cap) {
        while (t->vertices + n > t->vertex_cap)
            t->vertex_cap = t->vertex_cap ? 2 * t->vertex_cap : 1u << 20;
        t->xyd = realloc(t->xyd, t->vertex_cap * 3 * sizeof(double));
    }
    if (!t->rates || !t->offsets || !t->xyd)
        pb_bench_die("out of memory", NULL);
    t->rates[t->grids] = rate;
    t->offsets[t->grids++] = t->vertices;
    memcpy(t->xyd + 3 * t->vertices, xyd, n * 3 * sizeof(double));
    t->vertices += n;
    t->triangles += 2 * (size_t)rate * rate;
}

/* The tessellation of every map; with `keep`, the grids are stored. */
static void tessellate(const pb_scene *scene, uint32_t ss, map *maps, size_t map_count,
                       tessellation *t, int keep)
{
    pb_raster_scratch *s = NULL;
    pb_error err;
    if (pb_raster_scratch_create(&s, &err) != PB_OK)
        pb_bench_die("scratch", &err);
    pb_raster_options opt = {0};
    opt.mp_size = 2.0;
    opt.max_rate = 512;
    size_t m = 0;
    for (size_t sd = 0; sd < scene->subdiv_count; sd++)
        for (size_t p = 0; p < scene->subdivs[sd].pose_count; p++) {
            const pb_scene_pose *pose = &scene->subdivs[sd].poses[p];
            for (size_t v = 0; v < pose->view_count && m < map_count; v++, m++) {
                const pb_scene_view *view = &pose->views[v];
                map *mp = &maps[m];
                mp->width = view->width * ss;
                mp->height = view->height * ss;
                mp->perspective = view->camera.projection == PB_PROJECTION_PERSPECTIVE;
                if (keep)
                    mp->first_grid = t->grids;
                size_t quads = pb_subdiv_quad_count(pose->subdiv);
                for (uint32_t q = 0; q < quads; q++) {
                    if (!pb_subdiv_ptex_has_surface(pose->subdiv, q))
                        continue;
                    uint32_t rate;
                    if (pb_raster_face_grid(pose->subdiv, q, &view->camera, mp->width, mp->height,
                                            &opt, 0, s, &rate, NULL, &err) != PB_OK)
                        pb_bench_die("tessellate", &err);
                    if (rate && keep)
                        add_grid(t, rate, s->xyd);
                }
                if (keep)
                    mp->grid_count = t->grids - mp->first_grid;
            }
        }
    pb_raster_scratch_destroy(s);
}

static pb_raster_target target_of(const map *m, float *depth)
{
    pb_raster_target t = {m->width, m->height, depth, NULL, 0, m->perspective, 0.1};
    return t;
}

static void draw_grid_path(const tessellation *t, map *maps, size_t map_count)
{
    for (size_t m = 0; m < map_count; m++) {
        pb_raster_target tg = target_of(&maps[m], maps[m].depth);
        pb_raster_clear(&tg, NULL);
        for (size_t g = maps[m].first_grid; g < maps[m].first_grid + maps[m].grid_count; g++)
            pb_raster_grid(&tg, t->rates[g], t->xyd + 3 * t->offsets[g], NULL);
    }
}

typedef void (*triangle_fn)(pb_raster_target *t, const double *a, const double *b, const double *c);

/* Draws every triangle of every map into its `check` buffer with `draw`,
 * in the grids' order and split. */
static void draw_triangles(const tessellation *t, map *maps, size_t map_count, triangle_fn draw)
{
    for (size_t m = 0; m < map_count; m++) {
        pb_raster_target tg = target_of(&maps[m], maps[m].check);
        pb_raster_clear(&tg, NULL);
        if (maps[m].first_grid + maps[m].grid_count > t->grids)
            pb_bench_die("draw_triangles: a map's grids are not in the tessellation", NULL);
        for (size_t g = maps[m].first_grid; g < maps[m].first_grid + maps[m].grid_count; g++) {
            const size_t rate = t->rates[g], row = rate + 1;
            const double *xyd = t->xyd + 3 * t->offsets[g];
            for (size_t j = 0; j < rate; j++)
                for (size_t i = 0; i < rate; i++) {
                    size_t k00 = j * row + i, k10 = k00 + 1, k01 = k00 + row, k11 = k01 + 1;
                    draw(&tg, xyd + 3 * k00, xyd + 3 * k10, xyd + 3 * k11);
                    draw(&tg, xyd + 3 * k00, xyd + 3 * k11, xyd + 3 * k01);
                }
        }
    }
}

static void general_triangle(pb_raster_target *t, const double *a, const double *b, const double *c)
{
    pb_raster_triangle(t, a, b, c, NULL, NULL, NULL);
}

/* The floor: one triangle, the plainest correct loop. */
static void floor_triangle(pb_raster_target *t, const double *a, const double *b, const double *c)
{
    float *depth = t->depth;
    const uint32_t W = t->width, H = t->height;
    const int persp = t->perspective;
    if (!(a[2] > 0.0 && b[2] > 0.0 && c[2] > 0.0))
        return;
    double area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
    if (area == 0.0)
        return;
    double x0 = fmin(a[0], fmin(b[0], c[0])), x1 = fmax(a[0], fmax(b[0], c[0]));
    double y0 = fmin(a[1], fmin(b[1], c[1])), y1 = fmax(a[1], fmax(b[1], c[1]));
    long i0 = (long)ceil(x0 - 0.5), i1 = (long)floor(x1 - 0.5);
    long j0 = (long)ceil(y0 - 0.5), j1 = (long)floor(y1 - 0.5);
    i0 = i0 < 0 ? 0 : i0;
    j0 = j0 < 0 ? 0 : j0;
    i1 = i1 > (long)W - 1 ? (long)W - 1 : i1;
    j1 = j1 > (long)H - 1 ? (long)H - 1 : j1;
    double za = persp ? 1.0 / a[2] : a[2], zb = persp ? 1.0 / b[2] : b[2],
           zc = persp ? 1.0 / c[2] : c[2], inv = 1.0 / area;
    for (long j = j0; j <= j1; j++)
        for (long i = i0; i <= i1; i++) {
            double px = (double)i + 0.5, py = (double)j + 0.5;
            double w0 = ((c[0] - b[0]) * (py - b[1]) - (c[1] - b[1]) * (px - b[0])) * inv;
            double w1 = ((a[0] - c[0]) * (py - c[1]) - (a[1] - c[1]) * (px - c[0])) * inv;
            double w2 = 1.0 - w0 - w1;
            if (w0 < 0.0 || w1 < 0.0 || w2 < 0.0)
                continue;
            double z = w0 * za + w1 * zb + w2 * zc;
            float d = (float)(persp ? 1.0 / z : z);
            float *px_depth = depth + (size_t)j * W + (size_t)i;
            if (d < *px_depth)
                *px_depth = d;
        }
}

/* Wall seconds of pb_shader_create_live; *cpu gets the process CPU seconds. */
static double live_once(const pb_scene *scene, uint32_t ss, unsigned threads, double *cpu)
{
    pb_live_options o = {0};
    o.depth_supersample = ss;
    o.thread_count = threads;
    pb_shader *sh = NULL;
    pb_error err;
    double c0 = pb_bench_process_cpu_seconds(), t0 = pb_bench_wall_seconds();
    if (pb_shader_create_live(scene, &o, &sh, &err) != PB_OK)
        pb_bench_die("live shader", &err);
    double t = pb_bench_wall_seconds() - t0;
    *cpu = pb_bench_process_cpu_seconds() - c0;
    pb_shader_destroy(sh);
    return t;
}

static void keep_best(double *best, double t)
{
    if (*best == 0.0 || t < *best)
        *best = t;
}

int main(int argc, char **argv)
{
    pb_bench_set_program("bench_depth");
    int rows = 24, cols = 48, repeat = 3;
    uint32_t size = 512, ss = 2;
    unsigned threads = 2;
    const char *scene_path = NULL;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has_value = i + 1 < argc;
        if (has_value && !strcmp(a, "--scene"))
            scene_path = argv[++i];
        else if (has_value && !strcmp(a, "--rows"))
            rows = (int)pb_bench_option_long(a, argv[++i], 3, 4096);
        else if (has_value && !strcmp(a, "--cols"))
            cols = (int)pb_bench_option_long(a, argv[++i], 3, 4096);
        else if (has_value && !strcmp(a, "--size"))
            size = (uint32_t)pb_bench_option_long(a, argv[++i], 16, 8192);
        else if (has_value && !strcmp(a, "--repeat"))
            repeat = (int)pb_bench_option_long(a, argv[++i], 1, 1000);
        else if (has_value && !strcmp(a, "--threads"))
            threads = (unsigned)pb_bench_option_long(a, argv[++i], 1, 64);
        else if (has_value && !strcmp(a, "--supersample"))
            ss = (uint32_t)pb_bench_option_long(a, argv[++i], 1, 8);
        else {
            int help = !strcmp(a, "--help");
            fprintf(help ? stdout : stderr,
                    "usage: bench_depth [--scene FILE.json] [--rows R] [--cols C] [--size W] "
                    "[--repeat N] [--threads T] [--supersample S]\n");
            return help ? 0 : 2;
        }
    }
    char dir[] = "/tmp/pb_bench_depth_XXXXXX", path[600];
    int made = 0;
    if (!scene_path) {
        if (!mkdtemp(dir))
            pb_bench_die("mkdtemp", NULL);
        pb_bench_write_sphere_scene(dir, rows, cols, size, 2, 0);
        snprintf(path, sizeof path, "%s/scene.json", dir);
        scene_path = path;
        made = 1;
    }
    pb_scene *scene = NULL;
    pb_error err;
    if (pb_scene_read(scene_path, NULL, &scene, &err) != PB_OK)
        pb_bench_die("scene", &err);
    size_t map_count = 0, quads = 0;
    for (size_t sd = 0; sd < scene->subdiv_count; sd++) {
        quads += pb_subdiv_quad_count(scene->subdivs[sd].subdiv);
        for (size_t p = 0; p < scene->subdivs[sd].pose_count; p++)
            map_count += scene->subdivs[sd].poses[p].view_count;
    }
    map *maps = calloc(map_count ? map_count : 1, sizeof *maps);
    tessellation t = {0};
    if (!maps)
        pb_bench_die("out of memory", NULL);
    tessellate(scene, ss, maps, map_count, &t, 1);
    size_t pixels = 0;
    for (size_t m = 0; m < map_count; m++) {
        size_t n = (size_t)maps[m].width * maps[m].height;
        pixels += n;
        /* zeroed: the comparison below reads them however often they were drawn */
        maps[m].depth = calloc(n, sizeof(float));
        maps[m].check = calloc(n, sizeof(float));
        if (!maps[m].depth || !maps[m].check)
            pb_bench_die("out of memory", NULL);
    }
    printf("# %s: %zu quads, %zu depth maps (%.2f Mpixels), %zu triangles; best of %d, one "
           "thread unless said\n",
           made ? "sphere scene" : scene_path, quads, map_count, (double)pixels / 1e6, t.triangles,
           repeat);
    double best_tess = 0, best_general = 0, best_grid = 0, best_nocull = 0, best_floor = 0,
           best_live1 = 0, best_liveT = 0, best_live1_cpu = 0, best_liveT_cpu = 0,
           best_live1_nocull_cpu = 0;
    size_t differ = 0, floor_differ = 0;
    double floor_worst = 0.0;
    for (int r = 0; r < repeat; r++) {
        tessellation none = {0};
        double t0 = pb_bench_thread_cpu_seconds();
        tessellate(scene, ss, maps, map_count, &none, 0);
        double t1 = pb_bench_thread_cpu_seconds();
        draw_triangles(&t, maps, map_count, general_triangle);
        double t2 = pb_bench_thread_cpu_seconds();
        draw_grid_path(&t, maps, map_count);
        double t3 = pb_bench_thread_cpu_seconds();
        differ = 0;
        for (size_t m = 0; m < map_count; m++)
            differ += memcmp(maps[m].depth, maps[m].check,
                             (size_t)maps[m].width * maps[m].height * sizeof(float)) != 0;
        pb_raster_set_hidden_culling(0);
        double t30 = pb_bench_thread_cpu_seconds();
        draw_grid_path(&t, maps, map_count);
        double t31 = pb_bench_thread_cpu_seconds();
        pb_raster_set_hidden_culling(1);
        for (size_t m = 0; m < map_count; m++)
            differ += memcmp(maps[m].depth, maps[m].check,
                             (size_t)maps[m].width * maps[m].height * sizeof(float)) != 0;
        double t4 = pb_bench_thread_cpu_seconds();
        draw_triangles(&t, maps, map_count, floor_triangle);
        double t5 = pb_bench_thread_cpu_seconds();
        keep_best(&best_nocull, t31 - t30);
        keep_best(&best_tess, t1 - t0);
        keep_best(&best_general, t2 - t1);
        keep_best(&best_grid, t3 - t2);
        keep_best(&best_floor, t5 - t4);
        double cpu;
        keep_best(&best_live1, live_once(scene, ss, 1, &cpu));
        keep_best(&best_live1_cpu, cpu);
        pb_raster_set_hidden_culling(0);
        live_once(scene, ss, 1, &cpu);
        keep_best(&best_live1_nocull_cpu, cpu);
        pb_raster_set_hidden_culling(1);
        if (threads > 1) {
            keep_best(&best_liveT, live_once(scene, ss, threads, &cpu));
            keep_best(&best_liveT_cpu, cpu);
        }
    }
    /* how far the floor's (undilated) maps are from the real ones */
    floor_differ = 0;
    for (size_t m = 0; m < map_count; m++)
        for (size_t k = 0; k < (size_t)maps[m].width * maps[m].height; k++) {
            float a = maps[m].depth[k], b = maps[m].check[k];
            if (isfinite(a) && isfinite(b)) {
                double d = fabs((double)a - (double)b);
                floor_worst = d > floor_worst ? d : floor_worst;
            } else if (isfinite(a) != isfinite(b)) {
                floor_differ++;
            }
        }
    printf("tessellate_s=%.4f general_s=%.4f grid_s=%.4f grid_nocull_s=%.4f floor_s=%.4f\n",
           best_tess, best_general, best_grid, best_nocull, best_floor);
    printf("ratio_grid_floor=%.3f ratio_general_floor=%.3f ratio_general_grid=%.3f "
           "(raster only, the same triangles)\n",
           best_grid / best_floor, best_general / best_floor, best_general / best_grid);
    printf("ratio_tessellate_plus_grid_floor=%.3f\n", (best_tess + best_grid) / best_floor);
    printf("live_depth_maps threads=1: wall_s=%.4f cpu_s=%.4f", best_live1, best_live1_cpu);
    if (threads > 1)
        printf("; threads=%u: wall_s=%.4f cpu_s=%.4f", threads, best_liveT, best_liveT_cpu);
    printf("; threads=1 culling off: cpu_s=%.4f", best_live1_nocull_cpu);
    printf("\ngrid_vs_general: %zu of %zu maps differ, culling on or off (must be 0); floor vs "
           "grid: max |depth "
           "difference| %.3g where both cover, %zu pixels covered by one only (dilation)\n",
           differ, map_count, floor_worst, floor_differ);
    for (size_t m = 0; m < map_count; m++) {
        free(maps[m].depth);
        free(maps[m].check);
    }
    free(maps);
    free(t.rates);
    free(t.offsets);
    free(t.xyd);
    pb_scene_destroy(scene);
    if (made)
        pb_bench_remove_dir(dir);
    return differ ? 1 : 0;
}
