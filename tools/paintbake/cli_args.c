/* The argument scanner of the subcommands (see cli_args.h).
 *
 * Argument scanning is a cursor over argv with matchers instead of a table of
 * option descriptors: each subcommand reads like its --help text, and the
 * helpers own the uniform parts (both "--opt value" and "--opt=value", the
 * exact wording of usage errors, exit code 2). */
#include "cli_args.h"

#include "cli_library.h"
#include "commands.h"

#include <paintbake/subdiv.h> /* PB_MAX_DICE_RATE */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

/* ---- argument scanning ------------------------------------------------ */

void cli_args_init(cli_args *args, const char *command, int argc, char **argv)
{
    memset(args, 0, sizeof *args);
    args->command = command;
    args->argc = argc;
    args->argv = argv;
    args->index = 0;
}

int cli_args_next(cli_args *args)
{
    for (;;) {
        args->index++;
        args->matched = 0;
        if (args->index >= args->argc) {
            args->arg = NULL;
            return 0;
        }
        args->arg = args->argv[args->index];
        if (!args->positional_only && strcmp(args->arg, "--") == 0) {
            args->positional_only = 1;
            continue;
        }
        return 1;
    }
}

int cli_args_is_positional(const cli_args *args)
{
    if (args->arg == NULL)
        return 0;
    return args->positional_only || args->arg[0] != '-' || args->arg[1] == '\0';
}

int cli_args_help(cli_args *args, void (*print_help)(FILE *out))
{
    if (!cli_args_flag(args, "--help") && !cli_args_flag(args, "-h"))
        return 0;
    if (!args->failed)
        print_help(stdout);
    return 1;
}

int cli_args_positional(cli_args *args, const char *what, const char **slot)
{
    if (!cli_args_is_positional(args))
        return 0;
    if (*slot)
        cli_usage_error(args, "one %s only (got '%s' and '%s')", what, *slot, args->arg);
    else
        *slot = args->arg;
    return 1;
}

/* Whether the current argument is option `name`, alone (returns 1) or as
 * "name=value" (returns 2, *inline_value set). */
static int match_name(const cli_args *args, const char *name, const char **inline_value)
{
    if (args->arg == NULL || cli_args_is_positional(args))
        return 0;
    size_t n = strlen(name);
    if (strncmp(args->arg, name, n) != 0)
        return 0;
    if (args->arg[n] == '\0')
        return 1;
    if (args->arg[n] == '=') {
        *inline_value = args->arg + n + 1;
        return 2;
    }
    return 0;
}

int cli_args_flag(cli_args *args, const char *name)
{
    const char *inline_value = NULL;
    int m = match_name(args, name, &inline_value);
    if (m == 0)
        return 0;
    args->matched = 1;
    if (m == 2)
        cli_usage_error(args, "%s takes no value (got '%s')", name, args->arg);
    return 1;
}

int cli_args_value(cli_args *args, const char *name, const char **value)
{
    const char *inline_value = NULL;
    int m = match_name(args, name, &inline_value);
    if (m == 0)
        return 0;
    args->matched = 1;
    if (m == 2) {
        *value = inline_value;
        return 1;
    }
    if (args->index + 1 >= args->argc) {
        *value = NULL;
        cli_usage_error(args, "%s needs a value", name);
        return 1;
    }
    args->index++;
    *value = args->argv[args->index];
    args->arg = *value;
    return 1;
}

int cli_args_unknown(cli_args *args)
{
    if (cli_args_is_positional(args))
        return cli_usage_error(args, "unexpected argument '%s'", args->arg);
    return cli_usage_error(args, "unknown option '%s'", args->arg);
}

/* ---- numbers ---------------------------------------------------------- */

static cli_number_status parse_magnitude(const char *p, uint64_t *out)
{
    if (*p < '0' || *p > '9')
        return CLI_NUMBER_SYNTAX;
    uint64_t value = 0;
    int overflow = 0;
    for (; *p; p++) {
        if (*p < '0' || *p > '9')
            return CLI_NUMBER_SYNTAX;
        unsigned digit = (unsigned)(*p - '0');
        if (value > (UINT64_MAX - digit) / 10)
            overflow = 1;
        else
            value = value * 10 + digit;
    }
    *out = value;
    return overflow ? CLI_NUMBER_RANGE : CLI_NUMBER_OK;
}

cli_number_status cli_parse_u64(const char *text, uint64_t min, uint64_t max, uint64_t *out)
{
    if (text == NULL)
        return CLI_NUMBER_SYNTAX;
    const char *p = text[0] == '+' ? text + 1 : text;
    uint64_t value = 0;
    cli_number_status s = parse_magnitude(p, &value);
    if (s != CLI_NUMBER_OK)
        return s;
    if (value < min || value > max)
        return CLI_NUMBER_RANGE;
    *out = value;
    return CLI_NUMBER_OK;
}

cli_number_status cli_parse_i64(const char *text, int64_t min, int64_t max, int64_t *out)
{
    if (text == NULL)
        return CLI_NUMBER_SYNTAX;
    int negative = text[0] == '-';
    const char *p = (text[0] == '-' || text[0] == '+') ? text + 1 : text;
    uint64_t magnitude = 0;
    cli_number_status s = parse_magnitude(p, &magnitude);
    if (s != CLI_NUMBER_OK)
        return s;
    int64_t value;
    if (negative) {
        if (magnitude > (uint64_t)INT64_MAX + 1u)
            return CLI_NUMBER_RANGE;
        value = magnitude == (uint64_t)INT64_MAX + 1u ? INT64_MIN : -(int64_t)magnitude;
    } else {
        if (magnitude > (uint64_t)INT64_MAX)
            return CLI_NUMBER_RANGE;
        value = (int64_t)magnitude;
    }
    if (value < min || value > max)
        return CLI_NUMBER_RANGE;
    *out = value;
    return CLI_NUMBER_OK;
}

