/* The bake's output directory as a transaction (src/bake/output_dir.c):
 * what it refuses to replace, the lock, the leftovers of killed bakes, the
 * commit without RENAME_EXCHANGE and its recovery, symbolic links, and the
 * messages of the file system's refusals.  Every case bakes the small grid
 * scene of bake_fixture.h for real and compares whole trees with diff -r. */
#include "bake_fixture.h"

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

/* remove(), as the C library's, but for the test below: while
 * `removes_left` is >= 0 it counts down, and at 0 it fails with EIO (a
 * removal stopped half-way, as by a kill). */
static int removes_left = -1;

int remove(const char *path)
{
    if (removes_left == 0) {
        errno = EIO;
        return -1;
    }
    if (removes_left > 0)
        removes_left--;
    if (unlink(path) == 0)
        return 0;
    return errno == EISDIR ? rmdir(path) : -1;
}

static int exists(const char *path)
{
    struct stat st;
    return lstat(path, &st) == 0;
}

static int shell(const char *fmt, const char *a, const char *b)
{
    char cmd[4096];
    snprintf(cmd, sizeof cmd, fmt, a, b);
    return system(cmd);
}

static int same_tree(const char *a, const char *b)
{
    return shell("diff -r '%s' '%s' >&2", a, b) == 0;
}

/* Entries beside `out` named `out.` something (temporary directories,
 * moved-aside bakes, the lock). */
static int count_beside(const char *out)
{
    char parent[1024];
    const char *slash = strrchr(out, '/');
    snprintf(parent, sizeof parent, "%.*s", (int)(slash - out), out);
    const size_t n = strlen(slash + 1);
    DIR *d = opendir(parent);
    int count = 0;
    const struct dirent *e;
    while (d && (e = readdir(d)) != NULL)
        if (strncmp(e->d_name, slash + 1, n) == 0 && e->d_name[n] == '.') {
            fprintf(stderr, "beside the output: %s\n", e->d_name);
            count++;
        }
    if (d)
        closedir(d);
    return count;
}

static pb_result bake(const pb_scene *scene, unsigned flags, const char *out, pb_error *err)
{
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.flags = flags;
    pb_error_clear(err);
    return pb_bake_run(scene, &o, out, NULL, NULL, NULL, err);
}

static pb_scene *small_scene(const char *dir)
{
    return pt_read_scene_file(bf_write_scene(dir, 2, 64, 128, 0.0, 4));
}

/* A directory holding a copied manifest is not a bake, and a bake with a
 * user's file added is no longer only a bake: both are refused, naming a
 * file that would be lost and counting the others, and nothing is
 * deleted.  An empty directory and an exact bake are replaced. */
