/* `paintbake info` on a mesh (OBJ) or a scene file (info_mesh.c). */
#ifndef CLI_INFO_MESH_H
#define CLI_INFO_MESH_H

/* Describes `path` when it is an OBJ mesh or a scene file, setting
 * *handled and returning the exit status; leaves *handled 0 otherwise (a
 * bake or a texture file, for cmd_info). */
int cli_info_asset(const char *path, int *handled);

/* Prints a warning (with `strict`, an error) on stderr for every view of
 * the asset in which no quad of any subdiv has its limit centre in the
 * image, naming the view and the pose; returns how many. */
struct pb_scene;
int cli_warn_blind_views(const char *scene_path, const struct pb_scene *scene, int strict);

#endif
