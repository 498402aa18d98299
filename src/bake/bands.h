/* Private to src/bake: the levels of an atlas group held a band of tile
 * rows at a time, each band encoded into its file's compressed tiles (or
 * its tiles copied from the old bake's file) as soon as every quad that
 * meets it is stored (bands.c), and the two functions of files.c that
 * write and encode such a file. */
#ifndef PB_BAKE_BANDS_H
#define PB_BAKE_BANDS_H

#include "bake/run.h"

struct bake_copy_file;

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

/* Copies levels from .. levels - 1 of variable v of quad (s, q) between
 * the scratch and the quad's slot of the bands (to_bands: scratch to
 * bands, else back), without storing the quad.  Any thread. */
pb_result pb_bake_bands_blocks(bake_bands *bands, size_t q, const quad_scratch *qs, size_t v,
                               uint32_t from, uint32_t levels, int to_bands, pb_error *err);

/* Incremental: variable v's file is made from the old file of `copy`
 * (copy.h; NULL: from nothing again), which must outlive the bands' use
 * of it: its coarsest level is decoded whole now, a band of a finer level
 * has the old tiles marked BAKE_TILE_DECODE decoded into it when first
 * used, and the tiles marked BAKE_TILE_COPY are taken as stored when the
 * file is written. */
pb_result pb_bake_bands_take_old(bake_bands *bands, size_t v, const struct bake_copy_file *copy,
                                 pb_error *err);

/* Quad q is stored as the old file holds it (pb_bake_bands_take_old): the
 * bands it meets count it as stored, and those it completes are
 * encoded. */
pb_result pb_bake_bands_store_old(bake_bands *bands, const char *tmp_dir, size_t q, pb_error *err);

/* Once every quad of the group is stored: writes atlas file `f` (of
 * variable f->variable) from its spooled tiles and its coarsest level,
 * and frees what the variable holds. */
pb_result pb_bake_bands_write_file(bake_bands *bands, const char *tmp_dir, const pb_bake_file *f,
                                   pb_error *err);

/* ---- files.c -------------------------------------------------------------- */

/* File f, every level but the last from the stored tiles `fetch` gives
 * (made by a pb_bake_file_encoder of f, or copied from the old file of
 * `copy`), the last from levels[f->k]; hard-linked from the old file
 * instead when `copy` (NULL for none) copies every tile and the old
 * metadata is the new. */
pb_result pb_bake_write_texture_encoded(const bake_plan *plan, const char *tmp_dir,
                                        const pb_bake_file *f, pb_texture_stored_tile_fn fetch,
                                        void *ctx, const float *const *levels,
                                        const struct bake_copy_file *copy, pb_error *err);

/* A tile encoder of file f as pb_bake_write_texture would write it. */
pb_result pb_bake_file_encoder(const bake_plan *plan, const char *tmp_dir, const pb_bake_file *f,
                               pb_texture_tile_encoder **out, pb_error *err);

#endif