PB_TEST(keeps_unknown_files)
{
    const char *project = pt_temp_dir();
    pb_scene *scene = small_scene(project);
    char bake_dir[256], path[400];
    snprintf(bake_dir, sizeof bake_dir, "%s/bake", pt_temp_dir());
    pb_error err;
    PB_CHECK(scene && bake(scene, 0, bake_dir, &err) == PB_OK);
    PB_CHECK(bake(scene, 0, bake_dir, &err) == PB_OK); /* exactly a bake: replaced */
    PB_CHECK(shell("cp '%s/manifest.json' '%s/'", bake_dir, project) == 0);

    PB_CHECK(bake(scene, 0, project, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK_STR_CONTAINS(err.message, "not part of the bake its manifest.json lists");
    PB_CHECK_STR_CONTAINS(err.message, "would delete 'close.png' and 4 other files");
    const char *kept[] = {"scene.json",  "grid.obj",  "front.png",
                          "front_m.exr", "close.png", "manifest.json"};
    for (size_t i = 0; i < sizeof kept / sizeof kept[0]; i++) {
        snprintf(path, sizeof path, "%s/%s", project, kept[i]);
        PB_CHECK(exists(path));
    }
    PB_CHECK(count_beside(project) == 0);

    snprintf(path, sizeof path, "%s/grid", bake_dir);
    pt_write_text(bake_dir, "notes.txt", "the client wants more red\n");
    PB_CHECK(bake(scene, 0, bake_dir, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK_STR_CONTAINS(err.message, "would delete 'notes.txt'");
    snprintf(path, sizeof path, "%s/notes.txt", bake_dir);
    PB_CHECK(exists(path));
    PB_CHECK(count_beside(bake_dir) == 0);

    char empty[256];
    snprintf(empty, sizeof empty, "%s/empty", pt_temp_dir());
    PB_CHECK(mkdir(empty, 0777) == 0);
    PB_CHECK(bake(scene, 0, empty, &err) == PB_OK);
    snprintf(path, sizeof path, "%s/manifest.json", empty);
    PB_CHECK(exists(path));
    pb_scene_destroy(scene);
}

/* The state a kill between the two renames of the fallback commit
 * leaves: OUT missing, the previous bake in OUT.old-*, the sealed
 * (unmarked) new one in OUT.tmp-*.  `marked_new`: the new one was killed
 * before it was complete. */
static void make_interrupted(const char *out, const char *new_bake, int marked_new)
{
    char old[400], tmp[400];
    snprintf(old, sizeof old, "%s.old-farm7-4242-0123456789abcdef", out);
    snprintf(tmp, sizeof tmp, "%s.tmp-farm7-4242-0123456789abcdef", out);
    PB_CHECK(rename(out, old) == 0);
    PB_CHECK(shell("cp -a '%s' '%s'", new_bake, tmp) == 0);
    if (marked_new)
        pt_write_text(tmp, PB_BAKE_TMP_MARKER, "");
}

/* Without RENAME_EXCHANGE a kill between the renames leaves OUT missing;
 * pb_bake_recover (and `paintbake recover`, and the next bake) put the
 * complete new bake in place, or the previous one when the new one was
 * incomplete, and remove the rest. */
PB_TEST(recovers_interrupted_fallback_swap)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = small_scene(dir);
    pb_scene *changed = pt_read_scene_file(bf_write_scene(pt_temp_dir(), 2, 64, 128, 1.0, 4));
    char out[256], prev[400], next[400];
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(prev, sizeof prev, "%s/prev", dir);
    snprintf(next, sizeof next, "%s/next", dir);
    pb_error err;
    PB_CHECK(scene && changed && bake(scene, 0, prev, &err) == PB_OK);
    PB_CHECK(bake(changed, 0, next, &err) == PB_OK);
    PB_CHECK(shell("cp -a '%s' '%s'", prev, out) == 0);
    PB_CHECK(!same_tree(prev, next));

    make_interrupted(out, next, 0);
    pb_bake_recovery rec;
    PB_CHECK(pb_bake_recover(out, &rec, &err) == PB_OK);
    PB_CHECK(rec.restored == PB_BAKE_RESTORED_NEW && rec.removed_dirs == 1 && !rec.broke_lock);
    PB_CHECK(same_tree(out, next));
    PB_CHECK(count_beside(out) == 0);

    PB_CHECK(pb_bake_recover(out, &rec, &err) == PB_OK); /* nothing left to do */
    PB_CHECK(rec.restored == PB_BAKE_RESTORED_NOTHING && rec.removed_dirs == 0);

    make_interrupted(out, prev, 1); /* out holds next now: it is the previous bake */
    PB_CHECK(pb_bake_recover(out, &rec, &err) == PB_OK);
    PB_CHECK(rec.restored == PB_BAKE_RESTORED_PREVIOUS && rec.removed_dirs == 1);
    PB_CHECK(same_tree(out, next));
    PB_CHECK(count_beside(out) == 0);

    /* the command says what it did */
    make_interrupted(out, prev, 0);
    char cmd[1400];
    snprintf(cmd, sizeof cmd, "'%s' recover '%s' > '%s/said.txt'", PB_CLI_PATH, out, dir);
    PB_CHECK(system(cmd) == 0);
    char said[300];
    snprintf(said, sizeof said, "%s/said.txt", dir);
    char *text = pt_read_file(said, NULL);
    PB_CHECK_STR_CONTAINS(text, "restored the interrupted bake, complete,");
    PB_CHECK_STR_CONTAINS(text, "removed 1 leftover directory");
    free(text);
    PB_CHECK(same_tree(out, prev));

    /* and so does the next bake, before it checks OUT */
    make_interrupted(out, next, 0);
    PB_CHECK(bake(scene, 0, out, &err) == PB_OK);
    PB_CHECK(same_tree(out, prev));
    PB_CHECK(count_beside(out) == 0);
    pb_scene_destroy(scene);
    pb_scene_destroy(changed);
}

static void sleep_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

/* The fallback commit, forced (PB_BAKE_NO_EXCHANGE; the CLI's
 * PAINTBAKE_NO_RENAME_EXCHANGE): it replaces OUT and leaves nothing beside
 * it; and CLI bakes killed at random moments leave, once recovered, the
 * old bake or the new one, whole (the same scene: byte-identical). */
PB_TEST(fallback_swap_forced)
{
    const char *dir = pt_temp_dir();
    const char *scene_path = bf_write_scene(dir, 8, 128, 256, 0.0, 16);
    pb_scene *scene = pt_read_scene_file(scene_path);
    char out[256], copy[400];
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(copy, sizeof copy, "%s/copy", dir);
    pb_error err;
    PB_CHECK(scene && bake(scene, PB_BAKE_NO_EXCHANGE, out, &err) == PB_OK);
    PB_CHECK(shell("cp -a '%s' '%s'", out, copy) == 0);
    PB_CHECK(bake(scene, PB_BAKE_NO_EXCHANGE, out, &err) == PB_OK);
    PB_CHECK(same_tree(out, copy));
    PB_CHECK(count_beside(out) == 0);
    unsigned seed = (unsigned)time(NULL);
    fprintf(stderr, "seed %u\n", seed);
    for (int round = 0; round < 6; round++) {
        pid_t pid = fork();
        if (pid == 0) {
            int fd = open("/dev/null", O_WRONLY);
            dup2(fd, 1);
            dup2(fd, 2);
            setenv("PAINTBAKE_NO_RENAME_EXCHANGE", "1", 1);
            execl(PB_CLI_PATH, PB_CLI_PATH, "bake", scene_path, "-o", out, "--threads", "1",
                  "--quiet", (char *)NULL);
            _exit(127);
        }
        sleep_ms((long)(rand_r(&seed) % 400));
        kill(pid, SIGKILL);
        waitpid(pid, NULL, 0);
        pb_bake_recovery rec;
        PB_CHECK(pb_bake_recover(out, &rec, &err) == PB_OK);
        PB_CHECK(same_tree(out, copy));
        PB_CHECK(count_beside(out) == 0);
    }
    pb_scene_destroy(scene);
}

typedef struct blocked_bake {
    int ready_fd, go_fd, reported;
} blocked_bake;

/* Progress callback of the child below: says it is baking, then waits. */
static void block_once(void *user, const pb_bake_stats *stats)
{
    (void)stats;
    blocked_bake *b = user;
    if (b->reported)
        return;
    b->reported = 1;
    char c = 1;
    (void)!write(b->ready_fd, &c, 1);
    (void)!read(b->go_fd, &c, 1);
}

/* Two bakes into one new OUT: the second fails fast, naming the first's
 * pid and host and the lock; the first, whose temporary directory is named
 * by host, pid and random bits, is not disturbed and completes. */
PB_TEST(second_bake_fails_on_lock)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = small_scene(dir);
    char out[256];
    snprintf(out, sizeof out, "%s/out", dir);
    int ready[2], go[2];
    PB_CHECK(scene && pipe(ready) == 0 && pipe(go) == 0);
    pid_t pid = fork();
    if (pid == 0) {
        blocked_bake b = {ready[1], go[0], 0};
        pb_error err;
        _exit(pb_bake_run(scene, NULL, out, block_once, &b, NULL, &err) == PB_OK ? 0 : 1);
    }
    char c = 0;
    PB_CHECK(read(ready[0], &c, 1) == 1);
    char tmp[1100], host[64], want[200];
    PB_CHECK(bf_tmp_dir_of(out, (long)pid, tmp, sizeof tmp));
    gethostname(host, sizeof host);
    host[63] = '\0';
    PB_CHECK(strstr(tmp, ".tmp-") && strstr(tmp, host));
    pb_error err;
    PB_CHECK(bake(scene, 0, out, &err) == PB_ERR_IO);
    snprintf(want, sizeof want, "another bake is writing this output directory (pid %ld on host ",
             (long)pid);
    PB_CHECK_STR_CONTAINS(err.message, want);
    PB_CHECK_STR_CONTAINS(err.message, "out.lock");
    PB_CHECK(exists(tmp));
    PB_CHECK(write(go[1], &c, 1) == 1);
    int status = 0;
    waitpid(pid, &status, 0);
    PB_CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    PB_CHECK(count_beside(out) == 0);
    PB_CHECK(bake(scene, 0, out, &err) == PB_OK); /* the lock went with the first */
    pb_scene_destroy(scene);
}

/* A lock written on another machine and held (its flock taken) keeps that
 * machine's temporary directory, however dead its pid looks here; a lock
 * of this kernel whose flock is free is provably dead: it is broken and
 * the leftover removed. */
PB_TEST(other_hosts_live_work_kept)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = small_scene(dir);
    char out[256], lock[400], theirs[400];
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(lock, sizeof lock, "%s/out.lock", dir);
    snprintf(theirs, sizeof theirs, "%s.tmp-farm7-1-00000000deadbeef", out);
    pt_write_text(dir, "out.lock", "paintbake bake lock\nhost farm7\npid 1\nboot another-boot\n");
    PB_CHECK(mkdir(theirs, 0777) == 0);
    pt_write_text(theirs, PB_BAKE_TMP_MARKER, "");
    int ready[2], go[2];
    PB_CHECK(scene && pipe(ready) == 0 && pipe(go) == 0);
    pid_t holder = fork();
    if (holder == 0) {
        int fd = open(lock, O_RDONLY);
        char c = flock(fd, LOCK_EX) == 0;
        (void)!write(ready[1], &c, 1);
        (void)!read(go[0], &c, 1);
        _exit(0);
    }
    char c = 0;
    PB_CHECK(read(ready[0], &c, 1) == 1 && c == 1);
    pb_error err;
    PB_CHECK(bake(scene, 0, out, &err) == PB_ERR_IO);
    PB_CHECK_STR_CONTAINS(err.message, "pid 1 on host farm7");
    PB_CHECK(exists(theirs) && exists(lock) && !exists(out));
    PB_CHECK(write(go[1], &c, 1) == 1);
    waitpid(holder, NULL, 0);
    /* the same lock from a container of this machine (same boot id), its
     * flock now free: provably gone, whatever its pid means here */
    char boot[64] = "", text[200];
    char *id = pt_read_file("/proc/sys/kernel/random/boot_id", NULL);
    if (id)
        snprintf(boot, sizeof boot, "%.*s", (int)strcspn(id, "\n"), id);
    free(id);
    snprintf(text, sizeof text, "paintbake bake lock\nhost farm7\npid 1\nboot %s\n", boot);
    pt_write_text(dir, "out.lock", text);
    pb_bake_recovery rec;
    PB_CHECK(pb_bake_recover(out, &rec, &err) == PB_OK);
    PB_CHECK(rec.broke_lock && rec.removed_dirs == 1);
    PB_CHECK(!exists(theirs) && !exists(lock));
    PB_CHECK(bake(scene, 0, out, &err) == PB_OK);
    pb_scene_destroy(scene);
}

/* -o naming a symbolic link: the bake goes into the link's target, the
 * link stays, and nothing is left beside either. */
PB_TEST(symlink_output_baked_into_target)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = small_scene(dir);
    char target[256], link[400], path[400];
    snprintf(target, sizeof target, "%s/target", dir);
    snprintf(link, sizeof link, "%s/link", dir);
    PB_CHECK(scene && symlink("target", link) == 0);
    pb_error err;
    PB_CHECK(mkdir(target, 0777) == 0);
    for (int i = 0; i < 2; i++) {
        PB_CHECK(bake(scene, 0, link, &err) == PB_OK);
        struct stat st;
        PB_CHECK(lstat(link, &st) == 0 && S_ISLNK(st.st_mode));
        snprintf(path, sizeof path, "%s/manifest.json", target);
        PB_CHECK(exists(path));
        snprintf(path, sizeof path, "%s/%s", target, PB_BAKE_TMP_MARKER);
        PB_CHECK(!exists(path));
        PB_CHECK(count_beside(target) == 0 && count_beside(link) == 0);
    }
    pb_scene_destroy(scene);
}

