/* Write errors: a full disk, a quota, a file-size limit.  Every writer of a
 * user's file must fail with the operating system's reason, name the user's
 * file, leave nothing behind, and never hang.
 *
 * A small file system is not available to an unprivileged test, so each
 * case runs in a child process under RLIMIT_FSIZE (SIGXFSZ ignored): every
 * write past the limit fails with EFBIG, which reaches the writers exactly
 * as ENOSPC or EDQUOT would.  A limit of 0 fails the very first write (an
 * OpenEXR header, a TIFF header), 4 KiB one in the middle of the pixels.
 * The child has an alarm: a writer that deadlocks on the error (OpenEXRCore
 * once did, its error callback waiting on the context mutex the failing
 * call held) is killed and the case fails instead of hanging. */
#define _POSIX_C_SOURCE 200809L
#define _GNU_SOURCE /* nftw */
#include "test_util.h"

#include <paintbake/image.h>
#include <paintbake/texture.h>

#include <dirent.h>
#include <errno.h>
#include <ftw.h>
#include <signal.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

enum { PB_WRITE_TIMEOUT_S = 20, PB_IMAGE_SIDE = 256 };

typedef enum { W_PNG, W_TIFF, W_EXR, W_TEXTURE_TIFF, W_TEXTURE_EXR } writer_kind;

static const char *const extensions[] = {"png", "tif", "exr", "tx", "exr"};

/* An image that does not compress to nothing. */
static pb_image *noisy_image(void)
{
    pb_image *img = NULL;
    pb_error err;
    if (pb_image_create(PB_IMAGE_SIDE, PB_IMAGE_SIDE, 3, &img, &err) != PB_OK)
        return NULL;
    uint32_t x = 12345;
    for (size_t i = 0; i < (size_t)PB_IMAGE_SIDE * PB_IMAGE_SIDE * 3; i++) {
        x = x * 1103515245u + 12345u;
        img->pixels[i] = (float)(x >> 8) / 16777216.0f;
    }
    return img;
}

static pb_result write_one(writer_kind kind, const char *path, const pb_image *img, pb_error *err)
{
    switch (kind) {
    case W_PNG:
        return pb_image_write_png(path, img, 16, 0, err);
    case W_TIFF:
        return pb_image_write_tiff(path, img, 32, 0, err);
    case W_EXR:
        return pb_image_write_exr(path, img, 0, err);
    default: {
        pb_texture_desc d;
        memset(&d, 0, sizeof d);
        d.format = kind == W_TEXTURE_TIFF ? PB_TEXTURE_TIFF : PB_TEXTURE_EXR;
        d.layout = PB_TEXTURE_LAYOUT_MIPMAP;
        d.data = PB_TEXTURE_FLOAT;
        d.channel_count = 3;
        d.width = d.height = PB_IMAGE_SIDE;
        d.level_count = 1;
        const float *levels[1] = {img->pixels};
        return pb_texture_write(path, &d, levels, err);
    }
    }
}

static int directory_is_empty(const char *dir)
{
    DIR *d = opendir(dir);
    if (d == NULL)
        return 0;
    int empty = 1;
    for (struct dirent *e; (e = readdir(d)) != NULL;)
        if (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0) {
            fprintf(stderr, "left behind: %s\n", e->d_name);
            empty = 0;
        }
    closedir(d);
    return empty;
}

/* In the child: write under the limit and check the failure. */
static int child_case(writer_kind kind, rlim_t limit, const char *dir)
{
    pb_image *img = noisy_image();
    if (img == NULL)
        return 3;
    char path[600];
    snprintf(path, sizeof path, "%s/out.%s", dir, extensions[kind]);
    signal(SIGXFSZ, SIG_IGN);
    struct rlimit rl = {limit, limit};
    if (setrlimit(RLIMIT_FSIZE, &rl) != 0)
        return 3;
    alarm(PB_WRITE_TIMEOUT_S);
    pb_error err;
    memset(&err, 0, sizeof err);
    pb_result r = write_one(kind, path, img, &err);
    alarm(0);
    pb_image_destroy(img);
    int ok = 1;
    if (r != PB_ERR_IO) {
        fprintf(stderr, "got %s: %s\n", pb_result_string(r), r ? err.message : "");
        ok = 0;
    }
    const char *reason = strerror(EFBIG);
    if (r != PB_OK && strstr(err.message, reason) == NULL) {
        fprintf(stderr, "message '%s' does not give the reason '%s'\n", err.message, reason);
        ok = 0;
    }
    if (r != PB_OK && strcmp(err.file, path) != 0) {
        fprintf(stderr, "message names '%s', not the output '%s'\n", err.file, path);
        ok = 0;
    }
    if (!directory_is_empty(dir))
        ok = 0;
    return ok ? 0 : 1;
}

static int remove_entry(const char *path, const struct stat *st, int type, struct FTW *ftw)
{
    (void)st, (void)type, (void)ftw;
    return remove(path);
}

/* Removes the directory `dir` and everything in it (children first,
 * symbolic links as links); 0 on success. */
