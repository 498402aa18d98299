/* `paintbake demo [DIR]`: what `make demo` runs.
 *
 * Until the end-to-end demo (bake, render, compare) exists, the demo shows the
 * stage that does: it builds a small control mesh in code with every feature
 * the splitter and dicer must handle (quads, a pentagon, two triangles,
 * interior and boundary extraordinary vertices, a semi-sharp and an infinitely
 * sharp crease), dices it, and writes into DIR (default ./paintbake-demo):
 *   mesh.obj  the mesh as OBJ with OpenSubdiv tags, so `paintbake dice` can
 *             be run on it by hand;
 *   dice.txt  the `paintbake dice mesh.obj --level K` output.
 * It prints a short summary: the split, the micropolygon count and the time
 * spent dicing (without formatting) and writing. */
#define _POSIX_C_SOURCE 200809L
#include "cli_util.h"
#include "commands.h"
#include "dice_output.h"

#include <paintbake/paintbake.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

/* A 3 x 2 strip of quads whose upper middle is a pentagon under an apex,
 * flanked by two triangles (z lifts the interior into a dome):
 *
 *                    12
 *            8 ---- 9 ---- 10 ---- 11        vertices 9 and 10: interior, valence 3
 *            |  3   |  pent  |  5  |         vertex 12: boundary, 3 faces
 *            4 ---- 5 ====== 6 ---- 7        5-6: crease, sharpness 2.5
 *            |  0   |   1    |  2  |         6-10: crease, infinitely sharp
 *            0 ---- 1 ------ 2 ---- 3
 */
static const double demo_positions[] = {
    0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0,
    1.0, 0.0, 1.0, 1.0, 0.5, 2.0, 1.0, 0.5, 3.0, 1.0, 0.0, 0.0, 2.0,
    0.0, 1.0, 2.0, 0.3, 2.0, 2.0, 0.3, 3.0, 2.0, 0.0, 1.5, 3.0, 0.6,
};
static const uint32_t demo_face_sizes[] = {4, 4, 4, 4, 5, 4, 3, 3};
static const uint32_t demo_face_vertices[] = {
    0,  1,  5,  4,     /* face 0: quad      ptex 0 */
    1,  2,  6,  5,     /* face 1: quad      ptex 1 */
    2,  3,  7,  6,     /* face 2: quad      ptex 2 */
    4,  5,  9,  8,     /* face 3: quad      ptex 3 */
    5,  6,  10, 12, 9, /* face 4: pentagon  ptex 4..8 */
    6,  7,  11, 10,    /* face 5: quad      ptex 9 */
    8,  9,  12,        /* face 6: triangle  ptex 10..12 */
    10, 11, 12,        /* face 7: triangle  ptex 13..15 */
};
static const uint32_t demo_crease_vertices[] = {5, 6, 6, 10};
static const float demo_crease_sharpness[] = {2.5f, PB_SHARPNESS_INFINITE};

#define DEMO_COUNT(a) (sizeof(a) / sizeof((a)[0]))

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake demo [DIR] [--level K] [--threads N]\n"
            "\n"
            "Builds a small control mesh in code (quads, a pentagon, two triangles,\n"
            "extraordinary vertices, a semi-sharp and a sharp crease), dices its limit\n"
            "surface and writes into DIR (default ./paintbake-demo):\n"
            "  mesh.obj   the mesh, as OBJ with OpenSubdiv tags\n"
            "  dice.txt   the output of 'paintbake dice DIR/mesh.obj --level K'\n"
            "Prints the split, the micropolygon count and the dicing and writing times.\n"
            "(The full demo, baking and rendering paint, is not built yet.)\n"
            "\n"
            "options:\n"
            "  --level K    dice at rate 2^K, K in 0..8 (default 6)\n"
            "  --threads N  threads for writing dice.txt (default: all %u cores)\n"
            "  -h, --help   print this help and exit\n",
            pb_cpu_count());
}

