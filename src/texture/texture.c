/* Texture files, the format-neutral part: validating a description and
 * the writer's level bookkeeping (the OpenEXR levels a caller does not
 * supply are filtered here), the reader's open and bounds checks, and the
 * dispatch of both to a format's back end through its table
 * (texture_backend.h), picked once per writer or reader.
 *
 * Atomicity: the file is written into a temporary beside the target
 * (core/atomic_file.h) through the writer's own descriptor (OpenEXRCore is
 * given write callbacks, so it never creates its own "tmp.*" file), then
 * synced, renamed over the target and the directory synced.  Every failure
 * path goes through pb_texture_writer_close, which removes the temporary. */
#define _POSIX_C_SOURCE 200809L
#include "texture/texture_backend.h"
#include "texture/texture_copy.h"

#include "core/struct_size.h"
#include "core/checked.h"
#include "core/names.h"
#include "core/open_beneath.h"
#include "texture/texture_at.h"
#include "texture/texture_levels.h"
#include "texture/texture_meta.h"

#include <errno.h>
#include <fcntl.h>
#include <unistd.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { PB_TEXTURE_MAX_EDGE = 1u << 24 };

pb_result pb_texture_compression_parse(const char *name, pb_texture_format format,
                                       pb_texture_compression *out, pb_error *err)
{
    static const struct {
        const char *name;
        pb_texture_compression value;
        int exr_only;
    } known[] = {
        {"default", PB_TEXTURE_COMPRESSION_DEFAULT, 0}, {"none", PB_TEXTURE_COMPRESSION_NONE, 0},
        {"zip", PB_TEXTURE_COMPRESSION_ZIP, 0},         {"deflate", PB_TEXTURE_COMPRESSION_ZIP, 0},
        {"zips", PB_TEXTURE_COMPRESSION_ZIPS, 1},       {"rle", PB_TEXTURE_COMPRESSION_RLE, 1},
        {"piz", PB_TEXTURE_COMPRESSION_PIZ, 1}};
    static const struct {
        const char *name;
        const char *why;
    } refused[] = {
        {"pxr24", "it rounds 32-bit floats to 24 bits (lossy)"},
        {"b44", "it is lossy, and OpenEXRCore 3.1.5 failed a B44 round trip"},
        {"b44a", "it is lossy, and OpenEXRCore 3.1.5 failed a B44 round trip"},
        {"dwaa", "it is lossy and not implemented in OpenEXRCore 3.1.5"},
        {"dwab", "it is lossy and not implemented in OpenEXRCore 3.1.5"},
        {"jpeg", "it is lossy"},
        {"lzw", "baked textures use deflate (zip) with a predictor, as maketx does"},
    };
    if (name == NULL || out == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "NULL compression name");
    for (size_t i = 0; i < sizeof known / sizeof known[0]; i++)
        if (strcmp(name, known[i].name) == 0) {
            if (known[i].exr_only && format != PB_TEXTURE_EXR)
                return pb_error_set(err, PB_ERR_UNSUPPORTED, NULL, 0,
                                    "compression '%s' exists only for OpenEXR; TIFF textures "
                                    "take none or zip",
                                    name);
            *out = known[i].value;
            return PB_OK;
        }
    for (size_t i = 0; i < sizeof refused / sizeof refused[0]; i++)
        if (strcmp(name, refused[i].name) == 0)
            return pb_error_set(err, PB_ERR_UNSUPPORTED, NULL, 0,
                                "compression '%s' is refused: %s; use none, zip%s", name,
                                refused[i].why,
                                format == PB_TEXTURE_EXR ? ", zips, rle or piz" : "");
    return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                        "unknown compression '%s': expected none, zip%s", name,
                        format == PB_TEXTURE_EXR ? ", zips, rle or piz" : "");
}

static void default_channel_name(uint32_t count, uint32_t c, char *out, size_t size)
{
    static const char *const small[5][4] = {
        {0}, {"Y"}, {"Y", "A"}, {"R", "G", "B"}, {"R", "G", "B", "A"}};
    if (count <= 4)
        snprintf(out, size, "%s", small[count][c]);
    else
        snprintf(out, size, "C%u", c);
}

static const pb_texture_backend *const backends[] = {&pb_texture_tiff_backend,
                                                     &pb_texture_exr_backend};

