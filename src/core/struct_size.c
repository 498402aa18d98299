/* The options size check (see struct_size.h): one wording for every
 * options struct, so a caller built against another version of the headers
 * gets the same message whichever entry point it called first. */
#include "core/struct_size.h"

pb_result pb_check_struct_size(size_t struct_size, size_t first_size, size_t current_size,
                               const char *name, pb_error *err)
{
    if (struct_size == 0 || (struct_size >= first_size && struct_size <= current_size))
        return PB_OK;
    if (first_size == current_size)
        pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                     "%s.struct_size is %zu: this library takes 0 or %zu (sizeof(%s) of its "
                     "headers)",
                     name, struct_size, current_size, name);
    else
        pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                     "%s.struct_size is %zu: this library takes 0 or %zu to %zu", name, struct_size,
                     first_size, current_size);
    pb_error_set_where(err, "%s.struct_size", name);
    return PB_ERR_INVALID_ARGUMENT;
}
