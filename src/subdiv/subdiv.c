/* The subdivision surface: split into ptex faces, and exact dicing.
 *
 * Design: the control mesh is one pb_level, built and sharpened once (as
 * OpenSubdiv's Far::TopologyRefinerFactory sharpens boundaries, corners and
 * non-manifold features).  A quad face whose 16-point neighbourhood is regular
 * is a bicubic B-spline patch and is diced directly (most faces).  Any other
 * ptex face is evaluated by adaptive local refinement: its one-ring is
 * extracted, refined, and each quarter that holds sample points is either a
 * regular patch (evaluated exactly), or recursed into; samples that sit
 * exactly on an irregular vertex get the limit masks.  Every sample thus
 * lands on an exact limit patch, at any rate, with no fixed depth.  Around a
 * hub (a vertex of more than PB_MAX_FAN faces, or the face point of an n-gon
 * of more sides) every such ring holds the hub's whole fan, so the faces
 * there share one refined neighbourhood per level instead (subdiv/hub.h):
 * dicing stays linear in the fan's size, and below that size the per-face
 * path, and so every value, is unchanged.  With Chaikin creases (two rings
 * of neighbourhood) the faces beside a hub share it too, and a face beside
 * a big face starts from the surface refined once (subdiv/big_face.h).
 * Elsewhere a workspace keeps the squares it reached in its last irregular
 * faces (subdiv/dice_cache.h), so that a face diced again refines only what
 * it had not reached.  The surface itself, shared between a base mesh and
 * its poses, is built in surface.c. */
#include "paintbake/subdiv.h"

#include "core/checked.h"
#include "core/names.h"
#include "subdiv/dice_cache.h"
#include "subdiv/eval_points.h"
#include "subdiv/hub.h"
#include "subdiv/surface.h"
#include "subdiv/level.h"
#include "subdiv/limit.h"
#include "subdiv/patch.h"
#include "subdiv/refine.h"

#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

struct pb_dice_workspace {
    pb_arena arena;
    uint32_t *vert_map, *face_map;
    size_t vert_cap, face_cap;
    uint32_t *indices;
    double *uv;
    size_t point_cap;
    double *basis; /* per grid column/row: 4 values + 4 derivatives */
    size_t basis_cap;
    pb_hub_cache *hub;    /* created at the first hub */
    pb_dice_cache *faces; /* irregular faces' trees, created at the first */
};

pb_result pb_dice_workspace_create(pb_dice_workspace **out, pb_error *err)
{
    *out = calloc(1, sizeof **out);
    return *out ? PB_OK : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
}

void pb_dice_workspace_destroy(pb_dice_workspace *w)
{
    if (!w)
        return;
    pb_arena_free(&w->arena);
    free(w->vert_map);
    free(w->face_map);
    free(w->indices);
    free(w->uv);
    free(w->basis);
    pb_hub_cache_free(w->hub);
    pb_dice_cache_free(w->faces);
    free(w);
}

static bool ensure_map(uint32_t **map, size_t *cap, size_t need)
{
    if (*cap >= need)
        return true;
    uint32_t *m = pb_realloc_array(*map, need, sizeof(uint32_t));
    if (!m)
        return false;
    memset(m, 0xff, need * sizeof(uint32_t));
    *map = m;
    *cap = need;
    return true;
}

static bool ensure_points(pb_dice_workspace *w, size_t count)
{
    if (w->point_cap >= count)
        return true;
    uint32_t *idx = pb_realloc_array(w->indices, count, sizeof(uint32_t));
    if (!idx)
        return false;
    w->indices = idx;
    double *uv = pb_realloc_array(w->uv, count, 2 * sizeof(double));
    if (!uv)
        return false;
    w->uv = uv;
    w->point_cap = count;
    return true;
}

size_t pb_grid_point_count(uint32_t rate, pb_sample_mode mode)
{
    size_t n = mode == PB_SAMPLE_VERTICES ? (size_t)rate + 1 : rate;
    return n * n;
}

