/* Incremental reuse from other bakes' directories (run.h,
 * pb_bake_reuse_sources): the shards of a merge, or earlier bakes.
 *
 * Design.  A source gives a quad whole or not at all (the rule of
 * reuse.c, pb_bake_reusable_parts, without dirty regions: a source is not
 * this bake's previous output, so nothing is shaded over its levels).  The
 * sources are read in parallel, one source per job: each decodes only its
 * own files, and the quads they store land in disjoint slots; a quad two
 * sources hold is stored once, by the first to claim it. */
#define _GNU_SOURCE
#include "bake/run.h"
#include "bake/shard.h"

#include "core/checked.h"
#include "manifest/manifest.h"

#include <string.h>

/* ---- sources, in parallel ------------------------------------------------ */

typedef struct sources_job {
    bake_store *st;
    const bake_work *work; /* the quads still to bake, largest K first */
    size_t count;
    atomic_uchar *claimed; /* per work entry: stored from some source */
    uint64_t scene_hash;
    bake_progress *progress;
    size_t *reused;        /* per worker */
    double *write_seconds; /* per worker */
    atomic_int stop;       /* a job failed or the bake was cancelled */
} sources_job;

/* Job i: every quad still unclaimed that source i holds.  Two sources may
 * hold the same quad (earlier bakes, not shards): the first to store it
 * claims it. */
static pb_result reuse_one_source(void *ctx, unsigned worker, size_t i, pb_error *err)
{
    sources_job *job = ctx;
    const bake_plan *b = job->st->plan;
    const char *dir = b->o.source_dirs[i];
    const int only = (b->o.flags & PB_BAKE_SOURCES_ONLY) != 0;
    pb_result r = PB_OK;
    if (only) {
        uint32_t index = 0, shards = 0;
        uint64_t hash = 0;
        r = pb_bake_shard_read_hash(dir, &index, &shards, &hash, err);
        if (r == PB_OK && hash != job->scene_hash)
            r = pb_error_set(err, PB_ERR_INVALID_ARGUMENT, dir, 0,
                             "shard %u of %u was baked from other inputs than the scene '%s' "
                             "has now (a mesh, camera, paint image or setting changed since): "
                             "bake the shards again",
                             (unsigned)index, (unsigned)shards, b->scene->path);
    }
    char *path = r == PB_OK ? pb_bake_format("%s/manifest.json", dir) : NULL;
    pb_manifest *old = NULL;
    pb_error e;
    pb_error_clear(&e);
    if (r == PB_OK && !path)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    else if (r == PB_OK && pb_manifest_read(path, PB_MANIFEST_LENIENT, &old, &e) != PB_OK && only)
        r = pb_error_set(err, e.code, path, e.line, "%s", e.message);
    free(path);
    quad_scratch qs;
    memset(&qs, 0, sizeof qs);
    bake_old_cache *cache = NULL;
    bake_old from = {dir, old, NULL};
    if (r == PB_OK && old) {
        r = pb_bake_scratch_init(b, &qs, err);
        if (r == PB_OK)
            r = pb_bake_old_init(&from, b, dir, old, err);
        cache = r == PB_OK ? pb_bake_old_cache_create(b->var_count) : NULL;
        if (r == PB_OK && !cache)
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    for (size_t q = 0; r == PB_OK && old && q < job->count && !atomic_load(&job->stop); q++) {
        const bake_work w = job->work[q];
        const bake_subdiv *bs = &b->subs[w.subdiv];
        const bake_quad *bq = &bs->quads[w.ptex];
        bake_partial pt; /* a source gives quads whole, or not at all */
        if (atomic_load(&job->claimed[q]) ||
            !pb_bake_reusable_parts(b, &from, bs, w.ptex, 0, &pt) ||
            !pb_bake_partial_whole(b, bq, &pt) ||
            (pt.reused = pb_bake_read_old_parts(b, &from, cache, &pt, &qs),
             !pb_bake_partial_whole(b, bq, &pt)) ||
            atomic_exchange(&job->claimed[q], 1))
            continue;
        r = pb_bake_store_quad(job->st, w.subdiv, w.ptex, &qs, &job->write_seconds[worker], err);
        job->reused[worker]++;
        atomic_fetch_add(&job->progress->quads_done, 1);
    }
    pb_bake_old_cache_destroy(cache, b->var_count);
    pb_bake_old_free(&from);
    pb_bake_scratch_free(&qs);
    pb_manifest_destroy(old);
    if (r != PB_OK)
        atomic_store(&job->stop, 1);
    return r;
}

/* The bake's monitor; a cancel also stops the jobs running. */
static pb_result sources_monitor(void *ctx, pb_error *err)
{
    sources_job *job = ctx;
    pb_result r = pb_bake_monitor(job->progress, err);
    if (r != PB_OK)
        atomic_store(&job->stop, 1);
    return r;
}

pb_result pb_bake_reuse_sources(bake_store *st, bake_work *work, bake_partial *partial,
                                size_t *count, bake_progress *progress, double *write_seconds,
                                pb_error *err)
{
    const bake_plan *b = st->plan;
    const size_t sources = b->o.source_count;
    const unsigned n = pb_parallel_worker_count(sources, b->o.thread_count);
    sources_job job;
    memset(&job, 0, sizeof job);
    job.st = st;
    job.work = work;
    job.count = *count;
    job.scene_hash = pb_bake_plan_scene_hash(b);
    job.progress = progress;
    atomic_init(&job.stop, 0);
    job.claimed = pb_calloc_array(*count ? *count : 1, sizeof *job.claimed);
    job.reused = pb_calloc_array(n ? n : 1, sizeof *job.reused);
    job.write_seconds = pb_calloc_array(n ? n : 1, sizeof *job.write_seconds);
    pb_result r = job.claimed && job.reused && job.write_seconds
                      ? PB_OK
                      : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    for (size_t q = 0; r == PB_OK && q < *count; q++)
        atomic_init(&job.claimed[q], 0);
    if (r == PB_OK && sources && *count) {
        pb_bake_phase_begin(progress, PB_BAKE_STAGE_REUSE);
        pb_parallel pool = {0};
        pool.count = sources;
        pool.thread_count = n;
        pool.job = reuse_one_source;
        pool.ctx = &job;
        pool.monitor = sources_monitor;
        pool.monitor_ctx = &job;
        pool.period = pb_bake_monitor_period(progress);
        pool.name = "bake";
        r = pb_parallel_run(&pool, NULL, err);
    }
    for (unsigned t = 0; job.reused && job.write_seconds && t < n; t++) {
        progress->stats.quads_reused += job.reused[t];
        *write_seconds += job.write_seconds[t];
    }
    size_t kept = 0; /* the list keeps its order */
    for (size_t q = 0; r == PB_OK && q < *count; q++)
        if (!atomic_load(&job.claimed[q])) {
            if (partial)
                partial[kept] = partial[q];
            work[kept++] = work[q];
        }
    if (r == PB_OK)
        *count = kept;
    free(job.claimed);
    free(job.reused);
    free(job.write_seconds);
    if (r == PB_OK && (b->o.flags & PB_BAKE_SOURCES_ONLY) && *count)
        r = pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0,
                         "merge: %zu %s in no shard, or not readable from it (the first: "
                         "subdiv '%s', ptex face %u)",
                         *count, *count == 1 ? "quad is" : "quads are",
                         b->subs[work[0].subdiv].sd->name, (unsigned)work[0].ptex);
    return r;
}
