/* The baker: every test builds a small scene in a temporary directory,
 * bakes it, and reads the result back through the manifest and the texture
 * reader, comparing with the live shader (pb_shader_shade_grid) and with
 * hand-computed values. */
#include "bake_fixture.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>

static const double kTan15 = 0.26794919243112270;

/* A fronto-parallel quad of side s at depth d in a perspective view of
 * vertical fov 30 degrees and H pixels: it spans s * H / (2 d tan 15deg)
 * pixels along u and v everywhere (the projection is affine on that plane). */
PB_TEST(extent_hand_computed)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, 4, 64, 128, 0.0, 64));
    PB_CHECK(scene != NULL);
    if (!scene)
        return;
    pb_dice_workspace *ws = NULL;
    PB_CHECK(pb_dice_workspace_create(&ws, NULL) == PB_OK);
    double front = 0.5 * 64.0 / (2.0 * 5.0 * kTan15); /* 11.94 */
    double close = 0.5 * 128.0 / (2.0 * 0.45);        /* 71.1 */
    for (uint32_t ptex = 0; ptex < 16; ptex++) {
        double e = -1;
        PB_CHECK(pb_bake_quad_extent(scene, 0, ptex, 8, ws, &e, NULL) == PB_OK);
        uint32_t col = ptex % 4, row = ptex / 4;
        int in_close = col >= 2 && row >= 1 && row <= 2;
        PB_CHECK_NEAR(e, in_close ? close : front, 1e-6 * close);
        /* independent of the probe rate in the affine case */
        double e2 = -1;
        PB_CHECK(pb_bake_quad_extent(scene, 0, ptex, 3, ws, &e2, NULL) == PB_OK);
        PB_CHECK_NEAR(e2, e, 1e-9 * close);
    }
    PB_CHECK(pb_bake_level_for_extent(front, 256) == 4); /* 11.9 -> 16 */
    PB_CHECK(pb_bake_level_for_extent(close, 256) == 7); /* 71.1 -> 128 */
    PB_CHECK(pb_bake_level_for_extent(close, 64) == 6);  /* clamped */
    PB_CHECK(pb_bake_level_for_extent(16.0, 256) == 4);  /* exact powers stay */
    PB_CHECK(pb_bake_level_for_extent(16.000001, 256) == 5);
    PB_CHECK(pb_bake_level_for_extent(0.3, 256) == 0);
    PB_CHECK(pb_bake_level_for_extent(0.0, 256) == 0);
    PB_CHECK(pb_bake_level_for_extent(NAN, 256) == 0);
    PB_CHECK(pb_bake_level_for_extent(1e9, 4096) == 12);
    pb_dice_workspace_destroy(ws);

    /* the bake chose those K (max_resolution 64 from the scene) */
    char out[600];
    snprintf(out, sizeof out, "%s/out", dir);
    PB_CHECK(bf_bake(scene, NULL, out, NULL));
    cJSON *root = bf_manifest(out);
    PB_CHECK(root != NULL);
    if (root) {
        const cJSON *quads = cJSON_GetObjectItem(
            cJSON_GetArrayItem(cJSON_GetObjectItem(root, "subdivs"), 0), "quads");
        PB_CHECK(cJSON_GetArraySize(quads) == 16);
        for (int ptex = 0; ptex < 16; ptex++) {
            const cJSON *q = cJSON_GetArrayItem(quads, ptex);
            int col = ptex % 4, row = ptex / 4;
            int in_close = col >= 2 && row >= 1 && row <= 2;
            PB_CHECK(bf_int(q, 0) == ptex);
            PB_CHECK(bf_int(q, 3) == (in_close ? 6 : 4));
        }
        /* --max-res overrides the scene's */
        pb_bake_options o;
        memset(&o, 0, sizeof o);
        o.max_resolution = 8;
        PB_CHECK(bf_bake(scene, &o, out, NULL));
        cJSON_Delete(root);
        root = bf_manifest(out);
        quads = cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(root, "subdivs"), 0),
                                    "quads");
        for (int ptex = 0; ptex < 16; ptex++)
            PB_CHECK(bf_int(cJSON_GetArrayItem(quads, ptex), 3) == 3);
    }
    cJSON_Delete(root);
    pb_scene_destroy(scene);
}

/* A quad no view sees gets K = 0: a view looking away from the grid. */
PB_TEST(unseen_quads_k0)
{
    const char *dir = pt_temp_dir();
    const double zero[3] = {0, 0, 0};
    pt_write_grid_obj(dir, "grid.obj", 2, 1.0, 0.0, zero);
    pt_write_image(dir, "a.png", 256, 256, 3, bf_paint_r, NULL, 1);
    char json[2048];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3}],"
             " \"subdivs\": [{\"name\": \"g\", \"mesh\": \"grid.obj\", \"poses\": [{\"name\": "
             "\"ref\", \"views\": [{\"name\": \"away\", \"camera\": {\"eye\": [0,0,5], "
             "\"look_at\": [0,0,10], \"fov_y_deg\": 30}, \"paint\": {\"Cs\": \"a.png\"}}]}]}]}");
    pb_scene *scene = pt_read_scene(dir, json);
    PB_CHECK(scene != NULL);
    if (!scene)
        return;
    char out[600];
    snprintf(out, sizeof out, "%s/out", dir);
    pb_bake_stats st;
    PB_CHECK(bf_bake(scene, NULL, out, &st));
    PB_CHECK(st.quad_count == 4 && st.file_count == 1 && st.quads_shaded == 4);
    cJSON *root = bf_manifest(out);
    const cJSON *quads =
        cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(root, "subdivs"), 0), "quads");
    for (int i = 0; i < 4; i++)
        PB_CHECK(bf_int(cJSON_GetArrayItem(quads, i), 3) == 0);
    cJSON_Delete(root);
    pb_scene_destroy(scene);
}

static void check_layout(pb_bake_layout layout, pb_sample_mode mode, pb_texture_format format,
                         pb_texture_data data)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, 4, 64, 128, 0.0, 16));
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (!shader)
        return;
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.layout = layout;
    o.sample = mode;
    o.format = format;
    o.data = data;
    o.thread_count = 2;
    char out[600];
    snprintf(out, sizeof out, "%s/out", dir);
    pb_bake_stats st;
    PB_CHECK(bf_bake(scene, &o, out, &st));
    PB_CHECK(st.quads_shaded == 16 && st.quads_reused == 0);
    /* 12 quads at K=4 (16), 4 at K=6 clamped to 16: everything at K=4 */
    size_t checked = bf_check_values(out, scene, shader, data);
    PB_CHECK(checked == 16 * 2 * 5);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

