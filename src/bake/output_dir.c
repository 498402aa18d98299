/* The output directory as a transaction (output_dir.h).
 *
 * Design.  Every bake into OUT holds OUT.lock (output_lock.c), so while a
 * bake holds it every other directory beside OUT with our names is a dead
 * bake's and may be finished or removed.  The new bake is built in
 * OUT.tmp-<host>-<pid>-<random> (a name no other process, container or
 * host can share), whose first file is a marker.  Nothing inside it is
 * synced file by file; one syncfs() makes the whole tree durable, then the
 * marker is removed ("sealed": an unmarked temporary directory is a
 * complete bake).  The commit is one renameat2(RENAME_EXCHANGE) where the
 * kernel and file system have it; elsewhere two renames through
 * OUT.old-<same suffix>, and a crash between them leaves OUT missing with
 * both bakes complete beside it, which the next bake (or pb_bake_recover)
 * puts back before anything else: the sealed new bake if there is one,
 * else the previous one.  So after a crash at any moment a reader finds
 * the old OUT or the complete new one, once recovery has run where the
 * exchange is missing.  Removing leftovers is a courtesy: its failures are
 * ignored, and a directory is removed only when it is provably a bake's
 * (marked, or holding a bake manifest, or empty). */
#define _GNU_SOURCE
#include "bake/output_dir.h"

#include "bake/run.h"
#include "core/atomic_file.h"
#include "manifest/manifest.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Everything but the tree's top directory and its marker, which
 * pb_bake_remove_tree removes last. */
static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)st;
    (void)flag;
    if (ftw->level == 0 || (ftw->level == 1 && strcmp(path + ftw->base, PB_BAKE_TMP_MARKER) == 0))
        return 0;
    return remove(path);
}

/* The marker goes last: a removal killed half-way leaves a marked
 * directory, which the next bake removes, and never the unmarked rest of a
 * bake without its manifest, which it would have to leave alone (not
 * provably a bake's). */
int pb_bake_remove_tree(const char *path)
{
    struct stat st;
    if (lstat(path, &st) != 0)
        return errno == ENOENT ? 0 : -1;
    if (!S_ISDIR(st.st_mode))
        return remove(path);
    if (nftw(path, remove_entry, 16, FTW_DEPTH | FTW_PHYS) != 0)
        return -1;
    char *marker = pb_bake_format("%s/%s", path, PB_BAKE_TMP_MARKER);
    const int gone = marker && (unlink(marker) == 0 || errno == ENOENT);
    free(marker);
    return gone ? rmdir(path) : -1;
}

/* mkdir -p of the directory part of `path`, below the bake's own
 * temporary directory only: 0, or the errno of the failure. */
static int make_parent_dirs(const char *path)
{
    char buf[4096];
    size_t n = strlen(path);
    if (n >= sizeof buf)
        return ENAMETOOLONG;
    memcpy(buf, path, n + 1);
    for (size_t i = 1; i < n; i++) {
        if (buf[i] != '/')
            continue;
        buf[i] = '\0';
        if (mkdir(buf, 0777) != 0 && errno != EEXIST)
            return errno;
        buf[i] = '/';
    }
    return 0;
}

static char *parent_of(const char *path)
{
    const char *slash = strrchr(path, '/');
    if (!slash)
        return pb_bake_format(".");
    if (slash == path)
        return pb_bake_format("/");
    return pb_bake_format("%.*s", (int)(slash - path), path);
}

static void fsync_parent(const char *path)
{
    char *parent = parent_of(path);
    int fd = parent ? open(parent, O_RDONLY | O_DIRECTORY | O_CLOEXEC) : -1;
    if (fd >= 0) {
        (void)fsync(fd);
        close(fd);
    }
    free(parent);
}

/* The marker, the first file of a temporary directory and the last one
 * removed before the commit: a marked directory is never a complete bake.
 * 0, or the errno of the failure (ENOMEM when its path has no memory). */
