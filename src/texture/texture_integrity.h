/* The integrity checks every texture back end applies (texture_integrity.c):
 * the per-tile CRC-32 checksums, and the identity of the file that was
 * validated, which a descriptor opened later must still name. */
#ifndef PB_TEXTURE_INTEGRITY_H
#define PB_TEXTURE_INTEGRITY_H

#include "texture/texture_internal.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Appends the 8 hex digits of crc to *text (grown with the writer's
 * bookkeeping); false when out of memory. */
bool pb_texture_crc_append(char **text, size_t *length, size_t *capacity, uint32_t crc);

/* Decodes `count` checksums from hex `text` into a malloc'd array for
 * t->tile_crc[level]; PB_ERR_CORRUPT naming the file and level if the list
 * is malformed or not one per tile. */
pb_result pb_texture_crc_decode(pb_texture *t, size_t level, const char *text, size_t count,
                                pb_error *err);

/* A file without tile checksums for `level` (none stored where they
 * belong): PB_OK for a version-1 file (written before checksums existed),
 * PB_ERR_CORRUPT naming the file and the level (SIZE_MAX: the whole file,
 * OpenEXR's one list) for a later version, which always carries them. */
pb_result pb_texture_crc_absent(const pb_texture *t, size_t level, pb_error *err);

/* PB_ERR_CORRUPT naming the file, level and tile, if crc differs from the
 * stored checksum (none stored: PB_OK). */
pb_result pb_texture_crc_check(const pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                               uint32_t crc, pb_error *err);

/* PB_OK when `fd` is the file t->identity describes (device, inode, size
 * and modification time); else PB_ERR_IO saying the file changed (also
 * when t has no identity or fstat fails). */
pb_result pb_texture_check_same_file(const pb_texture *t, int fd, pb_error *err);

/* A new descriptor on t's file, opened where the first was (under its
 * bake's directory: core/open_beneath.h) and checked to be that same file;
 * PB_ERR_IO when it is gone or changed. */
pb_result pb_texture_open_again(const pb_texture *t, int *out_fd, pb_error *err);

#endif
