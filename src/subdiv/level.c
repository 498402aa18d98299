/* Topology of one subdivision level (see level.h).  Edges are found with an
 * open-addressing hash of vertex pairs; incidence lists are built by counting
 * sort, so building is linear in the size of the mesh.  What only the build
 * reads (the hash, the edges' vertices before their count is known, the
 * counting sort's cursors) is heap scratch freed at its end: the arena keeps
 * what the level holds, and a control mesh's level is kept for the whole
 * life of its surface (the hash alone would be ~120 bytes a quad). */
#include "subdiv/level.h"

#include <stddef.h>
#include <stdlib.h>
#include <string.h>

static uint64_t edge_key(uint32_t a, uint32_t b)
{
    uint32_t lo = a < b ? a : b, hi = a < b ? b : a;
    return ((uint64_t)lo << 32) | hi;
}

static uint32_t hash_key(uint64_t key, uint32_t mask)
{
    key ^= key >> 33;
    key *= 0xff51afd7ed558ccdULL;
    key ^= key >> 33;
    return (uint32_t)key & mask;
}

#define ALLOC(arena, type, count) ((type *)pb_arena_alloc((arena), sizeof(type) * (size_t)(count)))

/* pb_level_face_corner, from whichever is the shorter: the face's corners,
 * or the vertex's faces (the same corner: a vertex's faces are listed in
 * corner order).  A vertex of an n-gon looked up in the n-gon's corners
 * would cost the n-gon's size per vertex, its square in all. */
static uint32_t corner_of(const pb_level *l, uint32_t f, uint32_t v)
{
    uint32_t begin = l->vert_face_offsets[v], end = l->vert_face_offsets[v + 1];
    if (pb_level_face_size(l, f) <= end - begin)
        return pb_level_face_corner(l, f, v);
    for (uint32_t i = begin; i < end; i++)
        if (l->vert_faces[i] == f)
            return l->vert_face_corners[i];
    return PB_INVALID_INDEX;
}

/* Whether a vertex's faces form one fan joined by manifold edges. */
static bool vertex_is_one_fan(const pb_level *l, uint32_t v)
{
    uint32_t begin = l->vert_face_offsets[v], end = l->vert_face_offsets[v + 1];
    uint32_t count = end - begin;
    if (count <= 1)
        return true;
    /* Walk from the first face across trailing edges, then across leading
     * edges, counting the faces reached. */
    uint32_t reached = 1;
    for (int dir = 0; dir < 2; dir++) {
        uint32_t f = l->vert_faces[begin], corner = l->vert_face_corners[begin];
        for (uint32_t step = 0; step < count; step++) {
            uint32_t n = pb_level_face_size(l, f);
            uint32_t e = dir == 0 ? l->face_edges[l->face_offsets[f] + (corner + n - 1) % n]
                                  : l->face_edges[l->face_offsets[f] + corner];
            uint32_t g = pb_level_face_across(l, f, e);
            if (g == PB_INVALID_INDEX)
                break;
            if (g == l->vert_faces[begin])
                return reached == count;
            f = g;
            corner = corner_of(l, f, v);
            reached++;
        }
    }
    return reached == count;
}

/* Whether face g runs along edge e from vertex a, as the face beside it
 * does: the corners of a in g, read from whichever is the shorter, g's
 * corners or a's faces (a quad beside an n-gon would otherwise read the
 * n-gon's corners, n per quad, their square in all). */
static bool same_direction(const pb_level *l, uint32_t g, uint32_t e, uint32_t a)
{
    uint32_t go = l->face_offsets[g], gn = l->face_offsets[g + 1] - go;
    uint32_t begin = l->vert_face_offsets[a], end = l->vert_face_offsets[a + 1];
    if (gn <= end - begin) {
        for (uint32_t j = 0; j < gn; j++)
            if (l->face_edges[go + j] == e && l->face_verts[go + j] == a)
                return true;
        return false;
    }
    for (uint32_t i = begin; i < end; i++)
        if (l->vert_faces[i] == g && l->face_edges[go + l->vert_face_corners[i]] == e)
            return true;
    return false;
}

/* Edge tags: boundary, and non-manifold (OpenSubdiv's Vtr makes an edge
 * non-manifold when it has more than two faces or its two faces run along
 * it in the same direction).  Needs the vertices' face lists. */
