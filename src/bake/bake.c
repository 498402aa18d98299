/* pb_bake_run: the baker (docs/bake-format.md).
 *
 * Design.  A bake is a fixed sequence of stages, each in its own file:
 *   setup   the plan: options, channel names, input hashes (plan.c);
 *   rates   per quad, in parallel: the resolution probe gives K and the
 *           per-quad input hash; then quads are grouped by (subdiv, K),
 *           given slots in row-major order of ptex id, and named files
 *           (plan.c); from here on the plan is read-only;
 *   reuse   (--incremental) what the previous bake holds of each quad
 *           (per variable and level) is read back from the old files, on
 *           the calling thread (reuse.c);
 *           a merge takes every quad so from its shards (reuse_sources.c);
 *   shader  build the live shader (its depth maps), only if a quad is left;
 *   shade   in parallel: quads are shaded, largest K first, into disjoint
 *           slots of the atlas levels or their own per-quad files, and each
 *           atlas file is written once its K group is complete (shade.c,
 *           files.c);
 *   write   the manifest, last, with the coverage of every quad stored,
 *           measured as it was stored (coverage.c; files.c);
 *   swap    the temporary directory replaces the output directory
 *           (output_dir.c).
 * Every value is a function of its quad only and every quad lands in its own
 * slot, so the output is bit-identical for any thread count.  The calling
 * thread never shades: it polls the abort flag and calls the progress
 * callback (progress.c), so the callback never runs on a worker.  This file
 * only sequences the stages, times them and owns the per-run state. */
#define _GNU_SOURCE
#include "bake/coverage.h"
#include "bake/depth_cache.h"
#include "bake/output_dir.h"
#include "bake/run.h"
#include "bake/shard.h"
#include "manifest/manifest.h"
#include "core/struct_size.h"
#include "core/checked.h"
#include "core/names.h"

#include <stdlib.h>
#include <string.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

typedef struct bake_run {
    bake_progress progress;
    bake_output out;
    bake_plan *plan;
    bake_store store;
    bake_coverage coverage; /* of every quad stored, shaded or reused */
    bake_work *todo;        /* the plan's work list less the reused quads */
    bake_partial *partial;  /* per todo entry: what the previous bake gives of it */
    size_t todo_count;
    pb_manifest *old_manifest; /* the previous bake, while the shader reads from it */
    bake_old old;
    pb_shader *shader;
    double file_write_seconds; /* writes on the calling thread and the workers' */
} bake_run;

/* Gives the pages of the memory freed so far back to the system (glibc's
 * malloc_trim, which walks every arena; elsewhere nothing).  A stage ends by
 * freeing many blocks, or large ones, among blocks that live on: the old
 * manifest's parse (millions of small trees) and the rates' workspaces and
 * landings.  The allocator keeps those pages, resident, for reuse, and the
 * next stage's blocks, of other sizes or made on other threads' arenas, do
 * not reuse most of them: a touch-up's peak RSS held ~80 MiB more than its
 * heap at 102,144 quads.  Nothing is changed in how the allocator works
 * afterwards (no mallopt: that would be the whole process's setting). */
static void release_freed(void)
{
#if defined(__GLIBC__)
    malloc_trim(0);
#endif
}

/* setup and rates: the plan, complete and read-only from here on; then the
 * store that will hold the quads' levels and the files' directories. */
