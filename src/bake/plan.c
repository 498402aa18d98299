/* The plan of a bake (plan.h): what is decided before anything is shaded.
 *
 * Design.  The plan is built in three steps that pb_bake_run calls between
 * its progress reports: the setup (channel names, the input hashes, the
 * quads of every subdiv), the rates (each quad's K from the resolution
 * probe, and its input hash, in parallel: each job writes only its own
 * quad), and the layout (quads grouped by (subdiv, K), given slots in
 * increasing ptex order, the file list with its names and level sizes, and
 * the work list sorted largest K first for load balance).  Everything here
 * is a function of the scene and the options only, never of the thread
 * count or of timing, so the files and the manifest come out the same for
 * any thread count.  Once built, the plan is only read. */
#define _GNU_SOURCE
#include "bake/plan.h"

#include "bake/run.h"
#include "bake/shard.h"
#include "core/checked.h"

#include <stdlib.h>
#include <string.h>

_Static_assert((1u << PB_MAX_K) == PB_MAX_DICE_RATE, "K covers the dicing rates");

/* ---- options -------------------------------------------------------------- */

pb_result pb_bake_resolve_options(const pb_scene *scene, const pb_bake_options *in,
                                  pb_bake_options *o, pb_error *err)
{
    if (in)
        *o = *in;
    else
        memset(o, 0, sizeof *o);
    if (o->max_resolution == 0)
        o->max_resolution = scene->options.max_resolution ? scene->options.max_resolution : 256;
    if (o->max_resolution > PB_MAX_DICE_RATE || (o->max_resolution & (o->max_resolution - 1)))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "bake: max resolution %u is not a power of two in 1..%u",
                            (unsigned)o->max_resolution, (unsigned)PB_MAX_DICE_RATE);
    if (o->probe_rate == 0)
        o->probe_rate = PB_BAKE_DEFAULT_PROBE_RATE;
    if (o->probe_rate > 64)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "bake: probe rate %u is out of range 1..64", (unsigned)o->probe_rate);
    if (o->thread_count == 0)
        o->thread_count = 1;
    if (o->thread_count > 1024)
        o->thread_count = 1024;
    if (!(o->progress_interval > 0.0))
        o->progress_interval = 0.1;
    if (o->layout != PB_BAKE_LAYOUT_ATLAS && o->layout != PB_BAKE_LAYOUT_PERQUAD)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "bake: unknown layout %d",
                            (int)o->layout);
    if (o->format != PB_TEXTURE_TIFF && o->format != PB_TEXTURE_EXR)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "bake: unknown format %d",
                            (int)o->format);
    if (o->sample != PB_SAMPLE_CENTERS && o->sample != PB_SAMPLE_VERTICES)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "bake: unknown sample mode %d",
                            (int)o->sample);
    if (o->data > PB_TEXTURE_UINT16)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "bake: unknown data type %d",
                            (int)o->data);
    if (o->format == PB_TEXTURE_EXR &&
        (o->data == PB_TEXTURE_UINT8 || o->data == PB_TEXTURE_UINT16))
        return pb_error_set(err, PB_ERR_UNSUPPORTED, NULL, 0,
                            "bake: OpenEXR has no 8- or 16-bit integer channels: use half or "
                            "float, or the TIFF format");
    if (!o->pattern)
        o->pattern = PB_BAKE_DEFAULT_PATTERN;
    if (o->zip_level < 0 || o->zip_level > 9)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "bake: zip level %d is out of range 1..9 (0 = default)", o->zip_level);
    if (o->shard_count == 0)
        o->shard_index = 0;
    else if (o->shard_index >= o->shard_count)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "bake: shard %u of %u: shards are numbered 0 to %u",
                            (unsigned)o->shard_index, (unsigned)o->shard_count,
                            (unsigned)o->shard_count - 1);
    if (o->source_count && !o->source_dirs)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "bake: NULL source_dirs");
    return PB_OK;
}

/* ---- channel names -------------------------------------------------------- */

