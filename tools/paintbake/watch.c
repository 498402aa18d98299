/* `paintbake bake --watch` (watch.h): one bake, then an incremental re-bake
 * on each save of a file the scene names.
 *
 * Design.  Files are watched by their directories, with inotify, and an
 * event counts when it names a watched file: painters' tools (and editors)
 * save by writing a temporary file and renaming it over the old one, which
 * a watch on the file itself would lose with the old inode.  A save is
 * IN_CLOSE_WRITE (written in place), IN_MOVED_TO (renamed over) or
 * IN_CREATE (a new file).  One save is often several events (a write, a
 * rename, a second file of the same save), so the re-bake starts once the
 * watched files have been quiet for CLI_WATCH_DEBOUNCE_SECONDS.  Every
 * re-bake reads the scene again, since a save changes what it loads, and
 * rebuilds the list of watched names from it, so a scene that starts
 * naming another image is watched there from then on.  Events that arrive
 * during a re-bake wait in the kernel's queue and start the next one.
 *
 * Signals: while waiting, SIGINT and SIGTERM only set a flag that the wait
 * polls; during a bake cli_bake_run_cancellable (bake_progress.c) installs
 * its own handler, cancels the bake through the library's abort flag and
 * ends the process by the signal, as `paintbake bake` does, so the output
 * directory always holds the last complete bake. */
#define _POSIX_C_SOURCE 200809L
#include "watch.h"

#include "bake_progress.h"
#include "cli_util.h"
#include "commands.h"

#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/inotify.h>
#include <time.h>
#include <unistd.h>

typedef struct watched_name {
    int wd; /* of its directory */
    char *name;
} watched_name;

typedef struct watch_set {
    int fd;
    watched_name *names;
    size_t count, capacity;
} watch_set;

static volatile sig_atomic_t stop_signal = 0;

static void on_stop(int sig)
{
    stop_signal = sig;
}

static void clear_names(watch_set *ws)
{
    for (size_t i = 0; i < ws->count; i++)
        free(ws->names[i].name);
    ws->count = 0;
}

/* Watches the directory of `path` and remembers its file name; 0 on
 * success, -1 when out of memory.  A directory that cannot be watched
 * (missing) is skipped: the bake that needs the file reports it. */
static int watch_file(watch_set *ws, const char *path)
{
    if (!path || !path[0])
        return 0;
    const char *slash = strrchr(path, '/');
    const char *base = slash ? slash + 1 : path;
    char *dir = !slash          ? strdup(".")
                : slash == path ? strdup("/")
                                : strndup(path, (size_t)(slash - path));
    if (!dir)
        return -1;
    int wd = inotify_add_watch(ws->fd, dir, IN_CLOSE_WRITE | IN_MOVED_TO | IN_CREATE);
    free(dir);
    if (wd < 0 || !base[0])
        return 0;
    for (size_t i = 0; i < ws->count; i++)
        if (ws->names[i].wd == wd && strcmp(ws->names[i].name, base) == 0)
            return 0;
    if (ws->count == ws->capacity) {
        size_t cap = ws->capacity ? 2 * ws->capacity : 32;
        watched_name *grown = realloc(ws->names, cap * sizeof *grown);
        if (!grown)
            return -1;
        ws->names = grown;
        ws->capacity = cap;
    }
    size_t n = strlen(base);
    char *copy = malloc(n + 1);
    if (!copy)
        return -1;
    memcpy(copy, base, n + 1);
    ws->names[ws->count++] = (watched_name){wd, copy};
    return 0;
}

/* The scene file, and (when it could be read) every mesh and paint image it
 * names. */
static int watch_scene(watch_set *ws, const char *scene_path, const pb_scene *scene)
{
    clear_names(ws);
    int r = watch_file(ws, scene_path);
    for (size_t s = 0; scene && r == 0 && s < scene->subdiv_count; s++) {
        const pb_scene_subdiv *sd = &scene->subdivs[s];
        r = watch_file(ws, sd->mesh_path);
        for (size_t p = 0; r == 0 && p < sd->pose_count; p++) {
            r = watch_file(ws, sd->poses[p].mesh_path);
            for (size_t v = 0; r == 0 && v < sd->poses[p].view_count; v++) {
                const pb_scene_view *view = &sd->poses[p].views[v];
                for (size_t i = 0; r == 0 && view->paint_paths && i < scene->variable_count; i++)
                    r = watch_file(ws, view->paint_paths[i]);
            }
        }
    }
    if (r != 0)
        fprintf(stderr, "paintbake bake: --watch: out of memory\n");
    return r;
}

static int is_watched(const watch_set *ws, int wd, const char *name)
{
    for (size_t i = 0; i < ws->count; i++)
        if (ws->names[i].wd == wd && strcmp(ws->names[i].name, name) == 0)
            return 1;
    return 0;
}

/* Whether the events in buf[0 .. len) name a watched file (or were too many
 * to keep: then something may have been saved). */
static int events_name_watched(const watch_set *ws, const char *buf, size_t len)
{
    int hit = 0;
    for (size_t at = 0; at + sizeof(struct inotify_event) <= len;) {
        struct inotify_event e;
        memcpy(&e, buf + at, sizeof e);
        const char *name = buf + at + sizeof e;
        if ((e.mask & IN_Q_OVERFLOW) || (e.len && is_watched(ws, e.wd, name)))
            hit = 1;
        at += sizeof e + e.len;
    }
    return hit;
}

