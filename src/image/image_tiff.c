/* TIFF through libtiff (4.5 or later).
 *
 * Errors and warnings: libtiff 4.5's TIFFOpenOptions carry per-file
 * handlers with a user pointer; ours format the first error into per-call
 * state and return 1 so libtiff's global handlers (which print to stderr)
 * are never reached.  No global handler is installed: TIFFSetErrorHandler
 * would be process-wide, race with other threads and override the host
 * application's choice.
 *
 * Reading handles what paint images use: 8/16-bit unsigned and 32-bit
 * float samples, 1-4 samples per pixel, strips or tiles, contiguous or
 * separate planes, any compression libtiff was built with.  Strips and
 * tiles are decoded one at a time into a buffer whose size libtiff computes
 * (with its own overflow checks), after the image size has been checked
 * against the pixel limit, and copied into the float image clipped to the
 * image bounds. */
#include "core/atomic_file.h"
#include "core/checked.h"
#include "core/names.h"
#include "core/tiff_io.h"
#include "image/image_backend.h"
#include "image/image_common.h"

#include <errno.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>
#include <unistd.h>

/* Converts `count` samples, `src_step` bytes apart in the decoded buffer
 * (native byte order), to floats `step` floats apart at dst. */
static void convert_samples(const unsigned char *src, int bits, int invert, size_t count,
                            float *dst, size_t step, size_t src_step)
{
    for (size_t i = 0; i < count; i++) {
        const unsigned char *p = src + i * src_step;
        float v;
        if (bits == 8) {
            v = (float)p[0] / 255.0f;
        } else if (bits == 16) {
            uint16_t s;
            memcpy(&s, p, 2);
            v = (float)s / 65535.0f;
        } else {
            memcpy(&v, p, 4);
        }
        dst[i * step] = invert ? 1.0f - v : v;
    }
}

/* Copies a decoded block (strip or tile) of bw x bh pixels at (x0, y0),
 * holding `spp` samples per pixel starting at channel `c0`, clipped to the
 * image. */
static void copy_block(pb_image *img, const unsigned char *buf, uint32_t x0, uint32_t y0,
                       uint32_t bw, uint32_t bh, uint32_t spp, uint32_t c0, int bits, int invert,
                       uint32_t invert_channels)
{
    size_t bps = (size_t)bits / 8;
    uint32_t nc = img->channels;
    uint32_t cw = x0 + bw > img->width ? img->width - x0 : bw;
    uint32_t ch = y0 + bh > img->height ? img->height - y0 : bh;
    for (uint32_t y = 0; y < ch; y++) {
        const unsigned char *row = buf + (size_t)y * bw * spp * bps;
        float *dst = img->pixels + ((size_t)(y0 + y) * img->width + x0) * nc + c0;
        for (uint32_t s = 0; s < spp; s++)
            convert_samples(row + s * bps, bits, invert && c0 + s < invert_channels, cw, dst + s,
                            nc, spp * bps);
    }
}

