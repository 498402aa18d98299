/* The runtime sampler: lookups of baked paint (paintbake/sampler.h).
 *
 * pb_sampler_open reads and validates the manifest into immutable tables
 * (sampler_manifest.c); texture files are opened on first use, once, under
 * open_lock, and published through an atomic state flag, so a hot lookup on
 * an open file takes no lock but the tile cache's.  Every lookup reads
 * texels through the tile cache (tile_cache.c) as small rectangles inside
 * the quad's own block, so it never touches a neighbouring quad's slot.
 *
 * The exact cases are copies, not arithmetic: a power-of-two grid in the
 * bake's mode copies the level-j block into the output; a point on the
 * lattice of level j (fractions exactly 0) returns the one texel it falls
 * on.  Everything else is bilinear on the block's lattice (texel centres at
 * (i + 0.5) / 2^j for centers, vertices at i / 2^j for vertices), clamped
 * to the block, and, between two levels, a linear blend in log2(rate).
 * Interpolation is done in double and rounded to float once.  An
 * interpolated grid reads its lattice rows once per output row
 * (grid_by_rows) with the same arithmetic as a point lookup, so a grid is
 * bit for bit its points looked up one by one.
 */
#include "sampler/sampler_internal.h"

#include "core/checked.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

enum { SAMPLER_DEFAULT_CACHE = 256u << 20, SAMPLER_MAX_MANIFEST = 1u << 30 };

static char *join_path(const char *a, const char *b)
{
    size_t na = strlen(a), nb = strlen(b);
    char *out = malloc(na + nb + 2);
    if (!out)
        return NULL;
    memcpy(out, a, na);
    out[na] = '/';
    memcpy(out + na + 1, b, nb + 1);
    return out;
}

static pb_result read_text(const char *path, char **out, pb_error *err)
{
    *out = NULL;
    FILE *f = fopen(path, "rb");
    if (!f)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot open the manifest: %s",
                            strerror(errno));
    pb_result r = PB_OK;
    char *text = NULL;
    long n = -1;
    if (fseek(f, 0, SEEK_END) == 0)
        n = ftell(f);
    if (n < 0 || fseek(f, 0, SEEK_SET) != 0)
        r = pb_error_set(err, PB_ERR_IO, path, 0, "cannot read the manifest: %s", strerror(errno));
    else if ((unsigned long)n > SAMPLER_MAX_MANIFEST)
        r = pb_error_set(err, PB_ERR_LIMIT, path, 0, "manifest of %ld bytes is over the limit %u",
                         n, (unsigned)SAMPLER_MAX_MANIFEST);
    else if (!(text = malloc((size_t)n + 1)))
        r = pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
    else if (fread(text, 1, (size_t)n, f) != (size_t)n)
        r = pb_error_set(err, PB_ERR_IO, path, 0, "cannot read the manifest (short read)");
    fclose(f);
    if (r != PB_OK || !text) {
        free(text);
        return r != PB_OK ? r : PB_ERR_INTERNAL;
    }
    text[n] = '\0';
    if (strlen(text) != (size_t)n) {
        free(text);
        return pb_error_set(err, PB_ERR_PARSE, path, 0, "the manifest contains a NUL byte");
    }
    *out = text;
    return PB_OK;
}