static const pb_texture_backend *backend_for_format(pb_texture_format format)
{
    for (size_t i = 0; i < sizeof backends / sizeof backends[0]; i++)
        if (backends[i]->format == format)
            return backends[i];
    return NULL;
}

#define BAD(...) pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0, __VA_ARGS__)

/* The channel names, given or default, into the writer. */
static pb_result check_channels(const char *path, const pb_texture_desc *d, pb_texture_writer *w,
                                pb_error *err)
{
    if (d->channel_count < 1 || d->channel_count > PB_TEXTURE_MAX_CHANNELS)
        return BAD("channel count %u: 1 to %d are supported", d->channel_count,
                   PB_TEXTURE_MAX_CHANNELS);
    for (uint32_t i = 0; i < d->channel_count; i++) {
        if (d->channel_names) {
            const char *n = d->channel_names[i];
            if (n == NULL || !pb_texture_valid_channel_name(n))
                return BAD("channel %u: name '%s' is not 1 to %d characters of [A-Za-z0-9_.-]", i,
                           n ? n : "(null)", PB_TEXTURE_MAX_CHANNEL_NAME);
            snprintf(w->channel_names[i], sizeof w->channel_names[i], "%s", n);
        } else {
            default_channel_name(d->channel_count, i, w->channel_names[i],
                                 sizeof w->channel_names[i]);
        }
        for (uint32_t k = 0; k < i; k++)
            if (strcmp(w->channel_names[k], w->channel_names[i]) == 0)
                return BAD("channel name '%s' is given twice", w->channel_names[i]);
    }
    return PB_OK;
}

/* The levels or images the caller supplies; *total: those the file holds. */
static pb_result check_levels(const char *path, const pb_texture_desc *d,
                              const pb_texture_backend *ops, size_t *total, pb_error *err)
{
    *total = d->level_count;
    if (d->layout == PB_TEXTURE_LAYOUT_MIPMAP) {
        if (d->width < 1 || d->height < 1 || d->width > PB_TEXTURE_MAX_EDGE ||
            d->height > PB_TEXTURE_MAX_EDGE)
            return BAD("level 0 of %ux%u: each side must be 1 to %u", d->width, d->height,
                       (unsigned)PB_TEXTURE_MAX_EDGE);
        size_t full = pb_texture_full_level_count(d->width, d->height);
        if (d->level_count < 1 || d->level_count > full)
            return BAD("%zu levels for %ux%u: 1 to %zu (down to 1x1) are possible", d->level_count,
                       d->width, d->height, full);
        *total = ops->total_levels(d->level_count, full);
        return PB_OK;
    }
    if (d->level_count < 1 || d->level_count > PB_TEXTURE_MAX_IMAGES)
        return BAD("%zu images: 1 to %d are supported", d->level_count, PB_TEXTURE_MAX_IMAGES);
    if (d->image_sizes == NULL)
        return BAD("subimage layout without image sizes");
    for (size_t j = 0; j < d->level_count; j++)
        if (d->image_sizes[j].width < 1 || d->image_sizes[j].height < 1 ||
            d->image_sizes[j].width > PB_TEXTURE_MAX_EDGE ||
            d->image_sizes[j].height > PB_TEXTURE_MAX_EDGE)
            return BAD("image %zu of %ux%u: each side must be 1 to %u", j, d->image_sizes[j].width,
                       d->image_sizes[j].height, (unsigned)PB_TEXTURE_MAX_EDGE);
    return PB_OK;
}

static pb_result check_meta(const char *path, const pb_texture_desc *d, pb_error *err)
{
    if (d->meta_count > 0 && d->meta == NULL)
        return BAD("meta_count %zu with no metadata", d->meta_count);
    for (size_t i = 0; i < d->meta_count; i++) {
        const pb_texture_meta *m = d->meta + i;
        if (m->key == NULL || !pb_texture_valid_meta_key(m->key))
            return BAD("metadata key '%s': 1 to %d characters of [A-Za-z0-9_.], starting with a "
                       "letter",
                       m->key ? m->key : "(null)", PB_TEXTURE_MAX_META_KEY);
        if (pb_texture_meta_key_reserved(m->key))
            return BAD("metadata key '%s' is reserved", m->key);
        if (m->type != PB_TEXTURE_META_STRING && m->type != PB_TEXTURE_META_INT)
            return BAD("metadata '%s': unknown type %d", m->key, (int)m->type);
        if (m->type == PB_TEXTURE_META_STRING &&
            (m->string_value == NULL || strlen(m->string_value) > INT32_MAX / 2))
            return BAD("metadata '%s': NULL or oversized string", m->key);
        for (size_t k = 0; k < i; k++)
            if (strcmp(d->meta[k].key, m->key) == 0)
                return BAD("metadata key '%s' is given twice", m->key);
    }
    return PB_OK;
}

