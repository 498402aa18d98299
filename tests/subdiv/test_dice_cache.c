/* The adaptive evaluation of irregular faces (src/subdiv/dice_cache.h)
 * gives, through a workspace's kept trees and through transient ones, the
 * same bits as a plain evaluation written out here.
 *
 * Over the subdiv test meshes (irregular vertices, creases and corners of
 * every sharpness, n-gons, holes, boundaries, non-manifold edges), every
 * ptex face is diced through one workspace, in the orders the library's
 * callers use (a bake's levels coarse to fine, a depth map's coarse grid
 * then its fine one, chunks of points) and some it does not (fine to
 * coarse, rates that are not powers of two, scattered points on corners,
 * edges and anywhere), and each grid is compared, P, both derivatives and
 * the normal, with the same grid from a second workspace with the trees
 * off, and both with the plain evaluation.  The faces run one after the
 * other at each rate, so the trees are evicted and built again; a budget of
 * a few trees' size and one too small for any tree check the eviction and
 * the fallback.
 *
 * The plain evaluation (ref_node) is the recursion without trees: at each
 * square, a regular patch is evaluated, points on a corner ready for limit
 * masks take them, and the rest go to the quadrants, whose rings are
 * extracted from the square's mesh refined.  It calls the library's
 * refinement, patch and limit-mask code (compiled into this program, as
 * the library does not export it) but does its own partition and
 * arithmetic, so that a change in the library's walk changes bits here.
 * (The values themselves are checked against OpenSubdiv by the osd ctests.)
 * Faces at a hub or beside a big face start from shared meshes and have no
 * plain evaluation here; the test meshes have none. */
#include "paintbake/mesh.h"
#include "paintbake/subdiv.h"
#include "subdiv/dice_cache.h"
#include "subdiv/limit.h"
#include "subdiv/patch.h"
#include "subdiv/refine.h"
#include "subdiv/surface.h"
#include "subdiv_meshes.h"
#include "test_util.h"

#include <dirent.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_POINTS = 65 * 65 };

typedef struct grids {
    double *P, *du, *dv, *N;
} grids;

typedef struct state {
    pb_dice_workspace *cached, *plain;
    grids a, b, ref;
    size_t compared, differ, failed, ref_compared, ref_differ;
    /* the plain evaluation's */
    pb_arena arena;
    uint32_t *vert_map, *face_map, *idx;
    double *uv;
    size_t map_cap;
} state;

typedef struct ref_walk {
    const pb_refine_options *refine;
    int rings, base_level;
    pb_arena *arena;
    const double *uv;
    grids *out;
    int failed;
} ref_walk;

static void ref_store(const ref_walk *r, uint32_t p, const double P[3], const double du[3],
                      const double dv[3], const double *N_given)
{
    double n[3] = {du[1] * dv[2] - du[2] * dv[1], du[2] * dv[0] - du[0] * dv[2],
                   du[0] * dv[1] - du[1] * dv[0]};
    if (N_given)
        memcpy(n, N_given, sizeof n);
    double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int c = 0; c < 3; c++) {
        r->out->P[3 * p + c] = P[c];
        r->out->du[3 * p + c] = du[c];
        r->out->dv[3 * p + c] = dv[c];
        r->out->N[3 * p + c] = len > 0.0 ? n[c] / len : n[c];
    }
}

/* Points idx[0..count) in the square [u0,u0+h]x[v0,v0+h], face `face` of
 * local mesh `l` with its corner `rot` at the square's (0,0). */
