/* pb_bake_run: the baker (issue 4, docs/bake-format.md).
 *
 * Design.  A bake is a fixed sequence of phases over an immutable plan:
 *   setup   hash the inputs;
 *   rates   per quad, in parallel: the resolution probe gives K and the
 *           per-quad input hash; then quads are grouped by (subdiv, K) and
 *           given slots in row-major order of ptex id (deterministic);
 *   reuse   (--incremental) quads whose hash equals the previous bake's are
 *           read back from the old files, on the calling thread;
 *   shader  build the live shader (its depth maps), only if a quad is left;
 *   shade   in parallel: workers take quads from an atomic counter (largest
 *           K first, for load balance), shade every level and variable into
 *           their own scratch, and copy the blocks into disjoint slots of
 *           the preallocated atlas levels (or write the quad's own files in
 *           the per-quad layout);
 *   write   each atlas file is a task any worker takes once its K group is
 *           complete (between quads, and after the quads run out); then
 *           the manifest, last;
 *   swap    the temporary directory replaces the output directory.
 * Every value is a function of its quad only and every quad lands in its own
 * slot, so the output is bit-identical for any thread count.  The calling
 * thread never shades: it polls the workers and calls the progress callback,
 * so the callback never runs on a worker. */
#define _GNU_SOURCE
#include "bake/bake_internal.h"
#include "bake/manifest.h"
#include "bake/shard.h"
#include "core/struct_size.h"
#include "core/checked.h"
#include "core/names.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* ---- small helpers -------------------------------------------------------- */

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static double cpu_seconds(clockid_t clock)
{
    struct timespec ts;
    if (clock_gettime(clock, &ts) != 0)
        return 0.0;
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static char *dup_string(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d)
        memcpy(d, s, n);
    return d;
}

static char *format_string(const char *format, ...) __attribute__((format(printf, 1, 2)));
static char *format_string(const char *format, ...)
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

static uint32_t block_size(uint32_t j, pb_sample_mode mode)
{
    return (1u << j) + (mode == PB_SAMPLE_VERTICES ? 1u : 0u);
}

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)st;
    (void)flag;
    (void)ftw;
    return remove(path);
}

static int remove_tree(const char *path)
{
    struct stat st;
    if (lstat(path, &st) != 0)
        return errno == ENOENT ? 0 : -1;
    return nftw(path, remove_entry, 16, FTW_DEPTH | FTW_PHYS);
}

/* mkdir -p of the directory part of `path`. */
static int make_parent_dirs(const char *path)
{
    char buf[4096];
    size_t n = strlen(path);
    if (n >= sizeof buf)
        return -1;
    memcpy(buf, path, n + 1);
    for (size_t i = 1; i < n; i++) {
        if (buf[i] != '/')
            continue;
        buf[i] = '\0';
        if (mkdir(buf, 0777) != 0 && errno != EEXIST)
            return -1;
        buf[i] = '/';
    }
    return 0;
}

static void fsync_dir(const char *path)
{
    int fd = open(path, O_RDONLY | O_DIRECTORY);
    if (fd >= 0) {
        (void)fsync(fd);
        close(fd);
    }
}

/* ---- the plan ------------------------------------------------------------- */

typedef struct bake_quad {
    uint32_t face, quad;
    int32_t k;     /* -1: a hole (not baked) */
    uint32_t slot; /* index in its group */
    uint64_t hash;
    uint32_t seen; /* pose-view pairs that see it */
    int reused;
} bake_quad;

typedef struct bake_group {
    uint32_t k, cols, rows, count;
    atomic_uint remaining; /* quads not stored yet */
    atomic_int complete;   /* every quad stored: its files may be written */
    size_t *file_index;    /* per variable (atlas layout) */
    float **levels;        /* atlas: [v * (k + 1) + j], level j of variable v */
} bake_group;

typedef struct bake_subdiv {
    const pb_scene_subdiv *sd;
    size_t quad_count;
    bake_quad *quads;
    int group_of_k[PB_BAKE_MAX_K + 1];
    size_t group_count;
    bake_group groups[PB_BAKE_MAX_K + 1];
    uint64_t mesh_hash;
    size_t pair_count;
    uint64_t *pair_hashes;
    uint64_t *image_hashes; /* [pair * V + v] */
    size_t *quad_files;     /* perquad: [ptex * V + v], SIZE_MAX for holes */
} bake_subdiv;

typedef struct bake_work {
    uint32_t subdiv, ptex;
} bake_work;

typedef struct bake {
    const pb_scene *scene;
    pb_bake_options o;
    pb_texture_data store_data; /* of the files written: o.data, or float for some shards */
    uint64_t shard_cost, total_cost;
    const char *ext;
    char *out_dir, *tmp_dir;
    size_t var_count;
    char ***channel_names; /* per variable: C + 1 names */
    bake_subdiv *subs;
    size_t sub_count;
    pb_bake_file *files;
    size_t file_count, file_capacity;
    uint64_t settings_hash;
    pb_shader *shader;
    /* the work of a parallel phase */
    bake_work *work;
    size_t work_count;
    atomic_size_t next;
    atomic_size_t quads_done;
    atomic_uint_fast64_t micropolygons;
    atomic_int failed;
    atomic_uint finished;
    /* a worker that finishes signals `done`, so the calling thread sleeps
     * until then or until the next progress report / abort check */
    pthread_mutex_t done_lock;
    pthread_cond_t done;
    pthread_mutex_t error_lock;
    pb_error first_error;
    pb_result first_result;
    pb_bake_stats stats;
    pb_bake_progress_fn progress;
    void *user;
    double start;
    double shade_grid_seconds, file_write_seconds, shade_grid_cpu_seconds;
    double cpu_start;
    /* atlas files: claimed by the thread that writes them */
    atomic_int *file_claimed;
    atomic_size_t files_written;
} bake;

static void bake_fail(bake *b, pb_result r, const pb_error *e)
{
    pthread_mutex_lock(&b->error_lock);
    if (!atomic_load(&b->failed)) {
        b->first_result = r;
        if (e)
            b->first_error = *e;
        else
            pb_error_set(&b->first_error, r, NULL, 0, "bake failed");
        atomic_store(&b->failed, 1);
    }
    pthread_mutex_unlock(&b->error_lock);
}

static void report(bake *b, pb_bake_stage stage)
{
    b->stats.stage = stage;
    b->stats.quads_done = atomic_load(&b->quads_done);
    b->stats.micropolygons = (uint64_t)atomic_load(&b->micropolygons);
    b->stats.seconds = now_seconds() - b->start;
    if (b->progress)
        b->progress(b->user, &b->stats);
}

static void worker_done(bake *b)
{
    pthread_mutex_lock(&b->done_lock);
    atomic_fetch_add(&b->finished, 1);
    pthread_cond_signal(&b->done);
    pthread_mutex_unlock(&b->done_lock);
}

/* Polled on pb_bake_run's thread only (the flag may be a signal handler's
 * sig_atomic_t, which other threads must not read): a request fails the
 * bake like any error, so the usual path removes the temporary directory. */
static pb_result check_abort(bake *b, pb_error *err)
{
    if (!b->o.abort_flag || !*b->o.abort_flag)
        return PB_OK;
    pb_error e;
    pb_error_clear(&e);
    pb_error_set(&e, PB_ERR_CANCELLED, b->out_dir, 0,
                 "bake cancelled (abort requested); the previous output is untouched");
    bake_fail(b, PB_ERR_CANCELLED, &e);
    if (err)
        *err = b->first_error;
    return b->first_result;
}

/* Runs fn(b, thread) on thread_count threads while the calling thread
 * reports progress. */
typedef void *(*bake_thread_fn)(void *);
typedef struct bake_thread {
    bake *b;
    unsigned index;
    double shade_seconds, shade_cpu_seconds, write_seconds;
} bake_thread;

static pb_result run_parallel(bake *b, bake_thread_fn fn, pb_bake_stage stage, pb_error *err)
{
    unsigned n = b->o.thread_count;
    pthread_t *threads = pb_calloc_array(n, sizeof *threads);
    bake_thread *ts = pb_calloc_array(n, sizeof *ts);
    if (!threads || !ts) {
        free(threads);
        free(ts);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory (threads)");
    }
    atomic_store(&b->next, 0);
    atomic_store(&b->finished, 0);
    unsigned started = 0;
    for (; started < n; started++) {
        ts[started].b = b;
        ts[started].index = started;
        if (pthread_create(&threads[started], NULL, fn, &ts[started]) != 0)
            break;
    }
    if (started == 0) {
        free(threads);
        free(ts);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: cannot start a thread");
    }
    double last = now_seconds();
    /* Wake-ups every 20 ms at most (they cost CPU outside the paint
     * evaluation: a 2 ms poll was 0.5% of a bake), or when a worker ends. */
    const double wait = b->o.progress_interval < 0.02 ? b->o.progress_interval : 0.02;
    while (atomic_load(&b->finished) < started) {
        struct timespec until;
        clock_gettime(CLOCK_REALTIME, &until);
        long ns = until.tv_nsec + (long)(wait * 1e9);
        until.tv_sec += ns / 1000000000L;
        until.tv_nsec = ns % 1000000000L;
        pthread_mutex_lock(&b->done_lock);
        if (atomic_load(&b->finished) < started)
            (void)pthread_cond_timedwait(&b->done, &b->done_lock, &until);
        pthread_mutex_unlock(&b->done_lock);
        (void)check_abort(b, NULL); /* the workers see b->failed and stop */
        double t = now_seconds();
        if (t - last >= b->o.progress_interval) {
            last = t;
            report(b, stage);
        }
    }
    for (unsigned i = 0; i < started; i++) {
        pthread_join(threads[i], NULL);
        b->shade_grid_seconds += ts[i].shade_seconds;
        b->file_write_seconds += ts[i].write_seconds;
        b->shade_grid_cpu_seconds += ts[i].shade_cpu_seconds;
    }
    free(threads);
    free(ts);
    if (atomic_load(&b->failed)) {
        if (err)
            *err = b->first_error;
        return b->first_result;
    }
    return PB_OK;
}