/* 1 once a watched file was saved and the watched files were then quiet for
 * the debounce time; 0 on a stop signal; -1 on an error (printed). */
static int wait_for_save(const watch_set *ws)
{
    double last = -1.0;
    char buf[16384];
    for (;;) {
        if (stop_signal)
            return 0;
        int timeout_ms = 100; /* the stop flag is polled, in case no EINTR comes */
        if (last >= 0.0) {
            double left = last + CLI_WATCH_DEBOUNCE_SECONDS - cli_wall_seconds();
            if (left <= 0.0)
                return 1;
            timeout_ms = (int)(left * 1000.0) + 1;
        }
        struct pollfd pfd = {ws->fd, POLLIN, 0};
        int n = poll(&pfd, 1, timeout_ms);
        if (n < 0 && errno == EINTR)
            continue;
        if (n < 0) {
            fprintf(stderr, "paintbake bake: --watch: poll: %s\n", strerror(errno));
            return -1;
        }
        if (n == 0)
            continue;
        ssize_t len = read(ws->fd, buf, sizeof buf);
        if (len < 0 && (errno == EINTR || errno == EAGAIN))
            continue;
        if (len < 0) {
            fprintf(stderr, "paintbake bake: --watch: reading inotify events: %s\n",
                    strerror(errno));
            return -1;
        }
        if (events_name_watched(ws, buf, (size_t)len))
            last = cli_wall_seconds();
    }
}

/* "HH:MM:SS" of the local time. */
static const char *clock_text(char *buf, size_t size)
{
    time_t t = time(NULL);
    struct tm tm;
    if (!localtime_r(&t, &tm) || strftime(buf, size, "%H:%M:%S", &tm) == 0)
        snprintf(buf, size, "--:--:--");
    return buf;
}

typedef struct watch_run {
    const char *scene_path, *out_dir;
    pb_bake_options *options;
    int quiet;
    cli_watch_summary_fn summary;
    watch_set ws;
} watch_run;

/* Reads the scene, updates the watched names and bakes it.  CLI_EXIT_OK,
 * or the failure's exit status (printed); *stop when a signal asks to. */
static int bake_once(watch_run *w, int *stop)
{
    pb_error err;
    pb_error_clear(&err);
    pb_scene *scene = NULL;
    const double t_read = cli_wall_seconds();
    pb_result r = cli_read_scene(w->scene_path, 0, &scene, &err);
    const double startup_seconds = cli_wall_seconds() - t_read;
    /* a scene that cannot be read keeps the names watched before (the
     * painter's next save may mend it), or the scene file alone at first */
    if ((r == PB_OK || w->ws.count == 0) && watch_scene(&w->ws, w->scene_path, scene) != 0) {
        pb_scene_destroy(scene);
        *stop = 1;
        return CLI_EXIT_FAILURE;
    }
    if (r != PB_OK)
        return cli_report_error(&err);
    if (stop_signal) {
        pb_scene_destroy(scene);
        *stop = 1;
        return CLI_EXIT_OK;
    }
    pb_bake_stats stats;
    int late_signal = 0;
    int status = cli_bake_run_cancellable(scene, w->options, w->out_dir, "paintbake bake", w->quiet,
                                          &stats, &late_signal);
    pb_scene_destroy(scene);
    if (status == CLI_EXIT_OK) {
        char when[16];
        printf("[%s] ", clock_text(when, sizeof when));
        w->summary(w->options, &stats, startup_seconds);
        fflush(stdout);
    }
    *stop = late_signal != 0;
    return status;
}

int cli_bake_watch(const char *scene_path, pb_bake_options *options, const char *out_dir, int quiet,
                   cli_watch_summary_fn summary)
{
    watch_run w;
    memset(&w, 0, sizeof w);
    w.scene_path = scene_path;
    w.out_dir = out_dir;
    w.options = options;
    w.quiet = quiet;
    w.summary = summary;
    w.ws.fd = inotify_init1(IN_CLOEXEC | IN_NONBLOCK);
    if (w.ws.fd < 0) {
        fprintf(stderr, "paintbake bake: --watch: cannot start inotify: %s\n", strerror(errno));
        return CLI_EXIT_FAILURE;
    }
    struct sigaction sa, old_int, old_term;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_stop;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
    int stop = 0;
    int status = bake_once(&w, &stop); /* the first bake: its failure ends the watch */
    options->flags |= PB_BAKE_INCREMENTAL;
    if (status == CLI_EXIT_OK && !stop && !quiet)
        fprintf(stderr,
                "paintbake bake: watching %zu %s for changes; each save re-bakes %s "
                "(Ctrl-C to stop)\n",
                w.ws.count, cli_plural(w.ws.count, "file", "files"), out_dir);
    while (status == CLI_EXIT_OK && !stop) {
        int saved = wait_for_save(&w.ws);
        if (saved <= 0) {
            status = saved < 0 ? CLI_EXIT_FAILURE : CLI_EXIT_OK;
            break;
        }
        if (bake_once(&w, &stop) != CLI_EXIT_OK && !stop) {
            char when[16];
            fprintf(stderr,
                    "paintbake bake: [%s] re-bake failed: %s keeps the last complete bake; "
                    "still watching\n",
                    clock_text(when, sizeof when), out_dir);
        }
    }
    sigaction(SIGINT, &old_int, NULL);
    sigaction(SIGTERM, &old_term, NULL);
    clear_names(&w.ws);
    free(w.ws.names);
    close(w.ws.fd);
    return status;
}