pb_result pb_sampler_open(const char *path, const pb_sampler_options *options,
                          pb_sampler **out_sampler, pb_error *err)
{
    if (!out_sampler)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "sampler_open: NULL output");
    *out_sampler = NULL;
    if (!path || !path[0])
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "sampler_open: no path");
    pb_sampler *s = calloc(1, sizeof *s);
    if (!s)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    if (pthread_mutex_init(&s->open_lock, NULL) != 0) {
        free(s);
        return pb_error_set(err, PB_ERR_INTERNAL, NULL, 0, "sampler: cannot create a mutex");
    }
    atomic_init(&s->files_open, 0);
    if (options)
        s->texture_options = options->texture;

    /* A directory, or the manifest inside one. */
    struct stat st;
    memset(&st, 0, sizeof st);
    pb_result r = PB_OK;
    const size_t path_size = strlen(path) + 1;
    if (stat(path, &st) == 0 && S_ISDIR(st.st_mode)) {
        s->dir = malloc(path_size);
        if (s->dir)
            memcpy(s->dir, path, path_size);
        s->manifest_path = join_path(path, "manifest.json");
    } else {
        /* the directory part of the manifest's path: ".", "/" or "a/b" */
        const char *slash = strrchr(path, '/');
        const char *dir = slash ? path : ".";
        size_t n = slash ? (size_t)(slash - path) : 1;
        if (slash && n == 0) {
            dir = "/";
            n = 1;
        }
        s->dir = malloc(n + 1);
        if (s->dir) {
            memcpy(s->dir, dir, n);
            s->dir[n] = '\0';
        }
        s->manifest_path = malloc(path_size);
        if (s->manifest_path)
            memcpy(s->manifest_path, path, path_size);
    }
    if (!s->dir || !s->manifest_path) {
        pb_sampler_close(s);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    }
    char *text = NULL;
    if (S_ISDIR(st.st_mode) && stat(s->manifest_path, &st) != 0 && errno == ENOENT)
        r = pb_error_set(err, PB_ERR_IO, path, 0, "not a bake directory: it has no manifest.json");
    else
        r = read_text(s->manifest_path, &text, err);
    if (r == PB_OK)
        r = pb_sampler_parse_manifest(s, text, err);
    free(text);
    if (r == PB_OK) {
        size_t cap =
            options && options->cache_bytes ? options->cache_bytes : (size_t)SAMPLER_DEFAULT_CACHE;
        r = pb_tile_cache_create(cap, &s->cache, err);
    }
    if (r != PB_OK) {
        pb_sampler_close(s);
        return r;
    }
    *out_sampler = s;
    return PB_OK;
}

void pb_sampler_close(pb_sampler *s)
{
    if (!s)
        return;
    for (size_t i = 0; i < s->file_count; i++) {
        pb_texture_close(s->files[i].tex);
        free(s->files[i].path);
        free(s->files[i].rel_path);
    }
    free(s->files);
    for (size_t v = 0; v < s->variable_count; v++) {
        free(s->variables[v].name);
        for (int c = 0; c < 5; c++)
            free(s->variables[v].channel_names[c]);
    }
    free(s->variables);
    for (size_t i = 0; i < s->subdiv_count; i++) {
        free(s->subdivs[i].name);
        free(s->subdivs[i].quads);
        free(s->subdivs[i].quad_files);
        free(s->subdivs[i].face_first);
        free(s->subdivs[i].face_quads);
    }
    free(s->subdivs);
    pb_tile_cache_destroy(s->cache);
    pthread_mutex_destroy(&s->open_lock);
    free(s->dir);
    free(s->manifest_path);
    free(s);
}

/* ---- accessors -------------------------------------------------------- */

pb_sample_mode pb_sampler_sample_mode(const pb_sampler *s)
{
    return s ? s->mode : PB_SAMPLE_CENTERS;
}

size_t pb_sampler_subdiv_count(const pb_sampler *s)
{
    return s ? s->subdiv_count : 0;
}

const char *pb_sampler_subdiv_name(const pb_sampler *s, size_t subdiv)
{
    return s && subdiv < s->subdiv_count ? s->subdivs[subdiv].name : NULL;
}

size_t pb_sampler_quad_count(const pb_sampler *s, size_t subdiv)
{
    return s && subdiv < s->subdiv_count ? s->subdivs[subdiv].quad_count : 0;
}

size_t pb_sampler_variable_count(const pb_sampler *s)
{
    return s ? s->variable_count : 0;
}

const char *pb_sampler_variable_name(const pb_sampler *s, size_t variable)
{
    return s && variable < s->variable_count ? s->variables[variable].name : NULL;
}

uint32_t pb_sampler_variable_channels(const pb_sampler *s, size_t variable)
{
    return s && variable < s->variable_count ? s->variables[variable].channels : 0;
}

pb_result pb_sampler_find_subdiv(const pb_sampler *s, const char *name, size_t *out_index,
                                 pb_error *err)
{
    if (!s || !name || !out_index)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "find_subdiv: NULL argument");
    for (size_t i = 0; i < s->subdiv_count; i++)
        if (strcmp(s->subdivs[i].name, name) == 0) {
            *out_index = i;
            return PB_OK;
        }
    return pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0, "no subdiv named '%s'", name);
}

