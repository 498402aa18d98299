/* The adaptive evaluation of irregular ptex faces; see dice_cache.h.
 *
 * Design: one recursion, eval_square, walks a tree of squares, the four
 * quadrants of a split square side by side.  A square is built from its
 * local mesh (the parent's mesh refined, the quadrant's rings extracted, or
 * at a hub the hub's shared levels, hub.h) and keeps what is computed from
 * it: the gathered patch, or at an irregular square the limit data of its
 * corners, taken at the first point that lands on one.  The tree is either
 * a face's kept tree or a transient one: kept and transient evaluation are
 * the same code, so they cannot drift apart, and a transient walk differs
 * from a kept one only in not charging the budget, not keeping a mesh, and
 * handing its squares' slots back as each subtree is done.  That is simpler
 * than a second, tree-less recursion kept in step: the squares cost a
 * memcpy of a patch each, against a refinement per square.
 *
 * A kept tree builds only the quadrants that points reach; an irregular
 * square left with a quadrant not built keeps a copy of its mesh, which a
 * later call refines to build it, and one whose four quadrants are built
 * takes its four corners' limit data and drops the mesh (most squares of a
 * grid's path: copies only at the path's ends).  A point takes the path the
 * partition gives it (the same comparisons on the same corner coordinates)
 * and is evaluated there with the same calls, so each output is the same
 * bits whichever tree it goes through; the order in which points are
 * evaluated does not matter, as each point's value depends on its (u,v)
 * only. */
#include "subdiv/dice_cache.h"

#include "core/checked.h"
#include "subdiv/eval_points.h"
#include "subdiv/hub.h"
#include "subdiv/limit.h"
#include "subdiv/patch.h"
#include "subdiv/surface.h"

#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

static atomic_size_t cache_budget = PB_DICE_CACHE_BYTES;

void pb_dice_set_face_cache_bytes(size_t bytes)
{
    atomic_store(&cache_budget, bytes);
}

typedef struct square {
    double u0, v0, h;
    double (*patch)[4][3]; /* a regular square's 16 control points, else NULL */
    double *corners;       /* irregular: 12 per corner (P, d_lead, d_trail, N), once known */
    pb_level mesh;         /* irregular, not complete: its local mesh, once kept */
    uint32_t mesh_face;
    bool kept;
    uint32_t children; /* quadrant 0 of the split square, 0 until split */
    uint8_t built;     /* 0 for a quadrant no point has reached yet */
    uint8_t depth, rot;
    int8_t hub;                    /* the level of f->hub whose mesh is the square's, else -1 */
    uint8_t checked, ready, known; /* per corner: readiness checked, ready, limit data known */
} square;

typedef struct face_tree {
    uint64_t surface; /* pb_subdiv id, 0 for an empty slot */
    uint32_t face, quad;
    uint64_t last_use;
    size_t bytes;
    pb_arena arena;
    square *squares;
    uint32_t count, cap;
} face_tree;

struct pb_dice_cache {
    face_tree trees[PB_DICE_CACHE_FACES];
    face_tree transient; /* only its squares' array, reused from call to call */
    uint64_t clock;
    size_t bytes;
};

typedef struct walk {
    pb_dice_cache *cache;
    face_tree *tree;
    bool keep; /* a kept tree: charged to the budget, its squares finished */
    const pb_dice_face *f;
    const double *uv;
    const pb_grid *out;
    size_t budget;
    bool too_big;
} walk;

/* The local mesh the evaluation of sub-quad `quad` of control face `face`
 * starts from, in f->scratch: the face's rings for a quad, else the rings of
 * the sub-quad after one refinement step.  False when out of memory. */
static bool root_ring(const pb_dice_face *f, pb_level *ring, uint32_t *ring_face)
{
    const pb_level *l = &f->surface->level;
    pb_level whole;
    uint32_t whole_face;
    if (pb_level_face_size(l, f->face) == 4)
        return pb_level_extract_ring(l, f->face, f->rings, f->scratch, f->vert_map, f->face_map,
                                     ring, ring_face);
    /* An n-gon: one step first; sub-quad `quad` is child `quad` of the face. */
    if (!pb_level_extract_ring(l, f->face, f->rings, f->scratch, f->vert_map, f->face_map, &whole,
                               &whole_face))
        return false;
    pb_level child;
    uint32_t *vmap, *fmap;
    if (!pb_level_refine_for_rings(&whole, f->refine, f->scratch, &child, &vmap, &fmap))
        return false;
    return pb_level_extract_ring(&child, whole.face_offsets[whole_face] + f->quad, f->rings,
                                 f->scratch, vmap, fmap, ring, ring_face);
}

