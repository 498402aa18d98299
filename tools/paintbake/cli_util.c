/* Shared helpers of the `paintbake` subcommands (see cli_util.h).
 *
 * Argument scanning is a cursor over argv with matchers instead of a table of
 * option descriptors: each subcommand reads like its --help text, and the
 * helpers own the uniform parts (both "--opt value" and "--opt=value", the
 * exact wording of usage errors, exit code 2).
 *
 * The ordered writer exists because formatting text is the slow part of
 * commands that print millions of numbers (snprintf "%.9g" costs more than
 * evaluating the point).  Workers claim units in increasing order, each
 * formats into one slot of a ring of 2 * threads slots; the calling thread
 * writes slots strictly in unit order.  A slot is reused only by the unit it
 * expects next (unit + ring size), so output never depends on scheduling. */
#define _DEFAULT_SOURCE /* sysconf(_SC_NPROCESSORS_ONLN) */
#include "cli_util.h"

#include "commands.h"

#include <paintbake/paint.h>
#include <paintbake/sampler.h>
#include <paintbake/scene.h>
#include <paintbake/subdiv.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* ---- argument scanning ------------------------------------------------ */

void pb_args_init(pb_args *args, const char *command, int argc, char **argv)
{
    memset(args, 0, sizeof *args);
    args->command = command;
    args->argc = argc;
    args->argv = argv;
    args->index = 0;
}

int pb_args_next(pb_args *args)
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

int pb_args_is_positional(const pb_args *args)
{
    if (args->arg == NULL)
        return 0;
    return args->positional_only || args->arg[0] != '-' || args->arg[1] == '\0';
}

int pb_args_help(pb_args *args, void (*print_help)(FILE *out))
{
    if (!pb_args_flag(args, "--help") && !pb_args_flag(args, "-h"))
        return 0;
    if (!args->failed)
        print_help(stdout);
    return 1;
}

int pb_args_positional(pb_args *args, const char *what, const char **slot)
{
    if (!pb_args_is_positional(args))
        return 0;
    if (*slot)
        pb_usage_error(args, "one %s only (got '%s' and '%s')", what, *slot, args->arg);
    else
        *slot = args->arg;
    return 1;
}

/* Whether the current argument is option `name`, alone (returns 1) or as
 * "name=value" (returns 2, *inline_value set). */
static int match_name(const pb_args *args, const char *name, const char **inline_value)
{
    if (args->arg == NULL || pb_args_is_positional(args))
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

int pb_args_flag(pb_args *args, const char *name)
{
    const char *inline_value = NULL;
    int m = match_name(args, name, &inline_value);
    if (m == 0)
        return 0;
    args->matched = 1;
    if (m == 2)
        pb_usage_error(args, "%s takes no value (got '%s')", name, args->arg);
    return 1;
}

int pb_args_value(pb_args *args, const char *name, const char **value)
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
        pb_usage_error(args, "%s needs a value", name);
        return 1;
    }
    args->index++;
    *value = args->argv[args->index];
    args->arg = *value;
    return 1;
}

int pb_args_unknown(pb_args *args)
{
    if (pb_args_is_positional(args))
        return pb_usage_error(args, "unexpected argument '%s'", args->arg);
    return pb_usage_error(args, "unknown option '%s'", args->arg);
}

/* ---- numbers ---------------------------------------------------------- */

static pb_number_status parse_magnitude(const char *p, uint64_t *out)
{
    if (*p < '0' || *p > '9')
        return PB_NUMBER_SYNTAX;
    uint64_t value = 0;
    int overflow = 0;
    for (; *p; p++) {
        if (*p < '0' || *p > '9')
            return PB_NUMBER_SYNTAX;
        unsigned digit = (unsigned)(*p - '0');
        if (value > (UINT64_MAX - digit) / 10)
            overflow = 1;
        else
            value = value * 10 + digit;
    }
    *out = value;
    return overflow ? PB_NUMBER_RANGE : PB_NUMBER_OK;
}

