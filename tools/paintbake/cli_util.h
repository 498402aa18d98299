/* Helpers every `paintbake` subcommand shares: an argument scanner that
 * accepts "--opt value" and "--opt=value", strict number parsing with range
 * checks, usage errors (stderr, exit 2), library errors (stderr, exit 1), and
 * a writer that formats work units on several threads but writes them in
 * order.  Only the tools print or exit; these helpers never exit either, they
 * return the exit code for the command to return. */
#ifndef PB_TOOLS_CLI_UTIL_H
#define PB_TOOLS_CLI_UTIL_H

#include <paintbake/core.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#if defined(__GNUC__)
#define PB_CLI_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define PB_CLI_PRINTF(f, a)
#endif

/* ---- argument scanning ------------------------------------------------ */

/* Walks argv[1..argc) of one subcommand.  Typical loop:
 *
 *     pb_args args;
 *     pb_args_init(&args, "dice", argc, argv);
 *     while (pb_args_next(&args)) {
 *         const char *value;
 *         if (pb_args_flag(&args, "--vertices")) ...
 *         else if (pb_args_value(&args, "--rate", &value)) ...
 *         else if (pb_args_is_positional(&args)) ... args.arg ...
 *         else return pb_args_unknown(&args);
 *         if (args.failed) return PB_EXIT_USAGE;
 *     }
 *
 * After "--" every argument is positional.  A lone "-" is positional. */
typedef struct pb_args {
    const char *command; /* "dice": messages read "paintbake dice: ..." */
    int argc;
    char **argv;
    int index;       /* of the current argument */
    const char *arg; /* the current argument */
    int positional_only;
    int matched; /* the current argument was consumed by a flag/value match */
    int failed;  /* a usage error was printed (exit 2) */
} pb_args;

void pb_args_init(pb_args *args, const char *command, int argc, char **argv);

/* Advances to the next argument; 0 when there are none left. */
int pb_args_next(pb_args *args);

/* The current argument is not an option (or comes after "--"). */
int pb_args_is_positional(const pb_args *args);

/* Matches --help or -h and prints the command's help (print_help(stdout));
 * "--help=x" is a usage error instead (printed, args->failed set).  Returns
 * 1 if it matched, then the command returns (failed: PB_EXIT_USAGE). */
int pb_args_help(pb_args *args, void (*print_help)(FILE *out));

/* Takes the current argument, if it is positional, as the command's one
 * WHAT ("scene"): into *slot, or, when *slot is already set, a usage error
 * "one scene only (got 'a' and 'b')" (printed, args->failed set).  Returns
 * 1 if the argument was positional (then check failed), 0 otherwise. */
int pb_args_positional(pb_args *args, const char *what, const char **slot);

/* Matches a flag without a value ("--vertices").  "--vertices=x" is a usage
 * error (printed, args->failed set, returns 1 so the caller checks failed). */
int pb_args_flag(pb_args *args, const char *name);

/* Matches "--name value" or "--name=value" and sets *value.  A missing value
 * is a usage error (printed, args->failed set, returns 1). */
int pb_args_value(pb_args *args, const char *name, const char **value);

/* Prints "unknown option" (or "unexpected argument") for the current
 * argument and returns PB_EXIT_USAGE. */
int pb_args_unknown(pb_args *args);

/* ---- numbers ---------------------------------------------------------- */

typedef enum pb_number_status {
    PB_NUMBER_OK = 0,
    PB_NUMBER_SYNTAX, /* not a number at all, or trailing characters */
    PB_NUMBER_RANGE   /* a number, but outside [min, max] (or not finite) */
} pb_number_status;

/* Strict decimal integer: optional '+', digits, nothing else (no spaces, no
 * hex, no exponent), within [min, max]. */
pb_number_status pb_parse_u64(const char *text, uint64_t min, uint64_t max, uint64_t *out);

/* Strict signed decimal integer within [min, max]. */
pb_number_status pb_parse_i64(const char *text, int64_t min, int64_t max, int64_t *out);

/* Strict finite floating-point number (strtod syntax, whole string) within
 * [min, max]. */
pb_number_status pb_parse_double(const char *text, double min, double max, double *out);

/* A shard "I/N" (--shard): 0 <= I < N <= PB_MAX_SHARDS, strict decimals.
 * 0 on success, -1 otherwise. */
#define PB_MAX_SHARDS 100000u
int pb_parse_shard(const char *text, uint32_t *index, uint32_t *count);

/* The option forms: parse `text` given to option `name`; on failure print a
 * usage error ("--rate: '0' is out of range 1..4096") and set args->failed.
 * Return 1 on success, 0 on failure. */
int pb_args_u32(pb_args *args, const char *name, const char *text, uint32_t min, uint32_t max,
                uint32_t *out);
int pb_args_double(pb_args *args, const char *name, const char *text, double min, double max,
                   double *out);

/* Matches "--threads N" (1..1024, the same for every command) and sets
 * *threads; 1 if it matched (then check args->failed), 0 otherwise. */
int pb_args_threads(pb_args *args, unsigned *threads);

/* Matches `text` against a NULL-terminated list of names; returns the index
 * or, after printing "--name: 'x' is not one of a|b|c", -1 with args->failed. */
