/* Deflate-compressed TIFF tiles decoded here rather than by libtiff's
 * codec: the tile's stored bytes (read with one pread at the offset the
 * TIFF reader's index keeps, or TIFFReadRawTile), inflated by libdeflate in one call, then the
 * predictor undone row by row.  The tags that say how a directory's tiles
 * decode are read once per directory (pb_tiff_inflate_layout), not per
 * tile: a tile read then asks libtiff nothing.
 *
 * Why: a tile-cache miss is a whole tile's decode, and a sampler whose
 * cache is smaller than its working set does little else (BENCHMARKS.md,
 * "Sampler").  libtiff's decode of the same tile runs its codec's stream
 * machinery, then undoes the floating-point predictor a byte at a time
 * with a fresh allocation per row; here the byte accumulation runs 16
 * bytes at a time (SSE2 prefix sums for the strides of 1, 2 and 4
 * samples, the ones paintbake writes: channels + coverage) and the byte
 * planes, inflated into a scratch tile, are interleaved into the caller's
 * buffer in the same pass over each row.  The bytes are the
 * same as TIFFReadEncodedTile's (the tile checksums are computed on them
 * and checked by the caller), so nothing about the files changes:
 * OpenImageIO, libtiff and older readers read them as before.
 *
 * Only the layout paintbake writes is decoded here (deflate, the file in
 * the host's byte order, MSB-first fill order, no predictor, a horizontal
 * one on 8- and 16-bit integers or the floating-point one on 16- and
 * 32-bit floats); anything else answers NOT_MINE and goes through libtiff
 * as before. */
#include "texture/texture_tiff_inflate.h"

#include "core/tiff_io.h"

#include <errno.h>
#include <libdeflate.h>
#include <stdlib.h>
#include <string.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

/* cp[i] += cp[i - stride] (mod 256) for i in [stride, n), in order: the
 * first pass of libtiff's fpAcc and its horAcc8. */
static void accumulate_bytes(unsigned char *cp, size_t n, size_t stride)
{
    size_t i = 0;
#if defined(__SSE2__)
    if (stride == 1 || stride == 2 || stride == 4) {
        __m128i carry = _mm_setzero_si128(); /* the last group so far, in every lane */
        for (; i + 16 <= n; i += 16) {
            __m128i x = _mm_loadu_si128((const __m128i *)(const void *)(cp + i));
            if (stride == 1)
                x = _mm_add_epi8(x, _mm_slli_si128(x, 1));
            if (stride <= 2)
                x = _mm_add_epi8(x, _mm_slli_si128(x, 2));
            x = _mm_add_epi8(x, _mm_slli_si128(x, 4));
            x = _mm_add_epi8(x, _mm_slli_si128(x, 8));
            x = _mm_add_epi8(x, carry);
            _mm_storeu_si128((__m128i *)(void *)(cp + i), x);
            if (stride == 4)
                carry = _mm_shuffle_epi32(x, _MM_SHUFFLE(3, 3, 3, 3));
            else if (stride == 2)
                carry = _mm_shuffle_epi32(_mm_shufflehi_epi16(x, _MM_SHUFFLE(3, 3, 3, 3)),
                                          _MM_SHUFFLE(3, 3, 3, 3));
            else
                carry = _mm_set1_epi8((char)cp[i + 15]);
        }
    }
#endif
    for (i = i > stride ? i : stride; i < n; i++)
        cp[i] = (unsigned char)(cp[i] + cp[i - stride]);
}

/* libtiff's horAcc16 on a row of `count` host-order samples. */
static void accumulate_u16(unsigned char *row, size_t count, size_t stride)
{
    uint16_t prev[16] = {0}, v;
    for (size_t i = 0; i < count; i++) {
        memcpy(&v, row + 2 * i, 2);
        if (i >= stride) {
            v = (uint16_t)(v + prev[i % stride]);
            memcpy(row + 2 * i, &v, 2);
        }
        prev[i % stride] = v;
    }
}

/* fpAcc's second pass: value i's byte b (most significant first) was
 * stored at planes[b * count + i]; out gets the values in host order. */
