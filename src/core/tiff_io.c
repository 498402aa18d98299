/* libtiff glue; see tiff_io.h.
 *
 * Writing goes through our own client procedures on the descriptor, not
 * TIFFFdOpen's: libtiff reports a failed write as "Write error at scanline
 * 64" or "Error writing TIFF header" and drops errno, while the user needs
 * the operating system's reason (a full disk, a quota).  Our write procedure
 * keeps the errno of the first failure, and pb_tiff_message prefers it.
 *
 * The escape from a libtiff 4.5 handle whose tag lists broke on a failed
 * allocation (tiff_io.h) is a longjmp from the error handler, as libjpeg's
 * and libpng's users do: the handler is the one place that hears of the
 * failure before libtiff walks the list, and libtiff holds no lock or
 * resource we need back in the frames skipped (its memory of the handle
 * is lost either way). */
#define _POSIX_C_SOURCE 200809L
#include "core/tiff_io.h"

#include <errno.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

/* The messages of libtiff 4.5's allocation failures that leave a handle
 * unusable (tiff_io.h), or NULL. */
static const char *breaking_failure(const char *fmt)
{
    static const char *const said[] = {
        "Failed to allocate space for list of custom values", /* _TIFFVSetField */
        "Failed to allocate fields array",                    /* _TIFFMergeFields */
    };
    for (size_t i = 0; i < sizeof said / sizeof said[0]; i++)
        if (strstr(fmt, said[i]))
            return said[i];
    return NULL;
}

static int tiff_error_fn(TIFF *tif, void *user, const char *module, const char *fmt, va_list ap)
{
    (void)tif;
    pb_tiff_state *st = user;
    if (st && !st->has_error) {
        char text[448];
        vsnprintf(text, sizeof text, fmt, ap);
        snprintf(st->message, sizeof st->message, "%s%s%s", module ? module : "",
                 module ? ": " : "", text);
        st->has_error = 1;
    }
    const char *breaks = st ? breaking_failure(fmt) : NULL;
    if (breaks) {
        st->broken = true;
        snprintf(st->message, sizeof st->message, "%s", breaks);
        st->has_error = 1;
        errno = ENOMEM;
        if (st->escape)
            longjmp(*st->escape, 1);
    }
    return 1; /* handled: libtiff's global handler is never reached */
}

static int tiff_warning_fn(TIFF *tif, void *user, const char *module, const char *fmt, va_list ap)
{
    (void)tif, (void)user, (void)module, (void)fmt, (void)ap;
    return 1;
}

TIFFOpenOptions *pb_tiff_options(pb_tiff_state *st, size_t max_alloc)
{
    TIFFOpenOptions *opts = TIFFOpenOptionsAlloc();
    if (opts == NULL)
        return NULL;
    TIFFOpenOptionsSetErrorHandlerExtR(opts, tiff_error_fn, st);
    TIFFOpenOptionsSetWarningHandlerExtR(opts, tiff_warning_fn, st);
    if (max_alloc)
        TIFFOpenOptionsSetMaxSingleMemAlloc(opts, (tmsize_t)max_alloc);
    return opts;
}

TIFF *pb_tiff_open(const char *path, const char *mode, pb_tiff_state *st, size_t max_alloc)
{
    TIFFOpenOptions *opts = pb_tiff_options(st, max_alloc);
    if (opts == NULL)
        return NULL;
    TIFF *tif = TIFFOpenExt(path, mode, opts);
    TIFFOpenOptionsFree(opts);
    return tif;
}

static tmsize_t fd_read(thandle_t h, void *buf, tmsize_t size)
{
    pb_tiff_state *st = h;
    size_t done = 0;
    while (done < (size_t)size) {
        ssize_t n = read(st->fd, (char *)buf + done, (size_t)size - done);
        if (n < 0 && errno == EINTR)
            continue;
        if (n < 0)
            return -1;
        if (n == 0)
            break;
        done += (size_t)n;
    }
    return (tmsize_t)done;
}

static tmsize_t fd_write(thandle_t h, void *buf, tmsize_t size)
{
    pb_tiff_state *st = h;
    size_t done = 0;
    while (done < (size_t)size) {
        ssize_t n = write(st->fd, (const char *)buf + done, (size_t)size - done);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0) {
            if (st->write_errno == 0)
                st->write_errno = n < 0 ? errno : ENOSPC;
            return -1;
        }
        done += (size_t)n;
    }
    return (tmsize_t)done;
}

