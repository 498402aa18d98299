/* The one temporary-file-and-rename protocol of the library (atomic_file.h):
 * every writer of a user's file (texture files, paint images, the bake
 * manifest) goes through it, so they all give the same guarantee.
 *
 * The order is what makes the new contents durable before they become
 * visible: the data is fsynced before the rename (else a crash could leave
 * the new name on an empty file), and the directory after it (else the
 * rename itself could be lost).  Writers that want speed over durability
 * (the texture writer's NO_SYNC flag) skip both syncs and keep the
 * atomicity.
 *
 * The temporary's name carries the process id and 64 bits: a name
 * another process cannot guess, in a directory others may write, and
 * O_EXCL makes a collision a retry, never a shared file.  The descriptor
 * stays ours until the commit, so the fsync is always possible even when a
 * library (libtiff, stdio) closes its own copy first.
 *
 * A killed writer leaves its temporary behind.  The first 32 of the 64
 * bits are a hash of the host name, so the next writer of the same target
 * can tell its own host's temporaries, and it removes those whose process
 * is gone (kill(pid, 0) says ESRCH): a temporary of another host (a shared
 * file system) or of a live process is never touched. */
#define _POSIX_C_SOURCE 200809L
#include "core/atomic_file.h"

#include "core/checked.h"

#include <errno.h>
#include <fcntl.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <dirent.h>
#include <signal.h>
#include <sys/random.h>
#include <time.h>
#include <unistd.h>

/* 64 unpredictable bits; should the kernel's source fail, a mix of a
 * counter and the clock still gives a name no earlier attempt had. */
uint64_t pb_atomic_random_bits(void)
{
    static atomic_uint_fast64_t counter;
    uint64_t r = 0;
    if (getrandom(&r, sizeof r, GRND_NONBLOCK) == (ssize_t)sizeof r)
        return r;
    struct timespec now;
    clock_gettime(CLOCK_REALTIME, &now);
    r = ((uint64_t)now.tv_sec << 30) ^ (uint64_t)now.tv_nsec;
    r ^= (atomic_fetch_add(&counter, 1) + 1) * UINT64_C(0x9e3779b97f4a7c15);
    return r;
}

static uint32_t host_tag(void)
{
    char host[256] = "";
    if (gethostname(host, sizeof host - 1) != 0)
        host[0] = '\0';
    uint32_t h = 2166136261u; /* FNV-1a */
    for (const char *c = host; *c; c++)
        h = (h ^ (unsigned char)*c) * 16777619u;
    return h;
}

/* Removes "<dir>/.<base>.pbtmp-<pid>-<tag><32 bits>" left by a dead
 * process of this host.  Best effort: a failure leaves the file. */
static void remove_stale_temporaries(const char *dir, const char *base, uint32_t tag)
{
    DIR *d = opendir(dir);
    if (d == NULL)
        return;
    size_t base_len = strlen(base);
    char tag_hex[9];
    snprintf(tag_hex, sizeof tag_hex, "%08x", (unsigned)tag);
    for (struct dirent *e; (e = readdir(d)) != NULL;) {
        const char *name = e->d_name;
        if (name[0] != '.' || strncmp(name + 1, base, base_len) != 0 ||
            strncmp(name + 1 + base_len, ".pbtmp-", 7) != 0)
            continue;
        const char *at = name + 1 + base_len + 7;
        char *end = NULL;
        errno = 0;
        long pid = strtol(at, &end, 10);
        if (errno != 0 || end == at || *end != '-' || pid <= 0 || pid == (long)getpid() ||
            strlen(end + 1) != 16 || strncmp(end + 1, tag_hex, 8) != 0 ||
            strspn(end + 1, "0123456789abcdef") != 16)
            continue;
        if (kill((pid_t)pid, 0) == 0 || errno != ESRCH)
            continue;
        unlinkat(dirfd(d), name, 0);
    }
    closedir(d);
}

