/* The argument scanner of the `paintbake` subcommands: a cursor over argv
 * that accepts "--opt value" and "--opt=value", strict number parsing with
 * range checks, the grid options every grid-writing command shares, and usage
 * errors (stderr, exit 2).  These helpers print but never exit: they return
 * the exit code for the command to return. */
#ifndef CLI_ARGS_H
#define CLI_ARGS_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#if defined(__GNUC__)
#define CLI_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define CLI_PRINTF(f, a)
#endif

/* ---- argument scanning ------------------------------------------------ */

/* Walks argv[1..argc) of one subcommand.  Typical loop:
 *
 *     cli_args args;
 *     cli_args_init(&args, "dice", argc, argv);
 *     while (cli_args_next(&args)) {
 *         const char *value;
 *         if (cli_args_flag(&args, "--vertices")) ...
 *         else if (cli_args_value(&args, "--rate", &value)) ...
 *         else if (cli_args_is_positional(&args)) ... args.arg ...
 *         else return cli_args_unknown(&args);
 *         if (args.failed) return CLI_EXIT_USAGE;
 *     }
 *
 * After "--" every argument is positional.  A lone "-" is positional. */
typedef struct cli_args {
    const char *command; /* "dice": messages read "paintbake dice: ..." */
    int argc;
    char **argv;
    int index;       /* of the current argument */
    const char *arg; /* the current argument */
    int positional_only;
    int matched; /* the current argument was consumed by a flag/value match */
    int failed;  /* a usage error was printed (exit 2) */
} cli_args;

void cli_args_init(cli_args *args, const char *command, int argc, char **argv);

/* Advances to the next argument; 0 when there are none left. */
int cli_args_next(cli_args *args);

/* The current argument is not an option (or comes after "--"). */
int cli_args_is_positional(const cli_args *args);

/* Matches --help or -h and prints the command's help (print_help(stdout));
 * "--help=x" is a usage error instead (printed, args->failed set).  Returns
 * 1 if it matched, then the command returns (failed: CLI_EXIT_USAGE). */
int cli_args_help(cli_args *args, void (*print_help)(FILE *out));

/* Takes the current argument, if it is positional, as the command's one
 * WHAT ("scene"): into *slot, or, when *slot is already set, a usage error
 * "one scene only (got 'a' and 'b')" (printed, args->failed set).  Returns
 * 1 if the argument was positional (then check failed), 0 otherwise. */
int cli_args_positional(cli_args *args, const char *what, const char **slot);

/* Matches a flag without a value ("--vertices").  "--vertices=x" is a usage
 * error (printed, args->failed set, returns 1 so the caller checks failed). */
int cli_args_flag(cli_args *args, const char *name);

/* Matches "--name value" or "--name=value" and sets *value.  A missing value
 * is a usage error (printed, args->failed set, returns 1). */
int cli_args_value(cli_args *args, const char *name, const char **value);

/* Prints "unknown option" (or "unexpected argument") for the current
 * argument and returns CLI_EXIT_USAGE. */
int cli_args_unknown(cli_args *args);

/* ---- numbers ---------------------------------------------------------- */

typedef enum cli_number_status {
    CLI_NUMBER_OK = 0,
    CLI_NUMBER_SYNTAX, /* not a number at all, or trailing characters */
    CLI_NUMBER_RANGE   /* a number, but outside [min, max] (or not finite) */
} cli_number_status;

/* Strict decimal integer: optional '+', digits, nothing else (no spaces, no
 * hex, no exponent), within [min, max]. */
cli_number_status cli_parse_u64(const char *text, uint64_t min, uint64_t max, uint64_t *out);

/* Strict signed decimal integer within [min, max]. */
cli_number_status cli_parse_i64(const char *text, int64_t min, int64_t max, int64_t *out);

/* Strict finite floating-point number (strtod syntax, whole string) within
 * [min, max]. */
cli_number_status cli_parse_double(const char *text, double min, double max, double *out);

/* The option forms: parse `text` given to option `name`; on failure print a
 * usage error ("--rate: '0' is out of range 1..4096") and set args->failed.
 * Return 1 on success, 0 on failure. */
int cli_args_u32(cli_args *args, const char *name, const char *text, uint32_t min, uint32_t max,
                 uint32_t *out);
int cli_args_double(cli_args *args, const char *name, const char *text, double min, double max,
                    double *out);

/* Matches "--threads N" (1..1024, the same for every command) and sets
 * *threads; 1 if it matched (then check args->failed), 0 otherwise. */
int cli_args_threads(cli_args *args, unsigned *threads);

/* Matches `text` against a NULL-terminated list of names; returns the index
 * or, after printing "--name: 'x' is not one of a|b|c", -1 with args->failed. */
int cli_args_choice(cli_args *args, const char *name, const char *text, const char *const *choices);

/* ---- the grid options ------------------------------------------------- */

/* The options of every command that writes grids (dice, eval, sample, ...):
 * --level K | --rate N, --vertices, --threads N, -o/--output FILE, parsed
 * and checked in one place so their spelling, ranges and messages agree. */
typedef struct cli_grid_args {
    int have_level, have_rate, vertices;
    int no_output;           /* set after init: -o/--output is not one of the command's options */
    uint32_t level, rate;    /* rate = 2^level after cli_grid_args_finish */
    unsigned threads;        /* default: cli_cpu_count() */
    const char *output_path; /* NULL: standard output */
} cli_grid_args;

void cli_grid_args_init(cli_grid_args *grid);

/* Matches one of the grid options at the current argument: 1 if it was one
 * (then check args->failed), 0 otherwise.  --level takes 0..max_level. */
int cli_args_grid(cli_args *args, cli_grid_args *grid, uint32_t max_level);

/* After the scan: exactly one of --level / --rate must have been given;
 * sets grid->rate.  Returns CLI_EXIT_OK (0) or the usage exit status. */
int cli_grid_args_finish(cli_args *args, cli_grid_args *grid);

/* ---- messages ---------------------------------------------------------- */

/* "paintbake CMD: message" plus "Try 'paintbake CMD --help'." on stderr;
 * returns CLI_EXIT_USAGE.  Sets args->failed when args is not NULL. */
int cli_usage_error(cli_args *args, const char *format, ...) CLI_PRINTF(2, 3);

#endif
