/* libtiff glue; see tiff_io.h. */
#include "core/tiff_io.h"

#include <stdarg.h>
#include <stdio.h>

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

TIFF *pb_tiff_fdopen(int fd, const char *name, const char *mode, pb_tiff_state *st,
                     size_t max_alloc)
{
    TIFFOpenOptions *opts = pb_tiff_options(st, max_alloc);
    if (opts == NULL)
        return NULL;
    TIFF *tif = TIFFFdOpenExt(fd, name, mode, opts);
    TIFFOpenOptionsFree(opts);
    return tif;
}

bool pb_tiff_is_magic(const unsigned char m[4])
{
    return (m[0] == 'I' && m[1] == 'I' && (m[2] == 42 || m[2] == 43) && m[3] == 0) ||
           (m[0] == 'M' && m[1] == 'M' && m[2] == 0 && (m[3] == 42 || m[3] == 43));
}

const char *pb_tiff_message(const pb_tiff_state *st)
{
    return st->has_error ? st->message : "no detail from libtiff";
}