PB_TEST(atlas_centers_tiff_half)
{
    check_layout(PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF, PB_TEXTURE_HALF);
}
PB_TEST(atlas_centers_tiff_float)
{
    check_layout(PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF, PB_TEXTURE_FLOAT);
}
PB_TEST(atlas_centers_tiff_uint16)
{
    check_layout(PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF, PB_TEXTURE_UINT16);
}
PB_TEST(atlas_vertices_tiff_float)
{
    check_layout(PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_VERTICES, PB_TEXTURE_TIFF, PB_TEXTURE_FLOAT);
}
PB_TEST(atlas_centers_exr_half)
{
    check_layout(PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_EXR, PB_TEXTURE_HALF);
}
PB_TEST(atlas_vertices_exr_float)
{
    check_layout(PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_VERTICES, PB_TEXTURE_EXR, PB_TEXTURE_FLOAT);
}
PB_TEST(perquad_centers_tiff_half)
{
    check_layout(PB_BAKE_LAYOUT_PERQUAD, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF, PB_TEXTURE_HALF);
}
PB_TEST(perquad_vertices_tiff_float)
{
    check_layout(PB_BAKE_LAYOUT_PERQUAD, PB_SAMPLE_VERTICES, PB_TEXTURE_TIFF, PB_TEXTURE_FLOAT);
}
PB_TEST(perquad_centers_exr_float)
{
    check_layout(PB_BAKE_LAYOUT_PERQUAD, PB_SAMPLE_CENTERS, PB_TEXTURE_EXR, PB_TEXTURE_FLOAT);
}

/* max_resolution 64: 12 quads at K=4 and 4 at K=6 give one atlas per K and
 * variable, each with its quads in a near-square grid. */
PB_TEST(one_file_per_distinct_k)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, 4, 64, 128, 0.0, 64));
    char out[600];
    snprintf(out, sizeof out, "%s/out", dir);
    pb_bake_stats st;
    PB_CHECK(scene && bf_bake(scene, NULL, out, &st));
    PB_CHECK(st.file_count == 4);
    cJSON *root = bf_manifest(out);
    const cJSON *f;
    int seen4 = 0, seen6 = 0;
    cJSON_ArrayForEach(f, cJSON_GetObjectItem(root, "files"))
    {
        int k = (int)cJSON_GetObjectItem(f, "K")->valuedouble;
        int count = (int)cJSON_GetObjectItem(f, "quad_count")->valuedouble;
        int cols = (int)cJSON_GetObjectItem(f, "cols")->valuedouble;
        int rows = (int)cJSON_GetObjectItem(f, "rows")->valuedouble;
        if (k == 4) {
            seen4++;
            PB_CHECK(count == 12 && cols == 4 && rows == 3);
        } else if (k == 6) {
            seen6++;
            PB_CHECK(count == 4 && cols == 2 && rows == 2);
        } else {
            PB_CHECK(!"unexpected K");
        }
        /* the file describes itself: K and its quad table */
        char path[1200];
        bf_file_path(path, sizeof path, out, f);
        pb_texture *tex = NULL;
        PB_CHECK(pb_texture_open(path, NULL, &tex, NULL) == PB_OK);
        if (tex) {
            const pb_texture_meta *mk = pb_texture_find_meta(tex, "K");
            const pb_texture_meta *mq = pb_texture_find_meta(tex, "quads");
            PB_CHECK(mk && mk->type == PB_TEXTURE_META_INT && mk->int_value == k);
            PB_CHECK(mq && mq->type == PB_TEXTURE_META_STRING);
            cJSON *table = mq ? cJSON_Parse(mq->string_value) : NULL;
            PB_CHECK(table && cJSON_GetArraySize(table) == count);
            cJSON_Delete(table);
            const pb_texture_info *info = pb_texture_get_info(tex);
            PB_CHECK(info->level_count == (size_t)k + 1);
            PB_CHECK(info->levels[0].width == (uint32_t)(cols << k) &&
                     info->levels[0].height == (uint32_t)(rows << k));
            /* the coarsest level has one texel per quad */
            PB_CHECK(info->levels[k].width == (uint32_t)cols &&
                     info->levels[k].height == (uint32_t)rows);
            pb_texture_close(tex);
        }
    }
    PB_CHECK(seen4 == 2 && seen6 == 2);
    cJSON_Delete(root);
    /* and the values of both K groups (levels up to 2^6) */
    pb_shader *shader = pt_live(scene);
    PB_CHECK(bf_check_values(out, scene, shader, PB_TEXTURE_HALF) == (12 * 5 + 4 * 7) * 2);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* The coarsest atlas level is the 1x1 bake of each quad: the quad's
 * one-micropolygon value, at its slot. */
PB_TEST(coarsest_level_is_1x1_bake)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, 4, 64, 128, 0.0, 8));
    pb_shader *shader = pt_live(scene);
    char out[600];
    snprintf(out, sizeof out, "%s/out", dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.data = PB_TEXTURE_FLOAT;
    PB_CHECK(shader && bf_bake(scene, &o, out, NULL));
    char path[1200];
    snprintf(path, sizeof path, "%s/grid/Cs.k3.tx", out);
    uint32_t w = 0, h = 0, ch = 0;
    float *top = bf_read_level(path, 3, &w, &h, &ch);
    PB_CHECK(top && w == 4 && h == 4 && ch == 4);
    pb_shader_workspace *ws = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    for (uint32_t ptex = 0; top && ptex < 16; ptex++) {
        float *one = pt_shade(shader, ws, ptex, 1, PB_SAMPLE_CENTERS, 0);
        for (uint32_t c = 0; one && c < 4; c++)
            PB_CHECK(top[ptex * 4 + c] == one[c]); /* slot (ptex % 4, ptex / 4) */
        free(one);
    }
    free(top);
    pb_shader_workspace_destroy(ws);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

/* Vertices mode: the u = 1 column of quad (i, j) and the u = 0 column of
 * quad (i + 1, j) are the same points; so are v = 1 and v = 0 rows of
 * vertical neighbours.  Their baked values must be identical. */
PB_TEST(vertices_shared_edges_identical)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, 4, 64, 128, 0.0, 16));
    char out[600];
    snprintf(out, sizeof out, "%s/out", dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.sample = PB_SAMPLE_VERTICES;
    o.data = PB_TEXTURE_FLOAT;
    PB_CHECK(scene && bf_bake(scene, &o, out, NULL));
    const char *files[2] = {"grid/Cs.k4.tx", "grid/m.k4.tx"};
    size_t compared = 0, differ = 0;
    double worst = 0;
    for (int fi = 0; fi < 2; fi++) {
        char path[1200];
        snprintf(path, sizeof path, "%s/%s", out, files[fi]);
        for (uint32_t j = 0; j <= 4; j++) {
            uint32_t w = 0, h = 0, ch = 0;
            float *L = bf_read_level(path, 4 - j, &w, &h, &ch);
            uint32_t b = (1u << j) + 1;
            PB_CHECK(L && w == 4 * b && h == 4 * b);
            if (!L)
                continue;
            for (uint32_t q = 0; q < 16; q++) {
                uint32_t col = q % 4, row = q / 4;
                for (uint32_t t = 0; t < b; t++)
                    for (uint32_t c = 0; c < ch; c++) {
                        if (col < 3) { /* right neighbour */
                            float a = L[(((size_t)row * b + t) * w + col * b + b - 1) * ch + c];
                            float n = L[(((size_t)row * b + t) * w + (col + 1) * b) * ch + c];
                            compared++;
                            differ += a != n;
                            worst = fmax(worst, fabs((double)a - n));
                        }
                        if (row < 3) { /* the quad above in v */
                            float a = L[(((size_t)row * b + b - 1) * w + col * b + t) * ch + c];
                            float n = L[(((size_t)(row + 1) * b) * w + col * b + t) * ch + c];
                            compared++;
                            differ += a != n;
                            worst = fmax(worst, fabs((double)a - n));
                        }
                    }
            }
            free(L);
        }
    }
    if (differ)
        fprintf(stderr, "%zu of %zu shared edge values differ (worst %g)\n", differ, compared,
                worst);
    PB_CHECK(compared > 1000);
    PB_CHECK(differ == 0);
    pb_scene_destroy(scene);
}