static void tree_clear(pb_dice_cache *c, face_tree *t)
{
    c->bytes -= t->bytes;
    pb_arena_free(&t->arena);
    free(t->squares);
    memset(t, 0, sizeof *t);
}

/* Makes room for `bytes` more in tree w->tree, the least recently used
 * other trees out first; false (w->too_big) when the tree alone would
 * exceed the budget.  A transient tree is not charged. */
static bool charge(walk *w, size_t bytes)
{
    pb_dice_cache *c = w->cache;
    if (!w->keep)
        return true;
    while (c->bytes + bytes > w->budget) {
        face_tree *oldest = NULL;
        for (int i = 0; i < PB_DICE_CACHE_FACES; i++) {
            face_tree *t = &c->trees[i];
            if (t != w->tree && t->surface && (!oldest || t->last_use < oldest->last_use))
                oldest = t;
        }
        if (!oldest) {
            w->too_big = true;
            return false;
        }
        tree_clear(c, oldest);
    }
    c->bytes += bytes;
    w->tree->bytes += bytes;
    return true;
}

/* A kept tree's memory from its arena; a transient square's from scratch,
 * released once the square's points are evaluated. */
static void *tree_alloc(walk *w, size_t bytes)
{
    if (!w->keep)
        return pb_arena_alloc(w->f->scratch, bytes);
    return charge(w, bytes) ? pb_arena_alloc(&w->tree->arena, bytes) : NULL;
}

/* Square `at` of the tree, built from face `face` of local mesh `l` (level
 * `hub` of f->hub, or -1), its corner `rot` being the square's (0,0). */
static bool square_build(walk *w, uint32_t at, const pb_level *l, uint32_t face, int rot, double u0,
                         double v0, double h, int depth, int hub)
{
    square *s = &w->tree->squares[at];
    *s = (square){.u0 = u0,
                  .v0 = v0,
                  .h = h,
                  .built = 1,
                  .depth = (uint8_t)depth,
                  .rot = (uint8_t)rot,
                  .hub = (int8_t)hub};
    double g[4][4][3];
    if (pb_patch_gather(l, face, rot, g)) {
        if (!(s->patch = tree_alloc(w, sizeof g)))
            return false;
        memcpy(s->patch, g, sizeof g);
        return true;
    }
    s->mesh_face = face;
    return (s->corners = tree_alloc(w, 48 * sizeof(double))) != NULL;
}

/* Room for square `at`'s four quadrants, none built yet. */
static bool square_split(walk *w, uint32_t at)
{
    face_tree *t = w->tree;
    if (t->cap - t->count < 4) {
        size_t cap = 2 * (size_t)t->cap + 4;
        if (cap > UINT32_MAX || !charge(w, (cap - t->cap) * sizeof(square)))
            return false;
        square *grown = pb_realloc_array(t->squares, cap, sizeof(square));
        if (!grown)
            return false;
        t->squares = grown;
        t->cap = (uint32_t)cap;
    }
    memset(t->squares + t->count, 0, 4 * sizeof(square));
    t->squares[at].children = t->count;
    t->count += 4;
    return true;
}

/* *data: the limit data of corner q of irregular square s, or NULL if the
 * corner is not ready for limit masks.  At the hub the masks' reading of
 * its fan is shared (limit.h). */
static pb_result corner_data(const walk *w, square *s, const pb_level *mesh, int q,
                             const double **data)
{
    uint8_t bit = (uint8_t)(1u << q);
    uint32_t corner = (uint32_t)((q + s->rot) & 3);
    *data = NULL;
    if ((s->checked & bit) && !(s->ready & bit))
        return PB_OK;
    double *d = s->corners + 12 * q;
    if (!(s->known & bit)) {
        if (!mesh) /* a complete square has taken all its corners' data */
            return PB_ERR_INTERNAL;
        pb_hub_cache *hub = w->f->hub;
        int level = w->f->base_level + s->depth;
        const pb_hub_limit *at_hub = NULL;
        if (s->hub >= 0 &&
            pb_level_face_vert(mesh, s->mesh_face, corner) == hub->levels[s->hub].hub &&
            !(at_hub = pb_hub_limit_at(hub, s->hub, level)))
            return PB_ERR_NO_MEMORY;
        if (!(s->checked & bit)) {
            s->checked |= bit;
            if (at_hub ? pb_hub_limit_ready(at_hub) : pb_limit_ready(mesh, s->mesh_face, corner))
                s->ready |= bit;
            if (!(s->ready & bit))
                return PB_OK;
        }
        if (at_hub)
            pb_hub_limit_eval(at_hub, mesh, s->mesh_face, corner, d, d + 3, d + 6, d + 9);
        else
            pb_limit_eval(mesh, s->mesh_face, corner, level, d, d + 3, d + 6, d + 9);
        s->known |= bit;
    }
    *data = d;
    return PB_OK;
}