/* ---- options -------------------------------------------------------------- */

static pb_result resolve_options(const pb_scene *scene, const pb_bake_options *in,
                                 pb_bake_options *o, pb_error *err)
{
    if (in)
        *o = *in;
    else
        memset(o, 0, sizeof *o);
    if (o->max_resolution == 0)
        o->max_resolution = scene->options.max_resolution ? scene->options.max_resolution : 256;
    if (o->max_resolution > PB_MAX_DICE_RATE || (o->max_resolution & (o->max_resolution - 1)))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "bake: max resolution %u is not a power of two in 1..%u",
                            (unsigned)o->max_resolution, (unsigned)PB_MAX_DICE_RATE);
    if (o->probe_rate == 0)
        o->probe_rate = PB_BAKE_DEFAULT_PROBE_RATE;
    if (o->probe_rate > 64)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "bake: probe rate %u is out of range 1..64", (unsigned)o->probe_rate);
    if (o->thread_count == 0)
        o->thread_count = 1;
    if (o->thread_count > 1024)
        o->thread_count = 1024;
    if (!(o->progress_interval > 0.0))
        o->progress_interval = 0.1;
    if (o->layout != PB_BAKE_LAYOUT_ATLAS && o->layout != PB_BAKE_LAYOUT_PERQUAD)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "bake: unknown layout %d",
                            (int)o->layout);
    if (o->format != PB_TEXTURE_TIFF && o->format != PB_TEXTURE_EXR)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "bake: unknown format %d",
                            (int)o->format);
    if (o->sample != PB_SAMPLE_CENTERS && o->sample != PB_SAMPLE_VERTICES)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "bake: unknown sample mode %d",
                            (int)o->sample);
    if (o->data > PB_TEXTURE_UINT16)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "bake: unknown data type %d",
                            (int)o->data);
    if (o->format == PB_TEXTURE_EXR &&
        (o->data == PB_TEXTURE_UINT8 || o->data == PB_TEXTURE_UINT16))
        return pb_error_set(err, PB_ERR_UNSUPPORTED, NULL, 0,
                            "bake: OpenEXR has no 8- or 16-bit integer channels: use half or "
                            "float, or the TIFF format");
    if (!o->pattern)
        o->pattern = PB_BAKE_DEFAULT_PATTERN;
    if (o->zip_level < 0 || o->zip_level > 9)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "bake: zip level %d is out of range 1..9 (0 = default)", o->zip_level);
    if (o->shard_count == 0)
        o->shard_index = 0;
    else if (o->shard_index >= o->shard_count)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "bake: shard %u of %u: shards are numbered 0 to %u",
                            (unsigned)o->shard_index, (unsigned)o->shard_count,
                            (unsigned)o->shard_count - 1);
    if (o->source_count && !o->source_dirs)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "bake: NULL source_dirs");
    return PB_OK;
}

/* ---- channel names -------------------------------------------------------- */

static pb_result make_channel_names(bake *b, pb_error *err)
{
    static const char *const suffix[4] = {"r", "g", "b", "a"};
    b->channel_names = pb_calloc_array(b->var_count, sizeof *b->channel_names);
    if (!b->channel_names)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    for (size_t v = 0; v < b->var_count; v++) {
        const pb_scene_variable *var = &b->scene->variables[v];
        if (strlen(var->name) + 4 > PB_TEXTURE_MAX_CHANNEL_NAME)
            return pb_error_set(err, PB_ERR_LIMIT, NULL, 0,
                                "bake: variable name '%s' is too long for texture channel names "
                                "(at most %d characters)",
                                var->name, PB_TEXTURE_MAX_CHANNEL_NAME - 4);
        char **names = pb_calloc_array(var->channels + 1, sizeof *names);
        if (!names)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        b->channel_names[v] = names;
        for (uint32_t c = 0; c < var->channels; c++)
            names[c] = var->channels == 1 ? dup_string(var->name)
                                          : format_string("%s.%s", var->name, suffix[c]);
        names[var->channels] = format_string("%s.cov", var->name);
        for (uint32_t c = 0; c <= var->channels; c++)
            if (!names[c])
                return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    return PB_OK;
}

/* ---- files ---------------------------------------------------------------- */

static pb_bake_file *add_file(bake *b, pb_error *err)
{
    if (b->file_count == b->file_capacity) {
        size_t cap = b->file_capacity ? b->file_capacity * 2 : 16;
        pb_bake_file *f = pb_realloc_array(b->files, cap, sizeof *f);
        if (!f) {
            pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory (file list)");
            return NULL;
        }
        b->files = f;
        b->file_capacity = cap;
    }
    pb_bake_file *f = &b->files[b->file_count++];
    memset(f, 0, sizeof *f);
    return f;
}

/* Expands the per-quad pattern. */
static char *expand_pattern(const bake *b, const char *subdiv, const char *var, uint32_t face,
                            uint32_t quad, uint32_t ptex, pb_error *err)
{
    char out[2048];
    size_t n = 0;
    const char *p = b->o.pattern;
    while (*p) {
        char piece[160];
        const char *add = piece;
        if (*p == '{') {
            const char *end = strchr(p, '}');
            size_t len = end ? (size_t)(end - p - 1) : 0;
            if (!end) {
                pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                             "bake: pattern '%s': unterminated '{'", b->o.pattern);
                return NULL;
            }
            if (len == 6 && !strncmp(p + 1, "subdiv", 6))
                add = subdiv;
            else if (len == 3 && !strncmp(p + 1, "var", 3))
                add = var;
            else if (len == 4 && !strncmp(p + 1, "face", 4))
                snprintf(piece, sizeof piece, "%u", (unsigned)face);
            else if (len == 4 && !strncmp(p + 1, "quad", 4))
                snprintf(piece, sizeof piece, "%u", (unsigned)quad);
            else if (len == 4 && !strncmp(p + 1, "ptex", 4))
                snprintf(piece, sizeof piece, "%u", (unsigned)ptex);
            else if (len == 3 && !strncmp(p + 1, "ext", 3))
                add = b->ext;
            else {
                pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                             "bake: pattern '%s': unknown placeholder '{%.*s}' (known: {subdiv} "
                             "{var} {face} {quad} {ptex} {ext})",
                             b->o.pattern, (int)len, p + 1);
                return NULL;
            }
            p = end + 1;
        } else {
            piece[0] = *p++;
            piece[1] = '\0';
        }
        size_t len = strlen(add);
        if (n + len + 1 > sizeof out) {
            pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                         "bake: pattern gives a too long name");
            return NULL;
        }
        memcpy(out + n, add, len);
        n += len;
    }
    out[n] = '\0';
    /* relative, no empty or ".." components, not the manifest */
    int bad = n == 0 || out[0] == '/' || out[n - 1] == '/' || strcmp(out, "manifest.json") == 0;
    for (const char *c = out; !bad && *c;) {
        const char *e = strchr(c, '/');
        size_t len = e ? (size_t)(e - c) : strlen(c);
        if (len == 0 || (len == 2 && c[0] == '.' && c[1] == '.') || (len == 1 && c[0] == '.'))
            bad = 1;
        c = e ? e + 1 : c + len;
    }
    if (bad) {
        pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                     "bake: pattern '%s' gives '%s': names must be relative paths without "
                     "'.', '..' or empty components",
                     b->o.pattern, out);
        return NULL;
    }
    return dup_string(out);
}

