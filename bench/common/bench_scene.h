/* The bake benchmarks' scene (bench_bake, bench_sampler): a lumpy UV
 * sphere (quads, and triangle fans at the poles, so 3-quad faces too) in
 * up to 2 poses (the sphere, and the sphere twisted about its axis), each
 * painted by 6 views (+-x, +-y, +-z, SIZE x SIZE pixels, procedural PNG
 * paint) with two variables, Cs (3 channels) and Ks (1).  Each view sees
 * about half the sphere; the back half is occluded, so the depth-map test
 * does real work.  Failures end the program (pb_bench_die). */
#ifndef PB_BENCH_SCENE_H
#define PB_BENCH_SCENE_H

#include <stdint.h>

/* The sphere as an OBJ: ROWS latitude bands of COLS quads; twist != 0 is
 * the second pose, twisted about y by twist * y radians (same topology). */
void pb_bench_write_sphere(const char *path, int rows, int cols, double twist);

/* A SIZE x SIZE, CHANNELS-channel 8-bit PNG of smooth stripes; SEED makes
 * each view's paint different. */
void pb_bench_write_sphere_paint(const char *path, uint32_t size, uint32_t channels, int seed);

/* Writes DIR/sphere.obj, DIR/twisted.obj, the paint images and
 * DIR/scene.json with POSES (1 or 2) poses; max_res != 0 also sets the
 * scene's options.max_resolution. */
void pb_bench_write_sphere_scene(const char *dir, int rows, int cols, uint32_t size, int poses,
                                 uint32_t max_res);

/* The same with AWAY_PER_POSE more views in each pose that look away from
 * the sphere (eyes on a ring around it, looking outwards: the sphere is
 * wholly behind them), each painting both variables: views a shader must
 * not pay for. */
void pb_bench_write_sphere_scene_away(const char *dir, int rows, int cols, uint32_t size, int poses,
                                      uint32_t max_res, int away_per_pose);

#endif
