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
#include <fcntl.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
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

/* `text` without the file's name and ": " in front: the caller names the
 * file (libtiff's messages of a read through its procedures start with
 * it or give it as the module, those of a read from a mapping did not). */
static const char *without_name(TIFF *tif, const char *text)
{
    const char *name = tif ? TIFFFileName(tif) : NULL;
    const size_t n = name ? strlen(name) : 0;
    if (n > 0 && strncmp(text, name, n) == 0 && text[n] == ':' && text[n + 1] == ' ')
        return text + n + 2;
    return text;
}

static int tiff_error_fn(TIFF *tif, void *user, const char *module, const char *fmt, va_list ap)
{
    pb_tiff_state *st = user;
    if (st && !st->has_error) {
        char text[448];
        vsnprintf(text, sizeof text, fmt, ap);
        const char *name = tif ? TIFFFileName(tif) : NULL;
        if (module && name && strcmp(module, name) == 0)
            module = NULL; /* the caller names the file */
        snprintf(st->message, sizeof st->message, "%s%s%s", module ? module : "",
                 module ? ": " : "", without_name(tif, text));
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

size_t pb_tiff_pread(int fd, void *buf, size_t size, uint64_t offset)
{
    size_t done = 0;
    while (done < size && offset + done <= (uint64_t)INT64_MAX) {
        ssize_t n = pread(fd, (char *)buf + done, size - done, (off_t)(offset + done));
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            break;
        done += (size_t)n;
    }
    return done;
}

/* Read handles keep their own position (read_at) and read with pread, so
 * no two handles, nor a handle and anyone else holding the descriptor,
 * share a file position. */
static tmsize_t fd_read(thandle_t h, void *buf, tmsize_t size)
{
    pb_tiff_state *st = h;
    const int before = errno; /* may be an earlier ENOMEM, which must stay said */
    errno = 0;
    const size_t done = pb_tiff_pread(st->fd, buf, (size_t)size, st->read_at);
    st->read_at += done;
    if (done < (size_t)size && errno != 0)
        return -1;
    errno = before;
    return (tmsize_t)done;
}

/* Write handles read (libtiff rarely does) and write at the descriptor's
 * own position, which their file's other descriptors share. */
static tmsize_t stream_read(thandle_t h, void *buf, tmsize_t size)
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

static toff_t fd_size(thandle_t h);

static toff_t read_seek(thandle_t h, toff_t offset, int whence)
{
    pb_tiff_state *st = h;
    uint64_t base = whence == SEEK_SET ? 0 : whence == SEEK_CUR ? st->read_at : fd_size(h);
    /* libtiff passes a negative SEEK_CUR or SEEK_END offset as its two's
     * complement: the sum wraps back into range */
    const uint64_t at = base + (uint64_t)offset;
    if (at > (uint64_t)INT64_MAX)
        return (toff_t)-1;
    st->read_at = at;
    return (toff_t)at;
}

static tmsize_t no_write(thandle_t h, void *buf, tmsize_t size)
{
    (void)h, (void)buf, (void)size;
    errno = EBADF;
    return -1;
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

/* No handle maps its file: a file truncated in place (a `cp` over it, an
 * rsync --inplace) while it is open would turn the next read of a page
 * past its new end into SIGBUS, where a read returns short and the tile
 * is said to be truncated.  libtiff then reads directories and tiles into
 * buffers it allocates; a large tile's buffer grows as its bytes arrive
 * (libtiff 4.5's TIFFReadAndRealloc), so a size a damaged header claims
 * costs no more than the file holds, and max_alloc caps each allocation. */
static int no_map(thandle_t h, void **base, toff_t *size)
{
    (void)h, (void)base, (void)size;
    return 0;
}

static void no_unmap(thandle_t h, void *base, toff_t size)
{
    (void)h, (void)base, (void)size;
}

/* Runs call(ctx), one libtiff call, guarded (tiff_io.h): false when it
 * failed or escaped, and for a handle already broken, without running it. */
static bool guarded(pb_tiff_state *st, int (*call)(void *ctx), void *ctx)
{
    if (st->broken)
        return false;
    volatile int ok = 0;
    jmp_buf escape;
    st->escape = &escape;
    if (setjmp(escape) == 0)
        ok = call(ctx);
    st->escape = NULL;
    return ok != 0 && !st->broken;
}

typedef struct open_call {
    const char *name, *mode;
    pb_tiff_state *st;
    TIFFOpenOptions *opts;
    TIFF *tif;
} open_call;

static int run_open(void *ctx)
{
    open_call *c = ctx;
    const bool reading = c->mode[0] == 'r';
    c->tif = TIFFClientOpenExt(c->name, c->mode, c->st, reading ? fd_read : stream_read,
                               reading ? no_write : fd_write, reading ? read_seek : fd_seek,
                               fd_close, fd_size, no_map, no_unmap, c->opts);
    return c->tif != NULL;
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
    st->read_at = 0;
    open_call c = {name, mode, st, opts, NULL};
    if (!guarded(st, run_open, &c))
        c.tif = NULL; /* a half-open TIFF that escaped is lost; fd stays the caller's */
    TIFFOpenOptionsFree(opts);
    return c.tif;
}

TIFF *pb_tiff_open(const char *path, pb_tiff_state *st, size_t max_alloc)
{
    const int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        const int e = errno;
        st->broken = false;
        st->write_errno = 0;
        st->open_errno = e;
        snprintf(st->message, sizeof st->message, "%s", strerror(e));
        st->has_error = 1;
        errno = e;
        return NULL;
    }
    TIFF *tif = pb_tiff_fdopen(fd, path, "r", st, max_alloc);
    if (tif == NULL)
        close(fd);
    return tif;
}

typedef struct tif_call {
    TIFF *tif;
    tdir_t dir;
    uint32_t tag;
    va_list *values;
} tif_call;

static int run_set_directory(void *ctx)
{
    const tif_call *c = ctx;
    return TIFFSetDirectory(c->tif, c->dir);
}

bool pb_tiff_set_directory(TIFF *tif, pb_tiff_state *st, tdir_t dir)
{
    tif_call c = {.tif = tif, .dir = dir};
    return guarded(st, run_set_directory, &c);
}

static int run_set_field(void *ctx)
{
    const tif_call *c = ctx;
    return TIFFVSetField(c->tif, c->tag, *c->values);
}

bool pb_tiff_set_field(TIFF *tif, pb_tiff_state *st, uint32_t tag, ...)
{
    va_list values;
    va_start(values, tag);
    tif_call c = {.tif = tif, .tag = tag, .values = &values};
    const bool ok = guarded(st, run_set_field, &c);
    va_end(values);
    return ok;
}

static int run_write_directory(void *ctx)
{
    const tif_call *c = ctx;
    return TIFFWriteDirectory(c->tif);
}

bool pb_tiff_write_directory(TIFF *tif, pb_tiff_state *st)
{
    tif_call c = {.tif = tif};
    return guarded(st, run_write_directory, &c);
}

static int run_flush(void *ctx)
{
    const tif_call *c = ctx;
    return TIFFFlush(c->tif);
}

bool pb_tiff_flush(TIFF *tif, pb_tiff_state *st)
{
    tif_call c = {.tif = tif};
    return guarded(st, run_flush, &c);
}

static int run_close(void *ctx)
{
    const tif_call *c = ctx;
    TIFFClose(c->tif);
    return 1;
}

void pb_tiff_close(TIFF *tif, pb_tiff_state *st)
{
    if (tif == NULL)
        return;
    /* a write handle's close writes what is pending, which may break it */
    tif_call c = {.tif = tif};
    if (guarded(st, run_close, &c))
        return;
    if (st->fd >= 0)
        close(st->fd);
    st->fd = -1;
}

bool pb_tiff_out_of_memory(const pb_tiff_state *st)
{
    if (st->broken)
        return true;
    /* a failed write is the disk's, not memory; but a bad address is
     * libtiff writing from a buffer it could not allocate */
    if (st->write_errno != 0 && st->write_errno != EFAULT)
        return false;
    if (st->write_errno == EFAULT)
        return true;
    if (errno == ENOMEM)
        return true;
    /* libtiff's checked allocation of no elements (a directory of no
     * entries, read through the procedures) fails with its allocation
     * message: the file is damaged, memory is not short */
    if (st->has_error && strstr(st->message, "(0 elements of"))
        return false;
    static const char *const said[] = {"Insertion in tif_map_dir",
                                       "Failed to allocate",
                                       "Out of memory",
                                       "out of memory",
                                       "No space for",
                                       "Cannot allocate",
                                       "insufficient memory"};
    for (size_t i = 0; st->has_error && i < sizeof said / sizeof said[0]; i++)
        if (strstr(st->message, said[i]))
            return true;
    return false;
}

pb_result pb_tiff_failure(pb_error *err, const char *path, const pb_tiff_state *st, pb_result code,
                          const char *failed, const char *doing)
{
    if (!pb_tiff_out_of_memory(st))
        return pb_error_set(err, code, path, 0, "%s: %s", failed, pb_tiff_message(st));
    if (st->has_error)
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory %s: %s", doing,
                            pb_tiff_message(st));
    return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory %s", doing);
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