static int remove_tree(const char *dir)
{
    return nftw(dir, remove_entry, 16, FTW_DEPTH | FTW_PHYS);
}

static void run_case(writer_kind kind, rlim_t limit)
{
    const char *tmp = getenv("TMPDIR");
    char dir[512];
    snprintf(dir, sizeof dir, "%s/pb-write-errors.XXXXXX", tmp && *tmp ? tmp : "/tmp");
    PB_CHECK(mkdtemp(dir) != NULL);
    fflush(NULL);
    pid_t pid = fork();
    PB_CHECK(pid >= 0);
    if (pid == 0)
        _exit(child_case(kind, limit, dir));
    int status = 0;
    PB_CHECK(waitpid(pid, &status, 0) == pid);
    if (WIFSIGNALED(status))
        fprintf(stderr, "the writer was killed by signal %d (SIGALRM %d: it hung)\n",
                WTERMSIG(status), SIGALRM);
    PB_CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    PB_CHECK(remove_tree(dir) == 0);
}

PB_TEST(exr_image_first_write_fails)
{
    run_case(W_EXR, 0);
}
PB_TEST(exr_image_pixels_fail)
{
    run_case(W_EXR, 4096);
}
PB_TEST(exr_texture_first_write_fails)
{
    run_case(W_TEXTURE_EXR, 0);
}
PB_TEST(exr_texture_tiles_fail)
{
    run_case(W_TEXTURE_EXR, 4096);
}
PB_TEST(tiff_image_header_fails)
{
    run_case(W_TIFF, 0);
}
PB_TEST(tiff_image_strips_fail)
{
    run_case(W_TIFF, 4096);
}
PB_TEST(tiff_texture_header_fails)
{
    run_case(W_TEXTURE_TIFF, 0);
}
PB_TEST(tiff_texture_tiles_fail)
{
    run_case(W_TEXTURE_TIFF, 4096);
}
PB_TEST(png_image_first_write_fails)
{
    run_case(W_PNG, 0);
}
PB_TEST(png_image_pixels_fail)
{
    run_case(W_PNG, 4096);
}

/* The temporaries beside `target` (".out.png.pbtmp-..."). */
static int count_temporaries(const char *dir)
{
    DIR *d = opendir(dir);
    int n = 0;
    for (struct dirent *e; d && (e = readdir(d)) != NULL;)
        n += strstr(e->d_name, ".pbtmp-") != NULL;
    if (d)
        closedir(d);
    return n;
}

/* A child that starts writing `path` and then either dies (its temporary
 * stays, as after a kill) or waits until the parent kills it. */
static pid_t start_writer(const char *path, int stay_alive, int ready_fd)
{
    fflush(NULL);
    pid_t pid = fork();
    if (pid != 0)
        return pid;
    pb_texture_desc d;
    memset(&d, 0, sizeof d);
    d.format = PB_TEXTURE_TIFF;
    d.channel_count = 1;
    d.width = d.height = 16;
    d.level_count = 1;
    pb_texture_writer *w = NULL;
    pb_error err;
    if (pb_texture_writer_open(path, &d, &w, &err) != PB_OK)
        _exit(3);
    if (write(ready_fd, "x", 1) != 1)
        _exit(3);
    if (stay_alive)
        for (;;) /* until the parent's SIGKILL */
            pause();
    _exit(0); /* no close: the temporary is left, as after SIGKILL */
}

static void write_png_at(const char *path)
{
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_create(4, 4, 1, &img, &err) == PB_OK);
    PB_CHECK(pb_image_write_png(path, img, 8, 0, &err) == PB_OK);
    pb_image_destroy(img);
}

PB_TEST(stale_temporary_of_dead_writer_removed)
{
    const char *tmp = getenv("TMPDIR");
    char dir[512], path[600];
    snprintf(dir, sizeof dir, "%s/pb-stale.XXXXXX", tmp && *tmp ? tmp : "/tmp");
    PB_CHECK(mkdtemp(dir) != NULL);
    snprintf(path, sizeof path, "%s/out.tx", dir);
    int fds[2];
    PB_CHECK(pipe(fds) == 0);
    char c;
    pid_t dead = start_writer(path, 0, fds[1]);
    PB_CHECK(read(fds[0], &c, 1) == 1);
    int status;
    PB_CHECK(waitpid(dead, &status, 0) == dead);
    PB_CHECK(count_temporaries(dir) == 1);
    /* The next writer of the same target removes the dead writer's
     * temporary; a live writer's is kept. */
    pid_t alive = start_writer(path, 1, fds[1]);
    PB_CHECK(read(fds[0], &c, 1) == 1);
    PB_CHECK(count_temporaries(dir) == 1);
    write_png_at(path);
    PB_CHECK(count_temporaries(dir) == 1);
    kill(alive, SIGKILL);
    PB_CHECK(waitpid(alive, &status, 0) == alive);
    write_png_at(path);
    PB_CHECK(count_temporaries(dir) == 0);
    close(fds[0]);
    close(fds[1]);
    PB_CHECK(remove_tree(dir) == 0);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
