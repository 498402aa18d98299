/* Incremental reuse (run.h): what the previous bake holds of a quad is
 * read back from the old files instead of being shaded.
 *
 * Design.  The decision is made per (quad, variable) and per level
 * (pb_bake_reusable_parts states the rule): a variable added shades only that
 * variable, a paint change only the variable painted, and of it only the
 * coarse levels whose footprints reach the change, a higher --max-res
 * only the new finer levels.  A quad the old bake gives whole is stored
 * here; the others go on to the shade stage with what the old bake gives
 * of them (bake_partial), so it shades only the rest.  It runs before the
 * shader is built (a bake whose every quad is
 * reused never builds the live shader's depth maps).  Where an atlas
 * group of the new bake holds exactly the quads of the old atlas of that
 * K in the same slots (a touch-up changes neither K nor the quad set),
 * its old files are taken into the new atlas's bands, once per file (the
 * tiles no re-shaded quad meets copied as stored, the others decoded when
 * their band is first used: copy.h, bands.h), and only the re-shaded
 * quads are written over them (one group per job of the worker pool: each
 * writes only its own bands).  Otherwise each
 * reused quad is read into a scratch and stored exactly as a shaded one,
 * so the rest of the bake does not know the difference; a quad reused in
 * part has its old levels put into its atlas slot, or, in the per-quad
 * layout, read by the shader from the old quad's own files.  One old file
 * is kept open per variable, with the levels already decoded: the work
 * list is sorted by K, so with an unchanged layout each old atlas is
 * opened and decoded once.  Any failure to read a quad back (a missing or
 * changed old file) is not an error: that variable of the quad is shaded
 * instead.  What the old bake gives each quad is evaluated once, on the
 * worker pool, before anything is read (reuse_parts_create): the whole
 * groups, the links and the quad-by-quad reuse (on the calling thread)
 * all read that one bake_partial.  Reuse from other directories (the shards of a merge) is
 * in reuse_sources.c. */
#define _GNU_SOURCE
#include "bake/bands.h"
#include "bake/copy.h"
#include "bake/coverage.h"
#include "bake/run.h"

#include "core/checked.h"
#include "core/struct_size.h"
#include "manifest/manifest.h"

#include <string.h>

struct bake_old_cache {
    size_t index; /* of the old file open, SIZE_MAX for none */
    pb_texture *tex;
    float *levels[PB_MAX_K + 1];
    uint32_t widths[PB_MAX_K + 1], heights[PB_MAX_K + 1];
};

static void cache_reset(bake_old_cache *c)
{
    for (uint32_t l = 0; l <= PB_MAX_K; l++) {
        free(c->levels[l]);
        c->levels[l] = NULL;
    }
    pb_texture_close(c->tex);
    c->tex = NULL;
    c->index = SIZE_MAX;
}

bake_old_cache *pb_bake_old_cache_create(size_t var_count)
{
    bake_old_cache *cache = pb_calloc_array(var_count ? var_count : 1, sizeof *cache);
    for (size_t v = 0; cache && v < var_count; v++)
        cache[v].index = SIZE_MAX;
    return cache;
}

void pb_bake_old_cache_destroy(bake_old_cache *cache, size_t var_count)
{
    for (size_t v = 0; cache && v < var_count; v++)
        cache_reset(&cache[v]);
    free(cache);
}

/* Reads the block of rate 2^j of an old quad into dst; 0 on any failure
 * (the quad is then shaded instead). */
static int read_old_block(const char *out_dir, pb_sample_mode sample, const pb_manifest *old,
                          bake_old_cache *c, size_t file_index, uint32_t k, uint32_t col,
                          uint32_t row, uint32_t j, uint32_t stride, float *dst)
{
    if (file_index >= old->file_count)
        return 0;
    if (c->index != file_index) {
        cache_reset(c);
        char *path = pb_bake_format("%s/%s", out_dir, old->files[file_index].path);
        if (!path)
            return 0;
        pb_result r = pb_texture_open(path, NULL, &c->tex, NULL);
        free(path);
        if (r != PB_OK)
            return 0;
        c->index = file_index;
    }
    const pb_texture_info *info = pb_texture_get_info(c->tex);
    uint32_t l = k - j;
    if (info->channel_count != stride || l >= info->supplied_level_count || l > PB_MAX_K)
        return 0;
    if (!c->levels[l]) {
        size_t n;
        if (!pb_mul_size((size_t)info->levels[l].width * info->levels[l].height, stride, &n))
            return 0;
        c->levels[l] = pb_calloc_array(n ? n : 1, sizeof(float));
        if (!c->levels[l] || pb_texture_read_level(c->tex, l, c->levels[l], n, NULL) != PB_OK) {
            free(c->levels[l]);
            c->levels[l] = NULL;
            return 0;
        }
        c->widths[l] = info->levels[l].width;
        c->heights[l] = info->levels[l].height;
    }
    const size_t bsz = pb_bake_block_size(j, sample);
    if ((size_t)(col + 1) * bsz > c->widths[l] || (size_t)(row + 1) * bsz > c->heights[l])
        return 0;
    for (size_t y = 0; y < bsz; y++)
        memcpy(dst + y * bsz * stride,
               c->levels[l] + ((row * bsz + y) * c->widths[l] + col * bsz) * stride,
               bsz * stride * sizeof(float));
    return 1;
}

