/* The subcommands of `paintbake`: one cmd_<name>.c each.  Each returns the
 * process exit code: 0 success, 1 bad input or failure, 2 bad usage; and
 * `paintbake status` 3 for a stale bake. */
#ifndef CLI_COMMANDS_H
#define CLI_COMMANDS_H

#include <paintbake/core.h>

#include <stddef.h>

enum { CLI_EXIT_OK = 0, CLI_EXIT_FAILURE = 1, CLI_EXIT_USAGE = 2, CLI_EXIT_STALE = 3 };

int cmd_dice(int argc, char **argv);
int cmd_demo(int argc, char **argv);
int cmd_eval(int argc, char **argv);
int cmd_views(int argc, char **argv);
int cmd_bake(int argc, char **argv);
int cmd_merge(int argc, char **argv);
int cmd_farm(int argc, char **argv);
int cmd_sample(int argc, char **argv);
int cmd_info(int argc, char **argv);
int cmd_render(int argc, char **argv);
int cmd_bench(int argc, char **argv);
int cmd_bench_bake(int argc, char **argv); /* `bench bake`, from cmd_bench */
/* The benchmarks' temporary bake directory (cmd_bench.c): made under /tmp
 * (dir[0] = '\0' and an error on failure), and removed with all it holds
 * (nothing when dir is ""; a warning on standard error if it cannot be). */
pb_result cli_bench_make_temp_dir(char *dir, size_t size, pb_error *err);
void cli_bench_remove_temp_dir(const char *dir);
int cmd_export(int argc, char **argv);
int cmd_recover(int argc, char **argv);
int cmd_status(int argc, char **argv);

#endif