static void planes_to_values(const unsigned char *planes, unsigned char *out, size_t count,
                             unsigned bytes)
{
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    for (size_t i = 0; i < count; i++)
        for (unsigned b = 0; b < bytes; b++)
            out[bytes * i + b] = planes[b * count + i];
#else
    if (bytes == 2) {
        const unsigned char *hi = planes, *lo = planes + count;
        for (size_t i = 0; i < count; i++) {
            out[2 * i] = lo[i];
            out[2 * i + 1] = hi[i];
        }
        return;
    }
    for (size_t i = 0; i < count; i++)
        for (unsigned b = 0; b < bytes; b++)
            out[bytes * i + b] = planes[(bytes - 1 - b) * count + i];
#endif
}

static int grow(unsigned char **buf, size_t *cap, size_t need)
{
    if (*cap >= need)
        return 1;
    unsigned char *p = realloc(*buf, need);
    if (!p)
        return 0;
    *buf = p;
    *cap = need;
    return 1;
}

/* zlib's compressBound, with room to spare: a larger tile is not one
 * deflate wrote. */
static int possible_stored_size(size_t tile_bytes, uint64_t stored, const char **why)
{
    if (stored > 0 && stored <= (uint64_t)tile_bytes + tile_bytes / 64 + 1024)
        return 1;
    *why = "the tile's byte count is impossible for its size";
    return 0;
}

pb_tiff_inflate_status pb_tiff_inflate_layout(TIFF *tif, size_t tile_bytes,
                                              pb_tiff_tile_layout *out)
{
    uint16_t compression = COMPRESSION_NONE, predictor = PREDICTOR_NONE, bps = 0, spp = 0;
    uint16_t fill = FILLORDER_MSB2LSB, format = SAMPLEFORMAT_UINT;
    uint32_t tw = 0, th = 0;
    TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &compression);
    TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &bps);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &spp);
    TIFFGetFieldDefaulted(tif, TIFFTAG_FILLORDER, &fill);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &format);
    if (compression != COMPRESSION_ADOBE_DEFLATE && compression != COMPRESSION_DEFLATE)
        return PB_TIFF_INFLATE_NOT_MINE;
    TIFFGetFieldDefaulted(tif, TIFFTAG_PREDICTOR, &predictor);
    if (!TIFFGetField(tif, TIFFTAG_TILEWIDTH, &tw) || !TIFFGetField(tif, TIFFTAG_TILELENGTH, &th))
        return PB_TIFF_INFLATE_NOT_MINE;
    const size_t row_bytes = (size_t)tw * spp * (bps / 8u);
    const int fp = format == SAMPLEFORMAT_IEEEFP;
    const int known = predictor == PREDICTOR_NONE ||
                      (predictor == PREDICTOR_HORIZONTAL && !fp && (bps == 8 || bps == 16)) ||
                      (predictor == PREDICTOR_FLOATINGPOINT && fp && (bps == 16 || bps == 32));
    if (!known || fill != FILLORDER_MSB2LSB || (bps > 8 && TIFFIsByteSwapped(tif)) || spp < 1 ||
        spp > 16 || bps % 8 != 0 || row_bytes * th != tile_bytes)
        return PB_TIFF_INFLATE_NOT_MINE;
    *out = (pb_tiff_tile_layout){tile_bytes, row_bytes, th, spp, predictor, bps};
    return PB_TIFF_INFLATE_OK;
}

