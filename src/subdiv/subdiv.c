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
 * path, and so every value, is unchanged.  The topology is shared between a
 * surface and its poses, which differ only in positions. */
#include "paintbake/subdiv.h"

#include "core/checked.h"
#include "core/names.h"
#include "subdiv/hub.h"
#include "subdiv/level.h"
#include "subdiv/patch.h"
#include "subdiv/refine.h"

#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

typedef struct pb_topology {
    atomic_int refs;
    pb_mesh *mesh;
    pb_arena arena;
    pb_level level;        /* control mesh, sharpened; positions of the base mesh */
    uint32_t *first_ptex;  /* face_count + 1 */
    uint8_t *face_surface; /* 1 if the face has a limit surface */
    uint8_t *face_regular; /* 1 if a quad face is one regular B-spline patch */
    pb_refine_options refine;
} pb_topology;

struct pb_subdiv {
    pb_topology *topo;
    uint64_t id;       /* unique for the process's lifetime: keys the hub caches */
    double *positions; /* owned */
    pb_level level;    /* topo->level with these positions */
};

struct pb_dice_workspace {
    pb_arena arena;
    uint32_t *vert_map, *face_map;
    size_t vert_cap, face_cap;
    uint32_t *indices;
    double *uv;
    size_t point_cap;
    double *basis; /* per grid column/row: 4 values + 4 derivatives */
    size_t basis_cap;
    pb_hub_cache *hub; /* created at the first hub */
};

static atomic_uint_fast64_t next_surface_id = 1;

static void topology_release(pb_topology *t)
{
    if (!t || atomic_fetch_sub(&t->refs, 1) != 1)
        return;
    pb_mesh_destroy(t->mesh);
    pb_arena_free(&t->arena);
    free(t->first_ptex);
    free(t->face_surface);
    free(t->face_regular);
    free(t);
}

/* Copies a mesh through pb_mesh_create (which validates). */
static pb_result copy_mesh(const pb_mesh *m, pb_mesh **out, pb_error *err)
{
    size_t fc = m->face_count;
    uint32_t *sizes = pb_calloc_array(fc ? fc : 1, sizeof(uint32_t));
    if (!sizes)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    for (size_t f = 0; f < fc; f++)
        sizes[f] = pb_mesh_face_size(m, f);
    pb_mesh_desc d = {.vertex_count = m->vertex_count,
                      .positions = m->positions,
                      .face_count = fc,
                      .face_sizes = sizes,
                      .face_vertices = m->face_vertices,
                      .crease_count = m->crease_count,
                      .crease_vertices = m->crease_vertices,
                      .crease_sharpness = m->crease_sharpness,
                      .corner_count = m->corner_count,
                      .corner_vertices = m->corner_vertices,
                      .corner_sharpness = m->corner_sharpness,
                      .hole_count = m->hole_count,
                      .hole_faces = m->hole_faces,
                      .settings = &m->settings};
    pb_result r = pb_mesh_create(&d, out, err);
    free(sizes);
    return r;
}

/* Far::TopologyRefinerFactoryBase::prepareComponentTagsAndSharpness. */
static void sharpen_control_mesh(pb_level *l, const pb_mesh *m)
{
    for (uint32_t e = 0; e < l->edge_count; e++)
        if (l->edge_flags[e] & (PB_EDGE_BOUNDARY | PB_EDGE_NONMANIFOLD))
            l->edge_sharpness[e] = PB_SHARPNESS_INF;
    bool corners = m->settings.boundary == PB_BOUNDARY_EDGE_AND_CORNER;
    for (uint32_t v = 0; v < l->vert_count; v++) {
        uint32_t nf = l->vert_face_offsets[v + 1] - l->vert_face_offsets[v];
        uint32_t ne = l->vert_edge_offsets[v + 1] - l->vert_edge_offsets[v];
        int boundary_edges = 0, nonmanifold_edges = 0;
        for (uint32_t i = l->vert_edge_offsets[v]; i < l->vert_edge_offsets[v + 1]; i++) {
            boundary_edges += (l->edge_flags[l->vert_edges[i]] & PB_EDGE_BOUNDARY) != 0;
            nonmanifold_edges += (l->edge_flags[l->vert_edges[i]] & PB_EDGE_NONMANIFOLD) != 0;
        }
        if (nf == 1 && ne == 2 && corners) {
            l->vert_sharpness[v] = PB_SHARPNESS_INF;
        } else if (l->vert_flags[v] & PB_VERT_NONMANIFOLD) {
            /* Interior non-manifold creases (fins) stay creases. */
            if (!(nonmanifold_edges == 2 && boundary_edges == 0 && nf > ne))
                l->vert_sharpness[v] = PB_SHARPNESS_INF;
        }
    }
}

