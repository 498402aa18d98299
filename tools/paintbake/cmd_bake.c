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
 * action so the caller sees how the process ended. */
#define _POSIX_C_SOURCE 200809L
#include "bake_progress.h"
#include "cli_util.h"
#include "commands.h"

#include <paintbake/bake.h>
#include <paintbake/paintbake.h>
#include <paintbake/scene.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake bake SCENE.json -o OUT [--layout atlas|perquad]\n"
            "                      [--format tiff|exr] [--sample centers|vertices]\n"
            "                      [--data half|float|uint8|uint16] [--max-res N]\n"
            "                      [--compression C] [--pattern P] [--threads N]\n"
            "                      [--incremental] [--quiet]\n"
            "\n"
            "Bakes the live projection paint of every subdiv and variable of the scene into\n"
            "per-quad mipmaps (docs/bake-format.md): each quad gets the resolution 2^K at which\n"
            "one micropolygon spans about one paint pixel (clamped to --max-res), and every\n"
            "level 2^j, j = 0..K, is shaded with that level's filter footprint.  OUT receives\n"
            "the texture files and manifest.json; it is replaced atomically at the end, so a\n"
            "failed or interrupted bake leaves a previous OUT as it was.\n"
            "\n"
            "options:\n"
            "  -o, --output OUT   the output directory (required): new, empty, or a previous\n"
            "                     bake\n"
            "  --layout L         atlas (default): one multi-mipmap file per subdiv, variable\n"
            "                     and K; perquad: one mipmapped file per quad and variable\n"
            "  --format F         tiff (default, tiled mipmapped .tx) or exr\n"
            "  --sample S         centers (default: one value per micropolygon) or vertices\n"
            "                     (one per grid vertex, shared along quad edges)\n"
            "  --data T           half (default), float, uint8 or uint16 (the last two TIFF\n"
            "                     only)\n"
            "  --compression C    zip (default), zip:N with a zlib level N of 1..9 (default\n"
            "                     %d: see BENCHMARKS.md), none; OpenEXR also zips[:N], rle,\n"
            "                     piz\n"
            "  --max-res N        highest per-quad resolution, a power of two 1..%u\n"
            "                     (default: the scene's options.max_resolution)\n"
            "  --pattern P        perquad file names (default %s);\n"
            "                     placeholders {subdiv} {var} {face} {quad} {ptex} {ext}\n"
            "  --threads N        worker threads (default: all %u cores); the files are\n"
            "                     identical for every N\n"
            "  --incremental      reuse the quads of the previous bake in OUT whose inputs\n"
            "                     (hashed) did not change\n"
            "  -q, --quiet        no progress output\n"
            "  -h, --help         print this help and exit\n"
            "\n"
            "Prints one summary line on standard output.  Exit status: 0 on success, 1 when\n"
            "the scene cannot be read or the bake fails, 2 on a usage error.  SIGINT or\n"
            "SIGTERM cancels the bake: its temporary files are removed, then the process\n"
            "ends by that signal.\n",
            PB_TEXTURE_DEFAULT_ZIP_LEVEL, (unsigned)PB_MAX_DICE_RATE, PB_BAKE_DEFAULT_PATTERN,
            cli_cpu_count());
}

typedef struct bake_cli {
    const char *scene_path, *out_dir, *compression;
    pb_bake_options options;
    int quiet;
} bake_cli;

