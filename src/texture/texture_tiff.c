/* Texture files, the TIFF back end (libtiff 4.5): the ".tx" convention.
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
 * (no global handler is installed).  Reading: libtiff handles are not
 * thread-safe (a directory switch and a tile decode share the handle's
 * buffers), so tile reads of one file are serialised by a mutex; the
 * handle stays on the last directory read, so reads within a level do not
 * reparse directories.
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
#include "texture/texture_internal.h"

#include "core/checked.h"
#include "core/names.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include "core/tiff_io.h"

#include <cjson/cJSON.h>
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
} tiff_writer;

pb_result pb_texture_tiff_begin(pb_texture_writer *w, const pb_texture_meta *meta,
                                size_t meta_count, pb_error *err)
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
    TIFFOpenOptions *opts = pb_tiff_options(&tw->st, 0);
    if (opts == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    tw->tif = TIFFFdOpenExt(w->fd, w->temp, mode, opts);
    TIFFOpenOptionsFree(opts);
    if (tw->tif == NULL)
        return pb_error_set(err, PB_ERR_IO, w->path, 0, "cannot start the TIFF file: %s",
                            pb_tiff_message(&tw->st));
    w->fd = -1; /* TIFFClose closes it */
    return PB_OK;
}

static void pack_tile(const pb_texture_writer *w, const float *pixels, pb_texture_size s,
                      uint32_t x0, uint32_t y0, unsigned char *tile)
{
    uint32_t nc = w->channel_count, tw = w->tile_width, th = w->tile_height;
    size_t bytes = pb_texture_data_bytes(w->data);
    memset(tile, 0, (size_t)tw * th * nc * bytes);
    uint32_t cw = s.width - x0 < tw ? s.width - x0 : tw;
    uint32_t ch = s.height - y0 < th ? s.height - y0 : th;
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

pb_result pb_texture_tiff_write(pb_texture_writer *w, size_t level, const float *pixels,
                                pb_error *err)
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
    int ok =
        TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, s.width) &&
        TIFFSetField(tif, TIFFTAG_IMAGELENGTH, s.height) &&
        TIFFSetField(tif, TIFFTAG_TILEWIDTH, w->tile_width) &&
        TIFFSetField(tif, TIFFTAG_TILELENGTH, w->tile_height) &&
        TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)nc) &&
        TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, (uint16_t)(8 * pb_texture_data_bytes(w->data))) &&
        TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, fp ? SAMPLEFORMAT_IEEEFP : SAMPLEFORMAT_UINT) &&
        TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG) &&
        TIFFSetField(tif, TIFFTAG_PHOTOMETRIC,
                     nc >= 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK) &&
        TIFFSetField(tif, TIFFTAG_ORIENTATION, ORIENTATION_TOPLEFT) &&
        TIFFSetField(tif, TIFFTAG_SOFTWARE, software);
    if (ok && extra)
        ok = TIFFSetField(tif, TIFFTAG_EXTRASAMPLES, extra, extra_types);
    if (ok && w->compression == PB_TEXTURE_COMPRESSION_ZIP)
        ok = TIFFSetField(tif, TIFFTAG_COMPRESSION, COMPRESSION_ADOBE_DEFLATE) &&
             TIFFSetField(tif, TIFFTAG_PREDICTOR,
                          fp ? PREDICTOR_FLOATINGPOINT : PREDICTOR_HORIZONTAL) &&
             TIFFSetField(tif, TIFFTAG_ZIPQUALITY, w->zip_level);
    else if (ok)
        ok = TIFFSetField(tif, TIFFTAG_COMPRESSION, COMPRESSION_NONE);
    if (ok && mip)
        ok = TIFFSetField(tif, TIFFTAG_PIXAR_TEXTUREFORMAT, "Plain Texture") &&
             TIFFSetField(tif, TIFFTAG_PIXAR_WRAPMODES, "black,black") &&
             TIFFSetField(tif, TIFFTAG_PIXAR_FOVCOT,
                          (float)w->sizes[0].width / (float)w->sizes[0].height);
    if (!ok) {
        pb_error_set(err, PB_ERR_INTERNAL, w->path, 0, "libtiff refused a tag: %s",
                     pb_tiff_message(&tw->st));
        pb_error_set_where(err, "level %zu", level);
        return PB_ERR_INTERNAL;
    }
    uint32_t tiles_x = (s.width + w->tile_width - 1) / w->tile_width;
    uint32_t tiles_y = (s.height + w->tile_height - 1) / w->tile_height;
    tw->crc_length = 0;
    for (uint32_t ty = 0; ty < tiles_y; ty++)
        for (uint32_t tx = 0; tx < tiles_x; tx++) {
            uint32_t x = tx * w->tile_width, y = ty * w->tile_height;
            pack_tile(w, pixels, s, x, y, tw->tile);
            /* before the write: libtiff may encode in place */
            uint32_t crc = (uint32_t)crc32(0L, tw->tile, (uInt)tw->tile_bytes);
            if (!pb_texture_crc_append(&tw->crc_text, &tw->crc_length, &tw->crc_capacity, crc))
                return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
            if (TIFFWriteEncodedTile(tif, TIFFComputeTile(tif, x, y, 0, 0), tw->tile,
                                     (tmsize_t)tw->tile_bytes) < 0) {
                pb_error_set(err, PB_ERR_IO, w->path, 0, "cannot write a TIFF tile: %s",
                             pb_tiff_message(&tw->st));
                pb_error_set_where(err, "tile (%u, %u), level %zu", tx, ty, level);
                return PB_ERR_IO;
            }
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
    ok = TIFFSetField(tif, TIFFTAG_IMAGEDESCRIPTION, description);
    free(description);
    if (!ok) {
        pb_error_set(err, PB_ERR_INTERNAL, w->path, 0, "libtiff refused the description: %s",
                     pb_tiff_message(&tw->st));
        pb_error_set_where(err, "level %zu", level);
        return PB_ERR_INTERNAL;
    }
    if (!TIFFWriteDirectory(tif)) {
        pb_error_set(err, PB_ERR_IO, w->path, 0, "cannot write a TIFF directory: %s",
                     pb_tiff_message(&tw->st));
        pb_error_set_where(err, "level %zu", level);
        return PB_ERR_IO;
    }
    return PB_OK;
}

