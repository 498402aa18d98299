/* `paintbake export ptex BAKE -o DIR`: a bake rewritten as one Ptex file
 * per subdiv and variable (pb_export_ptex, docs/ptex-export.md).  The
 * command parses, shows progress (on a terminal one line rewritten about
 * five times a second, otherwise a plain line every five seconds, nothing
 * with --quiet) and prints one summary line; SIGINT and SIGTERM cancel the
 * export through the library's abort flag, so the file being written is
 * removed before the process ends by the signal. */
#define _POSIX_C_SOURCE 200809L
#include "cli_util.h"
#include "commands.h"

#include <paintbake/export.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static void print_help(FILE *out)
{
    fprintf(out, "usage: paintbake export ptex BAKE -o DIR [options]\n"
                 "\n"
                 "Writes DIR/<subdiv>/<variable>.ptx for every subdiv and variable of a\n"
                 "centers-mode bake: one Ptex face per ptex quad (ptex order), 2^K x 2^K, every\n"
                 "reduction the bake's own coarser level, the bake's data type, the variable's\n"
                 "channels plus coverage as the alpha channel, the face adjacency of the\n"
                 "subdiv's control mesh, holes as constant faces of zero coverage, and the mesh\n"
                 "and the bake's identity as metadata (docs/ptex-export.md).  The topology comes\n"
                 "from the scene the bake was made from: the path its manifest records, or\n"
                 "--scene.  A vertices-mode bake is refused: Ptex texels are cell-centred.\n"
                 "\n"
                 "options:\n"
                 "  -o, --output DIR  the output directory (created if absent)\n"
                 "  --scene SCENE     the scene the bake was made from (default: the manifest's)\n"
                 "  --zip N           zlib level of the data blocks, 1..9 (default 6)\n"
                 "  --quiet           no progress line\n"
                 "  -h, --help        print this help and exit\n"
                 "\n"
                 "Exit status: 0 on success, 1 when the bake or scene cannot be read or a file\n"
                 "cannot be written, 2 on a usage error.\n");
}

typedef struct export_progress {
    int tty, quiet, line_open;
    double start, last;
} export_progress;

static void report(void *user, const pb_export_progress *p)
{
    export_progress *e = user;
    double now = cli_wall_seconds();
    if (e->quiet || now - e->last < (e->tty ? 0.2 : 5.0))
        return;
    e->last = now;
    char line[256];
    double rate = (double)p->faces_done_total / (now - e->start > 0 ? now - e->start : 1);
    snprintf(line, sizeof line,
             "paintbake export: file %zu/%zu (%s/%s.ptx): %zu/%zu faces, %.0f faces/s, "
             "about %.0f s left",
             p->file_index + 1, p->file_count, p->subdiv, p->variable, p->faces_done, p->face_count,
             rate, rate > 0 ? (double)(p->face_count_total - p->faces_done_total) / rate : 0.0);
    if (e->tty) {
        fprintf(stderr, "\r%-79.79s", line);
        e->line_open = 1;
    } else {
        fprintf(stderr, "%s\n", line);
    }
    fflush(stderr);
}

static volatile sig_atomic_t interrupted;

static void on_signal(int sig)
{
    interrupted = sig;
}

int cmd_export(int argc, char **argv)
{
    cli_args args;
    cli_args_init(&args, "export", argc, argv);
    const char *format = NULL, *bake = NULL, *out = NULL, *value;
    pb_export_ptex_options o;
    memset(&o, 0, sizeof o);
    int quiet = 0;
    uint32_t zip = 6;
    while (cli_args_next(&args)) {
        if (cli_args_help(&args, print_help))
            return args.failed ? CLI_EXIT_USAGE : CLI_EXIT_OK;
        if (cli_args_value(&args, "-o", &out) || cli_args_value(&args, "--output", &out) ||
            cli_args_value(&args, "--scene", &o.scene_path)) {
        } else if (cli_args_flag(&args, "--quiet")) {
            quiet = 1;
        } else if (cli_args_value(&args, "--zip", &value)) {
            if (!args.failed)
                cli_args_u32(&args, "--zip", value, 1, 9, &zip);
        } else if (cli_args_is_positional(&args)) {
            if (!format)
                format = args.arg;
            else
                cli_args_positional(&args, "bake", &bake);
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }
    if (!format)
        return cli_usage_error(&args, "missing the format (only 'ptex' is known)");
    if (strcmp(format, "ptex") != 0)
        return cli_usage_error(&args, "unknown format '%s' (only 'ptex' is known)", format);
    if (!bake)
        return cli_usage_error(&args, "missing the bake directory");
    if (!out)
        return cli_usage_error(&args, "missing -o DIR");

    export_progress progress = {isatty(STDERR_FILENO), quiet, 0, cli_wall_seconds(), 0};
    progress.last = progress.tty ? -1e9 : progress.start; /* plain lines: the first after 5 s */
    o.zip_level = (int)zip;
    o.progress = report;
    o.progress_user = &progress;
    o.abort_flag = &interrupted;
    struct sigaction sa, old_int, old_term;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
    pb_export_ptex_stats stats;
    pb_error err;
    pb_result r = pb_export_ptex(bake, out, &o, &stats, &err);
    sigaction(SIGINT, &old_int, NULL);
    sigaction(SIGTERM, &old_term, NULL);
    if (progress.line_open)
        fprintf(stderr, "\r%79s\r", "");
    if (r != PB_OK) {
        int code = cli_report_error(&err);
        if (interrupted) { /* cleaned up: now end as the signal asked */
            signal(interrupted, SIG_DFL);
            raise(interrupted);
        }
        return code;
    }
    printf("exported %zu faces (%zu constant) into %zu Ptex files, %llu bytes, %llu texels, "
           "%.2f s\n",
           stats.faces, stats.constant_faces, stats.files, (unsigned long long)stats.bytes,
           (unsigned long long)stats.texels, stats.seconds);
    return CLI_EXIT_OK;
}
