/* Texture files, the format-neutral half: validating a description,
 * the atomic temporary-file protocol, level bookkeeping, the box filter
 * for the OpenEXR levels the caller does not supply, the JSON description
 * TIFF files carry, and the reader's dispatch and bounds checks.
 *
 * Atomicity: the temporary file is created with O_EXCL beside the target
 * (a rename across directories could cross file systems), written by the
 * back end through our own descriptor (OpenEXRCore is given write
 * callbacks, so it never creates its own "tmp.*" file), fsynced, renamed
 * over the target and the directory fsynced.  Every failure path goes
 * through pb_texture_writer_close, which unlinks the temporary file. */
#define _POSIX_C_SOURCE 200809L
#include "texture/texture_internal.h"

#include "core/struct_size.h"
#include "core/checked.h"
#include "core/names.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

enum { PB_TEXTURE_MAX_EDGE = 1u << 24 };

size_t pb_texture_full_level_count(uint32_t width, uint32_t height)
{
    if (width == 0 || height == 0)
        return 0;
    uint32_t m = width > height ? width : height;
    size_t n = 1;
    while (m > 1) {
        m >>= 1;
        n++;
    }
    return n;
}

pb_texture_size pb_texture_level_size(uint32_t width, uint32_t height, size_t level)
{
    pb_texture_size s = {width, height};
    for (size_t j = 0; j < level && (s.width > 1 || s.height > 1); j++) {
        s.width = s.width > 1 ? s.width >> 1 : 1;
        s.height = s.height > 1 ? s.height >> 1 : 1;
    }
    return s;
}

const char *pb_texture_data_name(pb_texture_data data)
{
    switch (data) {
    case PB_TEXTURE_HALF:
        return "half";
    case PB_TEXTURE_FLOAT:
        return "float";
    case PB_TEXTURE_UINT8:
        return "uint8";
    case PB_TEXTURE_UINT16:
        return "uint16";
    }
    return "unknown";
}

const char *pb_texture_layout_name(pb_texture_layout layout)
{
    return layout == PB_TEXTURE_LAYOUT_MIPMAP ? "mipmap" : "subimages";
}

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

bool pb_texture_meta_key_reserved(const char *key)
{
    return strcmp(key, "version") == 0 || strcmp(key, PB_TEXTURE_CRC_KEY) == 0 ||
           strcmp(key, "layout") == 0 || strcmp(key, "channels") == 0 ||
           strcmp(key, "supplied_levels") == 0 || strcmp(key, "format") == 0 ||
           strcmp(key, "data") == 0;
}

static bool valid_key(const char *key)
{
    size_t n = strlen(key);
    if (n == 0 || n > PB_TEXTURE_MAX_META_KEY)
        return false;
    if (!((key[0] >= 'A' && key[0] <= 'Z') || (key[0] >= 'a' && key[0] <= 'z')))
        return false;
    for (size_t i = 0; i < n; i++) {
        char c = key[i];
        if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
              c == '_' || c == '.'))
            return false;
    }
    return true;
}

static bool valid_channel_name(const char *name)
{
    size_t n = strlen(name);
    if (n == 0 || n > PB_TEXTURE_MAX_CHANNEL_NAME)
        return false;
    for (size_t i = 0; i < n; i++) {
        char c = name[i];
        if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
              c == '_' || c == '.' || c == '-'))
            return false;
    }
    return true;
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