/* Checks the description and fills the writer's settings and back end. */
static pb_result check_desc(const char *path, const pb_texture_desc *d, pb_texture_writer *w,
                            pb_error *err)
{
    const pb_texture_backend *ops = backend_for_format(d->format);
    if (ops == NULL)
        return BAD("unknown texture format %d", (int)d->format);
    if (d->layout != PB_TEXTURE_LAYOUT_MIPMAP && d->layout != PB_TEXTURE_LAYOUT_SUBIMAGES)
        return BAD("unknown texture layout %d", (int)d->layout);
    if (d->data != PB_TEXTURE_HALF && d->data != PB_TEXTURE_FLOAT && d->data != PB_TEXTURE_UINT8 &&
        d->data != PB_TEXTURE_UINT16)
        return BAD("unknown texture data type %d", (int)d->data);
    pb_result r = ops->check_data(path, d->data, err);
    if (r != PB_OK)
        return r;
    pb_texture_compression c = d->compression;
    if (c == PB_TEXTURE_COMPRESSION_DEFAULT)
        c = PB_TEXTURE_COMPRESSION_ZIP;
    if (c != PB_TEXTURE_COMPRESSION_NONE && c != PB_TEXTURE_COMPRESSION_ZIP &&
        c != PB_TEXTURE_COMPRESSION_ZIPS && c != PB_TEXTURE_COMPRESSION_RLE &&
        c != PB_TEXTURE_COMPRESSION_PIZ)
        return BAD("unknown compression %d", (int)c);
    r = ops->check_compression(path, c, err);
    if (r == PB_OK)
        r = check_channels(path, d, w, err);
    if (r != PB_OK)
        return r;
    uint32_t tw = d->tile_width ? d->tile_width : PB_TEXTURE_DEFAULT_TILE;
    uint32_t th = d->tile_height ? d->tile_height : PB_TEXTURE_DEFAULT_TILE;
    if (tw % 16 || th % 16 || tw > 4096 || th > 4096)
        return BAD("tile size %ux%u: each side must be a multiple of 16 up to 4096 (libtiff "
                   "refuses others)",
                   tw, th);
    size_t total = 0;
    r = check_levels(path, d, ops, &total, err);
    if (r == PB_OK)
        r = check_meta(path, d, err);
    if (r != PB_OK)
        return r;
    if (d->zip_level < 0 || d->zip_level > 9)
        return BAD("zip level %d: 1 to 9, or 0 for the default (%d)", d->zip_level,
                   PB_TEXTURE_DEFAULT_ZIP_LEVEL);
    if (d->flags & ~(uint32_t)PB_TEXTURE_WRITE_NO_SYNC)
        return BAD("unknown writer flags 0x%x", (unsigned)d->flags);
    w->ops = ops;
    w->zip_level = d->zip_level ? d->zip_level : PB_TEXTURE_DEFAULT_ZIP_LEVEL;
    w->format = d->format;
    w->layout = d->layout;
    w->data = d->data;
    w->compression = c;
    w->channel_count = d->channel_count;
    w->tile_width = tw;
    w->tile_height = th;
    w->supplied_count = d->level_count;
    w->total_count = total;
    w->sizes = pb_calloc_array(total, sizeof *w->sizes);
    if (w->sizes == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
    for (size_t j = 0; j < total; j++)
        w->sizes[j] = d->layout == PB_TEXTURE_LAYOUT_MIPMAP
                          ? pb_texture_level_size(d->width, d->height, j)
                          : d->image_sizes[j];
    return PB_OK;
}

#undef BAD

pb_result pb_texture_writer_open(const char *path, const pb_texture_desc *desc,
                                 pb_texture_writer **out, pb_error *err)
{
    if (out == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0, "NULL output");
    *out = NULL;
    if (path == NULL || path[0] == '\0' || desc == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0, "NULL path or description");
    pb_texture_writer *w = calloc(1, sizeof *w);
    if (w == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
    w->file.fd = -1;
    w->path = strdup(path);
    if (w->path == NULL) {
        free(w);
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
    }
    pb_result r = check_desc(path, desc, w, err);
    if (r == PB_OK)
        r = pb_atomic_file_open(&w->file, w->path, w->ops->kind,
                                !(desc->flags & PB_TEXTURE_WRITE_NO_SYNC), err);
    if (r == PB_OK)
        r = w->ops->begin(w, desc->meta, desc->meta_count, err);
    if (r != PB_OK) {
        w->failed = true;
        pb_texture_writer_close(w);
        return r;
    }
    *out = w;
    return PB_OK;
}

/* PB_ERR_INVALID_INPUT unless value i of the row of texels from (x, y)
 * (nc channels each) of `level` is finite and fits the data type. */
static pb_result check_value(const pb_texture_writer *w, size_t level, float v, size_t i, size_t x,
                             size_t y, pb_error *err)
{
    if (isfinite(v) && !(w->data == PB_TEXTURE_HALF && fabsf(v) > 65504.0f))
        return PB_OK;
    const size_t nc = w->channel_count;
    pb_error_set(err, PB_ERR_INVALID_INPUT, w->path, 0,
                 "value %g of channel %s at texel (%zu, %zu) %s", (double)v,
                 w->channel_names[i % nc], x + i / nc, y,
                 isfinite(v) ? "does not fit a half float (|v| > 65504)" : "is not finite");
    pb_error_set_where(err, "%s %zu", w->layout == PB_TEXTURE_LAYOUT_MIPMAP ? "level" : "image",
                       level);
    return PB_ERR_INVALID_INPUT;
}

/* Checks every value before a level is written, so a bad level fails
 * before any of its tiles reach the file: every value its encoded tiles
 * hold (those not in `copied`, when given: their pixels are not read) is
 * finite and fits the data type. */
static pb_result check_values(const pb_texture_writer *w, size_t level, const float *p,
                              pb_texture_size s, const uint8_t *copied, pb_error *err)
{
    const size_t nc = w->channel_count, tw = w->tile_width, th = w->tile_height;
    const size_t tiles_x = (s.width + tw - 1) / tw;
    for (size_t y = 0; y < s.height; y++)
        for (size_t x0 = 0; x0 < s.width; x0 += tw) {
            if (copied && copied[y / th * tiles_x + x0 / tw])
                continue;
            const size_t x1 = x0 + tw < s.width ? x0 + tw : s.width;
            const float *row = p + (y * s.width + x0) * nc;
            for (size_t i = 0; i < (x1 - x0) * nc; i++)
                if (check_value(w, level, row[i], i, x0, y, err) != PB_OK)
                    return PB_ERR_INVALID_INPUT;
        }
    return PB_OK;
}

/* The last supplied level, which the coarser OpenEXR levels are filtered
 * from, as the file stores it (half values rounded): the filtered levels
 * are then a function of the stored texels alone, so a level read back
 * from a file and written again (an incremental bake's reused quads) gives
 * the same file as the values first written. */
static void keep_as_stored(pb_texture_writer *w, const float *pixels, size_t count)
{
    if (w->data != PB_TEXTURE_HALF) {
        memcpy(w->last_level, pixels, count * sizeof(float));
        return;
    }
    for (size_t i = 0; i < count; i++)
        w->last_level[i] = pb_half_to_float(pb_float_to_half(pixels[i]));
}

/* The next level, encoded, or with the tiles `copy` names copied. */
static pb_result write_next_level(pb_texture_writer *w, const float *pixels, size_t value_count,
                                  pb_texture_copy *copy, pb_error *err)
{
    if (w == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "NULL writer");
    if (w->failed || w->finished)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, w->path, 0, "the writer %s",
                            w->failed ? "failed earlier" : "is finished");
    if (w->next >= w->supplied_count) {
        w->failed = true;
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, w->path, 0, "all %zu %s already written",
                            w->supplied_count,
                            pb_plural(w->supplied_count, "level was", "levels were"));
    }
    size_t level = w->next;
    pb_texture_size s = w->sizes[level];
    size_t need = (size_t)s.width * s.height * w->channel_count;
    if (copy && copy->fetch && w->total_count > w->supplied_count &&
        level + 1 == w->supplied_count) {
        w->failed = true;
        pb_error_set(err, PB_ERR_INVALID_ARGUMENT, w->path, 0,
                     "the last level of an OpenEXR mipmap is written from its texels, which the "
                     "coarser levels are filtered from");
        pb_error_set_where(err, "level %zu", level);
        return PB_ERR_INVALID_ARGUMENT;
    }
    if (!(copy && copy->fetch) && (pixels == NULL || value_count != need)) {
        w->failed = true;
        pb_error_set(err, PB_ERR_INVALID_ARGUMENT, w->path, 0,
                     "%zu %s given for a %ux%u level of %u %s (%zu %s)", value_count,
                     pb_plural(value_count, "value", "values"), s.width, s.height, w->channel_count,
                     pb_plural(w->channel_count, "channel", "channels"), need,
                     pb_plural(need, "value", "values"));
        pb_error_set_where(err, "level %zu", level);
        return PB_ERR_INVALID_ARGUMENT;
    }
    pb_result r = copy && copy->old ? pb_texture_copy_check(w, level, copy, err) : PB_OK;
    if (r == PB_OK && !(copy && copy->fetch))
        r = check_values(w, level, pixels, s, copy ? copy->tiles : NULL, err);
    if (r == PB_OK)
        r = w->ops->write_level(w, level, pixels, copy, err);
    if (r == PB_OK && w->total_count > w->supplied_count && level + 1 == w->supplied_count) {
        w->last_level = pb_calloc_array(need, sizeof(float));
        if (w->last_level == NULL)
            r = pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
        else
            keep_as_stored(w, pixels, need);
    }
    if (r != PB_OK) {
        w->failed = true;
        return r;
    }
    w->next++;
    return PB_OK;
}

