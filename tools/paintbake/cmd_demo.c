/* `paintbake demo [DIR]`: what `make demo` runs, the whole pipeline on a
 * scene it makes itself, offline.
 *
 *  1. A character control mesh built in code (demo_mesh.c), written as
 *     DIR/character.obj with its crease tags, and three poses of it:
 *     pose_rest.obj and pose_arms.obj (the two reference poses) and
 *     frame.obj (an animation frame, painted in neither).
 *  2. Six perspective views per reference pose (front, back, left, right,
 *     top, bottom; "left" is the character's left, +X) and for each the
 *     paint a painter would have made over it (demo_paint.c, the views
 *     painted on all threads): DIR/paint/<pose>_<view>_Cs.png (sRGB, alpha
 *     = the painter's mask) and DIR/paint/<pose>_<view>_mask.exr (Y + A).
 *  3. DIR/scene.json naming all of it, read back with pb_scene_read like any
 *     user's scene: the demo's scene is the worked example of the format.
 *  4. A bake (pb_bake_run: atlas, centres, half TIFF) into DIR/bake.
 *  5. The frame pose rendered from a new camera with the live shader and
 *     with the baked one (pb_render_run), and their comparison
 *     (demo_report.c): DIR/render_live.png, render_baked.png, heatmap.png,
 *     sheet.png.
 *
 * It prints what it made, the shading seconds of both renders, their ratio,
 * the PSNR of baked against live, and the bake's files and bytes, ending in
 * one `demo: key=value ...` line for scripts.  DIR may hold an earlier run
 * (its marker file .paintbake-demo says so) and is then overwritten; any
 * other non-empty directory is refused. */
#define _POSIX_C_SOURCE 200809L
#include "bake_progress.h"
#include "cli_util.h"
#include "commands.h"
#include "demo_mesh.h"
#include "demo_paint.h"
#include "demo_report.h"

#include <paintbake/paintbake.h>
#include <paintbake/bake.h>
#include <paintbake/render.h>
#include <paintbake/sampler.h>
#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#define MARKER ".paintbake-demo"
#define VIEW_COUNT 6
#define POSE_COUNT 2
#define FOV_DEG 30.0
/* Heat map full scale, in display (sRGB 0..1) units. */
#define HEAT_SCALE 0.1

typedef struct demo_options {
    const char *dir;
    uint32_t view_size, width, height, max_res;
    unsigned threads;
    int fast, quiet;
} demo_options;

typedef struct view_def {
    const char *name, *label;
    double dir[3], up[3]; /* from the character's centre toward the eye */
} view_def;

static const view_def views[VIEW_COUNT] = {
    {"front", "FRONT", {0, 0, 1}, {0, 1, 0}}, {"back", "BACK", {0, 0, -1}, {0, 1, 0}},
    {"left", "LEFT", {1, 0, 0}, {0, 1, 0}},   {"right", "RIGHT", {-1, 0, 0}, {0, 1, 0}},
    {"top", "TOP", {0, 1, 0}, {0, 0, -1}},    {"bottom", "BOTTOM", {0, -1, 0}, {0, 0, 1}},
};

/* The reference poses in scene order: with composite "over" the later pose
 * is laid over the earlier one, so the arms-down pose is the base coat that
 * fills what the rest pose cannot see (under the arms), and the rest pose's
 * strokes and labels stay on top. */
static const char *const pose_names[POSE_COUNT] = {"arms", "rest"};
static const char *const pose_files[POSE_COUNT] = {"pose_arms.obj", "pose_rest.obj"};
static const demo_pose pose_arms = {{-55, -55}, {35, 35}, {0, 0}, {0, 0}, {25, 25}, 0, 0};
static const demo_pose pose_frame = {{35, -40}, {60, 25}, {-20, 25}, {35, 15}, {5, 5}, -25, 15};

/* Every name the demo writes at the top of DIR, and those of the earlier
 * dicing demo, so re-running over either is allowed without the marker. */
