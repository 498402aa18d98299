/* Dicing cost at hubs: one n-gon of many sides, a vertex of many faces.
 *
 * Every ptex face around such a hub used to rebuild and refine the hub's
 * whole neighbourhood, so dicing took the square of its size: a face of
 * 10,000 vertices 74 s at rate 1, a vertex of valence 3,000 13 s
 * (RelWithDebInfo).  The hub's refined neighbourhood is now built once per
 * level and shared (src/subdiv/hub.h): about 0.7 s and 0.2 s.  The ctest
 * TIMEOUTs (30 s and 6 s, tests/subdiv/CMakeLists.txt) sit far below the old
 * times and far above the new ones, so a return of the quadratic cost fails.
 * The values are checked against the meshes' symmetry: each mesh is invariant
 * under the rotation by one face about the z axis, so ptex face k's sample is
 * that of face 0 rotated k times, and the planar n-gon's limit surface is
 * the plane z = 0 with normal +z.  (OpenSubdiv agrees on the same meshes at
 * 1,000 sides or faces within osd_compare's tolerances.) */
#include "paintbake/mesh.h"
#include "paintbake/subdiv.h"
#include "test_util.h"

#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

typedef struct diced {
    size_t count; /* ptex faces, one sample each */
    double *P, *N;
} diced;

static void point_on_circle(double *p, double radius, double angle, double z)
{
    p[0] = radius * cos(angle);
    p[1] = radius * sin(angle);
    p[2] = z;
}

/* A mesh, its surface and a dice workspace; w is NULL if any failed. */
typedef struct opened {
    pb_mesh *mesh;
    pb_subdiv *s;
    pb_dice_workspace *w;
} opened;

static opened open_surface(const pb_mesh_desc *desc)
{
    opened o = {NULL, NULL, NULL};
    pb_error err = {0};
    PB_CHECK(pb_mesh_create(desc, &o.mesh, &err) == PB_OK);
    PB_CHECK(o.mesh && pb_subdiv_create(o.mesh, &o.s, &err) == PB_OK);
    PB_CHECK(o.s && pb_dice_workspace_create(&o.w, &err) == PB_OK);
    return o;
}

static void close_surface(opened *o)
{
    pb_dice_workspace_destroy(o->w);
    pb_subdiv_destroy(o->s);
    pb_mesh_destroy(o->mesh);
}

/* One n-gon on the unit circle in the plane z = 0. */
typedef struct circle_gon {
    double *pos;
    uint32_t *verts, size;
    pb_mesh_desc desc;
} circle_gon;

static void circle_gon_make(circle_gon *g, uint32_t n)
{
    g->pos = malloc(sizeof(double) * 3 * n);
    g->verts = malloc(sizeof(uint32_t) * n);
    g->size = n;
    for (uint32_t i = 0; i < n; i++) {
        point_on_circle(g->pos + 3 * i, 1.0, 2.0 * M_PI * i / n, 0.0);
        g->verts[i] = i;
    }
    g->desc = (pb_mesh_desc){.vertex_count = n,
                             .positions = g->pos,
                             .face_count = 1,
                             .face_sizes = &g->size,
                             .face_vertices = g->verts};
}

static void circle_gon_free(circle_gon *g)
{
    free(g->pos);
    free(g->verts);
}

/* Dices every ptex face of the mesh at rate 1 (its centre). */
static diced dice_mesh(const pb_mesh_desc *desc)
{
    diced d = {0, NULL, NULL};
    opened o = open_surface(desc);
    pb_subdiv *s = o.s;
    pb_dice_workspace *w = o.w;
    pb_error err = {0};
    if (!w) {
        close_surface(&o);
        return d;
    }
    d.count = pb_subdiv_quad_count(s);
    d.P = calloc(3 * d.count, sizeof(double));
    d.N = calloc(3 * d.count, sizeof(double));
    for (size_t q = 0; q < d.count; q++) {
        pb_grid grid = {.P = d.P + 3 * q, .N = d.N + 3 * q};
        pb_result r = pb_subdiv_dice(s, (uint32_t)q, 1, PB_SAMPLE_CENTERS, w, &grid, &err);
        if (r != PB_OK) {
            fprintf(stderr, "ptex %zu: %s\n", q, err.message);
            PB_CHECK(r == PB_OK);
            break;
        }
    }
    close_surface(&o);
    return d;
}

