/* The runtime sampler: lookups of baked paint (paintbake/sampler.h).
 *
 * pb_sampler_open reads and validates the manifest into immutable tables
 * (sampler_manifest.c); texture files are opened on first use, once, under
 * open_lock, and published through an atomic state flag, so a lookup on an
 * open file whose tiles are cached takes no lock at all.  Every lookup reads
 * texels through the tile cache (tile_cache.c) inside the quad's own block
 * (rectangles for grids, a 2 x 2 footprint read in place for points), so it
 * never touches a neighbouring quad's slot.
 *
 * The exact cases are copies, not arithmetic: a power-of-two grid in the
 * bake's mode copies the level-j block into the output; a point on the
 * lattice of level j (fractions exactly 0) returns the one texel it falls
 * on.  Everything else is bilinear on the block's lattice (texel centres at
 * (i + 0.5) / 2^j for centers, vertices at i / 2^j for vertices), clamped
 * to the block, and, between two levels, a linear blend in log2(rate).
 * Interpolation is in float (interp.h: why there).  An interpolated grid
 * (grid_interpolated) fetches its blocks once and does the lerps separably,
 * in the same order as a point lookup, so a grid is bit for bit its points
 * looked up one by one.
 */
#include "sampler/interp.h"
#include "sampler/sampler_internal.h"

#include "core/checked.h"
#include "core/names.h"

#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

enum { SAMPLER_DEFAULT_CACHE = 256u << 20, SAMPLER_MAX_MANIFEST = 1u << 30 };

/* pb_sampler.serial: never 0 (0 marks an empty memo). */
static _Atomic uint64_t sampler_serials = 1;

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
    s->serial = atomic_fetch_add(&sampler_serials, 1);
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
    char names[256];
    return pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                        "no subdiv named '%s' (the bake has: %s)", name,
                        pb_name_list(names, sizeof names, s->subdivs, s->subdiv_count,
                                     sizeof s->subdivs[0], offsetof(pb_sampler_subdiv, name)));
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
    char names[256];
    return pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                        "no variable named '%s' (the bake has: %s)", name,
                        pb_name_list(names, sizeof names, s->variables, s->variable_count,
                                     sizeof s->variables[0], offsetof(pb_sampler_variable, name)));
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

/* pb_sampler_ptex without the NULL checks, inline for pb_sampler_point. */
static inline __attribute__((always_inline)) pb_result ptex_of(const pb_sampler *s, size_t subdiv,
                                                               uint32_t face, uint32_t quad,
                                                               uint32_t *out_ptex, pb_error *err)
{
    if (subdiv >= s->subdiv_count)
        return pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                            "subdiv %zu: the bake has %zu", subdiv, s->subdiv_count);
    const pb_sampler_subdiv *sd = &s->subdivs[subdiv];
    if (face >= sd->face_count || quad >= sd->face_quads[face])
        return pb_error_set(err, PB_ERR_NOT_FOUND, s->manifest_path, 0,
                            "subdiv '%s' has no face %u quad %u (%zu %s%s)", sd->name,
                            (unsigned)face, (unsigned)quad, sd->face_count,
                            pb_plural(sd->face_count, "face", "faces"),
                            face < sd->face_count ? ", fewer quads on that face" : "");
    *out_ptex = sd->face_first[face] + quad;
    return PB_OK;
}

pb_result pb_sampler_ptex(const pb_sampler *s, size_t subdiv, uint32_t face, uint32_t quad,
                          uint32_t *out_ptex, pb_error *err)
{
    if (!s || !out_ptex)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "sampler_ptex: NULL argument");
    return ptex_of(s, subdiv, face, quad, out_ptex, err);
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
        r = pb_error_set(
            err, PB_ERR_INVALID_INPUT, f->path, 0,
            "%u %s; variable '%s' needs %u (channels + coverage)", (unsigned)info->channel_count,
            pb_plural(info->channel_count, "channel", "channels"), var->name, (unsigned)nc);
    else if (info->supplied_level_count < (size_t)f->k + 1 || info->level_count < (size_t)f->k + 1)
        r = pb_error_set(err, PB_ERR_INVALID_INPUT, f->path, 0,
                         "%zu %s; the manifest says K = %d (K + 1 levels)",
                         info->supplied_level_count,
                         pb_plural(info->supplied_level_count, "level", "levels"), (int)f->k);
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
    f->point_map = NULL; /* the baker writes the manifest's order: usually the identity */
    for (uint32_t c = 0; c < nc; c++)
        if (f->map[c] != c)
            f->point_map = f->map;
    r = pb_tile_cache_add_source(s->cache, tex, &f->source, err);
    if (r != PB_OK) {
        pb_texture_close(tex);
        return r;
    }
    f->tex = tex;
    return PB_OK;
}