uint64_t pb_bake_read_old_parts(const bake_plan *b, const bake_old *old, bake_old_cache *cache,
                                const bake_partial *pt, quad_scratch *qs)
{
    uint64_t read = pt->reused;
    for (size_t v = 0; v < b->var_count && v < 64; v++) {
        if (!(read >> v & 1u))
            continue;
        const uint32_t stride = b->scene->variables[v].channels + 1;
        const uint32_t file = pt->old_files[old->var_map[v]];
        for (uint32_t j = pb_bake_partial_from(pt, v); j < pt->old_levels && (read >> v & 1u); j++)
            if (!read_old_block(old->dir, b->o.sample, old->manifest, &cache[v], file, pt->old_k,
                                pt->col, pt->row, j, stride, pb_bake_scratch_block(qs, v, j)))
                read &= ~(1ull << v);
    }
    return read;
}

/* ---- the rule --------------------------------------------------------------- */

pb_result pb_bake_old_init(bake_old *old, const bake_plan *b, const char *dir,
                           const pb_manifest *manifest, pb_error *err)
{
    old->dir = dir;
    old->manifest = manifest;
    old->var_map = pb_calloc_array(b->var_count ? b->var_count : 1, sizeof *old->var_map);
    if (!old->var_map)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    for (size_t v = 0; v < b->var_count; v++) {
        const pb_scene_variable *var = &b->scene->variables[v];
        const char *space = var->colorspace == PB_COLORSPACE_SRGB ? "srgb" : "linear";
        old->var_map[v] = SIZE_MAX;
        for (size_t o = 0; o < manifest->variable_count && old->var_map[v] == SIZE_MAX; o++) {
            const pb_manifest_variable *was = &manifest->variables[o];
            int same = was->name && strcmp(was->name, var->name) == 0 &&
                       was->channels == var->channels && was->colorspace &&
                       strcmp(was->colorspace, space) == 0;
            for (uint32_t c = 0; same && c < var->channels; c++)
                same = was->default_value[c] == var->default_value[c];
            if (same)
                old->var_map[v] = o;
        }
    }
    return PB_OK;
}

void pb_bake_old_free(bake_old *old)
{
    free(old->var_map);
    old->var_map = NULL;
}

/* Whether every tile of `reads` of the pair's image of variable v (old
 * variable ov) is unchanged from the old bake's. */
static int tiles_unchanged(const bake_plan *b, const bake_subdiv *bs, size_t pair,
                           const pb_manifest_pair *old, bake_reads reads, size_t v, size_t ov)
{
    if (reads.tx0 > reads.tx1)
        return 1;
    const uint64_t *now = bs->tile_hashes[pair * b->var_count + v], *was = old->tiles[ov];
    if (!now != !was)
        return 0;
    for (uint32_t ty = reads.ty0; now && ty <= reads.ty1; ty++)
        for (uint32_t tx = reads.tx0; tx <= reads.tx1; tx++)
            if (now[(size_t)ty * bs->tile_cols[pair] + tx] !=
                was[(size_t)ty * bs->tile_cols[pair] + tx])
                return 0;
    return 1;
}

/* The first level (rate 2^j) whose lookups in the pair's image of v read
 * only old tiles (the boxes shrink with j); PB_MAX_K + 1 when the finest
 * box reads a changed one or the tiles cannot be compared.  What the pair
 * paints must be the old too: its geometry hash holds every variable's
 * image sizes, channels and masks. */
static uint32_t first_unchanged_level(const bake_plan *b, const bake_subdiv *bs, size_t pair,
                                      const pb_manifest_pair *old, bake_reads reads, size_t v,
                                      size_t ov)
{
    if (!old->has_tiles || old->geometry_hash != bs->pair_geometry[pair] ||
        old->tile_size != PB_BAKE_TILE || old->tile_cols != bs->tile_cols[pair] ||
        old->tile_rows != bs->tile_rows[pair])
        return PB_MAX_K + 1;
    for (uint32_t j = 0; j < PB_BAKE_READ_LEVELS; j++)
        if (tiles_unchanged(b, bs, pair, old, pb_bake_reads_level(reads, j), v, ov))
            return j;
    return PB_MAX_K + 1;
}