/* Sample `index` equals sample `index % period` turned by `index / period`
 * steps of `step` radians about z; returns the largest deviation. */
static double symmetry_error(const double *P, size_t count, size_t period, double step)
{
    double worst = 0.0;
    for (size_t i = period; i < count; i++) {
        const double *p0 = P + 3 * (i % period), *p = P + 3 * i;
        size_t turns = i / period;
        double a = step * (double)turns, c = cos(a), s = sin(a);
        double x = c * p0[0] - s * p0[1], y = s * p0[0] + c * p0[1];
        worst = fmax(worst, fmax(fabs(x - p[0]), fmax(fabs(y - p[1]), fabs(p0[2] - p[2]))));
    }
    return worst;
}

PB_TEST(ngon_10000_linear)
{
    enum { N = 10000 };
    circle_gon g;
    circle_gon_make(&g, N);
    diced d = dice_mesh(&g.desc);
    PB_CHECK(d.count == N);
    if (d.count == N) {
        PB_CHECK(symmetry_error(d.P, N, 1, 2.0 * M_PI / N) < 1e-9);
        double worst_z = 0.0, worst_n = 0.0, r0 = hypot(d.P[0], d.P[1]);
        for (size_t i = 0; i < N; i++) {
            worst_z = fmax(worst_z, fabs(d.P[3 * i + 2]));
            worst_n = fmax(worst_n, fabs(d.N[3 * i + 2] - 1.0));
        }
        PB_CHECK(worst_z < 1e-12);
        PB_CHECK(worst_n < 1e-9);
        /* The centre of a sub-quad lies inside the polygon, off its rim. */
        PB_CHECK(r0 > 0.3 && r0 < 1.0);
    }
    free(d.P);
    free(d.N);
    circle_gon_free(&g);
}

/* A closed fan of `n` faces around the hub, vertex 0: quads (hub, a_i, b_i,
 * a_i+1) or triangles (hub, a_i, a_i+1), the hub at (0, 0, 0.3), a_i on the
 * circle of radius 1 and b_i of 1.5 in the plane z = 0. */
typedef struct fan_mesh {
    double *pos;
    uint32_t *sizes, *verts;
    pb_mesh_desc desc;
} fan_mesh;

static void fan_mesh_make(fan_mesh *m, uint32_t n, int quads)
{
    uint32_t vcount = 1 + (quads ? 2 : 1) * n, per = quads ? 4 : 3;
    double *pos = m->pos = malloc(sizeof(double) * 3 * vcount);
    uint32_t *sizes = m->sizes = malloc(sizeof(uint32_t) * n);
    uint32_t *verts = m->verts = malloc(sizeof(uint32_t) * per * n);
    point_on_circle(pos, 0.0, 0.0, 0.3);
    for (uint32_t i = 0; i < n; i++) {
        point_on_circle(pos + 3 * (1 + i), 1.0, 2.0 * M_PI * i / n, 0.0);
        if (quads)
            point_on_circle(pos + 3 * (1 + n + i), 1.5, 2.0 * M_PI * (i + 0.5) / n, 0.0);
        uint32_t *f = verts + per * i;
        sizes[i] = per;
        f[0] = 0;
        f[1] = 1 + i;
        f[per - 1] = 1 + (i + 1) % n;
        if (quads)
            f[2] = 1 + n + i;
    }
    m->desc = (pb_mesh_desc){.vertex_count = vcount,
                             .positions = pos,
                             .face_count = n,
                             .face_sizes = sizes,
                             .face_vertices = verts};
}

static void fan_mesh_free(fan_mesh *m)
{
    free(m->pos);
    free(m->sizes);
    free(m->verts);
}

static void check_fan(uint32_t n, int quads)
{
    fan_mesh m;
    fan_mesh_make(&m, n, quads);
    diced d = dice_mesh(&m.desc);
    size_t period = quads ? 1 : 3;
    PB_CHECK(d.count == period * n);
    if (d.count == period * n) {
        PB_CHECK(symmetry_error(d.P, d.count, period, 2.0 * M_PI / n) < 1e-9);
        /* Below the raised hub, above the flat rim. */
        PB_CHECK(d.P[2] > 0.0 && d.P[2] < 0.3);
    }
    free(d.P);
    free(d.N);
    fan_mesh_free(&m);
}