/* A kill right after the exchange leaves the old bake, unmarked, in
 * OUT.tmp-*, a full copy beside the new OUT: the next bake removes it. */
PB_TEST(exchange_leftover_cleaned)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = small_scene(dir);
    char out[256], left[400];
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(left, sizeof left, "%s.tmp-farm7-99-0123456789abcdef", out);
    pb_error err;
    PB_CHECK(scene && bake(scene, 0, out, &err) == PB_OK);
    PB_CHECK(shell("cp -a '%s' '%s'", out, left) == 0);
    PB_CHECK(bake(scene, 0, out, &err) == PB_OK);
    PB_CHECK(!exists(left));
    PB_CHECK(count_beside(out) == 0);
    pb_scene_destroy(scene);
}

/* An existing OUT on a read-only file system: the message names OUT and
 * the system's reason.  (Needs a tmpfs mount: skipped without the right.) */
PB_TEST(read_only_fs_names_reason)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = small_scene(dir);
    char mnt[256], out[400];
    snprintf(mnt, sizeof mnt, "%s/mnt", dir);
    snprintf(out, sizeof out, "%s/out", mnt);
    PB_CHECK(scene && mkdir(mnt, 0777) == 0);
    if (mount("none", mnt, "tmpfs", 0, "size=4m") != 0) {
        fprintf(stderr, "skipped: cannot mount a tmpfs (%s)\n", strerror(errno));
        pb_scene_destroy(scene);
        return;
    }
    pb_error err;
    PB_CHECK(bake(scene, 0, out, &err) == PB_OK);
    PB_CHECK(mount("none", mnt, "tmpfs", MS_REMOUNT | MS_RDONLY, "size=4m") == 0);
    PB_CHECK(bake(scene, 0, out, &err) == PB_ERR_IO);
    PB_CHECK(strcmp(err.file, out) == 0);
    PB_CHECK_STR_CONTAINS(err.message, "Read-only file system");
    PB_CHECK(umount(mnt) == 0);
    pb_scene_destroy(scene);
}

