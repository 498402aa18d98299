/* The dice workspace's trees of irregular faces (src/subdiv/dice_cache.h)
 * give the same bits as refining each face's rings in every call.
 *
 * Over the subdiv test meshes (irregular vertices, creases and corners of
 * every sharpness, n-gons, holes, boundaries, non-manifold edges), every
 * ptex face is diced through one workspace, in the orders the library's
 * callers use (a bake's levels coarse to fine, a depth map's coarse grid
 * then its fine one, chunks of points) and some it does not (fine to
 * coarse, rates that are not powers of two, scattered points on corners,
 * edges and anywhere), and each grid is compared, P, both derivatives and
 * the normal, with the same grid from a second workspace with the trees
 * off.  The faces run one after the other at each rate, so the trees are
 * evicted and built again; a budget of a few trees' size and one too small
 * for any tree check the eviction and the fallback.  (The values themselves
 * are checked against OpenSubdiv by the osd ctests.) */
#include "paintbake/mesh.h"
#include "paintbake/subdiv.h"
#include "subdiv/dice_cache.h"
#include "subdiv_meshes.h"
#include "test_util.h"

#include <dirent.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_POINTS = 65 * 65 };

typedef struct grids {
    double *P, *du, *dv, *N;
} grids;

typedef struct state {
    pb_dice_workspace *cached, *plain;
    grids a, b;
    size_t compared, differ, failed;
} state;

static int grids_alloc(grids *g)
{
    g->P = calloc(4 * 3 * (size_t)MAX_POINTS, sizeof(double));
    g->du = g->P ? g->P + 3 * MAX_POINTS : NULL;
    g->dv = g->P ? g->P + 6 * MAX_POINTS : NULL;
    g->N = g->P ? g->P + 9 * MAX_POINTS : NULL;
    return g->P != NULL;
}

/* One evaluation: the grid of `rate` and `mode`, or (rate 0) the `count`
 * points at uv; with the trees, then without; compared bit for bit. */
static void compare_one(state *st, const pb_subdiv *s, uint32_t ptex, uint32_t rate,
                        pb_sample_mode mode, size_t count, const double *uv)
{
    pb_grid ga = {st->a.P, st->a.du, st->a.dv, st->a.N};
    pb_grid gb = {st->b.P, st->b.du, st->b.dv, st->b.N};
    size_t n = rate ? pb_grid_point_count(rate, mode) : count;
    pb_result ra = rate ? pb_subdiv_dice(s, ptex, rate, mode, st->cached, &ga, NULL)
                        : pb_subdiv_eval(s, ptex, count, uv, st->cached, &ga, NULL);
    pb_dice_set_face_cache_bytes(0);
    pb_result rb = rate ? pb_subdiv_dice(s, ptex, rate, mode, st->plain, &gb, NULL)
                        : pb_subdiv_eval(s, ptex, count, uv, st->plain, &gb, NULL);
    if (ra != rb) {
        st->failed++;
        return;
    }
    if (ra != PB_OK)
        return;
    st->compared += n;
    const double *xa[4] = {st->a.P, st->a.du, st->a.dv, st->a.N};
    const double *xb[4] = {st->b.P, st->b.du, st->b.dv, st->b.N};
    for (int k = 0; k < 4; k++)
        if (memcmp(xa[k], xb[k], 3 * n * sizeof(double)) != 0)
            st->differ++;
}

/* Scattered points: the corners, points on the edges and on the lines of
 * the dyadic squares, and pseudo-random ones. */
static size_t scattered_points(double *uv, uint32_t seed)
{
    size_t n = 0;
    for (int k = 0; k <= 16; k++)
        for (int j = 0; j <= 16; j += 16) {
            uv[2 * n] = k / 16.0;
            uv[2 * n + 1] = j / 16.0;
            n++;
            uv[2 * n] = j / 16.0;
            uv[2 * n + 1] = k / 64.0;
            n++;
        }
    uint32_t x = seed * 2654435761u + 1;
    for (int k = 0; k < 200; k++) {
        x = x * 1664525u + 1013904223u;
        uv[2 * n] = (x >> 8) / 16777216.0;
        x = x * 1664525u + 1013904223u;
        uv[2 * n + 1] = (x >> 8) / 16777216.0;
        n++;
    }
    return n;
}

