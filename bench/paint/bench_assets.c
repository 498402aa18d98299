/* bench_paint_assets: what occlusion across the subdivs of an asset costs,
 * for 1, 4 and 16 subdivs of the same asset.
 *
 * The asset is the same surface cut into N pieces: a square of G x G tori
 * (G = 1, 2, 4), each of (U/G) x (V/G) quads and scaled 1/G, so the quad
 * count, the area on screen and the paint are the same for every N and only
 * the number of subdivs changes.  It is a version-2 scene: one pose, four
 * views of the whole asset (SIZE x SIZE, front, back, left, above), each
 * painting a three-channel "Cs", read once for every subdiv.  Two figures
 * per N, on one thread (thread CPU time, so other jobs on the machine do not
 * count): the depth maps (pb_shader_create_live: one map per view, every
 * subdiv rasterised into it) and the shading cost per point (every quad of
 * every subdiv at rate 2^K).  The per-point cost should not grow with N:
 * each point looks up its own subdiv's pairs, one depth map each.
 *
 * usage: bench_paint_assets [--level K] [--size SIZE] [--faces U V]
 */
#define _POSIX_C_SOURCE 200809L
#include "bench_util.h"

#include <paintbake/image.h>
#include <paintbake/paint.h>
#include <paintbake/paintbake.h>
#include <paintbake/scene.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define PI 3.14159265358979323846

/* A torus (R = scale, r = 0.4 scale) of U x V quads centred at (cx, cy, 0). */
static void write_torus(const char *path, int U, int V, double scale, double cx, double cy)
{
    FILE *f = fopen(path, "w");
    if (!f)
        pb_bench_die(path, NULL);
    for (int j = 0; j < V; j++)
        for (int i = 0; i < U; i++) {
            double a = 2 * PI * i / U, b = 2 * PI * j / V;
            double x = (1 + 0.4 * cos(b)) * cos(a), y = (1 + 0.4 * cos(b)) * sin(a),
                   z = 0.4 * sin(b);
            fprintf(f, "v %.9g %.9g %.9g\n", cx + scale * x, cy + scale * y, scale * z);
        }
    for (int j = 0; j < V; j++)
        for (int i = 0; i < U; i++) {
            int i1 = (i + 1) % U, j1 = (j + 1) % V;
            fprintf(f, "f %d %d %d %d\n", j * U + i + 1, j * U + i1 + 1, j1 * U + i1 + 1,
                    j1 * U + i + 1);
        }
    fclose(f);
}

static void write_paint(const char *path, uint32_t size)
{
    pb_image *img = NULL;
    pb_error err;
    if (pb_image_create(size, size, 3, &img, &err) != PB_OK)
        pb_bench_die("image", &err);
    for (uint32_t j = 0; j < size; j++)
        for (uint32_t i = 0; i < size; i++)
            for (int c = 0; c < 3; c++)
                img->pixels[((size_t)j * size + i) * 3 + (size_t)c] =
                    (float)(0.5 + 0.4 * sin(0.05 * (i + 7.0 * c)) * cos(0.07 * j));
    if (pb_image_write_exr(path, img, 1, &err) != PB_OK)
        pb_bench_die(path, &err);
    pb_image_destroy(img);
}

static void write_scene(const char *dir, int grid, int U, int V, uint32_t size)
{
    char path[1024];
    static const char *const views[4][2] = {
        {"front", "[0,0,6]"}, {"back", "[0,0,-6]"}, {"left", "[-6,0,1]"}, {"above", "[0.5,6,2]"}};
    for (int v = 0; v < 4; v++) {
        snprintf(path, sizeof path, "%s/%s.exr", dir, views[v][0]);
        write_paint(path, size);
    }
    snprintf(path, sizeof path, "%s/scene.json", dir);
    FILE *f = fopen(path, "w");
    if (!f)
        pb_bench_die(path, NULL);
    fprintf(f, "{\"paintbake\": 2, \"variables\": [{\"name\": \"Cs\", \"channels\": 3}],\n"
               " \"subdivs\": [\n");
    double scale = 1.0 / grid;
    for (int k = 0; k < grid * grid; k++) {
        char mesh[1024];
        snprintf(mesh, sizeof mesh, "%s/piece%d.obj", dir, k);
        int column = k % grid, row = k / grid; /* piece k's cell in the grid */
        double cx = -1.0 + scale * (1 + 2 * column), cy = -1.0 + scale * (1 + 2 * row);
        write_torus(mesh, U / grid, V / grid, scale, cx, cy);
        fprintf(f, "  %s{\"name\": \"piece%d\", \"mesh\": \"piece%d.obj\"}\n", k ? "," : "", k, k);
    }
    fprintf(f, " ],\n \"poses\": [{\"name\": \"ref\", \"views\": [\n");
    for (int v = 0; v < 4; v++)
        fprintf(f,
                "  %s{\"name\": \"%s\", \"camera\": {\"eye\": %s, \"look_at\": [0,0,0], "
                "\"up\": [0,1,0.1], \"fov_y_deg\": 30}, \"paint\": {\"Cs\": \"%s.exr\"}}\n",
                v ? "," : "", views[v][0], views[v][1], views[v][0]);
    fprintf(f, " ]}]}\n");
    fclose(f);
}

