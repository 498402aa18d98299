/* `paintbake bench shade`: how much baking saves on the user's own scene
 * (`paintbake bench bake`, a bake against its floor, is cmd_bench_bake.c).
 *
 * Both backends are driven through the one shading interface
 * (pb_shader_shade_grid), on the same grids, in the same process: the live
 * shader (depth maps built once, then projection of every point into every
 * pose-view pair) and the baked one (pb_sampler_create_shader over the bake
 * in OUT, made on the spot unless --baked names one).  Passes alternate
 * live, baked, live, baked... repeat by repeat, so load from other processes
 * hits both sides; the ratio of the two is the figure to read, absolute
 * rates drift on a shared machine.
 *
 * One untimed pass of both comes first: it opens the texture files and
 * fills the tile cache (so the timed baked passes measure hits, the steady
 * state of a renderer that shades many frames), and it is where the two
 * outputs are compared, point by point, for the sanity line.
 *
 * Every pass shades every quad but the holes on N threads that take quads
 * from a shared counter, each with its own workspace and output buffer. */
#define _POSIX_C_SOURCE 200809L
#define _XOPEN_SOURCE 700 /* nftw */
#include "cli_util.h"
#include "commands.h"

#include <paintbake/bake.h>
#include <paintbake/paint.h>
#include <paintbake/paintbake.h>
#include <paintbake/sampler.h>
#include <paintbake/scene.h>
#include <ftw.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define BENCH_MAX_LEVEL 12u

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake bench shade SCENE.json --subdiv NAME --var VAR\n"
            "                             (--level K | --rate N) [--baked OUT | --keep DIR]\n"
            "                             [--vertices]\n"
            "                             [--threads N] [--repeat R] [--median]\n"
            "                             [--cache-mb M] [--compact-tiles]\n"
            "       paintbake bench bake SCENE.json ...  (a bake against its floor; see\n"
            "                             'paintbake bench bake --help')\n"
            "\n"
            "Answers \"how much does baking save on my scene?\": shades every quad of subdiv\n"
            "NAME (holes skipped) at rate 2^K (or N) for variable VAR both live (projection\n"
            "paint, as 'paintbake eval') and baked (the sampler, as 'paintbake sample'),\n"
            "through the same shading call, passes interleaved live/baked repeat by repeat.\n"
            "Without --baked the scene is first baked (default options: atlas, TIFF, half)\n"
            "into a temporary directory that is removed at the end (or into DIR with --keep).\n"
            "One untimed pass of both comes first: it fills the baked tile cache and\n"
            "measures the largest difference between the two.  Lines starting with '#'\n"
            "describe the run; the last line is\n"
            "  live_ns_per_mp=X baked_ns_per_mp=Y ratio=Z\n"
            "(wall nanoseconds per micropolygon of a pass; ratio = X / Y).\n"
            "\n"
            "options:\n"
            "  --subdiv NAME   the subdiv (required)\n"
            "  --var VAR       the paint variable (required)\n"
            "  --level K       grid rate 2^K, K in 0..%u (this or --rate is required)\n"
            "  --rate N        grid rate N, N in 1..%u (between two powers of two the baked\n"
            "                  side interpolates and blends two levels everywhere)\n"
            "  --baked OUT     use the bake in OUT (made from this scene) instead of baking\n"
            "  --keep DIR      bake into DIR and keep it (a new or empty directory, or a\n"
            "                  previous bake)\n"
            "  --vertices      shade the (N+1)^2 grid vertices instead of the N^2 centres\n"
            "                  (a bake made here is then a vertices bake)\n"
            "  --threads N     threads for the bake, the depth maps and the passes\n"
            "                  (default: all %u cores)\n"
            "  --repeat R      timed passes of each backend, 1..1000 (default 3)\n"
            "  --median        report the median pass (default: the fastest)\n"
            "  --cache-mb M    the sampler's tile cache cap in MiB (default 256)\n"
            "  --compact-tiles cache tiles in the files' type always (default: as 32-bit\n"
            "                  floats while they fit the cache, in the files' type beyond)\n"
            "  -h, --help      print this help and exit\n"
            "\n"
            "Exit status: 0 on success, 1 when the scene or the bake cannot be read or the\n"
            "bake does not match the scene, 2 on a usage error.\n",
            BENCH_MAX_LEVEL, (unsigned)PB_MAX_DICE_RATE, cli_cpu_count());
}

