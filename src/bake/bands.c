/* An atlas group's levels a band of tile rows at a time (bands.h).
 *
 * Design.  A group's atlas file is a function of its texels, tile by tile
 * (docs/texture-files.md), so its levels need not exist whole: each level
 * finer than the coarsest is cut into bands one tile high, a band's texels
 * are allocated when a quad first writes into it, and the quad that was
 * the last to meet it (a count per band of the quads not yet stored)
 * encodes its tiles, for every variable, with the texture layer's tile
 * encoder of that variable's file and appends the bytes to the file's
 * spool, a temporary file beside the output.  Once the group is complete
 * its files are assembled from the spools in the order the format wants
 * (pb_texture_writer_write_level_encoded), byte for byte the file its
 * whole levels would give.  The coarsest level stays whole: it holds one
 * block per quad, and an OpenEXR mipmap filters its coarser levels from it.
 * The design stays simple because quads are shaded in slot order (the
 * work list is sorted by K, then ptex, which is slot order): the bands
 * being filled at any time are the one or two slot rows the threads are
 * in, so a count per band is all the bookkeeping needed, and one lock per
 * file (its encoder and spool) lets the variables' files be encoded in
 * parallel while other threads go on shading.
 *
 * An incremental bake goes through the bands too (copy.h): the quads the
 * old file gives are counted as stored without texels, a band of tiles
 * all copied is never allocated (its tiles are taken as the old file
 * stores them when the file is assembled), and a band that a fresh quad
 * meets has, when first used, the old tiles it needs decoded into it
 * before the fresh quads are written over their slots.
 *
 * Memory: per level, the bands of the slot rows in progress (a band is
 * the level's width, at most 2^17 texels, by one tile), the coarsest
 * level, and 24 bytes per spooled tile; the compressed tiles are on disk. */
#define _GNU_SOURCE
#include "bake/bands.h"
#include "bake/copy.h"

#include "core/checked.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <string.h>
#include <unistd.h>

typedef struct spooled_tile {
    uint64_t offset;
    uint32_t size, crc;
    int old; /* the old file's, as stored (copy.h) */
} spooled_tile;

/* One variable's file. */
typedef struct band_file {
    pthread_mutex_t lock; /* the encoder and the spool */
    pb_texture_tile_encoder *encoder;
    int spool;    /* -1 until the first band */
    uint64_t end; /* of the spool */
    size_t file_index;
    size_t stride;                     /* channels + coverage */
    float **bands[PB_MAX_K + 1];       /* level j >= 1: per band, or NULL */
    spooled_tile *tiles[PB_MAX_K + 1]; /* level j >= 1: row-major */
    float *coarsest;                   /* level 0, whole */
    const bake_copy_file *old;         /* incremental: the old file, or NULL */
    unsigned char *read;               /* the assembly's buffer */
    size_t read_capacity;
    char *shown; /* its path in tmp_dir, for messages: made once (file_shown) */
} band_file;

struct bake_bands {
    const bake_plan *plan;
    size_t subdiv;
    const bake_group *group;
    uint32_t band;         /* rows: the group's files' tile side (pb_bake_file_tile) */
    pthread_mutex_t alloc; /* allocating a band */
    uint32_t width[PB_MAX_K + 1], height[PB_MAX_K + 1], count[PB_MAX_K + 1];
    atomic_uint *remaining[PB_MAX_K + 1]; /* level j >= 1: per band, quads not stored */
    band_file *files;                     /* per variable */
};

static uint32_t tiles_across(const bake_bands *b, uint32_t width)
{
    return (width + b->band - 1) / b->band;
}

/* `rows` x width texels of variable v with its default and coverage 0. */
static float *default_texels(const bake_bands *b, size_t v, size_t rows, uint32_t width)
{
    const pb_scene_variable *var = &b->plan->scene->variables[v];
    const size_t stride = var->channels + 1;
    size_t texels = 0;
    if (!pb_mul_size(rows, width, &texels))
        return NULL;
    float *p = pb_calloc_array(texels ? texels : 1, stride * sizeof(float));
    for (size_t t = 0; p && t < texels; t++)
        for (uint32_t c = 0; c < var->channels; c++)
            p[t * stride + c] = (float)var->default_value[c];
    return p;
}

