/* `paintbake bench bake`: a bake's time against its floor.
 *
 * The floor is the one piece of work no bake of this scene can skip: one
 * filtered paint lookup for every texel and every pose-view pair that
 * actually paints it (geometric weight above 0), through the very lookup
 * the live shader makes (pb_mip_sample, with the footprint it computed),
 * and nothing else: no dicing, projection, visibility, compositing, mips
 * or files.  It is measured, not modelled:
 *   1. the bake runs on T threads (and on 1, for the CPU-time parallel
 *      efficiency, cpu(1) / cpu(T), as bench_dice reports it);
 *   2. a second live shader shades every level of every baked quad as the
 *      bake does (the quads' levels are read back from the bake's
 *      manifest), with a lookup hook (paint/live_hooks.h) that counts every
 *      lookup and keeps an evenly spaced sample of their arguments, in
 *      blocks of RECORD_BLOCK consecutive lookups (at most RECORD_CAP per
 *      thread: when full, every other block is dropped and the spacing
 *      doubles);
 *   3. the sample is replayed through pb_mip_sample on one thread, in the
 *      order it was shaded, and floor = (CPU seconds per replayed lookup) x
 *      (lookups counted).  Blocks, not single lookups: consecutive lookups
 *      are neighbours in a paint image, and a sample of lone lookups far
 *      apart would time cache misses the bake does not have (on 2048 x 2048
 *      paint, 800 ns a lookup instead of ~130).
 * The floor is thread CPU time; on T threads its wall time is floor / T.
 *
 * Memory: the peak RSS of the process after the bakes (getrusage), beside
 * the sizes of what the bake must hold: the paint images with their mip
 * pyramids, the depth maps, and the per-thread buffers (the bake's quad
 * scratch of every level and variable, the live workspace's per-point
 * arrays for its largest grid), computed from the scene and the layout the
 * library documents. */
#define _POSIX_C_SOURCE 200809L
#include "bake_args.h"
#include "cli_library.h"
#include "cli_util.h"
#include "commands.h"

#include "../../src/paint/live_hooks.h" /* private: the lookup hook */

#include <paintbake/bake.h>
#include <paintbake/paintbake.h>
#include <paintbake/sampler.h>
#include <paintbake/scene.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#define RECORD_CAP ((size_t)1 << 19) /* lookups kept per thread (28 MiB) */
#define RECORD_BLOCK ((size_t)4096)  /* consecutive lookups kept together */

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake bench bake SCENE.json [--threads N] [--no-serial]\n"
            "        [--keep DIR | --baked OUT]\n"
            "        " CLI_BAKE_ARGS_USAGE "\n"
            "\n"
            "Bakes the scene (into a temporary directory, or DIR with --keep) on N threads\n"
            "and on 1, then measures the bake's floor: one filtered paint lookup\n"
            "(pb_mip_sample, the same mip and footprint code) per texel and per pose-view\n"
            "pair that paints it, and nothing else.  Lines starting with '#' describe the\n"
            "run; the last line is\n"
            "  bake_s=W bake_cpu_s=C floor_cpu_s=F ratio=R wall_ratio=Q\n"
            "  parallel_efficiency=E depth_share=D peak_rss_mb=M\n"
            "(W, C: wall and CPU seconds of the N-thread bake; F: the floor's CPU seconds;\n"
            "R = C / F; Q = W / (F / N), which a loaded machine inflates; E = cpu(1 thread)\n"
            "/ cpu(N threads); D: the depth maps' share of the bake's CPU time).\n"
            "\n"
            "options:\n"
            "  --threads N     threads of the bake (default: all %u cores)\n"
            "  --no-serial     skip the 1-thread bake (no parallel efficiency)\n"
            "  --keep DIR      bake into DIR and keep it\n"
            "  --baked OUT     no bake: measure the floor of the bake in OUT (made from\n"
            "                  this scene with the same options); the last line is then\n"
            "                  floor_cpu_s=F lookups=L texels=T\n",
            cli_cpu_count());
    cli_bake_args_help(out);
    fprintf(out, "  -h, --help      print this help and exit\n"
                 "\n"
                 "Exit status: 0 on success, 1 when the scene cannot be read or the bake fails,\n"
                 "2 on a usage error.\n");
}

