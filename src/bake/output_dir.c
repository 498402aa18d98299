/* The output directory as a transaction (output_dir.h).
 *
 * Design.  The new bake is built in OUT.tmp-<pid>, whose first file is a
 * marker: only a marked directory of a process that no longer exists is
 * ever deleted by a later bake, so a user's directory that happens to
 * match the name is safe.  Nothing inside the temporary directory is
 * synced file by file; one syncfs() makes the whole tree durable before
 * the commit, which is a rename (an atomic exchange where the kernel has
 * RENAME_EXCHANGE), so a crash at any moment leaves either the old OUT or
 * the complete new one.  Cleaning up what killed bakes left is a courtesy:
 * its failures are ignored. */
#define _GNU_SOURCE
#include "bake/output_dir.h"

#include "bake/run.h"
#include "manifest/manifest.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)st;
    (void)flag;
    (void)ftw;
    return remove(path);
}

static int remove_tree(const char *path)
{
    struct stat st;
    if (lstat(path, &st) != 0)
        return errno == ENOENT ? 0 : -1;
    return nftw(path, remove_entry, 16, FTW_DEPTH | FTW_PHYS);
}

/* mkdir -p of the directory part of `path`. */
static int make_parent_dirs(const char *path)
{
    char buf[4096];
    size_t n = strlen(path);
    if (n >= sizeof buf)
        return -1;
    memcpy(buf, path, n + 1);
    for (size_t i = 1; i < n; i++) {
        if (buf[i] != '/')
            continue;
        buf[i] = '\0';
        if (mkdir(buf, 0777) != 0 && errno != EEXIST)
            return -1;
        buf[i] = '/';
    }
    return 0;
}

static void fsync_dir(const char *path)
{
    int fd = open(path, O_RDONLY | O_DIRECTORY);
    if (fd >= 0) {
        (void)fsync(fd);
        close(fd);
    }
}

/* PB_OK when `dir` may become the bake: it does not exist, or it is a
 * previous bake or an empty directory.  Otherwise the error says which. */
static pb_result check_output_dir(const char *dir, int *exists, pb_error *err)
{
    struct stat st;
    *exists = 0;
    if (stat(dir, &st) != 0)
        return errno == ENOENT
                   ? PB_OK
                   : pb_error_set(err, PB_ERR_IO, dir, 0, "cannot use as the output directory: %s",
                                  strerror(errno));
    *exists = 1;
    if (!S_ISDIR(st.st_mode))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, dir, 0,
                            "the output path exists and is not a directory: refusing to "
                            "replace it");
    char *manifest = pb_bake_format("%s/manifest.json", dir);
    if (!manifest)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    int ok = pb_manifest_is_bake(manifest);
    free(manifest);
    if (ok)
        return PB_OK;
    /* an empty directory */
    DIR *d = opendir(dir);
    if (!d)
        return pb_error_set(err, PB_ERR_IO, dir, 0, "cannot read the output directory: %s",
                            strerror(errno));
    int empty = 1;
    struct dirent *e;
    while (empty && (e = readdir(d)) != NULL)
        if (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0)
            empty = 0;
    closedir(d);
    if (!empty)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, dir, 0,
                            "the output directory is not empty and is not a previous bake (it "
                            "has no paintbake manifest.json): refusing to replace it");
    return PB_OK;
}

/* Creates the marker, the first file of a temporary directory: what
 * remove_stale_dirs() requires before it deletes anything. */
static int write_marker(const char *dir)
{
    char *path = pb_bake_format("%s/%s", dir, PB_BAKE_TMP_MARKER);
    if (!path)
        return -1;
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    free(path);
    if (fd < 0)
        return -1;
    static const char text[] = "paintbake bake: temporary directory of a bake in progress; a "
                               "later bake into the same output removes it once its process "
                               "has exited\n";
    ssize_t n = write(fd, text, sizeof text - 1);
    return close(fd) == 0 && n == (ssize_t)(sizeof text - 1) ? 0 : -1;
}