PB_TEST(valence_3000_linear)
{
    check_fan(3000, 1);
    check_fan(3000, 0);
}

/* A closed cylinder of n side quads capped by two n-gons.  Each side quad
 * touches both caps, whose rings it used to hold and refine whole: 40 s at
 * n = 10,000.  The side quads start from the surface refined once now
 * (src/subdiv/big_face.h). */
PB_TEST(cylinder_10000_gon_caps_linear)
{
    enum { N = 10000 };
    double *pos = malloc(sizeof(double) * 3 * 2 * N);
    uint32_t *sizes = malloc(sizeof(uint32_t) * (N + 2));
    uint32_t *verts = malloc(sizeof(uint32_t) * 6 * N);
    for (uint32_t i = 0; i < N; i++) {
        point_on_circle(pos + 3 * i, 1.0, 2.0 * M_PI * i / N, 0.0);
        point_on_circle(pos + 3 * (N + i), 1.0, 2.0 * M_PI * i / N, 1.0);
        uint32_t *f = verts + 4 * i, j = (i + 1) % N;
        sizes[i] = 4;
        f[0] = i;
        f[1] = j;
        f[2] = N + j;
        f[3] = N + i;
        verts[4 * N + i] = N + i;     /* top cap, counter-clockwise from above */
        verts[5 * N + i] = N - 1 - i; /* bottom cap, from below */
    }
    sizes[N] = sizes[N + 1] = N;
    pb_mesh_desc desc = {.vertex_count = 2 * N,
                         .positions = pos,
                         .face_count = N + 2,
                         .face_sizes = sizes,
                         .face_vertices = verts};
    diced d = dice_mesh(&desc);
    PB_CHECK(d.count == 3 * (size_t)N);
    if (d.count == 3 * (size_t)N) {
        /* the side quads: one turn by 2 pi / N per face, half-way up */
        PB_CHECK(symmetry_error(d.P, N, 1, 2.0 * M_PI / N) < 1e-9);
        PB_CHECK(fabs(d.P[2] - 0.5) < 1e-9);
        /* the top cap's sub-quads, as the side's, and above the middle */
        PB_CHECK(symmetry_error(d.P + 3 * (size_t)N, N, 1, 2.0 * M_PI / N) < 1e-9);
        PB_CHECK(d.P[3 * (size_t)N + 2] > 0.5 && d.P[3 * (size_t)N + 2] < 1.0);
        /* the limit surface is symmetric about z = 0.5 */
        PB_CHECK(fabs(d.P[3 * (size_t)N + 2] + d.P[6 * (size_t)N + 2] - 1.0) < 1e-9);
    }
    free(d.P);
    free(d.N);
    free(pos);
    free(sizes);
    free(verts);
}

/* A fan of n triangles around a raised hub, its spokes semi-sharp creases,
 * ringed by n quads, under Chaikin's crease rule: every face's two rings
 * (which Chaikin's rule needs) hold the hub's whole fan, so each face used
 * to copy and refine it: over 120 s at n = 4,000, about a minute at 3,000.
 * Such faces share the hub's neighbourhood now (src/subdiv/hub.h, near). */
/* A fan of n triangles around the hub (0, 0, 0.3), spokes creased at
 * sharpness 2 with Chaikin's rule, in a ring of n quads out to radius 2. */
typedef struct chaikin_fan {
    double *pos;
    uint32_t *sizes, *verts, *crease;
    float *sharp;
    pb_mesh_settings settings;
    pb_mesh_desc desc;
} chaikin_fan;

