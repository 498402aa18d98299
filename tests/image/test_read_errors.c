/* hardening.*: a paint image whose read fails in the operating system (EIO
 * from a failing disk or a vanished network file) is reported with the
 * system's reason as PB_ERR_IO, never as a corrupt or truncated file.
 *
 * How: this program defines pread(), which the library's OpenEXR stream
 * calls, so it takes the place of the C library's for every caller in the
 * process; while `fail_suffix` is set it fails with EIO every read at or past
 * `fail_from` of a descriptor whose file name ends in the suffix, and
 * otherwise reads through the system call.  The header case fails the first
 * read of the file, the pixel case only reads past the header.  It defines
 * open() the same way: while `fail_open_suffix` is set, opening a file whose
 * name ends in it fails with EMFILE (a TIFF whose magic bytes were read but
 * which cannot be opened again: the process is out of descriptors, or the
 * file was moved in between). */
#define _GNU_SOURCE /* syscall */
#include "paintbake/image.h"
#include "paintbake/texture.h"

#include "test_util.h"

#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/syscall.h>
#include <sys/types.h>
#include <unistd.h>

static const char *fail_suffix;
static off_t fail_from;

static int failing(int fd, off_t offset)
{
    if (fail_suffix == NULL || offset < fail_from)
        return 0;
    char link[64], target[1024];
    snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
    ssize_t n = readlink(link, target, sizeof target - 1);
    if (n <= 0)
        return 0;
    target[n] = '\0';
    size_t want = strlen(fail_suffix);
    return (size_t)n >= want && strcmp(target + n - (ssize_t)want, fail_suffix) == 0;
}

ssize_t pread(int fd, void *buf, size_t count, off_t offset)
{
    if (failing(fd, offset)) {
        errno = EIO;
        return -1;
    }
    return (ssize_t)syscall(SYS_pread64, fd, buf, count, offset);
}

static const char *fail_open_suffix;

static int ends_with(const char *s, const char *suffix)
{
    const size_t n = strlen(s), want = strlen(suffix);
    return n >= want && strcmp(s + n - want, suffix) == 0;
}

int open(const char *path, int flags, ...)
{
    mode_t mode = 0;
    if (flags & (O_CREAT | O_TMPFILE)) {
        va_list args;
        va_start(args, flags);
        mode = (mode_t)va_arg(args, int);
        va_end(args);
    }
    if (fail_open_suffix != NULL && ends_with(path, fail_open_suffix)) {
        errno = EMFILE;
        return -1;
    }
    return (int)syscall(SYS_openat, AT_FDCWD, path, flags, mode);
}

/* A 256x256 RGB float OpenEXR of noise (so zip keeps it large: the pixels
 * are most of the file) beside this test's binary; its size in *size. */
static const char *write_exr(long *size)
{
    static const char path[] = "read_errors_paint.exr";
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_create(256, 256, 3, &img, &err) == PB_OK);
    if (img == NULL)
        return path;
    uint32_t state = 12345;
    for (size_t i = 0; i < 256 * 256 * 3; i++) {
        state = state * 1664525u + 1013904223u;
        img->pixels[i] = (float)(state >> 8) / 16777216.0f;
    }
    PB_CHECK(pb_image_write_exr(path, img, 0, &err) == PB_OK);
    pb_image_destroy(img);
    FILE *f = fopen(path, "rb");
    *size = 0;
    if (f && fseek(f, 0, SEEK_END) == 0)
        *size = ftell(f);
    if (f)
        fclose(f);
    return path;
}

static void expect_io_error(off_t from, const char *says)
{
    long size = 0;
    const char *path = write_exr(&size);
    PB_CHECK(size > 65536);
    pb_image *img = NULL;
    pb_error err;
    pb_error_clear(&err);
    fail_suffix = "/read_errors_paint.exr";
    fail_from = from >= 0 ? from : (off_t)size / 2;
    pb_result r = pb_image_read(path, NULL, &img, &err);
    fail_suffix = NULL;
    PB_CHECK(r == PB_ERR_IO);
    PB_CHECK(img == NULL);
    PB_CHECK_STR_CONTAINS(err.file, "read_errors_paint.exr");
    PB_CHECK_STR_CONTAINS(err.message, says);
    PB_CHECK(strstr(err.message, "corrupt") == NULL);
    fprintf(stderr, "  %s: %s%s%s\n", err.file, err.where, err.where[0] ? ": " : "", err.message);
    /* the same file reads once the disk is back */
    PB_CHECK(pb_image_read(path, NULL, &img, &err) == PB_OK);
    pb_image_destroy(img);
    remove(path);
}