pb_result pb_texture_tiff_end(pb_texture_writer *w, bool commit, pb_error *err)
{
    tiff_writer *tw = w->backend;
    pb_result r = PB_OK;
    if (tw == NULL)
        return PB_OK;
    if (tw->tif) {
        if (commit) {
            tw->st.has_error = 0;
            if (!TIFFFlush(tw->tif) || tw->st.has_error)
                r = pb_error_set(err, PB_ERR_IO, w->path, 0, "cannot complete the TIFF file: %s",
                                 pb_tiff_message(&tw->st));
            else if (w->sync && fsync(TIFFFileno(tw->tif)) != 0)
                r = pb_error_set(err, PB_ERR_IO, w->path, 0, "cannot sync the TIFF file: %s",
                                 strerror(errno));
        }
        TIFFClose(tw->tif);
        if (commit && r == PB_OK && tw->st.has_error)
            r = pb_error_set(err, PB_ERR_IO, w->path, 0, "closing the TIFF file failed: %s",
                             pb_tiff_message(&tw->st));
    }
    free(tw->tile);
    free(tw->description);
    free(tw->crc_text);
    free(tw);
    w->backend = NULL;
    return r;
}

/* ---- reading ---- */

typedef struct tiff_reader {
    pthread_mutex_t lock;
    TIFF *tif;
    pb_tiff_state st; /* guarded by lock after open */
    size_t current_dir;
    unsigned char *tile; /* guarded by lock */
    size_t tile_bytes;
} tiff_reader;

