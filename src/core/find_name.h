/* The one lookup behind every find-by-name call of the public API
 * (pb_scene_find_*, pb_shader_find_*, pb_sampler_find_*), so that they take
 * the same arguments and fail the same way. */
#ifndef PB_CORE_FIND_NAME_H
#define PB_CORE_FIND_NAME_H

#include "paintbake/core.h"

#include <stddef.h>

/* The index of the entry called `name` among the `count` elements of the
 * array at `base` (element size `stride`, the `char *` name at byte
 * `offset` of each; NULL names never match).  Errors:
 * PB_ERR_INVALID_ARGUMENT "<function>: NULL argument" for a NULL name or
 * out_index; PB_ERR_NOT_FOUND "no <kind> named 'x' (the <owner> has: a, b)"
 * with `file` (may be NULL) as err->file. */
pb_result pb_find_name(const char *function, const void *base, size_t count, size_t stride,
                       size_t offset, const char *kind, const char *owner, const char *file,
                       const char *name, size_t *out_index, pb_error *err);

#endif