pb_result pb_texture_writer_write_level(pb_texture_writer *w, const float *pixels,
                                        size_t value_count, pb_error *err)
{
    return write_next_level(w, pixels, value_count, NULL, err);
}

pb_result pb_texture_writer_write_level_copying(pb_texture_writer *w, const float *pixels,
                                                size_t value_count, pb_texture *old,
                                                size_t old_level, const uint8_t *copy_tiles,
                                                pb_error *err)
{
    if (old == NULL)
        return write_next_level(w, pixels, value_count, NULL, err);
    pb_texture_copy copy = {old, old_level, copy_tiles, NULL, NULL};
    return write_next_level(w, pixels, value_count, &copy, err);
}

pb_result pb_texture_writer_write_level_encoded(pb_texture_writer *w,
                                                pb_texture_stored_tile_fn fetch, void *ctx,
                                                pb_error *err)
{
    if (fetch == NULL) {
        if (w)
            w->failed = true;
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, w ? w->path : NULL, 0,
                            "NULL tile source");
    }
    pb_texture_copy copy = {NULL, w ? w->next : 0, NULL, fetch, ctx};
    return write_next_level(w, NULL, 0, &copy, err);
}

pb_result pb_texture_writer_finish(pb_texture_writer *w, pb_error *err)
{
    if (w == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "NULL writer");
    if (w->failed || w->finished)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, w->path, 0, "the writer %s",
                            w->failed ? "failed earlier" : "is finished");
    if (w->next != w->supplied_count) {
        w->failed = true;
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, w->path, 0,
                            "finished after %zu of %zu %s", w->next, w->supplied_count,
                            pb_plural(w->supplied_count, "level", "levels"));
    }
    pb_result r = PB_OK;
    /* OpenEXR mipmaps go down to 1x1: filter the missing levels. */
    float *prev = w->last_level;
    w->last_level = NULL;
    for (size_t j = w->supplied_count; j < w->total_count && r == PB_OK; j++) {
        pb_texture_size s = w->sizes[j - 1], d = w->sizes[j];
        float *next = pb_calloc_array((size_t)d.width * d.height, w->channel_count * sizeof(float));
        if (next == NULL) {
            r = pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
            break;
        }
        pb_texture_box_filter(prev, s, next, d, w->channel_count);
        free(prev);
        prev = next;
        r = w->ops->write_level(w, j, next, NULL, err);
    }
    free(prev);
    if (r == PB_OK)
        r = w->ops->finish(w, err);
    if (r == PB_OK)
        r = pb_atomic_file_commit(&w->file, err);
    /* in place even when only the directory sync failed */
    w->finished = w->file.renamed;
    w->failed = !w->finished;
    return r;
}

