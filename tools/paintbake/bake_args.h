/* The output options of a bake (--layout --format --sample --data --max-res
 * --compression --pattern, and --paint-memory), parsed the same way by `paintbake bake` and
 * `paintbake farm`, which also passes them on as given to every shard. */
#ifndef CLI_BAKE_ARGS_H
#define CLI_BAKE_ARGS_H

#include "cli_util.h"

#include <paintbake/bake.h>

/* At most 8 options, a name and a value each. */
#define CLI_BAKE_ARGS_MAX_FORWARD 16

typedef struct cli_bake_args {
    pb_bake_options *options; /* filled in */
    const char *compression;  /* as given, parsed by cli_bake_args_finish */
    /* the matched options as given, "--name", "value", ...: for a shard's
     * command line */
    const char *forward[CLI_BAKE_ARGS_MAX_FORWARD];
    size_t forward_count;
} cli_bake_args;

void cli_bake_args_init(cli_bake_args *bake, pb_bake_options *options);

/* Matches one output option at the scanner's position; 1 if it matched (then
 * check args->failed), 0 otherwise. */
int cli_bake_args_match(cli_args *args, cli_bake_args *bake);

/* The checks across options once all are read (OpenEXR and integer data,
 * the compression name and level, --pattern without perquad); CLI_EXIT_OK or
 * CLI_EXIT_USAGE after printing why. */
int cli_bake_args_finish(cli_args *args, cli_bake_args *bake);

/* --output DIR or -o DIR, the output directory of `bake`, `farm` and
 * `merge` (an empty name refused); 1 if it matched (then check
 * args->failed), 0 otherwise. */
int cli_bake_args_output(cli_args *args, const char **out_dir);

/* The usage lines and help of these options, for the commands' --help. */
#define CLI_BAKE_ARGS_USAGE                                                                        \
    "[--layout atlas|perquad]\n"                                                                   \
    "        [--format tiff|exr] [--sample centers|vertices]\n"                                    \
    "        [--data half|float|uint8|uint16] [--max-res N] [--compression C] [--pattern P]\n"     \
    "        [--paint-memory SIZE]"
void cli_bake_args_help(FILE *out);

#endif
