/* bench_sampler: the cost of one baked point lookup, against the floor a
 * sampler can reach and against OpenImageIO's TextureSystem.
 *
 * The scene is bench_bake's: a lumpy UV sphere in 2 poses x 6 views, Cs (3
 * channels) and Ks (1), baked here (atlas, TIFF, half, centers) into
 * DIR/bake; with --scene-dir DIR the scene and the bake are kept, so that
 * `paintbake bench shade DIR/scene.json --subdiv sphere --var Cs --level K`
 * can be pointed at the same case.
 *
 * N random lookups of Cs (a random quad, (u, v) uniform, du = dv = 1/rate)
 * in two sets: power-of-two rates (2^j, j uniform in 0..K: one level,
 * bilinear) and non-power-of-two rates (2^x, x uniform in [0, K]: two
 * levels, bilinear each, blended); and a third set, "coherent", of what a
 * renderer shading grids point by point asks (make_coherent); and a
 * fourth, "grid", of what the project's renderer asks: rates 16-64, every
 * grid vertex in order (make_grid).  Each
 * lookup is done four ways, the loops interleaved repeat by repeat:
 *   ours   pb_sampler_point (through the tile cache, warmed by one untimed
 *          run: every lookup is a cache hit);
 *   floor  the same texels decoded once into plain float arrays (every
 *          level of every atlas, as pb_texture_read_level gives them), the
 *          (face, quad) -> ptex map and the quad's slot from flat tables,
 *          and the sampler's arithmetic
 *          (lattice, clamp, bilinear in float, log2 level blend) inline:
 *          what a lookup costs with no cache, no locking, no validation;
 *   oiio   TextureSystem::texture on the same atlas file, s, t from the
 *          quad's slot, trilinear MIP, bilinear, clamp (when built with
 *          libopenimageio-dev; a different filter at quad borders and its
 *          own level choice, so its values only approximately agree);
 *   ptex   PtexFilter (bilinear, no edge blending) on the same texels
 *          exported to a .ptx by the library's own writer (pb_export_ptex),
 *          face = ptex id, through a private PtexCache (when built with a
 *          Ptex install, PB_PTEX_PREFIX; ptex_lookup.cpp says why that
 *          filter).
 * Ours and the floor must agree bit for bit (checked, and a mismatch is an
 * error); the OIIO and Ptex differences are printed, and Ptex must equal
 * ours at the finest level to float rounding (check_ptex). */
#define _POSIX_C_SOURCE 200809L
#include "bench_scene.h"
#include "bench_util.h"
#include "oiio_lookup.h"
#include "ptex_lookup.h"

#include <cjson/cJSON.h>
#include <paintbake/bake.h>
#include <paintbake/export.h>
#include <paintbake/paintbake.h>
#include <paintbake/sampler.h>

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* ---- the floor: plain arrays and the sampler's arithmetic ----------------- */

typedef struct floor_file {
    int k, cols, rows;
    float *levels[13]; /* file level l = K - j: (cols 2^j) x (rows 2^j) x stride */
    char path[2400];
} floor_file;

typedef struct floor_quad {
    int k, col, row, file; /* k < 0: a hole */
    uint32_t face, quad;
} floor_quad;

typedef struct floor_bake {
    floor_file *files;
    size_t file_count;
    floor_quad *quads;
    size_t quad_count;
    uint32_t *face_first; /* ptex of quad 0 of each face */
    uint32_t stride;
    size_t finest_bytes; /* the Cs files' finest-level tiles, as the cache holds them (floats) */
} floor_bake;

static char *read_text(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        pb_bench_die("cannot open the manifest", NULL);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *text = malloc((size_t)n + 1);
    if (!text || fread(text, 1, (size_t)n, f) != (size_t)n)
        pb_bench_die("cannot read the manifest", NULL);
    fclose(f);
    text[n] = '\0';
    return text;
}

static int json_int(const cJSON *o, const char *key)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    if (!cJSON_IsNumber(v))
        pb_bench_die("manifest: a number is missing", NULL);
    return v->valueint;
}

/* Reads the manifest (variable 0 = Cs, subdiv 0) and every level of Cs's
 * files into floats. */
static void floor_load(const char *out, floor_bake *fb)
{
    char path[1200];
    snprintf(path, sizeof path, "%s/manifest.json", out);
    char *text = read_text(path);
    cJSON *root = cJSON_Parse(text);
    free(text);
    if (!root)
        pb_bench_die("manifest: not JSON", NULL);
    const cJSON *files = cJSON_GetObjectItemCaseSensitive(root, "files");
    const cJSON *quads = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(root, "subdivs"), 0), "quads");
    fb->file_count = (size_t)cJSON_GetArraySize(files);
    fb->files = calloc(fb->file_count, sizeof *fb->files);
    fb->quad_count = (size_t)cJSON_GetArraySize(quads);
    fb->quads = calloc(fb->quad_count, sizeof *fb->quads);
    fb->stride = 4;
    if (!fb->files || !fb->quads)
        pb_bench_die("out of memory", NULL);
    for (size_t i = 0; i < fb->file_count; i++) {
        const cJSON *f = cJSON_GetArrayItem(files, (int)i);
        floor_file *ff = &fb->files[i];
        ff->k = json_int(f, "K");
        ff->cols = json_int(f, "cols");
        ff->rows = json_int(f, "rows");
        snprintf(ff->path, sizeof ff->path, "%s/%s", out,
                 cJSON_GetStringValue(cJSON_GetObjectItemCaseSensitive(f, "path")));
        if (json_int(f, "variable") != 0)
            continue;
        pb_texture *tex = NULL;
        pb_error err;
        if (pb_texture_open(ff->path, NULL, &tex, &err) != PB_OK)
            pb_bench_die("floor: open", &err);
        const pb_texture_info *info = pb_texture_get_info(tex);
        if (info->channel_count != fb->stride)
            pb_bench_die("floor: Cs files should hold 4 channels", NULL);
        fb->finest_bytes += (size_t)info->levels[0].tiles_x * info->levels[0].tiles_y *
                            info->tile_width * info->tile_height * info->channel_count *
                            sizeof(float);
        for (int l = 0; l <= ff->k; l++) {
            size_t n = (size_t)info->levels[l].width * info->levels[l].height * fb->stride;
            ff->levels[l] = malloc(n * sizeof(float));
            if (!ff->levels[l] || pb_texture_read_level(tex, (size_t)l, ff->levels[l], n, &err))
                pb_bench_die("floor: read", &err);
        }
        pb_texture_close(tex);
    }
    for (size_t q = 0; q < fb->quad_count; q++) {
        const cJSON *row = cJSON_GetArrayItem(quads, (int)q);
        floor_quad *fq = &fb->quads[q];
        fq->face = (uint32_t)cJSON_GetArrayItem(row, 1)->valueint;
        fq->quad = (uint32_t)cJSON_GetArrayItem(row, 2)->valueint;
        fq->k = cJSON_GetArrayItem(row, 3)->valueint;
        fq->col = cJSON_GetArrayItem(row, 4)->valueint;
        fq->row = cJSON_GetArrayItem(row, 5)->valueint;
        fq->file = fq->k < 0 ? -1 : cJSON_GetArrayItem(cJSON_GetArrayItem(row, 7), 0)->valueint;
    }
    fb->face_first =
        calloc(fb->quad_count ? fb->quads[fb->quad_count - 1].face + 1 : 1, sizeof *fb->face_first);
    if (!fb->face_first)
        pb_bench_die("out of memory", NULL);
    for (size_t q = fb->quad_count; q-- > 0;)
        fb->face_first[fb->quads[q].face] = (uint32_t)q;
    cJSON_Delete(root);
}