/* No command creates the parents of its output directory: the message says
 * which parent is missing, and nothing is created. */
PB_TEST(parent_missing_refused)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = small_scene(dir);
    char out[256], parent[400];
    snprintf(parent, sizeof parent, "%s/a/b", dir);
    snprintf(out, sizeof out, "%s/a/b/c", dir);
    pb_error err;
    PB_CHECK(scene && bake(scene, 0, out, &err) == PB_ERR_IO);
    PB_CHECK_STR_CONTAINS(err.message, "its parent");
    PB_CHECK_STR_CONTAINS(err.message, "does not exist");
    snprintf(parent, sizeof parent, "%s/a", dir);
    PB_CHECK(!exists(parent));
    pb_scene_destroy(scene);
}

/* A previous bake being removed, stopped after any number of its entries:
 * what is left still carries its marker (removed last), so the next
 * recovery removes the rest, never leaving an unmarked half of a bake
 * beside OUT that it would have to leave alone. */
PB_TEST(removal_stopped_half_way_stays_marked)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = small_scene(dir);
    char out[256], old[400], marker[500];
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(old, sizeof old, "%s.old-farm7-4242-0123456789abcdef", out);
    snprintf(marker, sizeof marker, "%s/%s", old, PB_BAKE_TMP_MARKER);
    pb_error err;
    PB_CHECK(scene && bake(scene, 0, out, &err) == PB_OK);
    int stopped = 0;
    for (int k = 0; k < 40; k++) {
        PB_CHECK(shell("cp -a '%s' '%s'", out, old) == 0);
        pt_write_text(old, PB_BAKE_TMP_MARKER, "");
        pb_bake_recovery rec;
        removes_left = k;
        PB_CHECK(pb_bake_recover(out, &rec, &err) == PB_OK);
        stopped += removes_left == 0;
        removes_left = -1;
        if (exists(old) && !exists(marker)) {
            fprintf(stderr, "stopped after %d removals: %s left without its marker\n", k, old);
            PB_CHECK(!"an unmarked leftover");
        }
        PB_CHECK(pb_bake_recover(out, &rec, &err) == PB_OK);
        PB_CHECK(count_beside(out) == 0);
    }
    PB_CHECK(stopped > 4); /* the removal was stopped at several points */
    pb_scene_destroy(scene);
}