/* The quads of the group whose slot rows meet band `band` of level j. */
static uint32_t quads_meeting(const bake_group *g, uint32_t bsz, uint32_t rows, uint32_t band,
                              uint32_t height)
{
    const uint32_t y0 = band * rows, y1 = (band + 1) * rows < height ? (band + 1) * rows : height;
    uint32_t n = 0;
    for (uint32_t r = y0 / bsz; r <= (y1 - 1) / bsz && r < g->rows; r++)
        n += g->count - r * g->cols < g->cols ? g->count - r * g->cols : g->cols;
    return n;
}

pb_result pb_bake_bands_create(const bake_plan *plan, size_t s, size_t g, bake_bands **out,
                               pb_error *err)
{
    *out = NULL;
    const bake_group *gr = &plan->subs[s].groups[g];
    bake_bands *b = calloc(1, sizeof *b);
    if (!b)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    b->plan = plan;
    b->subdiv = s;
    b->group = gr;
    b->band = plan->var_count ? pb_bake_file_tile(plan, &plan->files[gr->file_index[0]])
                              : PB_TEXTURE_DEFAULT_TILE;
    pthread_mutex_init(&b->alloc, NULL);
    b->files = pb_calloc_array(plan->var_count ? plan->var_count : 1, sizeof *b->files);
    int ok = b->files != NULL;
    for (size_t v = 0; ok && v < plan->var_count; v++) {
        band_file *f = &b->files[v];
        pthread_mutex_init(&f->lock, NULL);
        f->spool = -1;
        f->file_index = gr->file_index[v];
        f->stride = plan->scene->variables[v].channels + 1;
    }
    for (uint32_t j = 0; ok && j <= gr->k; j++) {
        const uint32_t bsz = pb_bake_block_size(j, plan->o.sample);
        b->width[j] = gr->cols * bsz;
        b->height[j] = gr->rows * bsz;
        b->count[j] = (b->height[j] + b->band - 1) / b->band;
        if (j == 0)
            continue;
        b->remaining[j] = pb_calloc_array(b->count[j], sizeof(atomic_uint));
        ok = b->remaining[j] != NULL;
        for (uint32_t band = 0; ok && band < b->count[j]; band++)
            atomic_init(&b->remaining[j][band],
                        quads_meeting(gr, bsz, b->band, band, b->height[j]));
        for (size_t v = 0; ok && v < plan->var_count; v++) {
            band_file *f = &b->files[v];
            f->bands[j] = pb_calloc_array(b->count[j], sizeof(float *));
            f->tiles[j] = pb_calloc_array((size_t)tiles_across(b, b->width[j]) * b->count[j],
                                          sizeof(spooled_tile));
            ok = f->bands[j] && f->tiles[j];
        }
    }
    for (size_t v = 0; ok && v < plan->var_count; v++)
        ok = (b->files[v].coarsest = default_texels(b, v, b->height[0], b->width[0])) != NULL;
    *out = b;
    if (!ok)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0,
                            "bake: out of memory (atlas bands of subdiv '%s', K=%u)",
                            plan->subs[s].sd->name, (unsigned)gr->k);
    return PB_OK;
}

/* Frees what variable v's file holds. */
static void file_free(bake_bands *b, band_file *f)
{
    pb_texture_tile_encoder_close(f->encoder);
    f->encoder = NULL;
    if (f->spool >= 0)
        close(f->spool);
    f->spool = -1;
    for (uint32_t j = 0; j <= b->group->k; j++) {
        for (uint32_t band = 0; f->bands[j] && band < b->count[j]; band++)
            free(f->bands[j][band]);
        free(f->bands[j]);
        free(f->tiles[j]);
        f->bands[j] = NULL;
        f->tiles[j] = NULL;
    }
    free(f->coarsest);
    f->coarsest = NULL;
    free(f->read);
    f->read = NULL;
    f->read_capacity = 0;
    free(f->shown);
    f->shown = NULL;
    f->old = NULL;
}