/* src/sampler/sampler.c's lattice_at for centers: sites i0, i1 (== i0 on
 * a site or clamped) and the float weight of i1. */
static inline void floor_lattice(int j, double u, uint32_t *i0, uint32_t *i1, float *f)
{
    const uint32_t n = 1u << j, last = n - 1;
    double x = u * n - 0.5;
    x = x < 0 ? 0 : x > last ? last : x;
    uint32_t i = (uint32_t)x;
    if (i > last)
        i = last;
    const double fr = x - i;
    *i0 = *i1 = i;
    *f = 0.0f;
    if (fr > 0 && i < last) {
        *i1 = i + 1;
        *f = (float)fr;
    }
}

static inline float floor_lerp(float a, float b, float w)
{
    return a + (b - a) * w;
}

/* The sampler's float lerps in its order: across rows, then columns. */
static inline void floor_level(const floor_bake *fb, const floor_quad *q, int j, double u, double v,
                               float *out)
{
    const floor_file *ff = &fb->files[q->file];
    const uint32_t b = 1u << j, width = (uint32_t)ff->cols * b, c4 = fb->stride;
    uint32_t i0, i1, k0, k1;
    float fx, fy;
    floor_lattice(j, u, &i0, &i1, &fx);
    floor_lattice(j, v, &k0, &k1, &fy);
    const float *base = ff->levels[ff->k - j];
    const size_t x0 = q->col * b, y0 = q->row * b;
    const float *t00 = base + ((y0 + k0) * width + x0 + i0) * c4;
    const float *t10 = base + ((y0 + k0) * width + x0 + i1) * c4;
    const float *t01 = base + ((y0 + k1) * width + x0 + i0) * c4;
    const float *t11 = base + ((y0 + k1) * width + x0 + i1) * c4;
    for (uint32_t c = 0; c < c4; c++)
        out[c] = floor_lerp(floor_lerp(t00[c], t01[c], fy), floor_lerp(t10[c], t11[c], fy), fx);
}

/* A lookup by (face, quad), as pb_sampler_point takes it: the floor maps
 * it to the ptex id too, through a plain array. */
static inline void floor_point(const floor_bake *fb, uint32_t face, uint32_t quad, double u,
                               double v, double du, double dv, float *out)
{
    const floor_quad *q = &fb->quads[fb->face_first[face] + quad];
    const double ru = 1.0 / du, rv = 1.0 / dv, rate = ru > rv ? ru : rv; /* as the sampler */
    uint64_t bits; /* as the sampler: a power of two's log2 from its exponent */
    memcpy(&bits, &rate, sizeof bits);
    const int pow2 = (bits & 0xfffffffffffffull) == 0;
    const double level = rate <= 1.0 ? 0.0 : pow2 ? (double)((int)(bits >> 52) - 1023) : log2(rate);
    int j0 = q->k;
    double t = 0.0;
    if (level < q->k) {
        j0 = (int)level; /* as the sampler: level >= 0 */
        t = level - j0;
    }
    float a[4], b[4];
    floor_level(fb, q, j0, u, v, a);
    if (t > 0.0) {
        floor_level(fb, q, j0 + 1, u, v, b);
        for (uint32_t c = 0; c < fb->stride; c++)
            a[c] = floor_lerp(a[c], b[c], (float)t);
    }
    memcpy(out, a, fb->stride * sizeof(float));
}

/* ---- the benchmark ------------------------------------------------------- */

typedef struct lookup {
    uint32_t ptex, face, quad;
    double u, v, d;
} lookup;

static uint64_t rng_state = 0x2545f4914f6cdd1dull;
static double rnd(void) /* uniform in [0, 1) */
{
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    return (double)(z >> 11) * 0x1.0p-53;
}

typedef struct side_times {
    double ours, ours_compact, floor, oiio, ptex;
} side_times;

/* The other texture systems timed beside ours; NULL when not built in. */
typedef struct references {
    pb_bench_oiio *oiio;
    pb_bench_ptex *ptex; /* the texture held: the warm sets */
    const char *ptex_path;
} references;

static volatile double sink;

static double time_ours(pb_sampler *s, const lookup *ls, size_t n)
{
    float out[4];
    double sum = 0;
    pb_error err;
    const double t0 = pb_bench_thread_cpu_seconds();
    for (size_t i = 0; i < n; i++) {
        if (pb_sampler_point(s, 0, ls[i].face, ls[i].quad, 0, ls[i].u, ls[i].v, ls[i].d, ls[i].d,
                             out, &err) != PB_OK)
            pb_bench_die("pb_sampler_point", &err);
        sum += out[0];
    }
    const double t = pb_bench_thread_cpu_seconds() - t0;
    sink = sum;
    return t;
}

