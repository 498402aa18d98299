/* A cap on the texture files that hold descriptors at once, for readers of
 * many files (the sampler: a per-quad bake has a file per quad and
 * variable, far more than a process may keep open).  Private to the
 * library. */
#ifndef PB_TEXTURE_BUDGET_H
#define PB_TEXTURE_BUDGET_H

#include "paintbake/texture.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct pb_texture_budget pb_texture_budget;

/* At most `max_open` (>= 1) textures of the budget keep their descriptors
 * open; 0 picks pb_texture_budget_default(). */
pb_result pb_texture_budget_create(size_t max_open, pb_texture_budget **out, pb_error *err);
/* Every texture of the budget is closed first.  Accepts NULL. */
void pb_texture_budget_destroy(pb_texture_budget *budget);

/* A share of the process's descriptor limit (RLIMIT_NOFILE) that leaves
 * room for the TIFF handle pools and the caller's own files: an eighth of
 * it, between 16 and 512. */
size_t pb_texture_budget_default(void);

/* Puts an open texture under the budget, before any other thread uses it:
 * from then on a read reopens its descriptors if the budget closed them,
 * and the budget closes those of the textures read least recently once
 * more than its cap are open. */
pb_result pb_texture_join_budget(pb_texture *texture, pb_texture_budget *budget, pb_error *err);

/* Textures of the budget holding descriptors now (<= the cap, but for
 * those being read when the cap was passed), and the cap. */
size_t pb_texture_budget_open_count(pb_texture_budget *budget);
size_t pb_texture_budget_cap(const pb_texture_budget *budget);

/* For texture.c: a tile read through t's budget, reopening the descriptors
 * if the budget closed them (as floats, or as stored when `native`); and
 * taking t out of its budget, at pb_texture_close. */
pb_result pb_texture_budget_read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                      void *out, bool native, pb_error *err);
void pb_texture_leave_budget(pb_texture *t);

#endif
