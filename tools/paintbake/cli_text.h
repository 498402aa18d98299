/* Text output of the `paintbake` subcommands: a growable buffer with fast
 * number formatting (no stdio locking per number), and a writer that formats
 * work units on several threads but writes them in unit order. */
#ifndef CLI_TEXT_H
#define CLI_TEXT_H

#include "cli_args.h" /* CLI_PRINTF */

#include <paintbake/core.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* A growable text buffer for formatting output fast (no stdio locking per
 * number).  On allocation failure `failed` is set and appends are dropped. */
typedef struct cli_text {
    char *data;
    size_t size;
    size_t capacity;
    int failed;
} cli_text;

void cli_text_free(cli_text *text);
/* Makes room for `extra` more bytes; returns the write position or NULL. */
char *cli_text_reserve(cli_text *text, size_t extra);
void cli_text_append(cli_text *text, const char *bytes, size_t count);
void cli_text_printf(cli_text *text, const char *format, ...) CLI_PRINTF(2, 3);
/* Appends `value` as printf's "%u". */
void cli_text_u32(cli_text *text, uint32_t value);
/* Writes `value` as printf's "%.9g" would (byte for byte) into p, which has
 * room for 32 bytes; returns the length.  Faster than snprintf. */
int cli_format_g9(char *p, double value);
/* Appends `value` as printf's "%.9g". */
void cli_text_g9(cli_text *text, double value);

/* Words of messages, the library's own (paintbake/core.h): "%zu %s", n,
 * cli_plural(n, "quad", "quads"), and the names an unknown --pose or --view
 * offers. */
static inline const char *cli_plural(size_t n, const char *one, const char *many)
{
    return pb_plural(n, one, many);
}
static inline const char *cli_name_list(char *buf, size_t size, const void *base, size_t count,
                                        size_t stride, size_t offset)
{
    return pb_name_list(buf, size, base, count, stride, offset);
}

/* Formats work units 0..unit_count-1 on `thread_count` threads and writes
 * their text to `out` in unit order, so the output is identical for every
 * thread count.  `format` appends unit `unit`'s text to `text` (which it
 * may not free) using per-thread state `thread_state[thread]`; it returns
 * PB_OK or fills `err` (its own record, one per thread).  Stops at the first
 * failing unit (in unit order: everything before it is written) and copies
 * its error into `err`.  A write failure is PB_ERR_IO. */
typedef pb_result (*cli_unit_format_fn)(void *user, void *thread_state, size_t unit, cli_text *text,
                                        pb_error *err);

pb_result cli_write_units_ordered(FILE *out, size_t unit_count, unsigned thread_count,
                                  cli_unit_format_fn format, void *user, void **thread_state,
                                  pb_error *err);

#endif
