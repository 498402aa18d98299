/* Private to src/bake: the state of one bake while it runs, split by who
 * owns it, and the stages pb_bake_run (bake.c) calls in order.
 *
 *   bake_progress  (progress.c) the clock, the counters every stage adds
 *                  to, the progress callback and the abort flag;
 *   bake_store     (shade.c)    the atlas levels being filled and which
 *                  files are written; shading (shade.c) and reuse
 *                  (reuse.c) store quads into it;
 *   files.c        each texture file with its metadata, and the manifest.
 * All of them read the plan (plan.h) and never change it. */
#ifndef PB_BAKE_RUN_H
#define PB_BAKE_RUN_H

#include "bake/plan.h"
#include "manifest/manifest.h"

#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

/* ---- small helpers -------------------------------------------------------- */

double pb_bake_now(void);                    /* monotonic seconds */
double pb_bake_cpu_seconds(clockid_t clock); /* 0 if the clock fails */

/* A malloc'ed printf, or NULL. */
static inline char *pb_bake_format(const char *format, ...) __attribute__((format(printf, 1, 2)));
static inline char *pb_bake_format(const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    int n = vsnprintf(NULL, 0, format, ap);
    va_end(ap);
    if (n < 0)
        return NULL;
    char *s = malloc((size_t)n + 1);
    if (!s)
        return NULL;
    va_start(ap, format);
    vsnprintf(s, (size_t)n + 1, format, ap);
    va_end(ap);
    return s;
}

/* ---- progress (progress.c) ------------------------------------------------ */

typedef struct bake_progress {
    pb_bake_stats stats;
    pb_bake_progress_fn fn;
    void *user;
    const volatile sig_atomic_t *abort_flag;
    const char *out_dir; /* named by the cancel message */
    double start, interval;
    /* the parallel phase running, and when it last reported */
    pb_bake_stage stage;
    double last;
    atomic_size_t quads_done;
    atomic_size_t variables_shaded; /* (quad, variable) pairs shaded, at some level */
    atomic_uint_fast64_t micropolygons;
} bake_progress;

void pb_bake_progress_init(bake_progress *p, pb_bake_progress_fn fn, void *user);
/* Fills the counters and the time into the stats and calls the callback. */
void pb_bake_report(bake_progress *p, pb_bake_stage stage);
/* PB_ERR_CANCELLED once the abort flag is set.  Only on pb_bake_run's
 * thread: the flag may be a signal handler's sig_atomic_t. */
pb_result pb_bake_check_abort(const bake_progress *p, pb_error *err);
/* The pool's monitor of a parallel phase (ctx: the bake_progress): polls
 * the abort flag and reports every progress interval. */
pb_result pb_bake_monitor(void *ctx, pb_error *err);
/* Starts a parallel phase of `stage` for pb_bake_monitor. */
void pb_bake_phase_begin(bake_progress *p, pb_bake_stage stage);
/* The pool's longest sleep between two monitor calls. */
double pb_bake_monitor_period(const bake_progress *p);
/* The live shader's depth-map progress (pb_live_options.progress; user: the
 * bake_progress): counts the maps into the stats and runs the monitor, so
 * the phase reports and can be cancelled like the others; the last call
 * (every map done) is always reported. */
pb_result pb_bake_depth_progress(void *user, size_t maps_done, size_t map_count, pb_error *err);

/* ---- per-quad scratch (shade.c) ------------------------------------------- */

/* Holds all levels of all variables of one quad: [v][j] blocks of
 * block_size(j)^2 * (C_v + 1) floats. */
typedef struct quad_scratch {
    float *data;
    size_t *offset; /* [v * (maxk + 1) + j] */
    uint32_t maxk;
    /* the coverage's dicing: one per thread's scratch, so that the refined
     * neighbourhoods a workspace keeps (subdiv.h) are not built per quad */
    pb_dice_workspace *dice;
} quad_scratch;

pb_result pb_bake_scratch_init(const bake_plan *plan, quad_scratch *qs, pb_error *err);
void pb_bake_scratch_free(quad_scratch *qs);
static inline float *pb_bake_scratch_block(const quad_scratch *qs, size_t v, uint32_t j)
{
    return qs->data + qs->offset[v * (qs->maxk + 1) + j];
}

/* ---- the store (shade.c) -------------------------------------------------- */

typedef struct bake_atlas_group {
    atomic_uint remaining;    /* quads not stored yet */
    atomic_int complete;      /* every quad stored: its files may be written */
    struct bake_bands *bands; /* its levels, by bands (bands.h) */
} bake_atlas_group;