/* 1 and 2 threads give byte-identical files and manifests. */
PB_TEST(threads_bit_identical)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, 6, 64, 128, 0.0, 32));
    char a[600], b[600];
    snprintf(a, sizeof a, "%s/one", dir);
    snprintf(b, sizeof b, "%s/two", dir);
    for (int layout = 0; layout < 2; layout++) {
        pb_bake_options o;
        memset(&o, 0, sizeof o);
        o.layout = (pb_bake_layout)layout;
        o.thread_count = 1;
        PB_CHECK(scene && bf_bake(scene, &o, a, NULL));
        o.thread_count = 2;
        PB_CHECK(scene && bf_bake(scene, &o, b, NULL));
        PB_CHECK(bakes_equal(a, b));
    }
    pb_scene_destroy(scene);
}

/* Change the close-up view's paint: an incremental rebake shades exactly
 * the 4 quads that view sees (cols 2-3, rows 1-2 of the 4x4 grid: it spans
 * x in [0.05, 0.95], y in [-0.45, 0.45]), reuses the 12 others, and gives
 * the same files as a full rebake. */
PB_TEST(incremental_rebake)
{
    const char *dir = pt_temp_dir();
    const char *path = bf_write_scene(dir, 4, 64, 128, 0.0, 16);
    pb_scene *scene = pt_read_scene_file(path);
    char out[600], full[600];
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(full, sizeof full, "%s/full", dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.flags = PB_BAKE_INCREMENTAL; /* no previous bake: shades everything */
    pb_bake_stats st;
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    PB_CHECK(st.quads_shaded == 16 && st.quads_reused == 0);
    /* unchanged inputs: everything reused, same bytes */
    PB_CHECK(bf_bake(scene, &o, out, &st));
    PB_CHECK(st.quads_shaded == 0 && st.quads_reused == 16);
    pb_scene_destroy(scene);

    bf_write_scene(dir, 4, 64, 128, 1.5, 16); /* new close.png */
    scene = pt_read_scene_file(path);
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    PB_CHECK(st.quads_shaded == 4 && st.quads_reused == 12);
    cJSON *root = bf_manifest(out);
    (void)root;
    cJSON_Delete(root);
    memset(&o, 0, sizeof o);
    PB_CHECK(bf_bake(scene, &o, full, &st));
    PB_CHECK(st.quads_shaded == 16);
    PB_CHECK(bakes_equal(out, full));
    /* and the values are the new paint's */
    pb_shader *shader = pt_live(scene);
    PB_CHECK(bf_check_values(out, scene, shader, PB_TEXTURE_HALF) == 16 * 5 * 2);
    /* reuse reads any old layout and format: atlas TIFF -> per-quad OpenEXR */
    memset(&o, 0, sizeof o);
    o.flags = PB_BAKE_INCREMENTAL;
    o.layout = PB_BAKE_LAYOUT_PERQUAD;
    o.format = PB_TEXTURE_EXR;
    PB_CHECK(bf_bake(scene, &o, out, &st));
    PB_CHECK(st.quads_shaded == 0 && st.quads_reused == 16 && st.file_count == 32);
    PB_CHECK(bf_check_values(out, scene, shader, PB_TEXTURE_HALF) == 16 * 5 * 2);
    /* a different data type changes every hash: nothing is reused */
    o.data = PB_TEXTURE_FLOAT;
    PB_CHECK(bf_bake(scene, &o, out, &st));
    PB_CHECK(st.quads_shaded == 16 && st.quads_reused == 0);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

static void sleep_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

static int run_cli(const char *const *args)
{
    pid_t pid = fork();
    if (pid == 0) {
        execv(PB_CLI_PATH, (char *const *)args);
        _exit(127);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/* A bake killed with SIGKILL half-way leaves the previous output as it was,
 * byte for byte (and readable); the next bake succeeds.  (32 x 32 quads:
 * the bake must still be shading 300 ms after it started; without a
 * per-file fsync, 16 x 16 was sometimes done by then.) */
PB_TEST(killed_bake_leaves_old_output)
{
    const char *dir = pt_temp_dir();
    const char *scene_path = bf_write_scene(dir, 32, 256, 512, 0.0, 64);
    char out[600], copy[600], cmd[2048];
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(copy, sizeof copy, "%s/copy", dir);
    const char *first[] = {PB_CLI_PATH, "bake", scene_path, "-o", out,
                           "--max-res", "4",    "--quiet",  NULL};
    PB_CHECK(run_cli(first) == 0);
    snprintf(cmd, sizeof cmd, "cp -a '%s' '%s'", out, copy);
    PB_CHECK(system(cmd) == 0);

    pid_t pid = fork();
    if (pid == 0) {
        int fd = open("/dev/null", O_WRONLY);
        dup2(fd, 1);
        dup2(fd, 2);
        execl(PB_CLI_PATH, PB_CLI_PATH, "bake", scene_path, "-o", out, "--threads", "1",
              (char *)NULL);
        _exit(127);
    }
    char tmp[1100];
    struct stat st;
    int appeared = 0;
    for (int i = 0; i < 2000 && !appeared; i++) {
        appeared = bf_tmp_dir_of(out, (long)pid, tmp, sizeof tmp);
        sleep_ms(5);
    }
    sleep_ms(300); /* well inside the shading stage */
    int status = 0;
    int running = waitpid(pid, &status, WNOHANG) == 0;
    PB_CHECK(appeared);
    PB_CHECK(running); /* else the scene is too small to kill the bake half-way */
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    PB_CHECK(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
    snprintf(cmd, sizeof cmd, "diff -r '%s' '%s'", out, copy);
    PB_CHECK(system(cmd) == 0);
    PB_CHECK(bakes_equal(out, copy));
    /* the killed bake's directory is left behind, named for what it is */
    PB_CHECK(stat(tmp, &st) == 0 && S_ISDIR(st.st_mode));
    PB_CHECK(run_cli(first) == 0);
}

/* A pid that no process has (a child that already exited and was reaped). */
static pid_t dead_pid(void)
{
    pid_t pid = fork();
    if (pid == 0)
        _exit(0);
    waitpid(pid, NULL, 0);
    return pid;
}

static void make_tmp_dir(const char *path, int marked)
{
    char file[800];
    PB_CHECK(mkdir(path, 0777) == 0);
    snprintf(file, sizeof file, "%s/%s", path, marked ? PB_BAKE_TMP_MARKER : "keep.txt");
    FILE *f = fopen(file, "w");
    PB_CHECK(f != NULL);
    if (f)
        fclose(f);
}

/* Temporary directories of killed bakes: the next bake into the same output
 * removes those of dead processes that carry the marker, and leaves alone
 * an unmarked one, a marked one of a live process (maybe still baking) and
 * one whose name is not OUT.tmp-<pid>. */
PB_TEST(stale_tmp_dirs_removed)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, 2, 64, 128, 0.0, 4));
    char out[600], stale[700], unmarked[700], alive[700], other[700];
    snprintf(out, sizeof out, "%s/out", dir);
    PB_CHECK(scene && bf_bake(scene, NULL, out, NULL));
    pid_t sleeper = fork();
    if (sleeper == 0) {
        sleep(30);
        _exit(0);
    }
    snprintf(stale, sizeof stale, "%s.tmp-%ld", out, (long)dead_pid());
    snprintf(unmarked, sizeof unmarked, "%s.tmp-%ld", out, (long)dead_pid());
    snprintf(alive, sizeof alive, "%s.tmp-%ld", out, (long)sleeper);
    snprintf(other, sizeof other, "%s.tmp-%ldx", out, (long)dead_pid());
    make_tmp_dir(stale, 1);
    make_tmp_dir(unmarked, 0);
    make_tmp_dir(alive, 1);
    make_tmp_dir(other, 1);
    PB_CHECK(bf_bake(scene, NULL, out, NULL));
    struct stat st;
    PB_CHECK(stat(stale, &st) != 0 && errno == ENOENT);
    PB_CHECK(stat(unmarked, &st) == 0 && S_ISDIR(st.st_mode));
    PB_CHECK(stat(alive, &st) == 0 && S_ISDIR(st.st_mode));
    PB_CHECK(stat(other, &st) == 0 && S_ISDIR(st.st_mode));
    /* the marker never ends up in the output */
    char marker[700];
    snprintf(marker, sizeof marker, "%s/%s", out, PB_BAKE_TMP_MARKER);
    PB_CHECK(stat(marker, &st) != 0);
    kill(sleeper, SIGKILL);
    waitpid(sleeper, NULL, 0);
    pb_scene_destroy(scene);
}

/* options.abort_flag: a bake asked to stop fails with its own code (not an
 * i/o error) and a message saying so, removes its temporary directory and
 * leaves the previous output as it was. */
PB_TEST(abort_flag_cancels)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, 2, 64, 128, 0.0, 4));
    char out[600], copy[600], cmd[1400], tmp[1100];
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(copy, sizeof copy, "%s/copy", dir);
    PB_CHECK(scene && bf_bake(scene, NULL, out, NULL));
    snprintf(cmd, sizeof cmd, "cp -a '%s' '%s'", out, copy);
    PB_CHECK(system(cmd) == 0);
    volatile sig_atomic_t stop = 1;
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.abort_flag = &stop;
    pb_error err;
    pb_error_clear(&err);
    PB_CHECK(pb_bake_run(scene, &o, out, NULL, NULL, NULL, &err) == PB_ERR_CANCELLED);
    PB_CHECK(err.code == PB_ERR_CANCELLED);
    PB_CHECK_STR_CONTAINS(err.message, "bake cancelled");
    PB_CHECK(strcmp(pb_result_string(PB_ERR_CANCELLED), "cancelled") == 0);
    PB_CHECK(!bf_tmp_dir_of(out, (long)getpid(), tmp, sizeof tmp));
    snprintf(cmd, sizeof cmd, "diff -r '%s' '%s'", out, copy);
    PB_CHECK(system(cmd) == 0);
    pb_scene_destroy(scene);
}