pb_result pb_sampler_find_variable(const pb_sampler *s, const char *name, size_t *out_index,
                                   pb_error *err)
{
    if (!s || !name || !out_index)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "find_variable: NULL argument");
    for (size_t i = 0; i < s->variable_count; i++)
        if (strcmp(s->variables[i].name, name) == 0) {
            *out_index = i;
            return PB_OK;
        }
    return pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0, "no variable named '%s'", name);
}

pb_result pb_sampler_get_quad(const pb_sampler *s, size_t subdiv, uint32_t ptex,
                              pb_sampler_quad *out, pb_error *err)
{
    if (!s || !out)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "get_quad: NULL argument");
    if (subdiv >= s->subdiv_count)
        return pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                            "subdiv %zu: the bake has %zu", subdiv, s->subdiv_count);
    const pb_sampler_subdiv *sd = &s->subdivs[subdiv];
    if (ptex >= sd->quad_count)
        return pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                            "ptex face %u of subdiv '%s': it has %zu", (unsigned)ptex, sd->name,
                            sd->quad_count);
    out->face = sd->quads[ptex].face;
    out->quad = sd->quads[ptex].quad;
    out->k = sd->quads[ptex].k;
    return PB_OK;
}

pb_result pb_sampler_ptex(const pb_sampler *s, size_t subdiv, uint32_t face, uint32_t quad,
                          uint32_t *out_ptex, pb_error *err)
{
    if (!s || !out_ptex)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "sampler_ptex: NULL argument");
    if (subdiv >= s->subdiv_count)
        return pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                            "subdiv %zu: the bake has %zu", subdiv, s->subdiv_count);
    const pb_sampler_subdiv *sd = &s->subdivs[subdiv];
    if (face >= sd->face_count || quad >= sd->face_quads[face])
        return pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                            "subdiv '%s' has no face %u quad %u (%zu faces%s)", sd->name,
                            (unsigned)face, (unsigned)quad, sd->face_count,
                            face < sd->face_count ? ", fewer quads on that face" : "");
    *out_ptex = sd->face_first[face] + quad;
    return PB_OK;
}

size_t pb_sampler_grid_output_count(const pb_sampler *s, size_t variable, uint32_t rate,
                                    pb_sample_mode mode)
{
    if (!s || variable >= s->variable_count || rate == 0 || rate > PB_MAX_DICE_RATE)
        return 0;
    return pb_grid_point_count(rate, mode) * (s->variables[variable].channels + 1);
}

void pb_sampler_get_stats(const pb_sampler *s, pb_sampler_stats *out)
{
    if (!out)
        return;
    memset(out, 0, sizeof *out);
    if (!s)
        return;
    pb_tile_cache_stats(s->cache, out);
    out->files_open = atomic_load(&s->files_open);
}

const char *pb_sampler_layout_name(const pb_sampler *s)
{
    return s ? (s->perquad ? "perquad" : "atlas") : NULL;
}

size_t pb_sampler_file_count(const pb_sampler *s)
{
    return s ? s->file_count : 0;
}

pb_result pb_sampler_get_file(const pb_sampler *s, size_t index, pb_sampler_file_info *out,
                              pb_error *err)
{
    if (!s || !out)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "get_file: NULL argument");
    if (index >= s->file_count)
        return pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                            "file %zu: the bake has %zu", index, s->file_count);
    const pb_sampler_file *f = &s->files[index];
    out->path = f->rel_path;
    out->subdiv = f->subdiv;
    out->variable = f->variable;
    out->k = (uint32_t)f->k;
    out->quad_count = f->quad_count;
    out->cols = f->cols;
    out->rows = f->rows;
    out->bytes = f->bytes;
    out->level_count = (size_t)f->k + 1;
    out->levels = f->levels;
    return PB_OK;
}

/* ---- texture files ------------------------------------------------------ */

/* Opens file `index` and checks it against the manifest (caller holds
 * open_lock). */
