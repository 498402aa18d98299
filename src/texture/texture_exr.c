/* Texture files, the OpenEXR back end (OpenEXRCore, the C API of 3.1+).
 *
 * MIPMAP: one tiled part, MIPMAP_LEVELS, ROUND_DOWN, every level down to
 * 1x1 (texture.c filters the levels the caller does not supply).
 * SUBIMAGES: one tiled ONE_LEVEL part per image, named "image<j>".
 * Our fields go into attributes of the first part: paintbake:version (int),
 * paintbake:layout, paintbake:channels (the names in the caller's order, as
 * Core sorts channels by name), paintbake:supplied_levels (int), and the
 * user metadata as paintbake:<key>.
 *
 * Two OpenEXRCore 3.1.5 writer bugs corrupt tiled mipmaps silently
 * (docs/texture-files.md), both worked around here and regression-tested:
 *  1. exr_write_tile_chunk_info() clips edge tiles against the level-0 size,
 *     not the level's: the chunk's width, height and unpacked size are
 *     recomputed for the level before exr_encoding_initialize.
 *  2. A ZIP chunk whose compressed size equals the raw size is stored
 *     compressed but read as raw: the compressor is wrapped and stores the
 *     raw bytes whenever compression does not make the chunk smaller.
 *
 * I/O goes through our own callbacks on the descriptor of the writer's
 * temporary file (pwrite), so Core never creates a "tmp.*" file of its
 * own, and the error callback fills the writer's state.  Reading is in
 * texture_exr_read.c; this file holds the back end's table
 * (texture_backend.h).
 *
 * Integrity: OpenEXR chunks carry no checksum, and zip or uncompressed
 * tiles with flipped bytes decode without an error, so part 0 carries
 * paintbake:tile_crc32, the CRC-32 of every chunk's bytes as stored in the
 * file (8 hex digits per tile; levels or images in order, tiles row-major).
 * The header is written before any tile, so the attribute is written as a
 * placeholder of the final length and overwritten in place once the tiles
 * are (the header's layout does not change).  The reader checks a tile's
 * stored bytes, read with pread, before decoding them. */
#define _POSIX_C_SOURCE 200809L
#include "texture/texture_exr.h"

#include "core/checked.h"
#include "core/exr_io.h"
#include "core/names.h"
#include "texture/texture_copy.h"
#include "texture/texture_integrity.h"
#include "texture/texture_levels.h"
#include "texture/texture_meta.h"

#include <errno.h>
#include <openexr.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

/* ---- writing ---- */

typedef struct exr_writer {
    pb_exr_stream s;
    exr_context_t ctxt;
    char *crc_text; /* the checksums so far */
    size_t crc_length, crc_capacity, crc_total;
    uint64_t crc_offset;     /* of the placeholder's characters in the file; 0 = none */
    pb_texture_raw_tile raw; /* a chunk copied from an older file */
} exr_writer;

static size_t tile_total(const pb_texture_writer *w)
{
    size_t n = 0;
    for (size_t j = 0; j < w->total_count; j++)
        n += (size_t)((w->sizes[j].width + w->tile_width - 1) / w->tile_width) *
             ((w->sizes[j].height + w->tile_height - 1) / w->tile_height);
    return n;
}

/* Finds the placeholder's characters in the header just written:
 * "<name>\0string\0" <int32 length> <characters>. */
static uint64_t find_placeholder(int fd, size_t length)
{
    struct stat st;
    if (fstat(fd, &st) != 0 || st.st_size <= 0)
        return 0;
    size_t size = (size_t)st.st_size;
    unsigned char *head = malloc(size);
    if (head == NULL)
        return 0;
    uint64_t at = 0;
    static const char key[] = PB_TEXTURE_EXR_PREFIX PB_TEXTURE_CRC_KEY "\0string";
    const size_t klen = sizeof key; /* with the last NUL */
    if (pread(fd, head, size, 0) == (ssize_t)size) {
        for (size_t i = 0; at == 0 && i + klen + 4 + length <= size; i++) {
            if (memcmp(head + i, key, klen) != 0)
                continue;
            const unsigned char *n = head + i + klen;
            uint32_t stored =
                (uint32_t)n[0] | (uint32_t)n[1] << 8 | (uint32_t)n[2] << 16 | (uint32_t)n[3] << 24;
            if (stored == length)
                at = (uint64_t)(i + klen + 4);
        }
    }
    free(head);
    return at;
}