/* SIGTERM half-way through a CLI bake: the CLI stops the bake, which removes
 * its temporary directory; the previous output is untouched, byte for byte;
 * the process then ends by the signal, after saying why on stderr. */
PB_TEST(sigterm_removes_tmp_dir)
{
    const char *dir = pt_temp_dir();
    const char *scene_path = bf_write_scene(dir, 32, 256, 512, 0.0, 64);
    char out[600], copy[600], cmd[2048], log[700];
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(copy, sizeof copy, "%s/copy", dir);
    snprintf(log, sizeof log, "%s/stderr.txt", dir);
    const char *first[] = {PB_CLI_PATH, "bake", scene_path, "-o", out,
                           "--max-res", "4",    "--quiet",  NULL};
    PB_CHECK(run_cli(first) == 0);
    snprintf(cmd, sizeof cmd, "cp -a '%s' '%s'", out, copy);
    PB_CHECK(system(cmd) == 0);
    pid_t pid = fork();
    if (pid == 0) {
        int fd = open("/dev/null", O_WRONLY);
        int efd = open(log, O_WRONLY | O_CREAT | O_TRUNC, 0666);
        dup2(fd, 1);
        dup2(efd, 2);
        execl(PB_CLI_PATH, PB_CLI_PATH, "bake", scene_path, "-o", out, "--threads", "1", "--quiet",
              (char *)NULL);
        _exit(127);
    }
    char tmp[1100];
    struct stat st;
    int appeared = 0;
    for (int i = 0; i < 2000 && !appeared; i++) {
        appeared = bf_tmp_dir_of(out, (long)pid, tmp, sizeof tmp);
        sleep_ms(5);
    }
    sleep_ms(300); /* well inside the shading stage */
    int status = 0;
    PB_CHECK(appeared);
    PB_CHECK(waitpid(pid, &status, WNOHANG) == 0); /* still baking */
    kill(pid, SIGTERM);
    waitpid(pid, &status, 0);
    PB_CHECK(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM);
    PB_CHECK(stat(tmp, &st) != 0 && errno == ENOENT);
    snprintf(cmd, sizeof cmd, "diff -r '%s' '%s'", out, copy);
    PB_CHECK(system(cmd) == 0);
    PB_CHECK(bakes_equal(out, copy));
    size_t n = 0;
    char *text = pt_read_file(log, &n);
    PB_CHECK(text != NULL);
    if (text)
        PB_CHECK_STR_CONTAINS(text, "cancelled");
    free(text);
}

