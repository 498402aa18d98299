/* Tiles copied from an older file (pb_texture_writer_write_level_copying):
 * for both formats, both layouts, every data type each format stores and
 * each compression, a file assembled from copied and encoded tiles is byte
 * for byte the one written by encoding every tile, reads back the texels
 * written, and OpenImageIO's iinfo and idiff read it (the latter skipped
 * when openimageio-tools is absent).  The reference is the plain writer's
 * file, which test_texture checks against OpenImageIO and analytic values;
 * here the texels are also compared with what was written, converted to the
 * stored type by the reader. */
#define _POSIX_C_SOURCE 200809L
#include "paintbake/texture.h"
#include "test_util.h"
#include "texture_files.h"

#include <stdbool.h>
#include <stdint.h>
#include <sys/stat.h>

#ifndef PB_TEXTURE_TEST_DIR
#define PB_TEXTURE_TEST_DIR "."
#endif

enum { TILE = 16, CHANNELS = 4 };

static char *path_of(const char *name, pb_texture_format format)
{
    char *p = malloc(512);
    snprintf(p, 512, "%s/copy_%s.%s", PB_TEXTURE_TEST_DIR, name,
             format == PB_TEXTURE_EXR ? "exr" : "tx");
    return p;
}

static pb_texture_desc describe(const tf_layout *lc, pb_texture_format format, pb_texture_data data,
                                pb_texture_compression compression)
{
    static const char *const names[CHANNELS] = {"Cs.r", "Cs.g", "Cs.b", "coverage"};
    pb_texture_desc d;
    memset(&d, 0, sizeof d);
    d.format = format;
    d.layout = lc->layout;
    d.data = data;
    d.compression = compression;
    d.channel_count = CHANNELS;
    d.channel_names = names;
    d.tile_width = d.tile_height = TILE;
    d.level_count = lc->count;
    d.flags = PB_TEXTURE_WRITE_NO_SYNC;
    if (lc->layout == PB_TEXTURE_LAYOUT_MIPMAP) {
        d.width = lc->sizes[0].width;
        d.height = lc->sizes[0].height;
    } else {
        d.image_sizes = lc->sizes;
    }
    return d;
}

/* A tile changes between the versions when (tx + 2 ty + level) % 3 == 0:
 * every level has both kinds. */
static bool changed(uint32_t tx, uint32_t ty, size_t level)
{
    return (tx + 2 * ty + level) % 3 == 0;
}

/* Level j's texels of the old version (seed 1) or the new one: the old
 * ones with the changed tiles replaced (seed 2). */
static float *level_texels(const tf_layout *lc, size_t j, bool new_version)
{
    const pb_texture_size s = lc->sizes[j];
    float *p = malloc((size_t)s.width * s.height * CHANNELS * sizeof(float));
    for (uint32_t y = 0; y < s.height; y++)
        for (uint32_t x = 0; x < s.width; x++)
            for (uint32_t c = 0; c < CHANNELS; c++) {
                const size_t i = ((size_t)y * s.width + x) * CHANNELS + c;
                const bool fresh = new_version && changed(x / TILE, y / TILE, j);
                p[i] = tf_value(fresh ? 2u : 1u, i + 977 * j);
            }
    return p;
}

static pb_result write_plain(const char *path, const pb_texture_desc *d, const tf_layout *lc,
                             bool new_version)
{
    const float *levels[TF_MAX_LEVELS];
    for (size_t j = 0; j < lc->count; j++)
        levels[j] = level_texels(lc, j, new_version);
    pb_error err;
    pb_result r = pb_texture_write(path, d, levels, &err);
    if (r != PB_OK)
        fprintf(stderr, "  %s: %s\n", path, err.message);
    for (size_t j = 0; j < lc->count; j++)
        free((void *)levels[j]);
    return r;
}

/* The new version written with every unchanged tile copied from `old`:
 * the copied tiles' pixels are NaN (the writer must neither read nor
 * check them),
 * except on the last level of an OpenEXR mipmap, whose true texels the
 * writer filters its coarser levels from. */