typedef struct bake_bench_options {
    const char *scene_path, *keep_dir, *baked_dir;
    pb_bake_options options;
    int serial;
} bake_bench_options;

static int parse_options(int argc, char **argv, bake_bench_options *o)
{
    memset(o, 0, sizeof *o);
    o->options.thread_count = cli_cpu_count();
    o->serial = 1;
    cli_bake_args bake;
    cli_bake_args_init(&bake, &o->options);
    cli_args args;
    cli_args_init(&args, "bench bake", argc, argv);
    while (cli_args_next(&args)) {
        const char *value = NULL;
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : -1;
        } else if (cli_bake_args_match(&args, &bake)) {
            /* set, or a usage error */
        } else if (cli_args_threads(&args, &o->options.thread_count)) {
            /* set, or a usage error */
        } else if (cli_args_flag(&args, "--no-serial")) {
            o->serial = 0;
        } else if (cli_args_value(&args, "--keep", &value)) {
            if (value && value[0] == '\0')
                cli_usage_error(&args, "--keep: empty directory name");
            o->keep_dir = value;
        } else if (cli_args_value(&args, "--baked", &value)) {
            if (value && value[0] == '\0')
                cli_usage_error(&args, "--baked: empty directory name");
            o->baked_dir = value;
        } else if (cli_args_positional(&args, "scene", &o->scene_path)) {
            /* taken, or a second one refused */
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }
    if (!o->scene_path)
        return cli_usage_error(&args, "no scene given (usage: paintbake bench bake SCENE.json)");
    if (o->baked_dir && o->keep_dir)
        return cli_usage_error(&args, "give --baked OUT or --keep DIR, not both");
    return cli_bake_args_finish(&args, &bake);
}

static double thread_cpu_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---- the floor's lookups ---------------------------------------------------- */

typedef struct lookup_record {
    const pb_mip_pyramid *mip;
    double x, y, au[2], av[2];
} lookup_record;

typedef struct floor_thread {
    pthread_t thread;
    struct floor_job *job;
    pb_shader_workspace *ws;
    float *out;
    lookup_record *records;
    size_t count;
    uint64_t stride;
    uint64_t lookups, texels;
    pb_result result;
    pb_error err;
} floor_thread;

typedef struct floor_quad {
    size_t subdiv;
    uint32_t ptex;
    int32_t k;
} floor_quad;

typedef struct floor_job {
    const pb_scene *scene;
    const pb_shader *live;
    pb_sample_mode mode;
    const floor_quad *quads;
    size_t quad_count;
    atomic_size_t next;
    atomic_int failed;
} floor_job;

/* The hook has no thread argument: each shading thread names its own. */
static _Thread_local floor_thread *current_thread;

static void on_lookup(void *user, const pb_mip_pyramid *mip, double x, double y,
                      const double axis_u[2], const double axis_v[2])
{
    (void)user;
    floor_thread *t = current_thread;
    /* lookup n is kept when its block n / RECORD_BLOCK is a multiple of
     * the spacing */
    const uint64_t block = t->lookups++ / RECORD_BLOCK;
    if (block % t->stride != 0)
        return;
    if (t->count == RECORD_CAP) { /* keep every other block, twice as far apart */
        size_t kept = 0;
        for (size_t b = 0; b < RECORD_CAP / RECORD_BLOCK; b += 2, kept += RECORD_BLOCK)
            memmove(&t->records[kept], &t->records[b * RECORD_BLOCK],
                    RECORD_BLOCK * sizeof *t->records);
        t->count = kept;
        t->stride *= 2;
        if (block % t->stride != 0)
            return;
    }
    lookup_record *r = &t->records[t->count++];
    r->mip = mip;
    r->x = x;
    r->y = y;
    r->au[0] = axis_u[0];
    r->au[1] = axis_u[1];
    r->av[0] = axis_v[0];
    r->av[1] = axis_v[1];
}

