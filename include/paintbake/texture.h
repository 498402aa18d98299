/* paintbake texture files: tiled, mipmapped TIFF (.tx) and OpenEXR.
 *
 * The baker writes its per-quad mipmaps and atlases through a streaming
 * writer (one level at a time, finest first); the sampler reads them back
 * tile by tile through a reader.  Both speak only the files this layer
 * writes (docs/texture-files.md): they carry a format name and version in
 * their metadata and the reader refuses anything else.
 *
 * Two layouts:
 *  - PB_TEXTURE_LAYOUT_MIPMAP: one image and its mip levels.  Level j is
 *    max(1, width >> j) x max(1, height >> j) ("round down", as maketx and
 *    OpenImageIO use).  The caller supplies levels 0..level_count-1.  A TIFF
 *    holds exactly those (OpenImageIO accepts a chain that stops early); an
 *    OpenEXR mipmap must go down to 1x1, so the writer box-filters the
 *    missing coarser levels itself.  Those generated levels mix whatever the
 *    caller put side by side (quads of an atlas): the reader reports
 *    supplied_level_count so that a sampler never uses them.
 *  - PB_TEXTURE_LAYOUT_SUBIMAGES: N independent images of arbitrary sizes
 *    (vertices-mode atlases, whose (2^j+1)-texel blocks do not halve): TIFF
 *    directories without the texture-format tag, or OpenEXR parts.
 *    OpenImageIO reports them as N subimages of one mip level each.
 *
 * Pixels cross this API as 32-bit floats, channels interleaved, rows top
 * first, tightly packed: a level of w x h holds w * h * channel_count floats.
 * The writer converts to the stored data type: half rounds to nearest even
 * (values must be finite and within +-65504), uint8/uint16 clamp to [0, 1]
 * and round to the nearest step (v * 255, v * 65535).  Non-finite values
 * are refused for every data type.
 *
 * Threads: a pb_texture_writer is used by one thread at a time.  An open
 * pb_texture is shareable: any number of threads may call
 * pb_texture_read_tile / pb_texture_read_level on one handle at once, and
 * they decode in parallel (an OpenEXR file through OpenEXRCore's concurrent
 * chunk reads; a TIFF file through a pool of up to 8 libtiff handles, each
 * with its own lock, opened as contention needs them: see
 * docs/texture-files.md).  The info and metadata it returns are immutable
 * until close.
 *
 * Ownership: a writer and an open texture are the caller's
 * (pb_texture_writer_close, pb_texture_close); the info and metadata a
 * texture returns are borrowed from it; pixel buffers are the caller's.
 *
 * Errors: every fallible call fills the caller's pb_error with the file in
 * err->file and, for a read, the level and tile in err->where.
 */
#ifndef PAINTBAKE_TEXTURE_H
#define PAINTBAKE_TEXTURE_H

#include "paintbake/core.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum pb_texture_format {
    PB_TEXTURE_TIFF = 0, /* tiled mipmapped TIFF, the .tx convention of maketx */
    PB_TEXTURE_EXR = 1   /* tiled multi-resolution (or multi-part) OpenEXR */
} pb_texture_format;

typedef enum pb_texture_data {
    PB_TEXTURE_HALF = 0, /* 16-bit IEEE float (the default) */
    PB_TEXTURE_FLOAT,    /* 32-bit IEEE float: the portable choice for TIFF */
    PB_TEXTURE_UINT8,    /* TIFF only: OpenEXR has no 8/16-bit integer channels */
    PB_TEXTURE_UINT16    /* TIFF only */
} pb_texture_data;

typedef enum pb_texture_layout {
    PB_TEXTURE_LAYOUT_MIPMAP = 0,
    PB_TEXTURE_LAYOUT_SUBIMAGES
} pb_texture_layout;

/* Lossless compression.  DEFAULT is ZIP.  For TIFF, ZIP is Adobe deflate
 * with the floating-point predictor (3) for half/float and the horizontal
 * predictor (2) for integers, and only NONE and ZIP exist.  OpenEXR takes
 * every value below. */
typedef enum pb_texture_compression {
    PB_TEXTURE_COMPRESSION_DEFAULT = 0,
    PB_TEXTURE_COMPRESSION_NONE,
    PB_TEXTURE_COMPRESSION_ZIP,
    PB_TEXTURE_COMPRESSION_ZIPS, /* OpenEXR: zip, one scanline per block */
    PB_TEXTURE_COMPRESSION_RLE,  /* OpenEXR */
    PB_TEXTURE_COMPRESSION_PIZ   /* OpenEXR */
} pb_texture_compression;

