/* Builders and readers for baker tests: a scene of a flat grid painted by
 * two views (one wide, one close-up, so quads get different K), and helpers
 * that read a bake back through the manifest (cJSON) and the texture
 * reader. */
#ifndef PB_TESTS_BAKE_FIXTURE_H
#define PB_TESTS_BAKE_FIXTURE_H

#include "paint/paint_fixture.h"
#include "test_util.h"

#include <cjson/cJSON.h>
#include <dirent.h>
#include <paintbake/bake.h>
#include <paintbake/texture.h>

static inline double bf_paint_r(double x, double y, int c, const void *user)
{
    const double *phase = user;
    double p = phase ? *phase : 0.0;
    switch (c) {
    case 0:
        return x / 64.0;
    case 1:
        return y / 64.0;
    default:
        return 0.5 + 0.4 * sin(x / 5.0 + p) * cos(y / 7.0);
    }
}

static inline double bf_paint_m(double x, double y, int c, const void *user)
{
    (void)c;
    (void)user;
    return 0.25 + 0.5 * (fmod(floor(x / 8) + floor(y / 8), 2.0));
}

/* Writes grid.obj (n x n quads over [-1,1]^2 at z = 0), the paint images
 * and scene.json into `dir`; returns the scene path (pt_write_scene_json).
 * `close_phase` changes the close-up view's paint. */
static inline const char *bf_write_scene(const char *dir, int n, uint32_t size_front,
                                         uint32_t size_close, double close_phase, int max_res)
{
    const double zero[3] = {0, 0, 0};
    pt_write_grid_obj(dir, "grid.obj", n, 1.0, 0.0, zero);
    pt_write_image(dir, "front.png", size_front, size_front, 3, bf_paint_r, NULL, 1);
    pt_write_image(dir, "front_m.exr", size_front, size_front, 1, bf_paint_m, NULL, 0);
    pt_write_image(dir, "close.png", size_close, size_close, 3, bf_paint_r, &close_phase, 1);
    char json[4096];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3, "
             "\"default\": [0.1, 0.2, 0.3]}, {\"name\": \"m\", \"channels\": 1}],\n"
             " \"subdivs\": [{\"name\": \"grid\", \"mesh\": \"grid.obj\", \"poses\": [{\"name\": "
             "\"ref\", \"views\": [\n"
             "  {\"name\": \"front\", \"camera\": {\"eye\": [0,0,5], \"look_at\": [0,0,0], "
             "\"up\": [0,1,0], \"fov_y_deg\": 30}, \"paint\": {\"Cs\": \"front.png\", \"m\": "
             "\"front_m.exr\"}},\n"
             "  {\"name\": \"close\", \"camera\": {\"eye\": [0.5,0,5], \"look_at\": [0.5,0,0], "
             "\"up\": [0,1,0], \"fov_y_deg\": %.17g}, \"paint\": {\"Cs\": \"close.png\"}}]}]}],\n"
             " \"options\": {\"feather\": {\"start_deg\": 30, \"end_deg\": 70}, \"occlusion\": "
             "{\"bias\": 0.002, \"filter\": 3}, \"composite\": \"blend\", \"max_resolution\": "
             "%d}}\n",
             /* half height 0.45 at depth 5: the close view sees x in [0.05, 0.95] */
             2.0 * atan(0.45 / 5.0) * 180.0 / PT_PI, max_res);
    return pt_write_scene_json(dir, json);
}

/* A 3 x 3 grid of cells over [-1,1]^2 whose first cell is two triangles
 * (faces 0 and 1, 3 quads each), then 8 quads, and a hole tag on face 6;
 * one view paints Cs (3 channels) with bf_paint_r, max_resolution 8.
 * Written into `dir` and read (NULL on failure). */
static inline pb_scene *bf_read_holes_scene(const char *dir)
{
    char obj[4096];
    size_t n = 0;
    for (int j = 0; j <= 3; j++)
        for (int i = 0; i <= 3; i++)
            n += (size_t)snprintf(obj + n, sizeof obj - n, "v %g %g 0\n", -1 + 2.0 * i / 3,
                                  -1 + 2.0 * j / 3);
    n += (size_t)snprintf(obj + n, sizeof obj - n, "f 1 2 6\nf 1 6 5\n");
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < 3; i++) {
            if (i == 0 && j == 0)
                continue;
            int v = j * 4 + i + 1;
            n += (size_t)snprintf(obj + n, sizeof obj - n, "f %d %d %d %d\n", v, v + 1, v + 5,
                                  v + 4);
        }
    snprintf(obj + n, sizeof obj - n, "t hole 1/0/0 6\n");
    pt_write_text(dir, "mesh.obj", obj);
    pt_write_image(dir, "a.png", 96, 96, 3, bf_paint_r, NULL, 1);
    return pt_read_scene(
        dir, "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3}],"
             " \"subdivs\": [{\"name\": \"m\", \"mesh\": \"mesh.obj\", \"poses\": [{\"name\": "
             "\"ref\", \"views\": [{\"name\": \"f\", \"camera\": {\"eye\": [0,0,5], "
             "\"look_at\": [0,0,0], \"fov_y_deg\": 30}, \"paint\": {\"Cs\": \"a.png\"}}]}]}],"
             " \"options\": {\"max_resolution\": 8}}");
}