static pb_result open_file_locked(pb_sampler *s, pb_sampler_file *f, pb_error *err)
{
    pb_texture *tex = NULL;
    pb_result r = pb_texture_open(f->path, &s->texture_options, &tex, err);
    if (r != PB_OK)
        return r;
    const pb_texture_info *info = pb_texture_get_info(tex);
    const pb_sampler_variable *var = &s->variables[f->variable];
    const uint32_t nc = var->channels + 1;
    const pb_texture_layout want_layout =
        s->mode == PB_SAMPLE_VERTICES ? PB_TEXTURE_LAYOUT_SUBIMAGES : PB_TEXTURE_LAYOUT_MIPMAP;
    if (info->layout != want_layout)
        r = pb_error_set(err, PB_ERR_INVALID_INPUT, f->path, 0, "a %s file in a %s bake",
                         info->layout == PB_TEXTURE_LAYOUT_MIPMAP ? "mipmap" : "subimages",
                         s->mode == PB_SAMPLE_VERTICES ? "vertices" : "centers");
    else if (info->channel_count != nc)
        r = pb_error_set(err, PB_ERR_INVALID_INPUT, f->path, 0,
                         "%u channels; variable '%s' needs %u (channels + coverage)",
                         (unsigned)info->channel_count, var->name, (unsigned)nc);
    else if (info->supplied_level_count < (size_t)f->k + 1 || info->level_count < (size_t)f->k + 1)
        r = pb_error_set(err, PB_ERR_INVALID_INPUT, f->path, 0,
                         "%zu levels; the manifest says K = %d (K + 1 levels)",
                         info->supplied_level_count, (int)f->k);
    for (int32_t l = 0; r == PB_OK && l <= f->k; l++)
        if (info->levels[l].width != f->levels[l].width ||
            info->levels[l].height != f->levels[l].height) {
            r = pb_error_set(err, PB_ERR_INVALID_INPUT, f->path, 0,
                             "level %d is %u x %u; the manifest says %u x %u", (int)l,
                             (unsigned)info->levels[l].width, (unsigned)info->levels[l].height,
                             (unsigned)f->levels[l].width, (unsigned)f->levels[l].height);
            pb_error_set_where(err, "level %d", (int)l);
        }
    for (uint32_t c = 0; r == PB_OK && c < nc; c++) {
        uint32_t found = nc;
        for (uint32_t fc = 0; fc < nc; fc++)
            if (info->channel_names && info->channel_names[fc] &&
                strcmp(info->channel_names[fc], var->channel_names[c]) == 0)
                found = fc;
        if (found == nc)
            r = pb_error_set(err, PB_ERR_INVALID_INPUT, f->path, 0,
                             "no channel '%s' (variable '%s')", var->channel_names[c], var->name);
        f->map[c] = found;
    }
    if (r != PB_OK) {
        pb_texture_close(tex);
        return r;
    }
    f->tex = tex;
    return PB_OK;
}

static pb_result file_ready(pb_sampler *s, uint32_t index, pb_sampler_file **out, pb_error *err)
{
    pb_sampler_file *f = &s->files[index];
    int state = atomic_load_explicit(&f->state, memory_order_acquire);
    if (state == 0) {
        pthread_mutex_lock(&s->open_lock);
        state = atomic_load_explicit(&f->state, memory_order_relaxed);
        if (state == 0) {
            pb_error_clear(&f->open_error);
            pb_result r = open_file_locked(s, f, &f->open_error);
            if (r != PB_OK && f->open_error.file[0] == '\0')
                snprintf(f->open_error.file, sizeof f->open_error.file, "%s", f->path);
            state = r == PB_OK ? 1 : 2;
            if (r == PB_OK)
                atomic_fetch_add(&s->files_open, 1);
            atomic_store_explicit(&f->state, state, memory_order_release);
        }
        pthread_mutex_unlock(&s->open_lock);
    }
    if (state != 1) {
        if (err)
            *err = f->open_error;
        return f->open_error.code != PB_OK ? f->open_error.code : PB_ERR_IO;
    }
    *out = f;
    return PB_OK;
}

/* ---- lookups -------------------------------------------------------------- */

typedef struct quad_ref {
    pb_sampler_file *file;
    const pb_sampler_quad_rec *rec;
    uint32_t stride; /* C + 1 */
} quad_ref;

