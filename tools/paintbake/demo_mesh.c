/* The demo character (demo_mesh.h), box-modelled in code.
 *
 * A tiny editable mesh (faces of up to 8 vertices, removable) supports the
 * three operations a modeller would use: a subdivided box, face extrusion
 * (the face is moved and scaled, four side quads join it to its old ring)
 * and poking a face into a fan of triangles.  The result is validated by
 * pb_mesh_create like any user mesh.  Poses come from a rig of smooth
 * weights on the rest position (shoulder, elbow, hip, knee, neck, waist), so
 * every pose has the rest topology exactly. */
#include "demo_mesh.h"

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_FACE 8

/* Coordinates are kept on a 1e-6 grid so that an OBJ printed with %.9g holds
 * them exactly: the scene read back from the files is the one painted. */
static double grid_round(double x)
{
    return round(x * 1e6) / 1e6;
}

typedef struct dface {
    uint32_t n; /* 0 = removed */
    uint32_t v[MAX_FACE];
} dface;

typedef struct builder {
    double *P;
    size_t nv, cap_v;
    dface *F;
    size_t nf, cap_f;
    uint32_t *crease; /* pairs */
    float *sharpness;
    size_t nc, cap_c;
    int failed;
} builder;

/* Grows *p to hold at least `need` elements, doubling from 64; 0 when out
 * of memory or on overflow (the array is then left as it was). */
static int grow(void **p, size_t *cap, size_t need, size_t elem)
{
    if (need <= *cap)
        return 1;
    size_t n = *cap ? *cap : 64;
    while (n < need) {
        if (n > SIZE_MAX / 2 / elem)
            return 0;
        n *= 2;
    }
    void *q = realloc(*p, n * elem);
    if (!q)
        return 0;
    *p = q;
    *cap = n;
    return 1;
}

static uint32_t add_vertex(builder *b, double x, double y, double z)
{
    if (!grow((void **)&b->P, &b->cap_v, 3 * (b->nv + 1), sizeof(double))) {
        b->failed = 1;
        return 0;
    }
    b->P[3 * b->nv] = x;
    b->P[3 * b->nv + 1] = y;
    b->P[3 * b->nv + 2] = z;
    return (uint32_t)b->nv++;
}

static uint32_t add_face(builder *b, uint32_t n, const uint32_t *v)
{
    if (!grow((void **)&b->F, &b->cap_f, b->nf + 1, sizeof(dface))) {
        b->failed = 1;
        return 0;
    }
    b->F[b->nf].n = n;
    memcpy(b->F[b->nf].v, v, n * sizeof(uint32_t));
    return (uint32_t)b->nf++;
}

static void add_crease(builder *b, uint32_t v0, uint32_t v1, float s)
{
    size_t cap = b->cap_c; /* one capacity (in creases) for both arrays */
    if (!grow((void **)&b->sharpness, &cap, b->nc + 1, sizeof(float)) ||
        !grow((void **)&b->crease, &b->cap_c, b->nc + 1, 2 * sizeof(uint32_t))) {
        b->failed = 1;
        return;
    }
    b->crease[2 * b->nc] = v0;
    b->crease[2 * b->nc + 1] = v1;
    b->sharpness[b->nc++] = s;
}

/* A box lo..hi with n[a] cells along each axis, outward faces.  lattice
 * receives the vertex of every surface lattice point, (n0+1)(n1+1)(n2+1)
 * entries indexed i + (n0+1)(j + (n1+1)k); side_base[2a+s] the first face of
 * side a (s = 0: min, 1: max), whose cell (ib, ic) along the axes b = a+1,
 * c = a+2 (mod 3) is face side_base + ib * n[c] + ic. */
