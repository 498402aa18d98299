/* hardening.*_out_of_memory_says_so: a system call or C library call that
 * fails for want of memory (fopen's or fdopen's stream, strndup, a thread's
 * stack) says "out of memory" under PB_ERR_NO_MEMORY, never an I/O error
 * with strerror's "Cannot allocate memory"; and a bake that ran out of
 * memory leaves nothing behind, nor a bake with a file it should not have.
 *
 * How: every allocation of an operation fails in turn, in-process
 * (oom_alloc.c): each run must succeed as the clean run did or fail with
 * PB_ERR_NO_MEMORY and "out of memory" in the message.  Each case also
 * names the message of its finding and requires a failing run to have
 * said exactly that, so a site that goes back to the I/O wording, or that
 * is no longer reached, fails its own case.  The atomic file and the
 * worker pool are private to the library; their .c files are compiled
 * into this program.  Its TIFFClose counts the library's calls of
 * libtiff's (the definition here takes their place, as malloc's does). */
#define _GNU_SOURCE
#include "core/atomic_file.h"
#include "core/parallel.h"
#include "paintbake/bake.h"
#include "paintbake/mesh.h"
#include "paintbake/scene.h"
#include "paintbake/texture.h"

#include "oom_alloc.h"
#include "test_util.h"

#include <dirent.h>
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <stdbool.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <unistd.h>

/* Each case works in a directory of its own (ctest runs them side by
 * side, and the checks look at every file beside the output). */
static void enter_scratch(const char *name)
{
    char dir[256];
    snprintf(dir, sizeof dir, "hardening_errno.%s", name);
    PB_CHECK(mkdir(dir, 0777) == 0 || errno == EEXIST);
    PB_CHECK(chdir(dir) == 0);
}

typedef pb_result (*operation_fn)(void *ctx, pb_error *err);
/* After each run: 1 when what the run left on disk is right. */
typedef int (*after_fn)(void *ctx, pb_result r);

/* Runs `op` once per allocation of a clean run, that one failing, and
 * checks that some failing run said each of the NULL-terminated
 * `expected` messages. */
static void sweep(operation_fn op, after_fn after, void *ctx, const char *const *expected)
{
    pb_error err;
    pb_oom_calls = 0;
    pb_oom_fail_at = -1;
    pb_oom_armed = 1;
    pb_result clean = op(ctx, &err);
    pb_oom_armed = 0;
    PB_CHECK(clean == PB_OK);
    PB_CHECK(!after || after(ctx, clean));
    const long total = pb_oom_calls;
    long said[8] = {0}, no_memory = 0;
    for (long n = 1; n <= total; n++) {
        pb_error_clear(&err);
        pb_oom_calls = 0;
        pb_oom_fail_at = n;
        pb_oom_armed = 1;
        pb_result r = op(ctx, &err);
        pb_oom_armed = 0;
        char text[2048];
        pb_error_format(&err, text, sizeof text);
        if (after && !after(ctx, r)) {
            fprintf(stderr, "allocation %ld of %ld: wrong files left (%s)\n", n, total,
                    r == PB_OK ? "succeeded" : text);
            PB_CHECK(0);
        }
        if (r == PB_OK)
            continue;
        no_memory++;
        for (size_t i = 0; i < 8 && expected[i]; i++)
            said[i] += strstr(err.message, expected[i]) != NULL;
        if (r != PB_ERR_NO_MEMORY || strstr(err.message, "out of memory") == NULL ||
            strstr(err.message, "Cannot allocate memory") != NULL) {
            fprintf(stderr, "allocation %ld of %ld: %s: %s\n", n, total, pb_result_string(r), text);
            PB_CHECK(r == PB_ERR_NO_MEMORY);
            PB_CHECK_STR_CONTAINS(err.message, "out of memory");
        }
    }
    fprintf(stderr, "  %ld allocations, %ld failed runs\n", total, no_memory);
    for (size_t i = 0; i < 8 && expected[i]; i++) {
        fprintf(stderr, "  %ld said \"%s\"\n", said[i], expected[i]);
        PB_CHECK(said[i] > 0);
    }
}