static void chaikin_fan_make(chaikin_fan *m, uint32_t n)
{
    uint32_t vcount = 1 + 2 * n;
    double *pos = m->pos = malloc(sizeof(double) * 3 * vcount);
    uint32_t *sizes = m->sizes = malloc(sizeof(uint32_t) * 2 * n);
    uint32_t *verts = m->verts = malloc(sizeof(uint32_t) * 7 * n);
    uint32_t *crease = m->crease = malloc(sizeof(uint32_t) * 2 * n);
    float *sharp = m->sharp = malloc(sizeof(float) * n);
    point_on_circle(pos, 0.0, 0.0, 0.3);
    for (uint32_t i = 0; i < n; i++) {
        uint32_t j = (i + 1) % n;
        point_on_circle(pos + 3 * (1 + i), 1.0, 2.0 * M_PI * i / n, 0.0);
        point_on_circle(pos + 3 * (1 + n + i), 2.0, 2.0 * M_PI * i / n, -0.2);
        uint32_t *t = verts + 3 * i, *q = verts + 3 * n + 4 * i;
        sizes[i] = 3;
        sizes[n + i] = 4;
        t[0] = 0;
        t[1] = 1 + i;
        t[2] = 1 + j;
        q[0] = 1 + i;
        q[1] = 1 + n + i;
        q[2] = 1 + n + j;
        q[3] = 1 + j;
        crease[2 * i] = 0;
        crease[2 * i + 1] = 1 + i;
        sharp[i] = 2.0f;
    }
    m->settings = pb_mesh_settings_default();
    m->settings.crease_method = PB_CREASE_CHAIKIN;
    m->desc = (pb_mesh_desc){.vertex_count = vcount,
                             .positions = pos,
                             .face_count = 2 * n,
                             .face_sizes = sizes,
                             .face_vertices = verts,
                             .crease_count = n,
                             .crease_vertices = crease,
                             .crease_sharpness = sharp,
                             .settings = &m->settings};
}

static void chaikin_fan_free(chaikin_fan *m)
{
    free(m->pos);
    free(m->sizes);
    free(m->verts);
    free(m->crease);
    free(m->sharp);
}

PB_TEST(chaikin_fan_3000_linear)
{
    enum { N = 3000 };
    chaikin_fan m;
    chaikin_fan_make(&m, N);
    diced d = dice_mesh(&m.desc);
    PB_CHECK(d.count == 4 * (size_t)N);
    if (d.count == 4 * (size_t)N) {
        /* three sub-quads per triangle, then one per quad, each set turning
         * by 2 pi / N per face */
        PB_CHECK(symmetry_error(d.P, 3 * (size_t)N, 3, 2.0 * M_PI / N) < 1e-9);
        PB_CHECK(symmetry_error(d.P + 9 * (size_t)N, N, 1, 2.0 * M_PI / N) < 1e-9);
        /* below the hub, above the outer rim */
        PB_CHECK(d.P[2] > 0.0 && d.P[2] < 0.3);
        PB_CHECK(d.P[9 * (size_t)N + 2] > -0.2 && d.P[9 * (size_t)N + 2] < 0.0);
    }
    free(d.P);
    free(d.N);
    chaikin_fan_free(&m);
}

/* --vertices puts one sample of every ptex face on the hub.  Its limit masks
 * read the hub's whole fan, once per face around it (quadratic), and beyond
 * PB_MAX_FAN faces they gave up: the hub's own position and the face's edge
 * normal (here z = 0.3, a tangent along the spoke of length 1).  They are
 * read once per level now (src/subdiv/limit.h, pb_hub_limit).  On
 * fan_mesh's quads Sdc's masks give, at valence n, the limit z = 0.3 n / (n + 5),
 * and along the spoke to a_0 the tangent (2n + 1.5 n cos(t/2) / (4 l - 1))
 * / 12 x, t = 2 pi / n, l the subdominant eigenvalue (OpenSubdiv agrees on
 * such fans of 300 faces, the smooth hubs tested in tests/subdiv). */