pb_tiff_inflate_status pb_tiff_inflate_stored(const pb_tiff_tile_layout *layout,
                                              pb_tiff_inflater *inf, const unsigned char *stored,
                                              uint64_t stored_bytes, unsigned char *out,
                                              const char **why)
{
    const size_t tile_bytes = layout->tile_bytes, row_bytes = layout->row_bytes;
    const size_t spp = layout->samples_per_pixel;
    if (!possible_stored_size(tile_bytes, stored_bytes, why))
        return PB_TIFF_INFLATE_CORRUPT;
    if (!inf->decompressor && !(inf->decompressor = libdeflate_alloc_decompressor()))
        return PB_TIFF_INFLATE_NO_MEMORY;
    /* The floating-point predictor's byte planes are inflated beside the
     * tile and interleaved into it row by row as they are accumulated:
     * one pass over the planes, no copy back. */
    const int fp = layout->predictor == PREDICTOR_FLOATINGPOINT;
    if (fp && !grow(&inf->planes, &inf->planes_cap, tile_bytes))
        return PB_TIFF_INFLATE_NO_MEMORY;
    unsigned char *inflated = fp ? inf->planes : out;
    /* NULL for the size: the data must inflate to exactly the tile */
    if (libdeflate_zlib_decompress(inf->decompressor, stored, (size_t)stored_bytes, inflated,
                                   tile_bytes, NULL) != LIBDEFLATE_SUCCESS) {
        *why = "the tile's deflate data is damaged or does not fill the tile";
        return PB_TIFF_INFLATE_CORRUPT;
    }
    const size_t count = row_bytes / (layout->bits_per_sample / 8u);
    for (uint32_t y = 0; layout->predictor != PREDICTOR_NONE && y < layout->tile_height; y++) {
        unsigned char *row = inflated + (size_t)y * row_bytes;
        if (fp) {
            accumulate_bytes(row, row_bytes, spp);
            planes_to_values(row, out + (size_t)y * row_bytes, count, layout->bits_per_sample / 8u);
        } else if (layout->bits_per_sample == 8) {
            accumulate_bytes(row, row_bytes, spp);
        } else {
            accumulate_u16(row, count, spp);
        }
    }
    return PB_TIFF_INFLATE_OK;
}

/* Room in inf->raw for a tile's `stored` bytes, a size deflate can give. */
static pb_tiff_inflate_status reserve_stored(const pb_tiff_tile_layout *layout,
                                             pb_tiff_inflater *inf, uint64_t stored,
                                             const char **why)
{
    if (!possible_stored_size(layout->tile_bytes, stored, why))
        return PB_TIFF_INFLATE_CORRUPT;
    if (!grow(&inf->raw, &inf->raw_cap, (size_t)stored))
        return PB_TIFF_INFLATE_NO_MEMORY;
    return PB_TIFF_INFLATE_OK;
}

pb_tiff_inflate_status pb_tiff_inflate_at(const pb_tiff_tile_layout *layout, pb_tiff_inflater *inf,
                                          int fd, uint64_t offset, uint64_t stored_bytes,
                                          unsigned char *out, const char **why)
{
    const pb_tiff_inflate_status room = reserve_stored(layout, inf, stored_bytes, why);
    if (room != PB_TIFF_INFLATE_OK)
        return room;
    errno = 0;
    if (pb_tiff_pread(fd, inf->raw, (size_t)stored_bytes, offset) != stored_bytes) {
        *why = errno != 0
                   ? "the tile's bytes cannot be read"
                   : "the file ends before the tile's bytes (cut short since it was opened?)";
        return PB_TIFF_INFLATE_CORRUPT;
    }
    return pb_tiff_inflate_stored(layout, inf, inf->raw, stored_bytes, out, why);
}

pb_tiff_inflate_status pb_tiff_inflate_tile(TIFF *tif, pb_tiff_inflater *inf, uint32_t tile,
                                            unsigned char *out, size_t tile_bytes, const char **why)
{
    pb_tiff_tile_layout layout;
    const pb_tiff_inflate_status known = pb_tiff_inflate_layout(tif, tile_bytes, &layout);
    if (known != PB_TIFF_INFLATE_OK)
        return known;
    const uint64_t stored = TIFFGetStrileByteCount(tif, tile);
    const pb_tiff_inflate_status room = reserve_stored(&layout, inf, stored, why);
    if (room != PB_TIFF_INFLATE_OK)
        return room;
    if (TIFFReadRawTile(tif, tile, inf->raw, (tmsize_t)stored) != (tmsize_t)stored) {
        *why = "the tile's bytes are cut short";
        return PB_TIFF_INFLATE_CORRUPT;
    }
    return pb_tiff_inflate_stored(&layout, inf, inf->raw, stored, out, why);
}

void pb_tiff_inflater_free(pb_tiff_inflater *inf)
{
    if (inf->decompressor)
        libdeflate_free_decompressor(inf->decompressor);
    free(inf->raw);
    free(inf->planes);
    memset(inf, 0, sizeof *inf);
}

uint32_t pb_tiff_tile_crc32(const void *bytes, size_t n)
{
    return libdeflate_crc32(0, bytes, n);
}
