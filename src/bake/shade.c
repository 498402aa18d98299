/* Shading quads and storing their levels (run.h): the shade stage, and the
 * store that it and the reuse stage fill.
 *
 * Design.  A quad is shaded, every level and variable, into its worker's
 * own scratch (an incremental bake shades only the levels and variables
 * the old bake does not give, and takes the others into the scratch
 * first: from the atlas, where the reuse stage put them, or in the
 * per-quad layout from the old quad's own files, each worker with its
 * own open files), then copied into its slot of the atlas (disjoint from
 * every other quad's slot): of the bands of its group (bands.h), which are
 * encoded as they complete (in an incremental bake with the old file's
 * tiles decoded into a band or copied, copy.h); or written straight to its
 * own files in the per-quad layout.  Every value is a function of its quad
 * only, so the output is bit-identical for any thread count.
 *
 * Atlas files are jobs too: once a K group has all its quads stored, each
 * of its files (one per variable) can be written (from its encoded bands)
 * by any thread, which then frees what it held.  A
 * worker writes one ready file after each quad, and the pool's last jobs
 * (one per atlas file, after the quads) write the rest, so files are
 * compressed while other threads shade and the files of the last group
 * are written in parallel too.  The pool hands jobs out in order, so a
 * file job waits only for quads already taken. */
#define _GNU_SOURCE
#include "bake/bands.h"
#include "bake/copy.h"
#include "bake/coverage.h"
#include "bake/run.h"

#include "core/checked.h"

#include <string.h>

/* ---- per-quad scratch ----------------------------------------------------- */

pb_result pb_bake_scratch_init(const bake_plan *plan, quad_scratch *qs, pb_error *err)
{
    const uint32_t maxk = plan->max_k;
    qs->maxk = maxk;
    qs->data = NULL;
    qs->dice = NULL;
    qs->offset = pb_calloc_array(plan->var_count * (maxk + 1), sizeof(size_t));
    if (!qs->offset)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    size_t total = 0;
    for (size_t v = 0; v < plan->var_count; v++)
        for (uint32_t j = 0; j <= maxk; j++) {
            size_t bsz = pb_bake_block_size(j, plan->o.sample);
            qs->offset[v * (maxk + 1) + j] = total;
            total += bsz * bsz * (plan->scene->variables[v].channels + 1);
        }
    qs->data = pb_calloc_array(total ? total : 1, sizeof(float));
    pb_result r = qs->data ? pb_dice_workspace_create(&qs->dice, err)
                           : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0,
                                          "bake: out of memory (quad scratch)");
    if (r != PB_OK)
        pb_bake_scratch_free(qs);
    return r;
}

void pb_bake_scratch_free(quad_scratch *qs)
{
    free(qs->data);
    free(qs->offset);
    pb_dice_workspace_destroy(qs->dice);
    qs->data = NULL;
    qs->offset = NULL;
    qs->dice = NULL;
}

/* ---- the store ------------------------------------------------------------ */

pb_result pb_bake_store_init(bake_store *st, const bake_plan *plan, const char *tmp_dir,
                             pb_error *err)
{
    memset(st, 0, sizeof *st);
    st->plan = plan;
    st->tmp_dir = tmp_dir;
    atomic_init(&st->files_claimed, 0);
    atomic_init(&st->files_written, 0);
    st->groups = pb_calloc_array(plan->sub_count ? plan->sub_count : 1, sizeof *st->groups);
    st->file_claimed = pb_calloc_array(plan->file_count + 1, sizeof(atomic_int));
    if (!st->groups || !st->file_claimed)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    for (size_t i = 0; i <= plan->file_count; i++)
        atomic_init(&st->file_claimed[i], 0);
    for (size_t s = 0; s < plan->sub_count; s++) {
        const bake_subdiv *bs = &plan->subs[s];
        for (size_t g = 0; g < bs->group_count; g++) {
            const bake_group *gr = &bs->groups[g];
            bake_atlas_group *ag = &st->groups[s][g];
            atomic_init(&ag->remaining, gr->count);
            atomic_init(&ag->complete, 0);
            if (plan->o.layout != PB_BAKE_LAYOUT_ATLAS)
                continue;
            pb_result r = pb_bake_bands_create(plan, s, g, &ag->bands, err);
            if (r != PB_OK)
                return r;
        }
    }
    return PB_OK;
}