/* pb_error_set returns its code, which the analyzer cannot see across
 * files; this makes "never PB_OK" visible where a caller then reads the
 * lookup's output. */
static pb_result not_found(pb_result code)
{
    (void)code;
    return PB_ERR_NOT_FOUND;
}

static pb_result resolve(pb_sampler *s, size_t subdiv, uint32_t ptex, size_t variable,
                         quad_ref *out, pb_error *err)
{
    if (subdiv >= s->subdiv_count)
        return not_found(pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                                      "subdiv %zu: the bake has %zu", subdiv, s->subdiv_count));
    if (variable >= s->variable_count)
        return not_found(pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                                      "variable %zu: the bake has %zu", variable,
                                      s->variable_count));
    const pb_sampler_subdiv *sd = &s->subdivs[subdiv];
    if (ptex >= sd->quad_count)
        return not_found(pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                                      "ptex face %u of subdiv '%s': it has %zu", (unsigned)ptex,
                                      sd->name, sd->quad_count));
    const pb_sampler_quad_rec *rec = &sd->quads[ptex];
    if (rec->k < 0)
        return not_found(
            pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                         "ptex face %u of subdiv '%s' is a hole (no surface, not baked)",
                         (unsigned)ptex, sd->name));
    out->rec = rec;
    out->stride = s->variables[variable].channels + 1;
    return file_ready(s, sd->quad_files[(size_t)ptex * s->variable_count + variable], &out->file,
                      err);
}

/* Block side of level j. */
static uint32_t block_side(const pb_sampler *s, int32_t j)
{
    return (1u << j) + (s->mode == PB_SAMPLE_VERTICES);
}

/* Copies texels [x0, x0+w) x [y0, y0+h) of the quad's level-j block. */
static pb_result copy_block_rect(pb_sampler *s, const quad_ref *q, int32_t j, uint32_t x0,
                                 uint32_t y0, uint32_t w, uint32_t h, float *out, pb_error *err)
{
    const uint32_t b = block_side(s, j);
    const size_t level = (size_t)(q->rec->k - j);
    pb_result r = pb_tile_cache_copy(s->cache, (uint32_t)(q->file - s->files), q->file->tex, level,
                                     q->rec->col * b + x0, q->rec->row * b + y0, w, h, q->file->map,
                                     q->stride, out, err);
    if (r != PB_OK && err && err->file[0] == '\0')
        snprintf(err->file, sizeof err->file, "%s", q->file->path);
    return r;
}

/* Where coordinate u falls on level j's lattice (texel centres or
 * vertices), clamped to the block: lattice index *i0, fraction *f, and how
 * many lattice sites (1 or 2) the interpolation reads.  Exactly on a site
 * (f == 0) it reads one, so exact lookups are copies. */
static uint32_t lattice_coord(const pb_sampler *s, int32_t j, double u, uint32_t *i0, double *f)
{
    const uint32_t n = 1u << j, last = block_side(s, j) - 1;
    double x = u * n;
    if (s->mode == PB_SAMPLE_CENTERS)
        x -= 0.5;
    x = x < 0 ? 0 : x > last ? last : x;
    uint32_t i = (uint32_t)x;
    if (i > last)
        i = last;
    *i0 = i;
    *f = x - i;
    return *f > 0 && i < last ? 2 : 1;
}

/* Bilinear interpolation of stride values: t00 (i0, k0), t10 (i0 + 1, k0),
 * t01 (i0, k0 + 1), t11; only the ones that w, h say exist are read. */
static void interpolate(const float *t00, const float *t10, const float *t01, const float *t11,
                        uint32_t w, uint32_t h, double fx, double fy, uint32_t stride, double *out)
{
    for (uint32_t c = 0; c < stride; c++) {
        double a = t00[c];
        double top = w == 2 ? a + ((double)t10[c] - a) * fx : a;
        if (h == 2) {
            double cc = t01[c];
            double bottom = w == 2 ? cc + ((double)t11[c] - cc) * fx : cc;
            out[c] = top + (bottom - top) * fy;
        } else {
            out[c] = top;
        }
    }
}

