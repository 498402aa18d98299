/* Tiles copied from an older file, or encoded apart (texture_copy.h,
 * pb_texture_writer_write_level_copying and
 * pb_texture_writer_write_level_encoded in paintbake/texture.h).
 *
 * Design.  A file of this layer is a function of its texels and its
 * settings: no date, no writer id, tiles written in one order, and a
 * deterministic compressor at a given level.  So a tile whose texels are
 * known to be those of the same tile of an older file of the same settings
 * is stored as the older file stores it, and copying its stored bytes (and
 * its checksum) gives the file, byte for byte, that encoding it would.
 * The check below is of everything the file records; the zip level is
 * not recorded by the format, so the caller vouches for it.  The copy
 * itself is the back ends' (a raw TIFF tile, an OpenEXR chunk), here only
 * what both need, and the stored bytes of one tile for a caller that
 * assembles a level from tiles encoded apart and copied
 * (pb_texture_read_stored_tile). */
#define _POSIX_C_SOURCE 200809L
#include "texture/texture_copy.h"

#include <stdlib.h>
#include <string.h>

bool pb_texture_raw_reserve(pb_texture_raw_tile *raw, size_t n)
{
    if (n <= raw->capacity)
        return true;
    unsigned char *grown = realloc(raw->bytes, n);
    if (grown == NULL)
        return false;
    raw->bytes = grown;
    raw->capacity = n;
    return true;
}

pb_result pb_texture_copy_check(const pb_texture_writer *w, size_t level,
                                const pb_texture_copy *copy, pb_error *err)
{
    const pb_texture *old = copy->old;
    const pb_texture_info *in = &old->info;
    const char *differs = NULL;
    if (copy->tiles == NULL)
        differs = "no tile list is given";
    else if (old->budget != NULL)
        differs = "the old file is under a descriptor budget";
    else if (in->format != w->format)
        differs = "the format differs";
    else if (in->layout != w->layout)
        differs = "the layout differs";
    else if (in->data != w->data)
        differs = "the data type differs";
    else if (in->compression != w->compression)
        differs = "the compression differs";
    else if (in->channel_count != w->channel_count)
        differs = "the channel count differs";
    else if (in->tile_width != w->tile_width || in->tile_height != w->tile_height)
        differs = "the tile size differs";
    else if (copy->level >= in->supplied_level_count)
        differs = "the old file has no such level";
    else if (in->levels[copy->level].width != w->sizes[level].width ||
             in->levels[copy->level].height != w->sizes[level].height)
        differs = "the level sizes differ";
    else if (old->tile_crc == NULL || old->tile_crc[copy->level] == NULL)
        differs = "the old file carries no tile checksums";
    for (uint32_t c = 0; differs == NULL && c < w->channel_count; c++)
        if (strcmp(in->channel_names[c], w->channel_names[c]) != 0)
            differs = "the channel names differ";
    if (differs == NULL)
        return PB_OK;
    pb_error_set(err, PB_ERR_INVALID_ARGUMENT, w->path, 0, "cannot copy tiles from '%s': %s",
                 old->path, differs);
    pb_error_set_where(err, "level %zu", level);
    return PB_ERR_INVALID_ARGUMENT;
}

pb_result pb_texture_copy_fetch(const pb_texture_copy *copy, uint32_t tile_x, uint32_t tile_y,
                                pb_texture_raw_tile *raw, uint32_t *crc, pb_error *err)
{
    const pb_texture *old = copy->old;
    if (old) {
        *crc =
            old->tile_crc[copy->level][(size_t)tile_y * old->levels[copy->level].tiles_x + tile_x];
        return old->ops->read_raw(copy->old, copy->level, tile_x, tile_y, raw, err);
    }
    const unsigned char *bytes = NULL;
    size_t size = 0;
    pb_result r =
        copy->fetch(copy->fetch_ctx, copy->level, tile_x, tile_y, &bytes, &size, crc, err);
    if (r != PB_OK)
        return r;
    if (!pb_texture_raw_reserve(raw, size ? size : 1))
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    memcpy(raw->bytes, bytes, size);
    raw->size = size;
    return PB_OK;
}

pb_result pb_texture_read_stored_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                      unsigned char **buffer, size_t *capacity, size_t *size,
                                      uint32_t *crc, pb_error *err)
{
    if (t == NULL || buffer == NULL || capacity == NULL || size == NULL || crc == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "NULL argument");
    const char *refused = NULL;
    if (level >= t->info.supplied_level_count)
        refused = "no such level";
    else if (tile_x >= t->levels[level].tiles_x || tile_y >= t->levels[level].tiles_y)
        refused = "no such tile";
    else if (t->budget != NULL)
        refused = "the file is under a descriptor budget";
    else if (t->tile_crc == NULL || t->tile_crc[level] == NULL)
        refused = "the file carries no tile checksums";
    if (refused != NULL) {
        pb_error_set(err, PB_ERR_INVALID_ARGUMENT, t->path, 0,
                     "cannot read a tile's stored bytes: %s", refused);
        pb_error_set_where(err, "tile (%u, %u), level %zu", tile_x, tile_y, level);
        return PB_ERR_INVALID_ARGUMENT;
    }
    pb_texture_raw_tile raw = {*buffer, 0, *capacity};
    pb_result r = t->ops->read_raw(t, level, tile_x, tile_y, &raw, err);
    *buffer = raw.bytes;
    *capacity = raw.capacity;
    *size = r == PB_OK ? raw.size : 0;
    *crc = t->tile_crc[level][(size_t)tile_y * t->levels[level].tiles_x + tile_x];
    return r;
}
