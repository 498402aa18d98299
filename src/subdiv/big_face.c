/* Which faces are beside a big face; see big_face.h.  Linear in the mesh:
 * the big faces' vertices are marked, then (for two rings) the vertices of
 * every face touching a marked one, and a face is beside a big face when
 * one of its corners is marked. */
#include "subdiv/big_face.h"

#include "subdiv/patch.h"

#include <stdlib.h>

static bool has_marked_corner(const pb_level *l, uint32_t f, const uint8_t *mark, uint8_t level)
{
    for (uint32_t i = l->face_offsets[f]; i < l->face_offsets[f + 1]; i++)
        if (mark[l->face_verts[i]] != 0 && mark[l->face_verts[i]] <= level)
            return true;
    return false;
}

bool pb_big_face_neighbours(const pb_level *l, int rings, uint8_t **out_near)
{
    *out_near = NULL;
    uint32_t big = 0;
    for (uint32_t f = 0; f < l->face_count; f++)
        big += pb_level_face_size(l, f) > PB_MAX_FAN;
    if (big == 0)
        return true;
    uint8_t *mark = calloc(l->vert_count ? l->vert_count : 1, 1);
    uint8_t *near = calloc(l->face_count, 1);
    if (!mark || !near) {
        free(mark);
        free(near);
        return false;
    }
    /* mark[v] = r: v is r - 1 rings away from a big face's corner */
    for (uint32_t f = 0; f < l->face_count; f++)
        if (pb_level_face_size(l, f) > PB_MAX_FAN)
            for (uint32_t i = l->face_offsets[f]; i < l->face_offsets[f + 1]; i++)
                mark[l->face_verts[i]] = 1;
    for (uint8_t r = 1; r < (uint8_t)rings; r++)
        for (uint32_t f = 0; f < l->face_count; f++)
            if (has_marked_corner(l, f, mark, r))
                for (uint32_t i = l->face_offsets[f]; i < l->face_offsets[f + 1]; i++)
                    if (mark[l->face_verts[i]] == 0)
                        mark[l->face_verts[i]] = (uint8_t)(r + 1);
    for (uint32_t f = 0; f < l->face_count; f++)
        near[f] =
            pb_level_face_size(l, f) <= PB_MAX_FAN && has_marked_corner(l, f, mark, (uint8_t)rings);
    free(mark);
    *out_near = near;
    return true;
}