static double grid_coord(uint32_t i, uint32_t rate, pb_sample_mode mode)
{
    return mode == PB_SAMPLE_VERTICES ? (double)i / rate : (i + 0.5) / rate;
}

void pb_grid_point_uv(uint32_t rate, pb_sample_mode mode, size_t index, double *out_u,
                      double *out_v)
{
    size_t row = mode == PB_SAMPLE_VERTICES ? (size_t)rate + 1 : rate;
    *out_u = grid_coord((uint32_t)(index % row), rate, mode);
    *out_v = grid_coord((uint32_t)(index / row), rate, mode);
}

typedef struct eval_context {
    const pb_refine_options *refine;
    pb_dice_workspace *ws;
    pb_hub_cache *hub;
    int rings;      /* neighbourhood depth kept around each local face */
    int base_level; /* subdivision level of depth 0: 1 under an n-gon, else 0 */
    const double *uv;
    const pb_grid *out;
    pb_result result;
} eval_context;

/* The points of idx[0..count) exactly on a corner of the square whose
 * vertex is ready for limit masks, evaluated and moved to the end; returns
 * how many are left in front.  Arguments as for eval_node. */
static size_t eval_corners(eval_context *cx, const pb_level *l, uint32_t face, int rot, double u0,
                           double v0, double h, uint32_t *idx, size_t count, int depth, int hub)
{
    size_t rest = count;
    for (size_t i = 0; i < rest;) {
        uint32_t p = idx[i];
        double u = cx->uv[2 * p], v = cx->uv[2 * p + 1];
        int q = pb_square_corner(u, v, u0, v0, h);
        uint32_t corner = q < 0 ? 0 : (uint32_t)((q + rot) & 3);
        /* At the hub the masks' reading of its fan is shared (limit.h). */
        const pb_hub_limit *at_hub = NULL;
        if (q >= 0 && hub >= 0 && pb_level_face_vert(l, face, corner) == cx->hub->levels[hub].hub &&
            !(at_hub = pb_hub_limit_at(cx->hub, hub, cx->base_level + depth))) {
            cx->result = PB_ERR_NO_MEMORY;
            return rest;
        }
        if (q < 0 || !(at_hub ? pb_hub_limit_ready(at_hub) : pb_limit_ready(l, face, corner))) {
            i++;
            continue;
        }
        double P[3], dl[3], dt[3], N[3], du[3], dv[3];
        if (at_hub)
            pb_hub_limit_eval(at_hub, l, face, corner, P, dl, dt, N);
        else
            pb_limit_eval(l, face, corner, cx->base_level + depth, P, dl, dt, N);
        pb_corner_derivatives(q, h, dl, dt, du, dv);
        pb_grid_store(cx->out, p, P, du, dv, N);
        pb_swap_idx(&idx[i], &idx[--rest]);
    }
    return rest;
}

/* Evaluates the points idx[0..count) that lie in the square [u0,u0+h]x[v0,v0+h]
 * of the ptex face, which is face `face` of local mesh `l`, its local corner
 * `rot` being the square's (0,0) corner.  `l` is level `hub` of cx->hub when
 * hub >= 0 (the face is on the hub), else the face's own ring. */