/* Bilinear lookup of level j at (u, v) into out[stride] (double). */
static pb_result sample_level(pb_sampler *s, const quad_ref *q, int32_t j, double u, double v,
                              double *out, pb_error *err)
{
    uint32_t i0, k0;
    double fx, fy;
    const uint32_t w = lattice_coord(s, j, u, &i0, &fx), h = lattice_coord(s, j, v, &k0, &fy);
    float t[4 * PB_TEXTURE_MAX_CHANNELS];
    pb_result r = copy_block_rect(s, q, j, i0, k0, w, h, t, err);
    if (r != PB_OK)
        return r;
    const uint32_t c = q->stride;
    interpolate(t, t + c, t + (size_t)w * c, t + (size_t)(w + 1) * c, w, h, fx, fy, c, out);
    return PB_OK;
}

/* The level (or two) a rate reads: j0 and the weight t of j0 + 1. */
static int32_t rate_levels(int32_t k, double rate, double *t)
{
    double level = rate > 1.0 ? log2(rate) : 0.0;
    *t = 0.0;
    if (level >= k)
        return k;
    int32_t j0 = (int32_t)floor(level);
    *t = level - j0;
    return j0;
}

/* The paint at (u, v) for a dicing rate `rate` (> 0). */
static pb_result sample_point(pb_sampler *s, const quad_ref *q, double u, double v, double rate,
                              float *out, pb_error *err)
{
    double t;
    const int32_t j0 = rate_levels(q->rec->k, rate, &t);
    double a[PB_TEXTURE_MAX_CHANNELS], b[PB_TEXTURE_MAX_CHANNELS];
    pb_result r = sample_level(s, q, j0, u, v, a, err);
    if (r != PB_OK)
        return r;
    if (t > 0.0) {
        r = sample_level(s, q, j0 + 1, u, v, b, err);
        if (r != PB_OK)
            return r;
        for (uint32_t c = 0; c < q->stride; c++)
            a[c] += (b[c] - a[c]) * t;
    }
    for (uint32_t c = 0; c < q->stride; c++)
        out[c] = (float)a[c];
    return PB_OK;
}

static int power_of_two_level(uint32_t rate, int32_t *out_j)
{
    if (rate == 0 || (rate & (rate - 1)) != 0)
        return 0;
    int32_t j = 0;
    while ((1u << j) < rate)
        j++;
    *out_j = j;
    return 1;
}

/* An interpolated grid, row by row: for each row of the output the (one
 * or two) lattice rows of each level it reads are copied once from the
 * cache into a buffer on the stack, so the cache lock is taken per lattice
 * row and tile instead of per point.  The arithmetic is sample_point's
 * (same helpers, same order), so a grid equals its points looked up one
 * by one.  Blocks up to ROW_TEXELS wide (K <= 8: the default
 * max_resolution of 256); wider ones go point by point. */
enum { ROW_TEXELS = 257 };

typedef struct row_pair {
    int32_t j;
    uint32_t k0, h; /* lattice rows k0 (and k0 + 1 when h == 2) held */
    float rows[2][ROW_TEXELS * 5];
} row_pair;

