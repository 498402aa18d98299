/* bench_dice: dicing throughput of pb_subdiv_dice, side by side with
 * OpenSubdiv 3.5 in the same run.
 *
 * The mesh is built in memory (or read with --mesh): a lumpy cube-sphere of
 * 6 N^2 quads (N = 41 gives 10,086), whose 8 cube corners have valence 3, a
 * few quads split into two triangles (valence-5 vertices and 3-sided faces),
 * a semi-sharp crease ring (sharpness 2), an infinitely sharp crease and a
 * fractional one (1.5).  For each level K (grid rate 2^K) every ptex face is
 * diced in centres and in vertices mode, with 1 thread and with T threads
 * (one pb_dice_workspace and reusable output buffers per thread, faces handed
 * out in chunks by an atomic counter), timed with a monotonic clock.
 *
 * The references, run interleaved with ours so machine noise hits both:
 *  - OpenSubdiv uniform refinement to K + PrimvarRefiner Interpolate + Limit:
 *    limit points and tangents at every level-K vertex, which are the grid
 *    vertices of the ptex faces (shared ones computed once);
 *  - Bfr::Surface evaluated face by face at the same grid as ours.
 * When uniform refinement of the whole mesh would not fit in memory (level 7
 * of 10k faces is 165M refined faces), the comparison runs on a patch of the
 * mesh (1/16 of its faces around an extraordinary vertex, as a separate
 * mesh), and ours is also timed alone on the whole mesh.
 *
 * Figures: millions of points evaluated per second (mps), from the best of
 * --repeat runs (or the median); each point is a position, dP/du, dP/dv and
 * unit normal (OpenSubdiv's uniform path gives position and both tangents). */
#define _POSIX_C_SOURCE 200809L
#include "bench_util.h"

#include "paintbake/mesh.h"
#include "paintbake/paintbake.h"
#include "paintbake/subdiv.h"

#ifdef PB_BENCH_HAVE_OSD
#include "osd_reference.h"
#endif

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

enum { MAX_THREADS = 64, MAX_REPEAT = 31, MAX_LEVELS = 12 };

static void *xcalloc(size_t count, size_t size)
{
    void *p = calloc(count ? count : 1, size ? size : 1);
    if (!p)
        pb_bench_die("out of memory", NULL);
    return p;
}

static int compare_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(const double *values, int count)
{
    double sorted[MAX_REPEAT];
    memcpy(sorted, values, (size_t)count * sizeof *values);
    qsort(sorted, (size_t)count, sizeof *sorted, compare_double);
    return count % 2 ? sorted[count / 2] : 0.5 * (sorted[count / 2 - 1] + sorted[count / 2]);
}

/* The statistic printed: the best (least) time of the repeats by default,
 * since load from other processes only ever adds time; or the median. */
static int use_median;

static double pick_time(const double *values, int count)
{
    if (use_median)
        return median(values, count);
    double best = values[0];
    for (int i = 1; i < count; i++)
        best = fmin(best, values[i]);
    return best;
}

/* ---- the built-in mesh ------------------------------------------------- */

typedef struct growing_mesh {
    double *positions;
    size_t vertex_count;
    uint32_t *sizes;
    uint32_t *verts;
    size_t face_count, vert_count;
    uint32_t *crease_pairs;
    float *crease_sharpness;
    size_t crease_count;
} growing_mesh;

/* The cube's six faces as (origin, u axis, v axis), u x v pointing outward so
 * the quads wind counter-clockwise seen from outside. */
static const int cube_faces[6][3][3] = {
    {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, /* +X */
    {{0, 0, 0}, {0, 0, 1}, {0, 1, 0}}, /* -X */
    {{0, 1, 0}, {0, 0, 1}, {1, 0, 0}}, /* +Y */
    {{0, 0, 0}, {1, 0, 0}, {0, 0, 1}}, /* -Y */
    {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}}, /* +Z */
    {{0, 0, 0}, {0, 1, 0}, {1, 0, 0}}, /* -Z */
};

typedef struct lattice {
    int n;
    int32_t *index; /* (n+1)^3, -1 where no vertex */
    growing_mesh *out;
} lattice;

static uint32_t lattice_vertex(lattice *l, int i, int j, int k)
{
    int n = l->n;
    int32_t *slot =
        &l->index[((size_t)i * (size_t)(n + 1) + (size_t)j) * (size_t)(n + 1) + (size_t)k];
    if (*slot < 0) {
        double x = 2.0 * i / n - 1.0, y = 2.0 * j / n - 1.0, z = 2.0 * k / n - 1.0;
        /* The cube-to-sphere map that keeps the cells near-uniform. */
        double sx = x * sqrt(1.0 - y * y / 2 - z * z / 2 + y * y * z * z / 3);
        double sy = y * sqrt(1.0 - z * z / 2 - x * x / 2 + z * z * x * x / 3);
        double sz = z * sqrt(1.0 - x * x / 2 - y * y / 2 + x * x * y * y / 3);
        double r =
            10.0 * (1.0 + 0.06 * sin(3.0 * sx + 1.0) * sin(4.0 * sy + 2.0) * sin(5.0 * sz + 0.5) +
                    0.02 * sin(11.0 * sx) * cos(9.0 * sz));
        double *p = &l->out->positions[3 * l->out->vertex_count];
        p[0] = r * sx;
        p[1] = r * sy;
        p[2] = r * sz;
        *slot = (int32_t)l->out->vertex_count++;
    }
    return (uint32_t)*slot;
}

static void add_crease(growing_mesh *g, uint32_t a, uint32_t b, float sharpness)
{
    g->crease_pairs[2 * g->crease_count] = a;
    g->crease_pairs[2 * g->crease_count + 1] = b;
    g->crease_sharpness[g->crease_count++] = sharpness;
}