void pb_texture_writer_close(pb_texture_writer *w)
{
    if (w == NULL)
        return;
    if (w->backend)
        w->ops->abandon(w);
    pb_atomic_file_discard(&w->file);
    free(w->path);
    free(w->sizes);
    free(w->last_level);
    free(w);
}

pb_result pb_texture_write(const char *path, const pb_texture_desc *desc,
                           const float *const *levels, pb_error *err)
{
    if (desc == NULL || levels == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0, "NULL description or levels");
    pb_texture_writer *w = NULL;
    pb_result r = pb_texture_writer_open(path, desc, &w, err);
    if (r != PB_OK || w == NULL)
        return r;
    for (size_t j = 0; r == PB_OK && j < desc->level_count; j++) {
        pb_texture_size s = w->sizes[j];
        r = pb_texture_writer_write_level(w, levels[j],
                                          (size_t)s.width * s.height * w->channel_count, err);
    }
    if (r == PB_OK)
        r = pb_texture_writer_finish(w, err);
    pb_texture_writer_close(w);
    return r;
}

/* ---- tiles encoded apart ---- */

/* A writer that opens no file: its checked settings and the back end's
 * encoder state (texture_backend.h). */
struct pb_texture_tile_encoder {
    pb_texture_writer w;
    pb_texture_raw_tile out;
};