static const char *const own_names[] = {
    MARKER,
    "character.obj",
    "pose_rest.obj",
    "pose_arms.obj",
    "frame.obj",
    "scene.json",
    "paint",
    "bake",
    "sheet.png",
    "render_live.png",
    "render_baked.png",
    "heatmap.png",
    "mesh.obj",
    "dice.txt",
    NULL,
};

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake demo [DIR] [--fast] [--views N] [--size WxH] [--max-res N]\n"
            "                      [--threads N] [--quiet]\n"
            "\n"
            "Runs the whole pipeline on a scene it builds itself, offline, into DIR\n"
            "(default ./paintbake-demo):\n"
            "  character.obj          a character control mesh made in code (quads, triangles,\n"
            "                         a pentagon, extraordinary vertices, creases)\n"
            "  pose_rest.obj, pose_arms.obj   its two reference poses\n"
            "  paint/                 paint for two variables over six views of each pose:\n"
            "                         Cs (colour, sRGB PNG + mask) and mask (1 channel, EXR)\n"
            "  scene.json             the scene naming them (docs/scene-format.md)\n"
            "  bake/                  the bake (paintbake bake scene.json -o bake)\n"
            "  frame.obj              a third pose, an animation frame, rendered from a new\n"
            "                         camera with live paint and with the bake:\n"
            "  render_live.png, render_baked.png, heatmap.png (|baked - live|), sheet.png\n"
            "Prints the shading time of each render, their ratio, the PSNR of baked against\n"
            "live, and the bake's files and bytes.  DIR may hold an earlier demo run (it is\n"
            "overwritten); any other non-empty directory is refused.\n"
            "\n"
            "options:\n"
            "  --fast         small settings for tests: --views 128 --size 320x240\n"
            "                 --max-res 32 (options given explicitly win)\n"
            "  --views N      paint view size, N x N pixels, 16..2048 (default 384)\n"
            "  --size WxH     render size, each 16..4096 (default 640x480)\n"
            "  --max-res N    highest per-quad bake resolution, a power of two 1..%u\n"
            "                 (default 128)\n"
            "  --threads N    threads for painting, baking and rendering (default: all %u\n"
            "                 cores); the files and figures other than times are the same\n"
            "                 for every N\n"
            "  -q, --quiet    no bake progress\n"
            "  -h, --help     print this help and exit\n"
            "\n"
            "Exit status: 0 on success, 1 when DIR cannot be used or a step fails, 2 on a\n"
            "usage error.\n",
            (unsigned)PB_MAX_DICE_RATE, cli_cpu_count());
}

static int parse_size(cli_args *args, const char *value, uint32_t *w, uint32_t *h)
{
    const char *x = strchr(value, 'x');
    char wbuf[32];
    uint64_t a = 0, b = 0;
    if (!x || (size_t)(x - value) >= sizeof wbuf) {
        cli_usage_error(args, "--size: '%s' is not WxH", value);
        return 0;
    }
    memcpy(wbuf, value, (size_t)(x - value));
    wbuf[x - value] = '\0';
    if (cli_parse_u64(wbuf, 16, 4096, &a) != CLI_NUMBER_OK ||
        cli_parse_u64(x + 1, 16, 4096, &b) != CLI_NUMBER_OK) {
        cli_usage_error(args, "--size: '%s' is not WxH with each in 16..4096", value);
        return 0;
    }
    *w = (uint32_t)a;
    *h = (uint32_t)b;
    return 1;
}

/* Returns CLI_EXIT_OK to run, -1 after --help, else the usage exit code. */
static int parse_options(int argc, char **argv, demo_options *o)
{
    memset(o, 0, sizeof *o);
    o->dir = "paintbake-demo";
    o->threads = cli_cpu_count();
    cli_args args;
    cli_args_init(&args, "demo", argc, argv);
    int have_dir = 0;
    while (cli_args_next(&args)) {
        const char *value = NULL;
        uint32_t number = 0;
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : -1;
        } else if (cli_args_flag(&args, "--fast")) {
            o->fast = 1;
        } else if (cli_args_value(&args, "--views", &value)) {
            cli_args_u32(&args, "--views", value, 16, 2048, &o->view_size);
        } else if (cli_args_value(&args, "--size", &value)) {
            parse_size(&args, value, &o->width, &o->height);
        } else if (cli_args_value(&args, "--max-res", &value)) {
            if (cli_args_u32(&args, "--max-res", value, 1, PB_MAX_DICE_RATE, &number)) {
                if (number & (number - 1))
                    cli_usage_error(&args, "--max-res: %u is not a power of two", (unsigned)number);
                o->max_res = number;
            }
        } else if (cli_args_threads(&args, &o->threads)) {
            /* set, or a usage error */
        } else if (cli_args_flag(&args, "--quiet") || cli_args_flag(&args, "-q")) {
            o->quiet = 1;
        } else if (cli_args_is_positional(&args)) {
            if (have_dir)
                return cli_usage_error(&args, "one directory only (got '%s' and '%s')", o->dir,
                                       args.arg);
            if (args.arg[0] == '\0')
                return cli_usage_error(&args, "empty directory name");
            o->dir = args.arg;
            have_dir = 1;
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }
    if (!o->view_size)
        o->view_size = o->fast ? 128 : 384;
    if (!o->width) {
        o->width = o->fast ? 320 : 640;
        o->height = o->fast ? 240 : 480;
    }
    if (!o->max_res)
        o->max_res = o->fast ? 32 : 128;
    return CLI_EXIT_OK;
}

