/* Fuzz target: the bake manifest reader, both readings: the strict one
 * through pb_sampler_open, the lenient one (the incremental bake's) through
 * pb_manifest_parse directly, whose result must be a table a reuse can index.
 *
 * The bytes are written as manifest.json into the scratch directory and
 * opened as a bake.  pb_sampler_open() validates the whole manifest and
 * opens no texture file, so that is where the fuzzing is; on a manifest it
 * accepts, every subdiv, variable and (up to 256) quad record is walked and
 * one grid per subdiv is sampled at rate 1, which reaches the sampler's
 * file-opening error path (the scratch directory holds no texture files:
 * the texture reader has its own target, fuzz_texture).  Texture limits are
 * small (1024 x 1024, 1 MiB metadata) and the tile cache is 1 MiB.  Seeds:
 * fuzz/corpus/fuzz_manifest/, manifests of real bakes and variants.
 * Both readings of the reader, row by row and as one tree
 * (PB_MANIFEST_WHOLE_TREE), must agree on every input: the same error, or
 * the same quad tables. */
#include "fuzz_target.h"

#include "manifest/manifest.h"

#include <paintbake/sampler.h>

#include <stdlib.h>
#include <string.h>

static int same_error(const pb_error *a, const pb_error *b)
{
    return a->code == b->code && a->line == b->line && strcmp(a->file, b->file) == 0 &&
           strcmp(a->where, b->where) == 0 && strcmp(a->message, b->message) == 0;
}

static int same_quads(const pb_manifest *a, const pb_manifest *b)
{
    if (a->subdiv_count != b->subdiv_count || a->variable_count != b->variable_count ||
        a->file_count != b->file_count)
        return 0;
    for (size_t s = 0; s < a->subdiv_count; s++) {
        const pb_manifest_subdiv *x = &a->subdivs[s], *y = &b->subdivs[s];
        size_t n = x->quad_count;
        if (n != y->quad_count || memcmp(x->quads, y->quads, n * sizeof *x->quads) != 0 ||
            memcmp(x->quad_files, y->quad_files, n * a->variable_count * sizeof *x->quad_files) !=
                0 ||
            !x->quad_hashes != !y->quad_hashes ||
            (x->quad_hashes && memcmp(x->quad_hashes, y->quad_hashes, n * sizeof(uint64_t)) != 0))
            return 0;
    }
    return 1;
}

/* The two readings of text, with `flags`, agree. */
static void fuzz_both_readings(const char *text, size_t size, unsigned flags)
{
    pb_manifest *a = NULL, *b = NULL;
    pb_error ea, eb;
    pb_error_clear(&ea);
    pb_error_clear(&eb);
    pb_result ra = pb_manifest_parse("manifest.json", text, size, flags, &a, &ea);
    pb_result rb =
        pb_manifest_parse("manifest.json", text, size, flags | PB_MANIFEST_WHOLE_TREE, &b, &eb);
    if (ra != rb || (ra != PB_OK && !same_error(&ea, &eb)) || (ra == PB_OK && !same_quads(a, b)))
        abort();
    pb_manifest_destroy(a);
    pb_manifest_destroy(b);
}

/* The lenient reading: every quad's file indices within the file list and
 * every file's path set, as manifest.h promises. */
static void fuzz_lenient(const uint8_t *data, size_t size)
{
    char *text = malloc(size + 1);
    if (text == NULL)
        return;
    memcpy(text, data, size);
    text[size] = '\0';
    fuzz_both_readings(text, size, 0);
    fuzz_both_readings(text, size, PB_MANIFEST_LENIENT);
    pb_manifest *m = NULL;
    pb_error err;
    pb_result r = pb_manifest_parse("manifest.json", text, size, PB_MANIFEST_LENIENT, &m, &err);
    free(text);
    pb_fuzz_note("manifest (lenient)", r, &err);
    if (r != PB_OK) {
        if (m)
            abort(); /* the contract: *out is NULL on failure */
        return;
    }
    for (size_t i = 0; i < m->file_count; i++)
        if (m->files[i].path == NULL)
            abort();
    for (size_t s = 0; s < m->subdiv_count; s++) {
        const pb_manifest_subdiv *sd = &m->subdivs[s];
        if (sd->name == NULL || pb_manifest_find_subdiv(m, sd->name) == NULL)
            abort();
        for (size_t q = 0; q < sd->quad_count; q++)
            for (size_t v = 0; sd->quads[q].k >= 0 && v < m->variable_count; v++)
                if (sd->quad_files[q * m->variable_count + v] >= m->file_count)
                    abort();
    }
    pb_manifest_destroy(m);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_lenient(data, size);
    pb_fuzz_write("manifest.json", data, size);
    pb_sampler_options options = {0};
    options.cache_bytes = 1u << 20;
    options.texture.max_width = 1024;
    options.texture.max_height = 1024;
    options.texture.max_metadata_bytes = 1u << 20;
    pb_sampler *sampler = NULL;
    pb_error err;
    pb_result r = pb_sampler_open(pb_fuzz_dir(), &options, &sampler, &err);
    pb_fuzz_note("manifest", r, &err);
    if (r != PB_OK) {
        if (sampler)
            abort(); /* the contract: *out is NULL on failure */
        return 0;
    }
    size_t vars = pb_sampler_variable_count(sampler);
    for (size_t v = 0; v < vars; v++) {
        size_t index;
        if (pb_sampler_find_variable(sampler, pb_sampler_variable_name(sampler, v), &index, &err) !=
            PB_OK)
            abort();
    }
    float out[64];
    for (size_t s = 0; s < pb_sampler_subdiv_count(sampler); s++) {
        size_t quads = pb_sampler_quad_count(sampler, s);
        for (uint32_t q = 0; q < quads && q < 256; q++) {
            pb_sampler_quad rec;
            if (pb_sampler_get_quad(sampler, s, q, &rec, &err) != PB_OK)
                abort();
        }
        pb_sampler_quad rec;
        if (pb_sampler_get_quad(sampler, s, (uint32_t)quads, &rec, &err) == PB_OK)
            abort();
        if (quads > 0 && vars > 0 &&
            pb_sampler_grid_output_count(sampler, 0, 1, PB_SAMPLE_CENTERS) <= 64)
            (void)pb_sampler_grid(sampler, s, 0, 1, PB_SAMPLE_CENTERS, 0, out, &err);
    }
    pb_sampler_close(sampler);
    return 0;
}
