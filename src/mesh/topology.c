/* Comparing two meshes' topology: whether one mesh's positions can pose a
 * surface built on the other (a scene's pose meshes, `paintbake render
 * --mesh`).  Shared so that both say the same thing about the same
 * difference; the message names the first difference found, in the order
 * counts, then face sizes and vertices face by face, since a count that
 * differs makes every later comparison noise.
 */
#include "paintbake/mesh.h"

#include "core/names.h"

#include <assert.h>
#include <stdio.h>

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
