/* Texture files, the OpenEXR back end: reading (the format, the Core
 * work-arounds and the checksums are described in texture_exr.c).
 *
 * Core reads through our callbacks on our own descriptor (pread), so Core
 * never opens the file itself, a budget can close and reopen the
 * descriptor while the context, its headers and chunk tables stay, and the
 * error callback fills per-file state while the header is parsed.  After
 * the open, tile reads may run on many threads at once: the callback then
 * records nothing (a shared handle has no safe "last error"), and each read
 * reports its own result code, file, level and tile.  Core's read context
 * is safe for concurrent chunk reads; each read uses its own decode
 * pipeline.  A tile's stored bytes are read with pread and checked against
 * their CRC-32 before Core decodes them. */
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
#include <fcntl.h>
#include <openexr.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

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

/* paintbake:tile_crc32 of part 0 into t->tile_crc, split per level or
 * image (absent only in version-1 files, from before checksums). */
static pb_result read_checksums(pb_texture *t, exr_context_t ctxt, pb_error *err)
{
    const exr_attribute_t *crc = find_attr(ctxt, PB_TEXTURE_EXR_PREFIX PB_TEXTURE_CRC_KEY);
    if (crc == NULL)
        return pb_texture_crc_absent(t, SIZE_MAX, err);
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
    pb_result r = PB_OK;
    size_t at = 0;
    for (size_t l = 0; l < t->info.level_count && r == PB_OK; l++) {
        size_t n = (size_t)t->levels[l].tiles_x * t->levels[l].tiles_y;
        memcpy(part_text, text + at * 8, n * 8);
        part_text[n * 8] = '\0';
        r = pb_texture_crc_decode(t, l, part_text, n, err);
        at += n;
    }
    free(part_text);
    return r;
}

/* User metadata: paintbake:<key> of part 0, other than our own fields. */
static pb_result read_user_meta(pb_texture *t, exr_context_t ctxt, const pb_texture_limits *limits,
                                pb_error *err)
{
    pb_result r = PB_OK;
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
    return r;
}

pb_result pb_texture_exr_open(pb_texture *t, const pb_texture_limits *limits, pb_error *err)
{
    exr_reader *er = calloc(1, sizeof *er);
    if (er == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    t->backend = er;
    er->s.fd = t->first_fd;
    t->first_fd = -1;
    t->has_identity = fstat(er->s.fd, &t->identity) == 0;
    exr_context_initializer_t init;
    pb_exr_read_initializer(&init, &er->s);
    init.max_image_width = (int)(limits->max_width > INT32_MAX ? INT32_MAX : limits->max_width);
    init.max_image_height = (int)(limits->max_height > INT32_MAX ? INT32_MAX : limits->max_height);
    init.max_tile_width = 4096;
    init.max_tile_height = 4096;
    int os_errno = 0;
    (void)pb_exr_read_failure(&er->s, EXR_ERR_SUCCESS, &os_errno); /* this open's record only */
    exr_result_t rv = exr_start_read(&er->ctxt, t->path, &init);
    int64_t hw = 0, hh = 0;
    if (rv != EXR_ERR_SUCCESS && pb_exr_header_window(er->s.fd, &hw, &hh) &&
        (hw > limits->max_width || hh > limits->max_height))
        return pb_error_set(err, PB_ERR_LIMIT, t->path, 0,
                            "image of %lldx%lld is over the limit of %ux%u", (long long)hw,
                            (long long)hh, limits->max_width, limits->max_height);
    /* Core 3.1.5 goes on past some failed allocations of the open and then
     * calls the file's chunks corrupt: any failure of the open counts. */
    pb_result cause = pb_exr_read_failure(&er->s, rv, &os_errno);
    if (cause == PB_ERR_NO_MEMORY)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0,
                            "out of memory reading the OpenEXR header");
    if (cause == PB_ERR_IO)
        return pb_error_set(err, PB_ERR_IO, t->path, 0, "cannot read the OpenEXR header: %s",
                            strerror(os_errno));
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
    if (version->i < PB_TEXTURE_OLDEST_FORMAT_VERSION || version->i > PB_TEXTURE_FORMAT_VERSION)
        return pb_error_set(err, PB_ERR_VERSION, t->path, 0,
                            "texture format version %d: this build reads versions %d to %d",
                            version->i, PB_TEXTURE_OLDEST_FORMAT_VERSION,
                            PB_TEXTURE_FORMAT_VERSION);
    t->info.version = (uint32_t)version->i;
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
    r = read_checksums(t, ctxt, err);
    if (r == PB_OK)
        r = read_user_meta(t, ctxt, limits, err);
    if (r != PB_OK)
        return r;
    atomic_store(&er->s.quiet, 1);
    return PB_OK;
}

