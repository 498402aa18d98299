/* The Ptex file writer (ptex_writer.h): the byte layout of the published
 * format, written by our own code.
 *
 * Design: a face's blocks are compressed as soon as the face arrives and
 * appended to an unlinked spill file; only their offsets and 32-bit face
 * data headers stay in memory.  The final file needs the zipped face info
 * and constant data before any level data, and the reduction levels in an
 * order known only when every face is in (constant faces sort as 1x1), so
 * it is assembled at the end by copying the spilled blocks in file order.
 * Every size is known before the first byte is written, so the output is
 * written front to back without seeking (it may be a pipe or a temporary
 * that is renamed into place).
 *
 * Layout (all little-endian, packed): Header (64 bytes), ExtHeader (40),
 * zip(FaceInfo[nfaces], 20 bytes each), zip(constant pixels), LevelInfo
 * [nlevels] (16 bytes each), then per level zip(FaceDataHeader[n]) and the
 * n blocks, then zip(metadata records) and an 8-byte zero barrier.  A face
 * data header is blocksize | encoding << 30; encodings constant (the raw
 * pixel), zipped, diff-zipped (integers, after a running difference) and
 * tiled (tile res, the zipped tile header size and tile headers, then the
 * tiles).  Zipped blocks are complete zlib streams of the block's channels
 * one after another (planar: channel, then row, then column).
 */
#define _POSIX_C_SOURCE 200809L

#include "export/ptex_writer.h"

#include "core/texel.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zlib.h>

enum {
    HEADER_SIZE = 64,
    EXT_HEADER_SIZE = 40,
    FACE_INFO_SIZE = 20,
    LEVEL_INFO_SIZE = 16,
    ENC_CONSTANT = 0,
    ENC_ZIPPED = 1,
    ENC_DIFFZIPPED = 2,
    ENC_TILED = 3,
    TILE_BYTES = 65536, /* libPtex's target tile size (uncompressed) */
    MAX_LOG2 = 15       /* 32768 texels a side: Ptex's int8 log2 and 30-bit block sizes */
};

typedef struct block_rec {
    uint64_t pos; /* in the spill file */
    uint32_t fdh; /* face data header: size | encoding << 30 */
} block_rec;

typedef struct face_rec {
    uint8_t k;     /* log2 resolution */
    uint8_t flags; /* PB_PTEX_FLAG_* */
    uint8_t given; /* written once */
    uint8_t adjedges;
    int32_t adjfaces[4];
    size_t first_block; /* index into blocks; k - 0 ... stored levels */
    uint32_t block_count;
} face_rec;

struct pb_ptex_writer {
    uint32_t data_type, channels, face_count;
    int32_t alpha;
    size_t value_bytes, pixel_bytes;
    int zip_level;
    int spill_fd;
    uint64_t spill_pos;
    face_rec *faces;
    unsigned char *const_data;
    block_rec *blocks;
    size_t block_count, block_cap;
    unsigned char *meta; /* serialised records */
    size_t meta_size, meta_cap;
    unsigned char *scratch, *zip; /* deinterleave and deflate buffers */
    size_t scratch_cap, zip_cap;
    unsigned char *premult; /* a premultiplied copy of a level */
    size_t premult_cap;
};

uint32_t pb_ptex_data_type(pb_texture_data data)
{
    switch (data) {
    case PB_TEXTURE_UINT8:
        return PB_PTEX_DT_UINT8;
    case PB_TEXTURE_UINT16:
        return PB_PTEX_DT_UINT16;
    case PB_TEXTURE_FLOAT:
        return PB_PTEX_DT_FLOAT;
    case PB_TEXTURE_HALF:
        break;
    }
    return PB_PTEX_DT_HALF;
}

size_t pb_ptex_value_bytes(uint32_t t)
{
    return t == PB_PTEX_DT_UINT8 ? 1 : t == PB_PTEX_DT_FLOAT ? 4 : 2;
}

static void put16(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)v;
    p[1] = (unsigned char)(v >> 8);
}

