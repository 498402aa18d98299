/* Faces beside a big face (an n-gon of more than PB_MAX_FAN sides).
 *
 * The ring of a face touching a big face holds the big face whole, so
 * refining that ring once per face costs the big face's size per face: a
 * cylinder capped by a 10,000-gon took 40 s to dice at rate 1.  Such faces
 * start instead from the surface refined once as a whole (built once per
 * surface, only when it has a big face), where their children's rings are
 * small: the big face is then n quads around its face point, and a child
 * beside it touches one of them. */
#ifndef PB_SUBDIV_BIG_FACE_H
#define PB_SUBDIV_BIG_FACE_H

#include "subdiv/level.h"

#include <stdbool.h>
#include <stdint.h>

/* *out_near: per face of `l`, 1 when the face's neighbourhood of `rings`
 * rings (pb_level_extract_ring) holds a big face other than itself; NULL
 * (and true) when `l` has no big face.  False when out of memory.  Free
 * with free(). */
bool pb_big_face_neighbours(const pb_level *l, int rings, uint8_t **out_near);

#endif