static pb_result read_tiff_pixels(TIFF *tif, const char *path, pb_tiff_state *st, pb_image *img,
                                  int bits, int separate, int invert, uint32_t invert_channels,
                                  pb_error *err)
{
    uint32_t w = img->width, h = img->height, nc = img->channels;
    uint32_t planes = separate ? nc : 1, spp = separate ? 1 : nc;
    size_t bps = (size_t)bits / 8;
    unsigned char *buf = NULL;
    pb_result status = PB_OK;
    if (TIFFIsTiled(tif)) {
        uint32_t tw = 0, th = 0;
        if (!TIFFGetField(tif, TIFFTAG_TILEWIDTH, &tw) ||
            !TIFFGetField(tif, TIFFTAG_TILELENGTH, &th) || tw == 0 || th == 0)
            return pb_error_set(err, PB_ERR_PARSE, path, 0, "TIFF tile size missing or zero");
        tmsize_t tsize = TIFFTileSize(tif);
        size_t need;
        if (tsize <= 0 || !pb_mul_size((size_t)tw * th, spp * bps, &need) || (size_t)tsize < need)
            return pb_error_set(err, PB_ERR_PARSE, path, 0, "TIFF tile size %ux%u is invalid: %s",
                                tw, th, pb_tiff_message(st));
        buf = malloc((size_t)tsize);
        if (buf == NULL)
            return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory for a TIFF tile");
        for (uint32_t p = 0; p < planes && status == PB_OK; p++)
            for (uint32_t ty = 0; ty < h && status == PB_OK; ty += th)
                for (uint32_t tx = 0; tx < w && status == PB_OK; tx += tw) {
                    if (TIFFReadTile(tif, buf, tx, ty, 0, (uint16_t)p) < 0) {
                        status = pb_tiff_failure(err, path, st, PB_ERR_PARSE,
                                                 "corrupt or truncated TIFF", "reading TIFF");
                        pb_error_set_where(err, "tile at pixel (%u, %u), plane %u", tx, ty, p);
                        break;
                    }
                    copy_block(img, buf, tx, ty, tw, th, spp, p, bits, invert, invert_channels);
                }
    } else {
        uint32_t rps = 0;
        if (!TIFFGetField(tif, TIFFTAG_ROWSPERSTRIP, &rps) || rps == 0 || rps > h)
            rps = h;
        uint32_t strips_per_plane = (h + rps - 1) / rps;
        uint32_t nstrips = TIFFNumberOfStrips(tif);
        if ((uint64_t)strips_per_plane * planes > nstrips)
            return pb_error_set(err, PB_ERR_PARSE, path, 0, "TIFF has %u %s, %u expected", nstrips,
                                pb_plural(nstrips, "strip", "strips"), strips_per_plane * planes);
        tmsize_t ssize = TIFFStripSize(tif);
        size_t need;
        if (ssize <= 0 || !pb_mul_size((size_t)w * rps, spp * bps, &need) || (size_t)ssize < need)
            return pb_error_set(err, PB_ERR_PARSE, path, 0, "TIFF strip size is invalid: %s",
                                pb_tiff_message(st));
        buf = malloc((size_t)ssize);
        if (buf == NULL)
            return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory for a TIFF strip");
        for (uint32_t p = 0; p < planes && status == PB_OK; p++)
            for (uint32_t s = 0; s < strips_per_plane; s++) {
                uint32_t strip = p * strips_per_plane + s, y0 = s * rps;
                uint32_t rows = y0 + rps > h ? h - y0 : rps;
                tmsize_t got = TIFFReadEncodedStrip(tif, strip, buf, ssize);
                if (got < 0) {
                    status = pb_tiff_failure(err, path, st, PB_ERR_PARSE,
                                             "corrupt or truncated TIFF", "reading TIFF");
                } else if ((size_t)got < (size_t)w * rows * spp * bps) {
                    status = pb_error_set(err, PB_ERR_PARSE, path, 0,
                                          "corrupt or truncated TIFF: strip is short");
                }
                if (status != PB_OK) {
                    pb_error_set_where(err, "strip %u (rows %u..%u), plane %u", strip, y0,
                                       y0 + rows - 1, p);
                    break;
                }
                copy_block(img, buf, 0, y0, w, rows, spp, p, bits, invert, invert_channels);
            }
    }
    free(buf);
    return status;
}

static uint64_t get_uint(const unsigned char *p, int bytes, int big_endian)
{
    uint64_t v = 0;
    for (int i = 0; i < bytes; i++)
        v |= (uint64_t)p[big_endian ? i : bytes - 1 - i] << (8 * (bytes - 1 - i));
    return v;
}

/* Finds ImageWidth/ImageLength in the first directory by reading the file
 * directly (classic and BigTIFF), so a hostile size is refused before
 * libtiff allocates anything for it.  Returns 0 when the tags cannot be
 * found this way (libtiff then reports the problem). */
static int tiff_peek_size(const char *path, uint64_t *out_w, uint64_t *out_h)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return 0;
    unsigned char h[16];
    int found = 0;
    if (fread(h, 1, 16, f) < 8)
        goto done;
    int be = h[0] == 'M';
    int big = get_uint(h + 2, 2, be) == 43;
    uint64_t ifd = big ? get_uint(h + 8, 8, be) : get_uint(h + 4, 4, be);
    int count_bytes = big ? 8 : 2, entry_bytes = big ? 20 : 12, value_at = big ? 12 : 8;
    unsigned char cbuf[8], e[20];
    if (ifd > (uint64_t)LONG_MAX || fseek(f, (long)ifd, SEEK_SET) != 0 ||
        fread(cbuf, 1, (size_t)count_bytes, f) != (size_t)count_bytes)
        goto done;
    uint64_t count = get_uint(cbuf, count_bytes, be);
    for (uint64_t i = 0; i < count && i < 4096 && found != 3; i++) {
        if (fread(e, 1, (size_t)entry_bytes, f) != (size_t)entry_bytes)
            break;
        uint64_t tag = get_uint(e, 2, be), type = get_uint(e + 2, 2, be);
        uint64_t v = type == 3    ? get_uint(e + value_at, 2, be)
                     : type == 4  ? get_uint(e + value_at, 4, be)
                     : type == 16 ? get_uint(e + value_at, 8, be)
                                  : 0;
        if (tag == 256 && v) {
            *out_w = v;
            found |= 1;
        } else if (tag == 257 && v) {
            *out_h = v;
            found |= 2;
        }
    }