static int compare_paths(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static pb_result plan_files(bake *b, pb_error *err)
{
    for (size_t s = 0; s < b->sub_count; s++) {
        bake_subdiv *bs = &b->subs[s];
        if (b->o.layout == PB_BAKE_LAYOUT_ATLAS) {
            for (size_t g = 0; g < bs->group_count; g++) {
                bake_group *gr = &bs->groups[g];
                for (size_t v = 0; v < b->var_count; v++) {
                    pb_bake_file *f = add_file(b, err);
                    if (!f)
                        return PB_ERR_NO_MEMORY;
                    f->path = format_string("%s/%s.k%u.%s", bs->sd->name,
                                            b->scene->variables[v].name, (unsigned)gr->k, b->ext);
                    if (!f->path)
                        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
                    f->subdiv = s;
                    f->variable = v;
                    f->k = gr->k;
                    f->group = g;
                    f->ptex = UINT32_MAX;
                    f->quad_count = gr->count;
                    f->cols = gr->cols;
                    f->rows = gr->rows;
                    gr->file_index[v] = b->file_count - 1;
                }
            }
        } else {
            bs->quad_files = pb_calloc_array(bs->quad_count * b->var_count, sizeof(size_t));
            if (!bs->quad_files)
                return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
            for (size_t q = 0; q < bs->quad_count; q++) {
                const bake_quad *bq = &bs->quads[q];
                for (size_t v = 0; v < b->var_count; v++) {
                    if (bq->k < 0) {
                        bs->quad_files[q * b->var_count + v] = SIZE_MAX;
                        continue;
                    }
                    pb_bake_file *f = add_file(b, err);
                    if (!f)
                        return PB_ERR_NO_MEMORY;
                    f->path = expand_pattern(b, bs->sd->name, b->scene->variables[v].name, bq->face,
                                             bq->quad, (uint32_t)q, err);
                    if (!f->path)
                        return err ? err->code : PB_ERR_INVALID_ARGUMENT;
                    f->subdiv = s;
                    f->variable = v;
                    f->k = (uint32_t)bq->k;
                    f->group = (uint32_t)bs->group_of_k[bq->k];
                    f->ptex = (uint32_t)q;
                    f->quad_count = 1;
                    f->cols = f->rows = 1;
                    bs->quad_files[q * b->var_count + v] = b->file_count - 1;
                }
            }
        }
    }
    /* every file distinct (a pattern without {var}, say) */
    char **sorted = pb_calloc_array(b->file_count ? b->file_count : 1, sizeof *sorted);
    if (!sorted)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    for (size_t i = 0; i < b->file_count; i++)
        sorted[i] = b->files[i].path;
    qsort(sorted, b->file_count, sizeof *sorted, compare_paths);
    pb_result r = PB_OK;
    for (size_t i = 1; i < b->file_count; i++)
        if (strcmp(sorted[i - 1], sorted[i]) == 0) {
            r = pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                             "bake: pattern '%s' gives the same file '%s' twice (add {var}, "
                             "{subdiv}, {face} and {quad} or {ptex})",
                             b->o.pattern, sorted[i]);
            break;
        }
    free(sorted);
    if (r != PB_OK)
        return r;
    /* level sizes */
    for (size_t i = 0; i < b->file_count; i++) {
        pb_bake_file *f = &b->files[i];
        f->level_count = f->k + 1;
        for (uint32_t l = 0; l <= f->k; l++) {
            uint32_t bsz = block_size(f->k - l, b->o.sample);
            f->level_sizes[l].width = f->cols * bsz;
            f->level_sizes[l].height = f->rows * bsz;
        }
    }
    return PB_OK;
}

/* Writes file `f` (levels[l] = file level or image l, finest first) with
 * its description and self-describing metadata. */
static pb_result write_file(bake *b, const pb_bake_file *f, const float *const *levels,
                            pb_error *err)
{
    const bake_subdiv *bs = &b->subs[f->subdiv];
    const pb_scene_variable *var = &b->scene->variables[f->variable];
    /* the file's own quad table: [[ptex, face, quad, col, row], ...] */
    size_t cap = 64 + (size_t)f->quad_count * 64, n = 0;
    char *table = malloc(cap);
    if (!table)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    n += (size_t)snprintf(table + n, cap - n, "[");
    int first = 1;
    /* a per-quad file lists its own quad only (no scan of the subdiv) */
    const size_t q_begin = f->ptex != UINT32_MAX ? f->ptex : 0;
    const size_t q_end = f->ptex != UINT32_MAX ? (size_t)f->ptex + 1 : bs->quad_count;
    for (size_t q = q_begin; q < q_end; q++) {
        const bake_quad *bq = &bs->quads[q];
        if (bq->k != (int32_t)f->k)
            continue;
        uint32_t col = f->ptex != UINT32_MAX ? 0 : bq->slot % f->cols;
        uint32_t row = f->ptex != UINT32_MAX ? 0 : bq->slot / f->cols;
        n += (size_t)snprintf(table + n, cap - n, "%s[%u,%u,%u,%u,%u]", first ? "" : ",",
                              (unsigned)q, (unsigned)bq->face, (unsigned)bq->quad, (unsigned)col,
                              (unsigned)row);
        first = 0;
    }
    snprintf(table + n, cap - n, "]");
    const char *sample = b->o.sample == PB_SAMPLE_VERTICES ? "vertices" : "centers";
    const pb_texture_meta meta[] = {
        {"bake_version", PB_TEXTURE_META_INT, NULL, PB_BAKE_MANIFEST_VERSION},
        {"subdiv", PB_TEXTURE_META_STRING, bs->sd->name, 0},
        {"variable", PB_TEXTURE_META_STRING, var->name, 0},
        {"sample", PB_TEXTURE_META_STRING, sample, 0},
        {"layout", PB_TEXTURE_META_STRING,
         b->o.layout == PB_BAKE_LAYOUT_ATLAS ? "atlas" : "perquad", 0},
        {"K", PB_TEXTURE_META_INT, NULL, (int32_t)f->k},
        {"quad_levels", PB_TEXTURE_META_INT, NULL, (int32_t)f->k + 1},
        {"quad_count", PB_TEXTURE_META_INT, NULL, (int32_t)f->quad_count},
        {"cols", PB_TEXTURE_META_INT, NULL, (int32_t)f->cols},
        {"rows", PB_TEXTURE_META_INT, NULL, (int32_t)f->rows},
        {"quads", PB_TEXTURE_META_STRING, table, 0},
    };
    /* "layout" is a reserved key of the texture layer: store ours as bake_layout */
    pb_texture_meta meta_fixed[sizeof meta / sizeof meta[0]];
    memcpy(meta_fixed, meta, sizeof meta);
    meta_fixed[4].key = "bake_layout";
    pb_texture_desc desc;
    memset(&desc, 0, sizeof desc);
    desc.format = b->o.format;
    desc.data = b->store_data;
    desc.compression = b->o.compression;
    desc.zip_level = b->o.zip_level;
    desc.flags = PB_TEXTURE_WRITE_NO_SYNC; /* one syncfs() before the swap: see sync_tree() */
    desc.channel_count = var->channels + 1;
    desc.channel_names = (const char *const *)b->channel_names[f->variable];
    desc.meta = meta_fixed;
    desc.meta_count = sizeof meta_fixed / sizeof meta_fixed[0];
    desc.level_count = f->level_count;
    if (b->o.sample == PB_SAMPLE_CENTERS) {
        desc.layout = PB_TEXTURE_LAYOUT_MIPMAP;
        desc.width = f->level_sizes[0].width;
        desc.height = f->level_sizes[0].height;
    } else {
        desc.layout = PB_TEXTURE_LAYOUT_SUBIMAGES;
        desc.image_sizes = f->level_sizes;
    }
    char *path = format_string("%s/%s", b->tmp_dir, f->path);
    if (!path) {
        free(table);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    pb_result r = pb_texture_write(path, &desc, levels, err);
    free(path);
    free(table);
    return r;
}

/* ---- setup: hashes -------------------------------------------------------- */

static pb_result hash_inputs(bake *b, pb_error *err)
{
    const size_t V = b->var_count;
    b->settings_hash = pb_bake_hash_settings(b->scene, b->o.sample, b->o.data);
    for (size_t s = 0; s < b->sub_count; s++) {
        bake_subdiv *bs = &b->subs[s];
        bs->mesh_hash = pb_bake_hash_mesh(bs->sd->subdiv);
        bs->pair_count = pb_scene_view_pair_count(b->scene, s);
        bs->pair_hashes = pb_calloc_array(bs->pair_count ? bs->pair_count : 1, sizeof(uint64_t));
        bs->image_hashes = pb_calloc_array((bs->pair_count * V) + 1, sizeof(uint64_t));
        if (!bs->pair_hashes || !bs->image_hashes)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        size_t pair = 0;
        for (size_t p = 0; p < bs->sd->pose_count; p++) {
            const pb_scene_pose *pose = &bs->sd->poses[p];
            for (size_t vi = 0; vi < pose->view_count; vi++, pair++) {
                const pb_scene_view *view = &pose->views[vi];
                uint64_t *ih = bs->image_hashes + pair * V;
                for (size_t v = 0; v < V; v++)
                    ih[v] = pb_bake_hash_image(view->paint ? view->paint[v] : NULL);
                bs->pair_hashes[pair] = pb_bake_hash_pair(pose, view, V, ih);
            }
        }
    }
    return PB_OK;
}

/* ---- rates ---------------------------------------------------------------- */

static void *rates_thread(void *arg)
{
    bake_thread *t = arg;
    bake *b = t->b;
    pb_error err;
    pb_error_clear(&err);
    pb_dice_workspace *ws = NULL;
    pb_bake_probe probe;
    memset(&probe, 0, sizeof probe);
    pb_result r = pb_dice_workspace_create(&ws, &err);
    if (r == PB_OK)
        r = pb_bake_probe_init(&probe, b->o.probe_rate, &err);
    if (r != PB_OK)
        bake_fail(b, r, &err);
    while (r == PB_OK && !atomic_load(&b->failed)) {
        size_t i = atomic_fetch_add(&b->next, 1);
        if (i >= b->work_count)
            break;
        const bake_work *w = &b->work[i];
        bake_subdiv *bs = &b->subs[w->subdiv];
        bake_quad *bq = &bs->quads[w->ptex];
        double extent = 0.0;
        uint64_t seen = 0;
        uint32_t seen_count = 0;
        r = pb_bake_probe_quad(b->scene, w->subdiv, w->ptex, &probe, ws, bs->pair_hashes, &extent,
                               &seen, &seen_count, &err);
        if (r != PB_OK) {
            pb_error_set_where(&err, "subdiv '%s', ptex face %u", bs->sd->name, (unsigned)w->ptex);
            bake_fail(b, r, &err);
            break;
        }
        uint32_t k = seen_count ? pb_bake_level_for_extent(extent, b->o.max_resolution) : 0;
        bq->k = (int32_t)k;
        bq->seen = seen_count;
        uint64_t h = pb_bake_hash_u64(b->settings_hash, bs->mesh_hash);
        h = pb_bake_hash_u64(h, k);
        h = pb_bake_hash_u64(h, w->ptex);
        h = pb_bake_hash_u64(h, seen);
        bq->hash = h;
    }
    pb_bake_probe_free(&probe);
    pb_dice_workspace_destroy(ws);
    worker_done(b);
    return NULL;
}

static pb_result plan_quads(bake *b, pb_error *err)
{
    size_t total = 0;
    for (size_t s = 0; s < b->sub_count; s++) {
        bake_subdiv *bs = &b->subs[s];
        const pb_subdiv *base = bs->sd->subdiv;
        bs->quad_count = pb_subdiv_quad_count(base);
        bs->quads = pb_calloc_array(bs->quad_count ? bs->quad_count : 1, sizeof *bs->quads);
        if (!bs->quads)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        for (size_t q = 0; q < bs->quad_count; q++) {
            bake_quad *bq = &bs->quads[q];
            pb_result r = pb_subdiv_ptex_quad(base, (uint32_t)q, &bq->face, &bq->quad, err);
            if (r != PB_OK)
                return r;
            bq->k = pb_subdiv_ptex_has_surface(base, (uint32_t)q) ? 0 : -1;
            if (bq->k < 0)
                b->stats.hole_count++;
            else
                total++;
        }
        b->stats.quad_count += bs->quad_count;
    }
    b->work = pb_calloc_array(total ? total : 1, sizeof *b->work);
    if (!b->work)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    b->work_count = 0;
    for (size_t s = 0; s < b->sub_count; s++)
        for (size_t q = 0; q < b->subs[s].quad_count; q++)
            if (b->subs[s].quads[q].k >= 0)
                b->work[b->work_count++] = (bake_work){(uint32_t)s, (uint32_t)q};
    return PB_OK;
}

static pb_result plan_groups(bake *b, pb_error *err)
{
    for (size_t s = 0; s < b->sub_count; s++) {
        bake_subdiv *bs = &b->subs[s];
        uint32_t count[PB_BAKE_MAX_K + 1] = {0};
        for (size_t q = 0; q < bs->quad_count; q++)
            if (bs->quads[q].k >= 0)
                bs->quads[q].slot = count[bs->quads[q].k]++;
        bs->group_count = 0;
        for (uint32_t k = 0; k <= PB_BAKE_MAX_K; k++) {
            bs->group_of_k[k] = -1;
            if (!count[k])
                continue;
            bake_group *g = &bs->groups[bs->group_count];
            bs->group_of_k[k] = (int)bs->group_count++;
            g->k = k;
            g->count = count[k];
            atomic_store(&g->remaining, count[k]);
            atomic_store(&g->complete, 0);
            uint32_t cols = 1;
            while ((uint64_t)cols * cols < count[k])
                cols++;
            g->cols = cols;
            g->rows = (count[k] + cols - 1) / cols;
            g->file_index = pb_calloc_array(b->var_count, sizeof(size_t));
            if (!g->file_index)
                return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
            /* the atlas texture must stay within the texture layer's limits */
            uint64_t w = (uint64_t)cols * block_size(k, b->o.sample);
            uint64_t h = (uint64_t)g->rows * block_size(k, b->o.sample);
            if (w > (1u << 17) || h > (1u << 17))
                return pb_error_set(err, PB_ERR_LIMIT, NULL, 0,
                                    "bake: the atlas of subdiv '%s' at K=%u would be %llux%llu "
                                    "texels (over 131072): lower --max-res or use --layout "
                                    "perquad",
                                    bs->sd->name, (unsigned)k, (unsigned long long)w,
                                    (unsigned long long)h);
        }
    }
    return PB_OK;
}

/* A shard keeps the quads of its own set (pb_bake_shard_split over every
 * quad of the bake) and leaves the others out as holes are: they get no
 * slot, no file and a hole's manifest row. */
static pb_result select_shard(bake *b, pb_error *err)
{
    if (b->o.shard_count == 0)
        return PB_OK;
    uint64_t *costs = pb_calloc_array(b->work_count ? b->work_count : 1, sizeof *costs);
    uint32_t *shard = pb_calloc_array(b->work_count ? b->work_count : 1, sizeof *shard);
    pb_result r = costs && shard ? PB_OK
                                 : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0,
                                                "bake: out of memory (shards)");
    for (size_t i = 0; r == PB_OK && i < b->work_count; i++) {
        const bake_quad *bq = &b->subs[b->work[i].subdiv].quads[b->work[i].ptex];
        costs[i] = pb_bake_shard_cost((uint32_t)bq->k, b->o.sample, bq->seen);
        b->total_cost += costs[i];
    }
    if (r == PB_OK)
        r = pb_bake_shard_split(costs, b->work_count, b->o.shard_count, shard, err);
    size_t kept = 0;
    for (size_t i = 0; r == PB_OK && i < b->work_count; i++) {
        bake_quad *bq = &b->subs[b->work[i].subdiv].quads[b->work[i].ptex];
        if (shard[i] == b->o.shard_index) {
            b->shard_cost += costs[i];
            b->work[kept++] = b->work[i];
        } else {
            bq->k = -1;
            b->stats.quads_other_shards++;
        }
    }
    if (r == PB_OK)
        b->work_count = kept;
    free(costs);
    free(shard);
    return r;
}

