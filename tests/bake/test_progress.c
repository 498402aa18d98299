/* Progress of a bake by phase: the library counts the live shader's depth
 * maps into the stats it reports during stage SHADER (and can be cancelled
 * there), and `paintbake bake` (tools/paintbake/bake_progress.c, compiled
 * into this test) prints lines that name their phase: on a terminal as the
 * reports come, in a log nothing for five seconds, then each new phase and
 * a line every five seconds. */
#include "bake_fixture.h"

#include "bake_progress.h"

#include <signal.h>
#include <unistd.h>

typedef struct depth_log {
    size_t reports, max_done, count;
    int done_past_count;
    int cancel; /* set the abort flag at the first depth-map report */
    volatile sig_atomic_t *abort_flag;
} depth_log;

static void log_depth(void *user, const pb_bake_stats *s)
{
    depth_log *log = user;
    if (s->stage != PB_BAKE_STAGE_SHADER || s->depth_map_count == 0)
        return;
    log->reports++;
    log->count = s->depth_map_count;
    log->max_done = s->depth_maps_done > log->max_done ? s->depth_maps_done : log->max_done;
    log->done_past_count |= s->depth_maps_done > s->depth_map_count;
    if (log->cancel)
        *log->abort_flag = 1;
}

/* Bakes the two-view fixture scene with `log` as the progress callback
 * (abort flag `flag`, may be NULL); returns the bake's result and whether
 * the output exists. */
static pb_result bake_logged(depth_log *log, volatile sig_atomic_t *flag, int *out_exists)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, 4, 64, 128, 0.0, 16));
    if (!scene)
        return PB_ERR_IO;
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.thread_count = 2;
    o.progress_interval = 0.001;
    o.abort_flag = flag;
    char out[600];
    snprintf(out, sizeof out, "%s/out", dir);
    pb_error err;
    pb_result r = pb_bake_run(scene, &o, out, log_depth, log, NULL, &err);
    struct stat st;
    *out_exists = stat(out, &st) == 0;
    pb_scene_destroy(scene);
    return r;
}

PB_TEST(library_counts_the_depth_maps)
{
    depth_log log;
    memset(&log, 0, sizeof log);
    int exists = 0;
    PB_CHECK(bake_logged(&log, NULL, &exists) == PB_OK && exists);
    /* the scene's two views paint: two maps, the last report says both done */
    PB_CHECK(log.reports >= 1);
    PB_CHECK(log.count == 2);
    PB_CHECK(log.max_done == 2);
    PB_CHECK(!log.done_past_count);
}

PB_TEST(cancel_during_the_depth_maps)
{
    static volatile sig_atomic_t flag = 0;
    depth_log log;
    memset(&log, 0, sizeof log);
    log.cancel = 1;
    log.abort_flag = &flag;
    int exists = 1;
    PB_CHECK(bake_logged(&log, &flag, &exists) == PB_ERR_CANCELLED);
    PB_CHECK(log.reports >= 1);
    PB_CHECK(!exists); /* nothing left */
}

/* Runs the reports through cli_bake_progress_report with standard error
 * sent to a file; returns what was printed. */
static char *print_reports(int tty, const pb_bake_stats *reports, size_t count)
{
    const char *dir = pt_temp_dir();
    char path[512];
    pt_path(path, sizeof path, dir, "stderr.txt");
    fflush(stderr);
    int saved = dup(STDERR_FILENO);
    if (!freopen(path, "w", stderr))
        return NULL;
    cli_bake_progress p;
    cli_bake_progress_init(&p, "paintbake bake", 0);
    p.tty = tty;
    p.last_print = tty ? -1e9 : 0.0;
    for (size_t i = 0; i < count; i++)
        cli_bake_progress_report(&p, &reports[i]);
    cli_bake_progress_finish(&p);
    fflush(stderr);
    dup2(saved, STDERR_FILENO);
    close(saved);
    return pt_read_file(path, NULL);
}

static pb_bake_stats report(pb_bake_stage stage, double seconds, size_t maps_done)
{
    pb_bake_stats s;
    memset(&s, 0, sizeof s);
    s.stage = stage;
    s.seconds = seconds;
    s.quad_count = 20;
    s.hole_count = 4;
    s.quads_done = 8;
    s.depth_maps_done = maps_done;
    s.depth_map_count = 12;
    return s;
}

PB_TEST(log_lines_name_their_phase)
{
    const pb_bake_stats reports[] = {
        report(PB_BAKE_STAGE_SETUP, 0.5, 0),  /* under 5 s: nothing */
        report(PB_BAKE_STAGE_SHADER, 1.0, 0), /* nothing */
        report(PB_BAKE_STAGE_SHADER, 6.0, 3), /* the first line */
        report(PB_BAKE_STAGE_SHADER, 8.0, 5), /* too soon */
        report(PB_BAKE_STAGE_SHADE, 8.5, 0),  /* a new phase */
        report(PB_BAKE_STAGE_SHADE, 9.0, 0),  /* too soon */
        report(PB_BAKE_STAGE_SHADE, 13.6, 0), /* five seconds on */
        report(PB_BAKE_STAGE_WRITE, 14.0, 0), /* a new phase */
    };
    char *text = print_reports(0, reports, sizeof reports / sizeof reports[0]);
    PB_CHECK(text != NULL);
    if (!text)
        return;
    const char *want = "paintbake bake: depth maps: 3/12 views\n"
                       "paintbake bake: shading: 8/16 quads, 0 Mmp/s\n"
                       "paintbake bake: shading: 8/16 quads, 0 Mmp/s\n"
                       "paintbake bake: writing: the manifest, then the swap into place\n";
    if (strcmp(text, want) != 0)
        fprintf(stderr, "got:\n%s", text);
    PB_CHECK(strcmp(text, want) == 0);
    free(text);
}

PB_TEST(terminal_line_names_the_depth_maps)
{
    const pb_bake_stats reports[] = {report(PB_BAKE_STAGE_SETUP, 0.1, 0),
                                     report(PB_BAKE_STAGE_SHADER, 0.5, 0),
                                     report(PB_BAKE_STAGE_SHADER, 0.9, 7)};
    char *text = print_reports(1, reports, sizeof reports / sizeof reports[0]);
    PB_CHECK(text != NULL);
    if (!text)
        return;
    PB_CHECK_STR_CONTAINS(text, "\rpaintbake bake: setup: hashing the inputs");
    PB_CHECK_STR_CONTAINS(text, "\rpaintbake bake: depth maps: 7/12 views");
    PB_CHECK(strchr(text, '\n') == NULL); /* one line, rewritten */
    free(text);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
