/* Result codes and the caller-owned error record (see include/paintbake/core.h).
 * Messages are formatted once, at the failing call, into the caller's record,
 * so concurrent callers never share state.
 *
 * A failed system call is worded in one place, pb_error_set_errno: ENOMEM
 * from open, fopen, opendir, mkdir or a thread's start means the process ran
 * out of memory, not that the file is at fault, and every caller that would
 * otherwise print strerror's "Cannot allocate memory" under an I/O code
 * says "out of memory" under PB_ERR_NO_MEMORY instead. */
#define _POSIX_C_SOURCE 200809L /* the XSI strerror_r: reentrant, as core.h promises */
#define PB_ERROR_SET_NO_MODEL   /* the definitions below are the real ones */
#include "paintbake/core.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

const char *pb_result_string(pb_result code)
{
    switch (code) {
    case PB_OK:
        return "success";
    case PB_ERR_INVALID_ARGUMENT:
        return "invalid argument";
    case PB_ERR_IO:
        return "i/o error";
    case PB_ERR_PARSE:
        return "parse error";
    case PB_ERR_INVALID_INPUT:
        return "invalid input";
    case PB_ERR_LIMIT:
        return "limit exceeded";
    case PB_ERR_NO_MEMORY:
        return "out of memory";
    case PB_ERR_UNSUPPORTED:
        return "unsupported";
    case PB_ERR_NOT_FOUND:
        return "not found";
    case PB_ERR_CORRUPT:
        return "corrupt data";
    case PB_ERR_VERSION:
        return "unknown version";
    case PB_ERR_INTERNAL:
        return "internal error";
    case PB_ERR_CANCELLED:
        return "cancelled";
    }
    return "unknown result code";
}

void pb_error_clear(pb_error *err)
{
    if (err == NULL)
        return;
    err->code = PB_OK;
    err->line = 0;
    err->file[0] = '\0';
    err->where[0] = '\0';
    err->message[0] = '\0';
}

pb_result pb_error_set(pb_error *err, pb_result code, const char *file, long line,
                       const char *format, ...)
{
    if (err == NULL)
        return code;
    err->code = code;
    err->line = line;
    err->where[0] = '\0';
    snprintf(err->file, sizeof err->file, "%s", file ? file : "");
    va_list args;
    va_start(args, format);
    vsnprintf(err->message, sizeof err->message, format, args);
    va_end(args);
    return code;
}

pb_result pb_error_set_errno(pb_error *err, int errnum, const char *file, long line,
                             const char *format, ...)
{
    const pb_result code = errnum == ENOMEM ? PB_ERR_NO_MEMORY : PB_ERR_IO;
    if (err == NULL)
        return code;
    char failed[PB_ERROR_MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(failed, sizeof failed, format, args);
    va_end(args);
    char reason[128];
    if (code == PB_ERR_NO_MEMORY)
        snprintf(reason, sizeof reason, "out of memory");
    else if (strerror_r(errnum, reason, sizeof reason) != 0)
        snprintf(reason, sizeof reason, "error %d", errnum);
    return pb_error_set(err, code, file, line, "%s: %s", failed, reason);
}

void pb_error_set_where(pb_error *err, const char *format, ...)
{
    if (err == NULL)
        return;
    va_list args;
    va_start(args, format);
    vsnprintf(err->where, sizeof err->where, format, args);
    va_end(args);
}

const char *pb_error_format(const pb_error *err, char *buffer, size_t buffer_size)
{
    if (buffer == NULL || buffer_size == 0)
        return "";
    if (err == NULL) {
        snprintf(buffer, buffer_size, "no error record");
        return buffer;
    }
    size_t used = 0;
    buffer[0] = '\0';
#define PB_APPEND(...)                                                                             \
    do {                                                                                           \
        if (used < buffer_size) {                                                                  \
            int n = snprintf(buffer + used, buffer_size - used, __VA_ARGS__);                      \
            used += n > 0 ? (size_t)n : 0;                                                         \
        }                                                                                          \
    } while (0)
    if (err->file[0] != '\0') {
        PB_APPEND("%s", err->file);
        if (err->line > 0)
            PB_APPEND(":%ld", err->line);
        PB_APPEND(": ");
    }
    if (err->where[0] != '\0')
        PB_APPEND("%s: ", err->where);
    PB_APPEND("%s", err->message[0] ? err->message : pb_result_string(err->code));
#undef PB_APPEND
    return buffer;
}

const char *pb_version_string(void)
{
    return PB_VERSION_STRING;
}
