/* Incremental reuse (run.h): quads whose input hash equals the previous
 * bake's are read back from the old files instead of being shaded.
 *
 * Design.  It runs on the calling thread, before the shader is built (a
 * bake whose every quad is reused never builds the live shader's depth
 * maps).  Each reused quad is read into a scratch and stored exactly as a
 * shaded one, so the rest of the bake does not know the difference.  One
 * old file is kept open per variable, with the levels already decoded: the
 * work list is sorted by K, so with an unchanged layout each old atlas is
 * opened and decoded once.  Any failure to read a quad back (a missing or
 * changed old file) is not an error: that quad is shaded instead. */
#define _GNU_SOURCE
#include "bake/run.h"

#include "core/checked.h"
#include "manifest/manifest.h"

#include <string.h>

typedef struct old_file_cache {
    size_t index; /* of the old file open, SIZE_MAX for none */
    pb_texture *tex;
    float *levels[PB_MAX_K + 1];
    uint32_t widths[PB_MAX_K + 1], heights[PB_MAX_K + 1];
} old_file_cache;

static void cache_reset(old_file_cache *c)
{
    for (uint32_t l = 0; l <= PB_MAX_K; l++) {
        free(c->levels[l]);
        c->levels[l] = NULL;
    }
    pb_texture_close(c->tex);
    c->tex = NULL;
    c->index = SIZE_MAX;
}

/* Reads the block of rate 2^j of an old quad into dst; 0 on any failure
 * (the quad is then shaded instead). */
static int read_old_block(const char *out_dir, pb_sample_mode sample, const pb_manifest *old,
                          old_file_cache *c, size_t file_index, uint32_t k, uint32_t col,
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

/* Whether every tile of `reads` of the pair's images is unchanged from the
 * old bake's. */
static int tiles_unchanged(const bake_plan *b, const bake_subdiv *bs, size_t pair,
                           const pb_manifest_pair *old, bake_reads reads)
{
    if (!old->has_tiles || old->geometry_hash != bs->pair_geometry[pair] ||
        old->tile_size != PB_BAKE_TILE || old->tile_cols != bs->tile_cols[pair] ||
        old->tile_rows != bs->tile_rows[pair])
        return 0;
    if (reads.tx0 > reads.tx1)
        return 1;
    for (size_t v = 0; v < b->var_count; v++) {
        const uint64_t *now = bs->tile_hashes[pair * b->var_count + v], *was = old->tiles[v];
        if (!now != !was)
            return 0;
        for (uint32_t ty = reads.ty0; now && ty <= reads.ty1; ty++)
            for (uint32_t tx = reads.tx0; tx <= reads.tx1; tx++)
                if (now[(size_t)ty * bs->tile_cols[pair] + tx] !=
                    was[(size_t)ty * bs->tile_cols[pair] + tx])
                    return 0;
    }
    return 1;
}

/* Whether quad `ptex` reads only what it read in the old bake: every pair
 * that sees it has the old geometry and the old tiles under its footprint
 * (footprint.c), and its hash, recomputed with the old hashes of those
 * pairs (as if their images had not changed at all), is the old quad's.
 * That hash also holds the settings, the mesh, K and the set of pairs
 * that see the quad, so any other change still re-shades it. */
static int reads_unchanged(const bake_plan *b, const bake_subdiv *bs, uint32_t ptex,
                           const pb_manifest_subdiv *os, uint64_t old_hash)
{
    const bake_quad *bq = &bs->quads[ptex];
    uint64_t seen = PB_BAKE_HASH_INIT;
    for (size_t pair = 0; pair < bs->pair_count; pair++) {
        const bake_reads rd = bs->reads[(size_t)ptex * bs->pair_count + pair];
        if (!rd.seen)
            continue;
        if (pair >= os->pair_count || !tiles_unchanged(b, bs, pair, &os->pairs[pair], rd))
            return 0;
        seen = pb_bake_hash_u64(seen, pair);
        seen = pb_bake_hash_u64(seen, os->pairs[pair].hash);
    }
    uint64_t h = pb_bake_hash_u64(b->settings_hash, bs->mesh_hash);
    h = pb_bake_hash_u64(h, (uint64_t)bq->k);
    h = pb_bake_hash_u64(h, ptex);
    h = pb_bake_hash_u64(h, seen);
    return h == old_hash;
}

pb_result pb_bake_reuse(bake_store *st, const char *out_dir, const pb_manifest *old,
                        bake_work *work, size_t *count, bake_progress *progress,
                        double *write_seconds, pb_error *err)
{
    const bake_plan *b = st->plan;
    quad_scratch qs;
    pb_result r = pb_bake_scratch_init(b, &qs, err);
    if (r != PB_OK)
        return r;
    old_file_cache *cache = pb_calloc_array(b->var_count, sizeof *cache);
    if (!cache) {
        pb_bake_scratch_free(&qs);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    for (size_t v = 0; v < b->var_count; v++)
        cache[v].index = SIZE_MAX;
    size_t kept = 0;
    for (size_t i = 0; i < *count && r == PB_OK; i++) {
        r = pb_bake_check_abort(progress, err);
        if (r != PB_OK)
            break;
        const bake_work w = work[i];
        const bake_subdiv *bs = &b->subs[w.subdiv];
        const bake_quad *bq = &bs->quads[w.ptex];
        const pb_manifest_subdiv *os = pb_manifest_find_subdiv(old, bs->sd->name);
        const pb_manifest_quad *oq = os && w.ptex < os->quad_count ? &os->quads[w.ptex] : NULL;
        int ok = oq && oq->k == bq->k && old->variable_count == b->var_count &&
                 (os->quad_hashes[w.ptex] == bq->hash ||
                  reads_unchanged(b, bs, w.ptex, os, os->quad_hashes[w.ptex]));
        const uint32_t *old_files = ok ? &os->quad_files[(size_t)w.ptex * b->var_count] : NULL;
        for (size_t v = 0; ok && v < b->var_count; v++) {
            const uint32_t stride = b->scene->variables[v].channels + 1;
            for (uint32_t j = 0; ok && j <= (uint32_t)bq->k; j++)
                ok = read_old_block(out_dir, b->o.sample, old, &cache[v], old_files[v],
                                    (uint32_t)bq->k, oq->col, oq->row, j, stride,
                                    pb_bake_scratch_block(&qs, v, j));
        }
        if (ok) {
            r = pb_bake_store_quad(st, w.subdiv, w.ptex, &qs, write_seconds, err);
            if (r != PB_OK)
                break;
            progress->stats.quads_reused++;
            atomic_fetch_add(&progress->quads_done, 1);
        } else {
            work[kept++] = w;
        }
    }
    for (size_t v = 0; v < b->var_count; v++)
        cache_reset(&cache[v]);
    free(cache);
    pb_bake_scratch_free(&qs);
    if (r == PB_OK)
        *count = kept;
    return r;
}
