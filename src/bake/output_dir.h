/* Private to src/bake: the output directory as a transaction (output_dir.c).
 *
 * A bake writes into OUT.tmp-<pid> beside the output directory OUT, marked
 * as ours by PB_BAKE_TMP_MARKER, and replaces OUT only once every file is
 * on disk; on any failure the temporary directory is removed and OUT is
 * left as it was. */
#ifndef PB_BAKE_OUTPUT_DIR_H
#define PB_BAKE_OUTPUT_DIR_H

#include "bake/manifest.h"

typedef struct bake_output {
    char *out_dir; /* the user's path without trailing slashes */
    char *tmp_dir; /* OUT.tmp-<pid> */
    int exists;    /* OUT is a previous bake or an empty directory */
    int tmp_made;
} bake_output;

/* Checks that `out_dir` may become the bake (absent, a previous bake or
 * empty), removes the temporary directories of killed bakes, and creates
 * the marked temporary directory.  Fills *o even on failure (then to
 * close). */
pb_result pb_bake_output_open(bake_output *o, const char *out_dir, pb_error *err);
/* The directories of the files (per-quad patterns may nest them). */
pb_result pb_bake_output_make_dirs(const bake_output *o, const pb_bake_file *files, size_t count,
                                   pb_error *err);
/* Makes the temporary tree durable and removes its marker: it is then the
 * finished bake, ready to be swapped in. */
pb_result pb_bake_output_seal(const bake_output *o, pb_error *err);
/* The commit: the temporary directory becomes OUT. */
pb_result pb_bake_output_swap(const bake_output *o, pb_error *err);
/* Removes the temporary directory unless `committed`, and frees *o. */
void pb_bake_output_close(bake_output *o, int committed);

#endif