/* ---- the output directory ---------------------------------------------- */

static int is_own_name(const char *name)
{
    for (size_t i = 0; own_names[i]; i++)
        if (strcmp(name, own_names[i]) == 0)
            return 1;
    return 0;
}

static pb_result make_dir(const char *path, pb_error *err)
{
    if (mkdir(path, 0777) == 0 || errno == EEXIST) {
        struct stat st;
        if (stat(path, &st) == 0 && S_ISDIR(st.st_mode))
            return PB_OK;
        return pb_error_set(err, PB_ERR_IO, path, 0, "exists and is not a directory");
    }
    return pb_error_set(err, PB_ERR_IO, path, 0, "cannot create directory: %s", strerror(errno));
}

/* Creates DIR, or accepts it when empty or holding an earlier run, and
 * (re)writes the marker. */
static pb_result prepare_dir(const char *dir, pb_error *err)
{
    pb_result r = make_dir(dir, err);
    if (r != PB_OK)
        return r;
    DIR *d = opendir(dir);
    if (!d)
        return pb_error_set(err, PB_ERR_IO, dir, 0, "cannot list: %s", strerror(errno));
    int marker = 0;
    char foreign[256] = "";
    const struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
            continue;
        if (strcmp(e->d_name, MARKER) == 0)
            marker = 1;
        else if (!is_own_name(e->d_name) && foreign[0] == '\0')
            snprintf(foreign, sizeof foreign, "%s", e->d_name);
    }
    closedir(d);
    if (!marker && foreign[0])
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, dir, 0,
                            "not empty and not made by 'paintbake demo' (it holds '%s' and no "
                            "%s marker); give an empty or new directory",
                            foreign, MARKER);
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, MARKER);
    FILE *f = fopen(path, "w");
    if (!f)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot create: %s", strerror(errno));
    fprintf(f, "Written by 'paintbake demo', which overwrites this directory when run again.\n");
    if (fclose(f) != 0)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot write: %s", strerror(errno));
    snprintf(path, sizeof path, "%s/paint", dir);
    return make_dir(path, err);
}

/* ---- cameras ------------------------------------------------------------ */

/* The centre and radius of the bounding box of the control points (the
 * limit surface lies inside their hull). */
static void bounds(const double *positions, size_t count, double centre[3], double *radius)
{
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t v = 0; v < count; v++)
        for (int d = 0; d < 3; d++) {
            lo[d] = fmin(lo[d], positions[3 * v + d]);
            hi[d] = fmax(hi[d], positions[3 * v + d]);
        }
    double r2 = 0;
    for (int d = 0; d < 3; d++) {
        centre[d] = 0.5 * (lo[d] + hi[d]);
        r2 += 0.25 * (hi[d] - lo[d]) * (hi[d] - lo[d]);
    }
    *radius = sqrt(r2);
}

typedef struct look {
    double eye[3], look_at[3], up[3];
} look;

/* A camera `distance` radii from the centre along dir, on a 1e-4 grid so
 * the scene file states it exactly in a few digits. */
static look frame_look(const double centre[3], double radius, const double dir[3],
                       const double up[3], double distance)
{
    look l;
    double len = sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    for (int d = 0; d < 3; d++) {
        l.look_at[d] = round(centre[d] * 1e4) / 1e4;
        l.eye[d] = round((centre[d] + dir[d] / len * radius * distance) * 1e4) / 1e4;
        l.up[d] = up[d];
    }
    return l;
}

/* ---- the scene file ------------------------------------------------------ */

