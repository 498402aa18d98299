/* One level of a subdivision hierarchy: the topology of a polygon mesh with
 * its sharpness and positions (OpenSubdiv's Vtr::Level, in small).
 *
 * The same structure holds the whole control mesh (built once per surface)
 * and the small local meshes that adaptive evaluation refines around one
 * face; all arrays live in a pb_arena.  Non-manifold meshes are represented
 * as they are: an edge may have any number of faces, and a vertex's faces
 * need not form one fan, so nothing here relies on a global ordering around
 * vertices; regular patches and limit masks walk across manifold edges.
 */
#ifndef PB_SUBDIV_LEVEL_H
#define PB_SUBDIV_LEVEL_H

#include "subdiv/arena.h"

#include <stdbool.h>
#include <stdint.h>

#define PB_INVALID_INDEX UINT32_MAX

enum {
    PB_EDGE_BOUNDARY = 1,    /* exactly one face */
    PB_EDGE_NONMANIFOLD = 2, /* three or more faces, or two with the same winding */
};
enum {
    PB_VERT_BOUNDARY = 1,    /* on a boundary edge */
    PB_VERT_NONMANIFOLD = 2, /* on a non-manifold edge, or faces not one fan */
};

typedef struct pb_level {
    uint32_t vert_count, face_count, edge_count;
    uint32_t *face_offsets;      /* face_count + 1 */
    uint32_t *face_verts;        /* corners of each face, counter-clockwise */
    uint32_t *face_edges;        /* edge from corner k to corner k+1 */
    uint32_t *edge_verts;        /* 2 per edge */
    uint32_t *edge_face_offsets; /* edge_count + 1 */
    uint32_t *edge_faces;
    uint32_t *vert_face_offsets; /* vert_count + 1 */
    uint32_t *vert_faces;
    uint32_t *vert_face_corners; /* corner index of the vertex in that face */
    uint32_t *vert_edge_offsets; /* vert_count + 1 */
    uint32_t *vert_edges;
    uint8_t *edge_flags;
    uint8_t *vert_flags;
    float *edge_sharpness;
    float *vert_sharpness;
    double *positions; /* 3 per vertex */
} pb_level;

/* Builds the topology from face-vertex lists (face_offsets has face_count+1
 * entries).  Sharpness arrays are zeroed; positions are allocated, zeroed. */
bool pb_level_build(pb_level *level, pb_arena *arena, uint32_t vert_count, uint32_t face_count,
                    const uint32_t *face_offsets, const uint32_t *face_verts);

/* A copy of `src` in `arena` holding only its arrays (no room left over, no
 * temporaries of its building); with `for_extraction`, only those the
 * extraction of rings and hubs from it reads (the rest NULL: edges' vertices
 * and faces, vertices' edges and corners, flags).  False when out of memory. */
bool pb_level_copy(const pb_level *src, bool for_extraction, pb_arena *arena, pb_level *out);

/* The bytes pb_level_copy takes from its arena for `src`, rounded as the
 * arena rounds each array. */
size_t pb_level_copy_bytes(const pb_level *src, bool for_extraction);

static inline uint32_t pb_level_face_size(const pb_level *l, uint32_t f)
{
    return l->face_offsets[f + 1] - l->face_offsets[f];
}

/* Position of vertex v, corner k of face f (k taken modulo the face's size),
 * and the face's edges leaving corner k (toward k+1) and arriving at it. */
static inline const double *pb_level_pos(const pb_level *l, uint32_t v)
{
    return l->positions + 3 * (size_t)v;
}

static inline uint32_t pb_level_face_vert(const pb_level *l, uint32_t f, uint32_t k)
{
    return l->face_verts[l->face_offsets[f] + k % pb_level_face_size(l, f)];
}

static inline uint32_t pb_level_lead_edge(const pb_level *l, uint32_t f, uint32_t k)
{
    return l->face_edges[l->face_offsets[f] + k];
}

static inline uint32_t pb_level_trail_edge(const pb_level *l, uint32_t f, uint32_t k)
{
    uint32_t n = pb_level_face_size(l, f);
    return l->face_edges[l->face_offsets[f] + (k + n - 1) % n];
}

static inline uint32_t pb_level_edge_face_count(const pb_level *l, uint32_t e)
{
    return l->edge_face_offsets[e + 1] - l->edge_face_offsets[e];
}

/* The edge between vertices a and b, or PB_INVALID_INDEX. */
uint32_t pb_level_find_edge(const pb_level *level, uint32_t a, uint32_t b);

/* The other endpoint of edge e from vertex v. */
static inline uint32_t pb_level_edge_other(const pb_level *l, uint32_t e, uint32_t v)
{
    return l->edge_verts[2 * e] == v ? l->edge_verts[2 * e + 1] : l->edge_verts[2 * e];
}

/* Corner index of vertex v in face f, or PB_INVALID_INDEX. */
uint32_t pb_level_face_corner(const pb_level *level, uint32_t f, uint32_t v);

/* Across edge e from face f: the one other face, if e has exactly two faces. */
uint32_t pb_level_face_across(const pb_level *level, uint32_t f, uint32_t e);

#define PB_SHARPNESS_INF 10.0f
static inline bool pb_sharp_is_infinite(float s)
{
    return s >= PB_SHARPNESS_INF;
}
static inline bool pb_sharp_is_semi(float s)
{
    return s > 0.0f && s < PB_SHARPNESS_INF;
}

/* Copies the faces incident to the vertices of face `face` (its one-ring
 * neighbourhood, the support of its limit surface and of all of its
 * children's) into `out`, with sharpness and positions.  With rings = 2 the
 * faces around the ring's vertices come too: Chaikin creasing makes an edge
 * point depend on the edges around the edge's far vertex.  `out_face` is the
 * face's index in `out`.  `vert_map`/`face_map` are scratch arrays of the
 * source's vertex/face count filled with PB_INVALID_INDEX, restored on return. */
bool pb_level_extract_ring(const pb_level *src, uint32_t face, int rings, pb_arena *arena,
                           uint32_t *vert_map, uint32_t *face_map, pb_level *out,
                           uint32_t *out_face);

/* The same for all the faces around vertex `hub` at once: the union of their
 * rings, which holds the ring of every face around the hub.  `out_hub` is the
 * hub's index in `out`, and (*src_faces)[i], in the arena, the source face of
 * face i of `out`.  The hub must have a face. */
bool pb_level_extract_hub(const pb_level *src, uint32_t hub, int rings, pb_arena *arena,
                          uint32_t *vert_map, uint32_t *face_map, pb_level *out, uint32_t *out_hub,
                          const uint32_t **src_faces);

#endif
