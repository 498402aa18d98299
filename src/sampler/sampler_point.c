/* Point lookups (pb_sampler_point): a per-thread memo for the renderer's
 * grids asked point by point, and an inline read of the 2 x 2 texels in
 * place in the tile cache for everything else; random lookups on the
 * common files (4 channels, float or half tiles) take specialised copies
 * of that read, with the file's form as constants (end of the file).
 * What it shares with the grid path is in sampler_lookup.h. */
#include "sampler/sampler_lookup.h"

#include <float.h>
#include <pthread.h>
#include <stdlib.h>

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
 * keeps what the previous call derived from them.  pb_sampler_point's
 * previous (subdiv, face, quad, variable) -> quad_ref (the tables are
 * immutable once open, and a file once ready stays ready, so a quad_ref
 * stays valid for the sampler's life; ref_serial 0: none), with that
 * call's widths, their level(s) and blend weight, and how many calls in a row
 * read those levels of that quad (run).  pb_sampler_point_at (grids too
 * large for the separable path) keeps its own: the previous rate of a quad
 * (rate_serial 0: none) and the key of the previous lookup (last). */
typedef struct point_memo {
    uint64_t ref_serial;
    uint64_t ref_face_quad; /* face << 32 | quad: one compare, first */
    size_t ref_subdiv, ref_variable;
    quad_ref ref;
    double ref_du, ref_dv, ref_t;
    int32_t ref_j0;
    uint32_t run;
    /* The previous call with those arguments but (u, v) was served from
     * the blocks: a call with the same du, dv is too, with what it needs at
     * hand (hot 0: none; a new ref and memo_fill clear it). */
    int hot;
    uint32_t hot_stride;
    double hot_du, hot_dv;
    int32_t hot_levels;
    float hot_t;
    lattice_map hot_lattice[2];
    const float *hot_block[2];
    size_t hot_row[2];      /* floats per block row */
    uint64_t reader_serial; /* the tile cache's record of this thread */
    pb_tile_reader *reader;
    memo_key filled; /* the blocks in texels (serial 0: none) */
    uint32_t b[2];
    size_t offset[2];
    memo_key last; /* pb_sampler_point_at's previous lookup */
    uint32_t last_run;
    uint64_t rate_serial;
    const pb_sampler_quad_rec *rate_rec;
    double rate, rate_t;
    int32_t rate_j0;
    float texels[BLOCKS_FLOATS];
} point_memo;

/* Each thread's memo is on the heap, reached through an initial-exec TLS
 * pointer: in a shared library a memo of its own in TLS (general dynamic,
 * 27 KB) was reached through __tls_get_addr, a call on every lookup that
 * clobbers the vector registers, so u, v, du, dv were spilled around it.
 * An initial-exec variable is one load from the thread pointer, but it puts
 * the library's whole TLS block in the static TLS that glibc sets aside for
 * libraries loaded by dlopen (the Python module's case: 512 bytes by
 * default), which is why the pointer is there and not the memo.  (TLS
 * descriptors, -mtls-dialect=gnu2, also avoid the call, but under dlopen on
 * glibc 2.36 they returned wrong values.)  A thread's memo is freed when it
 * exits, by the key's destructor; it holds no pointer into a sampler that
 * is not checked against the sampler's serial first, so samplers may be
 * closed and opened under it. */
static _Thread_local point_memo *thread_memo __attribute__((tls_model("initial-exec")));
static pthread_key_t memo_key_of_thread;
static pthread_once_t memo_key_once = PTHREAD_ONCE_INIT;
static int memo_key_made;

static void memo_free(void *m)
{
    free(m);
    thread_memo = NULL;
}

static void memo_key_make(void)
{
    memo_key_made = pthread_key_create(&memo_key_of_thread, memo_free) == 0;
}

/* The library unloaded (dlclose) while threads with memos run: their
 * memos leak rather than be freed at their exit by a function that is no
 * longer mapped. */
__attribute__((destructor)) static void memo_key_unmake(void)
{
    if (memo_key_made) {
        pthread_key_delete(memo_key_of_thread);
        memo_key_made = 0;
        free(thread_memo);
        thread_memo = NULL;
    }
}

/* The calling thread's first lookup (NULL: out of memory). */
static __attribute__((noinline, cold)) point_memo *memo_make(void)
{
    pthread_once(&memo_key_once, memo_key_make);
    if (!memo_key_made)
        return NULL;
    point_memo *m = calloc(1, sizeof *m);
    if (m && pthread_setspecific(memo_key_of_thread, m) != 0) {
        free(m);
        m = NULL;
    }
    thread_memo = m;
    return m;
}

static inline point_memo *memo_of_thread(void)
{
    point_memo *m = thread_memo;
    return m ? m : memo_make();
}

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
    m->hot = 0;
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
static inline __attribute__((always_inline)) void hot_level_value(const point_memo *m, int32_t e,
                                                                  double u, double v, float *out)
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

static inline __attribute__((always_inline)) void hot_value(const point_memo *m, double u, double v,
                                                            float *out)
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

/* Where a footprint's texels x0 | x1 by y0 | y1 of a level lie in its
 * tiles: the tile (tx, ty), the offset of (x0, y0) in it, and whether x1
 * or y1 is in another tile (`across`).  Shifts and masks on power-of-two
 * tiles (every tiled TIFF and EXR the bake writes), divisions otherwise. */
typedef struct tile_place {
    uint32_t tx, ty, ox, oy, across;
} tile_place;

static inline __attribute__((always_inline)) tile_place place_in_tiles(const pb_tile_source *src,
                                                                       int kind, uint32_t x0,
                                                                       uint32_t x1, uint32_t y0,
                                                                       uint32_t y1)
{
    tile_place p;
    if (kind != PB_POINT_GENERAL || src->pow2) { /* a specialised kind's tiles are */
        p.tx = x0 >> src->shift_x;
        p.ty = y0 >> src->shift_y;
        p.ox = x0 & (src->tile_width - 1);
        p.oy = y0 & (src->tile_height - 1);
        p.across = ((x0 ^ x1) >> src->shift_x) | ((y0 ^ y1) >> src->shift_y);
    } else {
        p.tx = x0 / src->tile_width;
        p.ty = y0 / src->tile_height;
        p.ox = x0 - p.tx * src->tile_width;
        p.oy = y0 - p.ty * src->tile_height;
        p.across = (x1 / src->tile_width != p.tx) | (y1 / src->tile_height != p.ty);
    }
    return p;
}

/* The lattice of level j as a quad of this kind reads it: a constant
 * kind's file is a centres file (the mode is not read). */
static inline __attribute__((always_inline)) void kind_lattice(const pb_sampler *s, int kind,
                                                               int32_t j, double u, double v,
                                                               lattice_pos *x, lattice_pos *y)
{
    if (kind == PB_POINT_GENERAL) {
        *x = lattice_at(s, j, u);
        *y = lattice_at(s, j, v);
        return;
    }
    const lattice_map m = {(double)(1u << j), 0.5, (1u << j) - 1}; /* lattice_of's centres */
    *x = lattice_on(&m, u);
    *y = lattice_on(&m, v);
}

/* The bilinear values of levels j0 .. j0 + n - 1 at (u, v) into
 * out[e * stride ...], read in place from cached tiles: pb_tile_cache_bilinear's
 * direct case, inline (a random lookup's instructions decide whether the
 * processor overlaps its texel fetch with the next lookup's).  0, with
 * nothing written, when a footprint is not in one cached tile.  `kind`, a
 * constant at each call, is the file's point_kind, PB_POINT_GENERAL
 * for any file: a specialised kind reads its geometry, type and stride as
 * constants instead of branching on them. */
static inline __attribute__((always_inline)) int
point_in_place(pb_sampler *s, pb_tile_reader *reader, const quad_ref *q, int kind, double u,
               double v, int32_t j0, size_t n, float *out)
{
    pb_tile_cache_hot *hot = pb_tile_cache_hot_part(s->cache);
    const pb_tile_source *src = &q->file->source;
    const int held = kind & ~PB_POINT_WIDE;
    const pb_texture_data type = held == PB_POINT_FLOAT4  ? PB_TEXTURE_FLOAT
                                 : held == PB_POINT_HALF4 ? PB_TEXTURE_HALF
                                                          : src->storage;
    const size_t nc = kind ? 4 : src->channel_count;
    const size_t texel_bytes = nc * (kind ? pb_texture_data_bytes(type) : src->value_bytes);
    const size_t row_bytes = src->tile_width * texel_bytes;
    const uint32_t *map = kind ? NULL : q->file->point_map;
    const uint32_t stride = kind ? 4 : q->stride;
    const unsigned char *r0[2], *r1[2];
    size_t dx[2];
    float fx[2], fy[2];
    size_t e = 0;
    pb_epoch_enter(&hot->readers, reader);
    for (; e < n; e++) {
        const int32_t j = j0 + (int32_t)e;
        const size_t level = (size_t)(q->rec->k - j);
        lattice_pos x, y;
        kind_lattice(s, kind, j, u, v, &x, &y);
        const uint32_t b = kind ? 1u << j : block_side(s, j);
        const uint32_t bx = q->rec->col * b, by = q->rec->row * b;
        tile_place t;
        if (kind && (!(kind & PB_POINT_WIDE) || (uint32_t)j <= q->file->whole_block_j)) {
            /* The block, 2^j texels from a multiple of 2^j, lies in one
             * power-of-two tile no smaller than it (a specialised kind's
             * tiles are powers of two, and a WIDE kind's finer blocks are
             * placed from the lattice below): its tile comes from the
             * quad's record alone, so the slot's load need not wait for
             * the lattice's arithmetic. */
            t = place_in_tiles(src, kind, bx, bx, by, by);
            t.ox += x.i0;
            t.oy += y.i0;
        } else {
            t = place_in_tiles(src, kind, bx + x.i0, bx + x.i1, by + y.i0, by + y.i1);
            if (t.across)
                goto not_in_place;
        }
        pb_tile_slot *slot =
            kind ? &q->file->level_slots[level][(size_t)t.ty * q->file->level_tiles_x[level] + t.tx]
                 : pb_tile_slot_of(src, level, t.tx, t.ty);
        const unsigned char *data = pb_tile_hit(s->cache, reader, slot);
        if (!data)
            goto not_in_place;
        r0[e] = data + t.oy * row_bytes + t.ox * texel_bytes;
        r1[e] = r0[e] + (y.i1 - y.i0) * row_bytes;
        dx[e] = (x.i1 - x.i0) * nc;
        fx[e] = x.f;
        fy[e] = y.f;
        if (n > 1) { /* one level's loads follow at once */
            __builtin_prefetch(r0[e]);
            __builtin_prefetch(r1[e]);
        }
    }
    for (e = 0; e < n; e++)
        pb_tile_bilerp_stored(r0[e], r1[e], dx[e], type, fx[e], fy[e], map, stride,
                              out + e * stride);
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

/* out = the two levels' values a[0 .. stride) and a[stride ..) blended at
 * t, the weight of the second. */
static inline __attribute__((always_inline)) void blend_levels(const float *a, double t,
                                                               uint32_t stride, float *out)
{
    if (stride == 4) { /* one vector (interp.h): the same operations per lane */
        const pb_float4 lo = pb_load4(a), hi = pb_load4(a + 4), blend = lo + (hi - lo) * (float)t;
        __builtin_memcpy(out, &blend, sizeof blend);
    } else {
        for (uint32_t c = 0; c < stride; c++)
            out[c] = pb_lerpf(a[c], a[stride + c], (float)t);
    }
}

/* The paint at (u, v) on level(s) j0 (and j0 + 1 with weight t > 0) of the
 * quad, the run-th lookup in a row there: from the blocks in the memo from the
 * third on (*from_blocks 1), read in place from the tile cache before. */
static inline __attribute__((always_inline)) pb_result
sample_point(pb_sampler *s, point_memo *m, const quad_ref *q, double u, double v, int32_t j0,
             double t, uint32_t run, float *out, int *from_blocks, pb_error *err)
{
    const int32_t levels = t > 0.0 ? 2 : 1;
    if (run >= 3 &&
        (key_is(&m->filled, s->serial, q->rec, q->file, j0, levels) ||
         memo_fill(s, m, q, &(memo_key){s->serial, q->rec, q->file, j0, levels}, NULL) == PB_OK)) {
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
    const size_t n = (size_t)levels;
    /* One level is written straight into `out` (unspecified on an error);
     * two go to `a` and are blended into it.  A copy of `a` into `out`
     * after, as before, was a loop over the stride that gcc -O3 turned
     * into a memcpy call on every random lookup. */
    float a[2 * MAX_STRIDE];
    float *values = n == 1 ? out : a;
    /* n as a constant in each: the loops over the levels unroll, and their
     * pointers and weights stay in registers */
    if (!(n == 1 ? point_in_place(s, m->reader, q, PB_POINT_GENERAL, u, v, j0, 1, values)
                 : point_in_place(s, m->reader, q, PB_POINT_GENERAL, u, v, j0, 2, values))) {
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
    if (n == 2)
        blend_levels(a, t, q->stride, out);
    return PB_OK;
}

pb_result pb_sampler_point_at(pb_sampler *s, const quad_ref *q, double u, double v, double rate,
                              float *out, pb_error *err)
{
    point_memo *m = memo_of_thread();
    if (!m)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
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
        m->last_run++;
    } else {
        m->last_run = 1;
        m->last = (memo_key){s->serial, q->rec, q->file, j0, levels};
    }
    int from_blocks;
    return sample_point(s, m, q, u, v, j0, t, m->last_run, out, &from_blocks, err);
}

/* The argument checks of pb_sampler_point, on a call the quick test in it
 * did not pass: an error, or PB_OK for a -0.0 in u or v. */
static __attribute__((noinline, cold)) pb_result point_arguments(double u, double v, double du,
                                                                 double dv, pb_error *err)
{
    if (!(u >= 0.0 && u <= 1.0 && v >= 0.0 && v <= 1.0))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "sampler_point: (u, v) = (%.17g, %.17g) outside [0, 1]^2", u, v);
    if (!(du > 0.0 && du <= DBL_MAX && dv > 0.0 && dv <= DBL_MAX)) /* NaN fails too */
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "sampler_point: du, dv = %.17g, %.17g must be positive and finite", du,
                            dv);
    return PB_OK;
}

static inline uint64_t bits_of(double x)
{
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

/* Whether widths du, dv are one power of two 2^-e, e >= 0 (a renderer's
 * common case, and 1.0): 1 / 2^-e is exactly 2^e, the power of two whose
 * log2 rate_levels takes from the exponent, so level e is what
 * rate_levels(max(1 / du, 1 / dv)) gives, without the two divisions that a
 * random lookup otherwise waits for before it can find its texels. */
static inline int pow2_widths(double du, double dv, int32_t *e)
{
    const uint64_t b = bits_of(du), normal = 0x0010000000000000u, one = 0x3ff0000000000000u;
    *e = 1023 - (int32_t)(b >> 52);
    return b == bits_of(dv) && (b & (normal - 1)) == 0 && b - normal <= one - normal;
}

/* rate_levels of the rate of widths du, dv (positive, finite): max(1 / du,
 * 1 / dv). */
static inline int32_t width_levels(int32_t k, double du, double dv, double *t)
{
    int32_t e;
    if (pow2_widths(du, dv, &e)) {
        *t = 0.0;
        return e < k ? e : k;
    }
    /* fmax without the libm call: both are finite and positive here */
    const double ru = 1.0 / du, rv = 1.0 / dv;
    return rate_levels(k, ru > rv ? ru : rv, t);
}

/* The previous call's quad, now this call's: the first of a run there. */
static inline void memo_new_ref(point_memo *m, uint64_t serial, uint64_t face_quad, size_t subdiv,
                                size_t variable, const quad_ref *q, double du, double dv,
                                int32_t j0, double t)
{
    m->ref_serial = serial;
    m->ref_face_quad = face_quad;
    m->ref_subdiv = subdiv;
    m->ref_variable = variable;
    m->ref = *q;
    m->ref_du = du;
    m->ref_dv = dv;
    m->ref_j0 = j0;
    m->ref_t = t;
    m->run = 1;
    m->hot = 0;
}

/* Every lookup pb_sampler_point's specialised paths (below) do not take:
 * the checks and their errors, the memo: its runs and blocks, any file. */
static __attribute__((noinline)) pb_result point_general(pb_sampler *s, size_t subdiv,
                                                         uint64_t face_quad, size_t variable,
                                                         double u, double v, double du, double dv,
                                                         float *out, pb_error *err)
{
    if (__builtin_expect(!s || !out, 0))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "sampler_point: NULL argument");
    /* The checks on the bits, as unsigned integers: u, v in [+0, 1] are
     * the patterns up to 1.0's (negative numbers and NaN are above it), du,
     * dv positive and finite are 1 .. DBL_MAX's.  Half the instructions of
     * the comparisons of doubles, which must also branch on unordered; -0.0
     * and every error go to point_arguments. */
    const uint64_t one = 0x3ff0000000000000u, finite = 0x7fefffffffffffffu;
    if (bits_of(u) > one || bits_of(v) > one || bits_of(du) - 1 >= finite ||
        bits_of(dv) - 1 >= finite) {
        const pb_result r = point_arguments(u, v, du, dv, err);
        if (r != PB_OK)
            return r;
    }
    point_memo *m = memo_of_thread();
    if (!m)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    /* A random lookup's quad differs from the previous one's: (face, quad)
     * first, so that it leaves after one compare. */
    const uint32_t face = (uint32_t)(face_quad >> 32), quad = (uint32_t)face_quad;
    quad_ref q;
    int32_t j0;
    double t;
    uint32_t run;
    if (m->ref_face_quad == face_quad && m->ref_serial == s->serial && m->ref_subdiv == subdiv &&
        m->ref_variable == variable) {
        q = m->ref; /* the previous call's quad: already checked and resolved */
        if (m->ref_du == du && m->ref_dv == dv) {
            j0 = m->ref_j0; /* the same widths for the same quad: the same levels */
            t = m->ref_t;
            run = ++m->run;
        } else {
            j0 = width_levels(q.rec->k, du, dv, &t);
            run = m->run = j0 == m->ref_j0 && (t > 0.0) == (m->ref_t > 0.0) ? m->run + 1 : 1;
            m->ref_du = du;
            m->ref_dv = dv;
            m->ref_j0 = j0;
            m->ref_t = t;
        }
    } else {
        uint32_t ptex = 0; /* set on PB_OK (gcc cannot see pb_error_set never returns it) */
        pb_result r = ptex_of(s, subdiv, face, quad, &ptex, err);
        if (r != PB_OK)
            return r;
        r = resolve(s, subdiv, ptex, variable, &q, err);
        if (r != PB_OK)
            return r;
        j0 = width_levels(q.rec->k, du, dv, &t);
        run = 1;
        memo_new_ref(m, s->serial, face_quad, subdiv, variable, &q, du, dv, j0, t);
    }
    int from_blocks;
    pb_result r = sample_point(s, m, &q, u, v, j0, t, run, out, &from_blocks, err);
    if (r == PB_OK && from_blocks) {
        m->hot = 1;
        m->hot_du = du;
        m->hot_dv = dv;
        m->hot_stride = q.stride;
        m->hot_levels = m->filled.levels;
        m->hot_t = (float)t;
        for (int32_t e = 0; e < m->hot_levels; e++) {
            m->hot_lattice[e] = lattice_of(s, m->filled.j0 + e);
            m->hot_block[e] = m->texels + m->offset[e];
            m->hot_row[e] = (size_t)m->b[e] * q.stride;
        }
    }
    return r;
}

/* A random lookup's case, whole: a quad the memo does not hold (so the
 * first of its run: no blocks; pb_sampler_point found m and that), of a
 * file of a specialised kind (pb_sampler_file.point_kind), every check
 * passed; 0, with nothing changed, for anything else, which the general
 * path then serves or refuses. */
static inline __attribute__((always_inline)) int fast_quad(pb_sampler *s, const point_memo *m,
                                                           size_t subdiv, uint64_t face_quad,
                                                           size_t variable, double u, double v,
                                                           const float *out, quad_ref *q)
{
    const uint64_t one = 0x3ff0000000000000u; /* as in point_general */
    const uint32_t face = (uint32_t)(face_quad >> 32), quad = (uint32_t)face_quad;
    if (__builtin_expect(!s, 0) || __builtin_expect(!out, 0))
        return 0;
    if (bits_of(u) > one || bits_of(v) > one || m->reader_serial != s->serial ||
        subdiv >= s->subdiv_count || variable >= s->variable_count)
        return 0;
    const pb_sampler_subdiv *sd = &s->subdivs[subdiv];
    if (face >= sd->face_count || quad >= sd->face_quads[face])
        return 0;
    /* below quad_count: the manifest's face tables count its quads */
    const uint32_t ptex = sd->face_first[face] + quad;
    if (sd->quads[ptex].k < 0)
        return 0;
    pb_sampler_file *f = &s->files[sd->quad_files[(size_t)ptex * s->variable_count + variable]];
    if (atomic_load_explicit(&f->state, memory_order_acquire) != 1 ||
        f->point_kind == PB_POINT_GENERAL)
        return 0;
    *q = (quad_ref){f, &sd->quads[ptex], 4};
    return 1;
}

/* The call that pb_sampler_point's specialised paths could not serve (a
 * footprint across tiles or not cached), which they recorded in the memo
 * as its new quad: the record undone (the general path, seeing another
 * quad, does it again) and the call made by the general path, with its
 * arguments from the record, so that the specialised paths need not hold
 * them in registers. */
static __attribute__((noinline)) pb_result
point_not_in_place(pb_sampler *s, point_memo *m, double u, double v, float *out, pb_error *err)
{
    m->ref_serial = 0;
    return point_general(s, m->ref_subdiv, m->ref_face_quad, m->ref_variable, u, v, m->ref_du,
                         m->ref_dv, out, err);
}

/* The texels of a specialised kind's lookup on level j0 (t == 0) or j0 and
 * j0 + 1 blended at t: 0 where a footprint is not in one cached tile. */
static inline __attribute__((always_inline)) int kind_read(pb_sampler *s, const point_memo *m,
                                                           const quad_ref *q, int kind, double u,
                                                           double v, int32_t j0, double t,
                                                           float *out)
{
    if (t > 0.0) {
        float a[8];
        if (!point_in_place(s, m->reader, q, kind, u, v, j0, 2, a))
            return 0;
        blend_levels(a, t, 4, out);
        return 1;
    }
    return point_in_place(s, m->reader, q, kind, u, v, j0, 1, out);
}

/* kind_read with the file's kind as a constant: a WIDE file's blocks
 * finer than its tiles cost their own test only in its own copy. */
static inline __attribute__((always_inline)) int read_by_kind(pb_sampler *s, const point_memo *m,
                                                              const quad_ref *q, double u, double v,
                                                              int32_t j0, double t, float *out)
{
    switch (q->file->point_kind) {
    case PB_POINT_FLOAT4:
        return kind_read(s, m, q, PB_POINT_FLOAT4, u, v, j0, t, out);
    case PB_POINT_HALF4:
        return kind_read(s, m, q, PB_POINT_HALF4, u, v, j0, t, out);
    case PB_POINT_FLOAT4 | PB_POINT_WIDE:
        return kind_read(s, m, q, PB_POINT_FLOAT4 | PB_POINT_WIDE, u, v, j0, t, out);
    default: /* fast_quad let no PB_POINT_GENERAL file through */
        return kind_read(s, m, q, PB_POINT_HALF4 | PB_POINT_WIDE, u, v, j0, t, out);
    }
}

/* pb_sampler_point's widths other than one power of two: their levels
 * (divisions, log2) on the specialised path, else the general one. */
static __attribute__((noinline)) pb_result point_rate(pb_sampler *s, size_t subdiv,
                                                      uint64_t face_quad, size_t variable, double u,
                                                      double v, double du, double dv, float *out,
                                                      pb_error *err)
{
    point_memo *m = thread_memo;
    quad_ref q;
    const uint64_t finite = 0x7fefffffffffffffu; /* as in point_general */
    if (bits_of(du) - 1 >= finite || bits_of(dv) - 1 >= finite ||
        !fast_quad(s, m, subdiv, face_quad, variable, u, v, out, &q))
        return point_general(s, subdiv, face_quad, variable, u, v, du, dv, out, err);
    double t;
    const int32_t j0 = width_levels(q.rec->k, du, dv, &t);
    memo_new_ref(m, s->serial, face_quad, subdiv, variable, &q, du, dv, j0, t);
    if (!read_by_kind(s, m, &q, u, v, j0, t, out))
        return point_not_in_place(s, m, u, v, out, err);
    return PB_OK;
}

/* pb_sampler_point's widths one power of two: one level, e or the quad's
 * K, without a division. */
static __attribute__((noinline)) pb_result point_pow2(pb_sampler *s, size_t subdiv,
                                                      uint64_t face_quad, size_t variable, double u,
                                                      double v, double du, double dv, float *out,
                                                      pb_error *err)
{
    const int32_t e = 1023 - (int32_t)(bits_of(du) >> 52); /* pow2_widths' */
    point_memo *m = thread_memo;
    quad_ref q;
    if (!fast_quad(s, m, subdiv, face_quad, variable, u, v, out, &q))
        return point_general(s, subdiv, face_quad, variable, u, v, du, dv, out, err);
    const int32_t j0 = e < q.rec->k ? e : q.rec->k; /* width_levels' */
    memo_new_ref(m, s->serial, face_quad, subdiv, variable, &q, du, dv, j0, 0.0);
    if (!read_by_kind(s, m, &q, u, v, j0, 0.0, out))
        return point_not_in_place(s, m, u, v, out, err);
    return PB_OK;
}

/* pb_sampler_point's call on the quad in the memo (a grid asked point by
 * point), or a thread's first: the value from the blocks where the
 * previous call with these arguments but (u, v) was served from them (hot:
 * the same du, dv, already checked then), else the general path. */
static __attribute__((noinline)) pb_result point_memo_quad(pb_sampler *s, size_t subdiv,
                                                           uint64_t face_quad, size_t variable,
                                                           double u, double v, double du, double dv,
                                                           float *out, pb_error *err)
{
    const uint64_t one = 0x3ff0000000000000u; /* as in point_general */
    const point_memo *m = thread_memo;
    if (m && s && out && bits_of(u) <= one && bits_of(v) <= one && m->ref_face_quad == face_quad &&
        m->ref_serial == s->serial && m->ref_subdiv == subdiv && m->ref_variable == variable &&
        m->hot && m->hot_du == du && m->hot_dv == dv) {
        hot_value(m, u, v, out);
        return PB_OK;
    }
    return point_general(s, subdiv, face_quad, variable, u, v, du, dv, out, err);
}

/* pb_sampler_point's paths below take (face, quad) as one argument, so
 * that every argument is in a register (a seventh integer one is on the
 * stack, which gcc copied on every tail call). */

/* A call on the quad in the memo goes to point_memo_quad; random lookups take
 * one of two specialised paths, chosen by the widths and by the file's
 * point_kind (its channels, tile type and layout, fixed at its open,
 * instead of branches on them per lookup); everything else, and whatever
 * they cannot serve, goes on to the general path as a tail call.  They
 * compute what the general path would, with the same operations, and leave
 * the memo as it would: 388 -> 274 instructions per random lookup on
 * power-of-two widths, 698 -> 537 between levels, and 316 -> 264 and 216
 * -> 171 on grids asked point by point (BENCHMARKS.md, "Sampler").  Each
 * is a function of its own: in one body with the tests that choose between
 * them, gcc saved and restored six registers before those tests. */
pb_result pb_sampler_point(pb_sampler *s, size_t subdiv, uint32_t face, uint32_t quad,
                           size_t variable, double u, double v, double du, double dv, float *out,
                           pb_error *err)
{
    const uint64_t face_quad = (uint64_t)face << 32 | quad;
    const point_memo *m = thread_memo;
    if (!m || m->ref_face_quad == face_quad)
        return point_memo_quad(s, subdiv, face_quad, variable, u, v, du, dv, out, err);
    int32_t e;
    if (pow2_widths(du, dv, &e))
        return point_pow2(s, subdiv, face_quad, variable, u, v, du, dv, out, err);
    return point_rate(s, subdiv, face_quad, variable, u, v, du, dv, out, err);
}
