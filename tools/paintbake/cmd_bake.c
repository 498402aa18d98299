/* `paintbake bake`: bake a scene's live projection paint into texture files
 * (pb_bake_run, docs/bake-format.md).
 *
 * The library reports progress through a callback on this thread;
 * bake_progress.c renders it (shared with `paintbake demo`): on a terminal
 * one line rewritten in place, otherwise a plain line every few seconds,
 * nothing with --quiet.  The one-line summary goes to standard output.
 *
 * SIGINT and SIGTERM only set a flag the library polls (options.abort_flag):
 * the bake then fails through its normal error path, which removes its
 * temporary directory, and the signal is raised again with its default
 * action so the caller sees how the process ended (cli_bake_run_cancellable,
 * bake_progress.c, which `paintbake merge` shares).  --watch hands the
 * whole run to watch.c: the bake, then a re-bake on each save. */
#define _POSIX_C_SOURCE 200809L
#include "bake_args.h"
#include "bake_progress.h"
#include "cli_util.h"
#include "commands.h"
#include "coverage_report.h"
#include "view_check.h"
#include "watch.h"

#include <paintbake/bake.h>
#include <paintbake/paintbake.h>
#include <paintbake/scene.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake bake SCENE.json -o OUT " CLI_BAKE_ARGS_USAGE "\n"
            "        [--threads N] [--incremental] [--shard I/N] [--strict] [--watch] [--quiet]\n"
            "        [--verbose]\n"
            "\n"
            "Bakes the live projection paint of every subdiv and variable of the scene into\n"
            "per-quad mipmaps (docs/bake-format.md): each quad gets the resolution 2^K at which\n"
            "one micropolygon spans about one paint pixel (clamped to --max-res), and every\n"
            "level 2^j, j = 0..K, is shaded with that level's filter footprint.  OUT receives\n"
            "the texture files and manifest.json; it is replaced atomically at the end, so a\n"
            "failed or interrupted bake leaves a previous OUT as it was.\n"
            "\n"
            "options:\n"
            "  -o, --output OUT   the output directory (required): new (its parent must\n"
            "                     exist), empty, or exactly a previous bake (nothing else in\n"
            "                     it); a symbolic link is followed.  OUT.lock beside it keeps\n"
            "                     a second bake out; 'paintbake recover OUT' repairs what a\n"
            "                     killed bake left\n");
    cli_bake_args_help(out);
    fprintf(out,
            "  --threads N        worker threads (default: all %u cores); the files are\n"
            "                     identical for every N\n"
            "  --incremental      reuse the quads of the previous bake in OUT whose inputs\n"
            "                     (hashed) did not change, and its depth maps where the\n"
            "                     geometry and cameras did not (kept in OUT/.depth-cache)\n"
            "  --shard I/N        bake shard I (0..N-1) of N only: a share of the quads of\n"
            "                     about equal shading cost, into OUT with its shard.json;\n"
            "                     'paintbake merge' joins the N shards (docs/farm.md)\n"
            "  --strict           a view that sees no quad of any subdiv is an error (exit 1,\n"
            "                     nothing written), not a warning\n"
            "  --watch            after the bake, watch the scene file and every mesh and\n"
            "                     paint image it names (their directories, with inotify)\n"
            "                     and re-bake incrementally on each save, printing the\n"
            "                     summary line after the time, [HH:MM:SS]; a failed\n"
            "                     re-bake prints its error and keeps watching; Ctrl-C\n"
            "                     stops (exit 0), or cancels a re-bake running, and OUT\n"
            "                     keeps the last complete bake\n"
            "  -q, --quiet        no progress output\n"
            "  -v, --verbose      notes on standard error: a depth-map cache file not used,\n"
            "                     and why; the depth maps taken from the cache and rendered\n"
            "  -h, --help         print this help and exit\n"
            "\n"
            "Prints one summary line on standard output, ending with the start-up time\n"
            "(reading the scene and its images), then per subdiv and variable the share of\n"
            "surface area some view paints (coverage over 0.5) and the first quads no view\n"
            "reaches (docs/bake-format.md, section 5).  Exit status: 0 on success, 1 when\n"
            "the scene cannot be read or the bake fails, 2 on a usage error.  SIGINT or\n"
            "SIGTERM cancels the bake: its temporary files are removed, then the process\n"
            "ends by that signal.\n",
            cli_cpu_count());
}

typedef struct bake_cli {
    const char *scene_path, *out_dir;
    pb_bake_options options;
    int quiet, strict, watch, verbose;
} bake_cli;