static void tag_edges(pb_level *l)
{
    for (uint32_t f = 0; f < l->face_count; f++) {
        uint32_t o = l->face_offsets[f], n = l->face_offsets[f + 1] - o;
        for (uint32_t k = 0; k < n; k++) {
            uint32_t e = l->face_edges[o + k];
            uint32_t nf = pb_level_edge_face_count(l, e);
            if (nf == 1)
                l->edge_flags[e] |= PB_EDGE_BOUNDARY;
            else if (nf > 2)
                l->edge_flags[e] |= PB_EDGE_NONMANIFOLD;
            else {
                uint32_t g = l->edge_faces[l->edge_face_offsets[e]] == f
                                 ? l->edge_faces[l->edge_face_offsets[e] + 1]
                                 : l->edge_faces[l->edge_face_offsets[e]];
                if (g == f) {
                    l->edge_flags[e] |= PB_EDGE_NONMANIFOLD;
                    continue;
                }
                if (same_direction(l, g, e, l->face_verts[o + k]))
                    l->edge_flags[e] |= PB_EDGE_NONMANIFOLD;
            }
        }
    }
}

/* The edges of the faces, numbered in the order first met: face_edges
 * filled, the count in *edge_count; returns the edges' vertex pairs (heap,
 * the caller frees), NULL when out of memory. */
static uint32_t *find_edges(uint32_t face_count, const uint32_t *face_offsets,
                            const uint32_t *face_verts, uint32_t *face_edges, uint32_t *edge_count)
{
    uint32_t fv_count = face_offsets[face_count];
    uint32_t cap = 16;
    while (cap < 2 * fv_count)
        cap *= 2;
    uint64_t *keys = malloc(sizeof(uint64_t) * cap);
    uint32_t *ids = malloc(sizeof(uint32_t) * cap);
    uint32_t *edge_verts = malloc(sizeof(uint32_t) * 2 * ((size_t)fv_count + 1));
    if (!keys || !ids || !edge_verts) {
        free(keys);
        free(ids);
        free(edge_verts);
        return NULL;
    }
    memset(ids, 0xff, sizeof(uint32_t) * cap);
    uint32_t count = 0;
    for (uint32_t f = 0; f < face_count; f++) {
        uint32_t o = face_offsets[f], n = face_offsets[f + 1] - o;
        for (uint32_t k = 0; k < n; k++) {
            uint32_t a = face_verts[o + k], b = face_verts[o + (k + 1) % n];
            uint64_t key = edge_key(a, b);
            uint32_t slot = hash_key(key, cap - 1);
            while (ids[slot] != PB_INVALID_INDEX && keys[slot] != key)
                slot = (slot + 1) & (cap - 1);
            if (ids[slot] == PB_INVALID_INDEX) {
                keys[slot] = key;
                ids[slot] = count;
                edge_verts[2 * count] = a;
                edge_verts[2 * count + 1] = b;
                count++;
            }
            face_edges[o + k] = ids[slot];
        }
    }
    free(keys);
    free(ids);
    *edge_count = count;
    return edge_verts;
}

/* Edge -> faces, vertex -> faces (with corner) and vertex -> edges, by
 * counting sort; `fill` is the sort's cursors (max(edges, vertices) + 1). */