typedef struct bench_options {
    const char *scene_path, *subdiv_name, *var_name, *baked_dir, *keep_dir;
    cli_grid_args grid; /* no -o: the figures go to standard output */
    int median;
    uint32_t repeat, cache_mb;
    int compact_tiles;
} bench_options;

static int parse_options(int argc, char **argv, bench_options *o)
{
    memset(o, 0, sizeof *o);
    cli_grid_args_init(&o->grid);
    o->grid.no_output = 1;
    o->repeat = 3;
    cli_args top;
    cli_args_init(&top, "bench", argc, argv);
    if (argc < 2 || strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0) {
        if (argc < 2)
            return cli_usage_error(&top, "which benchmark? (usage: paintbake bench shade "
                                         "SCENE.json --subdiv NAME --var VAR --level K)");
        print_help(stdout);
        return -1;
    }
    if (strcmp(argv[1], "shade") != 0)
        return cli_usage_error(&top, "unknown benchmark '%s' (there are two: shade, bake)",
                               argv[1]);
    cli_args args;
    cli_args_init(&args, "bench shade", argc - 1, argv + 1);
    while (cli_args_next(&args)) {
        const char *value = NULL;
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : -1;
        } else if (cli_args_value(&args, "--subdiv", &value)) {
            o->subdiv_name = value;
        } else if (cli_args_value(&args, "--var", &value)) {
            o->var_name = value;
        } else if (cli_args_grid(&args, &o->grid, BENCH_MAX_LEVEL)) {
            /* --level --rate --vertices --threads: cli_args.c */
        } else if (cli_args_value(&args, "--baked", &value)) {
            if (value && value[0] == '\0')
                cli_usage_error(&args, "--baked: empty directory name");
            o->baked_dir = value;
        } else if (cli_args_value(&args, "--keep", &value)) {
            if (value && value[0] == '\0')
                cli_usage_error(&args, "--keep: empty directory name");
            o->keep_dir = value;
        } else if (cli_args_value(&args, "--repeat", &value)) {
            cli_args_u32(&args, "--repeat", value, 1, 1000, &o->repeat);
        } else if (cli_args_flag(&args, "--median")) {
            o->median = 1;
        } else if (cli_args_value(&args, "--cache-mb", &value)) {
            cli_args_u32(&args, "--cache-mb", value, 1, 1u << 20, &o->cache_mb);
        } else if (cli_args_flag(&args, "--compact-tiles")) {
            o->compact_tiles = 1;
        } else if (cli_args_positional(&args, "scene", &o->scene_path)) {
            /* taken, or a second one refused */
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }
    if (!o->scene_path)
        return cli_usage_error(&args, "no scene given (usage: paintbake bench shade SCENE.json "
                                      "--subdiv NAME --var VAR --level K)");
    if (!o->subdiv_name)
        return cli_usage_error(&args, "--subdiv NAME is required");
    if (!o->var_name)
        return cli_usage_error(&args, "--var VAR is required");
    const int status = cli_grid_args_finish(&args, &o->grid);
    if (status != CLI_EXIT_OK)
        return status;
    if (o->baked_dir && o->keep_dir)
        return cli_usage_error(&args, "give --baked OUT or --keep DIR, not both");
    return CLI_EXIT_OK;
}

static double cpu_seconds(void) /* of the whole process, all threads */
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---- passes ---------------------------------------------------------------- */

typedef struct bench_job {
    const pb_shader *live, *baked;
    size_t live_subdiv, live_variable, baked_subdiv, baked_variable;
    uint32_t rate, stride;
    pb_sample_mode mode;
    const uint32_t *quads; /* the ptex ids shaded (holes left out) */
    size_t quad_count, points;
    int which;   /* 0 live, 1 baked, 2 both and compare (the untimed pass) */
    size_t laps; /* a pass shades every quad this many times */
    _Atomic size_t next;
} bench_job;

