/* What an incremental bake's atlas files take of the old bake's files
 * (copy.h): the tiles copied as stored, and the old texels decoded.
 *
 * Design.  A texture file is a function of its texels and settings
 * (docs/texture-files.md), so when an atlas keeps its quads in the same
 * slots and only some are shaded anew, a tile of a level of a variable's
 * file that no slot shaded anew at that level in that variable touches
 * holds exactly the old file's texels and its stored bytes can be copied
 * (pb_texture_read_stored_tile, into the file the bands assemble):
 * neither decoded from the old file nor compressed again.  So a stroke on
 * one variable leaves every other variable's files copied whole
 * (hard-linked: files.c), and the finer levels a stroke's footprint
 * misses copied too.  Only the tiles a fresh slot shares are decoded
 * (when their band is first used, bands.c), because the fresh quads are
 * written over their slots and the rest of such a tile must hold the old
 * texels when it is encoded, and the finest level's tiles under a quad
 * shaded in part, whose coverage is measured from its old texels read back
 * there.  The old file must store tiles as this bake does: its format,
 * data type, compression, channels, tile and level sizes are in the file
 * (a bake of an earlier build, whose atlases have 64 x 64 tiles where this
 * one writes the quads' block size, pb_bake_file_tile, is decoded, not
 * copied); the zip level is not (the texture layer does not record it), so the bake
 * writes it into its files' metadata and copies only from a file that
 * names the same one. */
#define _GNU_SOURCE
#include "bake/copy.h"

#include "core/checked.h"

#include <string.h>