pb_result pb_texture_tile_encoder_open(const char *path, const pb_texture_desc *desc,
                                       pb_texture_tile_encoder **out, pb_error *err)
{
    if (out == NULL || path == NULL || desc == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0,
                            "NULL output, path or description");
    *out = NULL;
    pb_texture_tile_encoder *e = calloc(1, sizeof *e);
    if (e == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
    e->w.file.fd = -1;
    e->w.path = strdup(path);
    pb_result r = e->w.path ? check_desc(path, desc, &e->w, err)
                            : pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
    if (r == PB_OK)
        r = e->w.ops->encode_open(&e->w, err);
    if (r != PB_OK) {
        pb_texture_tile_encoder_close(e);
        return r;
    }
    *out = e;
    return PB_OK;
}

pb_result pb_texture_tile_encode(pb_texture_tile_encoder *e, size_t level, uint32_t tile_x,
                                 uint32_t tile_y, const float *pixels, size_t row_values,
                                 const unsigned char **bytes, size_t *size, uint32_t *crc,
                                 pb_error *err)
{
    if (e == NULL || pixels == NULL || bytes == NULL || size == NULL || crc == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, e ? e->w.path : NULL, 0,
                            "NULL encoder, pixels or output");
    const pb_texture_writer *w = &e->w;
    if (level >= w->supplied_count || (size_t)tile_x * w->tile_width >= w->sizes[level].width ||
        (size_t)tile_y * w->tile_height >= w->sizes[level].height) {
        pb_error_set(err, PB_ERR_INVALID_ARGUMENT, w->path, 0, "no such tile: %zu %s supplied",
                     w->supplied_count,
                     w->layout == PB_TEXTURE_LAYOUT_MIPMAP ? "levels" : "images");
        pb_error_set_where(err, "tile (%u, %u), level %zu", tile_x, tile_y, level);
        return PB_ERR_INVALID_ARGUMENT;
    }
    const size_t x0 = (size_t)tile_x * w->tile_width, y0 = (size_t)tile_y * w->tile_height;
    const pb_texture_size part = pb_texture_tile_extent(w->sizes[level], w->tile_width,
                                                        w->tile_height, (uint32_t)x0, (uint32_t)y0);
    if (row_values < (size_t)part.width * w->channel_count)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, w->path, 0,
                            "rows of %zu values for a tile %u texels wide", row_values, part.width);
    for (size_t y = 0; y < part.height; y++)
        for (size_t i = 0; i < (size_t)part.width * w->channel_count; i++)
            if (check_value(w, level, pixels[y * row_values + i], i, x0, y0 + y, err) != PB_OK)
                return PB_ERR_INVALID_INPUT;
    pb_result r =
        w->ops->encode_tile(&e->w, level, tile_x, tile_y, pixels, row_values, &e->out, crc, err);
    *bytes = e->out.bytes;
    *size = e->out.size;
    return r;
}

void pb_texture_tile_encoder_close(pb_texture_tile_encoder *e)
{
    if (e == NULL)
        return;
    if (e->w.ops)
        e->w.ops->encode_close(&e->w);
    free(e->w.path);
    free(e->w.sizes);
    free(e->out.bytes);
    free(e);
}

/* ---- reading ---- */