typedef struct bench_thread {
    bench_job *job;
    pb_shader_workspace *live_ws, *baked_ws;
    float *live_out, *baked_out;
    double max_diff, max_coverage_diff; /* pass 2 only */
    double live_seconds;                /* pass 2 only: time inside the live shader */
    pb_result result;
    pb_error err;
} bench_thread;

static pb_result shade(const bench_job *job, int baked, uint32_t ptex, bench_thread *t)
{
    pb_result r =
        baked ? pb_shader_shade_grid(job->baked, job->baked_subdiv, ptex, job->rate, job->mode,
                                     job->baked_variable, t->baked_ws, t->baked_out, &t->err)
              : pb_shader_shade_grid(job->live, job->live_subdiv, ptex, job->rate, job->mode,
                                     job->live_variable, t->live_ws, t->live_out, &t->err);
    if (r != PB_OK && t->err.where[0] == '\0')
        pb_error_set_where(&t->err, "ptex face %u (%s)", (unsigned)ptex, baked ? "baked" : "live");
    return r;
}

static void *pass_worker(void *arg)
{
    bench_thread *t = arg;
    bench_job *job = t->job;
    for (;;) {
        size_t i = atomic_fetch_add_explicit(&job->next, 1, memory_order_relaxed);
        if (i >= job->quad_count * job->laps)
            break;
        const uint32_t ptex = job->quads[i % job->quad_count];
        if (job->which != 2) {
            if ((t->result = shade(job, job->which, ptex, t)) != PB_OK)
                break;
            continue;
        }
        const double t0 = cli_wall_seconds();
        if ((t->result = shade(job, 0, ptex, t)) != PB_OK)
            break;
        t->live_seconds += cli_wall_seconds() - t0;
        if ((t->result = shade(job, 1, ptex, t)) != PB_OK)
            break;
        const size_t n = job->points * job->stride;
        for (size_t k = 0; k < n; k++) {
            double d = fabs((double)t->live_out[k] - (double)t->baked_out[k]);
            if (k % job->stride == job->stride - 1) {
                if (d > t->max_coverage_diff)
                    t->max_coverage_diff = d;
            } else if (d > t->max_diff) {
                t->max_diff = d;
            }
        }
    }
    return NULL;
}

#define PASS_SECONDS 0.2

static size_t laps_for(double seconds_per_lap)
{
    if (!(seconds_per_lap > 0))
        return 1;
    double laps = ceil(PASS_SECONDS / seconds_per_lap);
    return laps > 100000 ? 100000 : (size_t)laps;
}

/* One pass over every quad (`laps` times); returns its wall seconds (and
 * its CPU seconds in *cpu when not NULL), or < 0 after copying the first
 * failure into *err. */
static double run_pass(bench_job *job, bench_thread *threads, unsigned thread_count, int which,
                       size_t laps, double *cpu, pb_error *err)
{
    job->which = which;
    job->laps = laps;
    atomic_store(&job->next, 0);
    pthread_t ids[1024];
    unsigned started = 0;
    const double t0 = cli_wall_seconds(), c0 = cpu_seconds();
    for (unsigned i = 1; i < thread_count; i++) {
        threads[i].result = PB_OK;
        if (pthread_create(&ids[i], NULL, pass_worker, &threads[i]) != 0)
            break;
        started = i;
    }
    threads[0].result = PB_OK;
    pass_worker(&threads[0]);
    for (unsigned i = 1; i <= started; i++)
        pthread_join(ids[i], NULL);
    const double seconds = cli_wall_seconds() - t0;
    if (cpu)
        *cpu = cpu_seconds() - c0;
    for (unsigned i = 0; i <= started; i++)
        if (threads[i].result != PB_OK) {
            *err = threads[i].err;
            return -1.0;
        }
    return seconds;
}

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The fastest or the median of n values (sorts them). */
static double pick(double *v, size_t n, int median)
{
    qsort(v, n, sizeof *v, compare_doubles);
    return median ? (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2])) : v[0];
}

/* ---- the bake ---------------------------------------------------------------- */

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)st;
    (void)flag;
    (void)ftw;
    return remove(path);
}