/* The shard file: what a merge checks the shards against each other with. */
static pb_result write_shard_file(bake *b, pb_error *err)
{
    const char **names = pb_calloc_array(b->sub_count + 1, sizeof *names);
    uint32_t **ptex = pb_calloc_array(b->sub_count + 1, sizeof *ptex);
    size_t *counts = pb_calloc_array(b->sub_count + 1, sizeof *counts);
    char *path = format_string("%s/%s", b->tmp_dir, PB_BAKE_SHARD_FILE);
    pb_result r = names && ptex && counts && path
                      ? PB_OK
                      : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    uint64_t scene_hash = b->settings_hash;
    size_t quads = 0;
    for (size_t s = 0; r == PB_OK && s < b->sub_count; s++) {
        const bake_subdiv *bs = &b->subs[s];
        names[s] = bs->sd->name;
        scene_hash = pb_bake_hash_u64(scene_hash, bs->mesh_hash);
        for (size_t p = 0; p < bs->pair_count; p++)
            scene_hash = pb_bake_hash_u64(scene_hash, bs->pair_hashes[p]);
        ptex[s] = pb_calloc_array(bs->quad_count ? bs->quad_count : 1, sizeof **ptex);
        if (!ptex[s]) {
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
            break;
        }
        for (size_t q = 0; q < bs->quad_count; q++)
            if (bs->quads[q].k >= 0)
                ptex[s][counts[s]++] = (uint32_t)q;
        quads += counts[s];
    }
    if (r == PB_OK) {
        pb_bake_shard_desc d;
        memset(&d, 0, sizeof d);
        d.scene_path = b->scene->path;
        d.scene_hash = scene_hash;
        d.options = &b->o;
        d.stored_data = b->store_data;
        d.cost = b->shard_cost;
        d.total_cost = b->total_cost;
        d.quad_count = quads;
        d.total_quads = quads + b->stats.quads_other_shards;
        d.subdiv_count = b->sub_count;
        d.subdiv_names = names;
        d.ptex = (const uint32_t *const *)ptex;
        d.ptex_counts = counts;
        r = pb_bake_shard_write(path, &d, err);
    }
    for (size_t s = 0; ptex && s < b->sub_count; s++)
        free(ptex[s]);
    free(ptex);
    free(names);
    free(counts);
    free(path);
    return r;
}

/* Atlas level buffers, filled with the default and coverage 0 (empty slots). */
static pb_result alloc_levels(bake *b, pb_error *err)
{
    if (b->o.layout != PB_BAKE_LAYOUT_ATLAS)
        return PB_OK;
    for (size_t s = 0; s < b->sub_count; s++) {
        bake_subdiv *bs = &b->subs[s];
        for (size_t g = 0; g < bs->group_count; g++) {
            bake_group *gr = &bs->groups[g];
            gr->levels = pb_calloc_array(b->var_count * (gr->k + 1), sizeof(float *));
            if (!gr->levels)
                return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
            for (size_t v = 0; v < b->var_count; v++) {
                const pb_scene_variable *var = &b->scene->variables[v];
                const uint32_t stride = var->channels + 1;
                for (uint32_t j = 0; j <= gr->k; j++) {
                    size_t bsz = block_size(j, b->o.sample), texels, values;
                    if (!pb_mul_size((size_t)gr->cols * bsz, (size_t)gr->rows * bsz, &texels) ||
                        !pb_mul_size(texels, stride, &values))
                        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0,
                                            "bake: atlas level too large");
                    float *L = pb_realloc_array(NULL, values, sizeof(float));
                    if (!L)
                        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0,
                                            "bake: out of memory (atlas of subdiv '%s', K=%u, "
                                            "%zu values)",
                                            bs->sd->name, (unsigned)gr->k, values);
                    /* every quad slot is overwritten; the empty ones get the
                     * default with coverage 0 */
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
                    gr->levels[v * (gr->k + 1) + j] = L;
                }
            }
        }
    }
    return PB_OK;
}

/* ---- per-quad scratch ----------------------------------------------------- */

/* Holds all levels of all variables of one quad: [v][j] blocks of
 * block_size(j)^2 * (C_v + 1) floats. */
typedef struct quad_scratch {
    float *data;
    size_t *offset; /* [v * (maxk + 1) + j] */
    uint32_t maxk;
} quad_scratch;