static pb_result plan_stages(bake_run *run, const pb_scene *scene, const pb_bake_options *o,
                             pb_error *err)
{
    bake_progress *p = &run->progress;
    const double t_setup = pb_bake_now();
    pb_bake_report(p, PB_BAKE_STAGE_SETUP);
    /* The old manifest is read first: its JSON tree (~1 KB a quad) is the
     * peak of a touch-up, and here it does not meet the plan's per-quad
     * footprints (16 bytes per quad and pair). */
    char *path = (o->flags & PB_BAKE_INCREMENTAL) && run->out.exists
                     ? pb_bake_format("%s/manifest.json", run->out.out_dir)
                     : NULL;
    if (path && pb_manifest_read(path, PB_MANIFEST_LENIENT, &run->old_manifest, NULL) != PB_OK)
        run->old_manifest = NULL; /* none, or not readable: everything is shaded */
    if (path)
        release_freed(); /* the parse's trees, freed */
    free(path);
    pb_result r = pb_bake_plan_create(scene, o, &run->plan, err);
    if (run->plan) {
        p->stats.quad_count = run->plan->quad_count;
        p->stats.hole_count = run->plan->hole_count;
        /* only the reuse stages read them */
        run->plan->footprints_unread = !run->old_manifest && !o->source_count;
    }
    if (r != PB_OK)
        return r;
    p->stats.setup_seconds = pb_bake_now() - t_setup;

    const double t_rates = pb_bake_now();
    pb_bake_report(p, PB_BAKE_STAGE_RATES);
    pb_bake_phase_begin(p, PB_BAKE_STAGE_RATES);
    r = pb_bake_plan_rates(run->plan, pb_bake_monitor, p, pb_bake_monitor_period(p), err);
    p->stats.rate_seconds = pb_bake_now() - t_rates;
    if (r == PB_OK)
        r = pb_bake_check_abort(p, err);
    const double t_plan = pb_bake_now();
    if (r == PB_OK)
        r = pb_bake_plan_layout(run->plan, err);
    p->stats.quads_other_shards = run->plan->other_shard_count;
    if (r == PB_OK)
        r = pb_bake_store_init(&run->store, run->plan, run->out.tmp_dir, err);
    if (r == PB_OK)
        r = pb_bake_cover_init(&run->coverage, run->plan, err);
    if (r == PB_OK)
        run->store.coverage = &run->coverage;
    if (r == PB_OK)
        r = pb_bake_output_make_dirs(&run->out, run->plan->files, run->plan->file_count, err);
    if (r == PB_OK) {
        run->todo_count = run->plan->work_count;
        run->todo = pb_calloc_array(run->todo_count ? run->todo_count : 1, sizeof *run->todo);
        /* Only the old bake's reuse stage fills it (64 bytes a quad); with
         * none, everything is shaded and the shade stage reads NULL so. */
        if (run->old_manifest)
            run->partial =
                pb_calloc_array(run->todo_count ? run->todo_count : 1, sizeof *run->partial);
        if (!run->todo || (run->old_manifest && !run->partial))
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        else
            memcpy(run->todo, run->plan->work, run->todo_count * sizeof *run->todo);
    }
    if (r == PB_OK)
        p->stats.plan_seconds = pb_bake_now() - t_plan;
    return r;
}

/* The work list, and what the old bake gives of it, cut to the quads the
 * reuse stages left to shade (a touch-up's few); the record of what the old
 * bake gives is dropped when it gives nothing of any of them. */
static void shrink_todo(bake_run *run)
{
    const size_t n = run->todo_count ? run->todo_count : 1;
    bake_work *todo = realloc(run->todo, n * sizeof *run->todo);
    if (todo) /* else the longer list serves */
        run->todo = todo;
    if (!run->partial)
        return;
    size_t i = 0;
    while (i < run->todo_count && !run->partial[i].reused)
        i++;
    if (i == run->todo_count) {
        free(run->partial);
        run->partial = NULL;
        return;
    }
    bake_partial *partial = realloc(run->partial, n * sizeof *run->partial);
    if (partial)
        run->partial = partial;
}

