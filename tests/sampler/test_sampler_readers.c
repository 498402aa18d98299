/* The sampler against hostile changes to the bake it reads: a rebake
 * committed into the same directory while a sampler is open must never
 * show through it (each lookup returns the opened bake's value or fails
 * cleanly), files cut short or rewritten in place under an open sampler
 * (an error naming the tile, never a signal), and the API's small
 * contracts found broken by an attack on the readers.  The values are checked against the same bake
 * read by a sampler opened and read in full before the change. */
#include "bake/bake_fixture.h"

#include <paintbake/sampler.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <unistd.h>

enum { RATE = 8, GRID = RATE * RATE, QUADS = 16, NVAR = 2 };

static int bake_compressed(const char *out, double phase, pb_bake_layout layout,
                           pb_texture_format format, pb_texture_compression compression)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, 4, 64, 128, phase, 64));
    PB_CHECK(scene != NULL);
    if (!scene)
        return 0;
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.layout = layout;
    o.sample = PB_SAMPLE_CENTERS;
    o.format = format;
    o.data = PB_TEXTURE_FLOAT;
    o.compression = compression;
    o.thread_count = 2;
    pb_bake_stats st;
    int ok = bf_bake(scene, &o, out, &st);
    PB_CHECK(ok);
    pb_scene_destroy(scene);
    return ok;
}

static int bake_into(const char *out, double phase, pb_bake_layout layout, pb_texture_format format)
{
    return bake_compressed(out, phase, layout, format, PB_TEXTURE_COMPRESSION_DEFAULT);
}

/* Every quad's grid of both variables (values[var][quad]), and the result
 * of each lookup. */
typedef struct all_grids {
    float values[NVAR][QUADS][GRID * 4];
    pb_result result[NVAR][QUADS];
    pb_error error[NVAR][QUADS];
} all_grids;

static void read_all(pb_sampler *s, all_grids *g)
{
    for (size_t var = 0; var < NVAR; var++)
        for (uint32_t q = 0; q < QUADS; q++) {
            memset(g->values[var][q], 0, sizeof g->values[var][q]);
            g->result[var][q] = pb_sampler_grid(s, 0, q, RATE, PB_SAMPLE_CENTERS, var,
                                                g->values[var][q], &g->error[var][q]);
        }
}

/* A sampler opened on bake A, then a rebake B committed into the same
 * directory before the sampler has opened any texture file: every lookup
 * through the sampler is A's value or a clean PB_ERR_IO saying the bake
 * changed; never B's (the lazily opened files used to be B's, read through
 * A's manifest). */
static void check_rebake_never_mixes(pb_bake_layout layout, pb_texture_format format)
{
    static all_grids old_values, new_values, through_old;
    char out[600];
    snprintf(out, sizeof out, "%s/out", pt_temp_dir());
    if (!bake_into(out, 0.0, layout, format))
        return;
    pb_sampler *reference = NULL, *held = NULL, *fresh = NULL;
    pb_error err;
    PB_CHECK(pb_sampler_open(out, NULL, &reference, &err) == PB_OK);
    PB_CHECK(pb_sampler_open(out, NULL, &held, &err) == PB_OK);
    if (!reference || !held)
        return;
    read_all(reference, &old_values);
    pb_sampler_close(reference);
    if (!bake_into(out, 2.0, layout, format))
        return;
    PB_CHECK(pb_sampler_open(out, NULL, &fresh, &err) == PB_OK);
    if (!fresh)
        return;
    read_all(fresh, &new_values);
    pb_sampler_close(fresh);
    read_all(held, &through_old);
    pb_sampler_close(held);
    size_t differ = 0, failed = 0;
    for (size_t var = 0; var < NVAR; var++)
        for (uint32_t q = 0; q < QUADS; q++) {
            PB_CHECK(old_values.result[var][q] == PB_OK && new_values.result[var][q] == PB_OK);
            differ += memcmp(old_values.values[var][q], new_values.values[var][q],
                             sizeof old_values.values[var][q]) != 0;
            if (through_old.result[var][q] == PB_OK) {
                PB_CHECK(memcmp(through_old.values[var][q], old_values.values[var][q],
                                sizeof old_values.values[var][q]) == 0);
            } else {
                failed++;
                PB_CHECK(through_old.result[var][q] == PB_ERR_IO);
                PB_CHECK_STR_CONTAINS(through_old.error[var][q].message,
                                      "the bake changed since it was opened");
            }
        }
    PB_CHECK(differ > 0); /* else the test would prove nothing */
    (void)failed;
}

PB_TEST(rebake_never_mixes_perquad_tiff)
{
    check_rebake_never_mixes(PB_BAKE_LAYOUT_PERQUAD, PB_TEXTURE_TIFF);
}

PB_TEST(rebake_never_mixes_perquad_exr)
{
    check_rebake_never_mixes(PB_BAKE_LAYOUT_PERQUAD, PB_TEXTURE_EXR);
}

PB_TEST(rebake_never_mixes_atlas_tiff)
{
    check_rebake_never_mixes(PB_BAKE_LAYOUT_ATLAS, PB_TEXTURE_TIFF);
}