/* Quads split into two triangles along their v0-v2 diagonal: (cube face, p, q)
 * in units of n.  One sits next to the (n,n,n) corner, inside the level-7
 * patch. */
static int is_split_quad(int face, int p, int q, int n)
{
    static const int spots[][3] = {{4, -3, -4}, {0, 1, 2}, {1, 2, 3},   {2, 1, 1},
                                   {3, 2, 2},   {5, 1, 2}, {0, -5, -3}, {4, 1, 1}};
    for (size_t s = 0; s < sizeof spots / sizeof spots[0]; s++) {
        int sp = spots[s][1] < 0 ? n + spots[s][1] : spots[s][1] * n / 3;
        int sq = spots[s][2] < 0 ? n + spots[s][2] : spots[s][2] * n / 4;
        if (spots[s][0] == face && sp == p && sq == q)
            return 1;
    }
    return 0;
}

static pb_mesh *build_cube_sphere(int n, uint32_t *out_seed_vertex)
{
    size_t side = (size_t)n + 1;
    growing_mesh g = {0};
    g.positions = xcalloc(3 * 6 * side * side, sizeof(double));
    g.sizes = xcalloc(2 * 6 * (size_t)n * (size_t)n, sizeof(uint32_t));
    g.verts = xcalloc(8 * 6 * (size_t)n * (size_t)n, sizeof(uint32_t));
    g.crease_pairs = xcalloc(2 * 8 * (size_t)n, sizeof(uint32_t));
    g.crease_sharpness = xcalloc(8 * (size_t)n, sizeof(float));
    lattice l = {n, xcalloc(side * side * side, sizeof(int32_t)), &g};
    memset(l.index, 0xff, side * side * side * sizeof(int32_t));

    for (int f = 0; f < 6; f++) {
        const int(*c)[3] = cube_faces[f];
        for (int q = 0; q < n; q++) {
            for (int p = 0; p < n; p++) {
                uint32_t v[4];
                static const int corner_uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
                for (int k = 0; k < 4; k++) {
                    int a = p + corner_uv[k][0], b = q + corner_uv[k][1], ijk[3];
                    for (int d = 0; d < 3; d++)
                        ijk[d] = c[0][d] * n + c[1][d] * a + c[2][d] * b;
                    v[k] = lattice_vertex(&l, ijk[0], ijk[1], ijk[2]);
                }
                if (is_split_quad(f, p, q, n)) {
                    const uint32_t tris[6] = {v[0], v[1], v[2], v[0], v[2], v[3]};
                    memcpy(&g.verts[g.vert_count], tris, sizeof tris);
                    g.vert_count += 6;
                    g.sizes[g.face_count++] = 3;
                    g.sizes[g.face_count++] = 3;
                } else {
                    memcpy(&g.verts[g.vert_count], v, sizeof v);
                    g.vert_count += 4;
                    g.sizes[g.face_count++] = 4;
                }
            }
        }
    }
    /* A semi-sharp ring around the four side faces at z index 3n/4. */
    int kc = 3 * n / 4;
    for (int s = 0; s < 4 * n; s++) {
        int a[2], b[2];
        const int walk[4][2][2] = {
            {{0, 0}, {1, 0}}, {{n, 0}, {0, 1}}, {{n, n}, {-1, 0}}, {{0, n}, {0, -1}}};
        int leg = s / n, t = s % n;
        a[0] = walk[leg][0][0] + walk[leg][1][0] * t;
        a[1] = walk[leg][0][1] + walk[leg][1][1] * t;
        b[0] = a[0] + walk[leg][1][0];
        b[1] = a[1] + walk[leg][1][1];
        add_crease(&g, lattice_vertex(&l, a[0], a[1], kc), lattice_vertex(&l, b[0], b[1], kc),
                   2.0f);
    }
    /* An infinitely sharp crease on +Z near the (n,n,n) corner. */
    for (int i = n > 13 ? n - 12 : 1; i < n - 1; i++)
        add_crease(&g, lattice_vertex(&l, i, n - 6, n), lattice_vertex(&l, i + 1, n - 6, n),
                   PB_SHARPNESS_INFINITE);
    /* A fractional one on -Z. */
    for (int j = n / 4; j < 3 * n / 4; j++)
        add_crease(&g, lattice_vertex(&l, n / 2, j, 0), lattice_vertex(&l, n / 2, j + 1, 0), 1.5f);
    *out_seed_vertex = lattice_vertex(&l, n, n, n);

    pb_mesh_desc desc = {0};
    desc.vertex_count = g.vertex_count;
    desc.positions = g.positions;
    desc.face_count = g.face_count;
    desc.face_sizes = g.sizes;
    desc.face_vertices = g.verts;
    desc.crease_count = g.crease_count;
    desc.crease_vertices = g.crease_pairs;
    desc.crease_sharpness = g.crease_sharpness;
    pb_mesh *mesh = NULL;
    pb_error err;
    if (pb_mesh_create(&desc, &mesh, &err) != PB_OK)
        pb_bench_die("building the cube-sphere", &err);
    free(l.index);
    free(g.positions);
    free(g.sizes);
    free(g.verts);
    free(g.crease_pairs);
    free(g.crease_sharpness);
    return mesh;
}

/* ---- a patch of a mesh, as a separate mesh ----------------------------- */
#ifdef PB_BENCH_HAVE_OSD

typedef struct vertex_faces {
    uint32_t *offsets; /* vertex_count + 1 */
    uint32_t *faces;
} vertex_faces;

