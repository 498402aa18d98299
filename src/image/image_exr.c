/* OpenEXR through OpenEXRCore (the C API of OpenEXR 3.1+).
 *
 * Errors: a context carries an error callback, but the user_data pointer of
 * the initializer is taken over by Core's default file stream, so we supply
 * our own stream (pread/pwrite on a descriptor we opened) and keep the
 * per-call error state beside the descriptor in user_data.  The callback
 * records the first message; nothing is printed and nothing is global.
 *
 * Reading: part 0, scanline or tiled (level 0 of a mip/rip map).  Channels
 * come back from Core sorted by name, so they are mapped by NAME (R,G,B,A /
 * Y,A / a single channel) to our interleaved float layout, and each chunk is
 * decoded by Core's unpacker straight into the image with our strides
 * (half/uint converted to float by Core).  The data window's size is checked
 * against the pixel limit before the image is allocated.
 *
 * Alpha: OpenEXR's convention is colour premultiplied by alpha; the reader
 * divides it out (where alpha != 0) and the writer multiplies it in, so a
 * pb_image always holds straight colour, as from PNG and TIFF.
 *
 * Writing: scanline, ZIP.  Core 3.1.5 stores a chunk "compressed" even when
 * zlib's output is not smaller than the raw data, while readers take a chunk
 * whose packed size equals the raw size as raw (docs/texture-files.md); we
 * wrap the compressor and store raw bytes when compression does not help. */
#define _POSIX_C_SOURCE 200809L
#include "core/atomic_file.h"
#include "core/checked.h"
#include "core/exr_io.h"
#include "image/image_backend.h"
#include "image/image_common.h"

#include <errno.h>
#include <fcntl.h>
#include <openexr.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Maps file channels to our channel order; returns our channel count or 0. */
static uint32_t map_channels(const exr_attr_chlist_t *list, int map[4])
{
    int r = -1, g = -1, b = -1, a = -1, y = -1;
    for (int i = 0; i < list->num_channels; i++) {
        const char *n = list->entries[i].name.str;
        if (strcmp(n, "R") == 0)
            r = i;
        else if (strcmp(n, "G") == 0)
            g = i;
        else if (strcmp(n, "B") == 0)
            b = i;
        else if (strcmp(n, "A") == 0)
            a = i;
        else if (strcmp(n, "Y") == 0)
            y = i;
    }
    if (r >= 0 && g >= 0 && b >= 0) {
        map[0] = r, map[1] = g, map[2] = b, map[3] = a;
        return a >= 0 ? 4 : 3;
    }
    if (y >= 0) {
        map[0] = y, map[1] = a;
        return a >= 0 ? 2 : 1;
    }
    if (list->num_channels == 1) {
        map[0] = 0;
        return 1;
    }
    return 0;
}

/* Decodes one chunk into the image; (px, py) is the chunk's first pixel
 * relative to the data window.  Core decodes EVERY channel of the file into
 * a planar scratch buffer (one plane of floats per channel), and we then
 * interleave the mapped ones.  Two Core 3.1.5 behaviours make this the safe
 * path (both caught by tests/image): its half -> float unpacker for 4
 * interleaved channels wrote A,B,G,R (file order) into an R,G,B,A
 * destination, and a half file with a channel left unrequested (NULL
 * destination, documented as "skipped") crashed inside exr_decoding_run. */
