/* Ptex face adjacency of a control mesh, as OpenSubdiv's
 * Far::PtexIndices::GetAdjacency defines it (the ptex numbering of
 * include/paintbake/subdiv.h).
 *
 * Edges are the control mesh's vertex pairs.  Edge i of a quad face runs
 * from its vertex i to vertex i + 1 and is Ptex edge i (bottom, right, top,
 * left).  Sub-quad k of an n-gon has its corner at vertex k: edge 0 is the
 * half of face edge k at that corner, edge 3 the half of face edge k - 1,
 * and edges 1 and 2 lead to sub-quads k + 1 and k - 1 (their edges 2 and
 * 1).  Across a face edge the neighbour is the other face of that edge;
 * an edge with one face (boundary) or more than two (non-manifold) has
 * none (-1, edge 0).  A quad's neighbour that is an n-gon is the sub-quad
 * whose edge 3 lies along the shared edge (the sub-quad after the edge),
 * and a sub-quad's edge-3 neighbour that is an n-gon is the sub-quad whose
 * edge 0 lies along it.  Holes are faces like any other here (OpenSubdiv
 * keeps them in the topology).
 *
 * Edges are found by sorting the face-edge incidences by vertex pair (then
 * face and corner, which is the order OpenSubdiv lists an edge's faces
 * in): O(E log E) time, 24 bytes per face corner.
 */
#include "export/ptex_export_internal.h"

#include <stdlib.h>

typedef struct incidence {
    uint64_t key; /* min vertex << 32 | max vertex */
    uint32_t face, corner;
} incidence;

static int by_key(const void *pa, const void *pb)
{
    const incidence *a = pa, *b = pb;
    if (a->key != b->key)
        return a->key < b->key ? -1 : 1;
    if (a->face != b->face)
        return a->face < b->face ? -1 : 1;
    return a->corner < b->corner ? -1 : a->corner > b->corner;
}

typedef struct edge_table {
    const pb_mesh *mesh;
    const uint32_t *ptex_first; /* per face */
    uint32_t *edge_of;          /* per face corner: its edge id */
    uint32_t *edge_first;       /* per edge: first incidence in `inc` */
    incidence *inc;
} edge_table;

/* The face across edge `e` from `face`, or -1. */
static int64_t other_face(const edge_table *t, uint32_t e, uint32_t face)
{
    uint32_t first = t->edge_first[e], count = t->edge_first[e + 1] - first;
    if (count != 2)
        return -1;
    return t->inc[first].face == face ? t->inc[first + 1].face : t->inc[first].face;
}

/* The first corner of `face` whose edge is `e`. */
static uint32_t corner_of(const edge_table *t, uint32_t face, uint32_t e)
{
    uint32_t off = t->mesh->face_offsets[face], n = pb_mesh_face_size(t->mesh, face);
    for (uint32_t i = 0; i < n; i++)
        if (t->edge_of[off + i] == e)
            return i;
    return 0;
}

/* The neighbour across face edge `corner` of `face`: `ngon_shift` picks
 * the sub-quad of an n-gon neighbour (1: after the edge, seen from us as its
 * edge 3; 0: at the edge's start, its edge 0). */
static void across(const edge_table *t, uint32_t face, uint32_t corner, uint32_t ngon_shift,
                   int32_t *adj_face, uint8_t *adj_edge)
{
    uint32_t e = t->edge_of[t->mesh->face_offsets[face] + corner];
    int64_t other = other_face(t, e, face);
    *adj_face = -1;
    *adj_edge = 0;
    if (other < 0)
        return;
    uint32_t of = (uint32_t)other, n = pb_mesh_face_size(t->mesh, of), c = corner_of(t, of, e);
    if (n == 4) {
        *adj_face = (int32_t)t->ptex_first[of];
        *adj_edge = (uint8_t)c;
    } else {
        *adj_face = (int32_t)(t->ptex_first[of] + (c + ngon_shift) % n);
        *adj_edge = ngon_shift ? 3 : 0;
    }
}

