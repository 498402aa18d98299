/* The shared corner vertices of vertices-mode grids (live_internal.h,
 * docs/live-paint.md, "Shared grid vertices").
 *
 * Why: at a ptex corner the quads around the vertex have different dP/du
 * and dP/dv (at an extraordinary vertex they are the limit tangents of
 * different edges), so a footprint built from a quad's own derivatives,
 * and even the evaluated position in its last bits, depends on which quad
 * diced the point.  Here every corner is mapped to a key of the subdivided
 * mesh's topology, and per pose the key gets one position and normal (those
 * of its first quad in ptex order) and the tangents of all the edges of its
 * ring (each quad contributes the two edges it has there), from which
 * live.c builds an isotropic footprint that any quad computes identically.
 *
 * Keys, following docs/subdiv-conventions.md: for a quad face, corner c is
 * control vertex v_c; for sub-quad k of an n-gon, (0,0) is v_k, (1,0) the
 * middle of edge (v_k, v_k+1), (1,1) the face centre, (0,1) the middle of
 * edge (v_k-1, v_k).  Keys are numbered: control vertices, then edge
 * middles, then n-gon centres.  The mapping is checked against the
 * evaluated positions: a key whose quads disagree (a non-manifold or
 * otherwise surprising case) keeps the per-quad rule.
 *
 * They are built by the first vertices-mode grid (pb_live_corners_get),
 * not with the shader: a shader asked only for grid centres, the bake's
 * default, never needs them, and they grow with quads x poses. */
#include "paint/live_internal.h"

#include "core/checked.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct edge_ref {
    uint32_t a, b; /* a < b */
    size_t corner; /* ptex * 4 + corner */
} edge_ref;

static int compare_edges(const void *x, const void *y)
{
    const edge_ref *p = x, *q = y;
    if (p->a != q->a)
        return p->a < q->a ? -1 : 1;
    if (p->b != q->b)
        return p->b < q->b ? -1 : 1;
    return p->corner < q->corner ? -1 : p->corner > q->corner;
}

static void corners_free(pb_live_corners *c)
{
    free(c->corner_key);
    free(c->key_geom);
    free(c->tan_offsets);
    free(c->tangents);
    memset(c, 0, sizeof *c);
}

/* Assigns every ptex corner its key (before the position check). */
static pb_result assign_keys(const pb_subdiv *sd, pb_live_corners *c, pb_error *err)
{
    const pb_mesh *mesh = pb_subdiv_mesh(sd);
    const size_t quads = pb_subdiv_quad_count(sd);
    const size_t V = mesh->vertex_count;
    size_t ngon_count = 0, edge_refs = 0;
    for (size_t f = 0; f < mesh->face_count; f++)
        if (mesh->face_offsets[f + 1] - mesh->face_offsets[f] != 4) {
            ngon_count++;
            edge_refs += 2 * (mesh->face_offsets[f + 1] - mesh->face_offsets[f]);
        }
    uint32_t *ngon_index = pb_calloc_array(mesh->face_count + 1, sizeof *ngon_index);
    edge_ref *edges = pb_calloc_array(edge_refs + 1, sizeof *edges);
    c->corner_key = pb_calloc_array(quads * 4 + 1, sizeof *c->corner_key);
    if (!ngon_index || !edges || !c->corner_key) {
        free(ngon_index);
        free(edges);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory (corner keys)");
    }
    uint32_t next_ngon = 0;
    for (size_t f = 0; f < mesh->face_count; f++)
        ngon_index[f] =
            mesh->face_offsets[f + 1] - mesh->face_offsets[f] != 4 ? next_ngon++ : UINT32_MAX;
    size_t ne = 0;
    pb_result r = PB_OK;
    for (size_t q = 0; q < quads && r == PB_OK; q++) {
        uint32_t face = 0, sub = 0;
        r = pb_subdiv_ptex_quad(sd, (uint32_t)q, &face, &sub, err);
        if (r != PB_OK)
            break;
        const uint32_t *fv = mesh->face_vertices + mesh->face_offsets[face];
        const uint32_t n = mesh->face_offsets[face + 1] - mesh->face_offsets[face];
        uint32_t *key = c->corner_key + q * 4;
        if (n == 4) {
            for (int k = 0; k < 4; k++)
                key[k] = fv[k];
            continue;
        }
        uint32_t vk = fv[sub], vnext = fv[(sub + 1) % n], vprev = fv[(sub + n - 1) % n];
        key[0] = vk;
        key[2] = (uint32_t)(V + ngon_index[face]);
        edges[ne++] = (edge_ref){vk < vnext ? vk : vnext, vk < vnext ? vnext : vk, q * 4 + 1};
        edges[ne++] = (edge_ref){vk < vprev ? vk : vprev, vk < vprev ? vprev : vk, q * 4 + 3};
    }
    /* edge middles: one key per distinct edge, after the vertices and centres */
    qsort(edges, ne, sizeof *edges, compare_edges);
    size_t edge_keys = 0;
    for (size_t i = 0; i < ne; i++) {
        if (i > 0 && (edges[i].a != edges[i - 1].a || edges[i].b != edges[i - 1].b))
            edge_keys++;
        c->corner_key[edges[i].corner] = (uint32_t)(V + ngon_count + edge_keys);
    }
    if (ne > 0)
        edge_keys++;
    c->key_count = V + ngon_count + edge_keys;
    free(ngon_index);
    free(edges);
    return r;
}