static double time_floor(const floor_bake *fb, const lookup *ls, size_t n)
{
    float out[4];
    double sum = 0;
    const double t0 = pb_bench_thread_cpu_seconds();
    for (size_t i = 0; i < n; i++) {
        floor_point(fb, ls[i].face, ls[i].quad, ls[i].u, ls[i].v, ls[i].d, ls[i].d, out);
        sum += out[0];
    }
    const double t = pb_bench_thread_cpu_seconds() - t0;
    sink = sum;
    return t;
}

/* The lookup's (s, t) in the atlas and the footprint in s, t. */
static void atlas_st(const floor_bake *fb, const lookup *l, float st[4])
{
    const floor_quad *q = &fb->quads[l->ptex];
    const floor_file *ff = &fb->files[q->file];
    st[0] = (float)((q->col + l->u) / ff->cols);
    st[1] = (float)((q->row + l->v) / ff->rows);
    st[2] = (float)(l->d / ff->cols);
    st[3] = (float)(l->d / ff->rows);
}

static double time_oiio(pb_bench_oiio *o, const floor_bake *fb, const lookup *ls, size_t n)
{
    float out[4], st[4];
    double sum = 0;
    const double t0 = pb_bench_thread_cpu_seconds();
    for (size_t i = 0; i < n; i++) {
        atlas_st(fb, &ls[i], st);
        pb_bench_oiio_lookup(o, fb->quads[ls[i].ptex].file, st[0], st[1], st[2], st[3], out);
        sum += out[0];
    }
    const double t = pb_bench_thread_cpu_seconds() - t0;
    sink = sum;
    return t;
}

static double time_ptex(pb_bench_ptex *p, const lookup *ls, size_t n)
{
    float out[4];
    double sum = 0;
    const double t0 = pb_bench_thread_cpu_seconds();
    for (size_t i = 0; i < n; i++) {
        pb_bench_ptex_lookup(p, ls[i].ptex, (float)ls[i].u, (float)ls[i].v, (float)ls[i].d, out);
        sum += out[0];
    }
    const double t = pb_bench_thread_cpu_seconds() - t0;
    sink = sum;
    return t;
}

/* ---- T threads: ours and the floor, each thread its own slice ----------- */

typedef struct par_arg {
    pb_sampler *s;
    const floor_bake *fb;
    const lookup *ls;
    size_t n;
    int floor;
} par_arg;

static void *par_main(void *p)
{
    par_arg *a = p;
    if (a->floor)
        time_floor(a->fb, a->ls, a->n);
    else
        time_ours(a->s, a->ls, a->n);
    return NULL;
}

/* Wall seconds of all n lookups split over `threads` threads (at most 64). */
static double time_parallel(pb_sampler *s, const floor_bake *fb, const lookup *ls, size_t n,
                            int threads, int floor)
{
    pthread_t ids[64];
    par_arg args[64];
    const double t0 = pb_bench_wall_seconds();
    for (int t = 0; t < threads; t++) {
        size_t a = n * (size_t)t / (size_t)threads, b = n * (size_t)(t + 1) / (size_t)threads;
        args[t] = (par_arg){s, fb, ls + a, b - a, floor};
        if (pthread_create(&ids[t], NULL, par_main, &args[t]) != 0)
            pb_bench_die("pthread_create", NULL);
    }
    for (int t = 0; t < threads; t++)
        pthread_join(ids[t], NULL);
    return pb_bench_wall_seconds() - t0;
}

/* A random quad that is not a hole. */
static uint32_t random_quad(const floor_bake *fb)
{
    uint32_t p;
    do
        p = (uint32_t)(rnd() * (double)fb->quad_count);
    while (fb->quads[p].k < 0);
    return p;
}

/* A random quad and (u, v) uniform in it, into *l (all but d); the quad. */
static uint32_t random_point(const floor_bake *fb, lookup *l)
{
    const uint32_t p = random_quad(fb);
    l->ptex = p;
    l->face = fb->quads[p].face;
    l->quad = fb->quads[p].quad;
    l->u = rnd();
    l->v = rnd();
    return p;
}

static void make_lookups(const floor_bake *fb, int kmax, int pow2, lookup *ls, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        random_point(fb, &ls[i]);
        double level = pow2 ? floor(rnd() * (kmax + 1)) : rnd() * kmax;
        if (!pow2 && level == floor(level))
            level += 0.5; /* a power of two by chance: not this set's case */
        ls[i].d = 1.0 / exp2(level);
    }
}

/* What a renderer asks when it shades a grid point by point: a random
 * quad, a rate n = 2^x rounded (x uniform in [1, K]: mostly not a power of
 * two), the quad's n x n grid of centres in order with du = dv = 1/n, then
 * the next quad. */
static void make_coherent(const floor_bake *fb, int kmax, lookup *ls, size_t n)
{
    size_t i = 0;
    while (i < n) {
        const uint32_t p = random_quad(fb);
        const uint32_t rate = (uint32_t)lround(exp2(1.0 + rnd() * (kmax - 1)));
        for (uint32_t y = 0; y < rate && i < n; y++)
            for (uint32_t x = 0; x < rate && i < n; x++, i++) {
                ls[i].ptex = p;
                ls[i].face = fb->quads[p].face;
                ls[i].quad = fb->quads[p].quad;
                ls[i].u = (x + 0.5) / rate;
                ls[i].v = (y + 0.5) / rate;
                ls[i].d = 1.0 / rate;
            }
    }
}

/* What the project's renderer (src/render/render.c) asks when it shades
 * through point lookups: it dices a quad at a rate from its screen size,
 * mostly 16-64, and shades every grid vertex.  So: a random quad, a rate n
 * uniform in [16, 64] (du = dv = 1/n, mostly not a power of two), its
 * (n + 1)^2 vertices (x / n, y / n) in row order, then the next quad. */
static void make_grid(const floor_bake *fb, lookup *ls, size_t n)
{
    size_t i = 0;
    while (i < n) {
        const uint32_t p = random_quad(fb);
        const uint32_t rate = 16 + (uint32_t)(rnd() * 49.0);
        for (uint32_t y = 0; y <= rate && i < n; y++)
            for (uint32_t x = 0; x <= rate && i < n; x++, i++) {
                ls[i].ptex = p;
                ls[i].face = fb->quads[p].face;
                ls[i].quad = fb->quads[p].quad;
                ls[i].u = (double)x / rate;
                ls[i].v = (double)y / rate;
                ls[i].d = 1.0 / rate;
            }
    }
}