static pb_result read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y, void *out,
                           bool native, pb_error *err)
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
    int os_errno = 0;
    (void)pb_exr_read_failure(&er->s, EXR_ERR_SUCCESS, &os_errno); /* this tile's record only */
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
            rv = cinfo.packed_size <= ((uint64_t)1 << 31) ? EXR_ERR_OUT_OF_MEMORY
                                                          : EXR_ERR_CORRUPT_CHUNK;
        } else if (pb_exr_read_fn(er->ctxt, &er->s, raw, cinfo.packed_size, cinfo.data_offset,
                                  NULL) != (int64_t)cinfo.packed_size) {
            rv = EXR_ERR_READ_IO; /* an OS error, or the file ends early */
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
        /* Core's code is not the cause: an allocation or a read that failed
         * on the way is said as that, whatever Core then made of it. */
        pb_result cause = pb_exr_read_failure(&er->s, rv, &os_errno);
        if (cause == PB_ERR_IO)
            r = pb_error_set(err, PB_ERR_IO, t->path, 0, "cannot read an OpenEXR tile: %s",
                             strerror(os_errno));
        else if (cause == PB_ERR_NO_MEMORY)
            r = pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0,
                             "out of memory reading an OpenEXR tile");
        else
            r = pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                             "corrupt or truncated OpenEXR tile: %s",
                             exr_get_default_error_message(rv));
        pb_error_set_where(err, "tile (%u, %u), %s %zu", tile_x, tile_y, mip ? "level" : "image",
                           level);
    }
    if (dec_init)
        exr_decoding_destroy(er->ctxt, &dec);
    free(planes);
    return r;
}

pb_result pb_texture_exr_read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                   float *out, pb_error *err)
{
    return read_tile(t, level, tile_x, tile_y, out, false, err);
}

pb_result pb_texture_exr_read_tile_native(pb_texture *t, size_t level, uint32_t tile_x,
                                          uint32_t tile_y, void *out, pb_error *err)
{
    return read_tile(t, level, tile_x, tile_y, out, true, err);
}

/* Core reads through our stream's descriptor only (pb_exr_read_fn), so the
 * context, its headers and chunk tables stay while the descriptor is closed. */
void pb_texture_exr_release(pb_texture *t)
{
    exr_reader *er = t->backend;
    if (er->s.fd >= 0)
        close(er->s.fd);
    er->s.fd = -1;
}

pb_result pb_texture_exr_reopen(pb_texture *t, pb_error *err)
{
    exr_reader *er = t->backend;
    int fd = -1;
    pb_result r = pb_texture_open_again(t, &fd, err);
    if (r != PB_OK)
        return r;
    er->s.fd = fd;
    return PB_OK;
}

void pb_texture_exr_close(pb_texture *t)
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

pb_result pb_texture_exr_read_raw(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                  pb_texture_raw_tile *raw, pb_error *err)
{
    exr_reader *er = t->backend;
    const bool mip = t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP;
    const int part = mip ? 0 : (int)level, lv = mip ? (int)level : 0;
    exr_chunk_info_t cinfo;
    bool ok = exr_read_tile_chunk_info(er->ctxt, part, (int)tile_x, (int)tile_y, lv, lv, &cinfo) ==
                  EXR_ERR_SUCCESS &&
              cinfo.packed_size > 0 && cinfo.packed_size <= ((uint64_t)1 << 31) &&
              pb_texture_raw_reserve(raw, (size_t)cinfo.packed_size) &&
              pread(er->s.fd, raw->bytes, (size_t)cinfo.packed_size, (off_t)cinfo.data_offset) ==
                  (ssize_t)cinfo.packed_size;
    raw->size = ok ? (size_t)cinfo.packed_size : 0;
    if (!ok) {
        pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                     "cannot read an OpenEXR tile's stored bytes (corrupt or truncated)");
        pb_error_set_where(err, "tile (%u, %u), %s %zu", tile_x, tile_y, mip ? "level" : "image",
                           level);
        return PB_ERR_CORRUPT;
    }
    return pb_texture_crc_check(t, level, tile_x, tile_y,
                                (uint32_t)crc32(0L, raw->bytes, (uInt)raw->size), err);
}