void pb_bake_store_free(bake_store *st)
{
    const bake_plan *plan = st->plan;
    for (size_t s = 0; st->groups && s < plan->sub_count; s++)
        for (size_t g = 0; g < plan->subs[s].group_count; g++)
            pb_bake_bands_destroy(st->groups[s][g].bands);
    pb_bake_copies_destroy(st->copies);
    st->copies = NULL;
    free(st->groups);
    free(st->file_claimed);
    st->groups = NULL;
    st->file_claimed = NULL;
}

pb_result pb_bake_write_ready_files(bake_store *st, size_t max, double *write_seconds,
                                    size_t *wrote, pb_error *err)
{
    const bake_plan *plan = st->plan;
    *wrote = 0;
    if (plan->o.layout != PB_BAKE_LAYOUT_ATLAS)
        return PB_OK;
    for (size_t i = 0; i < plan->file_count && *wrote < max; i++) {
        const pb_bake_file *f = &plan->files[i];
        bake_atlas_group *ag = &st->groups[f->subdiv][f->group];
        if (!atomic_load(&ag->complete) || atomic_load(&st->file_claimed[i]) ||
            atomic_exchange(&st->file_claimed[i], 1))
            continue;
        atomic_fetch_add(&st->files_claimed, 1);
        const double t0 = pb_bake_now();
        pb_result r = pb_bake_bands_write_file(ag->bands, st->tmp_dir, f, err);
        pb_bake_copy_cancel(st->copies, i); /* the old file is closed */
        *write_seconds += pb_bake_now() - t0;
        if (r != PB_OK)
            return r;
        atomic_fetch_add(&st->files_written, 1);
        (*wrote)++;
    }
    return PB_OK;
}

pb_result pb_bake_atlas_partial(bake_store *st, size_t s, size_t q, const quad_scratch *qs,
                                const bake_partial *pt, uint64_t vars, int to_atlas, pb_error *err)
{
    const bake_subdiv *bs = &st->plan->subs[s];
    bake_bands *bands = st->groups[s][bs->group_of_k[bs->quads[q].k]].bands;
    vars &= pt->reused;
    pb_result r = PB_OK;
    for (size_t v = 0; v < st->plan->var_count && v < 64 && r == PB_OK; v++)
        if (vars >> v & 1u)
            r = pb_bake_bands_blocks(bands, q, qs, v, pb_bake_partial_from(pt, v), pt->old_levels,
                                     to_atlas, err);
    return r;
}

pb_result pb_bake_store_quad(bake_store *st, size_t s, size_t q, const quad_scratch *qs,
                             double *write_seconds, pb_error *err)
{
    const bake_plan *plan = st->plan;
    const bake_subdiv *bs = &plan->subs[s];
    const bake_quad *bq = &bs->quads[q];
    const uint32_t k = (uint32_t)bq->k;
    if (st->coverage) {
        pb_result r = pb_bake_cover_quad(st->coverage, plan, s, (uint32_t)q, qs, err);
        if (r != PB_OK)
            return r;
    }
    if (plan->o.layout == PB_BAKE_LAYOUT_ATLAS) {
        bake_atlas_group *ag = &st->groups[s][bs->group_of_k[k]];
        /* its bands are encoded before the group can complete */
        const double t0 = pb_bake_now();
        pb_result r = pb_bake_bands_store(ag->bands, st->tmp_dir, q, qs, err);
        *write_seconds += pb_bake_now() - t0;
        if (r != PB_OK)
            return r;
        if (atomic_fetch_sub(&ag->remaining, 1) == 1)
            atomic_store(&ag->complete, 1);
        return PB_OK;
    }
    const double t0 = pb_bake_now();
    pb_result r = PB_OK;
    for (size_t v = 0; v < plan->var_count && r == PB_OK; v++) {
        const float *levels[PB_MAX_K + 1];
        for (uint32_t l = 0; l <= k; l++)
            levels[l] = pb_bake_scratch_block(qs, v, k - l);
        r = pb_bake_write_texture(
            plan, st->tmp_dir, &plan->files[bs->quad_files[q * plan->var_count + v]], levels, err);
    }
    *write_seconds += pb_bake_now() - t0;
    return r;
}

