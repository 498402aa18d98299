/* A deflate-compressed TIFF tile decoded without libtiff's codec
 * (texture_tiff_inflate.c explains why), private to the TIFF reader. */
#ifndef PB_TEXTURE_TIFF_INFLATE_H
#define PB_TEXTURE_TIFF_INFLATE_H

#include <stddef.h>
#include <stdint.h>
#include <tiffio.h>

/* One per libtiff handle, used under the handle's lock. */
typedef struct pb_tiff_inflater {
    struct libdeflate_decompressor *decompressor; /* NULL until the first tile */
    unsigned char *raw,
        *planes; /* the stored (compressed) tile; the byte planes of a predicted one */
    size_t raw_cap, planes_cap;
} pb_tiff_inflater;

typedef enum pb_tiff_inflate_status {
    PB_TIFF_INFLATE_OK,
    PB_TIFF_INFLATE_NOT_MINE, /* not a layout this decoder knows: read it through libtiff */
    PB_TIFF_INFLATE_CORRUPT,  /* the tile's bytes are damaged or truncated */
    PB_TIFF_INFLATE_NO_MEMORY
} pb_tiff_inflate_status;

/* How the tiles of one directory decode, read once from its tags, so
 * that a tile read need not ask libtiff for them (or make the directory
 * current) again. */
typedef struct pb_tiff_tile_layout {
    size_t tile_bytes, row_bytes; /* decoded */
    uint32_t tile_height, samples_per_pixel;
    uint16_t predictor, bits_per_sample;
} pb_tiff_tile_layout;

/* The layout of the current directory of `tif`, whose tiles decode to
 * `tile_bytes`; NOT_MINE when this decoder does not know it. */
pb_tiff_inflate_status pb_tiff_inflate_layout(TIFF *tif, size_t tile_bytes,
                                              pb_tiff_tile_layout *out);

/* One tile's `stored_bytes` stored (compressed) bytes into `out`
 * (layout->tile_bytes), bytes equal to TIFFReadEncodedTile's.  CORRUPT
 * (with *why) for a stored size no deflate of the tile has, or data that
 * does not inflate to exactly the tile. */
pb_tiff_inflate_status pb_tiff_inflate_stored(const pb_tiff_tile_layout *layout,
                                              pb_tiff_inflater *inf, const unsigned char *stored,
                                              uint64_t stored_bytes, unsigned char *out,
                                              const char **why);

/* One tile's `stored_bytes` stored bytes read from `fd` at `offset` (one
 * pread into the inflater's buffer, grown as needed), then inflated as
 * above.  CORRUPT also when the file ends before them: a file cut short
 * in place since it was opened. */
pb_tiff_inflate_status pb_tiff_inflate_at(const pb_tiff_tile_layout *layout, pb_tiff_inflater *inf,
                                          int fd, uint64_t offset, uint64_t stored_bytes,
                                          unsigned char *out, const char **why);

/* Tile `tile` of the current directory of `tif` into `out` (`tile_bytes`,
 * the tile's decoded size), bytes equal to TIFFReadEncodedTile's.  *why
 * says what was wrong for CORRUPT. */
pb_tiff_inflate_status pb_tiff_inflate_tile(TIFF *tif, pb_tiff_inflater *inf, uint32_t tile,
                                            unsigned char *out, size_t tile_bytes,
                                            const char **why);

void pb_tiff_inflater_free(pb_tiff_inflater *inf);

/* The CRC-32 of the paintbake:tile_crc32 checksums (zlib's crc32), done
 * with carry-less multiplication where the processor has it. */
uint32_t pb_tiff_tile_crc32(const void *bytes, size_t n);

#endif