/* The temporary directory of process `pid`'s bake into `out`
 * (OUT.tmp-<host>-<pid>-<random>) into `path`: 1 if there is one. */
static inline int bf_tmp_dir_of(const char *out, long pid, char *path, size_t size)
{
    char parent[1024], tail[64];
    const char *slash = strrchr(out, '/');
    snprintf(parent, sizeof parent, "%.*s", slash ? (int)(slash - out) : 1, slash ? out : ".");
    const char *base = slash ? slash + 1 : out;
    snprintf(tail, sizeof tail, "-%ld-", pid);
    DIR *d = opendir(parent);
    const struct dirent *e;
    int found = 0;
    while (d && !found && (e = readdir(d)) != NULL) {
        const size_t n = strlen(base);
        const char *t = strstr(e->d_name, tail);
        if (strncmp(e->d_name, base, n) == 0 && strncmp(e->d_name + n, ".tmp-", 5) == 0 && t &&
            strlen(t) == strlen(tail) + 16) {
            found = snprintf(path, size, "%s/%s", parent, e->d_name) < (int)size;
        }
    }
    if (d)
        closedir(d);
    return found;
}

static inline int bf_bake(const pb_scene *scene, const pb_bake_options *o, const char *out,
                          pb_bake_stats *stats)
{
    pb_error err;
    pb_result r = pb_bake_run(scene, o, out, NULL, NULL, stats, &err);
    if (r != PB_OK) {
        char buf[2048];
        fprintf(stderr, "bake: %s\n", pb_error_format(&err, buf, sizeof buf));
    }
    return r == PB_OK;
}

static inline cJSON *bf_manifest(const char *out)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/manifest.json", out);
    char *text = pt_read_file(path, NULL);
    cJSON *root = text ? cJSON_Parse(text) : NULL;
    free(text);
    if (!root)
        fprintf(stderr, "cannot parse %s\n", path);
    return root;
}

/* The path of a manifest's file entry `file` in bake `out`, into path. */
static inline const char *bf_file_path(char *path, size_t size, const char *out, const cJSON *file)
{
    snprintf(path, size, "%s/%s", out, cJSON_GetStringValue(cJSON_GetObjectItem(file, "path")));
    return path;
}

static inline int bf_int(const cJSON *array, int index)
{
    const cJSON *it = cJSON_GetArrayItem(array, index);
    return it && cJSON_IsNumber(it) ? (int)it->valuedouble : -999;
}

/* Reads level `level` of `path` whole (caller frees); sets its size. */
static inline float *bf_read_level(const char *path, size_t level, uint32_t *w, uint32_t *h,
                                   uint32_t *channels)
{
    pb_texture *tex = NULL;
    pb_error err;
    if (pb_texture_open(path, NULL, &tex, &err) != PB_OK) {
        char buf[2048];
        fprintf(stderr, "open: %s\n", pb_error_format(&err, buf, sizeof buf));
        return NULL;
    }
    const pb_texture_info *info = pb_texture_get_info(tex);
    float *out = NULL;
    if (level < info->level_count) {
        *w = info->levels[level].width;
        *h = info->levels[level].height;
        *channels = info->channel_count;
        size_t n = (size_t)*w * *h * *channels;
        out = malloc(n * sizeof(float));
        if (out && pb_texture_read_level(tex, level, out, n, &err) != PB_OK) {
            free(out);
            out = NULL;
        }
    }
    pb_texture_close(tex);
    return out;
}

/* Half rounding: relative 2^-11 (plus the subnormal step). */
static inline int bf_close(float baked, float live, pb_texture_data data)
{
    double d = fabs((double)baked - (double)live);
    switch (data) {
    case PB_TEXTURE_FLOAT:
        return baked == live;
    case PB_TEXTURE_HALF:
        return d <= fabs((double)live) * (1.0 / 2048.0) + 6e-8;
    case PB_TEXTURE_UINT8:
        return d <= 0.5 / 255.0 + 1e-7;
    default:
        return d <= 0.5 / 65535.0 + 1e-7;
    }
}

