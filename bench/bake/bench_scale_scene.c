/* bench_scale_scene: writes the scale run's scene (BENCHMARKS.md, "A floor
 * for the bake"): bench_bake's lumpy UV sphere (bench/common/bench_scene.h)
 * at any size, in 2 poses of 6 views each, SIZE x SIZE paint per view and
 * variable (Cs and Ks), for `paintbake bench bake DIR/scene.json`.
 *
 *   bench_scale_scene ROWS COLS SIZE DIR [MAX_RES]
 *
 * ROWS x COLS quads (plus the triangle fans at the poles): 224 x 448 is
 * about 100,000.  DIR must exist. */
#define _POSIX_C_SOURCE 200809L
#include "bench_scene.h"
#include "bench_util.h"

#include <stdio.h>

int main(int argc, char **argv)
{
    pb_bench_set_program("bench_scale_scene");
    if (argc != 5 && argc != 6) {
        fprintf(stderr, "usage: bench_scale_scene ROWS COLS SIZE DIR [MAX_RES]\n");
        return 2;
    }
    int rows = (int)pb_bench_option_long("ROWS", argv[1], 3, 4096);
    int cols = (int)pb_bench_option_long("COLS", argv[2], 3, 4096);
    uint32_t size = (uint32_t)pb_bench_option_long("SIZE", argv[3], 16, 8192);
    uint32_t max_res = argc == 6 ? (uint32_t)pb_bench_option_long("MAX_RES", argv[5], 1, 4096) : 0;
    pb_bench_write_sphere_scene(argv[4], rows, cols, size, 2, max_res);
    printf("%s/scene.json: %d x %d quads, 2 poses x 6 views of %u x %u\n", argv[4], rows, cols,
           size, size);
    return 0;
}
