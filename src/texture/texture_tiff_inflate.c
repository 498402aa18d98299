/* Deflate-compressed TIFF tiles decoded here rather than by libtiff's
 * codec: the tile's raw bytes (TIFFReadRawTile), inflated by libdeflate in
 * one call, then the predictor undone row by row.
 *
 * Why: a tile-cache miss is a whole tile's decode, and a sampler whose
 * cache is smaller than its working set does little else (BENCHMARKS.md,
 * "Sampler").  libtiff's decode of the same tile runs its codec's stream
 * machinery, then undoes the floating-point predictor a byte at a time
 * with a fresh allocation per row; here the byte accumulation runs 16
 * bytes at a time (SSE2 prefix sums for the strides of 1, 2 and 4
 * samples, the ones paintbake writes: channels + coverage) and the byte
 * planes are interleaved back into values in one pass.  The bytes are the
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

pb_tiff_inflate_status pb_tiff_inflate_tile(TIFF *tif, pb_tiff_inflater *inf, uint32_t tile,
                                            unsigned char *out, size_t tile_bytes, const char **why)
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
    const unsigned bytes = bps / 8u;
    const size_t count = (size_t)tw * spp, row_bytes = count * bytes;
    const int fp = format == SAMPLEFORMAT_IEEEFP;
    const int known = predictor == PREDICTOR_NONE ||
                      (predictor == PREDICTOR_HORIZONTAL && !fp && (bps == 8 || bps == 16)) ||
                      (predictor == PREDICTOR_FLOATINGPOINT && fp && (bps == 16 || bps == 32));
    if (!known || fill != FILLORDER_MSB2LSB || (bps > 8 && TIFFIsByteSwapped(tif)) || spp < 1 ||
        spp > 16 || bps % 8 != 0 || row_bytes * th != tile_bytes)
        return PB_TIFF_INFLATE_NOT_MINE;
    const uint64_t stored = TIFFGetStrileByteCount(tif, tile);
    /* zlib's compressBound, with room to spare: a larger tile is not one
     * deflate wrote */
    if (stored == 0 || stored > (uint64_t)tile_bytes + tile_bytes / 64 + 1024) {
        *why = "the tile's byte count is impossible for its size";
        return PB_TIFF_INFLATE_CORRUPT;
    }
    if (!inf->decompressor && !(inf->decompressor = libdeflate_alloc_decompressor()))
        return PB_TIFF_INFLATE_NO_MEMORY;
    if (!grow(&inf->raw, &inf->raw_cap, (size_t)stored) ||
        (predictor == PREDICTOR_FLOATINGPOINT && !grow(&inf->row, &inf->row_cap, row_bytes)))
        return PB_TIFF_INFLATE_NO_MEMORY;
    if (TIFFReadRawTile(tif, tile, inf->raw, (tmsize_t)stored) != (tmsize_t)stored) {
        *why = "the tile's bytes are cut short";
        return PB_TIFF_INFLATE_CORRUPT;
    }
    /* NULL for the size: the data must inflate to exactly the tile */
    if (libdeflate_zlib_decompress(inf->decompressor, inf->raw, (size_t)stored, out, tile_bytes,
                                   NULL) != LIBDEFLATE_SUCCESS) {
        *why = "the tile's deflate data is damaged or does not fill the tile";
        return PB_TIFF_INFLATE_CORRUPT;
    }
    for (uint32_t y = 0; predictor != PREDICTOR_NONE && y < th; y++) {
        unsigned char *row = out + (size_t)y * row_bytes;
        if (predictor == PREDICTOR_FLOATINGPOINT) {
            accumulate_bytes(row, row_bytes, spp);
            memcpy(inf->row, row, row_bytes);
            planes_to_values(inf->row, row, count, bytes);
        } else if (bps == 8) {
            accumulate_bytes(row, row_bytes, spp);
        } else {
            accumulate_u16(row, count, spp);
        }
    }
    return PB_TIFF_INFLATE_OK;
}

void pb_tiff_inflater_free(pb_tiff_inflater *inf)
{
    if (inf->decompressor)
        libdeflate_free_decompressor(inf->decompressor);
    free(inf->raw);
    free(inf->row);
    memset(inf, 0, sizeof *inf);
}

uint32_t pb_tiff_tile_crc32(const void *bytes, size_t n)
{
    return libdeflate_crc32(0, bytes, n);
}