static pb_result grid_by_rows(pb_sampler *s, const quad_ref *q, uint32_t rate, pb_sample_mode mode,
                              float *out, pb_error *err)
{
    double t;
    const int32_t j0 = rate_levels(q->rec->k, (double)rate, &t);
    const int level_count = t > 0.0 ? 2 : 1;
    row_pair pairs[2];
    const uint32_t per_row = mode == PB_SAMPLE_VERTICES ? rate + 1 : rate;
    const uint32_t c_count = q->stride;
    for (int e = 0; e < level_count; e++) {
        pairs[e].j = j0 + e;
        pairs[e].h = 0; /* nothing held yet */
    }
    for (uint32_t row = 0; row < per_row; row++) {
        double u, v;
        pb_grid_point_uv(rate, mode, (size_t)row * per_row, &u, &v);
        for (int e = 0; e < level_count; e++) {
            row_pair *rp = &pairs[e];
            uint32_t k0;
            double fy;
            const uint32_t h = lattice_coord(s, rp->j, v, &k0, &fy);
            if (rp->h == 0 || rp->k0 != k0 || rp->h < h) {
                const uint32_t b = block_side(s, rp->j);
                for (uint32_t r = 0; r < h; r++) {
                    pb_result res = copy_block_rect(s, q, rp->j, 0, k0 + r, b, 1, rp->rows[r], err);
                    if (res != PB_OK)
                        return res;
                }
                rp->k0 = k0;
                rp->h = h;
            }
        }
        for (uint32_t col = 0; col < per_row; col++) {
            size_t p = (size_t)row * per_row + col;
            pb_grid_point_uv(rate, mode, p, &u, &v);
            double vals[2][PB_TEXTURE_MAX_CHANNELS];
            for (int e = 0; e < level_count; e++) {
                const row_pair *rp = &pairs[e];
                uint32_t i0, k0;
                double fx, fy_here;
                const uint32_t w = lattice_coord(s, rp->j, u, &i0, &fx);
                const uint32_t h = lattice_coord(s, rp->j, v, &k0, &fy_here);
                const float *r0 = rp->rows[0] + (size_t)i0 * c_count;
                const float *r1 = rp->rows[h == 2 ? 1 : 0] + (size_t)i0 * c_count;
                interpolate(r0, r0 + c_count, r1, r1 + c_count, w, h, fx, fy_here, c_count,
                            vals[e]);
            }
            if (level_count == 2)
                for (uint32_t c = 0; c < c_count; c++)
                    vals[0][c] += (vals[1][c] - vals[0][c]) * t;
            for (uint32_t c = 0; c < c_count; c++)
                out[p * c_count + c] = (float)vals[0][c];
        }
    }
    return PB_OK;
}

pb_result pb_sampler_grid(pb_sampler *s, size_t subdiv, uint32_t ptex, uint32_t rate,
                          pb_sample_mode mode, size_t variable, float *out, pb_error *err)
{
    if (!s || !out)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "sampler_grid: NULL argument");
    if (rate == 0 || rate > PB_MAX_DICE_RATE)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "sampler_grid: rate %u outside 1..%u", (unsigned)rate,
                            (unsigned)PB_MAX_DICE_RATE);
    if (mode != PB_SAMPLE_CENTERS && mode != PB_SAMPLE_VERTICES)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "sampler_grid: bad mode");
    quad_ref q;
    pb_result r = resolve(s, subdiv, ptex, variable, &q, err);
    if (r != PB_OK)
        return r;
    int32_t j;
    if (mode == s->mode && power_of_two_level(rate, &j) && j <= q.rec->k) {
        const uint32_t b = block_side(s, j);
        return copy_block_rect(s, &q, j, 0, 0, b, b, out, err);
    }
    if (block_side(s, q.rec->k) <= ROW_TEXELS)
        return grid_by_rows(s, &q, rate, mode, out, err);
    const size_t points = pb_grid_point_count(rate, mode);
    for (size_t p = 0; p < points; p++) {
        double u, v;
        pb_grid_point_uv(rate, mode, p, &u, &v);
        r = sample_point(s, &q, u, v, (double)rate, out + p * q.stride, err);
        if (r != PB_OK)
            return r;
    }
    return PB_OK;
}

pb_result pb_sampler_point(pb_sampler *s, size_t subdiv, uint32_t face, uint32_t quad,
                           size_t variable, double u, double v, double du, double dv, float *out,
                           pb_error *err)
{
    if (!s || !out)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "sampler_point: NULL argument");
    if (!(u >= 0.0 && u <= 1.0 && v >= 0.0 && v <= 1.0))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "sampler_point: (u, v) = (%g, %g) outside [0, 1]^2", u, v);
    if (!(du > 0.0 && dv > 0.0 && isfinite(du) && isfinite(dv)))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "sampler_point: du, dv = %g, %g must be positive and finite", du, dv);
    uint32_t ptex;
    pb_result r = pb_sampler_ptex(s, subdiv, face, quad, &ptex, err);
    if (r != PB_OK)
        return r;
    quad_ref q;
    r = resolve(s, subdiv, ptex, variable, &q, err);
    if (r != PB_OK)
        return r;
    double rate = fmax(1.0 / du, 1.0 / dv);
    return sample_point(s, &q, u, v, rate, out, err);
}
