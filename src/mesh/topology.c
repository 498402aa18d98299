/* Comparing two meshes' topology: whether one mesh's positions can pose a
 * surface built on the other (a scene's pose meshes, `paintbake render
 * --mesh`).  Shared so that both say the same thing about the same
 * difference; the message names the first difference found, in the order
 * counts, then face sizes and vertices face by face, since a count that
 * differs makes every later comparison noise.  Their tags are compared
 * apart (pb_mesh_tags_differ): a pose ignores its own, so a difference
 * there is worth a warning, not a failure.
 */
#include "paintbake/mesh.h"

#include "core/checked.h"
#include "core/names.h"

#include <assert.h>
#include <stdio.h>
#include <stdlib.h>

int pb_mesh_topology_differs(const pb_mesh *a, const pb_mesh *b, const char *a_name, char *why,
                             size_t why_size)
{
    assert(a != NULL && b != NULL);
    const char *other = a_name ? a_name : "the other mesh";
    if (why_size > 0)
        why[0] = '\0';
    if (a->vertex_count != b->vertex_count) {
        snprintf(why, why_size, "%zu %s, %s has %zu", b->vertex_count,
                 pb_plural(b->vertex_count, "vertex", "vertices"), other, a->vertex_count);
        return 1;
    }
    if (a->face_count != b->face_count) {
        snprintf(why, why_size, "%zu %s, %s has %zu", b->face_count,
                 pb_plural(b->face_count, "face", "faces"), other, a->face_count);
        return 1;
    }
    for (size_t f = 0; f < a->face_count; f++) {
        uint32_t na = pb_mesh_face_size(a, f), nb = pb_mesh_face_size(b, f);
        if (na != nb) {
            snprintf(why, why_size, "face %zu has %u %s, in %s %u", f, nb,
                     pb_plural(nb, "vertex", "vertices"), other, na);
            return 1;
        }
        const uint32_t *va = a->face_vertices + a->face_offsets[f];
        const uint32_t *vb = b->face_vertices + b->face_offsets[f];
        for (uint32_t k = 0; k < na; k++)
            if (va[k] != vb[k]) {
                snprintf(why, why_size, "face %zu (0-based) differs: its vertex %u is %u, in %s %u",
                         f, k, vb[k], other, va[k]);
                return 1;
            }
    }
    return 0;
}

/* A crease (its edge, either way round) or a corner (its vertex) as one
 * sortable key, with its sharpness. */
typedef struct tag_entry {
    uint64_t key;
    float sharpness;
} tag_entry;

static tag_entry tag_at(const uint32_t *vertices, const float *sharpness, int per, size_t i)
{
    tag_entry e;
    if (per == 2) {
        uint32_t u = vertices[2 * i], v = vertices[2 * i + 1];
        e.key = u < v ? (uint64_t)u << 32 | v : (uint64_t)v << 32 | u;
    } else {
        e.key = vertices[i];
    }
    e.sharpness = sharpness[i];
    return e;
}

static int compare_tags(const void *pa, const void *pb)
{
    const tag_entry *a = pa, *b = pb;
    if (a->key != b->key)
        return a->key < b->key ? -1 : 1;
    return (a->sharpness > b->sharpness) - (a->sharpness < b->sharpness);
}

/* Whether n creases (per = 2) or corners (per = 1) of a and of b differ as
 * sets.  A mesh holds each edge or vertex once, so past an equal prefix
 * (the usual case: both files written by one tool) the sorted rests decide. */
static int tag_sets_differ(size_t n, int per, const uint32_t *va, const float *sa,
                           const uint32_t *vb, const float *sb)
{
    size_t first = 0;
    for (; first < n; first++) {
        tag_entry x = tag_at(va, sa, per, first), y = tag_at(vb, sb, per, first);
        if (x.key != y.key || x.sharpness != y.sharpness)
            break;
    }
    if (first == n)
        return 0;
    size_t rest = n - first;
    tag_entry *ea = pb_calloc_array(rest, sizeof *ea), *eb = pb_calloc_array(rest, sizeof *eb);
    int differ = 1; /* out of memory: say they differ, a warning too many rather than one lost */
    if (ea && eb) {
        for (size_t i = 0; i < rest; i++) {
            ea[i] = tag_at(va, sa, per, first + i);
            eb[i] = tag_at(vb, sb, per, first + i);
        }
        qsort(ea, rest, sizeof *ea, compare_tags);
        qsort(eb, rest, sizeof *eb, compare_tags);
        differ = 0;
        for (size_t i = 0; i < rest && !differ; i++)
            differ = compare_tags(&ea[i], &eb[i]) != 0;
    }
    free(ea);
    free(eb);
    return differ;
}

int pb_mesh_tags_differ(const pb_mesh *a, const pb_mesh *b)
{
    assert(a != NULL && b != NULL);
    /* the mesh constructor resolved default settings to their values */
    if (a->crease_count != b->crease_count || a->corner_count != b->corner_count ||
        a->hole_count != b->hole_count || a->settings.boundary != b->settings.boundary ||
        a->settings.crease_method != b->settings.crease_method ||
        a->settings.triangles != b->settings.triangles)
        return 1;
    for (size_t i = 0; i < a->hole_count; i++) /* sorted in both */
        if (a->hole_faces[i] != b->hole_faces[i])
            return 1;
    return tag_sets_differ(a->crease_count, 2, a->crease_vertices, a->crease_sharpness,
                           b->crease_vertices, b->crease_sharpness) ||
           tag_sets_differ(a->corner_count, 1, a->corner_vertices, a->corner_sharpness,
                           b->corner_vertices, b->corner_sharpness);
}
