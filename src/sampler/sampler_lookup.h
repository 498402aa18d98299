/* What the sampler's point and grid lookups share (private): resolving a
 * (subdiv, ptex, variable) to its quad record and open file, the block of
 * a level and its rectangles in the tile cache, where a coordinate falls on
 * a level's lattice, and which level(s) a rate reads.  Small and hot: all
 * static inline, so each lookup path compiles them into its own loop. */
#ifndef PB_SAMPLER_LOOKUP_H
#define PB_SAMPLER_LOOKUP_H

#include "sampler/interp.h"
#include "sampler/sampler_internal.h"

#include "core/names.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

/* A file's first use (it is opened under the sampler's open_lock), and the
 * error of one that failed to open (sampler.c). */
pb_result pb_sampler_file_open_slow(pb_sampler *s, pb_sampler_file *f, int state,
                                    pb_sampler_file **out, pb_error *err);

static inline __attribute__((always_inline)) pb_result
file_ready(pb_sampler *s, uint32_t index, pb_sampler_file **out, pb_error *err)
{
    pb_sampler_file *f = &s->files[index];
    const int state = atomic_load_explicit(&f->state, memory_order_acquire);
    if (state == 1) { /* open: a file once ready stays ready */
        *out = f;
        return PB_OK;
    }
    return pb_sampler_file_open_slow(s, f, state, out, err);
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

typedef struct quad_ref {
    pb_sampler_file *file;
    const pb_sampler_quad_rec *rec;
    uint32_t stride; /* C + 1 */
} quad_ref;

/* pb_error_set returns its code, which the analyzer cannot see across
 * files; this makes "never PB_OK" visible where a caller then reads the
 * lookup's output. */
static inline pb_result not_found(pb_result code)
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
static inline uint32_t block_side(const pb_sampler *s, int32_t j)
{
    return (1u << j) + (s->mode == PB_SAMPLE_VERTICES);
}

/* The tile-cache rectangle of texels [x0, x0+w) x [y0, y0+h) of the
 * quad's level-j block. */
static inline pb_tile_rect block_rect(const pb_sampler *s, const quad_ref *q, int32_t j,
                                      uint32_t x0, uint32_t y0, uint32_t w, uint32_t h, float *out)
{
    const uint32_t b = block_side(s, j);
    const pb_tile_rect rect = {
        (size_t)(q->rec->k - j), q->rec->col * b + x0, q->rec->row * b + y0, w, h, out};
    return rect;
}

/* Copies `n` rectangles of the quad's file (one cache lock for the hits). */
static inline pb_result copy_rects(pb_sampler *s, const quad_ref *q, const pb_tile_rect *rects,
                                   size_t n, pb_error *err)
{
    pb_result r = pb_tile_cache_copy_rects(s->cache, &q->file->source, rects, n, q->file->map,
                                           q->stride, err);
    if (r != PB_OK && err && err->file[0] == '\0')
        snprintf(err->file, sizeof err->file, "%s", q->file->path);
    return r;
}

/* Copies texels [x0, x0+w) x [y0, y0+h) of the quad's level-j block. */
static inline pb_result copy_block_rect(pb_sampler *s, const quad_ref *q, int32_t j, uint32_t x0,
                                        uint32_t y0, uint32_t w, uint32_t h, float *out,
                                        pb_error *err)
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

static inline lattice_map lattice_of(const pb_sampler *s, int32_t j)
{
    const lattice_map m = {(double)(1u << j), s->mode == PB_SAMPLE_CENTERS ? 0.5 : 0.0,
                           block_side(s, j) - 1};
    return m;
}

static inline __attribute__((always_inline)) lattice_pos lattice_on(const lattice_map *m, double u)
{
    const double last = m->last;
    double x = u * m->scale - m->offset;
    /* -0 too becomes +0: f is never -0.  Two selects in the order of
     * maxsd and minsd (one instruction each, no branch), written as those
     * instructions where SSE2 has them (gcc made compares and branches of the
     * selects): the same values as x > 0 ? (x < last ? x : last) : 0 for
     * every x but NaN (u is not). */
#if defined(__SSE2__)
    x = _mm_cvtsd_f64(_mm_min_sd(_mm_max_sd(_mm_set_sd(x), _mm_setzero_pd()), _mm_set_sd(last)));
#else
    x = x > 0 ? x : 0;
    x = x < last ? x : last;
#endif
    const uint32_t i = (uint32_t)x;
    /* f >= 0, and f > 0 only where i < x <= last: no branch, no clamp of i */
    const double f = x - i;
    const lattice_pos p = {i, i + (f > 0), (float)f};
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

/* The level (or two) a rate reads: j0 and the weight t of j0 + 1. */
static inline int32_t rate_levels(int32_t k, double rate, double *t)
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

/* The paint at (u, v) for a dicing rate `rate` (> 0), through the calling
 * thread's point memo (sampler_point.c); for grids too large for the
 * separable path. */
pb_result pb_sampler_point_at(pb_sampler *s, const quad_ref *q, double u, double v, double rate,
                              float *out, pb_error *err);

#endif