/* Shades every level of every quad it takes, every variable, as the bake. */
static void *floor_worker(void *arg)
{
    floor_thread *t = arg;
    floor_job *job = t->job;
    current_thread = t;
    for (;;) {
        size_t i = atomic_fetch_add(&job->next, 1);
        if (i >= job->quad_count || atomic_load(&job->failed))
            break;
        const floor_quad *q = &job->quads[i];
        for (uint32_t j = 0; j <= (uint32_t)q->k && t->result == PB_OK; j++)
            for (size_t v = 0; v < job->scene->variable_count && t->result == PB_OK; v++) {
                t->result = pb_shader_shade_grid(job->live, q->subdiv, q->ptex, 1u << j, job->mode,
                                                 v, t->ws, t->out, &t->err);
                t->texels += pb_grid_point_count(1u << j, job->mode);
            }
        if (t->result != PB_OK) {
            atomic_store(&job->failed, 1);
            break;
        }
    }
    current_thread = NULL;
    return NULL;
}

/* The baked quads (not holes) and their finest levels, from the manifest. */
static pb_result list_baked_quads(const pb_scene *scene, const char *dir, floor_quad **out,
                                  size_t *out_count, pb_sample_mode *out_mode, pb_error *err)
{
    pb_sampler *sampler = NULL;
    pb_result r = pb_sampler_open(dir, NULL, &sampler, err);
    if (r == PB_OK)
        *out_mode = pb_sampler_sample_mode(sampler);
    size_t total = 0, n = 0;
    for (size_t s = 0; r == PB_OK && s < scene->subdiv_count; s++)
        total += pb_subdiv_quad_count(scene->subdivs[s].subdiv);
    floor_quad *quads = r == PB_OK ? calloc(total ? total : 1, sizeof *quads) : NULL;
    if (r == PB_OK && !quads)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    for (size_t s = 0; r == PB_OK && s < scene->subdiv_count; s++) {
        size_t baked;
        r = pb_sampler_find_subdiv(sampler, scene->subdivs[s].name, &baked, err);
        size_t count = pb_subdiv_quad_count(scene->subdivs[s].subdiv);
        for (uint32_t p = 0; r == PB_OK && p < count; p++) {
            pb_sampler_quad rec;
            r = pb_sampler_get_quad(sampler, baked, p, &rec, err);
            if (r == PB_OK && rec.k >= 0)
                quads[n++] = (floor_quad){s, p, rec.k};
        }
    }
    pb_sampler_close(sampler);
    if (r != PB_OK) {
        free(quads);
        return r;
    }
    *out = quads;
    *out_count = n;
    return PB_OK;
}

typedef struct floor_result {
    uint64_t lookups, texels, replayed;
    double ns_per_lookup, cpu_seconds;
} floor_result;

/* Replays the kept lookups (each thread's in shading order) until at least
 * a fifth of a CPU second has passed; CPU ns per lookup. */
static double replay(const floor_thread *threads, unsigned count, uint64_t *out_replayed)
{
    float texel[PB_SCENE_MAX_CHANNELS + 1];
    double sink = 0.0, spent = 0.0;
    uint64_t done = 0;
    do {
        double c0 = thread_cpu_seconds();
        for (unsigned i = 0; i < count; i++)
            for (size_t k = 0; k < threads[i].count; k++) {
                const lookup_record *r = &threads[i].records[k];
                pb_mip_sample(r->mip, r->x, r->y, r->au, r->av, texel);
                sink += (double)texel[0];
                done++;
            }
        spent += thread_cpu_seconds() - c0;
    } while (spent < 0.2 && done > 0);
    *out_replayed = done;
    if (sink == -1.0) /* keeps the lookups from being optimised away */
        fprintf(stderr, "#\n");
    return done ? spent * 1e9 / (double)done : 0.0;
}

/* The bake's highest per-quad resolution, as its plan resolves it. */
static uint32_t max_resolution(const pb_scene *scene, const pb_bake_options *bo)
{
    if (bo->max_resolution)
        return bo->max_resolution;
    return scene->options.max_resolution ? scene->options.max_resolution : 256;
}

