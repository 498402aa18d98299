/* The adaptive evaluation of irregular ptex faces, and the refined
 * neighbourhoods of the last few irregular faces a dice workspace evaluated,
 * kept as a tree of squares, so that dicing the same face again (another
 * level of a bake, the fine grid after the coarse one, the next chunk of
 * points) evaluates the same patches without refining anything again.
 *
 * A node is a square of the ptex face that the adaptive evaluation reaches
 * (subdiv.c says how it goes): either a regular patch (its 16 control
 * points) or an irregular square (the limit data of its corners that are
 * ready for limit masks, and, until its four quadrants are built, its local
 * mesh, so that they can be built later without going back to the control
 * mesh).  Points go down the squares they lie in.  Points reaching a
 * quadrant not yet built have it built then, from its square's kept mesh: a
 * finer grid of the same face costs a refinement per new level, not the
 * whole path again.  Every evaluation walks such a tree: the face's kept
 * one, or a transient one built and dropped as the walk goes (the trees
 * off, a face too big for them, a workspace's first face, the faces at a
 * hub or beside a big face), with the same code, so every value is the
 * same bits either way.
 *
 * Memory is bounded: at most PB_DICE_CACHE_FACES faces, least recently used
 * out first, within PB_DICE_CACHE_BYTES in all (what the trees ask for; the
 * arenas round it up to their blocks); a face whose tree alone would need
 * more goes through a transient tree.  A workspace, and so its cache,
 * belongs to one thread at a time. */
#ifndef PB_SUBDIV_DICE_CACHE_H
#define PB_SUBDIV_DICE_CACHE_H

#include "paintbake/subdiv.h"
#include "subdiv/level.h"
#include "subdiv/refine.h"

#include <stdbool.h>
#include <stdint.h>

enum { PB_DICE_CACHE_FACES = 16 };
/* The deepest square of adaptive evaluation (a point still unresolved there
 * is an internal error). */
enum { PB_DICE_MAX_DEPTH = 48 };
#define PB_DICE_CACHE_BYTES ((size_t)8 << 20)

typedef struct pb_dice_cache pb_dice_cache;

/* What the evaluation of one ptex face starts from.  `rings` and
 * `base_level` are the adaptive evaluation's (subdiv.c); `scratch`,
 * `vert_map` and `face_map` the workspace's, the maps of the control mesh's
 * size and all PB_INVALID_INDEX; `hub` the workspace's hub (hub.h) when the
 * face is on one. */
typedef struct pb_dice_face {
    const pb_subdiv *surface;
    uint32_t face, quad;
    int rings, base_level;
    const pb_refine_options *refine;
    pb_arena *scratch;
    uint32_t *vert_map, *face_map;
    struct pb_hub_cache *hub;
} pb_dice_face;

/* The square an evaluation starts from: [u0,u0+h]x[v0,v0+h] of the ptex
 * face, at `depth` squares below it, which is face `face` of local mesh
 * `mesh`, its local corner `rot` being the square's (0,0) corner; `mesh` is
 * level `hub` of the face's hub when hub >= 0, else rings in scratch. */
typedef struct pb_dice_root {
    const pb_level *mesh;
    uint32_t face;
    int rot;
    double u0, v0, h;
    int depth, hub;
} pb_dice_root;

/* Evaluates points idx[0..count) at uv of the whole ptex face into `out`,
 * through the face's kept tree (the cache is created at the first call,
 * which keeps nothing) or, when it does not fit, a transient one; idx is
 * reordered. */
pb_result pb_dice_cache_eval(pb_dice_cache **cache, const pb_dice_face *f, const double *uv,
                             uint32_t *idx, size_t count, const pb_grid *out);

/* The same from `root` (at a hub, beside a big face), through a transient
 * tree: nothing is kept. */
pb_result pb_dice_eval_at(pb_dice_cache **cache, const pb_dice_face *f, const pb_dice_root *root,
                          const double *uv, uint32_t *idx, size_t count, const pb_grid *out);

void pb_dice_cache_free(pb_dice_cache *cache);

/* For the tests and benchmarks: the budget of every workspace's trees, for
 * the whole process (PB_DICE_CACHE_BYTES by default; 0 turns them off, and
 * every face's rings are refined in each call: the values must not
 * change).  Takes effect at each workspace's next evaluation. */
PB_API void pb_dice_set_face_cache_bytes(size_t bytes);

#endif
