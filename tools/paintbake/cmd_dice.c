/* `paintbake dice`: print the limit surface of a control mesh, diced.
 *
 * The command parses everything, then reads the mesh and builds the surface,
 * and only then opens the output: a bad option or a bad mesh writes nothing
 * (the -o file is not created; stdout stays empty).  Tags in the mesh set the
 * subdivision options; --boundary, --crease-method and --triangles override
 * them on a shallow copy of the mesh description (the pb_mesh stays as read),
 * before pb_subdiv_create, so the header reports "command-line" for them. */
#define _POSIX_C_SOURCE 200809L
#include "cli_util.h"
#include "commands.h"
#include "dice_output.h"

#include <paintbake/paintbake.h>
#include <errno.h>
#include <stdio.h>
#include <string.h>

/* Largest --level: 2^12 = 4096 = PB_MAX_DICE_RATE. */
#define CLI_MAX_DICE_LEVEL 12u

static const char *const boundary_names[] = {"none", "edge-and-corner", "edge-only", NULL};
static const char *const crease_names[] = {"normal", "chaikin", NULL};
static const char *const triangle_names[] = {"catmark", "smooth", NULL};

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake dice MESH.obj (--level K | --rate N) [--vertices] [options]\n"
            "       paintbake dice MESH.obj --map [options]\n"
            "\n"
            "Splits the Catmull-Clark limit surface of MESH.obj into quads (ptex faces:\n"
            "one per quad face, n per n-gon) and dices every quad into an N x N grid of\n"
            "micropolygons.  For every quad in ptex order, row by row (v outer, u inner),\n"
            "prints one line\n"
            "  ptexface u v Px Py Pz dPdu_x dPdu_y dPdu_z dPdv_x dPdv_y dPdv_z\n"
            "(numbers as %%.9g; derivatives with respect to the quad's own u, v in [0,1]).\n"
            "The first line is a '#' header naming the subdivision settings in effect and\n"
            "where each came from (default, tag or command-line).  A quad without surface\n"
            "(a hole face; under --boundary none, a face touching the boundary) prints\n"
            "'# hole ptexface P controlface F subquad k' and no points.\n"
            "\n"
            "options:\n"
            "  --level K          grid rate 2^K, K in 0..%u\n"
            "  --rate N           grid rate N, N in 1..%u (need not be a power of two)\n"
            "  --vertices         print the (N+1)^2 grid vertices (i/N, j/N) instead of\n"
            "                     the N^2 micropolygon centres ((i+0.5)/N, (j+0.5)/N)\n"
            "  --map              print 'ptexface face quad' for every ptex face (holes\n"
            "                     included) instead of points; takes no --level/--rate\n"
            "  --boundary none|edge-and-corner|edge-only\n"
            "                     boundary interpolation (overrides the interpolateboundary\n"
            "                     tag; default edge-and-corner)\n"
            "  --crease-method normal|chaikin\n"
            "                     semi-sharp crease rule (overrides the creasemethod tag;\n"
            "                     default normal)\n"
            "  --triangles catmark|smooth\n"
            "                     triangle rule (overrides the smoothtriangles tag; default\n"
            "                     catmark)\n"
            "  --threads N        dice and format on N threads (default: all %u cores); the\n"
            "                     output is identical for every N\n"
            "  -o, --output FILE  write to FILE instead of standard output\n"
            "  -h, --help         print this help and exit\n"
            "\n"
            "Options take their value as '--opt value' or '--opt=value'.  Exit status: 0 on\n"
            "success, 1 when the mesh cannot be read or evaluated, 2 on a usage error.\n"
            "Conventions (ptex numbering, (u,v) orientation): docs/subdiv-conventions.md.\n",
            CLI_MAX_DICE_LEVEL, (unsigned)PB_MAX_DICE_RATE, cli_cpu_count());
}

typedef struct dice_options {
    const char *mesh_path;
    cli_grid_args grid;
    int map;
    int boundary, crease_method, triangles; /* -1: as the mesh says */
} dice_options;