/* Bit for bit (memcmp on floats would do, but says nothing of intent). */
static int same_bits(const float *a, const float *b, uint32_t count)
{
    for (uint32_t c = 0; c < count; c++) {
        uint32_t x, y;
        memcpy(&x, &a[c], sizeof x);
        memcpy(&y, &b[c], sizeof y);
        if (x != y)
            return 0;
    }
    return 1;
}

/* s holds tiles as floats (the default), s_compact in the files' type. */
static void run_set(const char *name, pb_sampler *s, pb_sampler *s_compact, const floor_bake *fb,
                    const references *ref, const lookup *ls, size_t n, int repeat, int threads)
{
    pb_bench_oiio *oiio = ref->oiio;
    pb_bench_ptex *ptex = ref->ptex;
    /* Agreement, and the warm-up of our cache (and of Ptex's). */
    double max_oiio = 0, sum_oiio = 0, max_ptex = 0, sum_ptex = 0;
    for (size_t i = 0; i < n; i++) {
        float a[4] = {0}, ac[4] = {0}, b[4] = {0}, c[4] = {0}, st[4];
        pb_error err;
        if (pb_sampler_point(s, 0, ls[i].face, ls[i].quad, 0, ls[i].u, ls[i].v, ls[i].d, ls[i].d, a,
                             &err) != PB_OK ||
            pb_sampler_point(s_compact, 0, ls[i].face, ls[i].quad, 0, ls[i].u, ls[i].v, ls[i].d,
                             ls[i].d, ac, &err) != PB_OK)
            pb_bench_die("pb_sampler_point", &err);
        floor_point(fb, ls[i].face, ls[i].quad, ls[i].u, ls[i].v, ls[i].d, ls[i].d, b);
        if (!same_bits(a, b, fb->stride) || !same_bits(ac, b, fb->stride)) {
            fprintf(stderr,
                    "bench_sampler: lookup %zu (ptex %u, u %.17g, v %.17g, d %.17g): ours %.9g "
                    "%.9g %.9g %.9g, floor %.9g %.9g %.9g %.9g\n",
                    i, (unsigned)ls[i].ptex, ls[i].u, ls[i].v, ls[i].d, a[0], a[1], a[2], a[3],
                    b[0], b[1], b[2], b[3]);
            pb_bench_die("ours and the floor disagree", NULL);
        }
        if (oiio) {
            atlas_st(fb, &ls[i], st);
            pb_bench_oiio_lookup(oiio, fb->quads[ls[i].ptex].file, st[0], st[1], st[2], st[3], c);
            for (int ch = 0; ch < 3; ch++) {
                double d = fabs((double)c[ch] - a[ch]);
                max_oiio = fmax(max_oiio, d);
                sum_oiio += d;
            }
        }
        if (ptex) {
            pb_bench_ptex_lookup(ptex, ls[i].ptex, (float)ls[i].u, (float)ls[i].v, (float)ls[i].d,
                                 c);
            for (int ch = 0; ch < 3; ch++) {
                double d = fabs((double)c[ch] - a[ch]);
                max_ptex = fmax(max_ptex, d);
                sum_ptex += d;
            }
        }
    }
    side_times best = {1e30, 1e30, 1e30, 1e30, 1e30};
    for (int r = 0; r < repeat; r++) {
        best.ours = fmin(best.ours, time_ours(s, ls, n));
        best.ours_compact = fmin(best.ours_compact, time_ours(s_compact, ls, n));
        best.floor = fmin(best.floor, time_floor(fb, ls, n));
        if (oiio)
            best.oiio = fmin(best.oiio, time_oiio(oiio, fb, ls, n));
        if (ptex)
            best.ptex = fmin(best.ptex, time_ptex(ptex, ls, n));
    }
    const double ours = best.ours * 1e9 / n, fl = best.floor * 1e9 / n;
    printf("%s: ours_ns=%.1f floor_ns=%.1f ours_over_floor=%.2f", name, ours, fl, ours / fl);
    printf(" compact_ns=%.1f compact_over_ours=%.2f", best.ours_compact * 1e9 / n,
           best.ours_compact / best.ours);
    if (oiio) {
        const double o = best.oiio * 1e9 / n;
        printf(" oiio_ns=%.1f oiio_over_ours=%.2f", o, o / ours);
    }
    if (ptex) {
        const double x = best.ptex * 1e9 / n;
        printf(" ptex_ns=%.1f ptex_over_ours=%.2f", x, x / ours);
    }
    printf("\n  agreement: ours (both tile types) == floor bit for bit on all %zu lookups", n);
    if (oiio)
        printf("; |oiio - ours| over Cs: max %.3g, mean %.3g", max_oiio, sum_oiio / (3.0 * n));
    if (ptex)
        printf("; |ptex - ours|: max %.3g, mean %.3g", max_ptex, sum_ptex / (3.0 * n));
    printf("\n");
    if (threads < 2)
        return;
    /* One cache, one lock, T threads: what contention costs (wall time). */
    double ours_t = 1e30, floor_t = 1e30;
    for (int r = 0; r < repeat; r++) {
        ours_t = fmin(ours_t, time_parallel(s, fb, ls, n, threads, 0));
        floor_t = fmin(floor_t, time_parallel(s, fb, ls, n, threads, 1));
    }
    printf("  %d threads (wall, per lookup per thread): ours_ns=%.1f floor_ns=%.1f "
           "ours_over_floor=%.2f\n",
           threads, ours_t * threads * 1e9 / n, floor_t * threads * 1e9 / n, ours_t / floor_t);
}

/* ---- under a cache cap ---------------------------------------------------- */

/* Random quads, (u, v) uniform; `finest`: at the quad's finest level (rate
 * 2^K), else what a ray tracer asks: a filter width log-uniform over the
 * quad's own levels (rate 2^x, x uniform in [0, K]). */
