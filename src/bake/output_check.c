/* Whether an existing output directory may be replaced (output_dir.h).
 *
 * Design.  Replacing OUT deletes everything in it, so OUT must hold nothing
 * but what a bake wrote: its manifest.json (and a shard's shard.json), the
 * files that manifest lists, the depth-map cache's files (named by their
 * hash, in their own folder), the marker, and the directories those need.  A manifest alone proves
 * nothing (a project folder may hold a copied one, and users add notes to
 * bake directories), so the whole tree is walked and compared with the
 * manifest's file list; one stray entry refuses the bake, and the message
 * names the first stray path (in byte order, so it does not depend on the
 * file system's directory order) and counts the others. */
#define _GNU_SOURCE
#include "bake/output_dir.h"

#include "bake/depth_cache.h"

#include "bake/run.h"
#include "core/names.h"
#include "manifest/manifest.h"

#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

typedef struct tree_check {
    char **files; /* the manifest's paths, sorted */
    size_t file_count;
    int have_manifest;
    size_t strays;
    char *first_stray; /* the smallest stray path */
    int failed;        /* out of memory or an unreadable directory */
    int error;
} tree_check;

static int compare_strings(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static int listed(const tree_check *c, const char *rel)
{
    return c->files && bsearch(&rel, c->files, c->file_count, sizeof *c->files, compare_strings);
}

/* Some listed file lies below directory `rel`. */
static int needed_dir(const tree_check *c, const char *rel)
{
    const size_t n = strlen(rel);
    size_t lo = 0, hi = c->file_count;
    while (lo < hi) { /* the first path >= rel */
        size_t mid = lo + (hi - lo) / 2;
        if (strcmp(c->files[mid], rel) < 0)
            lo = mid + 1;
        else
            hi = mid;
    }
    for (size_t i = lo; i < c->file_count && strncmp(c->files[i], rel, n) == 0; i++)
        if (c->files[i][n] == '/')
            return 1;
    return 0;
}

static void stray(tree_check *c, const char *rel)
{
    c->strays++;
    if (!c->first_stray || strcmp(rel, c->first_stray) < 0) {
        char *copy = pb_bake_format("%s", rel);
        if (!copy) {
            c->failed = 1;
            return;
        }
        free(c->first_stray);
        c->first_stray = copy;
    }
}

/* The depth-map cache folder of an incremental bake (depth_cache.h):
 * regular files with the cache's names are the bake's, anything else in it
 * is a stray. */
static void walk_depth_cache(tree_check *c, const char *abs, const char *rel)
{
    DIR *d = opendir(abs);
    if (!d) {
        c->failed = 1;
        c->error = errno;
        return;
    }
    const struct dirent *e;
    while (!c->failed && (e = readdir(d)) != NULL) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
            continue;
        char *sub_abs = pb_bake_format("%s/%s", abs, e->d_name);
        char *sub_rel = pb_bake_format("%s/%s", rel, e->d_name);
        struct stat st;
        if (!sub_abs || !sub_rel)
            c->failed = 1;
        else if (lstat(sub_abs, &st) != 0 || !S_ISREG(st.st_mode) ||
                 !pb_bake_depth_cache_is_name(e->d_name))
            stray(c, sub_rel);
        free(sub_abs);
        free(sub_rel);
    }
    closedir(d);
}

/* Walks `abs` (OUT-relative name `rel`, "" for OUT itself).  `keep`: the
 * directory is part of the bake, so its entries are judged one by one;
 * otherwise each is a stray (a stray directory counts its contents, or
 * itself when empty). */