/* Once a kept square's points have been evaluated: an irregular square that
 * can still meet new work (a quadrant not built) keeps a copy of its mesh;
 * any other has the limit data of all its corners taken now, and needs
 * its mesh no more. */
static pb_result square_finish(walk *w, uint32_t at, const pb_level *mesh)
{
    square *s = &w->tree->squares[at];
    if (s->patch || s->kept)
        return PB_OK;
    bool complete = s->children != 0;
    for (uint32_t q = 0; complete && q < 4; q++)
        complete = w->tree->squares[s->children + q].built;
    if (complete) {
        const double *d;
        pb_result r = PB_OK;
        for (int q = 0; q < 4 && r == PB_OK; q++)
            r = corner_data(w, s, mesh, q, &d);
        return r;
    }
    if (!charge(w, pb_level_copy_bytes(mesh, false)))
        return PB_ERR_NO_MEMORY;
    s = &w->tree->squares[at];
    return (s->kept = pb_level_copy(mesh, false, &w->tree->arena, &s->mesh)) ? PB_OK
                                                                             : PB_ERR_NO_MEMORY;
}

/* The points of idx[0..count) on a ready corner of irregular square s,
 * evaluated and moved to the end; *rest: how many are left in front. */
static pb_result eval_corners(walk *w, square *s, const pb_level *mesh, uint32_t *idx, size_t count,
                              size_t *rest)
{
    *rest = count;
    for (size_t i = 0; i < *rest;) {
        uint32_t p = idx[i];
        int q = pb_square_corner(w->uv[2 * p], w->uv[2 * p + 1], s->u0, s->v0, s->h);
        const double *d = NULL;
        pb_result r = q < 0 ? PB_OK : corner_data(w, s, mesh, q, &d);
        if (r != PB_OK)
            return r;
        if (!d) {
            i++;
            continue;
        }
        double du[3], dv[3];
        pb_corner_derivatives(q, s->h, d + 3, d + 6, du, dv);
        pb_grid_store(w->out, p, d, du, dv, d + 9);
        pb_swap_idx(&idx[i], &idx[--*rest]);
    }
    return PB_OK;
}

/* What quadrant q of square sq (of mesh `mesh`) is built from: at a hub
 * square, the quadrant at the hub, or beside it with two rings, is a face of
 * the hub's next level (hub.h, `near`); any other quadrant's rings are
 * extracted from the square's refined mesh: the hub level's shared
 * refinement, or `child` with its maps. */
static pb_result quadrant_mesh(walk *w, const square *sq, const pb_level *mesh, int q,
                               const pb_level *child, uint32_t *vmap, uint32_t *fmap,
                               pb_level *ring, const pb_level **out_mesh, uint32_t *out_face,
                               int *out_hub)
{
    const pb_dice_face *f = w->f;
    uint32_t child_face = mesh->face_offsets[sq->mesh_face] + (uint32_t)((q + sq->rot) & 3);
    *out_hub = -1;
    *out_mesh = ring;
    if (sq->hub >= 0) {
        const pb_hub_level *shared = pb_hub_refined(f->hub, sq->hub, f->refine);
        if (!shared)
            return PB_ERR_NO_MEMORY;
        bool at_hub = mesh->face_verts[child_face] == shared->hub;
        if (at_hub || f->rings > 1) {
            const pb_hub_level *next = pb_hub_next(f->hub, sq->hub, f->rings, f->refine);
            if (!next)
                return PB_ERR_NO_MEMORY;
            uint32_t next_face = shared->next_face[child_face];
            if (at_hub || (next_face != PB_INVALID_INDEX && next->near[next_face])) {
                *out_mesh = &next->mesh;
                *out_face = next_face;
                *out_hub = sq->hub + 1;
                return PB_OK;
            }
        }
        return pb_level_extract_ring(&shared->child, child_face, f->rings, f->scratch, shared->vmap,
                                     shared->fmap, ring, out_face)
                   ? PB_OK
                   : PB_ERR_NO_MEMORY;
    }
    return pb_level_extract_ring(child, child_face, f->rings, f->scratch, vmap, fmap, ring,
                                 out_face)
               ? PB_OK
               : PB_ERR_NO_MEMORY;
}

