/* `paintbake bake`: bake a scene's live projection paint into texture files
 * (pb_bake_run, docs/bake-format.md).
 *
 * The library reports progress through a callback on this thread; this file
 * only renders it: on a terminal one line rewritten in place, otherwise a
 * plain line every few seconds, nothing with --quiet.  The one-line summary
 * goes to standard output. */
#define _POSIX_C_SOURCE 200809L
#include "cli_util.h"
#include "commands.h"

#include <paintbake/bake.h>
#include <paintbake/paintbake.h>
#include <paintbake/scene.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake bake SCENE.json -o OUT [--layout atlas|perquad]\n"
            "                      [--format tiff|exr] [--sample centers|vertices]\n"
            "                      [--data half|float|uint8|uint16] [--max-res N]\n"
            "                      [--pattern P] [--threads N] [--incremental] [--quiet]\n"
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
            "the scene cannot be read or the bake fails, 2 on a usage error.\n",
            (unsigned)PB_MAX_DICE_RATE, PB_BAKE_DEFAULT_PATTERN, pb_cpu_count());
}

typedef struct bake_cli {
    const char *scene_path, *out_dir;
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
    o->options.thread_count = pb_cpu_count();
    pb_args args;
    pb_args_init(&args, "bake", argc, argv);
    while (pb_args_next(&args)) {
        const char *value = NULL;
        uint32_t number = 0;
        int choice = 0;
        if (pb_args_flag(&args, "--help") || pb_args_flag(&args, "-h")) {
            if (args.failed)
                return PB_EXIT_USAGE;
            print_help(stdout);
            return -1;
        } else if (pb_args_value(&args, "--output", &value) || pb_args_value(&args, "-o", &value)) {
            if (value && value[0] == '\0')
                pb_usage_error(&args, "--output: empty directory name");
            o->out_dir = value;
        } else if (pb_args_value(&args, "--layout", &value)) {
            if ((choice = pb_args_choice(&args, "--layout", value, layouts)) >= 0)
                o->options.layout = (pb_bake_layout)choice;
        } else if (pb_args_value(&args, "--format", &value)) {
            if ((choice = pb_args_choice(&args, "--format", value, formats)) >= 0)
                o->options.format = (pb_texture_format)choice;
        } else if (pb_args_value(&args, "--sample", &value)) {
            if ((choice = pb_args_choice(&args, "--sample", value, samples)) >= 0)
                o->options.sample = (pb_sample_mode)choice;
        } else if (pb_args_value(&args, "--data", &value)) {
            if ((choice = pb_args_choice(&args, "--data", value, datas)) >= 0)
                o->options.data = (pb_texture_data)choice;
        } else if (pb_args_value(&args, "--max-res", &value)) {
            if (pb_args_u32(&args, "--max-res", value, 1, PB_MAX_DICE_RATE, &number)) {
                if (number & (number - 1))
                    pb_usage_error(&args, "--max-res: %u is not a power of two", (unsigned)number);
                o->options.max_resolution = number;
            }
        } else if (pb_args_value(&args, "--pattern", &value)) {
            if (value && value[0] == '\0')
                pb_usage_error(&args, "--pattern: empty pattern");
            o->options.pattern = value;
        } else if (pb_args_value(&args, "--threads", &value)) {
            if (pb_args_u32(&args, "--threads", value, 1, 1024, &number))
                o->options.thread_count = number;
        } else if (pb_args_flag(&args, "--incremental")) {
            o->options.flags |= PB_BAKE_INCREMENTAL;
        } else if (pb_args_flag(&args, "--quiet") || pb_args_flag(&args, "-q")) {
            o->quiet = 1;
        } else if (pb_args_is_positional(&args)) {
            if (o->scene_path)
                return pb_usage_error(&args, "one scene only (got '%s' and '%s')", o->scene_path,
                                      args.arg);
            o->scene_path = args.arg;
        } else {
            return pb_args_unknown(&args);
        }
        if (args.failed)
            return PB_EXIT_USAGE;
    }
    if (!o->scene_path)
        return pb_usage_error(&args, "no scene given (usage: paintbake bake SCENE.json -o OUT)");
    if (!o->out_dir)
        return pb_usage_error(&args, "-o OUT is required");
    if (o->options.format == PB_TEXTURE_EXR &&
        (o->options.data == PB_TEXTURE_UINT8 || o->options.data == PB_TEXTURE_UINT16))
        return pb_usage_error(&args,
                              "--data %s: OpenEXR has no 8- or 16-bit integer channels "
                              "(use half or float, or --format tiff)",
                              o->options.data == PB_TEXTURE_UINT8 ? "uint8" : "uint16");
    if (o->options.pattern && o->options.layout != PB_BAKE_LAYOUT_PERQUAD)
        return pb_usage_error(&args, "--pattern needs --layout perquad");
    return PB_EXIT_OK;
}