static exr_result_t decode_chunk(exr_context_t ctxt, const exr_chunk_info_t *cinfo,
                                 exr_decode_pipeline_t *dec, int *initialized, pb_image *img,
                                 const char *const names[4], uint32_t px, uint32_t py,
                                 float **scratch, size_t *scratch_size)
{
    uint32_t nc = img->channels;
    if (cinfo->width <= 0 || cinfo->height <= 0 || px >= img->width || py >= img->height ||
        (uint32_t)cinfo->width > img->width - px || (uint32_t)cinfo->height > img->height - py)
        return EXR_ERR_CORRUPT_CHUNK;
    exr_result_t rv = *initialized ? exr_decoding_update(ctxt, 0, cinfo, dec)
                                   : exr_decoding_initialize(ctxt, 0, cinfo, dec);
    if (rv != EXR_ERR_SUCCESS)
        return rv;
    *initialized = 1;
    size_t cw = (size_t)cinfo->width, ch = (size_t)cinfo->height, plane = cw * ch;
    size_t planes = dec->channel_count > 0 ? (size_t)dec->channel_count : 0, need;
    if (planes == 0 || !pb_mul_size(plane, planes, &need))
        return EXR_ERR_CORRUPT_CHUNK;
    if (need > *scratch_size || *scratch == NULL) {
        /* A fresh zeroed block rather than realloc: the old contents are not
         * needed, and the decoder's writes through decode_to_ptr are out of
         * the static analyzer's sight (it took realloc'd bytes as unread). */
        free(*scratch);
        *scratch_size = 0;
        *scratch = pb_calloc_array(need, sizeof(float));
        if (*scratch == NULL)
            return EXR_ERR_OUT_OF_MEMORY;
        *scratch_size = need;
    }
    int source[4] = {-1, -1, -1, -1};
    for (int c = 0; c < dec->channel_count; c++) {
        exr_coding_channel_info_t *chan = dec->channels + c;
        if (chan->width != cinfo->width || chan->height != cinfo->height)
            return EXR_ERR_CORRUPT_CHUNK; /* subsampled channels are not read */
        chan->decode_to_ptr = (uint8_t *)(*scratch + (size_t)c * plane);
        chan->user_pixel_stride = (int32_t)sizeof(float);
        chan->user_line_stride = (int32_t)(cw * sizeof(float));
        chan->user_bytes_per_element = 4;
        chan->user_data_type = EXR_PIXEL_FLOAT;
        for (uint32_t k = 0; k < nc; k++)
            if (strcmp(chan->channel_name, names[k]) == 0)
                source[k] = c;
    }
    for (uint32_t k = 0; k < nc; k++)
        if (source[k] < 0)
            return EXR_ERR_CORRUPT_CHUNK;
    rv = exr_decoding_choose_default_routines(ctxt, 0, dec);
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_decoding_run(ctxt, 0, dec);
    if (rv != EXR_ERR_SUCCESS)
        return rv;
    for (size_t y = 0; y < ch; y++) {
        float *dst = img->pixels + ((size_t)(py + y) * img->width + px) * nc;
        for (uint32_t k = 0; k < nc; k++) {
            const float *src = *scratch + (size_t)source[k] * plane + y * cw;
            for (size_t x = 0; x < cw; x++)
                dst[x * nc + k] = src[x];
        }
    }
    return EXR_ERR_SUCCESS;
}

/* An OpenEXRCore failure as a pb_error: a failed read is the operating
 * system's reason (PB_ERR_IO), never "corrupt"; running out of memory is
 * said as such; anything else is the file's content (PB_ERR_PARSE).  After
 * a call that succeeded (rv EXR_ERR_SUCCESS), PB_OK unless an allocation
 * or a read failed on the way (pb_exr_read_failure). */
static pb_result exr_failure(pb_error *err, const char *path, const pb_exr_stream *s,
                             exr_result_t rv, const char *what)
{
    int os_errno = 0;
    pb_result cause = pb_exr_read_failure(s, rv, &os_errno);
    if (cause == PB_ERR_NO_MEMORY)
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory reading the OpenEXR %s",
                            what);
    if (cause == PB_ERR_IO) /* whatever OpenEXRCore made of the short read */
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot read the OpenEXR %s: %s", what,
                            strerror(os_errno));
    if (rv == EXR_ERR_SUCCESS)
        return PB_OK;
    return pb_error_set(err, PB_ERR_PARSE, path, 0, "corrupt or truncated OpenEXR %s: %s", what,
                        pb_exr_message(s, rv));
}

/* Decodes every chunk of part 0 (scanlines, or the tiles of level 0) into
 * img. */