done:
    fclose(f);
    return found == 3;
}

static pb_result read_tiff(const char *path, size_t max_pixels, pb_image_info *info_only,
                           pb_image **out, pb_error *err)
{
    *out = NULL;
    uint64_t pw = 0, ph = 0;
    if (tiff_peek_size(path, &pw, &ph) &&
        (pw > UINT32_MAX || ph > UINT32_MAX || (ph && pw > max_pixels / ph)))
        return pb_error_set(err, PB_ERR_LIMIT, path, 0,
                            "TIFF of %llux%llu pixels is over the limit of %zu pixels",
                            (unsigned long long)pw, (unsigned long long)ph, max_pixels);
    pb_tiff_state st = {0};
    errno = 0; /* libtiff says some of its failed allocations only through errno */
    TIFF *tif = pb_tiff_open(path, &st, (size_t)1 << 30);
    if (tif == NULL && st.open_errno) /* opened before, but not now: moved, or out of files */
        return pb_error_set_errno(err, st.open_errno, path, 0, "cannot open the TIFF");
    if (tif == NULL && pb_tiff_out_of_memory(&st))
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory opening the TIFF");
    if (tif == NULL) /* the file opened: this is its content */
        return pb_error_set(err, PB_ERR_PARSE, path, 0, "cannot read TIFF: %s",
                            pb_tiff_message(&st));
    uint32_t w = 0, h = 0;
    uint16_t spp = 1, bits = 1, format = SAMPLEFORMAT_UINT, planar = PLANARCONFIG_CONTIG,
             photometric = PHOTOMETRIC_MINISBLACK;
    pb_result status = PB_OK;
    pb_image *img = NULL;
    /* libtiff drops a tag it had no memory for and goes on: say so first */
    if (pb_tiff_out_of_memory(&st)) {
        status = pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory opening the TIFF");
        goto done;
    }
    if (!TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &w) || !TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &h)) {
        status = pb_error_set(err, PB_ERR_PARSE, path, 0, "TIFF has no image size: %s",
                              pb_tiff_message(&st));
        goto done;
    }
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &spp);
    TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &bits);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &format);
    TIFFGetFieldDefaulted(tif, TIFFTAG_PLANARCONFIG, &planar);
    if (!TIFFGetField(tif, TIFFTAG_PHOTOMETRIC, &photometric))
        photometric = spp >= 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK;
    size_t pixels;
    if (!pb_mul_size(w, h, &pixels) || pixels > max_pixels) {
        status =
            pb_error_set(err, PB_ERR_LIMIT, path, 0,
                         "TIFF of %ux%u pixels is over the limit of %zu pixels", w, h, max_pixels);
        goto done;
    }
    int int_ok =
        (bits == 8 || bits == 16) && (format == SAMPLEFORMAT_UINT || format == SAMPLEFORMAT_VOID);
    int float_ok = bits == 32 && format == SAMPLEFORMAT_IEEEFP;
    if (!int_ok && !float_ok) {
        status = pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0,
                              "TIFF samples of %u bits, format %u: only 8/16-bit unsigned and "
                              "32-bit float are supported",
                              bits, format);
        goto done;
    }
    if (spp < 1 || spp > 4) {
        status = pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0,
                              "TIFF has %u samples per pixel; 1 to 4 are supported", spp);
        goto done;
    }
    if (photometric != PHOTOMETRIC_MINISBLACK && photometric != PHOTOMETRIC_MINISWHITE &&
        photometric != PHOTOMETRIC_RGB) {
        status = pb_error_set(err, PB_ERR_UNSUPPORTED, path, 0,
                              "TIFF photometric interpretation %u: only gray and RGB are "
                              "supported",
                              photometric);
        goto done;
    }
    if (photometric == PHOTOMETRIC_RGB && spp < 3) {
        status = pb_error_set(err, PB_ERR_PARSE, path, 0, "RGB TIFF with %u %s per pixel", spp,
                              pb_plural(spp, "sample", "samples"));
        goto done;
    }
    uint16_t extra_count = 0;
    uint16_t *extra = NULL;
    int associated = 0;
    if (TIFFGetField(tif, TIFFTAG_EXTRASAMPLES, &extra_count, &extra) && extra_count > 0 && extra &&
        (spp == 2 || spp == 4))
        associated = extra[extra_count - 1] == EXTRASAMPLE_ASSOCALPHA;
    if (info_only) {
        info_only->width = w;
        info_only->height = h;
        info_only->channels = spp;
        goto done;
    }
    status = pb_image_alloc(path, w, h, spp, max_pixels, &img, err);
    if (status != PB_OK)
        goto done;
    int invert = photometric == PHOTOMETRIC_MINISWHITE;
    status = read_tiff_pixels(tif, path, &st, img, bits, planar == PLANARCONFIG_SEPARATE && spp > 1,
                              invert, spp == 2 ? 1 : spp, err);
    if (status == PB_OK && associated) {
        /* Our images hold straight (unassociated) colour: divide premultiplied files. */
        uint32_t nc = img->channels;
        for (size_t i = 0; i < pixels; i++) {
            float *p = img->pixels + i * nc, a = p[nc - 1];
            if (a > 0.0f)
                for (uint32_t c = 0; c + 1 < nc; c++)
                    p[c] /= a;
        }
    }
