/* The library calls every subcommand makes alike (see cli_library.h): one
 * place that sets the options of the scene reader and the shaders, and one
 * wording for the errors and warnings the library reports. */
#define _DEFAULT_SOURCE /* sysconf(_SC_NPROCESSORS_ONLN) */
#include "cli_library.h"

#include "cli_args.h"
#include "commands.h"

#include <paintbake/paint.h>
#include <paintbake/sampler.h>
#include <paintbake/scene.h>
#include <stdint.h>
#include <stdio.h>
#include <time.h>
#include <string.h>
#include <unistd.h>

int cli_report_error(const pb_error *err)
{
    char buffer[PB_ERROR_FILE_SIZE + PB_ERROR_WHERE_SIZE + PB_ERROR_MESSAGE_SIZE + 32];
    fflush(stdout);
    fprintf(stderr, "paintbake: %s\n", pb_error_format(err, buffer, sizeof buffer));
    return CLI_EXIT_FAILURE;
}

void cli_print_warning(void *user, const char *file, long line, const char *message)
{
    (void)user;
    if (file && file[0] && line > 0)
        fprintf(stderr, "paintbake: warning: %s:%ld: %s\n", file, line, message);
    else if (file && file[0])
        fprintf(stderr, "paintbake: warning: %s: %s\n", file, message);
    else
        fprintf(stderr, "paintbake: warning: %s\n", message);
}

/* The process's --paint-memory (0: the library's default). */
static size_t paint_memory_budget;

int cli_args_paint_memory(cli_args *args, const char **given)
{
    const char *value = NULL;
    if (!cli_args_value(args, "--paint-memory", &value))
        return 0;
    if (value == NULL)
        return 1;
    if (given)
        *given = value;
    if (strcmp(value, "none") == 0) {
        paint_memory_budget = SIZE_MAX;
        return 1;
    }
    static const struct {
        const char *name;
        double bytes;
    } units[] = {{"", 1},
                 {"B", 1},
                 {"k", 1e3},
                 {"K", 1e3},
                 {"kB", 1e3},
                 {"KB", 1e3},
                 {"M", 1e6},
                 {"MB", 1e6},
                 {"G", 1e9},
                 {"GB", 1e9},
                 {"T", 1e12},
                 {"TB", 1e12},
                 {"KiB", 1024.0},
                 {"MiB", 1048576.0},
                 {"GiB", 1073741824.0},
                 {"TiB", 1099511627776.0}};
    size_t digits = strspn(value, "0123456789");
    char number[32];
    if (digits > 0 && digits < sizeof number) {
        memcpy(number, value, digits);
        number[digits] = '\0';
        uint64_t n = 0;
        for (size_t i = 0; i < sizeof units / sizeof units[0]; i++)
            if (strcmp(value + digits, units[i].name) == 0 &&
                cli_parse_u64(number, 1, UINT64_MAX, &n) == CLI_NUMBER_OK) {
                double bytes = (double)n * units[i].bytes;
                if (bytes < (double)SIZE_MAX) {
                    paint_memory_budget = (size_t)bytes;
                    return 1;
                }
            }
    }
    cli_usage_error(args,
                    "--paint-memory: '%s' is not a size (bytes, or with k, M, G, T, KiB, "
                    "MiB, GiB, TiB; or none)",
                    value);
    return 1;
}

pb_result cli_read_scene(const char *path, uint32_t flags, pb_scene **out_scene, pb_error *err)
{
    pb_scene_read_options options;
    memset(&options, 0, sizeof options);
    options.flags = flags;
    options.paint_memory = paint_memory_budget;
    options.diagnostics.warning = cli_print_warning;
    options.mesh.diagnostics.warning = cli_print_warning;
    return pb_scene_read(path, &options, out_scene, err);
}

pb_result cli_create_live_shader(const pb_scene *scene, unsigned thread_count,
                                 pb_shader **out_shader, pb_error *err)
{
    pb_live_options options;
    memset(&options, 0, sizeof options);
    options.thread_count = thread_count;
    return pb_shader_create_live(scene, &options, out_shader, err);
}

pb_result cli_open_baked_shader(const char *path, uint32_t cache_mb, int compact_tiles,
                                pb_sampler **out_sampler, pb_shader **out_shader, pb_error *err)
{
    pb_sampler_options options;
    memset(&options, 0, sizeof options);
    options.cache_bytes = (size_t)cache_mb << 20;
    options.compact_tiles = compact_tiles;
    *out_sampler = NULL;
    *out_shader = NULL;
    pb_result r = pb_sampler_open(path, &options, out_sampler, err);
    if (r == PB_OK)
        r = pb_sampler_create_shader(*out_sampler, out_shader, err);
    return r;
}

double cli_wall_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

unsigned cli_cpu_count(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    if (n < 1)
        return 1;
    return n > 1024 ? 1024u : (unsigned)n;
}