static pb_result make_channel_names(bake_plan *b, pb_error *err)
{
    static const char *const suffix[4] = {"r", "g", "b", "a"};
    b->channel_names = pb_calloc_array(b->var_count, sizeof *b->channel_names);
    if (!b->channel_names)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    for (size_t v = 0; v < b->var_count; v++) {
        const pb_scene_variable *var = &b->scene->variables[v];
        if (strlen(var->name) + 4 > PB_TEXTURE_MAX_CHANNEL_NAME)
            return pb_error_set(err, PB_ERR_LIMIT, NULL, 0,
                                "bake: variable name '%s' is too long for texture channel names "
                                "(at most %d characters)",
                                var->name, PB_TEXTURE_MAX_CHANNEL_NAME - 4);
        char **names = pb_calloc_array(var->channels + 1, sizeof *names);
        if (!names)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        b->channel_names[v] = names;
        for (uint32_t c = 0; c < var->channels; c++)
            names[c] = var->channels == 1 ? pb_bake_format("%s", var->name)
                                          : pb_bake_format("%s.%s", var->name, suffix[c]);
        names[var->channels] = pb_bake_format("%s.cov", var->name);
        for (uint32_t c = 0; c <= var->channels; c++)
            if (!names[c])
                return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    return PB_OK;
}

/* ---- files ---------------------------------------------------------------- */

static pb_bake_file *add_file(bake_plan *b, pb_error *err)
{
    if (b->file_count == b->file_capacity) {
        size_t cap = b->file_capacity ? b->file_capacity * 2 : 16;
        pb_bake_file *f = pb_realloc_array(b->files, cap, sizeof *f);
        if (!f) {
            pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory (file list)");
            return NULL;
        }
        b->files = f;
        b->file_capacity = cap;
    }
    pb_bake_file *f = &b->files[b->file_count++];
    memset(f, 0, sizeof *f);
    return f;
}

/* The advice for a pattern that names two files alike: only the
 * placeholders it lacks (a file needs {subdiv}, {var} and {face} with
 * {quad}, or {ptex}). */
static const char *missing_placeholders(const char *pattern, char *out, size_t size)
{
    bool var = strstr(pattern, "{var}"), subdiv = strstr(pattern, "{subdiv}");
    bool face = strstr(pattern, "{face}"), quad = strstr(pattern, "{quad}");
    bool quad_named = strstr(pattern, "{ptex}") || (face && quad);
    if (var && subdiv && quad_named)
        return "its placeholders expand to the same text here";
    const char *per_quad = quad_named ? ""
                           : face     ? "{quad} (or {ptex} for {face})"
                           : quad     ? "{face} (or {ptex} for {quad})"
                                      : "{face} and {quad}, or {ptex}";
    snprintf(out, size, "add %s%s%s%s%s", var ? "" : "{var}", !var && !subdiv ? ", " : "",
             subdiv ? "" : "{subdiv}", (!var || !subdiv) && !quad_named ? ", " : "", per_quad);
    return out;
}

/* Expands the per-quad pattern. */
static char *expand_pattern(const bake_plan *b, const char *subdiv, const char *var, uint32_t face,
                            uint32_t quad, uint32_t ptex, pb_error *err)
{
    char out[2048];
    size_t n = 0;
    const char *p = b->o.pattern;
    while (*p) {
        char piece[160];
        const char *add = piece;
        if (*p == '{') {
            const char *end = strchr(p, '}');
            size_t len = end ? (size_t)(end - p - 1) : 0;
            if (!end) {
                pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                             "bake: pattern '%s': unterminated '{'", b->o.pattern);
                return NULL;
            }
            if (len == 6 && !strncmp(p + 1, "subdiv", 6))
                add = subdiv;
            else if (len == 3 && !strncmp(p + 1, "var", 3))
                add = var;
            else if (len == 4 && !strncmp(p + 1, "face", 4))
                snprintf(piece, sizeof piece, "%u", (unsigned)face);
            else if (len == 4 && !strncmp(p + 1, "quad", 4))
                snprintf(piece, sizeof piece, "%u", (unsigned)quad);
            else if (len == 4 && !strncmp(p + 1, "ptex", 4))
                snprintf(piece, sizeof piece, "%u", (unsigned)ptex);
            else if (len == 3 && !strncmp(p + 1, "ext", 3))
                add = b->ext;
            else {
                pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                             "bake: pattern '%s': unknown placeholder '{%.*s}' (known: {subdiv} "
                             "{var} {face} {quad} {ptex} {ext})",
                             b->o.pattern, (int)len, p + 1);
                return NULL;
            }
            p = end + 1;
        } else {
            piece[0] = *p++;
            piece[1] = '\0';
        }
        size_t len = strlen(add);
        if (n + len + 1 > sizeof out) {
            pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                         "bake: pattern gives a too long name");
            return NULL;
        }
        memcpy(out + n, add, len);
        n += len;
    }
    out[n] = '\0';
    /* relative, no empty or ".." components, not the manifest */
    int bad = n == 0 || out[0] == '/' || out[n - 1] == '/' || strcmp(out, "manifest.json") == 0;
    for (const char *c = out; !bad && *c;) {
        const char *e = strchr(c, '/');
        size_t len = e ? (size_t)(e - c) : strlen(c);
        if (len == 0 || (len == 2 && c[0] == '.' && c[1] == '.') || (len == 1 && c[0] == '.'))
            bad = 1;
        c = e ? e + 1 : c + len;
    }
    if (bad) {
        pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                     "bake: pattern '%s' gives '%s': names must be relative paths without "
                     "'.', '..' or empty components",
                     b->o.pattern, out);
        return NULL;
    }
    char *name = pb_bake_format("%s", out);
    if (!name) /* the caller returns err's code: it must not be left PB_OK */
        pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    return name;
}