/* The first level from which variable v of quad `ptex` reads only what it
 * read in the old bake (PB_MAX_K + 1: none), given that the quad's hash is
 * the old one (the settings, mesh, K and every pair that sees it, with its
 * pose, camera and occluders): the old variable is the same (var_map) and
 * each pair that sees the quad has the old image or, by regions, the old
 * tiles under the level's footprint (footprint.c). */
static uint32_t variable_unchanged_from(const bake_plan *b, const bake_old *old,
                                        const bake_subdiv *bs, uint32_t ptex,
                                        const pb_manifest_subdiv *os, size_t v, int by_regions)
{
    const size_t ov = old->var_map[v];
    if (ov == SIZE_MAX)
        return PB_MAX_K + 1;
    uint32_t from = 0;
    for (size_t pair = 0; pair < bs->pair_count && from <= PB_MAX_K; pair++) {
        const bake_reads rd = bs->reads[(size_t)ptex * bs->pair_count + pair];
        if (!rd.seen)
            continue;
        const pb_manifest_pair *was = pair < os->pair_count ? &os->pairs[pair] : NULL;
        if (!was)
            return PB_MAX_K + 1;
        if (was->image_hashes && was->image_hashes[ov] == bs->image_hashes[pair * b->var_count + v])
            continue;
        const uint32_t j =
            by_regions ? first_unchanged_level(b, bs, pair, was, rd, v, ov) : PB_MAX_K + 1;
        from = j > from ? j : from;
    }
    return from;
}

/* The rule.  The quad's hash, computed at the old K, must be the old
 * one: it holds the settings other than the variables, the mesh, K and the
 * view hash of every pair that sees the quad.  Level j is shaded the same
 * whatever K (rate 2^j, its own footprint), so the old quad gives levels
 * 0 .. min(old K, K).  Then each variable is checked on its own
 * (variable_unchanged_from; by_regions: allowing changed images away from
 * a level's footprint): a paint change that only the coarse levels' wide
 * lookups reach leaves the finer levels to the old bake.  A manifest of an
 * earlier build recorded the hash of everything, all variables included:
 * when that matches, every variable is reused.  pt->old_files is the old
 * quad's row of files. */
uint64_t pb_bake_reusable_parts(const bake_plan *b, const bake_old *old, const bake_subdiv *bs,
                                uint32_t ptex, int by_regions, bake_partial *pt)
{
    memset(pt, 0, sizeof *pt);
    const bake_quad *bq = &bs->quads[ptex];
    const pb_manifest_subdiv *os = pb_manifest_find_subdiv(old->manifest, bs->sd->name);
    const pb_manifest_quad *oq = os && ptex < os->quad_count ? &os->quads[ptex] : NULL;
    if (!oq || !os->quad_hashes || oq->k < 0 || bq->k < 0 || b->var_count > 64)
        return 0;
    const uint32_t k = (uint32_t)oq->k;
    const uint32_t levels = (oq->k < bq->k ? k : (uint32_t)bq->k) + 1;
    const uint64_t was = os->quad_hashes[ptex];
    uint64_t reused = 0;
    if (was == (oq->k == bq->k ? bq->hash
                               : pb_bake_hash_quad(b->quad_settings_hash, bs->mesh_hash, k, ptex,
                                                   bq->view_seen_hash))) {
        for (size_t v = 0; v < b->var_count; v++) {
            const uint32_t from = variable_unchanged_from(b, old, bs, ptex, os, v, by_regions);
            if (from < levels) {
                reused |= 1ull << v;
                pb_bake_partial_set_from(pt, v, from);
            }
        }
    } else if (old->manifest->variable_count == b->var_count &&
               was == pb_bake_hash_quad(b->settings_hash, bs->mesh_hash, k, ptex, bq->seen_hash)) {
        for (size_t v = 0; v < b->var_count; v++)
            if (old->var_map[v] == v)
                reused |= 1ull << v;
    }
    pt->reused = reused;
    pt->old_k = k;
    pt->old_levels = levels;
    pt->col = oq->col;
    pt->row = oq->row;
    pt->old_files = &os->quad_files[(size_t)ptex * old->manifest->variable_count];
    return reused;
}

int pb_bake_partial_whole(const bake_plan *b, const bake_quad *bq, const bake_partial *pt)
{
    return pt->reused == pb_bake_all_variables(b) && pt->old_levels == (uint32_t)bq->k + 1 &&
           !(pt->from[0] | pt->from[1] | pt->from[2] | pt->from[3]);
}