cli_number_status cli_parse_double(const char *text, double min, double max, double *out)
{
    if (text == NULL || text[0] == '\0' || text[0] == ' ' || text[0] == '\t' || text[0] == '\n' ||
        text[0] == '\r' || text[0] == '\v' || text[0] == '\f')
        return CLI_NUMBER_SYNTAX;
    char *end = NULL;
    errno = 0;
    double value = strtod(text, &end);
    if (end == text || *end != '\0')
        return CLI_NUMBER_SYNTAX;
    if (!isfinite(value) || (errno == ERANGE && value != 0.0) || value < min || value > max)
        return CLI_NUMBER_RANGE;
    *out = value;
    return CLI_NUMBER_OK;
}

int cli_args_u32(cli_args *args, const char *name, const char *text, uint32_t min, uint32_t max,
                 uint32_t *out)
{
    if (text == NULL)
        return 0; /* cli_args_value already reported the missing value */
    uint64_t value = 0;
    switch (cli_parse_u64(text, min, max, &value)) {
    case CLI_NUMBER_OK:
        *out = (uint32_t)value;
        return 1;
    case CLI_NUMBER_SYNTAX:
        cli_usage_error(args, "%s: '%s' is not a whole number", name, text);
        return 0;
    case CLI_NUMBER_RANGE:
        break;
    }
    cli_usage_error(args, "%s: '%s' is out of range %u..%u", name, text, (unsigned)min,
                    (unsigned)max);
    return 0;
}

int cli_args_double(cli_args *args, const char *name, const char *text, double min, double max,
                    double *out)
{
    if (text == NULL)
        return 0;
    switch (cli_parse_double(text, min, max, out)) {
    case CLI_NUMBER_OK:
        return 1;
    case CLI_NUMBER_SYNTAX:
        cli_usage_error(args, "%s: '%s' is not a number", name, text);
        return 0;
    case CLI_NUMBER_RANGE:
        break;
    }
    cli_usage_error(args, "%s: '%s' is out of range %g..%g", name, text, min, max);
    return 0;
}

int cli_args_choice(cli_args *args, const char *name, const char *text, const char *const *choices)
{
    if (text == NULL)
        return -1;
    for (int i = 0; choices[i]; i++)
        if (strcmp(text, choices[i]) == 0)
            return i;
    char list[512];
    size_t used = 0;
    list[0] = '\0';
    for (int i = 0; choices[i] && used < sizeof list; i++) {
        int n = snprintf(list + used, sizeof list - used, "%s%s", i ? "|" : "", choices[i]);
        used += n > 0 ? (size_t)n : 0;
    }
    cli_usage_error(args, "%s: '%s' is not one of %s", name, text, list);
    return -1;
}

/* ---- the grid options ------------------------------------------------- */

void cli_grid_args_init(cli_grid_args *grid)
{
    memset(grid, 0, sizeof(*grid));
    grid->threads = cli_cpu_count();
}

int cli_args_threads(cli_args *args, unsigned *threads)
{
    const char *value = NULL;
    uint32_t number = 0;
    if (!cli_args_value(args, "--threads", &value))
        return 0;
    if (cli_args_u32(args, "--threads", value, 1, 1024, &number))
        *threads = number;
    return 1;
}

int cli_args_grid(cli_args *args, cli_grid_args *grid, uint32_t max_level)
{
    const char *value = NULL;
    if (cli_args_value(args, "--level", &value)) {
        if (cli_args_u32(args, "--level", value, 0, max_level, &grid->level))
            grid->have_level = 1;
    } else if (cli_args_value(args, "--rate", &value)) {
        if (cli_args_u32(args, "--rate", value, 1, PB_MAX_DICE_RATE, &grid->rate))
            grid->have_rate = 1;
    } else if (cli_args_flag(args, "--vertices")) {
        grid->vertices = 1;
    } else if (cli_args_threads(args, &grid->threads)) {
        /* set, or a usage error */
    } else if (!grid->no_output &&
               (cli_args_value(args, "--output", &value) || cli_args_value(args, "-o", &value))) {
        if (value && value[0] == '\0')
            cli_usage_error(args, "--output: empty file name");
        grid->output_path = value;
    } else {
        return 0;
    }
    return 1;
}

int cli_grid_args_finish(cli_args *args, cli_grid_args *grid)
{
    if (grid->have_level && grid->have_rate)
        return cli_usage_error(args, "give --level or --rate, not both");
    if (!grid->have_level && !grid->have_rate)
        return cli_usage_error(args, "give --level K or --rate N");
    if (grid->have_level)
        grid->rate = 1u << grid->level;
    return CLI_EXIT_OK;
}

/* ---- messages ---------------------------------------------------------- */

int cli_usage_error(cli_args *args, const char *format, ...)
{
    const char *command = args && args->command ? args->command : NULL;
    if (args)
        args->failed = 1;
    fflush(stdout);
    if (command)
        fprintf(stderr, "paintbake %s: ", command);
    else
        fprintf(stderr, "paintbake: ");
    va_list ap;
    va_start(ap, format);
    vfprintf(stderr, format, ap);
    va_end(ap);
    if (command)
        fprintf(stderr, "\nTry 'paintbake %s --help'.\n", command);
    else
        fprintf(stderr, "\nTry 'paintbake --help'.\n");
    return CLI_EXIT_USAGE;
}
