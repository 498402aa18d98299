/* The refined neighbourhood of a hub, shared by all the ptex faces around it.
 *
 * A hub is a vertex of more than PB_MAX_FAN faces, or the face point of an
 * n-gon of more than PB_MAX_FAN sides.  Every local mesh that holds the hub
 * holds its whole fan, so evaluating each face around it with its own local
 * meshes (as subdiv.c does elsewhere) costs the fan's size per face, the
 * square of it in all.  Instead a dice workspace keeps, for the last hub it
 * met, one local mesh per subdivision level: the hub's faces and their rings
 * (pb_level_extract_hub), refined once; the next level's mesh is taken from
 * that refinement around the hub's vertex point.  A face near the hub then
 * costs only its own small quadrants.  The sums at the hub run in the shared
 * mesh's order, not in each face's, so values there may differ from the
 * per-face path in the last bits; below the limit that path stays in use.
 * The levels are shared by the workspaces on the same hub (threads among
 * them): each is built once, by the first to ask for it, under a lock. */
#ifndef PB_SUBDIV_HUB_H
#define PB_SUBDIV_HUB_H

#include "subdiv/level.h"
#include "subdiv/limit.h"
#include "subdiv/refine.h"

#include <stdbool.h>
#include <stdint.h>

enum { PB_HUB_MAX_LEVELS = 52 };

typedef struct pb_hub_level {
    pb_level mesh; /* the hub's faces and their rings */
    uint32_t hub;  /* the hub's vertex in mesh */
    bool refined, have_next;
    pb_level child; /* mesh refined, once asked for; only what extraction reads */
    /* Scratch of child's size, all PB_INVALID_INDEX: the workspace's own,
     * as extraction writes to them (NULL in the shared levels). */
    uint32_t *vmap, *fmap;
    uint32_t *next_face; /* child face -> face of the next level's mesh */
    /* With two rings (Chaikin creases): 1 for a face of mesh off the hub
     * that shares a corner with a face around it, so that its own two rings
     * would hold the hub's whole fan; such faces are evaluated in mesh,
     * which then holds four layers of faces around the hub.  Else NULL. */
    uint8_t *near;
    pb_hub_limit *limit; /* at the hub, once asked for */
} pb_hub_level;

/* The levels of one hub, built once and shared read-only by every dice
 * workspace on that hub (hub.c). */
typedef struct pb_hub_shared pb_hub_shared;

/* A dice workspace's view of the last hub it met: copies of the shared
 * levels' records as it first asks for each, with its own maps, so that
 * once it has a level it reads it without a lock. */
typedef struct pb_hub_cache {
    uint64_t surface; /* pb_subdiv_id of the surface, 0 when empty */
    uint32_t key;     /* control vertex, or n-gon face | PB_HUB_FACE */
    pb_hub_shared *shared;
    pb_arena arena; /* the levels' vmap and fmap */
    pb_hub_level levels[PB_HUB_MAX_LEVELS];
    /* Level 0's faces: for a vertex hub (control face << 32 | face), sorted;
     * for an n-gon, the face of each sub-quad. */
    const uint64_t *sorted_faces;
    const uint32_t *quad_faces;
    uint32_t sorted_count;
} pb_hub_cache;

#define PB_HUB_FACE 0x80000000u

/* Makes level 0 the hub `key` of `control` (a surface identified by
 * `surface`), unless it is already; `vert_map`/`face_map` are the control
 * mesh's scratch maps. */
bool pb_hub_begin(pb_hub_cache *cache, uint64_t surface, const pb_level *control, uint32_t key,
                  int rings, const pb_refine_options *refine, uint32_t *vert_map,
                  uint32_t *face_map);

/* The face of level 0 that is control face `face`, for a vertex hub, or that
 * is sub-quad `quad` of the n-gon, for a face hub. */
uint32_t pb_hub_level0_face(const pb_hub_cache *cache, uint32_t face, uint32_t quad);

/* Level `index` with its refinement, or NULL when out of memory. */
const pb_hub_level *pb_hub_refined(pb_hub_cache *cache, int index, const pb_refine_options *refine);

/* Level `index + 1` (level `index` refined first), or NULL when out of memory
 * or too deep. */
const pb_hub_level *pb_hub_next(pb_hub_cache *cache, int index, int rings,
                                const pb_refine_options *refine);

/* The limit masks at level `index`'s hub (limit.h), read once per level;
 * `level_index` is the level's subdivision level (pb_limit_eval).  NULL
 * when out of memory. */
const pb_hub_limit *pb_hub_limit_at(pb_hub_cache *cache, int index, int level_index);

void pb_hub_cache_free(pb_hub_cache *cache);

#endif