pb_number_status pb_parse_u64(const char *text, uint64_t min, uint64_t max, uint64_t *out)
{
    if (text == NULL)
        return PB_NUMBER_SYNTAX;
    const char *p = text[0] == '+' ? text + 1 : text;
    uint64_t value = 0;
    pb_number_status s = parse_magnitude(p, &value);
    if (s != PB_NUMBER_OK)
        return s;
    if (value < min || value > max)
        return PB_NUMBER_RANGE;
    *out = value;
    return PB_NUMBER_OK;
}

int pb_parse_shard(const char *text, uint32_t *index, uint32_t *count)
{
    const char *slash = text ? strchr(text, '/') : NULL;
    char first[24];
    uint64_t i = 0, n = 0;
    if (!slash || (size_t)(slash - text) >= sizeof first)
        return -1;
    memcpy(first, text, (size_t)(slash - text));
    first[slash - text] = '\0';
    if (pb_parse_u64(first, 0, PB_MAX_SHARDS - 1, &i) != PB_NUMBER_OK ||
        pb_parse_u64(slash + 1, 1, PB_MAX_SHARDS, &n) != PB_NUMBER_OK || i >= n)
        return -1;
    *index = (uint32_t)i;
    *count = (uint32_t)n;
    return 0;
}

pb_number_status pb_parse_i64(const char *text, int64_t min, int64_t max, int64_t *out)
{
    if (text == NULL)
        return PB_NUMBER_SYNTAX;
    int negative = text[0] == '-';
    const char *p = (text[0] == '-' || text[0] == '+') ? text + 1 : text;
    uint64_t magnitude = 0;
    pb_number_status s = parse_magnitude(p, &magnitude);
    if (s != PB_NUMBER_OK)
        return s;
    int64_t value;
    if (negative) {
        if (magnitude > (uint64_t)INT64_MAX + 1u)
            return PB_NUMBER_RANGE;
        value = magnitude == (uint64_t)INT64_MAX + 1u ? INT64_MIN : -(int64_t)magnitude;
    } else {
        if (magnitude > (uint64_t)INT64_MAX)
            return PB_NUMBER_RANGE;
        value = (int64_t)magnitude;
    }
    if (value < min || value > max)
        return PB_NUMBER_RANGE;
    *out = value;
    return PB_NUMBER_OK;
}

pb_number_status pb_parse_double(const char *text, double min, double max, double *out)
{
    if (text == NULL || text[0] == '\0' || text[0] == ' ' || text[0] == '\t' || text[0] == '\n' ||
        text[0] == '\r' || text[0] == '\v' || text[0] == '\f')
        return PB_NUMBER_SYNTAX;
    char *end = NULL;
    errno = 0;
    double value = strtod(text, &end);
    if (end == text || *end != '\0')
        return PB_NUMBER_SYNTAX;
    if (!isfinite(value) || (errno == ERANGE && value != 0.0) || value < min || value > max)
        return PB_NUMBER_RANGE;
    *out = value;
    return PB_NUMBER_OK;
}

int pb_args_u32(pb_args *args, const char *name, const char *text, uint32_t min, uint32_t max,
                uint32_t *out)
{
    if (text == NULL)
        return 0; /* pb_args_value already reported the missing value */
    uint64_t value = 0;
    switch (pb_parse_u64(text, min, max, &value)) {
    case PB_NUMBER_OK:
        *out = (uint32_t)value;
        return 1;
    case PB_NUMBER_SYNTAX:
        pb_usage_error(args, "%s: '%s' is not a whole number", name, text);
        return 0;
    case PB_NUMBER_RANGE:
        break;
    }
    pb_usage_error(args, "%s: '%s' is out of range %u..%u", name, text, (unsigned)min,
                   (unsigned)max);
    return 0;
}

int pb_args_double(pb_args *args, const char *name, const char *text, double min, double max,
                   double *out)
{
    if (text == NULL)
        return 0;
    switch (pb_parse_double(text, min, max, out)) {
    case PB_NUMBER_OK:
        return 1;
    case PB_NUMBER_SYNTAX:
        pb_usage_error(args, "%s: '%s' is not a number", name, text);
        return 0;
    case PB_NUMBER_RANGE:
        break;
    }
    pb_usage_error(args, "%s: '%s' is out of range %g..%g", name, text, min, max);
    return 0;
}

