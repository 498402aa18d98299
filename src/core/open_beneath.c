/* Opening the files of a bake (open_beneath.h).
 *
 * Design.  A path is walked one component at a time with openat and
 * O_NOFOLLOW, from the directory descriptor the reader took when it opened
 * the bake: a symbolic link anywhere inside the bake is refused (a bake
 * never writes one, and one pointing outside would let a manifest read any
 * file), and the files read are those of the directory that was opened,
 * whatever has been renamed over its path since (a rebake commits by
 * renaming a whole new directory over the old one, bake/output_dir.c).
 * openat2's RESOLVE_NO_SYMLINKS would do the walk in one call, but not on
 * kernels before 5.6.  The last component is opened with O_NONBLOCK, so a
 * FIFO cannot hang the open, and fstat must then say a regular file before
 * a byte is read; the flag is cleared again for the reads. */
#define _GNU_SOURCE
#include "core/open_beneath.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

enum { MAX_COMPONENT = 255 };

/* True when the directory open as dir_fd is no longer the one at dir_path
 * (renamed away, replaced or removed). */
static int directory_moved(int dir_fd, const char *dir_path)
{
    struct stat was, now;
    if (fstat(dir_fd, &was) != 0)
        return 0;
    if (was.st_nlink == 0)
        return 1;
    if (dir_path == NULL)
        return 0;
    return stat(dir_path, &now) != 0 || now.st_dev != was.st_dev || now.st_ino != was.st_ino;
}

/* The component at dir_fd / name was refused with ELOOP or ENOTDIR: a
 * symbolic link, said plainly (else the OS's reason). */
static pb_result refused_component(int dir_fd, const char *name, const char *shown, int e,
                                   pb_error *err)
{
    struct stat st;
    if (fstatat(dir_fd, name, &st, AT_SYMLINK_NOFOLLOW) == 0 && S_ISLNK(st.st_mode))
        return pb_error_set(err, PB_ERR_INVALID_INPUT, shown, 0,
                            "'%s' is a symbolic link: the files of a bake are read only from "
                            "inside its directory, never through a link",
                            name);
    return pb_error_set_errno(err, e, shown, 0, "cannot open");
}

/* The last component: opened without blocking, then required regular. */
static pb_result open_last(int dir_fd, const char *name, const char *shown, int nofollow,
                           int *out_fd, pb_error *err)
{
    int fd = openat(dir_fd, name, O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY | nofollow);
    if (fd < 0)
        return nofollow && errno == ELOOP ? refused_component(dir_fd, name, shown, errno, err)
                                          : pb_error_set_errno(err, errno, shown, 0, "cannot open");
    struct stat st;
    if (fstat(fd, &st) != 0) {
        int e = errno;
        close(fd);
        return pb_error_set_errno(err, e, shown, 0, "cannot stat");
    }
    if (!S_ISREG(st.st_mode)) {
        close(fd);
        return pb_error_set(err, PB_ERR_INVALID_INPUT, shown, 0,
                            "not a regular file (a %s): refused, it could block or never end",
                            S_ISDIR(st.st_mode)    ? "directory"
                            : S_ISFIFO(st.st_mode) ? "FIFO"
                            : S_ISCHR(st.st_mode)  ? "character device"
                            : S_ISBLK(st.st_mode)  ? "block device"
                            : S_ISSOCK(st.st_mode) ? "socket"
                                                   : "special file");
    }
    int flags = fcntl(fd, F_GETFL);
    if (flags >= 0)
        (void)fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
    *out_fd = fd;
    return PB_OK;
}

pb_result pb_open_beneath(int dir_fd, const char *dir_path, const char *rel, const char *shown,
                          int *out_fd, pb_error *err)
{
    *out_fd = -1;
    if (dir_fd == AT_FDCWD)
        return open_last(AT_FDCWD, rel, shown, 0, out_fd, err);
    int cur = dir_fd;
    pb_result r = PB_OK;
    const char *p = rel;
    for (;;) {
        const char *slash = strchr(p, '/');
        size_t n = slash ? (size_t)(slash - p) : strlen(p);
        char name[MAX_COMPONENT + 1];
        if (n > MAX_COMPONENT) {
            r = pb_error_set_errno(err, ENAMETOOLONG, shown, 0, "cannot open");
            break;
        }
        memcpy(name, p, n);
        name[n] = '\0';
        if (!slash) {
            r = open_last(cur, name, shown, O_NOFOLLOW, out_fd, err);
            break;
        }
        p = slash + 1;
        if (n == 0 || strcmp(name, ".") == 0)
            continue;
        int next = openat(cur, name, O_RDONLY | O_CLOEXEC | O_DIRECTORY | O_NOFOLLOW);
        if (next < 0) {
            r = errno == ELOOP || errno == ENOTDIR
                    ? refused_component(cur, name, shown, errno, err)
                    : pb_error_set_errno(err, errno, shown, 0, "cannot open");
            break;
        }
        if (cur != dir_fd)
            close(cur);
        cur = next;
    }
    if (cur != dir_fd)
        close(cur);
    /* a file gone because its whole bake moved is said as that */
    if (r == PB_ERR_IO && directory_moved(dir_fd, dir_path))
        r = pb_error_set(err, PB_ERR_IO, shown, 0,
                         "the bake changed since it was opened: its directory was replaced or "
                         "removed (a rebake?); open the bake again");
    return r;
}

pb_result pb_open_dir(const char *path, int *out_fd, pb_error *err)
{
    *out_fd = open(path, O_RDONLY | O_CLOEXEC | O_DIRECTORY);
    if (*out_fd < 0)
        return pb_error_set_errno(err, errno, path, 0, "cannot open the directory");
    return PB_OK;
}

pb_result pb_read_fd_text(int fd, const char *shown, const char *noun, size_t max_bytes,
                          char **out_text, size_t *out_size, pb_error *err)
{
    *out_text = NULL;
    *out_size = 0;
    struct stat st;
    if (fstat(fd, &st) != 0)
        return pb_error_set_errno(err, errno, shown, 0, "cannot stat %s", noun);
    if (st.st_size < 0 || (uint64_t)st.st_size > max_bytes)
        return pb_error_set(err, PB_ERR_LIMIT, shown, 0, "%s is larger than the limit of %zu bytes",
                            noun, max_bytes);
    size_t want = (size_t)st.st_size;
    char *text = malloc(want + 1);
    if (text == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, shown, 0, "out of memory reading %s", noun);
    size_t got = 0;
    while (got < want) {
        ssize_t n = pread(fd, text + got, want - got, (off_t)got);
        if (n < 0 && errno == EINTR)
            continue;
        if (n < 0) {
            int e = errno;
            free(text);
            return pb_error_set_errno(err, e, shown, 0, "cannot read %s", noun);
        }
        if (n == 0)
            break; /* shrank meanwhile: what is there is parsed */
        got += (size_t)n;
    }
    text[got] = '\0';
    *out_text = text;
    *out_size = got;
    return PB_OK;
}
