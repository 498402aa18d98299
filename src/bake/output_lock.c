/* The lock of an output directory (output_dir.h): OUT.lock beside OUT.
 *
 * Design.  A bake into OUT first creates OUT.lock with O_EXCL, writes its
 * host name, pid and the kernel's boot id into it, and holds flock() on it
 * for its whole life.  O_EXCL works on every file system a farm shares
 * (NFSv3 and later included), so a second bake fails fast, naming the
 * holder.  Only while holding the lock does a bake touch the leftovers
 * beside OUT, so no live bake's temporary directory is ever deleted.
 *
 * A lock left by a killed process is broken only when its death is
 * provable: the flock is free and either the lock was written under the
 * same kernel (same boot id: flock is then authoritative, across pid
 * namespaces too), or the file system is local (no other machine can have
 * mounted it, so a different boot id means a reboot).  Where flock is not
 * available at all, the same kernel's pid check (kill(pid, 0) fails with
 * ESRCH) is the proof.  Anything else (another machine's lock on network
 * storage whose flock may be host-local) is left to a person: the message
 * says which process holds it and how to release it by hand. */
#define _GNU_SOURCE
#include "bake/output_dir.h"

#include "bake/run.h"

#include <errno.h>
#include <fcntl.h>
#include <linux/magic.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/vfs.h>
#include <unistd.h>

/* A host name safe in a file name (letters, digits, '.', '_'; others become
 * '_'), at most 63 characters; "host" when there is none. */
void pb_bake_host_name(char name[64])
{
    char raw[256] = "";
    if (gethostname(raw, sizeof raw - 1) != 0 || raw[0] == '\0')
        snprintf(raw, sizeof raw, "host");
    size_t i = 0;
    for (; i < 63 && raw[i]; i++) {
        const char c = raw[i];
        const int ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                       c == '.' || c == '_';
        name[i] = ok ? c : '_';
    }
    name[i] = '\0';
}

/* The kernel instance: /proc/sys/kernel/random/boot_id, or "" when the
 * system does not say. */
static void boot_id(char id[40])
{
    id[0] = '\0';
    FILE *f = fopen("/proc/sys/kernel/random/boot_id", "re");
    if (!f)
        return;
    if (!fgets(id, 40, f))
        id[0] = '\0';
    fclose(f);
    id[strcspn(id, "\n")] = '\0';
}

/* File systems that a second machine cannot have mounted at the same time. */
static int is_local_fs(int fd)
{
    struct statfs s;
    if (fstatfs(fd, &s) != 0)
        return 0;
    switch ((unsigned long)s.f_type) {
    case EXT4_SUPER_MAGIC: /* also ext2 and ext3 */
    case XFS_SUPER_MAGIC:
    case BTRFS_SUPER_MAGIC:
    case TMPFS_MAGIC:
    case F2FS_SUPER_MAGIC:
    case OVERLAYFS_SUPER_MAGIC:
        return 1;
    default:
        return 0;
    }
}

typedef struct lock_holder {
    char host[64], boot[40];
    long pid;
} lock_holder;

