/* Private to src/scene/scene*.c: the JSON pass of the scene reader. */
#ifndef PB_PAINT_SCENE_INTERNAL_H
#define PB_PAINT_SCENE_INTERNAL_H

#include "paintbake/scene.h"

/* Parses `text` (text_size bytes followed by a NUL) and validates it
 * completely, filling `scene` (zeroed by the caller) with everything but the
 * loaded files: names, variables, options, cameras, the width/height a view
 * gives (0 where it gives none), and the mesh and paint paths, as written and
 * resolved against `base_dir` ("" = the current directory, else ending in
 * '/').  Opens no file.  Errors carry `file` and the JSON path.  On failure
 * the scene holds what was filled so far, for pb_scene_destroy(). */
pb_result pb_scene_parse_json(const char *file, const char *text, size_t text_size,
                              const char *base_dir, pb_scene *scene, pb_error *err);

/* `base_dir` + `written` unless `written` is absolute; malloc'd, NULL on no memory. */
char *pb_scene_resolve_path(const char *base_dir, const char *written);

/* Frees what a view holds (not the view itself); a view whose paint_owner
 * is set frees only its name. */
void pb_scene_destroy_view(pb_scene_view *view, size_t variable_count);

/* Fills scene->asset_views from the loaded subdivs (scene_assets.c);
 * errors name the scene file and the JSON path of a member view whose camera
 * or size differs from its asset view's first member. */
pb_result pb_scene_build_asset_views(pb_scene *scene, pb_error *err);
void pb_scene_free_asset_views(pb_scene *scene);

#endif