/* OpenImageIO agrees: `iinfo -v` reports every centers atlas as MIP-mapped
 * with the right level sizes, every file with our tile size, and OpenImageIO's ImageInput returns
 * the values our reader returns (which the layout tests compare with the live shader) at every
 * level and subimage. */
static void check_oiio_file(const char *path, const pb_texture_info *info, pb_texture *tex,
                            int mipmapped)
{
    char cmd[1400], line[8192];
    if (PB_IINFO[0]) {
        snprintf(cmd, sizeof cmd, "'%s' -v '%s'", PB_IINFO, path);
        FILE *p = popen(cmd, "r");
        PB_CHECK(p != NULL);
        char expect[1024] = "MIP-map levels:";
        for (size_t l = 0; mipmapped && l < info->level_count; l++) {
            size_t n = strlen(expect);
            snprintf(expect + n, sizeof expect - n, " %ux%u", (unsigned)info->levels[l].width,
                     (unsigned)info->levels[l].height);
        }
        char tiles[64];
        snprintf(tiles, sizeof tiles, "tile size: %u x %u", (unsigned)info->tile_width,
                 (unsigned)info->tile_height);
        int found = 0, subimages = 0, tiles_found = 0;
        while (p && fgets(line, sizeof line, p)) {
            line[strcspn(line, "\n")] = '\0';
            const char *t = line + strspn(line, " ");
            if (mipmapped && strcmp(t, expect) == 0)
                found = 1;
            tiles_found |= strcmp(t, tiles) == 0;
            if (strstr(line, "subimages"))
                subimages = 1;
        }
        PB_CHECK(p && pclose(p) == 0);
        if (!tiles_found)
            fprintf(stderr, "%s: iinfo -v did not print '%s'\n", path, tiles);
        PB_CHECK(tiles_found);
        if (mipmapped) {
            if (!found)
                fprintf(stderr, "%s: iinfo -v did not print '%s'\n", path, expect);
            PB_CHECK(found);
        } else {
            PB_CHECK(subimages);
        }
    } else {
        PB_CHECK(!"iinfo (openimageio-tools) not found");
    }
    if (!PB_OIIO_DUMP[0]) {
        fprintf(stderr, "note: no OpenImageIO reader built, values not compared\n");
        return;
    }
    snprintf(cmd, sizeof cmd, "'%s' '%s'", PB_OIIO_DUMP, path);
    FILE *p = popen(cmd, "r");
    PB_CHECK(p != NULL);
    size_t levels_seen = 0, mismatches = 0, values = 0;
    float *ours = NULL;
    int map[PB_TEXTURE_MAX_CHANNELS];
    uint32_t w = 0, h = 0, nch = 0, texel = 0;
    while (p && fgets(line, sizeof line, p)) {
        if (strncmp(line, "level ", 6) == 0) {
            int s = 0, m = 0, ww = 0, hh = 0, cc = 0, used = 0;
            sscanf(line, "level %d %d %d %d %d%n", &s, &m, &ww, &hh, &cc, &used);
            size_t l = mipmapped ? (size_t)m : (size_t)s;
            PB_CHECK((mipmapped ? s == 0 : m == 0) && l < info->level_count);
            PB_CHECK(cc == (int)info->channel_count);
            if (l >= info->level_count || cc != (int)info->channel_count)
                break;
            w = (uint32_t)ww;
            h = (uint32_t)hh;
            nch = (uint32_t)cc;
            PB_CHECK(w == info->levels[l].width && h == info->levels[l].height);
            /* channels: by name where the file has names OIIO reports (EXR) */
            char *names = line + used;
            for (uint32_t c = 0; c < nch; c++) {
                char name[64] = "";
                int n = 0;
                sscanf(names, " %63s%n", name, &n);
                names += n;
                map[c] = (int)c;
                if (info->format == PB_TEXTURE_EXR)
                    for (uint32_t k = 0; k < nch; k++)
                        if (strcmp(info->channel_names[k], name) == 0)
                            map[c] = (int)k;
            }
            free(ours);
            size_t count = (size_t)w * h * nch;
            ours = malloc(count * sizeof(float));
            PB_CHECK(ours && pb_texture_read_level(tex, l, ours, count, NULL) == PB_OK);
            texel = 0;
            levels_seen++;
            continue;
        }
        if (!ours || texel >= w * h)
            continue;
        char *q = line;
        for (uint32_t c = 0; c < nch; c++) {
            float v = strtof(q, &q);
            values++;
            /* integers: OpenImageIO scales by 1/255 differently (1 ulp) */
            float o = ours[(size_t)texel * nch + map[c]];
            int integer = info->data == PB_TEXTURE_UINT8 || info->data == PB_TEXTURE_UINT16;
            if (integer ? fabsf(v - o) > 2e-7f : v != o) {
                if (mismatches++ < 5)
                    fprintf(stderr, "%s: texel %u channel %u: OIIO %.9g ours %.9g\n", path, texel,
                            c, v, ours[(size_t)texel * nch + map[c]]);
            }
        }
        texel++;
    }
    free(ours);
    PB_CHECK(p && pclose(p) == 0);
    PB_CHECK(levels_seen == info->level_count);
    PB_CHECK(values > 0 && mismatches == 0);
}