pb_result pb_subdiv_create(const pb_mesh *mesh, pb_subdiv **out_subdiv, pb_error *err)
{
    if (!mesh || !out_subdiv)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_subdiv_create: NULL argument");
    *out_subdiv = NULL;
    if (mesh->face_count > UINT32_MAX / 8 || mesh->vertex_count > UINT32_MAX / 8)
        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0, "mesh too large to subdivide");
    pb_topology *t = calloc(1, sizeof *t);
    pb_subdiv *s = calloc(1, sizeof *s);
    if (!t || !s) {
        free(t);
        free(s);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    }
    atomic_init(&t->refs, 1);
    s->topo = t;
    s->id = atomic_fetch_add(&next_surface_id, 1);
    pb_result r = copy_mesh(mesh, &t->mesh, err);
    if (r != PB_OK) {
        pb_subdiv_destroy(s);
        return r;
    }
    const pb_mesh *m = t->mesh;
    uint32_t fc = (uint32_t)m->face_count;
    t->refine.chaikin = m->settings.crease_method == PB_CREASE_CHAIKIN;
    t->refine.smooth_triangles = m->settings.triangles == PB_TRIANGLES_SMOOTH;
    t->first_ptex = pb_calloc_array((size_t)fc + 1, sizeof(uint32_t));
    t->face_surface = pb_calloc_array(fc ? fc : 1, 1);
    t->face_regular = pb_calloc_array(fc ? fc : 1, 1);
    s->positions = pb_calloc_array(m->vertex_count * 3, sizeof(double));
    if (!t->first_ptex || !t->face_surface || !t->face_regular || !s->positions ||
        !pb_level_build(&t->level, &t->arena, (uint32_t)m->vertex_count, fc, m->face_offsets,
                        m->face_vertices)) {
        pb_subdiv_destroy(s);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory building the surface");
    }
    pb_level *l = &t->level;
    memcpy(l->positions, m->positions, sizeof(double) * 3 * m->vertex_count);
    memcpy(s->positions, m->positions, sizeof(double) * 3 * m->vertex_count);
    for (size_t i = 0; i < m->crease_count; i++) {
        uint32_t e =
            pb_level_find_edge(l, m->crease_vertices[2 * i], m->crease_vertices[2 * i + 1]);
        float sh = m->crease_sharpness[i];
        if (e != PB_INVALID_INDEX)
            l->edge_sharpness[e] = sh > 0.0f ? sh : 0.0f;
    }
    for (size_t i = 0; i < m->corner_count; i++) {
        float sh = m->corner_sharpness[i];
        l->vert_sharpness[m->corner_vertices[i]] = sh > 0.0f ? sh : 0.0f;
    }
    sharpen_control_mesh(l, m);

    for (uint32_t f = 0; f < fc; f++) {
        uint32_t n = pb_mesh_face_size(m, f);
        t->first_ptex[f + 1] = t->first_ptex[f] + (n == 4 ? 1 : n);
        t->face_surface[f] = 1;
    }
    for (size_t i = 0; i < m->hole_count; i++)
        t->face_surface[m->hole_faces[i]] = 0;
    if (m->settings.boundary == PB_BOUNDARY_NONE) {
        /* Without boundary interpolation a face touching the boundary has no
         * limit surface (Sdc VTX_BOUNDARY_NONE). */
        for (uint32_t f = 0; f < fc; f++)
            for (uint32_t i = l->face_offsets[f]; i < l->face_offsets[f + 1]; i++)
                if (l->vert_flags[l->face_verts[i]] & PB_VERT_BOUNDARY)
                    t->face_surface[f] = 0;
    }
    double grid[4][4][3];
    for (uint32_t f = 0; f < fc; f++)
        t->face_regular[f] = pb_patch_gather(l, f, 0, grid);
    s->level = *l;
    s->level.positions = s->positions;
    *out_subdiv = s;
    return PB_OK;
}