static bool build_incidence(pb_level *l, pb_arena *arena, uint32_t *fill)
{
    uint32_t face_count = l->face_count, vert_count = l->vert_count, edge_count = l->edge_count;
    const uint32_t *face_offsets = l->face_offsets, *face_verts = l->face_verts;
    uint32_t fv_count = face_offsets[face_count];
    l->edge_face_offsets = ALLOC(arena, uint32_t, edge_count + 1);
    l->edge_faces = ALLOC(arena, uint32_t, fv_count);
    l->edge_flags = ALLOC(arena, uint8_t, edge_count);
    l->edge_sharpness = ALLOC(arena, float, edge_count);
    if (!l->edge_face_offsets || !l->edge_faces || !l->edge_flags || !l->edge_sharpness)
        return false;
    for (uint32_t i = 0; i < fv_count; i++)
        l->edge_face_offsets[l->face_edges[i] + 1]++;
    for (uint32_t e = 0; e < edge_count; e++)
        l->edge_face_offsets[e + 1] += l->edge_face_offsets[e];
    memcpy(fill, l->edge_face_offsets, sizeof(uint32_t) * edge_count);
    for (uint32_t f = 0; f < face_count; f++)
        for (uint32_t i = face_offsets[f]; i < face_offsets[f + 1]; i++)
            l->edge_faces[fill[l->face_edges[i]]++] = f;

    l->vert_face_offsets = ALLOC(arena, uint32_t, vert_count + 1);
    l->vert_faces = ALLOC(arena, uint32_t, fv_count);
    l->vert_face_corners = ALLOC(arena, uint32_t, fv_count);
    l->vert_edge_offsets = ALLOC(arena, uint32_t, vert_count + 1);
    l->vert_edges = ALLOC(arena, uint32_t, 2 * (size_t)edge_count);
    l->vert_flags = ALLOC(arena, uint8_t, vert_count);
    l->vert_sharpness = ALLOC(arena, float, vert_count);
    l->positions = ALLOC(arena, double, 3 * (size_t)vert_count);
    if (!l->vert_face_offsets || !l->vert_faces || !l->vert_face_corners || !l->vert_edge_offsets ||
        !l->vert_edges || !l->vert_flags || !l->vert_sharpness || !l->positions)
        return false;
    for (uint32_t i = 0; i < fv_count; i++)
        l->vert_face_offsets[face_verts[i] + 1]++;
    for (uint32_t v = 0; v < vert_count; v++)
        l->vert_face_offsets[v + 1] += l->vert_face_offsets[v];
    memcpy(fill, l->vert_face_offsets, sizeof(uint32_t) * vert_count);
    for (uint32_t f = 0; f < face_count; f++)
        for (uint32_t i = face_offsets[f]; i < face_offsets[f + 1]; i++) {
            uint32_t v = face_verts[i], slot = fill[v]++;
            l->vert_faces[slot] = f;
            l->vert_face_corners[slot] = i - face_offsets[f];
        }
    for (uint32_t e = 0; e < edge_count; e++) {
        l->vert_edge_offsets[l->edge_verts[2 * e] + 1]++;
        l->vert_edge_offsets[l->edge_verts[2 * e + 1] + 1]++;
    }
    for (uint32_t v = 0; v < vert_count; v++)
        l->vert_edge_offsets[v + 1] += l->vert_edge_offsets[v];
    memcpy(fill, l->vert_edge_offsets, sizeof(uint32_t) * vert_count);
    for (uint32_t e = 0; e < edge_count; e++) {
        l->vert_edges[fill[l->edge_verts[2 * e]]++] = e;
        l->vert_edges[fill[l->edge_verts[2 * e + 1]]++] = e;
    }
    return true;
}

/* The edges' boundary and non-manifold flags, then the vertices'. */
static void tag_level(pb_level *l)
{
    tag_edges(l);
    for (uint32_t v = 0; v < l->vert_count; v++) {
        uint8_t flags = 0;
        for (uint32_t i = l->vert_edge_offsets[v]; i < l->vert_edge_offsets[v + 1]; i++) {
            uint8_t ef = l->edge_flags[l->vert_edges[i]];
            if (ef & PB_EDGE_BOUNDARY)
                flags |= PB_VERT_BOUNDARY;
            if (ef & PB_EDGE_NONMANIFOLD)
                flags |= PB_VERT_NONMANIFOLD;
        }
        if (!(flags & PB_VERT_NONMANIFOLD) && !vertex_is_one_fan(l, v))
            flags |= PB_VERT_NONMANIFOLD;
        l->vert_flags[v] = flags;
    }
}

bool pb_level_build(pb_level *l, pb_arena *arena, uint32_t vert_count, uint32_t face_count,
                    const uint32_t *face_offsets, const uint32_t *face_verts)
{
    memset(l, 0, sizeof *l);
    uint32_t fv_count = face_offsets[face_count];
    l->vert_count = vert_count;
    l->face_count = face_count;
    l->face_offsets = ALLOC(arena, uint32_t, face_count + 1);
    l->face_verts = ALLOC(arena, uint32_t, fv_count);
    l->face_edges = ALLOC(arena, uint32_t, fv_count);
    if (!l->face_offsets || !l->face_verts || !l->face_edges)
        return false;
    memcpy(l->face_offsets, face_offsets, sizeof(uint32_t) * (face_count + 1));
    memcpy(l->face_verts, face_verts, sizeof(uint32_t) * fv_count);

    uint32_t edge_count = 0;
    uint32_t *edge_verts =
        find_edges(face_count, face_offsets, face_verts, l->face_edges, &edge_count);
    if (!edge_verts)
        return false;
    l->edge_count = edge_count;
    l->edge_verts = ALLOC(arena, uint32_t, 2 * (size_t)edge_count);
    if (l->edge_verts)
        memcpy(l->edge_verts, edge_verts, sizeof(uint32_t) * 2 * (size_t)edge_count);
    free(edge_verts);
    size_t fill_count = (size_t)(edge_count > vert_count ? edge_count : vert_count) + 1;
    uint32_t *fill = l->edge_verts ? malloc(sizeof(uint32_t) * fill_count) : NULL;
    bool ok = fill && build_incidence(l, arena, fill);
    free(fill);
    if (ok)
        tag_level(l);
    return ok;
}

