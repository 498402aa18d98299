/* What a bake writes (run.h): each texture file, with its self-describing
 * metadata (the bake's version, subdiv, variable, layout, K and the file's
 * own quad table, so that a file can be read without the manifest), and the
 * manifest that lists them, written last.
 *
 * Design.  Both are functions of the plan only (and of the files' sizes on
 * disk, for the manifest), so that any thread may write any file and the
 * bytes do not depend on who wrote it.  Files are written without their
 * own fsync: the output directory is made durable at once before it is
 * swapped into place (output_dir.c). */
#define _GNU_SOURCE
#include "bake/bands.h"
#include "bake/copy.h"
#include "bake/coverage.h"
#include "bake/run.h"

#include "core/checked.h"

#include <errno.h>
#include <stdarg.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Whether the old file's metadata is `meta`, entry for entry. */
static int same_meta(const pb_texture *old, const pb_texture_meta *meta, size_t count)
{
    if (pb_texture_get_info(old)->meta_count != count)
        return 0;
    for (size_t i = 0; i < count; i++) {
        const pb_texture_meta *m = pb_texture_find_meta(old, meta[i].key);
        if (!m || m->type != meta[i].type ||
            (m->type == PB_TEXTURE_META_INT ? m->int_value != meta[i].int_value
                                            : strcmp(m->string_value, meta[i].string_value) != 0))
            return 0;
    }
    return 1;
}

/* Whether file `desc` at `path` is hard-linked from the old file of
 * `copy`: when every tile is copied and the metadata is the same, the new
 * file would be the old one byte for byte (nothing writes a bake's files
 * in place: the texture writer and the manifest replace files by rename,
 * and the old bake is removed once the new one is in place).  Where a
 * link cannot be made (another file system) the file is assembled tile by
 * tile instead. */
static int link_unchanged(const char *path, const pb_texture_desc *desc, const bake_copy_file *copy)
{
    return copy && copy->old && copy->unchanged &&
           same_meta(copy->old, desc->meta, desc->meta_count) && link(copy->old_path, path) == 0;
}

enum { FILE_META_COUNT = 12 };

