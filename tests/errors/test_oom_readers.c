/* hardening.{exr,tiff}_*_out_of_memory_not_corrupt: a texture file or an
 * OpenEXR paint image read while memory runs out says "out of memory"
 * (PB_ERR_NO_MEMORY), never that the file is corrupt or truncated, which
 * would tell a user to delete a good bake, and never crashes.  OpenEXRCore
 * 3.1.5 goes on past some failed allocations of its header read and later
 * pb_oom_calls the chunks it could not index "corrupt values in data block
 * leader"; the readers ask Core's allocator (core/exr_io.h) whether an
 * allocation failed.  libtiff 4.5 crashes in a later directory read or
 * TIFFClose after two of its allocations fail; the TIFF reader escapes
 * from those (core/tiff_io.h), and a texture whose tile read ran out of
 * memory reads that tile again once memory is back (a broken handle is
 * opened anew).
 *
 * How: the program is linked with oom_alloc.c, whose malloc, calloc and
 * realloc take the place of the C library's for every caller in the
 * process, Core's included; the N-th call after `pb_oom_armed` is set
 * fails as an exhausted heap does.  Each case
 * reads a good file once per allocation of a clean read, that one failing,
 * in-process (so every allocation is tried, in well under a second): each
 * read must give the clean read's values or fail with PB_ERR_NO_MEMORY. */
#include "paintbake/image.h"
#include "paintbake/texture.h"

#include "oom_alloc.h"
#include "test_util.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* One read of the file: 0 and its values in `out` (of `count`), or its
 * result and message.  A texture tile whose read ran out of memory is
 * read again with every allocation served: it must then succeed (the
 * texture is still usable), and the first failure is what is returned. */
typedef pb_result (*read_fn)(const char *path, float *out, size_t count, pb_error *err);

static pb_result read_texture(const char *path, float *out, size_t count, pb_error *err)
{
    pb_texture *t = NULL;
    pb_result r = pb_texture_open(path, NULL, &t, err);
    size_t at = 0;
    const pb_texture_info *info = r == PB_OK ? pb_texture_get_info(t) : NULL;
    for (size_t l = 0; info && r == PB_OK && l < info->level_count; l++) {
        const pb_texture_level_info *li = &info->levels[l];
        size_t tile = (size_t)info->tile_width * info->tile_height * info->channel_count;
        for (uint32_t y = 0; r == PB_OK && y < li->tiles_y; y++)
            for (uint32_t x = 0; r == PB_OK && x < li->tiles_x && at + tile <= count; x++) {
                r = pb_texture_read_tile(t, l, x, y, out + at, tile, err);
                if (r == PB_ERR_NO_MEMORY) {
                    const int was_armed = pb_oom_armed;
                    pb_error again;
                    pb_oom_armed = 0;
                    PB_CHECK(pb_texture_read_tile(t, l, x, y, out + at, tile, &again) == PB_OK);
                    pb_oom_armed = was_armed;
                }
                at += tile;
            }
    }
    pb_texture_close(t);
    return r;
}

static pb_result read_image(const char *path, float *out, size_t count, pb_error *err)
{
    pb_image *img = NULL;
    pb_result r = pb_image_read(path, NULL, &img, err);
    if (r == PB_OK) {
        size_t n = (size_t)img->width * img->height * img->channels;
        memcpy(out, img->pixels, sizeof(float) * (n < count ? n : count));
    }
    pb_image_destroy(img);
    return r;
}

/* Fails each allocation of a clean read in turn. */
static void sweep(const char *path, read_fn read, size_t count)
{
    float *clean = calloc(count, sizeof(float)), *got = calloc(count, sizeof(float));
    pb_error err;
    pb_oom_armed = 1;
    pb_oom_calls = 0;
    pb_oom_fail_at = -1;
    PB_CHECK(read(path, clean, count, &err) == PB_OK);
    pb_oom_armed = 0;
    long total = pb_oom_calls, no_memory = 0;
    PB_CHECK(total > 10);
    for (long n = 1; n <= total; n++) {
        pb_error_clear(&err);
        memset(got, 0, sizeof(float) * count);
        pb_oom_calls = 0;
        pb_oom_fail_at = n;
        pb_oom_armed = 1;
        pb_result r = read(path, got, count, &err);
        pb_oom_armed = 0;
        if (r == PB_OK) {
            PB_CHECK(memcmp(got, clean, sizeof(float) * count) == 0);
            continue;
        }
        no_memory += r == PB_ERR_NO_MEMORY;
        if (r != PB_ERR_NO_MEMORY || strstr(err.message, "out of memory") == NULL ||
            strstr(err.message, "corrupt") != NULL) {
            fprintf(stderr, "allocation %ld of %ld: %s: %s%s%s\n", n, total, pb_result_string(r),
                    err.where, err.where[0] ? ": " : "", err.message);
            PB_CHECK(r == PB_ERR_NO_MEMORY);
            PB_CHECK_STR_CONTAINS(err.message, "out of memory");
        }
    }
    fprintf(stderr, "  %s: %ld allocations, %ld said out of memory\n", path, total, no_memory);
    PB_CHECK(no_memory > 0);
    free(clean);
    free(got);
}