static double now_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static pb_result make_dir(const char *path, pb_error *err)
{
    if (mkdir(path, 0777) == 0 || errno == EEXIST) {
        struct stat st;
        if (stat(path, &st) == 0 && S_ISDIR(st.st_mode))
            return PB_OK;
        return pb_error_set(err, PB_ERR_IO, path, 0, "exists and is not a directory");
    }
    return pb_error_set(err, PB_ERR_IO, path, 0, "cannot create directory: %s", strerror(errno));
}

static pb_result write_obj(const char *path, const pb_mesh *mesh, pb_error *err)
{
    FILE *f = fopen(path, "w");
    if (f == NULL)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot create: %s", strerror(errno));
    fprintf(f, "# paintbake demo mesh (written by 'paintbake demo')\n");
    for (size_t v = 0; v < mesh->vertex_count; v++)
        fprintf(f, "v %.17g %.17g %.17g\n", mesh->positions[3 * v], mesh->positions[3 * v + 1],
                mesh->positions[3 * v + 2]);
    for (size_t face = 0; face < mesh->face_count; face++) {
        fprintf(f, "f");
        for (uint32_t i = mesh->face_offsets[face]; i < mesh->face_offsets[face + 1]; i++)
            fprintf(f, " %u", (unsigned)mesh->face_vertices[i] + 1u);
        fprintf(f, "\n");
    }
    for (size_t c = 0; c < mesh->crease_count; c++)
        fprintf(f, "t crease 2/1/0 %u %u %.9g\n", (unsigned)mesh->crease_vertices[2 * c],
                (unsigned)mesh->crease_vertices[2 * c + 1], (double)mesh->crease_sharpness[c]);
    int failed = ferror(f);
    if (fclose(f) != 0 || failed)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot write");
    return PB_OK;
}

/* Dices every quad once on this thread, outputs discarded: the dicing cost
 * alone, without text formatting. */
static pb_result time_dicing(const pb_subdiv *subdiv, uint32_t rate, double *seconds,
                             size_t *points, pb_error *err)
{
    size_t count = pb_grid_point_count(rate, PB_SAMPLE_CENTERS);
    double *buffer = malloc(count * 9 * sizeof(double));
    pb_dice_workspace *workspace = NULL;
    pb_result r = buffer ? pb_dice_workspace_create(&workspace, err)
                         : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    pb_grid grid = {buffer, buffer + 3 * count, buffer + 6 * count, NULL};
    size_t total = 0;
    double start = now_seconds();
    size_t quads = pb_subdiv_quad_count(subdiv);
    for (uint32_t ptex = 0; r == PB_OK && ptex < quads; ptex++) {
        if (!pb_subdiv_ptex_has_surface(subdiv, ptex))
            continue;
        r = pb_subdiv_dice(subdiv, ptex, rate, PB_SAMPLE_CENTERS, workspace, &grid, err);
        total += count;
    }
    *seconds = now_seconds() - start;
    *points = total;
    pb_dice_workspace_destroy(workspace);
    free(buffer);
    return r;
}

