/* Stored tiles written as they are into a file being written
 * (texture_copy.c), private to src/texture: copied from an older file
 * (with the check that the two files store a tile the same way) or made
 * by a tile encoder, and what the back ends' writers share for it. */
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

/* Whether tile i (row-major) of the level is taken as stored bytes. */
static inline bool pb_texture_copy_takes(const pb_texture_copy *copy, size_t i)
{
    return copy && (copy->tiles == NULL || copy->tiles[i]);
}

/* The stored bytes of tile (tile_x, tile_y), into `raw`, and their
 * checksum: read from copy->old, or given by copy->fetch. */
pb_result pb_texture_copy_fetch(const pb_texture_copy *copy, uint32_t tile_x, uint32_t tile_y,
                                pb_texture_raw_tile *raw, uint32_t *crc, pb_error *err);

#endif
