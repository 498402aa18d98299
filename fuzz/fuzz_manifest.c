/* Fuzz target: the bake manifest reader (pb_sampler_open).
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

#include <paintbake/sampler.h>

#include <stdlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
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
