/* paintbake core: result codes, the caller-owned error record, diagnostics.
 *
 * Every fallible function returns a pb_result and, when it fails, fills a
 * pb_error the caller passed in (which may be NULL).  The library never
 * prints, exits or reads the environment: a caller prints the record with
 * pb_error_format().  A pb_error belongs to one thread at a time; errors go
 * to the record of the failing call, never to a global "last error".
 *
 * Threads: every function here is reentrant.
 *
 * Options structs (pb_*_options) start with `size_t struct_size`: set it to
 * sizeof the struct, or leave it 0, which means the size this version of
 * the library was built with.  A zero-initialised struct (or a NULL
 * pointer) means every default.  A later version may add fields at the
 * end; it reads only the fields within the caller's struct_size.  A size
 * the library does not know (larger than its own, or smaller than the
 * first version's) is PB_ERR_INVALID_ARGUMENT with a message naming the
 * struct, before anything else is done.
 */
#ifndef PAINTBAKE_CORE_H
#define PAINTBAKE_CORE_H

#include <stddef.h>
#include <stdio.h>
#include <stdint.h>

#if defined(_WIN32) && defined(PB_BUILDING_LIBRARY)
#define PB_API __declspec(dllexport)
#elif defined(__GNUC__)
#define PB_API __attribute__((visibility("default")))
#else
#define PB_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

typedef enum pb_result {
    PB_OK = 0,
    PB_ERR_INVALID_ARGUMENT, /* the caller broke the contract (bad option, NULL) */
    PB_ERR_IO,               /* a file could not be opened, read or written */
    PB_ERR_PARSE,            /* malformed input: syntax, numbers, structure */
    PB_ERR_INVALID_INPUT,    /* well-formed but meaningless input (bad index, topology) */
    PB_ERR_LIMIT,            /* a size or count over a limit or that would overflow */
    PB_ERR_NO_MEMORY,
    PB_ERR_UNSUPPORTED, /* a valid feature this build does not handle */
    PB_ERR_NOT_FOUND,   /* an unknown name or id */
    PB_ERR_CORRUPT,     /* a file we wrote does not read back as we wrote it */
    PB_ERR_VERSION,     /* a file version this build does not know */
    PB_ERR_INTERNAL,
    /* the caller asked the operation to stop (pb_bake_options.abort_flag):
     * not a fault of the input, so a caller can tell it from a failure;
     * last so that the codes above keep their numbers */
    PB_ERR_CANCELLED
} pb_result;

/* A static, human-readable name for a code ("parse error"). */
PB_API const char *pb_result_string(pb_result code);

enum { PB_ERROR_FILE_SIZE = 512, PB_ERROR_WHERE_SIZE = 256, PB_ERROR_MESSAGE_SIZE = 1024 };

/* Where a failure happened and why.  `file` and `where` may be empty;
 * `line` is 0 when there is no line (binary files, built-in meshes).
 * `where` names a position inside the file other than a line: a JSON path
 * ("subdivs[0].poses[1]"), a tile or level, a face or crease index. */
typedef struct pb_error {
    pb_result code;
    long line;
    char file[PB_ERROR_FILE_SIZE];
    char where[PB_ERROR_WHERE_SIZE];
    char message[PB_ERROR_MESSAGE_SIZE];
} pb_error;

/* Resets a record to "no error".  Accepts NULL. */
PB_API void pb_error_clear(pb_error *err);

/* Fills `err` (if not NULL) and returns `code`, so a failing path can say
 * `return pb_error_set(err, PB_ERR_PARSE, path, line, "bad number '%s'", s);`.
 * `file` may be NULL.  The message is printf-formatted and truncated to fit. */