pb_result cli_bench_make_temp_dir(char *dir, size_t size, pb_error *err)
{
    snprintf(dir, size, "/tmp/paintbake-bench-XXXXXX");
    if (mkdtemp(dir))
        return PB_OK;
    dir[0] = '\0';
    return pb_error_set(err, PB_ERR_IO, "/tmp", 0,
                        "cannot create a temporary directory for the bake");
}

void cli_bench_remove_temp_dir(const char *dir)
{
    if (dir[0] && nftw(dir, remove_entry, 16, FTW_DEPTH | FTW_PHYS) != 0)
        fprintf(stderr, "paintbake bench: warning: could not remove %s\n", dir);
}

/* Bakes the scene into `dir` (default options but the sample mode and the
 * threads) and prints how long it took. */
static pb_result bake_into(const pb_scene *scene, const bench_options *o, const char *dir,
                           pb_error *err)
{
    pb_bake_options bo;
    memset(&bo, 0, sizeof bo);
    bo.sample = o->grid.vertices ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
    bo.thread_count = o->grid.threads;
    pb_bake_stats st;
    pb_result r = pb_bake_run(scene, &bo, dir, NULL, NULL, &st, err);
    if (r == PB_OK)
        printf("# baked %zu %s into %zu %s (%llu bytes) in %.3f s, %u %s: %s%s\n",
               st.quad_count - st.hole_count,
               cli_plural(st.quad_count - st.hole_count, "quad", "quads"), st.file_count,
               cli_plural(st.file_count, "file", "files"), (unsigned long long)st.bytes, st.seconds,
               o->grid.threads, cli_plural(o->grid.threads, "thread", "threads"), dir,
               o->keep_dir ? "" : " (temporary, removed at the end)");
    return r;
}

/* ---- the command ---------------------------------------------------------- */

typedef struct bench_state {
    pb_scene *scene;
    pb_shader *live, *baked;
    pb_sampler *sampler;
    uint32_t *quads;
    bench_thread *threads;
    unsigned thread_count;
    double *live_times, *baked_times;
    char temp_dir[64];
} bench_state;

static void cleanup(bench_state *s)
{
    if (s->threads)
        for (unsigned i = 0; i < s->thread_count; i++) {
            pb_shader_workspace_destroy(s->threads[i].live_ws);
            pb_shader_workspace_destroy(s->threads[i].baked_ws);
            free(s->threads[i].live_out);
            free(s->threads[i].baked_out);
        }
    free(s->threads);
    free(s->quads);
    free(s->live_times);
    free(s->baked_times);
    pb_shader_destroy(s->baked);
    pb_sampler_close(s->sampler);
    pb_shader_destroy(s->live);
    pb_scene_destroy(s->scene);
    cli_bench_remove_temp_dir(s->temp_dir);
}

/* Reads the scene, bakes it (or opens the bake given) and checks that the
 * two describe the same subdiv and variable. */