static int parse_options(int argc, char **argv, bake_cli *o)
{
    memset(o, 0, sizeof *o);
    o->options.thread_count = cli_cpu_count();
    cli_bake_args bake;
    cli_bake_args_init(&bake, &o->options);
    cli_args args;
    cli_args_init(&args, "bake", argc, argv);
    while (cli_args_next(&args)) {
        const char *value = NULL;
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : -1;
        } else if (cli_bake_args_output(&args, &o->out_dir)) {
            /* set, or a usage error */
        } else if (cli_bake_args_match(&args, &bake)) {
            /* set, or a usage error */
        } else if (cli_args_value(&args, "--shard", &value)) {
            if (value &&
                cli_parse_shard(value, &o->options.shard_index, &o->options.shard_count) != 0)
                cli_usage_error(&args,
                                "--shard: '%s' is not I/N with 0 <= I < N (shards are numbered "
                                "from 0)",
                                value);
        } else if (cli_args_threads(&args, &o->options.thread_count)) {
            /* set, or a usage error */
        } else if (cli_args_flag(&args, "--incremental")) {
            o->options.flags |= PB_BAKE_INCREMENTAL;
        } else if (cli_args_flag(&args, "--strict")) {
            o->strict = 1;
        } else if (cli_args_flag(&args, "--watch")) {
            o->watch = 1;
        } else if (cli_args_flag(&args, "--quiet") || cli_args_flag(&args, "-q")) {
            o->quiet = 1;
        } else if (cli_args_flag(&args, "--verbose") || cli_args_flag(&args, "-v")) {
            o->verbose = 1;
        } else if (cli_args_positional(&args, "scene", &o->scene_path)) {
            /* taken, or a second one refused */
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }
    if (!o->scene_path)
        return cli_usage_error(&args, "no scene given (usage: paintbake bake SCENE.json -o OUT)");
    if (!o->out_dir)
        return cli_usage_error(&args, "-o OUT is required");
    if (o->watch && o->options.shard_count)
        return cli_usage_error(&args, "--watch re-bakes the whole scene: not with --shard");
    return cli_bake_args_finish(&args, &bake);
}

static void print_note(void *user, const char *file, long line, const char *message)
{
    (void)user, (void)file, (void)line;
    fprintf(stderr, "paintbake bake: note: %s\n", message);
}

/* The one summary line on standard output. */
static void print_summary(const pb_bake_options *options, const pb_bake_stats *stats,
                          double startup_seconds)
{
    const size_t baked = stats->quad_count - stats->hole_count - stats->quads_other_shards;
    if (options->shard_count > 0)
        printf("shard %u of %u: ", (unsigned)options->shard_index, (unsigned)options->shard_count);
    printf("baked %zu %s (%zu shaded, %zu reused, %zu %s) into %zu %s, %llu bytes, "
           "%.2f s, %.3g Mmp/s, start-up %.2f s\n",
           baked, cli_plural(baked, "quad", "quads"), stats->quads_shaded, stats->quads_reused,
           stats->hole_count, cli_plural(stats->hole_count, "hole", "holes"), stats->file_count,
           cli_plural(stats->file_count, "file", "files"), (unsigned long long)stats->bytes,
           stats->seconds,
           stats->shade_seconds > 0 ? (double)stats->micropolygons / stats->shade_seconds * 1e-6
                                    : 0.0,
           startup_seconds);
}

int cmd_bake(int argc, char **argv)
{
    bake_cli o;
    int status = parse_options(argc, argv, &o);
    if (status != CLI_EXIT_OK)
        return status < 0 ? CLI_EXIT_OK : status;

    /* for tests of the commit without RENAME_EXCHANGE (NFS and others) */
    const char *no_exchange = getenv("PAINTBAKE_NO_RENAME_EXCHANGE");
    if (no_exchange && no_exchange[0] && no_exchange[0] != '0')
        o.options.flags |= PB_BAKE_NO_EXCHANGE;
    if (o.verbose)
        o.options.diagnostics.warning = print_note;
    if (o.watch)
        return cli_bake_watch(o.scene_path, &o.options, o.out_dir, o.quiet, print_summary);
    pb_error err;
    pb_error_clear(&err);
    pb_scene *scene = NULL;
    const double t_read = cli_wall_seconds();
    if (cli_read_scene(o.scene_path, 0, &scene, &err) != PB_OK)
        return cli_report_error(&err);
    const double startup_seconds = cli_wall_seconds() - t_read;
    if (cli_warn_blind_views(o.scene_path, scene, o.strict) && o.strict) {
        pb_scene_destroy(scene);
        return CLI_EXIT_FAILURE; /* nothing written */
    }
    pb_bake_stats stats;
    int late_signal = 0;
    status = cli_bake_run_cancellable(scene, &o.options, o.out_dir, "paintbake bake", o.quiet,
                                      &stats, &late_signal);
    pb_scene_destroy(scene);
    if (status != CLI_EXIT_OK)
        return status;
    print_summary(&o.options, &stats, startup_seconds);
    if (o.verbose && (o.options.flags & PB_BAKE_INCREMENTAL)) {
        fprintf(stderr, "paintbake bake: note: depth maps: %zu from the cache, %zu rendered\n",
                stats.depth_maps_cached, stats.depth_maps_rendered);
        fprintf(stderr,
                "paintbake bake: note: shaded: %zu (quad, variable) pairs, %llu grid points\n",
                stats.quad_variables_shaded, (unsigned long long)stats.micropolygons);
    }
    status = cli_print_bake_coverage(o.out_dir);
    if (status != CLI_EXIT_OK) {
        cli_bake_raise(late_signal);
        return status;
    }
    if (fflush(stdout) != 0) {
        fprintf(stderr, "paintbake bake: cannot write the summary\n");
        return CLI_EXIT_FAILURE;
    }
    cli_bake_raise(late_signal); /* too late to cancel: the bake is complete; still end as asked */
    return CLI_EXIT_OK;
}