static int compare_paths(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static pb_result plan_files(bake_plan *b, pb_error *err)
{
    for (size_t s = 0; s < b->sub_count; s++) {
        bake_subdiv *bs = &b->subs[s];
        if (b->o.layout == PB_BAKE_LAYOUT_ATLAS) {
            for (size_t g = 0; g < bs->group_count; g++) {
                bake_group *gr = &bs->groups[g];
                for (size_t v = 0; v < b->var_count; v++) {
                    pb_bake_file *f = add_file(b, err);
                    if (!f)
                        return PB_ERR_NO_MEMORY;
                    f->path = pb_bake_format("%s/%s.k%u.%s", bs->sd->name,
                                             b->scene->variables[v].name, (unsigned)gr->k, b->ext);
                    if (!f->path)
                        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
                    f->subdiv = s;
                    f->variable = v;
                    f->k = gr->k;
                    f->group = g;
                    f->ptex = UINT32_MAX;
                    f->quad_count = gr->count;
                    f->cols = gr->cols;
                    f->rows = gr->rows;
                    gr->file_index[v] = b->file_count - 1;
                }
            }
        } else {
            bs->quad_files = pb_calloc_array(bs->quad_count * b->var_count, sizeof(size_t));
            if (!bs->quad_files)
                return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
            for (size_t q = 0; q < bs->quad_count; q++) {
                const bake_quad *bq = &bs->quads[q];
                for (size_t v = 0; v < b->var_count; v++) {
                    if (bq->k < 0) {
                        bs->quad_files[q * b->var_count + v] = SIZE_MAX;
                        continue;
                    }
                    pb_bake_file *f = add_file(b, err);
                    if (!f)
                        return PB_ERR_NO_MEMORY;
                    f->path = expand_pattern(b, bs->sd->name, b->scene->variables[v].name, bq->face,
                                             bq->quad, (uint32_t)q, err);
                    if (!f->path)
                        return err ? err->code : PB_ERR_INVALID_ARGUMENT;
                    f->subdiv = s;
                    f->variable = v;
                    f->k = (uint32_t)bq->k;
                    f->group = (uint32_t)bs->group_of_k[bq->k];
                    f->ptex = (uint32_t)q;
                    f->quad_count = 1;
                    f->cols = f->rows = 1;
                    bs->quad_files[q * b->var_count + v] = b->file_count - 1;
                }
            }
        }
    }
    /* every file distinct (a pattern without {var}, say) */
    char **sorted = pb_calloc_array(b->file_count ? b->file_count : 1, sizeof *sorted);
    if (!sorted)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    for (size_t i = 0; i < b->file_count; i++)
        sorted[i] = b->files[i].path;
    qsort(sorted, b->file_count, sizeof *sorted, compare_paths);
    pb_result r = PB_OK;
    for (size_t i = 1; i < b->file_count; i++)
        if (strcmp(sorted[i - 1], sorted[i]) == 0) {
            char missing[128];
            r = pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                             "bake: pattern '%s' gives the same file '%s' twice: %s", b->o.pattern,
                             sorted[i],
                             missing_placeholders(b->o.pattern, missing, sizeof missing));
            break;
        }
    free(sorted);
    if (r != PB_OK)
        return r;
    /* level sizes */
    for (size_t i = 0; i < b->file_count; i++) {
        pb_bake_file *f = &b->files[i];
        f->level_count = f->k + 1;
        for (uint32_t l = 0; l <= f->k; l++) {
            uint32_t bsz = pb_bake_block_size(f->k - l, b->o.sample);
            f->level_sizes[l].width = f->cols * bsz;
            f->level_sizes[l].height = f->rows * bsz;
        }
    }
    return PB_OK;
}

