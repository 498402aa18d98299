/* One Catmull-Clark step over a whole (small) level; see refine.h.
 *
 * The masks follow OpenSubdiv's Sdc::Scheme<CATMARK> and Sdc::Crease term by
 * term, including the float arithmetic of sharpness values, so that results
 * match OpenSubdiv to rounding.  Vertices on the rim of a local mesh get
 * meaningless values (their neighbourhood is cut off); callers only use the
 * children of the interior face the local mesh was extracted around. */
#include "subdiv/refine.h"

#include <string.h>

#define ALLOC(arena, type, count) ((type *)pb_arena_alloc((arena), sizeof(type) * (size_t)(count)))

float pb_decrement_sharpness(float s)
{
    if (s <= 0.0f)
        return 0.0f;
    if (s >= PB_SHARPNESS_INF)
        return PB_SHARPNESS_INF;
    if (s > 1.0f)
        return s - 1.0f;
    return 0.0f;
}

int pb_vertex_rule(float vertex_sharpness, int sharp_edge_count)
{
    if (vertex_sharpness > 0.0f)
        return PB_RULE_CORNER;
    if (sharp_edge_count > 2)
        return PB_RULE_CORNER;
    return 1 << sharp_edge_count;
}

/* Sdc::Crease::SubdivideEdgeSharpnessAtVertex. */
static float child_edge_sharpness_at(const pb_level *l, const pb_refine_options *o, uint32_t e,
                                     uint32_t v)
{
    float s = l->edge_sharpness[e];
    uint32_t begin = l->vert_edge_offsets[v], end = l->vert_edge_offsets[v + 1];
    if (!o->chaikin || end - begin < 2)
        return pb_decrement_sharpness(s);
    if (s <= 0.0f)
        return 0.0f;
    if (s >= PB_SHARPNESS_INF)
        return PB_SHARPNESS_INF;
    float sum = 0.0f;
    int count = 0;
    for (uint32_t i = begin; i < end; i++) {
        float t = l->edge_sharpness[l->vert_edges[i]];
        if (pb_sharp_is_semi(t)) {
            count++;
            sum += t;
        }
    }
    if (count > 1) {
        float avg = (sum - s) / (float)(count - 1);
        s = 0.75f * s + 0.25f * avg;
    }
    s -= 1.0f;
    return s > 0.0f ? s : 0.0f;
}

static void add_scaled(double *dst, const double *src, double w)
{
    dst[0] += w * src[0];
    dst[1] += w * src[1];
    dst[2] += w * src[2];
}

static void face_centroid(const pb_level *l, uint32_t f, double out[3])
{
    uint32_t o = l->face_offsets[f], n = pb_level_face_size(l, f);
    out[0] = out[1] = out[2] = 0.0;
    for (uint32_t k = 0; k < n; k++)
        add_scaled(out, l->positions + 3 * (size_t)l->face_verts[o + k], 1.0);
    out[0] /= n;
    out[1] /= n;
    out[2] /= n;
}

/* The vertex-vertex mask of one rule applied to v, into out (Sdc
 * assignSmooth/Crease/CornerMaskForVertex).  `edge_sharpness` gives the
 * sharpness per incident edge (parent or child values) to find the crease. */
static void vertex_point_for_rule(const pb_level *l, uint32_t v, int rule,
                                  const float *edge_sharpness, const double *face_points,
                                  double out[3])
{
    const double *p = l->positions + 3 * (size_t)v;
    uint32_t eb = l->vert_edge_offsets[v], ee = l->vert_edge_offsets[v + 1];
    uint32_t fb = l->vert_face_offsets[v], fe = l->vert_face_offsets[v + 1];
    out[0] = out[1] = out[2] = 0.0;
    if (rule == PB_RULE_SMOOTH || rule == PB_RULE_DART) {
        uint32_t n = fe - fb;
        if (n != ee - eb || n == 0) { /* only on the rim of a local mesh */
            memcpy(out, p, 3 * sizeof(double));
            return;
        }
        double vw = (double)(n - 2) / n, w = 1.0 / ((double)n * n);
        add_scaled(out, p, vw);
        for (uint32_t i = eb; i < ee; i++)
            add_scaled(out, l->positions + 3 * (size_t)pb_level_edge_other(l, l->vert_edges[i], v),
                       w);
        for (uint32_t i = fb; i < fe; i++)
            add_scaled(out, face_points + 3 * (size_t)l->vert_faces[i], w);
    } else if (rule == PB_RULE_CREASE) {
        /* The first and the last sharp edge (Sdc::Crease::GetSharpEdgePairOfCrease). */
        uint32_t first = ee, last = ee;
        for (uint32_t i = eb; i < ee; i++)
            if (edge_sharpness[i - eb] > 0.0f) {
                if (first == ee)
                    first = i;
                last = i;
            }
        if (first == ee) {
            memcpy(out, p, 3 * sizeof(double));
            return;
        }
        add_scaled(out, p, 0.75);
        add_scaled(out, l->positions + 3 * (size_t)pb_level_edge_other(l, l->vert_edges[first], v),
                   0.125);
        add_scaled(out, l->positions + 3 * (size_t)pb_level_edge_other(l, l->vert_edges[last], v),
                   0.125);
    } else {
        memcpy(out, p, 3 * sizeof(double));
    }
}