static pb_result corners_build(const pb_live_subdiv *ls, pb_live_corners *c, pb_error *err)
{
    memset(c, 0, sizeof *c);
    const pb_scene_subdiv *sd = ls->scene;
    const pb_subdiv *base = sd->subdiv;
    const size_t quads = pb_subdiv_quad_count(base);
    pb_result r = assign_keys(base, c, err);
    if (r != PB_OK) {
        corners_free(c);
        return r;
    }
    for (size_t q = 0; q < quads; q++)
        if (!pb_subdiv_ptex_has_surface(base, (uint32_t)q))
            for (int k = 0; k < 4; k++)
                c->corner_key[q * 4 + k] = UINT32_MAX;
    /* two tangents per corner, grouped by key */
    c->tan_offsets = pb_calloc_array(c->key_count + 1, sizeof *c->tan_offsets);
    size_t *fill = pb_calloc_array(c->key_count + 1, sizeof *fill);
    if (!c->tan_offsets || !fill) {
        free(fill);
        corners_free(c);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory (corner rings)");
    }
    for (size_t i = 0; i < quads * 4; i++)
        if (c->corner_key[i] != UINT32_MAX)
            c->tan_offsets[c->corner_key[i] + 1] += 2;
    for (size_t k = 0; k < c->key_count; k++)
        c->tan_offsets[k + 1] += c->tan_offsets[k];
    c->tan_total = c->tan_offsets[c->key_count];
    c->pose_count = sd->pose_count;
    size_t geom_count, tan_count;
    int ok = pb_mul_size(c->pose_count * 12, c->key_count + 1, &geom_count) &&
             pb_mul_size(c->pose_count * 3, c->tan_total + 1, &tan_count);
    c->key_geom = ok ? pb_calloc_array(geom_count, sizeof(double)) : NULL;
    c->tangents = ok ? pb_calloc_array(tan_count, sizeof(double)) : NULL;
    uint8_t *seen = pb_calloc_array(c->key_count + 1, 1);
    uint8_t *bad = pb_calloc_array(c->key_count + 1, 1);
    pb_dice_workspace *ws = NULL;
    if (!c->key_geom || !c->tangents || !seen || !bad)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory (corner rings)");
    if (r == PB_OK)
        r = pb_dice_workspace_create(&ws, err);
    static const double uv[8] = {0, 0, 1, 0, 1, 1, 0, 1};
    for (size_t p = 0; r == PB_OK && p < sd->pose_count; p++) {
        const pb_subdiv *surface = sd->poses[p].subdiv;
        memset(seen, 0, c->key_count);
        for (size_t k = 0; k < c->key_count; k++)
            fill[k] = c->tan_offsets[k];
        for (size_t q = 0; r == PB_OK && q < quads; q++) {
            if (c->corner_key[q * 4] == UINT32_MAX)
                continue;
            double P[12], Du[12], Dv[12], N[12];
            pb_grid grid = {P, Du, Dv, N};
            r = pb_subdiv_eval(surface, (uint32_t)q, 4, uv, ws, &grid, err);
            for (int k = 0; r == PB_OK && k < 4; k++) {
                const uint32_t key = c->corner_key[q * 4 + (size_t)k];
                double *g = c->key_geom + (p * c->key_count + key) * 12;
                if (!seen[key]) {
                    seen[key] = 1;
                    memcpy(g, P + 3 * k, 3 * sizeof(double));
                    memcpy(g + 3, N + 3 * k, 3 * sizeof(double));
                    memcpy(g + 6, Du + 3 * k, 3 * sizeof(double));
                    memcpy(g + 9, Dv + 3 * k, 3 * sizeof(double));
                } else {
                    /* the same limit point, up to rounding, or the key is wrong */
                    double d = 0.0, scale = 1e-300;
                    for (int a = 0; a < 3; a++) {
                        d = fmax(d, fabs(g[a] - P[3 * k + a]));
                        scale = fmax(scale, fabs(Du[3 * k + a]) + fabs(Dv[3 * k + a]));
                    }
                    if (!(d <= 1e-9 * scale))
                        bad[key] = 1;
                }
                double *t = c->tangents + (p * c->tan_total + fill[key]) * 3;
                memcpy(t, Du + 3 * k, 3 * sizeof(double));
                memcpy(t + 3, Dv + 3 * k, 3 * sizeof(double));
                fill[key] += 2;
            }
        }
    }
    for (size_t i = 0; r == PB_OK && i < quads * 4; i++)
        if (c->corner_key[i] != UINT32_MAX && bad[c->corner_key[i]])
            c->corner_key[i] = UINT32_MAX;
    pb_dice_workspace_destroy(ws);
    free(fill);
    free(seen);
    free(bad);
    if (r != PB_OK)
        corners_free(c);
    return r;
}