static pb_result check_directory(pb_texture *t, tiff_reader *tr, size_t dir,
                                 const pb_texture_limits *limits, pb_error *err)
{
    TIFF *tif = tr->tif;
    uint32_t w = 0, h = 0, tw = 0, th = 0;
    uint16_t spp = 0, bps = 0, fmt = SAMPLEFORMAT_UINT, planar = PLANARCONFIG_CONTIG;
    const char *texformat = NULL;
    pb_result r = PB_OK;
#define BAD(code, ...)                                                                             \
    do {                                                                                           \
        r = pb_error_set(err, code, t->path, 0, __VA_ARGS__);                                      \
        pb_error_set_where(err, "%s %zu (TIFF directory %zu)",                                     \
                           t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP ? "level" : "image", dir,    \
                           dir);                                                                   \
        return r;                                                                                  \
    } while (0)
    if (!TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &w) || !TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &h))
        BAD(PB_ERR_CORRUPT, "the directory has no image size");
    if (!TIFFIsTiled(tif) || !TIFFGetField(tif, TIFFTAG_TILEWIDTH, &tw) ||
        !TIFFGetField(tif, TIFFTAG_TILELENGTH, &th))
        BAD(PB_ERR_INVALID_INPUT, "the image is not tiled");
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &spp);
    TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &bps);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &fmt);
    TIFFGetFieldDefaulted(tif, TIFFTAG_PLANARCONFIG, &planar);
    if (w < 1 || h < 1 || w > limits->max_width || h > limits->max_height)
        BAD(PB_ERR_LIMIT, "image of %ux%u is over the limit of %ux%u", w, h, limits->max_width,
            limits->max_height);
    if (tw < 16 || th < 16 || tw % 16 || th % 16 || tw > 4096 || th > 4096)
        BAD(PB_ERR_CORRUPT, "tile size %ux%u", tw, th);
    if (dir == 0) {
        t->info.tile_width = tw;
        t->info.tile_height = th;
    } else if (tw != t->info.tile_width || th != t->info.tile_height) {
        BAD(PB_ERR_CORRUPT, "tile size %ux%u differs from level 0's %ux%u", tw, th,
            t->info.tile_width, t->info.tile_height);
    }
    if (spp != t->info.channel_count)
        BAD(PB_ERR_CORRUPT, "%u %s per pixel for %u named %s", spp,
            pb_plural(spp, "sample", "samples"), t->info.channel_count,
            pb_plural(t->info.channel_count, "channel", "channels"));
    bool fp = t->info.data == PB_TEXTURE_HALF || t->info.data == PB_TEXTURE_FLOAT;
    if (bps != 8 * pb_texture_data_bytes(t->info.data) ||
        fmt != (fp ? SAMPLEFORMAT_IEEEFP : SAMPLEFORMAT_UINT))
        BAD(PB_ERR_CORRUPT, "%u-bit samples of format %u, but the description says %s", bps, fmt,
            pb_texture_data_name(t->info.data));
    if (planar != PLANARCONFIG_CONTIG)
        BAD(PB_ERR_CORRUPT, "separate planes");
    uint16_t compression = COMPRESSION_NONE;
    TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &compression);
    if (compression != COMPRESSION_NONE && compression != COMPRESSION_ADOBE_DEFLATE)
        BAD(PB_ERR_CORRUPT, "compression %u: paintbake writes none or deflate", compression);
    if (dir == 0)
        t->info.compression = compression == COMPRESSION_NONE ? PB_TEXTURE_COMPRESSION_NONE
                                                              : PB_TEXTURE_COMPRESSION_ZIP;
    int has_texformat = TIFFGetField(tif, TIFFTAG_PIXAR_TEXTUREFORMAT, &texformat);
    if (t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP) {
        if (!has_texformat || texformat == NULL || strcmp(texformat, "Plain Texture") != 0)
            BAD(PB_ERR_CORRUPT, "a mipmap level without the \"Plain Texture\" tag");
        pb_texture_size want =
            pb_texture_level_size(t->levels[0].width ? t->levels[0].width : w,
                                  t->levels[0].height ? t->levels[0].height : h, dir);
        if (dir > 0 && (w != want.width || h != want.height))
            BAD(PB_ERR_CORRUPT, "level of %ux%u: the mip chain needs %ux%u", w, h, want.width,
                want.height);
    } else if (has_texformat) {
        BAD(PB_ERR_CORRUPT, "a subimage with the texture-format tag");
    }
    size_t expect = (size_t)tw * th * spp * (bps / 8);
    if ((uint64_t)TIFFTileSize64(tif) != expect)
        BAD(PB_ERR_CORRUPT, "tile of %llu bytes, %zu expected",
            (unsigned long long)TIFFTileSize64(tif), expect);
    pb_texture_level_info *li = t->levels + dir;
    li->width = w;
    li->height = h;
    li->tiles_x = (w + tw - 1) / tw;
    li->tiles_y = (h + th - 1) / th;
    if ((uint64_t)TIFFNumberOfTiles(tif) != (uint64_t)li->tiles_x * li->tiles_y)
        BAD(PB_ERR_CORRUPT, "%u %s for %ux%u tiles", (unsigned)TIFFNumberOfTiles(tif),
            pb_plural(TIFFNumberOfTiles(tif), "tile", "tiles"), li->tiles_x, li->tiles_y);
    /* checksums: directory 0's came with the main description */
    const size_t tiles = (size_t)li->tiles_x * li->tiles_y;
    if (dir == 0) {
        if (t->tile_crc_text0)
            return pb_texture_crc_decode(t, 0, t->tile_crc_text0, tiles, err);
        return PB_OK;
    }
    const char *description = NULL;
    if (!TIFFGetField(tif, TIFFTAG_IMAGEDESCRIPTION, &description) || description == NULL)
        return PB_OK; /* a file from before checksums */
    if (strlen(description) > limits->max_metadata_bytes)
        BAD(PB_ERR_LIMIT, "description of %zu bytes is over the limit", strlen(description));
    cJSON *root = cJSON_Parse(description);
    const cJSON *crc = root ? cJSON_GetObjectItemCaseSensitive(root, PB_TEXTURE_CRC_KEY) : NULL;
    if (crc != NULL && !cJSON_IsString(crc)) {
        cJSON_Delete(root);
        BAD(PB_ERR_CORRUPT, "%s is not a string", PB_TEXTURE_CRC_KEY);
    }
    r = crc ? pb_texture_crc_decode(t, dir, crc->valuestring, tiles, err) : PB_OK;
    cJSON_Delete(root);