static void put32(unsigned char *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

static void put64(unsigned char *p, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

static int grow(unsigned char **buf, size_t *cap, size_t need)
{
    if (need <= *cap)
        return 1;
    size_t n = *cap ? *cap : 4096;
    while (n < need)
        n *= 2;
    unsigned char *p = realloc(*buf, n);
    if (!p)
        return 0;
    *buf = p;
    *cap = n;
    return 1;
}

/* Half from float rounded as libPtex's PtexHalf rounds (half up, not to
 * even), so that premultiplied reductions hold what libPtex would store. */
static uint16_t ptex_half(float f)
{
    uint32_t i;
    memcpy(&i, &f, 4);
    if ((i & 0x7fffffffu) == 0)
        return 0;
    uint32_t sign = (i >> 16) & 0x8000u;
    int32_t exp = (int32_t)((i >> 23) & 0xff) - 112;
    if (exp >= 1 && exp <= 30)
        return (uint16_t)((sign | ((uint32_t)exp << 10)) + (((i & 0x7fffffu) + 0x1000u) >> 13));
    if (exp <= 0) {
        float a = f < 0 ? -f : f;
        return (uint16_t)(sign | (uint32_t)(int)((double)a * 1.6777216e7 + .5));
    }
    if (exp == 255 - 112)
        return (uint16_t)(sign | 0x7c00u | ((i & 0x7fffffu) >> 13));
    return (uint16_t)(sign | 0x7c00u);
}

/* Ptex's multalpha: every channel before the alpha times alpha / one. */
static void premultiply(const pb_ptex_writer *w, unsigned char *data, size_t pixels)
{
    const uint32_t a = (uint32_t)w->alpha;
    for (size_t p = 0; p < pixels; p++) {
        unsigned char *px = data + p * w->pixel_bytes;
        switch (w->data_type) {
        case PB_PTEX_DT_UINT8: {
            float av = (1.f / 255.f) * (float)px[a];
            for (uint32_t c = 0; c < a; c++)
                px[c] = (unsigned char)((float)px[c] * av);
            break;
        }
        case PB_PTEX_DT_UINT16: {
            uint16_t v;
            memcpy(&v, px + 2 * a, 2);
            float av = (1.f / 65535.f) * (float)v;
            for (uint32_t c = 0; c < a; c++) {
                memcpy(&v, px + 2 * c, 2);
                v = (uint16_t)((float)v * av);
                memcpy(px + 2 * c, &v, 2);
            }
            break;
        }
        case PB_PTEX_DT_HALF: {
            uint16_t h;
            memcpy(&h, px + 2 * a, 2);
            float av = pb_half_to_float(h);
            for (uint32_t c = 0; c < a; c++) {
                memcpy(&h, px + 2 * c, 2);
                h = ptex_half(pb_half_to_float(h) * av);
                memcpy(px + 2 * c, &h, 2);
            }
            break;
        }
        default: {
            float av, v;
            memcpy(&av, px + 4 * a, 4);
            for (uint32_t c = 0; c < a; c++) {
                memcpy(&v, px + 4 * c, 4);
                v *= av;
                memcpy(px + 4 * c, &v, 4);
            }
            break;
        }
        }
    }
}

/* Whether every pixel of a ures x vres window (row stride `stride` bytes)
 * equals its first. */
static int is_constant(const unsigned char *data, size_t stride, size_t ures, size_t vres,
                       size_t pixel_bytes)
{
    for (size_t v = 0; v < vres; v++)
        for (size_t u = 0; u < ures; u++)
            if (memcmp(data + v * stride + u * pixel_bytes, data, pixel_bytes) != 0)
                return 0;
    return 1;
}

static pb_result spill(pb_ptex_writer *w, const void *bytes, size_t size, pb_error *err)
{
    const unsigned char *p = bytes;
    size_t done = 0;
    while (done < size) {
        ssize_t n = pwrite(w->spill_fd, p + done, size - done, (off_t)(w->spill_pos + done));
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return pb_error_set(err, PB_ERR_IO, NULL, 0, "cannot write the Ptex spill file: %s",
                                n < 0 ? strerror(errno) : "short write");
        done += (size_t)n;
    }
    w->spill_pos += size;
    return PB_OK;
}

/* zlib stream of `size` bytes into w->zip; its length in *out_size. */
static pb_result deflate_block(pb_ptex_writer *w, const void *data, size_t size, size_t *out_size,
                               pb_error *err)
{
    uLongf bound = compressBound((uLong)size);
    if (!grow(&w->zip, &w->zip_cap, bound))
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory compressing a block");
    int z = compress2(w->zip, &bound, data, (uLong)size, w->zip_level);
    if (z != Z_OK)
        return pb_error_set(err, PB_ERR_INTERNAL, NULL, 0, "zlib compress2 failed (%d)", z);
    *out_size = bound;
    return PB_OK;
}

/* One untiled block of a ures x vres window: planar, delta-encoded for
 * integers, zipped, into w->zip; its header in *fdh. */
static pb_result encode_block(pb_ptex_writer *w, const unsigned char *data, size_t stride,
                              size_t ures, size_t vres, size_t *out_size, uint32_t *fdh,
                              pb_error *err)
{
    size_t vb = w->value_bytes, size = ures * vres * w->pixel_bytes;
    if (!grow(&w->scratch, &w->scratch_cap, size))
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory encoding a face");
    unsigned char *out = w->scratch;
    for (uint32_t c = 0; c < w->channels; c++)
        for (size_t v = 0; v < vres; v++)
            for (size_t u = 0; u < ures; u++, out += vb)
                memcpy(out, data + v * stride + u * w->pixel_bytes + c * vb, vb);
    int diff = w->data_type == PB_PTEX_DT_UINT8 || w->data_type == PB_PTEX_DT_UINT16;
    if (w->data_type == PB_PTEX_DT_UINT8) {
        unsigned char prev = 0;
        for (size_t i = 0; i < size; i++) {
            unsigned char cur = w->scratch[i];
            w->scratch[i] = (unsigned char)(cur - prev);
            prev = cur;
        }
    } else if (diff) {
        uint16_t prev = 0, cur;
        for (size_t i = 0; i < size; i += 2) {
            memcpy(&cur, w->scratch + i, 2);
            uint16_t d = (uint16_t)(cur - prev);
            memcpy(w->scratch + i, &d, 2);
            prev = cur;
        }
    }
    pb_result r = deflate_block(w, w->scratch, size, out_size, err);
    if (r == PB_OK)
        *fdh = (uint32_t)*out_size | (uint32_t)(diff ? ENC_DIFFZIPPED : ENC_ZIPPED) << 30;
    return r;
}

/* libPtex's tile size for a face: about TILE_BYTES per tile, as square as
 * the face allows; a face under twice that is one block. */
static uint32_t tile_log2(const pb_ptex_writer *w, uint32_t k, uint32_t *tu, uint32_t *tv)
{
    uint64_t bytes = ((uint64_t)1 << (2 * k)) * w->pixel_bytes;
    uint64_t q = bytes / TILE_BYTES;
    uint32_t ntiles = 0;
    while (q > 1) {
        q >>= 1;
        ntiles++;
    }
    uint32_t n = 2 * k - ntiles;
    *tu = (n + 1) / 2 < k ? (n + 1) / 2 : k;
    *tv = n - *tu < k ? n - *tu : k;
    return ntiles;
}

/* Face data of a 2^k square level (tiled when large) appended to the
 * spill file; its header in *fdh. */
static pb_result write_face_data(pb_ptex_writer *w, const unsigned char *data, uint32_t k,
                                 uint32_t *fdh, pb_error *err)
{
    size_t res = (size_t)1 << k, stride = res * w->pixel_bytes, zsize;
    uint32_t tu, tv;
    pb_result r;
    if (tile_log2(w, k, &tu, &tv) == 0) {
        if ((r = encode_block(w, data, stride, res, res, &zsize, fdh, err)) != PB_OK)
            return r;
        return spill(w, w->zip, zsize, err);
    }
    size_t tures = (size_t)1 << tu, tvres = (size_t)1 << tv;
    size_t ntu = res / tures, ntv = res / tvres, ntiles = ntu * ntv;
    uint32_t *tile_fdh = malloc(ntiles * 4);
    unsigned char *tiles = NULL;
    size_t tiles_size = 0, tiles_cap = 0;
    r = tile_fdh ? PB_OK
                 : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory tiling a face");
    for (size_t t = 0; r == PB_OK && t < ntiles; t++) {
        const unsigned char *tile =
            data + (t / ntu) * tvres * stride + (t % ntu) * tures * w->pixel_bytes;
        const unsigned char *bytes = tile;
        if (is_constant(tile, stride, tures, tvres, w->pixel_bytes)) {
            zsize = w->pixel_bytes;
            tile_fdh[t] = (uint32_t)zsize | (uint32_t)ENC_CONSTANT << 30;
        } else if ((r = encode_block(w, tile, stride, tures, tvres, &zsize, &tile_fdh[t], err)) ==
                   PB_OK) {
            bytes = w->zip; /* after encode_block, which may move it */
        } else {
            break;
        }
        if (!grow(&tiles, &tiles_cap, tiles_size + zsize)) {
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory tiling a face");
            break;
        }
        memcpy(tiles + tiles_size, bytes, zsize);
        tiles_size += zsize;
    }
    if (r == PB_OK) {
        unsigned char pre[6];
        for (size_t t = 0; t < ntiles; t++)
            put32((unsigned char *)&tile_fdh[t], tile_fdh[t]);
        r = deflate_block(w, tile_fdh, ntiles * 4, &zsize, err);
        if (r == PB_OK) {
            pre[0] = (unsigned char)tu;
            pre[1] = (unsigned char)tv;
            put32(pre + 2, (uint32_t)zsize);
            *fdh = (uint32_t)(6 + zsize + tiles_size) | (uint32_t)ENC_TILED << 30;
            if ((r = spill(w, pre, 6, err)) == PB_OK && (r = spill(w, w->zip, zsize, err)) == PB_OK)
                r = spill(w, tiles, tiles_size, err);
        }
    }
    free(tiles);
    free(tile_fdh);
    return r;
}

pb_result pb_ptex_writer_open(const char *spill_dir, pb_texture_data data, uint32_t channels,
                              int32_t alpha_channel, uint32_t face_count, int zip_level,
                              pb_ptex_writer **out, pb_error *err)
{
    *out = NULL;
    if (channels == 0 || channels > 255 || alpha_channel >= (int32_t)channels || face_count == 0 ||
        face_count > (1u << 30) || zip_level < 1 || zip_level > 9)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "Ptex writer: bad channels, alpha, face count or zip level");
    pb_ptex_writer *w = calloc(1, sizeof *w);
    if (!w)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    w->data_type = pb_ptex_data_type(data);
    w->channels = channels;
    w->alpha = alpha_channel;
    w->face_count = face_count;
    w->value_bytes = pb_ptex_value_bytes(w->data_type);
    w->pixel_bytes = w->value_bytes * channels;
    w->zip_level = zip_level;
    w->spill_fd = -1;
    w->faces = calloc(face_count, sizeof *w->faces);
    w->const_data = calloc(face_count, w->pixel_bytes);
    if (!w->faces || !w->const_data) {
        pb_ptex_writer_close(w);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory for %u Ptex faces",
                            face_count);
    }
    char path[4096];
    snprintf(path, sizeof path, "%s/.ptex-spill-XXXXXX", spill_dir);
    w->spill_fd = mkstemp(path);
    if (w->spill_fd < 0) {
        pb_result r = pb_error_set(err, PB_ERR_IO, spill_dir, 0,
                                   "cannot create a spill file here: %s", strerror(errno));
        pb_ptex_writer_close(w);
        return r;
    }
    unlink(path);
    for (uint32_t f = 0; f < face_count; f++) {
        w->faces[f].flags = PB_PTEX_FLAG_CONSTANT;
        for (int e = 0; e < 4; e++)
            w->faces[f].adjfaces[e] = -1;
    }
    *out = w;
    return PB_OK;
}