/* A sampler that keeps no tile (every lookup reads its tiles from the
 * files) and the descriptors of every file of the bake: a lookup after a
 * file changed in place reads the changed file, not a reopened one. */
static pb_sampler *open_uncached(const char *out)
{
    pb_sampler_options o;
    memset(&o, 0, sizeof o);
    o.cache_bytes = 1;
    o.max_open_files = 4 * NVAR * QUADS;
    pb_sampler *s = NULL;
    pb_error err;
    PB_CHECK(pb_sampler_open(out, &o, &s, &err) == PB_OK);
    return s;
}

typedef void (*change_in_place)(const char *path);

/* Each texture file of the bake in `out` changed by `change`, in place
 * (the same inode, as `cp` onto it or rsync --inplace do). */
static void change_every_file(const char *out, change_in_place change)
{
    cJSON *root = bf_manifest(out);
    const cJSON *file;
    size_t files = 0;
    cJSON_ArrayForEach(file, cJSON_GetObjectItem(root, "files"))
    {
        char path[1200];
        change(bf_file_path(path, sizeof path, out, file));
        files++;
    }
    PB_CHECK(files > 0);
    cJSON_Delete(root);
}

static void cut_to_half(const char *path)
{
    struct stat sb;
    PB_CHECK(stat(path, &sb) == 0 && sb.st_size > 0);
    PB_CHECK(truncate(path, sb.st_size / 2) == 0);
}

/* Every lookup of `after`, on files changed under the sampler that read
 * `before`: the value it read before, or a damaged-tile error naming the
 * file, the tile and the level (`said`: what the message says).  How many
 * failed. */
static size_t check_read_or_damaged(const all_grids *before, const all_grids *after,
                                    const char *said)
{
    size_t failed = 0;
    for (size_t var = 0; var < NVAR; var++)
        for (uint32_t q = 0; q < QUADS; q++) {
            const pb_error *e = &after->error[var][q];
            if (after->result[var][q] == PB_OK) {
                PB_CHECK(memcmp(after->values[var][q], before->values[var][q],
                                sizeof before->values[var][q]) == 0);
                continue;
            }
            failed++;
            PB_CHECK(after->result[var][q] == PB_ERR_CORRUPT);
            if (said)
                PB_CHECK_STR_CONTAINS(e->message, said);
            PB_CHECK(strstr(e->file, ".tx") || strstr(e->file, ".exr"));
            PB_CHECK_STR_CONTAINS(e->where, "tile (");
            PB_CHECK_STR_CONTAINS(e->where, "level ");
        }
    return failed;
}

/* A bake's files cut to half their size in place under an open sampler
 * that has read them all: a lookup whose tiles were in the lost half
 * fails as a truncated tile (the file, tile and level named), one in the
 * kept half reads as before; never a signal (reading the tiles from a
 * mapping of the file took SIGBUS at the first page past the new end). */
static void check_truncated_in_place(pb_bake_layout layout, pb_texture_format format)
{
    static all_grids before, after;
    char out[600];
    snprintf(out, sizeof out, "%s/out", pt_temp_dir());
    if (!bake_into(out, 0.0, layout, format))
        return;
    pb_sampler *s = open_uncached(out);
    if (!s)
        return;
    read_all(s, &before);
    for (size_t var = 0; var < NVAR; var++)
        for (uint32_t q = 0; q < QUADS; q++)
            PB_CHECK(before.result[var][q] == PB_OK);
    change_every_file(out, cut_to_half);
    read_all(s, &after);
    pb_sampler_close(s);
    const size_t failed = check_read_or_damaged(
        &before, &after, format == PB_TEXTURE_TIFF ? "corrupt or truncated TIFF tile" : NULL);
    PB_CHECK(failed > 0); /* else the test would prove nothing */
}

PB_TEST(truncated_in_place_perquad_tiff)
{
    check_truncated_in_place(PB_BAKE_LAYOUT_PERQUAD, PB_TEXTURE_TIFF);
}

PB_TEST(truncated_in_place_atlas_tiff)
{
    check_truncated_in_place(PB_BAKE_LAYOUT_ATLAS, PB_TEXTURE_TIFF);
}

PB_TEST(truncated_in_place_perquad_exr)
{
    check_truncated_in_place(PB_BAKE_LAYOUT_PERQUAD, PB_TEXTURE_EXR);
}

PB_TEST(truncated_in_place_atlas_exr)
{
    check_truncated_in_place(PB_BAKE_LAYOUT_ATLAS, PB_TEXTURE_EXR);
}

/* Rewrites the TIFF at `path` in place, as `cp` does (truncated, then
 * written), with the same bytes but for those of every tile, inverted:
 * the same size and directories, other texels. */