static int has_marker(const char *dir)
{
    struct stat st;
    char *path = pb_bake_format("%s/%s", dir, PB_BAKE_TMP_MARKER);
    int ok = path && lstat(path, &st) == 0 && S_ISREG(st.st_mode);
    free(path);
    return ok;
}

/* Removes OUT.tmp-<pid> directories left by killed bakes: only those whose
 * process no longer exists (a live one may be another bake still writing)
 * and that hold our marker (so a user's directory that happens to match
 * the name is never touched).  A pid reused since by an unrelated process
 * keeps its directory until that process exits: a leak, never a loss.
 * Failures are ignored: cleaning up is a courtesy, not the bake's job. */
static void remove_stale_dirs(const char *out_dir)
{
    const char *slash = strrchr(out_dir, '/');
    char *parent =
        slash ? pb_bake_format("%.*s", (int)(slash - out_dir + 1), out_dir) : pb_bake_format(".");
    const char *base = slash ? slash + 1 : out_dir;
    DIR *d = parent ? opendir(parent) : NULL;
    const size_t base_len = strlen(base);
    struct dirent *e;
    while (d && (e = readdir(d)) != NULL) {
        const char *name = e->d_name;
        if (strncmp(name, base, base_len) != 0 || strncmp(name + base_len, ".tmp-", 5) != 0)
            continue;
        const char *digits = name + base_len + 5;
        char *end = NULL;
        errno = 0;
        long pid = strtol(digits, &end, 10);
        if (digits[0] < '1' || digits[0] > '9' || *end != '\0' || errno != 0 || pid <= 0 ||
            pid != (long)(pid_t)pid || (pid_t)pid == getpid())
            continue;
        if (kill((pid_t)pid, 0) == 0 || errno != ESRCH)
            continue; /* alive, or not ours to signal (EPERM): maybe still baking */
        char *path = pb_bake_format("%s%s%s", parent, slash ? "" : "/", name);
        struct stat st;
        if (path && lstat(path, &st) == 0 && S_ISDIR(st.st_mode) && has_marker(path))
            (void)remove_tree(path);
        free(path);
    }
    if (d)
        closedir(d);
    free(parent);
}

/* Makes the whole temporary tree durable with one syncfs() instead of an
 * fsync per file (per-quad bakes write thousands of files, and fsync was
 * their bottleneck).  Crash safety is unchanged: the rename of the
 * directory is the commit, and it is issued only after syncfs() has
 * returned, so a crash before or during the rename leaves the old OUT (the
 * rename did not reach the disk) and a crash after it finds every file of
 * the new OUT on disk; no file of a visible bake is ever missing data.  The
 * per-file atomic renames inside the temporary directory need no sync of
 * their own: nobody reads that directory before the commit. */
static pb_result sync_tree(const char *dir, pb_error *err)
{
    int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0)
        return pb_error_set(err, PB_ERR_IO, dir, 0, "cannot open to sync: %s", strerror(errno));
    int rc = syncfs(fd);
    int e = errno;
    if (rc == 0) {
        rc = fsync(fd);
        e = errno;
    }
    close(fd);
    if (rc != 0)
        return pb_error_set(err, PB_ERR_IO, dir, 0, "cannot sync the new bake to disk: %s",
                            strerror(e));
    return PB_OK;
}

static void fsync_parent(const char *path)
{
    const char *slash = strrchr(path, '/');
    char *parent =
        slash ? pb_bake_format("%.*s", (int)(slash - path + 1), path) : pb_bake_format(".");
    if (parent)
        fsync_dir(parent);
    free(parent);
}