uint32_t pb_level_find_edge(const pb_level *l, uint32_t a, uint32_t b)
{
    for (uint32_t i = l->vert_edge_offsets[a]; i < l->vert_edge_offsets[a + 1]; i++) {
        uint32_t e = l->vert_edges[i];
        if (pb_level_edge_other(l, e, a) == b)
            return e;
    }
    return PB_INVALID_INDEX;
}

uint32_t pb_level_face_corner(const pb_level *l, uint32_t f, uint32_t v)
{
    uint32_t o = l->face_offsets[f], n = l->face_offsets[f + 1] - o;
    for (uint32_t k = 0; k < n; k++)
        if (l->face_verts[o + k] == v)
            return k;
    return PB_INVALID_INDEX;
}

uint32_t pb_level_face_across(const pb_level *l, uint32_t f, uint32_t e)
{
    if (pb_level_edge_face_count(l, e) != 2 || (l->edge_flags[e] & PB_EDGE_NONMANIFOLD))
        return PB_INVALID_INDEX;
    uint32_t a = l->edge_faces[l->edge_face_offsets[e]],
             b = l->edge_faces[l->edge_face_offsets[e] + 1];
    return a == f ? b : (b == f ? a : PB_INVALID_INDEX);
}

/* Adds the faces around vertex v not yet in the ring. */
/* The faces gathered so far, in the order taken.  One layer's count is
 * known beforehand (the seeds' valences); further layers grow a heap buffer,
 * whose size is the faces taken: a bound such as the source's face count
 * would make every extraction cost the whole mesh. */
typedef struct gathered {
    uint32_t *faces;
    uint32_t count, cap;
    bool heap, failed;
} gathered;

static void add_vertex_faces(const pb_level *src, uint32_t v, uint32_t *face_map, gathered *g,
                             uint32_t *fv_total)
{
    for (uint32_t i = src->vert_face_offsets[v]; i < src->vert_face_offsets[v + 1]; i++) {
        uint32_t f = src->vert_faces[i];
        if (face_map[f] != PB_INVALID_INDEX)
            continue;
        if (g->count == g->cap) {
            uint32_t cap = g->cap > UINT32_MAX / 2 ? UINT32_MAX : 2 * g->cap + 16;
            uint32_t *grown =
                g->heap && cap > g->cap ? realloc(g->faces, sizeof(uint32_t) * cap) : NULL;
            if (grown == NULL) {
                g->failed = true;
                return;
            }
            g->faces = grown;
            g->cap = cap;
        }
        face_map[f] = g->count;
        g->faces[g->count++] = f;
        *fv_total += pb_level_face_size(src, f);
    }
}

/* The faces around `seeds` and `layers - 1` further layers of faces around
 * their vertices, copied into `out`; *out_face is the index in `out` of src
 * face `face`.  Both maps are restored; *src_faces (if asked for) is the
 * source face of each face of `out`, in the arena. */