static exr_compression_t exr_compression(pb_texture_compression c)
{
    switch (c) {
    case PB_TEXTURE_COMPRESSION_NONE:
        return EXR_COMPRESSION_NONE;
    case PB_TEXTURE_COMPRESSION_RLE:
        return EXR_COMPRESSION_RLE;
    case PB_TEXTURE_COMPRESSION_ZIPS:
        return EXR_COMPRESSION_ZIPS;
    case PB_TEXTURE_COMPRESSION_PIZ:
        return EXR_COMPRESSION_PIZ;
    case PB_TEXTURE_COMPRESSION_DEFAULT:
    case PB_TEXTURE_COMPRESSION_ZIP:
        break;
    }
    return EXR_COMPRESSION_ZIP;
}

static pb_result writer_check_data(const char *path, pb_texture_data data, pb_error *err)
{
    if (data == PB_TEXTURE_UINT8 || data == PB_TEXTURE_UINT16)
        return pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0,
                            "OpenEXR has no %s channels (only half, float and 32-bit uint): use "
                            "half, float, or the TIFF format",
                            pb_texture_data_name(data));
    return PB_OK;
}

static pb_result writer_check_compression(const char *path, pb_texture_compression c, pb_error *err)
{
    (void)path, (void)c, (void)err;
    return PB_OK; /* none, zip, zips, rle and piz all exist in OpenEXR */
}

/* A tiled OpenEXR mipmap holds every level down to 1x1 (texture.c filters
 * those the caller does not supply). */
static size_t writer_total_levels(size_t supplied, size_t full)
{
    (void)supplied;
    return full;
}

/* Part p of w's file with the attributes that say how its tiles are
 * stored (the writer adds its own to part 0 after them), in `order`. */
static exr_result_t add_part(exr_context_t ctxt, const pb_texture_writer *w, size_t p,
                             exr_lineorder_t order, int *part)
{
    bool mip = w->layout == PB_TEXTURE_LAYOUT_MIPMAP;
    size_t parts = mip ? 1 : w->total_count;
    uint32_t display_w = 0, display_h = 0;
    for (size_t i = 0; i < parts; i++) {
        display_w = w->sizes[i].width > display_w ? w->sizes[i].width : display_w;
        display_h = w->sizes[i].height > display_h ? w->sizes[i].height : display_h;
    }
    char name[32];
    snprintf(name, sizeof name, "image%zu", p);
    exr_result_t rv = exr_add_part(ctxt, mip ? "" : name, EXR_STORAGE_TILED, part);
    pb_texture_size s = w->sizes[p];
    /* Multi-part files must share the display window (OpenEXR's
     * "shared attributes"): every part gets the union of the images,
     * and its own data window. */
    exr_attr_box2i_t data_window, display;
    memset(&data_window, 0, sizeof data_window);
    memset(&display, 0, sizeof display);
    data_window.max.x = (int32_t)s.width - 1;
    data_window.max.y = (int32_t)s.height - 1;
    display.max.x = (int32_t)display_w - 1;
    display.max.y = (int32_t)display_h - 1;
    exr_attr_v2f_t center;
    memset(&center, 0, sizeof center);
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_initialize_required_attr(ctxt, *part, &display, &data_window, 1.0f, &center, 1.0f,
                                          order, exr_compression(w->compression));
    if (rv == EXR_ERR_SUCCESS && (w->compression == PB_TEXTURE_COMPRESSION_ZIP ||
                                  w->compression == PB_TEXTURE_COMPRESSION_ZIPS))
        rv = exr_set_zip_compression_level(ctxt, *part, w->zip_level);
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_set_tile_descriptor(ctxt, *part, w->tile_width, w->tile_height,
                                     mip ? EXR_TILE_MIPMAP_LEVELS : EXR_TILE_ONE_LEVEL,
                                     EXR_TILE_ROUND_DOWN);
    for (uint32_t c = 0; c < w->channel_count && rv == EXR_ERR_SUCCESS; c++)
        rv = exr_add_channel(ctxt, *part, w->channel_names[c],
                             w->data == PB_TEXTURE_FLOAT ? EXR_PIXEL_FLOAT : EXR_PIXEL_HALF,
                             EXR_PERCEPTUALLY_LINEAR, 1, 1);
    return rv;
}

