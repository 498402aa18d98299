/* Shared neighbourhoods of hubs; see hub.h.
 *
 * Design: the levels of a hub are built once and shared by every dice
 * workspace on it (a bake's threads, and the shader's and the coverage's
 * workspaces of each thread, meet the same pole at about the same time):
 * a registry, under one lock, holds each hub some workspace is on, counted,
 * and frees it when the last one leaves it.  Ptex faces around one hub come
 * one after another in a dice loop, so a workspace holds one hub, the last
 * it met.  A level is built the first time a face needs it, under the hub's
 * lock, so the cache costs what the deepest face needs: each level's mesh
 * is a constant times the hub's fan.  Every level is kept while the hub is
 * held, as each face around the hub goes down through all of them, so a
 * level is built in a scratch arena, freed once its arrays are copied into
 * the hub's (its building's hash tables and face lists took as much again).
 * A workspace copies a level's record the first time it asks for it, and
 * reads it from then on without the lock; the maps that extraction writes
 * into are its own.  Who builds a level does not change it: the bits are
 * those of one workspace alone. */
#include "subdiv/hub.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

struct pb_hub_shared {
    uint64_t surface;
    uint32_t key;
    size_t refs;          /* workspaces on it; under registry_lock */
    pb_hub_shared *next;  /* in the registry */
    pthread_mutex_t lock; /* over the levels past 0 and the arenas */
    pb_arena arena;       /* the levels */
    pb_arena scratch;     /* a level's building, freed once it is copied */
    pb_hub_level levels[PB_HUB_MAX_LEVELS];
    uint64_t *sorted_faces;
    uint32_t *quad_faces, sorted_count;
};

static pthread_mutex_t registry_lock = PTHREAD_MUTEX_INITIALIZER;
static pb_hub_shared *registry; /* the hubs some workspace is on */

static uint32_t *alloc_invalid(pb_arena *arena, uint32_t count)
{
    uint32_t *m = pb_arena_alloc(arena, sizeof(uint32_t) * (count ? count : 1));
    if (m)
        memset(m, 0xff, sizeof(uint32_t) * count);
    return m;
}

/* The rings pb_level_extract_hub takes around a hub: one more with two
 * rings, so that the faces of `near` have their own two rings in the mesh
 * (hub.h). */
static int hub_rings(int rings)
{
    return rings > 1 ? rings + 1 : rings;
}

/* h->near for two rings (hub.h).  The hub's own corners are skipped, so
 * this costs the faces around the hub's neighbours, not the fan squared. */
static bool mark_near(pb_arena *arena, pb_hub_level *h, int rings)
{
    if (rings < 2)
        return true;
    const pb_level *m = &h->mesh;
    h->near = pb_arena_alloc(arena, m->face_count ? m->face_count : 1);
    if (!h->near)
        return false;
    for (uint32_t i = m->vert_face_offsets[h->hub]; i < m->vert_face_offsets[h->hub + 1]; i++) {
        uint32_t f = m->vert_faces[i];
        for (uint32_t k = m->face_offsets[f]; k < m->face_offsets[f + 1]; k++) {
            uint32_t v = m->face_verts[k];
            if (v == h->hub)
                continue;
            for (uint32_t j = m->vert_face_offsets[v]; j < m->vert_face_offsets[v + 1]; j++)
                h->near[m->vert_faces[j]] = 1;
        }
    }
    for (uint32_t i = m->vert_face_offsets[h->hub]; i < m->vert_face_offsets[h->hub + 1]; i++)
        h->near[m->vert_faces[i]] = 0; /* on the hub: the next level's */
    return true;
}

static int compare_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

/* Level 0 of an n-gon hub: the face's ring refined once, the face point's
 * neighbourhood taken from it. */
static bool begin_ngon(pb_hub_shared *c, const pb_level *control, uint32_t face, int rings,
                       const pb_refine_options *refine, uint32_t *vert_map, uint32_t *face_map)
{
    pb_level ring, child, mesh;
    uint32_t ring_face;
    const uint32_t *src_faces;
    pb_hub_level *h = &c->levels[0];
    pb_arena *tmp = &c->scratch;
    if (!pb_level_extract_ring(control, face, rings, tmp, vert_map, face_map, &ring, &ring_face) ||
        !pb_level_refine(&ring, refine, tmp, &child))
        return false;
    uint32_t *vm = alloc_invalid(tmp, child.vert_count);
    uint32_t *fm = alloc_invalid(tmp, child.face_count);
    /* Child vertex ring_face is the face point (refine.h's numbering). */
    if (!vm || !fm ||
        !pb_level_extract_hub(&child, ring_face, rings, tmp, vm, fm, &mesh, &h->hub, &src_faces) ||
        !pb_level_copy(&mesh, false, &c->arena, &h->mesh))
        return false;
    for (uint32_t i = 0; i < h->mesh.face_count; i++)
        fm[src_faces[i]] = i;
    uint32_t n = pb_level_face_size(&ring, ring_face);
    c->quad_faces = pb_arena_alloc(&c->arena, sizeof(uint32_t) * n);
    if (!c->quad_faces)
        return false;
    for (uint32_t q = 0; q < n; q++)
        c->quad_faces[q] = fm[ring.face_offsets[ring_face] + q];
    pb_arena_free(tmp);
    return true;
}

