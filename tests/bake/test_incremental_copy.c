/* Incremental bakes that copy the old files' unchanged tiles (src/bake/
 * copy.c) against full bakes: after a 16x16 patch of one paint image, a
 * touch-up over the previous output gives the same bytes, every file and
 * the manifest, as a full bake of the new inputs into another directory,
 * for both file formats, half and float data, both sample modes and both
 * layouts; a touch-up at another zip level (which a file does not record
 * but the baker's metadata does) still equals the full bake at that level;
 * an atlas none of whose quads is shaded again, or a reused quad's own
 * file, is the old file itself, hard-linked (the same inode); and a stroke
 * on one variable's paint leaves every atlas file of the other variable
 * the old file, every tile copied, while the bake still equals the full
 * one; over a bake without coverage records the coverage of the quads
 * reused is measured from the old files and is the full bake's; and a
 * touch-up over a bake whose atlases have other tiles than this build
 * writes (64 x 64, as before the tiles took the quads' block size) copies
 * no tile of them and still equals the full bake. */
#define _GNU_SOURCE
#include "bake_fixture.h"

#include <sys/stat.h>

enum { FRONT = 512, CLOSE = 256 };

/* The fixture's front paint with a 16x16 patch at (200, 200). */
static double patched_paint(double x, double y, int c, const void *user)
{
    (void)user;
    if (x >= 200 && x < 216 && y >= 200 && y < 216)
        return c == 0 ? 0.9 : 0.05;
    return bf_paint_r(x, y, c, NULL);
}

static pb_scene *write_scene(const char *dir, int grid, int patch)
{
    const char *path = bf_write_scene(dir, grid, FRONT, CLOSE, 0.0, 16);
    if (patch)
        pt_write_image(dir, "front.png", FRONT, FRONT, 3, patched_paint, NULL, 1);
    return pt_read_scene_file(path);
}

typedef struct copy_case {
    pb_texture_format format;
    pb_texture_data data;
    pb_sample_mode sample;
    pb_bake_layout layout;
    int zip_before, zip_after; /* zip levels of the first bake and the others */
    int patch;                 /* the touch-up's paint has the patch */
    int drop_coverage;         /* the first bake's manifest loses its coverage records */
} copy_case;

/* Rewrites out/manifest.json without the subdivs' coverage records, as an
 * older build wrote it: the quads reused are then measured from the old
 * files' texels. */
static void drop_coverage_records(const char *out)
{
    cJSON *root = bf_manifest(out);
    PB_CHECK(root != NULL);
    if (!root)
        return;
    const cJSON *sd;
    cJSON_ArrayForEach(sd, cJSON_GetObjectItem(root, "subdivs"))
        cJSON_DeleteItemFromObject((cJSON *)sd, "coverage");
    char *text = cJSON_Print(root);
    pt_write_text(out, "manifest.json", text);
    free(text);
    cJSON_Delete(root);
}

/* Bakes the scene (as an incremental bake into an empty directory), then
 * the touched scene incrementally over it and fully into another
 * directory; 1 if both give the same files.  *stats: the touch-up's. */