struct bake_coverage; /* coverage.h */
struct bake_copies;   /* copy.h */

typedef struct bake_store {
    const bake_plan *plan;
    struct bake_coverage *coverage; /* every quad stored is measured into it */
    struct bake_copies *copies;     /* incremental: atlas tiles copied from the old files */
    const char *tmp_dir;
    bake_atlas_group (*groups)[PB_MAX_K + 1]; /* [subdiv][group], atlas layout */
    atomic_int *file_claimed;                 /* atlas files: by the thread writing it */
    atomic_size_t files_claimed, files_written;
} bake_store;

/* The atlas bands (bands.h) and the claims of the atlas files. */
pb_result pb_bake_store_init(bake_store *st, const bake_plan *plan, const char *tmp_dir,
                             pb_error *err);
void pb_bake_store_free(bake_store *st);
/* Copies quad (s, q)'s levels from the scratch into the atlas, or writes
 * its per-quad files (adding the time to *write_seconds), and measures its
 * coverage (coverage.h). */
pb_result pb_bake_store_quad(bake_store *st, size_t s, size_t q, const quad_scratch *qs,
                             double *write_seconds, pb_error *err);
struct bake_partial;
/* Atlas layout: copies the levels the old bake gives each variable of
 * `pt` (pb_bake_partial_takes), the variables of mask `vars`, of quad
 * (s, q) between the scratch and the quad's atlas slot (to_atlas: scratch
 * to atlas, else back), without storing the quad. */
pb_result pb_bake_atlas_partial(bake_store *st, size_t s, size_t q, const quad_scratch *qs,
                                const struct bake_partial *pt, uint64_t vars, int to_atlas,
                                pb_error *err);
/* The mask of every variable of the plan (at most 64, pb_bake_run). */
static inline uint64_t pb_bake_all_variables(const bake_plan *plan)
{
    return plan->var_count >= 64 ? ~0ull : (1ull << plan->var_count) - 1;
}
/* Writes at most `max` atlas files whose groups are complete; *wrote says
 * how many. */
pb_result pb_bake_write_ready_files(bake_store *st, size_t max, double *write_seconds,
                                    size_t *wrote, pb_error *err);

/* ---- shading (shade.c) ---------------------------------------------------- */

typedef struct bake_shade_times {
    double grid_seconds, grid_cpu_seconds, write_seconds;
} bake_shade_times;

/* Shades the `count` quads of `work` (largest K first) on the plan's
 * threads into the store, writing each atlas file once its group is
 * complete.  `partial` (NULL: shade everything) says per quad which
 * levels of which variables the old bake `old` gives (bake_partial, reuse
 * stage): in the atlas layout they are in the store already, in the
 * per-quad layout they are read from `old`.  The workers' times are added
 * to *times. */
struct bake_partial;
struct bake_old; /* reuse, below */
pb_result pb_bake_shade(bake_store *st, const pb_shader *shader, const bake_work *work,
                        const struct bake_partial *partial, const struct bake_old *old,
                        size_t count, bake_progress *progress, bake_shade_times *times,
                        pb_error *err);

/* ---- incremental reuse (reuse.c) ------------------------------------------ */

/* A previous bake read back: its directory, its manifest (lenient) and,
 * per variable of the plan, the old variable of the same name, channels,
 * default and colour space (SIZE_MAX: none, so that variable is shaded). */
typedef struct bake_old {
    const char *dir;
    const pb_manifest *manifest;
    size_t *var_map;
} bake_old;

/* Fills old->var_map for the plan; PB_ERR_NO_MEMORY only. */
pb_result pb_bake_old_init(bake_old *old, const bake_plan *plan, const char *dir,
                           const pb_manifest *manifest, pb_error *err);
void pb_bake_old_free(bake_old *old);

/* What a quad to shade takes from the old bake: levels from(v) ..
 * old_levels - 1 (rate 2^j, which do not depend on K) of each variable v
 * of bit mask `reused`, from the old quad of K old_k at (col, row) of the
 * files old_files[old variable]; the other levels and variables are
 * shaded.  from(v) is 0 unless a paint change reaches v's coarse levels
 * 0 .. from(v) - 1 only (4 bits per variable in `from`).  reused == 0:
 * everything is shaded. */
typedef struct bake_partial {
    uint64_t reused;
    uint64_t from[4];
    uint32_t old_levels, old_k, col, row;
    const uint32_t *old_files; /* into the old manifest's quad_files */
} bake_partial;