/* Level 0 of a vertex hub, from the control mesh. */
static bool begin_vertex(pb_hub_shared *c, const pb_level *control, uint32_t vertex, int rings,
                         uint32_t *vert_map, uint32_t *face_map)
{
    const uint32_t *src_faces;
    pb_hub_level *h = &c->levels[0];
    pb_level mesh;
    if (!pb_level_extract_hub(control, vertex, hub_rings(rings), &c->scratch, vert_map, face_map,
                              &mesh, &h->hub, &src_faces) ||
        !pb_level_copy(&mesh, false, &c->arena, &h->mesh) || !mark_near(&c->arena, h, rings))
        return false;
    uint32_t m = h->mesh.face_count;
    uint64_t *sorted = pb_arena_alloc(&c->arena, sizeof(uint64_t) * (m ? m : 1));
    if (!sorted)
        return false;
    for (uint32_t i = 0; i < m; i++)
        sorted[i] = ((uint64_t)src_faces[i] << 32) | i;
    qsort(sorted, m, sizeof *sorted, compare_u64);
    c->sorted_faces = sorted;
    c->sorted_count = m;
    pb_arena_free(&c->scratch);
    return true;
}

static void shared_free(pb_hub_shared *sh)
{
    pb_arena_free(&sh->arena);
    pb_arena_free(&sh->scratch);
    pthread_mutex_destroy(&sh->lock);
    free(sh);
}

/* The hub, from the registry or built (level 0); NULL when out of memory.
 * Under registry_lock. */
static pb_hub_shared *shared_take(uint64_t surface, const pb_level *control, uint32_t key,
                                  int rings, const pb_refine_options *refine, uint32_t *vert_map,
                                  uint32_t *face_map)
{
    for (pb_hub_shared *sh = registry; sh; sh = sh->next)
        if (sh->surface == surface && sh->key == key) {
            sh->refs++;
            return sh;
        }
    pb_hub_shared *sh = calloc(1, sizeof *sh);
    if (!sh)
        return NULL;
    if (pthread_mutex_init(&sh->lock, NULL) != 0) {
        free(sh);
        return NULL;
    }
    bool ok = key & PB_HUB_FACE
                  ? begin_ngon(sh, control, key & ~PB_HUB_FACE, rings, refine, vert_map, face_map)
                  : begin_vertex(sh, control, key, rings, vert_map, face_map);
    if (!ok) {
        shared_free(sh);
        return NULL;
    }
    sh->surface = surface;
    sh->key = key;
    sh->refs = 1;
    sh->next = registry;
    registry = sh;
    return sh;
}

/* The workspace leaves its hub, which is freed if it was the last on it. */
static void cache_leave(pb_hub_cache *c)
{
    pb_hub_shared *sh = c->shared;
    c->shared = NULL;
    c->surface = 0;
    if (!sh)
        return;
    pthread_mutex_lock(&registry_lock);
    bool last = --sh->refs == 0;
    if (last)
        for (pb_hub_shared **p = &registry; *p; p = &(*p)->next)
            if (*p == sh) {
                *p = sh->next;
                break;
            }
    pthread_mutex_unlock(&registry_lock);
    if (last)
        shared_free(sh);
}

bool pb_hub_begin(pb_hub_cache *c, uint64_t surface, const pb_level *control, uint32_t key,
                  int rings, const pb_refine_options *refine, uint32_t *vert_map,
                  uint32_t *face_map)
{
    if (c->shared && c->surface == surface && c->key == key)
        return true;
    cache_leave(c);
    pb_arena_release(&c->arena, (pb_arena_mark){NULL, 0});
    memset(c->levels, 0, sizeof c->levels);
    pthread_mutex_lock(&registry_lock);
    pb_hub_shared *sh = shared_take(surface, control, key, rings, refine, vert_map, face_map);
    if (sh) { /* level 0 is written once, before the hub is in the registry */
        c->levels[0].mesh = sh->levels[0].mesh;
        c->levels[0].hub = sh->levels[0].hub;
        c->levels[0].near = sh->levels[0].near;
        c->sorted_faces = sh->sorted_faces;
        c->quad_faces = sh->quad_faces;
        c->sorted_count = sh->sorted_count;
    }
    pthread_mutex_unlock(&registry_lock);
    if (!sh)
        return false;
    c->shared = sh;
    c->surface = surface;
    c->key = key;
    return true;
}

