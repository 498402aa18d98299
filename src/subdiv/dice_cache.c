/* Irregular faces' refined neighbourhoods kept per dice workspace; see
 * dice_cache.h.
 *
 * Design: a face's tree is an array of squares, the four quadrants of a
 * split square side by side.  Each square is built from the local mesh the
 * adaptive evaluation (subdiv.c, eval_node) would hold there, obtained the
 * same way (the parent's mesh refined, the quadrant's rings extracted), and
 * keeps what eval_node computes from it: the gathered patch, or at an
 * irregular square the limit data of its corners, taken at the first point
 * that lands on one.  Only the quadrants that points reach are built, as
 * eval_node extracts only those; an irregular square left with a quadrant
 * not built keeps a copy of its mesh, which a later call refines to build
 * it, and one whose four quadrants are built takes its four corners' limit
 * data and drops the mesh (most squares of a grid's path: copies only at
 * the path's ends).  A point takes the path eval_node's partition gives it
 * (the same comparisons on the same corner coordinates) and is evaluated
 * there with the same calls, so each output is the same bits; the order in
 * which points are evaluated does not matter, as each point's value
 * depends on its (u,v) only. */
#include "subdiv/dice_cache.h"

#include "core/checked.h"
#include "subdiv/eval_points.h"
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
    uint64_t clock;
    size_t bytes;
};

typedef struct walk {
    pb_dice_cache *cache;
    face_tree *tree;
    const pb_dice_face *f;
    const double *uv;
    const pb_grid *out;
    size_t budget;
    bool too_big;
} walk;

bool pb_dice_root_ring(const pb_dice_face *f, pb_level *ring, uint32_t *ring_face)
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
 * exceed the budget. */