pb_result pb_bake_output_swap(const bake_output *o, pb_error *err)
{
    if (o->exists) {
#ifdef RENAME_EXCHANGE
        if (renameat2(AT_FDCWD, o->tmp_dir, AT_FDCWD, o->out_dir, RENAME_EXCHANGE) == 0) {
            fsync_parent(o->out_dir);
            /* now the old bake: marked, so that a kill during the removal
             * leaves a directory the next bake cleans up */
            (void)write_marker(o->tmp_dir);
            remove_tree(o->tmp_dir);
            return PB_OK;
        }
#endif
        char *old = pb_bake_format("%s.old-%ld", o->out_dir, (long)getpid());
        if (!old)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        remove_tree(old);
        if (rename(o->out_dir, old) != 0) {
            pb_error_set(err, PB_ERR_IO, o->out_dir, 0, "cannot move the previous bake aside: %s",
                         strerror(errno));
            free(old);
            return PB_ERR_IO;
        }
        if (rename(o->tmp_dir, o->out_dir) != 0) {
            int e = errno;
            (void)rename(old, o->out_dir);
            free(old);
            return pb_error_set(err, PB_ERR_IO, o->out_dir, 0,
                                "cannot move the new bake into place: %s", strerror(e));
        }
        fsync_parent(o->out_dir);
        remove_tree(old);
        free(old);
        return PB_OK;
    }
    if (rename(o->tmp_dir, o->out_dir) != 0)
        return pb_error_set(err, PB_ERR_IO, o->out_dir, 0,
                            "cannot move the new bake into place: %s", strerror(errno));
    fsync_parent(o->out_dir);
    return PB_OK;
}

pb_result pb_bake_output_open(bake_output *o, const char *out_dir, pb_error *err)
{
    memset(o, 0, sizeof *o);
    size_t n = strlen(out_dir);
    while (n > 1 && out_dir[n - 1] == '/')
        n--;
    o->out_dir = pb_bake_format("%.*s", (int)n, out_dir);
    o->tmp_dir = o->out_dir ? pb_bake_format("%s.tmp-%ld", o->out_dir, (long)getpid()) : NULL;
    if (!o->tmp_dir)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    pb_result r = check_output_dir(o->out_dir, &o->exists, err);
    if (r != PB_OK)
        return r;
    remove_stale_dirs(o->out_dir);
    /* a leftover of an earlier process with our pid: ours if marked */
    if (has_marker(o->tmp_dir))
        remove_tree(o->tmp_dir);
    /* named by the user's path: the .tmp-<pid> beside it is an internal detail */
    if (mkdir(o->tmp_dir, 0777) != 0)
        return pb_error_set(err, PB_ERR_IO, o->out_dir, 0, "cannot create the output directory: %s",
                            strerror(errno));
    o->tmp_made = 1;
    if (write_marker(o->tmp_dir) != 0)
        return pb_error_set(err, PB_ERR_IO, o->tmp_dir, 0, "cannot write %s: %s",
                            PB_BAKE_TMP_MARKER, strerror(errno));
    return PB_OK;
}

pb_result pb_bake_output_make_dirs(const bake_output *o, const pb_bake_file *files, size_t count,
                                   pb_error *err)
{
    for (size_t i = 0; i < count; i++) {
        if (i > 0) { /* the same directory as the file before: made already */
            const char *p = files[i].path, *q = files[i - 1].path;
            const char *ps = strrchr(p, '/'), *qs = strrchr(q, '/');
            if (ps && qs && ps - p == qs - q && strncmp(p, q, (size_t)(ps - p)) == 0)
                continue;
        }
        char *full = pb_bake_format("%s/%s", o->tmp_dir, files[i].path);
        int bad = !full || make_parent_dirs(full) != 0;
        free(full);
        if (bad)
            return pb_error_set(err, PB_ERR_IO, o->tmp_dir, 0,
                                "cannot create the directory of '%s': %s", files[i].path,
                                strerror(errno));
    }
    return PB_OK;
}

pb_result pb_bake_output_seal(const bake_output *o, pb_error *err)
{
    pb_result r = sync_tree(o->tmp_dir, err);
    if (r != PB_OK)
        return r;
    /* the marker must not end up in OUT; a kill between here and the swap
     * leaves an unmarked directory (leaked, as before markers existed) */
    char *marker = pb_bake_format("%s/%s", o->tmp_dir, PB_BAKE_TMP_MARKER);
    if (marker)
        (void)unlink(marker);
    free(marker);
    return PB_OK;
}

void pb_bake_output_close(bake_output *o, int committed)
{
    if (!committed && o->tmp_made)
        remove_tree(o->tmp_dir);
    free(o->out_dir);
    free(o->tmp_dir);
    memset(o, 0, sizeof *o);
}