static int write_marker(const char *dir)
{
    char *path = pb_bake_format("%s/%s", dir, PB_BAKE_TMP_MARKER);
    if (!path)
        return ENOMEM;
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    int e = errno;
    free(path);
    if (fd < 0)
        return e;
    static const char text[] = "paintbake bake: temporary directory of a bake in progress, or of "
                               "an old bake being removed; the next bake into the same output "
                               "removes it once nothing holds the output's lock\n";
    ssize_t n = write(fd, text, sizeof text - 1);
    e = n < 0 ? errno : n != (ssize_t)(sizeof text - 1) ? ENOSPC : 0;
    if (close(fd) != 0 && e == 0)
        e = errno;
    return e;
}

int pb_bake_has_marker(const char *dir)
{
    struct stat st;
    char *path = pb_bake_format("%s/%s", dir, PB_BAKE_TMP_MARKER);
    int ok = path && lstat(path, &st) == 0 && S_ISREG(st.st_mode);
    free(path);
    return ok;
}

/* Marks, then removes, so that a kill half-way leaves a marked directory
 * the next bake removes instead of half a bake. */
static void discard_dir(const char *dir)
{
    (void)write_marker(dir);
    (void)pb_bake_remove_tree(dir);
}

static int is_empty_dir(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d)
        return 0;
    int empty = 1;
    const struct dirent *e;
    while (empty && (e = readdir(d)) != NULL)
        empty = strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0;
    closedir(d);
    return empty;
}

/* ".tmp-" or ".old-", then <host>-<pid>-<16 hex digits>, or (written by
 * earlier versions, which took no lock) <pid> alone: *legacy_pid is set. */
static int parse_leftover(const char *suffix, long *legacy_pid)
{
    *legacy_pid = 0;
    const size_t n = strlen(suffix);
    if (n == 0)
        return 0;
    if (strspn(suffix, "0123456789") == n) {
        errno = 0;
        char *end = NULL;
        long pid = strtol(suffix, &end, 10);
        if (suffix[0] == '0' || errno != 0 || pid <= 0 || pid != (long)(pid_t)pid)
            return 0;
        *legacy_pid = pid;
        return 1;
    }
    if (n < 20 || suffix[n - 17] != '-' || strspn(suffix + n - 16, "0123456789abcdef") != 16)
        return 0;
    size_t p = n - 17; /* the '-' before the random part */
    size_t digits = 0;
    while (p > 0 && suffix[p - 1] >= '0' && suffix[p - 1] <= '9') {
        p--;
        digits++;
    }
    return digits > 0 && p >= 2 && suffix[p - 1] == '-';
}

typedef struct leftovers {
    char *sealed; /* a complete new bake (the newest) */
    time_t sealed_time;
    char *previous; /* a previous bake moved aside by the fallback swap */
    char **garbage;
    size_t garbage_count, garbage_cap;
} leftovers;

static void add_garbage(leftovers *l, char *path)
{
    if (!path)
        return;
    if (l->garbage_count == l->garbage_cap) {
        size_t cap = l->garbage_cap ? 2 * l->garbage_cap : 8;
        char **g = realloc(l->garbage, cap * sizeof *g);
        if (!g) {
            free(path); /* left behind: a leak, never a loss */
            return;
        }
        l->garbage = g;
        l->garbage_cap = cap;
    }
    l->garbage[l->garbage_count++] = path;
}

/* Sorts one directory beside OUT, named OUT.tmp-* or OUT.old-*. */
static void classify(leftovers *l, char *path, int is_tmp, long legacy_pid)
{
    struct stat st;
    if (lstat(path, &st) != 0 || !S_ISDIR(st.st_mode) ||
        (legacy_pid && (kill((pid_t)legacy_pid, 0) == 0 || errno != ESRCH))) {
        free(path); /* not a directory, or an earlier version's bake that may be running */
        return;
    }
    char *manifest = pb_bake_format("%s/manifest.json", path);
    struct stat ms;
    const int bake = manifest && pb_manifest_is_bake(manifest) && stat(manifest, &ms) == 0;
    free(manifest);
    if (pb_bake_has_marker(path) || is_empty_dir(path)) {
        add_garbage(l, path);
    } else if (bake && is_tmp && (!l->sealed || ms.st_mtime > l->sealed_time)) {
        add_garbage(l, l->sealed);
        l->sealed = path;
        l->sealed_time = ms.st_mtime;
    } else if (bake && !is_tmp && !l->previous) {
        l->previous = path;
    } else if (bake) {
        add_garbage(l, path);
    } else {
        free(path); /* not provably a bake's: left alone */
    }
}