/* reuse (with PB_BAKE_INCREMENTAL), then the live shader if a quad is left. */
static pb_result reuse_stage(bake_run *run, pb_error *err)
{
    bake_progress *p = &run->progress;
    const bake_plan *plan = run->plan;
    pb_result r = PB_OK;
    if (plan->o.flags & PB_BAKE_INCREMENTAL) {
        const double t_reuse = pb_bake_now();
        pb_bake_report(p, PB_BAKE_STAGE_REUSE);
        if (run->old_manifest) {
            r = pb_bake_old_init(&run->old, plan, run->out.out_dir, run->old_manifest, err);
            if (r == PB_OK)
                r = pb_bake_reuse(&run->store, &run->old, run->todo, run->partial, &run->todo_count,
                                  p, &run->file_write_seconds, err);
        }
        if (plan->o.layout == PB_BAKE_LAYOUT_ATLAS) { /* what it gives is in the store */
            pb_bake_old_free(&run->old);
            pb_manifest_destroy(run->old_manifest);
            run->old_manifest = NULL;
        }
        if (r != PB_OK)
            return r;
        p->stats.reuse_seconds = pb_bake_now() - t_reuse;
    }
    if (plan->o.source_count) { /* a merge of shards, or other earlier bakes */
        const double t_reuse = pb_bake_now();
        pb_bake_report(p, PB_BAKE_STAGE_REUSE);
        r = pb_bake_reuse_sources(&run->store, run->todo, run->partial, &run->todo_count, p,
                                  &run->file_write_seconds, err);
        p->stats.reuse_seconds += pb_bake_now() - t_reuse;
        if (r != PB_OK)
            return r;
    }
    pb_bake_plan_drop_reads(run->plan);
    shrink_todo(run);
    r = pb_bake_check_abort(p, err);
    bake_depth_cache *depth_cache = NULL; /* an incremental bake keeps its depth maps */
    if (r == PB_OK && (plan->o.flags & PB_BAKE_INCREMENTAL))
        r = pb_bake_depth_cache_open(plan->scene, run->out.exists ? run->out.out_dir : NULL,
                                     run->out.tmp_dir, &depth_cache, err);
    if (r != PB_OK || run->todo_count == 0) {
        pb_bake_depth_cache_close(depth_cache, 0, &p->stats, &plan->o.diagnostics);
        return r;
    }
    const double t_shader = pb_bake_now();
    const double c_shader = pb_bake_cpu_seconds(CLOCK_PROCESS_CPUTIME_ID);
    pb_bake_report(p, PB_BAKE_STAGE_SHADER);
    pb_live_options lo;
    memset(&lo, 0, sizeof lo);
    lo.thread_count = plan->o.thread_count;
    lo.progress = pb_bake_depth_progress;
    lo.progress_user = p;
    lo.progress_period = pb_bake_monitor_period(p);
    pb_bake_phase_begin(p, PB_BAKE_STAGE_SHADER);
    lo.depth_supersample = PB_BAKE_DEPTH_SUPERSAMPLE;
    lo.depth_store = pb_bake_depth_cache_store(depth_cache);
    r = pb_shader_create_live(plan->scene, &lo, &run->shader, err);
    pb_bake_depth_cache_close(depth_cache, 1, &p->stats, &plan->o.diagnostics);
    if (r != PB_OK)
        return r;
    p->stats.setup_seconds += pb_bake_now() - t_shader;
    p->stats.setup_cpu_seconds = pb_bake_cpu_seconds(CLOCK_PROCESS_CPUTIME_ID) - c_shader;
    return PB_OK;
}

/* shade: every quad left, and every atlas file. */
static pb_result shade_stage(bake_run *run, pb_error *err)
{
    bake_progress *p = &run->progress;
    const bake_plan *plan = run->plan;
    uint64_t total = 0;
    for (size_t i = 0; i < run->todo_count; i++) {
        const bake_quad *bq = pb_bake_plan_quad(plan, run->todo[i]);
        const bake_partial *pt = run->partial ? &run->partial[i] : NULL;
        for (size_t v = 0; v < plan->var_count; v++)
            for (uint32_t j = 0; j <= (uint32_t)bq->k; j++)
                total += pt && pb_bake_partial_takes(pt, v, j)
                             ? 0
                             : pb_grid_point_count(1u << j, plan->o.sample);
    }
    p->stats.micropolygons_total = total;
    pb_result r = pb_bake_check_abort(p, err);
    if (r != PB_OK)
        return r;
    const double t_shade = pb_bake_now();
    pb_bake_report(p, PB_BAKE_STAGE_SHADE);
    bake_shade_times times = {0.0, 0.0, 0.0};
    /* with nothing to shade (a merge), still the workers compress the atlas files */
    if (run->todo_count > 0 || plan->o.layout == PB_BAKE_LAYOUT_ATLAS) {
        r = pb_bake_shade(&run->store, run->shader, run->todo, run->partial,
                          run->old_manifest ? &run->old : NULL, run->todo_count, p, &times, err);
        run->file_write_seconds += times.write_seconds;
        if (r != PB_OK)
            return r;
    }
    for (;;) { /* files of groups completed by reuse alone, when nothing was shaded */
        size_t wrote = 0;
        r = pb_bake_write_ready_files(&run->store, SIZE_MAX, &run->file_write_seconds, &wrote, err);
        if (r != PB_OK)
            return r;
        if (!wrote)
            break;
    }
    const size_t written = atomic_load(&run->store.files_written);
    if (plan->o.layout == PB_BAKE_LAYOUT_ATLAS && written != plan->file_count)
        return pb_error_set(err, PB_ERR_INTERNAL, NULL, 0, "bake: %zu of %zu %s unwritten",
                            plan->file_count - written, plan->file_count,
                            pb_plural(plan->file_count, "file", "files"));
    p->stats.quads_shaded = run->todo_count;
    p->stats.quad_variables_shaded = atomic_load(&p->variables_shaded);
    p->stats.shade_seconds = pb_bake_now() - t_shade;
    p->stats.shade_grid_seconds = times.grid_seconds;
    p->stats.shade_grid_cpu_seconds = times.grid_cpu_seconds;
    return PB_OK;
}

