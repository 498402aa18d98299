/* The subcommands of `paintbake`: one cmd_<name>.c each.  Each returns the
 * process exit code: 0 success, 1 bad input or failure, 2 bad usage. */
#ifndef PB_TOOLS_COMMANDS_H
#define PB_TOOLS_COMMANDS_H

enum { PB_EXIT_OK = 0, PB_EXIT_FAILURE = 1, PB_EXIT_USAGE = 2 };

int pb_cmd_dice(int argc, char **argv);
int pb_cmd_demo(int argc, char **argv);
int pb_cmd_eval(int argc, char **argv);
int pb_cmd_views(int argc, char **argv);
int pb_cmd_bake(int argc, char **argv);
int pb_cmd_merge(int argc, char **argv);
int pb_cmd_farm(int argc, char **argv);
int pb_cmd_sample(int argc, char **argv);
int pb_cmd_info(int argc, char **argv);
int pb_cmd_render(int argc, char **argv);
int pb_cmd_bench(int argc, char **argv);

#endif