PB_TEST(oiio_agrees)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, 5, 64, 128, 0.0, 32));
    PB_CHECK(scene != NULL);
    struct {
        pb_texture_format format;
        pb_sample_mode sample;
        pb_texture_data data;
    } cases[] = {{PB_TEXTURE_TIFF, PB_SAMPLE_CENTERS, PB_TEXTURE_HALF},
                 {PB_TEXTURE_EXR, PB_SAMPLE_CENTERS, PB_TEXTURE_HALF},
                 {PB_TEXTURE_TIFF, PB_SAMPLE_VERTICES, PB_TEXTURE_FLOAT}};
    for (size_t i = 0; scene && i < sizeof cases / sizeof cases[0]; i++) {
        pb_bake_options o;
        memset(&o, 0, sizeof o);
        o.format = cases[i].format;
        o.sample = cases[i].sample;
        o.data = cases[i].data;
        char out[600];
        snprintf(out, sizeof out, "%s/out%zu", dir, i);
        PB_CHECK(bf_bake(scene, &o, out, NULL));
        cJSON *root = bf_manifest(out);
        const cJSON *f;
        int files = 0;
        cJSON_ArrayForEach(f, cJSON_GetObjectItem(root, "files"))
        {
            /* the 3-channel variable only: each OpenImageIO start-up costs
             * about a second on a loaded machine */
            if (cJSON_GetObjectItem(f, "variable")->valuedouble != 0)
                continue;
            char path[1200];
            bf_file_path(path, sizeof path, out, f);
            pb_texture *tex = NULL;
            PB_CHECK(pb_texture_open(path, NULL, &tex, NULL) == PB_OK);
            if (!tex)
                continue;
            check_oiio_file(path, pb_texture_get_info(tex), tex,
                            cases[i].sample == PB_SAMPLE_CENTERS);
            pb_texture_close(tex);
            files++;
        }
        PB_CHECK(files >= 2);
        cJSON_Delete(root);
    }
    pb_scene_destroy(scene);
}

/* Runs `paintbake ARGS` through the shell; returns the exit code and the
 * combined output in `out`. */
static int cli_output(const char *args, char *out, size_t size)
{
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "'%s' %s 2>&1", PB_CLI_PATH, args);
    FILE *p = popen(cmd, "r");
    size_t n = p ? fread(out, 1, size - 1, p) : 0;
    out[n] = '\0';
    int status = p ? pclose(p) : -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

PB_TEST(cli_usage_summary_and_refusal)
{
    const char *dir = pt_temp_dir();
    const char *scene = bf_write_scene(dir, 3, 64, 128, 0.0, 16);
    char args[2048], out[8192];
    snprintf(args, sizeof args, "bake '%s' -o '%s/o' --format exr --data uint8", scene, dir);
    PB_CHECK(cli_output(args, out, sizeof out) == 2);
    PB_CHECK_STR_CONTAINS(out, "OpenEXR has no 8- or 16-bit integer channels");
    snprintf(args, sizeof args, "bake '%s'", scene);
    PB_CHECK(cli_output(args, out, sizeof out) == 2);
    PB_CHECK_STR_CONTAINS(out, "-o OUT is required");
    snprintf(args, sizeof args, "bake '%s' -o '%s/o' --max-res 48", scene, dir);
    PB_CHECK(cli_output(args, out, sizeof out) == 2);
    PB_CHECK_STR_CONTAINS(out, "not a power of two");
    snprintf(args, sizeof args, "bake '%s' -o '%s/o' --layout atlas --pattern x", scene, dir);
    PB_CHECK(cli_output(args, out, sizeof out) == 2);
    snprintf(args, sizeof args, "bake '%s' -o '%s/o' --layout perquad --pattern '{face}.tx'", scene,
             dir);
    PB_CHECK(cli_output(args, out, sizeof out) == 1);
    PB_CHECK_STR_CONTAINS(out, "gives the same file");
    snprintf(args, sizeof args, "bake '%s' -o '%s/o' --layout perquad --pattern '../{ptex}'", scene,
             dir);
    PB_CHECK(cli_output(args, out, sizeof out) == 1);
    PB_CHECK_STR_CONTAINS(out, "relative paths");

    /* a run: no progress when not a terminal within a short bake, one summary */
    snprintf(args, sizeof args, "bake '%s' -o '%s/o' --threads 2", scene, dir);
    PB_CHECK(cli_output(args, out, sizeof out) == 0);
    PB_CHECK_STR_CONTAINS(out, "baked 9 quads (9 shaded, 0 reused, 0 holes) into 2 files");
    snprintf(args, sizeof args, "bake '%s' -o '%s/o' --incremental --quiet", scene, dir);
    PB_CHECK(cli_output(args, out, sizeof out) == 0);
    PB_CHECK_STR_CONTAINS(out, "(0 shaded, 9 reused");

    /* a directory that is not a bake is never replaced */
    char user_dir[200], keep[300];
    snprintf(user_dir, sizeof user_dir, "%.150s/mine", dir);
    mkdir(user_dir, 0777);
    snprintf(keep, sizeof keep, "%s/precious.txt", user_dir);
    pt_write_text(user_dir, "precious.txt", "keep me\n");
    snprintf(args, sizeof args, "bake '%s' -o '%s'", scene, user_dir);
    PB_CHECK(cli_output(args, out, sizeof out) == 1);
    PB_CHECK_STR_CONTAINS(out, "refusing to replace it");
    struct stat st;
    PB_CHECK(stat(keep, &st) == 0);
}

/* --compression: the zlib level reaches the files (level 9 files are
 * smaller than level 1 files, uncompressed ones larger than both) and the
 * values do not depend on it; bad levels and names are usage errors. */
static unsigned long long summary_bytes(const char *out)
{
    const char *p = strstr(out, "files, ");
    return p ? strtoull(p + 7, NULL, 10) : 0;
}

PB_TEST(cli_compression_levels)
{
    const char *dir = pt_temp_dir();
    const char *scene = bf_write_scene(dir, 3, 64, 128, 0.0, 16);
    static const char *const choices[3] = {"zip:1", "zip:9", "none"};
    unsigned long long bytes[3] = {0, 0, 0};
    char args[2048], out[8192];
    for (int i = 0; i < 3; i++) {
        snprintf(args, sizeof args, "bake '%s' -o '%s/c%d' --compression %s --data float", scene,
                 dir, i, choices[i]);
        PB_CHECK(cli_output(args, out, sizeof out) == 0);
        bytes[i] = summary_bytes(out);
    }
    fprintf(stderr, "bytes: zip:1 %llu, zip:9 %llu, none %llu\n", bytes[0], bytes[1], bytes[2]);
    PB_CHECK(bytes[1] > 0 && bytes[1] < bytes[0] && bytes[0] < bytes[2]);
    char path[3][800];
    for (int i = 0; i < 3; i++)
        snprintf(path[i], sizeof path[i], "%s/c%d/grid/Cs.k4.tx", dir, i);
    for (size_t l = 0; l < 5; l++) {
        uint32_t w[3] = {0}, h[3] = {0}, ch[3] = {0};
        float *L[3];
        for (int i = 0; i < 3; i++)
            L[i] = bf_read_level(path[i], l, &w[i], &h[i], &ch[i]);
        PB_CHECK(L[0] && L[1] && L[2]);
        for (int i = 1; i < 3 && L[0] && L[i]; i++)
            PB_CHECK(w[i] == w[0] && h[i] == h[0] && ch[i] == ch[0] &&
                     memcmp(L[i], L[0], (size_t)w[0] * h[0] * ch[0] * sizeof(float)) == 0);
        for (int i = 0; i < 3; i++)
            free(L[i]);
    }
    snprintf(args, sizeof args, "bake '%s' -o '%s/x' --compression zip:0", scene, dir);
    PB_CHECK(cli_output(args, out, sizeof out) == 2);
    PB_CHECK_STR_CONTAINS(out, "out of range 1..9");
    snprintf(args, sizeof args, "bake '%s' -o '%s/x' --compression piz", scene, dir);
    PB_CHECK(cli_output(args, out, sizeof out) == 2);
    PB_CHECK_STR_CONTAINS(out, "exists only for OpenEXR");
    snprintf(args, sizeof args, "bake '%s' -o '%s/x' --compression rle:2 --format exr", scene, dir);
    PB_CHECK(cli_output(args, out, sizeof out) == 2);
    PB_CHECK_STR_CONTAINS(out, "only zip and zips take a level");
}

