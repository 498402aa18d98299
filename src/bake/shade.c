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
 * encoded as they complete, or in an incremental bake of the preallocated
 * whole levels its reuse stage fills; or written straight to its own files
 * in the per-quad layout.  Every value is a function of its quad
 * only, so the output is bit-identical for any thread count.
 *
 * Atlas files are jobs too: once a K group has all its quads stored, each
 * of its files (one per variable) can be written (from its encoded bands,
 * or its whole levels) by any thread, which then frees what it held.  A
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
    if (!qs->data) {
        free(qs->offset);
        qs->offset = NULL;
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory (quad scratch)");
    }
    return PB_OK;
}

void pb_bake_scratch_free(quad_scratch *qs)
{
    free(qs->data);
    free(qs->offset);
    qs->data = NULL;
    qs->offset = NULL;
}

/* ---- the store ------------------------------------------------------------ */

/* One atlas level of variable `var`, the empty slots (past the group's
 * quads) filled with the default and coverage 0; every quad slot is
 * overwritten when its quad is stored. */
static pb_result alloc_level(const bake_plan *plan, const bake_subdiv *bs, const bake_group *gr,
                             const pb_scene_variable *var, uint32_t j, float **out, pb_error *err)
{
    const uint32_t stride = var->channels + 1;
    size_t bsz = pb_bake_block_size(j, plan->o.sample), texels, values;
    if (!pb_mul_size((size_t)gr->cols * bsz, (size_t)gr->rows * bsz, &texels) ||
        !pb_mul_size(texels, stride, &values))
        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0, "bake: atlas level too large");
    float *L = pb_realloc_array(NULL, values, sizeof(float));
    if (!L)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0,
                            "bake: out of memory (atlas of subdiv '%s', K=%u, %zu values)",
                            bs->sd->name, (unsigned)gr->k, values);
    const size_t width = (size_t)gr->cols * bsz;
    for (uint32_t slot = gr->count; slot < gr->cols * gr->rows; slot++) {
        size_t x0 = (slot % gr->cols) * bsz, y0 = (slot / gr->cols) * bsz;
        for (size_t y = y0; y < y0 + bsz; y++)
            for (size_t x = x0; x < x0 + bsz; x++) {
                float *t = L + (y * width + x) * stride;
                for (uint32_t c = 0; c < var->channels; c++)
                    t[c] = (float)var->default_value[c];
                t[var->channels] = 0.0f;
            }
    }
    *out = L;
    return PB_OK;
}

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
            /* an incremental bake's reuse stage fills and reads whole levels */
            if (!(plan->o.flags & PB_BAKE_INCREMENTAL)) {
                pb_result r = pb_bake_bands_create(plan, s, g, &ag->bands, err);
                if (r != PB_OK)
                    return r;
                continue;
            }
            ag->levels = pb_calloc_array(plan->var_count * (gr->k + 1), sizeof(float *));
            if (!ag->levels)
                return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
            for (size_t v = 0; v < plan->var_count; v++)
                for (uint32_t j = 0; j <= gr->k; j++) {
                    pb_result r = alloc_level(plan, bs, gr, &plan->scene->variables[v], j,
                                              &ag->levels[v * (gr->k + 1) + j], err);
                    if (r != PB_OK)
                        return r;
                }
        }
    }
    return PB_OK;
}

void pb_bake_store_free(bake_store *st)
{
    const bake_plan *plan = st->plan;
    for (size_t s = 0; st->groups && s < plan->sub_count; s++)
        for (size_t g = 0; g < plan->subs[s].group_count; g++) {
            bake_atlas_group *ag = &st->groups[s][g];
            pb_bake_bands_destroy(ag->bands);
            if (ag->levels)
                for (size_t i = 0; i < plan->var_count * (plan->subs[s].groups[g].k + 1); i++)
                    free(ag->levels[i]);
            free(ag->levels);
        }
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
        if (ag->bands) {
            pb_result r = pb_bake_bands_write_file(ag->bands, st->tmp_dir, f, err);
            *write_seconds += pb_bake_now() - t0;
            if (r != PB_OK)
                return r;
            atomic_fetch_add(&st->files_written, 1);
            (*wrote)++;
            continue;
        }
        const float *levels[PB_MAX_K + 1];
        float **own = ag->levels + f->variable * (f->k + 1);
        for (uint32_t l = 0; l <= f->k; l++)
            levels[l] = own[f->k - l];
        pb_result r = pb_bake_write_texture(plan, st->tmp_dir, f, levels,
                                            st->copies ? &st->copies->files[i] : NULL, err);
        pb_bake_copy_cancel(st->copies, i); /* the old file is closed */
        for (uint32_t j = 0; j <= f->k; j++) {
            free(own[j]);
            own[j] = NULL;
        }
        *write_seconds += pb_bake_now() - t0;
        if (r != PB_OK)
            return r;
        atomic_fetch_add(&st->files_written, 1);
        (*wrote)++;
    }
    return PB_OK;
}

