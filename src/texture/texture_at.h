/* Opening a texture file relative to a directory descriptor (texture.c),
 * for the sampler, which reads every file of a bake from the directory it
 * opened (core/open_beneath.h): the open and every later reopen of the
 * file go through dir_fd, never through a symbolic link, a FIFO or a
 * device.  pb_texture_open is this with AT_FDCWD. */
#ifndef PB_TEXTURE_AT_H
#define PB_TEXTURE_AT_H

#include "paintbake/texture.h"

/* `rel_path` under `dir_fd` (borrowed: it must stay open until the texture
 * is closed), `dir_path` the directory's path (borrowed, or NULL), `shown`
 * what errors call the file. */
pb_result pb_texture_open_at(int dir_fd, const char *dir_path, const char *rel_path,
                             const char *shown, const pb_texture_open_options *options,
                             pb_texture **out, pb_error *err);

#endif