/* The first level the old bake gives of variable v (v < 64). */
static inline uint32_t pb_bake_partial_from(const bake_partial *pt, size_t v)
{
    return (uint32_t)(pt->from[v / 16] >> (4 * (v % 16)) & 15u);
}
static inline void pb_bake_partial_set_from(bake_partial *pt, size_t v, uint32_t j)
{
    pt->from[v / 16] &= ~(15ull << (4 * (v % 16)));
    pt->from[v / 16] |= (uint64_t)(j & 15u) << (4 * (v % 16));
}
/* Whether the old bake gives level j of variable v (else it is shaded). */
static inline int pb_bake_partial_takes(const bake_partial *pt, size_t v, uint32_t j)
{
    return v < 64 && (pt->reused >> v & 1u) && j >= pb_bake_partial_from(pt, v) &&
           j < pt->old_levels;
}

/* One open old file per variable, with its levels decoded (reuse.c). */
typedef struct bake_old_cache bake_old_cache;
bake_old_cache *pb_bake_old_cache_create(size_t var_count); /* NULL: out of memory */
void pb_bake_old_cache_destroy(bake_old_cache *cache, size_t var_count);

/* Reads the levels `pt` takes of quad (s, q) from the old bake into the
 * scratch; returns the variables read whole (a subset of pt->reused: a
 * variable whose old levels cannot be read is then shaded). */
uint64_t pb_bake_read_old_parts(const bake_plan *plan, const bake_old *old, bake_old_cache *cache,
                                const bake_partial *pt, quad_scratch *qs);

/* What the old bake gives of quad `ptex` of `bs` (returns pt->reused: 0
 * for nothing; reuse.c states the rule).  by_regions: a variable whose
 * paint changed may still give the levels whose footprints miss every
 * changed tile (0 for a source that is not this bake's previous output). */
uint64_t pb_bake_reusable_parts(const bake_plan *plan, const bake_old *old, const bake_subdiv *bs,
                                uint32_t ptex, int by_regions, bake_partial *pt);
/* Whether `pt` gives all of quad bq: every variable, every level. */
int pb_bake_partial_whole(const bake_plan *plan, const bake_quad *bq, const bake_partial *pt);

/* How many quads of the plan's work the reuse rule takes whole from the
 * old bake (lenient manifest) without shading: every variable of the old
 * quad with the old images under its footprint, and all its levels (an
 * old K at least the new one; reuse.c states the rule).  Reading the old
 * files may still fail.  What pb_bake_plan_reuse_count and
 * pb_bake_status_check count; the other quads are shaded, some only for
 * some variables or levels. */
size_t pb_bake_count_reusable(const bake_plan *plan, const pb_manifest *old);

/* Stores every quad of work[0 .. *count) that the old bake `old` holds
 * whole, read back from the old files, and removes it from the list, which
 * keeps its order; partial[i] (capacity *count) says what the old bake
 * gives of the quad work[i] left.  In the atlas layout those levels are
 * already in the store; in the per-quad layout the shader reads them
 * (pb_bake_read_old_parts). */
pb_result pb_bake_reuse(bake_store *st, const bake_old *old, bake_work *work, bake_partial *partial,
                        size_t *count, bake_progress *progress, double *write_seconds,
                        pb_error *err);

/* The same from every directory of plan->o.source_dirs (quads taken
 * whole only; reuse_sources.c), on the plan's threads, one source per job (so as many old
 * manifests in memory as threads).  With PB_BAKE_SOURCES_ONLY (a merge of
 * shards) each source must be a shard of these inputs (its shard file's
 * scene hash), and a quad found in none fails the bake.  `partial` (NULL
 * for none) keeps step with the work list. */
pb_result pb_bake_reuse_sources(bake_store *st, bake_work *work, bake_partial *partial,
                                size_t *count, bake_progress *progress, double *write_seconds,
                                pb_error *err);

/* ---- files (files.c) ------------------------------------------------------ */

/* Writes file `f` into `tmp_dir` (levels[l] = file level or image l,
 * finest first) with its description and self-describing metadata. */
pb_result pb_bake_write_texture(const bake_plan *plan, const char *tmp_dir, const pb_bake_file *f,
                                const float *const *levels, pb_error *err);
/* The byte and texel counts of the written files into the stats, then the
 * manifest, last, into `tmp_dir`. */
pb_result pb_bake_write_manifest(const bake_plan *plan, const struct bake_coverage *coverage,
                                 const char *tmp_dir, pb_bake_stats *stats, pb_error *err);

#endif
