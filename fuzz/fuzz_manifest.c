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
 * fuzz/corpus/fuzz_manifest/, manifests of real bakes and variants. */
#include "fuzz_target.h"

#include "manifest/manifest.h"

#include <paintbake/sampler.h>

#include <stdlib.h>
#include <string.h>

/* The lenient reading: every quad's file indices within the file list and
 * every file's path set, as manifest.h promises. */
static void fuzz_lenient(const uint8_t *data, size_t size)
{
    char *text = malloc(size + 1);
    if (text == NULL)
        return;
    memcpy(text, data, size);
    text[size] = '\0';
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
