/* Private to src/bake: the levels of an atlas group held a band of tile
 * rows at a time, each band encoded into its file's compressed tiles as
 * soon as every quad that meets it is stored (bands.c), and the two
 * functions of files.c that write and encode such a file. */
#ifndef PB_BAKE_BANDS_H
#define PB_BAKE_BANDS_H

#include "bake/run.h"

typedef struct bake_bands bake_bands;

/* The bands of group g of subdiv s (every band unallocated, the coarsest
 * level whole with the default in its empty slots). */
pb_result pb_bake_bands_create(const bake_plan *plan, size_t s, size_t g, bake_bands **out,
                               pb_error *err);
void pb_bake_bands_destroy(bake_bands *bands);

/* Copies every level of every variable of quad (s, q) from the scratch
 * into the bands its slot meets, then encodes each band it was the last
 * quad of into the spool of each variable's file (one temporary file in
 * `tmp_dir`, unlinked at its creation).  Any thread, any slot order. */
pb_result pb_bake_bands_store(bake_bands *bands, const char *tmp_dir, size_t q,
                              const quad_scratch *qs, pb_error *err);

/* Once every quad of the group is stored: writes atlas file `f` (of
 * variable f->variable) from its spooled tiles and its coarsest level,
 * and frees what the variable holds. */
pb_result pb_bake_bands_write_file(bake_bands *bands, const char *tmp_dir, const pb_bake_file *f,
                                   pb_error *err);

/* ---- files.c -------------------------------------------------------------- */

/* File f, every level but the last from the stored tiles `fetch` gives
 * (made by a pb_bake_file_encoder of f), the last from levels[f->k]. */
pb_result pb_bake_write_texture_encoded(const bake_plan *plan, const char *tmp_dir,
                                        const pb_bake_file *f, pb_texture_stored_tile_fn fetch,
                                        void *ctx, const float *const *levels, pb_error *err);

/* A tile encoder of file f as pb_bake_write_texture would write it. */
pb_result pb_bake_file_encoder(const bake_plan *plan, const char *tmp_dir, const pb_bake_file *f,
                               pb_texture_tile_encoder **out, pb_error *err);

#endif
