/* `paintbake merge SHARD_DIR... -o OUT`: join the shards of a farm bake
 * (`paintbake bake --shard I/N`) into the bake `paintbake bake SCENE -o OUT`
 * would have written, byte for byte (docs/farm.md).
 *
 * The shards are checked against each other first (pb_bake_shards_check:
 * one scene, one set of options, all N present and complete), so a merge
 * with a missing or foreign shard fails before the scene is read.  Then the
 * scene is read and baked with every quad taken from the shards instead of
 * shaded (pb_bake_run with source_dirs and PB_BAKE_SOURCES_ONLY): the plan,
 * the files, the manifest and the atomic swap are the one-machine bake's
 * own, which is what makes the result identical.  Signals cancel as in
 * `paintbake bake` (cli_bake_run_cancellable). */
#define _POSIX_C_SOURCE 200809L
#include "bake_args.h"
#include "bake_progress.h"
#include "cli_util.h"
#include "commands.h"
#include "coverage_report.h"

#include <paintbake/bake.h>
#include <paintbake/paintbake.h>
#include <paintbake/scene.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake merge SHARD_DIR... -o OUT [--threads N] [--quiet]\n"
            "\n"
            "Joins the N shards of a bake ('paintbake bake SCENE -o SHARD_DIR --shard I/N',\n"
            "I = 0..N-1) into OUT, which then holds exactly the bytes 'paintbake bake SCENE\n"
            "-o OUT' writes with the same options.  The shards must be complete (each has\n"
            "its shard.json), of the same scene, inputs, options and N, and all N must be\n"
            "given; otherwise nothing is written and the missing or mismatched shards are\n"
            "named.  The scene (recorded in the shards) is read again, so its paint and\n"
            "meshes must be where the shards found them.  OUT is replaced atomically, as by\n"
            "a bake.  See docs/farm.md.\n"
            "\n"
            "options:\n"
            "  -o, --output OUT   the output directory (required): new, empty, or a previous\n"
            "                     bake\n"
            "  --threads N        threads that compress the files (default: all %u cores)\n"
            "  -q, --quiet        no progress output\n"
            "%s"
            "  -h, --help         print this help and exit\n"
            "\n"
            "Prints one summary line on standard output.  Exit status: 0 on success, 1 when a\n"
            "shard or the scene cannot be used or the merge fails, 2 on a usage error.\n",
            cli_cpu_count(), CLI_PAINT_MEMORY_HELP("                     "));
}

typedef struct merge_cli {
    const char **shards;
    size_t shard_count;
    const char *out_dir;
    unsigned threads;
    int quiet;
} merge_cli;

static int parse_options(int argc, char **argv, merge_cli *o)
{
    memset(o, 0, sizeof *o);
    o->threads = cli_cpu_count();
    o->shards = calloc((size_t)argc + 1, sizeof *o->shards);
    if (!o->shards) {
        fprintf(stderr, "paintbake merge: out of memory\n");
        return CLI_EXIT_FAILURE;
    }
    cli_args args;
    cli_args_init(&args, "merge", argc, argv);
    while (cli_args_next(&args)) {
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : -1;
        } else if (cli_bake_args_output(&args, &o->out_dir)) {
            /* set, or a usage error */
        } else if (cli_args_threads(&args, &o->threads)) {
            /* set, or a usage error */
        } else if (cli_args_flag(&args, "--quiet") || cli_args_flag(&args, "-q")) {
            o->quiet = 1;
        } else if (cli_args_paint_memory(&args, NULL)) {
            /* the budget of the scene read: cli_library.c */
        } else if (cli_args_is_positional(&args)) {
            const char *dir = NULL;
            if (cli_args_positional(&args, "shard", &dir))
                o->shards[o->shard_count++] = dir;
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }
    if (!o->shard_count)
        return cli_usage_error(&args,
                               "no shard given (usage: paintbake merge SHARD_DIR... -o OUT)");
    if (!o->out_dir)
        return cli_usage_error(&args, "-o OUT is required");
    return CLI_EXIT_OK;
}

int cmd_merge(int argc, char **argv)
{
    merge_cli o;
    int status = parse_options(argc, argv, &o);
    if (status != CLI_EXIT_OK) {
        free(o.shards);
        return status < 0 ? CLI_EXIT_OK : status;
    }
    pb_error err;
    pb_error_clear(&err);
    pb_bake_shard_set set;
    if (pb_bake_shards_check(o.shards, o.shard_count, &set, &err) != PB_OK) {
        free(o.shards);
        return cli_report_error(&err);
    }
    pb_scene *scene = NULL;
    if (cli_read_scene(set.scene_path, 0, &scene, &err) != PB_OK) {
        pb_bake_shard_set_free(&set);
        free(o.shards);
        return cli_report_error(&err);
    }
    pb_bake_options options = set.options;
    options.thread_count = o.threads;
    options.source_dirs = o.shards;
    options.source_count = o.shard_count;
    options.flags = PB_BAKE_SOURCES_ONLY;
    pb_bake_stats stats;
    int late_signal = 0;
    status = cli_bake_run_cancellable(scene, &options, o.out_dir, "paintbake merge", o.quiet,
                                      &stats, &late_signal);
    pb_scene_destroy(scene);
    const uint32_t shard_count = set.shard_count;
    pb_bake_shard_set_free(&set);
    free(o.shards);
    if (status != CLI_EXIT_OK)
        return status;
    printf("merged %u %s: %zu %s into %zu %s, %llu bytes, %.2f s (reading %.2f s)\n",
           (unsigned)shard_count, cli_plural(shard_count, "shard", "shards"), stats.quads_reused,
           cli_plural(stats.quads_reused, "quad", "quads"), stats.file_count,
           cli_plural(stats.file_count, "file", "files"), (unsigned long long)stats.bytes,
           stats.seconds, stats.reuse_seconds);
    status = cli_print_bake_coverage(o.out_dir);
    if (status != CLI_EXIT_OK) {
        cli_bake_raise(late_signal);
        return status;
    }
    if (fflush(stdout) != 0) {
        fprintf(stderr, "paintbake merge: cannot write the summary\n");
        return CLI_EXIT_FAILURE;
    }
    cli_bake_raise(late_signal);
    return CLI_EXIT_OK;
}