static void make_random_levels(const floor_bake *fb, int finest, lookup *ls, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        const uint32_t p = random_point(fb, &ls[i]);
        const double level = finest ? fb->quads[p].k : rnd() * fb->quads[p].k;
        ls[i].d = 1.0 / exp2(level);
    }
}

typedef struct capped_case {
    /* the default cache (every tile held); the capped one with the default
     * tile storage (automatic: the bake outgrows the cap, so the files'
     * type) and with floats forced (compact_tiles = -1, the storage before
     * the automatic choice) */
    pb_sampler *warm, *capped, *floats;
    pb_bench_oiio *oiio, *oiio_cap; /* NULL without OpenImageIO */
    /* Ptex's cache unlimited and capped, the texture taken and released on
     * every lookup (Ptex prunes only textures nobody holds); NULL without
     * Ptex */
    pb_bench_ptex *ptex, *ptex_cap;
    const floor_bake *fb;
} capped_case;

/* One set on the warm and the capped sampler (and OpenImageIO's two, and
 * Ptex's), the loops interleaved: the ratio capped / warm is of one run.
 * The capped sampler must give the warm one's values bit for bit, and
 * capped Ptex warm Ptex's. */
static void run_capped(const char *name, const capped_case *cc, const lookup *ls, size_t n,
                       int repeat)
{
    for (size_t i = 0; i < n; i++) {
        float a[4], b[4], bc[4], c[4], st[4];
        pb_error err;
        if (pb_sampler_point(cc->warm, 0, ls[i].face, ls[i].quad, 0, ls[i].u, ls[i].v, ls[i].d,
                             ls[i].d, a, &err) != PB_OK ||
            pb_sampler_point(cc->capped, 0, ls[i].face, ls[i].quad, 0, ls[i].u, ls[i].v, ls[i].d,
                             ls[i].d, b, &err) != PB_OK ||
            pb_sampler_point(cc->floats, 0, ls[i].face, ls[i].quad, 0, ls[i].u, ls[i].v, ls[i].d,
                             ls[i].d, bc, &err) != PB_OK)
            pb_bench_die("pb_sampler_point", &err);
        if (!same_bits(a, b, cc->fb->stride) || !same_bits(a, bc, cc->fb->stride))
            pb_bench_die("the capped sampler and the warm one disagree", NULL);
        if (cc->oiio) {
            atlas_st(cc->fb, &ls[i], st);
            pb_bench_oiio_lookup(cc->oiio, cc->fb->quads[ls[i].ptex].file, st[0], st[1], st[2],
                                 st[3], c);
            pb_bench_oiio_lookup(cc->oiio_cap, cc->fb->quads[ls[i].ptex].file, st[0], st[1], st[2],
                                 st[3], c);
        }
        if (cc->ptex) {
            pb_bench_ptex_lookup(cc->ptex, ls[i].ptex, (float)ls[i].u, (float)ls[i].v,
                                 (float)ls[i].d, a);
            pb_bench_ptex_lookup(cc->ptex_cap, ls[i].ptex, (float)ls[i].u, (float)ls[i].v,
                                 (float)ls[i].d, b);
            if (!same_bits(a, b, cc->fb->stride))
                pb_bench_die("capped Ptex and warm Ptex disagree", NULL);
        }
    }
    pb_sampler_stats before, after, before_c, after_c;
    pb_sampler_get_stats(cc->capped, &before);
    pb_sampler_get_stats(cc->floats, &before_c);
    uint64_t ptex_reads0 = 0, ptex_reads1 = 0, mem, peak;
    if (cc->ptex_cap)
        pb_bench_ptex_stats(cc->ptex_cap, &mem, &peak, &ptex_reads0);
    double warm = 1e30, capped = 1e30, floats = 1e30, oiio = 1e30, oiio_cap = 1e30;
    double ptex = 1e30, ptex_cap = 1e30;
    for (int r = 0; r < repeat; r++) {
        warm = fmin(warm, time_ours(cc->warm, ls, n));
        capped = fmin(capped, time_ours(cc->capped, ls, n));
        floats = fmin(floats, time_ours(cc->floats, ls, n));
        if (cc->oiio) {
            oiio = fmin(oiio, time_oiio(cc->oiio, cc->fb, ls, n));
            oiio_cap = fmin(oiio_cap, time_oiio(cc->oiio_cap, cc->fb, ls, n));
        }
        if (cc->ptex) {
            ptex = fmin(ptex, time_ptex(cc->ptex, ls, n));
            ptex_cap = fmin(ptex_cap, time_ptex(cc->ptex_cap, ls, n));
        }
    }
    pb_sampler_get_stats(cc->capped, &after);
    pb_sampler_get_stats(cc->floats, &after_c);
    const double per = 1e9 / (double)n, lookups = (double)n * repeat;
    printf("capped %s: warm_ns=%.1f capped_ns=%.1f capped_over_warm=%.2f misses_per_lookup=%.4f "
           "float_capped_ns=%.1f float_capped_over_warm=%.2f float_misses_per_lookup=%.4f",
           name, warm * per, capped * per, capped / warm,
           (double)(after.misses - before.misses) / lookups, floats * per, floats / warm,
           (double)(after_c.misses - before_c.misses) / lookups);
    if (cc->oiio)
        printf(" oiio_warm_ns=%.1f oiio_capped_ns=%.1f oiio_capped_over_warm=%.2f "
               "oiio_capped_over_ours_capped=%.2f",
               oiio * per, oiio_cap * per, oiio_cap / oiio, oiio_cap / capped);
    if (cc->ptex) {
        pb_bench_ptex_stats(cc->ptex_cap, &mem, &peak, &ptex_reads1);
        printf(" ptex_warm_ns=%.1f ptex_capped_ns=%.1f ptex_capped_over_warm=%.2f "
               "ptex_capped_over_ours_capped=%.2f ptex_block_reads_per_lookup=%.4f",
               ptex * per, ptex_cap * per, ptex_cap / ptex, ptex_cap / capped,
               (double)(ptex_reads1 - ptex_reads0) / lookups);
    }
    printf("\n");
}

