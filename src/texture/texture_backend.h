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

/* One tile's bytes as the file stores them, in a buffer the caller keeps
 * (grown with realloc) across reads. */
typedef struct pb_texture_raw_tile {
    unsigned char *bytes;
    size_t size, capacity;
} pb_texture_raw_tile;

/* Tiles of a level written as stored bytes instead of encoded
 * (texture_copy.c): tiles[i] != 0 (row-major; tiles NULL: every tile)
 * says tile i is taken, with its checksum, from level `level` of `old`,
 * an older file of the same settings whose tile holds the texels the
 * caller's pixels would have there, or (old NULL) from `fetch`, which
 * gives the bytes a pb_texture_tile_encoder of the same description made. */
typedef struct pb_texture_copy {
    pb_texture *old;
    size_t level;
    const uint8_t *tiles;
    pb_texture_stored_tile_fn fetch;
    void *fetch_ctx;
} pb_texture_copy;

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
     * as stored (their pixels are not read).  finish: complete the file in w->out (not yet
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
    /* A tile encoder (texture.c, pb_texture_tile_encoder): w holds a checked description and
     * no file.  encode_open: the back end's state in w->backend.
     * encode_tile: tile (tile_x, tile_y) of `level` from `pixels` (its
     * first texel, rows `row_values` floats apart; values checked), into
     * `out` as write_level would store it, and its checksum as the file
     * records it.  encode_close frees the state (w->backend may be NULL). */
    pb_result (*encode_open)(pb_texture_writer *w, pb_error *err);
    pb_result (*encode_tile)(pb_texture_writer *w, size_t level, uint32_t tile_x, uint32_t tile_y,
                             const float *pixels, size_t row_values, pb_texture_raw_tile *out,
                             uint32_t *crc, pb_error *err);
    void (*encode_close)(pb_texture_writer *w);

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