/* Checks the description and fills the writer's settings. */
static pb_result check_desc(const char *path, const pb_texture_desc *d, pb_texture_writer *w,
                            pb_error *err)
{
#define BAD(...) pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0, __VA_ARGS__)
    if (d->format != PB_TEXTURE_TIFF && d->format != PB_TEXTURE_EXR)
        return BAD("unknown texture format %d", (int)d->format);
    if (d->layout != PB_TEXTURE_LAYOUT_MIPMAP && d->layout != PB_TEXTURE_LAYOUT_SUBIMAGES)
        return BAD("unknown texture layout %d", (int)d->layout);
    if (d->data != PB_TEXTURE_HALF && d->data != PB_TEXTURE_FLOAT && d->data != PB_TEXTURE_UINT8 &&
        d->data != PB_TEXTURE_UINT16)
        return BAD("unknown texture data type %d", (int)d->data);
    if (d->format == PB_TEXTURE_EXR &&
        (d->data == PB_TEXTURE_UINT8 || d->data == PB_TEXTURE_UINT16))
        return pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0,
                            "OpenEXR has no %s channels (only half, float and 32-bit uint): use "
                            "half, float, or the TIFF format",
                            pb_texture_data_name(d->data));
    pb_texture_compression c = d->compression;
    if (c == PB_TEXTURE_COMPRESSION_DEFAULT)
        c = PB_TEXTURE_COMPRESSION_ZIP;
    if (c != PB_TEXTURE_COMPRESSION_NONE && c != PB_TEXTURE_COMPRESSION_ZIP &&
        c != PB_TEXTURE_COMPRESSION_ZIPS && c != PB_TEXTURE_COMPRESSION_RLE &&
        c != PB_TEXTURE_COMPRESSION_PIZ)
        return BAD("unknown compression %d", (int)c);
    if (d->format == PB_TEXTURE_TIFF && c != PB_TEXTURE_COMPRESSION_NONE &&
        c != PB_TEXTURE_COMPRESSION_ZIP)
        return pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0,
                            "TIFF textures take compression none or zip (deflate with a "
                            "predictor); zips, rle and piz exist only for OpenEXR");
    if (d->channel_count < 1 || d->channel_count > PB_TEXTURE_MAX_CHANNELS)
        return BAD("channel count %u: 1 to %d are supported", d->channel_count,
                   PB_TEXTURE_MAX_CHANNELS);
    for (uint32_t i = 0; i < d->channel_count; i++) {
        if (d->channel_names) {
            const char *n = d->channel_names[i];
            if (n == NULL || !valid_channel_name(n))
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
    uint32_t tw = d->tile_width ? d->tile_width : PB_TEXTURE_DEFAULT_TILE;
    uint32_t th = d->tile_height ? d->tile_height : PB_TEXTURE_DEFAULT_TILE;
    if (tw % 16 || th % 16 || tw > 4096 || th > 4096)
        return BAD("tile size %ux%u: each side must be a multiple of 16 up to 4096 (libtiff "
                   "refuses others)",
                   tw, th);
    size_t total = d->level_count;
    if (d->layout == PB_TEXTURE_LAYOUT_MIPMAP) {
        if (d->width < 1 || d->height < 1 || d->width > PB_TEXTURE_MAX_EDGE ||
            d->height > PB_TEXTURE_MAX_EDGE)
            return BAD("level 0 of %ux%u: each side must be 1 to %u", d->width, d->height,
                       (unsigned)PB_TEXTURE_MAX_EDGE);
        size_t full = pb_texture_full_level_count(d->width, d->height);
        if (d->level_count < 1 || d->level_count > full)
            return BAD("%zu levels for %ux%u: 1 to %zu (down to 1x1) are possible", d->level_count,
                       d->width, d->height, full);
        if (d->format == PB_TEXTURE_EXR)
            total = full;
    } else {
        if (d->level_count < 1 || d->level_count > PB_TEXTURE_MAX_IMAGES)
            return BAD("%zu images: 1 to %d are supported", d->level_count, PB_TEXTURE_MAX_IMAGES);
        if (d->image_sizes == NULL)
            return BAD("subimage layout without image sizes");
        for (size_t j = 0; j < d->level_count; j++)
            if (d->image_sizes[j].width < 1 || d->image_sizes[j].height < 1 ||
                d->image_sizes[j].width > PB_TEXTURE_MAX_EDGE ||
                d->image_sizes[j].height > PB_TEXTURE_MAX_EDGE)
                return BAD("image %zu of %ux%u: each side must be 1 to %u", j,
                           d->image_sizes[j].width, d->image_sizes[j].height,
                           (unsigned)PB_TEXTURE_MAX_EDGE);
    }
    if (d->meta_count > 0 && d->meta == NULL)
        return BAD("meta_count %zu with no metadata", d->meta_count);
    for (size_t i = 0; i < d->meta_count; i++) {
        const pb_texture_meta *m = d->meta + i;
        if (m->key == NULL || !valid_key(m->key))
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
    if (d->zip_level < 0 || d->zip_level > 9)
        return BAD("zip level %d: 1 to 9, or 0 for the default (%d)", d->zip_level,
                   PB_TEXTURE_DEFAULT_ZIP_LEVEL);
    if (d->flags & ~(uint32_t)PB_TEXTURE_WRITE_NO_SYNC)
        return BAD("unknown writer flags 0x%x", (unsigned)d->flags);
#undef BAD
    w->zip_level = d->zip_level ? d->zip_level : PB_TEXTURE_DEFAULT_ZIP_LEVEL;
    w->sync = !(d->flags & PB_TEXTURE_WRITE_NO_SYNC);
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

/* "<dir>/.<base>.pbtmp-<pid>-<n>", created with O_EXCL. */
static pb_result create_temp(pb_texture_writer *w, pb_error *err)
{
    static atomic_uint counter;
    const char *slash = strrchr(w->path, '/');
    size_t dir_len = slash ? (size_t)(slash - w->path) + 1 : 0;
    const char *base = w->path + dir_len;
    if (base[0] == '\0')
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, w->path, 0, "the path names a directory");
    size_t size;
    if (!pb_add_size(strlen(w->path), 64, &size))
        return pb_error_set(err, PB_ERR_LIMIT, w->path, 0, "path too long");
    w->temp = malloc(size);
    if (w->temp == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
    for (int attempt = 0; attempt < 100; attempt++) {
        unsigned n = atomic_fetch_add(&counter, 1u);
        snprintf(w->temp, size, "%.*s.%s.pbtmp-%ld-%u", (int)dir_len, w->path, base, (long)getpid(),
                 n);
        w->fd = open(w->temp, O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        if (w->fd >= 0)
            return PB_OK;
        if (errno != EEXIST)
            break;
    }
    int e = errno;
    free(w->temp);
    w->temp = NULL;
    return pb_error_set(err, PB_ERR_IO, w->path, 0,
                        "cannot create a temporary file beside the target: %s", strerror(e));
}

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
    w->fd = -1;
    w->path = strdup(path);
    if (w->path == NULL) {
        free(w);
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
    }
    pb_result r = check_desc(path, desc, w, err);
    if (r == PB_OK)
        r = create_temp(w, err);
    if (r == PB_OK)
        r = w->format == PB_TEXTURE_TIFF
                ? pb_texture_tiff_begin(w, desc->meta, desc->meta_count, err)
                : pb_texture_exr_begin(w, desc->meta, desc->meta_count, err);
    if (r != PB_OK) {
        w->failed = true;
        pb_texture_writer_close(w);
        return r;
    }
    *out = w;
    return PB_OK;
}

/* Checks every value before a level is written, so a bad level fails
 * before any of its tiles reach the file. */
static pb_result check_values(const pb_texture_writer *w, size_t level, const float *p,
                              pb_texture_size s, pb_error *err)
{
    size_t nc = w->channel_count, n = (size_t)s.width * s.height * nc;
    for (size_t i = 0; i < n; i++) {
        float v = p[i];
        if (isfinite(v) && !(w->data == PB_TEXTURE_HALF && fabsf(v) > 65504.0f))
            continue;
        size_t texel = i / nc;
        pb_error_set(err, PB_ERR_INVALID_INPUT, w->path, 0,
                     "value %g of channel %s at texel (%zu, %zu) %s", (double)v,
                     w->channel_names[i % nc], texel % s.width, texel / s.width,
                     isfinite(v) ? "does not fit a half float (|v| > 65504)" : "is not finite");
        pb_error_set_where(err, "%s %zu", w->layout == PB_TEXTURE_LAYOUT_MIPMAP ? "level" : "image",
                           level);
        return PB_ERR_INVALID_INPUT;
    }
    return PB_OK;
}

static pb_result write_backend(pb_texture_writer *w, size_t level, const float *pixels,
                               pb_error *err)
{
    return w->format == PB_TEXTURE_TIFF ? pb_texture_tiff_write(w, level, pixels, err)
                                        : pb_texture_exr_write(w, level, pixels, err);
}

pb_result pb_texture_writer_write_level(pb_texture_writer *w, const float *pixels,
                                        size_t value_count, pb_error *err)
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
    if (pixels == NULL || value_count != need) {
        w->failed = true;
        pb_error_set(err, PB_ERR_INVALID_ARGUMENT, w->path, 0,
                     "%zu %s given for a %ux%u level of %u %s (%zu %s)", value_count,
                     pb_plural(value_count, "value", "values"), s.width, s.height, w->channel_count,
                     pb_plural(w->channel_count, "channel", "channels"), need,
                     pb_plural(need, "value", "values"));
        pb_error_set_where(err, "level %zu", level);
        return PB_ERR_INVALID_ARGUMENT;
    }
    pb_result r = check_values(w, level, pixels, s, err);
    if (r == PB_OK)
        r = write_backend(w, level, pixels, err);
    if (r == PB_OK && w->total_count > w->supplied_count && level + 1 == w->supplied_count) {
        w->last_level = pb_calloc_array(need, sizeof(float));
        if (w->last_level == NULL)
            r = pb_error_set(err, PB_ERR_NO_MEMORY, w->path, 0, "out of memory");
        else
            memcpy(w->last_level, pixels, need * sizeof(float));
    }
    if (r != PB_OK) {
        w->failed = true;
        return r;
    }
    w->next++;
    return PB_OK;
}

/* Area box filter from s to d (d no larger than s on each axis): texel x of
 * d averages source columns [x*sw/dw, (x+1)*sw/dw). */
static void box_filter(const float *src, pb_texture_size s, float *dst, pb_texture_size d,
                       uint32_t nc)
{
    for (uint32_t y = 0; y < d.height; y++) {
        uint32_t y0 = (uint32_t)((uint64_t)y * s.height / d.height);
        uint32_t y1 = (uint32_t)((uint64_t)(y + 1) * s.height / d.height);
        if (y1 <= y0)
            y1 = y0 + 1;
        for (uint32_t x = 0; x < d.width; x++) {
            uint32_t x0 = (uint32_t)((uint64_t)x * s.width / d.width);
            uint32_t x1 = (uint32_t)((uint64_t)(x + 1) * s.width / d.width);
            if (x1 <= x0)
                x1 = x0 + 1;
            double scale = 1.0 / ((double)(x1 - x0) * (y1 - y0));
            for (uint32_t c = 0; c < nc; c++) {
                double sum = 0.0;
                for (uint32_t yy = y0; yy < y1; yy++)
                    for (uint32_t xx = x0; xx < x1; xx++)
                        sum += src[((size_t)yy * s.width + xx) * nc + c];
                dst[((size_t)y * d.width + x) * nc + c] = (float)(sum * scale);
            }
        }
    }
}

static pb_result fsync_directory(const char *path)
{
    const char *slash = strrchr(path, '/');
    char *dir = slash ? strndup(path, (size_t)(slash - path) + 1) : strdup(".");
    if (dir == NULL)
        return PB_ERR_NO_MEMORY;
    int fd = open(dir, O_RDONLY | O_CLOEXEC);
    free(dir);
    if (fd < 0)
        return PB_ERR_IO;
    int rc = fsync(fd);
    close(fd);
    return rc == 0 ? PB_OK : PB_ERR_IO;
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
        box_filter(prev, s, next, d, w->channel_count);
        free(prev);
        prev = next;
        r = write_backend(w, j, next, err);
    }
    free(prev);
    if (r == PB_OK) {
        r = w->format == PB_TEXTURE_TIFF ? pb_texture_tiff_end(w, true, err)
                                         : pb_texture_exr_end(w, true, err);
    }
    if (r == PB_OK && rename(w->temp, w->path) != 0)
        r = pb_error_set(err, PB_ERR_IO, w->path, 0,
                         "cannot rename the temporary file into place: %s", strerror(errno));
    if (r != PB_OK) {
        w->failed = true;
        return r;
    }
    free(w->temp);
    w->temp = NULL;
    w->finished = true;
    if (w->sync && fsync_directory(w->path) != PB_OK)
        return pb_error_set(err, PB_ERR_IO, w->path, 0,
                            "written, but the directory could not be synced: %s", strerror(errno));
    return PB_OK;
}

void pb_texture_writer_close(pb_texture_writer *w)
{
    if (w == NULL)
        return;
    if (w->backend) {
        if (w->format == PB_TEXTURE_TIFF)
            pb_texture_tiff_end(w, false, NULL);
        else
            pb_texture_exr_end(w, false, NULL);
    }
    if (w->fd >= 0)
        close(w->fd);
    if (w->temp)
        unlink(w->temp);
    free(w->temp);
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

/* ---- per-tile checksums ---- */

bool pb_texture_crc_append(char **text, size_t *length, size_t *capacity, uint32_t crc)
{
    if (*length + 9 > *capacity) {
        size_t cap = *capacity ? *capacity * 2 : 256;
        char *grown = realloc(*text, cap);
        if (grown == NULL)
            return false;
        *text = grown;
        *capacity = cap;
    }
    snprintf(*text + *length, 9, "%08x", (unsigned)crc);
    *length += 8;
    return true;
}

static int hex_digit(char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    return -1;
}

pb_result pb_texture_crc_decode(pb_texture *t, size_t level, const char *text, size_t count,
                                pb_error *err)
{
    size_t n = strlen(text);
    if (n != count * 8) {
        pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                     "tile checksums: %zu hex %s for %zu %s (8 per tile expected)", n,
                     pb_plural(n, "digit", "digits"), count, pb_plural(count, "tile", "tiles"));
        pb_error_set_where(err, "level %zu", level);
        return PB_ERR_CORRUPT;
    }
    uint32_t *crc = pb_calloc_array(count ? count : 1, sizeof *crc);
    if (crc == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    for (size_t i = 0; i < count; i++) {
        uint32_t v = 0;
        for (size_t k = 0; k < 8; k++) {
            int d = hex_digit(text[i * 8 + k]);
            if (d < 0) {
                free(crc);
                pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                             "tile checksums: '%c' is not a lower-case hex digit", text[i * 8 + k]);
                pb_error_set_where(err, "level %zu", level);
                return PB_ERR_CORRUPT;
            }
            v = (v << 4) | (uint32_t)d;
        }
        crc[i] = v;
    }
    free(t->tile_crc[level]);
    t->tile_crc[level] = crc;
    return PB_OK;
}

pb_result pb_texture_crc_check(const pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                               uint32_t crc, pb_error *err)
{
    if (t->tile_crc == NULL || t->tile_crc[level] == NULL)
        return PB_OK;
    uint32_t want = t->tile_crc[level][(size_t)tile_y * t->levels[level].tiles_x + tile_x];
    if (crc == want)
        return PB_OK;
    pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                 "damaged tile: its CRC-32 is %08x, the file's checksum says %08x", (unsigned)crc,
                 (unsigned)want);
    pb_error_set_where(err, "tile (%u, %u), %s %zu", tile_x, tile_y,
                       t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP ? "level" : "image", level);
    return PB_ERR_CORRUPT;
}

