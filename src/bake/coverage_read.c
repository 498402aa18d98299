/* pb_bake_coverage_read (paintbake/bake.h): a bake's coverage report, as
 * its manifest records it.
 *
 * Design.  The manifest is read strictly, as the sampler reads it, so a
 * report is never shown for a bake the sampler would refuse.  The result
 * keeps the parsed manifest: the entries' names point into it and it is
 * freed with them (the public struct is the first member of the holder). */
#define _POSIX_C_SOURCE 200809L
#include "paintbake/bake.h"

#include "core/checked.h"
#include "manifest/manifest.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

typedef struct coverage_holder {
    pb_bake_coverage pub;
    pb_manifest *manifest;
    pb_bake_quad_id *ids; /* every entry's unreached quads */
} coverage_holder;

/* Fills h's entries from its manifest. */
static pb_result fill_entries(coverage_holder *h, pb_error *err)
{
    const pb_manifest *m = h->manifest;
    size_t entries = 0, ids = 0;
    for (size_t s = 0; s < m->subdiv_count; s++)
        if (m->subdivs[s].coverage) {
            entries += m->variable_count;
            for (size_t v = 0; v < m->variable_count; v++)
                ids += m->subdivs[s].coverage[v].unreached_count;
        }
    /* every subdiv has the record or none does: a bake writes all of them */
    h->pub.recorded = entries > 0 || m->subdiv_count == 0 || m->variable_count == 0;
    h->pub.entries = pb_calloc_array(entries ? entries : 1, sizeof *h->pub.entries);
    h->ids = pb_calloc_array(ids ? ids : 1, sizeof *h->ids);
    if (!h->pub.entries || !h->ids)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "coverage: out of memory");
    pb_bake_quad_id *next = h->ids;
    for (size_t s = 0; s < m->subdiv_count; s++) {
        const pb_manifest_subdiv *sd = &m->subdivs[s];
        for (size_t v = 0; sd->coverage && v < m->variable_count; v++) {
            const pb_manifest_coverage *c = &sd->coverage[v];
            pb_bake_coverage_entry *e = &h->pub.entries[h->pub.count++];
            e->subdiv = sd->name;
            e->variable = m->variables[v].name;
            e->area = c->area;
            e->painted_area = c->painted_area;
            e->painted_share = c->area > 0.0 ? c->painted_area / c->area : 0.0;
            e->unreached_count = c->unreached_count;
            e->unreached = next;
            for (size_t i = 0; i < c->unreached_count; i++, next++) {
                const pb_manifest_quad *q = &sd->quads[c->unreached[i]];
                next->ptex = c->unreached[i];
                next->face = q->face;
                next->quad = q->quad;
            }
        }
    }
    return PB_OK;
}

pb_result pb_bake_coverage_read(const char *bake, pb_bake_coverage **out, pb_error *err)
{
    if (!out)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_bake_coverage_read: NULL output");
    *out = NULL;
    if (!bake || !bake[0])
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_bake_coverage_read: no bake given");
    struct stat st;
    const int is_dir = stat(bake, &st) == 0 && S_ISDIR(st.st_mode);
    const size_t n = strlen(bake);
    char *path = malloc(n + sizeof "/manifest.json");
    if (!path)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "coverage: out of memory");
    memcpy(path, bake, n + 1);
    if (is_dir)
        memcpy(path + n, "/manifest.json", sizeof "/manifest.json");
    coverage_holder *h = calloc(1, sizeof *h);
    pb_result r =
        h ? PB_OK : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "coverage: out of memory");
    if (r == PB_OK && is_dir && stat(path, &st) != 0 && errno == ENOENT)
        r = pb_error_set(err, PB_ERR_IO, bake, 0, "not a bake directory: it has no manifest.json");
    if (r == PB_OK)
        r = pb_manifest_read(path, 0, &h->manifest, err);
    if (r == PB_OK)
        r = fill_entries(h, err);
    free(path);
    if (r != PB_OK) {
        pb_bake_coverage_free(h ? &h->pub : NULL);
        return r;
    }
    *out = &h->pub;
    return PB_OK;
}

void pb_bake_coverage_free(pb_bake_coverage *coverage)
{
    if (!coverage)
        return;
    coverage_holder *h = (coverage_holder *)coverage;
    pb_manifest_destroy(h->manifest);
    free(h->pub.entries);
    free(h->ids);
    free(h);
}