static pb_result take_face(pb_ptex_writer *w, uint32_t face, const pb_ptex_face_links *links,
                           pb_error *err)
{
    if (face >= w->face_count || w->faces[face].given)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "Ptex writer: face %u out of range or given twice", face);
    face_rec *f = &w->faces[face];
    f->given = 1;
    f->flags = links->subface ? PB_PTEX_FLAG_SUBFACE : 0;
    f->adjedges = 0;
    for (int e = 0; e < 4; e++) {
        f->adjfaces[e] = links->adjfaces[e];
        f->adjedges |= (uint8_t)((links->adjedges[e] & 3u) << (2 * e));
    }
    return PB_OK;
}

pb_result pb_ptex_writer_constant_face(pb_ptex_writer *w, uint32_t face,
                                       const pb_ptex_face_links *links, const void *pixel,
                                       pb_error *err)
{
    pb_result r = take_face(w, face, links, err);
    if (r != PB_OK)
        return r;
    w->faces[face].k = 0;
    w->faces[face].flags |= PB_PTEX_FLAG_CONSTANT;
    memcpy(w->const_data + (size_t)face * w->pixel_bytes, pixel, w->pixel_bytes);
    return PB_OK;
}

static int levels_constant(const pb_ptex_writer *w, uint32_t k, const void *const *levels)
{
    const unsigned char *first = levels[k];
    for (uint32_t j = 0; j < k; j++) {
        size_t res = (size_t)1 << (k - j);
        const unsigned char *l = levels[j];
        if (memcmp(l, first, w->pixel_bytes) != 0 ||
            !is_constant(l, res * w->pixel_bytes, res, res, w->pixel_bytes))
            return 0;
    }
    return 1;
}

