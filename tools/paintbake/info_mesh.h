/* `paintbake info` on a mesh (OBJ) or a scene file (info_mesh.c). */
#ifndef CLI_INFO_MESH_H
#define CLI_INFO_MESH_H

/* Describes `path` when it is an OBJ mesh or a scene file, setting
 * *handled and returning the exit status; leaves *handled 0 otherwise (a
 * bake or a texture file, for cmd_info). */
int cli_info_asset(const char *path, int *handled);

#endif
