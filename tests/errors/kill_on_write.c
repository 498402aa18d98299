/* A test-only shim for LD_PRELOAD: the process is killed with SIGKILL at its
 * first write to a file whose name holds ".pbtmp-" (the atomic-file
 * protocol's temporary), so a CLI run dies in the middle of writing its
 * output as under `kill -9`, at the same point every time.  Wrapped: write
 * and pwrite (our OpenEXR and TIFF streams), fwrite (libpng), and fflush
 * and fclose, where a stream the program printed into (glibc's fprintf
 * writes through internal calls no preload can wrap) first reaches the
 * file.  killed_writer.sh uses it. */
#define _GNU_SOURCE
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <dlfcn.h>
#include <sys/syscall.h>
#include <sys/types.h>
#include <unistd.h>

ssize_t write(int fd, const void *buf, size_t count);
size_t fwrite(const void *p, size_t size, size_t count, FILE *f);
int fflush(FILE *f);
int fclose(FILE *f);
ssize_t pwrite(int fd, const void *buf, size_t count, off_t offset);

static void die_on_temporary(int fd)
{
    char link[64], target[4096];
    snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
    ssize_t n = readlink(link, target, sizeof target - 1);
    if (n <= 0)
        return;
    target[n] = '\0';
    if (strstr(target, ".pbtmp-") != NULL)
        raise(SIGKILL);
}

ssize_t write(int fd, const void *buf, size_t count)
{
    die_on_temporary(fd);
    return (ssize_t)syscall(SYS_write, fd, buf, count);
}

ssize_t pwrite(int fd, const void *buf, size_t count, off_t offset)
{
    die_on_temporary(fd);
    return (ssize_t)syscall(SYS_pwrite64, fd, buf, count, offset);
}

typedef size_t (*fwrite_fn)(const void *, size_t, size_t, FILE *);
typedef int (*stream_fn)(FILE *);

/* glibc's own `name`. */
static void *next_symbol(const char *name)
{
    return dlsym(RTLD_NEXT, name);
}

static void die_on_stream(FILE *f)
{
    if (f != NULL)
        die_on_temporary(fileno(f));
}

size_t fwrite(const void *p, size_t size, size_t count, FILE *f)
{
    die_on_stream(f);
    fwrite_fn next;
    void *sym = next_symbol("fwrite");
    memcpy(&next, &sym, sizeof next); /* ISO C has no object-to-function cast */
    return next(p, size, count, f);
}

int fflush(FILE *f)
{
    die_on_stream(f);
    stream_fn next;
    void *sym = next_symbol("fflush");
    memcpy(&next, &sym, sizeof next);
    return next(f);
}

int fclose(FILE *f)
{
    die_on_stream(f);
    stream_fn next;
    void *sym = next_symbol("fclose");
    memcpy(&next, &sym, sizeof next);
    return next(f);
}
