/* The sampler against hostile changes to the bake it reads: a rebake
 * committed into the same directory while a sampler is open must never
 * show through it (each lookup returns the opened bake's value or fails
 * cleanly), and the API's small contracts found broken by an attack on the
 * readers.  The values are checked against the same bake read by a sampler
 * opened and read in full before the change. */
#include "bake/bake_fixture.h"

#include <paintbake/sampler.h>

enum { RATE = 8, GRID = RATE * RATE, QUADS = 16, NVAR = 2 };

static int bake_into(const char *out, double phase, pb_bake_layout layout, pb_texture_format format)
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
    o.thread_count = 2;
    pb_bake_stats st;
    int ok = bf_bake(scene, &o, out, &st);
    PB_CHECK(ok);
    pb_scene_destroy(scene);
    return ok;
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