static pb_result build_edges(edge_table *t, size_t corners, pb_error *err)
{
    const pb_mesh *m = t->mesh;
    for (uint32_t f = 0; f < m->face_count; f++) {
        uint32_t off = m->face_offsets[f], n = pb_mesh_face_size(m, f);
        for (uint32_t i = 0; i < n; i++) {
            uint32_t a = m->face_vertices[off + i], b = m->face_vertices[off + (i + 1) % n];
            uint64_t lo = a < b ? a : b, hi = a < b ? b : a;
            t->inc[off + i] = (incidence){lo << 32 | hi, f, i};
        }
    }
    qsort(t->inc, corners, sizeof *t->inc, by_key);
    uint32_t edges = 0;
    for (size_t i = 0; i < corners; i++) {
        if (i == 0 || t->inc[i].key != t->inc[i - 1].key)
            t->edge_first[edges++] = (uint32_t)i;
        t->edge_of[m->face_offsets[t->inc[i].face] + t->inc[i].corner] = edges - 1;
    }
    t->edge_first[edges] = (uint32_t)corners;
    (void)err;
    return PB_OK;
}

pb_result pb_ptex_adjacency(const pb_mesh *mesh, pb_ptex_face_links *out, size_t out_count,
                            pb_error *err)
{
    size_t corners = mesh->face_offsets[mesh->face_count];
    edge_table t = {mesh, NULL, NULL, NULL, NULL};
    uint32_t *ptex_first = malloc((mesh->face_count + 1) * sizeof *ptex_first);
    t.edge_of = malloc(corners * sizeof *t.edge_of);
    t.edge_first = malloc((corners + 1) * sizeof *t.edge_first);
    t.inc = malloc(corners * sizeof *t.inc);
    pb_result r = PB_OK;
    if (!ptex_first || !t.edge_of || !t.edge_first || !t.inc) {
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory for the Ptex adjacency");
        goto done;
    }
    t.ptex_first = ptex_first;
    ptex_first[0] = 0;
    for (uint32_t f = 0; f < mesh->face_count; f++) {
        uint32_t n = pb_mesh_face_size(mesh, f);
        ptex_first[f + 1] = ptex_first[f] + (n == 4 ? 1 : n);
    }
    if (ptex_first[mesh->face_count] != out_count) {
        r = pb_error_set(err, PB_ERR_INTERNAL, NULL, 0, "Ptex adjacency: %u ptex faces, not %zu",
                         ptex_first[mesh->face_count], out_count);
        goto done;
    }
    if ((r = build_edges(&t, corners, err)) != PB_OK)
        goto done;
    for (uint32_t f = 0; f < mesh->face_count; f++) {
        uint32_t n = pb_mesh_face_size(mesh, f);
        pb_ptex_face_links *q = out + ptex_first[f];
        if (n == 4) {
            q->subface = 0;
            for (uint32_t e = 0; e < 4; e++)
                across(&t, f, e, 1, &q->adjfaces[e], &q->adjedges[e]);
            continue;
        }
        for (uint32_t k = 0; k < n; k++, q++) {
            uint32_t next = (k + 1) % n, prev = (k + n - 1) % n;
            q->subface = 1;
            q->adjfaces[1] = (int32_t)(ptex_first[f] + next);
            q->adjedges[1] = 2;
            q->adjfaces[2] = (int32_t)(ptex_first[f] + prev);
            q->adjedges[2] = 1;
            across(&t, f, k, 1, &q->adjfaces[0], &q->adjedges[0]);
            across(&t, f, prev, 0, &q->adjfaces[3], &q->adjedges[3]);
        }
    }
done:
    free(ptex_first);
    free(t.edge_of);
    free(t.edge_first);
    free(t.inc);
    return r;
}
