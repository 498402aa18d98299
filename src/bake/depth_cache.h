/* Private to src/bake: the depth-map cache of incremental bakes
 * (depth_cache.c, docs/bake-format.md, section 6).
 *
 * An incremental bake keeps the live shader's depth maps in
 * OUT/.depth-cache/<input hash>.pbdepth, one file per view of the asset,
 * and the next incremental bake takes a map from there instead of
 * rendering it when every input of the map is unchanged.  The files are
 * part of the bake: written into its temporary directory and swapped in
 * with it. */
#ifndef PB_BAKE_DEPTH_CACHE_H
#define PB_BAKE_DEPTH_CACHE_H

#include "paintbake/bake.h"
#include "paintbake/paint.h"

/* The cache folder inside a bake directory, and its files' extension. */
#define PB_BAKE_DEPTH_CACHE_DIR PB_BAKE_DEPTH_CACHE_FOLDER
#define PB_BAKE_DEPTH_CACHE_EXT ".pbdepth"
/* The depth-map supersampling the bake's live shader uses (its default). */
#define PB_BAKE_DEPTH_SUPERSAMPLE 2u

typedef struct bake_depth_cache bake_depth_cache;

/* The cache of `scene`'s depth maps: read from `read_dir`'s cache folder
 * (the previous bake; NULL: none), written into `write_dir`'s (the new
 * bake's temporary directory, where the folder is created). */
pb_result pb_bake_depth_cache_open(const pb_scene *scene, const char *read_dir,
                                   const char *write_dir, bake_depth_cache **out, pb_error *err);
/* The store to hand the live shader (pb_live_options.depth_store). */
const pb_live_depth_store *pb_bake_depth_cache_store(const bake_depth_cache *c);
/* Ends the cache: without a shader built (every quad reused) the previous
 * bake's files of the scene's current maps are carried over unread.  Adds
 * the maps taken and rendered to *stats and gives each rejected file's
 * reason to `diag` (may be NULL); frees c (NULL is accepted). */
void pb_bake_depth_cache_close(bake_depth_cache *c, int shader_built, pb_bake_stats *stats,
                               const pb_diagnostics *diag);
/* 1 if `name` (a file name, no folder) is one of the cache's. */
int pb_bake_depth_cache_is_name(const char *name);

#endif
