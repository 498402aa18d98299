/* OpenEXRCore glue shared by the paint-image reader/writer and the texture
 * files: I/O callbacks on a file descriptor (so Core never creates temp files
 * of its own and errors land in our records), an error callback that keeps
 * the first message, and the 3.1.5 "compressed == raw size" work-around. */
#ifndef PB_CORE_EXR_IO_H
#define PB_CORE_EXR_IO_H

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
