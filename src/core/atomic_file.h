/* Writing a file atomically, private to the library: the writer works on a
 * temporary file beside the target, and the target is replaced only once
 * that file is complete, so a reader sees the old file or the new one,
 * never a part, and a failed write leaves the target as it was.
 *
 *   pb_atomic_file f;
 *   r = pb_atomic_file_open(&f, path, "PNG file", true, err);
 *   ... write through f.fd (or a pb_atomic_file_dup of it) ...
 *   r = pb_atomic_file_end(&f, r, err);    commit if r is PB_OK, else discard
 *
 * Messages name the target (`path`), never the temporary. */
#ifndef PB_CORE_ATOMIC_FILE_H
#define PB_CORE_ATOMIC_FILE_H

#include "paintbake/core.h"

#include <stdbool.h>
#include <stdint.h>

typedef struct pb_atomic_file {
    const char *path; /* the target, the caller's string (kept alive by the caller) */
    const char *kind; /* what the messages call the file: "TIFF file", "manifest" */
    char *temp;       /* the temporary, or NULL once committed or discarded */
    int fd;           /* the temporary's descriptor (read and write), or -1 */
    bool sync;        /* fsync the file before the rename and the directory after */
    bool renamed;     /* the commit put the file in place (even if the directory sync failed) */
} pb_atomic_file;

/* 64 unpredictable bits (getrandom, else the clock and a counter): the
 * random part of every temporary name. */
uint64_t pb_atomic_random_bits(void);

/* Creates "<dir>/.<base>.pbtmp-<pid>-<random>" with O_EXCL beside `path`
 * (a rename across directories could cross file systems).  On failure
 * nothing is left and f needs no discard.  Errors: PB_ERR_INVALID_ARGUMENT
 * when the path names a directory, PB_ERR_IO when the file cannot be
 * created (errno is then left as the cause). */
pb_result pb_atomic_file_open(pb_atomic_file *f, const char *path, const char *kind, bool sync,
                              pb_error *err);

/* A new descriptor of the temporary for a library that closes the one it is
 * given (libtiff, stdio); f->fd stays open for the commit.  -1 and an
 * error when none is left. */
int pb_atomic_file_dup(const pb_atomic_file *f, pb_error *err);

/* Completes the write: fsync (when f->sync), close, rename over the target,
 * fsync of the directory (when f->sync).  On a failure before the rename
 * the temporary is removed and the target is untouched; when only the
 * directory sync fails the new file is in place and the error says so. */
pb_result pb_atomic_file_commit(pb_atomic_file *f, pb_error *err);

/* Closes and removes the temporary.  Accepts a committed or discarded f. */
void pb_atomic_file_discard(pb_atomic_file *f);

/* pb_atomic_file_commit when status is PB_OK, else pb_atomic_file_discard
 * and status. */
pb_result pb_atomic_file_end(pb_atomic_file *f, pb_result status, pb_error *err);

#endif
