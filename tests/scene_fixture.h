/* Scene builders every test suite shares (paint, bake, render, sampler,
 * bench_cli): a temporary directory removed at exit, tiny OBJ grids, paint
 * images generated from analytic functions (EXR float, so a test knows
 * every texel exactly, or PNG), scene JSON, and reading files and scenes
 * back.  The pt_ names date from the paint tests, which came first.
 * Failures to build a fixture exit 2 (not a test failure: the test could
 * not be set up). */
#ifndef PB_TESTS_SCENE_FIXTURE_H
#define PB_TESTS_SCENE_FIXTURE_H

#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include <paintbake/paintbake.h>
#include <paintbake/scene.h>

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define PT_PI 3.14159265358979323846

enum { PT_MAX_DIRS = 64 };
static char pt_dirs[PT_MAX_DIRS][64];
static int pt_dir_count;

static void pt_remove_dirs(void)
{
    if (getenv("PB_KEEP_TEST_FILES"))
        return;
    for (int i = 0; i < pt_dir_count; i++) {
        char cmd[160];
        snprintf(cmd, sizeof cmd, "rm -rf '%.63s'", pt_dirs[i]);
        if (system(cmd) != 0)
            fprintf(stderr, "could not remove %s\n", pt_dirs[i]);
    }
}

/* A new temporary directory, removed at exit (unless PB_KEEP_TEST_FILES is
 * set).  The returned string stays valid until exit. */
static inline const char *pt_temp_dir(void)
{
    if (pt_dir_count == PT_MAX_DIRS)
        exit(2);
    char *path = pt_dirs[pt_dir_count];
    snprintf(path, sizeof pt_dirs[0], "/tmp/pb_paint_test_XXXXXX");
    if (!mkdtemp(path)) {
        perror("mkdtemp");
        exit(2);
    }
    if (pt_dir_count++ == 0)
        atexit(pt_remove_dirs);
    return path;
}

static inline void pt_path(char *out, size_t size, const char *dir, const char *name)
{
    snprintf(out, size, "%s/%s", dir, name);
}

static inline void pt_write_text(const char *dir, const char *name, const char *text)
{
    char path[512];
    pt_path(path, sizeof path, dir, name);
    FILE *f = fopen(path, "w");
    if (!f || fputs(text, f) < 0 || fclose(f) != 0) {
        fprintf(stderr, "cannot write %s\n", path);
        exit(2);
    }
}

/* An n x n grid of quads over [-1,1]^2 at z=0, wound counter-clockwise seen
 * from +z (normal +z), then rotated by `tilt_deg` about the y axis (normal
 * (sin t, 0, cos t)) and moved by `offset`. */
static inline void pt_write_grid_obj(const char *dir, const char *name, int n, double half,
                                     double tilt_deg, const double offset[3])
{
    char path[512];
    pt_path(path, sizeof path, dir, name);
    FILE *f = fopen(path, "w");
    if (!f)
        exit(2);
    double t = tilt_deg * PT_PI / 180.0, c = cos(t), s = sin(t);
    for (int j = 0; j <= n; j++)
        for (int i = 0; i <= n; i++) {
            double x = half * (-1.0 + 2.0 * i / n), y = half * (-1.0 + 2.0 * j / n);
            fprintf(f, "v %.17g %.17g %.17g\n", x * c + offset[0], y + offset[1],
                    -x * s + offset[2]);
        }
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            int v00 = j * (n + 1) + i + 1;
            fprintf(f, "f %d %d %d %d\n", v00, v00 + 1, v00 + n + 2, v00 + n + 1);
        }
    fclose(f);
}

typedef double (*pt_image_fn)(double x, double y, int channel, const void *user);

/* A width x height image whose texel (i, j) (row 0 at the top) holds
 * fn(i + 0.5, j + 0.5, c): the function at the texel centre, in pixel
 * coordinates. */
static inline void pt_write_image(const char *dir, const char *name, uint32_t width,
                                  uint32_t height, uint32_t channels, pt_image_fn fn,
                                  const void *user, int png)
{
    pb_image *img = NULL;
    pb_error err;
    if (pb_image_create(width, height, channels, &img, &err) != PB_OK)
        exit(2);
    for (uint32_t j = 0; j < height; j++)
        for (uint32_t i = 0; i < width; i++)
            for (uint32_t c = 0; c < channels; c++)
                img->pixels[((size_t)j * width + i) * channels + c] =
                    (float)fn(i + 0.5, j + 0.5, (int)c, user);
    char path[512];
    pt_path(path, sizeof path, dir, name);
    pb_result r =
        png ? pb_image_write_png(path, img, 8, 0, &err) : pb_image_write_exr(path, img, 0, &err);
    if (r != PB_OK) {
        char buf[2048];
        fprintf(stderr, "cannot write %s: %s\n", path, pb_error_format(&err, buf, sizeof buf));
        exit(2);
    }
    pb_image_destroy(img);
}

/* Constant channels given by `user` (a float array). */
static inline double pt_const_fn(double x, double y, int c, const void *user)
{
    (void)x;
    (void)y;
    return ((const float *)user)[c];
}

/* The whole of `path` as a NUL-terminated string (caller frees), its
 * length in *size when size is not NULL; NULL (and 0) when it cannot be
 * read. */
static inline char *pt_read_file(const char *path, size_t *size)
{
    if (size)
        *size = 0;
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    if (buf)
        buf[n] = '\0';
    if (size)
        *size = (size_t)n;
    return buf;
}

/* Writes `json` as DIR/scene.json; returns its path (one of 8 static
 * buffers used in turn, so a few paths can be held at once). */
static inline const char *pt_write_scene_json(const char *dir, const char *json)
{
    static char paths[8][512];
    static int next;
    char *path = paths[next++ % 8];
    pt_write_text(dir, "scene.json", json);
    pt_path(path, sizeof paths[0], dir, "scene.json");
    return path;
}

/* pb_scene_read with default options; NULL (the error printed) on failure. */
static inline pb_scene *pt_read_scene_file(const char *path)
{
    pb_scene *scene = NULL;
    pb_error err;
    if (pb_scene_read(path, NULL, &scene, &err) != PB_OK) {
        char buf[2048];
        fprintf(stderr, "scene: %s\n", pb_error_format(&err, buf, sizeof buf));
        return NULL;
    }
    return scene;
}

#endif