static vertex_faces build_vertex_faces(const pb_mesh *m)
{
    vertex_faces vf;
    vf.offsets = xcalloc(m->vertex_count + 1, sizeof(uint32_t));
    vf.faces = xcalloc(m->face_offsets[m->face_count], sizeof(uint32_t));
    for (size_t i = 0; i < m->face_offsets[m->face_count]; i++)
        vf.offsets[m->face_vertices[i] + 1]++;
    for (size_t v = 0; v < m->vertex_count; v++)
        vf.offsets[v + 1] += vf.offsets[v];
    uint32_t *fill = xcalloc(m->vertex_count, sizeof(uint32_t));
    for (size_t f = 0; f < m->face_count; f++)
        for (uint32_t i = m->face_offsets[f]; i < m->face_offsets[f + 1]; i++) {
            uint32_t v = m->face_vertices[i];
            vf.faces[vf.offsets[v] + fill[v]++] = (uint32_t)f;
        }
    free(fill);
    return vf;
}

static int face_has_edge(const pb_mesh *m, size_t f, uint32_t a, uint32_t b)
{
    uint32_t n = pb_mesh_face_size(m, f);
    const uint32_t *fv = m->face_vertices + m->face_offsets[f];
    for (uint32_t i = 0; i < n; i++) {
        uint32_t x = fv[i], y = fv[(i + 1) % n];
        if ((x == a && y == b) || (x == b && y == a))
            return 1;
    }
    return 0;
}

/* The `target` faces nearest `seed` (breadth first over shared vertices),
 * with the creases, corners and holes that stay on them. */
static pb_mesh *extract_patch(const pb_mesh *m, uint32_t seed, size_t target)
{
    vertex_faces vf = build_vertex_faces(m);
    unsigned char *queued = xcalloc(m->face_count, 1);
    uint32_t *queue = xcalloc(m->face_count, sizeof(uint32_t));
    size_t head = 0, tail = 0;
    for (uint32_t i = vf.offsets[seed]; i < vf.offsets[seed + 1]; i++)
        if (!queued[vf.faces[i]]) {
            queued[vf.faces[i]] = 1;
            queue[tail++] = vf.faces[i];
        }
    while (head < tail && head < target) {
        uint32_t f = queue[head++];
        for (uint32_t i = m->face_offsets[f]; i < m->face_offsets[f + 1]; i++) {
            uint32_t v = m->face_vertices[i];
            for (uint32_t j = vf.offsets[v]; j < vf.offsets[v + 1]; j++)
                if (!queued[vf.faces[j]]) {
                    queued[vf.faces[j]] = 1;
                    queue[tail++] = vf.faces[j];
                }
        }
    }
    size_t chosen = head < target ? tail : target;
    unsigned char *in = xcalloc(m->face_count, 1);
    for (size_t i = 0; i < chosen; i++)
        in[queue[i]] = 1;

    uint32_t *remap = xcalloc(m->vertex_count, sizeof(uint32_t));
    for (size_t v = 0; v < m->vertex_count; v++)
        remap[v] = UINT32_MAX;
    double *positions = xcalloc(3 * m->vertex_count, sizeof(double));
    uint32_t *sizes = xcalloc(m->face_count, sizeof(uint32_t));
    uint32_t *verts = xcalloc(m->face_offsets[m->face_count], sizeof(uint32_t));
    size_t vcount = 0, fcount = 0, icount = 0;
    uint32_t *hole_faces = xcalloc(m->hole_count + 1, sizeof(uint32_t));
    size_t hcount = 0, hole_at = 0;
    for (size_t f = 0; f < m->face_count; f++) {
        int is_hole = 0;
        while (hole_at < m->hole_count && m->hole_faces[hole_at] < f)
            hole_at++;
        if (hole_at < m->hole_count && m->hole_faces[hole_at] == f)
            is_hole = 1;
        if (!in[f])
            continue;
        if (is_hole)
            hole_faces[hcount++] = (uint32_t)fcount;
        sizes[fcount++] = pb_mesh_face_size(m, f);
        for (uint32_t i = m->face_offsets[f]; i < m->face_offsets[f + 1]; i++) {
            uint32_t v = m->face_vertices[i];
            if (remap[v] == UINT32_MAX) {
                memcpy(&positions[3 * vcount], &m->positions[3 * v], 3 * sizeof(double));
                remap[v] = (uint32_t)vcount++;
            }
            verts[icount++] = remap[v];
        }
    }
    uint32_t *crease_pairs = xcalloc(2 * m->crease_count + 2, sizeof(uint32_t));
    float *crease_sharpness = xcalloc(m->crease_count + 1, sizeof(float));
    size_t ccount = 0;
    for (size_t c = 0; c < m->crease_count; c++) {
        uint32_t a = m->crease_vertices[2 * c], b = m->crease_vertices[2 * c + 1];
        if (remap[a] == UINT32_MAX || remap[b] == UINT32_MAX)
            continue;
        int kept = 0;
        for (uint32_t j = vf.offsets[a]; j < vf.offsets[a + 1] && !kept; j++)
            kept = in[vf.faces[j]] && face_has_edge(m, vf.faces[j], a, b);
        if (!kept)
            continue;
        crease_pairs[2 * ccount] = remap[a];
        crease_pairs[2 * ccount + 1] = remap[b];
        crease_sharpness[ccount++] = m->crease_sharpness[c];
    }
    uint32_t *corner_vertices = xcalloc(m->corner_count + 1, sizeof(uint32_t));
    float *corner_sharpness = xcalloc(m->corner_count + 1, sizeof(float));
    size_t kcount = 0;
    for (size_t c = 0; c < m->corner_count; c++)
        if (remap[m->corner_vertices[c]] != UINT32_MAX) {
            corner_vertices[kcount] = remap[m->corner_vertices[c]];
            corner_sharpness[kcount++] = m->corner_sharpness[c];
        }

    pb_mesh_desc desc = {0};
    desc.vertex_count = vcount;
    desc.positions = positions;
    desc.face_count = fcount;
    desc.face_sizes = sizes;
    desc.face_vertices = verts;
    desc.crease_count = ccount;
    desc.crease_vertices = crease_pairs;
    desc.crease_sharpness = crease_sharpness;
    desc.corner_count = kcount;
    desc.corner_vertices = corner_vertices;
    desc.corner_sharpness = corner_sharpness;
    desc.hole_count = hcount;
    desc.hole_faces = hole_faces;
    desc.settings = &m->settings;
    pb_mesh *patch = NULL;
    pb_error err;
    if (pb_mesh_create(&desc, &patch, &err) != PB_OK)
        pb_bench_die("extracting the patch", &err);
    free(vf.offsets);
    free(vf.faces);
    free(queued);
    free(queue);
    free(in);
    free(remap);
    free(positions);
    free(sizes);
    free(verts);
    free(hole_faces);
    free(crease_pairs);
    free(crease_sharpness);
    free(corner_vertices);
    free(corner_sharpness);
    return patch;
}
#endif