typedef struct progress_state {
    int tty, quiet;
    double last_print;
    int line_open;
} progress_state;

static const char *stage_name(pb_bake_stage s)
{
    switch (s) {
    case PB_BAKE_STAGE_SETUP:
        return "setup";
    case PB_BAKE_STAGE_RATES:
        return "resolution";
    case PB_BAKE_STAGE_REUSE:
        return "reuse";
    case PB_BAKE_STAGE_SHADER:
        return "depth maps";
    case PB_BAKE_STAGE_SHADE:
        return "shading";
    case PB_BAKE_STAGE_WRITE:
        return "writing";
    default:
        return "done";
    }
}

static void on_progress(void *user, const pb_bake_stats *s)
{
    progress_state *p = user;
    if (p->quiet || s->stage == PB_BAKE_STAGE_DONE)
        return;
    if (s->seconds - p->last_print < (p->tty ? 0.2 : 5.0))
        return;
    p->last_print = s->seconds;
    const size_t total = s->quad_count - s->hole_count;
    char line[256];
    if (s->stage == PB_BAKE_STAGE_SHADE) {
        double shade_time =
            s->seconds - s->setup_seconds - s->rate_seconds - s->plan_seconds - s->reuse_seconds;
        double mps = shade_time > 0 ? (double)s->micropolygons / shade_time : 0.0;
        char eta[48] = "";
        if (mps > 0 && s->micropolygons_total >= s->micropolygons)
            snprintf(eta, sizeof eta, ", about %.0f s left",
                     (double)(s->micropolygons_total - s->micropolygons) / mps);
        snprintf(line, sizeof line, "paintbake bake: shading: %zu/%zu quads, %.3g Mmp/s%s",
                 s->quads_done, total, mps * 1e-6, eta);
    } else if (s->stage == PB_BAKE_STAGE_SETUP) {
        snprintf(line, sizeof line, "paintbake bake: hashing the inputs");
    } else if (s->stage == PB_BAKE_STAGE_SHADER) {
        snprintf(line, sizeof line, "paintbake bake: building the live shader's depth maps");
    } else {
        snprintf(line, sizeof line, "paintbake bake: %s: %zu quads", stage_name(s->stage), total);
    }
    if (p->tty) {
        fprintf(stderr, "\r%-79.79s", line);
        p->line_open = 1;
    } else {
        fprintf(stderr, "%s\n", line);
    }
    fflush(stderr);
}

int pb_cmd_bake(int argc, char **argv)
{
    bake_cli o;
    int status = parse_options(argc, argv, &o);
    if (status != PB_EXIT_OK)
        return status < 0 ? PB_EXIT_OK : status;

    pb_error err;
    pb_error_clear(&err);
    pb_scene_read_options read_options;
    memset(&read_options, 0, sizeof read_options);
    read_options.diagnostics.warning = pb_print_warning;
    read_options.mesh.diagnostics.warning = pb_print_warning;
    pb_scene *scene = NULL;
    if (pb_scene_read(o.scene_path, &read_options, &scene, &err) != PB_OK)
        return pb_report_error(&err);

    progress_state ps;
    memset(&ps, 0, sizeof ps);
    ps.tty = isatty(STDERR_FILENO);
    ps.quiet = o.quiet;
    ps.last_print = ps.tty ? -1e9 : 0.0; /* plain lines: the first after 5 s */
    pb_bake_stats stats;
    pb_result r = pb_bake_run(scene, &o.options, o.out_dir, on_progress, &ps, &stats, &err);
    if (ps.line_open)
        fprintf(stderr, "\r%-79s\r", "");
    pb_scene_destroy(scene);
    if (r != PB_OK)
        return pb_report_error(&err);
    printf("baked %zu quads (%zu shaded, %zu reused, %zu holes) into %zu files, %llu bytes, "
           "%.2f s, %.3g Mmp/s\n",
           stats.quad_count - stats.hole_count, stats.quads_shaded, stats.quads_reused,
           stats.hole_count, stats.file_count, (unsigned long long)stats.bytes, stats.seconds,
           stats.shade_seconds > 0 ? (double)stats.micropolygons / stats.shade_seconds * 1e-6
                                   : 0.0);
    if (fflush(stdout) != 0) {
        fprintf(stderr, "paintbake bake: cannot write the summary\n");
        return PB_EXIT_FAILURE;
    }
    return PB_EXIT_OK;
}