static void walk(tree_check *c, const char *abs, const char *rel, int keep)
{
    DIR *d = opendir(abs);
    if (!d) {
        c->failed = 1;
        c->error = errno;
        return;
    }
    size_t entries = 0;
    struct dirent *e;
    while (!c->failed && (e = readdir(d)) != NULL) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
            continue;
        entries++;
        char *sub_abs = pb_bake_format("%s/%s", abs, e->d_name);
        char *sub_rel =
            rel[0] ? pb_bake_format("%s/%s", rel, e->d_name) : pb_bake_format("%s", e->d_name);
        struct stat st;
        if (!sub_abs || !sub_rel) {
            c->failed = 1;
        } else if (lstat(sub_abs, &st) != 0) {
            c->failed = 1;
            c->error = errno;
        } else if (S_ISDIR(st.st_mode) && keep && !rel[0] && c->have_manifest &&
                   strcmp(e->d_name, PB_BAKE_DEPTH_CACHE_DIR) == 0) {
            walk_depth_cache(c, sub_abs, sub_rel);
        } else if (S_ISDIR(st.st_mode)) {
            walk(c, sub_abs, sub_rel, keep && needed_dir(c, sub_rel));
        } else {
            const int ours =
                keep && S_ISREG(st.st_mode) &&
                ((!rel[0] && c->have_manifest &&
                  (strcmp(e->d_name, "manifest.json") == 0 ||
                   strcmp(e->d_name, PB_BAKE_SHARD_FILE) == 0)) ||
                 (!rel[0] && strcmp(e->d_name, PB_BAKE_TMP_MARKER) == 0) || listed(c, sub_rel));
            if (!ours)
                stray(c, sub_rel);
        }
        free(sub_abs);
        free(sub_rel);
    }
    closedir(d);
    if (!keep && entries == 0 && rel[0])
        stray(c, rel);
}

static void free_check(tree_check *c)
{
    for (size_t i = 0; c->files && i < c->file_count; i++)
        free(c->files[i]);
    free(c->files);
    free(c->first_stray);
}

/* Takes the manifest's paths (the lenient reading: any build of this
 * format version); a manifest it cannot read lists nothing. */
static int load_files(tree_check *c, const char *dir)
{
    char *path = pb_bake_format("%s/manifest.json", dir);
    if (!path)
        return -1;
    pb_manifest *m = NULL;
    if (pb_manifest_is_bake(path) &&
        pb_manifest_read(path, PB_MANIFEST_LENIENT, &m, NULL) == PB_OK) {
        c->have_manifest = 1;
        c->files = calloc(m->file_count ? m->file_count : 1, sizeof *c->files);
        for (size_t i = 0; c->files && i < m->file_count; i++) {
            c->files[i] = m->files[i].path;
            m->files[i].path = NULL;
        }
        c->file_count = c->files ? m->file_count : 0;
        if (c->files)
            qsort(c->files, c->file_count, sizeof *c->files, compare_strings);
    }
    free(path);
    int ok = !m || c->files;
    pb_manifest_destroy(m);
    return ok ? 0 : -1;
}

pb_result pb_bake_check_replaceable(const char *dir, const char *shown, pb_error *err)
{
    tree_check c;
    memset(&c, 0, sizeof c);
    if (load_files(&c, dir) != 0) {
        free_check(&c);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    walk(&c, dir, "", 1);
    pb_result r = PB_OK;
    if (c.failed && c.error)
        r = pb_error_set(err, PB_ERR_IO, shown, 0, "cannot read the output directory: %s",
                         strerror(c.error));
    else if (c.failed)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    else if (c.strays > 0) {
        char others[64] = "";
        if (c.strays > 1)
            snprintf(others, sizeof others, " and %zu other %s", c.strays - 1,
                     pb_plural(c.strays - 1, "file", "files"));
        r = c.have_manifest
                ? pb_error_set(err, PB_ERR_INVALID_ARGUMENT, shown, 0,
                               "the output directory holds files that are not part of the "
                               "bake its manifest.json lists: refusing to replace it, which "
                               "would delete '%s'%s",
                               c.first_stray, others)
                : pb_error_set(err, PB_ERR_INVALID_ARGUMENT, shown, 0,
                               "the output directory is not empty and is not a previous bake "
                               "(it has no paintbake manifest.json): refusing to replace it, "
                               "which would delete '%s'%s",
                               c.first_stray, others);
    }
    free_check(&c);
    return r;
}