static bool extract_layers(const pb_level *src, const uint32_t *seeds, uint32_t seed_count,
                           int layers, pb_arena *arena, uint32_t *vert_map, uint32_t *face_map,
                           const uint32_t **src_faces, pb_level *out, uint32_t face,
                           uint32_t *out_face)
{
    /* Gather the faces in a deterministic order. */
    uint32_t seed_faces = 0;
    for (uint32_t k = 0; k < seed_count; k++)
        seed_faces += src->vert_face_offsets[seeds[k] + 1] - src->vert_face_offsets[seeds[k]];
    gathered g = {NULL, 0, seed_faces, layers > 1, false};
    g.faces = g.heap ? malloc(sizeof(uint32_t) * (seed_faces ? seed_faces : 1))
                     : ALLOC(arena, uint32_t, seed_faces);
    if (!g.faces)
        return false;
    uint32_t fv_total = 0;
    /* A vertex whose faces are taken is marked in vert_map (any valid
     * index), so that it is not walked again for each face around it: a
     * hub's fan walked once per face of it was the square of its size. */
    for (uint32_t k = 0; k < seed_count; k++) {
        add_vertex_faces(src, seeds[k], face_map, &g, &fv_total);
        vert_map[seeds[k]] = 0;
    }
    uint32_t from = 0;
    for (int layer = 1; layer < layers && !g.failed; layer++) {
        uint32_t to = g.count;
        for (uint32_t i = from; i < to && !g.failed; i++)
            for (uint32_t j = src->face_offsets[g.faces[i]]; j < src->face_offsets[g.faces[i] + 1];
                 j++) {
                uint32_t v = src->face_verts[j];
                if (vert_map[v] != PB_INVALID_INDEX)
                    continue;
                add_vertex_faces(src, v, face_map, &g, &fv_total);
                vert_map[v] = 0;
            }
        from = to;
    }
    /* Every vertex marked is a seed or a corner of a face taken. */
    for (uint32_t k = 0; k < seed_count; k++)
        vert_map[seeds[k]] = PB_INVALID_INDEX;
    for (uint32_t i = 0; i < g.count; i++)
        for (uint32_t j = src->face_offsets[g.faces[i]]; j < src->face_offsets[g.faces[i] + 1]; j++)
            vert_map[src->face_verts[j]] = PB_INVALID_INDEX;
    uint32_t ring_faces = g.count, *faces = g.faces;
    if (g.heap && !g.failed) {
        faces = ALLOC(arena, uint32_t, ring_faces);
        if (faces)
            memcpy(faces, g.faces, sizeof(uint32_t) * ring_faces);
    }
    if (g.failed || !faces) {
        for (uint32_t i = 0; i < ring_faces; i++)
            face_map[g.faces[i]] = PB_INVALID_INDEX;
        if (g.heap)
            free(g.faces);
        return false;
    }
    if (g.heap)
        free(g.faces);
    uint32_t *offsets = ALLOC(arena, uint32_t, ring_faces + 1);
    uint32_t *verts = ALLOC(arena, uint32_t, fv_total);
    uint32_t *old_verts = ALLOC(arena, uint32_t, fv_total);
    if (!offsets || !verts || !old_verts) {
        for (uint32_t i = 0; i < ring_faces; i++)
            face_map[faces[i]] = PB_INVALID_INDEX;
        return false;
    }
    uint32_t vcount = 0, w = 0;
    for (uint32_t i = 0; i < ring_faces; i++) {
        uint32_t f = faces[i];
        offsets[i] = w;
        for (uint32_t j = src->face_offsets[f]; j < src->face_offsets[f + 1]; j++) {
            uint32_t v = src->face_verts[j];
            if (vert_map[v] == PB_INVALID_INDEX) {
                vert_map[v] = vcount;
                old_verts[vcount++] = v;
            }
            verts[w++] = vert_map[v];
        }
    }
    offsets[ring_faces] = w;
    bool ok = pb_level_build(out, arena, vcount, ring_faces, offsets, verts);
    if (ok) {
        for (uint32_t v = 0; v < vcount; v++) {
            uint32_t o = old_verts[v];
            out->vert_sharpness[v] = src->vert_sharpness[o];
            memcpy(out->positions + 3 * (size_t)v, src->positions + 3 * (size_t)o,
                   3 * sizeof(double));
        }
        for (uint32_t i = 0; i < ring_faces; i++) {
            uint32_t f = faces[i];
            uint32_t so = src->face_offsets[f], oo = out->face_offsets[i];
            for (uint32_t k = 0; k < pb_level_face_size(src, f); k++)
                out->edge_sharpness[out->face_edges[oo + k]] =
                    src->edge_sharpness[src->face_edges[so + k]];
        }
        if (out_face)
            *out_face = face_map[face];
    }
    for (uint32_t v = 0; v < vcount; v++)
        vert_map[old_verts[v]] = PB_INVALID_INDEX;
    for (uint32_t i = 0; i < ring_faces; i++)
        face_map[faces[i]] = PB_INVALID_INDEX;
    if (src_faces)
        *src_faces = faces;
    return ok;
}