size_t pb_bake_count_reusable(const bake_plan *b, const pb_manifest *manifest)
{
    bake_old old;
    if (!manifest || pb_bake_old_init(&old, b, NULL, manifest, NULL) != PB_OK)
        return 0;
    size_t n = 0;
    for (size_t i = 0; i < b->work_count; i++) {
        const bake_subdiv *bs = &b->subs[b->work[i].subdiv];
        bake_partial pt;
        pb_bake_reusable_parts(b, &old, bs, b->work[i].ptex, 1, &pt);
        n += pb_bake_partial_whole(b, &bs->quads[b->work[i].ptex], &pt);
    }
    pb_bake_old_free(&old);
    return n;
}

/* ---- whole atlas groups ---------------------------------------------------- */

/* Whether the whole-group reuse takes quad q of `bs` (parts: the subdiv's,
 * by ptex): the old bake gives all of it, each variable in the old bake's
 * position (take_old_group decodes the old files by position). */
static int group_takes(const bake_plan *b, const bake_old *from, const bake_subdiv *bs,
                       const bake_partial *parts, size_t q)
{
    for (size_t v = 0; v < b->var_count; v++)
        if (from->var_map[v] != v)
            return 0;
    return pb_bake_partial_whole(b, &bs->quads[q], &parts[q]);
}

/* The slots of group gr for the tile copy of variable v's file
 * (pb_bake_copy_prepare, copy.h): per slot, the levels at which its quad
 * is shaded in v, and with `measured` (the coverage is measured from each
 * stored quad) BAKE_SLOT_READ for a quad shaded in some variable, whose
 * finest level is read back from the store. */
static void shaded_slots(const bake_plan *b, const bake_old *from, const bake_subdiv *bs,
                         const bake_partial *parts, const bake_group *gr, size_t v, int measured,
                         uint16_t *slots)
{
    memset(slots, 0, (size_t)gr->cols * gr->rows * sizeof *slots);
    for (size_t q = 0; q < bs->quad_count; q++) {
        const bake_quad *bq = &bs->quads[q];
        if (bq->k != (int32_t)gr->k || group_takes(b, from, bs, parts, q))
            continue;
        unsigned bits = measured ? BAKE_SLOT_READ : 0u;
        for (uint32_t j = 0; j <= gr->k; j++)
            if (!pb_bake_partial_takes(&parts[q], v, j))
                bits |= 1u << j;
        slots[bq->slot] = (uint16_t)bits;
    }
}

/* The coverage of the quads of group gr that the whole-group reuse takes
 * (takes[slot]: ptex + 1, 0 for none), measured from the old files'
 * finest levels (copies[v]: variable v's) as pb_bake_store_quad measures
 * a quad it stores: a slot row at a time, each variable's rows decoded
 * (the level's width by one block) and each quad's blocks put into a
 * scratch.  For an old bake without per-quad coverage records only; a
 * finest block smaller than a tile decodes the tile once per slot row it
 * holds. */
static pb_result measure_taken(bake_store *st, size_t s, const bake_group *gr,
                               const uint32_t *takes, const bake_copy_file *const *copies,
                               pb_error *err)
{
    const bake_plan *b = st->plan;
    const uint32_t bsz = pb_bake_block_size(gr->k, b->o.sample), width = gr->cols * bsz;
    quad_scratch qs;
    pb_result r = pb_bake_scratch_init(b, &qs, err);
    float **rows = r == PB_OK ? pb_calloc_array(b->var_count + 1, sizeof *rows) : NULL;
    if (r == PB_OK && !rows)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    for (size_t v = 0; r == PB_OK && v < b->var_count; v++)
        if (!(rows[v] = pb_calloc_array((size_t)width * bsz,
                                        (b->scene->variables[v].channels + 1) * sizeof(float))))
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    for (uint32_t row = 0; r == PB_OK && row < gr->rows; row++) {
        int any = 0;
        for (uint32_t col = 0; col < gr->cols; col++)
            any |= takes[row * gr->cols + col] != 0;
        for (size_t v = 0; any && r == PB_OK && v < b->var_count; v++)
            r = pb_bake_copy_decode_rows(copies[v]->old, 0, NULL, row * bsz, bsz, rows[v], err);
        for (uint32_t col = 0; any && r == PB_OK && col < gr->cols; col++) {
            const uint32_t q = takes[row * gr->cols + col];
            for (size_t v = 0; q && v < b->var_count; v++) {
                const size_t stride = b->scene->variables[v].channels + 1;
                float *block = pb_bake_scratch_block(&qs, v, gr->k);
                for (uint32_t y = 0; y < bsz; y++)
                    memcpy(block + (size_t)y * bsz * stride,
                           rows[v] + ((size_t)y * width + (size_t)col * bsz) * stride,
                           bsz * stride * sizeof(float));
            }
            if (q)
                r = pb_bake_cover_quad(st->coverage, b, s, q - 1, &qs, err);
        }
    }
    for (size_t v = 0; rows && v < b->var_count; v++)
        free(rows[v]);
    free(rows);
    pb_bake_scratch_free(&qs);
    return r;
}