pb_result pb_bake_copies_create(const bake_plan *plan, bake_copies **out, pb_error *err)
{
    bake_copies *c = calloc(1, sizeof *c);
    if (c)
        c->files = pb_calloc_array(plan->file_count + 1, sizeof *c->files);
    if (!c || !c->files) {
        free(c);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    c->count = plan->file_count;
    *out = c;
    return PB_OK;
}

void pb_bake_copy_cancel(bake_copies *c, size_t i)
{
    if (!c || i >= c->count)
        return;
    bake_copy_file *f = &c->files[i];
    pb_texture_close(f->old);
    free(f->old_path);
    for (size_t l = 0; l <= PB_MAX_K; l++)
        free(f->tiles[l]);
    memset(f, 0, sizeof *f);
}

void pb_bake_copies_destroy(bake_copies *c)
{
    for (size_t i = 0; c && i < c->count; i++)
        pb_bake_copy_cancel(c, i);
    if (c)
        free(c->files);
    free(c);
}

int pb_bake_copy_stored_alike(const bake_plan *b, const pb_bake_file *f, const pb_texture *old)
{
    const pb_texture_info *in = pb_texture_get_info(old);
    const pb_texture_compression want = b->o.compression == PB_TEXTURE_COMPRESSION_DEFAULT
                                            ? PB_TEXTURE_COMPRESSION_ZIP
                                            : b->o.compression;
    const int zip = b->o.zip_level ? b->o.zip_level : PB_TEXTURE_DEFAULT_ZIP_LEVEL;
    const pb_texture_meta *zip_meta = pb_texture_find_meta(old, "zip_level");
    if (in->format != b->o.format || in->data != b->store_data || in->compression != want ||
        in->version < PB_TEXTURE_CHECKSUMS_REQUIRED_VERSION ||
        in->channel_count != b->scene->variables[f->variable].channels + 1 ||
        in->tile_width != pb_bake_file_tile(b, f) || in->tile_height != in->tile_width ||
        in->supplied_level_count != f->level_count || !zip_meta ||
        zip_meta->type != PB_TEXTURE_META_INT || zip_meta->int_value != zip)
        return 0;
    for (uint32_t c = 0; c < in->channel_count; c++)
        if (strcmp(in->channel_names[c], b->channel_names[f->variable][c]) != 0)
            return 0;
    for (size_t l = 0; l < f->level_count; l++)
        if (in->levels[l].width != f->level_sizes[l].width ||
            in->levels[l].height != f->level_sizes[l].height)
            return 0;
    return 1;
}

/* Adds `mark` to the tiles (side `tile`) of a level of side-`bsz` blocks
 * that the slots with any bit of `bits` meet. */
static void mark_slots(const bake_group *gr, const uint16_t *slots, unsigned bits, uint32_t bsz,
                       uint32_t tile, uint32_t tiles_x, uint8_t mark, uint8_t *marks)
{
    for (uint32_t slot = 0; slot < gr->cols * gr->rows; slot++) {
        if (!(slots[slot] & bits))
            continue;
        const uint32_t x0 = slot % gr->cols * bsz, y0 = slot / gr->cols * bsz;
        for (uint32_t ty = y0 / tile; ty <= (y0 + bsz - 1) / tile; ty++)
            for (uint32_t tx = x0 / tile; tx <= (x0 + bsz - 1) / tile; tx++)
                marks[(size_t)ty * tiles_x + tx] |= mark;
    }
}

pb_result pb_bake_copy_decode_rows(pb_texture *old, size_t level, const uint8_t *tiles, uint32_t y0,
                                   uint32_t count, float *rows, pb_error *err)
{
    const pb_texture_info *in = pb_texture_get_info(old);
    const pb_texture_level_info *li = &in->levels[level];
    const uint32_t tw = in->tile_width, th = in->tile_height;
    const size_t nc = in->channel_count, tile_values = (size_t)tw * th * nc;
    if (!count)
        return PB_OK;
    float *tile = pb_calloc_array(tile_values, sizeof(float));
    if (!tile)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    pb_result r = PB_OK;
    for (uint32_t ty = y0 / th; r == PB_OK && ty <= (y0 + count - 1) / th; ty++)
        for (uint32_t tx = 0; r == PB_OK && tx < li->tiles_x; tx++) {
            if (tiles && !(tiles[(size_t)ty * li->tiles_x + tx] & BAKE_TILE_DECODE))
                continue;
            r = pb_texture_read_tile(old, level, tx, ty, tile, tile_values, err);
            const uint32_t x0 = tx * tw, w = li->width - x0 < tw ? li->width - x0 : tw;
            const uint32_t from = ty * th > y0 ? ty * th : y0;
            const uint32_t to = (ty + 1) * th < y0 + count ? (ty + 1) * th : y0 + count;
            for (uint32_t y = from; r == PB_OK && y < to; y++)
                memcpy(rows + (((size_t)y - y0) * li->width + x0) * nc,
                       tile + (size_t)(y - ty * th) * tw * nc, (size_t)w * nc * sizeof(float));
        }
    free(tile);
    return r;
}

/* Whether the old file has the channels and level sizes of file f. */
static int sized_alike(const bake_plan *b, const pb_bake_file *f, const pb_texture *old)
{
    const pb_texture_info *in = pb_texture_get_info(old);
    if (in->channel_count != b->scene->variables[f->variable].channels + 1 ||
        in->supplied_level_count != f->level_count)
        return 0;
    for (size_t l = 0; l < f->level_count; l++)
        if (in->levels[l].width != f->level_sizes[l].width ||
            in->levels[l].height != f->level_sizes[l].height)
            return 0;
    return 1;
}

int pb_bake_copy_prepare(bake_copies *c, const bake_plan *b, const pb_bake_file *f,
                         size_t file_index, const char *old_path, const bake_group *gr,
                         const uint16_t *slots)
{
    if (!c || file_index >= c->count || f->level_count != gr->k + 1)
        return 0;
    bake_copy_file *cf = &c->files[file_index];
    pb_bake_copy_cancel(c, file_index);
    if (pb_texture_open(old_path, NULL, &cf->old, NULL) != PB_OK)
        return 0;
    cf->old_path = strdup(old_path);
    int ok = cf->old_path && sized_alike(b, f, cf->old);
    if (ok && !pb_bake_copy_stored_alike(b, f, cf->old))
        return 1;                                  /* decoded whole, copied nowhere */
    const uint32_t side = pb_bake_file_tile(b, f); /* the old file's too: stored alike */
    cf->unchanged = 1;
    for (uint32_t j = 0; ok && j <= gr->k; j++) {
        const size_t l = gr->k - j;
        const pb_texture_level_info *li = &pb_texture_get_info(cf->old)->levels[l];
        const size_t tiles = (size_t)li->tiles_x * li->tiles_y;
        const uint32_t bsz = pb_bake_block_size(j, b->o.sample);
        uint8_t *marks = pb_calloc_array(tiles ? tiles : 1, 1);
        ok = marks != NULL;
        if (ok) {
            mark_slots(gr, slots, 1u << j, bsz, side, li->tiles_x, BAKE_TILE_DECODE, marks);
            for (size_t i = 0; i < tiles; i++) {
                cf->unchanged &= !marks[i];
                marks[i] = marks[i] ? BAKE_TILE_DECODE : BAKE_TILE_COPY;
            }
            if (j == gr->k)
                mark_slots(gr, slots, BAKE_SLOT_READ, bsz, side, li->tiles_x, BAKE_TILE_DECODE,
                           marks);
        }
        cf->tiles[l] = marks;
    }
    if (!ok)
        pb_bake_copy_cancel(c, file_index);
    return ok;
}