static bool charge(walk *w, size_t bytes)
{
    pb_dice_cache *c = w->cache;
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

static void *tree_alloc(walk *w, size_t bytes)
{
    return charge(w, bytes) ? pb_arena_alloc(&w->tree->arena, bytes) : NULL;
}

/* Square `at` of the tree: face `face` of local mesh `l`, its corner `rot`
 * being the square's (0,0), what eval_node would be called with. */
static bool square_build(walk *w, uint32_t at, const pb_level *l, uint32_t face, int rot, double u0,
                         double v0, double h, int depth)
{
    square *s = &w->tree->squares[at];
    *s = (square){
        .u0 = u0, .v0 = v0, .h = h, .built = 1, .depth = (uint8_t)depth, .rot = (uint8_t)rot};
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

/* The limit data of corner q of irregular square s, or NULL if the corner
 * is not ready for limit masks (eval_corners). */
static const double *corner_data(const walk *w, square *s, const pb_level *mesh, int q)
{
    uint8_t bit = (uint8_t)(1u << q);
    uint32_t corner = (uint32_t)((q + s->rot) & 3);
    if (!(s->checked & bit)) {
        s->checked |= bit;
        if (pb_limit_ready(mesh, s->mesh_face, corner))
            s->ready |= bit;
    }
    if (!(s->ready & bit))
        return NULL;
    double *d = s->corners + 12 * q;
    if (!(s->known & bit)) {
        pb_limit_eval(mesh, s->mesh_face, corner, w->f->base_level + s->depth, d, d + 3, d + 6,
                      d + 9);
        s->known |= bit;
    }
    return d;
}

/* Once a square's points have been evaluated: an irregular square that can
 * still meet new work (a quadrant not built) keeps a copy of its mesh;
 * any other has the limit data of all its corners taken now, and needs
 * its mesh no more. */
static bool square_finish(walk *w, uint32_t at, const pb_level *mesh)
{
    square *s = &w->tree->squares[at];
    if (s->patch || s->kept)
        return true;
    bool complete = s->children != 0;
    for (uint32_t q = 0; complete && q < 4; q++)
        complete = w->tree->squares[s->children + q].built;
    if (complete) {
        for (int q = 0; q < 4; q++)
            corner_data(w, s, mesh, q);
        return true;
    }
    if (!charge(w, pb_level_copy_bytes(mesh, false)))
        return false;
    s = &w->tree->squares[at];
    return s->kept = pb_level_copy(mesh, false, &w->tree->arena, &s->mesh);
}

/* The points of idx[0..count) on a ready corner of irregular square s,
 * evaluated and moved to the end; returns how many are left in front. */
static size_t eval_corners(walk *w, square *s, const pb_level *mesh, uint32_t *idx, size_t count)
{
    size_t rest = count;
    for (size_t i = 0; i < rest;) {
        uint32_t p = idx[i];
        int q = pb_square_corner(w->uv[2 * p], w->uv[2 * p + 1], s->u0, s->v0, s->h);
        const double *d = q < 0 ? NULL : corner_data(w, s, mesh, q);
        if (!d) {
            i++;
            continue;
        }
        double du[3], dv[3];
        pb_corner_derivatives(q, s->h, d + 3, d + 6, du, dv);
        pb_grid_store(w->out, p, d, du, dv, d + 9);
        pb_swap_idx(&idx[i], &idx[--rest]);
    }
    return rest;
}

/* Evaluates points idx[0..count) in square `at`, as eval_node would in the
 * square's local mesh, building the quadrants they reach on the way: the
 * square's mesh is refined once for those, and the rings of only those are
 * extracted.  `mesh` is the square's mesh (NULL for a complete square): its
 * kept copy, or, for a square built in this call, its rings in scratch. */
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
    size_t rest = eval_corners(w, s, mesh, idx, count);
    if (rest == 0)
        return PB_OK;
    if (s->depth >= PB_DICE_MAX_DEPTH)
        return PB_ERR_INTERNAL;
    if (!s->children && !square_split(w, at))
        return PB_ERR_NO_MEMORY;
    /* s's fields, as a later split may move the squares */
    const square sq = w->tree->squares[at];
    uint32_t mesh_face = sq.mesh_face;
    const pb_dice_face *f = w->f;
    double half = 0.5 * sq.h;
    pb_quadrant quads[4];
    pb_split_quadrants(w->uv, idx, rest, sq.u0, sq.v0, half, quads);
    pb_arena_mark mark = pb_arena_get_mark(f->scratch);
    pb_level child;
    uint32_t *vmap = NULL, *fmap = NULL;
    pb_result r = PB_OK;
    for (int q = 0; q < 4 && r == PB_OK; q++) {
        uint32_t at_q = sq.children + (uint32_t)q;
        if (quads[q].count && !w->tree->squares[at_q].built) {
            if (!mesh) { /* only a complete square has none, and it has no such quadrant */
                r = PB_ERR_INTERNAL;
                break;
            }
            if (!vmap) /* on failure the maps stay NULL: this quadrant is out of memory */
                pb_level_refine_for_rings(mesh, f->refine, f->scratch, &child, &vmap, &fmap);
            uint32_t child_face = mesh->face_offsets[mesh_face] + (uint32_t)((q + sq.rot) & 3);
            pb_arena_mark inner = pb_arena_get_mark(f->scratch);
            pb_level ring;
            uint32_t ring_face;
            bool ok = vmap && fmap &&
                      pb_level_extract_ring(&child, child_face, f->rings, f->scratch, vmap, fmap,
                                            &ring, &ring_face) &&
                      square_build(w, at_q, &ring, ring_face, (4 - q) & 3, quads[q].u, quads[q].v,
                                   half, sq.depth + 1);
            r = ok ? eval_square(w, at_q, &ring, quads[q].idx, quads[q].count) : PB_ERR_NO_MEMORY;
            if (r == PB_OK && !square_finish(w, at_q, &ring))
                r = PB_ERR_NO_MEMORY;
            pb_arena_release(f->scratch, inner);
            if (!ok)
                w->tree->squares[at_q].built = 0;
            continue;
        }
        r = eval_square(w, at_q, NULL, quads[q].idx, quads[q].count);
    }
    pb_arena_release(f->scratch, mark);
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

/* The tree's first square, from the face's root ring. */
/* The tree's first square, from the face's root ring (in scratch), and
 * its points. */
static pb_result tree_root(walk *w, uint32_t *idx, size_t count)
{
    face_tree *t = w->tree;
    const pb_dice_face *f = w->f;
    if (!charge(w, 4 * sizeof(square)) || !(t->squares = calloc(4, sizeof(square))))
        return PB_ERR_NO_MEMORY;
    t->cap = 4;
    pb_level ring;
    uint32_t ring_face;
    if (!pb_dice_root_ring(f, &ring, &ring_face) ||
        !square_build(w, 0, &ring, ring_face, 0, 0.0, 0.0, 1.0, 0))
        return PB_ERR_NO_MEMORY;
    t->count = 1;
    pb_result r = eval_square(w, 0, &ring, idx, count);
    return r == PB_OK && !square_finish(w, 0, &ring) ? PB_ERR_NO_MEMORY : r;
}

pb_result pb_dice_cache_eval(pb_dice_cache **cache, const pb_dice_face *f, const double *uv,
                             uint32_t *idx, size_t count, const pb_grid *out, bool *used)
{
    size_t budget = atomic_load_explicit(&cache_budget, memory_order_relaxed);
    *used = budget != 0;
    if (!budget)
        return PB_OK;
    if (!*cache) {
        /* A workspace's first face is evaluated without a tree: some
         * callers use a workspace for one face, and a tree would only cost
         * them its allocations. */
        *used = false;
        return (*cache = calloc(1, sizeof **cache)) ? PB_OK : PB_ERR_NO_MEMORY;
    }
    pb_dice_cache *c = *cache;
    walk w = {.cache = c, .tree = tree_for(c, f), .f = f, .uv = uv, .out = out, .budget = budget};
    w.tree->last_use = ++c->clock;
    pb_arena_mark mark = pb_arena_get_mark(f->scratch);
    pb_result r = w.tree->count ? eval_square(&w, 0, NULL, idx, count) : tree_root(&w, idx, count);
    pb_arena_release(f->scratch, mark);
    if (r != PB_OK || w.too_big) {
        /* A tree cut short by a failed split stays consistent, but is not
         * worth keeping. */
        tree_clear(c, w.tree);
        if (w.too_big) {
            *used = false;
            return PB_OK;
        }
    }
    return r;
}

void pb_dice_cache_free(pb_dice_cache *cache)
{
    if (!cache)
        return;
    for (int i = 0; i < PB_DICE_CACHE_FACES; i++)
        tree_clear(cache, &cache->trees[i]);
    free(cache);
}