int pb_args_choice(pb_args *args, const char *name, const char *text, const char *const *choices);

/* ---- the grid options ------------------------------------------------- */

/* The options of every command that writes grids (dice, eval, sample, ...):
 * --level K | --rate N, --vertices, --threads N, -o/--output FILE, parsed
 * and checked in one place so their spelling, ranges and messages agree. */
typedef struct pb_grid_args {
    int have_level, have_rate, vertices;
    int no_output;           /* set after init: -o/--output is not one of the command's options */
    uint32_t level, rate;    /* rate = 2^level after pb_grid_args_finish */
    unsigned threads;        /* default: pb_cpu_count() */
    const char *output_path; /* NULL: standard output */
} pb_grid_args;

void pb_grid_args_init(pb_grid_args *grid);

/* Matches one of the grid options at the current argument: 1 if it was one
 * (then check args->failed), 0 otherwise.  --level takes 0..max_level. */
int pb_args_grid(pb_args *args, pb_grid_args *grid, uint32_t max_level);

/* After the scan: exactly one of --level / --rate must have been given;
 * sets grid->rate.  Returns PB_EXIT_OK (0) or the usage exit status. */
int pb_grid_args_finish(pb_args *args, pb_grid_args *grid);

/* ---- messages ---------------------------------------------------------- */

/* "paintbake CMD: message" plus "Try 'paintbake CMD --help'." on stderr;
 * returns PB_EXIT_USAGE.  Sets args->failed when args is not NULL. */
int pb_usage_error(pb_args *args, const char *format, ...) PB_CLI_PRINTF(2, 3);

/* "paintbake: file:line: message" on stderr; returns PB_EXIT_FAILURE. */
int pb_report_error(const pb_error *err);

/* A pb_diagnostics sink that prints "paintbake: warning: file:line: message". */
void pb_print_warning(void *user, const char *file, long line, const char *message);

/* pb_scene_read with the scene's and the mesh's warnings printed by
 * pb_print_warning, as every command that reads a scene wants;
 * `flags` are PB_SCENE_READ_*. */
struct pb_scene;
pb_result pb_cli_read_scene(const char *path, uint32_t flags, struct pb_scene **out_scene,
                            pb_error *err);

/* The live backend (pb_shader_create_live) with its depth maps built on
 * `thread_count` threads (0 = 1), the other pb_live_options defaults. */
struct pb_shader;
pb_result pb_cli_create_live_shader(const struct pb_scene *scene, unsigned thread_count,
                                    struct pb_shader **out_shader, pb_error *err);

/* The baked backend: pb_sampler_open on the bake in `path` with a tile cache
 * of `cache_mb` MiB (0 = the sampler's default), its tiles in the files' type when
 * `compact_tiles` (pb_sampler_options.compact_tiles), then
 * pb_sampler_create_shader.  On
 * failure what was made is left in *out_sampler / *out_shader (NULL
 * otherwise) for the caller to destroy, as on success. */
struct pb_sampler;
pb_result pb_cli_open_baked_shader(const char *path, uint32_t cache_mb, int compact_tiles,
                                   struct pb_sampler **out_sampler, struct pb_shader **out_shader,
                                   pb_error *err);

/* Number of online processors (at least 1). */
unsigned pb_cpu_count(void);

/* ---- output ------------------------------------------------------------ */

/* A growable text buffer for formatting output fast (no stdio locking per
 * number).  On allocation failure `failed` is set and appends are dropped. */
typedef struct pb_text {
    char *data;
    size_t size;
    size_t capacity;
    int failed;
} pb_text;

void pb_text_free(pb_text *text);
/* Makes room for `extra` more bytes; returns the write position or NULL. */
char *pb_text_reserve(pb_text *text, size_t extra);
void pb_text_append(pb_text *text, const char *bytes, size_t count);
void pb_text_printf(pb_text *text, const char *format, ...) PB_CLI_PRINTF(2, 3);
/* Appends `value` as printf's "%u". */
void pb_text_u32(pb_text *text, uint32_t value);
/* Writes `value` as printf's "%.9g" would (byte for byte) into p, which has
 * room for 32 bytes; returns the length.  Faster than snprintf. */
int pb_format_g9(char *p, double value);
/* Appends `value` as printf's "%.9g". */
void pb_text_g9(pb_text *text, double value);

/* Formats work units 0..unit_count-1 on `thread_count` threads and writes
 * their text to `out` in unit order, so the output is identical for every
 * thread count.  `format` appends unit `unit`'s text to `text` (which it
 * may not free) using per-thread state `thread_state[thread]`; it returns
 * PB_OK or fills `err` (its own record, one per thread).  Stops at the first
 * failing unit (in unit order: everything before it is written) and copies
 * its error into `err`.  A write failure is PB_ERR_IO. */
typedef pb_result (*pb_unit_format_fn)(void *user, void *thread_state, size_t unit, pb_text *text,
                                       pb_error *err);

pb_result pb_write_units_ordered(FILE *out, size_t unit_count, unsigned thread_count,
                                 pb_unit_format_fn format, void *user, void **thread_state,
                                 pb_error *err);

#endif