static pb_result decode_image(exr_context_t ctxt, const pb_exr_stream *s, const char *path,
                              exr_storage_t storage, exr_attr_box2i_t dw, pb_image *img,
                              const char *mapped[4], pb_error *err)
{
    exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
    int dec_init = 0;
    float *scratch = NULL;
    size_t scratch_size = 0;
    pb_result r = PB_OK;
    exr_result_t rv = EXR_ERR_SUCCESS;
    const uint32_t w = img->width, h = img->height;
    if (storage == EXR_STORAGE_SCANLINE) {
        int32_t lines = 0;
        if ((rv = exr_get_scanlines_per_chunk(ctxt, 0, &lines)) != EXR_ERR_SUCCESS || lines <= 0) {
            r = pb_error_set(err, PB_ERR_PARSE, path, 0, "OpenEXR scanlines per chunk: %s",
                             pb_exr_message(s, rv));
            goto done;
        }
        for (int64_t y = dw.min.y; y <= dw.max.y; y += lines) {
            exr_chunk_info_t cinfo;
            rv = exr_read_scanline_chunk_info(ctxt, 0, (int)y, &cinfo);
            if (rv == EXR_ERR_SUCCESS)
                rv = decode_chunk(ctxt, &cinfo, &dec, &dec_init, img, mapped, 0,
                                  (uint32_t)(cinfo.start_y - dw.min.y), &scratch, &scratch_size);
            if (rv != EXR_ERR_SUCCESS) {
                r = exr_failure(err, path, s, rv, "image");
                pb_error_set_where(err, "scanline chunk at y = %lld", (long long)y);
                goto done;
            }
        }
    } else {
        uint32_t tw = 0, th = 0;
        exr_tile_level_mode_t level_mode;
        exr_tile_round_mode_t round_mode;
        rv = exr_get_tile_descriptor(ctxt, 0, &tw, &th, &level_mode, &round_mode);
        if (rv != EXR_ERR_SUCCESS || tw == 0 || th == 0) {
            r = pb_error_set(err, PB_ERR_PARSE, path, 0, "OpenEXR tile description: %s",
                             pb_exr_message(s, rv));
            goto done;
        }
        uint32_t tiles_x = (uint32_t)(((uint64_t)w + tw - 1) / tw);
        uint32_t tiles_y = (uint32_t)(((uint64_t)h + th - 1) / th);
        for (uint32_t ty = 0; ty < tiles_y; ty++)
            for (uint32_t tx = 0; tx < tiles_x; tx++) {
                exr_chunk_info_t cinfo;
                rv = exr_read_tile_chunk_info(ctxt, 0, (int)tx, (int)ty, 0, 0, &cinfo);
                if (rv == EXR_ERR_SUCCESS)
                    rv = decode_chunk(ctxt, &cinfo, &dec, &dec_init, img, mapped, tx * tw, ty * th,
                                      &scratch, &scratch_size);
                if (rv != EXR_ERR_SUCCESS) {
                    r = exr_failure(err, path, s, rv, "image");
                    pb_error_set_where(err, "tile (%u, %u), level 0", tx, ty);
                    goto done;
                }
            }
    }
done:
    free(scratch);
    if (dec_init)
        exr_decoding_destroy(ctxt, &dec);
    return r;
}