static void box(builder *b, const double lo[3], const double hi[3], const uint32_t n[3],
                uint32_t *lattice, uint32_t side_base[6])
{
    const uint32_t sx = n[0] + 1, sy = n[1] + 1;
    for (uint32_t k = 0; k <= n[2]; k++)
        for (uint32_t j = 0; j <= n[1]; j++)
            for (uint32_t i = 0; i <= n[0]; i++) {
                int surface = i == 0 || i == n[0] || j == 0 || j == n[1] || k == 0 || k == n[2];
                lattice[i + sx * (j + sy * k)] =
                    surface ? add_vertex(b, lo[0] + (hi[0] - lo[0]) * i / n[0],
                                         lo[1] + (hi[1] - lo[1]) * j / n[1],
                                         lo[2] + (hi[2] - lo[2]) * k / n[2])
                            : UINT32_MAX;
            }
    for (int a = 0; a < 3; a++)
        for (int s = 0; s < 2; s++) {
            const int ab = (a + 1) % 3, ac = (a + 2) % 3;
            side_base[2 * a + s] = (uint32_t)b->nf;
            for (uint32_t ib = 0; ib < n[ab]; ib++)
                for (uint32_t ic = 0; ic < n[ac]; ic++) {
                    /* b x c = +a, so (b,c),(b+1,c),(b+1,c+1),(b,c+1) faces +a. */
                    static const uint32_t db[4] = {0, 1, 1, 0}, dc[4] = {0, 0, 1, 1};
                    uint32_t v[4];
                    for (int q = 0; q < 4; q++) {
                        int corner = s ? q : (4 - q) % 4;
                        uint32_t p[3];
                        p[a] = s ? n[a] : 0;
                        p[ab] = ib + db[corner];
                        p[ac] = ic + dc[corner];
                        v[q] = lattice[p[0] + sx * (p[1] + sy * p[2])];
                    }
                    add_face(b, 4, v);
                }
        }
}

/* Extrudes quad f: its new ring is centroid + scale * (v - centroid) +
 * offset; side quad i joins edge (v_i, v_i+1) to the new ring, written to
 * sides[i] (may be NULL).  Face f becomes the cap. */
static void extrude(builder *b, uint32_t f, const double offset[3], const double scale[3],
                    uint32_t sides[4])
{
    if (b->failed)
        return;
    uint32_t old[4], nw[4];
    memcpy(old, b->F[f].v, sizeof old);
    double c[3] = {0, 0, 0};
    for (int i = 0; i < 4; i++)
        for (int d = 0; d < 3; d++)
            c[d] += 0.25 * b->P[3 * old[i] + d];
    for (int i = 0; i < 4; i++) {
        double p[3];
        for (int d = 0; d < 3; d++)
            p[d] = c[d] + scale[d] * (b->P[3 * old[i] + d] - c[d]) + offset[d];
        nw[i] = add_vertex(b, p[0], p[1], p[2]);
    }
    if (b->failed)
        return;
    for (int i = 0; i < 4; i++) {
        uint32_t q[4] = {old[i], old[(i + 1) % 4], nw[(i + 1) % 4], nw[i]};
        uint32_t id = add_face(b, 4, q);
        if (sides)
            sides[i] = id;
    }
    memcpy(b->F[f].v, nw, sizeof nw);
}

static void face_normal(const builder *b, uint32_t f, double out[3])
{
    const dface *face = &b->F[f];
    out[0] = out[1] = out[2] = 0.0;
    for (uint32_t i = 0; i < face->n; i++) { /* Newell's method */
        const double *p = b->P + 3 * face->v[i], *q = b->P + 3 * face->v[(i + 1) % face->n];
        out[0] += (p[1] - q[1]) * (p[2] + q[2]);
        out[1] += (p[2] - q[2]) * (p[0] + q[0]);
        out[2] += (p[0] - q[0]) * (p[1] + q[1]);
    }
}

/* The one of four faces whose normal points most along dir. */
static uint32_t face_toward(const builder *b, const uint32_t faces[4], const double dir[3])
{
    uint32_t best = faces[0];
    double best_dot = -INFINITY;
    for (int i = 0; i < 4; i++) {
        double n[3];
        face_normal(b, faces[i], n);
        double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        double d = (n[0] * dir[0] + n[1] * dir[1] + n[2] * dir[2]) / (len > 0 ? len : 1);
        if (d > best_dot) {
            best_dot = d;
            best = faces[i];
        }
    }
    return best;
}

/* The face other than `not_face` that has the directed edge a -> b, and the
 * position of a in it; UINT32_MAX if none. */
static uint32_t face_with_edge(const builder *b, uint32_t a, uint32_t v, uint32_t not_face,
                               uint32_t *out_pos)
{
    for (uint32_t f = 0; f < b->nf; f++) {
        const dface *face = &b->F[f];
        if (f == not_face)
            continue;
        for (uint32_t i = 0; i < face->n; i++)
            if (face->v[i] == a && face->v[(i + 1) % face->n] == v) {
                *out_pos = i;
                return f;
            }
    }
    return UINT32_MAX;
}