/* The capped sets: a cache of `cap` bytes. */
static void run_capped_sets(pb_sampler *warm, const floor_bake *fb, const references *ref,
                            const char *out, size_t n, size_t grid_n, int repeat, size_t cap)
{
    pb_bench_oiio *oiio = ref->oiio;
    pb_sampler_options o;
    memset(&o, 0, sizeof o);
    o.cache_bytes = cap;
    capped_case cc = {warm, NULL, NULL, oiio, NULL, NULL, NULL, fb};
    pb_error err;
    if (pb_sampler_open(out, &o, &cc.capped, &err) != PB_OK)
        pb_bench_die("sampler", &err);
    o.compact_tiles = -1;
    if (pb_sampler_open(out, &o, &cc.floats, &err) != PB_OK)
        pb_bench_die("sampler", &err);
    if (oiio) {
        const char **paths = calloc(fb->file_count, sizeof *paths);
        for (size_t i = 0; paths && i < fb->file_count; i++)
            paths[i] = fb->files[i].path;
        cc.oiio_cap = paths ? pb_bench_oiio_create(paths, fb->file_count, cap) : NULL;
        free(paths);
        if (!cc.oiio_cap)
            pb_bench_die("OpenImageIO TextureSystem setup failed", NULL);
    }
    if (ref->ptex) {
        cc.ptex = pb_bench_ptex_create(ref->ptex_path, 0, 1);
        cc.ptex_cap = pb_bench_ptex_create(ref->ptex_path, cap, 1);
        if (!cc.ptex || !cc.ptex_cap)
            pb_bench_die("Ptex cache setup failed", NULL);
    }
    printf(
        "# capped: cache_bytes = %zu = 1/%.2f of the finest level's tiles of Cs (%zu bytes as "
        "floats); %zu lookups per set (grid, coherent: %zu), best of %d interleaved runs after one "
        "untimed one",
        cap, (double)fb->finest_bytes / (double)cap, fb->finest_bytes, n, grid_n, repeat);
    if (oiio)
        printf("; OpenImageIO's max_memory_MB set to the same bytes (it reports %.0f)",
               pb_bench_oiio_cap_bytes(cc.oiio_cap));
    if (ref->ptex)
        printf("; Ptex: PtexCache::create(0, the same bytes), the texture taken and released per "
               "lookup (warm: maxMem 0, unlimited)");
    printf("\n");
    /* grid and coherent at grid_n: ~2,500 and ~60 lookups per quad, so
     * that they visit hundreds (thousands) of quads, not a few that fit */
    lookup *ls = malloc((grid_n > n ? grid_n : n) * sizeof *ls);
    if (!ls)
        pb_bench_die("out of memory", NULL);
    make_grid(fb, ls, grid_n);
    run_capped("grid", &cc, ls, grid_n, repeat);
    int kmax = 0;
    for (size_t q = 0; q < fb->quad_count; q++)
        kmax = fb->quads[q].k > kmax ? fb->quads[q].k : kmax;
    make_coherent(fb, kmax, ls, grid_n);
    run_capped("coherent", &cc, ls, grid_n, repeat);
    make_random_levels(fb, 0, ls, n);
    run_capped("raytrace", &cc, ls, n, repeat);
    make_random_levels(fb, 1, ls, n);
    run_capped("finest", &cc, ls, n, repeat);
    pb_sampler_stats st;
    pb_sampler_get_stats(cc.capped, &st);
    printf("# capped cache: %zu tiles, %zu bytes (cap %zu, peak %zu), %llu hits, %llu misses\n",
           st.tiles_cached, st.cache_bytes, st.cache_cap, st.cache_peak,
           (unsigned long long)st.hits, (unsigned long long)st.misses);
    if (cc.ptex_cap) {
        uint64_t mem, peak, reads;
        pb_bench_ptex_stats(cc.ptex_cap, &mem, &peak, &reads);
        printf("# capped Ptex cache: %llu bytes (cap %zu, peak %llu), %llu block reads\n",
               (unsigned long long)mem, cap, (unsigned long long)peak, (unsigned long long)reads);
    }
    free(ls);
    pb_bench_ptex_destroy(cc.ptex);
    pb_bench_ptex_destroy(cc.ptex_cap);
    pb_bench_oiio_destroy(cc.oiio_cap);
    pb_sampler_close(cc.capped);
    pb_sampler_close(cc.floats);
}

/* ---- Ptex: the same texels through libPtex ------------------------------ */

/* Subdiv 0's variable 0 (Cs) as DIR/<subdiv>/<variable>.ptx, written from
 * the bake by the library's exporter (scene: `scene`, or NULL for the path
 * the manifest records); its path into `path`. */
static void ptex_export(pb_sampler *s, const char *out, const char *scene, const char *dir,
                        char *path, size_t size)
{
    pb_export_ptex_options eo;
    memset(&eo, 0, sizeof eo);
    eo.scene_path = scene;
    pb_export_ptex_stats st;
    pb_error err;
    if (pb_export_ptex(out, dir, &eo, &st, &err) != PB_OK)
        pb_bench_die("pb_export_ptex", &err);
    snprintf(path, size, "%s/%s/%s.ptx", dir, pb_sampler_subdiv_name(s, 0),
             pb_sampler_variable_name(s, 0));
    printf("# ptex: the bake exported by pb_export_ptex (%zu files, %zu faces, %llu bytes); "
           "ptex = PtexFilter f_bilinear, noedgeblend, premultiply off, face = ptex id\n",
           st.files, st.faces, (unsigned long long)st.bytes);
}

/* The largest |ptex - ours| allowed at the finest level, relative to
 * max(1, |ours|).  Both read the same four stored texels (half floats
 * decoded exactly) with the same weights from the same float (u, v) and
 * differ only in float arithmetic: ours lerps (a + (b - a) w, rows then
 * columns), Ptex sums the texels times the products of float weights and
 * divides by the kernel's total weight (1 to a rounding).  That is a few
 * roundings of 2^-24 each, so 2^-20 (16 float ulps at 1) is the bound; a
 * wrong texel, level or weight is off by far more (half-float steps are
 * 2^-11 at 1). */
#define PTEX_TOLERANCE 0x1p-20

/* Ptex against ours at each quad's finest level on n random points
 * (random_point: a random quad, (u, v) uniform, so at K = 5 one point in
 * 32 per axis is within half a texel of an edge and clamps), u and v
 * rounded to float for both, since Ptex takes floats; a difference beyond
 * PTEX_TOLERANCE is an error.  The random state is restored after, so the
 * sets that follow are the same with or without Ptex. */