static pb_result measure_floor(const pb_scene *scene, const pb_bake_options *bo, const char *dir,
                               floor_result *fr, pb_error *err)
{
    floor_job job;
    memset(&job, 0, sizeof job);
    job.scene = scene;
    floor_quad *quads = NULL;
    pb_result r = list_baked_quads(scene, dir, &quads, &job.quad_count, &job.mode, err);
    if (r != PB_OK)
        return r;
    job.quads = quads;
    pb_shader *live = NULL;
    unsigned n = bo->thread_count ? bo->thread_count : 1;
    r = cli_create_live_shader(scene, n, &live, err);
    floor_thread *threads = r == PB_OK ? calloc(n, sizeof *threads) : NULL;
    if (r == PB_OK && !threads)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    uint32_t channels = 0;
    for (size_t v = 0; v < scene->variable_count; v++)
        channels =
            scene->variables[v].channels > channels ? scene->variables[v].channels : channels;
    const size_t points = pb_grid_point_count(max_resolution(scene, bo), PB_SAMPLE_VERTICES);
    for (unsigned i = 0; r == PB_OK && i < n; i++) {
        floor_thread *t = &threads[i];
        t->job = &job;
        t->stride = 1;
        t->out = malloc(points * (channels + 1) * sizeof(float));
        t->records = malloc(RECORD_CAP * sizeof *t->records);
        if (!t->out || !t->records)
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
        else
            r = pb_shader_workspace_create(live, &t->ws, err);
    }
    unsigned started = 0;
    if (r == PB_OK) {
        job.live = live;
        pb_shader_live_set_lookup_hook(live, on_lookup, NULL);
        for (; started < n; started++)
            if (pthread_create(&threads[started].thread, NULL, floor_worker, &threads[started]) !=
                0)
                break;
        if (started == 0)
            r = pb_error_set(err, PB_ERR_INTERNAL, NULL, 0, "cannot start a thread");
    }
    for (unsigned i = 0; i < started; i++)
        pthread_join(threads[i].thread, NULL);
    memset(fr, 0, sizeof *fr);
    for (unsigned i = 0; r == PB_OK && i < started; i++) {
        if (threads[i].result != PB_OK) {
            *err = threads[i].err;
            r = threads[i].result;
        }
        fr->lookups += threads[i].lookups;
        fr->texels += threads[i].texels;
    }
    if (r == PB_OK) {
        fr->ns_per_lookup = replay(threads, started, &fr->replayed);
        fr->cpu_seconds = fr->ns_per_lookup * 1e-9 * (double)fr->lookups;
    }
    for (unsigned i = 0; threads && i < n; i++) {
        pb_shader_workspace_destroy(threads[i].ws);
        free(threads[i].out);
        free(threads[i].records);
    }
    free(threads);
    pb_shader_destroy(live);
    free(quads);
    return r;
}

/* ---- memory ------------------------------------------------------------------- */

typedef struct memory_sizes {
    double paint, depth, per_thread;
} memory_sizes;

/* What the bake must hold, from the scene: every view's paint images and
 * their pyramids, every painting view's depth map (supersample 2: the live
 * shader's default), and per thread the bake's scratch of one quad (every
 * level of every variable at the highest resolution) and the live
 * workspace's arrays for its largest grid (per point: P, dP/du, dP/dv, N per
 * pose; xy and footprint per pose-view pair; the accumulators). */
static memory_sizes memory_of(const pb_scene *scene, const pb_bake_options *bo)
{
    memory_sizes m = {0.0, 0.0, 0.0};
    size_t max_poses = 0, max_pairs = 0;
    for (size_t s = 0; s < scene->subdiv_count; s++) {
        const pb_scene_subdiv *sd = &scene->subdivs[s];
        size_t pairs = 0;
        for (size_t p = 0; p < sd->pose_count; p++) {
            pairs += sd->poses[p].view_count;
            for (size_t v = 0; v < sd->poses[p].view_count; v++) {
                const pb_scene_view *view = &sd->poses[p].views[v];
                for (size_t var = 0; var < scene->variable_count; var++) {
                    if (view->paint && view->paint[var])
                        m.paint += (double)view->paint[var]->width * view->paint[var]->height *
                                   view->paint[var]->channels * sizeof(float);
                    const pb_mip_pyramid *mip = view->paint_mips ? view->paint_mips[var] : NULL;
                    for (uint32_t l = 0; mip && l < pb_mip_level_count(mip); l++) {
                        uint32_t w = 0, h = 0;
                        if (pb_mip_level(mip, l, &w, &h))
                            m.paint += (double)w * h * pb_mip_channels(mip) * sizeof(float);
                    }
                }
            }
        }
        max_poses = sd->pose_count > max_poses ? sd->pose_count : max_poses;
        max_pairs = pairs > max_pairs ? pairs : max_pairs;
    }
    for (size_t a = 0; a < scene->asset_view_count; a++) {
        const pb_scene_view *view = scene->asset_views[a].view;
        m.depth += 4.0 * view->width * view->height * sizeof(float);
    }
    const uint32_t res = max_resolution(scene, bo);
    uint32_t channels = 0;
    for (size_t v = 0; v < scene->variable_count; v++) {
        channels =
            scene->variables[v].channels > channels ? scene->variables[v].channels : channels;
        for (uint32_t j = 1; j <= res; j *= 2)
            m.per_thread += (double)pb_grid_point_count(j, bo->sample) *
                            (scene->variables[v].channels + 1) * sizeof(float);
    }
    double points = (double)pb_grid_point_count(res > 256 ? 256 : res, PB_SAMPLE_VERTICES);
    m.per_thread += points * ((double)max_poses * 12 * sizeof(double) +
                              (double)max_pairs * (2 * sizeof(double) + 5 * sizeof(float)) +
                              (double)(channels + 4) * sizeof(double));
    return m;
}