static pb_result open_inputs(const bench_options *o, bench_state *s, bench_job *job,
                             size_t *out_quad_total, pb_error *err)
{
    pb_result r = cli_read_scene(o->scene_path, 0, &s->scene, err);
    if (r != PB_OK)
        return r;
    if ((r = pb_scene_find_subdiv(s->scene, o->subdiv_name, &job->live_subdiv, err)) != PB_OK ||
        (r = pb_scene_find_variable(s->scene, o->var_name, &job->live_variable, err)) != PB_OK) {
        if (err->file[0] == '\0')
            snprintf(err->file, sizeof err->file, "%s", o->scene_path);
        return r;
    }

    const char *bake_dir = o->baked_dir ? o->baked_dir : o->keep_dir;
    if (!bake_dir) {
        if ((r = cli_bench_make_temp_dir(s->temp_dir, sizeof s->temp_dir, err)) != PB_OK)
            return r;
        bake_dir = s->temp_dir;
    }
    if (!o->baked_dir && (r = bake_into(s->scene, o, bake_dir, err)) != PB_OK)
        return r;

    if ((r = cli_open_baked_shader(bake_dir, o->cache_mb, o->compact_tiles, &s->sampler, &s->baked,
                                   err)) != PB_OK ||
        (r = pb_sampler_find_subdiv(s->sampler, o->subdiv_name, &job->baked_subdiv, err)) !=
            PB_OK ||
        (r = pb_sampler_find_variable(s->sampler, o->var_name, &job->baked_variable, err)) != PB_OK)
        return r;

    const pb_subdiv *surface = s->scene->subdivs[job->live_subdiv].subdiv;
    const size_t quad_total = pb_subdiv_quad_count(surface);
    const uint32_t channels = s->scene->variables[job->live_variable].channels;
    *out_quad_total = quad_total;
    if (pb_sampler_quad_count(s->sampler, job->baked_subdiv) != quad_total ||
        pb_sampler_variable_channels(s->sampler, job->baked_variable) != channels)
        return pb_error_set(
            err, PB_ERR_INVALID_INPUT, bake_dir, 0,
            "the bake is not of this scene: subdiv '%s' has %zu %s and '%s' %u "
            "%s there, %zu and %u in the scene",
            o->subdiv_name, pb_sampler_quad_count(s->sampler, job->baked_subdiv),
            cli_plural(pb_sampler_quad_count(s->sampler, job->baked_subdiv), "quad", "quads"),
            o->var_name, (unsigned)pb_sampler_variable_channels(s->sampler, job->baked_variable),
            cli_plural(pb_sampler_variable_channels(s->sampler, job->baked_variable), "channel",
                       "channels"),
            quad_total, (unsigned)channels);

    return PB_OK;
}

/* The quads to shade (the baked subdiv's quads that are not holes). */
static pb_result list_quads(const bench_options *o, bench_state *s, bench_job *job,
                            size_t quad_total, size_t *out_coarser, pb_error *err)
{
    pb_result r = PB_OK;
    /* The quads to shade, and how many are baked coarser than the level
     * (their baked values are interpolated, not stored texels). */
    s->quads = malloc((quad_total ? quad_total : 1) * sizeof *s->quads);
    if (!s->quads)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    size_t coarser = 0;
    for (size_t q = 0; q < quad_total; q++) {
        pb_sampler_quad rec;
        if ((r = pb_sampler_get_quad(s->sampler, job->baked_subdiv, (uint32_t)q, &rec, err)) !=
            PB_OK)
            return r;
        if (rec.k < 0)
            continue;
        coarser += (1u << rec.k) < o->grid.rate;
        s->quads[job->quad_count++] = (uint32_t)q;
    }

    *out_coarser = coarser;
    return PB_OK;
}

/* The live shader, the job's grid and every thread's buffers and
 * workspaces. */
static pb_result prepare_threads(const bench_options *o, bench_state *s, bench_job *job,
                                 double *out_live_setup, pb_error *err)
{
    pb_result r = PB_OK;
    if (job->quad_count == 0)
        return pb_error_set(err, PB_ERR_INVALID_INPUT, o->scene_path, 0,
                            "subdiv '%s' has no quad to shade (all are holes)", o->subdiv_name);
    const double live_t0 = cli_wall_seconds();
    if ((r = cli_create_live_shader(s->scene, o->grid.threads, &s->live, err)) != PB_OK)
        return r;
    *out_live_setup = cli_wall_seconds() - live_t0;

    const uint32_t channels = s->scene->variables[job->live_variable].channels;
    job->quads = s->quads;
    job->live = s->live;
    job->baked = s->baked;
    job->rate = o->grid.rate;
    job->mode = o->grid.vertices ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
    job->stride = channels + 1;
    job->points = pb_grid_point_count(job->rate, job->mode);
    s->thread_count = o->grid.threads;
    if (s->thread_count > job->quad_count)
        s->thread_count = job->quad_count ? (unsigned)job->quad_count : 1;
    s->threads = calloc(s->thread_count, sizeof *s->threads);
    /* wall seconds of each timed pass, then its CPU seconds */
    s->live_times = calloc(2 * (size_t)o->repeat, sizeof(double));
    s->baked_times = calloc(2 * (size_t)o->repeat, sizeof(double));
    if (!s->threads || !s->live_times || !s->baked_times)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    for (unsigned i = 0; i < s->thread_count; i++) {
        bench_thread *t = &s->threads[i];
        t->job = job;
        t->live_out = malloc(job->points * job->stride * sizeof(float));
        t->baked_out = malloc(job->points * job->stride * sizeof(float));
        if (!t->live_out || !t->baked_out)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
        if ((r = pb_shader_workspace_create(s->live, &t->live_ws, err)) != PB_OK ||
            (r = pb_shader_workspace_create(s->baked, &t->baked_ws, err)) != PB_OK)
            return r;
    }

    return PB_OK;
}