static void eval_node(eval_context *cx, const pb_level *l, uint32_t face, int rot, double u0,
                      double v0, double h, uint32_t *idx, size_t count, int depth, int hub)
{
    if (count == 0 || cx->result != PB_OK)
        return;
    double g[4][4][3];
    if (pb_patch_gather(l, face, rot, g)) {
        pb_patch_points(g, cx->uv, idx, count, u0, v0, h, cx->out);
        return;
    }
    size_t rest = eval_corners(cx, l, face, rot, u0, v0, h, idx, count, depth, hub);
    if (cx->result != PB_OK || rest == 0)
        return;
    if (depth >= PB_DICE_MAX_DEPTH) {
        cx->result = PB_ERR_INTERNAL;
        return;
    }
    pb_arena *arena = &cx->ws->arena;
    pb_arena_mark mark = pb_arena_get_mark(arena);
    pb_level child;
    uint32_t *vmap, *fmap;
    const pb_hub_level *shared = hub >= 0 ? pb_hub_refined(cx->hub, hub, cx->refine) : NULL;
    if (shared) {
        child = shared->child;
        vmap = shared->vmap;
        fmap = shared->fmap;
    } else if (hub >= 0 || !pb_level_refine_for_rings(l, cx->refine, arena, &child, &vmap, &fmap)) {
        cx->result = PB_ERR_NO_MEMORY;
        return;
    }
    double half = 0.5 * h;
    pb_quadrant quads[4];
    pb_split_quadrants(cx->uv, idx, rest, u0, v0, half, quads);
    for (int q = 0; q < 4 && cx->result == PB_OK; q++) {
        if (quads[q].count == 0)
            continue;
        uint32_t corner = (uint32_t)((q + rot) & 3);
        uint32_t child_face = l->face_offsets[face] + corner;
        if (shared && l->face_verts[child_face] == shared->hub) {
            /* The quadrant at the hub goes on in the hub's next level. */
            const pb_hub_level *next = pb_hub_next(cx->hub, hub, cx->rings, cx->refine);
            if (!next) {
                cx->result = PB_ERR_NO_MEMORY;
                break;
            }
            eval_node(cx, &next->mesh, shared->next_face[child_face], (4 - q) & 3, quads[q].u,
                      quads[q].v, half, quads[q].idx, quads[q].count, depth + 1, hub + 1);
            continue;
        }
        if (shared && cx->rings > 1) {
            /* Two rings of a quadrant beside the hub hold its fan: the next
             * level holds them once for all (hub.h, `near`). */
            const pb_hub_level *next = pb_hub_next(cx->hub, hub, cx->rings, cx->refine);
            if (!next) {
                cx->result = PB_ERR_NO_MEMORY;
                break;
            }
            uint32_t near_face = shared->next_face[child_face];
            if (near_face != PB_INVALID_INDEX && next->near[near_face]) {
                eval_node(cx, &next->mesh, near_face, (4 - q) & 3, quads[q].u, quads[q].v, half,
                          quads[q].idx, quads[q].count, depth + 1, hub + 1);
                continue;
            }
        }
        pb_arena_mark inner = pb_arena_get_mark(arena);
        pb_level ring;
        uint32_t ring_face;
        if (!pb_level_extract_ring(&child, child_face, cx->rings, arena, vmap, fmap, &ring,
                                   &ring_face)) {
            cx->result = PB_ERR_NO_MEMORY;
            break;
        }
        eval_node(cx, &ring, ring_face, (4 - q) & 3, quads[q].u, quads[q].v, half, quads[q].idx,
                  quads[q].count, depth + 1, -1);
        pb_arena_release(arena, inner);
    }
    pb_arena_release(arena, mark);
}

static bool is_hub_vertex(const pb_level *l, uint32_t v)
{
    return l->vert_face_offsets[v + 1] - l->vert_face_offsets[v] > PB_MAX_FAN;
}

/* The hub a face is on (hub.h), as a pb_hub_cache key, or PB_INVALID_INDEX.
 * With two rings, also a vertex hub at a corner of a face around one of the
 * face's corners: the face's two rings would hold that hub's fan (hub.h,
 * `near`).  Big faces met on the way are not read, which would cost their
 * size per face beside them. */
static uint32_t find_hub(const pb_level *l, uint32_t face, int rings)
{
    if (pb_level_face_size(l, face) > PB_MAX_FAN)
        return face | PB_HUB_FACE;
    for (uint32_t i = l->face_offsets[face]; i < l->face_offsets[face + 1]; i++)
        if (is_hub_vertex(l, l->face_verts[i]))
            return l->face_verts[i];
    for (uint32_t i = l->face_offsets[face]; rings > 1 && i < l->face_offsets[face + 1]; i++) {
        uint32_t v = l->face_verts[i];
        for (uint32_t j = l->vert_face_offsets[v]; j < l->vert_face_offsets[v + 1]; j++) {
            uint32_t g = l->vert_faces[j];
            if (pb_level_face_size(l, g) > PB_MAX_FAN)
                continue;
            for (uint32_t k = l->face_offsets[g]; k < l->face_offsets[g + 1]; k++)
                if (is_hub_vertex(l, l->face_verts[k]))
                    return l->face_verts[k];
        }
    }
    return PB_INVALID_INDEX;
}