static void ref_node(ref_walk *r, const pb_level *l, uint32_t face, int rot, double u0, double v0,
                     double h, uint32_t *idx, size_t count, int depth)
{
    if (count == 0 || r->failed)
        return;
    double g[4][4][3];
    if (pb_patch_gather(l, face, rot, g)) {
        for (size_t i = 0; i < count; i++) {
            uint32_t p = idx[i];
            double P[3], du[3], dv[3];
            pb_patch_eval(g, (r->uv[2 * p] - u0) / h, (r->uv[2 * p + 1] - v0) / h, P, du, dv);
            for (int c = 0; c < 3; c++) {
                du[c] /= h;
                dv[c] /= h;
            }
            ref_store(r, p, P, du, dv, NULL);
        }
        return;
    }
    /* corner q in domain order 00, 10, 11, 01: where it is, and which of
     * the masks' edge derivatives (lead, trail) and signs make d/du, d/dv */
    static const int cu[4] = {0, 1, 1, 0}, cv[4] = {0, 0, 1, 1};
    static const int u_from_lead[4] = {1, 0, 1, 0};
    static const double su[4] = {1, -1, -1, 1}, sv[4] = {1, 1, -1, -1};
    size_t rest = 0;
    for (size_t i = 0; i < count; i++) {
        uint32_t p = idx[i];
        double u = r->uv[2 * p], v = r->uv[2 * p + 1];
        int q = -1;
        for (int k = 0; k < 4 && q < 0; k++)
            if (u == (cu[k] ? u0 + h : u0) && v == (cv[k] ? v0 + h : v0))
                q = k;
        uint32_t corner = (uint32_t)((q + rot) & 3);
        if (q < 0 || !pb_limit_ready(l, face, corner)) {
            idx[rest++] = p;
            continue;
        }
        double P[3], lead[3], trail[3], N[3], du[3], dv[3];
        pb_limit_eval(l, face, corner, r->base_level + depth, P, lead, trail, N);
        for (int c = 0; c < 3; c++) {
            du[c] = su[q] * (u_from_lead[q] ? lead[c] : trail[c]) / h;
            dv[c] = sv[q] * (u_from_lead[q] ? trail[c] : lead[c]) / h;
        }
        ref_store(r, p, P, du, dv, N);
    }
    if (rest == 0)
        return;
    if (depth >= PB_DICE_MAX_DEPTH) {
        r->failed = 1;
        return;
    }
    pb_arena_mark mark = pb_arena_get_mark(r->arena);
    pb_level child;
    uint32_t *vmap, *fmap;
    if (!pb_level_refine_for_rings(l, r->refine, r->arena, &child, &vmap, &fmap)) {
        r->failed = 1;
        return;
    }
    double half = 0.5 * h;
    for (int q = 0; q < 4 && !r->failed; q++) {
        /* this quadrant's points to the front of idx[0..rest) */
        size_t n = 0;
        for (size_t i = 0; i < rest; i++) {
            double u = r->uv[2 * idx[i]], v = r->uv[2 * idx[i] + 1];
            if ((u < u0 + half) != (bool)cu[q] && (v < v0 + half) != (bool)cv[q]) {
                uint32_t t = idx[n];
                idx[n++] = idx[i];
                idx[i] = t;
            }
        }
        if (n == 0)
            continue;
        pb_arena_mark inner = pb_arena_get_mark(r->arena);
        pb_level ring;
        uint32_t ring_face;
        if (!pb_level_extract_ring(&child, l->face_offsets[face] + (uint32_t)((q + rot) & 3),
                                   r->rings, r->arena, vmap, fmap, &ring, &ring_face))
            r->failed = 1;
        else
            ref_node(r, &ring, ring_face, (4 - q) & 3, cu[q] ? u0 + half : u0,
                     cv[q] ? v0 + half : v0, half, idx, n, depth + 1);
        pb_arena_release(r->arena, inner);
        idx += n;
        rest -= n;
    }
    pb_arena_release(r->arena, mark);
}

/* The plain evaluation of points uv[0..count) of ptex face `ptex` into
 * st->ref; false when it has none (a hub or a big face near). */