static void write_texture(const char *path, pb_texture_format format, pb_texture_layout layout)
{
    enum { W = 96, H = 80, C = 3 };
    float *pixels = calloc((size_t)W * H * C, sizeof(float));
    for (size_t i = 0; i < (size_t)W * H * C; i++)
        pixels[i] = (float)(i % 251) / 251.0f;
    pb_texture_size sizes[2] = {{W, H}, {W / 2, H / 2}};
    pb_texture_desc d;
    memset(&d, 0, sizeof d);
    d.format = format;
    d.layout = layout;
    d.channel_count = C;
    d.tile_width = d.tile_height = 32;
    d.width = W;
    d.height = H;
    d.level_count = 2;
    d.image_sizes = layout == PB_TEXTURE_LAYOUT_SUBIMAGES ? sizes : NULL;
    pb_texture_writer *w = NULL;
    pb_error err;
    PB_CHECK(pb_texture_writer_open(path, &d, &w, &err) == PB_OK);
    for (size_t l = 0; w && l < 2; l++)
        PB_CHECK(pb_texture_writer_write_level(
                     w, pixels, (size_t)sizes[l].width * sizes[l].height * C, &err) == PB_OK);
    if (w)
        PB_CHECK(pb_texture_writer_finish(w, &err) == PB_OK);
    pb_texture_writer_close(w);
    free(pixels);
}

PB_TEST(exr_texture_mipmap_out_of_memory_not_corrupt)
{
    write_texture("oom_mipmap.exr", PB_TEXTURE_EXR, PB_TEXTURE_LAYOUT_MIPMAP);
    sweep("oom_mipmap.exr", read_texture, 20 * 32 * 32 * 3);
    remove("oom_mipmap.exr");
}

PB_TEST(exr_texture_subimages_out_of_memory_not_corrupt)
{
    write_texture("oom_subimages.exr", PB_TEXTURE_EXR, PB_TEXTURE_LAYOUT_SUBIMAGES);
    sweep("oom_subimages.exr", read_texture, 20 * 32 * 32 * 3);
    remove("oom_subimages.exr");
}

PB_TEST(tiff_texture_mipmap_out_of_memory_not_corrupt)
{
    write_texture("oom_mipmap.tx", PB_TEXTURE_TIFF, PB_TEXTURE_LAYOUT_MIPMAP);
    sweep("oom_mipmap.tx", read_texture, 20 * 32 * 32 * 3);
    remove("oom_mipmap.tx");
}

PB_TEST(tiff_texture_subimages_out_of_memory_not_corrupt)
{
    write_texture("oom_subimages.tx", PB_TEXTURE_TIFF, PB_TEXTURE_LAYOUT_SUBIMAGES);
    sweep("oom_subimages.tx", read_texture, 20 * 32 * 32 * 3);
    remove("oom_subimages.tx");
}

PB_TEST(exr_image_out_of_memory_not_corrupt)
{
    pb_image *img = NULL;
    pb_error err;
    PB_CHECK(pb_image_create(64, 48, 3, &img, &err) == PB_OK);
    for (size_t i = 0; img && i < 64 * 48 * 3; i++)
        img->pixels[i] = (float)(i % 97) / 97.0f;
    PB_CHECK(img && pb_image_write_exr("oom_paint.exr", img, 0, &err) == PB_OK);
    pb_image_destroy(img);
    sweep("oom_paint.exr", read_image, 64 * 48 * 3);
    remove("oom_paint.exr");
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