int pb_cmd_demo(int argc, char **argv)
{
    const char *dir = "paintbake-demo";
    uint32_t level = 6;
    unsigned threads = pb_cpu_count();

    pb_args args;
    pb_args_init(&args, "demo", argc, argv);
    while (pb_args_next(&args)) {
        const char *value = NULL;
        uint32_t number = 0;
        if (pb_args_flag(&args, "--help") || pb_args_flag(&args, "-h")) {
            if (args.failed)
                return PB_EXIT_USAGE;
            print_help(stdout);
            return PB_EXIT_OK;
        } else if (pb_args_value(&args, "--level", &value)) {
            pb_args_u32(&args, "--level", value, 0, 8, &level);
        } else if (pb_args_value(&args, "--threads", &value)) {
            if (pb_args_u32(&args, "--threads", value, 1, 1024, &number))
                threads = number;
        } else if (pb_args_is_positional(&args)) {
            dir = args.arg;
        } else {
            return pb_args_unknown(&args);
        }
        if (args.failed)
            return PB_EXIT_USAGE;
    }

    pb_error err;
    pb_error_clear(&err);
    pb_mesh_desc desc;
    memset(&desc, 0, sizeof desc);
    desc.vertex_count = DEMO_COUNT(demo_positions) / 3;
    desc.positions = demo_positions;
    desc.face_count = DEMO_COUNT(demo_face_sizes);
    desc.face_sizes = demo_face_sizes;
    desc.face_vertices = demo_face_vertices;
    desc.crease_count = DEMO_COUNT(demo_crease_sharpness);
    desc.crease_vertices = demo_crease_vertices;
    desc.crease_sharpness = demo_crease_sharpness;

    pb_mesh *mesh = NULL;
    pb_subdiv *subdiv = NULL;
    if (pb_mesh_create(&desc, &mesh, &err) != PB_OK) {
        snprintf(err.file, sizeof err.file, "built-in demo mesh");
        return pb_report_error(&err);
    }
    if (pb_subdiv_create(mesh, &subdiv, &err) != PB_OK) {
        pb_mesh_destroy(mesh);
        snprintf(err.file, sizeof err.file, "built-in demo mesh");
        return pb_report_error(&err);
    }

    char mesh_path[4096], dice_path[4096];
    snprintf(mesh_path, sizeof mesh_path, "%s/mesh.obj", dir);
    snprintf(dice_path, sizeof dice_path, "%s/dice.txt", dir);
    uint32_t rate = 1u << level;
    size_t quads = pb_subdiv_quad_count(subdiv);
    double dice_seconds = 0.0, write_seconds = 0.0;
    size_t dice_points = 0;
    pb_dice_stats stats = {0, 0, 0};
    long bytes = 0;

    pb_result r = make_dir(dir, &err);
    if (r == PB_OK)
        r = write_obj(mesh_path, mesh, &err);
    if (r == PB_OK)
        r = time_dicing(subdiv, rate, &dice_seconds, &dice_points, &err);
    FILE *out = NULL;
    if (r == PB_OK) {
        out = fopen(dice_path, "wb");
        if (out == NULL)
            r = pb_error_set(&err, PB_ERR_IO, dice_path, 0, "cannot create: %s", strerror(errno));
    }
    if (r == PB_OK) {
        double start = now_seconds();
        r = pb_dice_write(out, subdiv, rate, PB_SAMPLE_CENTERS, threads, &stats, &err);
        if (fflush(out) != 0 && r == PB_OK)
            r = pb_error_set(&err, PB_ERR_IO, dice_path, 0, "cannot write: %s", strerror(errno));
        bytes = ftell(out);
        write_seconds = now_seconds() - start;
    }
    if (out && fclose(out) != 0 && r == PB_OK)
        r = pb_error_set(&err, PB_ERR_IO, dice_path, 0, "cannot write: %s", strerror(errno));

    if (r == PB_OK) {
        printf("paintbake demo: built-in mesh: %zu vertices, %zu faces (5 quads, 1 pentagon, "
               "2 triangles), %zu creases\n",
               mesh->vertex_count, mesh->face_count, mesh->crease_count);
        printf("  split: %zu quads (ptex faces 0..%zu; the pentagon is 4..8, the triangles "
               "10..12 and 13..15)\n",
               quads, quads ? quads - 1 : 0);
        printf("  dice:  level %u (rate %u): %zu micropolygons in %.3f ms on 1 thread "
               "(%.2f M micropolygons/s)\n",
               (unsigned)level, (unsigned)rate, dice_points, 1e3 * dice_seconds,
               dice_seconds > 0 ? 1e-6 * (double)dice_points / dice_seconds : 0.0);
        printf("  write: %s: %zu lines, %.1f MB in %.3f ms on %u threads (dicing + %%.9g "
               "formatting)\n",
               dice_path, stats.points + stats.holes + 1, (double)bytes / 1e6, 1e3 * write_seconds,
               threads);
        printf("  mesh:  %s (try: paintbake dice %s --level 2 | head)\n", mesh_path, mesh_path);
    } else {
        remove(dice_path);
    }
    pb_subdiv_destroy(subdiv);
    pb_mesh_destroy(mesh);
    return r == PB_OK ? PB_EXIT_OK : pb_report_error(&err);
}