pb_result pb_subdiv_create_posed(const pb_subdiv *base, const double *positions,
                                 size_t vertex_count, pb_subdiv **out_subdiv, pb_error *err)
{
    if (!base || !positions || !out_subdiv)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_subdiv_create_posed: NULL argument");
    *out_subdiv = NULL;
    if (vertex_count != base->topo->mesh->vertex_count)
        return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                            "pose has %zu %s, the surface has %zu", vertex_count,
                            pb_plural(vertex_count, "vertex", "vertices"),
                            base->topo->mesh->vertex_count);
    for (size_t i = 0; i < 3 * vertex_count; i++)
        if (!isfinite(positions[i]))
            return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                                "pose vertex %zu has a non-finite coordinate", i / 3);
    pb_subdiv *s = calloc(1, sizeof *s);
    if (s)
        s->positions = pb_calloc_array(3 * vertex_count, sizeof(double));
    if (!s || !s->positions) {
        free(s);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    }
    memcpy(s->positions, positions, sizeof(double) * 3 * vertex_count);
    s->id = atomic_fetch_add(&next_surface_id, 1);
    s->topo = base->topo;
    atomic_fetch_add(&s->topo->refs, 1);
    s->level = s->topo->level;
    s->level.positions = s->positions;
    *out_subdiv = s;
    return PB_OK;
}

void pb_subdiv_destroy(pb_subdiv *s)
{
    if (!s)
        return;
    topology_release(s->topo);
    free(s->positions);
    free(s);
}

const pb_mesh *pb_subdiv_mesh(const pb_subdiv *s)
{
    return s->topo->mesh;
}
const double *pb_subdiv_positions(const pb_subdiv *s)
{
    return s->positions;
}
size_t pb_subdiv_face_count(const pb_subdiv *s)
{
    return s->topo->mesh->face_count;
}
size_t pb_subdiv_quad_count(const pb_subdiv *s)
{
    return s->topo->first_ptex[s->topo->mesh->face_count];
}

uint32_t pb_subdiv_face_quad_count(const pb_subdiv *s, uint32_t face)
{
    if (face >= s->topo->mesh->face_count)
        return 0;
    return s->topo->first_ptex[face + 1] - s->topo->first_ptex[face];
}

pb_result pb_subdiv_ptex_face(const pb_subdiv *s, uint32_t face, uint32_t quad, uint32_t *out_ptex,
                              pb_error *err)
{
    if (quad >= pb_subdiv_face_quad_count(s, face))
        return pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0, "no quad %u of face %u", quad, face);
    *out_ptex = s->topo->first_ptex[face] + quad;
    return PB_OK;
}

pb_result pb_subdiv_ptex_quad(const pb_subdiv *s, uint32_t ptex, uint32_t *out_face,
                              uint32_t *out_quad, pb_error *err)
{
    const uint32_t *first = s->topo->first_ptex;
    size_t fc = s->topo->mesh->face_count;
    if (ptex >= first[fc])
        return pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0, "no ptex face %u (the surface has %u)",
                            ptex, first[fc]);
    size_t lo = 0, hi = fc;
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (first[mid] <= ptex)
            lo = mid;
        else
            hi = mid;
    }
    *out_face = (uint32_t)lo;
    *out_quad = ptex - first[lo];
    return PB_OK;
}

int pb_subdiv_ptex_has_surface(const pb_subdiv *s, uint32_t ptex)
{
    uint32_t face = 0, quad = 0; /* set on PB_OK (gcc cannot see pb_error_set never returns it) */
    if (pb_subdiv_ptex_quad(s, ptex, &face, &quad, NULL) != PB_OK)
        return 0;
    return s->topo->face_surface[face];
}

int pb_subdiv_ptex_is_regular(const pb_subdiv *s, uint32_t ptex)
{
    uint32_t face = 0, quad = 0; /* as above */
    if (pb_subdiv_ptex_quad(s, ptex, &face, &quad, NULL) != PB_OK)
        return 0;
    return s->topo->face_regular[face];
}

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

