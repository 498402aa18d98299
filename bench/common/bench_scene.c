/* The bake benchmarks' sphere scene (bench_scene.h), written as files so
 * the benchmarks read it through pb_scene_read like `paintbake bake`. */
#define _POSIX_C_SOURCE 200809L
#include "bench_scene.h"

#include "bench_util.h"

#include <paintbake/image.h>

#include <math.h>
#include <stdio.h>

#define PI 3.14159265358979323846

void pb_bench_write_sphere(const char *path, int rows, int cols, double twist)
{
    FILE *f = fopen(path, "w");
    if (!f)
        pb_bench_die("cannot write the mesh", NULL);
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

void pb_bench_write_sphere_paint(const char *path, uint32_t size, uint32_t channels, int seed)
{
    pb_image *img = NULL;
    pb_error err;
    if (pb_image_create(size, size, channels, &img, &err) != PB_OK)
        pb_bench_die("image", &err);
    for (uint32_t y = 0; y < size; y++)
        for (uint32_t x = 0; x < size; x++)
            for (uint32_t c = 0; c < channels; c++)
                img->pixels[((size_t)y * size + x) * channels + c] =
                    (float)(0.5 + 0.45 * sin((x + 13.0 * seed) / (9.0 + c)) *
                                      cos((y + 7.0 * c) / (11.0 + seed)));
    if (pb_image_write_png(path, img, 8, 0, &err) != PB_OK)
        pb_bench_die("png", &err);
    pb_image_destroy(img);
}

/* Away view k of n: on a ring of radius 4 around the sphere (tilted a
 * little, so the rings of the two poses differ), looking straight out. */
static void away_camera(int k, int n, int pose, double eye[3], double at[3])
{
    double a = 2 * PI * (k + 0.5 * pose) / n, e = 0.3 * sin(3.0 * a);
    eye[0] = 4 * cos(a) * cos(e);
    eye[1] = 4 * sin(e);
    eye[2] = 4 * sin(a) * cos(e);
    for (int i = 0; i < 3; i++)
        at[i] = 2 * eye[i];
}

void pb_bench_write_sphere_scene(const char *dir, int rows, int cols, uint32_t size, int poses,
                                 uint32_t max_res)
{
    pb_bench_write_sphere_scene_away(dir, rows, cols, size, poses, max_res, 0);
}

void pb_bench_write_sphere_scene_away(const char *dir, int rows, int cols, uint32_t size, int poses,
                                      uint32_t max_res, int away_per_pose)
{
    char path[1100], json[65536];
    snprintf(path, sizeof path, "%s/sphere.obj", dir);
    pb_bench_write_sphere(path, rows, cols, 0.0);
    snprintf(path, sizeof path, "%s/twisted.obj", dir);
    pb_bench_write_sphere(path, rows, cols, 0.6);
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
            char cs[1200], ks[1200];
            snprintf(cs, sizeof cs, "%s/%s%d_Cs.png", dir, names[v], pose);
            snprintf(ks, sizeof ks, "%s/%s%d_Ks.png", dir, names[v], pose);
            pb_bench_write_sphere_paint(cs, size, 3, v + 20 * pose);
            pb_bench_write_sphere_paint(ks, size, 1, v + 10 + 20 * pose);
            int updown = v == 2 || v == 3;
            n +=
                (size_t)snprintf(json + n, sizeof json - n,
                                 "  %s{\"name\": \"%s\", \"camera\": {\"eye\": [%g,%g,%g], "
                                 "\"look_at\": [0,0,0], \"up\": [0,%d,%d], \"fov_y_deg\": 35}, "
                                 "\"paint\": {\"Cs\": \"%s%d_Cs.png\", \"Ks\": \"%s%d_Ks.png\"}}\n",
                                 v ? "," : "", names[v], eyes[v][0], eyes[v][1], eyes[v][2],
                                 updown ? 0 : 1, updown ? 1 : 0, names[v], pose, names[v], pose);
        }
        for (int k = 0; k < away_per_pose; k++) {
            char cs[1200], ks[1200];
            snprintf(cs, sizeof cs, "%s/away%d_%d_Cs.png", dir, k, pose);
            snprintf(ks, sizeof ks, "%s/away%d_%d_Ks.png", dir, k, pose);
            pb_bench_write_sphere_paint(cs, size, 3, 40 + k + 50 * pose);
            pb_bench_write_sphere_paint(ks, size, 1, 41 + k + 50 * pose);
            double eye[3], at[3];
            away_camera(k, away_per_pose, pose, eye, at);
            n += (size_t)snprintf(
                json + n, sizeof json - n,
                "  ,{\"name\": \"away%d\", \"camera\": {\"eye\": [%.17g,%.17g,%.17g], "
                "\"look_at\": [%.17g,%.17g,%.17g], \"up\": [0,1,0], \"fov_y_deg\": 35}, "
                "\"paint\": {\"Cs\": \"away%d_%d_Cs.png\", \"Ks\": "
                "\"away%d_%d_Ks.png\"}}\n",
                k, eye[0], eye[1], eye[2], at[0], at[1], at[2], k, pose, k, pose);
            if (n >= sizeof json)
                pb_bench_die("too many views for scene.json", NULL);
        }
    }
    if (max_res)
        snprintf(json + n, sizeof json - n, "]}]}], \"options\": {\"max_resolution\": %u}}\n",
                 (unsigned)max_res);
    else
        snprintf(json + n, sizeof json - n, "]}]}]}\n");
    snprintf(path, sizeof path, "%s/scene.json", dir);
    FILE *f = fopen(path, "w");
    if (!f || fputs(json, f) < 0 || fclose(f) != 0)
        pb_bench_die("cannot write scene.json", NULL);
}
