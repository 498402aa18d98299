/* The subdivision surface's creation and its ptex numbering (the design of
 * the whole is in subdiv.c): the control mesh is copied, built and
 * sharpened once per topology; a pose shares it and brings its positions. */
#include "subdiv/surface.h"

#include "core/checked.h"
#include "core/names.h"
#include "subdiv/big_face.h"
#include "subdiv/patch.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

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
    free(t->face_near_big);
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

/* s->level1, for a surface with a big face (big_face.h). */
static bool refine_level1(pb_subdiv *s)
{
    return !s->topo->face_near_big ||
           pb_level_refine(&s->level, &s->topo->refine, &s->level1_arena, &s->level1);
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
    if (!pb_big_face_neighbours(l, t->refine.chaikin ? 2 : 1, &t->face_near_big) ||
        !refine_level1(s)) {
        pb_subdiv_destroy(s);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory building the surface");
    }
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
    if (!refine_level1(s)) {
        pb_subdiv_destroy(s);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    }
    *out_subdiv = s;
    return PB_OK;
}

void pb_subdiv_destroy(pb_subdiv *s)
{
    if (!s)
        return;
    topology_release(s->topo);
    pb_arena_free(&s->level1_arena);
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
