/* Shared neighbourhoods of hubs; see hub.h.
 *
 * Design: one cache per dice workspace, so threads share nothing, holding
 * the last hub met (ptex faces around one hub come one after another in a
 * dice loop).  It lives in its own arena, apart from the workspace's
 * per-evaluation arena, and a level is built the first time a face needs it,
 * so the cache costs what the deepest face needs: each level's mesh is a
 * constant times the hub's fan.  Every level is kept until the next hub, as
 * each face around the hub goes down through all of them, so a level is
 * built in a scratch arena and only its arrays are copied into the cache's
 * (its building's hash tables and face lists took as much again). */
#include "subdiv/hub.h"

#include <stdlib.h>
#include <string.h>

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
static bool begin_ngon(pb_hub_cache *c, const pb_level *control, uint32_t face, int rings,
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
    pb_arena_release(tmp, (pb_arena_mark){NULL, 0});
    return true;
}

/* Level 0 of a vertex hub, from the control mesh. */
static bool begin_vertex(pb_hub_cache *c, const pb_level *control, uint32_t vertex, int rings,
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
    pb_arena_release(&c->scratch, (pb_arena_mark){NULL, 0});
    return true;
}

bool pb_hub_begin(pb_hub_cache *c, uint64_t surface, const pb_level *control, uint32_t key,
                  int rings, const pb_refine_options *refine, uint32_t *vert_map,
                  uint32_t *face_map)
{
    if (c->surface == surface && c->key == key)
        return true;
    pb_arena_release(&c->arena, (pb_arena_mark){NULL, 0});
    pb_arena_release(&c->scratch, (pb_arena_mark){NULL, 0});
    memset(&c->levels[0], 0, sizeof c->levels[0]);
    c->surface = 0;
    bool ok = key & PB_HUB_FACE
                  ? begin_ngon(c, control, key & ~PB_HUB_FACE, rings, refine, vert_map, face_map)
                  : begin_vertex(c, control, key, rings, vert_map, face_map);
    if (ok) {
        c->surface = surface;
        c->key = key;
    }
    return ok;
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

const pb_hub_level *pb_hub_refined(pb_hub_cache *c, int index, const pb_refine_options *refine)
{
    pb_hub_level *h = &c->levels[index];
    if (h->refined)
        return h;
    pb_level child;
    if (pb_level_refine(&h->mesh, refine, &c->scratch, &child) &&
        pb_level_copy(&child, true, &c->arena, &h->child)) {
        pb_arena_release(&c->scratch, (pb_arena_mark){NULL, 0});
        h->vmap = alloc_invalid(&c->arena, h->child.vert_count);
        h->fmap = alloc_invalid(&c->arena, h->child.face_count);
        h->next_face = alloc_invalid(&c->arena, h->child.face_count);
        h->refined = h->vmap && h->fmap && h->next_face;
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
    memset(next, 0, sizeof *next);
    /* The hub's vertex point (refine.h's numbering). */
    uint32_t child_hub = h->mesh.face_count + h->mesh.edge_count + h->hub;
    const uint32_t *src_faces;
    pb_level mesh;
    if (!pb_level_extract_hub(&h->child, child_hub, hub_rings(rings), &c->scratch, h->vmap, h->fmap,
                              &mesh, &next->hub, &src_faces) ||
        !pb_level_copy(&mesh, false, &c->arena, &next->mesh) ||
        !mark_near(&c->arena, next, rings)) {
        c->surface = 0;
        return NULL;
    }
    for (uint32_t i = 0; i < next->mesh.face_count; i++)
        h->next_face[src_faces[i]] = i;
    pb_arena_release(&c->scratch, (pb_arena_mark){NULL, 0});
    h->have_next = true;
    return next;
}

const pb_hub_limit *pb_hub_limit_at(pb_hub_cache *c, int index, int level_index)
{
    pb_hub_level *h = &c->levels[index];
    if (!h->limit && !(h->limit = pb_hub_limit_create(&h->mesh, h->hub, level_index, &c->arena)))
        c->surface = 0; /* start afresh next time */
    return h->limit;
}

void pb_hub_cache_free(pb_hub_cache *c)
{
    if (!c)
        return;
    pb_arena_free(&c->arena);
    pb_arena_free(&c->scratch);
    free(c);
}
