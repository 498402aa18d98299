/* The refined neighbourhoods of the last few irregular faces a dice
 * workspace evaluated, kept as a tree of squares, so that dicing the same
 * face again (another level of a bake, the fine grid after the coarse one,
 * the next chunk of points) evaluates the same patches without refining
 * anything again.
 *
 * A node is a square of the ptex face that the adaptive evaluation of
 * subdiv.c reaches: either a regular patch (its 16 control points, gathered
 * as the evaluation gathers them) or an irregular square (the limit data of
 * its corners that are ready for limit masks, and, until its four quadrants
 * are built, its local mesh, so that they can be built later without going
 * back to the control mesh).  Points go down the squares they lie in with
 * the arithmetic of the uncached recursion: every value is the same bits as
 * without the cache.  Points reaching a quadrant not yet built have it built
 * then, from its square's kept mesh: a finer grid of the same face costs a
 * refinement per new level, not the whole path again.
 *
 * Memory is bounded: at most PB_DICE_CACHE_FACES faces, least recently used
 * out first, within PB_DICE_CACHE_BYTES in all (what the trees ask for; the
 * arenas round it up to their blocks); a face whose tree alone would need
 * more is evaluated without the cache.  A workspace, and so its
 * cache, belongs to one thread at a time. */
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
 * size and all PB_INVALID_INDEX. */
typedef struct pb_dice_face {
    const pb_subdiv *surface;
    uint32_t face, quad;
    int rings, base_level;
    const pb_refine_options *refine;
    pb_arena *scratch;
    uint32_t *vert_map, *face_map;
} pb_dice_face;

/* The local mesh the evaluation of sub-quad `quad` of control face `face`
 * starts from, in f->scratch: the face's rings for a quad, else the rings of
 * the sub-quad after one refinement step.  False when out of memory. */
bool pb_dice_root_ring(const pb_dice_face *f, pb_level *ring, uint32_t *ring_face);

/* Evaluates points idx[0..count) at uv into `out` through the cache, which
 * is created at the first call; idx is reordered.  *used is false, and
 * nothing is kept, at that first call and when the face does not fit the
 * cache: the caller evaluates the points. */
pb_result pb_dice_cache_eval(pb_dice_cache **cache, const pb_dice_face *f, const double *uv,
                             uint32_t *idx, size_t count, const pb_grid *out, bool *used);

void pb_dice_cache_free(pb_dice_cache *cache);

/* For the tests and benchmarks: the budget of every workspace's trees, for
 * the whole process (PB_DICE_CACHE_BYTES by default; 0 turns them off, and
 * every face's rings are refined in each call: the values must not
 * change).  Takes effect at each workspace's next evaluation. */
PB_API void pb_dice_set_face_cache_bytes(size_t bytes);

#endif
