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

static void pack_tile(const pb_texture_writer *w, const float *pixels, pb_texture_size s,
                      uint32_t x0, uint32_t y0, unsigned char *tile)
{
    uint32_t nc = w->channel_count, tw = w->tile_width, th = w->tile_height;
    size_t bytes = pb_texture_data_bytes(w->data);
    memset(tile, 0, (size_t)tw * th * nc * bytes);
    const pb_texture_size part = pb_texture_tile_extent(s, tw, th, x0, y0);
    const uint32_t cw = part.width, ch = part.height;
    for (uint32_t y = 0; y < ch; y++) {
        const float *src = pixels + ((size_t)(y0 + y) * s.width + x0) * nc;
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
 * libtiff, or its stored bytes copied from the older file.  Either way
 * its checksum (of the uncompressed bytes) is appended. */
static pb_result write_tile(pb_texture_writer *w, size_t level, const float *pixels,
                            const pb_texture_copy *copy, uint32_t tx, uint32_t ty, pb_error *err)
{
    tiff_writer *tw = w->backend;
    const uint32_t x = tx * w->tile_width, y = ty * w->tile_height;
    const uint32_t tiles_x = (w->sizes[level].width + w->tile_width - 1) / w->tile_width;
    const uint32_t index = TIFFComputeTile(tw->tif, x, y, 0, 0);
    uint32_t crc = 0;
    tmsize_t wrote = 0;
    if (copy && copy->tiles[(size_t)ty * tiles_x + tx]) {
        pb_result r = copy->old->ops->read_raw(copy->old, copy->level, tx, ty, &tw->raw, err);
        if (r != PB_OK)
            return r;
        crc = pb_texture_copy_crc(copy, tx, ty);
        wrote = TIFFWriteRawTile(tw->tif, index, tw->raw.bytes, (tmsize_t)tw->raw.size);
    } else {
        pack_tile(w, pixels, w->sizes[level], x, y, tw->tile);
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

static pb_result tiff_write_level(pb_texture_writer *w, size_t level, const float *pixels,
                                  const pb_texture_copy *copy, pb_error *err)
{
    tiff_writer *tw = w->backend;
    TIFF *tif = tw->tif;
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
    tw->st.has_error = 0;
    errno = 0; /* some of libtiff's failed allocations say so only through errno */
    int ok = pb_tiff_set_field(tif, &tw->st, TIFFTAG_IMAGEWIDTH, s.width) &&
             pb_tiff_set_field(tif, &tw->st, TIFFTAG_IMAGELENGTH, s.height) &&
             pb_tiff_set_field(tif, &tw->st, TIFFTAG_TILEWIDTH, w->tile_width) &&
             pb_tiff_set_field(tif, &tw->st, TIFFTAG_TILELENGTH, w->tile_height) &&
             pb_tiff_set_field(tif, &tw->st, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)nc) &&
             pb_tiff_set_field(tif, &tw->st, TIFFTAG_BITSPERSAMPLE,
                               (uint16_t)(8 * pb_texture_data_bytes(w->data))) &&
             pb_tiff_set_field(tif, &tw->st, TIFFTAG_SAMPLEFORMAT,
                               fp ? SAMPLEFORMAT_IEEEFP : SAMPLEFORMAT_UINT) &&
             pb_tiff_set_field(tif, &tw->st, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG) &&
             pb_tiff_set_field(tif, &tw->st, TIFFTAG_PHOTOMETRIC,
                               nc >= 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK) &&
             pb_tiff_set_field(tif, &tw->st, TIFFTAG_ORIENTATION, ORIENTATION_TOPLEFT) &&
             pb_tiff_set_field(tif, &tw->st, TIFFTAG_SOFTWARE, software);
    if (ok && extra)
        ok = pb_tiff_set_field(tif, &tw->st, TIFFTAG_EXTRASAMPLES, extra, extra_types);
    if (ok && w->compression == PB_TEXTURE_COMPRESSION_ZIP)
        ok = pb_tiff_set_field(tif, &tw->st, TIFFTAG_COMPRESSION, COMPRESSION_ADOBE_DEFLATE) &&
             pb_tiff_set_field(tif, &tw->st, TIFFTAG_PREDICTOR,
                               fp ? PREDICTOR_FLOATINGPOINT : PREDICTOR_HORIZONTAL) &&
             pb_tiff_set_field(tif, &tw->st, TIFFTAG_ZIPQUALITY, w->zip_level);
    else if (ok)
        ok = pb_tiff_set_field(tif, &tw->st, TIFFTAG_COMPRESSION, COMPRESSION_NONE);
    if (ok && mip)
        ok = pb_tiff_set_field(tif, &tw->st, TIFFTAG_PIXAR_TEXTUREFORMAT, "Plain Texture") &&
             pb_tiff_set_field(tif, &tw->st, TIFFTAG_PIXAR_WRAPMODES, "black,black") &&
             pb_tiff_set_field(tif, &tw->st, TIFFTAG_PIXAR_FOVCOT,
                               (float)w->sizes[0].width / (float)w->sizes[0].height);
    if (!ok) {
        const pb_result r = pb_tiff_failure(err, w->path, &tw->st, PB_ERR_INTERNAL,
                                            "libtiff refused a tag", "writing the TIFF");
        pb_error_set_where(err, "level %zu", level);
        return r;
    }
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
    ok = pb_tiff_set_field(tif, &tw->st, TIFFTAG_IMAGEDESCRIPTION, description);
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
    .open = pb_texture_tiff_open,
    .read_tile = pb_texture_tiff_read_tile,
    .read_tile_native = pb_texture_tiff_read_tile_native,
    .read_raw = pb_texture_tiff_read_raw,
    .release = pb_texture_tiff_release,
    .reopen = pb_texture_tiff_reopen,
    .close = pb_texture_tiff_close,
};