static void find_leftovers(const char *out_dir, leftovers *l)
{
    char *parent = parent_of(out_dir);
    const char *slash = strrchr(out_dir, '/');
    const char *base = slash ? slash + 1 : out_dir;
    const size_t base_len = strlen(base);
    DIR *d = parent ? opendir(parent) : NULL;
    const struct dirent *e;
    while (d && (e = readdir(d)) != NULL) {
        const char *name = e->d_name;
        if (strncmp(name, base, base_len) != 0)
            continue;
        const int is_tmp = strncmp(name + base_len, ".tmp-", 5) == 0;
        long legacy_pid = 0;
        if ((is_tmp || strncmp(name + base_len, ".old-", 5) == 0) &&
            parse_leftover(name + base_len + 5, &legacy_pid))
            classify(l, pb_bake_format("%s/%s", parent, name), is_tmp, legacy_pid);
    }
    if (d)
        closedir(d);
    free(parent);
}

/* Under the lock: puts a complete bake back into a missing OUT, then
 * removes the rest. */
static void recover_leftovers(const char *out_dir, pb_bake_recovery *report)
{
    leftovers l;
    memset(&l, 0, sizeof l);
    find_leftovers(out_dir, &l);
    struct stat st;
    if (lstat(out_dir, &st) != 0 && errno == ENOENT) {
        if (l.sealed && rename(l.sealed, out_dir) == 0) {
            report->restored = PB_BAKE_RESTORED_NEW;
            free(l.sealed);
            l.sealed = NULL;
        } else if (l.previous && rename(l.previous, out_dir) == 0) {
            report->restored = PB_BAKE_RESTORED_PREVIOUS;
            free(l.previous);
            l.previous = NULL;
        }
        if (report->restored != PB_BAKE_RESTORED_NOTHING)
            fsync_parent(out_dir);
    }
    add_garbage(&l, l.sealed);
    add_garbage(&l, l.previous);
    for (size_t i = 0; i < l.garbage_count; i++) {
        discard_dir(l.garbage[i]);
        report->removed_dirs += lstat(l.garbage[i], &st) != 0;
        free(l.garbage[i]);
    }
    free(l.garbage);
}

/* Makes the whole temporary tree durable with one syncfs() instead of an
 * fsync per file (per-quad bakes write thousands of files, and fsync was
 * their bottleneck).  The rename of the directory is the commit, issued
 * only after syncfs() has returned, so no file of a visible bake is ever
 * missing data.  The per-file atomic renames inside the temporary
 * directory need no sync of their own: nobody reads that directory before
 * the commit. */
static pb_result sync_tree(const char *dir, pb_error *err)
{
    int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0)
        return pb_error_set_errno(err, errno, dir, 0, "cannot open to sync");
    int rc = syncfs(fd);
    int e = errno;
    if (rc == 0) {
        rc = fsync(fd);
        e = errno;
    }
    close(fd);
    if (rc != 0)
        return pb_error_set_errno(err, e, dir, 0, "cannot sync the new bake to disk");
    return PB_OK;
}