static void check_ptex(pb_sampler *s, pb_bench_ptex *p, const floor_bake *fb, size_t n)
{
    const uint64_t saved = rng_state;
    double max_d = 0;
    size_t same = 0;
    for (size_t i = 0; i < n; i++) {
        lookup l;
        const uint32_t q = random_point(fb, &l);
        const float u = (float)l.u, v = (float)l.v, w = ldexpf(1.0f, -fb->quads[q].k);
        float a[4], b[4];
        pb_error err;
        if (pb_sampler_point(s, 0, l.face, l.quad, 0, u, v, w, w, a, &err) != PB_OK)
            pb_bench_die("pb_sampler_point", &err);
        pb_bench_ptex_lookup(p, q, u, v, w, b);
        for (uint32_t c = 0; c < fb->stride; c++) {
            const double d = fabs((double)a[c] - b[c]);
            if (d > PTEX_TOLERANCE * fmax(1.0, fabs((double)a[c]))) {
                fprintf(stderr,
                        "bench_sampler: ptex %u at (%.9g, %.9g), K %d, channel %u: ours %.9g, "
                        "Ptex %.9g\n",
                        (unsigned)q, u, v, fb->quads[q].k, (unsigned)c, a[c], b[c]);
                pb_bench_die("Ptex and ours disagree at the finest level", NULL);
            }
            max_d = fmax(max_d, d);
        }
        same += same_bits(a, b, fb->stride);
    }
    rng_state = saved;
    printf("# ptex agreement at the finest level: %zu random points, %zu bit for bit, max "
           "|ptex - ours| %.3g (allowed %.3g x max(1, |ours|))\n",
           n, same, max_d, PTEX_TOLERANCE);
}