/* libtiff and OpenEXRCore often turn a failed allocation into a missing tag
 * or a "corrupt" directory without saying why; malloc's ENOMEM is the one
 * trace left.  A failure with errno ENOMEM (cleared before the call) is
 * said as out of memory, never as damage: a user would delete a good bake. */
static pb_result unless_out_of_memory(pb_result r, const char *path, pb_error *err)
{
    if (r == PB_OK || r == PB_ERR_NO_MEMORY || errno != ENOMEM)
        return r;
    return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0,
                        "out of memory while reading the file (the file itself may be intact)");
}

pb_result pb_texture_open(const char *path, const pb_texture_open_options *options,
                          pb_texture **out, pb_error *err)
{
    return pb_texture_open_at(AT_FDCWD, NULL, path, path, options, out, err);
}

pb_result pb_texture_open_at(int dir_fd, const char *dir_path, const char *rel_path,
                             const char *shown, const pb_texture_open_options *options,
                             pb_texture **out, pb_error *err)
{
    if (out == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, shown, 0, "NULL output");
    *out = NULL;
    if (rel_path == NULL || shown == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "NULL path");
    if (PB_CHECK_OPTIONS(options, pb_texture_open_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    pb_texture_limits limits = {1u << 17, 1u << 17, (size_t)256 << 20};
    if (options) {
        if (options->max_width)
            limits.max_width = options->max_width;
        if (options->max_height)
            limits.max_height = options->max_height;
        if (options->max_metadata_bytes)
            limits.max_metadata_bytes = options->max_metadata_bytes;
    }
    int fd = -1;
    pb_result r = pb_open_beneath(dir_fd, dir_path, rel_path, shown, &fd, err);
    if (r != PB_OK)
        return r;
    unsigned char magic[4] = {0};
    ssize_t got = pread(fd, magic, 4, 0);
    if (got < 0) {
        int e = errno;
        close(fd);
        return pb_error_set(err, PB_ERR_IO, shown, 0, "cannot read: %s", strerror(e));
    }
    const pb_texture_backend *ops = NULL;
    for (size_t i = 0; got == 4 && ops == NULL && i < sizeof backends / sizeof backends[0]; i++)
        if (backends[i]->is_magic(magic))
            ops = backends[i];
    if (ops == NULL) {
        close(fd);
        return pb_error_set(err, PB_ERR_PARSE, shown, 0,
                            got < 4 ? "truncated: too short for a TIFF or OpenEXR file"
                                    : "not a TIFF or OpenEXR file (bad magic number)");
    }
    pb_texture *t = calloc(1, sizeof *t);
    if (t == NULL) {
        close(fd);
        return pb_error_set(err, PB_ERR_NO_MEMORY, shown, 0, "out of memory");
    }
    t->first_fd = fd;
    t->dir_fd = dir_fd;
    t->dir_path = dir_path;
    t->path = strdup(shown);
    t->rel_path = strdup(rel_path);
    if (t->path == NULL || t->rel_path == NULL) {
        pb_texture_close(t);
        return pb_error_set(err, PB_ERR_NO_MEMORY, shown, 0, "out of memory");
    }
    t->ops = ops;
    t->info.format = ops->format;
    errno = 0;
    r = unless_out_of_memory(ops->open(t, &limits, err), shown, err);
    if (r != PB_OK) {
        pb_texture_close(t);
        return r;
    }
    for (uint32_t c = 0; c < t->info.channel_count; c++)
        t->channel_ptrs[c] = t->channel_names[c];
    t->info.channel_names = t->channel_ptrs;
    t->info.levels = t->levels;
    t->info.meta = t->meta;
    t->info.meta_count = t->meta_count;
    *out = t;
    return PB_OK;
}

void pb_texture_close(pb_texture *t)
{
    if (t == NULL)
        return;
    if (t->budget)
        pb_texture_leave_budget(t);
    if (t->ops)
        t->ops->close(t);
    for (size_t i = 0; i < t->meta_count; i++) {
        free((char *)t->meta[i].key);
        free((char *)t->meta[i].string_value);
    }
    free(t->meta);
    if (t->tile_crc)
        for (size_t l = 0; l < t->info.level_count; l++)
            free(t->tile_crc[l]);
    free(t->tile_crc);
    free(t->tile_crc_text0);
    free(t->levels);
    if (t->first_fd >= 0)
        close(t->first_fd);
    free(t->rel_path);
    free(t->path);
    free(t);
}

const pb_texture_info *pb_texture_get_info(const pb_texture *t)
{
    return t ? &t->info : NULL;
}

const pb_texture_meta *pb_texture_find_meta(const pb_texture *t, const char *key)
{
    if (t == NULL || key == NULL)
        return NULL;
    for (size_t i = 0; i < t->meta_count; i++)
        if (strcmp(t->meta[i].key, key) == 0)
            return t->meta + i;
    return NULL;
}

static pb_result check_tile_request(const pb_texture *t, size_t level, uint32_t tile_x,
                                    uint32_t tile_y, const void *out, pb_error *err)
{
    if (t == NULL || out == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, t ? t->path : NULL, 0,
                            "NULL texture or buffer");
    if (level >= t->info.level_count || tile_x >= t->levels[level].tiles_x ||
        tile_y >= t->levels[level].tiles_y) {
        pb_error_set(err, PB_ERR_INVALID_ARGUMENT, t->path, 0, "no such tile: the file has %zu %s",
                     t->info.level_count,
                     t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP ? "levels" : "images");
        pb_error_set_where(err, "tile (%u, %u), level %zu", tile_x, tile_y, level);
        return PB_ERR_INVALID_ARGUMENT;
    }
    return PB_OK;
}

static pb_result read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y, void *out,
                           bool native, pb_error *err)
{
    errno = 0;
    pb_result r = t->budget
                      ? pb_texture_budget_read_tile(t, level, tile_x, tile_y, out, native, err)
                      : pb_texture_backend_read(t, level, tile_x, tile_y, out, native, err);
    return r == PB_OK ? r : unless_out_of_memory(r, t->path, err);
}

pb_result pb_texture_read_tile(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                               float *out, size_t out_count, pb_error *err)
{
    pb_result r = check_tile_request(t, level, tile_x, tile_y, out, err);
    if (r != PB_OK)
        return r;
    size_t need = (size_t)t->info.tile_width * t->info.tile_height * t->info.channel_count;
    if (out_count < need)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, t->path, 0,
                            "tile buffer of %zu %s: %zu needed", out_count,
                            pb_plural(out_count, "float", "floats"), need);
    return read_tile(t, level, tile_x, tile_y, out, false, err);
}