enum {
    PB_TEXTURE_MAX_CHANNELS = 16,
    PB_TEXTURE_MAX_CHANNEL_NAME = 31, /* bytes, without the terminating NUL */
    PB_TEXTURE_MAX_META_KEY = 20,     /* bytes; OpenEXR attribute names are short */
    PB_TEXTURE_MAX_IMAGES = 64,       /* subimages of one file */
    PB_TEXTURE_DEFAULT_TILE = 64,
    /* The version this build writes; it reads every version from
     * PB_TEXTURE_OLDEST_FORMAT_VERSION.  Version 2 is version 1 with tile
     * checksums required: a version-1 file may have been written before
     * checksums existed and reads without them, a version-2 file without
     * them for every level is refused as damaged. */
    PB_TEXTURE_FORMAT_VERSION = 2,
    PB_TEXTURE_OLDEST_FORMAT_VERSION = 1,
    PB_TEXTURE_CHECKSUMS_REQUIRED_VERSION = 2
};

/* Metadata: string or 32-bit integer values under short keys
 * ([A-Za-z0-9_.], starting with a letter, at most PB_TEXTURE_MAX_META_KEY
 * bytes; "format", "version", "layout", "data", "channels" and
 * "supplied_levels" are reserved).  TIFF stores them in the ImageDescription tag of the first
 * directory as JSON; OpenEXR as attributes named "paintbake:<key>" of the
 * first part.  Both show up in `iinfo -v`. */
typedef enum pb_texture_meta_type {
    PB_TEXTURE_META_STRING = 0,
    PB_TEXTURE_META_INT
} pb_texture_meta_type;

typedef struct pb_texture_meta {
    const char *key;
    pb_texture_meta_type type;
    const char *string_value; /* PB_TEXTURE_META_STRING: UTF-8, NUL-terminated */
    int32_t int_value;        /* PB_TEXTURE_META_INT */
} pb_texture_meta;

typedef struct pb_texture_size {
    uint32_t width, height;
} pb_texture_size;

/* What to write.  Zero-initialised fields mean the defaults noted.  Every
 * pointer is borrowed for the duration of pb_texture_writer_open only. */
typedef struct pb_texture_desc {
    pb_texture_format format;
    pb_texture_layout layout;
    pb_texture_data data;               /* default half */
    pb_texture_compression compression; /* default ZIP */
    uint32_t channel_count;             /* 1..PB_TEXTURE_MAX_CHANNELS */
    /* channel_count distinct names ([A-Za-z0-9_.-], at most
     * PB_TEXTURE_MAX_CHANNEL_NAME bytes), e.g. "R","G","B","A" or "Cs.r".
     * NULL: Y / Y,A / R,G,B / R,G,B,A, and C0, C1 ... beyond four. */
    const char *const *channel_names;
    uint32_t tile_width, tile_height; /* 0 = 64; multiples of 16 up to 4096 */
    uint32_t width, height;           /* MIPMAP: level 0; ignored for SUBIMAGES */
    /* MIPMAP: the levels the caller will write, 1..pb_texture_full_level_count.
     * SUBIMAGES: the number of images, 1..PB_TEXTURE_MAX_IMAGES. */
    size_t level_count;
    const pb_texture_size *image_sizes; /* SUBIMAGES: level_count sizes */
    const pb_texture_meta *meta;
    size_t meta_count;
    /* zlib level of ZIP / ZIPS, 1 (fastest) .. 9 (smallest); 0 =
     * PB_TEXTURE_DEFAULT_ZIP_LEVEL.  Ignored by the other compressions.
     * Readers need not know it. */
    int zip_level;
    uint32_t flags; /* PB_TEXTURE_WRITE_* */
} pb_texture_desc;

/* The zlib level used when pb_texture_desc.zip_level is 0: the fastest,
 * chosen by measurement (BENCHMARKS.md, "Bake": the files grow a little,
 * the bake's time outside the paint evaluation drops much more). */
#define PB_TEXTURE_DEFAULT_ZIP_LEVEL 1

