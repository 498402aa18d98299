/* Atlas files written by bands (src/bake/bands.c): a bake's atlas levels
 * are encoded a band of tile rows at a time as their quads are stored, and
 * the files assembled from the encoded tiles at the end.  Against the
 * writer of whole levels, which an incremental bake still uses (its reuse
 * stage fills whole levels), run here into an empty directory so that
 * every quad is shaded: the same bytes, every file and the manifest, for
 * both formats, every data type, both sample modes and 1 to 3 threads
 * (the bands then complete in other orders), on a grid whose atlas levels
 * hold several bands each; the files' tiles are the sides the bake gives
 * each K; and no spool file is left in the output. */
#define _GNU_SOURCE
#include "bake_fixture.h"

#include <dirent.h>

enum { GRID = 40, FRONT = 512, CLOSE = 256, MAX_RES = 32 };

/* Whether `dir` holds a name starting with '.' (a spool or temporary). */
static int has_hidden(const char *dir)
{
    DIR *d = opendir(dir);
    int found = 0;
    for (struct dirent *e; d && (e = readdir(d));)
        found |= e->d_name[0] == '.' && strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0;
    if (d)
        closedir(d);
    return found;
}

/* The most texel rows of a file's finest level in bake `out`. */
static uint32_t tallest_level(const char *out)
{
    cJSON *root = bf_manifest(out);
    const cJSON *f;
    uint32_t tallest = 0;
    cJSON_ArrayForEach(f, cJSON_GetObjectItem(root, "files"))
    {
        char path[1200];
        bf_file_path(path, sizeof path, out, f);
        pb_texture *t = NULL;
        if (pb_texture_open(path, NULL, &t, NULL) == PB_OK &&
            pb_texture_get_info(t)->levels[0].height > tallest)
            tallest = pb_texture_get_info(t)->levels[0].height;
        pb_texture_close(t);
    }
    cJSON_Delete(root);
    return tallest;
}

/* Whether every file of bake `out` has the tile side the bake gives its K
 * (docs/bake-format.md, section 4): 2^K clamped to 16..64 for an atlas
 * of centres, so that a tile of the finest level is one quad's block, and
 * 64 for vertices.  Counts the sides seen in sides[0..2] = 16, 32, 64. */
static int tile_sides_are_the_blocks(const char *out, pb_sample_mode sample, unsigned sides[3])
{
    cJSON *root = bf_manifest(out);
    const cJSON *f;
    int ok = root != NULL;
    cJSON_ArrayForEach(f, cJSON_GetObjectItem(root, "files"))
    {
        char path[1200];
        bf_file_path(path, sizeof path, out, f);
        const int k = (int)cJSON_GetObjectItem(f, "K")->valuedouble;
        const uint32_t block = 1u << k;
        const uint32_t want = sample == PB_SAMPLE_VERTICES ? 64u
                              : block < 16u                ? 16u
                              : block > 64u                ? 64u
                                                           : block;
        pb_texture *t = NULL;
        ok &= pb_texture_open(path, NULL, &t, NULL) == PB_OK;
        if (!t)
            continue;
        const pb_texture_info *info = pb_texture_get_info(t);
        if (info->tile_width != want || info->tile_height != want) {
            fprintf(stderr, "%s (K = %d): tiles %u x %u, want %u\n", path, k,
                    (unsigned)info->tile_width, (unsigned)info->tile_height, (unsigned)want);
            ok = 0;
        }
        sides[want == 16u ? 0 : want == 32u ? 1 : 2]++;
        pb_texture_close(t);
    }
    cJSON_Delete(root);
    return ok;
}

static void check_bands(pb_texture_format format, pb_texture_data data, pb_sample_mode sample,
                        unsigned threads)
{
    const char *dir = pt_temp_dir();
    char bands[600], whole[600], sub[700];
    snprintf(bands, sizeof bands, "%s/bands", dir);
    snprintf(whole, sizeof whole, "%s/whole", dir);
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, GRID, FRONT, CLOSE, 0.0, MAX_RES));
    PB_CHECK(scene != NULL);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.sample = sample;
    o.layout = PB_BAKE_LAYOUT_ATLAS;
    o.format = format;
    o.data = data;
    o.thread_count = threads;
    pb_bake_stats st;
    PB_CHECK(bf_bake(scene, &o, bands, &st));
    PB_CHECK(tallest_level(bands) > 2 * 64); /* a band is one tile, 64 texel rows at most */
    unsigned sides[3] = {0, 0, 0};
    PB_CHECK(tile_sides_are_the_blocks(bands, sample, sides));
    fprintf(stderr, "files with 16, 32, 64 texel tiles: %u, %u, %u\n", sides[0], sides[1],
            sides[2]);
    /* the grid's quads take K <= 5 (max_resolution 32): tiles below 64 */
    PB_CHECK(sample == PB_SAMPLE_VERTICES ? sides[0] + sides[1] == 0 : sides[2] == 0);
    PB_CHECK(sides[0] + sides[1] + sides[2] > 0);
    o.flags = PB_BAKE_INCREMENTAL;
    PB_CHECK(bf_bake(scene, &o, whole, &st));
    PB_CHECK(st.quads_reused == 0);
    PB_CHECK(bakes_equal(bands, whole));
    PB_CHECK(!has_hidden(bands));
    snprintf(sub, sizeof sub, "%s/grid", bands);
    PB_CHECK(!has_hidden(sub));
    pb_scene_destroy(scene);
}

PB_TEST(tiff_half_centers)
{
    check_bands(PB_TEXTURE_TIFF, PB_TEXTURE_HALF, PB_SAMPLE_CENTERS, 2);
}
PB_TEST(tiff_float_vertices)
{
    check_bands(PB_TEXTURE_TIFF, PB_TEXTURE_FLOAT, PB_SAMPLE_VERTICES, 3);
}
PB_TEST(tiff_uint8_centers_one_thread)
{
    check_bands(PB_TEXTURE_TIFF, PB_TEXTURE_UINT8, PB_SAMPLE_CENTERS, 1);
}
PB_TEST(tiff_uint16_vertices)
{
    check_bands(PB_TEXTURE_TIFF, PB_TEXTURE_UINT16, PB_SAMPLE_VERTICES, 2);
}
PB_TEST(exr_half_centers)
{
    check_bands(PB_TEXTURE_EXR, PB_TEXTURE_HALF, PB_SAMPLE_CENTERS, 3);
}
PB_TEST(exr_float_vertices)
{
    check_bands(PB_TEXTURE_EXR, PB_TEXTURE_FLOAT, PB_SAMPLE_VERTICES, 2);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