static bool ref_eval(state *st, const pb_subdiv *s, uint32_t ptex, const double *uv, size_t count)
{
    const pb_level *l = &s->level;
    uint32_t face = 0, quad = 0;
    if (pb_subdiv_ptex_quad(s, ptex, &face, &quad, NULL) != PB_OK ||
        (s->topo->face_near_big && s->topo->face_near_big[face]))
        return false;
    if (st->map_cap < l->vert_count || st->map_cap < l->face_count) {
        st->map_cap = l->vert_count > l->face_count ? l->vert_count : l->face_count;
        free(st->vert_map);
        free(st->face_map);
        st->vert_map = malloc(st->map_cap * sizeof(uint32_t));
        st->face_map = malloc(st->map_cap * sizeof(uint32_t));
        if (!st->vert_map || !st->face_map)
            return false;
        memset(st->vert_map, 0xff, st->map_cap * sizeof(uint32_t));
        memset(st->face_map, 0xff, st->map_cap * sizeof(uint32_t));
    }
    ref_walk r = {.refine = &s->topo->refine,
                  .rings = s->topo->refine.chaikin ? 2 : 1,
                  .base_level = pb_level_face_size(l, face) == 4 ? 0 : 1,
                  .arena = &st->arena,
                  .uv = uv,
                  .out = &st->ref};
    pb_arena_release(&st->arena, (pb_arena_mark){NULL, 0});
    pb_level ring = {0}, whole, child;
    uint32_t ring_face = 0, whole_face, *vmap, *fmap;
    bool ok;
    if (pb_level_face_size(l, face) == 4) {
        ok = pb_level_extract_ring(l, face, r.rings, r.arena, st->vert_map, st->face_map, &ring,
                                   &ring_face);
    } else { /* an n-gon: sub-quad `quad` after one step */
        ok = pb_level_extract_ring(l, face, r.rings, r.arena, st->vert_map, st->face_map, &whole,
                                   &whole_face) &&
             pb_level_refine_for_rings(&whole, r.refine, r.arena, &child, &vmap, &fmap) &&
             pb_level_extract_ring(&child, whole.face_offsets[whole_face] + quad, r.rings, r.arena,
                                   vmap, fmap, &ring, &ring_face);
    }
    /* the hubs of hub.h: a vertex of more than PB_MAX_FAN faces near */
    for (uint32_t v = 0; ok && v < ring.vert_count; v++)
        ok = ring.vert_face_offsets[v + 1] - ring.vert_face_offsets[v] <= PB_MAX_FAN;
    if (!ok)
        return false;
    for (size_t i = 0; i < count; i++)
        st->idx[i] = (uint32_t)i;
    ref_node(&r, &ring, ring_face, 0, 0.0, 0.0, 1.0, st->idx, count, 0);
    return !r.failed;
}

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
    if (rate)
        for (size_t i = 0; i < n; i++)
            pb_grid_point_uv(rate, mode, i, &st->uv[2 * i], &st->uv[2 * i + 1]);
    if (!ref_eval(st, s, ptex, rate ? st->uv : uv, n))
        return;
    st->ref_compared += n;
    const double *xr[4] = {st->ref.P, st->ref.du, st->ref.dv, st->ref.N};
    for (int k = 0; k < 4; k++)
        if (memcmp(xa[k], xr[k], 3 * n * sizeof(double)) != 0 ||
            memcmp(xb[k], xr[k], 3 * n * sizeof(double)) != 0)
            st->ref_differ++;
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
    st.uv = calloc(2 * (size_t)MAX_POINTS, sizeof(double));
    st.idx = calloc(MAX_POINTS, sizeof(uint32_t));
    int ok = uv && st.uv && st.idx && grids_alloc(&st.a) && grids_alloc(&st.b) &&
             grids_alloc(&st.ref) && pb_dice_workspace_create(&st.cached, NULL) == PB_OK &&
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
    printf("%zu meshes, %zu points compared, %zu arrays differ, %zu results differ; "
           "%zu points against the plain evaluation, %zu arrays differ\n",
           meshes, st.compared, st.differ, st.failed, st.ref_compared, st.ref_differ);
    PB_CHECK(meshes >= 50);
    PB_CHECK(st.compared >= min_points);
    PB_CHECK(st.differ == 0);
    PB_CHECK(st.failed == 0);
    PB_CHECK(st.ref_compared == st.compared);
    PB_CHECK(st.ref_differ == 0);
    pb_dice_workspace_destroy(st.cached);
    pb_dice_workspace_destroy(st.plain);
    free(st.a.P);
    free(st.b.P);
    free(st.ref.P);
    free(st.uv);
    free(st.idx);
    free(st.vert_map);
    free(st.face_map);
    pb_arena_free(&st.arena);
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
