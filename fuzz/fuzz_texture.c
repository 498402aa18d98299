/* Fuzz target: the baked-texture reader (tiled mipmapped TIFF and OpenEXR
 * written by src/texture/).
 *
 * pb_texture_open() takes a path, so the bytes go to a scratch file; it is
 * opened under small limits (levels up to 1024 x 1024, 1 MiB of metadata)
 * and, when it opens, the info is walked (levels, channel names, metadata)
 * and tiles are read from every level (at most 64 tiles in all, each at
 * most 2^20 floats), so mutations reach the tile decoding and conversion as
 * well as the structure checks.  A read must fail or fill its tile; it must
 * never crash.  Seeds (fuzz/corpus/fuzz_texture/) are small textures of
 * each format, layout, data type and compression, written by
 * pb_texture_write(). */
#include "fuzz_target.h"

#include <paintbake/texture.h>

#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = pb_fuzz_write("texture", data, size);
    pb_texture_open_options options = {0};
    options.max_width = 1024;
    options.max_height = 1024;
    options.max_metadata_bytes = 1u << 20;
    pb_texture *tex = NULL;
    pb_error err;
    pb_result r = pb_texture_open(path, &options, &tex, &err);
    pb_fuzz_note("texture", r, &err);
    if (r != PB_OK) {
        if (tex)
            abort(); /* the contract: *out is NULL on failure */
        return 0;
    }
    const pb_texture_info *info = pb_texture_get_info(tex);
    volatile size_t sink = 0;
    for (uint32_t c = 0; c < info->channel_count; c++)
        sink += strlen(info->channel_names[c]);
    for (size_t m = 0; m < info->meta_count; m++)
        if (pb_texture_find_meta(tex, info->meta[m].key) == NULL)
            abort();
    size_t tile = (size_t)info->tile_width * info->tile_height * info->channel_count;
    float *out = tile && tile <= (1u << 20) ? malloc(tile * sizeof(float)) : NULL;
    size_t budget = 64;
    for (size_t level = 0; out && level < info->level_count && budget; level++) {
        const pb_texture_level_info *lv = &info->levels[level];
        for (uint32_t ty = 0; ty < lv->tiles_y && budget; ty++)
            for (uint32_t tx = 0; tx < lv->tiles_x && budget; tx++, budget--)
                /* floats, then the file's own type (every other tile: the
                 * compact cache's read, another decode path for OpenEXR) */
                if (pb_texture_read_tile(tex, level, tx, ty, out, tile, &err) != PB_OK ||
                    ((tx + ty) % 2 == 1 &&
                     pb_texture_read_tile_native(tex, level, tx, ty, out, tile * sizeof(float),
                                                 &err) != PB_OK))
                    budget = budget > 4 ? budget - 4 : 1; /* keep going, but less */
    }
    /* Out of range must be an error. */
    if (out && pb_texture_read_tile(tex, info->level_count, 0, 0, out, tile, &err) == PB_OK)
        abort();
    (void)sink;
    free(out);
    pb_texture_close(tex);
    return 0;
}