static toff_t fd_seek(thandle_t h, toff_t offset, int whence)
{
    pb_tiff_state *st = h;
    if (offset > (toff_t)INT64_MAX)
        return (toff_t)-1;
    off_t at = lseek(st->fd, (off_t)offset, whence);
    return at < 0 ? (toff_t)-1 : (toff_t)at;
}

static int fd_close(thandle_t h)
{
    pb_tiff_state *st = h;
    int rc = close(st->fd);
    st->fd = -1;
    return rc;
}

static toff_t fd_size(thandle_t h)
{
    pb_tiff_state *st = h;
    struct stat sb;
    return fstat(st->fd, &sb) == 0 ? (toff_t)sb.st_size : 0;
}

/* Read handles map the file, as TIFFFdOpen's do: libtiff then reads
 * directories and tiles from the mapping instead of allocating buffers the
 * size a (possibly damaged) header claims. */
static int fd_map(thandle_t h, void **base, toff_t *size)
{
    pb_tiff_state *st = h;
    struct stat sb;
    if (fstat(st->fd, &sb) != 0 || sb.st_size <= 0)
        return 0;
    void *p = mmap(NULL, (size_t)sb.st_size, PROT_READ, MAP_SHARED, st->fd, 0);
    if (p == MAP_FAILED)
        return 0;
    st->map_base = p;
    st->map_size = (size_t)sb.st_size;
    *base = p;
    *size = (toff_t)sb.st_size;
    return 1;
}

static void fd_unmap(thandle_t h, void *base, toff_t size)
{
    pb_tiff_state *st = h;
    if (base == st->map_base)
        st->map_base = NULL;
    munmap(base, (size_t)size);
}

static void drop_mapping(pb_tiff_state *st)
{
    if (st->map_base)
        munmap(st->map_base, st->map_size);
    st->map_base = NULL;
}

/* TIFFClientOpenExt on st->fd, guarded (tiff_io.h). */
static TIFF *open_guarded(const char *name, const char *mode, pb_tiff_state *st,
                          TIFFOpenOptions *opts)
{
    TIFF *volatile tif = NULL;
    jmp_buf escape;
    st->escape = &escape;
    if (setjmp(escape) == 0)
        tif = TIFFClientOpenExt(name, mode, st, fd_read, fd_write, fd_seek, fd_close, fd_size,
                                fd_map, fd_unmap, opts);
    else
        drop_mapping(st); /* the half-open TIFF is lost; fd stays the caller's */
    st->escape = NULL;
    return tif;
}

TIFF *pb_tiff_fdopen(int fd, const char *name, const char *mode, pb_tiff_state *st,
                     size_t max_alloc)
{
    TIFFOpenOptions *opts = pb_tiff_options(st, max_alloc);
    if (opts == NULL)
        return NULL;
    st->fd = fd;
    st->write_errno = 0;
    st->broken = false;
    st->map_base = NULL;
    TIFF *tif = open_guarded(name, mode, st, opts);
    TIFFOpenOptionsFree(opts);
    return tif;
}

bool pb_tiff_set_directory(TIFF *tif, pb_tiff_state *st, tdir_t dir)
{
    if (st->broken)
        return false;
    volatile int ok = 0;
    jmp_buf escape;
    st->escape = &escape;
    if (setjmp(escape) == 0)
        ok = TIFFSetDirectory(tif, dir);
    st->escape = NULL;
    return ok != 0;
}

void pb_tiff_close(TIFF *tif, pb_tiff_state *st)
{
    if (tif == NULL)
        return;
    if (!st->broken) {
        TIFFClose(tif);
        return;
    }
    drop_mapping(st);
    if (st->fd >= 0)
        close(st->fd);
    st->fd = -1;
}

bool pb_tiff_is_magic(const unsigned char m[4])
{
    return (m[0] == 'I' && m[1] == 'I' && (m[2] == 42 || m[2] == 43) && m[3] == 0) ||
           (m[0] == 'M' && m[1] == 'M' && m[2] == 0 && (m[3] == 42 || m[3] == 43));
}

const char *pb_tiff_message(const pb_tiff_state *st)
{
    if (st->write_errno != 0)
        return strerror(st->write_errno);
    return st->has_error ? st->message : "no detail from libtiff";
}