static int count_sharp(const float *s, uint32_t n)
{
    int c = 0;
    for (uint32_t i = 0; i < n; i++)
        c += s[i] > 0.0f;
    return c;
}

/* The child level's topology: each parent face of n corners becomes n quads
 * (corner vertex, lead edge point, face point, trail edge point); child
 * vertices are numbered face points, edge points, vertex points. */
static bool child_topology(const pb_level *pl, pb_arena *arena, pb_level *cl)
{
    uint32_t F = pl->face_count, E = pl->edge_count, V = pl->vert_count;
    uint32_t child_faces = pl->face_offsets[F];
    uint32_t *offsets = ALLOC(arena, uint32_t, child_faces + 1);
    uint32_t *verts = ALLOC(arena, uint32_t, 4 * (size_t)child_faces);
    if (!offsets || !verts)
        return false;
    for (uint32_t f = 0; f < F; f++) {
        uint32_t fo = pl->face_offsets[f], n = pb_level_face_size(pl, f);
        for (uint32_t k = 0; k < n; k++) {
            uint32_t c = fo + k, *cv = verts + 4 * (size_t)c;
            offsets[c] = 4 * c;
            cv[0] = F + E + pl->face_verts[fo + k];
            cv[1] = F + pl->face_edges[fo + k];
            cv[2] = f;
            cv[3] = F + pl->face_edges[fo + (k + n - 1) % n];
        }
    }
    offsets[child_faces] = 4 * child_faces;
    return pb_level_build(cl, arena, F + E + V, child_faces, offsets, verts);
}

/* The child sharpness of each sharp parent edge at each of its ends, into
 * child_sharp (2 per edge) and onto the child edges. */
static void child_edge_sharpness(const pb_level *pl, const pb_refine_options *o, float *child_sharp,
                                 pb_level *cl)
{
    uint32_t F = pl->face_count, E = pl->edge_count;
    for (uint32_t e = 0; e < E; e++) {
        if (pl->edge_sharpness[e] <= 0.0f)
            continue;
        for (int end = 0; end < 2; end++) {
            uint32_t v = pl->edge_verts[2 * e + end];
            float s = child_edge_sharpness_at(pl, o, e, v);
            child_sharp[2 * e + end] = s;
            uint32_t ce = pb_level_find_edge(cl, F + e, F + E + v);
            if (ce != PB_INVALID_INDEX)
                cl->edge_sharpness[ce] = s;
        }
    }
}

/* Edge points (Sdc::Scheme::ComputeEdgeVertexMask), into pos[F + e]. */
static void edge_points(const pb_level *pl, const pb_refine_options *o, const float *child_sharp,
                        const double *face_points, double *pos)
{
    uint32_t F = pl->face_count, E = pl->edge_count;
    for (uint32_t e = 0; e < E; e++) {
        double *out = pos + 3 * (size_t)(F + e);
        const double *a = pl->positions + 3 * (size_t)pl->edge_verts[2 * e];
        const double *b = pl->positions + 3 * (size_t)pl->edge_verts[2 * e + 1];
        float s = pl->edge_sharpness[e];
        uint32_t fb = pl->edge_face_offsets[e], nf = pb_level_edge_face_count(pl, e);
        bool crease = false;
        if (s > 0.0f) {
            if (s >= 1.0f)
                crease = true;
            else if (o->chaikin)
                crease = child_sharp[2 * e] > 0.0f && child_sharp[2 * e + 1] > 0.0f;
        }
        double mid[3] = {0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])};
        if (crease || nf == 0) {
            memcpy(out, mid, sizeof mid);
            continue;
        }
        double smooth[3] = {0, 0, 0};
        bool tri0 = false, tri1 = false;
        if (o->smooth_triangles && nf == 2) {
            tri0 = pb_level_face_size(pl, pl->edge_faces[fb]) == 3;
            tri1 = pb_level_face_size(pl, pl->edge_faces[fb + 1]) == 3;
        }
        if (tri0 || tri1) {
            const float tri_weight = 0.470f;
            float f0 = tri0 ? tri_weight : 0.25f, f1 = tri1 ? tri_weight : 0.25f;
            float fw = 0.5f * (f0 + f1);
            float vw = 0.5f * (1.0f - 2.0f * fw);
            add_scaled(smooth, a, vw);
            add_scaled(smooth, b, vw);
            add_scaled(smooth, face_points + 3 * (size_t)pl->edge_faces[fb], fw);
            add_scaled(smooth, face_points + 3 * (size_t)pl->edge_faces[fb + 1], fw);
        } else {
            add_scaled(smooth, a, 0.25);
            add_scaled(smooth, b, 0.25);
            double fw = nf == 2 ? 0.25 : 0.5 / nf;
            for (uint32_t i = 0; i < nf; i++)
                add_scaled(smooth, face_points + 3 * (size_t)pl->edge_faces[fb + i], fw);
        }
        if (s > 0.0f) { /* crease-to-smooth transition, weight = sharpness */
            double pw = s, cw = 1.0 - pw;
            for (int c = 0; c < 3; c++)
                out[c] = pw * mid[c] + cw * smooth[c];
        } else {
            memcpy(out, smooth, sizeof smooth);
        }
    }
}