static pb_result scratch_init(const bake *b, quad_scratch *qs, uint32_t maxk, pb_error *err)
{
    qs->maxk = maxk;
    qs->data = NULL;
    qs->offset = pb_calloc_array(b->var_count * (maxk + 1), sizeof(size_t));
    if (!qs->offset)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    size_t total = 0;
    for (size_t v = 0; v < b->var_count; v++)
        for (uint32_t j = 0; j <= maxk; j++) {
            size_t bsz = block_size(j, b->o.sample);
            qs->offset[v * (maxk + 1) + j] = total;
            total += bsz * bsz * (b->scene->variables[v].channels + 1);
        }
    qs->data = pb_calloc_array(total ? total : 1, sizeof(float));
    if (!qs->data) {
        free(qs->offset);
        qs->offset = NULL;
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory (quad scratch)");
    }
    return PB_OK;
}

static void scratch_free(quad_scratch *qs)
{
    free(qs->data);
    free(qs->offset);
    qs->data = NULL;
    qs->offset = NULL;
}

static float *scratch_block(quad_scratch *qs, size_t v, uint32_t j)
{
    return qs->data + qs->offset[v * (qs->maxk + 1) + j];
}

static uint32_t max_k(const bake *b)
{
    uint32_t m = 0;
    for (size_t s = 0; s < b->sub_count; s++)
        for (size_t g = 0; g < b->subs[s].group_count; g++)
            if (b->subs[s].groups[g].k > m)
                m = b->subs[s].groups[g].k;
    return m;
}

/* Atlas files are tasks: once a K group has all its quads stored, each of
 * its files (one per variable) can be written by any thread, which then
 * frees that variable's levels.  Workers take one ready file between two
 * quads, and all remaining ones once the quads run out, so files are
 * compressed while other threads shade, and the files of the last group
 * are written in parallel too.  Writes at most `max` files; *wrote says how
 * many. */
static pb_result write_ready_files(bake *b, size_t max, double *write_seconds, size_t *wrote,
                                   pb_error *err)
{
    *wrote = 0;
    if (b->o.layout != PB_BAKE_LAYOUT_ATLAS)
        return PB_OK;
    for (size_t i = 0; i < b->file_count && *wrote < max; i++) {
        const pb_bake_file *f = &b->files[i];
        bake_group *g = &b->subs[f->subdiv].groups[f->group];
        if (!atomic_load(&g->complete) || atomic_load(&b->file_claimed[i]) ||
            atomic_exchange(&b->file_claimed[i], 1))
            continue;
        const double t0 = now_seconds();
        const float *levels[PB_BAKE_MAX_K + 1];
        float **own = g->levels + f->variable * (g->k + 1);
        for (uint32_t l = 0; l <= g->k; l++)
            levels[l] = own[g->k - l];
        pb_result r = write_file(b, f, levels, err);
        for (uint32_t j = 0; j <= g->k; j++) {
            free(own[j]);
            own[j] = NULL;
        }
        *write_seconds += now_seconds() - t0;
        if (r != PB_OK)
            return r;
        atomic_fetch_add(&b->files_written, 1);
        (*wrote)++;
    }
    return PB_OK;
}

/* Copies quad q's levels from the scratch into the atlas (marking its group
 * complete with the last one), or writes its per-quad files. */
static pb_result store_quad(bake *b, size_t s, size_t q, quad_scratch *qs, double *write_seconds,
                            pb_error *err)
{
    bake_subdiv *bs = &b->subs[s];
    const bake_quad *bq = &bs->quads[q];
    const uint32_t k = (uint32_t)bq->k;
    if (b->o.layout == PB_BAKE_LAYOUT_ATLAS) {
        bake_group *g = &bs->groups[bs->group_of_k[k]];
        uint32_t col = bq->slot % g->cols, row = bq->slot / g->cols;
        for (size_t v = 0; v < b->var_count; v++) {
            const size_t stride = b->scene->variables[v].channels + 1;
            for (uint32_t j = 0; j <= k; j++) {
                const size_t bsz = block_size(j, b->o.sample), width = g->cols * bsz;
                float *L = g->levels[v * (k + 1) + j];
                const float *src = scratch_block(qs, v, j);
                for (size_t y = 0; y < bsz; y++)
                    memcpy(L + ((row * bsz + y) * width + col * bsz) * stride,
                           src + y * bsz * stride, bsz * stride * sizeof(float));
            }
        }
        if (atomic_fetch_sub(&g->remaining, 1) == 1)
            atomic_store(&g->complete, 1);
        return PB_OK;
    }
    const double t0 = now_seconds();
    pb_result r = PB_OK;
    for (size_t v = 0; v < b->var_count && r == PB_OK; v++) {
        const float *levels[PB_BAKE_MAX_K + 1];
        for (uint32_t l = 0; l <= k; l++)
            levels[l] = scratch_block(qs, v, k - l);
        r = write_file(b, &b->files[bs->quad_files[q * b->var_count + v]], levels, err);
    }
    *write_seconds += now_seconds() - t0;
    return r;
}

/* ---- shading -------------------------------------------------------------- */

static void *shade_thread(void *arg)
{
    bake_thread *t = arg;
    bake *b = t->b;
    pb_error err;
    pb_error_clear(&err);
    pb_shader_workspace *ws = NULL;
    quad_scratch qs;
    memset(&qs, 0, sizeof qs);
    pb_result r = pb_shader_workspace_create(b->shader, &ws, &err);
    if (r == PB_OK)
        r = scratch_init(b, &qs, max_k(b), &err);
    if (r != PB_OK)
        bake_fail(b, r, &err);
    while (r == PB_OK && !atomic_load(&b->failed)) {
        size_t i = atomic_fetch_add(&b->next, 1);
        if (i >= b->work_count)
            break;
        const bake_work *w = &b->work[i];
        const bake_quad *bq = &b->subs[w->subdiv].quads[w->ptex];
        uint64_t points = 0;
        for (uint32_t j = 0; j <= (uint32_t)bq->k && r == PB_OK; j++) {
            for (size_t v = 0; v < b->var_count; v++) {
                double t0 = now_seconds(), c0 = cpu_seconds(CLOCK_THREAD_CPUTIME_ID);
                r = pb_shader_shade_grid(b->shader, w->subdiv, w->ptex, 1u << j, b->o.sample, v, ws,
                                         scratch_block(&qs, v, j), &err);
                t->shade_seconds += now_seconds() - t0;
                t->shade_cpu_seconds += cpu_seconds(CLOCK_THREAD_CPUTIME_ID) - c0;
                if (r != PB_OK)
                    break;
                points += pb_grid_point_count(1u << j, b->o.sample);
            }
        }
        if (r == PB_OK)
            r = store_quad(b, w->subdiv, w->ptex, &qs, &t->write_seconds, &err);
        if (r != PB_OK) {
            pb_error_set_where(&err, "subdiv '%s', ptex face %u", b->subs[w->subdiv].sd->name,
                               (unsigned)w->ptex);
            bake_fail(b, r, &err);
            break;
        }
        atomic_fetch_add(&b->micropolygons, points);
        atomic_fetch_add(&b->quads_done, 1);
        size_t wrote = 0;
        r = write_ready_files(b, 1, &t->write_seconds, &wrote, &err);
        if (r != PB_OK)
            bake_fail(b, r, &err);
    }
    /* the quads ran out: help write the files still to write */
    while (r == PB_OK && !atomic_load(&b->failed) && b->o.layout == PB_BAKE_LAYOUT_ATLAS &&
           atomic_load(&b->files_written) < b->file_count) {
        size_t wrote = 0;
        r = write_ready_files(b, 1, &t->write_seconds, &wrote, &err);
        if (r != PB_OK) {
            bake_fail(b, r, &err);
            break;
        }
        if (!wrote) { /* a group's last quad is still being shaded elsewhere */
            struct timespec ts_sleep = {0, 1000 * 1000};
            nanosleep(&ts_sleep, NULL);
        }
    }
    scratch_free(&qs);
    pb_shader_workspace_destroy(ws);
    worker_done(b);
    return NULL;
}

/* Writes ready atlas files only: when every quad was reused (a merge), the
 * files are compressed in parallel as a shading bake's are. */
static void *write_thread(void *arg)
{
    bake_thread *t = arg;
    bake *b = t->b;
    pb_error err;
    pb_error_clear(&err);
    size_t wrote = 1;
    while (wrote && !atomic_load(&b->failed)) {
        pb_result r = write_ready_files(b, 1, &t->write_seconds, &wrote, &err);
        if (r != PB_OK) {
            bake_fail(b, r, &err);
            break;
        }
    }
    worker_done(b);
    return NULL;
}

static int compare_work(const void *pa, const void *pb_, void *ctx)
{
    const bake *b = ctx;
    const bake_work *x = pa, *y = pb_;
    int kx = b->subs[x->subdiv].quads[x->ptex].k, ky = b->subs[y->subdiv].quads[y->ptex].k;
    if (kx != ky)
        return kx > ky ? -1 : 1;
    if (x->subdiv != y->subdiv)
        return x->subdiv < y->subdiv ? -1 : 1;
    return x->ptex < y->ptex ? -1 : x->ptex > y->ptex;
}

/* ---- incremental reuse ---------------------------------------------------- */

typedef struct old_file_cache {
    size_t index; /* of the old file open, SIZE_MAX for none */
    pb_texture *tex;
    float *levels[PB_BAKE_MAX_K + 1];
    uint32_t widths[PB_BAKE_MAX_K + 1], heights[PB_BAKE_MAX_K + 1];
} old_file_cache;