/* The old files of group gr's variables are taken into its bands
 * (copy.h, bands.h), every variable's or none: 1 when done; 0 leaves the
 * bands and copies as they were (an old file that cannot be read or does
 * not fit); an error only when out of memory undoing it. */
static pb_result take_old_files(bake_store *st, const bake_old *from, const bake_partial *parts,
                                size_t s, const bake_group *gr, size_t first, int *took,
                                pb_error *err)
{
    const bake_plan *b = st->plan;
    const pb_manifest *old = from->manifest;
    const bake_subdiv *bs = &b->subs[s];
    const pb_manifest_subdiv *os = pb_manifest_find_subdiv(old, bs->sd->name);
    bake_bands *bands = st->groups[s][bs->group_of_k[gr->k]].bands;
    /* per variable, the slots shaded anew at some level: the old files'
     * other tiles are copied (copy.h) */
    uint16_t *slots = pb_calloc_array((size_t)gr->cols * gr->rows + 1, sizeof *slots);
    int ok = slots != NULL;
    for (size_t v = 0; ok && v < b->var_count; v++) {
        const uint32_t file = os->quad_files[first * b->var_count + v];
        char *path = file < old->file_count
                         ? pb_bake_format("%s/%s", from->dir, old->files[file].path)
                         : NULL;
        shaded_slots(b, from, bs, parts, gr, v, st->coverage != NULL, slots);
        ok = path && pb_bake_copy_prepare(st->copies, b, &b->files[gr->file_index[v]],
                                          gr->file_index[v], path, gr, slots);
        free(path);
    }
    free(slots);
    for (size_t v = 0; ok && v < b->var_count; v++)
        ok = pb_bake_bands_take_old(bands, v, &st->copies->files[gr->file_index[v]], NULL) == PB_OK;
    *took = ok;
    pb_result r = PB_OK;
    for (size_t v = 0; !ok && v < b->var_count; v++) {
        pb_bake_copy_cancel(st->copies, gr->file_index[v]);
        if (r == PB_OK)
            r = pb_bake_bands_take_old(bands, v, NULL, err);
    }
    return r;
}

/* Atlas group g of subdiv s, when the old bake's atlas of that K held
 * exactly the group's quads in the same slots (same K, same ptex set) and
 * some of them are reusable: the old files are taken into the group's
 * bands (take_old_files: their tiles copied, or decoded where a fresh quad
 * needs them), once per file, instead of quad by quad; the reusable quads
 * are marked in `taken` (indexed by ptex) and stored, *count of them.  The
 * others are shaded over their slots later.  A mismatch or an old file
 * that cannot be read leaves the group to the quad-by-quad reuse; an error
 * once a quad is stored fails the bake. */