static int parse_options(int argc, char **argv, bake_cli *o)
{
    static const char *const layouts[] = {"atlas", "perquad", NULL};
    static const char *const formats[] = {"tiff", "exr", NULL};
    static const char *const samples[] = {"centers", "vertices", NULL};
    static const char *const datas[] = {"half", "float", "uint8", "uint16", NULL};
    memset(o, 0, sizeof *o);
    o->options.thread_count = cli_cpu_count();
    cli_args args;
    cli_args_init(&args, "bake", argc, argv);
    while (cli_args_next(&args)) {
        const char *value = NULL;
        uint32_t number = 0;
        int choice = 0;
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : -1;
        } else if (cli_args_value(&args, "--output", &value) ||
                   cli_args_value(&args, "-o", &value)) {
            if (value && value[0] == '\0')
                cli_usage_error(&args, "--output: empty directory name");
            o->out_dir = value;
        } else if (cli_args_value(&args, "--layout", &value)) {
            if ((choice = cli_args_choice(&args, "--layout", value, layouts)) >= 0)
                o->options.layout = (pb_bake_layout)choice;
        } else if (cli_args_value(&args, "--format", &value)) {
            if ((choice = cli_args_choice(&args, "--format", value, formats)) >= 0)
                o->options.format = (pb_texture_format)choice;
        } else if (cli_args_value(&args, "--sample", &value)) {
            if ((choice = cli_args_choice(&args, "--sample", value, samples)) >= 0)
                o->options.sample = (pb_sample_mode)choice;
        } else if (cli_args_value(&args, "--data", &value)) {
            if ((choice = cli_args_choice(&args, "--data", value, datas)) >= 0)
                o->options.data = (pb_texture_data)choice;
        } else if (cli_args_value(&args, "--max-res", &value)) {
            if (cli_args_u32(&args, "--max-res", value, 1, PB_MAX_DICE_RATE, &number)) {
                if (number & (number - 1))
                    cli_usage_error(&args, "--max-res: %u is not a power of two", (unsigned)number);
                o->options.max_resolution = number;
            }
        } else if (cli_args_value(&args, "--compression", &value)) {
            o->compression = value;
        } else if (cli_args_value(&args, "--pattern", &value)) {
            if (value && value[0] == '\0')
                cli_usage_error(&args, "--pattern: empty pattern");
            o->options.pattern = value;
        } else if (cli_args_threads(&args, &o->options.thread_count)) {
            /* set, or a usage error */
        } else if (cli_args_flag(&args, "--incremental")) {
            o->options.flags |= PB_BAKE_INCREMENTAL;
        } else if (cli_args_flag(&args, "--quiet") || cli_args_flag(&args, "-q")) {
            o->quiet = 1;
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
    if (o->options.format == PB_TEXTURE_EXR &&
        (o->options.data == PB_TEXTURE_UINT8 || o->options.data == PB_TEXTURE_UINT16))
        return cli_usage_error(&args,
                               "--data %s: OpenEXR has no 8- or 16-bit integer channels "
                               "(use half or float, or --format tiff)",
                               o->options.data == PB_TEXTURE_UINT8 ? "uint8" : "uint16");
    if (o->compression) {
        /* NAME or NAME:LEVEL; parsed once --format is known */
        char name[32];
        const char *colon = strchr(o->compression, ':');
        size_t len = colon ? (size_t)(colon - o->compression) : strlen(o->compression);
        if (len >= sizeof name)
            return cli_usage_error(&args, "--compression: unknown compression '%s'",
                                   o->compression);
        memcpy(name, o->compression, len);
        name[len] = '\0';
        pb_error cerr;
        pb_error_clear(&cerr);
        if (pb_texture_compression_parse(name, o->options.format, &o->options.compression, &cerr) !=
            PB_OK)
            return cli_usage_error(&args, "--compression: %s", cerr.message);
        if (colon) {
            uint32_t level = 0;
            if (o->options.compression != PB_TEXTURE_COMPRESSION_ZIP &&
                o->options.compression != PB_TEXTURE_COMPRESSION_ZIPS &&
                o->options.compression != PB_TEXTURE_COMPRESSION_DEFAULT)
                return cli_usage_error(&args, "--compression %s: only zip and zips take a level",
                                       o->compression);
            if (!cli_args_u32(&args, "--compression level", colon + 1, 1, 9, &level))
                return CLI_EXIT_USAGE;
            o->options.zip_level = (int)level;
        }
    }
    if (o->options.pattern && o->options.layout != PB_BAKE_LAYOUT_PERQUAD)
        return cli_usage_error(&args, "--pattern needs --layout perquad");
    return CLI_EXIT_OK;
}

static volatile sig_atomic_t interrupted = 0;

static void on_signal(int sig)
{
    interrupted = sig;
}

int cmd_bake(int argc, char **argv)
{
    bake_cli o;
    int status = parse_options(argc, argv, &o);
    if (status != CLI_EXIT_OK)
        return status < 0 ? CLI_EXIT_OK : status;

    pb_error err;
    pb_error_clear(&err);
    pb_scene *scene = NULL;
    if (cli_read_scene(o.scene_path, 0, &scene, &err) != PB_OK)
        return cli_report_error(&err);

    cli_bake_progress ps;
    cli_bake_progress_init(&ps, "paintbake bake", o.quiet);
    pb_bake_stats stats;
    struct sigaction sa, old_int, old_term;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
    o.options.abort_flag = &interrupted;
    pb_result r =
        pb_bake_run(scene, &o.options, o.out_dir, cli_bake_progress_report, &ps, &stats, &err);
    sigaction(SIGINT, &old_int, NULL);
    sigaction(SIGTERM, &old_term, NULL);
    cli_bake_progress_finish(&ps);
    pb_scene_destroy(scene);
    if (r != PB_OK) {
        status = cli_report_error(&err);
        if (interrupted) { /* cleaned up: now end as the signal asked */
            signal(interrupted, SIG_DFL);
            raise(interrupted);
            /* still here only if the signal is blocked: exit as a shell
             * reports a death by it, so a cancel is not read as bad input */
            if (r == PB_ERR_CANCELLED)
                status = 128 + (int)interrupted;
        }
        return status;
    }
    const size_t baked = stats.quad_count - stats.hole_count;
    printf("baked %zu %s (%zu shaded, %zu reused, %zu %s) into %zu %s, %llu bytes, "
           "%.2f s, %.3g Mmp/s\n",
           baked, cli_plural(baked, "quad", "quads"), stats.quads_shaded, stats.quads_reused,
           stats.hole_count, cli_plural(stats.hole_count, "hole", "holes"), stats.file_count,
           cli_plural(stats.file_count, "file", "files"), (unsigned long long)stats.bytes,
           stats.seconds,
           stats.shade_seconds > 0 ? (double)stats.micropolygons / stats.shade_seconds * 1e-6
                                   : 0.0);
    if (fflush(stdout) != 0) {
        fprintf(stderr, "paintbake bake: cannot write the summary\n");
        return CLI_EXIT_FAILURE;
    }
    if (interrupted) { /* too late to cancel: the bake is complete; still end as asked */
        signal(interrupted, SIG_DFL);
        raise(interrupted);
    }
    return CLI_EXIT_OK;
}