/* ---- a mesh file ---- */

static pb_result read_mesh(void *ctx, pb_error *err)
{
    pb_mesh *mesh = NULL;
    pb_result r = pb_mesh_read_obj(ctx, NULL, &mesh, err);
    pb_mesh_destroy(mesh);
    return r;
}

PB_TEST(mesh_open_out_of_memory_says_so)
{
    enter_scratch("mesh_open");
    FILE *f = fopen("oom_mesh.obj", "w");
    PB_CHECK(f != NULL);
    if (!f)
        return;
    fputs("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", f);
    fclose(f);
    static const char *const said[] = {"cannot open the file: out of memory", NULL};
    sweep(read_mesh, NULL, "oom_mesh.obj", said);
    remove("oom_mesh.obj");
}

/* ---- an atomic file, synced ---- */

static pb_result write_synced(void *ctx, pb_error *err)
{
    pb_atomic_file f;
    pb_result r = pb_atomic_file_open(&f, ctx, "manifest", true, err);
    if (r != PB_OK)
        return r;
    r = write(f.fd, "{}\n", 3) == 3 ? PB_OK
                                    : pb_error_set_errno(err, errno, ctx, 0, "cannot write");
    return pb_atomic_file_end(&f, r, err);
}

/* Only the target: no temporary left beside it, whatever happened. */
static int only_target(void *ctx, pb_result r)
{
    (void)r;
    int others = 0;
    DIR *d = opendir(".");
    const struct dirent *e;
    while (d && (e = readdir(d)) != NULL)
        others += strstr(e->d_name, ".pbtmp-") != NULL;
    if (d)
        closedir(d);
    struct stat st;
    return others == 0 && stat(ctx, &st) == 0;
}

PB_TEST(atomic_file_sync_out_of_memory_says_so)
{
    enter_scratch("atomic_file_sync");
    static const char *const said[] = {
        "written, but the directory could not be synced: out of memory", NULL};
    sweep(write_synced, only_target, "oom_synced.json", said);
    remove("oom_synced.json");
}

/* ---- a thread that cannot start ---- */

static pb_result no_job(void *ctx, unsigned worker, size_t index, pb_error *err)
{
    (void)ctx, (void)worker, (void)index, (void)err;
    return PB_OK;
}

static pb_result keep_going(void *ctx, pb_error *err)
{
    (void)ctx, (void)err;
    return PB_OK;
}

/* The address space held to what is mapped now plus 1 MiB, so the first
 * thread's stack (8 MiB by default, none cached yet in this process)
 * cannot be mapped: pthread_create says EAGAIN. */
PB_TEST(parallel_thread_start_out_of_memory_says_so)
{
    FILE *statm = fopen("/proc/self/statm", "r");
    char line[128] = "";
    PB_CHECK(statm && fgets(line, sizeof line, statm) != NULL);
    if (statm)
        fclose(statm);
    const unsigned long pages = strtoul(line, NULL, 10);
    PB_CHECK(pages > 0);
    struct rlimit was, held;
    PB_CHECK(getrlimit(RLIMIT_AS, &was) == 0);
    held = was;
    held.rlim_cur = (rlim_t)pages * (rlim_t)sysconf(_SC_PAGESIZE) + ((rlim_t)1 << 20);
    PB_CHECK(setrlimit(RLIMIT_AS, &held) == 0);
    pb_parallel p = {.count = 4,
                     .thread_count = 2,
                     .job = no_job,
                     .monitor = keep_going,
                     .period = 0.01,
                     .name = "bake"};
    pb_error err;
    pb_error_clear(&err);
    unsigned workers = 99;
    pb_result r = pb_parallel_run(&p, &workers, &err);
    PB_CHECK(setrlimit(RLIMIT_AS, &was) == 0);
    fprintf(stderr, "  %s: %s\n", pb_result_string(r), err.message);
    PB_CHECK(r == PB_ERR_NO_MEMORY);
    PB_CHECK(workers == 0);
    PB_CHECK_STR_CONTAINS(err.message, "bake: cannot start a thread: out of memory");
    /* with memory back, the same run works */
    PB_CHECK(pb_parallel_run(&p, &workers, &err) == PB_OK && workers == 2);
}