/* ---- a mesh under test --------------------------------------------------- */

typedef struct bench_set {
    const char *name;
    pb_mesh *mesh;
    pb_subdiv *subdiv;
    uint32_t *ptex; /* ptex faces that have a surface */
    size_t ptex_count;
    double create_s;  /* pb_subdiv_create */
    double create_mb; /* resident memory it added */
    double posed_s;   /* pb_subdiv_create_posed */
    double diagonal;
#ifdef PB_BENCH_HAVE_OSD
    osd_bfr *bfr;       /* Bfr with its default options: the timed reference */
    osd_bfr *bfr_exact; /* approximation level 10: the cross-check */
#endif
} bench_set;

static void set_init(bench_set *s, const char *name, pb_mesh *mesh, int with_osd)
{
    pb_error err;
    memset(s, 0, sizeof *s);
    s->name = name;
    s->mesh = mesh;
    double m0 = pb_bench_rss_mb(), t0 = pb_bench_wall_seconds();
    if (pb_subdiv_create(mesh, &s->subdiv, &err) != PB_OK)
        pb_bench_die("pb_subdiv_create", &err);
    s->create_s = pb_bench_wall_seconds() - t0;
    s->create_mb = pb_bench_rss_mb() - m0;
    /* Best of three more, and the per-pose rebuild a deforming mesh pays
     * (pb_subdiv_create_posed, here with the same positions). */
    s->posed_s = INFINITY;
    for (int r = 0; r < 3; r++) {
        pb_subdiv *again = NULL;
        t0 = pb_bench_wall_seconds();
        if (pb_subdiv_create(mesh, &again, &err) != PB_OK)
            pb_bench_die("pb_subdiv_create", &err);
        s->create_s = fmin(s->create_s, pb_bench_wall_seconds() - t0);
        pb_subdiv_destroy(again);
        t0 = pb_bench_wall_seconds();
        if (pb_subdiv_create_posed(s->subdiv, mesh->positions, mesh->vertex_count, &again, &err) !=
            PB_OK)
            pb_bench_die("pb_subdiv_create_posed", &err);
        s->posed_s = fmin(s->posed_s, pb_bench_wall_seconds() - t0);
        pb_subdiv_destroy(again);
    }
    size_t quads = pb_subdiv_quad_count(s->subdiv);
    s->ptex = xcalloc(quads, sizeof(uint32_t));
    for (uint32_t q = 0; q < quads; q++)
        if (pb_subdiv_ptex_has_surface(s->subdiv, q))
            s->ptex[s->ptex_count++] = q;
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t v = 0; v < mesh->vertex_count; v++)
        for (int c = 0; c < 3; c++) {
            lo[c] = fmin(lo[c], mesh->positions[3 * v + c]);
            hi[c] = fmax(hi[c], mesh->positions[3 * v + c]);
        }
    s->diagonal = sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                       (hi[2] - lo[2]) * (hi[2] - lo[2]));
#ifdef PB_BENCH_HAVE_OSD
    if (with_osd) {
        char message[256];
        s->bfr = osd_bfr_create(mesh, 0, message, sizeof message);
        s->bfr_exact = s->bfr ? osd_bfr_create(mesh, 10, message, sizeof message) : NULL;
        if (!s->bfr || !s->bfr_exact) {
            fprintf(stderr, "bench_dice: OpenSubdiv: %s\n", message);
            exit(1);
        }
    }
#else
    (void)with_osd;
#endif
}

static void set_free(bench_set *s)
{
#ifdef PB_BENCH_HAVE_OSD
    osd_bfr_destroy(s->bfr);
    osd_bfr_destroy(s->bfr_exact);
#endif
    pb_subdiv_destroy(s->subdiv);
    pb_mesh_destroy(s->mesh);
    free(s->ptex);
}

static void print_mesh(const bench_set *s)
{
    const pb_mesh *m = s->mesh;
    size_t *valence = xcalloc(m->vertex_count, sizeof(size_t));
    for (size_t i = 0; i < m->face_offsets[m->face_count]; i++)
        valence[m->face_vertices[i]]++;
    size_t hist[8] = {0}, faces_by_size[3] = {0};
    for (size_t v = 0; v < m->vertex_count; v++)
        hist[valence[v] < 7 ? valence[v] : 7]++;
    for (size_t f = 0; f < m->face_count; f++) {
        uint32_t n = pb_mesh_face_size(m, f);
        faces_by_size[n == 3 ? 0 : n == 4 ? 1 : 2]++;
    }
    printf("# mesh %s: control_faces=%zu (quads=%zu triangles=%zu other=%zu) vertices=%zu "
           "ptex_faces=%zu with_surface=%zu creases=%zu corners=%zu holes=%zu "
           "faces_per_vertex: 1-2=%zu 3=%zu 4=%zu 5=%zu 6=%zu 7+=%zu  pb_subdiv_create_s=%.3g "
           "pb_subdiv_create_mb=%.1f pb_subdiv_create_posed_s=%.3g\n",
           s->name, m->face_count, faces_by_size[1], faces_by_size[0], faces_by_size[2],
           m->vertex_count, pb_subdiv_quad_count(s->subdiv), s->ptex_count, m->crease_count,
           m->corner_count, m->hole_count, hist[1] + hist[2], hist[3], hist[4], hist[5], hist[6],
           hist[7], s->create_s, s->create_mb, s->posed_s);
    free(valence);
}

