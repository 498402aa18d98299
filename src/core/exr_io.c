/* OpenEXRCore glue; see exr_io.h. */
#define _POSIX_C_SOURCE 200809L
#include "core/exr_io.h"

#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

bool pb_exr_is_magic(const unsigned char m[4])
{
    return m[0] == 0x76 && m[1] == 0x2f && m[2] == 0x31 && m[3] == 0x01;
}

void pb_exr_stream_init(pb_exr_stream *s, int fd)
{
    s->fd = fd;
    atomic_init(&s->quiet, 0);
    s->has_error = 0;
    s->read_errno = 0;
    s->message[0] = '\0';
    s->bound_ctxt = NULL;
    s->next_bound = NULL;
}

/* A write context reports its errors while it holds Core's context mutex
 * (exr_write_header, the chunk writers), and exr_get_user_data takes that
 * same mutex: asking Core for the stream from the callback deadlocks on
 * the first write error.  So a writer binds its stream to the context, and
 * the callback finds a bound stream here without calling into Core.  The
 * list holds the write contexts open at once (a few per thread). */
static pthread_mutex_t bound_lock = PTHREAD_MUTEX_INITIALIZER;
static pb_exr_stream *bound_streams;

void pb_exr_stream_bind(pb_exr_stream *s, exr_const_context_t ctxt)
{
    pthread_mutex_lock(&bound_lock);
    s->bound_ctxt = ctxt;
    s->next_bound = bound_streams;
    bound_streams = s;
    pthread_mutex_unlock(&bound_lock);
}

void pb_exr_stream_unbind(pb_exr_stream *s)
{
    pthread_mutex_lock(&bound_lock);
    for (pb_exr_stream **at = &bound_streams; *at; at = &(*at)->next_bound) {
        if (*at == s) {
            *at = s->next_bound;
            break;
        }
    }
    s->bound_ctxt = NULL;
    s->next_bound = NULL;
    pthread_mutex_unlock(&bound_lock);
}

static pb_exr_stream *bound_stream(exr_const_context_t ctxt)
{
    pthread_mutex_lock(&bound_lock);
    pb_exr_stream *s = bound_streams;
    while (s && s->bound_ctxt != ctxt)
        s = s->next_bound;
    pthread_mutex_unlock(&bound_lock);
    return s;
}

void pb_exr_error_fn(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    /* Unbound: a read context (Core locks only write contexts) or a write
     * context still inside exr_start_write, which holds no lock. */
    void *user = bound_stream(ctxt);
    if (user == NULL && (exr_get_user_data(ctxt, &user) != EXR_ERR_SUCCESS || user == NULL))
        return;
    pb_exr_stream *s = user;
    if (atomic_load(&s->quiet) || s->has_error)
        return;
    snprintf(s->message, sizeof s->message, "%s (%s)", msg ? msg : "",
             exr_get_error_code_as_string(code));
    s->has_error = 1;
}

/* Per thread, since a shared file's tile reads run on many at once. */
static _Thread_local int thread_read_errno;
static _Thread_local bool thread_alloc_failed;

static void *alloc_recorded(size_t bytes)
{
    void *p = malloc(bytes);
    if (p == NULL)
        thread_alloc_failed = true;
    return p;
}

static void free_recorded(void *p)
{
    free(p);
}

void pb_exr_read_initializer(exr_context_initializer_t *init, pb_exr_stream *s)
{
    *init = (exr_context_initializer_t)EXR_DEFAULT_CONTEXT_INITIALIZER;
    init->error_handler_fn = pb_exr_error_fn;
    init->user_data = s;
    init->read_fn = pb_exr_read_fn;
    init->size_fn = pb_exr_size_fn;
    init->alloc_fn = alloc_recorded;
    init->free_fn = free_recorded;
    init->flags = EXR_CONTEXT_FLAG_DISABLE_CHUNK_RECONSTRUCTION;
}

pb_result pb_exr_read_failure(const pb_exr_stream *s, exr_result_t rv, int *os_errno)
{
    /* errno ENOMEM: a failed malloc of a library Core calls (zlib's inflate
     * state), which Core reports as a chunk it cannot decompress. */
    bool no_memory = thread_alloc_failed || rv == EXR_ERR_OUT_OF_MEMORY ||
                     (rv != EXR_ERR_SUCCESS && errno == ENOMEM);
    errno = 0;
    int read_errno = thread_read_errno;
    thread_alloc_failed = false;
    thread_read_errno = 0;
    if (read_errno == 0 && !atomic_load(&s->quiet))
        read_errno = s->read_errno;
    *os_errno = read_errno;
    if (no_memory)
        return PB_ERR_NO_MEMORY;
    return read_errno != 0 ? PB_ERR_IO : PB_ERR_CORRUPT;
}