PB_TEST(vertices_on_10000_valence_hub_linear)
{
    enum { N = 10000 };
    fan_mesh m;
    fan_mesh_make(&m, N, 1);
    opened o = open_surface(&m.desc);
    pb_error err = {0};
    /* the hub's sample (u, v) = (0, 0) of each face, with its derivatives */
    double *P = calloc(3 * (size_t)N, sizeof(double)), *du = calloc(3 * (size_t)N, sizeof(double));
    double *dv = calloc(3 * (size_t)N, sizeof(double)),
           *Nrm = calloc(3 * (size_t)N, sizeof(double));
    for (uint32_t q = 0; o.w && q < N; q++) {
        double gp[12], gu[12], gv[12], gn[12];
        pb_grid grid = {.P = gp, .dPdu = gu, .dPdv = gv, .N = gn};
        pb_result r = pb_subdiv_dice(o.s, q, 1, PB_SAMPLE_VERTICES, o.w, &grid, &err);
        PB_CHECK(r == PB_OK);
        if (r != PB_OK)
            break;
        memcpy(P + 3 * q, gp, sizeof(double) * 3);
        memcpy(du + 3 * q, gu, sizeof(double) * 3);
        memcpy(dv + 3 * q, gv, sizeof(double) * 3);
        memcpy(Nrm + 3 * q, gn, sizeof(double) * 3);
    }
    double theta = 2.0 * M_PI / N;
    double lambda =
        5.0 / 16.0 + (cos(theta) + cos(0.5 * theta) * sqrt(2.0 * (9.0 + cos(theta)))) / 16.0;
    double tangent = (2.0 * N + 1.5 * N * cos(0.5 * theta) / (4.0 * lambda - 1.0)) / 12.0;
    double worst_p = 0.0, worst_n = 0.0;
    for (size_t i = 0; i < N; i++) {
        worst_p = fmax(
            worst_p, fmax(hypot(P[3 * i], P[3 * i + 1]), fabs(P[3 * i + 2] - 0.3 * N / (N + 5.0))));
        worst_n = fmax(worst_n, fabs(Nrm[3 * i + 2] - 1.0));
    }
    PB_CHECK(worst_p < 1e-12);
    PB_CHECK(worst_n < 1e-12);
    PB_CHECK(fabs(du[0] - tangent) < 1e-9 * tangent);
    PB_CHECK(fabs(du[1]) < 1e-9 * tangent && fabs(du[2]) < 1e-9 * tangent);
    /* every face's tangent pair is face 0's, turned with it */
    PB_CHECK(symmetry_error(du, N, 1, theta) < 1e-9 * tangent);
    PB_CHECK(symmetry_error(dv, N, 1, theta) < 1e-9 * tangent);
    fprintf(stderr, "hub: |P - limit| %.3g, |N - z| %.3g, |dPdu - tangent| %.3g (of %.6g)\n",
            worst_p, worst_n, fabs(du[0] - tangent), tangent);
    free(P);
    free(du);
    free(dv);
    free(Nrm);
    close_surface(&o);
    fan_mesh_free(&m);
}

static long peak_rss_kib(void)
{
    struct rusage u;
    getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss;
}

/* A 10,000-gon diced at rate 8: every ptex face goes down five levels of
 * the hub's shared neighbourhood (hub.h), each a constant times the fan,
 * kept until the last face.  The levels are built in a scratch arena now
 * and keep only their arrays, the refined ones only what extraction reads:
 * the peak resident memory added by dicing (one workspace) went from 276 MB
 * to 185 MB; the bound, 230 MB, lies between (resident memory does not
 * vary with the machine's load). */
PB_TEST(big_gon_rate_8_memory)
{
    enum { N = 10000, RATE = 8 };
    circle_gon g;
    circle_gon_make(&g, N);
    opened o = open_surface(&g.desc);
    pb_error err = {0};
    long before = peak_rss_kib();
    double gp[3 * RATE * RATE], gn[3 * RATE * RATE], worst = 0.0;
    for (uint32_t q = 0; o.w && q < N; q++) {
        pb_grid grid = {.P = gp, .N = gn};
        pb_result r = pb_subdiv_dice(o.s, q, RATE, PB_SAMPLE_CENTERS, o.w, &grid, &err);
        PB_CHECK(r == PB_OK);
        if (r != PB_OK)
            break;
        for (int i = 0; i < RATE * RATE; i++)
            worst = fmax(worst, fmax(fabs(gp[3 * i + 2]), fabs(gn[3 * i + 2] - 1.0)));
    }
    long grown_mb = (peak_rss_kib() - before) / 1024;
    fprintf(stderr, "dicing raised the peak resident memory by %ld MB\n", grown_mb);
    PB_CHECK(worst < 1e-9); /* the plane z = 0, normal +z */
    PB_CHECK(grown_mb < 230);
    close_surface(&o);
    circle_gon_free(&g);
}

/* The hub's levels are shared by the workspaces on it (src/subdiv/hub.c):
 * each workspace dices every ptex face of the surface at rate 8, two
 * threads at once, one going forwards and one backwards so that each builds
 * some of the levels the other reads, and a third workspace interleaved with
 * a fourth on one thread (a bake's shader and coverage).  Every grid must be
 * the same bits as one workspace's alone. */
enum { SHARED_RATE = 8, SHARED_POINTS = 3 * SHARED_RATE * SHARED_RATE };

