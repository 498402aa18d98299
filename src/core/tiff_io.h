/* libtiff glue shared by the paint-image reader/writer and the texture files:
 * per-file error and warning handlers (libtiff 4.5 TIFFOpenOptions) that keep
 * the first message in the caller's state and never reach libtiff's global,
 * printing handlers, so two threads opening files never share state. */
#ifndef PB_CORE_TIFF_IO_H
#define PB_CORE_TIFF_IO_H

#include "paintbake/core.h"

#include <setjmp.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <tiffio.h>

/* Two allocation failures leave a libtiff 4.5 handle unusable: a new
 * custom tag (ImageDescription, Software, ...) is counted before the list
 * of them grows, so when that realloc fails the count is one past the
 * list; and when the list of known tags fails to grow (a codec's tags,
 * at each directory read) the list is gone but its count stays.  The next
 * tag of the directory, a TIFFGetField, the next directory read or
 * TIFFClose then walk the list and crash.  libtiff's message for the
 * failure is the only warning, so the error handler escapes (longjmp)
 * from a libtiff call guarded here (every call below that reads or writes
 * a directory or sets a tag) and marks the handle `broken`: it is never
 * used again (a guarded call on it fails at once), and pb_tiff_close gives
 * back its descriptor but not libtiff's memory of it, which
 * libtiff cannot free without crashing (a few kilobytes, once per such
 * failure).  Calls made directly (tile reads and writes, TIFFGetField)
 * neither read a directory nor add a tag; on a broken handle they must
 * not be made. */
typedef struct pb_tiff_state {
    int has_error;
    char message[512];
    int fd;           /* pb_tiff_fdopen's descriptor */
    int write_errno;  /* errno of the first failed write, or 0 */
    bool broken;      /* libtiff's state of the handle is unusable (above) */
    jmp_buf *escape;  /* set while a guarded libtiff call runs */
    uint64_t read_at; /* a read handle's position in the file (pread) */
    int open_errno;   /* pb_tiff_open: errno of a failed open(), or 0 */
} pb_tiff_state;

/* Open options routing messages into `state`; `max_alloc` (0 = libtiff's
 * default) caps any single allocation libtiff makes.  NULL when out of
 * memory.  Free with TIFFOpenOptionsFree. */
TIFFOpenOptions *pb_tiff_options(pb_tiff_state *state, size_t max_alloc);

/* pb_tiff_fdopen of `path` for reading, opened here (NULL when it cannot
 * be opened, is out of memory or libtiff refuses the file: the reason is in
 * `state`, and errno is open's when the file could not be opened).  Close
 * with pb_tiff_close.  Writers open their file themselves (atomic_file.h)
 * and hand its descriptor to pb_tiff_fdopen. */
TIFF *pb_tiff_open(const char *path, pb_tiff_state *state, size_t max_alloc);

/* libtiff on a descriptor `fd` with those options (client procedures that
 * keep the errno of a failed write in `state`, which must outlive the
 * TIFF).  A read handle ("r" modes) never maps the file and reads with
 * pread from a position of its own (tiff_io.c says why); a write handle
 * writes at the descriptor's position.  TIFFClose closes fd; after a failed open (NULL) it is still
 * the caller's.  `name` is what libtiff's messages call the file.  Guarded; close with
 * pb_tiff_close. */
TIFF *pb_tiff_fdopen(int fd, const char *name, const char *mode, pb_tiff_state *state,
                     size_t max_alloc);

/* TIFFSetDirectory, guarded as above: false when it fails (the reason in
 * `state`; state->broken when the handle must only be closed). */
bool pb_tiff_set_directory(TIFF *tif, pb_tiff_state *state, tdir_t dir);

/* TIFFSetField, guarded: false when libtiff refuses the tag or the handle
 * broke (the reason in `state`). */
bool pb_tiff_set_field(TIFF *tif, pb_tiff_state *state, uint32_t tag, ...);

/* TIFFWriteDirectory and TIFFFlush, guarded: false when they fail. */
bool pb_tiff_write_directory(TIFF *tif, pb_tiff_state *state);
bool pb_tiff_flush(TIFF *tif, pb_tiff_state *state);

/* TIFFClose of a handle of pb_tiff_open or pb_tiff_fdopen (NULL: nothing),
 * guarded (closing a write handle writes what is pending); for a broken
 * one, the close of its descriptor only. */
void pb_tiff_close(TIFF *tif, pb_tiff_state *state);

/* Whether the failure just seen was a failed allocation: the handle broke,
 * errno is ENOMEM (the caller zeroes it before the call) or libtiff's
 * message says so.  Out of memory is never to be reported as a damaged
 * file. */
bool pb_tiff_out_of_memory(const pb_tiff_state *state);

/* The error of a failed libtiff call on `path`: when out of memory (above),
 * PB_ERR_NO_MEMORY, "out of memory DOING" and libtiff's reason if it gave
 * one; else `code`, "FAILED: " and the reason (pb_tiff_message). */
pb_result pb_tiff_failure(pb_error *err, const char *path, const pb_tiff_state *state,
                          pb_result code, const char *failed, const char *doing);

/* Up to `size` bytes of `fd` at `offset` into buf (pread, again after a
 * signal): fewer when the file ends first or a read fails (errno then
 * says why; the caller zeroes it before). */
size_t pb_tiff_pread(int fd, void *buf, size_t size, uint64_t offset);

/* The first 4 bytes of a classic or BigTIFF file, either byte order. */
bool pb_tiff_is_magic(const unsigned char magic[4]);

/* The operating system's reason for a failed write (pb_tiff_fdopen), else
 * the recorded message, else a placeholder. */
const char *pb_tiff_message(const pb_tiff_state *state);

#endif