pb_result pb_atomic_file_open(pb_atomic_file *f, const char *path, const char *kind, bool sync,
                              pb_error *err)
{
    f->path = path;
    f->kind = kind;
    f->temp = NULL;
    f->fd = -1;
    f->sync = sync;
    f->renamed = false;
    const char *slash = strrchr(path, '/');
    size_t dir_len = slash ? (size_t)(slash - path) + 1 : 0;
    const char *base = path + dir_len;
    if (base[0] == '\0')
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0, "the path names a directory");
    size_t size;
    if (!pb_add_size(strlen(path), 64, &size))
        return pb_error_set(err, PB_ERR_LIMIT, path, 0, "path too long");
    f->temp = malloc(size);
    if (f->temp == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
    uint32_t tag = host_tag();
    snprintf(f->temp, size, "%.*s", dir_len ? (int)dir_len : 1, dir_len ? path : ".");
    remove_stale_temporaries(f->temp, base, tag);
    for (int attempt = 0; attempt < 100; attempt++) {
        snprintf(f->temp, size, "%.*s.%s.pbtmp-%ld-%08x%08x", (int)dir_len, path, base,
                 (long)getpid(), (unsigned)tag, (unsigned)(pb_atomic_random_bits() & 0xffffffffu));
        f->fd = open(f->temp, O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        if (f->fd >= 0)
            return PB_OK;
        if (errno != EEXIST)
            break;
    }
    int e = errno;
    free(f->temp);
    f->temp = NULL;
    pb_result r = pb_error_set(err, PB_ERR_IO, path, 0,
                               "cannot create a temporary file beside the target: %s", strerror(e));
    errno = e; /* for pb_output_file_open, which words the message itself */
    return r;
}

int pb_atomic_file_dup(const pb_atomic_file *f, pb_error *err)
{
    int fd = fcntl(f->fd, F_DUPFD_CLOEXEC, 0);
    if (fd < 0)
        pb_error_set(err, PB_ERR_IO, f->path, 0, "cannot write the %s: %s", f->kind,
                     strerror(errno));
    return fd;
}

static int fsync_directory(const char *path)
{
    const char *slash = strrchr(path, '/');
    char *dir = slash ? strndup(path, (size_t)(slash - path) + 1) : strdup(".");
    if (dir == NULL) {
        errno = ENOMEM;
        return -1;
    }
    int fd = open(dir, O_RDONLY | O_CLOEXEC);
    free(dir);
    if (fd < 0)
        return -1;
    int rc = fsync(fd);
    int e = errno;
    close(fd);
    errno = e;
    return rc;
}

pb_result pb_atomic_file_commit(pb_atomic_file *f, pb_error *err)
{
    if (f->temp == NULL || f->fd < 0)
        return pb_error_set(err, PB_ERR_INTERNAL, f->path, 0, "the %s is not open", f->kind);
    pb_result r = PB_OK;
    if (f->sync && fsync(f->fd) != 0)
        r = pb_error_set(err, PB_ERR_IO, f->path, 0, "cannot sync the %s: %s", f->kind,
                         strerror(errno));
    int rc = close(f->fd);
    f->fd = -1;
    if (rc != 0 && r == PB_OK)
        r = pb_error_set(err, PB_ERR_IO, f->path, 0, "cannot write the %s: %s", f->kind,
                         strerror(errno));
    if (r == PB_OK && rename(f->temp, f->path) != 0)
        r = pb_error_set(err, PB_ERR_IO, f->path, 0,
                         "cannot rename the temporary file into place: %s", strerror(errno));
    if (r != PB_OK) {
        pb_atomic_file_discard(f);
        return r;
    }
    free(f->temp);
    f->temp = NULL;
    f->renamed = true;
    if (f->sync && fsync_directory(f->path) != 0)
        return errno == ENOMEM /* the directory's name could not be copied */
                   ? pb_error_set(err, PB_ERR_NO_MEMORY, f->path, 0,
                                  "written, but out of memory to sync its directory")
                   : pb_error_set(err, PB_ERR_IO, f->path, 0,
                                  "written, but the directory could not be synced: %s",
                                  strerror(errno));
    return PB_OK;
}

void pb_atomic_file_discard(pb_atomic_file *f)
{
    if (f->fd >= 0)
        close(f->fd);
    f->fd = -1;
    if (f->temp)
        unlink(f->temp);
    free(f->temp);
    f->temp = NULL;
}

pb_result pb_atomic_file_end(pb_atomic_file *f, pb_result status, pb_error *err)
{
    if (status != PB_OK) {
        pb_atomic_file_discard(f);
        return status;
    }
    return pb_atomic_file_commit(f, err);
}