/* Writes one evaluated point into the caller's grid. */
static void store(const pb_grid *out, size_t i, const double P[3], const double du[3],
                  const double dv[3], const double *N_given)
{
    if (out->P)
        memcpy(out->P + 3 * i, P, 3 * sizeof(double));
    if (out->dPdu)
        memcpy(out->dPdu + 3 * i, du, 3 * sizeof(double));
    if (out->dPdv)
        memcpy(out->dPdv + 3 * i, dv, 3 * sizeof(double));
    if (out->N) {
        double n[3];
        if (N_given) {
            memcpy(n, N_given, sizeof n);
        } else {
            n[0] = du[1] * dv[2] - du[2] * dv[1];
            n[1] = du[2] * dv[0] - du[0] * dv[2];
            n[2] = du[0] * dv[1] - du[1] * dv[0];
        }
        double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        if (len > 0.0) {
            n[0] /= len;
            n[1] /= len;
            n[2] /= len;
        }
        memcpy(out->N + 3 * i, n, sizeof n);
    }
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

static void swap_idx(uint32_t *a, uint32_t *b)
{
    uint32_t t = *a;
    *a = *b;
    *b = t;
}

/* Points of idx[0..count) for which `pred` holds moved to the front. */
static size_t partition(uint32_t *idx, size_t count, const double *uv, int axis, double split)
{
    size_t lo = 0;
    for (size_t i = 0; i < count; i++)
        if (uv[2 * idx[i] + axis] < split)
            swap_idx(&idx[lo++], &idx[i]);
    return lo;
}

enum { PB_MAX_DEPTH = 48 };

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
        for (size_t i = 0; i < count; i++) {
            uint32_t p = idx[i];
            double P[3], du[3], dv[3];
            pb_patch_eval(g, (cx->uv[2 * p] - u0) / h, (cx->uv[2 * p + 1] - v0) / h, P, du, dv);
            for (int c = 0; c < 3; c++) {
                du[c] /= h;
                dv[c] /= h;
            }
            store(cx->out, p, P, du, dv, NULL);
        }
        return;
    }
    /* Samples exactly on a corner whose vertex is ready for limit masks. */
    size_t rest = count;
    for (size_t i = 0; i < rest;) {
        uint32_t p = idx[i];
        double u = cx->uv[2 * p], v = cx->uv[2 * p + 1];
        int q = -1;
        if (u == u0 && v == v0)
            q = 0;
        else if (u == u0 + h && v == v0)
            q = 1;
        else if (u == u0 + h && v == v0 + h)
            q = 2;
        else if (u == u0 && v == v0 + h)
            q = 3;
        uint32_t corner = q < 0 ? 0 : (uint32_t)((q + rot) & 3);
        if (q < 0 || !pb_limit_ready(l, face, corner)) {
            i++;
            continue;
        }
        double P[3], dl[3], dt[3], N[3], du[3], dv[3];
        pb_limit_eval(l, face, corner, cx->base_level + depth, P, dl, dt, N);
        for (int c = 0; c < 3; c++) {
            switch (q) {
            case 0:
                du[c] = dl[c];
                dv[c] = dt[c];
                break;
            case 1:
                dv[c] = dl[c];
                du[c] = -dt[c];
                break;
            case 2:
                du[c] = -dl[c];
                dv[c] = -dt[c];
                break;
            default:
                dv[c] = -dl[c];
                du[c] = dt[c];
                break;
            }
            du[c] /= h;
            dv[c] /= h;
        }
        store(cx->out, p, P, du, dv, N);
        swap_idx(&idx[i], &idx[--rest]);
    }
    if (rest == 0)
        return;
    if (depth >= PB_MAX_DEPTH) {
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
    } else if (hub >= 0 || !pb_level_refine(l, cx->refine, arena, &child)) {
        cx->result = PB_ERR_NO_MEMORY;
        return;
    } else {
        vmap = pb_arena_alloc(arena, sizeof(uint32_t) * child.vert_count);
        fmap = pb_arena_alloc(arena, sizeof(uint32_t) * child.face_count);
        if (!vmap || !fmap) {
            cx->result = PB_ERR_NO_MEMORY;
            return;
        }
        memset(vmap, 0xff, sizeof(uint32_t) * child.vert_count);
        memset(fmap, 0xff, sizeof(uint32_t) * child.face_count);
    }
    double half = 0.5 * h;
    /* Quadrants in domain order 00, 10, 11, 01. */
    size_t bottom = partition(idx, rest, cx->uv, 1, v0 + half);
    size_t bl = partition(idx, bottom, cx->uv, 0, u0 + half);
    size_t tl = partition(idx + bottom, rest - bottom, cx->uv, 0, u0 + half);
    struct {
        uint32_t *idx;
        size_t count;
        double u, v;
    } quads[4] = {
        {idx, bl, u0, v0},
        {idx + bl, bottom - bl, u0 + half, v0},
        {idx + bottom + tl, rest - bottom - tl, u0 + half, v0 + half},
        {idx + bottom, tl, u0, v0 + half},
    };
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

