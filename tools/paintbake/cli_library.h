/* The library calls every `paintbake` subcommand makes the same way:
 * reporting a pb_error (stderr, exit 1), printing the library's warnings,
 * reading a scene, opening the live or the baked shader, and the processor
 * count that sets the default thread count. */
#ifndef CLI_LIBRARY_H
#define CLI_LIBRARY_H

#include <paintbake/core.h>
#include <stdint.h>

/* Seconds of the monotonic wall clock, for the timings commands print. */
double cli_wall_seconds(void);

/* "paintbake: file:line: message" on stderr; returns CLI_EXIT_FAILURE. */
int cli_report_error(const pb_error *err);

/* A pb_diagnostics sink that prints "paintbake: warning: file:line: message". */
void cli_print_warning(void *user, const char *file, long line, const char *message);

/* pb_scene_read with the scene's and the mesh's warnings printed by
 * cli_print_warning, as every command that reads a scene wants;
 * `flags` are PB_SCENE_READ_*. */
struct pb_scene;
pb_result cli_read_scene(const char *path, uint32_t flags, struct pb_scene **out_scene,
                         pb_error *err);

/* --paint-memory SIZE, the budget of every scene read (paint images, their
 * pyramids and depth maps; pb_scene_read_options.paint_memory): bytes with
 * an optional unit, k M G T (decimal) or KiB MiB GiB TiB, or 'none'.
 * Matches at the scanner's position: 1 if it matched (then check
 * args->failed), 0 otherwise; *given (may be NULL) points at the value as
 * typed, for a command that passes it on. */
struct cli_args;
int cli_args_paint_memory(struct cli_args *args, const char **given);

/* The help of --paint-memory, for the commands that read paint (two lines
 * after the option, indented like their other options). */
#define CLI_PAINT_MEMORY_HELP(indent)                                                              \
    "  --paint-memory SIZE\n" indent                                                               \
    "most memory the paint may take (images, pyramids, depth\n" indent                             \
    "maps): 8G, 512MiB, none; default half the physical memory\n"

/* The live backend (pb_shader_create_live) with its depth maps built on
 * `thread_count` threads (0 = 1), the other pb_live_options defaults. */
struct pb_shader;
pb_result cli_create_live_shader(const struct pb_scene *scene, unsigned thread_count,
                                 struct pb_shader **out_shader, pb_error *err);

/* The baked backend: pb_sampler_open on the bake in `path` with a tile cache
 * of `cache_mb` MiB (0 = the sampler's default), its tiles in the files' type when
 * `compact_tiles` (pb_sampler_options.compact_tiles), then
 * pb_sampler_create_shader.  On
 * failure what was made is left in *out_sampler / *out_shader (NULL
 * otherwise) for the caller to destroy, as on success. */
struct pb_sampler;
pb_result cli_open_baked_shader(const char *path, uint32_t cache_mb, int compact_tiles,
                                struct pb_sampler **out_sampler, struct pb_shader **out_shader,
                                pb_error *err);

/* Number of online processors (at least 1). */
unsigned cli_cpu_count(void);

#endif