/* Pokes quad f into four triangles around a vertex at its centroid +
 * offset, then merges the triangle on edge (v_k, v_k+1) with the face on
 * the other side of that edge: a pentagon when that face is a quad. */
static void poke_nose(builder *b, uint32_t f, const double offset[3], uint32_t k)
{
    if (b->failed)
        return;
    uint32_t v[4];
    memcpy(v, b->F[f].v, sizeof v);
    double c[3] = {0, 0, 0};
    for (int i = 0; i < 4; i++)
        for (int d = 0; d < 3; d++)
            c[d] += 0.25 * b->P[3 * v[i] + d];
    uint32_t tip = add_vertex(b, c[0] + offset[0], c[1] + offset[1], c[2] + offset[2]);
    uint32_t tri[4];
    for (uint32_t i = 0; i < 4; i++) {
        uint32_t t[3] = {v[i], v[(i + 1) % 4], tip};
        if (i == 0) {
            b->F[f].n = 3;
            memcpy(b->F[f].v, t, sizeof t);
            tri[0] = f;
        } else {
            tri[i] = add_face(b, 3, t);
        }
    }
    if (b->failed)
        return;
    /* The triangle has v_k -> v_k+1; its neighbour has v_k+1 -> v_k. */
    uint32_t pos = 0;
    uint32_t g = face_with_edge(b, v[(k + 1) % 4], v[k], tri[k], &pos);
    if (g == UINT32_MAX || b->F[g].n + 1 > MAX_FACE)
        return;
    dface *face = &b->F[g];
    memmove(face->v + pos + 2, face->v + pos + 1, (face->n - pos - 1) * sizeof(uint32_t));
    face->v[pos + 1] = tip;
    face->n++;
    b->F[tri[k]].n = 0;
}

static void add_crease_loop(builder *b, const uint32_t *v, size_t n, float s)
{
    for (size_t i = 0; i < n; i++)
        add_crease(b, v[i], v[(i + 1) % n], s);
}

static void build(builder *b)
{
    /* Torso: 3 x 3 x 1 cells, so legs hang from the outer bottom cells, the
     * neck rises from the middle top cell and arms leave the top side cells. */
    const double lo[3] = {-0.3, 0.9, -0.16}, hi[3] = {0.3, 1.5, 0.16};
    const uint32_t n[3] = {3, 3, 1};
    uint32_t lattice[4 * 4 * 2], side[6];
    box(b, lo, hi, n, lattice, side);
    if (b->failed)
        return;
    /* The waist: the lattice ring at j = 1, semi-sharp. */
    const uint32_t ring_ik[8][2] = {{0, 0}, {1, 0}, {2, 0}, {3, 0}, {3, 1}, {2, 1}, {1, 1}, {0, 1}};
    uint32_t waist[8];
    for (int i = 0; i < 8; i++)
        waist[i] = lattice[ring_ik[i][0] + 4 * (1 + 4 * ring_ik[i][1])];
    add_crease_loop(b, waist, 8, 2.0f);

    /* Head: neck, jaw, skull, crown (side y max, cell (z 0, x 1)). */
    const uint32_t head = side[3] + 1;
    static const double head_steps[4][6] = {
        {0, 0.06, 0, 0.8, 1, 0.6},
        {0, 0.06, 0.02, 1.8, 1, 1.5},
        {0, 0.26, 0, 1.05, 1, 1.05},
        {0, 0.06, -0.01, 0.6, 1, 0.6},
    };
    uint32_t skull_sides[4] = {0, 0, 0, 0};
    for (int s = 0; s < 4; s++)
        extrude(b, head, head_steps[s], head_steps[s] + 3, s == 2 ? skull_sides : NULL);
    if (b->failed)
        return;
    const double front[3] = {0, 0, 1};
    uint32_t face = face_toward(b, skull_sides, front);
    /* Merge the upper triangle (the edge nearest the crown) into the crown's
     * front side quad. */
    uint32_t top_edge = 0;
    double top_y = -INFINITY;
    for (uint32_t i = 0; i < 4; i++) {
        const dface *q = &b->F[face];
        double y = b->P[3 * q->v[i] + 1] + b->P[3 * q->v[(i + 1) % 4] + 1];
        if (y > top_y) {
            top_y = y;
            top_edge = i;
        }
    }
    const double nose[3] = {0, -0.03, 0.12};
    poke_nose(b, face, nose, top_edge);

    /* Arms: shoulder, upper arm, elbow, forearm, wrist, hand (side x, top
     * cell: (y 2, z 0)). */
    static const double arm_steps[6][6] = {
        {0.08, 0, 0, 1, 0.85, 0.7},  {0.30, -0.01, 0, 1, 0.8, 0.8},
        {0.06, 0, 0, 1, 0.95, 0.95}, {0.28, 0, 0.0, 1, 0.85, 0.85},
        {0.04, 0, 0, 1, 0.8, 0.8},   {0.22, -0.01, 0, 1, 0.75, 1.3},
    };
    for (int s = 0; s < 2; s++) {
        const uint32_t arm = side[s] + 2;
        for (int k = 0; k < 6; k++) {
            double off[3] = {s ? arm_steps[k][0] : -arm_steps[k][0], arm_steps[k][1],
                             arm_steps[k][2]};
            extrude(b, arm, off, arm_steps[k] + 3, NULL);
        }
    }

    /* Legs: hip, thigh, knee, shin, ankle, foot (side y min, cells x 0, 2);
     * the sole (the cap) is creased sharp all round. */
    static const double leg_steps[6][6] = {
        {0, -0.08, 0, 1, 1, 0.8},        {0, -0.36, 0, 0.85, 1, 0.85},
        {0, -0.05, 0.01, 0.95, 1, 0.95}, {0, -0.33, -0.01, 0.8, 1, 0.8},
        {0, -0.04, 0, 1, 1, 1},          {0, -0.04, 0.07, 1.15, 1, 1.7},
    };
    for (int s = 0; s < 2; s++) {
        const uint32_t leg = side[2] + (s ? 2u : 0u);
        for (int k = 0; k < 6; k++)
            extrude(b, leg, leg_steps[k], leg_steps[k] + 3, NULL);
        if (!b->failed)
            add_crease_loop(b, b->F[leg].v, 4, PB_SHARPNESS_INFINITE);
    }
}