void pb_bake_atlas_blocks(bake_store *st, size_t s, size_t q, const quad_scratch *qs, uint64_t vars,
                          uint32_t from, uint32_t levels, int to_atlas)
{
    const bake_plan *plan = st->plan;
    const bake_subdiv *bs = &plan->subs[s];
    const bake_quad *bq = &bs->quads[q];
    const uint32_t k = (uint32_t)bq->k;
    const bake_group *g = pb_bake_quad_group(bs, bq);
    bake_atlas_group *ag = &st->groups[s][bs->group_of_k[k]];
    const uint32_t col = bq->slot % g->cols, row = bq->slot / g->cols;
    for (size_t v = 0; v < plan->var_count; v++) {
        if (!(vars >> v & 1u))
            continue;
        const size_t stride = plan->scene->variables[v].channels + 1;
        for (uint32_t j = from; j < levels && j <= k; j++) {
            const size_t bsz = pb_bake_block_size(j, plan->o.sample), width = g->cols * bsz;
            const size_t row_bytes = bsz * stride * sizeof(float);
            float *L = ag->levels[v * (k + 1) + j], *block = pb_bake_scratch_block(qs, v, j);
            for (size_t y = 0; y < bsz; y++) {
                float *slot = L + ((row * bsz + y) * width + col * bsz) * stride;
                if (to_atlas)
                    memcpy(slot, block + y * bsz * stride, row_bytes);
                else
                    memcpy(block + y * bsz * stride, slot, row_bytes);
            }
        }
    }
}

void pb_bake_atlas_partial(bake_store *st, size_t s, size_t q, const quad_scratch *qs,
                           const bake_partial *pt, uint64_t vars, int to_atlas)
{
    vars &= pt->reused;
    for (size_t v = 0; v < st->plan->var_count && v < 64; v++)
        if (vars >> v & 1u)
            pb_bake_atlas_blocks(st, s, q, qs, 1ull << v, pb_bake_partial_from(pt, v),
                                 pt->old_levels, to_atlas);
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
        if (ag->bands) { /* its bands are encoded before the group can complete */
            const double t0 = pb_bake_now();
            pb_result r = pb_bake_bands_store(ag->bands, st->tmp_dir, q, qs, err);
            *write_seconds += pb_bake_now() - t0;
            if (r != PB_OK)
                return r;
        } else {
            pb_bake_atlas_blocks(st, s, q, qs, pb_bake_all_variables(plan), 0, k + 1, 1);
        }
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
        r = pb_bake_write_texture(plan, st->tmp_dir,
                                  &plan->files[bs->quad_files[q * plan->var_count + v]], levels,
                                  NULL, err);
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
static void take_old_levels(shade_job *job, shade_worker *t, size_t i, bake_partial *taken)
{
    const bake_plan *plan = job->st->plan;
    memset(taken, 0, sizeof *taken);
    if (!job->partial || !job->partial[i].reused)
        return;
    *taken = job->partial[i];
    if (plan->o.layout == PB_BAKE_LAYOUT_ATLAS)
        pb_bake_atlas_partial(job->st, job->work[i].subdiv, job->work[i].ptex, &t->qs, taken,
                              taken->reused, 0); /* put there by the reuse stage */
    else
        taken->reused = pb_bake_read_old_parts(plan, job->old, t->old_cache, taken, &t->qs);
}

static pb_result shade_quad(shade_job *job, shade_worker *t, size_t i, pb_error *err)
{
    const bake_plan *plan = job->st->plan;
    const bake_work w = job->work[i];
    const bake_quad *bq = pb_bake_plan_quad(plan, w);
    const uint32_t k = (uint32_t)bq->k;
    bake_partial taken;
    take_old_levels(job, t, i, &taken);
    uint64_t points = 0, shaded_vars = 0;
    pb_result r = PB_OK;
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
