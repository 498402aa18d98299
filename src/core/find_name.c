/* Find-by-name (see find_name.h): a linear scan, because the tables it
 * searches (a scene's or a bake's subdivs and variables) hold a handful of
 * names and are searched once per command, not per lookup. */
#include "core/find_name.h"

#include "core/names.h"

#include <string.h>

pb_result pb_find_name(const char *function, const void *base, size_t count, size_t stride,
                       size_t offset, const char *kind, const char *owner, const char *file,
                       const char *name, size_t *out_index, pb_error *err)
{
    if (name == NULL || out_index == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "%s: NULL argument", function);
    for (size_t i = 0; i < count; i++) {
        const char *n = *(char *const *)((const char *)base + i * stride + offset);
        if (n != NULL && strcmp(n, name) == 0) {
            *out_index = i;
            return PB_OK;
        }
    }
    char names[256];
    return pb_error_set(err, PB_ERR_NOT_FOUND, file, 0, "no %s named '%s' (the %s has: %s)", kind,
                        name, owner,
                        pb_name_list(names, sizeof names, base, count, stride, offset));
}
