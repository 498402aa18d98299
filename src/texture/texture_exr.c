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
 * temporary file or the reader's open (pread/pwrite), so Core never creates a "tmp.*" file of its
 * own, and the error callback fills per-file state while the header is written or parsed.  After
 * open, tile reads may run on many threads at once: the callback then records nothing (a shared
 * handle has no safe "last error"), and each read reports its own result code, file, level and
 * tile.  Core's read context is safe for concurrent chunk reads; each read
 * uses its own decode pipeline.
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
#include "texture/texture_backend.h"

#include "core/checked.h"
#include "core/exr_io.h"
#include "core/names.h"
#include "texture/texture_integrity.h"
#include "texture/texture_levels.h"
#include "texture/texture_meta.h"

#include <errno.h>
#include <fcntl.h>
#include <openexr.h>
#include <stdatomic.h>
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
    uint64_t crc_offset; /* of the placeholder's characters in the file; 0 = none */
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
    bool mip = w->layout == PB_TEXTURE_LAYOUT_MIPMAP;
    size_t parts = mip ? 1 : w->total_count;
    char channels[PB_TEXTURE_MAX_CHANNELS * (PB_TEXTURE_MAX_CHANNEL_NAME + 1) + 1] = "";
    for (uint32_t c = 0; c < w->channel_count; c++) {
        size_t len = strlen(channels);
        snprintf(channels + len, sizeof channels - len, "%s%s", c ? "," : "", w->channel_names[c]);
    }
    uint32_t display_w = 0, display_h = 0;
    for (size_t p = 0; p < parts; p++) {
        display_w = w->sizes[p].width > display_w ? w->sizes[p].width : display_w;
        display_h = w->sizes[p].height > display_h ? w->sizes[p].height : display_h;
    }
    for (size_t p = 0; p < parts && rv == EXR_ERR_SUCCESS; p++) {
        char name[32];
        snprintf(name, sizeof name, "image%zu", p);
        int part = 0;
        rv = exr_add_part(ew->ctxt, mip ? "" : name, EXR_STORAGE_TILED, &part);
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
            rv = exr_initialize_required_attr(ew->ctxt, part, &display, &data_window, 1.0f, &center,
                                              1.0f, EXR_LINEORDER_INCREASING_Y,
                                              exr_compression(w->compression));
        if (rv == EXR_ERR_SUCCESS && (w->compression == PB_TEXTURE_COMPRESSION_ZIP ||
                                      w->compression == PB_TEXTURE_COMPRESSION_ZIPS))
            rv = exr_set_zip_compression_level(ew->ctxt, part, w->zip_level);
        if (rv == EXR_ERR_SUCCESS)
            rv = exr_set_tile_descriptor(ew->ctxt, part, w->tile_width, w->tile_height,
                                         mip ? EXR_TILE_MIPMAP_LEVELS : EXR_TILE_ONE_LEVEL,
                                         EXR_TILE_ROUND_DOWN);
        for (uint32_t c = 0; c < w->channel_count && rv == EXR_ERR_SUCCESS; c++)
            rv = exr_add_channel(ew->ctxt, part, w->channel_names[c],
                                 w->data == PB_TEXTURE_FLOAT ? EXR_PIXEL_FLOAT : EXR_PIXEL_HALF,
                                 EXR_PERCEPTUALLY_LINEAR, 1, 1);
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

static pb_result writer_write_level(pb_texture_writer *w, size_t level, const float *pixels,
                                    pb_error *err)
{
    exr_writer *ew = w->backend;
    bool mip = w->layout == PB_TEXTURE_LAYOUT_MIPMAP;
    int part = mip ? 0 : (int)level, lv = mip ? (int)level : 0;
    pb_texture_size s = w->sizes[level];
    uint32_t nc = w->channel_count, tw = w->tile_width, th = w->tile_height;
    exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
    bool enc_init = false;
    exr_result_t rv = EXR_ERR_SUCCESS;
    uint32_t tx = 0, ty = 0, at_x = 0, at_y = 0; /* at_*: the tile being written */
    pb_exr_compress_wrap wrap = {NULL};
    size_t texel_bytes = (size_t)nc * (w->data == PB_TEXTURE_FLOAT ? 4 : 2);
    for (ty = 0; ty * th < s.height && rv == EXR_ERR_SUCCESS; ty++)
        for (tx = 0; tx * tw < s.width && rv == EXR_ERR_SUCCESS; tx++) {
            exr_chunk_info_t cinfo;
            at_x = tx;
            at_y = ty;
            rv = exr_write_tile_chunk_info(ew->ctxt, part, (int)tx, (int)ty, lv, lv, &cinfo);
            if (rv != EXR_ERR_SUCCESS)
                break;
            /* Work-around 1: clip against this level, not level 0. */
            uint32_t x0 = tx * tw, y0 = ty * th;
            const pb_texture_size part_size = pb_texture_tile_extent(s, tw, th, x0, y0);
            const uint32_t cw = part_size.width, ch = part_size.height;
            cinfo.width = (int32_t)cw;
            cinfo.height = (int32_t)ch;
            cinfo.unpacked_size = (uint64_t)cw * ch * texel_bytes;
            rv = enc_init ? exr_encoding_update(ew->ctxt, part, &cinfo, &enc)
                          : exr_encoding_initialize(ew->ctxt, part, &cinfo, &enc);
            if (rv != EXR_ERR_SUCCESS)
                break;
            enc_init = true;
            for (int c = 0; c < enc.channel_count && rv == EXR_ERR_SUCCESS; c++) {
                exr_coding_channel_info_t *chan = enc.channels + c;
                uint32_t k = 0;
                while (k < nc && strcmp(chan->channel_name, w->channel_names[k]) != 0)
                    k++;
                if (k == nc) {
                    rv = EXR_ERR_INVALID_ARGUMENT;
                    break;
                }
                chan->encode_from_ptr =
                    (const uint8_t *)(pixels + ((size_t)y0 * s.width + x0) * nc + k);
                chan->user_pixel_stride = (int32_t)(nc * sizeof(float));
                chan->user_line_stride = (int32_t)((size_t)s.width * nc * sizeof(float));
                chan->user_bytes_per_element = 4;
                chan->user_data_type = EXR_PIXEL_FLOAT;
            }
            if (rv == EXR_ERR_SUCCESS)
                rv = exr_encoding_choose_default_routines(ew->ctxt, part, &enc);
            if (rv == EXR_ERR_SUCCESS)
                pb_exr_wrap_compressor(&enc, &wrap);
            if (rv == EXR_ERR_SUCCESS)
                rv = exr_encoding_run(ew->ctxt, part, &enc);
            if (rv == EXR_ERR_SUCCESS) {
                /* the bytes Core wrote: the compressed buffer (the packed
                 * one itself when uncompressed) */
                const void *bytes =
                    enc.compressed_buffer ? enc.compressed_buffer : enc.packed_buffer;
                size_t n = enc.compressed_buffer ? enc.compressed_bytes : (size_t)enc.packed_bytes;
                uint32_t crc = (uint32_t)crc32(0L, bytes, (uInt)n);
                if (!pb_texture_crc_append(&ew->crc_text, &ew->crc_length, &ew->crc_capacity, crc))
                    rv = EXR_ERR_OUT_OF_MEMORY;
            }
        }
    if (enc_init)
        exr_encoding_destroy(ew->ctxt, &enc);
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

/* ---- reading ---- */

typedef struct exr_reader {
    pb_exr_stream s;
    exr_context_t ctxt;
    /* For each part, file channel index -> our channel index. */
    int map[PB_TEXTURE_MAX_IMAGES][PB_TEXTURE_MAX_CHANNELS];
} exr_reader;

static const exr_attribute_t *find_attr(exr_context_t ctxt, const char *name)
{
    const exr_attribute_t *a = NULL;
    if (exr_get_attribute_by_name(ctxt, 0, name, &a) != EXR_ERR_SUCCESS)
        return NULL;
    return a;
}

static pb_result check_part(pb_texture *t, exr_reader *er, int part,
                            const pb_texture_limits *limits, pb_error *err)
{
    exr_context_t ctxt = er->ctxt;
    bool mip = t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP;
    exr_storage_t storage;
    exr_attr_box2i_t dw;
    const exr_attr_chlist_t *list = NULL;
    uint32_t tw = 0, th = 0;
    exr_tile_level_mode_t lm;
    exr_tile_round_mode_t rm;
    pb_result r = PB_OK;
#define BAD(code, ...)                                                                             \
    do {                                                                                           \
        r = pb_error_set(err, code, t->path, 0, __VA_ARGS__);                                      \
        if (!mip)                                                                                  \
            pb_error_set_where(err, "image %d (OpenEXR part %d)", part, part);                     \
        return r;                                                                                  \
    } while (0)
    if (exr_get_storage(ctxt, part, &storage) != EXR_ERR_SUCCESS || storage != EXR_STORAGE_TILED)
        BAD(PB_ERR_INVALID_INPUT, "the image is not tiled");
    if (exr_get_data_window(ctxt, part, &dw) != EXR_ERR_SUCCESS ||
        exr_get_channels(ctxt, part, &list) != EXR_ERR_SUCCESS || list == NULL ||
        exr_get_tile_descriptor(ctxt, part, &tw, &th, &lm, &rm) != EXR_ERR_SUCCESS)
        BAD(PB_ERR_CORRUPT, "incomplete OpenEXR header");
    int64_t w64 = (int64_t)dw.max.x - dw.min.x + 1, h64 = (int64_t)dw.max.y - dw.min.y + 1;
    if (w64 < 1 || h64 < 1 || w64 > limits->max_width || h64 > limits->max_height)
        BAD(PB_ERR_LIMIT, "image of %lldx%lld is empty or over the limit of %ux%u", (long long)w64,
            (long long)h64, limits->max_width, limits->max_height);
    if (dw.min.x != 0 || dw.min.y != 0)
        BAD(PB_ERR_CORRUPT, "data window does not start at (0, 0)");
    if (tw < 16 || th < 16 || tw % 16 || th % 16 || tw > 4096 || th > 4096)
        BAD(PB_ERR_CORRUPT, "tile size %ux%u", tw, th);
    if (part == 0) {
        t->info.tile_width = tw;
        t->info.tile_height = th;
    } else if (tw != t->info.tile_width || th != t->info.tile_height) {
        BAD(PB_ERR_CORRUPT, "tile size %ux%u differs from image 0's", tw, th);
    }
    exr_compression_t comp = EXR_COMPRESSION_NONE;
    if (exr_get_compression(ctxt, part, &comp) != EXR_ERR_SUCCESS)
        BAD(PB_ERR_CORRUPT, "no compression attribute");
    if (part == 0) {
        switch (comp) {
        case EXR_COMPRESSION_NONE:
            t->info.compression = PB_TEXTURE_COMPRESSION_NONE;
            break;
        case EXR_COMPRESSION_RLE:
            t->info.compression = PB_TEXTURE_COMPRESSION_RLE;
            break;
        case EXR_COMPRESSION_ZIPS:
            t->info.compression = PB_TEXTURE_COMPRESSION_ZIPS;
            break;
        case EXR_COMPRESSION_ZIP:
            t->info.compression = PB_TEXTURE_COMPRESSION_ZIP;
            break;
        case EXR_COMPRESSION_PIZ:
            t->info.compression = PB_TEXTURE_COMPRESSION_PIZ;
            break;
        default:
            BAD(PB_ERR_CORRUPT, "compression %d: paintbake writes none, rle, zips, zip or piz",
                (int)comp);
        }
    }
    if (mip ? (lm != EXR_TILE_MIPMAP_LEVELS || rm != EXR_TILE_ROUND_DOWN)
            : lm != EXR_TILE_ONE_LEVEL)
        BAD(PB_ERR_CORRUPT, "level mode %d / rounding %d does not match the %s layout", (int)lm,
            (int)rm, pb_texture_layout_name(t->info.layout));
    if ((uint32_t)list->num_channels != t->info.channel_count)
        BAD(PB_ERR_CORRUPT, "%d %s, but paintbake:channels names %u", list->num_channels,
            pb_plural((size_t)list->num_channels, "channel", "channels"), t->info.channel_count);
    for (int i = 0; i < list->num_channels; i++) {
        const exr_attr_chlist_entry_t *e = list->entries + i;
        int k = -1;
        for (uint32_t c = 0; c < t->info.channel_count; c++)
            if (strcmp(e->name.str, t->channel_names[c]) == 0)
                k = (int)c;
        if (k < 0)
            BAD(PB_ERR_CORRUPT, "channel %s is not in paintbake:channels", e->name.str);
        er->map[part][i] = k;
        pb_texture_data d;
        if (e->pixel_type == EXR_PIXEL_HALF)
            d = PB_TEXTURE_HALF;
        else if (e->pixel_type == EXR_PIXEL_FLOAT)
            d = PB_TEXTURE_FLOAT;
        else
            BAD(PB_ERR_CORRUPT, "channel %s is neither half nor float", e->name.str);
        if (part == 0 && i == 0)
            t->info.data = d;
        else if (d != t->info.data)
            BAD(PB_ERR_CORRUPT, "channels of different data types");
        if (e->x_sampling != 1 || e->y_sampling != 1)
            BAD(PB_ERR_CORRUPT, "channel %s is subsampled", e->name.str);
    }
    uint32_t w = (uint32_t)w64, h = (uint32_t)h64;
    if (mip) {
        int32_t lx = 0, ly = 0;
        if (exr_get_tile_levels(ctxt, 0, &lx, &ly) != EXR_ERR_SUCCESS || lx != ly ||
            (size_t)lx != pb_texture_full_level_count(w, h))
            BAD(PB_ERR_CORRUPT, "%d x %d mip levels for %ux%u", lx, ly, w, h);
        if (t->info.supplied_level_count > (size_t)lx)
            BAD(PB_ERR_CORRUPT, "paintbake:supplied_levels %zu is over the %d %s",
                t->info.supplied_level_count, lx, pb_plural((size_t)lx, "level", "levels"));
        t->levels = pb_calloc_array((size_t)lx, sizeof *t->levels);
        if (t->levels == NULL)
            BAD(PB_ERR_NO_MEMORY, "out of memory");
        t->info.level_count = (size_t)lx;
        for (int j = 0; j < lx; j++) {
            int32_t lw = 0, lh = 0;
            pb_texture_size want = pb_texture_level_size(w, h, (size_t)j);
            if (exr_get_level_sizes(ctxt, 0, j, j, &lw, &lh) != EXR_ERR_SUCCESS ||
                (uint32_t)lw != want.width || (uint32_t)lh != want.height)
                BAD(PB_ERR_CORRUPT, "level %d is %dx%d, the mip chain needs %ux%u", j, lw, lh,
                    want.width, want.height);
            t->levels[j] = (pb_texture_level_info){
                want.width, want.height, (want.width + tw - 1) / tw, (want.height + th - 1) / th};
        }
    } else {
        t->levels[part] = (pb_texture_level_info){w, h, (w + tw - 1) / tw, (h + th - 1) / th};
    }
#undef BAD
    return PB_OK;
}

static pb_result reader_open(pb_texture *t, const pb_texture_limits *limits, pb_error *err)
{
    exr_reader *er = calloc(1, sizeof *er);
    if (er == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    t->backend = er;
    er->s.fd = open(t->path, O_RDONLY | O_CLOEXEC);
    if (er->s.fd < 0)
        return pb_error_set(err, PB_ERR_IO, t->path, 0, "cannot open: %s", strerror(errno));
    t->has_identity = fstat(er->s.fd, &t->identity) == 0;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = pb_exr_error_fn;
    init.user_data = &er->s;
    init.read_fn = pb_exr_read_fn;
    init.size_fn = pb_exr_size_fn;
    init.max_image_width = (int)(limits->max_width > INT32_MAX ? INT32_MAX : limits->max_width);
    init.max_image_height = (int)(limits->max_height > INT32_MAX ? INT32_MAX : limits->max_height);
    init.max_tile_width = 4096;
    init.max_tile_height = 4096;
    init.flags = EXR_CONTEXT_FLAG_DISABLE_CHUNK_RECONSTRUCTION;
    exr_result_t rv = exr_start_read(&er->ctxt, t->path, &init);
    int64_t hw = 0, hh = 0;
    if (rv != EXR_ERR_SUCCESS && pb_exr_header_window(er->s.fd, &hw, &hh) &&
        (hw > limits->max_width || hh > limits->max_height))
        return pb_error_set(err, PB_ERR_LIMIT, t->path, 0,
                            "image of %lldx%lld is over the limit of %ux%u", (long long)hw,
                            (long long)hh, limits->max_width, limits->max_height);
    if (rv != EXR_ERR_SUCCESS)
        return pb_error_set(err, PB_ERR_PARSE, t->path, 0,
                            "corrupt or truncated OpenEXR header: %s", pb_exr_message(&er->s, rv));
    exr_context_t ctxt = er->ctxt;
    const exr_attribute_t *version = find_attr(ctxt, PB_TEXTURE_EXR_PREFIX "version");
    if (version == NULL)
        return pb_error_set(err, PB_ERR_INVALID_INPUT, t->path, 0,
                            "not a paintbake texture: no paintbake:version attribute");
    if (version->type != EXR_ATTR_INT)
        return pb_error_set(err, PB_ERR_PARSE, t->path, 0, "paintbake:version is not an int");
    if (version->i != PB_TEXTURE_FORMAT_VERSION)
        return pb_error_set(err, PB_ERR_VERSION, t->path, 0,
                            "texture format version %d: this build reads version %d", version->i,
                            PB_TEXTURE_FORMAT_VERSION);
    t->info.version = PB_TEXTURE_FORMAT_VERSION;
    const exr_attribute_t *layout = find_attr(ctxt, PB_TEXTURE_EXR_PREFIX "layout");
    const exr_attribute_t *channels = find_attr(ctxt, PB_TEXTURE_EXR_PREFIX "channels");
    const exr_attribute_t *supplied = find_attr(ctxt, PB_TEXTURE_EXR_PREFIX "supplied_levels");
    if (layout == NULL || layout->type != EXR_ATTR_STRING || layout->string == NULL ||
        channels == NULL || channels->type != EXR_ATTR_STRING || channels->string == NULL ||
        supplied == NULL || supplied->type != EXR_ATTR_INT)
        return pb_error_set(err, PB_ERR_PARSE, t->path, 0,
                            "paintbake:layout, paintbake:channels or paintbake:supplied_levels "
                            "is missing or of the wrong type");
    if (strcmp(layout->string->str, "mipmap") == 0)
        t->info.layout = PB_TEXTURE_LAYOUT_MIPMAP;
    else if (strcmp(layout->string->str, "subimages") == 0)
        t->info.layout = PB_TEXTURE_LAYOUT_SUBIMAGES;
    else
        return pb_error_set(err, PB_ERR_PARSE, t->path, 0, "unknown paintbake:layout \"%s\"",
                            layout->string->str);
    if (!pb_texture_set_channels(t, channels->string->str))
        return pb_error_set(err, PB_ERR_PARSE, t->path, 0, "malformed paintbake:channels \"%s\"",
                            channels->string->str);
    if (supplied->i < 1 || supplied->i > PB_TEXTURE_MAX_IMAGES)
        return pb_error_set(err, PB_ERR_PARSE, t->path, 0, "paintbake:supplied_levels %d",
                            supplied->i);
    t->info.supplied_level_count = (size_t)supplied->i;
    int parts = 0;
    if (exr_get_count(ctxt, &parts) != EXR_ERR_SUCCESS || parts < 1)
        return pb_error_set(err, PB_ERR_CORRUPT, t->path, 0, "no OpenEXR parts");
    pb_result r = PB_OK;
    if (t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP) {
        if (parts != 1)
            return pb_error_set(err, PB_ERR_CORRUPT, t->path, 0, "a mipmap of %d parts", parts);
        r = check_part(t, er, 0, limits, err);
    } else {
        if ((size_t)parts != t->info.supplied_level_count)
            return pb_error_set(
                err, PB_ERR_CORRUPT, t->path, 0, "%d %s, but paintbake:supplied_levels says %zu",
                parts, pb_plural((size_t)parts, "part", "parts"), t->info.supplied_level_count);
        t->levels = pb_calloc_array((size_t)parts, sizeof *t->levels);
        if (t->levels == NULL)
            return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
        t->info.level_count = (size_t)parts;
        for (int p = 0; p < parts && r == PB_OK; p++)
            r = check_part(t, er, p, limits, err);
    }
    if (r != PB_OK)
        return r;
    const exr_attribute_t *crc = find_attr(ctxt, PB_TEXTURE_EXR_PREFIX PB_TEXTURE_CRC_KEY);
    if (crc != NULL) { /* absent in files from before checksums */
        if (crc->type != EXR_ATTR_STRING || crc->string == NULL || crc->string->str == NULL)
            return pb_error_set(err, PB_ERR_PARSE, t->path, 0,
                                "paintbake:" PB_TEXTURE_CRC_KEY " is not a string");
        t->tile_crc = pb_calloc_array(t->info.level_count, sizeof *t->tile_crc);
        if (t->tile_crc == NULL)
            return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
        size_t total = 0;
        for (size_t l = 0; l < t->info.level_count; l++)
            total += (size_t)t->levels[l].tiles_x * t->levels[l].tiles_y;
        const char *text = crc->string->str;
        if (strlen(text) != total * 8)
            return pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                                "paintbake:" PB_TEXTURE_CRC_KEY
                                ": %zu hex %s for %zu %s (8 per tile expected)",
                                strlen(text), pb_plural(strlen(text), "digit", "digits"), total,
                                pb_plural(total, "tile", "tiles"));
        char *part_text = malloc(total * 8 + 1);
        if (part_text == NULL)
            return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
        size_t at = 0;
        for (size_t l = 0; l < t->info.level_count && r == PB_OK; l++) {
            size_t n = (size_t)t->levels[l].tiles_x * t->levels[l].tiles_y;
            memcpy(part_text, text + at * 8, n * 8);
            part_text[n * 8] = '\0';
            r = pb_texture_crc_decode(t, l, part_text, n, err);
            at += n;
        }
        free(part_text);
        if (r != PB_OK)
            return r;
    }
    /* User metadata: paintbake:<key>, other than our own fields. */
    int32_t count = 0;
    size_t bytes = 0;
    if (exr_get_attribute_count(ctxt, 0, &count) != EXR_ERR_SUCCESS)
        return pb_error_set(err, PB_ERR_CORRUPT, t->path, 0, "unreadable attribute list");
    size_t prefix = strlen(PB_TEXTURE_EXR_PREFIX);
    for (int32_t i = 0; i < count && r == PB_OK; i++) {
        const exr_attribute_t *a = NULL;
        if (exr_get_attribute_by_index(ctxt, 0, EXR_ATTR_LIST_FILE_ORDER, i, &a) !=
                EXR_ERR_SUCCESS ||
            a == NULL)
            return pb_error_set(err, PB_ERR_CORRUPT, t->path, 0, "unreadable attribute %d", i);
        if (strncmp(a->name, PB_TEXTURE_EXR_PREFIX, prefix) != 0)
            continue;
        const char *key = a->name + prefix;
        if (pb_texture_meta_key_reserved(key))
            continue;
        if (a->type == EXR_ATTR_INT) {
            r = pb_texture_add_meta(t, key, PB_TEXTURE_META_INT, NULL, a->i, err);
        } else if (a->type == EXR_ATTR_STRING && a->string) {
            bytes += (size_t)(a->string->length > 0 ? a->string->length : 0);
            if (bytes > limits->max_metadata_bytes)
                return pb_error_set(err, PB_ERR_LIMIT, t->path, 0,
                                    "metadata over the limit of %zu bytes",
                                    limits->max_metadata_bytes);
            r = pb_texture_add_meta(t, key, PB_TEXTURE_META_STRING, a->string->str, 0, err);
        }
    }
    if (r != PB_OK)
        return r;
    atomic_store(&er->s.quiet, 1);
    return PB_OK;
}

static pb_result reader_read(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                             void *out, bool native, pb_error *err)
{
    exr_reader *er = t->backend;
    bool mip = t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP;
    int part = mip ? 0 : (int)level, lv = mip ? (int)level : 0;
    const pb_texture_level_info *li = t->levels + level;
    uint32_t nc = t->info.channel_count, tw = t->info.tile_width, th = t->info.tile_height;
    uint32_t x0 = tile_x * tw, y0 = tile_y * th;
    const pb_texture_size part_size =
        pb_texture_tile_extent((pb_texture_size){li->width, li->height}, tw, th, x0, y0);
    const uint32_t cw = part_size.width, ch = part_size.height;
    exr_chunk_info_t cinfo;
    exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
    bool dec_init = false;
    /* Floats, or the file's own type (half or float) when native. */
    const size_t elem = native ? pb_texture_data_bytes(t->info.data) : sizeof(float);
    const exr_pixel_type_t elem_type =
        native && t->info.data == PB_TEXTURE_HALF ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT;
    unsigned char *planes = NULL;
    pb_result r = PB_OK;
    exr_result_t rv =
        exr_read_tile_chunk_info(er->ctxt, part, (int)tile_x, (int)tile_y, lv, lv, &cinfo);
    if (rv == EXR_ERR_SUCCESS && (cinfo.width != (int32_t)cw || cinfo.height != (int32_t)ch))
        rv = EXR_ERR_CORRUPT_CHUNK;
    if (rv == EXR_ERR_SUCCESS && t->tile_crc && t->tile_crc[level]) {
        /* the stored bytes, before Core decodes them */
        unsigned char *raw = cinfo.packed_size <= ((uint64_t)1 << 31)
                                 ? malloc(cinfo.packed_size ? (size_t)cinfo.packed_size : 1)
                                 : NULL;
        if (raw == NULL) {
            rv = EXR_ERR_CORRUPT_CHUNK;
        } else if (pread(er->s.fd, raw, (size_t)cinfo.packed_size, (off_t)cinfo.data_offset) !=
                   (ssize_t)cinfo.packed_size) {
            rv = EXR_ERR_CORRUPT_CHUNK;
        } else {
            r = pb_texture_crc_check(t, level, tile_x, tile_y,
                                     (uint32_t)crc32(0L, raw, (uInt)cinfo.packed_size), err);
        }
        free(raw);
        if (r != PB_OK)
            return r;
    }
    if (rv == EXR_ERR_SUCCESS) {
        rv = exr_decoding_initialize(er->ctxt, part, &cinfo, &dec);
        dec_init = rv == EXR_ERR_SUCCESS;
    }
    if (rv == EXR_ERR_SUCCESS && (uint32_t)dec.channel_count != nc)
        rv = EXR_ERR_CORRUPT_CHUNK;
    size_t plane = (size_t)cw * ch;
    if (rv == EXR_ERR_SUCCESS) {
        /* Planar floats, one plane per file channel, then interleaved by
         * name: Core 3.1.5's half unpacker into interleaved 4-channel
         * destinations was seen to swap channels (src/image/image_exr.c). */
        planes = pb_calloc_array(plane * nc, elem);
        if (planes == NULL)
            rv = EXR_ERR_OUT_OF_MEMORY;
    }
    for (int c = 0; rv == EXR_ERR_SUCCESS && c < dec.channel_count; c++) {
        exr_coding_channel_info_t *chan = dec.channels + c;
        if (chan->width != (int32_t)cw || chan->height != (int32_t)ch) {
            rv = EXR_ERR_CORRUPT_CHUNK;
            break;
        }
        chan->decode_to_ptr = planes + (size_t)c * plane * elem;
        chan->user_pixel_stride = (int32_t)elem;
        chan->user_line_stride = (int32_t)(cw * elem);
        chan->user_bytes_per_element = (int16_t)elem;
        chan->user_data_type = (uint16_t)elem_type;
    }
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_decoding_choose_default_routines(er->ctxt, part, &dec);
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_decoding_run(er->ctxt, part, &dec);
    if (rv == EXR_ERR_SUCCESS) {
        unsigned char *dst = out;
        memset(dst, 0, (size_t)tw * th * nc * elem);
        for (int c = 0; c < dec.channel_count; c++) {
            /* dec.channels follow the file's (sorted) channel list. */
            int k = er->map[part][c];
            const unsigned char *src = planes + (size_t)c * plane * elem;
            for (uint32_t y = 0; y < ch; y++)
                for (uint32_t x = 0; x < cw; x++) {
                    unsigned char *d = dst + (((size_t)y * tw + x) * nc + (size_t)k) * elem;
                    const unsigned char *e = src + ((size_t)y * cw + x) * elem;
                    if (elem == 4) /* constant sizes: moves, not calls */
                        memcpy(d, e, 4);
                    else
                        memcpy(d, e, 2);
                }
        }
    } else {
        r = pb_error_set(err, rv == EXR_ERR_OUT_OF_MEMORY ? PB_ERR_NO_MEMORY : PB_ERR_CORRUPT,
                         t->path, 0, "corrupt or truncated OpenEXR tile: %s",
                         exr_get_default_error_message(rv));
        pb_error_set_where(err, "tile (%u, %u), %s %zu", tile_x, tile_y, mip ? "level" : "image",
                           level);
    }
    if (dec_init)
        exr_decoding_destroy(er->ctxt, &dec);
    free(planes);
    return r;
}

static pb_result reader_read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                  float *out, pb_error *err)
{
    return reader_read(t, level, tile_x, tile_y, out, false, err);
}

static pb_result reader_read_tile_native(pb_texture *t, size_t level, uint32_t tile_x,
                                         uint32_t tile_y, void *out, pb_error *err)
{
    return reader_read(t, level, tile_x, tile_y, out, true, err);
}

/* Core reads through our stream's descriptor only (pb_exr_read_fn), so the
 * context, its headers and chunk tables stay while the descriptor is closed. */
static void reader_release(pb_texture *t)
{
    exr_reader *er = t->backend;
    if (er->s.fd >= 0)
        close(er->s.fd);
    er->s.fd = -1;
}

static pb_result reader_reopen(pb_texture *t, pb_error *err)
{
    exr_reader *er = t->backend;
    int fd = open(t->path, O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return pb_error_set(err, PB_ERR_IO, t->path, 0, "cannot open the file again: %s",
                            strerror(errno));
    pb_result r = pb_texture_check_same_file(t, fd, err);
    if (r != PB_OK) {
        close(fd);
        return r;
    }
    er->s.fd = fd;
    return PB_OK;
}

static void reader_close(pb_texture *t)
{
    exr_reader *er = t->backend;
    if (er == NULL)
        return;
    if (er->ctxt)
        exr_finish(&er->ctxt);
    if (er->s.fd >= 0)
        close(er->s.fd);
    free(er);
    t->backend = NULL;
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
    .open = reader_open,
    .read_tile = reader_read_tile,
    .read_tile_native = reader_read_tile_native,
    .release = reader_release,
    .reopen = reader_reopen,
    .close = reader_close,
};