/* ---- the command ---------------------------------------------------------- */

static pb_result bake_once(const pb_scene *scene, const pb_bake_options *base, unsigned threads,
                           const char *dir, pb_bake_stats *st, pb_error *err)
{
    pb_bake_options o = *base;
    o.thread_count = threads;
    pb_result r = pb_bake_run(scene, &o, dir, NULL, NULL, st, err);
    if (r == PB_OK)
        printf("# bake on %u %s: %.3f s wall, %.3f s CPU (depth maps %.3f s CPU, in "
               "pb_shader_shade_grid %.3f thread-s CPU), %zu %s, %llu bytes\n",
               threads, cli_plural(threads, "thread", "threads"), st->seconds, st->cpu_seconds,
               st->setup_cpu_seconds, st->shade_grid_cpu_seconds, st->file_count,
               cli_plural(st->file_count, "file", "files"), (unsigned long long)st->bytes);
    return r;
}

static void print_floor(const floor_result *fr, unsigned threads)
{
    printf("# floor: %llu paint lookups for %llu texels (x variables; %.2f per texel), a sample "
           "of %llu replayed at %.1f ns each: %.3f s CPU, %.3f s on %u %s\n",
           (unsigned long long)fr->lookups, (unsigned long long)fr->texels,
           fr->texels ? (double)fr->lookups / (double)fr->texels : 0.0,
           (unsigned long long)fr->replayed, fr->ns_per_lookup, fr->cpu_seconds,
           fr->cpu_seconds / threads, threads, cli_plural(threads, "thread", "threads"));
}

/* The floor of an existing bake (--baked), without baking. */
static pb_result floor_only(const bake_bench_options *o, pb_scene *scene, pb_error *err)
{
    pb_bake_options fo = o->options;
    fo.thread_count = fo.thread_count ? fo.thread_count : 1;
    floor_result fr;
    pb_result r = measure_floor(scene, &fo, o->baked_dir, &fr, err);
    if (r != PB_OK)
        return r;
    print_floor(&fr, fo.thread_count);
    printf("floor_cpu_s=%.4g lookups=%llu texels=%llu\n", fr.cpu_seconds,
           (unsigned long long)fr.lookups, (unsigned long long)fr.texels);
    return PB_OK;
}