/* A bake whose options are refused, before its output is opened, closes
 * none of the caller's descriptors: its output's lock starts at -1 (a
 * zeroed one once closed descriptor 0, the caller's standard input or the
 * file that had reused it: in Python, a later refused bake then closed an
 * open sampler's texture).  Nothing is written either. */
PB_TEST(refused_options_close_no_descriptor)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = small_scene(dir);
    char out[600];
    pt_path(out, sizeof out, dir, "never");
    const int saved = dup(0), devnull = open("/dev/null", O_RDONLY);
    PB_CHECK(scene && saved >= 0 && devnull >= 0 && dup2(devnull, 0) == 0);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.max_resolution = 3; /* not a power of two */
    pb_error err;
    PB_CHECK(pb_bake_run(scene, &o, out, NULL, NULL, NULL, &err) == PB_ERR_INVALID_ARGUMENT);
    memset(&o, 0, sizeof o);
    o.format = PB_TEXTURE_EXR;
    o.data = PB_TEXTURE_UINT8; /* OpenEXR holds no 8-bit data */
    PB_CHECK(pb_bake_run(scene, &o, out, NULL, NULL, NULL, &err) == PB_ERR_UNSUPPORTED);
    PB_CHECK(fcntl(0, F_GETFD) != -1);
    PB_CHECK(fcntl(devnull, F_GETFD) != -1);
    PB_CHECK(!exists(out) && count_beside(out) == 0);
    PB_CHECK(saved < 0 || (dup2(saved, 0) == 0 && close(saved) == 0));
    if (devnull >= 0)
        close(devnull);
    pb_scene_destroy(scene);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