done:
    pb_tiff_close(tif, &st);
    if (status != PB_OK) {
        pb_image_destroy(img);
        return status;
    }
    *out = img;
    return PB_OK;
}

/* Writes through libtiff on a copy of the temporary's descriptor (TIFFClose
 * closes the copy; the atomic file keeps its own for the commit). */
static pb_result write_tiff_file(const pb_atomic_file *file, const pb_image *image, int bits,
                                 int tiled, pb_error *err)
{
    const char *path = file->path;
    pb_tiff_state st = {0};
    int fd = pb_atomic_file_dup(file, err);
    if (fd < 0)
        return PB_ERR_IO;
    errno = 0;
    TIFF *tif = pb_tiff_fdopen(fd, path, "w", &st, 0);
    if (tif == NULL) {
        close(fd);
        return pb_tiff_failure(err, path, &st, PB_ERR_IO, "cannot start the TIFF file",
                               "writing TIFF");
    }
    uint32_t w = image->width, h = image->height, nc = image->channels;
    size_t bps = (size_t)bits / 8;
    pb_result status = PB_OK;
    unsigned char *buf = NULL;
    int ok = pb_tiff_set_field(tif, &st, TIFFTAG_IMAGEWIDTH, w) &&
             pb_tiff_set_field(tif, &st, TIFFTAG_IMAGELENGTH, h) &&
             pb_tiff_set_field(tif, &st, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)nc) &&
             pb_tiff_set_field(tif, &st, TIFFTAG_BITSPERSAMPLE, (uint16_t)bits) &&
             pb_tiff_set_field(tif, &st, TIFFTAG_SAMPLEFORMAT,
                               (uint16_t)(bits == 32 ? SAMPLEFORMAT_IEEEFP : SAMPLEFORMAT_UINT)) &&
             pb_tiff_set_field(tif, &st, TIFFTAG_PLANARCONFIG, (uint16_t)PLANARCONFIG_CONTIG) &&
             pb_tiff_set_field(tif, &st, TIFFTAG_PHOTOMETRIC,
                               (uint16_t)(nc >= 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK)) &&
             pb_tiff_set_field(tif, &st, TIFFTAG_ORIENTATION, (uint16_t)ORIENTATION_TOPLEFT) &&
             pb_tiff_set_field(tif, &st, TIFFTAG_SOFTWARE, "paintbake");
    if (ok && (nc == 2 || nc == 4)) {
        uint16_t extra = EXTRASAMPLE_UNASSALPHA;
        ok = pb_tiff_set_field(tif, &st, TIFFTAG_EXTRASAMPLES, (uint16_t)1, &extra);
    }
    if (ok && TIFFIsCODECConfigured(COMPRESSION_ADOBE_DEFLATE))
        ok =
            pb_tiff_set_field(tif, &st, TIFFTAG_COMPRESSION, (uint16_t)COMPRESSION_ADOBE_DEFLATE) &&
            pb_tiff_set_field(
                tif, &st, TIFFTAG_PREDICTOR,
                (uint16_t)(bits == 32 ? PREDICTOR_FLOATINGPOINT : PREDICTOR_HORIZONTAL));
    uint32_t bw = w, bh = 1;
    if (ok && tiled) {
        bw = bh = 16;
        ok = pb_tiff_set_field(tif, &st, TIFFTAG_TILEWIDTH, bw) &&
             pb_tiff_set_field(tif, &st, TIFFTAG_TILELENGTH, bh);
    } else if (ok) {
        ok = pb_tiff_set_field(tif, &st, TIFFTAG_ROWSPERSTRIP, TIFFDefaultStripSize(tif, 0));
    }
    if (!ok) {
        status = pb_tiff_failure(err, path, &st, PB_ERR_IO, "cannot set TIFF tags", "writing TIFF");
        goto done;
    }
    buf = pb_calloc_array((size_t)bw * bh * nc, bps);
    if (buf == NULL) {
        status = pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory writing TIFF");
        goto done;
    }
    for (uint32_t y0 = 0; y0 < h && status == PB_OK; y0 += bh)
        for (uint32_t x0 = 0; x0 < w; x0 += bw) {
            memset(buf, 0, (size_t)bw * bh * nc * bps);
            for (uint32_t y = 0; y < bh && y0 + y < h; y++)
                for (uint32_t x = 0; x < bw && x0 + x < w; x++)
                    for (uint32_t c = 0; c < nc; c++) {
                        float v = image->pixels[((size_t)(y0 + y) * w + x0 + x) * nc + c];
                        size_t o = (((size_t)y * bw + x) * nc + c) * bps;
                        if (bits == 32) {
                            memcpy(buf + o, &v, 4);
                        } else {
                            double m = bits == 16 ? 65535.0 : 255.0;
                            double q = !(v > 0.0f) ? 0.0 : v >= 1.0f ? m : (double)v * m + 0.5;
                            if (bits == 16) {
                                uint16_t s = (uint16_t)q;
                                memcpy(buf + o, &s, 2);
                            } else {
                                buf[o] = (unsigned char)q;
                            }
                        }
                    }
            errno = 0; /* a predictor that had no memory says so only here */
            int wrote = (tiled ? TIFFWriteTile(tif, buf, x0, y0, 0, 0) >= 0
                               : TIFFWriteScanline(tif, buf, y0, 0) >= 0) &&
                        errno != ENOMEM;
            if (!wrote) {
                status = pb_tiff_failure(err, path, &st, PB_ERR_IO, "writing TIFF failed",
                                         "writing TIFF");
                break;
            }
        }
    if (status == PB_OK && !pb_tiff_write_directory(tif, &st))
        status = pb_tiff_failure(err, path, &st, PB_ERR_IO, "writing TIFF directory failed",
                                 "writing TIFF");
done:
    free(buf);
    pb_tiff_close(tif, &st);
    if (status == PB_OK && st.has_error)
        status = pb_tiff_failure(err, path, &st, PB_ERR_IO, "writing TIFF failed", "writing TIFF");
    return status;
}

pb_result pb_image_write_tiff(const char *path, const pb_image *image, int bits, int tiled,
                              pb_error *err)
{
    if (path == NULL || image == NULL || image->pixels == NULL || image->channels < 1 ||
        image->channels > 4 || image->width == 0 || image->height == 0)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0, "bad image or path");
    if (bits != 8 && bits != 16 && bits != 32)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, path, 0,
                            "TIFF bits %d (8, 16 or 32 expected)", bits);
    pb_atomic_file file;
    pb_result r = pb_atomic_file_open(&file, path, "TIFF file", true, err);
    if (r != PB_OK)
        return r;
    r = write_tiff_file(&file, image, bits, tiled, err);
    return pb_atomic_file_end(&file, r, err);
}

static bool is_tiff(const unsigned char *m, size_t n)
{
    return n >= 4 && pb_tiff_is_magic(m);
}

const pb_image_backend pb_image_tiff_backend = {.is_magic = is_tiff, .read = read_tiff};