typedef struct dice_pass {
    const pb_subdiv *s;
    size_t count;
    int backwards;
    double *P, *N; /* SHARED_POINTS per ptex face */
    int failed;
} dice_pass;

static void dice_one(dice_pass *d, pb_dice_workspace *w, size_t i)
{
    size_t q = d->backwards ? d->count - 1 - i : i;
    pb_grid grid = {.P = d->P + SHARED_POINTS * q, .N = d->N + SHARED_POINTS * q};
    pb_error err = {0};
    if (pb_subdiv_dice(d->s, (uint32_t)q, SHARED_RATE, PB_SAMPLE_CENTERS, w, &grid, &err) != PB_OK)
        d->failed = 1;
}

static void *dice_pass_run(void *arg)
{
    dice_pass *d = arg;
    pb_dice_workspace *w = NULL;
    pb_error err = {0};
    if (pb_dice_workspace_create(&w, &err) != PB_OK) {
        d->failed = 1;
        return NULL;
    }
    for (size_t i = 0; i < d->count; i++)
        dice_one(d, w, i);
    pb_dice_workspace_destroy(w);
    return NULL;
}

static void dice_pass_init(dice_pass *d, const pb_subdiv *s, int backwards)
{
    d->s = s;
    d->count = pb_subdiv_quad_count(s);
    d->backwards = backwards;
    d->P = calloc(SHARED_POINTS * d->count, sizeof(double));
    d->N = calloc(SHARED_POINTS * d->count, sizeof(double));
    d->failed = !d->P || !d->N;
}

static int same_bits(const dice_pass *a, const dice_pass *b)
{
    size_t n = SHARED_POINTS * a->count * sizeof(double);
    return !a->failed && !b->failed && memcmp(a->P, b->P, n) == 0 && memcmp(a->N, b->N, n) == 0;
}

static void check_shared_hub(const pb_mesh_desc *desc)
{
    opened o = open_surface(desc);
    if (!o.w) {
        close_surface(&o);
        return;
    }
    dice_pass alone, fwd, back, one, two;
    dice_pass_init(&alone, o.s, 0);
    dice_pass_run(&alone);
    dice_pass_init(&fwd, o.s, 0);
    dice_pass_init(&back, o.s, 1);
    pthread_t t;
    int started = pthread_create(&t, NULL, dice_pass_run, &back) == 0;
    PB_CHECK(started);
    dice_pass_run(&fwd);
    if (started)
        pthread_join(t, NULL);
    dice_pass_init(&one, o.s, 0);
    dice_pass_init(&two, o.s, 1);
    pb_dice_workspace *w2 = NULL;
    pb_error err = {0};
    PB_CHECK(pb_dice_workspace_create(&w2, &err) == PB_OK);
    for (size_t i = 0; w2 && i < one.count; i++) {
        dice_one(&one, o.w, i);
        dice_one(&two, w2, i);
    }
    pb_dice_workspace_destroy(w2);
    PB_CHECK(alone.count > 0 && !alone.failed);
    PB_CHECK(same_bits(&alone, &fwd));
    PB_CHECK(same_bits(&alone, &back));
    PB_CHECK(same_bits(&alone, &one));
    PB_CHECK(same_bits(&alone, &two));
    dice_pass *all[] = {&alone, &fwd, &back, &one, &two};
    for (size_t i = 0; i < sizeof all / sizeof all[0]; i++) {
        free(all[i]->P);
        free(all[i]->N);
    }
    close_surface(&o);
}

PB_TEST(shared_vertex_hub_same_bits)
{
    fan_mesh m;
    fan_mesh_make(&m, 300, 1);
    check_shared_hub(&m.desc);
    fan_mesh_free(&m);
    fan_mesh_make(&m, 300, 0); /* triangles: sub-quads on the hub */
    check_shared_hub(&m.desc);
    fan_mesh_free(&m);
}

/* Two rings (Chaikin creases): the faces beside the hub are evaluated in
 * the next level too (hub.h, `near`). */
PB_TEST(shared_chaikin_hub_same_bits)
{
    chaikin_fan m;
    chaikin_fan_make(&m, 300);
    check_shared_hub(&m.desc);
    chaikin_fan_free(&m);
}

PB_TEST(shared_ngon_hub_same_bits)
{
    circle_gon g;
    circle_gon_make(&g, 300);
    check_shared_hub(&g.desc);
    circle_gon_free(&g);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