/* ---- shading -------------------------------------------------------------- */

typedef struct shade_worker {
    pb_shader_workspace *ws;
    quad_scratch qs;
    bake_old_cache *old_cache; /* per-quad layout: the old files it reads */
    bake_shade_times times;
} shade_worker;

typedef struct shade_job {
    bake_store *st;
    const pb_shader *shader;
    const bake_work *work;
    const bake_partial *partial; /* per quad, or NULL */
    const bake_old *old;
    size_t count; /* quads; the jobs after them write atlas files */
    bake_progress *progress;
    shade_worker *workers;
    atomic_int failed; /* a job failed or the bake was cancelled: file jobs stop waiting */
} shade_job;

/* The levels of each variable that the old bake gives quad i (in the
 * scratch once this returns): *taken says which (pb_bake_partial_takes),
 * its `reused` narrowed to the variables read. */
static pb_result take_old_levels(shade_job *job, shade_worker *t, size_t i, bake_partial *taken,
                                 pb_error *err)
{
    const bake_plan *plan = job->st->plan;
    memset(taken, 0, sizeof *taken);
    if (!job->partial || !job->partial[i].reused)
        return PB_OK;
    *taken = job->partial[i];
    if (plan->o.layout == PB_BAKE_LAYOUT_ATLAS) /* put there by the reuse stage */
        return pb_bake_atlas_partial(job->st, job->work[i].subdiv, job->work[i].ptex, &t->qs, taken,
                                     taken->reused, 0, err);
    taken->reused = pb_bake_read_old_parts(plan, job->old, t->old_cache, taken, &t->qs);
    return PB_OK;
}

static pb_result shade_quad(shade_job *job, shade_worker *t, size_t i, pb_error *err)
{
    const bake_plan *plan = job->st->plan;
    const bake_work w = job->work[i];
    const bake_quad *bq = pb_bake_plan_quad(plan, w);
    const uint32_t k = (uint32_t)bq->k;
    bake_partial taken;
    pb_result r = take_old_levels(job, t, i, &taken, err);
    uint64_t points = 0, shaded_vars = 0;
    /* level by level, every variable: the workspace keeps a level's
     * geometry for the next variable.  Timed per quad, not per grid: the
     * thread's CPU clock is a system call, as costly as a coarse grid. */
    const double t0 = pb_bake_now(), c0 = pb_bake_cpu_seconds(CLOCK_THREAD_CPUTIME_ID);
    for (uint32_t j = 0; j <= k && r == PB_OK; j++) {
        for (size_t v = 0; v < plan->var_count; v++) {
            if (pb_bake_partial_takes(&taken, v, j))
                continue;
            shaded_vars |= v < 64 ? 1ull << v : 0;
            r = pb_shader_shade_grid(job->shader, w.subdiv, w.ptex, 1u << j, plan->o.sample, v,
                                     t->ws, pb_bake_scratch_block(&t->qs, v, j), err);
            if (r != PB_OK)
                break;
            points += pb_grid_point_count(1u << j, plan->o.sample);
        }
    }
    t->times.grid_seconds += pb_bake_now() - t0;
    t->times.grid_cpu_seconds += pb_bake_cpu_seconds(CLOCK_THREAD_CPUTIME_ID) - c0;
    if (r == PB_OK)
        r = pb_bake_store_quad(job->st, w.subdiv, w.ptex, &t->qs, &t->times.write_seconds, err);
    if (r != PB_OK) {
        pb_error_set_where(err, "subdiv '%s', ptex face %u", plan->subs[w.subdiv].sd->name,
                           (unsigned)w.ptex);
        return r;
    }
    size_t shaded = 0;
    for (; shaded_vars; shaded_vars &= shaded_vars - 1)
        shaded++;
    atomic_fetch_add(&job->progress->variables_shaded, shaded);
    atomic_fetch_add(&job->progress->micropolygons, points);
    atomic_fetch_add(&job->progress->quads_done, 1);
    size_t wrote = 0;
    return pb_bake_write_ready_files(job->st, 1, &t->times.write_seconds, &wrote, err);
}