/* ---- a bake ---- */

typedef struct bake_case {
    pb_scene *scene;
    pb_bake_options options;
    char clean[4096]; /* the clean bake's listing */
} bake_case;

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)st, (void)flag, (void)ftw;
    return remove(path);
}

/* "name size" of every file under dir, in readdir order sorted by name. */
static void list_tree(const char *dir, char *out, size_t size)
{
    out[0] = '\0';
    struct dirent **names = NULL;
    const int n = scandir(dir, &names, NULL, alphasort);
    size_t used = 0;
    for (int i = 0; i < n; i++) {
        const char *name = names[i]->d_name;
        char path[1024];
        struct stat st;
        snprintf(path, sizeof path, "%s/%s", dir, name);
        if (strcmp(name, ".") != 0 && strcmp(name, "..") != 0 && lstat(path, &st) == 0) {
            if (S_ISDIR(st.st_mode)) {
                used += (size_t)snprintf(out + used, size - used, "%s/\n", name);
                list_tree(path, out + used, size - used);
                used += strlen(out + used);
            } else {
                used += (size_t)snprintf(out + used, size - used, "%s %lld\n", name,
                                         (long long)st.st_size);
            }
        }
        free(names[i]);
    }
    free(names);
}

static pb_result bake(void *ctx, pb_error *err)
{
    const bake_case *c = ctx;
    return pb_bake_run(c->scene, &c->options, "oom_bake", NULL, NULL, NULL, err);
}

/* A failed bake leaves nothing (no OUT, no OUT.tmp-*, no lock); a
 * successful one exactly the clean bake's files (no marker, no spool). */
static int bake_left(void *ctx, pb_result r)
{
    bake_case *c = ctx;
    int beside = 0;
    DIR *d = opendir(".");
    const struct dirent *e;
    while (d && (e = readdir(d)) != NULL)
        beside += strncmp(e->d_name, "oom_bake.", 9) == 0;
    if (d)
        closedir(d);
    char listing[sizeof c->clean];
    list_tree("oom_bake", listing, sizeof listing);
    int ok = beside == 0;
    if (r != PB_OK) {
        ok = ok && access("oom_bake", F_OK) != 0;
    } else if (c->clean[0] == '\0') {
        memcpy(c->clean, listing, sizeof listing);
    } else if (strcmp(listing, c->clean) != 0) {
        fprintf(stderr, "bake succeeded with:\n%sthe clean bake had:\n%s", listing, c->clean);
        ok = 0;
    }
    if (!ok)
        fprintf(stderr, "%d entries beside the output\n", beside);
    nftw("oom_bake", remove_entry, 16, FTW_DEPTH | FTW_PHYS);
    return ok;
}

static void sweep_bake(pb_bake_layout layout, const char *const *expected)
{
    enter_scratch(layout == PB_BAKE_LAYOUT_ATLAS ? "bake_atlas" : "bake_perquad");
    bake_case c;
    memset(&c, 0, sizeof c);
    pb_error err;
    PB_CHECK(pb_scene_read(PB_ERRORS_INPUTS "/scene/good.json", NULL, &c.scene, &err) == PB_OK);
    if (!c.scene)
        return;
    c.options.layout = layout;
    c.options.max_resolution = 4;
    c.options.thread_count = 1;
    nftw("oom_bake", remove_entry, 16, FTW_DEPTH | FTW_PHYS);
    sweep(bake, bake_left, &c, expected);
    pb_scene_destroy(c.scene);
}

/* The bake's own calls that need memory: the marker of its temporary
 * directory, the directories of its files, the manifest's stream and the
 * sync of its directory.  bake_left checks every run's files: the
 * marker's removal that ran out of memory used to leave a successful bake
 * with OUT/.paintbake-bake-tmp in it. */
