/* Copying stored tiles from an older file into a file being written
 * (texture_copy.c), private to src/texture: the check that the two files
 * store a tile the same way, and what the back ends' writers share for it. */
#ifndef PB_TEXTURE_COPY_H
#define PB_TEXTURE_COPY_H

#include "texture/texture_backend.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Grows raw->bytes to hold n bytes; false when out of memory. */
bool pb_texture_raw_reserve(pb_texture_raw_tile *raw, size_t n);

/* PB_OK when a tile of level `level` of w and the same tile of
 * copy->level of copy->old are stored alike: the same format, layout,
 * data type, compression, channels in the same order, tile size and level
 * size, and the old file carries checksums for the level.  Else
 * PB_ERR_INVALID_ARGUMENT saying which differs. */
pb_result pb_texture_copy_check(const pb_texture_writer *w, size_t level,
                                const pb_texture_copy *copy, pb_error *err);

/* The old file's checksum of tile (tile_x, tile_y) of the copied level. */
uint32_t pb_texture_copy_crc(const pb_texture_copy *copy, uint32_t tile_x, uint32_t tile_y);

#endif
