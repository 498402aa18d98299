/* The surface's own data, shared by its creation (surface.c) and its
 * evaluation (subdiv.c): the topology, shared between a surface and its
 * poses, and each pose's positions. */
#ifndef PB_SUBDIV_SURFACE_H
#define PB_SUBDIV_SURFACE_H

#include "paintbake/subdiv.h"

#include "subdiv/level.h"
#include "subdiv/refine.h"

#include <stdatomic.h>
#include <stdint.h>

typedef struct pb_topology {
    atomic_int refs;
    pb_mesh *mesh;
    pb_arena arena;
    pb_level level;         /* control mesh, sharpened; positions of the base mesh */
    uint32_t *first_ptex;   /* face_count + 1 */
    uint8_t *face_surface;  /* 1 if the face has a limit surface */
    uint8_t *face_regular;  /* 1 if a quad face is one regular B-spline patch */
    uint8_t *face_near_big; /* big_face.h; NULL when the mesh has no big face */
    pb_refine_options refine;
} pb_topology;

struct pb_subdiv {
    pb_topology *topo;
    uint64_t id;       /* unique for the process's lifetime: keys the hub caches */
    double *positions; /* owned */
    pb_level level;    /* topo->level with these positions */
    pb_arena level1_arena;
    pb_level level1; /* level refined once, when topo->face_near_big (big_face.h) */
};

#endif