int main(int argc, char **argv)
{
    pb_bench_set_program("bench_paint_assets");
    uint32_t level = 3, size = 512;
    int U = 64, V = 32;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--level") == 0 && i + 1 < argc)
            level = (uint32_t)pb_bench_option_long("--level", argv[++i], 0, 8);
        else if (strcmp(argv[i], "--size") == 0 && i + 1 < argc)
            size = (uint32_t)pb_bench_option_long("--size", argv[++i], 16, 4096);
        else if (strcmp(argv[i], "--faces") == 0 && i + 2 < argc) {
            U = (int)pb_bench_option_long("--faces", argv[++i], 12, 4096);
            V = (int)pb_bench_option_long("--faces", argv[++i], 12, 4096);
        } else
            pb_bench_usage_error("usage: bench_paint_assets [--level K] [--size SIZE] [--faces U "
                                 "V]");
    }
    const uint32_t rate = 1u << level;
    printf("asset of %d x %d quads in 1, 4, 16 subdivs; 4 views %ux%u; rate %u; one thread\n", U, V,
           size, size, rate);
    printf("%8s %8s %14s %16s %14s\n", "subdivs", "quads", "depth_maps_s", "shade_ns_per_pt",
           "points");
    for (int grid = 1; grid <= 4; grid *= 2) {
        char dir[] = "/tmp/pb_bench_assets_XXXXXX";
        if (!mkdtemp(dir))
            pb_bench_die("mkdtemp", NULL);
        write_scene(dir, grid, U, V, size);
        char path[1024];
        snprintf(path, sizeof path, "%s/scene.json", dir);
        pb_scene *scene = NULL;
        pb_error err;
        if (pb_scene_read(path, NULL, &scene, &err) != PB_OK)
            pb_bench_die(path, &err);
        pb_live_options lo = {0};
        lo.thread_count = 1;
        double t0 = pb_bench_thread_cpu_seconds();
        pb_shader *shader = NULL;
        if (pb_shader_create_live(scene, &lo, &shader, &err) != PB_OK)
            pb_bench_die("live shader", &err);
        double depth_s = pb_bench_thread_cpu_seconds() - t0;
        pb_shader_workspace *ws = NULL;
        if (pb_shader_workspace_create(shader, &ws, &err) != PB_OK)
            pb_bench_die("workspace", &err);
        size_t n = pb_shader_grid_output_count(shader, 0, rate, PB_SAMPLE_CENTERS);
        float *out = malloc(n * sizeof(float));
        size_t points = 0, quads = 0;
        t0 = pb_bench_thread_cpu_seconds();
        for (size_t s = 0; s < scene->subdiv_count; s++) {
            size_t q = pb_subdiv_quad_count(scene->subdivs[s].subdiv);
            quads += q;
            for (uint32_t ptex = 0; ptex < q; ptex++) {
                if (pb_shader_shade_grid(shader, s, ptex, rate, PB_SAMPLE_CENTERS, 0, ws, out,
                                         &err) != PB_OK)
                    pb_bench_die("shade", &err);
                points += pb_grid_point_count(rate, PB_SAMPLE_CENTERS);
            }
        }
        double shade_s = pb_bench_thread_cpu_seconds() - t0;
        printf("%8zu %8zu %14.3f %16.1f %14zu\n", scene->subdiv_count, quads, depth_s,
               1e9 * shade_s / (double)points, points);
        fflush(stdout);
        free(out);
        pb_shader_workspace_destroy(ws);
        pb_shader_destroy(shader);
        pb_scene_destroy(scene);
        pb_bench_remove_dir(dir);
    }
    return 0;
}
