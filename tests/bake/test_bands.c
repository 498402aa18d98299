/* Atlas files written by bands (src/bake/bands.c): a bake's atlas levels
 * are encoded a band of tile rows at a time as their quads are stored, and
 * the files assembled from the encoded tiles at the end.  Against the
 * writer of whole levels, which an incremental bake still uses (its reuse
 * stage fills whole levels), run here into an empty directory so that
 * every quad is shaded: the same bytes, every file and the manifest, for
 * both formats, every data type, both sample modes and 1 to 3 threads
 * (the bands then complete in other orders), on a grid whose atlas levels
 * hold several bands each; and no spool file is left in the output. */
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
        snprintf(path, sizeof path, "%s/%s", out, cJSON_GetObjectItem(f, "path")->valuestring);
        pb_texture *t = NULL;
        if (pb_texture_open(path, NULL, &t, NULL) == PB_OK &&
            pb_texture_get_info(t)->levels[0].height > tallest)
            tallest = pb_texture_get_info(t)->levels[0].height;
        pb_texture_close(t);
    }
    cJSON_Delete(root);
    return tallest;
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
    PB_CHECK(tallest_level(bands) > 2 * 64); /* bands are 64 texel rows */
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