/* Points idx[0..count) of sub-quad `quad` of face `face` of the hub's level
 * 0, a face with a hub corner that is not a quad. */
static void eval_hub_subquad(eval_context *cx, uint32_t face, uint32_t quad, uint32_t *idx,
                             size_t count)
{
    const pb_hub_level *h = pb_hub_refined(cx->hub, 0, cx->refine);
    if (!h) {
        cx->result = PB_ERR_NO_MEMORY;
        return;
    }
    uint32_t child_face = h->mesh.face_offsets[face] + quad;
    bool at_hub = h->mesh.face_verts[child_face] == h->hub;
    const pb_hub_level *next = NULL;
    if (at_hub || cx->rings > 1) {
        if (!(next = pb_hub_next(cx->hub, 0, cx->rings, cx->refine))) {
            cx->result = PB_ERR_NO_MEMORY;
            return;
        }
    }
    uint32_t next_face = h->next_face[child_face];
    if (at_hub ||
        (next && cx->rings > 1 && next_face != PB_INVALID_INDEX && next->near[next_face])) {
        /* at the hub, or beside it with two rings (hub.h, `near`) */
        eval_node(cx, &next->mesh, next_face, 0, 0.0, 0.0, 1.0, idx, count, 0, 1);
        return;
    }
    pb_level sub;
    uint32_t sub_face = 0;
    if (!pb_level_extract_ring(&h->child, child_face, cx->rings, &cx->ws->arena, h->vmap, h->fmap,
                               &sub, &sub_face)) {
        cx->result = PB_ERR_NO_MEMORY;
        return;
    }
    eval_node(cx, &sub, sub_face, 0, 0.0, 0.0, 1.0, idx, count, 0, -1);
}

/* Points idx[0..count) of sub-quad `quad` of face `face`, beside a big face,
 * from the surface's level 1 (big_face.h): the sub-quad of an n-gon, or
 * each quadrant of a quad, as eval_node's first step would refine it. */
static void eval_from_level1(eval_context *cx, const pb_subdiv *s, uint32_t face, uint32_t quad,
                             uint32_t *idx, size_t count)
{
    pb_dice_workspace *w = cx->ws;
    const pb_level *l1 = &s->level1;
    uint32_t first = s->level.face_offsets[face];
    bool is_quad = pb_level_face_size(&s->level, face) == 4;
    pb_quadrant quads[4] = {{idx, count, 0.0, 0.0}};
    if (is_quad)
        pb_split_quadrants(cx->uv, idx, count, 0.0, 0.0, 0.5, quads);
    for (int q = 0; q < (is_quad ? 4 : 1) && cx->result == PB_OK; q++) {
        if (quads[q].count == 0)
            continue;
        pb_arena_mark mark = pb_arena_get_mark(&w->arena);
        pb_level ring;
        uint32_t ring_face;
        if (!pb_level_extract_ring(l1, first + (is_quad ? (uint32_t)q : quad), cx->rings, &w->arena,
                                   w->vert_map, w->face_map, &ring, &ring_face)) {
            cx->result = PB_ERR_NO_MEMORY;
            break;
        }
        if (is_quad)
            eval_node(cx, &ring, ring_face, (4 - q) & 3, quads[q].u, quads[q].v, 0.5, quads[q].idx,
                      quads[q].count, 1, -1);
        else
            eval_node(cx, &ring, ring_face, 0, 0.0, 0.0, 1.0, idx, count, 0, -1);
        pb_arena_release(&w->arena, mark);
    }
}

