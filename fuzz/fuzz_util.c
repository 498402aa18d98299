/* The scratch directory of fuzz_target.h.  One per process, so parallel
 * libFuzzer jobs (-jobs, -fork) never share files. */
#define _POSIX_C_SOURCE 200809L
#include "fuzz_target.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char g_dir[512];
static char g_path[768];

static void remove_dir(void)
{
    DIR *d = opendir(g_dir);
    if (d) {
        struct dirent *e;
        char path[1024];
        while ((e = readdir(d)) != NULL) {
            if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
                continue;
            snprintf(path, sizeof path, "%s/%s", g_dir, e->d_name);
            unlink(path);
        }
        closedir(d);
    }
    rmdir(g_dir);
}

const char *pb_fuzz_dir(void)
{
    if (g_dir[0])
        return g_dir;
    const char *tmp = getenv("TMPDIR");
    snprintf(g_dir, sizeof g_dir, "%s/pb-fuzz.XXXXXX", tmp && *tmp ? tmp : "/tmp");
    if (!mkdtemp(g_dir)) {
        perror("pb_fuzz_dir: mkdtemp");
        abort();
    }
    atexit(remove_dir);
    return g_dir;
}

const char *pb_fuzz_write(const char *name, const uint8_t *data, size_t size)
{
    snprintf(g_path, sizeof g_path, "%s/%s", pb_fuzz_dir(), name);
    FILE *f = fopen(g_path, "wb");
    if (!f || (size && fwrite(data, 1, size, f) != size) || fclose(f) != 0) {
        perror(g_path);
        abort();
    }
    return g_path;
}

void pb_fuzz_note(const char *what, pb_result result, const pb_error *err)
{
    static int verbose = -1;
    if (verbose < 0)
        verbose = getenv("PB_FUZZ_VERBOSE") != NULL;
    if (!verbose)
        return;
    char buffer[2048];
    if (result == PB_OK)
        fprintf(stderr, "  %s: ok\n", what);
    else
        fprintf(stderr, "  %s: %s: %s\n", what, pb_result_string(result),
                pb_error_format(err, buffer, sizeof buffer));
}