typedef struct scene_views {
    look looks[POSE_COUNT][VIEW_COUNT];
    uint32_t max_res;
} scene_views;

static void write_vec(FILE *f, const char *key, const double v[3])
{
    fprintf(f, "\"%s\": [%.10g, %.10g, %.10g]", key, v[0], v[1], v[2]);
}

static pb_result write_scene(const char *path, const scene_views *sv, pb_error *err)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot create: %s", strerror(errno));
    fprintf(f, "{\n  \"paintbake\": 1,\n"
               "  \"variables\": [\n"
               "    {\"name\": \"Cs\", \"channels\": 3, \"default\": [0.5, 0.5, 0.5], "
               "\"colorspace\": \"srgb\"},\n"
               "    {\"name\": \"mask\", \"channels\": 1, \"default\": [0]}\n"
               "  ],\n"
               "  \"subdivs\": [ {\n"
               "    \"name\": \"character\", \"mesh\": \"character.obj\",\n"
               "    \"poses\": [\n");
    for (int p = 0; p < POSE_COUNT; p++) {
        fprintf(f, "      {\"name\": \"%s\", \"mesh\": \"%s\", \"views\": [\n", pose_names[p],
                pose_files[p]);
        for (int v = 0; v < VIEW_COUNT; v++) {
            const look *l = &sv->looks[p][v];
            fprintf(f, "        {\"name\": \"%s\", \"camera\": {", views[v].name);
            write_vec(f, "eye", l->eye);
            fprintf(f, ", ");
            write_vec(f, "look_at", l->look_at);
            fprintf(f, ", ");
            write_vec(f, "up", l->up);
            fprintf(f, ", \"fov_y_deg\": %g},\n", FOV_DEG);
            fprintf(f,
                    "         \"paint\": {\"Cs\": \"paint/%s_%s_Cs.png\", "
                    "\"mask\": \"paint/%s_%s_mask.exr\"}}%s\n",
                    pose_names[p], views[v].name, pose_names[p], views[v].name,
                    v + 1 < VIEW_COUNT ? "," : "");
        }
        fprintf(f, "      ]}%s\n", p + 1 < POSE_COUNT ? "," : "");
    }
    fprintf(f,
            "    ]\n  } ],\n"
            "  \"options\": {\"feather\": {\"start_deg\": 60, \"end_deg\": 85},\n"
            "              \"occlusion\": {\"bias\": 0.002, \"filter\": 3},\n"
            "              \"composite\": \"over\", \"max_resolution\": %u}\n}\n",
            (unsigned)sv->max_res);
    int failed = ferror(f);
    if (fclose(f) != 0 || failed)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot write: %s", strerror(errno));
    return PB_OK;
}

/* ---- the steps ------------------------------------------------------------ */

typedef struct demo_state {
    demo_options o;
    char path[4096];
    demo_character character;
    double *positions[POSE_COUNT], *frame;
    pb_subdiv *rest, *posed[POSE_COUNT];
    scene_views sv;
    pb_scene *scene;
    pb_bake_stats bake;
    pb_sampler *sampler;
    pb_shader *live, *baked;
    pb_subdiv *frame_subdiv;
    pb_image *render[2], *heat, *sheet;
    pb_render_stats stats[2];
    /* The baked render again, as the next frame of an animation: the tile
     * cache is warm then, which is a renderer's steady state; stats[1] is
     * the first frame, which reads and decodes the tiles it needs. */
    pb_render_stats baked_warm;
    demo_compare cmp;
    double start, paint_seconds, live_setup_seconds;
} demo_state;

static const char *in_dir(demo_state *s, const char *name)
{
    snprintf(s->path, sizeof s->path, "%s/%s", s->o.dir, name);
    return s->path;
}

