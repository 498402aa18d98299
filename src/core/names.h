/* Words of messages: the list of names an "unknown name" message offers (so
 * that a mistyped --subdiv or --var says what would have been accepted),
 * and counted nouns ("1 face", "2 faces"). */
#ifndef PB_CORE_NAMES_H
#define PB_CORE_NAMES_H

#include <stddef.h>
#include <stdio.h>

/* Writes the names of the `count` elements of the array at `base` (element
 * size `stride`, the `char *` name at byte `offset` of each; NULL names are
 * skipped) into buf as "a, b, c", ending with "..." when they do not all
 * fit, or "(none)".  Returns buf. */
static inline const char *pb_name_list(char *buf, size_t size, const void *base, size_t count,
                                       size_t stride, size_t offset)
{
    static const char more[] = ", ...";
    size_t used = 0;
    buf[0] = '\0';
    for (size_t i = 0; i < count; i++) {
        const char *name = *(char *const *)((const char *)base + i * stride + offset);
        if (name == NULL)
            continue;
        const char *sep = used ? ", " : "";
        /* room for the name and, should more follow, the ", ..." */
        int n = snprintf(buf + used, size - used, "%s%s", sep, name);
        if (n < 0 || (size_t)n + sizeof more > size - used) {
            snprintf(buf + used, size - used, "%s", used ? more : "...");
            return buf;
        }
        used += (size_t)n;
    }
    if (used == 0)
        snprintf(buf, size, "(none)");
    return buf;
}

/* `one` when n is 1, else `many`: "%zu %s", n, pb_plural(n, "vertex", "vertices"). */
static inline const char *pb_plural(size_t n, const char *one, const char *many)
{
    return n == 1 ? one : many;
}

#endif