static pb_result take_old_group(bake_store *st, const bake_old *from, const bake_partial *parts,
                                size_t s, size_t g, uint8_t *taken, size_t *count, pb_error *err)
{
    *count = 0;
    const bake_plan *b = st->plan;
    const pb_manifest *old = from->manifest;
    const bake_subdiv *bs = &b->subs[s];
    const bake_group *gr = &bs->groups[g];
    const pb_manifest_subdiv *os = pb_manifest_find_subdiv(old, bs->sd->name);
    if (!os || os->quad_count != bs->quad_count || old->variable_count != b->var_count)
        return PB_OK;
    size_t old_count = 0, reusable = 0, first = SIZE_MAX;
    for (size_t q = 0; q < os->quad_count; q++)
        old_count += os->quads[q].k == (int32_t)gr->k;
    for (size_t q = 0; q < bs->quad_count && old_count == gr->count; q++) {
        const bake_quad *bq = &bs->quads[q];
        if (bq->k != (int32_t)gr->k)
            continue;
        const pb_manifest_quad *oq = &os->quads[q];
        if (oq->k != bq->k || oq->col != bq->slot % gr->cols || oq->row != bq->slot / gr->cols)
            return PB_OK;
        first = first == SIZE_MAX ? q : first;
        for (size_t v = 0; v < b->var_count; v++)
            if (os->quad_files[q * b->var_count + v] != os->quad_files[first * b->var_count + v])
                return PB_OK;
        reusable += (size_t)group_takes(b, from, bs, parts, q);
    }
    if (old_count != gr->count || first == SIZE_MAX || reusable == 0)
        return PB_OK;
    int took = 0;
    pb_result r = take_old_files(st, from, parts, s, gr, first, &took, err);
    if (r != PB_OK || !took)
        return r;
    bake_atlas_group *ag = &st->groups[s][g];
    /* the coverage of a reused quad from the old records, else measured
     * from the old files' finest levels */
    const int old_cover = st->coverage && pb_bake_cover_old_available(os, b->var_count);
    uint32_t *takes = pb_calloc_array((size_t)gr->cols * gr->rows + 1, sizeof *takes);
    const bake_copy_file **copies = pb_calloc_array(b->var_count + 1, sizeof(bake_copy_file *));
    if (!takes || !copies)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    for (size_t q = 0; r == PB_OK && q < bs->quad_count; q++)
        if (bs->quads[q].k == (int32_t)gr->k && group_takes(b, from, bs, parts, q))
            takes[bs->quads[q].slot] = (uint32_t)q + 1;
    for (size_t v = 0; r == PB_OK && v < b->var_count; v++)
        copies[v] = &st->copies->files[gr->file_index[v]];
    if (r == PB_OK && st->coverage && !old_cover)
        r = measure_taken(st, s, gr, takes, copies, err);
    for (size_t q = 0; r == PB_OK && q < bs->quad_count; q++) {
        if (bs->quads[q].k != (int32_t)gr->k || !takes[bs->quads[q].slot])
            continue;
        if (old_cover)
            pb_bake_cover_from_old(st->coverage, b, s, (uint32_t)q, os);
        taken[q] = 1;
        ++*count;
        r = pb_bake_bands_store_old(ag->bands, st->tmp_dir, q, err);
        if (atomic_fetch_sub(&ag->remaining, 1) == 1)
            atomic_store(&ag->complete, 1);
    }
    free(takes);
    free(copies);
    return r;
}

typedef struct groups_job {
    bake_store *st;
    const bake_old *old;
    bake_partial *const *parts; /* per subdiv, by ptex */
    bake_work *groups;          /* (subdiv, group) */
    uint8_t **taken;            /* per subdiv, by ptex */
    uint8_t **decoded;          /* per subdiv, by group: its old levels are in the store */
    bake_progress *progress;
    atomic_size_t reused;
} groups_job;

/* Job i: group groups[i]; each writes only its own atlas bands and its
 * own quads' bytes of `taken` and `decoded`. */
static pb_result take_one_group(void *ctx, unsigned worker, size_t i, pb_error *err)
{
    (void)worker;
    groups_job *job = ctx;
    const bake_work sg = job->groups[i];
    size_t n = 0;
    pb_result r = take_old_group(job->st, job->old, job->parts[sg.subdiv], sg.subdiv, sg.ptex,
                                 job->taken[sg.subdiv], &n, err);
    job->decoded[sg.subdiv][sg.ptex] = n > 0;
    atomic_fetch_add(&job->reused, n);
    atomic_fetch_add(&job->progress->quads_done, n);
    return r;
}

/* The pool of the reuse stage's parallel phases: `count` jobs on the
 * plan's threads, monitored by the bake's progress. */
static pb_result run_reuse_jobs(const bake_plan *b, size_t count, pb_parallel_job_fn fn, void *ctx,
                                bake_progress *progress, pb_error *err)
{
    if (!count)
        return PB_OK;
    pb_parallel pool = {0};
    pool.count = count;
    pool.thread_count = pb_parallel_worker_count(count, b->o.thread_count);
    pool.job = fn;
    pool.ctx = ctx;
    pool.monitor = pb_bake_monitor;
    pool.monitor_ctx = progress;
    pool.period = pb_bake_monitor_period(progress);
    pool.name = "bake";
    pb_bake_phase_begin(progress, PB_BAKE_STAGE_REUSE);
    return pb_parallel_run(&pool, NULL, err);
}

/* take_old_group for every atlas group, on the plan's threads (decoding
 * the old files is most of a touch-up's reuse); fills `taken` and
 * `decoded`. */