int main(int argc, char **argv)
{
    pb_bench_set_program("bench_sampler");
    int rows = 24, cols = 48, repeat = 5, use_oiio = 1, use_ptex = 1, threads = 1;
    uint32_t size = 512, max_res = 32;
    size_t n = 1000000, capped_n = 100000, cap_divisor = 4, cap_bytes = 0;
    const char *scene_dir = NULL, *baked = NULL, *only = NULL; /* --set: one set (profiling) */
    for (int i = 1; i < argc; i++) {
        const char *opt = argv[i], *val = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(opt, "--rows") == 0 && val)
            rows = (int)pb_bench_option_long(opt, argv[++i], 3, 100000);
        else if (strcmp(opt, "--cols") == 0 && val)
            cols = (int)pb_bench_option_long(opt, argv[++i], 3, 100000);
        else if (strcmp(opt, "--size") == 0 && val)
            size = (uint32_t)pb_bench_option_long(opt, argv[++i], 16, 16384);
        else if (strcmp(opt, "--max-res") == 0 && val)
            max_res = (uint32_t)pb_bench_option_long(opt, argv[++i], 1, 4096);
        else if (strcmp(opt, "--lookups") == 0 && val)
            n = (size_t)pb_bench_option_long(opt, argv[++i], 1, 1000000000);
        else if (strcmp(opt, "--repeat") == 0 && val)
            repeat = (int)pb_bench_option_long(opt, argv[++i], 1, 1000);
        else if (strcmp(opt, "--scene-dir") == 0 && val)
            scene_dir = argv[++i];
        else if (strcmp(opt, "--threads") == 0 && val)
            threads = (int)pb_bench_option_long(opt, argv[++i], 1, 64);
        else if (strcmp(opt, "--baked") == 0 && val)
            baked = argv[++i];
        else if (strcmp(opt, "--no-oiio") == 0)
            use_oiio = 0;
        else if (strcmp(opt, "--no-ptex") == 0)
            use_ptex = 0;
        else if (strcmp(opt, "--set") == 0 && val)
            only = argv[++i];
        else if (strcmp(opt, "--capped-lookups") == 0 && val)
            capped_n = (size_t)pb_bench_option_long(opt, argv[++i], 1, 1000000000);
        else if (strcmp(opt, "--cap-divisor") == 0 && val)
            cap_divisor = (size_t)pb_bench_option_long(opt, argv[++i], 1, 1000000);
        else if (strcmp(opt, "--cap-bytes") == 0 && val)
            cap_bytes = (size_t)pb_bench_option_long(opt, argv[++i], 1, 1L << 40);
        else {
            const int help = strcmp(opt, "--help") == 0;
            fprintf(help ? stdout : stderr,
                    "usage: bench_sampler [--rows R] [--cols C] [--size W] [--max-res N]\n"
                    "                     [--lookups N] [--repeat R] [--scene-dir DIR | --baked "
                    "OUT]\n"
                    "                     [--threads T] [--no-oiio] [--no-ptex] [--set "
                    "pow2|npot|coherent|grid|capped]\n"
                    "                     [--capped-lookups N] [--cap-divisor D | --cap-bytes "
                    "B]\n");
            return help ? 0 : 2;
        }
    }
    if (max_res & (max_res - 1))
        pb_bench_usage_error("--max-res %u: a power of two", (unsigned)max_res);
    if (only && strcmp(only, "pow2") != 0 && strcmp(only, "npot") != 0 &&
        strcmp(only, "coherent") != 0 && strcmp(only, "grid") != 0 && strcmp(only, "capped") != 0) {
        fprintf(stderr, "bench_sampler: --set %s: expected pow2, npot, coherent, grid or capped\n",
                only);
        return 2;
    }

    char temp[] = "/tmp/pb_bench_sampler_XXXXXX", out[1100], path[1100];
    char ptex_dir[] = "/tmp/pb_bench_sampler_ptex_XXXXXX", ptex_path[1400];
    const char *dir = scene_dir;
    if (baked) {
        /* a bake of this scene made before (--scene-dir): no scene, no bake */
        snprintf(out, sizeof out, "%s", baked);
    } else if (!dir) {
        if (!mkdtemp(temp))
            pb_bench_die("mkdtemp", NULL);
        dir = temp;
    } else if (mkdir(dir, 0777) != 0 && access(dir, W_OK) != 0) {
        pb_bench_die("cannot create the scene directory", NULL);
    }
    pb_error err;
    if (!baked) {
        pb_bench_write_sphere_scene(dir, rows, cols, size, 2, max_res);
        snprintf(path, sizeof path, "%s/scene.json", dir);
        snprintf(out, sizeof out, "%s/bake", dir);
        pb_scene *scene = NULL;
        if (pb_scene_read(path, NULL, &scene, &err) != PB_OK)
            pb_bench_die("scene", &err);
        pb_bake_options bo;
        memset(&bo, 0, sizeof bo);
        bo.thread_count = 2;
        pb_bake_stats st;
        if (pb_bake_run(scene, &bo, out, NULL, NULL, &st, &err) != PB_OK)
            pb_bench_die("bake", &err);
        pb_scene_destroy(scene);
    }

    floor_bake fb;
    memset(&fb, 0, sizeof fb);
    floor_load(out, &fb);
    int kmax = 0;
    for (size_t q = 0; q < fb.quad_count; q++)
        kmax = fb.quads[q].k > kmax ? fb.quads[q].k : kmax;
    pb_sampler *s = NULL, *s_compact = NULL;
    pb_sampler_options compact;
    memset(&compact, 0, sizeof compact);
    compact.compact_tiles = 1;
    if (pb_sampler_open(out, NULL, &s, &err) != PB_OK ||
        pb_sampler_open(out, &compact, &s_compact, &err) != PB_OK)
        pb_bench_die("sampler", &err);
    pb_bench_oiio *oiio = NULL;
    if (use_oiio && pb_bench_oiio_available()) {
        const char **paths = calloc(fb.file_count, sizeof *paths);
        for (size_t i = 0; i < fb.file_count; i++)
            paths[i] = fb.files[i].path;
        oiio = pb_bench_oiio_create(paths, fb.file_count, 0);
        free(paths);
        if (!oiio)
            pb_bench_die("OpenImageIO TextureSystem setup failed", NULL);
    }
    references ref = {oiio, NULL, NULL};
    if (use_ptex && pb_bench_ptex_available()) {
        if (!mkdtemp(ptex_dir))
            pb_bench_die("mkdtemp", NULL);
        ptex_export(s, out, baked ? NULL : path, ptex_dir, ptex_path, sizeof ptex_path);
        ref.ptex_path = ptex_path;
        ref.ptex = pb_bench_ptex_create(ptex_path, 0, 0);
        if (!ref.ptex)
            pb_bench_die("Ptex cache setup failed", NULL);
        check_ptex(s, ref.ptex, &fb, 100000);
    } else if (use_ptex) {
        printf("# ptex: not configured (cmake -DPB_PTEX_PREFIX=DIR names a Ptex install)\n");
    }
    if (baked)
        printf("# bake %s (given with --baked): %zu quads, K up to %d, %zu files; Cs\n", out,
               fb.quad_count, kmax, fb.file_count);
    else
        printf("# scene: UV sphere %dx%d, %zu quads, 2 poses x 6 views %ux%u, baked (atlas, tiff, "
               "half, centers, max_res %u, K up to %d) into %zu files; Cs (3 channels + "
               "coverage)\n",
               rows, cols, fb.quad_count, size, size, max_res, kmax, fb.file_count);
    printf("# %zu lookups per set (pow2, npot: random; coherent: quad by quad, each quad's grid "
           "in order; grid: a renderer's grids, rate 16-64, (n+1)^2 vertices in order), best of %d "
           "interleaved runs; ours warmed by one "
           "untimed run (cache hits only); 1 thread, thread CPU time%s\n",
           n, repeat,
           oiio ? "; oiio = TextureSystem::texture, trilinear MIP, bilinear, clamp"
                : (use_oiio ? "; OpenImageIO not built in (libopenimageio-dev missing)" : ""));
    lookup *ls = malloc(n * sizeof *ls);
    if (!ls)
        pb_bench_die("out of memory", NULL);
    if (!only || !strcmp(only, "pow2")) {
        make_lookups(&fb, kmax, 1, ls, n);
        run_set("pow2", s, s_compact, &fb, &ref, ls, n, repeat, threads);
    }
    if (!only || !strcmp(only, "npot")) {
        make_lookups(&fb, kmax, 0, ls, n);
        run_set("npot", s, s_compact, &fb, &ref, ls, n, repeat, threads);
    }
    if (!only || !strcmp(only, "coherent")) {
        make_coherent(&fb, kmax, ls, n);
        run_set("coherent", s, s_compact, &fb, &ref, ls, n, repeat, threads);
    }
    if (!only || !strcmp(only, "grid")) {
        make_grid(&fb, ls, n);
        run_set("grid", s, s_compact, &fb, &ref, ls, n, repeat, threads);
    }
    if (!only || !strcmp(only, "capped"))
        run_capped_sets(s, &fb, &ref, out, capped_n < n ? capped_n : n, n, repeat < 3 ? repeat : 3,
                        cap_bytes ? cap_bytes : fb.finest_bytes / cap_divisor);
    pb_sampler_stats stats;
    pb_sampler_get_stats(s, &stats);
    printf("# tile cache: %zu tiles, %zu bytes, %llu hits, %llu misses\n", stats.tiles_cached,
           stats.cache_bytes, (unsigned long long)stats.hits, (unsigned long long)stats.misses);
    pb_sampler_get_stats(s_compact, &stats);
    printf("# tile cache, compact tiles: %zu tiles, %zu bytes\n", stats.tiles_cached,
           stats.cache_bytes);

    free(ls);
    pb_bench_oiio_destroy(oiio);
    pb_bench_ptex_destroy(ref.ptex);
    if (ref.ptex)
        pb_bench_remove_dir(ptex_dir);
    pb_sampler_close(s);
    pb_sampler_close(s_compact);
    for (size_t i = 0; i < fb.file_count; i++)
        for (int l = 0; l < 13; l++)
            free(fb.files[i].levels[l]);
    free(fb.files);
    free(fb.quads);
    free(fb.face_first);
    if (!scene_dir && !baked) {
        pb_bench_remove_dir(temp);
    } else if (scene_dir) {
        printf("# kept: %s/scene.json and the bake %s\n", dir, out);
    }
    return 0;
}