void pb_bake_bands_destroy(bake_bands *b)
{
    if (!b)
        return;
    for (size_t v = 0; b->files && v < b->plan->var_count; v++) {
        file_free(b, &b->files[v]);
        pthread_mutex_destroy(&b->files[v].lock);
    }
    for (uint32_t j = 0; j <= b->group->k; j++)
        free(b->remaining[j]);
    pthread_mutex_destroy(&b->alloc);
    free(b->files);
    free(b);
}

/* Band `band` of level j of variable v into *out, allocated on its first
 * use (with the old tiles it needs decoded into it). */
static pb_result band_texels(bake_bands *b, size_t v, uint32_t j, uint32_t band, float **out,
                             pb_error *err)
{
    band_file *f = &b->files[v];
    pb_result r = PB_OK;
    pthread_mutex_lock(&b->alloc);
    if (!f->bands[j][band]) {
        const uint32_t left = b->height[j] - band * b->band, rows = left < b->band ? left : b->band;
        float *p = default_texels(b, v, rows, b->width[j]);
        const size_t level = b->group->k - j;
        if (!p)
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory (an atlas band)");
        else if (f->old)
            r = pb_bake_copy_decode_rows(f->old->old, level, f->old->tiles[level], band * b->band,
                                         rows, p, err);
        if (r == PB_OK)
            f->bands[j][band] = p;
        else
            free(p);
    }
    *out = f->bands[j][band];
    pthread_mutex_unlock(&b->alloc);
    return r;
}

/* The path file f's messages name (the atlas file in tmp_dir), formatted
 * on the first call only: every band of the file reports under it. */
static pb_result file_shown(const bake_bands *b, const char *tmp_dir, band_file *f, pb_error *err)
{
    if (!f->shown)
        f->shown = pb_bake_format("%s/%s", tmp_dir, b->plan->files[f->file_index].path);
    return f->shown ? PB_OK : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
}

/* The spool of file f, made on its first band: a file without a name in
 * `tmp_dir` (O_TMPFILE), or where the file system has none, one unlinked
 * as soon as it is made; a killed bake leaves nothing behind either way.
 * Errors name the atlas file (f->shown). */
