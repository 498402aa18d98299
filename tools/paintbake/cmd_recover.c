/* `paintbake recover OUT`: finishes or undoes what a killed bake left
 * beside OUT (pb_bake_recover), as the next bake into OUT would, and says
 * what it did.  For file systems without RENAME_EXCHANGE, where a bake
 * killed between its two renames leaves OUT missing until then. */
#define _POSIX_C_SOURCE 200809L
#include "cli_util.h"
#include "commands.h"

#include "cli_text.h"

#include <paintbake/bake.h>
#include <paintbake/paintbake.h>
#include <stdio.h>

static void print_help(FILE *out)
{
    fprintf(out, "usage: paintbake recover OUT\n"
                 "\n"
                 "Restores the output directory OUT of a bake that was killed while it\n"
                 "committed (possible only on file systems without RENAME_EXCHANGE, such as\n"
                 "NFS: docs/bake-format.md, section 6): if OUT is missing, the complete new\n"
                 "bake, or else the previous one, is moved back into it.  Then removes the\n"
                 "temporary directories of killed bakes beside OUT, and the lock of a bake that\n"
                 "provably died.  Nothing else is touched; every bake into OUT does the same\n"
                 "first.  Prints one line saying what was done.\n"
                 "\n"
                 "options:\n"
                 "  -h, --help  print this help and exit\n"
                 "\n"
                 "Exit status: 0 on success (also when there was nothing to do), 1 when OUT is\n"
                 "locked by a live bake or cannot be restored, 2 on a usage error.\n");
}

int cmd_recover(int argc, char **argv)
{
    const char *out = NULL;
    cli_args args;
    cli_args_init(&args, "recover", argc, argv);
    while (cli_args_next(&args)) {
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : CLI_EXIT_OK;
        } else if (cli_args_positional(&args, "output directory", &out)) {
            /* taken, or a second one refused */
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }
    if (!out)
        return cli_usage_error(&args, "no output directory given (usage: paintbake recover OUT)");
    pb_error err;
    pb_bake_recovery rec;
    if (pb_bake_recover(out, &rec, &err) != PB_OK)
        return cli_report_error(&err);
    const char *what = rec.restored == PB_BAKE_RESTORED_NEW
                           ? "restored the interrupted bake, complete,"
                       : rec.restored == PB_BAKE_RESTORED_PREVIOUS
                           ? "restored the previous bake (the interrupted one was incomplete)"
                           : "nothing to restore";
    printf("%s: %s; removed %zu leftover %s%s\n", out, what, rec.removed_dirs,
           cli_plural(rec.removed_dirs, "directory", "directories"),
           rec.broke_lock ? " and the lock of a dead bake" : "");
    return CLI_EXIT_OK;
}