static void cache_reset(old_file_cache *c)
{
    for (uint32_t l = 0; l <= PB_BAKE_MAX_K; l++) {
        free(c->levels[l]);
        c->levels[l] = NULL;
    }
    pb_texture_close(c->tex);
    c->tex = NULL;
    c->index = SIZE_MAX;
}

/* Reads the block of rate 2^j of an old quad into dst; 0 on any failure
 * (the quad is then shaded instead). */
static int read_old_block(bake *b, const char *dir, const pb_bake_manifest *old, old_file_cache *c,
                          size_t file_index, uint32_t k, uint32_t col, uint32_t row, uint32_t j,
                          uint32_t stride, float *dst)
{
    if (file_index >= old->file_count)
        return 0;
    if (c->index != file_index) {
        cache_reset(c);
        char *path = format_string("%s/%s", dir, old->files[file_index].path);
        if (!path)
            return 0;
        pb_result r = pb_texture_open(path, NULL, &c->tex, NULL);
        free(path);
        if (r != PB_OK)
            return 0;
        c->index = file_index;
    }
    const pb_texture_info *info = pb_texture_get_info(c->tex);
    uint32_t l = k - j;
    if (info->channel_count != stride || l >= info->supplied_level_count || l > PB_BAKE_MAX_K)
        return 0;
    if (!c->levels[l]) {
        size_t n;
        if (!pb_mul_size((size_t)info->levels[l].width * info->levels[l].height, stride, &n))
            return 0;
        c->levels[l] = pb_calloc_array(n ? n : 1, sizeof(float));
        if (!c->levels[l] || pb_texture_read_level(c->tex, l, c->levels[l], n, NULL) != PB_OK) {
            free(c->levels[l]);
            c->levels[l] = NULL;
            return 0;
        }
        c->widths[l] = info->levels[l].width;
        c->heights[l] = info->levels[l].height;
    }
    const size_t bsz = block_size(j, b->o.sample);
    if ((size_t)(col + 1) * bsz > c->widths[l] || (size_t)(row + 1) * bsz > c->heights[l])
        return 0;
    for (size_t y = 0; y < bsz; y++)
        memcpy(dst + y * bsz * stride,
               c->levels[l] + ((row * bsz + y) * c->widths[l] + col * bsz) * stride,
               bsz * stride * sizeof(float));
    return 1;
}

/* Copies every quad whose hash matches the old manifest; removes them from
 * the work list.  Quads that cannot be read back are shaded. */
static pb_result reuse_quads(bake *b, const char *dir, const pb_bake_manifest *old, pb_error *err)
{
    quad_scratch qs;
    pb_result r = scratch_init(b, &qs, max_k(b), err);
    if (r != PB_OK)
        return r;
    /* one open old file per variable: the work list is sorted by K, so in
     * the common case (same layout) each old atlas is opened once */
    old_file_cache *cache = pb_calloc_array(b->var_count, sizeof *cache);
    if (!cache) {
        scratch_free(&qs);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    for (size_t v = 0; v < b->var_count; v++)
        cache[v].index = SIZE_MAX;
    size_t kept = 0;
    for (size_t i = 0; i < b->work_count && r == PB_OK; i++) {
        r = check_abort(b, err);
        if (r != PB_OK)
            break;
        const bake_work w = b->work[i];
        bake_subdiv *bs = &b->subs[w.subdiv];
        bake_quad *bq = &bs->quads[w.ptex];
        const pb_bake_manifest_quad *oq = pb_bake_manifest_find(old, bs->sd->name, w.ptex);
        int ok = oq && oq->hash == bq->hash && oq->k == bq->k && oq->file_count == b->var_count;
        for (size_t v = 0; ok && v < b->var_count; v++) {
            const uint32_t stride = b->scene->variables[v].channels + 1;
            for (uint32_t j = 0; ok && j <= (uint32_t)bq->k; j++)
                ok = read_old_block(b, dir, old, &cache[v], oq->files[v], (uint32_t)bq->k, oq->col,
                                    oq->row, j, stride, scratch_block(&qs, v, j));
        }
        if (ok) {
            r = store_quad(b, w.subdiv, w.ptex, &qs, &b->file_write_seconds, err);
            if (r != PB_OK)
                break;
            bq->reused = 1;
            b->stats.quads_reused++;
            atomic_fetch_add(&b->quads_done, 1);
        } else {
            b->work[kept++] = w;
        }
    }
    for (size_t v = 0; v < b->var_count; v++)
        cache_reset(&cache[v]);
    free(cache);
    scratch_free(&qs);
    if (r == PB_OK)
        b->work_count = kept;
    return r;
}

/* Reuses quads of every source directory in turn (one manifest in memory at
 * a time).  With PB_BAKE_SOURCES_ONLY (a merge) each source must be a shard
 * of these inputs, and every quad must be found. */
static pb_result reuse_sources(bake *b, pb_error *err)
{
    uint64_t scene_hash = b->settings_hash;
    for (size_t s = 0; s < b->sub_count; s++) {
        scene_hash = pb_bake_hash_u64(scene_hash, b->subs[s].mesh_hash);
        for (size_t p = 0; p < b->subs[s].pair_count; p++)
            scene_hash = pb_bake_hash_u64(scene_hash, b->subs[s].pair_hashes[p]);
    }
    const int only = (b->o.flags & PB_BAKE_SOURCES_ONLY) != 0;
    pb_result r = PB_OK;
    for (size_t i = 0; r == PB_OK && i < b->o.source_count && b->work_count; i++) {
        const char *dir = b->o.source_dirs[i];
        if (only) {
            uint32_t index = 0, count = 0;
            uint64_t hash = 0;
            r = pb_bake_shard_read_hash(dir, &index, &count, &hash, err);
            if (r == PB_OK && hash != scene_hash)
                r = pb_error_set(err, PB_ERR_INVALID_ARGUMENT, dir, 0,
                                 "shard %u of %u was baked from other inputs than the scene "
                                 "'%s' has now (a mesh, camera, paint image or setting changed "
                                 "since): bake the shards again",
                                 (unsigned)index, (unsigned)count, b->scene->path);
            if (r != PB_OK)
                break;
        }
        char *path = format_string("%s/manifest.json", dir);
        pb_bake_manifest *old = NULL;
        pb_error e;
        pb_error_clear(&e);
        if (!path)
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        else if (pb_bake_manifest_read(path, &old, &e) == PB_OK)
            r = reuse_quads(b, dir, old, err);
        else if (only)
            r = pb_error_set(err, e.code, path, e.line, "%s", e.message);
        pb_bake_manifest_destroy(old);
        free(path);
    }
    if (r == PB_OK && only && b->work_count) {
        const bake_work *w = &b->work[0];
        r = pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0,
                         "merge: %zu %s in no shard, or not readable from it (the first: "
                         "subdiv '%s', ptex face %u)",
                         b->work_count, pb_plural(b->work_count, "quad is", "quads are"),
                         b->subs[w->subdiv].sd->name, (unsigned)w->ptex);
    }
    return r;
}

/* ---- the output directory ------------------------------------------------- */

/* PB_OK when `dir` may become the bake: it does not exist, or it is a
 * previous bake or an empty directory.  Otherwise the error says which. */
static pb_result check_output_dir(const char *dir, int *exists, pb_error *err)
{
    struct stat st;
    *exists = 0;
    if (stat(dir, &st) != 0)
        return errno == ENOENT
                   ? PB_OK
                   : pb_error_set(err, PB_ERR_IO, dir, 0, "cannot use as the output directory: %s",
                                  strerror(errno));
    *exists = 1;
    if (!S_ISDIR(st.st_mode))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, dir, 0,
                            "the output path exists and is not a directory: refusing to "
                            "replace it");
    char *manifest = format_string("%s/manifest.json", dir);
    if (!manifest)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    int ok = pb_bake_manifest_is_bake(manifest);
    free(manifest);
    if (ok)
        return PB_OK;
    /* an empty directory */
    DIR *d = opendir(dir);
    if (!d)
        return pb_error_set(err, PB_ERR_IO, dir, 0, "cannot read the output directory: %s",
                            strerror(errno));
    int empty = 1;
    struct dirent *e;
    while (empty && (e = readdir(d)) != NULL)
        if (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0)
            empty = 0;
    closedir(d);
    if (!empty)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, dir, 0,
                            "the output directory is not empty and is not a previous bake (it "
                            "has no paintbake manifest.json): refusing to replace it");
    return PB_OK;
}

/* Creates the marker, the first file of a temporary directory: what
 * remove_stale_dirs() requires before it deletes anything. */
static int write_marker(const char *dir)
{
    char *path = format_string("%s/%s", dir, PB_BAKE_TMP_MARKER);
    if (!path)
        return -1;
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    free(path);
    if (fd < 0)
        return -1;
    static const char text[] = "paintbake bake: temporary directory of a bake in progress; a "
                               "later bake into the same output removes it once its process "
                               "has exited\n";
    ssize_t n = write(fd, text, sizeof text - 1);
    return close(fd) == 0 && n == (ssize_t)(sizeof text - 1) ? 0 : -1;
}

static int has_marker(const char *dir)
{
    struct stat st;
    char *path = format_string("%s/%s", dir, PB_BAKE_TMP_MARKER);
    int ok = path && lstat(path, &st) == 0 && S_ISREG(st.st_mode);
    free(path);
    return ok;
}

/* Removes OUT.tmp-<pid> directories left by killed bakes: only those whose
 * process no longer exists (a live one may be another bake still writing)
 * and that hold our marker (so a user's directory that happens to match
 * the name is never touched).  A pid reused since by an unrelated process
 * keeps its directory until that process exits: a leak, never a loss.
 * Failures are ignored: cleaning up is a courtesy, not the bake's job. */