PB_API pb_result pb_error_set(pb_error *err, pb_result code, const char *file, long line,
                              const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;

#if defined(__clang_analyzer__) && !defined(PB_ERROR_SET_NO_MODEL)
/* For the static analyzer only (clang-tidy, scan-build): it cannot see into
 * error.c, so after every `r = pb_error_set(...)` it also explored the path
 * where the call "returned PB_OK" and reported the null dereferences that
 * follow an allocation failure.  This model tells it the result is `code`;
 * compiled code calls the function unchanged. */
static inline pb_result pb_error_set_model_(pb_result code, pb_result ignored)
{
    (void)ignored;
    return code;
}
#define pb_error_set(err, code, ...)                                                               \
    pb_error_set_model_((code), pb_error_set((err), (code), __VA_ARGS__))
#endif

/* The error of a system call that failed with `errnum` (errno, or the
 * code pthread_create returns) while doing what `format` says, as
 * "cannot open the file": ENOMEM is PB_ERR_NO_MEMORY and "cannot open the
 * file: out of memory" (the process ran out, the file is not at fault);
 * any other errnum is PB_ERR_IO and "cannot open the file: " followed by
 * the system's reason (strerror).  Fills `err` as pb_error_set does and
 * returns the code; `file` (the user's path) may be NULL. */
PB_API pb_result pb_error_set_errno(pb_error *err, int errnum, const char *file, long line,
                                    const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;

#if defined(__clang_analyzer__) && !defined(PB_ERROR_SET_NO_MODEL)
/* The analyzer's model of pb_error_set_errno (as pb_error_set's above):
 * the result is one of its two failure codes, never PB_OK. */
static inline pb_result pb_error_set_errno_model_(pb_result code)
{
    return code == PB_ERR_NO_MEMORY ? PB_ERR_NO_MEMORY : PB_ERR_IO;
}
#define pb_error_set_errno(err, errnum, ...)                                                       \
    pb_error_set_errno_model_(pb_error_set_errno((err), (errnum), __VA_ARGS__))
#endif

/* Sets the `where` field of an already-filled record (printf-formatted). */
PB_API void pb_error_set_where(pb_error *err, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* Writes "file:line: where: message" (parts that are empty are left out)
 * into `buffer` and returns it. */
PB_API const char *pb_error_format(const pb_error *err, char *buffer, size_t buffer_size);

/* Words of messages, the library's and its tools' alike.  pb_name_list
 * writes the names of the `count` elements of the array at `base` (element
 * size `stride`, the `char *` name at byte `offset` of each; NULL names are
 * skipped) into buf as "a, b, c", ending with "..." when they do not all
 * fit, or "(none)", so that an unknown name's message says what would have
 * been accepted.  Returns buf. */
PB_API const char *pb_name_list(char *buf, size_t size, const void *base, size_t count,
                                size_t stride, size_t offset);

/* `one` when n is 1, else `many`: "%zu %s", n, pb_plural(n, "vertex", "vertices"). */
static inline const char *pb_plural(size_t n, const char *one, const char *many)
{
    return n == 1 ? one : many;
}

/* A warning sink for non-fatal diagnostics (an unknown OBJ tag, say).  The
 * library calls it on the calling thread; NULL means warnings are dropped. */
typedef void (*pb_warning_fn)(void *user, const char *file, long line, const char *message);

typedef struct pb_diagnostics {
    pb_warning_fn warning;
    void *user;
} pb_diagnostics;

/* A file written atomically, by the protocol of the library's own writers
 * (texture files, images, the manifest): the stream writes a temporary
 * beside `path`; closing with PB_OK renames it over `path`, closing with an
 * error removes it, so a reader sees the old file or the new one and a
 * failed write leaves `path` as it was.  For tools writing a user's file
 * (paintbake dice -o, eval -o, sample -o).  No fsync: atomic, not durable.
 * Messages name `path`: "cannot create: <reason>", "cannot write: <reason>". */
typedef struct pb_output_file pb_output_file;

PB_API pb_result pb_output_file_open(const char *path, pb_output_file **out, FILE **out_stream,
                                     pb_error *err);
/* Flushes and closes the stream, then commits (status PB_OK) or discards
 * (any other status, which is returned).  Frees f; accepts NULL. */
PB_API pb_result pb_output_file_close(pb_output_file *f, pb_result status, pb_error *err);

/* The library's version, "MAJOR.MINOR.PATCH". */
PB_API const char *pb_version_string(void);

#ifdef __cplusplus
}
#endif
#endif