static pb_result make_meshes(demo_state *s, pb_error *err)
{
    pb_result r = demo_character_create(&s->character, err);
    if (r != PB_OK)
        return r;
    const pb_mesh *mesh = s->character.mesh;
    const size_t n = mesh->vertex_count * 3;
    for (int p = 0; p < POSE_COUNT; p++)
        s->positions[p] = malloc(n * sizeof(double));
    s->frame = malloc(n * sizeof(double));
    if (!s->positions[0] || !s->positions[1] || !s->frame)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    const demo_pose rest = {{0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, 0, 0};
    demo_character_pose(mesh, &pose_arms, s->positions[0]);
    demo_character_pose(mesh, &rest, s->positions[1]);
    demo_character_pose(mesh, &pose_frame, s->frame);
    /* Pose meshes carry the same tags, as a DCC's export would (the scene
     * takes them from character.obj). */
    r = demo_write_obj(in_dir(s, "character.obj"), mesh, NULL, 1,
                       "paintbake demo character (rest pose), with OpenSubdiv crease tags", err);
    for (int p = 0; r == PB_OK && p < POSE_COUNT; p++)
        r = demo_write_obj(in_dir(s, pose_files[p]), mesh, s->positions[p], 1,
                           "paintbake demo character, a reference pose", err);
    if (r == PB_OK)
        r = demo_write_obj(in_dir(s, "frame.obj"), mesh, s->frame, 1,
                           "paintbake demo character, the rendered animation frame", err);
    if (r == PB_OK)
        r = pb_subdiv_create(mesh, &s->rest, err);
    for (int p = 0; r == PB_OK && p < POSE_COUNT; p++)
        r = pb_subdiv_create_posed(s->rest, s->positions[p], mesh->vertex_count, &s->posed[p], err);
    return r;
}

/* One view's paint: both images, written into DIR/paint. */
static pb_result paint_view(const demo_state *s, int p, int v, pb_error *err)
{
    const look *l = &s->sv.looks[p][v];
    pb_camera camera;
    pb_result r = pb_camera_look_at(l->eye, l->look_at, l->up, PB_PROJECTION_PERSPECTIVE, FOV_DEG,
                                    &camera, err);
    if (r != PB_OK)
        return r;
    /* Strokes and labels only at rest: laid over the other pose ("over"),
     * the two poses' marks would cover each other. */
    const int rest = strcmp(pose_names[p], "rest") == 0;
    demo_paint_view pv = {.pose = s->posed[p],
                          .rest = s->rest,
                          .camera = &camera,
                          .width = s->o.view_size,
                          .height = s->o.view_size,
                          .label = rest ? views[v].label : NULL,
                          .caption = rest ? "PAINTBAKE" : NULL,
                          .strokes = rest ? 6u : 0u,
                          .seed = (uint32_t)(p * VIEW_COUNT + v + 1)};
    pb_image *cs = NULL, *mask = NULL;
    r = demo_paint_render(&pv, &cs, &mask, err);
    char path[4096];
    snprintf(path, sizeof path, "%s/paint/%s_%s_Cs.png", s->o.dir, pose_names[p], views[v].name);
    if (r == PB_OK)
        r = pb_image_write_png(path, cs, 8, 1, err);
    snprintf(path, sizeof path, "%s/paint/%s_%s_mask.exr", s->o.dir, pose_names[p], views[v].name);
    if (r == PB_OK)
        r = pb_image_write_exr(path, mask, 1, err);
    pb_image_destroy(cs);
    pb_image_destroy(mask);
    return r;
}

/* The views are painted on the demo's threads, each taking the next view
 * from a shared counter; the images do not depend on which thread paints. */
typedef struct paint_jobs {
    const demo_state *s;
    pthread_mutex_t lock;
    int next;
    pb_result results[POSE_COUNT * VIEW_COUNT];
    pb_error errors[POSE_COUNT * VIEW_COUNT];
} paint_jobs;

static void *paint_worker(void *arg)
{
    paint_jobs *jobs = arg;
    for (;;) {
        pthread_mutex_lock(&jobs->lock);
        int job = jobs->next++;
        pthread_mutex_unlock(&jobs->lock);
        if (job >= POSE_COUNT * VIEW_COUNT)
            return NULL;
        pb_error_clear(&jobs->errors[job]);
        jobs->results[job] =
            paint_view(jobs->s, job / VIEW_COUNT, job % VIEW_COUNT, &jobs->errors[job]);
    }
}

static pb_result make_paint(demo_state *s, pb_error *err)
{
    const double start = cli_wall_seconds();
    for (int p = 0; p < POSE_COUNT; p++) {
        double centre[3], radius;
        bounds(s->positions[p], s->character.mesh->vertex_count, centre, &radius);
        /* At 1/sin(fov/2) radii the bounding sphere would just fill the
         * view; the box's corners are empty, so come closer. */
        const double distance = 0.8 / sin(0.5 * FOV_DEG * 3.14159265358979323846 / 180.0);
        for (int v = 0; v < VIEW_COUNT; v++)
            s->sv.looks[p][v] = frame_look(centre, radius, views[v].dir, views[v].up, distance);
    }
    paint_jobs *jobs = calloc(1, sizeof *jobs);
    if (!jobs)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    jobs->s = s;
    pthread_mutex_init(&jobs->lock, NULL);
    pthread_t threads[POSE_COUNT * VIEW_COUNT];
    unsigned started = 0;
    const unsigned want =
        s->o.threads < POSE_COUNT * VIEW_COUNT ? s->o.threads : POSE_COUNT * VIEW_COUNT;
    for (unsigned t = 1; t < want; t++)
        if (pthread_create(&threads[started], NULL, paint_worker, jobs) == 0)
            started++;
    paint_worker(jobs); /* this thread works too, so no thread at all is fine */
    for (unsigned t = 0; t < started; t++)
        pthread_join(threads[t], NULL);
    pthread_mutex_destroy(&jobs->lock);
    pb_result r = PB_OK;
    for (int job = 0; job < POSE_COUNT * VIEW_COUNT && r == PB_OK; job++)
        if ((r = jobs->results[job]) != PB_OK)
            *err = jobs->errors[job];
    free(jobs);
    s->sv.max_res = s->o.max_res;
    if (r == PB_OK)
        r = write_scene(in_dir(s, "scene.json"), &s->sv, err);
    s->paint_seconds = cli_wall_seconds() - start;
    return r;
}

static pb_result read_and_bake(demo_state *s, pb_error *err)
{
    pb_scene_read_options ro;
    memset(&ro, 0, sizeof ro);
    ro.diagnostics.warning = cli_print_warning;
    ro.mesh.diagnostics.warning = cli_print_warning;
    pb_result r = pb_scene_read(in_dir(s, "scene.json"), &ro, &s->scene, err);
    if (r != PB_OK)
        return r;
    /* The files must hold exactly what was painted (coordinates are written
     * on grids that print exactly). */
    const pb_scene_subdiv *sd = &s->scene->subdivs[0];
    const size_t n = 3 * s->character.mesh->vertex_count;
    for (int p = 0; p < POSE_COUNT; p++)
        if (sd->pose_count != POSE_COUNT || memcmp(pb_subdiv_positions(sd->poses[p].subdiv),
                                                   s->positions[p], n * sizeof(double)) != 0)
            return pb_error_set(err, PB_ERR_INTERNAL, s->path, 0,
                                "pose '%s' read back differs from the pose painted", pose_names[p]);
    pb_bake_options bo;
    memset(&bo, 0, sizeof bo);
    bo.thread_count = s->o.threads;
    cli_bake_progress progress;
    cli_bake_progress_init(&progress, "paintbake demo: bake", s->o.quiet);
    r = pb_bake_run(s->scene, &bo, in_dir(s, "bake"), cli_bake_progress_report, &progress, &s->bake,
                    err);
    cli_bake_progress_finish(&progress);
    return r;
}

static pb_result render_both(demo_state *s, pb_error *err)
{
    pb_live_options lo;
    memset(&lo, 0, sizeof lo);
    lo.thread_count = s->o.threads;
    double start = cli_wall_seconds();
    pb_result r = pb_shader_create_live(s->scene, &lo, &s->live, err);
    s->live_setup_seconds = cli_wall_seconds() - start;
    if (r == PB_OK)
        r = pb_sampler_open(in_dir(s, "bake"), NULL, &s->sampler, err);
    if (r == PB_OK)
        r = pb_sampler_create_shader(s->sampler, &s->baked, err);
    if (r == PB_OK)
        r = pb_subdiv_create_posed(s->scene->subdivs[0].subdiv, s->frame,
                                   s->character.mesh->vertex_count, &s->frame_subdiv, err);
    size_t cs = 0;
    if (r == PB_OK)
        r = pb_scene_find_variable(s->scene, "Cs", &cs, err);
    pb_render_options ro;
    memset(&ro, 0, sizeof ro);
    if (r == PB_OK) {
        /* A three-quarter view from the front left, a little above, framing
         * the frame pose (the bounding sphere is loose: come closer). */
        double centre[3], radius;
        bounds(s->frame, s->character.mesh->vertex_count, centre, &radius);
        const double dir[3] = {0.55, 0.3, 1.0}, up[3] = {0, 1, 0};
        const double distance = 0.7 / sin(0.5 * FOV_DEG * 3.14159265358979323846 / 180.0);
        look l = frame_look(centre, radius, dir, up, distance);
        r = pb_camera_look_at(l.eye, l.look_at, l.up, PB_PROJECTION_PERSPECTIVE, FOV_DEG,
                              &ro.camera, err);
    }
    ro.width = s->o.width;
    ro.height = s->o.height;
    ro.lighting = PB_RENDER_LIT;
    ro.background[0] = ro.background[1] = 0.018f;
    ro.background[2] = 0.025f;
    ro.thread_count = s->o.threads;
    const pb_shader *shaders[2] = {s->live, s->baked};
    static const char *const files[2] = {"render_live.png", "render_baked.png"};
    for (int i = 0; r == PB_OK && i < 2; i++) {
        r = pb_render_run(s->frame_subdiv, shaders[i], 0, cs, &ro, &s->render[i], &s->stats[i],
                          err);
        if (r == PB_OK)
            r = pb_image_write_png(in_dir(s, files[i]), s->render[i], 8, 1, err);
    }
    pb_image *again = NULL;
    if (r == PB_OK)
        r = pb_render_run(s->frame_subdiv, s->baked, 0, cs, &ro, &again, &s->baked_warm, err);
    if (r == PB_OK &&
        memcmp(again->pixels, s->render[1]->pixels,
               (size_t)again->width * again->height * again->channels * sizeof(float)) != 0)
        r = pb_error_set(err, PB_ERR_INTERNAL, NULL, 0,
                         "the second baked render differs from the first");
    pb_image_destroy(again);
    return r;
}

static pb_result compare(demo_state *s, pb_error *err)
{
    demo_compare_images(s->render[0], s->render[1], &s->cmp);
    pb_result r = demo_heatmap(s->render[0], s->render[1], HEAT_SCALE, &s->heat, err);
    if (r == PB_OK)
        r = pb_image_write_png(in_dir(s, "heatmap.png"), s->heat, 8, 0, err);
    char c0[96], c1[96], c2[96];
    snprintf(c0, sizeof c0, "LIVE PAINT   SHADE %.2f S", s->stats[0].shade_seconds);
    snprintf(c1, sizeof c1, "BAKED PAINT   SHADE %.3f S", s->stats[1].shade_seconds);
    snprintf(c2, sizeof c2, "HEAT MAP   PSNR %.1f DB", s->cmp.psnr_db);
    const char *const captions[3] = {c0, c1, c2};
    if (r == PB_OK)
        r = demo_sheet(s->render[0], s->render[1], s->heat, captions, HEAT_SCALE, &s->sheet, err);
    if (r == PB_OK)
        r = pb_image_write_png(in_dir(s, "sheet.png"), s->sheet, 8, 0, err);
    return r;
}

static void print_report(demo_state *s)
{
    const demo_character *c = &s->character;
    const pb_render_stats *live = &s->stats[0], *baked = &s->stats[1];
    const pb_render_stats *warm = &s->baked_warm;
    const double ratio = baked->shade_seconds > 0 ? live->shade_seconds / baked->shade_seconds : 0;
    const double ratio_warm =
        warm->shade_seconds > 0 ? live->shade_seconds / warm->shade_seconds : 0;
    printf("paintbake demo: into %s/\n", s->o.dir);
    printf("  mesh:    character.obj: %zu vertices, %zu faces (%zu quads, %zu triangles, %zu "
           "pentagon), %zu ptex quads,\n"
           "           %zu valence-3 and %zu valence-5 vertices, %zu crease edges; poses "
           "pose_rest.obj, pose_arms.obj, frame.obj\n",
           c->mesh->vertex_count, c->mesh->face_count, c->quads, c->triangles, c->pentagons,
           pb_subdiv_quad_count(s->rest), c->valence3, c->valence5, c->mesh->crease_count);
    printf("  paint:   %d views x %d poses at %ux%u, Cs (PNG) and mask (EXR) in paint/, "
           "scene.json (%.2f s)\n",
           VIEW_COUNT, POSE_COUNT, (unsigned)s->o.view_size, (unsigned)s->o.view_size,
           s->paint_seconds);
    printf("  bake:    bake/: %zu quads, %zu files, %llu bytes, %.2f s on %u %s "
           "(max-res %u)\n",
           s->bake.quad_count - s->bake.hole_count, s->bake.file_count,
           (unsigned long long)s->bake.bytes, s->bake.seconds, s->bake.thread_count,
           cli_plural(s->bake.thread_count, "thread", "threads"), (unsigned)s->o.max_res);
    printf("  render:  frame.obj at %ux%u on %u %s, Cs, lit: %llu points shaded each, "
           "rates %u..%u\n",
           (unsigned)s->o.width, (unsigned)s->o.height, s->o.threads,
           cli_plural(s->o.threads, "thread", "threads"), (unsigned long long)live->points_shaded,
           (unsigned)live->min_rate, (unsigned)live->max_rate_used);
    printf("    live:  shading %.3f s (plus %.2f s of depth maps before), wall %.3f s -> "
           "render_live.png\n",
           live->shade_seconds, s->live_setup_seconds, live->wall_seconds);
    printf("    baked: shading %.4f s, wall %.3f s -> render_baked.png (first frame: reads and "
           "decodes the tiles)\n",
           baked->shade_seconds, baked->wall_seconds);
    printf("    baked: shading %.4f s, wall %.3f s on the next frame (tile cache warm, the same "
           "image)\n",
           warm->shade_seconds, warm->wall_seconds);
    printf("    baked shading is %.1fx faster than live on the first frame, %.1fx on the next\n",
           ratio, ratio_warm);
    printf("  compare: PSNR of baked against live %.2f dB over %zu covered pixels (sRGB), "
           "max |diff| %.3f, mean %.5f\n",
           s->cmp.psnr_db, s->cmp.pixels, s->cmp.max_diff, s->cmp.mean_diff);
    printf("           heatmap.png: |baked - live|, black 0 to white %.2f; sheet.png: live | "
           "baked | heat map\n",
           HEAT_SCALE);
    printf("  total:   %.2f s\n", cli_wall_seconds() - s->start);
    printf("demo: live_shade_s=%.4f baked_shade_s=%.4f ratio=%.2f psnr_db=%.2f bake_files=%zu "
           "bake_bytes=%llu baked_warm_shade_s=%.4f ratio_warm=%.2f\n",
           live->shade_seconds, baked->shade_seconds, ratio, s->cmp.psnr_db, s->bake.file_count,
           (unsigned long long)s->bake.bytes, warm->shade_seconds, ratio_warm);
}

static void free_state(demo_state *s)
{
    for (int i = 0; i < 2; i++)
        pb_image_destroy(s->render[i]);
    pb_image_destroy(s->heat);
    pb_image_destroy(s->sheet);
    pb_subdiv_destroy(s->frame_subdiv);
    pb_shader_destroy(s->baked);
    pb_sampler_close(s->sampler);
    pb_shader_destroy(s->live);
    pb_scene_destroy(s->scene);
    for (int p = 0; p < POSE_COUNT; p++) {
        pb_subdiv_destroy(s->posed[p]);
        free(s->positions[p]);
    }
    pb_subdiv_destroy(s->rest);
    free(s->frame);
    demo_character_free(&s->character);
}

int cmd_demo(int argc, char **argv)
{
    demo_state s;
    memset(&s, 0, sizeof s);
    int status = parse_options(argc, argv, &s.o);
    if (status != CLI_EXIT_OK)
        return status < 0 ? CLI_EXIT_OK : status;
    s.start = cli_wall_seconds();
    pb_error err;
    pb_error_clear(&err);
    pb_result r = prepare_dir(s.o.dir, &err);
    if (r == PB_OK)
        r = make_meshes(&s, &err);
    if (r == PB_OK)
        r = make_paint(&s, &err);
    if (r == PB_OK)
        r = read_and_bake(&s, &err);
    if (r == PB_OK)
        r = render_both(&s, &err);
    if (r == PB_OK)
        r = compare(&s, &err);
    if (r == PB_OK)
        print_report(&s);
    free_state(&s);
    if (r != PB_OK)
        return cli_report_error(&err);
    if (fflush(stdout) != 0) {
        fprintf(stderr, "paintbake demo: cannot write the summary\n");
        return CLI_EXIT_FAILURE;
    }
    return CLI_EXIT_OK;
}