pb_result pb_ptex_writer_face(pb_ptex_writer *w, uint32_t face, uint32_t k,
                              const pb_ptex_face_links *links, const void *const *levels,
                              pb_error *err)
{
    if (k > MAX_LOG2)
        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0, "Ptex face %u: 2^%u texels a side", face,
                            k);
    pb_result r = take_face(w, face, links, err);
    if (r != PB_OK)
        return r;
    face_rec *f = &w->faces[face];
    f->k = (uint8_t)k;
    memcpy(w->const_data + (size_t)face * w->pixel_bytes, levels[k], w->pixel_bytes);
    if (levels_constant(w, k, levels)) {
        f->flags |= PB_PTEX_FLAG_CONSTANT;
        return PB_OK;
    }
    /* level 0, then the reductions down to 2x2 (the 1x1 is the constant data) */
    uint32_t stored = k; /* levels 0 .. k-1 */
    if (w->block_count + stored > w->block_cap) {
        size_t cap = w->block_cap ? w->block_cap * 2 : 1024;
        while (cap < w->block_count + stored)
            cap *= 2;
        block_rec *b = realloc(w->blocks, cap * sizeof *b);
        if (!b)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
        w->blocks = b;
        w->block_cap = cap;
    }
    f->first_block = w->block_count;
    f->block_count = stored;
    for (uint32_t j = 0; j < stored; j++) {
        const unsigned char *data = levels[j];
        size_t pixels = (size_t)1 << (2 * (k - j));
        if (j > 0 && w->alpha >= 0) {
            if (!grow(&w->premult, &w->premult_cap, pixels * w->pixel_bytes))
                return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
            memcpy(w->premult, data, pixels * w->pixel_bytes);
            premultiply(w, w->premult, pixels);
            data = w->premult;
        }
        block_rec *b = &w->blocks[w->block_count++];
        b->pos = w->spill_pos;
        if ((r = write_face_data(w, data, k - j, &b->fdh, err)) != PB_OK)
            return r;
    }
    return PB_OK;
}