/* Adaptive evaluation of points idx[0..count) of one ptex face: at a hub
 * from the hub's shared levels, beside a big face from level 1, else
 * through the workspace's trees of irregular faces (dice_cache.h), or,
 * for a face too big for them, by refining its rings for this call. */
static pb_result eval_adaptive(const pb_subdiv *s, uint32_t face, uint32_t quad,
                               pb_dice_workspace *w, const double *uv, uint32_t *idx, size_t count,
                               const pb_grid *out, pb_error *err)
{
    const pb_level *l = &s->level;
    /* level 1, when there is one, is the larger */
    const pb_level *largest = s->topo->face_near_big ? &s->level1 : l;
    if (!ensure_map(&w->vert_map, &w->vert_cap, largest->vert_count) ||
        !ensure_map(&w->face_map, &w->face_cap, largest->face_count))
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    pb_arena_release(&w->arena, (pb_arena_mark){NULL, 0});
    eval_context cx = {.refine = &s->topo->refine,
                       .ws = w,
                       .rings = s->topo->refine.chaikin ? 2 : 1,
                       .base_level = pb_level_face_size(l, face) == 4 ? 0 : 1,
                       .uv = uv,
                       .out = out,
                       .result = PB_OK};
    uint32_t hub = find_hub(l, face, cx.rings);
    pb_level ring;
    uint32_t ring_face;
    if (hub != PB_INVALID_INDEX) {
        if (!w->hub && !(w->hub = calloc(1, sizeof *w->hub)))
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
        cx.hub = w->hub;
        if (!pb_hub_begin(w->hub, s->id, l, hub, cx.rings, cx.refine, w->vert_map, w->face_map))
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
        uint32_t first = pb_hub_level0_face(w->hub, face, quad);
        if ((hub & PB_HUB_FACE) || pb_level_face_size(l, face) == 4)
            eval_node(&cx, &w->hub->levels[0].mesh, first, 0, 0.0, 0.0, 1.0, idx, count, 0, 0);
        else
            eval_hub_subquad(&cx, first, quad, idx, count);
    } else if (s->topo->face_near_big && s->topo->face_near_big[face]) {
        eval_from_level1(&cx, s, face, quad, idx, count);
    } else {
        pb_dice_face f = {.surface = s,
                          .face = face,
                          .quad = quad,
                          .rings = cx.rings,
                          .base_level = cx.base_level,
                          .refine = cx.refine,
                          .scratch = &w->arena,
                          .vert_map = w->vert_map,
                          .face_map = w->face_map};
        bool cached = false;
        cx.result = pb_dice_cache_eval(&w->faces, &f, uv, idx, count, out, &cached);
        if (!cached && !pb_dice_root_ring(&f, &ring, &ring_face))
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
        if (!cached)
            eval_node(&cx, &ring, ring_face, 0, 0.0, 0.0, 1.0, idx, count, 0, -1);
    }
    if (cx.result != PB_OK)
        return pb_error_set(err, cx.result, NULL, 0, "evaluation of face %u failed (%s)", face,
                            pb_result_string(cx.result));
    return PB_OK;
}

static pb_result check_ptex(const pb_subdiv *s, uint32_t ptex, uint32_t *face, uint32_t *quad,
                            pb_error *err)
{
    pb_result r = pb_subdiv_ptex_quad(s, ptex, face, quad, err);
    if (r != PB_OK)
        return r;
    if (!s->topo->face_surface[*face])
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "ptex face %u (control face %u) has no surface", ptex, *face);
    return PB_OK;
}

pb_result pb_subdiv_eval(const pb_subdiv *s, uint32_t ptex, size_t count, const double *uv,
                         pb_dice_workspace *w, const pb_grid *out, pb_error *err)
{
    if (!s || !w || !out || (count && !uv))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "pb_subdiv_eval: NULL argument");
    uint32_t face = 0, quad = 0; /* as above */
    pb_result r = check_ptex(s, ptex, &face, &quad, err);
    if (r != PB_OK)
        return r;
    for (size_t i = 0; i < 2 * count; i++)
        if (!(uv[i] >= 0.0 && uv[i] <= 1.0))
            return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                                "point %zu: (u,v) outside [0,1]", i / 2);
    if (!ensure_points(w, count))
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    for (size_t i = 0; i < count; i++)
        w->indices[i] = (uint32_t)i;
    return eval_adaptive(s, face, quad, w, uv, w->indices, count, out, err);
}