/* write and swap: the manifest, the sync, the commit. */
static pb_result write_stage(bake_run *run, pb_error *err)
{
    bake_progress *p = &run->progress;
    const double t_write = pb_bake_now();
    pb_bake_report(p, PB_BAKE_STAGE_WRITE);
    p->stats.file_write_seconds = run->file_write_seconds;
    pb_result r = run->plan->o.shard_count
                      ? pb_bake_write_shard_file(run->plan, run->out.tmp_dir, err)
                      : PB_OK;
    if (r == PB_OK)
        r = pb_bake_write_manifest(run->plan, &run->coverage, run->out.tmp_dir, &p->stats, err);
    if (r == PB_OK)
        r = pb_bake_check_abort(p, err);
    if (r == PB_OK)
        r = pb_bake_output_seal(&run->out, err);
    if (r != PB_OK)
        return r;
    p->stats.write_seconds = pb_bake_now() - t_write;
    return pb_bake_output_swap(&run->out, err);
}

pb_result pb_bake_run(const pb_scene *scene, const pb_bake_options *options, const char *out_dir,
                      pb_bake_progress_fn progress, void *user, pb_bake_stats *stats, pb_error *err)
{
    pb_error_clear(err);
    if (!scene || !out_dir || !out_dir[0])
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_bake_run: NULL scene or empty output directory");
    if (PB_CHECK_OPTIONS(options, pb_bake_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    if (scene->variable_count > 64)
        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0, "bake: more than 64 variables");
    bake_run *run = calloc(1, sizeof *run);
    if (!run)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    pb_bake_output_init(&run->out); /* closed below even when the options fail */
    bake_progress *p = &run->progress;
    pb_bake_progress_init(p, progress, user);
    atomic_init(&p->variables_shaded, 0);
    const double cpu_start = pb_bake_cpu_seconds(CLOCK_PROCESS_CPUTIME_ID);
    pb_bake_options o;
    pb_result r = pb_bake_resolve_options(scene, options, &o, err);
    p->stats.thread_count = o.thread_count;
    p->interval = o.progress_interval;
    p->abort_flag = o.abort_flag;
    if (r == PB_OK)
        r = pb_bake_output_open(&run->out, out_dir, o.flags, err);
    p->out_dir = run->out.shown;
    if (r == PB_OK)
        r = plan_stages(run, scene, &o, err);
    release_freed(); /* the rates' workspaces and the landings */
    if (r == PB_OK)
        r = reuse_stage(run, err);
    release_freed(); /* the footprints, the old files' tables */
    if (r == PB_OK)
        r = shade_stage(run, err);
    if (r == PB_OK)
        r = write_stage(run, err);
    if (r != PB_OK)
        pb_bake_output_show_error(&run->out, err);
    pb_bake_output_close(&run->out, r == PB_OK);
    if (r == PB_OK) {
        p->stats.seconds = pb_bake_now() - p->start;
        p->stats.cpu_seconds = pb_bake_cpu_seconds(CLOCK_PROCESS_CPUTIME_ID) - cpu_start;
        p->stats.quads_done = atomic_load(&p->quads_done);
        p->stats.micropolygons = (uint64_t)atomic_load(&p->micropolygons);
        p->stats.stage = PB_BAKE_STAGE_DONE;
        if (progress)
            progress(user, &p->stats);
    }
    if (stats)
        *stats = p->stats;
    if (run->plan)
        pb_bake_store_free(&run->store);
    pb_bake_cover_free(&run->coverage);
    pb_bake_plan_destroy(run->plan);
    pb_shader_destroy(run->shader);
    free(run->todo);
    free(run->partial);
    pb_bake_old_free(&run->old);
    pb_manifest_destroy(run->old_manifest);
    free(run);
    return r;
}
