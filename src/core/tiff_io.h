/* libtiff glue shared by the paint-image reader/writer and the texture files:
 * per-file error and warning handlers (libtiff 4.5 TIFFOpenOptions) that keep
 * the first message in the caller's state and never reach libtiff's global,
 * printing handlers, so two threads opening files never share state. */
#ifndef PB_CORE_TIFF_IO_H
#define PB_CORE_TIFF_IO_H

#include <setjmp.h>
#include <stdbool.h>
#include <stddef.h>
#include <tiffio.h>

/* Two allocation failures leave a libtiff 4.5 handle unusable: a new
 * custom tag (ImageDescription, Software, ...) is counted before the list
 * of them grows, so when that realloc fails the count is one past the
 * list; and when the list of known tags fails to grow (a codec's tags,
 * at each directory read) the list is gone but its count stays.  The next
 * tag of the directory, a TIFFGetField, the next directory read or
 * TIFFClose then walk the list and crash.  libtiff's message for the
 * failure is the only warning, so the error handler escapes (longjmp)
 * from a libtiff call guarded here (pb_tiff_fdopen, pb_tiff_set_directory)
 * and marks the handle `broken`: it is never used again, and
 * pb_tiff_close gives back its descriptor and mapping but not libtiff's
 * memory of it, which libtiff cannot free without crashing (a few
 * kilobytes, once per such failure).  Other calls (writes, pb_tiff_open)
 * are not guarded: `broken` is then only set. */
typedef struct pb_tiff_state {
    int has_error;
    char message[512];
    int fd;          /* pb_tiff_fdopen's descriptor */
    int write_errno; /* errno of the first failed write, or 0 */
    bool broken;     /* libtiff's state of the handle is unusable (above) */
    jmp_buf *escape; /* set while a guarded libtiff call runs */
    void *map_base;  /* pb_tiff_fdopen's mapping of the file, or NULL */
    size_t map_size;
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

/* TIFFSetDirectory, guarded as above: false when it fails (the reason in
 * `state`; state->broken when the handle must only be closed). */
bool pb_tiff_set_directory(TIFF *tif, pb_tiff_state *state, tdir_t dir);

/* TIFFClose of a handle of pb_tiff_fdopen (NULL: nothing), or for a broken
 * one, the close of its descriptor and mapping only. */
void pb_tiff_close(TIFF *tif, pb_tiff_state *state);

/* The first 4 bytes of a classic or BigTIFF file, either byte order. */
bool pb_tiff_is_magic(const unsigned char magic[4]);

/* The operating system's reason for a failed write (pb_tiff_fdopen), else
 * the recorded message, else a placeholder. */
const char *pb_tiff_message(const pb_tiff_state *state);

#endif
