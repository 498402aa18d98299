/* `paintbake eval`: live projection paint of one variable on every
 * micropolygon of one subdiv, printed in `paintbake dice` order.
 *
 * The scene is read and the live shader built (depth maps, on --threads
 * threads) before anything is printed, so a bad scene or name writes
 * nothing.  The listing itself is paint_output.c's, shared with
 * `paintbake sample`, so the two outputs can be diffed.
 */
#define _POSIX_C_SOURCE 200809L
#include "cli_util.h"
#include "commands.h"
#include "paint_output.h"
#include "view_check.h"

#include <paintbake/paint.h>
#include <paintbake/paintbake.h>
#include <paintbake/scene.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EVAL_MAX_LEVEL 12u

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake eval SCENE.json --subdiv NAME --var VAR (--level K | --rate N)\n"
            "                      [--vertices] [--threads N] [-o FILE] [--strict]\n"
            "\n"
            "Evaluates the live projection paint of variable VAR (docs/live-paint.md) on\n"
            "every micropolygon of subdiv NAME of the scene, diced at rate N (or 2^K), and\n"
            "prints, for every quad in ptex order and row by row (v outer, u inner), one line\n"
            "  ptexface u v c_0 ... c_{n-1} coverage\n"
            "(%%.9g): the variable's n channels (its default where nothing paints) and the\n"
            "coverage 1 - prod(1 - w) over all pose-view pairs.  The order is that of\n"
            "'paintbake dice'; a quad without surface prints\n"
            "'# hole ptexface P controlface F subquad k'.  The first line is a header:\n"
            "  # paintbake paint: subdiv=NAME var=VAR channels=n rate=N mode=centers|vertices\n"
            "\n"
            "options:\n"
            "  --subdiv NAME      the subdiv to evaluate (required)\n"
            "  --var VAR          the paint variable (required)\n"
            "  --level K          grid rate 2^K, K in 0..%u\n"
            "  --rate N           grid rate N, N in 1..%u\n"
            "  --vertices         evaluate the (N+1)^2 grid vertices instead of the N^2\n"
            "                     micropolygon centres\n"
            "  --threads N        threads for depth maps and shading (default: all %u cores);\n"
            "                     the output is identical for every N\n"
            "  -o, --output FILE  write to FILE instead of standard output\n"
            "  --strict           a view that sees no quad of any subdiv is an error (exit 1,\n"
            "                     nothing written), not a warning\n"
            "%s"
            "  -h, --help         print this help and exit\n"
            "\n"
            "Exit status: 0 on success, 1 when the scene cannot be read or names an unknown\n"
            "subdiv or variable (or with --strict has a blind view), 2 on a usage error.\n",
            EVAL_MAX_LEVEL, (unsigned)PB_MAX_DICE_RATE, cli_cpu_count(),
            CLI_PAINT_MEMORY_HELP("                     "));
}

typedef struct eval_options {
    const char *scene_path, *subdiv_name, *var_name;
    cli_grid_args grid;
    int strict;
} eval_options;

static int parse_options(int argc, char **argv, eval_options *o)
{
    memset(o, 0, sizeof *o);
    cli_grid_args_init(&o->grid);
    cli_args args;
    cli_args_init(&args, "eval", argc, argv);
    while (cli_args_next(&args)) {
        const char *value = NULL;
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : -1;
        } else if (cli_args_value(&args, "--subdiv", &value)) {
            o->subdiv_name = value;
        } else if (cli_args_value(&args, "--var", &value)) {
            o->var_name = value;
        } else if (cli_args_flag(&args, "--strict")) {
            o->strict = 1;
        } else if (cli_args_grid(&args, &o->grid, EVAL_MAX_LEVEL)) {
            /* --level --rate --vertices --threads -o: cli_args.c */
        } else if (cli_args_paint_memory(&args, NULL)) {
            /* the budget of the scene read: cli_library.c */
        } else if (cli_args_positional(&args, "scene", &o->scene_path)) {
            /* taken, or a second one refused */
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }
    if (!o->scene_path)
        return cli_usage_error(&args, "no scene given (usage: paintbake eval SCENE.json --subdiv "
                                      "NAME --var VAR --level K)");
    if (!o->subdiv_name)
        return cli_usage_error(&args, "--subdiv NAME is required");
    if (!o->var_name)
        return cli_usage_error(&args, "--var VAR is required");
    return cli_grid_args_finish(&args, &o->grid);
}

/* Holes come from the subdiv's base surface. */
static pb_result surface_hole(void *user, uint32_t ptex, int *out_hole, uint32_t *out_face,
                              uint32_t *out_quad, pb_error *err)
{
    const pb_subdiv *surface = user;
    *out_hole = !pb_subdiv_ptex_has_surface(surface, ptex);
    if (!*out_hole)
        return PB_OK;
    return pb_subdiv_ptex_quad(surface, ptex, out_face, out_quad, err);
}

int cmd_eval(int argc, char **argv)
{
    eval_options o;
    int status = parse_options(argc, argv, &o);
    if (status != CLI_EXIT_OK)
        return status < 0 ? CLI_EXIT_OK : status;

    pb_error err;
    pb_error_clear(&err);
    pb_scene *scene = NULL;
    if (cli_read_scene(o.scene_path, 0, &scene, &err) != PB_OK)
        return cli_report_error(&err);

    int exit_code = CLI_EXIT_OK;
    pb_shader *shader = NULL;
    cli_paint_listing listing;
    memset(&listing, 0, sizeof listing);
    pb_result r = pb_scene_find_subdiv(scene, o.subdiv_name, &listing.subdiv, &err);
    if (r == PB_OK && scene->subdivs[listing.subdiv].occluder_only)
        r = pb_error_set(&err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                         "subdiv '%s' is occluder_only: it hides the other subdivs but receives "
                         "no paint, so there is nothing to evaluate on it",
                         o.subdiv_name);
    if (r == PB_OK)
        r = pb_scene_find_variable(scene, o.var_name, &listing.variable, &err);
    if (r != PB_OK) {
        if (err.file[0] == '\0')
            snprintf(err.file, sizeof err.file, "%s", o.scene_path);
        exit_code = cli_report_error(&err);
        goto done;
    }
    if (cli_warn_blind_views(o.scene_path, scene, o.strict) && o.strict) {
        exit_code = CLI_EXIT_FAILURE; /* nothing written */
        goto done;
    }
    if (cli_create_live_shader(scene, o.grid.threads, &shader, &err) != PB_OK) {
        exit_code = cli_report_error(&err);
        goto done;
    }
    listing.shader = shader;
    listing.rate = o.grid.rate;
    listing.mode = o.grid.vertices ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
    listing.thread_count = o.grid.threads;
    listing.hole = surface_hole;
    listing.hole_user = scene->subdivs[listing.subdiv].subdiv;
    listing.output_path = o.grid.output_path;
    if (cli_paint_listing_write(&listing, &err) != PB_OK) {
        if (err.file[0] == '\0')
            snprintf(err.file, sizeof err.file, "%s", o.scene_path);
        exit_code = cli_report_error(&err);
    }

done:
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
    return exit_code;
}