/* Triangles split into 3 quads each and a hole: every quad with surface is
 * baked and matches the live shader; the hole is listed with K = -1 and is
 * in no file. */
PB_TEST(triangles_and_holes)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = bf_read_holes_scene(dir);
    pb_shader *shader = pt_live(scene);
    PB_CHECK(shader != NULL);
    if (!shader)
        return;
    const size_t quads = pb_subdiv_quad_count(scene->subdivs[0].subdiv);
    PB_CHECK(quads == 3 + 3 + 8);
    for (int mode = 0; mode < 2; mode++) {
        pb_bake_options o;
        memset(&o, 0, sizeof o);
        o.sample = (pb_sample_mode)mode;
        o.data = PB_TEXTURE_FLOAT;
        char out[600];
        snprintf(out, sizeof out, "%s/out%d", dir, mode);
        pb_bake_stats st;
        PB_CHECK(bf_bake(scene, &o, out, &st));
        PB_CHECK(st.quad_count == quads && st.hole_count == 1 && st.quads_shaded == quads - 1);
        PB_CHECK(bf_check_values(out, scene, shader, PB_TEXTURE_FLOAT) > 0);
        cJSON *root = bf_manifest(out);
        const cJSON *qs = cJSON_GetObjectItem(
            cJSON_GetArrayItem(cJSON_GetObjectItem(root, "subdivs"), 0), "quads");
        int holes = 0;
        const cJSON *q;
        cJSON_ArrayForEach(q, qs)
        {
            if (bf_int(q, 3) == -1) {
                holes++;
                PB_CHECK(bf_int(q, 1) == 6 && cJSON_GetArraySize(cJSON_GetArrayItem(q, 7)) == 0);
            }
        }
        PB_CHECK(holes == 1);
        /* the triangles' sub-quads: faces 0 and 1, quads 0..2 */
        PB_CHECK(bf_int(cJSON_GetArrayItem(qs, 4), 1) == 1 &&
                 bf_int(cJSON_GetArrayItem(qs, 4), 2) == 1);
        cJSON_Delete(root);
    }
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
}

typedef struct shared_point {
    double P[3];
    uint32_t quad, index;
} shared_point;

static int compare_points(const void *a, const void *b)
{
    const shared_point *x = a, *y = b;
    for (int c = 0; c < 3; c++)
        if (x->P[c] != y->P[c])
            return x->P[c] < y->P[c] ? -1 : 1;
    return 0;
}

/* Vertices mode on closed surfaces with extraordinary vertices: the
 * OpenSubdiv cube (valence-3 corners), the pyramid (triangles, whose
 * sub-quads meet at valence-3 centres, and creases) and smoothtris0 (80
 * triangles, valence 5 and 6), 6 views each.  Wherever grid vertices of
 * different quads are the same limit point (within 1e-9), at every rate,
 * their baked values are identical whatever the quads' orientations: along
 * edges (two quads) and at corners, extraordinary ones included (three or
 * more quads), where the live shader shades the point from the vertex's
 * data alone (docs/live-paint.md, "Shared grid vertices").  Exact equality
 * of the stored floats is the right bar: every quad computes the value from
 * bit-identical inputs, so there is no rounding to allow for.
 *
 * Not compared: points on the edge between a quad face and an n-gon (the
 * pyramid's base), where the quad's edge is two sub-quad edges, so at one
 * rate the quad's micropolygons are twice the sub-quads' and the values
 * are filtered at different widths on purpose (docs/live-paint.md); they
 * are counted and their largest difference printed. */