static void read_holder(int fd, lock_holder *h)
{
    char text[512];
    memset(h, 0, sizeof *h);
    ssize_t n = pread(fd, text, sizeof text - 1, 0);
    text[n > 0 ? n : 0] = '\0';
    char *save = NULL;
    for (char *line = strtok_r(text, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
        if (strncmp(line, "host ", 5) == 0)
            snprintf(h->host, sizeof h->host, "%s", line + 5);
        else if (strncmp(line, "boot ", 5) == 0)
            snprintf(h->boot, sizeof h->boot, "%s", line + 5);
        else if (strncmp(line, "pid ", 4) == 0)
            h->pid = strtol(line + 4, NULL, 10);
    }
}

enum { HOLDER_ALIVE, HOLDER_DEAD, HOLDER_UNKNOWN };

/* Whether the process that wrote the lock open as `fd` is provably gone.
 * On HOLDER_DEAD the caller holds the flock (when flock works). */
static int judge_holder(int fd, const lock_holder *h)
{
    char my_boot[40];
    boot_id(my_boot);
    const int same_kernel = h->boot[0] && strcmp(h->boot, my_boot) == 0;
    if (flock(fd, LOCK_EX | LOCK_NB) == 0)
        return same_kernel || is_local_fs(fd) ? HOLDER_DEAD : HOLDER_UNKNOWN;
    if (errno == EWOULDBLOCK)
        return HOLDER_ALIVE;
    /* no flock here: only the same kernel's process table can tell */
    if (same_kernel && h->pid > 0 && kill((pid_t)h->pid, 0) != 0 && errno == ESRCH)
        return HOLDER_DEAD;
    return same_kernel && h->pid > 0 ? HOLDER_ALIVE : HOLDER_UNKNOWN;
}

static pb_result lock_held(const char *shown, const char *lock_path, const lock_holder *h,
                           int verdict, pb_error *err)
{
    if (verdict == HOLDER_ALIVE)
        return pb_error_set(err, PB_ERR_IO, shown, 0,
                            "another bake is writing this output directory (pid %ld on host "
                            "%s, which holds %s): wait for it to finish",
                            h->pid, h->host[0] ? h->host : "?", lock_path);
    return pb_error_set(err, PB_ERR_IO, shown, 0,
                        "locked by pid %ld on host %s (%s), which cannot be checked from here: "
                        "if no bake is running there, remove %s",
                        h->pid, h->host[0] ? h->host : "?", lock_path, lock_path);
}

/* Creates the lock file of this process: O_EXCL, then its contents and
 * flock.  -1 with errno when it exists or cannot be made. */
static int create_lock(const char *path)
{
    int fd = open(path, O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0)
        return -1;
    char host[64], boot[40], text[256];
    pb_bake_host_name(host);
    boot_id(boot);
    int n = snprintf(text, sizeof text,
                     "paintbake bake lock: the output directory beside it is being written\n"
                     "host %s\npid %ld\nboot %s\n",
                     host, (long)getpid(), boot);
    (void)flock(fd, LOCK_EX | LOCK_NB); /* where flock works; O_EXCL is the lock */
    if (write(fd, text, (size_t)n) != n) {
        int e = errno;
        (void)unlink(path);
        close(fd);
        errno = e ? e : EIO;
        return -1;
    }
    return fd;
}

pb_result pb_bake_lock_take(bake_lock *l, const char *out_dir, const char *shown, int *broke,
                            pb_error *err)
{
    l->fd = -1;
    l->path = pb_bake_format("%s.lock", out_dir);
    if (!l->path)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    *broke = 0;
    for (int attempt = 0; attempt < 10; attempt++) {
        l->fd = create_lock(l->path);
        if (l->fd >= 0)
            return PB_OK;
        if (errno != EEXIST)
            return pb_error_set(err, PB_ERR_IO, shown, 0,
                                "cannot lock the output directory (creating %s): %s", l->path,
                                strerror(errno));
        int old = open(l->path, O_RDONLY | O_CLOEXEC);
        if (old < 0) {
            if (errno == ENOENT)
                continue; /* released meanwhile */
            return pb_error_set(err, PB_ERR_IO, shown, 0, "cannot read the lock %s: %s", l->path,
                                strerror(errno));
        }
        lock_holder h;
        read_holder(old, &h);
        int verdict = judge_holder(old, &h);
        struct stat a, b;
        const int same_file = fstat(old, &a) == 0 && stat(l->path, &b) == 0 &&
                              a.st_ino == b.st_ino && a.st_dev == b.st_dev;
        if (!same_file) { /* replaced while we looked: look again */
            close(old);
            continue;
        }
        if (verdict != HOLDER_DEAD) {
            close(old);
            return lock_held(shown, l->path, &h, verdict, err);
        }
        /* the dead holder's flock stays ours until our own lock exists, so
         * a racing bake sees this one alive, never two locks */
        (void)unlink(l->path);
        *broke = 1;
        l->fd = create_lock(l->path);
        int e = errno;
        close(old);
        if (l->fd >= 0)
            return PB_OK;
        if (e != EEXIST)
            return pb_error_set(err, PB_ERR_IO, shown, 0,
                                "cannot lock the output directory (creating %s): %s", l->path,
                                strerror(e));
    }
    return pb_error_set(err, PB_ERR_IO, shown, 0,
                        "cannot lock the output directory: %s keeps "
                        "changing",
                        l->path);
}

void pb_bake_lock_release(bake_lock *l)
{
    if (l->fd >= 0) {
        (void)unlink(l->path); /* before the close: the flock guards the unlink */
        close(l->fd);
    }
    free(l->path);
    l->path = NULL;
    l->fd = -1;
}
