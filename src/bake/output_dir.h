/* Private to src/bake: the output directory as a transaction (output_dir.c,
 * output_lock.c, output_check.c).
 *
 * A bake locks OUT (OUT.lock), recovers or removes what killed bakes left
 * beside it, checks that OUT holds nothing but a previous bake, and writes
 * into OUT.tmp-<host>-<pid>-<random>, marked as ours by PB_BAKE_TMP_MARKER;
 * it replaces OUT only once every file is on disk.  On any failure the
 * temporary directory is removed and OUT is left as it was. */
#ifndef PB_BAKE_OUTPUT_DIR_H
#define PB_BAKE_OUTPUT_DIR_H

#include "bake/manifest.h"

typedef struct bake_lock {
    char *path; /* OUT.lock */
    int fd;     /* -1 when not held */
} bake_lock;

typedef struct bake_output {
    char *out_dir; /* the directory written: the user's path without trailing
                    * slashes, or a symbolic link's target */
    char *shown;   /* the user's path, for messages */
    char *tmp_dir; /* OUT.tmp-<host>-<pid>-<random> */
    char *old_dir; /* OUT.old-<host>-<pid>-<random>: the fallback swap's */
    int exists;    /* OUT is a previous bake or an empty directory */
    int tmp_made;
    int no_exchange; /* test hook: swap with two renames even where RENAME_EXCHANGE works */
    bake_lock lock;
} bake_output;

/* The state of an output not opened: nothing to remove, no lock held (its
 * descriptor -1, not 0: a zeroed bake_output would close the process's
 * standard input).  pb_bake_output_close is a no-op on it. */
void pb_bake_output_init(bake_output *o);
/* Locks `out_dir`, recovers a bake interrupted between the two renames of
 * the fallback swap, removes leftovers of killed bakes, checks that the
 * directory may become the bake (absent, empty, or exactly a previous
 * bake), and creates the marked temporary directory.  Fills *o even on
 * failure (then to close). */
pb_result pb_bake_output_open(bake_output *o, const char *out_dir, unsigned flags, pb_error *err);
/* The directories of the files (per-quad patterns may nest them). */
pb_result pb_bake_output_make_dirs(const bake_output *o, const pb_bake_file *files, size_t count,
                                   pb_error *err);
/* Makes the temporary tree durable and removes its marker: it is then the
 * finished bake, ready to be swapped in. */
pb_result pb_bake_output_seal(const bake_output *o, pb_error *err);
/* The commit: the temporary directory becomes OUT. */
pb_result pb_bake_output_swap(const bake_output *o, pb_error *err);
/* An error naming a file under the temporary directory names it under
 * the user's OUT instead (the staging directory is the bake's business:
 * "No space left on device" must name the output the user gave). */
void pb_bake_output_show_error(const bake_output *o, pb_error *err);
/* Removes the temporary directory unless `committed`, releases the lock,
 * and frees *o. */
void pb_bake_output_close(bake_output *o, int committed);

/* output_lock.c.  Takes OUT.lock for `out_dir` (messages name `shown`);
 * *broke is set when a dead holder's lock was removed first. */
pb_result pb_bake_lock_take(bake_lock *l, const char *out_dir, const char *shown, int *broke,
                            pb_error *err);
void pb_bake_lock_release(bake_lock *l);
/* The host name as it goes into file names. */
void pb_bake_host_name(char name[64]);

/* output_check.c.  PB_OK when the existing directory `dir` holds nothing a
 * bake did not write: nothing at all, or exactly the files of its
 * manifest.json, the manifest, the marker and the directories they need.
 * Otherwise the error names one file that would be lost and counts the
 * others. */
pb_result pb_bake_check_replaceable(const char *dir, const char *shown, pb_error *err);

/* output_dir.c, shared with output_check.c */
int pb_bake_remove_tree(const char *path);
int pb_bake_has_marker(const char *dir);

#endif