/* ---- setup: hashes -------------------------------------------------------- */

/* The dirty-region hashes of one pair: its geometry, and its images by
 * tiles (footprint.c reads them against each quad's footprint). */
static pb_result hash_tiles(bake_plan *b, bake_subdiv *bs, size_t pair, const pb_scene_pose *pose,
                            const pb_scene_view *view, uint64_t occluders, pb_error *err)
{
    const size_t V = b->var_count;
    if (!bs->pair_geometry) {
        size_t n = bs->pair_count ? bs->pair_count : 1;
        bs->pair_geometry = pb_calloc_array(n, sizeof(uint64_t));
        bs->tile_cols = pb_calloc_array(n, sizeof(uint32_t));
        bs->tile_rows = pb_calloc_array(n, sizeof(uint32_t));
        bs->tile_hashes = pb_calloc_array(n * V + 1, sizeof(uint64_t *));
        if (!bs->pair_geometry || !bs->tile_cols || !bs->tile_rows || !bs->tile_hashes)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    bs->pair_geometry[pair] = pb_bake_hash_pair_geometry(pose, view, V, occluders);
    const uint32_t cols = (view->width + PB_BAKE_TILE - 1) / PB_BAKE_TILE;
    const uint32_t rows = (view->height + PB_BAKE_TILE - 1) / PB_BAKE_TILE;
    bs->tile_cols[pair] = cols;
    bs->tile_rows[pair] = rows;
    for (size_t v = 0; v < V; v++) {
        const pb_image *img = view->paint ? view->paint[v] : NULL;
        if (!img)
            continue;
        uint64_t *t = pb_calloc_array((size_t)cols * rows + 1, sizeof(uint64_t));
        if (!t)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        pb_bake_hash_tiles(img, PB_BAKE_TILE, t);
        bs->tile_hashes[pair * V + v] = t;
    }
    return PB_OK;
}

static pb_result hash_inputs(bake_plan *b, pb_error *err)
{
    const size_t V = b->var_count;
    b->settings_hash = pb_bake_hash_settings(b->scene, b->o.sample, b->o.data);
    b->quad_settings_hash = pb_bake_hash_quad_settings(b->scene, b->o.sample, b->o.data);
    /* a view's depth map holds every subdiv of the pose: moving one changes
     * what the others' pairs see */
    uint64_t *asset_geometry = NULL;
    size_t *asset_members = NULL;
    pb_result r = pb_bake_hash_asset_geometry(b->scene, &asset_geometry, &asset_members, err);
    for (size_t s = 0; s < b->sub_count && r == PB_OK; s++) {
        bake_subdiv *bs = &b->subs[s];
        bs->mesh_hash = pb_bake_hash_mesh(bs->sd->subdiv);
        bs->pair_count = pb_scene_view_pair_count(b->scene, s);
        bs->pair_hashes = pb_calloc_array(bs->pair_count ? bs->pair_count : 1, sizeof(uint64_t));
        bs->pair_views = pb_calloc_array(bs->pair_count ? bs->pair_count : 1, sizeof(uint64_t));
        bs->image_hashes = pb_calloc_array((bs->pair_count * V) + 1, sizeof(uint64_t));
        if (!bs->pair_hashes || !bs->pair_views || !bs->image_hashes)
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        size_t pair = 0;
        for (size_t p = 0; p < bs->sd->pose_count && r == PB_OK; p++) {
            const pb_scene_pose *pose = &bs->sd->poses[p];
            for (size_t vi = 0; vi < pose->view_count && r == PB_OK; vi++, pair++) {
                const pb_scene_view *view = &pose->views[vi];
                const size_t a = pb_bake_asset_view_of(b->scene, s, p, vi);
                const uint64_t occluders =
                    a != SIZE_MAX && asset_members[a] > 1 ? asset_geometry[a] : 0;
                uint64_t *ih = bs->image_hashes + pair * V;
                for (size_t v = 0; v < V; v++)
                    ih[v] = pb_bake_hash_image(view->paint ? view->paint[v] : NULL);
                bs->pair_hashes[pair] = pb_bake_hash_pair(pose, view, V, ih, occluders);
                bs->pair_views[pair] = pb_bake_hash_pair_view(pose, view, occluders);
                r = hash_tiles(b, bs, pair, pose, view, occluders, err);
            }
        }
    }
    free(asset_geometry);
    free(asset_members);
    return r;
}

/* ---- setup: the quads ----------------------------------------------------- */

static pb_result plan_quads(bake_plan *b, pb_error *err)
{
    size_t total = 0;
    for (size_t s = 0; s < b->sub_count; s++) {
        bake_subdiv *bs = &b->subs[s];
        const pb_subdiv *base = bs->sd->subdiv;
        /* an occluder receives no paint: it hides the others (in the live
         * shader's depth maps) but has no quads to bake, no files, and no
         * entry in the manifest (files.c) */
        bs->quad_count = bs->sd->occluder_only ? 0 : pb_subdiv_quad_count(base);
        bs->quads = pb_calloc_array(bs->quad_count ? bs->quad_count : 1, sizeof *bs->quads);
        if (!bs->quads)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        for (size_t q = 0; q < bs->quad_count; q++) {
            bake_quad *bq = &bs->quads[q];
            pb_result r = pb_subdiv_ptex_quad(base, (uint32_t)q, &bq->face, &bq->quad, err);
            if (r != PB_OK)
                return r;
            bq->k = pb_subdiv_ptex_has_surface(base, (uint32_t)q) ? 0 : -1;
            if (bq->k < 0)
                b->hole_count++;
            else
                total++;
        }
        b->quad_count += bs->quad_count;
    }
    b->work = pb_calloc_array(total ? total : 1, sizeof *b->work);
    if (!b->work)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    b->work_count = 0;
    for (size_t s = 0; s < b->sub_count; s++)
        for (size_t q = 0; q < b->subs[s].quad_count; q++)
            if (b->subs[s].quads[q].k >= 0)
                b->work[b->work_count++] = (bake_work){(uint32_t)s, (uint32_t)q};
    return PB_OK;
}

pb_result pb_bake_plan_create(const pb_scene *scene, const pb_bake_options *resolved,
                              bake_plan **out, pb_error *err)
{
    bake_plan *b = calloc(1, sizeof *b);
    *out = b;
    if (!b)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    b->scene = scene;
    b->o = *resolved;
    b->ext = b->o.format == PB_TEXTURE_EXR ? "exr" : "tx";
    b->store_data = pb_bake_shard_store_data(&b->o);
    b->var_count = scene->variable_count;
    b->sub_count = scene->subdiv_count;
    b->subs = pb_calloc_array(b->sub_count, sizeof *b->subs);
    if (!b->subs)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    for (size_t s = 0; s < b->sub_count; s++)
        b->subs[s].sd = &scene->subdivs[s];
    pb_result r = make_channel_names(b, err);
    if (r == PB_OK)
        r = hash_inputs(b, err);
    if (r == PB_OK)
        r = plan_quads(b, err);
    return r;
}

/* ---- rates ---------------------------------------------------------------- */

typedef struct rates_worker {
    pb_dice_workspace *ws;
    pb_bake_probe probe;
    pb_bake_landing *landings; /* one quad's, when the plan keeps none */
} rates_worker;

typedef struct rates_job {
    bake_plan *plan;
    rates_worker *workers;
} rates_job;

static pb_result rate_quad(void *ctx, unsigned worker, size_t i, pb_error *err)
{
    const rates_job *job = ctx;
    bake_plan *b = job->plan;
    rates_worker *t = &job->workers[worker];
    const bake_work *w = &b->work[i];
    bake_subdiv *bs = &b->subs[w->subdiv];
    bake_quad *bq = &bs->quads[w->ptex];
    double extent = 0.0;
    uint64_t seen = 0;
    uint32_t seen_count = 0;
    pb_bake_landing *land =
        bs->landings ? bs->landings + (size_t)w->ptex * bs->pair_count : t->landings;
    pb_result r = pb_bake_probe_quad(b->scene, w->subdiv, w->ptex, &t->probe, t->ws,
                                     bs->pair_hashes, &extent, &seen, &seen_count, land, err);
    if (r != PB_OK) {
        pb_error_set_where(err, "subdiv '%s', ptex face %u", bs->sd->name, (unsigned)w->ptex);
        return r;
    }
    uint32_t k = seen_count ? pb_bake_level_for_extent(extent, b->o.max_resolution) : 0;
    bq->k = (int32_t)k;
    bq->seen = seen_count;
    bq->seen_hash = seen;
    /* the recorded hash holds no variable: each variable's images are
     * checked on their own (reuse.c), so adding one reuses the others */
    uint64_t views = PB_BAKE_HASH_INIT;
    for (size_t pair = 0; pair < bs->pair_count; pair++)
        if (land[pair].seen) {
            views = pb_bake_hash_u64(views, pair);
            views = pb_bake_hash_u64(views, bs->pair_views[pair]);
        }
    bq->view_seen_hash = views;
    bq->hash = pb_bake_hash_quad(b->quad_settings_hash, bs->mesh_hash, k, w->ptex, views);
    return PB_OK;
}

pb_result pb_bake_plan_rates(bake_plan *plan, pb_parallel_monitor_fn monitor, void *monitor_ctx,
                             double period, pb_error *err)
{
    const unsigned n = pb_parallel_worker_count(plan->work_count, plan->o.thread_count);
    rates_job job = {plan, pb_calloc_array(n, sizeof(rates_worker))};
    if (!job.workers)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory (threads)");
    pb_result r = PB_OK;
    /* the landings are kept per quad for the footprints only (32 bytes per
     * quad and pair); without them each worker lands one quad at a time */
    size_t max_pairs = 0;
    for (size_t s = 0; s < plan->sub_count && r == PB_OK; s++) {
        bake_subdiv *bs = &plan->subs[s];
        max_pairs = bs->pair_count > max_pairs ? bs->pair_count : max_pairs;
        if (plan->footprints_unread)
            continue;
        bs->landings = pb_calloc_array(bs->quad_count * bs->pair_count + 1, sizeof *bs->landings);
        if (!bs->landings)
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    for (unsigned i = 0; i < n && r == PB_OK; i++) {
        r = pb_dice_workspace_create(&job.workers[i].ws, err);
        if (r == PB_OK)
            r = pb_bake_probe_init(&job.workers[i].probe, plan->o.probe_rate, err);
        if (r == PB_OK && plan->footprints_unread &&
            !(job.workers[i].landings = pb_calloc_array(max_pairs + 1, sizeof(pb_bake_landing))))
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    if (r == PB_OK) {
        pb_parallel pool = {0};
        pool.count = plan->work_count;
        pool.thread_count = n;
        pool.job = rate_quad;
        pool.ctx = &job;
        pool.monitor = monitor;
        pool.monitor_ctx = monitor_ctx;
        pool.period = period;
        pool.name = "bake";
        r = pb_parallel_run(&pool, NULL, err);
    }
    for (unsigned i = 0; i < n; i++) {
        pb_bake_probe_free(&job.workers[i].probe);
        pb_dice_workspace_destroy(job.workers[i].ws);
        free(job.workers[i].landings);
    }
    free(job.workers);
    if (r == PB_OK && !plan->footprints_unread)
        r = pb_bake_plan_footprints(plan, err);
    return r;
}

/* ---- layout --------------------------------------------------------------- */

static pb_result plan_groups(bake_plan *b, pb_error *err)
{
    for (size_t s = 0; s < b->sub_count; s++) {
        bake_subdiv *bs = &b->subs[s];
        uint32_t count[PB_MAX_K + 1] = {0};
        for (size_t q = 0; q < bs->quad_count; q++)
            if (bs->quads[q].k >= 0)
                bs->quads[q].slot = count[bs->quads[q].k]++;
        bs->group_count = 0;
        for (uint32_t k = 0; k <= PB_MAX_K; k++) {
            bs->group_of_k[k] = -1;
            if (!count[k])
                continue;
            bake_group *g = &bs->groups[bs->group_count];
            bs->group_of_k[k] = (int)bs->group_count++;
            g->k = k;
            g->count = count[k];
            uint32_t cols = 1;
            while ((uint64_t)cols * cols < count[k])
                cols++;
            g->cols = cols;
            g->rows = (count[k] + cols - 1) / cols;
            g->file_index = pb_calloc_array(b->var_count, sizeof(size_t));
            if (!g->file_index)
                return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
            /* the atlas texture must stay within the texture layer's limits */
            uint64_t w = (uint64_t)cols * pb_bake_block_size(k, b->o.sample);
            uint64_t h = (uint64_t)g->rows * pb_bake_block_size(k, b->o.sample);
            if (w > (1u << 17) || h > (1u << 17))
                return pb_error_set(err, PB_ERR_LIMIT, NULL, 0,
                                    "bake: the atlas of subdiv '%s' at K=%u would be %llux%llu "
                                    "texels (over 131072): lower --max-res or use --layout "
                                    "perquad",
                                    bs->sd->name, (unsigned)k, (unsigned long long)w,
                                    (unsigned long long)h);
        }
    }
    return PB_OK;
}

static int compare_work(const void *pa, const void *pb_, void *ctx)
{
    const bake_plan *b = ctx;
    const bake_work *x = pa, *y = pb_;
    int kx = b->subs[x->subdiv].quads[x->ptex].k, ky = b->subs[y->subdiv].quads[y->ptex].k;
    if (kx != ky)
        return kx > ky ? -1 : 1;
    if (x->subdiv != y->subdiv)
        return x->subdiv < y->subdiv ? -1 : 1;
    return x->ptex < y->ptex ? -1 : x->ptex > y->ptex;
}

pb_result pb_bake_plan_layout(bake_plan *plan, pb_error *err)
{
    pb_result r = pb_bake_plan_shard(plan, err);
    if (r == PB_OK)
        r = plan_groups(plan, err);
    if (r == PB_OK)
        r = plan_files(plan, err);
    if (r != PB_OK)
        return r;
    plan->max_k = 0;
    for (size_t s = 0; s < plan->sub_count; s++)
        for (size_t g = 0; g < plan->subs[s].group_count; g++)
            if (plan->subs[s].groups[g].k > plan->max_k)
                plan->max_k = plan->subs[s].groups[g].k;
    /* load balance: largest quads first */
    qsort_r(plan->work, plan->work_count, sizeof *plan->work, compare_work, plan);
    return PB_OK;
}

void pb_bake_plan_destroy(bake_plan *b)
{
    if (!b)
        return;
    for (size_t s = 0; b->subs && s < b->sub_count; s++) {
        bake_subdiv *bs = &b->subs[s];
        for (size_t g = 0; g < bs->group_count; g++)
            free(bs->groups[g].file_index);
        free(bs->quads);
        free(bs->pair_hashes);
        free(bs->pair_views);
        free(bs->image_hashes);
        free(bs->quad_files);
        for (size_t i = 0; bs->tile_hashes && i < bs->pair_count * b->var_count; i++)
            free(bs->tile_hashes[i]);
        free(bs->tile_hashes);
        free(bs->pair_geometry);
        free(bs->tile_cols);
        free(bs->tile_rows);
        free(bs->landings);
        free(bs->reads);
    }
    free(b->subs);
    for (size_t i = 0; i < b->file_count; i++)
        free(b->files[i].path);
    free(b->files);
    if (b->channel_names) {
        for (size_t v = 0; v < b->var_count; v++) {
            if (b->channel_names[v])
                for (uint32_t c = 0; c <= b->scene->variables[v].channels; c++)
                    free(b->channel_names[v][c]);
            free(b->channel_names[v]);
        }
        free(b->channel_names);
    }
    free(b->work);
    free(b);
}
