/* bench_incremental: what a painter's touch-up costs.  A full bake, then a
 * 16x16-pixel stroke on one view's paint image, then `--incremental` over
 * the full bake: how many quads it re-shades and how long it takes, against
 * the full bake and the fixed start-up (reading the scene and its images).
 *
 *   bench_incremental SCENE.json IMAGE X Y OUT   an existing scene (the
 *       demo's: `paintbake demo --fast DIR`); IMAGE (a PNG of the scene,
 *       rewritten in place) gets the stroke at pixel (X, Y); OUT must not
 *       exist yet
 *   bench_incremental --sphere ROWS COLS SIZE DIR   the generated sphere of
 *       bench/common (ROWS x COLS quads, 6 views of SIZE pixels, 1 pose);
 *       the stroke goes at the centre of the +z view's Cs image
 * Both bakes are incremental ones, as a painter runs them: the first, into
 * an empty OUT, shades everything and keeps its depth maps
 * (OUT/.depth-cache); the touch-up takes them from there.
 * Prints one line: quads=... shaded=... share=... full_s=... touch_s=...
 * startup_s=... touch_over_full=... (touch-up time less start-up, over the
 * full bake less start-up), the depth maps the touch-up took from the
 * cache and rendered, and its stages: setup_s (hashing the inputs and
 * building the live shader: the depth maps, or reading them from the
 * cache), rates_s (every quad's K and footprint), reuse_s (reading the
 * reused quads back), shade_s (shading, and compressing the atlas files),
 * write_s (the manifest, the sync and the swap).  A second line gives the
 * CPU times (all threads), which a loaded machine distorts less:
 * touch_over_full_cpu is the touch-up's bake over the full one's, start-up
 * (reading the scene) left out of both. */
#define _POSIX_C_SOURCE 200809L
#include "bench_scene.h"
#include "bench_util.h"

#include <paintbake/bake.h>
#include <paintbake/paintbake.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* Wall and CPU seconds of reading the scene and its images. */
static pb_scene *read_scene(const char *path, double *seconds, double *cpu_seconds)
{
    double t = pb_bench_wall_seconds(), c = pb_bench_process_cpu_seconds();
    pb_scene *scene = NULL;
    pb_error err;
    if (pb_scene_read(path, NULL, &scene, &err) != PB_OK)
        pb_bench_die("scene", &err);
    *seconds = pb_bench_wall_seconds() - t;
    *cpu_seconds = pb_bench_process_cpu_seconds() - c;
    return scene;
}

static double bake(const pb_scene *scene, const char *out, unsigned flags, pb_bake_stats *st)
{
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.flags = flags;
    o.thread_count = 2;
    pb_error err;
    double t = pb_bench_wall_seconds();
    if (pb_bake_run(scene, &o, out, NULL, NULL, st, &err) != PB_OK)
        pb_bench_die("bake", &err);
    return pb_bench_wall_seconds() - t;
}

/* A 16x16 block of saturated red (alpha, if any, kept) at (x, y). */
static void stroke(const char *image_path, uint32_t x, uint32_t y)
{
    pb_image *img = NULL;
    pb_error err;
    if (pb_image_read(image_path, NULL, &img, &err) != PB_OK)
        pb_bench_die("image", &err);
    for (uint32_t j = y; j < y + 16 && j < img->height; j++)
        for (uint32_t i = x; i < x + 16 && i < img->width; i++)
            for (uint32_t c = 0; c < img->channels && c < 3; c++)
                img->pixels[((size_t)j * img->width + i) * img->channels + c] = c == 0;
    if (pb_image_write_png(image_path, img, 8, 0, &err) != PB_OK)
        pb_bench_die("png", &err);
    pb_image_destroy(img);
}

int main(int argc, char **argv)
{
    pb_bench_set_program("bench_incremental");
    char scene_path[1024], image[1024], out[1024];
    uint32_t x, y;
    if (argc == 6 && strcmp(argv[1], "--sphere") == 0) {
        uint32_t size = (uint32_t)(int)strtol(argv[4], NULL, 10);
        pb_bench_write_sphere_scene(argv[5], (int)strtol(argv[2], NULL, 10),
                                    (int)strtol(argv[3], NULL, 10), size, 1, 0);
        snprintf(scene_path, sizeof scene_path, "%s/scene.json", argv[5]);
        snprintf(image, sizeof image, "%s/pz0_Cs.png", argv[5]);
        snprintf(out, sizeof out, "%s/bake", argv[5]);
        x = y = size / 2 - 8;
    } else if (argc == 6) {
        snprintf(scene_path, sizeof scene_path, "%s", argv[1]);
        snprintf(image, sizeof image, "%s", argv[2]);
        x = (uint32_t)(int)strtol(argv[3], NULL, 10);
        y = (uint32_t)(int)strtol(argv[4], NULL, 10);
        snprintf(out, sizeof out, "%s", argv[5]);
    } else {
        fprintf(stderr, "usage: bench_incremental SCENE.json IMAGE X Y OUT\n"
                        "       bench_incremental --sphere ROWS COLS SIZE DIR\n");
        return 2;
    }
    struct stat st_out;
    if (stat(out, &st_out) == 0) { /* the first bake must shade everything */
        fprintf(stderr, "bench_incremental: %s exists: give a new output directory\n", out);
        return 2;
    }
    double read_full = 0.0, read_touch = 0.0, cpu_read_full = 0.0, cpu_read_touch = 0.0;
    pb_scene *scene = read_scene(scene_path, &read_full, &cpu_read_full);
    pb_bake_stats full, touch;
    double full_s = bake(scene, out, PB_BAKE_INCREMENTAL, &full) + read_full;
    pb_scene_destroy(scene);
    stroke(image, x, y);
    scene = read_scene(scene_path, &read_touch, &cpu_read_touch);
    double touch_s = bake(scene, out, PB_BAKE_INCREMENTAL, &touch) + read_touch;
    pb_scene_destroy(scene);
    printf("incremental: quads=%zu shaded=%zu reused=%zu share=%.4f full_s=%.3f touch_s=%.3f "
           "startup_s=%.3f touch_over_full=%.4f depth_cached=%zu depth_rendered=%zu "
           "setup_s=%.3f rates_s=%.3f reuse_s=%.3f shade_s=%.3f write_s=%.3f full_setup_s=%.3f\n"
           "cpu: full_cpu_s=%.3f touch_cpu_s=%.3f startup_cpu_s=%.3f touch_over_full_cpu=%.4f\n",
           (size_t)touch.quad_count, (size_t)touch.quads_shaded, (size_t)touch.quads_reused,
           (double)touch.quads_shaded / (double)(touch.quad_count - touch.hole_count), full_s,
           touch_s, read_touch, (touch_s - read_touch) / (full_s - read_full),
           touch.depth_maps_cached, touch.depth_maps_rendered, touch.setup_seconds,
           touch.rate_seconds, touch.reuse_seconds, touch.shade_seconds, touch.write_seconds,
           full.setup_seconds, full.cpu_seconds + cpu_read_full, touch.cpu_seconds + cpu_read_touch,
           cpu_read_touch, touch.cpu_seconds / full.cpu_seconds);
    return 0;
}