static pb_result write_copying(const char *path, const pb_texture_desc *d, const tf_layout *lc,
                               pb_texture *old, bool copy_all)
{
    pb_texture_writer *w = NULL;
    pb_error err;
    pb_result r = pb_texture_writer_open(path, d, &w, &err);
    for (size_t j = 0; r == PB_OK && j < lc->count; j++) {
        const pb_texture_size s = lc->sizes[j];
        const uint32_t tx_n = (s.width + TILE - 1) / TILE, ty_n = (s.height + TILE - 1) / TILE;
        uint8_t *copy = calloc((size_t)tx_n * ty_n, 1);
        for (uint32_t ty = 0; ty < ty_n; ty++)
            for (uint32_t tx = 0; tx < tx_n; tx++)
                copy[(size_t)ty * tx_n + tx] = copy_all || !changed(tx, ty, j);
        float *p = level_texels(lc, j, !copy_all);
        const bool keep = d->format == PB_TEXTURE_EXR && lc->layout == PB_TEXTURE_LAYOUT_MIPMAP &&
                          j + 1 == lc->count;
        for (uint32_t y = 0; !keep && y < s.height; y++)
            for (uint32_t x = 0; x < s.width; x++)
                if (copy[(size_t)(y / TILE) * tx_n + x / TILE])
                    for (uint32_t c = 0; c < CHANNELS; c++)
                        p[((size_t)y * s.width + x) * CHANNELS + c] = NAN;
        r = pb_texture_writer_write_level_copying(w, p, (size_t)s.width * s.height * CHANNELS, old,
                                                  j, copy, &err);
        free(p);
        free(copy);
    }
    if (r == PB_OK)
        r = pb_texture_writer_finish(w, &err);
    if (r != PB_OK)
        fprintf(stderr, "  %s: %s (%s)\n", path, err.message, err.where);
    pb_texture_writer_close(w);
    return r;
}

/* Every level of `a` reads back equal to the same level of `b`. */
static bool same_texels(const char *a, const char *b)
{
    pb_texture *ta = NULL, *tb = NULL;
    bool same = pb_texture_open(a, NULL, &ta, NULL) == PB_OK &&
                pb_texture_open(b, NULL, &tb, NULL) == PB_OK;
    const pb_texture_info *ia = same ? pb_texture_get_info(ta) : NULL;
    for (size_t j = 0; same && j < ia->level_count; j++) {
        const size_t n = (size_t)ia->levels[j].width * ia->levels[j].height * CHANNELS;
        float *x = malloc(n * sizeof(float)), *y = malloc(n * sizeof(float));
        same = pb_texture_read_level(ta, j, x, n, NULL) == PB_OK &&
               pb_texture_read_level(tb, j, y, n, NULL) == PB_OK &&
               memcmp(x, y, n * sizeof(float)) == 0;
        free(x);
        free(y);
    }
    pb_texture_close(ta);
    pb_texture_close(tb);
    return same;
}

static bool oiio_tools(void)
{
    return system("idiff --help > /dev/null 2>&1") == 0 &&
           system("iinfo --help > /dev/null 2>&1") == 0;
}

/* iinfo -v reads the file whole, and idiff finds it equal to the reference. */
static void check_oiio(const char *copied, const char *reference)
{
    if (!oiio_tools())
        return;
    char cmd[2048];
    snprintf(cmd, sizeof cmd, "iinfo -v '%s' > /dev/null 2>&1", copied);
    PB_CHECK(system(cmd) == 0);
    snprintf(cmd, sizeof cmd, "idiff -a '%s' '%s' > /dev/null 2>&1", reference, copied);
    const int rc = system(cmd);
    PB_CHECK(rc == 0);
    if (rc != 0)
        fprintf(stderr, "  %s\n", cmd);
}