pb_result pb_ptex_writer_meta(pb_ptex_writer *w, const char *key, uint32_t meta_type,
                              const void *values, size_t count, pb_error *err)
{
    static const size_t sizes[] = {1, 1, 2, 4, 4, 8};
    size_t klen = strlen(key);
    if (klen == 0 || klen > 255 || meta_type > PB_PTEX_META_DOUBLE || count == 0 ||
        count > (SIZE_MAX / 8) || count * sizes[meta_type] > 0x3fffffffu)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "Ptex metadata '%s': bad key, type or size", key);
    size_t dsize = count * sizes[meta_type];
    if (!grow(&w->meta, &w->meta_cap, w->meta_size + 1 + klen + 1 + 1 + 4 + dsize))
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory for metadata");
    unsigned char *p = w->meta + w->meta_size;
    *p++ = (unsigned char)(klen + 1);
    memcpy(p, key, klen + 1);
    p += klen + 1;
    *p++ = (unsigned char)meta_type;
    put32(p, (uint32_t)dsize);
    p += 4;
    memcpy(p, values, dsize); /* little-endian hosts only (as the texture layer) */
    w->meta_size = (size_t)(p + dsize - w->meta);
    return PB_OK;
}

/* A copy of the zlib stream of `size` bytes (caller frees). */
static pb_result zip_copy(pb_ptex_writer *w, const void *data, size_t size, unsigned char **out,
                          size_t *out_size, pb_error *err)
{
    pb_result r = deflate_block(w, data, size, out_size, err);
    if (r != PB_OK)
        return r;
    *out = malloc(*out_size ? *out_size : 1);
    if (!*out)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    memcpy(*out, w->zip, *out_size);
    return PB_OK;
}