int pb_args_choice(pb_args *args, const char *name, const char *text, const char *const *choices)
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
    pb_usage_error(args, "%s: '%s' is not one of %s", name, text, list);
    return -1;
}

/* ---- the grid options ------------------------------------------------- */

void pb_grid_args_init(pb_grid_args *grid)
{
    memset(grid, 0, sizeof(*grid));
    grid->threads = pb_cpu_count();
}

int pb_args_threads(pb_args *args, unsigned *threads)
{
    const char *value = NULL;
    uint32_t number = 0;
    if (!pb_args_value(args, "--threads", &value))
        return 0;
    if (pb_args_u32(args, "--threads", value, 1, 1024, &number))
        *threads = number;
    return 1;
}

int pb_args_grid(pb_args *args, pb_grid_args *grid, uint32_t max_level)
{
    const char *value = NULL;
    if (pb_args_value(args, "--level", &value)) {
        if (pb_args_u32(args, "--level", value, 0, max_level, &grid->level))
            grid->have_level = 1;
    } else if (pb_args_value(args, "--rate", &value)) {
        if (pb_args_u32(args, "--rate", value, 1, PB_MAX_DICE_RATE, &grid->rate))
            grid->have_rate = 1;
    } else if (pb_args_flag(args, "--vertices")) {
        grid->vertices = 1;
    } else if (pb_args_threads(args, &grid->threads)) {
        /* set, or a usage error */
    } else if (!grid->no_output &&
               (pb_args_value(args, "--output", &value) || pb_args_value(args, "-o", &value))) {
        if (value && value[0] == '\0')
            pb_usage_error(args, "--output: empty file name");
        grid->output_path = value;
    } else {
        return 0;
    }
    return 1;
}

int pb_grid_args_finish(pb_args *args, pb_grid_args *grid)
{
    if (grid->have_level && grid->have_rate)
        return pb_usage_error(args, "give --level or --rate, not both");
    if (!grid->have_level && !grid->have_rate)
        return pb_usage_error(args, "give --level K or --rate N");
    if (grid->have_level)
        grid->rate = 1u << grid->level;
    return PB_EXIT_OK;
}

/* ---- messages ---------------------------------------------------------- */

int pb_usage_error(pb_args *args, const char *format, ...)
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
    return PB_EXIT_USAGE;
}

int pb_report_error(const pb_error *err)
{
    char buffer[PB_ERROR_FILE_SIZE + PB_ERROR_WHERE_SIZE + PB_ERROR_MESSAGE_SIZE + 32];
    fflush(stdout);
    fprintf(stderr, "paintbake: %s\n", pb_error_format(err, buffer, sizeof buffer));
    return PB_EXIT_FAILURE;
}

void pb_print_warning(void *user, const char *file, long line, const char *message)
{
    (void)user;
    if (file && file[0] && line > 0)
        fprintf(stderr, "paintbake: warning: %s:%ld: %s\n", file, line, message);
    else if (file && file[0])
        fprintf(stderr, "paintbake: warning: %s: %s\n", file, message);
    else
        fprintf(stderr, "paintbake: warning: %s\n", message);
}

pb_result pb_cli_read_scene(const char *path, uint32_t flags, pb_scene **out_scene, pb_error *err)
{
    pb_scene_read_options options;
    memset(&options, 0, sizeof options);
    options.flags = flags;
    options.diagnostics.warning = pb_print_warning;
    options.mesh.diagnostics.warning = pb_print_warning;
    return pb_scene_read(path, &options, out_scene, err);
}

pb_result pb_cli_create_live_shader(const pb_scene *scene, unsigned thread_count,
                                    pb_shader **out_shader, pb_error *err)
{
    pb_live_options options;
    memset(&options, 0, sizeof options);
    options.thread_count = thread_count;
    return pb_shader_create_live(scene, &options, out_shader, err);
}