/* A file job: writes one atlas file still unclaimed, waiting for its group
 * when a group's last quad is still being shaded elsewhere. */
static pb_result write_one_file(shade_job *job, shade_worker *t, pb_error *err)
{
    bake_store *st = job->st;
    while (!atomic_load(&job->failed) && atomic_load(&st->files_claimed) < st->plan->file_count) {
        size_t wrote = 0;
        pb_result r = pb_bake_write_ready_files(st, 1, &t->times.write_seconds, &wrote, err);
        if (r != PB_OK || wrote)
            return r;
        struct timespec ts_sleep = {0, 1000 * 1000};
        nanosleep(&ts_sleep, NULL);
    }
    return PB_OK;
}

static pb_result shade_job_run(void *ctx, unsigned worker, size_t i, pb_error *err)
{
    shade_job *job = ctx;
    shade_worker *t = &job->workers[worker];
    pb_result r = i < job->count ? shade_quad(job, t, i, err) : write_one_file(job, t, err);
    if (r != PB_OK)
        atomic_store(&job->failed, 1);
    return r;
}

/* The bake's monitor; a cancel also stops the file jobs' waiting. */
static pb_result shade_monitor(void *ctx, pb_error *err)
{
    shade_job *job = ctx;
    pb_result r = pb_bake_monitor(job->progress, err);
    if (r != PB_OK)
        atomic_store(&job->failed, 1);
    return r;
}

pb_result pb_bake_shade(bake_store *st, const pb_shader *shader, const bake_work *work,
                        const bake_partial *partial, const bake_old *old, size_t count,
                        bake_progress *progress, bake_shade_times *times, pb_error *err)
{
    const bake_plan *plan = st->plan;
    const size_t file_jobs = plan->o.layout == PB_BAKE_LAYOUT_ATLAS ? plan->file_count : 0;
    const int read_old = partial && old && plan->o.layout != PB_BAKE_LAYOUT_ATLAS;
    shade_job job = {st, shader, work, partial, old, count, progress, NULL, 0};
    atomic_init(&job.failed, 0);
    const unsigned n = pb_parallel_worker_count(count + file_jobs, plan->o.thread_count);
    job.workers = pb_calloc_array(n, sizeof *job.workers);
    if (!job.workers)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory (threads)");
    pb_result r = PB_OK;
    for (unsigned i = 0; i < n && r == PB_OK; i++) {
        if (shader) /* NULL: only files to write (every quad was reused) */
            r = pb_shader_workspace_create(shader, &job.workers[i].ws, err);
        if (r == PB_OK)
            r = pb_bake_scratch_init(plan, &job.workers[i].qs, err);
        if (r == PB_OK && read_old &&
            !(job.workers[i].old_cache = pb_bake_old_cache_create(plan->var_count)))
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    if (r == PB_OK) {
        pb_bake_phase_begin(progress, PB_BAKE_STAGE_SHADE);
        pb_parallel pool = {0};
        pool.count = count + file_jobs;
        pool.thread_count = n;
        pool.job = shade_job_run;
        pool.ctx = &job;
        pool.monitor = shade_monitor;
        pool.monitor_ctx = &job;
        pool.period = pb_bake_monitor_period(progress);
        pool.name = "bake";
        r = pb_parallel_run(&pool, NULL, err);
    }
    for (unsigned i = 0; i < n; i++) {
        times->grid_seconds += job.workers[i].times.grid_seconds;
        times->grid_cpu_seconds += job.workers[i].times.grid_cpu_seconds;
        times->write_seconds += job.workers[i].times.write_seconds;
        pb_bake_scratch_free(&job.workers[i].qs);
        pb_bake_old_cache_destroy(job.workers[i].old_cache, plan->var_count);
        pb_shader_workspace_destroy(job.workers[i].ws);
    }
    free(job.workers);
    return r;
}
