/* The TIFF back end's two halves, private to src/texture: the writer and
 * the table (texture_tiff.c) and the reader (texture_tiff_read.c), which
 * the table names.  The reader's handle pool is reached directly by the
 * tests (tests/texture/test_tiff_pool.c). */
#ifndef PB_TEXTURE_TIFF_H
#define PB_TEXTURE_TIFF_H

#include "texture/texture_backend.h"

/* The reader's entries of pb_texture_tiff_backend (texture_backend.h). */
pb_result pb_texture_tiff_open(pb_texture *t, const pb_texture_limits *limits, pb_error *err);
pb_result pb_texture_tiff_read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                    float *out, pb_error *err);
pb_result pb_texture_tiff_read_tile_native(pb_texture *t, size_t level, uint32_t tile_x,
                                           uint32_t tile_y, void *out, pb_error *err);
pb_result pb_texture_tiff_read_raw(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                   pb_texture_raw_tile *raw, pb_error *err);
void pb_texture_tiff_release(pb_texture *t);
pb_result pb_texture_tiff_reopen(pb_texture *t, pb_error *err);
void pb_texture_tiff_close(pb_texture *t);

/* The reader's pool of libtiff handles: reads add handles as they need
 * them; the tests add them and read through each. */
#define PB_TIFF_MAX_HANDLES 8
pb_result pb_texture_tiff_add_handle(pb_texture *t, pb_error *err);
size_t pb_texture_tiff_handle_count(const pb_texture *t);
pb_result pb_texture_tiff_read_tile_on(pb_texture *t, size_t handle, size_t level, uint32_t tile_x,
                                       uint32_t tile_y, float *out, pb_error *err);

#endif
