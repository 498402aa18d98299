/* The size check of the options structs of the public API.
 *
 * Every options struct starts with `size_t struct_size`, which a caller
 * sets to sizeof the struct it was compiled with (or leaves 0), so that a
 * later version of the library can add fields at the end and still tell
 * an older caller's struct from its own: fields past the caller's size take
 * their defaults.  This version knows one size per struct (the first
 * version's is the current one), so today the check only refuses sizes it
 * cannot have come from. */
#ifndef PB_CORE_STRUCT_SIZE_H
#define PB_CORE_STRUCT_SIZE_H

#include "paintbake/core.h"

#include <stddef.h>

/* PB_OK when `struct_size` is 0 (the current size, so that a
 * zero-initialised struct means the defaults) or within [first_size,
 * current_size]; else PB_ERR_INVALID_ARGUMENT with a message naming the
 * struct ("pb_bake_options.struct_size is 12: this library takes 0 or
 * 96").  err->where is set to "<name>.struct_size". */
pb_result pb_check_struct_size(size_t struct_size, size_t first_size, size_t current_size,
                               const char *name, pb_error *err);

/* The check at an entry point taking `options` (a pointer that may be
 * NULL) of a struct type whose first version is the current one. */
#define PB_CHECK_OPTIONS(options, type, err)                                                       \
    pb_check_struct_size((options) ? (options)->struct_size : 0, sizeof(type), sizeof(type),       \
                         #type, (err))

#endif