enum {
    /* pb_texture_writer_finish renames the file into place without
     * fsyncing it or its directory: for a caller that writes many files
     * into a directory it publishes as a whole later, and makes them
     * durable together first (the baker calls syncfs() before its
     * directory swap). */
    PB_TEXTURE_WRITE_NO_SYNC = 1u << 0
};

/* The number of levels of a full round-down mip chain of w x h, down to 1x1
 * (floor(log2(max(w, h))) + 1); 0 if w or h is 0. */
PB_API size_t pb_texture_full_level_count(uint32_t width, uint32_t height);

/* The size of level `level` of a w x h mipmap: max(1, w >> level) etc. */
PB_API pb_texture_size pb_texture_level_size(uint32_t width, uint32_t height, size_t level);

/* Parses a compression name ("none", "zip" or "deflate", "zips", "rle",
 * "piz", "default") for `format`.  Names of lossy or unavailable methods
 * (pxr24, b44, b44a, dwaa, dwab, jpeg, lzw ...) fail with PB_ERR_UNSUPPORTED
 * and a message saying why. */
PB_API pb_result pb_texture_compression_parse(const char *name, pb_texture_format format,
                                              pb_texture_compression *out, pb_error *err);

/* ---- Writing ---------------------------------------------------------- */

typedef struct pb_texture_writer pb_texture_writer;

/* Validates `desc` and starts writing `path` atomically: the data goes to a
 * unique temporary file beside the target (same directory, named
 * ".<name>.pbtmp-<pid>-<n>"), which pb_texture_writer_finish fsyncs and
 * renames over the target.  Until then an existing target is untouched; on
 * any failure, or a close without finish, the temporary file is removed.
 * (A killed process can leave one behind; the name says what it is.)
 * Errors: PB_ERR_INVALID_ARGUMENT for a bad description, PB_ERR_UNSUPPORTED
 * for a valid choice the format cannot store (uint8 in OpenEXR, PIZ in
 * TIFF), PB_ERR_IO when the temporary file cannot be created. */
PB_API pb_result pb_texture_writer_open(const char *path, const pb_texture_desc *desc,
                                        pb_texture_writer **out, pb_error *err);

/* Writes the next level (MIPMAP) or image (SUBIMAGES): `value_count` must be
 * exactly its width * height * channel_count.  A failure (a bad value, an
 * I/O error) leaves the writer failed: every later call returns an error
 * and the target is never replaced. */
PB_API pb_result pb_texture_writer_write_level(pb_texture_writer *writer, const float *pixels,
                                               size_t value_count, pb_error *err);

/* After the last level: generates the coarser OpenEXR mip levels, completes
 * the file, fsyncs it, renames it over the target and fsyncs the directory
 * (no fsync at all with PB_TEXTURE_WRITE_NO_SYNC). */
PB_API pb_result pb_texture_writer_finish(pb_texture_writer *writer, pb_error *err);

/* Frees the writer; if it was not finished successfully, removes the
 * temporary file (the target keeps its previous contents).  Accepts NULL. */
PB_API void pb_texture_writer_close(pb_texture_writer *writer);

/* One call: open, write desc->level_count levels (levels[j] holds level j),
 * finish, close. */
PB_API pb_result pb_texture_write(const char *path, const pb_texture_desc *desc,
                                  const float *const *levels, pb_error *err);

/* ---- Reading ---------------------------------------------------------- */

/* Safety limits, checked before anything is allocated.  Zero means the
 * default noted. */
typedef struct pb_texture_open_options {
    size_t struct_size; /* sizeof(pb_texture_open_options), or 0 for this version's (core.h) */
    uint32_t max_width, max_height; /* per level; default 1 << 17 */
    size_t max_metadata_bytes;      /* the TIFF description / EXR attributes; default 256 MiB */
} pb_texture_open_options;

typedef struct pb_texture_level_info {
    uint32_t width, height;
    uint32_t tiles_x, tiles_y; /* ceil(width / tile_width) ... */
} pb_texture_level_info;