/* A regular face over a whole grid: the B-spline's rows are combined once
 * per grid row, leaving 36 multiply-adds per point. */
static void dice_regular(double g[4][4][3], uint32_t rate, pb_sample_mode mode, double *basis,
                         const pb_grid *out)
{
    uint32_t n = mode == PB_SAMPLE_VERTICES ? rate + 1 : rate;
    for (uint32_t i = 0; i < n; i++)
        pb_bspline_basis(grid_coord(i, rate, mode), basis + 8 * i, basis + 8 * i + 4);
    for (uint32_t j = 0; j < n; j++) {
        const double *bv = basis + 8 * j, *dv = bv + 4;
        double q[4][3], dq[4][3];
        for (int i = 0; i < 4; i++)
            for (int c = 0; c < 3; c++) {
                q[i][c] = bv[0] * g[0][i][c] + bv[1] * g[1][i][c] + bv[2] * g[2][i][c] +
                          bv[3] * g[3][i][c];
                dq[i][c] = dv[0] * g[0][i][c] + dv[1] * g[1][i][c] + dv[2] * g[2][i][c] +
                           dv[3] * g[3][i][c];
            }
        for (uint32_t i = 0; i < n; i++) {
            const double *bu = basis + 8 * i, *du = bu + 4;
            double P[3], Pu[3], Pv[3];
            for (int c = 0; c < 3; c++) {
                P[c] = bu[0] * q[0][c] + bu[1] * q[1][c] + bu[2] * q[2][c] + bu[3] * q[3][c];
                Pu[c] = du[0] * q[0][c] + du[1] * q[1][c] + du[2] * q[2][c] + du[3] * q[3][c];
                Pv[c] = bu[0] * dq[0][c] + bu[1] * dq[1][c] + bu[2] * dq[2][c] + bu[3] * dq[3][c];
            }
            pb_grid_store(out, (size_t)j * n + i, P, Pu, Pv, NULL);
        }
    }
}

pb_result pb_subdiv_dice(const pb_subdiv *s, uint32_t ptex, uint32_t rate, pb_sample_mode mode,
                         pb_dice_workspace *w, const pb_grid *out, pb_error *err)
{
    if (!s || !w || !out)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "pb_subdiv_dice: NULL argument");
    if (rate < 1 || rate > PB_MAX_DICE_RATE)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "dicing rate %u not in 1..%u",
                            rate, PB_MAX_DICE_RATE);
    if (mode != PB_SAMPLE_CENTERS && mode != PB_SAMPLE_VERTICES)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "unknown sample mode %d",
                            (int)mode);
    uint32_t face = 0, quad = 0; /* as above */
    pb_result r = check_ptex(s, ptex, &face, &quad, err);
    if (r != PB_OK)
        return r;
    size_t count = pb_grid_point_count(rate, mode);
    if (s->topo->face_regular[face]) {
        size_t need = 8 * ((size_t)rate + 1);
        if (w->basis_cap < need) {
            double *b = pb_realloc_array(w->basis, need, sizeof(double));
            if (!b)
                return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
            w->basis = b;
            w->basis_cap = need;
        }
        double g[4][4][3];
        pb_patch_gather(&s->level, face, 0, g);
        dice_regular(g, rate, mode, w->basis, out);
        return PB_OK;
    }
    if (!ensure_points(w, count))
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    for (size_t i = 0; i < count; i++) {
        pb_grid_point_uv(rate, mode, i, &w->uv[2 * i], &w->uv[2 * i + 1]);
        w->indices[i] = (uint32_t)i;
    }
    return eval_adaptive(s, face, quad, w, w->uv, w->indices, count, out, err);
}