/* ---- the JSON description of TIFF files ---- */

char *pb_texture_describe_json(const pb_texture_writer *w, const pb_texture_meta *meta,
                               size_t meta_count)
{
    cJSON *root = cJSON_CreateObject();
    if (root == NULL)
        return NULL;
    bool ok = cJSON_AddStringToObject(root, "format", PB_TEXTURE_FORMAT_NAME) &&
              cJSON_AddNumberToObject(root, "version", PB_TEXTURE_FORMAT_VERSION) &&
              cJSON_AddStringToObject(root, "layout", pb_texture_layout_name(w->layout)) &&
              cJSON_AddStringToObject(root, "data", pb_texture_data_name(w->data)) &&
              cJSON_AddNumberToObject(root, "supplied_levels", (double)w->supplied_count);
    cJSON *channels = ok ? cJSON_AddArrayToObject(root, "channels") : NULL;
    ok = channels != NULL;
    for (uint32_t c = 0; ok && c < w->channel_count; c++) {
        cJSON *s = cJSON_CreateString(w->channel_names[c]);
        ok = s && cJSON_AddItemToArray(channels, s);
    }
    cJSON *m = ok ? cJSON_AddObjectToObject(root, "metadata") : NULL;
    ok = m != NULL;
    for (size_t i = 0; ok && i < meta_count; i++)
        ok = meta[i].type == PB_TEXTURE_META_STRING
                 ? cJSON_AddStringToObject(m, meta[i].key, meta[i].string_value) != NULL
                 : cJSON_AddNumberToObject(m, meta[i].key, meta[i].int_value) != NULL;
    char *text = ok ? cJSON_PrintUnformatted(root) : NULL;
    cJSON_Delete(root);
    return text;
}