static pb_result writer_begin(pb_texture_writer *w, const pb_texture_meta *meta, size_t meta_count,
                              pb_error *err)
{
    exr_writer *ew = calloc(1, sizeof *ew);
    if (ew == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    w->backend = ew;
    ew->s.fd = w->file.fd;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = pb_exr_error_fn;
    init.user_data = &ew->s;
    init.write_fn = pb_exr_write_fn;
    exr_result_t rv = exr_start_write(&ew->ctxt, w->path, EXR_WRITE_FILE_DIRECTLY, &init);
    if (rv == EXR_ERR_SUCCESS)
        pb_exr_stream_bind(&ew->s, ew->ctxt);
    bool mip = w->layout == PB_TEXTURE_LAYOUT_MIPMAP;
    size_t parts = mip ? 1 : w->total_count;
    char channels[PB_TEXTURE_MAX_CHANNELS * (PB_TEXTURE_MAX_CHANNEL_NAME + 1) + 1] = "";
    for (uint32_t c = 0; c < w->channel_count; c++) {
        size_t len = strlen(channels);
        snprintf(channels + len, sizeof channels - len, "%s%s", c ? "," : "", w->channel_names[c]);
    }
    for (size_t p = 0; p < parts && rv == EXR_ERR_SUCCESS; p++) {
        int part = 0;
        rv = add_part(ew->ctxt, w, p, EXR_LINEORDER_INCREASING_Y, &part);
        if (p != 0)
            continue;
        char software[64];
        snprintf(software, sizeof software, "paintbake %s", pb_version_string());
        if (rv == EXR_ERR_SUCCESS)
            rv = exr_attr_set_string(ew->ctxt, part, "software", software);
        if (rv == EXR_ERR_SUCCESS)
            rv = exr_attr_set_int(ew->ctxt, part, PB_TEXTURE_EXR_PREFIX "version",
                                  PB_TEXTURE_FORMAT_VERSION);
        if (rv == EXR_ERR_SUCCESS)
            rv = exr_attr_set_string(ew->ctxt, part, PB_TEXTURE_EXR_PREFIX "layout",
                                     pb_texture_layout_name(w->layout));
        if (rv == EXR_ERR_SUCCESS)
            rv = exr_attr_set_string(ew->ctxt, part, PB_TEXTURE_EXR_PREFIX "channels", channels);
        if (rv == EXR_ERR_SUCCESS)
            rv = exr_attr_set_int(ew->ctxt, part, PB_TEXTURE_EXR_PREFIX "supplied_levels",
                                  (int32_t)w->supplied_count);
        ew->crc_total = tile_total(w);
        char *placeholder = malloc(ew->crc_total * 8 + 1);
        if (placeholder == NULL)
            rv = EXR_ERR_OUT_OF_MEMORY;
        if (rv == EXR_ERR_SUCCESS) {
            memset(placeholder, '0', ew->crc_total * 8);
            placeholder[ew->crc_total * 8] = '\0';
            rv = exr_attr_set_string(ew->ctxt, part, PB_TEXTURE_EXR_PREFIX PB_TEXTURE_CRC_KEY,
                                     placeholder);
        }
        free(placeholder);
        for (size_t i = 0; i < meta_count && rv == EXR_ERR_SUCCESS; i++) {
            char key[64];
            snprintf(key, sizeof key, PB_TEXTURE_EXR_PREFIX "%s", meta[i].key);
            rv = meta[i].type == PB_TEXTURE_META_STRING
                     ? exr_attr_set_string(ew->ctxt, part, key, meta[i].string_value)
                     : exr_attr_set_int(ew->ctxt, part, key, meta[i].int_value);
        }
    }
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_write_header(ew->ctxt);
    if (rv != EXR_ERR_SUCCESS)
        return pb_error_set(err, PB_ERR_IO, w->path, 0, "cannot write the OpenEXR header: %s",
                            pb_exr_message(&ew->s, rv));
    ew->crc_offset = find_placeholder(w->file.fd, ew->crc_total * 8);
    if (ew->crc_offset == 0)
        return pb_error_set(err, PB_ERR_INTERNAL, w->path, 0,
                            "the tile checksum attribute is not where OpenEXR was asked to put it");
    return PB_OK;
}

/* Chunk (tx, ty) of the level taken as stored from `copy` (an older
 * file, whose reader checked the bytes against its checksum, or a tile
 * encoder's), and its checksum appended.  Core writes the chunk where an
 * encoded one would go: chunks are written in the same order either way.
 * *failed: the copy's own failure, which says why in err. */
static exr_result_t copy_chunk(exr_writer *ew, const pb_texture_copy *copy, int part, int lv,
                               uint32_t tx, uint32_t ty, pb_result *failed, pb_error *err)
{
    uint32_t crc = 0;
    *failed = pb_texture_copy_fetch(copy, tx, ty, &ew->raw, &crc, err);
    if (*failed != PB_OK)
        return EXR_ERR_CORRUPT_CHUNK;
    exr_result_t rv = exr_write_tile_chunk(ew->ctxt, part, (int)tx, (int)ty, lv, lv, ew->raw.bytes,
                                           (uint64_t)ew->raw.size);
    if (rv == EXR_ERR_SUCCESS &&
        !pb_texture_crc_append(&ew->crc_text, &ew->crc_length, &ew->crc_capacity, crc))
        rv = EXR_ERR_OUT_OF_MEMORY;
    return rv;
}

/* Does not write: an encoder's pipeline keeps its chunk. */
static exr_result_t keep_chunk(exr_encode_pipeline_t *enc)
{
    (void)enc;
    return EXR_ERR_SUCCESS;
}

/* A pipeline (of one part) and its compressor's wrapper, which lives as
 * long as it. */
typedef struct exr_encoding {
    exr_encode_pipeline_t enc;
    pb_exr_compress_wrap wrap;
    bool init;
} exr_encoding;

/* Encodes tile (tx, ty) of `level` from `pixels` (its first texel, rows
 * `row_values` floats apart) through `e`, written by Core, or kept in the
 * pipeline when `keep`; *crc: the checksum of the stored bytes, which the
 * pipeline holds until its next use. */
static exr_result_t encode_chunk(exr_context_t ctxt, int part, const pb_texture_writer *w,
                                 size_t level, uint32_t tx, uint32_t ty, const float *pixels,
                                 size_t row_values, exr_encoding *e, bool keep, uint32_t *crc)
{
    bool mip = w->layout == PB_TEXTURE_LAYOUT_MIPMAP;
    int lv = mip ? (int)level : 0;
    pb_texture_size s = w->sizes[level];
    uint32_t nc = w->channel_count, tw = w->tile_width, th = w->tile_height;
    size_t texel_bytes = (size_t)nc * (w->data == PB_TEXTURE_FLOAT ? 4 : 2);
    exr_chunk_info_t cinfo;
    exr_result_t rv = exr_write_tile_chunk_info(ctxt, part, (int)tx, (int)ty, lv, lv, &cinfo);
    if (rv != EXR_ERR_SUCCESS)
        return rv;
    /* Work-around 1: clip against this level, not level 0. */
    const pb_texture_size part_size = pb_texture_tile_extent(s, tw, th, tx * tw, ty * th);
    const uint32_t cw = part_size.width, ch = part_size.height;
    cinfo.width = (int32_t)cw;
    cinfo.height = (int32_t)ch;
    cinfo.unpacked_size = (uint64_t)cw * ch * texel_bytes;
    exr_encode_pipeline_t *enc = &e->enc;
    rv = e->init ? exr_encoding_update(ctxt, part, &cinfo, enc)
                 : exr_encoding_initialize(ctxt, part, &cinfo, enc);
    if (rv != EXR_ERR_SUCCESS)
        return rv;
    e->init = true;
    for (int c = 0; c < enc->channel_count && rv == EXR_ERR_SUCCESS; c++) {
        exr_coding_channel_info_t *chan = enc->channels + c;
        uint32_t k = 0;
        while (k < nc && strcmp(chan->channel_name, w->channel_names[k]) != 0)
            k++;
        if (k == nc)
            return EXR_ERR_INVALID_ARGUMENT;
        chan->encode_from_ptr = (const uint8_t *)(pixels + k);
        chan->user_pixel_stride = (int32_t)(nc * sizeof(float));
        chan->user_line_stride = (int32_t)(row_values * sizeof(float));
        chan->user_bytes_per_element = 4;
        chan->user_data_type = EXR_PIXEL_FLOAT;
    }
    rv = exr_encoding_choose_default_routines(ctxt, part, enc);
    if (rv == EXR_ERR_SUCCESS) {
        pb_exr_wrap_compressor(enc, &e->wrap);
        if (keep)
            enc->write_fn = keep_chunk;
        rv = exr_encoding_run(ctxt, part, enc);
    }
    if (rv == EXR_ERR_SUCCESS) {
        /* the bytes Core writes: the compressed buffer (the packed one
         * itself when uncompressed) */
        const void *bytes = enc->compressed_buffer ? enc->compressed_buffer : enc->packed_buffer;
        size_t n = enc->compressed_buffer ? enc->compressed_bytes : (size_t)enc->packed_bytes;
        *crc = (uint32_t)crc32(0L, bytes, (uInt)n);
    }
    return rv;
}

static pb_result writer_write_level(pb_texture_writer *w, size_t level, const float *pixels,
                                    const pb_texture_copy *copy, pb_error *err)
{
    exr_writer *ew = w->backend;
    bool mip = w->layout == PB_TEXTURE_LAYOUT_MIPMAP;
    int part = mip ? 0 : (int)level, lv = mip ? (int)level : 0;
    pb_texture_size s = w->sizes[level];
    uint32_t nc = w->channel_count, tw = w->tile_width, th = w->tile_height;
    exr_encoding e = {EXR_ENCODE_PIPELINE_INITIALIZER, {NULL}, false};
    exr_result_t rv = EXR_ERR_SUCCESS;
    uint32_t tx = 0, ty = 0, at_x = 0, at_y = 0; /* at_*: the tile being written */
    pb_result copy_failed = PB_OK;
    for (ty = 0; ty * th < s.height && rv == EXR_ERR_SUCCESS; ty++)
        for (tx = 0; tx * tw < s.width && rv == EXR_ERR_SUCCESS; tx++) {
            at_x = tx;
            at_y = ty;
            if (pb_texture_copy_takes(copy, (size_t)ty * ((s.width + tw - 1) / tw) + tx)) {
                rv = copy_chunk(ew, copy, part, lv, tx, ty, &copy_failed, err);
                continue;
            }
            uint32_t crc = 0;
            rv = encode_chunk(ew->ctxt, part, w, level, tx, ty,
                              pixels + ((size_t)ty * th * s.width + (size_t)tx * tw) * nc,
                              (size_t)s.width * nc, &e, false, &crc);
            if (rv == EXR_ERR_SUCCESS &&
                !pb_texture_crc_append(&ew->crc_text, &ew->crc_length, &ew->crc_capacity, crc))
                rv = EXR_ERR_OUT_OF_MEMORY;
        }
    if (e.init)
        exr_encoding_destroy(ew->ctxt, &e.enc);
    if (copy_failed != PB_OK)
        return copy_failed;
    if (rv != EXR_ERR_SUCCESS) {
        pb_error_set(err, PB_ERR_IO, w->path, 0, "cannot write an OpenEXR tile: %s",
                     pb_exr_message(&ew->s, rv));
        pb_error_set_where(err, "tile (%u, %u), %s %zu", at_x, at_y, mip ? "level" : "image",
                           level);
        return PB_ERR_IO;
    }
    return PB_OK;
}

/* Completes the file when `commit` (the atomic file syncs and closes it),
 * and always frees the writer's state. */
static pb_result writer_end(pb_texture_writer *w, bool commit, pb_error *err)
{
    exr_writer *ew = w->backend;
    pb_result r = PB_OK;
    if (ew == NULL)
        return PB_OK;
    if (ew->ctxt) {
        /* Also on failure: exr_finish frees the context (what it writes goes
         * to the temporary file, which close removes). */
        exr_result_t rv = exr_finish(&ew->ctxt);
        if (commit && rv != EXR_ERR_SUCCESS)
            r = pb_error_set(err, PB_ERR_IO, w->path, 0, "cannot complete the OpenEXR file: %s",
                             pb_exr_message(&ew->s, rv));
    }
    pb_exr_stream_unbind(&ew->s);
    if (commit && r == PB_OK) {
        if (ew->crc_length != ew->crc_total * 8)
            r = pb_error_set(err, PB_ERR_INTERNAL, w->path, 0, "%zu tile %s for %zu %s",
                             ew->crc_length / 8,
                             pb_plural(ew->crc_length / 8, "checksum", "checksums"), ew->crc_total,
                             pb_plural(ew->crc_total, "tile", "tiles"));
        else if (pwrite(w->file.fd, ew->crc_text, ew->crc_length, (off_t)ew->crc_offset) !=
                 (ssize_t)ew->crc_length)
            r = pb_error_set(err, PB_ERR_IO, w->path, 0, "cannot write the tile checksums: %s",
                             strerror(errno));
    }
    free(ew->crc_text);
    free(ew->raw.bytes);
    free(ew);
    w->backend = NULL;
    return r;
}

static pb_result writer_finish(pb_texture_writer *w, pb_error *err)
{
    return writer_end(w, true, err);
}

static void writer_abandon(pb_texture_writer *w)
{
    (void)writer_end(w, false, NULL);
}

/* ---- tiles encoded apart ---- */

/* Per part of w's file, a context on no file (the header it writes is
 * dropped) with that part alone, whose pipeline keeps each chunk it
 * encodes: Core takes the parts of a file in order, and the tiles of one
 * part only in the file's order unless the line order is random; neither
 * the other parts nor the order of the chunks is any part of a chunk's
 * bytes. */
typedef struct exr_part_encoder {
    pb_exr_stream s;
    exr_context_t ctxt;
    exr_encoding e;
} exr_part_encoder;

typedef struct exr_encoder {
    exr_part_encoder *parts; /* made on their first tile */
    size_t count;
} exr_encoder;

static int64_t drop_write(exr_const_context_t ctxt, void *user, const void *buffer, uint64_t size,
                          uint64_t offset, exr_stream_error_func_ptr_t error_cb)
{
    (void)ctxt, (void)user, (void)buffer, (void)offset, (void)error_cb;
    return (int64_t)size;
}

static pb_result exr_encode_open(pb_texture_writer *w, pb_error *err)
{
    exr_encoder *ee = calloc(1, sizeof *ee);
    if (ee == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    w->backend = ee;
    ee->count = w->layout == PB_TEXTURE_LAYOUT_MIPMAP ? 1 : w->total_count;
    ee->parts = pb_calloc_array(ee->count, sizeof *ee->parts);
    if (ee->parts == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    return PB_OK;
}

static exr_result_t part_encoder_start(exr_part_encoder *pe, const pb_texture_writer *w, size_t p)
{
    pb_exr_stream_init(&pe->s, -1);
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = pb_exr_error_fn;
    init.user_data = &pe->s;
    init.write_fn = drop_write;
    exr_result_t rv = exr_start_write(&pe->ctxt, w->path, EXR_WRITE_FILE_DIRECTLY, &init);
    if (rv != EXR_ERR_SUCCESS)
        return rv;
    pb_exr_stream_bind(&pe->s, pe->ctxt);
    int part = 0;
    rv = add_part(pe->ctxt, w, p, EXR_LINEORDER_RANDOM_Y, &part);
    return rv == EXR_ERR_SUCCESS ? exr_write_header(pe->ctxt) : rv;
}

static pb_result exr_encode_tile(pb_texture_writer *w, size_t level, uint32_t tx, uint32_t ty,
                                 const float *pixels, size_t row_values, pb_texture_raw_tile *out,
                                 uint32_t *crc, pb_error *err)
{
    exr_encoder *ee = w->backend;
    const bool mip = w->layout == PB_TEXTURE_LAYOUT_MIPMAP;
    exr_part_encoder *pe = &ee->parts[mip ? 0 : level];
    exr_result_t rv = pe->ctxt ? EXR_ERR_SUCCESS : part_encoder_start(pe, w, mip ? 0 : level);
    if (rv == EXR_ERR_SUCCESS)
        rv = encode_chunk(pe->ctxt, 0, w, level, tx, ty, pixels, row_values, &pe->e, true, crc);
    if (rv != EXR_ERR_SUCCESS) {
        pb_error_set(err, PB_ERR_INTERNAL, w->path, 0, "cannot encode an OpenEXR tile: %s",
                     pb_exr_message(&pe->s, rv));
        pb_error_set_where(err, "tile (%u, %u), %s %zu", tx, ty, mip ? "level" : "image", level);
        return PB_ERR_INTERNAL;
    }
    const exr_encode_pipeline_t *enc = &pe->e.enc;
    const void *bytes = enc->compressed_buffer ? enc->compressed_buffer : enc->packed_buffer;
    size_t n = enc->compressed_buffer ? enc->compressed_bytes : (size_t)enc->packed_bytes;
    if (!pb_texture_raw_reserve(out, n))
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    memcpy(out->bytes, bytes, n);
    out->size = n;
    return PB_OK;
}

static void exr_encode_close(pb_texture_writer *w)
{
    exr_encoder *ee = w->backend;
    if (ee == NULL)
        return;
    for (size_t p = 0; ee->parts && p < ee->count; p++) {
        exr_part_encoder *pe = &ee->parts[p];
        if (pe->e.init)
            exr_encoding_destroy(pe->ctxt, &pe->e.enc);
        if (pe->ctxt) {
            exr_finish(&pe->ctxt);
            pb_exr_stream_unbind(&pe->s);
        }
    }
    free(ee->parts);
    free(ee);
    w->backend = NULL;
}

const pb_texture_backend pb_texture_exr_backend = {
    .format = PB_TEXTURE_EXR,
    .kind = "OpenEXR file",
    .is_magic = pb_exr_is_magic,
    .check_data = writer_check_data,
    .check_compression = writer_check_compression,
    .total_levels = writer_total_levels,
    .begin = writer_begin,
    .write_level = writer_write_level,
    .finish = writer_finish,
    .abandon = writer_abandon,
    .encode_open = exr_encode_open,
    .encode_tile = exr_encode_tile,
    .encode_close = exr_encode_close,
    .open = pb_texture_exr_open,
    .read_tile = pb_texture_exr_read_tile,
    .read_tile_native = pb_texture_exr_read_tile_native,
    .read_raw = pb_texture_exr_read_raw,
    .release = pb_texture_exr_release,
    .reopen = pb_texture_exr_reopen,
    .close = pb_texture_exr_close,
};