#undef BAD
    return r;
}

pb_result pb_texture_tiff_open(pb_texture *t, const pb_texture_limits *limits, pb_error *err)
{
    tiff_reader *tr = calloc(1, sizeof *tr);
    if (tr == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    if (pthread_mutex_init(&tr->lock, NULL) != 0) {
        free(tr);
        return pb_error_set(err, PB_ERR_INTERNAL, t->path, 0, "cannot create a mutex");
    }
    t->backend = tr;
    size_t max_alloc;
    if (!pb_add_size(limits->max_metadata_bytes, (size_t)1 << 28, &max_alloc))
        max_alloc = SIZE_MAX / 2;
    TIFFOpenOptions *opts = pb_tiff_options(&tr->st, max_alloc);
    if (opts == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    tr->tif = TIFFOpenExt(t->path, "r", opts);
    TIFFOpenOptionsFree(opts);
    if (tr->tif == NULL)
        return pb_error_set(err, PB_ERR_PARSE, t->path, 0, "corrupt or truncated TIFF: %s",
                            pb_tiff_message(&tr->st));
    TIFF *tif = tr->tif;
    const char *software = NULL, *description = NULL;
    if (!TIFFGetField(tif, TIFFTAG_SOFTWARE, &software) || software == NULL ||
        strncmp(software, "paintbake", 9) != 0)
        return pb_error_set(err, PB_ERR_INVALID_INPUT, t->path, 0,
                            "not a paintbake texture (Software is \"%s\")",
                            software ? software : "");
    if (!TIFFGetField(tif, TIFFTAG_IMAGEDESCRIPTION, &description) || description == NULL)
        return pb_error_set(err, PB_ERR_INVALID_INPUT, t->path, 0,
                            "not a paintbake texture: no ImageDescription");
    if (strlen(description) > limits->max_metadata_bytes)
        return pb_error_set(err, PB_ERR_LIMIT, t->path, 0,
                            "description of %zu bytes is over the limit of %zu",
                            strlen(description), limits->max_metadata_bytes);
    pb_result r = pb_texture_parse_json(t, description, err);
    if (r != PB_OK)
        return r;
    tr->st.has_error = 0;
    tdir_t dirs = TIFFNumberOfDirectories(tif);
    if (tr->st.has_error)
        return pb_error_set(err, PB_ERR_CORRUPT, t->path, 0, "corrupt TIFF directory chain: %s",
                            pb_tiff_message(&tr->st));
    if (dirs < 1 || dirs > PB_TEXTURE_MAX_IMAGES)
        return pb_error_set(err, PB_ERR_LIMIT, t->path, 0, "%u TIFF directories: 1 to %d allowed",
                            (unsigned)dirs, PB_TEXTURE_MAX_IMAGES);
    if ((size_t)dirs != t->info.supplied_level_count)
        return pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                            "%u TIFF directories, but the description says %zu %s (truncated?)",
                            (unsigned)dirs, t->info.supplied_level_count,
                            t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP ? "levels" : "images");
    t->levels = pb_calloc_array(dirs, sizeof *t->levels);
    if (t->levels == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    t->info.level_count = dirs;
    t->tile_crc = pb_calloc_array(dirs, sizeof *t->tile_crc);
    if (t->tile_crc == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    for (size_t d = 0; d < dirs; d++) {
        tr->st.has_error = 0;
        if (d > 0 && !TIFFSetDirectory(tif, (tdir_t)d)) {
            pb_error_set(err, PB_ERR_CORRUPT, t->path, 0, "cannot read the TIFF directory: %s",
                         pb_tiff_message(&tr->st));
            pb_error_set_where(err, "level %zu", d);
            return PB_ERR_CORRUPT;
        }
        if (t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP && d > 0 &&
            pb_texture_full_level_count(t->levels[0].width, t->levels[0].height) <= d)
            return pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                                "more mip levels than a %ux%u image has", t->levels[0].width,
                                t->levels[0].height);
        r = check_directory(t, tr, d, limits, err);
        if (r != PB_OK)
            return r;
    }
    tr->current_dir = dirs - 1;
    tr->tile_bytes = (size_t)t->info.tile_width * t->info.tile_height * t->info.channel_count *
                     pb_texture_data_bytes(t->info.data);
    tr->tile = malloc(tr->tile_bytes);
    if (tr->tile == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    return PB_OK;
}

pb_result pb_texture_tiff_read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                    float *out, pb_error *err)
{
    tiff_reader *tr = t->backend;
    const pb_texture_level_info *li = t->levels + level;
    uint32_t nc = t->info.channel_count, tw = t->info.tile_width, th = t->info.tile_height;
    uint32_t x0 = tile_x * tw, y0 = tile_y * th;
    uint32_t cw = li->width - x0 < tw ? li->width - x0 : tw;
    uint32_t ch = li->height - y0 < th ? li->height - y0 : th;
    pb_result r = PB_OK;
    pthread_mutex_lock(&tr->lock);
    tr->st.has_error = 0;
    if (tr->current_dir != level) {
        if (!TIFFSetDirectory(tr->tif, (tdir_t)level)) {
            tr->current_dir = (size_t)-1;
            r = pb_error_set(err, PB_ERR_CORRUPT, t->path, 0, "cannot read the TIFF directory: %s",
                             pb_tiff_message(&tr->st));
            pb_error_set_where(err, "tile (%u, %u), level %zu", tile_x, tile_y, level);
            goto done;
        }
        tr->current_dir = level;
    }
    tmsize_t n = TIFFReadEncodedTile(tr->tif, TIFFComputeTile(tr->tif, x0, y0, 0, 0), tr->tile,
                                     (tmsize_t)tr->tile_bytes);
    if (n != (tmsize_t)tr->tile_bytes || tr->st.has_error) {
        r = pb_error_set(err, PB_ERR_CORRUPT, t->path, 0, "corrupt or truncated TIFF tile: %s",
                         pb_tiff_message(&tr->st));
        pb_error_set_where(err, "tile (%u, %u), level %zu", tile_x, tile_y, level);
        goto done;
    }
    r = pb_texture_crc_check(t, level, tile_x, tile_y,
                             (uint32_t)crc32(0L, tr->tile, (uInt)tr->tile_bytes), err);
    if (r != PB_OK)
        goto done;
    memset(out, 0, (size_t)tw * th * nc * sizeof(float));
    for (uint32_t y = 0; y < ch; y++) {
        size_t row = (size_t)y * tw * nc, n_values = (size_t)cw * nc;
        float *dst = out + row;
        switch (t->info.data) {
        case PB_TEXTURE_FLOAT:
            memcpy(dst, tr->tile + row * 4, n_values * 4);
            break;
        case PB_TEXTURE_HALF: {
            const uint16_t *src = (const uint16_t *)(const void *)tr->tile + row;
            for (size_t i = 0; i < n_values; i++)
                dst[i] = pb_half_to_float(src[i]);
            break;
        }
        case PB_TEXTURE_UINT16: {
            const uint16_t *src = (const uint16_t *)(const void *)tr->tile + row;
            for (size_t i = 0; i < n_values; i++)
                dst[i] = (float)(src[i] / 65535.0);
            break;
        }
        case PB_TEXTURE_UINT8: {
            const unsigned char *src = tr->tile + row;
            for (size_t i = 0; i < n_values; i++)
                dst[i] = (float)(src[i] / 255.0);
            break;
        }
        }
    }
done:
    pthread_mutex_unlock(&tr->lock);
    return r;
}

void pb_texture_tiff_close(pb_texture *t)
{
    tiff_reader *tr = t->backend;
    if (tr == NULL)
        return;
    if (tr->tif)
        TIFFClose(tr->tif);
    pthread_mutex_destroy(&tr->lock);
    free(tr->tile);
    free(tr);
    t->backend = NULL;
}