/* Evaluates points idx[0..count) in square `at`, building the quadrants
 * they reach on the way: the square's mesh is refined once for those, and
 * the rings of only those are extracted.  `mesh` is the square's mesh (NULL
 * for a complete square): its kept copy, or, for a square built in this
 * call, its rings in scratch or its hub level. */
static pb_result eval_square(walk *w, uint32_t at, const pb_level *mesh, uint32_t *idx,
                             size_t count)
{
    square *s = &w->tree->squares[at];
    pb_level kept; /* a copy of the struct: a split below may move the squares */
    if (s->kept) {
        kept = s->mesh;
        mesh = &kept;
    }
    if (count == 0)
        return PB_OK;
    if (s->patch) {
        pb_patch_points(s->patch, w->uv, idx, count, s->u0, s->v0, s->h, w->out);
        return PB_OK;
    }
    size_t rest;
    pb_result r = eval_corners(w, s, mesh, idx, count, &rest);
    if (r != PB_OK || rest == 0)
        return r;
    if (s->depth >= PB_DICE_MAX_DEPTH)
        return PB_ERR_INTERNAL;
    if (!s->children && !square_split(w, at))
        return PB_ERR_NO_MEMORY;
    /* s's fields, as a later split may move the squares */
    const square sq = w->tree->squares[at];
    const pb_dice_face *f = w->f;
    double half = 0.5 * sq.h;
    pb_quadrant quads[4];
    pb_split_quadrants(w->uv, idx, rest, sq.u0, sq.v0, half, quads);
    pb_arena_mark mark = pb_arena_get_mark(f->scratch);
    pb_level child;
    uint32_t *vmap = NULL, *fmap = NULL;
    for (int q = 0; q < 4 && r == PB_OK; q++) {
        uint32_t at_q = sq.children + (uint32_t)q;
        if (!quads[q].count || w->tree->squares[at_q].built) {
            r = eval_square(w, at_q, NULL, quads[q].idx, quads[q].count);
            continue;
        }
        if (!mesh) { /* only a complete square has none, and it has no such quadrant */
            r = PB_ERR_INTERNAL;
            break;
        }
        /* refined once for all its quadrants, outside their marks */
        if (sq.hub < 0 && !vmap &&
            !pb_level_refine_for_rings(mesh, f->refine, f->scratch, &child, &vmap, &fmap)) {
            r = PB_ERR_NO_MEMORY;
            break;
        }
        pb_arena_mark inner = pb_arena_get_mark(f->scratch);
        pb_level ring;
        const pb_level *q_mesh;
        uint32_t q_face = 0;
        int q_hub;
        r = quadrant_mesh(w, &sq, mesh, q, &child, vmap, fmap, &ring, &q_mesh, &q_face, &q_hub);
        if (r == PB_OK && !square_build(w, at_q, q_mesh, q_face, (4 - q) & 3, quads[q].u,
                                        quads[q].v, half, sq.depth + 1, q_hub))
            r = PB_ERR_NO_MEMORY;
        if (r == PB_OK)
            r = eval_square(w, at_q, q_mesh, quads[q].idx, quads[q].count);
        else
            w->tree->squares[at_q].built = 0;
        if (r == PB_OK && w->keep)
            r = square_finish(w, at_q, q_mesh);
        pb_arena_release(f->scratch, inner);
    }
    pb_arena_release(f->scratch, mark);
    if (!w->keep) { /* the subtree is done: its slots are free again */
        w->tree->count = sq.children;
        w->tree->squares[at].children = 0;
    }
    return r;
}

