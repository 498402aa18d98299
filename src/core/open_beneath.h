/* Opening the files of a bake for reading (open_beneath.c): relative to a
 * descriptor of the bake's directory taken once, so that a reader goes on
 * reading the directory it opened even after a rebake has renamed another
 * one over its path, and never through a symbolic link, a FIFO or a
 * device, so that a file named inside a bake is a regular file inside it. */
#ifndef PB_CORE_OPEN_BENEATH_H
#define PB_CORE_OPEN_BENEATH_H

#include "paintbake/core.h"

#include <stddef.h>

/* Opens `rel` (relative, no "..": the manifest reader refuses others) for
 * reading under the directory `dir_fd`, following no symbolic link in any
 * of its components, without blocking on a FIFO, and requires a regular
 * file.  `shown` is what errors call the file; `dir_path`, the path the
 * directory was opened by (or NULL), lets a missing file be told apart
 * from a directory that was replaced or removed since it was opened
 * ("the bake changed since it was opened").  dir_fd may be AT_FDCWD: then
 * `rel` is any path, symbolic links are followed, and only the FIFO and
 * regular-file rules apply.  On success *out_fd is a blocking descriptor
 * (O_CLOEXEC) the caller closes; on failure it is -1 and err says why:
 * PB_ERR_IO for the OS's refusals and a changed bake, PB_ERR_INVALID_INPUT
 * for a symbolic link or a file that is not regular. */
pb_result pb_open_beneath(int dir_fd, const char *dir_path, const char *rel, const char *shown,
                          int *out_fd, pb_error *err);

/* Opens the directory `path` (following symbolic links: it is the caller's
 * own path) into *out_fd; PB_ERR_IO naming it on failure. */
pb_result pb_open_dir(const char *path, int *out_fd, pb_error *err);

/* Reads the whole of `fd` (a regular file, at most max_bytes) into a
 * malloc'd, NUL-terminated *out_text of *out_size bytes.  `shown` and
 * `noun` name it in errors ("cannot read the manifest: ..."). */
pb_result pb_read_fd_text(int fd, const char *shown, const char *noun, size_t max_bytes,
                          char **out_text, size_t *out_size, pb_error *err);

#endif
