/* Texture files, the TIFF back end (libtiff 4.5): the ".tx" convention, and
 * the writer.
 *
 * What maketx writes and OpenImageIO's TextureSystem expects of a mipmap
 * (docs/texture-files.md): one top-level directory per level, finest first,
 * each tiled with the same tile size, contiguous channels, deflate with the
 * floating-point predictor (horizontal for integers), and the Pixar
 * texture-format tag 33302 = "Plain Texture" (with wrap modes and fovcot,
 * as maketx writes them) on every level; without that tag OpenImageIO sees
 * independent subimages, which is exactly what the SUBIMAGES layout wants.
 * TIFF has no channel names, so the names, our format name and version,
 * the layout and the user metadata go into the ImageDescription tag of the
 * first directory as JSON.  Software is "paintbake <version>": never
 * "maketx" or "OpenImageIO", so OpenImageIO does not trust (or expect) the
 * constant-colour and SHA-1 hints maketx writes.  No DateTime, so a file's
 * bytes depend on its contents only.  Files whose raw size could pass
 * 2 GiB are written as BigTIFF, which OpenImageIO reads.
 *
 * Errors go through per-handle libtiff handlers into the back end's state
 * (no global handler is installed).  Reading is in texture_tiff_read.c;
 * this file holds the back end's table (texture_backend.h).
 *
 * Integrity: deflate has no checksum libtiff verifies (a tile with flipped
 * bytes was seen to decode without an error), so every directory's
 * ImageDescription carries "tile_crc32": the CRC-32 of each tile's
 * uncompressed bytes as handed to libtiff (row-major tiles, 8 hex digits
 * each).  Directory 0's is a key of the main JSON description; the others
 * hold {"tile_crc32": "..."} alone.  The tag is set after the tiles of a
 * directory are written (ImageDescription may change while writing) and
 * before the directory is. */
#define _POSIX_C_SOURCE 200809L
#include "texture/texture_tiff.h"

#include "core/checked.h"
#include "core/names.h"
#include "core/tiff_io.h"
#include "texture/texture_copy.h"
#include "texture/texture_integrity.h"
#include "texture/texture_levels.h"
#include "texture/texture_meta.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <tiffio.h>
#include <unistd.h>
#include <zlib.h>

/* ---- writing ---- */

typedef struct tiff_writer {
    TIFF *tif;
    pb_tiff_state st;
    char *description;
    unsigned char *tile;
    size_t tile_bytes;
    char *crc_text; /* this directory's checksums, hex */
    size_t crc_length, crc_capacity;
    pb_texture_raw_tile raw; /* a tile copied from an older file */
} tiff_writer;

static pb_result tiff_check_data(const char *path, pb_texture_data data, pb_error *err)
{
    (void)path, (void)data, (void)err;
    return PB_OK; /* half, float, uint8 and uint16 all are TIFF sample formats */
}

static pb_result tiff_check_compression(const char *path, pb_texture_compression c, pb_error *err)
{
    if (c != PB_TEXTURE_COMPRESSION_NONE && c != PB_TEXTURE_COMPRESSION_ZIP)
        return pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0,
                            "TIFF textures take compression none or zip (deflate with a "
                            "predictor); zips, rle and piz exist only for OpenEXR");
    return PB_OK;
}

/* A mipmap holds the levels the caller supplies, as maketx writes them. */
static size_t tiff_total_levels(size_t supplied, size_t full)
{
    (void)full;
    return supplied;
}