/* file_ready's first use of a file, and its failures. */
static pb_result file_open_slow(pb_sampler *s, pb_sampler_file *f, int state, pb_sampler_file **out,
                                pb_error *err)
{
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

static inline __attribute__((always_inline)) pb_result
file_ready(pb_sampler *s, uint32_t index, pb_sampler_file **out, pb_error *err)
{
    pb_sampler_file *f = &s->files[index];
    const int state = atomic_load_explicit(&f->state, memory_order_acquire);
    if (state == 1) { /* open: a file once ready stays ready */
        *out = f;
        return PB_OK;
    }
    return file_open_slow(s, f, state, out, err);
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

static inline __attribute__((always_inline)) pb_result
resolve(pb_sampler *s, size_t subdiv, uint32_t ptex, size_t variable, quad_ref *out, pb_error *err)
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

/* The tile-cache rectangle of texels [x0, x0+w) x [y0, y0+h) of the
 * quad's level-j block. */
static pb_tile_rect block_rect(const pb_sampler *s, const quad_ref *q, int32_t j, uint32_t x0,
                               uint32_t y0, uint32_t w, uint32_t h, float *out)
{
    const uint32_t b = block_side(s, j);
    const pb_tile_rect rect = {
        (size_t)(q->rec->k - j), q->rec->col * b + x0, q->rec->row * b + y0, w, h, out};
    return rect;
}

/* Copies `n` rectangles of the quad's file (one cache lock for the hits). */
static pb_result copy_rects(pb_sampler *s, const quad_ref *q, const pb_tile_rect *rects, size_t n,
                            pb_error *err)
{
    pb_result r = pb_tile_cache_copy_rects(s->cache, &q->file->source, rects, n, q->file->map,
                                           q->stride, err);
    if (r != PB_OK && err && err->file[0] == '\0')
        snprintf(err->file, sizeof err->file, "%s", q->file->path);
    return r;
}

/* Copies texels [x0, x0+w) x [y0, y0+h) of the quad's level-j block. */
static pb_result copy_block_rect(pb_sampler *s, const quad_ref *q, int32_t j, uint32_t x0,
                                 uint32_t y0, uint32_t w, uint32_t h, float *out, pb_error *err)
{
    const pb_tile_rect rect = block_rect(s, q, j, x0, y0, w, h, out);
    return copy_rects(s, q, &rect, 1, err);
}

/* Where coordinate u falls on level j's lattice (texel centres or
 * vertices), clamped to the block: the sites i0 and i1 it reads and the
 * weight f of i1.  Exactly on a site, or clamped, i1 == i0 and f == 0, so
 * the lerp a + (a - a) * 0 returns the stored texel: exact lookups stay
 * copies without a branch. */
typedef struct lattice_pos {
    uint32_t i0, i1;
    float f;
} lattice_pos;

/* The lattice of one level as numbers: u maps to u * scale - offset,
 * clamped to [0, last]. */
typedef struct lattice_map {
    double scale, offset;
    uint32_t last;
} lattice_map;

static lattice_map lattice_of(const pb_sampler *s, int32_t j)
{
    const lattice_map m = {(double)(1u << j), s->mode == PB_SAMPLE_CENTERS ? 0.5 : 0.0,
                           block_side(s, j) - 1};
    return m;
}

static inline __attribute__((always_inline)) lattice_pos lattice_on(const lattice_map *m, double u)
{
    double x = u * m->scale - m->offset;
    x = x < 0 ? 0 : x > m->last ? m->last : x;
    uint32_t i = (uint32_t)x;
    if (i > m->last)
        i = m->last;
    const double f = x - i;
    lattice_pos p = {i, i, 0.0f};
    if (f > 0 && i < m->last) {
        p.i1 = i + 1;
        p.f = (float)f;
    }
    return p;
}

static inline __attribute__((always_inline)) lattice_pos lattice_at(const pb_sampler *s, int32_t j,
                                                                    double u)
{
    const lattice_map m = lattice_of(s, j);
    return lattice_on(&m, u);
}

/* Every interpolated value, grid or point, is the same sequence of lerps
 * (interp.h): across the two lattice rows first (at the point's v), then
 * between the two columns (at its u), then between the two levels, so a
 * grid is bit for bit its points; float is what lets a grid run at a few ns
 * per point. */

/* MAX_STRIDE: 4 channels + coverage, the most a variable has.
 * BLOCKS_FLOATS: the blocks of levels 5 and 4 (vertices) at that stride. */
enum {
    MAX_STRIDE = 5,
    GRID_SIDE = 257,
    BLOCKS_FLOATS = (33 * 33 + 17 * 17) * MAX_STRIDE,
    BLOCKS_MAX_SIDE = 33
};
_Static_assert(BLOCKS_FLOATS / 2 >= 2 * GRID_SIDE * MAX_STRIDE, "two rows per level fit");

/* A per-thread memo of the last quad's blocks, for a renderer that shades
 * a grid point by point (bench_sampler's "coherent" set): on the third
 * lookup in a row in the same quad and level(s) the whole blocks are
 * copied once from the cache into the memo (up to 27.5 KB: a caller that
 * makes only a few lookups per quad would pay that copy for nothing), and further lookups there
 * read the memo: no lock, no hash probe.  It is a copy, not a pointer to
 * cached tiles, so eviction cannot invalidate it and the cache's cap holds
 * as before (the memo is BLOCKS_FLOATS per thread outside it, and its
 * lookups are not counted as cache hits); the key carries the sampler's
 * unique serial (a sampler closed and another opened at the same address
 * is not mistaken for it).  A random lookup pays only the compares. */
typedef struct memo_key {
    uint64_t serial;
    const pb_sampler_quad_rec *rec;
    const pb_sampler_file *file;
    int32_t j0, levels;
} memo_key;

/* A grid asks the same quad and rate point after point, so the memo also
 * keeps what the previous call derived from them: pb_sampler_point's
 * (face, quad, variable) -> quad_ref (the tables are immutable once open,
 * and a file once ready stays ready, so a quad_ref stays valid for the
 * sampler's life; ref_serial 0: none), and the level(s) and blend weight
 * of the previous rate (rate_serial 0: none). */
typedef struct point_memo {
    memo_key last;   /* the previous lookup's */
    uint32_t run;    /* lookups in a row with that key */
    memo_key filled; /* the blocks in texels (serial 0: none) */
    uint32_t b[2];
    size_t offset[2];
    uint64_t ref_serial;
    size_t ref_subdiv, ref_variable;
    uint32_t ref_face, ref_quad;
    quad_ref ref;
    uint64_t reader_serial; /* the tile cache's record of this thread */
    pb_tile_reader *reader;
    uint64_t rate_serial;
    const pb_sampler_quad_rec *rate_rec;
    double rate, rate_t;
    int32_t rate_j0;
    /* pb_sampler_point's previous arguments but (u, v), when that call was
     * served from the blocks: a call with the same ones is too, with what
     * it needs at hand (hot_serial 0: none; memo_fill clears it). */
    uint64_t hot_serial;
    size_t hot_subdiv, hot_variable;
    uint32_t hot_face, hot_quad, hot_stride;
    double hot_du, hot_dv;
    int32_t hot_levels;
    float hot_t;
    lattice_map hot_lattice[2];
    const float *hot_block[2];
    size_t hot_row[2]; /* floats per block row */
    float texels[BLOCKS_FLOATS];
} point_memo;

static _Thread_local point_memo memo;

/* Field by field against values in registers: with a key built on the
 * stack and compared to the memo, gcc merged j0 and levels into one 64-bit
 * load of two fresh 32-bit stores, a store-forwarding stall that took
 * about half of sample_point's time on memo hits (perf, bench_sampler's
 * grid set). */
static int key_is(const memo_key *k, uint64_t serial, const pb_sampler_quad_rec *rec,
                  const pb_sampler_file *file, int32_t j0, int32_t levels)
{
    return k->serial == serial && k->rec == rec && k->file == file && k->j0 == j0 &&
           k->levels == levels;
}

/* Fills the memo with key's blocks (PB_ERR_LIMIT: they do not fit). */
static pb_result memo_fill(pb_sampler *s, point_memo *m, const quad_ref *q, const memo_key *key,
                           pb_error *err)
{
    m->filled.serial = 0;
    m->hot_serial = 0;
    pb_tile_rect rects[2];
    size_t at = 0;
    for (int32_t e = 0; e < key->levels; e++) {
        const uint32_t b = block_side(s, key->j0 + e);
        if (b > BLOCKS_MAX_SIDE || at + (size_t)b * b * q->stride > BLOCKS_FLOATS)
            return PB_ERR_LIMIT;
        m->b[e] = b;
        m->offset[e] = at;
        rects[e] = block_rect(s, q, key->j0 + e, 0, 0, b, b, m->texels + at);
        at += (size_t)b * b * q->stride;
    }
    pb_result r = copy_rects(s, q, rects, (size_t)key->levels, err);
    if (r == PB_OK)
        m->filled = *key;
    return r;
}

static void memo_value(const pb_sampler *s, const point_memo *m, int32_t j, int32_t e, double u,
                       double v, uint32_t stride, float *out)
{
    const lattice_pos x = lattice_at(s, j + e, u), y = lattice_at(s, j + e, v);
    const float *blk = m->texels + m->offset[e];
    const size_t row = (size_t)m->b[e] * stride;
    const float *r0 = blk + y.i0 * row, *r1 = blk + y.i1 * row;
    pb_bilerp(r0 + x.i0 * stride, r0 + x.i1 * stride, r1 + x.i0 * stride, r1 + x.i1 * stride, x.f,
              y.f, NULL, stride, out);
}

/* memo_value and the blend of sample_point, with what they derive from the
 * quad and rate kept in the memo: the same arithmetic, so the same bits. */
static inline void hot_level_value(const point_memo *m, int32_t e, double u, double v, float *out)
{
    const lattice_pos x = lattice_on(&m->hot_lattice[e], u), y = lattice_on(&m->hot_lattice[e], v);
    const uint32_t stride = m->hot_stride;
    const float *r0 = m->hot_block[e] + y.i0 * m->hot_row[e];
    const float *r1 = m->hot_block[e] + y.i1 * m->hot_row[e];
    if (stride == 4)
        pb_bilerp4(r0 + x.i0 * 4, r0 + x.i1 * 4, r1 + x.i0 * 4, r1 + x.i1 * 4, x.f, y.f, out);
    else
        pb_bilerp(r0 + x.i0 * stride, r0 + x.i1 * stride, r1 + x.i0 * stride, r1 + x.i1 * stride,
                  x.f, y.f, NULL, stride, out);
}

static void hot_value(const point_memo *m, double u, double v, float *out)
{
    if (m->hot_levels == 1) {
        hot_level_value(m, 0, u, v, out);
        return;
    }
    float a[MAX_STRIDE], b[MAX_STRIDE];
    hot_level_value(m, 0, u, v, a);
    hot_level_value(m, 1, u, v, b);
    for (uint32_t c = 0; c < m->hot_stride; c++)
        out[c] = pb_lerpf(a[c], b[c], m->hot_t);
}

/* The level (or two) a rate reads: j0 and the weight t of j0 + 1. */
static int32_t rate_levels(int32_t k, double rate, double *t)
{
    /* A power of two (a renderer's common case) has its log2 in its
     * exponent bits: the same value log2 returns, without the call. */
    uint64_t bits;
    memcpy(&bits, &rate, sizeof bits);
    const int pow2 = (bits & 0xfffffffffffffull) == 0;
    double level = rate <= 1.0 ? 0.0 : pow2 ? (double)((int)(bits >> 52) - 1023) : log2(rate);
    *t = 0.0;
    if (level >= k)
        return k;
    int32_t j0 = (int32_t)level; /* level >= 0: truncation is floor, without the libm call */
    *t = level - j0;
    return j0;
}

/* The bilinear values of levels j0 .. j0 + n - 1 at (u, v) into
 * out[e * stride ...], read in place from cached tiles: pb_tile_cache_bilinear's
 * direct case, inline (a random lookup's instructions decide whether the
 * processor overlaps its texel fetch with the next lookup's).  0, with
 * nothing written, when a footprint is not in one cached tile. */
static inline __attribute__((always_inline)) int
point_in_place(pb_sampler *s, pb_tile_reader *reader, const quad_ref *q, double u, double v,
               int32_t j0, size_t n, float *out)
{
    pb_tile_cache_hot *hot = pb_tile_cache_hot_part(s->cache);
    const pb_tile_source *src = &q->file->source;
    const uint32_t tw = src->tile_width, th = src->tile_height, nc = src->channel_count;
    const float *r0[2], *r1[2];
    size_t dx[2];
    float fx[2], fy[2];
    size_t e = 0;
    pb_epoch_enter(&hot->readers, reader);
    for (; e < n; e++) {
        const int32_t j = j0 + (int32_t)e;
        const lattice_pos x = lattice_at(s, j, u), y = lattice_at(s, j, v);
        const uint32_t b = block_side(s, j);
        const uint32_t x0 = q->rec->col * b + x.i0, x1 = x0 + (x.i1 - x.i0);
        const uint32_t y0 = q->rec->row * b + y.i0, y1 = y0 + (y.i1 - y.i0);
        const uint32_t tx = src->pow2 ? x0 >> src->shift_x : x0 / tw;
        const uint32_t ty = src->pow2 ? y0 >> src->shift_y : y0 / th;
        if ((src->pow2 ? x1 >> src->shift_x : x1 / tw) != tx ||
            (src->pow2 ? y1 >> src->shift_y : y1 / th) != ty)
            goto not_in_place;
        const float *data =
            pb_tile_hit(s->cache, reader, pb_tile_slot_of(src, (size_t)(q->rec->k - j), tx, ty));
        if (!data)
            goto not_in_place;
        const size_t row = (size_t)tw * nc;
        r0[e] = data + (y0 - ty * th) * row + (size_t)(x0 - tx * tw) * nc;
        r1[e] = r0[e] + (y1 - y0) * row;
        dx[e] = (size_t)(x1 - x0) * nc;
        fx[e] = x.f;
        fy[e] = y.f;
        __builtin_prefetch(r0[e]);
        __builtin_prefetch(r1[e]);
    }
    /* The identity map and the common strides as constants: loops without
     * the map's loads, four channels in one vector. */
    const uint32_t *map = q->file->point_map;
    for (e = 0; e < n; e++) {
        const float *a = r0[e], *b = r1[e];
        float *o = out + e * q->stride;
        if (map)
            pb_bilerp(a, a + dx[e], b, b + dx[e], fx[e], fy[e], map, q->stride, o);
        else if (q->stride == 4)
            pb_bilerp4(a, a + dx[e], b, b + dx[e], fx[e], fy[e], o);
        else if (q->stride == 2)
            pb_bilerp(a, a + dx[e], b, b + dx[e], fx[e], fy[e], NULL, 2, o);
        else
            pb_bilerp(a, a + dx[e], b, b + dx[e], fx[e], fy[e], NULL, q->stride, o);
    }
    pb_epoch_leave(reader);
    return 1;
not_in_place:
    pb_epoch_leave(reader);
    /* the general path counts these levels' hits again */
    atomic_store_explicit(&reader->hits,
                          atomic_load_explicit(&reader->hits, memory_order_relaxed) - e,
                          memory_order_relaxed);
    return 0;
}

/* The paint at (u, v) for a dicing rate `rate` (> 0). */
static inline __attribute__((always_inline)) pb_result
sample_point(pb_sampler *s, point_memo *m, const quad_ref *q, double u, double v, double rate,
             float *out, int *from_blocks, pb_error *err)
{
    double t;
    int32_t j0;
    if (m->rate_serial == s->serial && m->rate_rec == q->rec && m->rate == rate) {
        j0 = m->rate_j0; /* log2 of the same rate for the same quad: the same result */
        t = m->rate_t;
    } else {
        j0 = rate_levels(q->rec->k, rate, &t);
        m->rate_serial = s->serial;
        m->rate_rec = q->rec;
        m->rate = rate;
        m->rate_j0 = j0;
        m->rate_t = t;
    }
    const int32_t levels = t > 0.0 ? 2 : 1;
    if (key_is(&m->last, s->serial, q->rec, q->file, j0, levels)) {
        m->run++;
    } else {
        m->run = 1;
        m->last = (memo_key){s->serial, q->rec, q->file, j0, levels};
    }
    if (m->run >= 3 && (key_is(&m->filled, s->serial, q->rec, q->file, j0, levels) ||
                        memo_fill(s, m, q, &m->last, NULL) == PB_OK)) {
        *from_blocks = 1;
        if (levels == 1) {
            memo_value(s, m, j0, 0, u, v, q->stride, out);
            return PB_OK;
        }
        float a[MAX_STRIDE], b[MAX_STRIDE];
        memo_value(s, m, j0, 0, u, v, q->stride, a);
        memo_value(s, m, j0, 1, u, v, q->stride, b);
        for (uint32_t c = 0; c < q->stride; c++)
            out[c] = pb_lerpf(a[c], b[c], (float)t);
        return PB_OK;
    }
    *from_blocks = 0;
    if (m->reader_serial != s->serial) {
        m->reader = pb_tile_cache_reader(s->cache);
        if (!m->reader)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
        m->reader_serial = s->serial;
    }
    const size_t n = t > 0.0 ? 2 : 1;
    float a[2 * MAX_STRIDE];
    if (!point_in_place(s, m->reader, q, u, v, j0, n, a)) {
        /* a tile not cached, or a footprint across a tile border */
        pb_tile_bilinear fp[2];
        for (size_t e = 0; e < n; e++) {
            const int32_t j = j0 + (int32_t)e;
            const lattice_pos x = lattice_at(s, j, u), y = lattice_at(s, j, v);
            const uint32_t b = block_side(s, j);
            const uint32_t bx = q->rec->col * b, by = q->rec->row * b;
            fp[e] = (pb_tile_bilinear){
                (size_t)(q->rec->k - j), bx + x.i0, bx + x.i1, by + y.i0, by + y.i1, x.f, y.f};
        }
        pb_result r = pb_tile_cache_bilinear(s->cache, m->reader, &q->file->source, fp, n,
                                             q->file->point_map, q->stride, a, err);
        if (r != PB_OK) {
            if (err && err->file[0] == '\0')
                snprintf(err->file, sizeof err->file, "%s", q->file->path);
            return r;
        }
    }
    for (uint32_t c = 0; n == 2 && c < q->stride; c++)
        a[c] = pb_lerpf(a[c], a[q->stride + c], (float)t);
    for (uint32_t c = 0; c < q->stride; c++) /* not a memcpy call: 4-5 floats */
        out[c] = a[c];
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

/* An interpolated grid.  u depends on the column only and v on the row
 * only, so the lattice positions are computed once per column and once
 * per row; per output row each level's two lattice rows are lerped once
 * into vrow (the row at v), and a point is then one lerp per level between
 * two vrow entries and one between the levels, with no branch.  The texels
 * come from the cache in one call per grid when both levels' blocks fit in
 * BLOCKS_FLOATS (K <= 5, and K = 6 for one level of up to 3 channels), so
 * the lock is taken once per grid and each tile found once;
 * larger blocks are fetched in bands of rows, as many as fit.  Grids
 * up to GRID_SIDE points wide from blocks up to GRID_SIDE texels wide (K <=
 * 8); larger ones go point by point.  About 45 KB of stack. */

typedef struct grid_col {
    uint32_t o0, o1; /* offsets of the two lattice columns in vrow */
    float f;
} grid_col;

typedef struct grid_level {
    int32_t j;
    uint32_t b;
    grid_col cols[GRID_SIDE];
    float vrow[GRID_SIDE * MAX_STRIDE];
} grid_level;

/* One output row; `stride` and `two` are constants where it is inlined
 * (grid_row_any), so the channel loop unrolls and the branch folds. */
static inline __attribute__((always_inline)) void
grid_row(const grid_level *lv, uint32_t n, uint32_t stride, int two, float t, float *out)
{
    const float *v0 = lv[0].vrow, *v1 = lv[1].vrow;
    for (uint32_t col = 0; col < n; col++, out += stride) {
        /* pointers first: with o0 + c in uint32_t the compiler must allow
         * for a wrap and loads the channels one by one */
        const grid_col c0 = lv[0].cols[col], c1 = lv[two ? 1 : 0].cols[col];
        const float *a0 = v0 + c0.o0, *a1 = v0 + c0.o1, *b0 = v1 + c1.o0, *b1 = v1 + c1.o1;
        if (stride == 4) { /* one vector (interp.h): the same operations per lane */
            pb_float4 a = pb_load4(a0) + (pb_load4(a1) - pb_load4(a0)) * c0.f;
            if (two) {
                const pb_float4 b = pb_load4(b0) + (pb_load4(b1) - pb_load4(b0)) * c1.f;
                a = a + (b - a) * t;
            }
            __builtin_memcpy(out, &a, sizeof a);
            continue;
        }
        for (uint32_t c = 0; c < stride; c++) {
            float a = pb_lerpf(a0[c], a1[c], c0.f);
            if (two)
                a = pb_lerpf(a, pb_lerpf(b0[c], b1[c], c1.f), t);
            out[c] = a;
        }
    }
}

static void grid_row_any(const grid_level *lv, uint32_t n, uint32_t stride, int two, float t,
                         float *out)
{
    switch (stride * 2 + (two ? 1 : 0)) {
    case 4:
        grid_row(lv, n, 2, 0, t, out);
        break;
    case 5:
        grid_row(lv, n, 2, 1, t, out);
        break;
    case 6:
        grid_row(lv, n, 3, 0, t, out);
        break;
    case 7:
        grid_row(lv, n, 3, 1, t, out);
        break;
    case 8:
        grid_row(lv, n, 4, 0, t, out);
        break;
    case 9:
        grid_row(lv, n, 4, 1, t, out);
        break;
    case 10:
        grid_row(lv, n, 5, 0, t, out);
        break;
    case 11:
        grid_row(lv, n, 5, 1, t, out);
        break;
    default:
        grid_row(lv, n, stride, two, t, out);
        break;
    }
}

static pb_result grid_interpolated(pb_sampler *s, const quad_ref *q, uint32_t rate,
                                   pb_sample_mode mode, float *out, pb_error *err)
{
    double t;
    const int32_t j0 = rate_levels(q->rec->k, (double)rate, &t);
    const int level_count = t > 0.0 ? 2 : 1;
    const uint32_t per_row = mode == PB_SAMPLE_VERTICES ? rate + 1 : rate;
    const uint32_t stride = q->stride;
    grid_level lv[2];
    float scratch[BLOCKS_FLOATS];
    size_t need = 0;
    for (int e = 0; e < level_count; e++) {
        lv[e].j = j0 + e;
        lv[e].b = block_side(s, lv[e].j);
        need += (size_t)lv[e].b * lv[e].b * stride;
        for (uint32_t col = 0; col < per_row; col++) {
            double u, v;
            pb_grid_point_uv(rate, mode, col, &u, &v);
            const lattice_pos p = lattice_at(s, lv[e].j, u);
            lv[e].cols[col] = (grid_col){p.i0 * stride, p.i1 * stride, p.f};
        }
    }
    /* whole blocks: level e's at blocks[e]; else two rows per level */
    const int whole = need <= BLOCKS_FLOATS;
    const float *blocks[2] = {scratch, scratch};
    /* else level e holds lattice rows [band_lo, band_lo + band_n) */
    uint32_t band_lo[2] = {0, 0}, band_n[2] = {0, 0};
    if (whole) {
        pb_tile_rect rects[2];
        float *at = scratch;
        for (int e = 0; e < level_count; e++) {
            rects[e] = block_rect(s, q, lv[e].j, 0, 0, lv[e].b, lv[e].b, at);
            blocks[e] = at;
            at += (size_t)lv[e].b * lv[e].b * stride;
        }
        pb_result r = copy_rects(s, q, rects, (size_t)level_count, err);
        if (r != PB_OK)
            return r;
    }
    for (uint32_t row = 0; row < per_row; row++) {
        double u, v;
        pb_grid_point_uv(rate, mode, (size_t)row * per_row, &u, &v);
        lattice_pos y[2];
        const float *r0[2], *r1[2];
        pb_tile_rect rects[4];
        size_t rect_count = 0;
        for (int e = 0; e < level_count; e++) {
            y[e] = lattice_at(s, lv[e].j, v);
            const size_t row_floats = (size_t)lv[e].b * stride;
            if (whole) {
                r0[e] = blocks[e] + y[e].i0 * row_floats;
                r1[e] = blocks[e] + y[e].i1 * row_floats;
                continue;
            }
            float *slot = scratch + (size_t)e * (BLOCKS_FLOATS / 2);
            if (y[e].i0 < band_lo[e] || y[e].i1 >= band_lo[e] + band_n[e]) {
                /* as many rows from i0 down as fit: rows are read in
                 * order, so one cache call serves several output rows */
                const uint32_t fit = (uint32_t)((BLOCKS_FLOATS / 2) / row_floats);
                band_lo[e] = y[e].i0;
                band_n[e] = fit < lv[e].b - y[e].i0 ? fit : lv[e].b - y[e].i0;
                rects[rect_count++] =
                    block_rect(s, q, lv[e].j, 0, band_lo[e], lv[e].b, band_n[e], slot);
            }
            r0[e] = slot + (y[e].i0 - band_lo[e]) * row_floats;
            r1[e] = slot + (y[e].i1 - band_lo[e]) * row_floats;
        }
        if (rect_count) {
            pb_result r = copy_rects(s, q, rects, rect_count, err);
            if (r != PB_OK)
                return r;
        }
        for (int e = 0; e < level_count; e++) {
            const size_t row_floats = (size_t)lv[e].b * stride;
            const float *a = r0[e], *b = r1[e];
            const float f = y[e].f;
            float *vr = lv[e].vrow;
            /* The analyzer cannot see copy_rects (tile_cache.c) fill the
             * scratch these rows point into. */
            for (size_t x = 0; x < row_floats; x++)
                vr[x] = pb_lerpf(a[x], b[x], f); /* NOLINT(clang-analyzer-core.CallAndMessage) */
        }
        grid_row_any(lv, per_row, stride, level_count == 2, (float)t,
                     out + (size_t)row * per_row * stride);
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
    const uint32_t per_row = mode == PB_SAMPLE_VERTICES ? rate + 1 : rate;
    if (block_side(s, q.rec->k) <= GRID_SIDE && per_row <= GRID_SIDE)
        return grid_interpolated(s, &q, rate, mode, out, err);
    const size_t points = pb_grid_point_count(rate, mode);
    for (size_t p = 0; p < points; p++) {
        double u, v;
        pb_grid_point_uv(rate, mode, p, &u, &v);
        int from_blocks;
        r = sample_point(s, &memo, &q, u, v, (double)rate, out + p * q.stride, &from_blocks, err);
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
    if (!(du > 0.0 && du <= DBL_MAX && dv > 0.0 && dv <= DBL_MAX)) /* NaN fails too */
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "sampler_point: du, dv = %g, %g must be positive and finite", du, dv);
    /* The one TLS address computation of the call.  Laundered through an
     * empty asm: with &memo a known constant, gcc recomputed it (a
     * __tls_get_addr call) at every use, 8 times per random lookup. */
    point_memo *m = &memo;
    __asm__("" : "+r"(m));
    if (m->hot_serial == s->serial && m->hot_face == face && m->hot_quad == quad &&
        m->hot_du == du && m->hot_dv == dv && m->hot_subdiv == subdiv &&
        m->hot_variable == variable) {
        hot_value(m, u, v, out);
        return PB_OK;
    }
    quad_ref q;
    if (m->ref_serial == s->serial && m->ref_face == face && m->ref_quad == quad &&
        m->ref_subdiv == subdiv && m->ref_variable == variable) {
        q = m->ref; /* the previous call's quad: already checked and resolved */
    } else {
        uint32_t ptex = 0; /* set on PB_OK (gcc cannot see pb_error_set never returns it) */
        pb_result r = ptex_of(s, subdiv, face, quad, &ptex, err);
        if (r != PB_OK)
            return r;
        r = resolve(s, subdiv, ptex, variable, &q, err);
        if (r != PB_OK)
            return r;
        m->ref_serial = s->serial;
        m->ref_subdiv = subdiv;
        m->ref_variable = variable;
        m->ref_face = face;
        m->ref_quad = quad;
        m->ref = q;
    }
    /* fmax without the libm call: both are finite and positive here */
    const double ru = 1.0 / du, rv = 1.0 / dv, rate = ru > rv ? ru : rv;
    int from_blocks;
    pb_result r = sample_point(s, m, &q, u, v, rate, out, &from_blocks, err);
    if (r == PB_OK && from_blocks) {
        m->hot_serial = s->serial;
        m->hot_subdiv = subdiv;
        m->hot_variable = variable;
        m->hot_face = face;
        m->hot_quad = quad;
        m->hot_du = du;
        m->hot_dv = dv;
        m->hot_stride = q.stride;
        m->hot_levels = m->filled.levels;
        m->hot_t = (float)m->rate_t;
        for (int32_t e = 0; e < m->hot_levels; e++) {
            m->hot_lattice[e] = lattice_of(s, m->filled.j0 + e);
            m->hot_block[e] = m->texels + m->offset[e];
            m->hot_row[e] = (size_t)m->b[e] * q.stride;
        }
    }
    return r;
}