static int same_as_full(const copy_case *cc, pb_bake_stats *stats, char *out, size_t out_size)
{
    const char *dir = pt_temp_dir();
    char full[600];
    snprintf(out, out_size, "%s/out", dir);
    snprintf(full, sizeof full, "%s/full", dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.sample = cc->sample;
    o.layout = cc->layout;
    o.format = cc->format;
    o.data = cc->data;
    o.zip_level = cc->zip_before;
    o.thread_count = 2;
    o.flags = PB_BAKE_INCREMENTAL;
    const int grid = cc->layout == PB_BAKE_LAYOUT_PERQUAD ? 16 : 32;
    pb_scene *scene = write_scene(dir, grid, 0);
    int ok = scene && bf_bake(scene, &o, out, stats);
    pb_scene_destroy(scene);
    if (ok && cc->drop_coverage)
        drop_coverage_records(out);
    scene = write_scene(dir, grid, cc->patch);
    o.zip_level = cc->zip_after;
    o.flags = 0;
    pb_bake_stats full_stats;
    ok = ok && scene && bf_bake(scene, &o, full, &full_stats);
    o.flags = PB_BAKE_INCREMENTAL;
    ok = ok && bf_bake(scene, &o, out, stats);
    pb_scene_destroy(scene);
    if (!ok)
        return 0;
    fprintf(stderr, "touch-up: %zu shaded, %zu reused of %zu\n", (size_t)stats->quads_shaded,
            (size_t)stats->quads_reused, (size_t)stats->quad_count);
    return bakes_equal(out, full);
}

static void check_touch_up(pb_texture_format format, pb_texture_data data, pb_sample_mode sample,
                           pb_bake_layout layout)
{
    const copy_case cc = {format, data, sample, layout, 0, 0, 1, 0};
    pb_bake_stats st;
    memset(&st, 0, sizeof st);
    char out[600];
    PB_CHECK(same_as_full(&cc, &st, out, sizeof out));
    /* the per-quad cases bake 16 x 16 quads, of which the patch covers more */
    PB_CHECK(st.quads_shaded > 0 && st.quads_shaded <= st.quad_count / 4);
}

PB_TEST(tiff_half_centers_atlas)
{
    check_touch_up(PB_TEXTURE_TIFF, PB_TEXTURE_HALF, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS);
}
PB_TEST(tiff_float_centers_atlas)
{
    check_touch_up(PB_TEXTURE_TIFF, PB_TEXTURE_FLOAT, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS);
}
PB_TEST(tiff_half_vertices_atlas)
{
    check_touch_up(PB_TEXTURE_TIFF, PB_TEXTURE_HALF, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS);
}
PB_TEST(tiff_float_vertices_atlas)
{
    check_touch_up(PB_TEXTURE_TIFF, PB_TEXTURE_FLOAT, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS);
}
PB_TEST(exr_half_centers_atlas)
{
    check_touch_up(PB_TEXTURE_EXR, PB_TEXTURE_HALF, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS);
}
PB_TEST(exr_float_centers_atlas)
{
    check_touch_up(PB_TEXTURE_EXR, PB_TEXTURE_FLOAT, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS);
}
PB_TEST(exr_half_vertices_atlas)
{
    check_touch_up(PB_TEXTURE_EXR, PB_TEXTURE_HALF, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS);
}
PB_TEST(exr_float_vertices_atlas)
{
    check_touch_up(PB_TEXTURE_EXR, PB_TEXTURE_FLOAT, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS);
}
PB_TEST(tiff_uint8_centers_atlas)
{
    check_touch_up(PB_TEXTURE_TIFF, PB_TEXTURE_UINT8, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS);
}
PB_TEST(tiff_uint16_vertices_atlas)
{
    check_touch_up(PB_TEXTURE_TIFF, PB_TEXTURE_UINT16, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_ATLAS);
}
PB_TEST(tiff_half_centers_perquad)
{
    check_touch_up(PB_TEXTURE_TIFF, PB_TEXTURE_HALF, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_PERQUAD);
}
PB_TEST(tiff_float_vertices_perquad)
{
    check_touch_up(PB_TEXTURE_TIFF, PB_TEXTURE_FLOAT, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_PERQUAD);
}
PB_TEST(exr_half_vertices_perquad)
{
    check_touch_up(PB_TEXTURE_EXR, PB_TEXTURE_HALF, PB_SAMPLE_VERTICES, PB_BAKE_LAYOUT_PERQUAD);
}
PB_TEST(exr_float_centers_perquad)
{
    check_touch_up(PB_TEXTURE_EXR, PB_TEXTURE_FLOAT, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_PERQUAD);
}

/* Case cc equals the full bake, and its touch-up reuses some quads. */
static void check_reused_like_full(const copy_case *cc)
{
    pb_bake_stats st;
    memset(&st, 0, sizeof st);
    char out[600];
    PB_CHECK(same_as_full(cc, &st, out, sizeof out));
    PB_CHECK(st.quads_reused > 0);
}

/* A touch-up at another zip level than the bake it reads: no tile of the
 * old files is stored as this bake stores it, and none is copied. */
PB_TEST(zip_level_changed)
{
    const copy_case cc = {
        PB_TEXTURE_TIFF, PB_TEXTURE_HALF, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS, 1, 6, 1, 0};
    check_reused_like_full(&cc);
}

/* A touch-up over a bake whose manifest has no coverage records: the
 * coverage of each quad taken with its atlas is measured from the old
 * file's finest level, and the manifest is still the full bake's. */
PB_TEST(old_manifest_without_coverage)
{
    const copy_case cc = {
        PB_TEXTURE_EXR, PB_TEXTURE_HALF, PB_SAMPLE_CENTERS, PB_BAKE_LAYOUT_ATLAS, 0, 0, 1, 1};
    check_reused_like_full(&cc);
}

/* The inode of every file of the bake in `out` of variable `variable`
 * (-1: of every variable), in manifest order. */
static size_t file_inodes(const char *out, int variable, ino_t *inodes, size_t max)
{
    cJSON *root = bf_manifest(out);
    const cJSON *f;
    size_t n = 0;
    cJSON_ArrayForEach(f, cJSON_GetObjectItem(root, "files"))
    {
        if (variable >= 0 && cJSON_GetObjectItem(f, "variable")->valueint != variable)
            continue;
        char path[1200];
        bf_file_path(path, sizeof path, out, f);
        struct stat st;
        if (n < max && stat(path, &st) == 0)
            inodes[n++] = st.st_ino;
    }
    cJSON_Delete(root);
    return n;
}

/* How many of the n files have the same inode before and after. */
static size_t same_inodes(const ino_t *before, const ino_t *after, size_t n)
{
    size_t same = 0;
    for (size_t i = 0; i < n; i++)
        same += before[i] == after[i];
    return same;
}

/* Nothing changed: every quad is reused, and every file of the touch-up is
 * the old bake's file, linked into the new bake (a whole atlas, or a
 * reused quad's own file). */
static void check_linked(pb_texture_format format, pb_bake_layout layout)
{
    const char *dir = pt_temp_dir();
    char out[600];
    snprintf(out, sizeof out, "%s/out", dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.format = format;
    o.layout = layout;
    o.thread_count = 2;
    o.flags = PB_BAKE_INCREMENTAL;
    pb_scene *scene = write_scene(dir, layout == PB_BAKE_LAYOUT_PERQUAD ? 8 : 32, 0);
    pb_bake_stats st;
    memset(&st, 0, sizeof st);
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    enum { MAX_FILES = 256 };
    ino_t before[MAX_FILES] = {0}, after[MAX_FILES] = {0};
    const size_t n = file_inodes(out, -1, before, MAX_FILES);
    PB_CHECK(scene && bf_bake(scene, &o, out, &st));
    PB_CHECK(st.quads_shaded == 0 && st.quads_reused > 0);
    PB_CHECK(file_inodes(out, -1, after, MAX_FILES) == n && n > 0);
    PB_CHECK(same_inodes(before, after, n) == n);
    pb_scene_destroy(scene);
}

PB_TEST(unchanged_atlas_linked)
{
    check_linked(PB_TEXTURE_EXR, PB_BAKE_LAYOUT_ATLAS);
}

PB_TEST(unchanged_perquad_linked)
{
    check_linked(PB_TEXTURE_TIFF, PB_BAKE_LAYOUT_PERQUAD);
}

/* A TIFF half atlas bake of the 32 x 32 grid into `out` (an incremental
 * bake into an empty directory: every quad shaded), then, by
 * atlas_touch_up, the patched scene's full bake into `full` and its
 * touch-up over `out`. */
typedef struct atlas_case {
    const char *dir;
    char out[600], full[600];
    pb_bake_options o;
    pb_bake_stats st; /* of the last bake */
} atlas_case;

static int atlas_first_bake(atlas_case *c)
{
    memset(c, 0, sizeof *c);
    c->dir = pt_temp_dir();
    snprintf(c->out, sizeof c->out, "%s/out", c->dir);
    snprintf(c->full, sizeof c->full, "%s/full", c->dir);
    c->o.format = PB_TEXTURE_TIFF;
    c->o.data = PB_TEXTURE_HALF;
    c->o.layout = PB_BAKE_LAYOUT_ATLAS;
    c->o.thread_count = 2;
    c->o.flags = PB_BAKE_INCREMENTAL;
    pb_scene *scene = write_scene(c->dir, 32, 0);
    const int ok = scene && bf_bake(scene, &c->o, c->out, &c->st);
    pb_scene_destroy(scene);
    return ok;
}

/* 1 when both bakes ran, the touch-up shaded and reused quads, and it
 * equals the full bake. */
static int atlas_touch_up(atlas_case *c)
{
    pb_scene *scene = write_scene(c->dir, 32, 1);
    c->o.flags = 0;
    int ok = scene && bf_bake(scene, &c->o, c->full, &c->st);
    c->o.flags = PB_BAKE_INCREMENTAL;
    ok = ok && bf_bake(scene, &c->o, c->out, &c->st);
    pb_scene_destroy(scene);
    return ok && c->st.quads_shaded > 0 && c->st.quads_reused > 0 && bakes_equal(c->out, c->full);
}

/* A stroke on the front view's Cs paint: the mask variable m (painted
 * from its own image, unchanged) is shaded in no quad, so every tile of
 * each of its atlas files is copied from the old file, which is then
 * linked whole (the same inode), though every atlas holds quads shaded
 * anew in Cs; Cs's atlases under the stroke are written anew; and the
 * touch-up is still the full bake, byte for byte. */
PB_TEST(stroke_on_one_variable_copies_the_other)
{
    atlas_case c;
    PB_CHECK(atlas_first_bake(&c));
    const char *out = c.out;
    enum { MAX_FILES = 256, CS = 0, M = 1 };
    ino_t cs_before[MAX_FILES] = {0}, cs_after[MAX_FILES] = {0};
    ino_t m_before[MAX_FILES] = {0}, m_after[MAX_FILES] = {0};
    const size_t cs_n = file_inodes(out, CS, cs_before, MAX_FILES);
    const size_t m_n = file_inodes(out, M, m_before, MAX_FILES);
    PB_CHECK(atlas_touch_up(&c));
    PB_CHECK(m_n > 0 && file_inodes(out, M, m_after, MAX_FILES) == m_n);
    PB_CHECK(same_inodes(m_before, m_after, m_n) == m_n);
    PB_CHECK(cs_n > 0 && file_inodes(out, CS, cs_after, MAX_FILES) == cs_n);
    PB_CHECK(same_inodes(cs_before, cs_after, cs_n) < cs_n);
}

/* Writes the TIFF file at `path` again with tile x tile tiles: the same
 * texels, channels, settings and metadata.  1 when done. */
static int retile(const char *path, uint32_t tile)
{
    pb_texture *t = NULL;
    if (pb_texture_open(path, NULL, &t, NULL) != PB_OK)
        return 0;
    const pb_texture_info *in = pb_texture_get_info(t);
    const pb_texture_meta *zip = pb_texture_find_meta(t, "zip_level");
    enum { MAX_LEVELS = 16 };
    float *levels[MAX_LEVELS] = {NULL};
    int ok = in->layout == PB_TEXTURE_LAYOUT_MIPMAP && in->supplied_level_count <= MAX_LEVELS;
    for (size_t l = 0; ok && l < in->supplied_level_count; l++) {
        const size_t n = (size_t)in->levels[l].width * in->levels[l].height * in->channel_count;
        levels[l] = malloc(n * sizeof(float));
        ok = levels[l] && pb_texture_read_level(t, l, levels[l], n, NULL) == PB_OK;
    }
    pb_texture_desc d;
    memset(&d, 0, sizeof d);
    d.format = in->format;
    d.layout = in->layout;
    d.data = in->data;
    d.compression = in->compression;
    d.channel_count = in->channel_count;
    d.channel_names = in->channel_names;
    d.tile_width = d.tile_height = tile;
    d.width = in->levels[0].width;
    d.height = in->levels[0].height;
    d.level_count = in->supplied_level_count;
    d.meta = in->meta;
    d.meta_count = in->meta_count;
    d.zip_level = zip && zip->type == PB_TEXTURE_META_INT ? (int)zip->int_value : 0;
    char tmp[1300];
    snprintf(tmp, sizeof tmp, "%s.retiled", path);
    ok = ok && pb_texture_write(tmp, &d, (const float *const *)levels, NULL) == PB_OK;
    for (size_t l = 0; l < MAX_LEVELS; l++)
        free(levels[l]);
    pb_texture_close(t);
    return ok && rename(tmp, path) == 0;
}

PB_TEST(old_tile_size_re_encoded)
{
    atlas_case c;
    PB_CHECK(atlas_first_bake(&c));
    const char *out = c.out;
    cJSON *root = bf_manifest(out);
    const cJSON *f;
    size_t retiled = 0;
    cJSON_ArrayForEach(f, cJSON_GetObjectItem(root, "files"))
    {
        char path[1200];
        bf_file_path(path, sizeof path, out, f);
        PB_CHECK(retile(path, 64));
        retiled++;
    }
    cJSON_Delete(root);
    PB_CHECK(retiled >= 2);
    enum { MAX_FILES = 256, M = 1 };
    ino_t m_before[MAX_FILES] = {0}, m_after[MAX_FILES] = {0};
    const size_t m_n = file_inodes(out, M, m_before, MAX_FILES);
    PB_CHECK(atlas_touch_up(&c));
    /* the variable painted by no change is written anew, not linked */
    PB_CHECK(m_n > 0 && file_inodes(out, M, m_after, MAX_FILES) == m_n);
    PB_CHECK(same_inodes(m_before, m_after, m_n) == 0);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