/* Vertex points (Sdc::Scheme::ComputeVertexVertexMask), into pos[F + E + v],
 * and the child vertex sharpness. */
static bool vertex_points(const pb_level *pl, const pb_refine_options *o, pb_arena *arena,
                          const float *child_sharp, const double *face_points, double *pos,
                          pb_level *cl)
{
    uint32_t F = pl->face_count, E = pl->edge_count, V = pl->vert_count;
    uint32_t max_valence = 0;
    for (uint32_t v = 0; v < V; v++) {
        uint32_t n = pl->vert_edge_offsets[v + 1] - pl->vert_edge_offsets[v];
        if (n > max_valence)
            max_valence = n;
    }
    float *ps = ALLOC(arena, float, max_valence + 1);
    float *cs = ALLOC(arena, float, max_valence + 1);
    if (!ps || !cs)
        return false;
    for (uint32_t v = 0; v < V; v++) {
        double *out = pos + 3 * (size_t)(F + E + v);
        uint32_t eb = pl->vert_edge_offsets[v], n = pl->vert_edge_offsets[v + 1] - eb;
        for (uint32_t i = 0; i < n; i++) {
            uint32_t e = pl->vert_edges[eb + i];
            ps[i] = pl->edge_sharpness[e];
            cs[i] = ps[i] > 0.0f ? child_sharp[2 * e + (pl->edge_verts[2 * e] == v ? 0 : 1)] : 0.0f;
        }
        float pvs = pl->vert_sharpness[v];
        float cvs = pb_decrement_sharpness(pvs);
        cl->vert_sharpness[F + E + v] = cvs;
        int prule = pb_vertex_rule(pvs, count_sharp(ps, n));
        vertex_point_for_rule(pl, v, prule, ps, face_points, out);
        if (prule == PB_RULE_SMOOTH || prule == PB_RULE_DART)
            continue;
        int crule = pb_vertex_rule(cvs, count_sharp(cs, n));
        if (crule == prule)
            continue;
        /* Sdc::Crease::ComputeFractionalWeightAtVertex. */
        int tcount = 0;
        float tsum = 0.0f;
        if (pvs > 0.0f && cvs <= 0.0f) {
            tcount = 1;
            tsum = pvs;
        }
        for (uint32_t i = 0; i < n; i++) {
            bool transition =
                o->chaikin ? (ps[i] > 0.0f && cs[i] <= 0.0f) : (ps[i] > 0.0f && ps[i] <= 1.0f);
            if (transition) {
                tsum += ps[i];
                tcount++;
            }
        }
        float pw = tcount ? tsum / (float)tcount : 0.0f;
        if (pw > 1.0f)
            pw = 1.0f;
        double cp[3];
        vertex_point_for_rule(pl, v, crule, cs, face_points, cp);
        double dpw = pw, dcw = 1.0f - pw;
        for (int c = 0; c < 3; c++)
            out[c] = dpw * out[c] + dcw * cp[c];
    }
    return true;
}

bool pb_level_refine(const pb_level *pl, const pb_refine_options *o, pb_arena *arena, pb_level *cl)
{
    if (!child_topology(pl, arena, cl))
        return false;
    /* Face points first: edge and vertex points use them. */
    double *pos = cl->positions;
    for (uint32_t f = 0; f < pl->face_count; f++)
        face_centroid(pl, f, pos + 3 * (size_t)f);
    const double *face_points = pos;
    float *child_sharp = ALLOC(arena, float, 2 * (size_t)pl->edge_count);
    if (!child_sharp)
        return false;
    child_edge_sharpness(pl, o, child_sharp, cl);
    edge_points(pl, o, child_sharp, face_points, pos);
    return vertex_points(pl, o, arena, child_sharp, face_points, pos, cl);
}

bool pb_level_refine_for_rings(const pb_level *pl, const pb_refine_options *o, pb_arena *arena,
                               pb_level *cl, uint32_t **vert_map, uint32_t **face_map)
{
    *vert_map = *face_map = NULL;
    if (!pb_level_refine(pl, o, arena, cl))
        return false;
    uint32_t *vmap = ALLOC(arena, uint32_t, cl->vert_count);
    uint32_t *fmap = ALLOC(arena, uint32_t, cl->face_count);
    if (!vmap || !fmap)
        return false;
    memset(vmap, 0xff, sizeof(uint32_t) * cl->vert_count); /* PB_INVALID_INDEX */
    memset(fmap, 0xff, sizeof(uint32_t) * cl->face_count);
    *vert_map = vmap;
    *face_map = fmap;
    return true;
}