pb_result demo_character_create(demo_character *out, pb_error *err)
{
    memset(out, 0, sizeof *out);
    builder b;
    memset(&b, 0, sizeof b);
    build(&b);
    uint32_t *sizes = NULL, *verts = NULL;
    size_t count = 0, corners = 0;
    if (!b.failed) {
        sizes = malloc(b.nf * sizeof *sizes);
        verts = malloc(b.nf * MAX_FACE * sizeof *verts);
        b.failed = !sizes || !verts;
    }
    for (size_t i = 0; i < 3 * b.nv; i++)
        b.P[i] = grid_round(b.P[i]);
    pb_result r = PB_OK;
    if (b.failed) {
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory building the character");
    } else {
        for (size_t f = 0; f < b.nf; f++) {
            if (b.F[f].n == 0)
                continue;
            sizes[count++] = b.F[f].n;
            memcpy(verts + corners, b.F[f].v, b.F[f].n * sizeof(uint32_t));
            corners += b.F[f].n;
            out->triangles += b.F[f].n == 3;
            out->quads += b.F[f].n == 4;
            out->pentagons += b.F[f].n == 5;
        }
        pb_mesh_desc desc;
        memset(&desc, 0, sizeof desc);
        desc.vertex_count = b.nv;
        desc.positions = b.P;
        desc.face_count = count;
        desc.face_sizes = sizes;
        desc.face_vertices = verts;
        desc.crease_count = b.nc;
        desc.crease_vertices = b.crease;
        desc.crease_sharpness = b.sharpness;
        r = pb_mesh_create(&desc, &out->mesh, err);
    }
    if (r == PB_OK) {
        /* Closed mesh: a vertex's valence is the number of faces around it. */
        uint32_t *valence = calloc(b.nv, sizeof *valence);
        if (!valence) {
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
        } else {
            for (size_t i = 0; i < corners; i++)
                valence[verts[i]]++;
            for (size_t v = 0; v < b.nv; v++) {
                out->valence3 += valence[v] == 3;
                out->valence5 += valence[v] == 5;
                out->valence_other += valence[v] != 3 && valence[v] != 4 && valence[v] != 5;
            }
            free(valence);
        }
    }
    free(sizes);
    free(verts);
    free(b.P);
    free(b.F);
    free(b.crease);
    free(b.sharpness);
    if (r != PB_OK)
        demo_character_free(out);
    return r;
}