static void check_case(const char *name, const tf_layout *lc, pb_texture_format format,
                       pb_texture_data data, pb_texture_compression compression)
{
    const pb_texture_desc d = describe(lc, format, data, compression);
    char tag[128];
    snprintf(tag, sizeof tag, "%s_%d_%d", name, (int)data, (int)compression);
    char buf[160];
    snprintf(buf, sizeof buf, "%s_old", tag);
    char *old_path = path_of(buf, format);
    snprintf(buf, sizeof buf, "%s_whole", tag);
    char *whole_path = path_of(buf, format);
    snprintf(buf, sizeof buf, "%s_copied", tag);
    char *copied_path = path_of(buf, format);
    snprintf(buf, sizeof buf, "%s_all", tag);
    char *all_path = path_of(buf, format);
    PB_CHECK(write_plain(old_path, &d, lc, false) == PB_OK);
    PB_CHECK(write_plain(whole_path, &d, lc, true) == PB_OK);
    pb_texture *old = NULL;
    PB_CHECK(pb_texture_open(old_path, NULL, &old, NULL) == PB_OK);
    PB_CHECK(write_copying(copied_path, &d, lc, old, false) == PB_OK);
    PB_CHECK(write_copying(all_path, &d, lc, old, true) == PB_OK);
    pb_texture_close(old);
    PB_CHECK(tf_same_bytes(copied_path, whole_path));
    PB_CHECK(same_texels(copied_path, whole_path));
    PB_CHECK(tf_same_bytes(all_path, old_path));
    if (compression == PB_TEXTURE_COMPRESSION_ZIP) /* the tools start slowly */
        check_oiio(copied_path, whole_path);
    free(old_path);
    free(whole_path);
    free(copied_path);
    free(all_path);
}

PB_TEST(tiff_mipmap)
{
    tf_each_tiff_case("tiff_mip", &TF_MIPMAP, check_case);
}

PB_TEST(tiff_subimages)
{
    tf_each_tiff_case("tiff_sub", &TF_SUBIMAGES, check_case);
}

PB_TEST(exr_mipmap)
{
    tf_each_exr_case("exr_mip", &TF_MIPMAP, check_case);
}

PB_TEST(exr_subimages)
{
    tf_each_exr_case("exr_sub", &TF_SUBIMAGES, check_case);
}

/* A copy between files that store tiles differently is refused, naming
 * what differs, and nothing is written. */
PB_TEST(mismatch_refused)
{
    const pb_texture_desc half =
        describe(&TF_MIPMAP, PB_TEXTURE_TIFF, PB_TEXTURE_HALF, PB_TEXTURE_COMPRESSION_ZIP);
    const pb_texture_desc flt =
        describe(&TF_MIPMAP, PB_TEXTURE_TIFF, PB_TEXTURE_FLOAT, PB_TEXTURE_COMPRESSION_ZIP);
    char *old_path = path_of("mismatch_old", PB_TEXTURE_TIFF);
    char *new_path = path_of("mismatch_new", PB_TEXTURE_TIFF);
    remove(new_path);
    PB_CHECK(write_plain(old_path, &half, &TF_MIPMAP, false) == PB_OK);
    pb_texture *old = NULL;
    PB_CHECK(pb_texture_open(old_path, NULL, &old, NULL) == PB_OK);
    pb_texture_writer *w = NULL;
    pb_error err;
    PB_CHECK(pb_texture_writer_open(new_path, &flt, &w, &err) == PB_OK);
    float *p = level_texels(&TF_MIPMAP, 0, false);
    uint8_t copy[35];
    memset(copy, 1, sizeof copy);
    PB_CHECK(pb_texture_writer_write_level_copying(w, p, 100 * 70 * CHANNELS, old, 0, copy, &err) ==
             PB_ERR_INVALID_ARGUMENT);
    PB_CHECK_STR_CONTAINS(err.message, "the data type differs");
    pb_texture_writer_close(w);
    struct stat st;
    PB_CHECK(stat(new_path, &st) != 0);
    free(p);
    pb_texture_close(old);
    free(old_path);
    free(new_path);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