/* ---- our dicing, 1..T threads --------------------------------------------- */

typedef struct dice_job {
    const bench_set *set;
    uint32_t rate;
    pb_sample_mode mode;
    size_t chunk;
    atomic_size_t next;
    atomic_int failed;
} dice_job;

typedef struct worker {
    dice_job *job;
    pb_dice_workspace *workspace;
    pb_grid grid;
    double *storage;
    size_t points;
    double checksum;
    pb_result result;
    pb_error err;
    pthread_t thread;
} worker;

static void *worker_main(void *arg)
{
    worker *w = arg;
    dice_job *job = w->job;
    size_t per_face = pb_grid_point_count(job->rate, job->mode);
    for (;;) {
        size_t begin = atomic_fetch_add_explicit(&job->next, job->chunk, memory_order_relaxed);
        if (begin >= job->set->ptex_count ||
            atomic_load_explicit(&job->failed, memory_order_relaxed))
            break;
        size_t end =
            begin + job->chunk < job->set->ptex_count ? begin + job->chunk : job->set->ptex_count;
        for (size_t i = begin; i < end; i++) {
            w->result = pb_subdiv_dice(job->set->subdiv, job->set->ptex[i], job->rate, job->mode,
                                       w->workspace, &w->grid, &w->err);
            if (w->result != PB_OK) {
                atomic_store(&job->failed, 1);
                return NULL;
            }
            w->points += per_face;
            w->checksum += w->grid.P[0] + w->grid.N[per_face * 3 - 1];
        }
    }
    return NULL;
}

static worker workers[MAX_THREADS];
static volatile double sink;
static double last_cpu_s; /* CPU time of the last run_ours() */

static void workers_init(int threads, uint32_t max_rate)
{
    size_t n = 3 * pb_grid_point_count(max_rate, PB_SAMPLE_VERTICES);
    for (int t = 0; t < threads; t++) {
        pb_error err;
        if (pb_dice_workspace_create(&workers[t].workspace, &err) != PB_OK)
            pb_bench_die("pb_dice_workspace_create", &err);
        workers[t].storage = xcalloc(4 * n, sizeof(double));
        workers[t].grid.P = workers[t].storage;
        workers[t].grid.dPdu = workers[t].storage + n;
        workers[t].grid.dPdv = workers[t].storage + 2 * n;
        workers[t].grid.N = workers[t].storage + 3 * n;
    }
}

/* Dices every ptex face of `set`; returns the wall time, points in *points. */
static double run_ours(const bench_set *set, uint32_t rate, pb_sample_mode mode, int threads,
                       size_t *points)
{
    dice_job job;
    job.set = set;
    job.rate = rate;
    job.mode = mode;
    /* Chunks of ~4k points keep the counter off the profile at low rates. */
    size_t per_face = pb_grid_point_count(rate, mode);
    job.chunk = per_face >= 4096 ? 1 : 4096 / per_face;
    atomic_init(&job.next, 0);
    atomic_init(&job.failed, 0);
    for (int t = 0; t < threads; t++) {
        workers[t].job = &job;
        workers[t].points = 0;
        workers[t].result = PB_OK;
    }
    double c0 = pb_bench_process_cpu_seconds(), t0 = pb_bench_wall_seconds();
    for (int t = 1; t < threads; t++)
        if (pthread_create(&workers[t].thread, NULL, worker_main, &workers[t]) != 0) {
            fprintf(stderr, "bench_dice: pthread_create failed\n");
            exit(1);
        }
    worker_main(&workers[0]);
    for (int t = 1; t < threads; t++)
        pthread_join(workers[t].thread, NULL);
    double elapsed = pb_bench_wall_seconds() - t0;
    last_cpu_s = pb_bench_process_cpu_seconds() - c0;
    *points = 0;
    for (int t = 0; t < threads; t++) {
        if (workers[t].result != PB_OK)
            pb_bench_die("pb_subdiv_dice", &workers[t].err);
        *points += workers[t].points;
        sink += workers[t].checksum;
    }
    return elapsed;
}

/* ---- measurements ----------------------------------------------------------- */

typedef struct options {
    const char *mesh_path;
    int grid;
    int levels[MAX_LEVELS];
    int level_count;
    int repeat;
    int threads;
    double osd_max_faces;
    int patch_divisor;
    int no_osd;
} options;

static const char *mode_name(pb_sample_mode mode)
{
    return mode == PB_SAMPLE_VERTICES ? "vertices" : "centers";
}