static pb_result open_spool(const char *tmp_dir, band_file *f, pb_error *err)
{
    if (f->spool >= 0)
        return PB_OK;
    f->spool = open(tmp_dir, O_RDWR | O_TMPFILE | O_CLOEXEC, 0600);
    if (f->spool >= 0)
        return PB_OK;
    char *path = pb_bake_format("%s/.spool-%zu", tmp_dir, f->file_index);
    if (!path)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    f->spool = open(path, O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    const int e = errno;
    if (f->spool >= 0)
        unlink(path);
    free(path);
    if (f->spool >= 0)
        return PB_OK;
    return pb_error_set(err, PB_ERR_IO, f->shown, 0,
                        "cannot make the temporary file of its encoded tiles: %s", strerror(e));
}

static pb_result spool_write(band_file *f, const unsigned char *bytes, size_t size, pb_error *err)
{
    for (size_t done = 0; done < size;) {
        const ssize_t n = pwrite(f->spool, bytes + done, size - done, (off_t)(f->end + done));
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return pb_error_set(err, PB_ERR_IO, f->shown, 0,
                                "cannot write its encoded tiles to a temporary file: %s",
                                n < 0 ? strerror(errno) : "no space written");
        done += (size_t)n;
    }
    f->end += size;
    return PB_OK;
}

/* Whether tile i of file level `level` is the old file's, as stored. */
static int copied(const band_file *f, size_t level, size_t i)
{
    return f->old && f->old->tiles[level] && (f->old->tiles[level][i] & BAKE_TILE_COPY);
}

/* Encodes band `band` of level j of variable v (complete) into its spool
 * and frees its texels; its tiles the old file gives are only noted. */
static pb_result encode_band(bake_bands *b, const char *tmp_dir, size_t v, uint32_t j,
                             uint32_t band, pb_error *err)
{
    band_file *f = &b->files[v];
    const bake_plan *plan = b->plan;
    const uint32_t across = tiles_across(b, b->width[j]);
    const size_t level = b->group->k - j;
    int encoded = 0;
    for (uint32_t tx = 0; tx < across; tx++) {
        const int old = copied(f, level, (size_t)band * across + tx);
        f->tiles[j][(size_t)band * across + tx].old = old;
        encoded |= !old;
    }
    if (!encoded) { /* never allocated, or only read from */
        pthread_mutex_lock(&b->alloc);
        free(f->bands[j][band]);
        f->bands[j][band] = NULL;
        pthread_mutex_unlock(&b->alloc);
        return PB_OK;
    }
    float *texels = NULL;
    pb_result r = band_texels(b, v, j, band, &texels, err);
    pthread_mutex_lock(&f->lock);
    if (r == PB_OK)
        r = file_shown(b, tmp_dir, f, err);
    if (r == PB_OK)
        r = open_spool(tmp_dir, f, err);
    if (r == PB_OK && !f->encoder)
        r = pb_bake_file_encoder(plan, tmp_dir, &plan->files[f->file_index], &f->encoder, err);
    for (uint32_t tx = 0; r == PB_OK && tx < across; tx++) {
        spooled_tile *t = &f->tiles[j][(size_t)band * across + tx];
        if (t->old)
            continue;
        const unsigned char *bytes = NULL;
        size_t size = 0;
        uint32_t crc = 0;
        r = pb_texture_tile_encode(f->encoder, level, tx, band,
                                   texels + (size_t)tx * b->band * f->stride,
                                   (size_t)b->width[j] * f->stride, &bytes, &size, &crc, err);
        t->offset = f->end;
        t->size = (uint32_t)size;
        t->crc = crc;
        if (r == PB_OK)
            r = spool_write(f, bytes, size, err);
    }
    pthread_mutex_unlock(&f->lock);
    pthread_mutex_lock(&b->alloc);
    free(f->bands[j][band]);
    f->bands[j][band] = NULL;
    pthread_mutex_unlock(&b->alloc);
    return r;
}

pb_result pb_bake_bands_blocks(bake_bands *b, size_t q, const quad_scratch *qs, size_t v,
                               uint32_t from, uint32_t levels, int to_bands, pb_error *err)
{
    const bake_plan *plan = b->plan;
    const bake_quad *bq = &plan->subs[b->subdiv].quads[q];
    const bake_group *g = b->group;
    const uint32_t col = bq->slot % g->cols, row = bq->slot / g->cols;
    const size_t stride = b->files[v].stride;
    for (uint32_t j = from; j < levels && j <= g->k; j++) {
        const uint32_t bsz = pb_bake_block_size(j, plan->o.sample);
        const size_t row_bytes = bsz * stride * sizeof(float);
        float *block = pb_bake_scratch_block(qs, v, j);
        float *texels = NULL;
        uint32_t at = 0; /* the band `texels` is */
        for (uint32_t y = 0; y < bsz; y++) {
            const uint32_t Y = row * bsz + y, band = j ? Y / b->band : 0;
            if (!texels || band != at) {
                pb_result r = PB_OK;
                if (j == 0)
                    texels = b->files[v].coarsest;
                else
                    r = band_texels(b, v, j, band, &texels, err);
                if (r != PB_OK)
                    return r;
                at = band;
            }
            float *slot =
                texels +
                ((size_t)(j ? Y - band * b->band : Y) * b->width[j] + (size_t)col * bsz) * stride;
            if (to_bands)
                memcpy(slot, block + (size_t)y * bsz * stride, row_bytes);
            else
                memcpy(block + (size_t)y * bsz * stride, slot, row_bytes);
        }
    }
    return PB_OK;
}

/* Quad q is stored: the bands of its slot row that it completes are
 * encoded, every variable's. */
static pb_result quad_stored(bake_bands *b, const char *tmp_dir, size_t q, pb_error *err)
{
    const bake_plan *plan = b->plan;
    const uint32_t row = plan->subs[b->subdiv].quads[q].slot / b->group->cols;
    pb_result r = PB_OK;
    for (uint32_t j = 1; j <= b->group->k; j++) {
        const uint32_t bsz = pb_bake_block_size(j, plan->o.sample);
        for (uint32_t band = row * bsz / b->band; band <= ((row + 1) * bsz - 1) / b->band; band++)
            if (atomic_fetch_sub(&b->remaining[j][band], 1) == 1)
                for (size_t v = 0; v < plan->var_count; v++)
                    if (r == PB_OK)
                        r = encode_band(b, tmp_dir, v, j, band, err);
    }
    return r;
}

pb_result pb_bake_bands_store(bake_bands *b, const char *tmp_dir, size_t q, const quad_scratch *qs,
                              pb_error *err)
{
    for (size_t v = 0; v < b->plan->var_count; v++) {
        pb_result r = pb_bake_bands_blocks(b, q, qs, v, 0, b->group->k + 1, 1, err);
        if (r != PB_OK)
            return r;
    }
    return quad_stored(b, tmp_dir, q, err);
}

pb_result pb_bake_bands_store_old(bake_bands *b, const char *tmp_dir, size_t q, pb_error *err)
{
    return quad_stored(b, tmp_dir, q, err);
}

pb_result pb_bake_bands_take_old(bake_bands *b, size_t v, const bake_copy_file *copy, pb_error *err)
{
    band_file *f = &b->files[v];
    f->old = copy;
    float *coarsest = default_texels(b, v, b->height[0], b->width[0]);
    if (!coarsest)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    free(f->coarsest);
    f->coarsest = coarsest;
    if (!copy)
        return PB_OK;
    pb_result r =
        pb_bake_copy_decode_rows(copy->old, b->group->k, NULL, 0, b->height[0], coarsest, err);
    if (r != PB_OK)
        f->old = NULL;
    return r;
}

typedef struct spool_source {
    bake_bands *bands;
    band_file *file;
} spool_source;

static pb_result fetch_spooled(void *ctx, size_t level, uint32_t tile_x, uint32_t tile_y,
                               const unsigned char **bytes, size_t *size, uint32_t *crc,
                               pb_error *err)
{
    const spool_source *src = ctx;
    band_file *f = src->file;
    const uint32_t j = src->bands->group->k - (uint32_t)level;
    const spooled_tile *t =
        &f->tiles[j][(size_t)tile_y * tiles_across(src->bands, src->bands->width[j]) + tile_x];
    if (t->old) {
        pb_result r = pb_texture_read_stored_tile(f->old->old, level, tile_x, tile_y, &f->read,
                                                  &f->read_capacity, size, crc, err);
        *bytes = f->read;
        return r;
    }
    if (t->size > f->read_capacity) {
        unsigned char *grown = realloc(f->read, t->size);
        if (!grown)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        f->read = grown;
        f->read_capacity = t->size;
    }
    if (pread(f->spool, f->read, t->size, (off_t)t->offset) != (ssize_t)t->size)
        return pb_error_set(err, PB_ERR_IO, f->shown, 0,
                            "cannot read its encoded tiles back from a temporary file: %s",
                            strerror(errno));
    *bytes = f->read;
    *size = t->size;
    *crc = t->crc;
    return PB_OK;
}

pb_result pb_bake_bands_write_file(bake_bands *b, const char *tmp_dir, const pb_bake_file *f,
                                   pb_error *err)
{
    band_file *bf = &b->files[f->variable];
    const float *levels[PB_MAX_K + 1] = {NULL};
    levels[b->group->k] = bf->coarsest;
    spool_source src = {b, bf};
    pb_result r = file_shown(b, tmp_dir, bf, err);
    if (r == PB_OK)
        r = pb_bake_write_texture_encoded(b->plan, tmp_dir, f, fetch_spooled, &src, levels, bf->old,
                                          err);
    file_free(b, bf);
    return r;
}