/* The untimed pass, the timed ones and every line of the report. */
static pb_result time_passes(const bench_options *o, bench_state *s, bench_job *job,
                             size_t quad_total, size_t coarser, double live_setup, pb_error *err)
{
    const uint32_t channels = s->scene->variables[job->live_variable].channels;
    const double mp = (double)job->quad_count * (double)job->points;
    const int pow2 = (job->rate & (job->rate - 1)) == 0;
    const size_t holes = quad_total - job->quad_count;
    printf("# scene %s: subdiv '%s' %zu %s (%zu %s left out), variable '%s' (%u "
           "%s), rate %u (%s, %s), %.0f micropolygons per pass\n",
           o->scene_path, o->subdiv_name, quad_total, cli_plural(quad_total, "quad", "quads"),
           holes, cli_plural(holes, "hole", "holes"), o->var_name, (unsigned)channels,
           cli_plural(channels, "channel", "channels"), (unsigned)job->rate,
           pow2 ? "a power of two" : "between two levels",
           o->grid.vertices ? "vertices" : "centers", mp);
    const size_t poses = s->scene->subdivs[job->live_subdiv].pose_count;
    printf("# live shader: %zu %s, depth maps built in %.3f s (not counted in the passes)\n", poses,
           cli_plural(poses, "pose", "poses"), live_setup);
    if (o->baked_dir)
        printf("# baked: %s (given with --baked)\n", o->baked_dir);

    /* The untimed pass: opens the files, fills the cache, compares. */
    if (run_pass(job, s->threads, s->thread_count, 2, 1, NULL, err) < 0)
        return err->code;
    double max_diff = 0, max_cov = 0, live_est = 0;
    for (unsigned i = 0; i < s->thread_count; i++) {
        max_diff = fmax(max_diff, s->threads[i].max_diff);
        max_cov = fmax(max_cov, s->threads[i].max_coverage_diff);
        live_est += s->threads[i].live_seconds / s->thread_count;
    }
    /* A pass of a few milliseconds would time thread start-up and the
     * scheduler of a loaded machine, not shading: short passes shade the
     * quads several times over, to last PASS_SECONDS at least. */
    /* (the untimed pass's baked time includes opening the files and reading
     * the tiles: one more baked pass, on a warm cache, sets its laps) */
    const double baked_warm = run_pass(job, s->threads, s->thread_count, 1, 1, NULL, err);
    if (baked_warm < 0)
        return err->code;
    const size_t live_laps = laps_for(live_est), baked_laps = laps_for(baked_warm);
    pb_sampler_stats before;
    pb_sampler_get_stats(s->sampler, &before);
    printf("# warm-up: one untimed pass of both backends (opens %zu %s, fills the tile cache: "
           "%zu %s, %zu bytes)\n",
           before.files_open, cli_plural(before.files_open, "file", "files"), before.tiles_cached,
           cli_plural(before.tiles_cached, "tile", "tiles"), before.cache_bytes);
    printf("# max_abs_diff baked vs live: %.3g (channels), %.3g (coverage); %zu of %zu %s "
           "are baked coarser than rate %u (interpolated there, so larger differences are "
           "expected)%s\n",
           max_diff, max_cov, coarser, job->quad_count,
           cli_plural(job->quad_count, "quad", "quads"), (unsigned)job->rate,
           pow2 && !o->baked_dir ? "; elsewhere the difference is the file's precision"
           : pow2 ? "; elsewhere it is the file's precision if the bake is of this scene"
                  : "; a rate between two levels is interpolated everywhere");

    for (uint32_t i = 0; i < o->repeat; i++) {
        double *lt = &s->live_times[i], *bt = &s->baked_times[i];
        double *lc = &s->live_times[o->repeat + i], *bc = &s->baked_times[o->repeat + i];
        if ((*lt = run_pass(job, s->threads, s->thread_count, 0, live_laps, lc, err)) < 0 ||
            (*bt = run_pass(job, s->threads, s->thread_count, 1, baked_laps, bc, err)) < 0)
            return err->code;
        *lt /= (double)live_laps;
        *bt /= (double)baked_laps;
        *lc /= (double)live_laps;
        *bc /= (double)baked_laps;
    }
    pb_sampler_stats after;
    pb_sampler_get_stats(s->sampler, &after);
    const double live_s = pick(s->live_times, o->repeat, o->median);
    const double baked_s = pick(s->baked_times, o->repeat, o->median);
    const double live_cpu = pick(s->live_times + o->repeat, o->repeat, o->median);
    const double baked_cpu = pick(s->baked_times + o->repeat, o->repeat, o->median);
    const unsigned long long hits = after.hits - before.hits, misses = after.misses - before.misses;
    printf("# %u timed %s of each, interleaved, %u %s (a pass shades every quad %zu "
           "%s live, %zu %s baked, to last %.1f s at least); %s pass, per lap: live %.4f s, "
           "baked %.4f s; tile cache during them: %llu %s, %llu %s\n",
           (unsigned)o->repeat, cli_plural(o->repeat, "pass", "passes"), s->thread_count,
           cli_plural(s->thread_count, "thread", "threads"), live_laps,
           cli_plural(live_laps, "time", "times"), baked_laps,
           cli_plural(baked_laps, "time", "times"), PASS_SECONDS, o->median ? "median" : "fastest",
           live_s, baked_s, hits, cli_plural(hits, "hit", "hits"), misses,
           cli_plural(misses, "miss", "misses"));
    /* CPU time is the per-work cost, which other jobs on the machine
     * distort less than the wall time of the summary line. */
    printf("# cpu: live %.4g ns per micropolygon, baked %.4g ns (all threads' CPU time of a "
           "pass / micropolygons), ratio %.4g\n",
           live_cpu * 1e9 / mp, baked_cpu * 1e9 / mp, baked_cpu > 0 ? live_cpu / baked_cpu : 0.0);
    const double live_ns = mp > 0 ? live_s * 1e9 / mp : 0,
                 baked_ns = mp > 0 ? baked_s * 1e9 / mp : 0;
    printf("live_ns_per_mp=%.4g baked_ns_per_mp=%.4g ratio=%.4g\n", live_ns, baked_ns,
           baked_ns > 0 ? live_ns / baked_ns : 0.0);
    return PB_OK;
}

