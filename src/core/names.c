/* The list of names of an "unknown name" message (see paintbake/core.h):
 * as many as fit, then "...", so that a long list never truncates a name
 * in the middle. */
#include "core/names.h"

#include <stdio.h>

const char *pb_name_list(char *buf, size_t size, const void *base, size_t count, size_t stride,
                         size_t offset)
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