static pb_result read_exr(const char *path, size_t max_pixels, pb_image_info *info_only,
                          pb_image **out, pb_error *err)
{
    *out = NULL;
    pb_exr_stream s;
    pb_exr_stream_init(&s, open(path, O_RDONLY));
    if (s.fd < 0)
        return pb_image_open_failed(path, err);
    exr_context_initializer_t init;
    pb_exr_read_initializer(&init, &s);
    int os_errno = 0;
    (void)pb_exr_read_failure(&s, EXR_ERR_SUCCESS, &os_errno); /* this file's record only */
    exr_context_t ctxt = NULL;
    pb_result status = PB_OK;
    pb_image *img = NULL;
    exr_result_t rv = exr_start_read(&ctxt, path, &init);
    int64_t hw = 0, hh = 0;
    if (rv != EXR_ERR_SUCCESS && pb_exr_header_window(s.fd, &hw, &hh) &&
        (double)hw * (double)hh > (double)max_pixels)
        status = pb_error_set(err, PB_ERR_LIMIT, path, 0,
                              "OpenEXR of %lldx%lld pixels is over the limit of %zu pixels",
                              (long long)hw, (long long)hh, max_pixels);
    else /* Core 3.1.5 goes on past some failed allocations of the open */
        status = exr_failure(err, path, &s, rv, "header");
    if (status != PB_OK)
        goto done;
    exr_storage_t storage;
    exr_attr_box2i_t dw;
    const exr_attr_chlist_t *list = NULL;
    if ((rv = exr_get_storage(ctxt, 0, &storage)) != EXR_ERR_SUCCESS ||
        (rv = exr_get_data_window(ctxt, 0, &dw)) != EXR_ERR_SUCCESS ||
        (rv = exr_get_channels(ctxt, 0, &list)) != EXR_ERR_SUCCESS || list == NULL) {
        status = pb_error_set(err, PB_ERR_PARSE, path, 0, "OpenEXR header incomplete: %s",
                              pb_exr_message(&s, rv));
        goto done;
    }
    if (storage != EXR_STORAGE_SCANLINE && storage != EXR_STORAGE_TILED) {
        status =
            pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0, "deep OpenEXR images are not supported");
        goto done;
    }
    int64_t w64 = (int64_t)dw.max.x - dw.min.x + 1, h64 = (int64_t)dw.max.y - dw.min.y + 1;
    if (w64 <= 0 || h64 <= 0 || w64 > UINT32_MAX || h64 > UINT32_MAX) {
        status =
            pb_error_set(err, PB_ERR_PARSE, path, 0, "OpenEXR data window is empty or invalid");
        goto done;
    }
    uint32_t w = (uint32_t)w64, h = (uint32_t)h64;
    size_t pixels;
    if (!pb_mul_size(w, h, &pixels) || pixels > max_pixels) {
        status = pb_error_set(err, PB_ERR_LIMIT, path, 0,
                              "OpenEXR of %ux%u pixels is over the limit of %zu pixels", w, h,
                              max_pixels);
        goto done;
    }
    if (list->num_channels < 1 || list->num_channels > 64) {
        status =
            pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0,
                         "OpenEXR with %d channels: 1 to 64 are supported", list->num_channels);
        goto done;
    }
    for (int i = 0; i < list->num_channels; i++)
        if (list->entries[i].x_sampling != 1 || list->entries[i].y_sampling != 1) {
            status = pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0,
                                  "OpenEXR channel %s is subsampled; subsampled files are not "
                                  "supported",
                                  list->entries[i].name.str);
            goto done;
        }
    int map[4] = {-1, -1, -1, -1};
    uint32_t nc = map_channels(list, map);
    if (nc == 0) {
        char names[256] = "";
        for (int i = 0; i < list->num_channels; i++) {
            size_t len = strlen(names);
            snprintf(names + len, sizeof names - len, "%s%s", i ? "," : "",
                     list->entries[i].name.str);
        }
        status =
            pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0,
                         "OpenEXR channels %s: expected R,G,B(,A), Y(,A) or one channel", names);
        goto done;
    }
    int is_uint[4] = {0, 0, 0, 0};
    const char *mapped[4] = {"", "", "", ""};
    for (uint32_t k = 0; k < nc; k++) {
        const exr_attr_chlist_entry_t *e = list->entries + map[k];
        mapped[k] = e->name.str;
        is_uint[k] = e->pixel_type == EXR_PIXEL_UINT;
    }
    if (info_only) {
        info_only->width = w;
        info_only->height = h;
        info_only->channels = nc;
        goto done;
    }
    status = pb_image_alloc(path, w, h, nc, max_pixels, &img, err);
    if (status != PB_OK)
        goto done;
    status = decode_image(ctxt, &s, path, storage, dw, img, mapped, err);
    if (status != PB_OK)
        goto done;
    for (uint32_t k = 0; k < nc; k++)
        if (is_uint[k])
            for (size_t i = 0; i < pixels; i++)
                img->pixels[i * nc + k] = (float)((double)img->pixels[i * nc + k] / 4294967295.0);
    if (nc == 2 || nc == 4) {
        /* OpenEXR colour is premultiplied by alpha; our images hold straight colour. */
        for (size_t i = 0; i < pixels; i++) {
            float *p = img->pixels + i * nc, a = p[nc - 1];
            if (a != 0.0f)
                for (uint32_t c = 0; c + 1 < nc; c++)
                    p[c] /= a;
        }
    }
done:
    if (ctxt)
        exr_finish(&ctxt);
    close(s.fd);
    if (status != PB_OK) {
        pb_image_destroy(img);
        return status;
    }
    *out = img;
    return PB_OK;
}

/* Writes through Core on the temporary's descriptor (our write callback;
 * the atomic file closes it at the commit). */