static void compare_mesh(state *st, const pb_subdiv *s, size_t budget, double *uv)
{
    static const uint32_t up[] = {1, 2, 4, 8, 16, 32}, down[] = {64, 32, 16, 8, 4, 2, 1},
                          odd[] = {8, 13, 5, 3, 27};
    uint32_t quads = pb_subdiv_quad_count(s);
#define EACH_FACE(body)                                                                            \
    for (uint32_t q = 0; q < quads; q++)                                                           \
        if (pb_subdiv_ptex_has_surface(s, q) && !pb_subdiv_ptex_is_regular(s, q)) {                \
            pb_dice_set_face_cache_bytes(budget);                                                  \
            body;                                                                                  \
        }
    /* a bake's levels: centres, coarse to fine, all faces at each rate */
    for (size_t i = 0; i < sizeof up / sizeof *up; i++)
        EACH_FACE(compare_one(st, s, q, up[i], PB_SAMPLE_CENTERS, 0, NULL));
    /* fine to coarse, face by face */
    EACH_FACE(for (size_t i = 0; i < sizeof down / sizeof *down; i++)
                  compare_one(st, s, q, down[i], PB_SAMPLE_VERTICES, 0, NULL));
    /* a depth map's coarse grid, then fine ones of any rate */
    EACH_FACE(for (size_t i = 0; i < sizeof odd / sizeof *odd; i++)
                  compare_one(st, s, q, odd[i], PB_SAMPLE_VERTICES, 0, NULL));
    /* scattered points, twice (the second time from the tree) */
    EACH_FACE(for (int i = 0; i < 2; i++) {
        size_t n = scattered_points(uv, q + (uint32_t)i);
        compare_one(st, s, q, 0, PB_SAMPLE_VERTICES, n, uv);
    });
#undef EACH_FACE
    pb_dice_set_face_cache_bytes(PB_DICE_CACHE_BYTES);
}

static void compare_all(size_t budget, size_t min_points)
{
    state st = {0};
    double *uv = calloc(2 * (size_t)MAX_POINTS, sizeof(double));
    int ok = uv && grids_alloc(&st.a) && grids_alloc(&st.b) &&
             pb_dice_workspace_create(&st.cached, NULL) == PB_OK &&
             pb_dice_workspace_create(&st.plain, NULL) == PB_OK;
    PB_CHECK(ok);
    DIR *dir = ok ? opendir(PB_TEST_DATA "/subdiv") : NULL;
    PB_CHECK(dir != NULL);
    size_t meshes = 0;
    struct dirent *e;
    while (dir && (e = readdir(dir)) != NULL) {
        pb_mesh *mesh;
        pb_subdiv *s;
        if (!pb_test_read_subdiv_mesh(e->d_name, &mesh, &s))
            continue;
        compare_mesh(&st, s, budget, uv);
        meshes++;
        pb_subdiv_destroy(s);
        pb_mesh_destroy(mesh);
    }
    if (dir)
        closedir(dir);
    printf("%zu meshes, %zu points compared, %zu arrays differ, %zu results differ\n", meshes,
           st.compared, st.differ, st.failed);
    PB_CHECK(meshes >= 50);
    PB_CHECK(st.compared >= min_points);
    PB_CHECK(st.differ == 0);
    PB_CHECK(st.failed == 0);
    pb_dice_workspace_destroy(st.cached);
    pb_dice_workspace_destroy(st.plain);
    free(st.a.P);
    free(st.b.P);
    free(uv);
}

PB_TEST(same_bits_as_uncached)
{
    compare_all(PB_DICE_CACHE_BYTES, 1000000);
}

/* Room for a few trees only: faces are evicted while others are in use. */
PB_TEST(same_bits_evicting)
{
    compare_all(96 * 1024, 1000000);
}

/* Room for no tree: every face falls back to refining its rings. */
PB_TEST(same_bits_when_too_big)
{
    compare_all(1, 1000000);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
