/* The texture file formats behind one table of functions, private to
 * src/texture.  texture.c picks a table once, from the description's
 * format when a writer opens and from the file's magic number when a
 * reader opens, and from then on calls through w->ops / t->ops only: the
 * format-neutral code holds no per-format branches, and a back end calls
 * nothing of texture.c (what the back ends share is below them, in
 * texture_levels.h, texture_meta.h and texture_integrity.h). */
#ifndef PB_TEXTURE_BACKEND_H
#define PB_TEXTURE_BACKEND_H

#include "texture/texture_internal.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Tiles of a level to be copied from an older file of the same settings
 * instead of encoded (texture_copy.c checks the two files agree):
 * tiles[i] != 0 (row-major) says tile i of level `level` of `old` holds
 * the texels the caller's pixels would have there; its stored bytes and
 * its checksum are copied. */
typedef struct pb_texture_copy {
    pb_texture *old;
    size_t level;
    const uint8_t *tiles;
} pb_texture_copy;

/* One tile's bytes as the file stores them, in a buffer the caller keeps
 * (grown with realloc) across reads. */
typedef struct pb_texture_raw_tile {
    unsigned char *bytes;
    size_t size, capacity;
} pb_texture_raw_tile;

typedef struct pb_texture_backend {
    pb_texture_format format;
    const char *kind; /* what messages call a file of the format: "TIFF file" */
    /* The first bytes of a file of the format (4 are read). */
    bool (*is_magic)(const unsigned char magic[4]);

    /* ---- writing ----
     * check_data / check_compression: the description's data type and
     * compression (never DEFAULT) are ones the format stores; else an
     * error naming `path`.  total_levels: the levels of a mipmap the file
     * holds when the caller supplies `supplied` of a `full` chain.
     * begin: the temporary w->out is open; write the header.  write_level:
     * level `level` (< w->total_count), tightly packed floats already
     * validated; with `copy` (NULL for none) the tiles it names are taken
     * from the old file (their pixels are not read).  finish: complete the file in w->out (not yet
     * synced: texture.c commits it) and free the back end's state.  abandon: free that state on a
     * failed or unfinished write.  finish and abandon leave w->backend NULL. */
    pb_result (*check_data)(const char *path, pb_texture_data data, pb_error *err);
    pb_result (*check_compression)(const char *path, pb_texture_compression compression,
                                   pb_error *err);
    size_t (*total_levels)(size_t supplied, size_t full);
    pb_result (*begin)(pb_texture_writer *w, const pb_texture_meta *meta, size_t meta_count,
                       pb_error *err);
    pb_result (*write_level)(pb_texture_writer *w, size_t level, const float *pixels,
                             const pb_texture_copy *copy, pb_error *err);
    pb_result (*finish)(pb_texture_writer *w, pb_error *err);
    void (*abandon)(pb_texture_writer *w);

    /* ---- reading ----
     * open: fill t->info (except the pointers texture.c sets), t->levels,
     * t->meta, t->tile_crc, t->identity; on failure texture.c calls close.
     * read_tile: `out` holds tile_width * tile_height * channels floats in
     * the order of t->info.channel_names; read_tile_native: the same as
     * values of the file's type.  The request is checked already.
     * release / reopen: close and reopen the back end's descriptors (a
     * budget's eviction), keeping everything read at the open; release runs
     * while no read does; reopen fails with PB_ERR_IO when the file cannot
     * be opened or is no longer the one that was opened.  read_raw: tile
     * (tile_x, tile_y) of `level` as stored (compressed), into `raw`;
     * OpenEXR checks the stored bytes' checksum, TIFF cannot (its checksum
     * is of the uncompressed bytes).  close: free it
     * all (t->backend may be NULL: an open that failed early). */
    pb_result (*open)(pb_texture *t, const pb_texture_limits *limits, pb_error *err);
    pb_result (*read_tile)(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                           float *out, pb_error *err);
    pb_result (*read_tile_native)(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                  void *out, pb_error *err);
    pb_result (*read_raw)(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                          pb_texture_raw_tile *raw, pb_error *err);
    void (*release)(pb_texture *t);
    pb_result (*reopen)(pb_texture *t, pb_error *err);
    void (*close)(pb_texture *t);
} pb_texture_backend;

extern const pb_texture_backend pb_texture_tiff_backend; /* texture_tiff.c */
extern const pb_texture_backend pb_texture_exr_backend;  /* texture_exr.c */

/* A tile read through t's table, as floats or (native) as stored. */
static inline pb_result pb_texture_backend_read(pb_texture *t, size_t level, uint32_t tile_x,
                                                uint32_t tile_y, void *out, bool native,
                                                pb_error *err)
{
    return native ? t->ops->read_tile_native(t, level, tile_x, tile_y, out, err)
                  : t->ops->read_tile(t, level, tile_x, tile_y, out, err);
}

#endif