static void remove_stale_dirs(const bake *b)
{
    const char *slash = strrchr(b->out_dir, '/');
    char *parent =
        slash ? format_string("%.*s", (int)(slash - b->out_dir + 1), b->out_dir) : dup_string(".");
    const char *base = slash ? slash + 1 : b->out_dir;
    DIR *d = parent ? opendir(parent) : NULL;
    const size_t base_len = strlen(base);
    struct dirent *e;
    while (d && (e = readdir(d)) != NULL) {
        const char *name = e->d_name;
        if (strncmp(name, base, base_len) != 0 || strncmp(name + base_len, ".tmp-", 5) != 0)
            continue;
        const char *digits = name + base_len + 5;
        char *end = NULL;
        errno = 0;
        long pid = strtol(digits, &end, 10);
        if (digits[0] < '1' || digits[0] > '9' || *end != '\0' || errno != 0 || pid <= 0 ||
            pid != (long)(pid_t)pid || (pid_t)pid == getpid())
            continue;
        if (kill((pid_t)pid, 0) == 0 || errno != ESRCH)
            continue; /* alive, or not ours to signal (EPERM): maybe still baking */
        char *path = format_string("%s%s%s", parent, slash ? "" : "/", name);
        struct stat st;
        if (path && lstat(path, &st) == 0 && S_ISDIR(st.st_mode) && has_marker(path))
            (void)remove_tree(path);
        free(path);
    }
    if (d)
        closedir(d);
    free(parent);
}

/* Makes the whole temporary tree durable with one syncfs() instead of an
 * fsync per file (per-quad bakes write thousands of files, and fsync was
 * their bottleneck).  Crash safety is unchanged: the rename of the
 * directory is the commit, and it is issued only after syncfs() has
 * returned, so a crash before or during the rename leaves the old OUT (the
 * rename did not reach the disk) and a crash after it finds every file of
 * the new OUT on disk; no file of a visible bake is ever missing data.  The
 * per-file atomic renames inside the temporary directory need no sync of
 * their own: nobody reads that directory before the commit. */
static pb_result sync_tree(const char *dir, pb_error *err)
{
    int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0)
        return pb_error_set(err, PB_ERR_IO, dir, 0, "cannot open to sync: %s", strerror(errno));
    int rc = syncfs(fd);
    int e = errno;
    if (rc == 0) {
        rc = fsync(fd);
        e = errno;
    }
    close(fd);
    if (rc != 0)
        return pb_error_set(err, PB_ERR_IO, dir, 0, "cannot sync the new bake to disk: %s",
                            strerror(e));
    return PB_OK;
}

static void fsync_parent(const char *path)
{
    const char *slash = strrchr(path, '/');
    char *parent = slash ? format_string("%.*s", (int)(slash - path + 1), path) : dup_string(".");
    if (parent)
        fsync_dir(parent);
    free(parent);
}

static pb_result swap_into_place(bake *b, int exists, pb_error *err)
{
    if (exists) {
#ifdef RENAME_EXCHANGE
        if (renameat2(AT_FDCWD, b->tmp_dir, AT_FDCWD, b->out_dir, RENAME_EXCHANGE) == 0) {
            fsync_parent(b->out_dir);
            /* now the old bake: marked, so that a kill during the removal
             * leaves a directory the next bake cleans up */
            (void)write_marker(b->tmp_dir);
            remove_tree(b->tmp_dir);
            return PB_OK;
        }
#endif
        char *old = format_string("%s.old-%ld", b->out_dir, (long)getpid());
        if (!old)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        remove_tree(old);
        if (rename(b->out_dir, old) != 0) {
            pb_error_set(err, PB_ERR_IO, b->out_dir, 0, "cannot move the previous bake aside: %s",
                         strerror(errno));
            free(old);
            return PB_ERR_IO;
        }
        if (rename(b->tmp_dir, b->out_dir) != 0) {
            int e = errno;
            (void)rename(old, b->out_dir);
            free(old);
            return pb_error_set(err, PB_ERR_IO, b->out_dir, 0,
                                "cannot move the new bake into place: %s", strerror(e));
        }
        fsync_parent(b->out_dir);
        remove_tree(old);
        free(old);
        return PB_OK;
    }
    if (rename(b->tmp_dir, b->out_dir) != 0)
        return pb_error_set(err, PB_ERR_IO, b->out_dir, 0,
                            "cannot move the new bake into place: %s", strerror(errno));
    fsync_parent(b->out_dir);
    return PB_OK;
}

/* ---- teardown ------------------------------------------------------------- */

static void bake_free(bake *b)
{
    for (size_t s = 0; s < b->sub_count; s++) {
        bake_subdiv *bs = &b->subs[s];
        for (size_t g = 0; g < bs->group_count; g++) {
            bake_group *gr = &bs->groups[g];
            if (gr->levels)
                for (size_t i = 0; i < b->var_count * (gr->k + 1); i++)
                    free(gr->levels[i]);
            free(gr->levels);
            free(gr->file_index);
        }
        free(bs->quads);
        free(bs->pair_hashes);
        free(bs->image_hashes);
        free(bs->quad_files);
    }
    free(b->subs);
    for (size_t i = 0; i < b->file_count; i++)
        free(b->files[i].path);
    free(b->files);
    if (b->channel_names) {
        for (size_t v = 0; v < b->var_count; v++) {
            if (b->channel_names[v])
                for (uint32_t c = 0; c <= b->scene->variables[v].channels; c++)
                    free(b->channel_names[v][c]);
            free(b->channel_names[v]);
        }
        free(b->channel_names);
    }
    free(b->work);
    free(b->file_claimed);
    free(b->out_dir);
    free(b->tmp_dir);
    pb_shader_destroy(b->shader);
    pthread_mutex_destroy(&b->error_lock);
    pthread_mutex_destroy(&b->done_lock);
    pthread_cond_destroy(&b->done);
}

/* ---- the bake ------------------------------------------------------------- */

