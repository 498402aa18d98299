/* The few manifest fields a Ptex export records that the sampler's API
 * does not expose (ptex_export_internal.h).
 *
 * Design: the sampler has already opened and validated the whole manifest
 * (pb_sampler_open) before this runs; this reads it again with the same
 * strict reader (src/manifest), which parses and checks these fields too,
 * and takes the strings over.  Reading the file rather than reaching into
 * the sampler's private tables keeps the export on the documented format
 * (docs/bake-format.md) alone.
 */
#include "export/ptex_export_internal.h"

#include "manifest/manifest.h"

#include <stdlib.h>
#include <string.h>

/* Moves the identity out of m (the pointers taken are set to NULL). */
static pb_result take_identity(pb_manifest *m, pb_bake_identity *id)
{
    id->scene = m->scene;
    id->generator = m->generator;
    id->settings_hash = m->settings_hash;
    m->scene = m->generator = m->settings_hash = NULL;
    id->data = m->data;
    size_t nv = m->variable_count, ns = m->subdiv_count;
    id->colorspace = calloc(nv ? nv : 1, sizeof *id->colorspace);
    id->default_value = calloc(nv ? nv : 1, sizeof *id->default_value);
    id->mesh_hash = calloc(ns ? ns : 1, sizeof *id->mesh_hash);
    if (!id->colorspace || !id->default_value || !id->mesh_hash)
        return PB_ERR_NO_MEMORY;
    id->variable_count = nv;
    id->subdiv_count = ns;
    for (size_t v = 0; v < nv; v++) {
        id->colorspace[v] = m->variables[v].colorspace;
        m->variables[v].colorspace = NULL;
        for (uint32_t c = 0; c < m->variables[v].channels && c < PB_BAKE_ID_MAX_CHANNELS; c++)
            id->default_value[v][c] = m->variables[v].default_value[c];
    }
    for (size_t s = 0; s < ns; s++) {
        id->mesh_hash[s] = m->subdivs[s].mesh_hash;
        m->subdivs[s].mesh_hash = NULL;
    }
    return PB_OK;
}

pb_result pb_bake_identity_read(const char *manifest_path, pb_bake_identity *out, pb_error *err)
{
    memset(out, 0, sizeof *out);
    pb_manifest *m = NULL;
    pb_result r = pb_manifest_read(manifest_path, 0, &m, err);
    if (r != PB_OK)
        return r;
    r = take_identity(m, out);
    pb_manifest_destroy(m);
    if (r != PB_OK) {
        pb_bake_identity_free(out);
        return pb_error_set(err, r, NULL, 0, "out of memory");
    }
    return PB_OK;
}

void pb_bake_identity_free(pb_bake_identity *id)
{
    if (!id)
        return;
    for (size_t v = 0; id->colorspace && v < id->variable_count; v++)
        free(id->colorspace[v]);
    for (size_t s = 0; id->mesh_hash && s < id->subdiv_count; s++)
        free(id->mesh_hash[s]);
    free(id->colorspace);
    free(id->default_value);
    free(id->mesh_hash);
    free(id->scene);
    free(id->generator);
    free(id->settings_hash);
    memset(id, 0, sizeof *id);
}