/* Appends to out at *n (only measures when out is NULL). */
static void table_print(char *out, size_t cap, size_t *n, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
static void table_print(char *out, size_t cap, size_t *n, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    int wrote = vsnprintf(out ? out + *n : NULL, out ? cap - *n : 0, format, ap);
    va_end(ap);
    *n += wrote > 0 ? (size_t)wrote : 0;
}

/* File f's own quad table, [[ptex, face, quad, col, row], ...], into out
 * (cap bytes, NULL to measure); returns its length without the NUL.  It is
 * measured first and allocated to the byte: it is held while the file is
 * written, beside the texture layer's copies of it, and a file can hold
 * most of a subdiv's quads. */
static size_t quad_table(const bake_plan *b, const pb_bake_file *f, char *out, size_t cap)
{
    const bake_subdiv *bs = &b->subs[f->subdiv];
    size_t n = 0;
    table_print(out, cap, &n, "[");
    int first = 1;
    /* a per-quad file lists its own quad only (no scan of the subdiv) */
    const size_t q_begin = f->ptex != UINT32_MAX ? f->ptex : 0;
    const size_t q_end = f->ptex != UINT32_MAX ? (size_t)f->ptex + 1 : bs->quad_count;
    for (size_t q = q_begin; q < q_end; q++) {
        const bake_quad *bq = &bs->quads[q];
        if (bq->k != (int32_t)f->k)
            continue;
        uint32_t col = f->ptex != UINT32_MAX ? 0 : bq->slot % f->cols;
        uint32_t row = f->ptex != UINT32_MAX ? 0 : bq->slot / f->cols;
        table_print(out, cap, &n, "%s[%u,%u,%u,%u,%u]", first ? "" : ",", (unsigned)q,
                    (unsigned)bq->face, (unsigned)bq->quad, (unsigned)col, (unsigned)row);
        first = 0;
    }
    table_print(out, cap, &n, "]");
    return n;
}

/* File f's metadata into meta (FILE_META_COUNT entries); returns its quad
 * table, which meta points to (free it after), or NULL when out of memory. */
static char *file_meta(const bake_plan *b, const pb_bake_file *f, pb_texture_meta *meta_fixed)
{
    const bake_subdiv *bs = &b->subs[f->subdiv];
    const pb_scene_variable *var = &b->scene->variables[f->variable];
    const size_t size = quad_table(b, f, NULL, 0) + 1;
    char *table = malloc(size);
    if (!table)
        return NULL;
    quad_table(b, f, table, size);
    const char *sample = b->o.sample == PB_SAMPLE_VERTICES ? "vertices" : "centers";
    const pb_texture_meta meta[] = {
        {"bake_version", PB_TEXTURE_META_INT, NULL, PB_BAKE_MANIFEST_VERSION},
        {"subdiv", PB_TEXTURE_META_STRING, bs->sd->name, 0},
        {"variable", PB_TEXTURE_META_STRING, var->name, 0},
        {"sample", PB_TEXTURE_META_STRING, sample, 0},
        {"layout", PB_TEXTURE_META_STRING,
         b->o.layout == PB_BAKE_LAYOUT_ATLAS ? "atlas" : "perquad", 0},
        {"K", PB_TEXTURE_META_INT, NULL, (int32_t)f->k},
        {"quad_levels", PB_TEXTURE_META_INT, NULL, (int32_t)f->k + 1},
        {"quad_count", PB_TEXTURE_META_INT, NULL, (int32_t)f->quad_count},
        {"cols", PB_TEXTURE_META_INT, NULL, (int32_t)f->cols},
        {"rows", PB_TEXTURE_META_INT, NULL, (int32_t)f->rows},
        {"quads", PB_TEXTURE_META_STRING, table, 0},
        /* not recorded by the texture layer, and what a copy of a
         * compressed tile needs to know (copy.c) */
        {"zip_level", PB_TEXTURE_META_INT, NULL,
         b->o.zip_level ? b->o.zip_level : PB_TEXTURE_DEFAULT_ZIP_LEVEL},
    };
    _Static_assert(sizeof meta / sizeof meta[0] == FILE_META_COUNT, "the metadata's count");
    /* "layout" is a reserved key of the texture layer: store ours as bake_layout */
    memcpy(meta_fixed, meta, sizeof meta);
    meta_fixed[4].key = "bake_layout";
    return table;
}

/* File f's description into *desc, which points into meta_fixed
 * (FILE_META_COUNT entries) and the returned quad table (free it after;
 * NULL when out of memory). */
static char *file_desc(const bake_plan *b, const pb_bake_file *f, pb_texture_desc *desc,
                       pb_texture_meta *meta_fixed)
{
    const pb_scene_variable *var = &b->scene->variables[f->variable];
    char *table = file_meta(b, f, meta_fixed);
    memset(desc, 0, sizeof *desc);
    desc->format = b->o.format;
    desc->data = b->store_data;
    desc->compression = b->o.compression;
    desc->zip_level = b->o.zip_level;
    desc->flags = PB_TEXTURE_WRITE_NO_SYNC; /* one syncfs() before the swap: see output_dir.c */
    desc->channel_count = var->channels + 1;
    desc->channel_names = (const char *const *)b->channel_names[f->variable];
    desc->meta = meta_fixed;
    desc->meta_count = FILE_META_COUNT;
    desc->level_count = f->level_count;
    desc->tile_width = desc->tile_height = pb_bake_file_tile(b, f);
    if (b->o.sample == PB_SAMPLE_CENTERS) {
        desc->layout = PB_TEXTURE_LAYOUT_MIPMAP;
        desc->width = f->level_sizes[0].width;
        desc->height = f->level_sizes[0].height;
    } else {
        desc->layout = PB_TEXTURE_LAYOUT_SUBIMAGES;
        desc->image_sizes = f->level_sizes;
    }
    return table;
}

/* How a file is written: from its levels, or from tiles encoded apart
 * (or copied from the old file of `copy`) and its last level. */
typedef struct file_source {
    const float *const *levels;
    const bake_copy_file *copy;
    pb_texture_stored_tile_fn fetch;
    void *fetch_ctx;
} file_source;

static pb_result write_encoded(const char *path, const pb_texture_desc *desc,
                               const file_source *src, pb_error *err)
{
    pb_texture_writer *w = NULL;
    pb_result r = pb_texture_writer_open(path, desc, &w, err);
    for (size_t l = 0; r == PB_OK && l + 1 < desc->level_count; l++)
        r = pb_texture_writer_write_level_encoded(w, src->fetch, src->fetch_ctx, err);
    const pb_texture_size s =
        desc->layout == PB_TEXTURE_LAYOUT_MIPMAP
            ? pb_texture_level_size(desc->width, desc->height, desc->level_count - 1)
            : desc->image_sizes[desc->level_count - 1];
    if (r == PB_OK)
        r = pb_texture_writer_write_level(w, src->levels[desc->level_count - 1],
                                          (size_t)s.width * s.height * desc->channel_count, err);
    if (r == PB_OK)
        r = pb_texture_writer_finish(w, err);
    pb_texture_writer_close(w);
    return r;
}

static pb_result write_file(const bake_plan *b, const char *tmp_dir, const pb_bake_file *f,
                            const file_source *src, pb_error *err)
{
    pb_texture_desc desc;
    pb_texture_meta meta_fixed[FILE_META_COUNT];
    char *table = file_desc(b, f, &desc, meta_fixed);
    char *path = table ? pb_bake_format("%s/%s", tmp_dir, f->path) : NULL;
    pb_result r = PB_OK;
    if (!path)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    else if (!src->fetch)
        r = pb_texture_write(path, &desc, src->levels, err);
    else if (!link_unchanged(path, &desc, src->copy))
        r = write_encoded(path, &desc, src, err);
    free(path);
    free(table);
    return r;
}

pb_result pb_bake_write_texture(const bake_plan *b, const char *tmp_dir, const pb_bake_file *f,
                                const float *const *levels, pb_error *err)
{
    const file_source src = {levels, NULL, NULL, NULL};
    return write_file(b, tmp_dir, f, &src, err);
}

pb_result pb_bake_write_texture_encoded(const bake_plan *b, const char *tmp_dir,
                                        const pb_bake_file *f, pb_texture_stored_tile_fn fetch,
                                        void *ctx, const float *const *levels,
                                        const bake_copy_file *copy, pb_error *err)
{
    const file_source src = {levels, copy, fetch, ctx};
    return write_file(b, tmp_dir, f, &src, err);
}

pb_result pb_bake_file_encoder(const bake_plan *b, const char *tmp_dir, const pb_bake_file *f,
                               pb_texture_tile_encoder **out, pb_error *err)
{
    pb_texture_desc desc;
    pb_texture_meta meta_fixed[FILE_META_COUNT];
    char *table = file_desc(b, f, &desc, meta_fixed);
    char *path = table ? pb_bake_format("%s/%s", tmp_dir, f->path) : NULL;
    pb_result r = path ? pb_texture_tile_encoder_open(path, &desc, out, err)
                       : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    free(path);
    free(table);
    return r;
}

int pb_bake_link_old_quad(const bake_plan *b, const char *tmp_dir, const char *out_dir,
                          const pb_manifest *old, const pb_manifest_subdiv *os, size_t s,
                          uint32_t ptex)
{
    const bake_subdiv *bs = &b->subs[s];
    int ok = ptex < os->quad_count;
    for (size_t v = 0; ok && v < b->var_count; v++) {
        const pb_bake_file *f = &b->files[bs->quad_files[(size_t)ptex * b->var_count + v]];
        const uint32_t was = os->quad_files[(size_t)ptex * b->var_count + v];
        char *from =
            was < old->file_count ? pb_bake_format("%s/%s", out_dir, old->files[was].path) : NULL;
        char *to = pb_bake_format("%s/%s", tmp_dir, f->path);
        pb_texture_meta meta[FILE_META_COUNT];
        char *table = file_meta(b, f, meta);
        pb_texture *tex = NULL;
        ok = from && to && table && pb_texture_open(from, NULL, &tex, NULL) == PB_OK &&
             pb_bake_copy_stored_alike(b, f, tex) && same_meta(tex, meta, FILE_META_COUNT);
        pb_texture_close(tex);
        ok = ok && link(from, to) == 0;
        free(from);
        free(to);
        free(table);
    }
    return ok;
}

/* The manifest's row of quad q of subdiv bs: its slot and its files. */
static void manifest_quad(const bake_plan *b, const bake_subdiv *bs, size_t q,
                          pb_bake_manifest_quad *mq, size_t files[64])
{
    const bake_quad *bq = &bs->quads[q];
    memset(mq, 0, sizeof *mq);
    mq->ptex = (uint32_t)q;
    mq->face = bq->face;
    mq->quad = bq->quad;
    mq->k = bq->k;
    mq->hash = bq->hash;
    mq->files = files;
    mq->file_count = 0;
    if (bq->k < 0)
        return;
    const bake_group *g = pb_bake_quad_group(bs, bq);
    if (b->o.layout == PB_BAKE_LAYOUT_ATLAS) {
        mq->col = bq->slot % g->cols;
        mq->row = bq->slot / g->cols;
    }
    mq->file_count = b->var_count;
    for (size_t v = 0; v < b->var_count && v < 64; v++)
        files[v] = b->o.layout == PB_BAKE_LAYOUT_ATLAS ? g->file_index[v]
                                                       : bs->quad_files[q * b->var_count + v];
}

/* The end of subdiv s with its coverage table (none without `coverage`). */
static pb_result subdiv_end(const bake_plan *b, const bake_coverage *coverage, size_t s,
                            pb_bake_manifest_writer *mw, pb_error *err)
{
    if (!coverage)
        return pb_bake_manifest_subdiv_end(mw, NULL, err);
    bake_coverage_total *totals = pb_calloc_array(b->var_count ? b->var_count : 1, sizeof *totals);
    pb_result r =
        totals ? PB_OK : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    for (size_t v = 0; r == PB_OK && v < b->var_count; v++)
        r = pb_bake_cover_totals(coverage, b, s, v, &totals[v], err);
    if (r == PB_OK)
        r = pb_bake_manifest_subdiv_end(mw, totals, err);
    for (size_t v = 0; totals && v < b->var_count; v++) {
        free(totals[v].unreached);
        free(totals[v].quad_area);
        free(totals[v].quad_painted);
    }
    free(totals);
    return r;
}

pb_result pb_bake_write_manifest(const bake_plan *b, const bake_coverage *coverage,
                                 const char *tmp_dir, pb_bake_stats *stats, pb_error *err)
{
    /* the plan's file list with the sizes the files have on disk */
    pb_bake_file *files = pb_calloc_array(b->file_count ? b->file_count : 1, sizeof *files);
    if (!files)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    uint64_t bytes = 0, texels = 0;
    /* occluders are left out of the manifest: the subdiv index of a file
     * counts the subdivs that are baked */
    size_t *manifest_subdiv = pb_calloc_array(b->sub_count + 1, sizeof *manifest_subdiv);
    if (!manifest_subdiv) {
        free(files);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    for (size_t s = 0, n = 0; s < b->sub_count; s++)
        manifest_subdiv[s] = b->subs[s].sd->occluder_only ? SIZE_MAX : n++;
    for (size_t i = 0; i < b->file_count; i++) {
        pb_bake_file *f = &files[i];
        *f = b->files[i];
        f->subdiv = manifest_subdiv[f->subdiv];
        /* a size the manifest cannot know fails the bake: never a 0 written */
        char *full = pb_bake_format("%s/%s", tmp_dir, f->path);
        struct stat st;
        pb_result failed = PB_OK;
        if (full == NULL)
            failed = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        else if (stat(full, &st) != 0)
            failed = pb_error_set(err, PB_ERR_IO, f->path, 0,
                                  "cannot read the size of the written file: %s", strerror(errno));
        else
            f->bytes = (uint64_t)st.st_size;
        free(full);
        if (failed != PB_OK) {
            free(manifest_subdiv);
            free(files);
            return failed;
        }
        bytes += f->bytes;
        for (size_t l = 0; l < f->level_count; l++)
            texels += (uint64_t)f->level_sizes[l].width * f->level_sizes[l].height;
    }
    stats->file_count = b->file_count;
    stats->texels = texels;

    pb_bake_manifest_input in;
    memset(&in, 0, sizeof in);
    in.scene = b->scene;
    pb_bake_options stored = b->o; /* the manifest names the files' data type */
    stored.data = b->store_data;
    in.options = &stored;
    in.settings_hash = b->settings_hash;
    in.files = files;
    in.file_count = b->file_count;
    in.channel_names = (const char *const *const *)b->channel_names;
    char *manifest = pb_bake_format("%s/manifest.json", tmp_dir);
    if (!manifest) {
        free(files);
        free(manifest_subdiv);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    pb_bake_manifest_writer *mw = NULL;
    pb_result r = pb_bake_manifest_begin(manifest, &in, &mw, err);
    for (size_t s = 0; r == PB_OK && s < b->sub_count; s++) {
        const bake_subdiv *bs = &b->subs[s];
        if (bs->sd->occluder_only)
            continue;
        const pb_bake_manifest_pairs pairs = {
            bs->pair_hashes, bs->image_hashes, bs->pair_geometry,
            bs->tile_cols,   bs->tile_rows,    (const uint64_t *const *)bs->tile_hashes,
            PB_BAKE_TILE};
        r = pb_bake_manifest_subdiv_begin(mw, bs->sd, bs->quad_count, bs->mesh_hash, &pairs, err);
        for (size_t q = 0; r == PB_OK && q < bs->quad_count; q++) {
            pb_bake_manifest_quad mq;
            size_t quad_files[64];
            manifest_quad(b, bs, q, &mq, quad_files);
            r = pb_bake_manifest_quad_write(mw, &mq, err);
        }
        if (r == PB_OK)
            r = subdiv_end(b, coverage, s, mw, err);
    }
    uint64_t manifest_bytes = 0;
    if (r == PB_OK)
        r = pb_bake_manifest_finish(mw, &manifest_bytes, err);
    pb_bake_manifest_abort(mw);
    free(manifest);
    free(files);
    free(manifest_subdiv);
    if (r == PB_OK)
        stats->bytes = bytes + manifest_bytes;
    return r;
}