PB_TEST(exr_read_error_header)
{
    expect_io_error(0, "cannot read the OpenEXR header: Input/output error");
}

PB_TEST(exr_read_error_pixels)
{
    expect_io_error(-1, "cannot read the OpenEXR image: Input/output error");
}

/* A texture file's tile whose read fails once the file is open (the disk
 * goes while a sampler holds it): the system's reason, not a corrupt tile. */
PB_TEST(exr_texture_tile_read_error)
{
    enum { W = 128, C = 3 };
    static const char path[] = "read_errors_texture.exr";
    float *pixels = calloc((size_t)W * W * C, sizeof(float));
    uint32_t state = 777;
    for (size_t i = 0; pixels && i < (size_t)W * W * C; i++) {
        state = state * 1664525u + 1013904223u;
        pixels[i] = (float)(state >> 8) / 16777216.0f;
    }
    pb_texture_desc d;
    memset(&d, 0, sizeof d);
    d.format = PB_TEXTURE_EXR;
    d.channel_count = C;
    d.width = d.height = W;
    d.level_count = 1;
    pb_texture_writer *w = NULL;
    pb_error err;
    PB_CHECK(pixels && pb_texture_writer_open(path, &d, &w, &err) == PB_OK);
    PB_CHECK(w && pb_texture_writer_write_level(w, pixels, (size_t)W * W * C, &err) == PB_OK);
    PB_CHECK(w && pb_texture_writer_finish(w, &err) == PB_OK);
    pb_texture_writer_close(w);
    pb_texture *t = NULL;
    PB_CHECK(pb_texture_open(path, NULL, &t, &err) == PB_OK);
    if (t) {
        const pb_texture_info *info = pb_texture_get_info(t);
        size_t tile = (size_t)info->tile_width * info->tile_height * C;
        float *out = calloc(tile, sizeof(float));
        fail_suffix = "/read_errors_texture.exr";
        fail_from = 0;
        pb_error_clear(&err);
        pb_result r = pb_texture_read_tile(t, 0, 0, 0, out, tile, &err);
        fail_suffix = NULL;
        PB_CHECK(r == PB_ERR_IO);
        PB_CHECK_STR_CONTAINS(err.message, "cannot read an OpenEXR tile: Input/output error");
        PB_CHECK(strstr(err.message, "corrupt") == NULL);
        fprintf(stderr, "  %s: %s: %s\n", err.file, err.where, err.message);
        /* the same tile reads once the disk is back */
        PB_CHECK(pb_texture_read_tile(t, 0, 0, 0, out, tile, &err) == PB_OK);
        free(out);
    }
    pb_texture_close(t);
    free(pixels);
    remove(path);
}

/* A paint TIFF read whose second open (after its magic bytes were read)
 * fails: the system's reason as an I/O error, not "cannot read TIFF". */
PB_TEST(tiff_reopen_error)
{
    static const char path[] = "read_errors_paint.tif";
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_create(16, 16, 3, &img, &err) == PB_OK);
    PB_CHECK(img && pb_image_write_tiff(path, img, 8, 0, &err) == PB_OK);
    pb_image_destroy(img);
    img = NULL;
    pb_error_clear(&err);
    fail_open_suffix = "read_errors_paint.tif";
    pb_result r = pb_image_read(path, NULL, &img, &err);
    fail_open_suffix = NULL;
    PB_CHECK(r == PB_ERR_IO);
    PB_CHECK(img == NULL);
    PB_CHECK_STR_CONTAINS(err.file, "read_errors_paint.tif");
    PB_CHECK_STR_CONTAINS(err.message, "cannot open the TIFF: Too many open files");
    fprintf(stderr, "  %s: %s\n", err.file, err.message);
    PB_CHECK(pb_image_read(path, NULL, &img, &err) == PB_OK);
    pb_image_destroy(img);
    remove(path);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