PB_TEST(bake_out_of_memory_says_so_and_leaves_nothing)
{
    static const char *const said[] = {
        "cannot start the bake in a temporary directory beside it: out of memory",
        "cannot create the directory of 'plane/Cs.k2.tx': out of memory",
        "cannot create the manifest: out of memory",
        "written, but the directory could not be synced: out of memory", NULL};
    sweep_bake(PB_BAKE_LAYOUT_ATLAS, said);
}

/* A per-quad file name that ran out of memory used to leave the plan with
 * a NULL path and no error, and the bake crashed making its directory. */
PB_TEST(perquad_bake_out_of_memory_says_so)
{
    static const char *const said[] = {"bake: out of memory", NULL};
    sweep_bake(PB_BAKE_LAYOUT_PERQUAD, said);
}

/* ---- the TIFF tile encoder's scratch handles ---- */

static long tiff_closes;

void TIFFClose(TIFF *tif)
{
    static void (*next)(TIFF *);
    if (!next) {
        void *f = dlsym(RTLD_NEXT, "TIFFClose");
        memcpy(&next, &f, sizeof f);
    }
    tiff_closes++;
    next(tif);
}

/* Level 0's scratch handle is made and used, then level 1's runs out of
 * memory: when that breaks its libtiff handle (core/tiff_io.h), closing
 * the encoder must still close level 0's.  With one state for all the
 * handles, the broken flag of level 1 skipped level 0's close (a leak of
 * its memory on every such failure). */
PB_TEST(tiff_encoder_broken_handle_keeps_the_others_closing)
{
    enum { W = 64, T = 16 };
    static float pixels[W * W];
    for (size_t i = 0; i < W * W; i++)
        pixels[i] = (float)(i % 61) / 61.0f;
    pb_texture_desc d;
    memset(&d, 0, sizeof d);
    d.format = PB_TEXTURE_TIFF;
    d.layout = PB_TEXTURE_LAYOUT_MIPMAP;
    d.channel_count = 1;
    d.tile_width = d.tile_height = T;
    d.width = d.height = W;
    d.level_count = 2;
    long total = -1, broke = 0, unclosed = 0;
    for (long n = 0; n == 0 || n <= total; n++) {
        pb_texture_tile_encoder *e = NULL;
        pb_error err;
        const unsigned char *bytes = NULL;
        size_t size = 0;
        uint32_t crc = 0;
        PB_CHECK(pb_texture_tile_encoder_open("oom.tx", &d, &e, &err) == PB_OK);
        PB_CHECK(pb_texture_tile_encode(e, 0, 0, 0, pixels, W, &bytes, &size, &crc, &err) == PB_OK);
        pb_oom_calls = 0;
        pb_oom_fail_at = n ? n : -1;
        pb_oom_armed = 1;
        pb_error_clear(&err);
        pb_result r = pb_texture_tile_encode(e, 1, 0, 0, pixels, W, &bytes, &size, &crc, &err);
        pb_oom_armed = 0;
        if (n == 0) {
            PB_CHECK(r == PB_OK);
            total = pb_oom_calls;
        } else if (r != PB_OK) {
            PB_CHECK(r == PB_ERR_NO_MEMORY);
            PB_CHECK_STR_CONTAINS(err.message, "out of memory");
            broke +=
                strstr(err.message, "Failed to allocate space for list of custom values") != NULL;
        }
        tiff_closes = 0;
        pb_texture_tile_encoder_close(e);
        if (tiff_closes == 0) {
            fprintf(stderr, "allocation %ld of %ld (%s): level 0's handle was not closed\n", n,
                    total, err.message);
            unclosed++;
        }
    }
    fprintf(stderr, "  %ld allocations, %ld broke a handle, %ld left level 0 open\n", total, broke,
            unclosed);
    PB_CHECK(broke > 0);
    PB_CHECK(unclosed == 0);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