static pb_result take_old_groups(bake_store *st, const bake_old *old, bake_partial *const *parts,
                                 uint8_t **taken, uint8_t **decoded, bake_progress *progress,
                                 pb_error *err)
{
    const bake_plan *b = st->plan;
    size_t total = 0;
    for (size_t s = 0; s < b->sub_count; s++) {
        taken[s] = pb_calloc_array(b->subs[s].quad_count + 1, 1);
        decoded[s] = pb_calloc_array(PB_MAX_K + 1, 1);
        if (!taken[s] || !decoded[s])
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        total += b->subs[s].group_count;
    }
    if (!st->copies && pb_bake_copies_create(b, &st->copies, err) != PB_OK)
        return PB_ERR_NO_MEMORY;
    groups_job job = {st,    old,     parts,    pb_calloc_array(total + 1, sizeof(bake_work)),
                      taken, decoded, progress, 0};
    if (!job.groups)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    atomic_init(&job.reused, 0);
    size_t n = 0;
    for (size_t s = 0; s < b->sub_count; s++)
        for (size_t g = 0; g < b->subs[s].group_count; g++)
            job.groups[n++] = (bake_work){(uint32_t)s, (uint32_t)g};
    pb_result r = run_reuse_jobs(b, n, take_one_group, &job, progress, err);
    progress->stats.quads_reused += atomic_load(&job.reused);
    free(job.groups);
    return r;
}

/* Per subdiv arrays of the atlas reuse (NULL entries allowed). */
static void free_rows(uint8_t **rows, size_t n)
{
    for (size_t s = 0; rows && s < n; s++)
        free(rows[s]);
    free(rows);
}

/* ---- what the old bake gives each quad, once ------------------------------ */

enum { PARTS_PER_JOB = 64 }; /* quads */

typedef struct parts_job {
    const bake_plan *b;
    const bake_old *old;
    const bake_work *work;
    size_t count;
    bake_partial **parts;
} parts_job;

/* Job i: the quads i * PARTS_PER_JOB .. of the work list, each its own
 * entry of `parts`. */
static pb_result evaluate_parts(void *ctx, unsigned worker, size_t i, pb_error *err)
{
    (void)worker, (void)err;
    const parts_job *job = ctx;
    const size_t begin = i * PARTS_PER_JOB;
    const size_t end = job->count - begin < PARTS_PER_JOB ? job->count : begin + PARTS_PER_JOB;
    for (size_t n = begin; n < end; n++) {
        const bake_work w = job->work[n];
        pb_bake_reusable_parts(job->b, job->old, &job->b->subs[w.subdiv], w.ptex, 1,
                               &job->parts[w.subdiv][w.ptex]);
    }
    return PB_OK;
}

/* What the old bake gives each quad of work[0 .. count) (the plan's whole
 * list: every quad with surface), evaluated once, on the plan's threads,
 * for the whole reuse stage: (*out)[subdiv][ptex], nothing for a hole.
 * Freed with free_parts, even on failure. */
static pb_result reuse_parts_create(const bake_plan *b, const bake_old *old, const bake_work *work,
                                    size_t count, bake_progress *progress, bake_partial ***out,
                                    pb_error *err)
{
    size_t total = 0;
    for (size_t s = 0; s < b->sub_count; s++)
        total += b->subs[s].quad_count;
    bake_partial **parts = pb_calloc_array(b->sub_count + 1, sizeof(bake_partial *));
    *out = parts;
    if (parts)
        parts[0] = pb_calloc_array(total + 1, sizeof **parts);
    if (!parts || !parts[0])
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    for (size_t s = 1; s < b->sub_count; s++)
        parts[s] = parts[s - 1] + b->subs[s - 1].quad_count;
    parts_job job = {b, old, work, count, parts};
    return run_reuse_jobs(b, (count + PARTS_PER_JOB - 1) / PARTS_PER_JOB, evaluate_parts, &job,
                          progress, err);
}

static void free_parts(bake_partial **parts)
{
    if (parts)
        free(parts[0]);
    free(parts);
}

/* ---- the quads, one by one -------------------------------------------------- */

/* Per-quad layout: a quad the old bake gives whole, whose old files are the
 * ones this bake would write, is linked from them, its coverage figures
 * taken from the old manifest (copy.h). */
static int link_old_quad(bake_store *st, const bake_old *old, const bake_partial *parts,
                         bake_work w)
{
    const bake_plan *b = st->plan;
    const bake_subdiv *bs = &b->subs[w.subdiv];
    const pb_manifest_subdiv *os = pb_manifest_find_subdiv(old->manifest, bs->sd->name);
    if (!os || os->quad_count != bs->quad_count || old->manifest->variable_count != b->var_count ||
        !group_takes(b, old, bs, parts, w.ptex) ||
        (st->coverage && !pb_bake_cover_old_available(os, b->var_count)) ||
        !pb_bake_link_old_quad(b, st->tmp_dir, old->dir, old->manifest, os, w.subdiv, w.ptex))
        return 0;
    if (st->coverage)
        pb_bake_cover_from_old(st->coverage, b, w.subdiv, w.ptex, os);
    return 1;
}