static pb_result write_all(int fd, const char *name, const void *bytes, size_t size, pb_error *err)
{
    const unsigned char *p = bytes;
    while (size > 0) {
        ssize_t n = write(fd, p, size);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return pb_error_set(err, PB_ERR_IO, name, 0, "cannot write: %s",
                                n < 0 ? strerror(errno) : "short write");
        p += n;
        size -= (size_t)n;
    }
    return PB_OK;
}

/* Copies `size` bytes at `pos` of the spill file to fd. */
static pb_result copy_spill(pb_ptex_writer *w, int fd, const char *name, uint64_t pos, size_t size,
                            pb_error *err)
{
    unsigned char buf[65536];
    while (size > 0) {
        size_t want = size < sizeof buf ? size : sizeof buf;
        ssize_t n = pread(w->spill_fd, buf, want, (off_t)pos);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return pb_error_set(err, PB_ERR_IO, NULL, 0, "cannot read the Ptex spill file: %s",
                                n < 0 ? strerror(errno) : "short read");
        pb_result r = write_all(fd, name, buf, (size_t)n, err);
        if (r != PB_OK)
            return r;
        pos += (uint64_t)n;
        size -= (size_t)n;
    }
    return PB_OK;
}

static uint32_t sort_key(const face_rec *f)
{
    return (f->flags & PB_PTEX_FLAG_CONSTANT) ? 1 : f->k;
}

typedef struct level_out {
    uint32_t faces;            /* stored in this level */
    unsigned char *header_zip; /* zip(FaceDataHeader[faces]) */
    size_t header_zip_size;
    uint64_t data_size; /* header zip plus blocks */
} level_out;