/* The tree of the face, found or begun in the least recently used slot. */
static face_tree *tree_for(pb_dice_cache *c, const pb_dice_face *f)
{
    face_tree *slot = NULL;
    for (int i = 0; i < PB_DICE_CACHE_FACES; i++) {
        face_tree *t = &c->trees[i];
        if (t->surface == f->surface->id && t->face == f->face && t->quad == f->quad)
            return t;
        if (!slot || t->last_use < slot->last_use)
            slot = t;
    }
    tree_clear(c, slot);
    slot->surface = f->surface->id;
    slot->face = f->face;
    slot->quad = f->quad;
    return slot;
}

/* The tree's first square, built from `root`, and its points. */
static pb_result tree_root(walk *w, const pb_dice_root *root, uint32_t *idx, size_t count)
{
    face_tree *t = w->tree;
    if (!t->squares) {
        if (!charge(w, 4 * sizeof(square)) || !(t->squares = calloc(4, sizeof(square))))
            return PB_ERR_NO_MEMORY;
        t->cap = 4;
    }
    if (!square_build(w, 0, root->mesh, root->face, root->rot, root->u0, root->v0, root->h,
                      root->depth, root->hub))
        return PB_ERR_NO_MEMORY;
    t->count = 1;
    pb_result r = eval_square(w, 0, root->mesh, idx, count);
    return r == PB_OK && w->keep ? square_finish(w, 0, root->mesh) : r;
}

pb_result pb_dice_eval_at(pb_dice_cache **cache, const pb_dice_face *f, const pb_dice_root *root,
                          const double *uv, uint32_t *idx, size_t count, const pb_grid *out)
{
    if (!*cache && !(*cache = calloc(1, sizeof **cache)))
        return PB_ERR_NO_MEMORY;
    walk w = {.cache = *cache, .tree = &(*cache)->transient, .f = f, .uv = uv, .out = out};
    pb_arena_mark mark = pb_arena_get_mark(f->scratch);
    pb_result r = tree_root(&w, root, idx, count);
    pb_arena_release(f->scratch, mark);
    w.tree->count = 0;
    return r;
}

/* Through a transient tree from the face's root ring. */
static pb_result eval_transient(pb_dice_cache **cache, const pb_dice_face *f, const double *uv,
                                uint32_t *idx, size_t count, const pb_grid *out)
{
    pb_arena_mark mark = pb_arena_get_mark(f->scratch);
    pb_level ring;
    pb_dice_root root = {.mesh = &ring, .h = 1.0, .hub = -1};
    pb_result r = root_ring(f, &ring, &root.face)
                      ? pb_dice_eval_at(cache, f, &root, uv, idx, count, out)
                      : PB_ERR_NO_MEMORY;
    pb_arena_release(f->scratch, mark);
    return r;
}

pb_result pb_dice_cache_eval(pb_dice_cache **cache, const pb_dice_face *f, const double *uv,
                             uint32_t *idx, size_t count, const pb_grid *out)
{
    size_t budget = atomic_load_explicit(&cache_budget, memory_order_relaxed);
    if (!*cache || !budget) {
        /* A workspace's first face is evaluated without keeping a tree:
         * some callers use a workspace for one face, and a kept tree would
         * only cost them its allocations. */
        return eval_transient(cache, f, uv, idx, count, out);
    }
    pb_dice_cache *c = *cache;
    walk w = {.cache = c,
              .tree = tree_for(c, f),
              .keep = true,
              .f = f,
              .uv = uv,
              .out = out,
              .budget = budget};
    w.tree->last_use = ++c->clock;
    pb_arena_mark mark = pb_arena_get_mark(f->scratch);
    pb_result r;
    if (w.tree->count) {
        r = eval_square(&w, 0, NULL, idx, count);
    } else {
        pb_level ring;
        pb_dice_root root = {.mesh = &ring, .h = 1.0, .hub = -1};
        r = root_ring(f, &ring, &root.face) ? tree_root(&w, &root, idx, count) : PB_ERR_NO_MEMORY;
    }
    pb_arena_release(f->scratch, mark);
    if (r != PB_OK || w.too_big) {
        /* A tree cut short by a failed split stays consistent, but is not
         * worth keeping; a face too big for the budget is evaluated through
         * a transient tree. */
        tree_clear(c, w.tree);
        if (w.too_big)
            return eval_transient(cache, f, uv, idx, count, out);
    }
    return r;
}

void pb_dice_cache_free(pb_dice_cache *cache)
{
    if (!cache)
        return;
    for (int i = 0; i < PB_DICE_CACHE_FACES; i++)
        tree_clear(cache, &cache->trees[i]);
    tree_clear(cache, &cache->transient);
    free(cache);
}
