/* Point lookups (pb_sampler_point): a per-thread memo for the renderer's
 * grids asked point by point, and an inline read of the 2 x 2 texels in
 * place in the tile cache for everything else.  What it shares with the
 * grid path is in sampler_lookup.h. */
#include "sampler/sampler_lookup.h"

#include <float.h>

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
    const unsigned char *r0[2], *r1[2];
    const size_t vb = src->value_bytes;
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
        const unsigned char *data =
            pb_tile_hit(s->cache, reader, pb_tile_slot_of(src, (size_t)(q->rec->k - j), tx, ty));
        if (!data)
            goto not_in_place;
        const size_t row = (size_t)tw * nc;
        r0[e] = data + ((y0 - ty * th) * row + (size_t)(x0 - tx * tw) * nc) * vb;
        r1[e] = r0[e] + (y1 - y0) * row * vb;
        dx[e] = (size_t)(x1 - x0) * nc;
        fx[e] = x.f;
        fy[e] = y.f;
        __builtin_prefetch(r0[e]);
        __builtin_prefetch(r1[e]);
    }
    for (e = 0; e < n; e++)
        pb_tile_bilerp_stored(r0[e], r1[e], dx[e], src->storage, fx[e], fy[e], q->file->point_map,
                              q->stride, out + e * q->stride);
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
    /* One level is written straight into `out` (unspecified on an error);
     * two go to `a` and are blended into it.  A copy of `a` into `out`
     * after, as before, was a loop over the stride that gcc -O3 turned
     * into a memcpy call on every random lookup. */
    float a[2 * MAX_STRIDE];
    float *values = n == 1 ? out : a;
    if (!point_in_place(s, m->reader, q, u, v, j0, n, values)) {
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
                                             q->file->point_map, q->stride, values, err);
        if (r != PB_OK) {
            if (err && err->file[0] == '\0')
                snprintf(err->file, sizeof err->file, "%s", q->file->path);
            return r;
        }
    }
    for (uint32_t c = 0; n == 2 && c < q->stride; c++)
        out[c] = pb_lerpf(a[c], a[q->stride + c], (float)t);
    return PB_OK;
}

pb_result pb_sampler_point_at(pb_sampler *s, const quad_ref *q, double u, double v, double rate,
                              float *out, pb_error *err)
{
    int from_blocks;
    return sample_point(s, &memo, q, u, v, rate, out, &from_blocks, err);
}

pb_result pb_sampler_point(pb_sampler *s, size_t subdiv, uint32_t face, uint32_t quad,
                           size_t variable, double u, double v, double du, double dv, float *out,
                           pb_error *err)
{
    if (!s || !out)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "sampler_point: NULL argument");
    if (!(u >= 0.0 && u <= 1.0 && v >= 0.0 && v <= 1.0))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "sampler_point: (u, v) = (%.17g, %.17g) outside [0, 1]^2", u, v);
    if (!(du > 0.0 && du <= DBL_MAX && dv > 0.0 && dv <= DBL_MAX)) /* NaN fails too */
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "sampler_point: du, dv = %.17g, %.17g must be positive and finite", du,
                            dv);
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