pb_result pb_texture_read_tile_native(pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                                      void *out, size_t out_bytes, pb_error *err)
{
    pb_result r = check_tile_request(t, level, tile_x, tile_y, out, err);
    if (r != PB_OK)
        return r;
    size_t need = (size_t)t->info.tile_width * t->info.tile_height * t->info.channel_count *
                  pb_texture_data_bytes(t->info.data);
    if (out_bytes < need)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, t->path, 0,
                            "tile buffer of %zu %s: %zu needed", out_bytes,
                            pb_plural(out_bytes, "byte", "bytes"), need);
    return read_tile(t, level, tile_x, tile_y, out, true, err);
}

pb_result pb_texture_read_level(pb_texture *t, size_t level, float *out, size_t out_count,
                                pb_error *err)
{
    if (t == NULL || out == NULL || level >= t->info.level_count)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, t ? t->path : NULL, 0,
                            "NULL texture or buffer, or no level %zu", level);
    const pb_texture_level_info *li = t->levels + level;
    size_t nc = t->info.channel_count, tw = t->info.tile_width, th = t->info.tile_height;
    size_t need = (size_t)li->width * li->height * nc;
    if (out_count < need)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, t->path, 0,
                            "level buffer of %zu %s: %zu needed", out_count,
                            pb_plural(out_count, "float", "floats"), need);
    float *tile = pb_calloc_array(tw * th, nc * sizeof(float));
    if (tile == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    pb_result r = PB_OK;
    for (uint32_t ty = 0; ty < li->tiles_y && r == PB_OK; ty++)
        for (uint32_t tx = 0; tx < li->tiles_x && r == PB_OK; tx++) {
            r = pb_texture_read_tile(t, level, tx, ty, tile, tw * th * nc, err);
            size_t x0 = tx * tw, y0 = ty * th;
            size_t cw = li->width - x0 < tw ? li->width - x0 : tw;
            size_t ch = li->height - y0 < th ? li->height - y0 : th;
            for (size_t y = 0; r == PB_OK && y < ch; y++)
                memcpy(out + ((y0 + y) * li->width + x0) * nc, tile + y * tw * nc,
                       cw * nc * sizeof(float));
        }
    free(tile);
    return r;
}