typedef struct pb_texture_info {
    pb_texture_format format;
    pb_texture_layout layout;
    pb_texture_data data;
    pb_texture_compression compression; /* of the first level / image */
    uint32_t version;                   /* the file's: OLDEST..PB_TEXTURE_FORMAT_VERSION */
    uint32_t channel_count;
    const char *const *channel_names; /* in the order the writer was given */
    uint32_t tile_width, tile_height;
    size_t level_count; /* levels (MIPMAP) or images (SUBIMAGES) in the file */
    const pb_texture_level_info *levels;
    /* MIPMAP: the levels the writer's caller supplied; levels beyond it were
     * box-filtered by the writer (OpenEXR) and mix neighbouring blocks.
     * SUBIMAGES: level_count. */
    size_t supplied_level_count;
    size_t meta_count;
    const pb_texture_meta *meta; /* the user metadata, keys without prefix */
} pb_texture_info;

typedef struct pb_texture pb_texture;

/* Opens a file written by this layer and validates its structure: the
 * container (libtiff / OpenEXRCore), our format name and version
 * (PB_ERR_VERSION for one this build does not know, PB_ERR_INVALID_INPUT
 * for a texture we did not write), level sizes against the mip rule and
 * the limits, tiles, channels (OpenEXR channels are mapped by name) and
 * the data type.  No pixel data is read until a tile is asked for. */
PB_API pb_result pb_texture_open(const char *path, const pb_texture_open_options *options,
                                 pb_texture **out, pb_error *err);

/* Accepts NULL.  No read may be running on the handle. */
PB_API void pb_texture_close(pb_texture *texture);

/* Borrowed; valid until pb_texture_close. */
PB_API const pb_texture_info *pb_texture_get_info(const pb_texture *texture);

/* The metadata entry with this key, or NULL. */
PB_API const pb_texture_meta *pb_texture_find_meta(const pb_texture *texture, const char *key);

/* Reads tile (tile_x, tile_y) of `level` (or image, for SUBIMAGES) into
 * `out` as floats: tile_width * tile_height * channel_count values
 * (`out_count` must be at least that), rows tile_width texels apart.  An
 * edge tile fills its valid texels and sets the rest to 0.  Thread-safe on
 * a shared handle.  A damaged or truncated tile fails with PB_ERR_CORRUPT
 * (or PB_ERR_IO), the file in err->file and the level and tile in
 * err->where.  Every file this layer writes stores a CRC-32 of each tile
 * (docs/texture-files.md), checked here, so damage that still decodes is
 * PB_ERR_CORRUPT too; files written before checksums existed read
 * unchecked. */
PB_API pb_result pb_texture_read_tile(pb_texture *texture, size_t level, uint32_t tile_x,
                                      uint32_t tile_y, float *out, size_t out_count, pb_error *err);

/* pb_texture_read_tile in the file's own data type (info.data: binary16
 * bits for HALF, the stored integers for UINT8 / UINT16, unnormalised), so
 * that a cache can hold tiles at the file's size: tile_width * tile_height
 * * channel_count values of pb_texture_data_bytes(info.data) bytes each
 * (`out_bytes` at least that), channels in the order of
 * info.channel_names, the texels outside an edge tile's image 0.  The
 * checks and errors are read_tile's. */
PB_API pb_result pb_texture_read_tile_native(pb_texture *texture, size_t level, uint32_t tile_x,
                                             uint32_t tile_y, void *out, size_t out_bytes,
                                             pb_error *err);

/* Reads a whole level into `out` (width * height * channel_count floats,
 * `out_count` at least that), tile by tile.  Thread-safe like read_tile. */
PB_API pb_result pb_texture_read_level(pb_texture *texture, size_t level, float *out,
                                       size_t out_count, pb_error *err);

/* pb_texture_writer_write_level, except that the tiles with copy_tiles[i] != 0 (the level's
 * tiles row-major, tiles_x * tiles_y bytes) are not encoded: their stored
 * bytes and checksums are copied from level `old_level` of `old`, an open
 * file of this layer whose tile there holds exactly the texels `pixels`
 * would give it (the caller knows; nothing is decoded to check).  The two
 * files must store tiles alike: the same format, layout, data type,
 * compression, channels, tile size and level size (checked:
 * PB_ERR_INVALID_ARGUMENT says which differs) and the same zip level (not
 * recorded in a file: the caller vouches for it).  The file is then byte
 * for byte the one pb_texture_writer_write_level would write.  The
 * pixels of copied tiles are neither read nor checked (they may be
 * uninitialised), except on the last supplied level of an OpenEXR mipmap,
 * from which the writer filters the coarser levels: it must hold its true
 * texels everywhere.
 * An old tile that cannot be read (or, OpenEXR, fails its checksum) fails
 * the level with PB_ERR_CORRUPT naming the old file.  `old` may be read by
 * other threads meanwhile; old == NULL writes every tile encoded. */