pb_result pb_bake_output_swap(const bake_output *o, pb_error *err)
{
    if (!o->exists) {
        if (rename(o->tmp_dir, o->out_dir) != 0)
            return pb_error_set_errno(err, errno, o->shown, 0,
                                      "cannot move the new bake into place");
        fsync_parent(o->out_dir);
        return PB_OK;
    }
#ifdef RENAME_EXCHANGE
    if (!o->no_exchange &&
        renameat2(AT_FDCWD, o->tmp_dir, AT_FDCWD, o->out_dir, RENAME_EXCHANGE) == 0) {
        fsync_parent(o->out_dir);
        discard_dir(o->tmp_dir); /* now the old bake */
        return PB_OK;
    }
#endif
    /* the fallback: a crash between the renames leaves OUT missing and both
     * bakes complete beside it, which the next bake puts back */
    if (rename(o->out_dir, o->old_dir) != 0)
        return pb_error_set_errno(err, errno, o->shown, 0, "cannot move the previous bake aside");
    if (rename(o->tmp_dir, o->out_dir) != 0) {
        int e = errno;
        (void)rename(o->old_dir, o->out_dir);
        return pb_error_set_errno(err, e, o->shown, 0, "cannot move the new bake into place");
    }
    fsync_parent(o->out_dir);
    discard_dir(o->old_dir);
    return PB_OK;
}

/* The directory a path names: itself, or a symbolic link's target (the
 * bake goes where the link points, and the link stays). */
static pb_result resolve_output(bake_output *o, const char *out_dir, pb_error *err)
{
    size_t n = strlen(out_dir);
    while (n > 1 && out_dir[n - 1] == '/')
        n--;
    o->shown = pb_bake_format("%.*s", (int)n, out_dir);
    if (!o->shown)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    struct stat st;
    if (lstat(o->shown, &st) == 0 && S_ISLNK(st.st_mode)) {
        o->out_dir = realpath(o->shown, NULL);
        if (!o->out_dir)
            return pb_error_set_errno(err, errno, o->shown, 0,
                                      "the output path is a symbolic link whose target cannot "
                                      "be used");
    } else {
        o->out_dir = pb_bake_format("%s", o->shown);
    }
    return o->out_dir ? PB_OK : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
}

/* The output path must be a directory or absent with an existing parent
 * (no command creates the parents of its output directory). */
static pb_result check_path(bake_output *o, pb_error *err)
{
    struct stat st;
    if (stat(o->out_dir, &st) == 0) {
        o->exists = 1;
        return S_ISDIR(st.st_mode)
                   ? PB_OK
                   : pb_error_set(err, PB_ERR_INVALID_ARGUMENT, o->shown, 0,
                                  "the output path exists and is not a directory: refusing to "
                                  "replace it");
    }
    if (errno != ENOENT)
        return pb_error_set_errno(err, errno, o->shown, 0, "cannot use as the output directory");
    char *parent = parent_of(o->out_dir);
    if (!parent)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    int missing = stat(parent, &st) != 0 && errno == ENOENT;
    pb_result r = missing ? pb_error_set(err, PB_ERR_IO, o->shown, 0,
                                         "cannot create the output directory: its parent '%s' "
                                         "does not exist (create it first)",
                                         parent)
                          : PB_OK;
    free(parent);
    return r;
}

void pb_bake_output_init(bake_output *o)
{
    memset(o, 0, sizeof *o);
    o->lock.fd = -1;
}

static pb_result open_locked(bake_output *o, const char *out_dir, pb_bake_recovery *report,
                             pb_error *err)
{
    pb_bake_output_init(o);
    pb_result r = resolve_output(o, out_dir, err);
    if (r == PB_OK)
        r = check_path(o, err);
    if (r == PB_OK)
        r = pb_bake_lock_take(&o->lock, o->out_dir, o->shown, &report->broke_lock, err);
    if (r != PB_OK)
        return r;
    recover_leftovers(o->out_dir, report);
    struct stat st;
    o->exists = stat(o->out_dir, &st) == 0;
    return PB_OK;
}