pb_result pb_bake_reuse(bake_store *st, const bake_old *old, bake_work *work, bake_partial *partial,
                        size_t *count, bake_progress *progress, double *write_seconds,
                        pb_error *err)
{
    const bake_plan *b = st->plan;
    const int atlas = b->o.layout == PB_BAKE_LAYOUT_ATLAS;
    /* per subdiv, by ptex: the quads taken with their whole atlas group;
     * by group: the groups whose old files are in the store's bands */
    uint8_t **taken = pb_calloc_array(b->sub_count ? b->sub_count : 1, sizeof *taken);
    uint8_t **decoded = pb_calloc_array(b->sub_count ? b->sub_count : 1, sizeof *decoded);
    bake_partial **parts = NULL;
    pb_result r = taken && decoded
                      ? reuse_parts_create(b, old, work, *count, progress, &parts, err)
                      : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    if (r == PB_OK && atlas)
        r = take_old_groups(st, old, parts, taken, decoded, progress, err);
    quad_scratch qs;
    memset(&qs, 0, sizeof qs);
    if (r == PB_OK)
        r = pb_bake_scratch_init(b, &qs, err);
    bake_old_cache *cache = r == PB_OK ? pb_bake_old_cache_create(b->var_count) : NULL;
    if (r == PB_OK && !cache)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    size_t kept = 0;
    for (size_t i = 0; i < *count && r == PB_OK; i++) {
        r = pb_bake_check_abort(progress, err);
        if (r != PB_OK)
            break;
        const bake_work w = work[i];
        const bake_subdiv *bs = &b->subs[w.subdiv];
        const bake_quad *bq = &bs->quads[w.ptex];
        if (atlas && taken[w.subdiv][w.ptex])
            continue; /* stored with its group */
        if (!atlas && link_old_quad(st, old, parts[w.subdiv], w)) {
            progress->stats.quads_reused++;
            atomic_fetch_add(&progress->quads_done, 1);
            continue;
        }
        bake_partial pt = parts[w.subdiv][w.ptex];
        /* in a decoded group the old levels are in the store already; in
         * the per-quad layout the shader reads a partial quad's */
        const int in_store = atlas && decoded[w.subdiv][bs->group_of_k[bq->k]];
        if (pt.reused && (pb_bake_partial_whole(b, bq, &pt) || (atlas && !in_store)))
            pt.reused = pb_bake_read_old_parts(b, old, cache, &pt, &qs);
        if (pt.reused && pb_bake_partial_whole(b, bq, &pt)) {
            r = pb_bake_store_quad(st, w.subdiv, w.ptex, &qs, write_seconds, err);
            progress->stats.quads_reused++;
            atomic_fetch_add(&progress->quads_done, 1);
            continue;
        }
        if (pt.reused && atlas && !in_store)
            r = pb_bake_atlas_partial(st, w.subdiv, w.ptex, &qs, &pt, pt.reused, 1, err);
        partial[kept] = pt;
        work[kept++] = w;
    }
    pb_bake_old_cache_destroy(cache, b->var_count);
    pb_bake_scratch_free(&qs);
    free_parts(parts);
    free_rows(taken, b->sub_count);
    free_rows(decoded, b->sub_count);
    if (r == PB_OK)
        *count = kept;
    return r;
}

/* ---- counting only -------------------------------------------------------- */

pb_result pb_bake_plan_reuse_count(const pb_scene *scene, const pb_bake_options *options,
                                   const char *out_dir, size_t *out_shaded, size_t *out_reused,
                                   pb_error *err)
{
    pb_error_clear(err);
    if (!scene || !out_dir || !out_dir[0] || !out_shaded || !out_reused)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_bake_plan_reuse_count: NULL argument or empty directory");
    *out_shaded = *out_reused = 0;
    if (PB_CHECK_OPTIONS(options, pb_bake_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    pb_bake_options o;
    pb_result r = pb_bake_resolve_options(scene, options, &o, err);
    bake_plan *b = NULL;
    if (r == PB_OK)
        r = pb_bake_plan_create(scene, &o, &b, err);
    if (r == PB_OK)
        r = pb_bake_plan_rates(b, NULL, NULL, 0.0, err);
    if (r == PB_OK)
        r = pb_bake_plan_layout(b, err);
    char *path = r == PB_OK ? pb_bake_format("%s/manifest.json", out_dir) : NULL;
    if (r == PB_OK && !path)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    pb_manifest *old = NULL;
    if (r == PB_OK && pb_manifest_read(path, PB_MANIFEST_LENIENT, &old, NULL) != PB_OK)
        old = NULL; /* no previous bake: everything is shaded */
    if (r == PB_OK) {
        *out_reused = pb_bake_count_reusable(b, old);
        *out_shaded = b->work_count - *out_reused;
    }
    pb_manifest_destroy(old);
    free(path);
    pb_bake_plan_destroy(b);
    return r;
}