uint32_t pb_hub_level0_face(const pb_hub_cache *c, uint32_t face, uint32_t quad)
{
    if (c->key & PB_HUB_FACE)
        return c->quad_faces[quad];
    const uint64_t *sorted = c->sorted_faces;
    size_t lo = 0, hi = c->sorted_count;
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if ((uint32_t)(sorted[mid] >> 32) <= face)
            lo = mid;
        else
            hi = mid;
    }
    return (uint32_t)sorted[lo];
}

/* Level `index` of the hub refined; under sh->lock. */
static bool shared_refined(pb_hub_shared *sh, int index, const pb_refine_options *refine)
{
    pb_hub_level *h = &sh->levels[index];
    if (h->refined)
        return true;
    pb_level child;
    bool ok = pb_level_refine(&h->mesh, refine, &sh->scratch, &child) &&
              pb_level_copy(&child, true, &sh->arena, &h->child);
    pb_arena_free(&sh->scratch);
    if (ok && (h->next_face = alloc_invalid(&sh->arena, h->child.face_count)))
        h->refined = true;
    return h->refined;
}

/* Level `index + 1` of the hub; under sh->lock. */
static bool shared_next(pb_hub_shared *sh, int index, int rings, const pb_refine_options *refine)
{
    if (!shared_refined(sh, index, refine))
        return false;
    pb_hub_level *h = &sh->levels[index], *next = &sh->levels[index + 1];
    if (h->have_next)
        return true;
    memset(next, 0, sizeof *next);
    /* The hub's vertex point (refine.h's numbering). */
    uint32_t child_hub = h->mesh.face_count + h->mesh.edge_count + h->hub;
    const uint32_t *src_faces;
    pb_level mesh;
    uint32_t *vm = alloc_invalid(&sh->scratch, h->child.vert_count);
    uint32_t *fm = alloc_invalid(&sh->scratch, h->child.face_count);
    bool ok = vm && fm &&
              pb_level_extract_hub(&h->child, child_hub, hub_rings(rings), &sh->scratch, vm, fm,
                                   &mesh, &next->hub, &src_faces) &&
              pb_level_copy(&mesh, false, &sh->arena, &next->mesh) &&
              mark_near(&sh->arena, next, rings);
    if (ok)
        for (uint32_t i = 0; i < next->mesh.face_count; i++)
            h->next_face[src_faces[i]] = i;
    pb_arena_free(&sh->scratch);
    h->have_next = ok;
    return ok;
}

const pb_hub_level *pb_hub_refined(pb_hub_cache *c, int index, const pb_refine_options *refine)
{
    pb_hub_level *h = &c->levels[index];
    if (h->refined)
        return h;
    pb_hub_shared *sh = c->shared;
    pthread_mutex_lock(&sh->lock);
    bool ok = shared_refined(sh, index, refine);
    if (ok) {
        h->child = sh->levels[index].child;
        h->next_face = sh->levels[index].next_face;
    }
    pthread_mutex_unlock(&sh->lock);
    if (ok) {
        h->vmap = alloc_invalid(&c->arena, h->child.vert_count);
        h->fmap = alloc_invalid(&c->arena, h->child.face_count);
        h->refined = h->vmap && h->fmap;
    }
    if (!h->refined)
        c->surface = 0; /* start afresh next time */
    return h->refined ? h : NULL;
}

const pb_hub_level *pb_hub_next(pb_hub_cache *c, int index, int rings,
                                const pb_refine_options *refine)
{
    if (index + 1 >= PB_HUB_MAX_LEVELS || !pb_hub_refined(c, index, refine))
        return NULL;
    pb_hub_level *h = &c->levels[index], *next = &c->levels[index + 1];
    if (h->have_next)
        return next;
    pb_hub_shared *sh = c->shared;
    pthread_mutex_lock(&sh->lock);
    bool ok = shared_next(sh, index, rings, refine);
    if (ok) {
        memset(next, 0, sizeof *next);
        next->mesh = sh->levels[index + 1].mesh;
        next->hub = sh->levels[index + 1].hub;
        next->near = sh->levels[index + 1].near;
    }
    pthread_mutex_unlock(&sh->lock);
    if (!ok) {
        c->surface = 0;
        return NULL;
    }
    h->have_next = true;
    return next;
}

const pb_hub_limit *pb_hub_limit_at(pb_hub_cache *c, int index, int level_index)
{
    pb_hub_level *h = &c->levels[index];
    if (h->limit)
        return h->limit;
    pb_hub_shared *sh = c->shared;
    pthread_mutex_lock(&sh->lock);
    pb_hub_level *s = &sh->levels[index];
    if (!s->limit)
        s->limit = pb_hub_limit_create(&s->mesh, s->hub, level_index, &sh->arena);
    h->limit = s->limit;
    pthread_mutex_unlock(&sh->lock);
    if (!h->limit)
        c->surface = 0; /* start afresh next time */
    return h->limit;
}

void pb_hub_cache_free(pb_hub_cache *c)
{
    if (!c)
        return;
    cache_leave(c);
    pb_arena_free(&c->arena);
    free(c);
}