/* Everything between reading the scene and the last line; fills *err and
 * returns its code on failure. */
static pb_result bench(const bench_options *o, bench_state *s, pb_error *err)
{
    bench_job job;
    memset(&job, 0, sizeof job);
    size_t quad_total = 0, coarser = 0;
    double live_setup = 0.0;
    pb_result r;
    if ((r = open_inputs(o, s, &job, &quad_total, err)) != PB_OK ||
        (r = list_quads(o, s, &job, quad_total, &coarser, err)) != PB_OK ||
        (r = prepare_threads(o, s, &job, &live_setup, err)) != PB_OK)
        return r;
    return time_passes(o, s, &job, quad_total, coarser, live_setup, err);
}

int cmd_bench(int argc, char **argv)
{
    if (argc >= 2 && strcmp(argv[1], "bake") == 0)
        return cmd_bench_bake(argc - 1, argv + 1);
    bench_options o;
    int status = parse_options(argc, argv, &o);
    if (status != CLI_EXIT_OK)
        return status < 0 ? CLI_EXIT_OK : status;
    bench_state s;
    memset(&s, 0, sizeof s);
    pb_error err;
    pb_error_clear(&err);
    pb_result r = bench(&o, &s, &err);
    int exit_code = CLI_EXIT_OK;
    if (r != PB_OK)
        exit_code = cli_report_error(&err);
    else if (fflush(stdout) != 0) {
        pb_error_set(&err, PB_ERR_IO, "<stdout>", 0, "cannot write the results");
        exit_code = cli_report_error(&err);
    }
    cleanup(&s);
    return exit_code;
}
