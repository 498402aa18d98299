/* paintbake: the command-line front end.  main() only dispatches; each
 * subcommand lives in its own cmd_<name>.c and does its own parsing. */
#include "commands.h"

#include <paintbake/paintbake.h>
#include <stdio.h>
#include <string.h>

typedef struct command {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *summary;
} command;

static const command commands[] = {
    {"dice", cmd_dice, "dice every quad of a mesh's limit surface into a grid"},
    {"demo", cmd_demo, "paint, bake and render a built-in character (what 'make demo' runs)"},
    {"eval", cmd_eval, "evaluate live projection paint on every micropolygon of a subdiv"},
    {"views", cmd_views, "render every view of a scene grey-shaded, to paint over"},
    {"bake", cmd_bake, "bake a scene's projection paint into per-quad mipmapped texture files"},
    {"status", cmd_status, "whether a bake matches its scene, and what a re-bake would redo"},
    {"merge", cmd_merge, "join the shards of a farm bake into the one-machine bake, exactly"},
    {"farm", cmd_farm, "bake a scene on a Slurm cluster: shard tasks, then a merge job"},
    {"sample", cmd_sample, "print baked paint of a subdiv in 'paintbake eval' format"},
    {"info", cmd_info, "describe a bake or one of its texture files"},
    {"render", cmd_render, "render a preview of live or baked paint (PNG or EXR)"},
    {"export", cmd_export, "write a bake as Ptex files (.ptx), one per subdiv and variable"},
    {"recover", cmd_recover,
     "restore an output directory a killed bake left missing, and clean up"},
    {"bench", cmd_bench, "time live against baked shading of a scene, side by side"},
};

static void print_help(FILE *out)
{
    fprintf(out, "usage: paintbake <command> [options]\n"
                 "       paintbake --help | --version\n"
                 "\n"
                 "Bakes 3D projection paint on Catmull-Clark subdivision surfaces into per-quad\n"
                 "mipmapped texture files.\n"
                 "\n"
                 "commands:\n");
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(out, "  %-8s %s\n", commands[i].name, commands[i].summary);
    fprintf(out, "\n"
                 "options:\n"
                 "  -h, --help  print this help and exit\n"
                 "  --version   print the library version and exit\n"
                 "\n"
                 "'paintbake <command> --help' describes a command's options.  Exit status: 0 on\n"
                 "success, 1 on bad input or failure, 2 on a usage error.\n");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        print_help(stderr);
        return CLI_EXIT_USAGE;
    }
    if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0) {
        print_help(stdout);
        return CLI_EXIT_OK;
    }
    if (strcmp(argv[1], "--version") == 0) {
        printf("paintbake %s\n", pb_version_string());
        return CLI_EXIT_OK;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (strcmp(argv[1], commands[i].name) == 0)
            return commands[i].run(argc - 1, argv + 1);
    fprintf(stderr, "paintbake: unknown command '%s'\n", argv[1]);
    print_help(stderr);
    return CLI_EXIT_USAGE;
}