static pb_result bench(const bake_bench_options *o, pb_scene *scene, const char *dir, pb_error *err)
{
    const unsigned threads = o->options.thread_count ? o->options.thread_count : 1;
    size_t quads = 0, holes = 0, views = 0;
    for (size_t s = 0; s < scene->subdiv_count; s++) {
        const pb_subdiv *sd = scene->subdivs[s].subdiv;
        quads += pb_subdiv_quad_count(sd);
        for (size_t q = 0; q < pb_subdiv_quad_count(sd); q++)
            holes += !pb_subdiv_ptex_has_surface(sd, (uint32_t)q);
        for (size_t p = 0; p < scene->subdivs[s].pose_count; p++)
            views += scene->subdivs[s].poses[p].view_count;
    }
    printf("# scene %s: %zu %s (%zu %s), %zu pose-view %s, %zu depth %s, %zu %s\n", o->scene_path,
           quads, cli_plural(quads, "quad", "quads"), holes, cli_plural(holes, "hole", "holes"),
           views, cli_plural(views, "pair", "pairs"), scene->asset_view_count,
           cli_plural(scene->asset_view_count, "map", "maps"), scene->variable_count,
           cli_plural(scene->variable_count, "variable", "variables"));
    if (o->baked_dir)
        return floor_only(o, scene, err);
    pb_bake_stats par, ser;
    memset(&ser, 0, sizeof ser);
    pb_result r = bake_once(scene, &o->options, threads, dir, &par, err);
    if (r == PB_OK && o->serial)
        r = bake_once(scene, &o->options, 1, dir, &ser, err);
    if (r != PB_OK)
        return r;
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    const double rss_mb = (double)ru.ru_maxrss / 1024.0; /* Linux: kilobytes */
    const memory_sizes m = memory_of(scene, &o->options);
    const double mb = 1.0 / (1024.0 * 1024.0);
    printf("# memory: peak RSS %.1f MiB; paint images and their mips %.1f MiB, depth maps %.1f "
           "MiB, per-thread buffers %.1f MiB (%u x %.1f), the rest %.1f MiB (the library, the "
           "meshes and their "
           "subdivisions, the plan's per-quad records, file buffers: this part grows with the "
           "quad count)\n",
           rss_mb, m.paint * mb, m.depth * mb, threads * m.per_thread * mb, threads,
           m.per_thread * mb, rss_mb - (m.paint + m.depth + threads * m.per_thread) * mb);

    floor_result fr;
    pb_bake_options fo = o->options;
    fo.thread_count = threads;
    if ((r = measure_floor(scene, &fo, dir, &fr, err)) != PB_OK)
        return r;
    const double floor_wall = fr.cpu_seconds / threads;
    print_floor(&fr, threads);
    const double eff = o->serial && par.cpu_seconds > 0 ? ser.cpu_seconds / par.cpu_seconds : 0.0;
    if (o->serial)
        printf("# parallel efficiency (CPU time): cpu(1) %.3f s / cpu(%u) %.3f s = %.3f; wall: "
               "t(1) %.3f s / (%u x t(%u) %.3f s) = %.3f (the machine's load decides it)\n",
               ser.cpu_seconds, threads, par.cpu_seconds, eff, ser.seconds, threads, threads,
               par.seconds, ser.seconds / (threads * par.seconds));
    printf("bake_s=%.4g bake_cpu_s=%.4g floor_cpu_s=%.4g ratio=%.4g wall_ratio=%.4g "
           "parallel_efficiency=%.3f depth_share=%.3f peak_rss_mb=%.1f\n",
           par.seconds, par.cpu_seconds, fr.cpu_seconds,
           fr.cpu_seconds > 0 ? par.cpu_seconds / fr.cpu_seconds : 0.0,
           floor_wall > 0 ? par.seconds / floor_wall : 0.0, eff,
           par.cpu_seconds > 0 ? par.setup_cpu_seconds / par.cpu_seconds : 0.0, rss_mb);
    return PB_OK;
}

int cmd_bench_bake(int argc, char **argv)
{
    bake_bench_options o;
    int status = parse_options(argc, argv, &o);
    if (status != CLI_EXIT_OK)
        return status < 0 ? CLI_EXIT_OK : status;
    pb_error err;
    pb_error_clear(&err);
    pb_scene *scene = NULL;
    char temp_dir[64] = "";
    const char *dir = o.keep_dir ? o.keep_dir : o.baked_dir;
    pb_result r = cli_read_scene(o.scene_path, 0, &scene, &err);
    if (r == PB_OK && !dir) {
        r = cli_bench_make_temp_dir(temp_dir, sizeof temp_dir, &err);
        dir = temp_dir;
    }
    if (r == PB_OK)
        r = bench(&o, scene, dir, &err);
    int exit_code = CLI_EXIT_OK;
    if (r != PB_OK)
        exit_code = cli_report_error(&err);
    else if (fflush(stdout) != 0) {
        pb_error_set(&err, PB_ERR_IO, "<stdout>", 0, "cannot write the results");
        exit_code = cli_report_error(&err);
    }
    pb_scene_destroy(scene);
    cli_bench_remove_temp_dir(temp_dir);
    return exit_code;
}