static pb_result write_exr_file(const pb_atomic_file *file, const pb_image *image, int half,
                                pb_error *err)
{
    const char *path = file->path;
    pb_exr_stream s;
    pb_exr_stream_init(&s, file->fd);
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = pb_exr_error_fn;
    init.user_data = &s;
    init.write_fn = pb_exr_write_fn;
    exr_context_t ctxt = NULL;
    exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
    int enc_init = 0;
    pb_result status = PB_OK;
    uint32_t nc = image->channels, w = image->width, h = image->height;
    const float *pixels = image->pixels;
    float *premultiplied = NULL;
    if (nc == 2 || nc == 4) {
        /* OpenEXR stores colour premultiplied by alpha. */
        size_t count = (size_t)w * h;
        premultiplied = pb_calloc_array(count * nc, sizeof(float));
        if (premultiplied == NULL)
            return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory writing OpenEXR");
        for (size_t i = 0; i < count; i++) {
            const float *src = image->pixels + i * nc;
            float *dst = premultiplied + i * nc;
            for (uint32_t c = 0; c + 1 < nc; c++)
                dst[c] = src[c] * src[nc - 1];
            dst[nc - 1] = src[nc - 1];
        }
        pixels = premultiplied;
    }
    static const char *const names[5][4] = {
        {0}, {"Y"}, {"Y", "A"}, {"R", "G", "B"}, {"R", "G", "B", "A"}};
    int part = 0;
    exr_result_t rv = exr_start_write(&ctxt, path, EXR_WRITE_FILE_DIRECTLY, &init);
    if (rv == EXR_ERR_SUCCESS)
        pb_exr_stream_bind(&s, ctxt);
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_add_part(ctxt, "", EXR_STORAGE_SCANLINE, &part);
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_initialize_required_attr_simple(ctxt, part, (int32_t)w, (int32_t)h,
                                                 EXR_COMPRESSION_ZIP);
    for (uint32_t c = 0; c < nc && rv == EXR_ERR_SUCCESS; c++)
        rv = exr_add_channel(ctxt, part, names[nc][c], half ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT,
                             c == 3 || (nc == 2 && c == 1) ? EXR_PERCEPTUALLY_LINEAR
                                                           : EXR_PERCEPTUALLY_LOGARITHMIC,
                             1, 1);
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_write_header(ctxt);
    int32_t lines = 0;
    if (rv == EXR_ERR_SUCCESS)
        rv = exr_get_scanlines_per_chunk(ctxt, part, &lines);
    if (rv == EXR_ERR_SUCCESS && lines <= 0)
        rv = EXR_ERR_INVALID_ATTR;
    pb_exr_compress_wrap wrap = {NULL};
    for (uint32_t y = 0; y < h && rv == EXR_ERR_SUCCESS; y += (uint32_t)lines) {
        exr_chunk_info_t cinfo;
        rv = exr_write_scanline_chunk_info(ctxt, part, (int)y, &cinfo);
        if (rv != EXR_ERR_SUCCESS)
            break;
        rv = enc_init ? exr_encoding_update(ctxt, part, &cinfo, &enc)
                      : exr_encoding_initialize(ctxt, part, &cinfo, &enc);
        if (rv != EXR_ERR_SUCCESS)
            break;
        enc_init = 1;
        for (int c = 0; c < enc.channel_count; c++) {
            exr_coding_channel_info_t *ch = enc.channels + c;
            uint32_t k = 0;
            while (k < nc && strcmp(ch->channel_name, names[nc][k]) != 0)
                k++;
            if (k == nc) {
                rv = EXR_ERR_INVALID_ARGUMENT;
                break;
            }
            ch->encode_from_ptr = (const uint8_t *)(pixels + (size_t)y * w * nc + k);
            ch->user_pixel_stride = (int32_t)(nc * sizeof(float));
            ch->user_line_stride = (int32_t)((size_t)w * nc * sizeof(float));
            ch->user_bytes_per_element = 4;
            ch->user_data_type = EXR_PIXEL_FLOAT;
        }
        if (rv == EXR_ERR_SUCCESS)
            rv = exr_encoding_choose_default_routines(ctxt, part, &enc);
        if (rv == EXR_ERR_SUCCESS)
            pb_exr_wrap_compressor(&enc, &wrap);
        if (rv == EXR_ERR_SUCCESS)
            rv = exr_encoding_run(ctxt, part, &enc);
    }
    if (rv != EXR_ERR_SUCCESS)
        status = pb_error_set(err, PB_ERR_IO, path, 0, "writing OpenEXR failed: %s",
                              pb_exr_message(&s, rv));
    if (enc_init)
        exr_encoding_destroy(ctxt, &enc);
    if (ctxt) {
        rv = exr_finish(&ctxt);
        if (rv != EXR_ERR_SUCCESS && status == PB_OK)
            status = pb_error_set(err, PB_ERR_IO, path, 0, "finishing OpenEXR failed: %s",
                                  pb_exr_message(&s, rv));
    }
    pb_exr_stream_unbind(&s);
    free(premultiplied);
    return status;
}

pb_result pb_image_write_exr(const char *path, const pb_image *image, int half, pb_error *err)
{
    if (path == NULL || image == NULL || image->pixels == NULL || image->channels < 1 ||
        image->channels > 4 || image->width == 0 || image->height == 0 ||
        image->width > INT32_MAX || image->height > INT32_MAX)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0, "bad image or path");
    pb_atomic_file file;
    pb_result r = pb_atomic_file_open(&file, path, "OpenEXR file", true, err);
    if (r != PB_OK)
        return r;
    r = write_exr_file(&file, image, half, err);
    return pb_atomic_file_end(&file, r, err);
}

static bool is_exr(const unsigned char *m, size_t n)
{
    return n >= 4 && pb_exr_is_magic(m);
}

const pb_image_backend pb_image_exr_backend = {.is_magic = is_exr, .read = read_exr};
