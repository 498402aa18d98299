/* Whether a bake is older than its scene, as `paintbake status` prints it
 * and as `render --baked` and `sample --scene` warn of it
 * (pb_bake_status_check, include/paintbake/bake.h). */
#ifndef CLI_BAKE_STALE_H
#define CLI_BAKE_STALE_H

#include <paintbake/bake.h>
#include <paintbake/scene.h>
#include <stddef.h>

/* One change as a line of `paintbake status`:
 * "view 'front' of pose 'rest': paint of variable Cs changed in 3 tiles",
 * "variable 'spec' added", "mesh 'body.obj' changed", ...; a change of a
 * view starts with "subdiv 'body': " when `scene` has subdivs with views of
 * their own (version 1, more than one).  Returns buf. */
const char *cli_bake_change_text(const pb_bake_change *change, const pb_scene *scene, char *buf,
                                 size_t size);

/* The first line of `paintbake status`: "up to date" or
 * "stale: 1 view, 1 mesh changed".  Returns buf. */
const char *cli_bake_status_summary(const pb_bake_status *status, char *buf, size_t size);

/* Prints once, on standard error,
 *   "paintbake COMMAND: warning: the bake in DIR is older than its scene:
 *    <first change> (run paintbake bake --incremental)"
 * when the bake in `bake_path` (a directory or its manifest.json) does not match `scene` (read with
 * or without its paint images).  Cheap when nothing changed: only when a file the scene names
 * (itself, a mesh, a paint image) is newer than the bake's manifest, or missing, is the scene read
 * again with its images and its input hashes compared (PB_BAKE_STATUS_INPUTS_ONLY).  Never fails:
 * what cannot be checked is said in a warning. */
void cli_warn_if_stale(const char *command, const char *bake_path, const pb_scene *scene);

/* The same for the scene file at `scene_path` (`sample --scene`); a scene
 * that cannot be read is said in a warning. */
void cli_warn_if_stale_path(const char *command, const char *bake_path, const char *scene_path);

/* BAKE or BAKE/manifest.json as given: the bake's directory, malloc'ed
 * (NULL when out of memory). */
char *cli_bake_directory(const char *path);

#endif
