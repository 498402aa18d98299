/* `paintbake bake --watch`: after the bake, re-bake incrementally whenever a
 * file the scene names is saved (inotify), until SIGINT or SIGTERM. */
#ifndef CLI_WATCH_H
#define CLI_WATCH_H

#include <paintbake/bake.h>

/* Prints the one summary line of a bake (without its newline's flush), as
 * `paintbake bake` does; startup_seconds: the time reading the scene. */
typedef void (*cli_watch_summary_fn)(const pb_bake_options *options, const pb_bake_stats *stats,
                                     double startup_seconds);

/* How long a file must be quiet before a re-bake starts, so that one save
 * (often a write, then a rename, then a chmod) gives one re-bake. */
#define CLI_WATCH_DEBOUNCE_SECONDS 0.2

/* Watches the scene file at `scene_path` and every mesh and paint image it
 * names, by their directories (painters' tools save by writing a temporary
 * file and renaming it over the old one), and on each save re-reads the
 * scene, updates the watched names and bakes it into `out_dir` with
 * options->flags | PB_BAKE_INCREMENTAL, printing "[HH:MM:SS] " and the
 * summary line on standard output.  A scene that cannot be read or a bake
 * that fails prints its error and keeps watching: `out_dir` keeps its last
 * complete bake.  SIGINT or SIGTERM while it waits: returns CLI_EXIT_OK;
 * during a re-bake: the re-bake is cancelled (its temporary files
 * removed) and the process ends by that signal, as `paintbake bake` does. */
int cli_bake_watch(const char *scene_path, pb_bake_options *options, const char *out_dir, int quiet,
                   cli_watch_summary_fn summary);

#endif