PB_API pb_result pb_texture_writer_write_level_copying(pb_texture_writer *writer,
                                                       const float *pixels, size_t value_count,
                                                       pb_texture *old, size_t old_level,
                                                       const uint8_t *copy_tiles, pb_error *err);

/* The stored (compressed) bytes of tile (tile_x, tile_y) of `level` of
 * `texture` and the checksum the file records for it: what
 * pb_texture_writer_write_level_copying copies, for a caller that writes
 * a level with pb_texture_writer_write_level_encoded, taking some tiles
 * from an older file (which must store tiles as the new one does: the
 * caller checks).  The bytes go into *buffer (*capacity bytes, grown with
 * realloc; start with NULL and 0, free it after), *size of them.  Fails
 * with PB_ERR_INVALID_ARGUMENT for a tile outside the level, a file
 * without tile checksums or one under a descriptor budget, and
 * PB_ERR_CORRUPT for a tile that cannot be read (OpenEXR: one that fails
 * its checksum).  Thread-safe like read_tile. */
PB_API pb_result pb_texture_read_stored_tile(pb_texture *texture, size_t level, uint32_t tile_x,
                                             uint32_t tile_y, unsigned char **buffer,
                                             size_t *capacity, size_t *size, uint32_t *crc,
                                             pb_error *err);

/* ---- Tiles encoded apart ----------------------------------------------- */

/* A tile encoder makes the stored bytes of single tiles of the file
 * pb_texture_writer_open would write with the same description, in any
 * order, without a file: a caller that has a level only a band of tiles
 * at a time encodes each band as it is complete, keeps the bytes, and
 * writes the file later with pb_texture_writer_write_level_encoded, byte
 * for byte the file pb_texture_writer_write_level would have written.
 * An encoder is used by one thread at a time. */
typedef struct pb_texture_tile_encoder pb_texture_tile_encoder;

/* Checks `desc` as pb_texture_writer_open does (`path`: what messages
 * call the file; nothing is created). */
PB_API pb_result pb_texture_tile_encoder_open(const char *path, const pb_texture_desc *desc,
                                              pb_texture_tile_encoder **out, pb_error *err);

/* Encodes tile (tile_x, tile_y) of level (or image) `level` < the levels
 * the caller supplies.  `pixels` is the tile's first texel, its rows
 * `row_values` floats apart, the texels past the level's edge not read;
 * every value is checked as the writer checks a level (PB_ERR_INVALID_INPUT
 * naming the texel, in the level's coordinates).  *bytes (*size of them)
 * stays valid until the next call; *crc is the tile's checksum as the
 * file records it. */
PB_API pb_result pb_texture_tile_encode(pb_texture_tile_encoder *encoder, size_t level,
                                        uint32_t tile_x, uint32_t tile_y, const float *pixels,
                                        size_t row_values, const unsigned char **bytes,
                                        size_t *size, uint32_t *crc, pb_error *err);

/* Accepts NULL. */
PB_API void pb_texture_tile_encoder_close(pb_texture_tile_encoder *encoder);

/* Gives the stored bytes and checksum of tile (tile_x, tile_y) of `level`
 * (what pb_texture_tile_encode returned for it), in a buffer that stays
 * valid until the next call. */
typedef pb_result (*pb_texture_stored_tile_fn)(void *ctx, size_t level, uint32_t tile_x,
                                               uint32_t tile_y, const unsigned char **bytes,
                                               size_t *size, uint32_t *crc, pb_error *err);

/* Writes the next level with every tile taken from `fetch` (the bytes a
 * tile encoder of the same description made): the file is then byte for
 * byte the one pb_texture_writer_write_level would write from the texels
 * encoded.  Not for the last supplied level of an OpenEXR mipmap, from
 * whose texels the writer filters the coarser levels
 * (PB_ERR_INVALID_ARGUMENT): write that one with
 * pb_texture_writer_write_level. */
PB_API pb_result pb_texture_writer_write_level_encoded(pb_texture_writer *writer,
                                                       pb_texture_stored_tile_fn fetch, void *ctx,
                                                       pb_error *err);

#ifdef __cplusplus
}
#endif
#endif