bool pb_level_extract_ring(const pb_level *src, uint32_t face, int rings, pb_arena *arena,
                           uint32_t *vert_map, uint32_t *face_map, pb_level *out,
                           uint32_t *out_face)
{
    return extract_layers(src, src->face_verts + src->face_offsets[face],
                          pb_level_face_size(src, face), rings, arena, vert_map, face_map, NULL,
                          out, face, out_face);
}

bool pb_level_extract_hub(const pb_level *src, uint32_t hub, int rings, pb_arena *arena,
                          uint32_t *vert_map, uint32_t *face_map, pb_level *out, uint32_t *out_hub,
                          const uint32_t **src_faces)
{
    uint32_t hub_face = src->vert_faces[src->vert_face_offsets[hub]];
    uint32_t local_face = PB_INVALID_INDEX;
    if (!extract_layers(src, &hub, 1, rings + 1, arena, vert_map, face_map, src_faces, out,
                        hub_face, &local_face))
        return false;
    /* The hub is a corner of the first face taken, at the same corner. */
    uint32_t corner = pb_level_face_corner(src, hub_face, hub);
    *out_hub = out->face_verts[out->face_offsets[local_face] + corner];
    return true;
}

/* The arrays of a pb_level: where each is in the struct, and its bytes.
 * The first LEVEL_EXTRACTION_ARRAYS are those the extraction of rings and
 * hubs reads.  One table, so that pb_level_copy and pb_level_copy_bytes
 * cannot disagree. */
typedef struct level_array {
    size_t field; /* offsetof the pointer in pb_level */
    size_t bytes;
} level_array;
enum { LEVEL_ARRAYS = 16, LEVEL_EXTRACTION_ARRAYS = 8 };

static void level_arrays(const pb_level *l, level_array a[LEVEL_ARRAYS])
{
    size_t u = sizeof(uint32_t), F = l->face_count, V = l->vert_count, E = l->edge_count;
    size_t fv = l->face_offsets[F];
    const level_array list[LEVEL_ARRAYS] = {
        {offsetof(pb_level, face_offsets), u * (F + 1)},
        {offsetof(pb_level, face_verts), u * fv},
        {offsetof(pb_level, face_edges), u * fv},
        {offsetof(pb_level, vert_face_offsets), u * (V + 1)},
        {offsetof(pb_level, vert_faces), u * fv},
        {offsetof(pb_level, edge_sharpness), sizeof(float) * E},
        {offsetof(pb_level, vert_sharpness), sizeof(float) * V},
        {offsetof(pb_level, positions), sizeof(double) * 3 * V},
        {offsetof(pb_level, edge_verts), u * 2 * E},
        {offsetof(pb_level, edge_face_offsets), u * (E + 1)},
        {offsetof(pb_level, edge_faces), u * fv},
        {offsetof(pb_level, vert_face_corners), u * fv},
        {offsetof(pb_level, vert_edge_offsets), u * (V + 1)},
        {offsetof(pb_level, vert_edges), u * 2 * E},
        {offsetof(pb_level, edge_flags), E},
        {offsetof(pb_level, vert_flags), V},
    };
    memcpy(a, list, sizeof list);
}

size_t pb_level_copy_bytes(const pb_level *l, bool for_extraction)
{
    level_array a[LEVEL_ARRAYS];
    level_arrays(l, a);
    size_t n = for_extraction ? LEVEL_EXTRACTION_ARRAYS : LEVEL_ARRAYS, total = 0;
    for (size_t i = 0; i < n; i++) /* as pb_arena_alloc rounds: 16 bytes, at least one */
        total += ((a[i].bytes ? a[i].bytes : 1) + 15) & ~(size_t)15;
    return total;
}

bool pb_level_copy(const pb_level *src, bool for_extraction, pb_arena *arena, pb_level *out)
{
    level_array a[LEVEL_ARRAYS];
    level_arrays(src, a);
    *out = *src;
    bool ok = true;
    for (size_t i = 0; i < LEVEL_ARRAYS; i++) {
        /* each field is a pointer to its array: read and written as bytes */
        void *p = NULL;
        if (ok && i < (for_extraction ? LEVEL_EXTRACTION_ARRAYS : LEVEL_ARRAYS)) {
            const void *from;
            memcpy(&from, (const char *)src + a[i].field, sizeof from);
            p = pb_arena_alloc(arena, a[i].bytes ? a[i].bytes : 1);
            if (p && a[i].bytes)
                memcpy(p, from, a[i].bytes);
            ok = p != NULL;
        }
        memcpy((char *)out + a[i].field, &p, sizeof p);
    }
    return ok;
}