static int parse_options(int argc, char **argv, dice_options *o)
{
    memset(o, 0, sizeof *o);
    o->boundary = o->crease_method = o->triangles = -1;
    cli_grid_args_init(&o->grid);

    cli_args args;
    cli_args_init(&args, "dice", argc, argv);
    while (cli_args_next(&args)) {
        const char *value = NULL;
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : -1;
        } else if (cli_args_grid(&args, &o->grid, CLI_MAX_DICE_LEVEL)) {
            /* --level --rate --vertices --threads -o: cli_args.c */
        } else if (cli_args_flag(&args, "--map")) {
            o->map = 1;
        } else if (cli_args_value(&args, "--boundary", &value)) {
            o->boundary = cli_args_choice(&args, "--boundary", value, boundary_names);
        } else if (cli_args_value(&args, "--crease-method", &value)) {
            o->crease_method = cli_args_choice(&args, "--crease-method", value, crease_names);
        } else if (cli_args_value(&args, "--triangles", &value)) {
            o->triangles = cli_args_choice(&args, "--triangles", value, triangle_names);
        } else if (cli_args_positional(&args, "mesh", &o->mesh_path)) {
            /* taken, or a second one refused */
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }

    if (o->mesh_path == NULL)
        return cli_usage_error(&args, "no mesh given (usage: paintbake dice MESH.obj --level K)");
    if (o->map) {
        if (o->grid.have_level || o->grid.have_rate || o->grid.vertices)
            return cli_usage_error(&args, "--map takes no --level, --rate or --vertices");
        return CLI_EXIT_OK;
    }
    return cli_grid_args_finish(&args, &o->grid);
}

int cmd_dice(int argc, char **argv)
{
    dice_options o;
    int status = parse_options(argc, argv, &o);
    if (status != CLI_EXIT_OK)
        return status < 0 ? CLI_EXIT_OK : status;

    pb_error err;
    pb_error_clear(&err);
    pb_mesh_read_options read_options;
    memset(&read_options, 0, sizeof read_options);
    read_options.diagnostics.warning = cli_print_warning;

    pb_mesh *mesh = NULL;
    if (pb_mesh_read_obj(o.mesh_path, &read_options, &mesh, &err) != PB_OK)
        return cli_report_error(&err);

    /* Each setting shown in the header with where it came from: an option
     * of this command over a tag of the file over the default. */
    cli_setting_sources sources = {
        mesh->settings_stated & PB_MESH_STATED_BOUNDARY ? CLI_SETTING_TAG : CLI_SETTING_DEFAULT,
        mesh->settings_stated & PB_MESH_STATED_CREASE_METHOD ? CLI_SETTING_TAG
                                                             : CLI_SETTING_DEFAULT,
        mesh->settings_stated & PB_MESH_STATED_TRIANGLES ? CLI_SETTING_TAG : CLI_SETTING_DEFAULT};
    pb_mesh overridden = *mesh; /* shallow: the arrays stay the mesh's */
    if (o.boundary >= 0) {
        overridden.settings.boundary = (pb_boundary_interp)o.boundary;
        sources.boundary = CLI_SETTING_COMMAND_LINE;
    }
    if (o.crease_method >= 0) {
        overridden.settings.crease_method = (pb_crease_method)o.crease_method;
        sources.crease_method = CLI_SETTING_COMMAND_LINE;
    }
    if (o.triangles >= 0) {
        overridden.settings.triangles = (pb_triangle_rule)o.triangles;
        sources.triangles = CLI_SETTING_COMMAND_LINE;
    }
    pb_subdiv *subdiv = NULL;
    pb_result r = pb_subdiv_create(&overridden, &subdiv, &err);
    pb_mesh_destroy(mesh);
    if (r != PB_OK) {
        if (err.file[0] == '\0')
            snprintf(err.file, sizeof err.file, "%s", o.mesh_path);
        return cli_report_error(&err);
    }

    FILE *out = stdout;
    pb_output_file *file = NULL;
    if (o.grid.output_path && pb_output_file_open(o.grid.output_path, &file, &out, &err) != PB_OK) {
        pb_subdiv_destroy(subdiv);
        return cli_report_error(&err);
    }
    static char out_buffer[1 << 20];
    setvbuf(out, out_buffer, _IOFBF, sizeof out_buffer);

    if (o.map)
        r = cli_dice_write_map(out, subdiv, &sources, &err);
    else
        r = cli_dice_write(out, subdiv, &sources, o.grid.rate,
                           o.grid.vertices ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS, o.grid.threads,
                           NULL, &err);
    /* a failed dice leaves no partial file, and an existing one as it was */
    if (file)
        r = pb_output_file_close(file, r, &err);
    else if (fflush(out) != 0 && r == PB_OK)
        r = pb_error_set(&err, PB_ERR_IO, "<stdout>", 0, "cannot write: %s", strerror(errno));
    pb_subdiv_destroy(subdiv);
    if (r != PB_OK) {
        if (err.file[0] == '\0')
            snprintf(err.file, sizeof err.file, "%s", o.mesh_path);
        return cli_report_error(&err);
    }
    return CLI_EXIT_OK;
}