static pb_result bake_body(bake *b, int exists, pb_error *err)
{
    const double t_setup = now_seconds();
    report(b, PB_BAKE_STAGE_SETUP);
    pb_result r = make_channel_names(b, err);
    if (r == PB_OK)
        r = hash_inputs(b, err);
    if (r == PB_OK)
        r = plan_quads(b, err);
    if (r != PB_OK)
        return r;
    b->stats.setup_seconds = now_seconds() - t_setup;

    const double t_rates = now_seconds();
    report(b, PB_BAKE_STAGE_RATES);
    r = run_parallel(b, rates_thread, PB_BAKE_STAGE_RATES, err);
    b->stats.rate_seconds = now_seconds() - t_rates;
    if (r == PB_OK)
        r = check_abort(b, err);
    const double t_plan = now_seconds();
    if (r == PB_OK)
        r = select_shard(b, err);
    if (r == PB_OK)
        r = plan_groups(b, err);
    if (r == PB_OK)
        r = plan_files(b, err);
    if (r == PB_OK)
        r = alloc_levels(b, err);
    if (r == PB_OK && !(b->file_claimed = pb_calloc_array(b->file_count + 1, sizeof(atomic_int))))
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    if (r != PB_OK)
        return r;
    for (size_t i = 0; i <= b->file_count; i++)
        atomic_init(&b->file_claimed[i], 0);
    /* per-quad files: their directories, made once here */
    for (size_t i = 0; i < b->file_count; i++) {
        if (i > 0) {
            const char *p = b->files[i].path, *q = b->files[i - 1].path;
            const char *ps = strrchr(p, '/'), *qs = strrchr(q, '/');
            if (ps && qs && ps - p == qs - q && strncmp(p, q, (size_t)(ps - p)) == 0)
                continue;
        }
        char *full = format_string("%s/%s", b->tmp_dir, b->files[i].path);
        int bad = !full || make_parent_dirs(full) != 0;
        free(full);
        if (bad)
            return pb_error_set(err, PB_ERR_IO, b->tmp_dir, 0,
                                "cannot create the directory of '%s': %s", b->files[i].path,
                                strerror(errno));
    }
    /* load balance: largest quads first */
    qsort_r(b->work, b->work_count, sizeof *b->work, compare_work, b);
    b->stats.plan_seconds = now_seconds() - t_plan;

    if (b->o.flags & PB_BAKE_INCREMENTAL) {
        const double t_reuse = now_seconds();
        report(b, PB_BAKE_STAGE_REUSE);
        char *path = format_string("%s/manifest.json", b->out_dir);
        pb_bake_manifest *old = NULL;
        if (path && exists && pb_bake_manifest_read(path, &old, NULL) == PB_OK) {
            r = reuse_quads(b, b->out_dir, old, err);
            pb_bake_manifest_destroy(old);
        }
        free(path);
        if (r != PB_OK)
            return r;
        b->stats.reuse_seconds = now_seconds() - t_reuse;
    }

    if (b->o.source_count) {
        const double t_reuse = now_seconds();
        report(b, PB_BAKE_STAGE_REUSE);
        r = reuse_sources(b, err);
        b->stats.reuse_seconds += now_seconds() - t_reuse;
        if (r != PB_OK)
            return r;
    }
    r = check_abort(b, err);
    if (r != PB_OK)
        return r;
    /* the live shader (its depth maps) only when something is left to shade */
    if (b->work_count > 0) {
        const double t_shader = now_seconds();
        const double c_shader = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID);
        report(b, PB_BAKE_STAGE_SHADER);
        pb_live_options lo;
        memset(&lo, 0, sizeof lo);
        lo.thread_count = b->o.thread_count;
        r = pb_shader_create_live(b->scene, &lo, &b->shader, err);
        if (r != PB_OK)
            return r;
        b->stats.setup_seconds += now_seconds() - t_shader;
        b->stats.setup_cpu_seconds = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID) - c_shader;
    }

    uint64_t total = 0;
    for (size_t i = 0; i < b->work_count; i++) {
        const bake_quad *bq = &b->subs[b->work[i].subdiv].quads[b->work[i].ptex];
        for (uint32_t j = 0; j <= (uint32_t)bq->k; j++)
            total += pb_grid_point_count(1u << j, b->o.sample) * b->var_count;
    }
    b->stats.micropolygons_total = total;
    r = check_abort(b, err);
    if (r != PB_OK)
        return r;
    const double t_shade = now_seconds();
    report(b, PB_BAKE_STAGE_SHADE);
    r = run_parallel(b, b->work_count > 0 ? shade_thread : write_thread, PB_BAKE_STAGE_SHADE, err);
    if (r != PB_OK)
        return r;
    for (;;) { /* files of groups completed by reuse alone, when nothing was shaded */
        size_t wrote = 0;
        r = write_ready_files(b, SIZE_MAX, &b->file_write_seconds, &wrote, err);
        if (r != PB_OK)
            return r;
        if (!wrote)
            break;
    }
    if (b->o.layout == PB_BAKE_LAYOUT_ATLAS && atomic_load(&b->files_written) != b->file_count)
        return pb_error_set(err, PB_ERR_INTERNAL, NULL, 0, "bake: %zu of %zu %s unwritten",
                            b->file_count - atomic_load(&b->files_written), b->file_count,
                            pb_plural(b->file_count, "file", "files"));
    b->stats.quads_shaded = b->work_count;
    b->stats.shade_seconds = now_seconds() - t_shade;
    b->stats.shade_grid_seconds = b->shade_grid_seconds;
    b->stats.shade_grid_cpu_seconds = b->shade_grid_cpu_seconds;

    const double t_write = now_seconds();
    report(b, PB_BAKE_STAGE_WRITE);
    b->stats.file_write_seconds = b->file_write_seconds;
    uint64_t bytes = 0, texels = 0;
    for (size_t i = 0; i < b->file_count; i++) {
        pb_bake_file *f = &b->files[i];
        char *full = format_string("%s/%s", b->tmp_dir, f->path);
        struct stat st;
        if (full && stat(full, &st) == 0)
            f->bytes = (uint64_t)st.st_size;
        free(full);
        bytes += f->bytes;
        for (size_t l = 0; l < f->level_count; l++)
            texels += (uint64_t)f->level_sizes[l].width * f->level_sizes[l].height;
    }
    b->stats.file_count = b->file_count;
    b->stats.texels = texels;

    /* the manifest, last */
    pb_bake_manifest_input in;
    memset(&in, 0, sizeof in);
    in.scene = b->scene;
    pb_bake_options stored = b->o;
    stored.data = b->store_data;
    in.options = &stored;
    in.settings_hash = b->settings_hash;
    in.files = b->files;
    in.file_count = b->file_count;
    in.channel_names = (const char *const *const *)b->channel_names;
    if (b->o.shard_count > 0) {
        r = write_shard_file(b, err);
        if (r != PB_OK)
            return r;
    }
    char *manifest = format_string("%s/manifest.json", b->tmp_dir);
    if (!manifest)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    pb_bake_manifest_writer *mw = NULL;
    r = pb_bake_manifest_begin(manifest, &in, &mw, err);
    for (size_t s = 0; r == PB_OK && s < b->sub_count; s++) {
        const bake_subdiv *bs = &b->subs[s];
        r = pb_bake_manifest_subdiv_begin(mw, bs->sd, bs->quad_count, bs->mesh_hash,
                                          bs->pair_hashes, bs->image_hashes, err);
        for (size_t q = 0; r == PB_OK && q < bs->quad_count; q++) {
            const bake_quad *bq = &bs->quads[q];
            pb_bake_manifest_quad mq;
            memset(&mq, 0, sizeof mq);
            size_t files[64];
            mq.ptex = (uint32_t)q;
            mq.face = bq->face;
            mq.quad = bq->quad;
            mq.k = bq->k;
            mq.hash = bq->hash;
            mq.files = files;
            mq.file_count = 0;
            if (bq->k >= 0) {
                if (b->o.layout == PB_BAKE_LAYOUT_ATLAS) {
                    const bake_group *g = &bs->groups[bs->group_of_k[bq->k]];
                    mq.col = bq->slot % g->cols;
                    mq.row = bq->slot / g->cols;
                }
                mq.file_count = b->var_count;
                for (size_t v = 0; v < b->var_count && v < 64; v++)
                    files[v] = b->o.layout == PB_BAKE_LAYOUT_ATLAS
                                   ? bs->groups[bs->group_of_k[bq->k]].file_index[v]
                                   : bs->quad_files[q * b->var_count + v];
            }
            r = pb_bake_manifest_quad_write(mw, &mq, err);
        }
        if (r == PB_OK)
            r = pb_bake_manifest_subdiv_end(mw, err);
    }
    uint64_t manifest_bytes = 0;
    if (r == PB_OK)
        r = pb_bake_manifest_finish(mw, &manifest_bytes, err);
    pb_bake_manifest_abort(mw);
    free(manifest);
    if (r != PB_OK)
        return r;
    b->stats.bytes = bytes + manifest_bytes;
    r = check_abort(b, err);
    if (r == PB_OK)
        r = sync_tree(b->tmp_dir, err);
    if (r != PB_OK)
        return r;
    /* the marker must not end up in OUT; a kill between here and the swap
     * leaves an unmarked directory (leaked, as before markers existed) */
    char *marker = format_string("%s/%s", b->tmp_dir, PB_BAKE_TMP_MARKER);
    if (marker)
        (void)unlink(marker);
    free(marker);
    b->stats.write_seconds = now_seconds() - t_write;

    r = swap_into_place(b, exists, err);
    return r;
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
    bake *b = calloc(1, sizeof *b);
    if (!b)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    b->start = now_seconds();
    b->cpu_start = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID);
    b->scene = scene;
    b->progress = progress;
    b->user = user;
    b->var_count = scene->variable_count;
    pthread_mutex_init(&b->error_lock, NULL);
    pthread_mutex_init(&b->done_lock, NULL);
    pthread_cond_init(&b->done, NULL);
    pb_result r = resolve_options(scene, options, &b->o, err);
    /* An OpenEXR atlas of centres box-filters its mip tail across quads from
     * the values given: a shard stores them as float so that the merge
     * filters exactly what a one-machine bake does. */
    b->store_data = b->o.shard_count > 0 && b->o.format == PB_TEXTURE_EXR &&
                            b->o.layout == PB_BAKE_LAYOUT_ATLAS && b->o.sample == PB_SAMPLE_CENTERS
                        ? PB_TEXTURE_FLOAT
                        : b->o.data;
    b->ext = b->o.format == PB_TEXTURE_EXR ? "exr" : "tx";
    b->stats.thread_count = b->o.thread_count;
    int exists = 0, tmp_made = 0;
    if (r == PB_OK) {
        size_t n = strlen(out_dir);
        while (n > 1 && out_dir[n - 1] == '/')
            n--;
        b->out_dir = format_string("%.*s", (int)n, out_dir);
        b->tmp_dir = b->out_dir ? format_string("%s.tmp-%ld", b->out_dir, (long)getpid()) : NULL;
        if (!b->tmp_dir)
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    if (r == PB_OK)
        r = check_output_dir(b->out_dir, &exists, err);
    if (r == PB_OK) {
        remove_stale_dirs(b);
        /* a leftover of an earlier process with our pid: ours if marked */
        if (has_marker(b->tmp_dir))
            remove_tree(b->tmp_dir);
        /* named by the user's path: the .tmp-<pid> beside it is an internal detail */
        if (mkdir(b->tmp_dir, 0777) != 0)
            r = pb_error_set(err, PB_ERR_IO, b->out_dir, 0,
                             "cannot create the output directory: %s", strerror(errno));
        else
            tmp_made = 1;
        if (tmp_made && write_marker(b->tmp_dir) != 0)
            r = pb_error_set(err, PB_ERR_IO, b->tmp_dir, 0, "cannot write %s: %s",
                             PB_BAKE_TMP_MARKER, strerror(errno));
    }
    if (r == PB_OK) {
        b->sub_count = scene->subdiv_count;
        b->subs = pb_calloc_array(b->sub_count, sizeof *b->subs);
        if (!b->subs)
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
        for (size_t s = 0; r == PB_OK && s < b->sub_count; s++)
            b->subs[s].sd = &scene->subdivs[s];
    }
    if (r == PB_OK)
        r = bake_body(b, exists, err);
    if (r != PB_OK && tmp_made)
        remove_tree(b->tmp_dir);
    if (r == PB_OK) {
        b->stats.quads_done = atomic_load(&b->quads_done);
        b->stats.micropolygons = (uint64_t)atomic_load(&b->micropolygons);
        b->stats.seconds = now_seconds() - b->start;
        b->stats.cpu_seconds = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID) - b->cpu_start;
        b->stats.stage = PB_BAKE_STAGE_DONE;
        if (progress)
            progress(user, &b->stats);
    }
    if (stats)
        *stats = b->stats;
    bake_free(b);
    free(b);
    return r;
}
