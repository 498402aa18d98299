/* The output options of a bake (--layout --format --sample --data --max-res
 * --compression --pattern), parsed the same way by `paintbake bake` and
 * `paintbake farm`, which also passes them on as given to every shard. */
#ifndef PB_TOOLS_BAKE_ARGS_H
#define PB_TOOLS_BAKE_ARGS_H

#include "cli_util.h"

#include <paintbake/bake.h>

/* At most 7 options, a name and a value each. */
#define PB_BAKE_ARGS_MAX_FORWARD 14

typedef struct pb_bake_args {
    pb_bake_options *options; /* filled in */
    const char *compression;  /* as given, parsed by pb_bake_args_finish */
    /* the matched options as given, "--name", "value", ...: for a shard's
     * command line */
    const char *forward[PB_BAKE_ARGS_MAX_FORWARD];
    size_t forward_count;
} pb_bake_args;

void pb_bake_args_init(pb_bake_args *bake, pb_bake_options *options);

/* Matches one output option at the scanner's position; 1 if it matched (then
 * check args->failed), 0 otherwise. */
int pb_bake_args_match(pb_args *args, pb_bake_args *bake);

/* The checks across options once all are read (OpenEXR and integer data,
 * the compression name and level, --pattern without perquad); PB_EXIT_OK or
 * PB_EXIT_USAGE after printing why. */
int pb_bake_args_finish(pb_args *args, pb_bake_args *bake);

/* The usage lines and help of these options, for the commands' --help. */
#define PB_BAKE_ARGS_USAGE                                                                         \
    "[--layout atlas|perquad]\n"                                                                   \
    "        [--format tiff|exr] [--sample centers|vertices]\n"                                    \
    "        [--data half|float|uint8|uint16] [--max-res N] [--compression C] [--pattern P]"
void pb_bake_args_help(FILE *out);

#endif