static pb_result tiff_begin(pb_texture_writer *w, const pb_texture_meta *meta, size_t meta_count,
                            pb_error *err)
{
    tiff_writer *tw = calloc(1, sizeof *tw);
    if (tw == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    w->backend = tw;
    size_t bytes = pb_texture_data_bytes(w->data);
    tw->tile_bytes = (size_t)w->tile_width * w->tile_height * w->channel_count * bytes;
    tw->tile = malloc(tw->tile_bytes);
    tw->description = pb_texture_describe_json(w, meta, meta_count);
    if (tw->tile == NULL || tw->description == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    /* The raw size, as a bound on what deflate writes (plus directories). */
    uint64_t raw = 0;
    for (size_t j = 0; j < w->total_count; j++)
        raw += (uint64_t)w->sizes[j].width * w->sizes[j].height * w->channel_count * bytes;
    raw += strlen(tw->description);
    const char *mode = raw > ((uint64_t)2 << 30) ? "w8" : "w";
    /* libtiff closes its descriptor: it gets a copy of the temporary's */
    int fd = pb_atomic_file_dup(&w->file, err);
    if (fd < 0)
        return PB_ERR_IO;
    errno = 0;
    tw->tif = pb_tiff_fdopen(fd, w->path, mode, &tw->st, 0);
    if (tw->tif == NULL) {
        close(fd);
        return pb_tiff_failure(err, w->path, &tw->st, PB_ERR_IO, "cannot start the TIFF file",
                               "writing the TIFF");
    }
    return PB_OK;
}

/* The tile whose first texel is `pixels` (rows `row_values` floats
 * apart), `part` of it inside the level, packed as stored, zero-padded. */
static void pack_tile(const pb_texture_writer *w, const float *pixels, size_t row_values,
                      pb_texture_size part, unsigned char *tile)
{
    uint32_t nc = w->channel_count, tw = w->tile_width, th = w->tile_height;
    size_t bytes = pb_texture_data_bytes(w->data);
    memset(tile, 0, (size_t)tw * th * nc * bytes);
    const uint32_t cw = part.width, ch = part.height;
    for (uint32_t y = 0; y < ch; y++) {
        const float *src = pixels + (size_t)y * row_values;
        size_t n = (size_t)cw * nc, row = (size_t)y * tw * nc;
        switch (w->data) {
        case PB_TEXTURE_FLOAT:
            memcpy(tile + row * 4, src, n * 4);
            break;
        case PB_TEXTURE_HALF: {
            uint16_t *dst = (uint16_t *)(void *)tile + row;
            for (size_t i = 0; i < n; i++)
                dst[i] = pb_float_to_half(src[i]);
            break;
        }
        case PB_TEXTURE_UINT16: {
            uint16_t *dst = (uint16_t *)(void *)tile + row;
            for (size_t i = 0; i < n; i++)
                dst[i] = (uint16_t)pb_texture_quantize_uint(src[i], 65535u);
            break;
        }
        case PB_TEXTURE_UINT8: {
            unsigned char *dst = tile + row;
            for (size_t i = 0; i < n; i++)
                dst[i] = (unsigned char)pb_texture_quantize_uint(src[i], 255u);
            break;
        }
        }
    }
}

/* Tile i of the level, (tx, ty) at texel (x, y): packed and encoded by
 * libtiff, or its stored bytes taken from `copy`.  Either way its
 * checksum (of the uncompressed bytes) is appended. */
static pb_result write_tile(pb_texture_writer *w, size_t level, const float *pixels,
                            const pb_texture_copy *copy, uint32_t tx, uint32_t ty, pb_error *err)
{
    tiff_writer *tw = w->backend;
    const uint32_t x = tx * w->tile_width, y = ty * w->tile_height;
    const uint32_t tiles_x = (w->sizes[level].width + w->tile_width - 1) / w->tile_width;
    const uint32_t index = TIFFComputeTile(tw->tif, x, y, 0, 0);
    uint32_t crc = 0;
    tmsize_t wrote = 0;
    if (pb_texture_copy_takes(copy, (size_t)ty * tiles_x + tx)) {
        pb_result r = pb_texture_copy_fetch(copy, tx, ty, &tw->raw, &crc, err);
        if (r != PB_OK)
            return r;
        wrote = TIFFWriteRawTile(tw->tif, index, tw->raw.bytes, (tmsize_t)tw->raw.size);
    } else {
        const pb_texture_size s = w->sizes[level];
        pack_tile(w, pixels + ((size_t)y * s.width + x) * w->channel_count,
                  (size_t)s.width * w->channel_count,
                  pb_texture_tile_extent(s, w->tile_width, w->tile_height, x, y), tw->tile);
        /* before the write: libtiff may encode in place */
        crc = (uint32_t)crc32(0L, tw->tile, (uInt)tw->tile_bytes);
        /* libtiff 4.5's predictor goes on, writing a tile that decodes
         * to other values, when its buffer cannot be allocated: errno is
         * the only sign */
        errno = 0;
        wrote = TIFFWriteEncodedTile(tw->tif, index, tw->tile, (tmsize_t)tw->tile_bytes);
        if (errno == ENOMEM)
            wrote = -1;
    }
    if (!pb_texture_crc_append(&tw->crc_text, &tw->crc_length, &tw->crc_capacity, crc))
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    if (wrote < 0) {
        const pb_result r = pb_tiff_failure(err, w->path, &tw->st, PB_ERR_IO,
                                            "cannot write a TIFF tile", "writing the TIFF");
        pb_error_set_where(err, "tile (%u, %u), level %zu", tx, ty, level);
        return r;
    }
    return PB_OK;
}

/* The tags of level `level`'s directory, on the file or an encoder's
 * scratch handle alike (the encoding of a tile follows from them). */
static pb_result set_level_tags(const pb_texture_writer *w, TIFF *tif, pb_tiff_state *st,
                                size_t level, pb_error *err)
{
    pb_texture_size s = w->sizes[level];
    uint32_t nc = w->channel_count;
    bool fp = w->data == PB_TEXTURE_HALF || w->data == PB_TEXTURE_FLOAT;
    bool mip = w->layout == PB_TEXTURE_LAYOUT_MIPMAP;
    uint16_t base = nc >= 3 ? 3 : 1, extra = (uint16_t)(nc - base);
    uint16_t extra_types[PB_TEXTURE_MAX_CHANNELS];
    for (uint16_t i = 0; i < extra; i++)
        extra_types[i] = EXTRASAMPLE_UNSPECIFIED;
    char software[64];
    snprintf(software, sizeof software, "paintbake %s", pb_version_string());
    st->has_error = 0;
    errno = 0; /* some of libtiff's failed allocations say so only through errno */
    int ok = pb_tiff_set_field(tif, st, TIFFTAG_IMAGEWIDTH, s.width) &&
             pb_tiff_set_field(tif, st, TIFFTAG_IMAGELENGTH, s.height) &&
             pb_tiff_set_field(tif, st, TIFFTAG_TILEWIDTH, w->tile_width) &&
             pb_tiff_set_field(tif, st, TIFFTAG_TILELENGTH, w->tile_height) &&
             pb_tiff_set_field(tif, st, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)nc) &&
             pb_tiff_set_field(tif, st, TIFFTAG_BITSPERSAMPLE,
                               (uint16_t)(8 * pb_texture_data_bytes(w->data))) &&
             pb_tiff_set_field(tif, st, TIFFTAG_SAMPLEFORMAT,
                               fp ? SAMPLEFORMAT_IEEEFP : SAMPLEFORMAT_UINT) &&
             pb_tiff_set_field(tif, st, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG) &&
             pb_tiff_set_field(tif, st, TIFFTAG_PHOTOMETRIC,
                               nc >= 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK) &&
             pb_tiff_set_field(tif, st, TIFFTAG_ORIENTATION, ORIENTATION_TOPLEFT) &&
             pb_tiff_set_field(tif, st, TIFFTAG_SOFTWARE, software);
    if (ok && extra)
        ok = pb_tiff_set_field(tif, st, TIFFTAG_EXTRASAMPLES, extra, extra_types);
    if (ok && w->compression == PB_TEXTURE_COMPRESSION_ZIP)
        ok = pb_tiff_set_field(tif, st, TIFFTAG_COMPRESSION, COMPRESSION_ADOBE_DEFLATE) &&
             pb_tiff_set_field(tif, st, TIFFTAG_PREDICTOR,
                               fp ? PREDICTOR_FLOATINGPOINT : PREDICTOR_HORIZONTAL) &&
             pb_tiff_set_field(tif, st, TIFFTAG_ZIPQUALITY, w->zip_level);
    else if (ok)
        ok = pb_tiff_set_field(tif, st, TIFFTAG_COMPRESSION, COMPRESSION_NONE);
    if (ok && mip)
        ok = pb_tiff_set_field(tif, st, TIFFTAG_PIXAR_TEXTUREFORMAT, "Plain Texture") &&
             pb_tiff_set_field(tif, st, TIFFTAG_PIXAR_WRAPMODES, "black,black") &&
             pb_tiff_set_field(tif, st, TIFFTAG_PIXAR_FOVCOT,
                               (float)w->sizes[0].width / (float)w->sizes[0].height);
    if (!ok) {
        const pb_result r = pb_tiff_failure(err, w->path, st, PB_ERR_INTERNAL,
                                            "libtiff refused a tag", "writing the TIFF");
        pb_error_set_where(err, "level %zu", level);
        return r;
    }
    return PB_OK;
}

static pb_result tiff_write_level(pb_texture_writer *w, size_t level, const float *pixels,
                                  const pb_texture_copy *copy, pb_error *err)
{
    tiff_writer *tw = w->backend;
    TIFF *tif = tw->tif;
    pb_texture_size s = w->sizes[level];
    pb_result tags = set_level_tags(w, tif, &tw->st, level, err);
    if (tags != PB_OK)
        return tags;
    uint32_t tiles_x = (s.width + w->tile_width - 1) / w->tile_width;
    uint32_t tiles_y = (s.height + w->tile_height - 1) / w->tile_height;
    tw->crc_length = 0;
    for (uint32_t ty = 0; ty < tiles_y; ty++)
        for (uint32_t tx = 0; tx < tiles_x; tx++) {
            pb_result r = write_tile(w, level, pixels, copy, tx, ty, err);
            if (r != PB_OK)
                return r;
        }
    /* the description, now that the checksums are known */
    char *description = NULL;
    if (level == 0) {
        /* the main JSON ends with '}': the checksums become its last key */
        size_t n = strlen(tw->description);
        description = malloc(n + tw->crc_length + 32);
        if (description)
            snprintf(description, n + tw->crc_length + 32, "%.*s,\"%s\":\"%.*s\"}", (int)(n - 1),
                     tw->description, PB_TEXTURE_CRC_KEY, (int)tw->crc_length,
                     tw->crc_text ? tw->crc_text : "");
    } else {
        description = malloc(tw->crc_length + 32);
        if (description)
            snprintf(description, tw->crc_length + 32, "{\"%s\":\"%.*s\"}", PB_TEXTURE_CRC_KEY,
                     (int)tw->crc_length, tw->crc_text ? tw->crc_text : "");
    }
    if (description == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    int ok = pb_tiff_set_field(tif, &tw->st, TIFFTAG_IMAGEDESCRIPTION, description);
    free(description);
    if (!ok) {
        const pb_result r = pb_tiff_failure(err, w->path, &tw->st, PB_ERR_INTERNAL,
                                            "libtiff refused the description", "writing the TIFF");
        pb_error_set_where(err, "level %zu", level);
        return r;
    }
    if (!pb_tiff_write_directory(tif, &tw->st)) {
        const pb_result r = pb_tiff_failure(err, w->path, &tw->st, PB_ERR_IO,
                                            "cannot write a TIFF directory", "writing the TIFF");
        pb_error_set_where(err, "level %zu", level);
        return r;
    }
    return PB_OK;
}

/* Completes the file when `commit` (the atomic file syncs it), and always
 * frees the writer's state; libtiff closes its copy of the descriptor. */
static pb_result tiff_end(pb_texture_writer *w, bool commit, pb_error *err)
{
    tiff_writer *tw = w->backend;
    pb_result r = PB_OK;
    if (tw == NULL)
        return PB_OK;
    if (tw->tif) {
        tw->st.has_error = 0;
        errno = 0;
        if (commit && (!pb_tiff_flush(tw->tif, &tw->st) || tw->st.has_error))
            r = pb_tiff_failure(err, w->path, &tw->st, PB_ERR_IO, "cannot complete the TIFF file",
                                "writing the TIFF");
        pb_tiff_close(tw->tif, &tw->st);
        if (commit && r == PB_OK && tw->st.has_error)
            r = pb_tiff_failure(err, w->path, &tw->st, PB_ERR_IO, "closing the TIFF file failed",
                                "writing the TIFF");
    }
    free(tw->tile);
    free(tw->description);
    free(tw->crc_text);
    free(tw->raw.bytes);
    free(tw);
    w->backend = NULL;
    return r;
}

static pb_result tiff_finish(pb_texture_writer *w, pb_error *err)
{
    return tiff_end(w, true, err);
}

static void tiff_abandon(pb_texture_writer *w)
{
    (void)tiff_end(w, false, NULL);
}

/* ---- tiles encoded apart ---- */

/* What libtiff writes into an encoder's scratch handle: nothing is kept
 * but the bytes written while `capture` is set (one tile's, written in one
 * run from where libtiff puts it, at the end or over the handle's earlier
 * tile of that index), and the offsets libtiff sees. */
typedef struct tiff_sink {
    pb_texture_raw_tile bytes;
    uint64_t at, end;
    bool capture, failed;
} tiff_sink;

/* One scratch handle per level, each with that level's tags, made on
 * its first tile, and each with its own libtiff state: a handle that
 * broke (core/tiff_io.h) is only dropped, and a state shared with the
 * others would have their closes skipped too, leaking them. */
typedef struct tiff_encoder {
    tiff_sink sink;
    pb_tiff_state *states; /* per level */
    TIFF **tifs;           /* per level, or NULL */
    unsigned char *tile;
    size_t tile_bytes;
} tiff_encoder;

static tmsize_t sink_read(thandle_t h, void *buffer, tmsize_t size)
{
    (void)h, (void)buffer, (void)size;
    return 0;
}

static tmsize_t sink_write(thandle_t h, void *buffer, tmsize_t size)
{
    tiff_sink *sink = h;
    if (size < 0)
        return -1;
    if (sink->capture) {
        if (!pb_texture_raw_reserve(&sink->bytes, sink->bytes.size + (size_t)size)) {
            sink->failed = true;
            return -1;
        }
        memcpy(sink->bytes.bytes + sink->bytes.size, buffer, (size_t)size);
        sink->bytes.size += (size_t)size;
    }
    sink->at += (uint64_t)size;
    sink->end = sink->at > sink->end ? sink->at : sink->end;
    return size;
}

static toff_t sink_seek(thandle_t h, toff_t offset, int whence)
{
    tiff_sink *sink = h;
    sink->at = whence == SEEK_END   ? sink->end + offset
               : whence == SEEK_CUR ? sink->at + offset
                                    : offset;
    return sink->at;
}

static int sink_close(thandle_t h)
{
    (void)h;
    return 0;
}

static toff_t sink_size(thandle_t h)
{
    return ((tiff_sink *)h)->end;
}

static int sink_map(thandle_t h, void **base, toff_t *size)
{
    (void)h, (void)base, (void)size;
    return 0;
}

static void sink_unmap(thandle_t h, void *base, toff_t size)
{
    (void)h, (void)base, (void)size;
}

static pb_result tiff_encode_open(pb_texture_writer *w, pb_error *err)
{
    tiff_encoder *te = calloc(1, sizeof *te);
    if (te == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    w->backend = te;
    te->tile_bytes =
        (size_t)w->tile_width * w->tile_height * w->channel_count * pb_texture_data_bytes(w->data);
    te->tile = malloc(te->tile_bytes);
    te->tifs = pb_calloc_array(w->total_count, sizeof(TIFF *));
    te->states = pb_calloc_array(w->total_count, sizeof *te->states);
    if (te->tile == NULL || te->tifs == NULL || te->states == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    for (size_t j = 0; j < w->total_count; j++)
        te->states[j].fd = -1; /* the scratch handles write to the sink, no descriptor */
    return PB_OK;
}

/* The level's scratch handle in *out, made on its first tile. */
static pb_result scratch_handle(pb_texture_writer *w, tiff_encoder *te, size_t level, TIFF **out,
                                pb_error *err)
{
    *out = te->tifs[level];
    if (*out)
        return PB_OK;
    pb_tiff_state *st = &te->states[level];
    TIFFOpenOptions *opts = pb_tiff_options(st, 0);
    if (opts == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    te->sink.capture = false;
    st->has_error = 0;
    errno = 0; /* libtiff's "Out of memory (TIFF structure)" is an allocation failure */
    TIFF *tif = TIFFClientOpenExt(w->path, "w", &te->sink, sink_read, sink_write, sink_seek,
                                  sink_close, sink_size, sink_map, sink_unmap, opts);
    TIFFOpenOptionsFree(opts);
    if (tif == NULL)
        return pb_tiff_failure(err, w->path, st, PB_ERR_INTERNAL,
                               "cannot start a TIFF tile encoder", "starting a TIFF tile encoder");
    const pb_result r = set_level_tags(w, tif, st, level, err);
    if (r != PB_OK) {
        pb_tiff_close(tif, st);
        return r;
    }
    te->tifs[level] = *out = tif;
    return PB_OK;
}

static pb_result tiff_encode_tile(pb_texture_writer *w, size_t level, uint32_t tx, uint32_t ty,
                                  const float *pixels, size_t row_values, pb_texture_raw_tile *out,
                                  uint32_t *crc, pb_error *err)
{
    tiff_encoder *te = w->backend;
    TIFF *tif = NULL;
    const pb_result made = scratch_handle(w, te, level, &tif, err);
    if (made != PB_OK)
        return made;
    pb_tiff_state *st = &te->states[level];
    const uint32_t x = tx * w->tile_width, y = ty * w->tile_height;
    pack_tile(w, pixels, row_values,
              pb_texture_tile_extent(w->sizes[level], w->tile_width, w->tile_height, x, y),
              te->tile);
    *crc = (uint32_t)crc32(0L, te->tile, (uInt)te->tile_bytes);
    const uint32_t index = TIFFComputeTile(tif, x, y, 0, 0);
    te->sink.bytes.size = 0;
    te->sink.capture = true;
    st->has_error = 0;
    errno = 0; /* the predictor's failed allocation shows only here (write_tile) */
    tmsize_t wrote = TIFFWriteEncodedTile(tif, index, te->tile, (tmsize_t)te->tile_bytes);
    te->sink.capture = false;
    if (te->sink.failed || errno == ENOMEM)
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    /* flushed whole: what the directory would record is what was caught */
    if (wrote < 0 || TIFFGetStrileByteCount(tif, index) != te->sink.bytes.size) {
        pb_error_set(err, PB_ERR_INTERNAL, w->path, 0, "cannot encode a TIFF tile: %s",
                     pb_tiff_message(st));
        pb_error_set_where(err, "tile (%u, %u), level %zu", tx, ty, level);
        return PB_ERR_INTERNAL;
    }
    if (!pb_texture_raw_reserve(out, te->sink.bytes.size))
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    memcpy(out->bytes, te->sink.bytes.bytes, te->sink.bytes.size);
    out->size = te->sink.bytes.size;
    return PB_OK;
}

static void tiff_encode_close(pb_texture_writer *w)
{
    tiff_encoder *te = w->backend;
    if (te == NULL)
        return;
    for (size_t j = 0; te->tifs && te->states && j < w->total_count; j++)
        if (te->tifs[j])
            pb_tiff_close(te->tifs[j], &te->states[j]); /* its directory goes to the sink */
    free(te->tifs);
    free(te->states);
    free(te->tile);
    free(te->sink.bytes.bytes);
    free(te);
    w->backend = NULL;
}

const pb_texture_backend pb_texture_tiff_backend = {
    .format = PB_TEXTURE_TIFF,
    .kind = "TIFF file",
    .is_magic = pb_tiff_is_magic,
    .check_data = tiff_check_data,
    .check_compression = tiff_check_compression,
    .total_levels = tiff_total_levels,
    .begin = tiff_begin,
    .write_level = tiff_write_level,
    .finish = tiff_finish,
    .abandon = tiff_abandon,
    .encode_open = tiff_encode_open,
    .encode_tile = tiff_encode_tile,
    .encode_close = tiff_encode_close,
    .open = pb_texture_tiff_open,
    .read_tile = pb_texture_tiff_read_tile,
    .read_tile_native = pb_texture_tiff_read_tile_native,
    .read_raw = pb_texture_tiff_read_raw,
    .release = pb_texture_tiff_release,
    .reopen = pb_texture_tiff_reopen,
    .close = pb_texture_tiff_close,
};