int64_t pb_exr_read_fn(exr_const_context_t ctxt, void *user, void *buffer, uint64_t size,
                       uint64_t offset, exr_stream_error_func_ptr_t error_cb)
{
    pb_exr_stream *s = user;
    uint64_t done = 0;
    while (done < size) {
        ssize_t n =
            pread(s->fd, (char *)buffer + done, (size_t)(size - done), (off_t)(offset + done));
        if (n < 0) {
            if (errno == EINTR)
                continue;
            thread_read_errno = errno;
            if (!atomic_load(&s->quiet) && s->read_errno == 0)
                s->read_errno = errno;
            if (error_cb)
                error_cb(ctxt, EXR_ERR_READ_IO, "read failed: %s", strerror(errno));
            return -1;
        }
        if (n == 0)
            break;
        done += (uint64_t)n;
    }
    return (int64_t)done;
}

int64_t pb_exr_size_fn(exr_const_context_t ctxt, void *user)
{
    (void)ctxt;
    pb_exr_stream *s = user;
    struct stat st;
    if (fstat(s->fd, &st) != 0)
        return -1;
    return (int64_t)st.st_size;
}

int64_t pb_exr_write_fn(exr_const_context_t ctxt, void *user, const void *buffer, uint64_t size,
                        uint64_t offset, exr_stream_error_func_ptr_t error_cb)
{
    pb_exr_stream *s = user;
    uint64_t done = 0;
    while (done < size) {
        ssize_t n = pwrite(s->fd, (const char *)buffer + done, (size_t)(size - done),
                           (off_t)(offset + done));
        if (n < 0) {
            if (errno == EINTR)
                continue;
            if (error_cb)
                error_cb(ctxt, EXR_ERR_WRITE_IO, "write failed: %s", strerror(errno));
            return -1;
        }
        done += (uint64_t)n;
    }
    return (int64_t)done;
}

const char *pb_exr_message(const pb_exr_stream *s, exr_result_t rv)
{
    return s->has_error && !atomic_load(&s->quiet) ? s->message : exr_get_default_error_message(rv);
}

static exr_result_t compress_or_store(exr_encode_pipeline_t *enc)
{
    const pb_exr_compress_wrap *wrap = enc->encoding_user_data;
    exr_result_t rv = wrap->original(enc);
    if (rv != EXR_ERR_SUCCESS)
        return rv;
    if (enc->compressed_bytes >= enc->packed_bytes) {
        if (enc->compressed_alloc_size < enc->packed_bytes)
            return EXR_ERR_OUT_OF_MEMORY;
        memcpy(enc->compressed_buffer, enc->packed_buffer, (size_t)enc->packed_bytes);
        enc->compressed_bytes = (size_t)enc->packed_bytes;
    }
    return EXR_ERR_SUCCESS;
}

void pb_exr_wrap_compressor(exr_encode_pipeline_t *enc, pb_exr_compress_wrap *wrap)
{
    if (!enc->compress_fn)
        return;
    /* A pipeline reused for the next chunk keeps the wrapper installed. */
    if (enc->compress_fn != compress_or_store)
        wrap->original = enc->compress_fn;
    enc->encoding_user_data = wrap;
    enc->compress_fn = compress_or_store;
}

static int32_t le32(const unsigned char *p)
{
    return (int32_t)((uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 |
                     (uint32_t)p[3] << 24);
}

int pb_exr_header_window(int fd, int64_t *width, int64_t *height)
{
    /* attributes: name NUL, type NUL, int32 size, value; an empty name ends
     * the header.  64 KiB holds the header of any file we could have read. */
    enum { SCAN = 1 << 16 };
    static const unsigned char magic[4] = {0x76, 0x2f, 0x31, 0x01};
    unsigned char *buf = malloc(SCAN);
    if (buf == NULL)
        return 0;
    ssize_t got = pread(fd, buf, SCAN, 0);
    size_t n = got > 0 ? (size_t)got : 0, at = 8;
    int found = 0;
    if (n < 8 || memcmp(buf, magic, 4) != 0)
        n = 0;
    while (!found && at < n && buf[at] != 0) {
        const unsigned char *name = buf + at;
        const unsigned char *name_end = memchr(name, 0, n - at);
        if (name_end == NULL)
            break;
        const unsigned char *type = name_end + 1;
        const unsigned char *type_end =
            type < buf + n ? memchr(type, 0, (size_t)(buf + n - type)) : NULL;
        if (type_end == NULL || (size_t)(buf + n - (type_end + 1)) < 4)
            break;
        int32_t size = le32(type_end + 1);
        const unsigned char *value = type_end + 5;
        if (size < 0 || (size_t)size > (size_t)(buf + n - value))
            break;
        if (strcmp((const char *)name, "dataWindow") == 0) {
            if (strcmp((const char *)type, "box2i") != 0 || size != 16)
                break;
            int64_t x0 = le32(value), y0 = le32(value + 4);
            int64_t x1 = le32(value + 8), y1 = le32(value + 12);
            if (x1 < x0 || y1 < y0)
                break;
            *width = x1 - x0 + 1;
            *height = y1 - y0 + 1;
            found = 1;
        }
        at = (size_t)(value - buf) + (size_t)size;
    }
    free(buf);
    return found;
}
