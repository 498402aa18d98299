/* The public face of the atomic-file protocol (paintbake/core.h,
 * pb_output_file): a stdio stream on the temporary of core/atomic_file.c,
 * so a tool's output file gets the guarantee of the library's own writers
 * from the one implementation.  No fsync: a tool's listing is quickly
 * rewritten, what matters is that a failure leaves no partial file.
 *
 * Only a regular file (or a new one) is replaced: an existing device, pipe
 * or socket (/dev/stdout, /dev/null, a FIFO a reader waits on) is written
 * in place as fopen would, since renaming over it would replace the device
 * node itself; a directory is refused as fopen refuses it.  A stream
 * whose buffer could not be allocated is out of memory, never a problem of
 * the path (pb_error_set_errno). */
#define _POSIX_C_SOURCE 200809L
#include "core/atomic_file.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

struct pb_output_file {
    pb_atomic_file file;
    FILE *stream;
    bool direct; /* not a regular file: written in place, no temporary */
};

pb_result pb_output_file_open(const char *path, pb_output_file **out, FILE **out_stream,
                              pb_error *err)
{
    *out = NULL;
    *out_stream = NULL;
    pb_output_file *f = calloc(1, sizeof *f);
    if (f == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
    struct stat st;
    if (stat(path, &st) == 0 && !S_ISREG(st.st_mode)) {
        f->direct = true;
        f->file.path = path;
        f->stream = S_ISDIR(st.st_mode) ? NULL : fopen(path, "wb");
        if (f->stream == NULL) {
            int e = S_ISDIR(st.st_mode) ? EISDIR : errno;
            free(f);
            return pb_error_set_errno(err, e, path, 0, "cannot create");
        }
        *out = f;
        *out_stream = f->stream;
        return PB_OK;
    }
    pb_result r = pb_atomic_file_open(&f->file, path, "output", false, NULL);
    if (r != PB_OK) {
        /* the cause, as fopen would have said it */
        int e = r == PB_ERR_INVALID_ARGUMENT ? EISDIR : r == PB_ERR_NO_MEMORY ? ENOMEM : errno;
        free(f);
        return pb_error_set_errno(err, e, path, 0, "cannot create");
    }
    int fd = pb_atomic_file_dup(&f->file, NULL);
    f->stream = fd >= 0 ? fdopen(fd, "wb") : NULL;
    if (f->stream == NULL) {
        int e = errno;
        if (fd >= 0)
            close(fd);
        pb_atomic_file_discard(&f->file);
        free(f);
        return pb_error_set_errno(err, e, path, 0, "cannot create");
    }
    *out = f;
    *out_stream = f->stream;
    return PB_OK;
}

pb_result pb_output_file_close(pb_output_file *f, pb_result status, pb_error *err)
{
    if (f == NULL)
        return status;
    if (fflush(f->stream) != 0 && status == PB_OK)
        status = pb_error_set_errno(err, errno, f->file.path, 0, "cannot write");
    if (fclose(f->stream) != 0 && status == PB_OK)
        status = pb_error_set_errno(err, errno, f->file.path, 0, "cannot write");
    if (!f->direct)
        status = pb_atomic_file_end(&f->file, status, err);
    free(f);
    return status;
}