/* Our dicing alone (no reference run on this set). */
static void measure_ours_only(const bench_set *set, int level, const options *o, const char *why)
{
    uint32_t rate = 1u << level;
    for (int m = 0; m < 2; m++) {
        pb_sample_mode mode = m ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
        double t1[MAX_REPEAT], tn[MAX_REPEAT], c1[MAX_REPEAT], cn[MAX_REPEAT];
        size_t points = 0;
        for (int r = 0; r < o->repeat; r++) {
            t1[r] = run_ours(set, rate, mode, 1, &points);
            c1[r] = last_cpu_s;
            tn[r] = o->threads > 1 ? run_ours(set, rate, mode, o->threads, &points) : t1[r];
            cn[r] = o->threads > 1 ? last_cpu_s : c1[r];
        }
        double mps1 = points / pick_time(t1, o->repeat) / 1e6,
               mpsn = points / pick_time(tn, o->repeat) / 1e6;
        printf("level=%d mesh=%s mode=%s points=%zu ours_1t_mps=%.2f ours_%dt_mps=%.2f "
               "eff%d=%.2f cpu_ours_1t_mps=%.2f cpu_work%d=%.2f%s%s\n",
               level, set->name, mode_name(mode), points, mps1, o->threads, mpsn, o->threads,
               mpsn / (o->threads * mps1), points / pick_time(c1, o->repeat) / 1e6, o->threads,
               pick_time(c1, o->repeat) / pick_time(cn, o->repeat), *why ? " " : "", why);
        fflush(stdout);
    }
}

#ifdef PB_BENCH_HAVE_OSD
/* Bytes of resident memory per refined face measured on the largest uniform
 * refinement run so far, for the estimate printed when one is skipped. */
static double osd_bytes_per_face;

/* Faces OpenSubdiv's uniform refinement has at `level`. */
static double refined_face_count(const pb_mesh *m, int level)
{
    double total = 0.0, q = ldexp(1.0, 2 * level);
    for (size_t f = 0; f < m->face_count; f++) {
        uint32_t n = pb_mesh_face_size(m, f);
        total += n == 4 ? q : n * q / 4.0;
    }
    return total;
}

/* Largest |P_ours - P_bfr| (Bfr at approximation level 10) over every n-gon
 * sub-quad and a sample of the quads, over the bounding-box diagonal; the
 * worst point is reported so a mismatch can be looked at. */
typedef struct check_result {
    double error;
    size_t faces;
    uint32_t ptex, face_size;
    double u, v;
} check_result;

static check_result cross_check(const bench_set *set, uint32_t rate)
{
    check_result c = {0};
    size_t n = pb_grid_point_count(rate, PB_SAMPLE_VERTICES);
    double *ref = xcalloc(3 * n, sizeof(double));
    size_t step = set->ptex_count / 200 + 1;
    for (size_t i = 0; i < set->ptex_count; i++) {
        uint32_t face, quad, ptex = set->ptex[i];
        pb_error err;
        if (pb_subdiv_ptex_quad(set->subdiv, ptex, &face, &quad, &err) != PB_OK)
            pb_bench_die("pb_subdiv_ptex_quad", &err);
        if (i % step != 0 && pb_mesh_face_size(set->mesh, face) == 4)
            continue;
        if (pb_subdiv_dice(set->subdiv, ptex, rate, PB_SAMPLE_VERTICES, workers[0].workspace,
                           &workers[0].grid, &err) != PB_OK)
            pb_bench_die("pb_subdiv_dice", &err);
        if (osd_bfr_grid(set->bfr_exact, face, quad, rate, 1, ref) != n)
            continue;
        for (size_t k = 0; k < 3 * n; k++) {
            double e = fabs(workers[0].grid.P[k] - ref[k]);
            if (e > c.error) {
                c.error = e;
                c.ptex = ptex;
                c.face_size = pb_mesh_face_size(set->mesh, face);
                pb_grid_point_uv(rate, PB_SAMPLE_VERTICES, k / 3, &c.u, &c.v);
            }
        }
        c.faces++;
    }
    free(ref);
    c.error /= set->diagonal;
    return c;
}