/* The hub a face is on (hub.h), as a pb_hub_cache key, or PB_INVALID_INDEX. */
static uint32_t find_hub(const pb_level *l, uint32_t face)
{
    if (pb_level_face_size(l, face) > PB_MAX_FAN)
        return face | PB_HUB_FACE;
    for (uint32_t i = l->face_offsets[face]; i < l->face_offsets[face + 1]; i++) {
        uint32_t v = l->face_verts[i];
        if (l->vert_face_offsets[v + 1] - l->vert_face_offsets[v] > PB_MAX_FAN)
            return v;
    }
    return PB_INVALID_INDEX;
}

/* Points idx[0..count) of sub-quad `quad` of face `face` of the hub's level
 * 0, a face with a hub corner that is not a quad. */
static void eval_hub_subquad(eval_context *cx, uint32_t face, uint32_t quad, uint32_t *idx,
                             size_t count)
{
    const pb_hub_level *h = pb_hub_refined(cx->hub, 0, cx->refine);
    const pb_hub_level *next = NULL;
    pb_level sub;
    uint32_t sub_face = 0, child_face = h ? h->mesh.face_offsets[face] + quad : 0;
    if (h && h->mesh.face_verts[child_face] == h->hub) {
        if ((next = pb_hub_next(cx->hub, 0, cx->rings, cx->refine)) != NULL)
            eval_node(cx, &next->mesh, h->next_face[child_face], 0, 0.0, 0.0, 1.0, idx, count, 0,
                      1);
    } else if (h && pb_level_extract_ring(&h->child, child_face, cx->rings, &cx->ws->arena, h->vmap,
                                          h->fmap, &sub, &sub_face)) {
        eval_node(cx, &sub, sub_face, 0, 0.0, 0.0, 1.0, idx, count, 0, -1);
        return;
    }
    if (!next)
        cx->result = PB_ERR_NO_MEMORY;
}

/* Adaptive evaluation of points idx[0..count) of one ptex face. */
static pb_result eval_adaptive(const pb_subdiv *s, uint32_t face, uint32_t quad,
                               pb_dice_workspace *w, const double *uv, uint32_t *idx, size_t count,
                               const pb_grid *out, pb_error *err)
{
    const pb_level *l = &s->level;
    if (!ensure_map(&w->vert_map, &w->vert_cap, l->vert_count) ||
        !ensure_map(&w->face_map, &w->face_cap, l->face_count))
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    pb_arena_release(&w->arena, (pb_arena_mark){NULL, 0});
    eval_context cx = {.refine = &s->topo->refine,
                       .ws = w,
                       .rings = s->topo->refine.chaikin ? 2 : 1,
                       .base_level = pb_level_face_size(l, face) == 4 ? 0 : 1,
                       .uv = uv,
                       .out = out,
                       .result = PB_OK};
    uint32_t hub = find_hub(l, face);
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
    } else if (!pb_level_extract_ring(l, face, cx.rings, &w->arena, w->vert_map, w->face_map, &ring,
                                      &ring_face)) {
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    } else if (pb_level_face_size(l, face) == 4) {
        eval_node(&cx, &ring, ring_face, 0, 0.0, 0.0, 1.0, idx, count, 0, -1);
    } else {
        /* An n-gon: one step first; sub-quad `quad` is child `quad` of the face. */
        pb_level child, sub;
        uint32_t sub_face;
        bool ok = pb_level_refine(&ring, cx.refine, &w->arena, &child);
        uint32_t *vmap = ok ? pb_arena_alloc(&w->arena, sizeof(uint32_t) * child.vert_count) : NULL;
        uint32_t *fmap = ok ? pb_arena_alloc(&w->arena, sizeof(uint32_t) * child.face_count) : NULL;
        if (!vmap || !fmap)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
        memset(vmap, 0xff, sizeof(uint32_t) * child.vert_count);
        memset(fmap, 0xff, sizeof(uint32_t) * child.face_count);
        if (!pb_level_extract_ring(&child, ring.face_offsets[ring_face] + quad, cx.rings, &w->arena,
                                   vmap, fmap, &sub, &sub_face))
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
        eval_node(&cx, &sub, sub_face, 0, 0.0, 0.0, 1.0, idx, count, 0, -1);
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
            store(out, (size_t)j * n + i, P, Pu, Pv, NULL);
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