static void check_shared_points(const char *mesh_name, int distance)
{
    const char *dir = pt_temp_dir();
    char json[4096], mesh[600];
    snprintf(mesh, sizeof mesh, "%s/%s", PB_TEST_MESHES, mesh_name);
    size_t n = (size_t)snprintf(json, sizeof json,
                                "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", "
                                "\"channels\": 3}], \"subdivs\": [{\"name\": \"cube\", \"mesh\": "
                                "\"%s\", \"poses\": [{\"name\": \"ref\", \"views\": [",
                                mesh);
    static const int eyes[6][3] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                   {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
    for (int v = 0; v < 6; v++) {
        char name[32];
        snprintf(name, sizeof name, "v%d.png", v);
        double phase = v;
        pt_write_image(dir, name, 64, 64, 3, bf_paint_r, &phase, 1);
        n += (size_t)snprintf(json + n, sizeof json - n,
                              "%s{\"name\": \"v%d\", \"camera\": {\"eye\": [%d,%d,%d], "
                              "\"look_at\": [0,0,0], \"up\": [%d,%d,0], \"fov_y_deg\": 40}, "
                              "\"paint\": {\"Cs\": \"%s\"}}",
                              v ? "," : "", v, eyes[v][0] * distance, eyes[v][1] * distance,
                              eyes[v][2] * distance, v == 2 || v == 3 ? 1 : 0,
                              v == 2 || v == 3 ? 0 : 1, name);
    }
    snprintf(json + n, sizeof json - n, "]}]}], \"options\": {\"max_resolution\": 8}}");
    pb_scene *scene = pt_read_scene(dir, json);
    PB_CHECK(scene != NULL);
    if (!scene)
        return;
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.sample = PB_SAMPLE_VERTICES;
    o.data = PB_TEXTURE_FLOAT;
    o.layout = PB_BAKE_LAYOUT_PERQUAD;
    o.pattern = "{ptex}.tx";
    char out[600];
    snprintf(out, sizeof out, "%s/out", dir);
    PB_CHECK(bf_bake(scene, &o, out, NULL));
    const pb_subdiv *surface = scene->subdivs[0].subdiv;
    const uint32_t quads = (uint32_t)pb_subdiv_quad_count(surface);
    cJSON *root = bf_manifest(out);
    const cJSON *qs =
        cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(root, "subdivs"), 0), "quads");
    pb_dice_workspace *ws = NULL;
    PB_CHECK(pb_dice_workspace_create(&ws, NULL) == PB_OK);
    size_t edges = 0, corners = 0, differ = 0, covered = 0, t_points = 0;
    double t_worst = 0.0;
    for (uint32_t j = 0; j <= 3; j++) {
        const uint32_t rate = 1u << j, b = rate + 1;
        const size_t per = (size_t)b * b;
        shared_point *pts = calloc(per * quads, sizeof *pts);
        float **values = calloc(quads, sizeof *values);
        double *P = calloc(per * 3, sizeof(double));
        size_t count = 0;
        for (uint32_t q = 0; q < quads; q++) {
            if (bf_int(cJSON_GetArrayItem(qs, (int)q), 3) < (int)j)
                continue;
            pb_grid grid = {P, NULL, NULL, NULL};
            PB_CHECK(pb_subdiv_dice(surface, q, rate, PB_SAMPLE_VERTICES, ws, &grid, NULL) ==
                     PB_OK);
            for (size_t k = 0; k < per; k++) {
                for (int c = 0; c < 3; c++) /* snap: equal limit points compare equal */
                    pts[count].P[c] = round(P[3 * k + c] * 1e9) / 1e9;
                pts[count].quad = q;
                pts[count].index = (uint32_t)k;
                count++;
            }
            char path[700];
            snprintf(path, sizeof path, "%s/%u.tx", out, (unsigned)q);
            uint32_t w = 0, h = 0, ch = 0;
            int k = bf_int(cJSON_GetArrayItem(qs, (int)q), 3);
            values[q] = bf_read_level(path, (size_t)(k - (int)j), &w, &h, &ch);
            PB_CHECK(values[q] && w == b && h == b && ch == 4);
        }
        qsort(pts, count, sizeof *pts, compare_points);
        for (size_t i = 0; i < count;) {
            size_t e = i + 1;
            while (e < count && compare_points(&pts[i], &pts[e]) == 0)
                e++;
            int quad_edge = 0, subquad = 0; /* a quad face's non-corner point, an n-gon's */
            for (size_t m = i; m < e; m++) {
                uint32_t face = 0, sub = 0, idx = pts[m].index;
                pb_subdiv_ptex_quad(surface, pts[m].quad, &face, &sub, NULL);
                int corner = idx == 0 || idx == rate || idx == per - 1 || idx == per - b;
                if (pb_subdiv_face_quad_count(surface, face) == 1)
                    quad_edge |= !corner;
                else
                    subquad = 1;
            }
            if (e - i >= 2 && quad_edge && subquad) {
                t_points++;
                for (size_t m = i + 1; m < e; m++)
                    for (int c = 0; values[pts[i].quad] && values[pts[m].quad] && c < 4; c++)
                        t_worst =
                            fmax(t_worst, fabs((double)values[pts[i].quad][pts[i].index * 4 + c] -
                                               values[pts[m].quad][pts[m].index * 4 + c]));
            } else if (e - i >= 2) {
                *(e - i > 2 ? &corners : &edges) += 1;
                const float *first = values[pts[i].quad];
                for (size_t m = i + 1; first && m < e; m++) {
                    const float *other = values[pts[m].quad];
                    for (int c = 0; other && c < 4; c++) {
                        float x = first[pts[i].index * 4 + c], y = other[pts[m].index * 4 + c];
                        covered += c == 3 && x > 0.0f;
                        if (x != y && differ++ < 5)
                            fprintf(stderr,
                                    "%s rate %u: quad %u point %u vs quad %u point %u (%zu quads "
                                    "share it) channel %d: %.9g vs %.9g\n",
                                    mesh_name, rate, pts[m].quad, pts[m].index, pts[i].quad,
                                    pts[i].index, e - i, c, y, x);
                    }
                }
            }
            i = e;
        }
        for (uint32_t q = 0; q < quads; q++)
            free(values[q]);
        free(values);
        free(pts);
        free(P);
    }
    fprintf(stderr,
            "%s: %zu points shared by two quads, %zu by three or more, %zu painted pairs, %zu "
            "differing values; %zu quad/n-gon edge points not compared (largest difference "
            "%.3g)\n",
            mesh_name, edges, corners, covered, differ, t_points, t_worst);
    PB_CHECK(edges > 50 && corners >= 8 && covered > 50);
    PB_CHECK(differ == 0);
    pb_dice_workspace_destroy(ws);
    cJSON_Delete(root);
    pb_scene_destroy(scene);
}

PB_TEST(vertices_shared_points_cube)
{
    check_shared_points("catmark_cube.obj", 3);
}

PB_TEST(vertices_shared_points_pyramid)
{
    check_shared_points("catmark_pyramid_creases0.obj", 6);
}

PB_TEST(vertices_shared_points_smoothtris)
{
    check_shared_points("catmark_smoothtris0.obj", 3);
}

PB_TEST(atlas_centers_tiff_uint8)
{
    check_layout(PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF, PB_TEXTURE_UINT8);
}

typedef struct progress_log {
    pthread_t caller;
    int calls, off_thread, last_stage, stage_backwards;
    size_t last_done;
} progress_log;

static void log_progress(void *user, const pb_bake_stats *s)
{
    progress_log *log = user;
    log->calls++;
    if (!pthread_equal(pthread_self(), log->caller))
        log->off_thread++;
    if ((int)s->stage < log->last_stage)
        log->stage_backwards++;
    log->last_stage = (int)s->stage;
    log->last_done = s->quads_done;
}

/* The progress callback runs on the calling thread only, stages advance,
 * and the last call (DONE) has every quad done. */
PB_TEST(progress_on_calling_thread)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, 4, 64, 128, 0.0, 16));
    PB_CHECK(scene != NULL);
    if (!scene)
        return;
    progress_log log;
    memset(&log, 0, sizeof log);
    log.caller = pthread_self();
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.thread_count = 2;
    o.progress_interval = 0.001;
    char out[600];
    snprintf(out, sizeof out, "%s/out", dir);
    pb_error err;
    PB_CHECK(pb_bake_run(scene, &o, out, log_progress, &log, NULL, &err) == PB_OK);
    PB_CHECK(log.calls >= 4);
    PB_CHECK(log.off_thread == 0);
    PB_CHECK(log.stage_backwards == 0);
    PB_CHECK(log.last_stage == PB_BAKE_STAGE_DONE);
    PB_CHECK(log.last_done == 16);
    pb_scene_destroy(scene);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