/* The face info and the constant data, zipped. */
static pb_result zip_face_tables(pb_ptex_writer *w, unsigned char **info_zip, size_t *info_size,
                                 unsigned char **const_zip, size_t *const_size, pb_error *err)
{
    unsigned char *info = malloc((size_t)w->face_count * FACE_INFO_SIZE);
    if (!info)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    for (uint32_t i = 0; i < w->face_count; i++) {
        const face_rec *f = &w->faces[i];
        unsigned char *p = info + (size_t)i * FACE_INFO_SIZE;
        p[0] = f->k;
        p[1] = f->k;
        p[2] = f->adjedges;
        p[3] = f->flags;
        for (int e = 0; e < 4; e++)
            put32(p + 4 + 4 * e, (uint32_t)f->adjfaces[e]);
    }
    pb_result r =
        zip_copy(w, info, (size_t)w->face_count * FACE_INFO_SIZE, info_zip, info_size, err);
    free(info);
    if (r == PB_OK)
        r = zip_copy(w, w->const_data, (size_t)w->face_count * w->pixel_bytes, const_zip,
                     const_size, err);
    return r;
}

/* The levels' face lists: level 0 every face in face order, level l >= 1
 * the faces of resolution >= 2^(l+1) that are not constant, in reduction
 * order (`order`). */
static pb_result build_levels(pb_ptex_writer *w, const uint32_t *order, level_out *levels,
                              uint32_t level_count, pb_error *err)
{
    uint32_t *fdh = malloc((size_t)w->face_count * 4);
    if (!fdh)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    pb_result r = PB_OK;
    for (uint32_t l = 0; r == PB_OK && l < level_count; l++) {
        level_out *lv = &levels[l];
        lv->faces = 0;
        lv->data_size = 0;
        for (uint32_t i = 0; i < w->face_count; i++) {
            const face_rec *f = &w->faces[l == 0 ? i : order[i]];
            uint32_t h = 0;
            if (l > 0 && sort_key(f) < l + 1)
                break;
            if (!(f->flags & PB_PTEX_FLAG_CONSTANT))
                h = w->blocks[f->first_block + l].fdh;
            put32((unsigned char *)&fdh[lv->faces++], h);
            lv->data_size += h & 0x3fffffffu;
        }
        r = zip_copy(w, fdh, (size_t)lv->faces * 4, &lv->header_zip, &lv->header_zip_size, err);
        lv->data_size += lv->header_zip_size;
    }
    free(fdh);
    return r;
}

static pb_result write_levels(pb_ptex_writer *w, int fd, const char *name, const uint32_t *order,
                              const level_out *levels, uint32_t level_count, pb_error *err)
{
    pb_result r = PB_OK;
    for (uint32_t l = 0; r == PB_OK && l < level_count; l++) {
        r = write_all(fd, name, levels[l].header_zip, levels[l].header_zip_size, err);
        for (uint32_t i = 0; r == PB_OK && i < levels[l].faces; i++) {
            const face_rec *f = &w->faces[l == 0 ? i : order[i]];
            if (f->flags & PB_PTEX_FLAG_CONSTANT)
                continue;
            const block_rec *b = &w->blocks[f->first_block + l];
            r = copy_spill(w, fd, name, b->pos, b->fdh & 0x3fffffffu, err);
        }
    }
    return r;
}