pb_result pb_texture_add_meta(pb_texture *t, const char *key, pb_texture_meta_type type,
                              const char *string_value, int32_t int_value, pb_error *err)
{
    pb_texture_meta *grown = pb_realloc_array(t->meta, t->meta_count + 1, sizeof *grown);
    if (grown == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    t->meta = grown;
    pb_texture_meta *m = t->meta + t->meta_count;
    memset(m, 0, sizeof *m);
    m->type = type;
    m->int_value = int_value;
    m->key = strdup(key);
    if (type == PB_TEXTURE_META_STRING)
        m->string_value = strdup(string_value);
    t->meta_count++;
    if (m->key == NULL || (type == PB_TEXTURE_META_STRING && m->string_value == NULL))
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    return PB_OK;
}

bool pb_texture_set_channels(pb_texture *t, const char *list)
{
    uint32_t n = 0;
    const char *p = list;
    while (*p) {
        const char *end = strchr(p, ',');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        if (n >= PB_TEXTURE_MAX_CHANNELS || len == 0 || len > PB_TEXTURE_MAX_CHANNEL_NAME)
            return false;
        memcpy(t->channel_names[n], p, len);
        t->channel_names[n][len] = '\0';
        if (!valid_channel_name(t->channel_names[n]))
            return false;
        for (uint32_t k = 0; k < n; k++)
            if (strcmp(t->channel_names[k], t->channel_names[n]) == 0)
                return false;
        n++;
        p += len;
        if (*p == ',') {
            p++;
            if (*p == '\0')
                return false;
        }
    }
    if (n == 0)
        return false;
    t->info.channel_count = n;
    return true;
}

pb_result pb_texture_parse_json(pb_texture *t, const char *text, pb_error *err)
{
    cJSON *root = cJSON_Parse(text);
    pb_result r = PB_OK;
#define FAIL(code, ...)                                                                            \
    do {                                                                                           \
        r = pb_error_set(err, code, t->path, 0, __VA_ARGS__);                                      \
        goto done;                                                                                 \
    } while (0)
    if (root == NULL || !cJSON_IsObject(root))
        FAIL(PB_ERR_INVALID_INPUT, "not a paintbake texture: its ImageDescription is not our JSON");
    const cJSON *format = cJSON_GetObjectItemCaseSensitive(root, "format");
    if (!cJSON_IsString(format) || strcmp(format->valuestring, PB_TEXTURE_FORMAT_NAME) != 0)
        FAIL(PB_ERR_INVALID_INPUT, "not a paintbake texture: format is not \"%s\"",
             PB_TEXTURE_FORMAT_NAME);
    const cJSON *version = cJSON_GetObjectItemCaseSensitive(root, "version");
    if (!cJSON_IsNumber(version) || version->valuedouble != floor(version->valuedouble))
        FAIL(PB_ERR_PARSE, "texture description: version is not an integer");
    if (version->valuedouble != PB_TEXTURE_FORMAT_VERSION)
        FAIL(PB_ERR_VERSION, "texture format version %g: this build reads version %d",
             version->valuedouble, PB_TEXTURE_FORMAT_VERSION);
    t->info.version = PB_TEXTURE_FORMAT_VERSION;
    const cJSON *layout = cJSON_GetObjectItemCaseSensitive(root, "layout");
    if (cJSON_IsString(layout) && strcmp(layout->valuestring, "mipmap") == 0)
        t->info.layout = PB_TEXTURE_LAYOUT_MIPMAP;
    else if (cJSON_IsString(layout) && strcmp(layout->valuestring, "subimages") == 0)
        t->info.layout = PB_TEXTURE_LAYOUT_SUBIMAGES;
    else
        FAIL(PB_ERR_PARSE, "texture description: layout is not \"mipmap\" or \"subimages\"");
    const cJSON *data = cJSON_GetObjectItemCaseSensitive(root, "data");
    bool known = false;
    for (int d = PB_TEXTURE_HALF; d <= PB_TEXTURE_UINT16 && cJSON_IsString(data); d++)
        if (strcmp(data->valuestring, pb_texture_data_name((pb_texture_data)d)) == 0) {
            t->info.data = (pb_texture_data)d;
            known = true;
        }
    if (!known)
        FAIL(PB_ERR_PARSE, "texture description: unknown data type");
    const cJSON *supplied = cJSON_GetObjectItemCaseSensitive(root, "supplied_levels");
    if (!cJSON_IsNumber(supplied) || supplied->valuedouble < 1 || supplied->valuedouble > 64 ||
        supplied->valuedouble != floor(supplied->valuedouble))
        FAIL(PB_ERR_PARSE, "texture description: supplied_levels is not 1 to 64");
    t->info.supplied_level_count = (size_t)supplied->valuedouble;
    const cJSON *channels = cJSON_GetObjectItemCaseSensitive(root, "channels");
    int nc = cJSON_IsArray(channels) ? cJSON_GetArraySize(channels) : 0;
    if (nc < 1 || nc > PB_TEXTURE_MAX_CHANNELS)
        FAIL(PB_ERR_PARSE, "texture description: channels is not a list of 1 to %d names",
             PB_TEXTURE_MAX_CHANNELS);
    for (int c = 0; c < nc; c++) {
        const cJSON *s = cJSON_GetArrayItem(channels, c);
        if (!cJSON_IsString(s) || !valid_channel_name(s->valuestring))
            FAIL(PB_ERR_PARSE, "texture description: channel %d has no valid name", c);
        snprintf(t->channel_names[c], sizeof t->channel_names[c], "%s", s->valuestring);
        for (int k = 0; k < c; k++)
            if (strcmp(t->channel_names[k], t->channel_names[c]) == 0)
                FAIL(PB_ERR_PARSE, "texture description: channel %s appears twice", s->valuestring);
    }
    t->info.channel_count = (uint32_t)nc;
    const cJSON *crc = cJSON_GetObjectItemCaseSensitive(root, PB_TEXTURE_CRC_KEY);
    if (crc != NULL) {
        if (!cJSON_IsString(crc))
            FAIL(PB_ERR_PARSE, "texture description: %s is not a string", PB_TEXTURE_CRC_KEY);
        t->tile_crc_text0 = strdup(crc->valuestring);
        if (t->tile_crc_text0 == NULL)
            FAIL(PB_ERR_NO_MEMORY, "out of memory");
    }
    const cJSON *meta = cJSON_GetObjectItemCaseSensitive(root, "metadata");
    if (!cJSON_IsObject(meta))
        FAIL(PB_ERR_PARSE, "texture description: metadata is not an object");
    for (const cJSON *m = meta->child; m; m = m->next) {
        if (m->string == NULL || !valid_key(m->string))
            FAIL(PB_ERR_PARSE, "texture description: invalid metadata key");
        if (cJSON_IsString(m))
            r = pb_texture_add_meta(t, m->string, PB_TEXTURE_META_STRING, m->valuestring, 0, err);
        else if (cJSON_IsNumber(m) && m->valuedouble == floor(m->valuedouble) &&
                 m->valuedouble >= INT32_MIN && m->valuedouble <= INT32_MAX)
            r = pb_texture_add_meta(t, m->string, PB_TEXTURE_META_INT, NULL,
                                    (int32_t)m->valuedouble, err);
        else
            FAIL(PB_ERR_PARSE,
                 "texture description: metadata '%s' is not a string or a 32-bit "
                 "integer",
                 m->string);
        if (r != PB_OK)
            goto done;
    }
#undef FAIL
done:
    cJSON_Delete(root);
    return r;
}

/* ---- reading ---- */

pb_result pb_texture_open(const char *path, const pb_texture_open_options *options,
                          pb_texture **out, pb_error *err)
{
    if (out == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0, "NULL output");
    *out = NULL;
    if (path == NULL)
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
    unsigned char magic[4] = {0};
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot open: %s", strerror(errno));
    size_t got = fread(magic, 1, 4, f);
    fclose(f);
    bool tiff = got == 4 && ((magic[0] == 'I' && magic[1] == 'I' &&
                              (magic[2] == 42 || magic[2] == 43) && magic[3] == 0) ||
                             (magic[0] == 'M' && magic[1] == 'M' && magic[2] == 0 &&
                              (magic[3] == 42 || magic[3] == 43)));
    bool exr =
        got == 4 && magic[0] == 0x76 && magic[1] == 0x2f && magic[2] == 0x31 && magic[3] == 0x01;
    if (!tiff && !exr)
        return pb_error_set(err, PB_ERR_PARSE, path, 0,
                            got < 4 ? "truncated: too short for a TIFF or OpenEXR file"
                                    : "not a TIFF or OpenEXR file (bad magic number)");
    pb_texture *t = calloc(1, sizeof *t);
    if (t == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
    t->path = strdup(path);
    if (t->path == NULL) {
        free(t);
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
    }
    t->info.format = tiff ? PB_TEXTURE_TIFF : PB_TEXTURE_EXR;
    pb_result r =
        tiff ? pb_texture_tiff_open(t, &limits, err) : pb_texture_exr_open(t, &limits, err);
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
    if (t->backend) {
        if (t->info.format == PB_TEXTURE_TIFF)
            pb_texture_tiff_close(t);
        else
            pb_texture_exr_close(t);
    }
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
    return t->budget ? pb_texture_budget_read_tile(t, level, tile_x, tile_y, out, native, err)
                     : pb_texture_backend_read_tile(t, level, tile_x, tile_y, out, native, err);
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

pb_result pb_texture_backend_read_tile(pb_texture *t, size_t level, uint32_t tile_x,
                                       uint32_t tile_y, void *out, bool native, pb_error *err)
{
    return t->info.format == PB_TEXTURE_TIFF
               ? pb_texture_tiff_read_tile(t, level, tile_x, tile_y, out, native, err)
               : pb_texture_exr_read_tile(t, level, tile_x, tile_y, out, native, err);
}

void pb_texture_backend_release(pb_texture *t)
{
    if (t->info.format == PB_TEXTURE_TIFF)
        pb_texture_tiff_release(t);
    else
        pb_texture_exr_release(t);
}

pb_result pb_texture_backend_reopen(pb_texture *t, pb_error *err)
{
    return t->info.format == PB_TEXTURE_TIFF ? pb_texture_tiff_reopen(t, err)
                                             : pb_texture_exr_reopen(t, err);
}

pb_result pb_texture_check_same_file(const pb_texture *t, int fd, pb_error *err)
{
    struct stat now;
    const struct stat *was = &t->identity;
    if (t->has_identity && fstat(fd, &now) == 0 && now.st_dev == was->st_dev &&
        now.st_ino == was->st_ino && now.st_size == was->st_size &&
        now.st_mtim.tv_sec == was->st_mtim.tv_sec && now.st_mtim.tv_nsec == was->st_mtim.tv_nsec)
        return PB_OK;
    return pb_error_set(err, PB_ERR_IO, t->path, 0,
                        "the file changed since it was opened (replaced or rewritten)");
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
