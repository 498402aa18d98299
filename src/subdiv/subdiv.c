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
 * The recursion itself, over a tree of the squares it reaches, is
 * subdiv/dice_cache.c's: a workspace keeps the trees of its last irregular
 * faces, so that a face diced again refines only what it had not reached;
 * the faces at a hub or beside a big face, which start from shared meshes,
 * go through a transient tree with the same code.  The surface itself,
 * shared between a base mesh and its poses, is built in surface.c. */
#include "paintbake/subdiv.h"

#include "core/checked.h"
#include "core/names.h"
#include "subdiv/dice_cache.h"
#include "subdiv/eval_points.h"
#include "subdiv/hub.h"
#include "subdiv/surface.h"
#include "subdiv/level.h"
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
static pb_result eval_hub_subquad(pb_dice_workspace *w, const pb_dice_face *f, uint32_t face,
                                  const double *uv, uint32_t *idx, size_t count, const pb_grid *out)
{
    const pb_hub_level *h = pb_hub_refined(f->hub, 0, f->refine);
    if (!h)
        return PB_ERR_NO_MEMORY;
    uint32_t child_face = h->mesh.face_offsets[face] + f->quad;
    bool at_hub = h->mesh.face_verts[child_face] == h->hub;
    const pb_hub_level *next = NULL;
    if ((at_hub || f->rings > 1) && !(next = pb_hub_next(f->hub, 0, f->rings, f->refine)))
        return PB_ERR_NO_MEMORY;
    uint32_t next_face = h->next_face[child_face];
    pb_dice_root root = {.h = 1.0, .hub = 1};
    pb_level sub;
    if (at_hub ||
        (next && f->rings > 1 && next_face != PB_INVALID_INDEX && next->near[next_face])) {
        /* at the hub, or beside it with two rings (hub.h, `near`) */
        root.mesh = &next->mesh;
        root.face = next_face;
    } else if (pb_level_extract_ring(&h->child, child_face, f->rings, f->scratch, h->vmap, h->fmap,
                                     &sub, &root.face)) {
        root.mesh = &sub;
        root.hub = -1;
    } else {
        return PB_ERR_NO_MEMORY;
    }
    return pb_dice_eval_at(&w->faces, f, &root, uv, idx, count, out);
}

/* Points idx[0..count) of ptex face f, beside a big face, from the
 * surface's level 1 (big_face.h): the sub-quad of an n-gon, or each
 * quadrant of a quad, as the evaluation's first step would refine it. */
static pb_result eval_from_level1(pb_dice_workspace *w, const pb_dice_face *f, const double *uv,
                                  uint32_t *idx, size_t count, const pb_grid *out)
{
    const pb_subdiv *s = f->surface;
    uint32_t first = s->level.face_offsets[f->face];
    bool is_quad = pb_level_face_size(&s->level, f->face) == 4;
    pb_quadrant quads[4] = {{idx, count, 0.0, 0.0}};
    if (is_quad)
        pb_split_quadrants(uv, idx, count, 0.0, 0.0, 0.5, quads);
    pb_result r = PB_OK;
    for (int q = 0; q < (is_quad ? 4 : 1) && r == PB_OK; q++) {
        if (quads[q].count == 0)
            continue;
        pb_arena_mark mark = pb_arena_get_mark(&w->arena);
        pb_level ring;
        pb_dice_root root = {.mesh = &ring, .h = 1.0, .hub = -1};
        if (is_quad)
            root = (pb_dice_root){.mesh = &ring,
                                  .rot = (4 - q) & 3,
                                  .u0 = quads[q].u,
                                  .v0 = quads[q].v,
                                  .h = 0.5,
                                  .depth = 1,
                                  .hub = -1};
        r = pb_level_extract_ring(&s->level1, first + (is_quad ? (uint32_t)q : f->quad), f->rings,
                                  &w->arena, w->vert_map, w->face_map, &ring, &root.face)
                ? pb_dice_eval_at(&w->faces, f, &root, uv, quads[q].idx, quads[q].count, out)
                : PB_ERR_NO_MEMORY;
        pb_arena_release(&w->arena, mark);
    }
    return r;
}

/* Adaptive evaluation of points idx[0..count) of one ptex face
 * (dice_cache.h): at a hub from the hub's shared levels, beside a big face
 * from level 1, else from the face's rings, through the workspace's trees
 * of irregular faces. */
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
    pb_dice_face f = {.surface = s,
                      .face = face,
                      .quad = quad,
                      .rings = s->topo->refine.chaikin ? 2 : 1,
                      .base_level = pb_level_face_size(l, face) == 4 ? 0 : 1,
                      .refine = &s->topo->refine,
                      .scratch = &w->arena,
                      .vert_map = w->vert_map,
                      .face_map = w->face_map};
    uint32_t hub = find_hub(l, face, f.rings);
    pb_result r;
    if (hub != PB_INVALID_INDEX) {
        if (!w->hub && !(w->hub = calloc(1, sizeof *w->hub)))
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
        f.hub = w->hub;
        if (!pb_hub_begin(w->hub, s->id, l, hub, f.rings, f.refine, w->vert_map, w->face_map))
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
        uint32_t first = pb_hub_level0_face(w->hub, face, quad);
        if ((hub & PB_HUB_FACE) || pb_level_face_size(l, face) == 4)
            r = pb_dice_eval_at(
                &w->faces, &f,
                &(pb_dice_root){.mesh = &w->hub->levels[0].mesh, .face = first, .h = 1.0, .hub = 0},
                uv, idx, count, out);
        else
            r = eval_hub_subquad(w, &f, first, uv, idx, count, out);
    } else if (s->topo->face_near_big && s->topo->face_near_big[face]) {
        r = eval_from_level1(w, &f, uv, idx, count, out);
    } else {
        r = pb_dice_cache_eval(&w->faces, &f, uv, idx, count, out);
    }
    if (r != PB_OK)
        return pb_error_set(err, r, NULL, 0, "evaluation of face %u failed (%s)", face,
                            pb_result_string(r));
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