void demo_character_free(demo_character *character)
{
    pb_mesh_destroy(character->mesh);
    character->mesh = NULL;
}

/* ---- the rig ---------------------------------------------------------- */

static double smoothstep(double e0, double e1, double x)
{
    double t = (x - e0) / (e1 - e0);
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    return t * t * (3 - 2 * t);
}

/* Rotates p about the axis (0 = X, 1 = Y, 2 = Z) through `pivot` by `deg`. */
static void rotate(double p[3], int axis, const double pivot[3], double deg)
{
    if (deg == 0.0)
        return;
    const double a = deg * (3.14159265358979323846 / 180.0), c = cos(a), s = sin(a);
    const int i = (axis + 1) % 3, j = (axis + 2) % 3; /* the plane, i x j = axis */
    double x = p[i] - pivot[i], y = p[j] - pivot[j];
    p[i] = pivot[i] + c * x - s * y;
    p[j] = pivot[j] + s * x + c * y;
}

void demo_character_pose(const pb_mesh *mesh, const demo_pose *pose, double *out)
{
    for (size_t v = 0; v < mesh->vertex_count; v++) {
        const double *r = mesh->positions + 3 * v; /* weights follow the rest position */
        double p[3] = {r[0], r[1], r[2]};
        const int side = r[0] > 0 ? 1 : 0;
        const double sgn = side ? 1.0 : -1.0, ax = fabs(r[0]);
        if (r[1] > 1.2) { /* arm: elbow first, then the shoulder carries it */
            const double elbow[3] = {sgn * 0.71, 1.4, 0}, shoulder[3] = {sgn * 0.34, 1.4, 0};
            rotate(p, 1, elbow, -sgn * pose->elbow_deg[side] * smoothstep(0.66, 0.76, ax));
            rotate(p, 2, shoulder, sgn * pose->shoulder_deg[side] * smoothstep(0.30, 0.42, ax));
        }
        if (r[1] < 0.9) { /* leg: knee first, then the hip */
            const double knee[3] = {sgn * 0.2, 0.44, 0}, hip[3] = {sgn * 0.2, 0.86, 0};
            const double w_hip = 1.0 - smoothstep(0.76, 0.9, r[1]);
            rotate(p, 0, knee, pose->knee_deg[side] * (1.0 - smoothstep(0.38, 0.5, r[1])));
            rotate(p, 2, hip, sgn * pose->spread_deg[side] * w_hip);
            rotate(p, 0, hip, -pose->hip_deg[side] * w_hip);
        }
        const double axis_origin[3] = {0, 0, 0};
        rotate(p, 1, axis_origin, pose->head_turn_deg * smoothstep(1.5, 1.62, r[1]));
        rotate(p, 1, axis_origin, pose->twist_deg * smoothstep(0.95, 1.4, r[1]));
        for (int d = 0; d < 3; d++)
            out[3 * v + d] = grid_round(p[d]);
    }
}

pb_result demo_write_obj(const char *path, const pb_mesh *mesh, const double *positions,
                         int with_tags, const char *comment, pb_error *err)
{
    if (!positions)
        positions = mesh->positions;
    FILE *f = fopen(path, "w");
    if (f == NULL)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot create: %s", strerror(errno));
    fprintf(f, "# %s\n", comment);
    for (size_t v = 0; v < mesh->vertex_count; v++)
        fprintf(f, "v %.9g %.9g %.9g\n", positions[3 * v], positions[3 * v + 1],
                positions[3 * v + 2]);
    for (size_t face = 0; face < mesh->face_count; face++) {
        fputc('f', f);
        for (uint32_t i = mesh->face_offsets[face]; i < mesh->face_offsets[face + 1]; i++)
            fprintf(f, " %u", (unsigned)mesh->face_vertices[i] + 1u);
        fputc('\n', f);
    }
    if (with_tags)
        for (size_t c = 0; c < mesh->crease_count; c++)
            fprintf(f, "t crease 2/1/0 %u %u %.9g\n", (unsigned)mesh->crease_vertices[2 * c],
                    (unsigned)mesh->crease_vertices[2 * c + 1], (double)mesh->crease_sharpness[c]);
    int failed = ferror(f);
    if (fclose(f) != 0 || failed)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot write: %s", strerror(errno));
    return PB_OK;
}
