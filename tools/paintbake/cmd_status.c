/* `paintbake status BAKE [SCENE]`: whether a bake matches its scene's
 * current inputs and, if not, what changed and how many quads an
 * incremental bake would shade again, without shading anything
 * (pb_bake_status_check).  The exit status tells scripts which: 0 up to
 * date, CLI_EXIT_STALE (3) stale, 1 on an error. */
#define _POSIX_C_SOURCE 200809L
#include "bake_stale.h"
#include "cli_util.h"
#include "commands.h"

#include <paintbake/bake.h>
#include <paintbake/paintbake.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake status BAKE [SCENE.json] [--threads N]\n"
            "\n"
            "Says whether the bake in directory BAKE matches the current inputs of its scene\n"
            "(default: the scene its manifest records, as the bake was given it, relative to\n"
            "the current directory), without shading anything.  The first line is 'up to\n"
            "date' or 'stale: ...' (what kinds of input changed); then one line per change:\n"
            "  view 'front' of pose 'rest': paint of variable Cs changed in 3 tiles\n"
            "  view 'front' of pose 'rest': camera, image size, pose or images changed\n"
            "  view 'side' of pose 'rest' added          (or removed)\n"
            "  variable 'spec' added                     (or removed)\n"
            "  mesh 'body.obj' changed\n"
            "and last 'an incremental bake would re-shade N of M quads': the quads whose\n"
            "paint footprint, geometry or settings changed, by the rule 'paintbake bake\n"
            "--incremental' applies with the options the bake recorded (docs/bake-format.md,\n"
            "section 6).  Paint is compared by 32x32-pixel tiles.\n"
            "\n"
            "options:\n"
            "  --threads N   threads of the resolution probe (default: all %u cores)\n"
            "  -h, --help    print this help and exit\n"
            "\n"
            "Exit status: 0 when the bake is up to date, 3 when it is stale, 1 when the bake\n"
            "or the scene cannot be read, 2 on a usage error.\n",
            cli_cpu_count());
}

typedef struct status_cli {
    const char *bake_path, *scene_path;
    unsigned threads;
} status_cli;

static int parse_options(int argc, char **argv, status_cli *o)
{
    memset(o, 0, sizeof *o);
    o->threads = cli_cpu_count();
    cli_args args;
    cli_args_init(&args, "status", argc, argv);
    while (cli_args_next(&args)) {
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : -1;
        } else if (cli_args_threads(&args, &o->threads)) {
            /* set, or a usage error */
        } else if (cli_args_positional(&args, o->bake_path ? "scene" : "bake",
                                       o->bake_path ? &o->scene_path : &o->bake_path)) {
            /* taken, or a third one refused */
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }
    if (!o->bake_path)
        return cli_usage_error(&args, "no bake given (usage: paintbake status BAKE [SCENE.json])");
    return CLI_EXIT_OK;
}

static void print_status(const pb_bake_status *st, const pb_scene *scene)
{
    char line[1024];
    printf("%s\n", cli_bake_status_summary(st, line, sizeof line));
    for (size_t i = 0; i < st->change_count; i++)
        printf("%s\n", cli_bake_change_text(&st->changes[i], scene, line, sizeof line));
    printf("an incremental bake would re-shade %zu of %zu %s\n", st->quads_to_shade, st->quad_count,
           cli_plural(st->quad_count, "quad", "quads"));
}

int cmd_status(int argc, char **argv)
{
    status_cli o;
    int status = parse_options(argc, argv, &o);
    if (status != CLI_EXIT_OK)
        return status < 0 ? CLI_EXIT_OK : status;
    pb_error err;
    pb_error_clear(&err);
    char *dir = cli_bake_directory(o.bake_path);
    char *recorded = NULL;
    pb_scene *scene = NULL;
    pb_bake_status st;
    memset(&st, 0, sizeof st);
    pb_result r = dir ? PB_OK : pb_error_set(&err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    if (r == PB_OK && !o.scene_path) {
        r = pb_bake_recorded_scene(dir, &recorded, &err);
        if (r == PB_OK && !recorded)
            r = pb_error_set(&err, PB_ERR_NOT_FOUND, o.bake_path, 0,
                             "the manifest records no scene: give SCENE.json");
        o.scene_path = recorded;
    }
    if (r == PB_OK)
        r = cli_read_scene(o.scene_path, 0, &scene, &err);
    pb_bake_status_options so;
    memset(&so, 0, sizeof so);
    so.thread_count = o.threads;
    if (r == PB_OK)
        r = pb_bake_status_check(scene, dir, &so, &st, &err);
    if (r == PB_OK) {
        print_status(&st, scene);
        status = st.up_to_date ? CLI_EXIT_OK : CLI_EXIT_STALE;
        if (fflush(stdout) != 0) {
            fprintf(stderr, "paintbake status: cannot write the status\n");
            status = CLI_EXIT_FAILURE;
        }
    } else {
        status = cli_report_error(&err);
    }
    pb_bake_status_free(&st);
    pb_scene_destroy(scene);
    free(recorded);
    free(dir);
    return status;
}
