/* OpenEXRCore glue shared by the paint-image reader/writer and the texture
 * files: I/O callbacks on a file descriptor (so Core never creates temp files
 * of its own and errors land in our records), an error callback that keeps
 * the first message, and the 3.1.5 "compressed == raw size" work-around. */
#ifndef PB_CORE_EXR_IO_H
#define PB_CORE_EXR_IO_H

#include "paintbake/core.h"

#include <openexr.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>

typedef struct pb_exr_stream {
    int fd;
    atomic_int quiet; /* set once a shared file is open: concurrent reads record nothing */
    int has_error;
    int read_errno; /* the OS's reason for the first failed read, else 0 */
    char message[512];
    exr_const_context_t bound_ctxt; /* pb_exr_stream_bind's context, or NULL */
    struct pb_exr_stream *next_bound;
} pb_exr_stream;

/* Starts a stream on `fd` with no error recorded. */
void pb_exr_stream_init(pb_exr_stream *stream, int fd);

/* A write context's stream must be bound to it right after exr_start_write
 * succeeds and unbound after exr_finish: Core holds the context's mutex
 * while it reports a write error, so the error callback cannot ask Core for
 * user_data (exr_io.c).  Read contexts need no binding. */
void pb_exr_stream_bind(pb_exr_stream *stream, exr_const_context_t ctxt);
void pb_exr_stream_unbind(pb_exr_stream *stream);

/* Callbacks for exr_context_initializer_t (user_data = the pb_exr_stream). */
void pb_exr_error_fn(exr_const_context_t ctxt, exr_result_t code, const char *msg);
int64_t pb_exr_read_fn(exr_const_context_t ctxt, void *user, void *buffer, uint64_t size,
                       uint64_t offset, exr_stream_error_func_ptr_t error_cb);
int64_t pb_exr_size_fn(exr_const_context_t ctxt, void *user);
int64_t pb_exr_write_fn(exr_const_context_t ctxt, void *user, const void *buffer, uint64_t size,
                        uint64_t offset, exr_stream_error_func_ptr_t error_cb);

/* A read context's initializer: our read, size and error callbacks on
 * `stream`, Core's allocations through pb_exr's allocator (below), no
 * chunk-table reconstruction of damaged files. */
void pb_exr_read_initializer(exr_context_initializer_t *init, pb_exr_stream *stream);

/* Why a Core read call (or our own read of a chunk's bytes) failed on this
 * thread:
 *  - PB_ERR_NO_MEMORY when an allocation failed since the last call: Core's
 *    own, through the initializer's allocator, whatever Core then called it
 *    (3.1.5 reports some as "corrupt values in data block leader"); rv
 *    EXR_ERR_OUT_OF_MEMORY; or errno ENOMEM after a failed call (zlib's
 *    allocations, which Core reports as undecodable data);
 *  - PB_ERR_IO, *os_errno the OS's reason, when a read failed (on this
 *    thread, or recorded in `stream` before it was shared);
 *  - else PB_ERR_CORRUPT: the file's content (after a call that succeeded:
 *    nothing at all).
 * Ask after a call that succeeded too: Core 3.1.5 goes on past some failed
 * allocations of exr_start_read and later calls the chunks it could not
 * index corrupt.  The thread's record is cleared (errno too), so call it
 * before a call's reads (discarding the result) and right after its
 * failure, before errno can change.  Core runs a chunk's reads and
 * allocations on the thread that asked for it, so concurrent tile reads
 * each see their own. */
pb_result pb_exr_read_failure(const pb_exr_stream *stream, exr_result_t rv, int *os_errno);

/* After exr_start_read failed: the data window of the file's first header,
 * read directly (Core refuses a window reaching 2^30 pixels a side as
 * "invalid" without telling its size, so a merely huge image would be
 * reported as corrupt).  Returns 1 and the width and height (each up to
 * 2^32) when the header has a well-formed, non-empty dataWindow box2i. */
int pb_exr_header_window(int fd, int64_t *width, int64_t *height);

/* The first 4 bytes of an OpenEXR file. */
bool pb_exr_is_magic(const unsigned char magic[4]);

/* The recorded message, or Core's default one for rv. */
const char *pb_exr_message(const pb_exr_stream *stream, exr_result_t rv);

/* Work-around for OpenEXRCore 3.1.5: a ZIP chunk whose compressed size equals
 * its raw size is stored compressed but read as raw.  After
 * exr_encoding_initialize, call pb_exr_wrap_compressor(&enc, &wrap): the
 * chunk is then stored raw whenever compression does not shrink it.  `wrap`
 * must outlive the encode calls. */
typedef struct pb_exr_compress_wrap {
    exr_result_t (*original)(exr_encode_pipeline_t *);
} pb_exr_compress_wrap;

void pb_exr_wrap_compressor(exr_encode_pipeline_t *enc, pb_exr_compress_wrap *wrap);

#endif