pb_result pb_bake_output_open(bake_output *o, const char *out_dir, unsigned flags, pb_error *err)
{
    pb_bake_recovery report;
    memset(&report, 0, sizeof report);
    pb_result r = open_locked(o, out_dir, &report, err);
    o->no_exchange = (flags & PB_BAKE_NO_EXCHANGE) != 0;
    if (r == PB_OK && o->exists)
        r = pb_bake_check_replaceable(o->out_dir, o->shown, err);
    if (r != PB_OK)
        return r;
    char host[64];
    pb_bake_host_name(host);
    for (int attempt = 0; attempt < 100 && !o->tmp_made; attempt++) {
        const unsigned long long random = (unsigned long long)pb_atomic_random_bits();
        free(o->tmp_dir);
        free(o->old_dir);
        o->tmp_dir =
            pb_bake_format("%s.tmp-%s-%ld-%016llx", o->out_dir, host, (long)getpid(), random);
        o->old_dir =
            pb_bake_format("%s.old-%s-%ld-%016llx", o->out_dir, host, (long)getpid(), random);
        if (!o->tmp_dir || !o->old_dir)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        if (mkdir(o->tmp_dir, 0777) == 0)
            o->tmp_made = 1;
        else if (errno != EEXIST)
            return pb_error_set_errno(err, errno, o->shown, 0,
                                      "cannot create the temporary directory beside the output "
                                      "directory");
    }
    if (!o->tmp_made)
        return pb_error_set(err, PB_ERR_IO, o->shown, 0,
                            "cannot create the temporary directory "
                            "beside the output directory");
    const int marker_error = write_marker(o->tmp_dir);
    if (marker_error != 0)
        return pb_error_set_errno(err, marker_error, o->shown, 0,
                                  "cannot start the bake in a temporary directory beside it");
    return PB_OK;
}

void pb_bake_output_show_error(const bake_output *o, pb_error *err)
{
    if (err == NULL || o->tmp_dir == NULL || o->shown == NULL)
        return;
    size_t n = strlen(o->tmp_dir);
    if (strncmp(err->file, o->tmp_dir, n) != 0 || (err->file[n] != '/' && err->file[n] != '\0'))
        return;
    char shown[sizeof err->file];
    snprintf(shown, sizeof shown, "%s%s", o->shown, err->file + n);
    memcpy(err->file, shown, sizeof shown);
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
        const int e = full ? make_parent_dirs(full) : ENOMEM;
        free(full);
        if (e != 0)
            return pb_error_set_errno(err, e, o->tmp_dir, 0, "cannot create the directory of '%s'",
                                      files[i].path);
    }
    return PB_OK;
}

pb_result pb_bake_output_seal(const bake_output *o, pb_error *err)
{
    pb_result r = sync_tree(o->tmp_dir, err);
    if (r != PB_OK)
        return r;
    /* from here the directory is a complete bake, which recovery may move
     * into a missing OUT; a marker left would be committed with it (a bake
     * that says it is in progress), so a failure to remove it fails the
     * bake */
    char *marker = pb_bake_format("%s/%s", o->tmp_dir, PB_BAKE_TMP_MARKER);
    if (!marker)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    const int e = unlink(marker) == 0 || errno == ENOENT ? 0 : errno;
    free(marker);
    if (e != 0)
        return pb_error_set_errno(err, e, o->shown, 0,
                                  "cannot seal the new bake (remove its in-progress marker)");
    return PB_OK;
}

void pb_bake_output_close(bake_output *o, int committed)
{
    if (!committed && o->tmp_made)
        discard_dir(o->tmp_dir);
    pb_bake_lock_release(&o->lock);
    free(o->out_dir);
    free(o->shown);
    free(o->tmp_dir);
    free(o->old_dir);
    pb_bake_output_init(o);
}

pb_result pb_bake_recover(const char *out_dir, pb_bake_recovery *report, pb_error *err)
{
    pb_error_clear(err);
    pb_bake_recovery local;
    if (!report)
        report = &local;
    memset(report, 0, sizeof *report);
    if (!out_dir || !out_dir[0])
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_bake_recover: empty output directory");
    bake_output o;
    pb_result r = open_locked(&o, out_dir, report, err);
    pb_bake_output_close(&o, 0);
    return r;
}