/* Ours and both references on `set`, interleaved repeat by repeat. */
static void measure_compared(const bench_set *set, int level, const options *o)
{
    uint32_t rate = 1u << level;
    double t1[2][MAX_REPEAT], tn[2][MAX_REPEAT], tb[2][MAX_REPEAT];
    double c1[2][MAX_REPEAT], cn[2][MAX_REPEAT], cb[2][MAX_REPEAT], cu_tot[MAX_REPEAT],
        cu_pv[MAX_REPEAT];
    double u_cre[MAX_REPEAT], u_ref[MAX_REPEAT], u_int[MAX_REPEAT], u_lim[MAX_REPEAT],
        u_tot[MAX_REPEAT];
    double u_pv[MAX_REPEAT];
    size_t points[2] = {0, 0}, bfr_points[2] = {0, 0};
    osd_uniform_result uni = {0};
    double rss_mb = 0.0; /* the first run's: later ones reuse heap the allocator kept */
    for (int r = 0; r < o->repeat; r++) {
        for (int m = 0; m < 2; m++) {
            pb_sample_mode mode = m ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
            t1[m][r] = run_ours(set, rate, mode, 1, &points[m]);
            c1[m][r] = last_cpu_s;
            tn[m][r] =
                o->threads > 1 ? run_ours(set, rate, mode, o->threads, &points[m]) : t1[m][r];
            cn[m][r] = o->threads > 1 ? last_cpu_s : c1[m][r];
            osd_bfr_result b;
            osd_bfr_run(set->bfr, rate, m, &b);
            tb[m][r] = b.seconds;
            cb[m][r] = b.cpu_s;
            bfr_points[m] = b.points;
            sink += b.checksum;
        }
        char message[256];
        if (osd_run_uniform(set->mesh, level, &uni, message, sizeof message) != 0) {
            fprintf(stderr, "bench_dice: OpenSubdiv uniform: %s\n", message);
            exit(1);
        }
        rss_mb = fmax(rss_mb, uni.rss_mb);
        u_cre[r] = uni.create_s;
        u_ref[r] = uni.refine_s;
        u_int[r] = uni.interpolate_s;
        u_lim[r] = uni.limit_s;
        u_pv[r] = uni.interpolate_s + uni.limit_s;
        u_tot[r] = uni.create_s + uni.refine_s + u_pv[r];
        cu_pv[r] = uni.primvar_cpu_s;
        cu_tot[r] = uni.refine_cpu_s + uni.primvar_cpu_s;
        sink += uni.checksum;
    }
    double bpf = rss_mb * 1024.0 * 1024.0 / (double)uni.refined_faces;
    if (uni.refined_faces > 1000000 || osd_bytes_per_face == 0.0)
        osd_bytes_per_face = bpf;

    for (int m = 0; m < 2; m++) {
        pb_sample_mode mode = m ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
        double mps1 = points[m] / pick_time(t1[m], o->repeat) / 1e6;
        double mpsn = points[m] / pick_time(tn[m], o->repeat) / 1e6;
        double bfr = bfr_points[m] / pick_time(tb[m], o->repeat) / 1e6;
        printf("level=%d mesh=%s mode=%s points=%zu ours_1t_mps=%.2f ours_%dt_mps=%.2f eff%d=%.2f",
               level, set->name, mode_name(mode), points[m], mps1, o->threads, mpsn, o->threads,
               mpsn / (o->threads * mps1));
        if (mode == PB_SAMPLE_VERTICES) {
            /* Grid-equivalent: the same point count as our vertices mode. */
            double uni_mps = points[m] / pick_time(u_tot, o->repeat) / 1e6;
            double pv_mps = points[m] / pick_time(u_pv, o->repeat) / 1e6;
            printf(" osd_uniform_mps=%.2f ratio_uniform=%.2f osd_uniform_primvar_mps=%.2f "
                   "ratio_uniform_primvar=%.2f",
                   uni_mps, mps1 / uni_mps, pv_mps, mps1 / pv_mps);
        }
        printf(" osd_bfr_mps=%.2f ratio_bfr=%.2f\n", bfr, mps1 / bfr);
        /* The same ratios from CPU time, one thread each. */
        double cpu1 = points[m] / pick_time(c1[m], o->repeat) / 1e6;
        double cpub = bfr_points[m] / pick_time(cb[m], o->repeat) / 1e6;
        printf("#   cpu_time level=%d mesh=%s mode=%s: ours_1t_mps=%.2f cpu_work%d=%.2f", level,
               set->name, mode_name(mode), cpu1, o->threads,
               pick_time(c1[m], o->repeat) / pick_time(cn[m], o->repeat));
        if (mode == PB_SAMPLE_VERTICES) {
            double uni_mps = points[m] / pick_time(cu_tot, o->repeat) / 1e6;
            double pv_mps = points[m] / pick_time(cu_pv, o->repeat) / 1e6;
            printf(" osd_uniform_mps=%.2f ratio_uniform=%.2f osd_uniform_primvar_mps=%.2f "
                   "ratio_uniform_primvar=%.2f",
                   uni_mps, cpu1 / uni_mps, pv_mps, cpu1 / pv_mps);
        }
        printf(" osd_bfr_mps=%.2f ratio_bfr=%.2f\n", cpub, cpu1 / cpub);
        if (bfr_points[m] != points[m])
            printf("#   note: Bfr evaluated %zu points, ours %zu\n", bfr_points[m], points[m]);
    }
    printf("#   osd_uniform level=%d mesh=%s: create_s=%.4f refine_s=%.4f interpolate_s=%.4f "
           "limit_s=%.4f "
           "total_s=%.4f refined_faces=%zu unique_vertices=%zu unique_mps=%.2f "
           "rss_mb=%.0f bytes_per_refined_face=%.0f\n",
           level, set->name, pick_time(u_cre, o->repeat), pick_time(u_ref, o->repeat),
           pick_time(u_int, o->repeat), pick_time(u_lim, o->repeat), pick_time(u_tot, o->repeat),
           uni.refined_faces, uni.unique_vertices,
           uni.unique_vertices / pick_time(u_tot, o->repeat) / 1e6, rss_mb, bpf);
    uint32_t check_rate = rate < 32 ? rate : 32;
    check_result c = cross_check(set, check_rate);
    printf("#   check mesh=%s rate=%u: max |P_ours - P_bfr10| / bbox diagonal = %.3g over %zu ptex "
           "faces (all n-gon sub-quads, a sample of quads); worst at ptex %u (%u-sided face) "
           "u=%g v=%g\n",
           set->name, check_rate, c.error, c.faces, c.ptex, c.face_size, c.u, c.v);
    fflush(stdout);
}
#endif

static int parse_levels(const char *s, options *o)
{
    o->level_count = 0;
    while (*s) {
        char *end;
        long v = strtol(s, &end, 10);
        if (end == s || v < 0 || v > 11 || o->level_count == MAX_LEVELS)
            return 0;
        o->levels[o->level_count++] = (int)v;
        s = *end == ',' ? end + 1 : end;
        if (end == s && *s)
            return 0;
    }
    return o->level_count > 0;
}

static void usage(FILE *f)
{
    fprintf(
        f, "usage: bench_dice [options]\n"
           "  --mesh FILE.obj    bench this control mesh instead of the built-in cube-sphere\n"
           "  --grid N           cube-sphere with 6*N*N quads (default 41: 10,086 quads + splits)\n"
           "  --levels 3,5,7     dicing levels (grid rate 2^K; default 3,5,7)\n"
           "  --repeat R         runs per measurement (default 3)\n"
           "  --median           print the median of the runs (default: the best)\n"
           "  --threads T        the parallel run's thread count (default 2)\n"
           "  --osd-max-faces F  largest uniform refinement run on the whole mesh (default 4e7\n"
           "                     refined faces); above it the comparison runs on a patch\n"
           "  --patch-divisor D  the patch holds 1/D of the faces (default 16)\n"
           "  --no-osd           skip the OpenSubdiv references\n");
}