/* Checks every level j of every quad of a bake in `out` against the live
 * shader at rate 2^j; returns the number of blocks checked. */
static inline size_t bf_check_values(const char *out, const pb_scene *scene,
                                     const pb_shader *shader, pb_texture_data data)
{
    cJSON *root = bf_manifest(out);
    PB_CHECK(root != NULL);
    if (!root)
        return 0;
    const cJSON *sample = cJSON_GetObjectItem(root, "sample");
    pb_sample_mode mode =
        strcmp(sample->valuestring, "vertices") == 0 ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
    const cJSON *files = cJSON_GetObjectItem(root, "files");
    const cJSON *sub = cJSON_GetArrayItem(cJSON_GetObjectItem(root, "subdivs"), 0);
    const cJSON *quads = cJSON_GetObjectItem(sub, "quads");
    pb_shader_workspace *ws = NULL;
    PB_CHECK(pb_shader_workspace_create(shader, &ws, NULL) == PB_OK);
    size_t checked = 0, bad = 0;
    const cJSON *q;
    cJSON_ArrayForEach(q, quads)
    {
        int ptex = bf_int(q, 0), k = bf_int(q, 3), col = bf_int(q, 4), row = bf_int(q, 5);
        if (k < 0)
            continue;
        const cJSON *fl = cJSON_GetArrayItem(q, 7);
        for (size_t v = 0; v < scene->variable_count; v++) {
            const cJSON *file = cJSON_GetArrayItem(files, bf_int(fl, (int)v));
            char path[1024];
            bf_file_path(path, sizeof path, out, file);
            const uint32_t stride = scene->variables[v].channels + 1;
            for (int j = 0; j <= k; j++) {
                uint32_t w = 0, h = 0, ch = 0;
                float *level = bf_read_level(path, (size_t)(k - j), &w, &h, &ch);
                PB_CHECK(level != NULL && ch == stride);
                float *live = pt_shade(shader, ws, (uint32_t)ptex, 1u << j, mode, v);
                PB_CHECK(live != NULL);
                if (!level || !live || ch != stride) {
                    free(level);
                    free(live);
                    bad++;
                    continue;
                }
                uint32_t b = (1u << j) + (mode == PB_SAMPLE_VERTICES);
                PB_CHECK((uint32_t)(col + 1) * b <= w && (uint32_t)(row + 1) * b <= h);
                for (uint32_t y = 0; y < b && (uint32_t)(row + 1) * b <= h; y++)
                    for (uint32_t x = 0; x < b && (uint32_t)(col + 1) * b <= w; x++)
                        for (uint32_t c = 0; c < stride; c++) {
                            float got =
                                level[(((size_t)row * b + y) * w + (size_t)col * b + x) * stride +
                                      c];
                            float want = live[((size_t)y * b + x) * stride + c];
                            if (!bf_close(got, want, data)) {
                                if (bad < 5)
                                    fprintf(stderr,
                                            "%s ptex %d j %d texel (%u,%u) c %u: baked %.9g "
                                            "live %.9g\n",
                                            path, ptex, j, x, y, c, got, want);
                                bad++;
                            }
                        }
                checked++;
                free(level);
                free(live);
            }
        }
    }
    PB_CHECK(bad == 0);
    pb_shader_workspace_destroy(ws);
    cJSON_Delete(root);
    return checked;
}

static inline int files_equal(const char *a, const char *b)
{
    size_t na = 0, nb = 0;
    char *x = pt_read_file(a, &na), *y = pt_read_file(b, &nb);
    int same = x && y && na == nb && memcmp(x, y, na) == 0;
    if (!same)
        fprintf(stderr, "%s and %s differ\n", a, b);
    free(x);
    free(y);
    return same;
}

/* Every file of bake `a` (manifest included) equals bake `b`'s byte for byte. */
static inline int bakes_equal(const char *a, const char *b)
{
    char pa[1200], pb[1200];
    snprintf(pa, sizeof pa, "%s/manifest.json", a);
    snprintf(pb, sizeof pb, "%s/manifest.json", b);
    int same = files_equal(pa, pb);
    cJSON *root = bf_manifest(a);
    const cJSON *f;
    int n = 0;
    cJSON_ArrayForEach(f, cJSON_GetObjectItem(root, "files"))
    {
        const char *rel = cJSON_GetObjectItem(f, "path")->valuestring;
        snprintf(pa, sizeof pa, "%s/%s", a, rel);
        snprintf(pb, sizeof pb, "%s/%s", b, rel);
        same &= files_equal(pa, pb);
        n++;
    }
    cJSON_Delete(root);
    return same && n > 0;
}

#endif
