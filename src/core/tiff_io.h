/* libtiff glue shared by the paint-image reader/writer and the texture files:
 * per-file error and warning handlers (libtiff 4.5 TIFFOpenOptions) that keep
 * the first message in the caller's state and never reach libtiff's global,
 * printing handlers, so two threads opening files never share state. */
#ifndef PB_CORE_TIFF_IO_H
#define PB_CORE_TIFF_IO_H

#include <stdbool.h>
#include <stddef.h>
#include <tiffio.h>

typedef struct pb_tiff_state {
    int has_error;
    char message[512];
    int fd;          /* pb_tiff_fdopen's descriptor */
    int write_errno; /* errno of the first failed write, or 0 */
} pb_tiff_state;

/* Open options routing messages into `state`; `max_alloc` (0 = libtiff's
 * default) caps any single allocation libtiff makes.  NULL when out of
 * memory.  Free with TIFFOpenOptionsFree. */
TIFFOpenOptions *pb_tiff_options(pb_tiff_state *state, size_t max_alloc);

/* TIFFOpenExt of `path` with those options (NULL when out of memory or when
 * libtiff refuses the file: the reason is in `state`). */
TIFF *pb_tiff_open(const char *path, const char *mode, pb_tiff_state *state, size_t max_alloc);

/* libtiff on a descriptor `fd` with those options (client procedures that
 * keep the errno of a failed write in `state`, which must outlive the
 * TIFF): TIFFClose closes fd; after a failed open (NULL) it is still the
 * caller's.  `name` is what libtiff's messages call the file. */
TIFF *pb_tiff_fdopen(int fd, const char *name, const char *mode, pb_tiff_state *state,
                     size_t max_alloc);

/* The first 4 bytes of a classic or BigTIFF file, either byte order. */
bool pb_tiff_is_magic(const unsigned char magic[4]);

/* The operating system's reason for a failed write (pb_tiff_fdopen), else
 * the recorded message, else a placeholder. */
const char *pb_tiff_message(const pb_tiff_state *state);

#endif