static void rewrite_tiles(const char *path)
{
    size_t size = 0;
    unsigned char *bytes = (unsigned char *)pt_read_file(path, &size);
    TIFF *tif = TIFFOpen(path, "r");
    PB_CHECK(bytes != NULL && tif != NULL);
    if (!bytes || !tif) {
        free(bytes);
        return;
    }
    size_t tiles = 0;
    do {
        for (uint32_t i = 0; i < TIFFNumberOfTiles(tif); i++) {
            const uint64_t at = TIFFGetStrileOffset(tif, i), n = TIFFGetStrileByteCount(tif, i);
            PB_CHECK(at + n <= size);
            for (uint64_t b = at; b < at + n && b < size; b++)
                bytes[b] ^= 0xff;
            tiles++;
        }
    } while (TIFFReadDirectory(tif));
    TIFFClose(tif);
    PB_CHECK(tiles > 0);
    const int fd = open(path, O_WRONLY | O_TRUNC);
    PB_CHECK(fd >= 0);
    PB_CHECK(fd >= 0 && write(fd, bytes, size) == (ssize_t)size);
    if (fd >= 0)
        close(fd);
    free(bytes);
}

/* A bake's TIFF files rewritten in place with other tile bytes of the same
 * size under an open sampler that has read them all: every lookup fails
 * as a damaged tile naming the file, tile and level.  Uncompressed tiles
 * read, and fail their CRC-32; deflate ones fail zlib's own check of the
 * stream first. */
static void check_rewritten_in_place(pb_bake_layout layout, pb_texture_compression compression)
{
    static all_grids before, after;
    char out[600];
    snprintf(out, sizeof out, "%s/out", pt_temp_dir());
    if (!bake_compressed(out, 0.0, layout, PB_TEXTURE_TIFF, compression))
        return;
    pb_sampler *s = open_uncached(out);
    if (!s)
        return;
    read_all(s, &before);
    change_every_file(out, rewrite_tiles);
    read_all(s, &after);
    pb_sampler_close(s);
    const size_t failed = check_read_or_damaged(&before, &after,
                                                compression == PB_TEXTURE_COMPRESSION_NONE
                                                    ? "damaged tile: its CRC-32 is"
                                                    : "corrupt or truncated TIFF tile");
    PB_CHECK(failed == NVAR * QUADS);
}

PB_TEST(rewritten_in_place_perquad_tiff)
{
    check_rewritten_in_place(PB_BAKE_LAYOUT_PERQUAD, PB_TEXTURE_COMPRESSION_NONE);
}

PB_TEST(rewritten_in_place_atlas_tiff)
{
    check_rewritten_in_place(PB_BAKE_LAYOUT_ATLAS, PB_TEXTURE_COMPRESSION_NONE);
}

PB_TEST(rewritten_in_place_deflate_perquad_tiff)
{
    check_rewritten_in_place(PB_BAKE_LAYOUT_PERQUAD, PB_TEXTURE_COMPRESSION_ZIP);
}

PB_TEST(rewritten_in_place_deflate_atlas_tiff)
{
    check_rewritten_in_place(PB_BAKE_LAYOUT_ATLAS, PB_TEXTURE_COMPRESSION_ZIP);
}

PB_TEST(grid_output_count_invalid_mode_is_zero)
{
    char out[600];
    snprintf(out, sizeof out, "%s/out", pt_temp_dir());
    if (!bake_into(out, 0.0, PB_BAKE_LAYOUT_ATLAS, PB_TEXTURE_TIFF))
        return;
    pb_sampler *s = NULL;
    pb_error err;
    PB_CHECK(pb_sampler_open(out, NULL, &s, &err) == PB_OK);
    if (!s)
        return;
    PB_CHECK(pb_sampler_grid_output_count(s, 0, 4, PB_SAMPLE_CENTERS) == 16 * 4);
    PB_CHECK(pb_sampler_grid_output_count(s, 0, 4, PB_SAMPLE_VERTICES) == 25 * 4);
    PB_CHECK(pb_sampler_grid_output_count(s, 0, 4, (pb_sample_mode)7) == 0);
    PB_CHECK(pb_sampler_grid_output_count(s, 0, 4, (pb_sample_mode)-1) == 0);
    pb_sampler_close(s);
}

/* A range error shows (u, v) to the last bit: 1 + 1e-12 is not "1". */
PB_TEST(point_range_error_prints_all_digits)
{
    char out[600];
    snprintf(out, sizeof out, "%s/out", pt_temp_dir());
    if (!bake_into(out, 0.0, PB_BAKE_LAYOUT_ATLAS, PB_TEXTURE_TIFF))
        return;
    pb_sampler *s = NULL;
    pb_error err;
    PB_CHECK(pb_sampler_open(out, NULL, &s, &err) == PB_OK);
    if (!s)
        return;
    float values[4];
    PB_CHECK(pb_sampler_point(s, 0, 0, 0, 0, 1.0 + 1e-12, 0.5, 0.1, 0.1, values, &err) ==
             PB_ERR_INVALID_ARGUMENT);
    PB_CHECK_STR_CONTAINS(err.message, "(1.000000000001"); /* %g said "(1, 0.5)" */
    pb_sampler_close(s);
}

int main(int argc, char **argv)
{
    (void)bf_check_values; /* the fixture's baker check, not needed here */
    return pb_test_main(argc, argv);
}