int main(int argc, char **argv)
{
    pb_bench_set_program("bench_dice");
    options o = {NULL, 41, {3, 5, 7}, 3, 3, 2, 4e7, 16, 0};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(a, "--median")) {
            use_median = 1;
        } else if (!strcmp(a, "--no-osd")) {
            o.no_osd = 1;
        } else if (v && !strcmp(a, "--mesh")) {
            o.mesh_path = v, i++;
        } else if (v && !strcmp(a, "--grid")) {
            o.grid = (int)pb_bench_option_long(a, v, 8, 1000), i++;
        } else if (v && !strcmp(a, "--levels")) {
            if (!parse_levels(v, &o))
                pb_bench_usage_error("--levels: '%s' is not a list of levels 0..11 (3,5,7)", v);
            i++;
        } else if (v && !strcmp(a, "--repeat")) {
            o.repeat = (int)pb_bench_option_long(a, v, 1, MAX_REPEAT), i++;
        } else if (v && !strcmp(a, "--threads")) {
            o.threads = (int)pb_bench_option_long(a, v, 1, MAX_THREADS), i++;
        } else if (v && !strcmp(a, "--osd-max-faces")) {
            o.osd_max_faces = pb_bench_option_double(a, v, 0.0, 1e15), i++;
        } else if (v && !strcmp(a, "--patch-divisor")) {
            o.patch_divisor = (int)pb_bench_option_long(a, v, 1, 1000000), i++;
        } else {
            fprintf(stderr, "bench_dice: unknown or incomplete option '%s'\n", a);
            usage(stderr);
            return 2;
        }
    }
    int with_osd = 0;
#ifdef PB_BENCH_HAVE_OSD
    with_osd = !o.no_osd;
#endif

    char cpu[256] = "unknown";
    FILE *info = fopen("/proc/cpuinfo", "r");
    if (info) {
        char line[512];
        while (fgets(line, sizeof line, info))
            if (!strncmp(line, "model name", 10) && strchr(line, ':')) {
                snprintf(cpu, sizeof cpu, "%s", strchr(line, ':') + 2);
                cpu[strcspn(cpu, "\n")] = 0;
                break;
            }
        fclose(info);
    }
    printf("# bench_dice: paintbake %s, nproc=%ld, cpu=\"%s\", threads=%d, repeat=%d (%s)\n",
           pb_version_string(), sysconf(_SC_NPROCESSORS_ONLN), cpu, o.threads, o.repeat,
           use_median ? "median" : "best");
#ifdef PB_BENCH_HAVE_OSD
    if (with_osd)
        printf("# reference: OpenSubdiv %d.%d.%d, one thread; mps = millions of points per second, "
               "ratio = ours_1t / osd\n",
               osd_version_number() / 10000, osd_version_number() / 100 % 100,
               osd_version_number() % 100);
    else
        printf("# reference: skipped (--no-osd)\n");
#else
    printf("# reference: OpenSubdiv not found at build time, ours only\n");
#endif

    pb_mesh *mesh = NULL;
    uint32_t seed = 0;
    if (o.mesh_path) {
        pb_error err;
        if (pb_mesh_read_obj(o.mesh_path, NULL, &mesh, &err) != PB_OK)
            pb_bench_die("reading the mesh", &err);
        /* The patch grows from the first vertex of valence other than 4. */
        size_t *valence = xcalloc(mesh->vertex_count, sizeof(size_t));
        for (size_t i = 0; i < mesh->face_offsets[mesh->face_count]; i++)
            valence[mesh->face_vertices[i]]++;
        for (size_t v = 0; v < mesh->vertex_count; v++)
            if (valence[v] >= 3 && valence[v] != 4) {
                seed = (uint32_t)v;
                break;
            }
        free(valence);
    } else {
        mesh = build_cube_sphere(o.grid, &seed);
    }
    bench_set full, patch;
    int have_patch = 0;
    set_init(&full, "full", mesh, with_osd);
    print_mesh(&full);

    uint32_t max_rate = 1;
    for (int l = 0; l < o.level_count; l++)
        if ((1u << o.levels[l]) > max_rate)
            max_rate = 1u << o.levels[l];
    workers_init(o.threads, max_rate);

    for (int l = 0; l < o.level_count; l++) {
        int level = o.levels[l];
        if (!with_osd) {
            measure_ours_only(&full, level, &o, "");
            continue;
        }
#ifdef PB_BENCH_HAVE_OSD
        double refined = refined_face_count(full.mesh, level);
        if (refined <= o.osd_max_faces) {
            measure_compared(&full, level, &o);
            continue;
        }
        char why[256];
        if (osd_bytes_per_face > 0.0)
            snprintf(why, sizeof why,
                     "osd=skipped (uniform refinement to level %d: %.0f refined faces, ~%.3g GB "
                     "estimated at %.0f bytes/face measured on a smaller run)",
                     level, refined, refined * osd_bytes_per_face / 1e9, osd_bytes_per_face);
        else
            snprintf(why, sizeof why,
                     "osd=skipped (uniform refinement to level %d: %.0f refined faces)", level,
                     refined);
        measure_ours_only(&full, level, &o, why);
        if (!have_patch) {
            size_t target = full.mesh->face_count / (size_t)o.patch_divisor;
            set_init(&patch, "patch", extract_patch(full.mesh, seed, target ? target : 1),
                     with_osd);
            have_patch = 1;
            printf(
                "# patch: the %zu control faces nearest vertex %u (breadth first), as a separate "
                "open mesh, so uniform refinement fits in memory\n",
                patch.mesh->face_count, seed);
            print_mesh(&patch);
        }
        measure_compared(&patch, level, &o);
#endif
    }
    if (have_patch)
        set_free(&patch);
    set_free(&full);
    for (int t = 0; t < o.threads; t++) {
        pb_dice_workspace_destroy(workers[t].workspace);
        free(workers[t].storage);
    }
    return sink == 12345.0 ? 1 : 0;
}