pb_result pb_cli_open_baked_shader(const char *path, uint32_t cache_mb, int compact_tiles,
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

unsigned pb_cpu_count(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    if (n < 1)
        return 1;
    return n > 1024 ? 1024u : (unsigned)n;
}

/* ---- text buffers ------------------------------------------------------ */

void pb_text_free(pb_text *text)
{
    free(text->data);
    memset(text, 0, sizeof *text);
}

char *pb_text_reserve(pb_text *text, size_t extra)
{
    if (text->failed)
        return NULL;
    if (extra > SIZE_MAX - text->size) {
        text->failed = 1;
        return NULL;
    }
    size_t need = text->size + extra;
    if (need > text->capacity) {
        size_t capacity = text->capacity ? text->capacity : 4096;
        while (capacity < need)
            capacity = capacity > SIZE_MAX / 2 ? need : capacity * 2;
        char *data = realloc(text->data, capacity);
        if (data == NULL) {
            text->failed = 1;
            return NULL;
        }
        text->data = data;
        text->capacity = capacity;
    }
    return text->data + text->size;
}

void pb_text_append(pb_text *text, const char *bytes, size_t count)
{
    char *p = pb_text_reserve(text, count);
    if (p) {
        memcpy(p, bytes, count);
        text->size += count;
    }
}

void pb_text_printf(pb_text *text, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    char small[256];
    int n = vsnprintf(small, sizeof small, format, ap);
    va_end(ap);
    if (n < 0) {
        text->failed = 1;
        return;
    }
    if ((size_t)n < sizeof small) {
        pb_text_append(text, small, (size_t)n);
        return;
    }
    char *p = pb_text_reserve(text, (size_t)n + 1);
    if (p == NULL)
        return;
    va_start(ap, format);
    vsnprintf(p, (size_t)n + 1, format, ap);
    va_end(ap);
    text->size += (size_t)n;
}

void pb_text_u32(pb_text *text, uint32_t value)
{
    char digits[10];
    int n = 0;
    do {
        digits[n++] = (char)('0' + value % 10);
        value /= 10;
    } while (value);
    char *p = pb_text_reserve(text, (size_t)n);
    if (p == NULL)
        return;
    for (int i = 0; i < n; i++)
        p[i] = digits[n - 1 - i];
    text->size += (size_t)n;
}

/* Powers of ten exact in x87 long double (5^27 < 2^64). */
static const long double exact_pow10[28] = {1e0L,  1e1L,  1e2L,  1e3L,  1e4L,  1e5L,  1e6L,
                                            1e7L,  1e8L,  1e9L,  1e10L, 1e11L, 1e12L, 1e13L,
                                            1e14L, 1e15L, 1e16L, 1e17L, 1e18L, 1e19L, 1e20L,
                                            1e21L, 1e22L, 1e23L, 1e24L, 1e25L, 1e26L, 1e27L};

/* |x| * 10^k with one rounding when 10^|k| is exact; 0 if it is not. */
static int scale_pow10(double a, int k, long double *out)
{
    if (k > 27 || k < -27)
        return 0;
    *out = k >= 0 ? (long double)a * exact_pow10[k] : (long double)a / exact_pow10[-k];
    return 1;
}

int pb_format_g9(char *p, double x)
{
    /* printf's "%.9g" without printf's arbitrary-precision path: the 9
     * significant digits come from |x| * 10^(8-e) in long double (64-bit
     * mantissa, one rounding, so the scaled value is within 1e-10 of exact).
     * When that leaves any doubt about the rounding of the 9th digit (a tie
     * or near-tie), or the platform's long double is no wider than double,
     * or the exponent is far out, it falls back to snprintf: the result is
     * always byte-identical to printf's. */
    double a = fabs(x);
    if (LDBL_MANT_DIG < 64 || !(a >= 1e-15 && a < 1e15))
        return snprintf(p, 32, "%.9g", x);
    int binary_exponent;
    (void)frexp(a, &binary_exponent);                                /* a in [2^(be-1), 2^be) */
    int e = (int)floor((binary_exponent - 1) * 0.30102999566398120); /* log10(2): e or e-1 */
    long double y = 0.0L;
    for (int attempt = 0; attempt < 3; attempt++) {
        if (!scale_pow10(a, 8 - e, &y))
            return snprintf(p, 32, "%.9g", x);
        if (y < 1e8L)
            e--;
        else if (y >= 1e9L)
            e++;
        else
            break;
    }
    if (!(y >= 1e8L && y < 1e9L))
        return snprintf(p, 32, "%.9g", x);
    long double whole = floorl(y);
    long double frac = y - whole;
    if (frac > 0.5L - 1e-6L && frac < 0.5L + 1e-6L)
        return snprintf(p, 32, "%.9g", x);
    uint32_t digits = (uint32_t)whole + (frac > 0.5L ? 1u : 0u);
    if (digits >= 1000000000u) {
        digits /= 10;
        e++;
    }
    char d[9];
    for (int i = 8; i >= 0; i--) {
        d[i] = (char)('0' + digits % 10);
        digits /= 10;
    }
    int last = 8; /* last significant digit kept (trailing zeros dropped) */
    while (last > 0 && d[last] == '0')
        last--;
    int n = 0;
    if (x < 0)
        p[n++] = '-';
    if (e < -4 || e >= 9) {
        p[n++] = d[0];
        if (last > 0) {
            p[n++] = '.';
            for (int i = 1; i <= last; i++)
                p[n++] = d[i];
        }
        p[n++] = 'e';
        p[n++] = e < 0 ? '-' : '+';
        int ae = e < 0 ? -e : e;
        if (ae >= 100)
            p[n++] = (char)('0' + ae / 100);
        p[n++] = (char)('0' + ae / 10 % 10);
        p[n++] = (char)('0' + ae % 10);
    } else if (e >= 0) {
        for (int i = 0; i <= e; i++)
            p[n++] = d[i];
        if (last > e) {
            p[n++] = '.';
            for (int i = e + 1; i <= last; i++)
                p[n++] = d[i];
        }
    } else {
        p[n++] = '0';
        p[n++] = '.';
        for (int i = 0; i < -e - 1; i++)
            p[n++] = '0';
        for (int i = 0; i <= last; i++)
            p[n++] = d[i];
    }
    p[n] = '\0';
    return n;
}

void pb_text_g9(pb_text *text, double value)
{
    /* "%.9g" is at most 16 characters for a double ("-1.23456789e-308"). */
    char *p = pb_text_reserve(text, 32);
    if (p == NULL)
        return;
    int n = pb_format_g9(p, value);
    if (n > 0 && n < 32)
        text->size += (size_t)n;
    else
        text->failed = 1;
}

/* ---- the ordered writer ------------------------------------------------ */

enum { SLOT_EMPTY = 0, SLOT_BUSY = 1, SLOT_FULL = 2 };

typedef struct slot {
    pb_text text;
    size_t expected; /* the unit this slot takes next */
    int state;
    pb_result result;
    pb_error err;
} slot;

typedef struct ordered_writer {
    pthread_mutex_t lock;
    pthread_cond_t changed;
    slot *slots;
    size_t slot_count;
    size_t unit_count;
    size_t next_unit; /* next unit to claim */
    int stop;
    pb_unit_format_fn format;
    void *user;
    void **thread_state;
} ordered_writer;

typedef struct worker_arg {
    ordered_writer *w;
    unsigned thread;
} worker_arg;

static void *worker_main(void *p)
{
    worker_arg *arg = p;
    ordered_writer *w = arg->w;
    void *state = w->thread_state ? w->thread_state[arg->thread] : NULL;
    pthread_mutex_lock(&w->lock);
    while (!w->stop && w->next_unit < w->unit_count) {
        size_t unit = w->next_unit++;
        slot *s = &w->slots[unit % w->slot_count];
        while (!w->stop && !(s->state == SLOT_EMPTY && s->expected == unit))
            pthread_cond_wait(&w->changed, &w->lock);
        if (w->stop)
            break;
        s->state = SLOT_BUSY;
        s->text.size = 0;
        pthread_mutex_unlock(&w->lock);

        pb_error_clear(&s->err);
        pb_result r = w->format(w->user, state, unit, &s->text, &s->err);
        if (r == PB_OK && s->text.failed)
            r = pb_error_set(&s->err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory formatting output");

        pthread_mutex_lock(&w->lock);
        s->result = r;
        s->state = SLOT_FULL;
        pthread_cond_broadcast(&w->changed);
    }
    pthread_mutex_unlock(&w->lock);
    return NULL;
}

static pb_result write_text(FILE *out, const pb_text *text, pb_error *err)
{
    if (text->size && fwrite(text->data, 1, text->size, out) != text->size)
        return pb_error_set(err, PB_ERR_IO, NULL, 0, "cannot write output: %s", strerror(errno));
    return PB_OK;
}

/* One thread: format and write unit by unit, flushing the buffer at 1 MiB. */
static pb_result write_units_serial(FILE *out, size_t unit_count, pb_unit_format_fn format,
                                    void *user, void *state, pb_error *err)
{
    pb_text text = {0};
    pb_result r = PB_OK;
    for (size_t unit = 0; unit < unit_count && r == PB_OK; unit++) {
        r = format(user, state, unit, &text, err);
        if (r == PB_OK && text.failed)
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory formatting output");
        if (r == PB_OK && (text.size >= (1u << 20) || unit + 1 == unit_count)) {
            r = write_text(out, &text, err);
            text.size = 0;
        }
    }
    if (r != PB_OK && text.size) {
        /* Units before the failing one are complete: write them. */
        pb_error keep = *err;
        (void)write_text(out, &text, err);
        *err = keep;
    }
    pb_text_free(&text);
    return r;
}

pb_result pb_write_units_ordered(FILE *out, size_t unit_count, unsigned thread_count,
                                 pb_unit_format_fn format, void *user, void **thread_state,
                                 pb_error *err)
{
    if (thread_count <= 1 || unit_count <= 1)
        return write_units_serial(out, unit_count, format, user,
                                  thread_state ? thread_state[0] : NULL, err);
    if ((size_t)thread_count > unit_count)
        thread_count = (unsigned)unit_count;

    ordered_writer w;
    memset(&w, 0, sizeof w);
    w.slot_count = 2 * (size_t)thread_count;
    w.unit_count = unit_count;
    w.format = format;
    w.user = user;
    w.thread_state = thread_state;
    w.slots = calloc(w.slot_count, sizeof *w.slots);
    pthread_t *threads = calloc(thread_count, sizeof *threads);
    worker_arg *args = calloc(thread_count, sizeof *args);
    if (w.slots == NULL || threads == NULL || args == NULL) {
        free(w.slots);
        free(threads);
        free(args);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    }
    for (size_t i = 0; i < w.slot_count; i++)
        w.slots[i].expected = i;
    pthread_mutex_init(&w.lock, NULL);
    pthread_cond_init(&w.changed, NULL);

    unsigned started = 0;
    for (; started < thread_count; started++) {
        args[started].w = &w;
        args[started].thread = started;
        if (pthread_create(&threads[started], NULL, worker_main, &args[started]) != 0)
            break;
    }

    pb_result r = PB_OK;
    if (started == 0)
        r = pb_error_set(err, PB_ERR_INTERNAL, NULL, 0, "cannot start a thread");
    for (size_t unit = 0; unit < unit_count && r == PB_OK; unit++) {
        slot *s = &w.slots[unit % w.slot_count];
        pthread_mutex_lock(&w.lock);
        while (!(s->state == SLOT_FULL && s->expected == unit))
            pthread_cond_wait(&w.changed, &w.lock);
        pthread_mutex_unlock(&w.lock);
        if (s->result != PB_OK) {
            r = s->result;
            if (err)
                *err = s->err;
        } else {
            r = write_text(out, &s->text, err);
        }
        pthread_mutex_lock(&w.lock);
        s->state = SLOT_EMPTY;
        s->expected = unit + w.slot_count;
        if (r != PB_OK)
            w.stop = 1;
        pthread_cond_broadcast(&w.changed);
        pthread_mutex_unlock(&w.lock);
    }

    for (unsigned i = 0; i < started; i++)
        pthread_join(threads[i], NULL);
    pthread_cond_destroy(&w.changed);
    pthread_mutex_destroy(&w.lock);
    for (size_t i = 0; i < w.slot_count; i++)
        pb_text_free(&w.slots[i].text);
    free(w.slots);
    free(threads);
    free(args);
    return r;
}