pb_result pb_live_corners_init(pb_live_subdiv *ls, pb_error *err)
{
    ls->corners = calloc(1, sizeof *ls->corners);
    if (!ls->corners)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    if (pthread_mutex_init(&ls->corners->lock, NULL) != 0) {
        free(ls->corners);
        ls->corners = NULL;
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "live shader: cannot create a lock");
    }
    atomic_init(&ls->corners->built, 0);
    return PB_OK;
}

void pb_live_corners_destroy(pb_live_subdiv *ls)
{
    if (!ls->corners)
        return;
    corners_free(&ls->corners->c);
    pthread_mutex_destroy(&ls->corners->lock);
    free(ls->corners);
    ls->corners = NULL;
}

pb_result pb_live_corners_get(const pb_live_subdiv *ls, const pb_live_corners **out, pb_error *err)
{
    pb_live_corners_slot *slot = ls->corners;
    *out = &slot->c;
    if (atomic_load_explicit(&slot->built, memory_order_acquire))
        return PB_OK;
    pthread_mutex_lock(&slot->lock);
    pb_result r = PB_OK;
    if (!atomic_load_explicit(&slot->built, memory_order_relaxed)) {
        r = corners_build(ls, &slot->c, err);
        if (r == PB_OK)
            atomic_store_explicit(&slot->built, 1, memory_order_release);
    }
    pthread_mutex_unlock(&slot->lock);
    return r;
}