pb_result pb_ptex_writer_finish(pb_ptex_writer *w, int fd, const char *name, uint64_t *out_bytes,
                                pb_error *err)
{
    uint32_t n = w->face_count, max_k = 0;
    uint32_t *order = malloc((size_t)n * 4);
    level_out levels[MAX_LOG2 + 1];
    memset(levels, 0, sizeof levels);
    unsigned char *info_zip = NULL, *const_zip = NULL, *meta_zip = NULL;
    size_t info_size = 0, const_size = 0, meta_zip_size = 0;
    if (!order)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    /* Ptex's reduction order: a stable sort by resolution, largest first */
    size_t next = 0;
    for (int key = MAX_LOG2; key >= 0; key--)
        for (uint32_t i = 0; i < n; i++)
            if (sort_key(&w->faces[i]) == (uint32_t)key)
                order[next++] = i;
    for (uint32_t i = 0; i < n; i++)
        if (!(w->faces[i].flags & PB_PTEX_FLAG_CONSTANT) && w->faces[i].k > max_k)
            max_k = w->faces[i].k;
    uint32_t level_count = max_k > 1 ? max_k : 1;
    pb_result r = zip_face_tables(w, &info_zip, &info_size, &const_zip, &const_size, err);
    if (r == PB_OK)
        r = build_levels(w, order, levels, level_count, err);
    if (r == PB_OK && w->meta_size > 0)
        r = zip_copy(w, w->meta, w->meta_size, &meta_zip, &meta_zip_size, err);
    if (r == PB_OK) {
        unsigned char head[HEADER_SIZE + EXT_HEADER_SIZE], info[LEVEL_INFO_SIZE * (MAX_LOG2 + 1)];
        uint64_t level_bytes = 0;
        for (uint32_t l = 0; l < level_count; l++) {
            unsigned char *p = info + LEVEL_INFO_SIZE * l;
            put64(p, levels[l].data_size);
            put32(p + 8, (uint32_t)levels[l].header_zip_size);
            put32(p + 12, levels[l].faces);
            level_bytes += levels[l].data_size;
        }
        uint64_t total = HEADER_SIZE + EXT_HEADER_SIZE + info_size + const_size +
                         (uint64_t)LEVEL_INFO_SIZE * level_count + level_bytes + meta_zip_size + 8;
        memset(head, 0, sizeof head);
        put32(head, 'P' | ('t' << 8) | ('e' << 16) | ((uint32_t)'x' << 24));
        put32(head + 4, 1); /* major version */
        put32(head + 8, 1); /* mesh type quad */
        put32(head + 12, w->data_type);
        put32(head + 16, (uint32_t)w->alpha);
        put16(head + 20, w->channels);
        put16(head + 22, level_count);
        put32(head + 24, n);
        put32(head + 28, EXT_HEADER_SIZE);
        put32(head + 32, (uint32_t)info_size);
        put32(head + 36, (uint32_t)const_size);
        put32(head + 40, LEVEL_INFO_SIZE * level_count);
        put32(head + 44, 4); /* minor version (Ptex 2.4 files) */
        put64(head + 48, level_bytes);
        put32(head + 56, (uint32_t)meta_zip_size);
        put32(head + 60, (uint32_t)w->meta_size);
        /* extended header: border modes clamp, edge filter none, no large
         * metadata, no edits; edit data would start at the end */
        put64(head + HEADER_SIZE + 32, total);
        static const unsigned char barrier[8];
        if ((r = write_all(fd, name, head, sizeof head, err)) == PB_OK &&
            (r = write_all(fd, name, info_zip, info_size, err)) == PB_OK &&
            (r = write_all(fd, name, const_zip, const_size, err)) == PB_OK &&
            (r = write_all(fd, name, info, LEVEL_INFO_SIZE * level_count, err)) == PB_OK &&
            (r = write_levels(w, fd, name, order, levels, level_count, err)) == PB_OK &&
            (r = write_all(fd, name, meta_zip, meta_zip_size, err)) == PB_OK)
            r = write_all(fd, name, barrier, sizeof barrier, err);
        if (r == PB_OK && out_bytes)
            *out_bytes = total;
    }
    for (uint32_t l = 0; l <= MAX_LOG2; l++)
        free(levels[l].header_zip);
    free(order);
    free(info_zip);
    free(const_zip);
    free(meta_zip);
    return r;
}

size_t pb_ptex_writer_constant_faces(const pb_ptex_writer *w)
{
    size_t n = 0;
    for (uint32_t i = 0; i < w->face_count; i++)
        n += w->faces[i].given && (w->faces[i].flags & PB_PTEX_FLAG_CONSTANT);
    return n;
}

void pb_ptex_writer_close(pb_ptex_writer *w)
{
    if (!w)
        return;
    if (w->spill_fd >= 0)
        close(w->spill_fd);
    free(w->faces);
    free(w->const_data);
    free(w->blocks);
    free(w->meta);
    free(w->scratch);
    free(w->zip);
    free(w->premult);
    free(w);
}
