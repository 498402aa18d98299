/* The OpenEXR back end's two halves, private to src/texture: the writer and
 * the table (texture_exr.c) and the reader (texture_exr_read.c), whose
 * entries the table names (texture_backend.h). */
#ifndef PB_TEXTURE_EXR_H
#define PB_TEXTURE_EXR_H

#include "texture/texture_backend.h"

pb_result pb_texture_exr_open(pb_texture *t, const pb_texture_limits *limits, pb_error *err);
pb_result pb_texture_exr_read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                   float *out, pb_error *err);
pb_result pb_texture_exr_read_tile_native(pb_texture *t, size_t level, uint32_t tile_x,
                                          uint32_t tile_y, void *out, pb_error *err);
pb_result pb_texture_exr_read_raw(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                  pb_texture_raw_tile *raw, pb_error *err);
void pb_texture_exr_release(pb_texture *t);
pb_result pb_texture_exr_reopen(pb_texture *t, pb_error *err);
void pb_texture_exr_close(pb_texture *t);

#endif
