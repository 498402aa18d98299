/* The "coverage" table of a subdiv in a bake's manifest (manifest.h): one
 * record per variable, in the order of "variables", with the surface area
 * of the quads baked, the area painted and the quads no view reaches.
 *
 * Design.  The table is optional in both readings, so a bake of an older
 * build opens as before (sd->coverage stays NULL); when present it is
 * checked as strictly as the rest in the strict reading: its keys, one
 * record per variable naming it, 0 <= painted_area <= area, and unreached
 * ptex ids in range and ascending.  The lenient reading takes it as it is
 * but still refuses what it could not index safely. */
#include "manifest/manifest.h"

#include "core/checked.h"
#include "core/json.h"
#include "core/names.h"

#include <string.h>

static const char *const coverage_keys[] = {
    "variable", "area", "painted_area", "unreached", "quad_area", "quad_painted", NULL};

/* The optional per-quad lists of record `c`: both, of quad_count numbers,
 * or neither (an older build's record). */
static pb_result parse_quads(pb_json *j, const cJSON *it, const pb_manifest_subdiv *sd,
                             pb_manifest_coverage *c)
{
    const size_t n = sd->quad_count ? sd->quad_count : 1;
    c->quad_area = pb_calloc_array(n, sizeof *c->quad_area);
    c->quad_painted = pb_calloc_array(n, sizeof *c->quad_painted);
    if (!c->quad_area || !c->quad_painted)
        return pb_error_set(j->err, PB_ERR_NO_MEMORY, NULL, 0, "manifest: out of memory");
    int has_area = 0, has_painted = 0;
    pb_result r = pb_json_finites(j, it, "quad_area", 0, sd->quad_count, c->quad_area, &has_area);
    if (r == PB_OK)
        r = pb_json_finites(j, it, "quad_painted", 0, sd->quad_count, c->quad_painted,
                            &has_painted);
    if (r == PB_OK && has_area != has_painted)
        r = pb_json_fail_at(j, has_area ? "quad_area" : "quad_painted", PB_ERR_INVALID_INPUT,
                            "quad_area and quad_painted come together");
    if (r != PB_OK || !has_area) {
        free(c->quad_area);
        free(c->quad_painted);
        c->quad_area = c->quad_painted = NULL;
    }
    return r;
}

/* The ids of record `c`'s "unreached" array; the path is at the record. */
static pb_result parse_unreached(pb_json *j, const cJSON *it, const pb_manifest_subdiv *sd,
                                 pb_manifest_coverage *c)
{
    const cJSON *list = NULL;
    size_t count = 0;
    pb_result r = pb_json_array(j, it, "unreached", 1, &list, &count);
    if (r != PB_OK)
        return r;
    c->unreached = pb_calloc_array(count ? count : 1, sizeof *c->unreached);
    if (!c->unreached)
        return pb_error_set(j->err, PB_ERR_NO_MEMORY, NULL, 0, "manifest: out of memory");
    size_t i = 0, mark = pb_json_push_key(j, "unreached");
    for (const cJSON *id = list->child; id && r == PB_OK; id = id->next, i++) {
        size_t old = pb_json_push_index(j, i);
        int64_t ptex = 0;
        r = pb_json_value_int(j, id, 0, (int64_t)sd->quad_count - 1, &ptex);
        if (r == PB_OK && i > 0 && (uint32_t)ptex <= c->unreached[i - 1])
            r = pb_json_fail(j, PB_ERR_INVALID_INPUT,
                             "ptex %lld after %u: unreached quads are listed in ascending order",
                             (long long)ptex, (unsigned)c->unreached[i - 1]);
        c->unreached[i] = (uint32_t)ptex;
        c->unreached_count = i + 1;
        pb_json_pop(j, old);
    }
    pb_json_pop(j, mark);
    return r;
}

static pb_result parse_record(pb_json *j, const cJSON *it, const pb_manifest *m, size_t v,
                              const pb_manifest_subdiv *sd, pb_manifest_coverage *c, int strict)
{
    if (!cJSON_IsObject(it))
        return pb_json_fail(j, PB_ERR_INVALID_INPUT, "expected an object");
    pb_result r = strict ? pb_json_check_keys(j, it, coverage_keys) : PB_OK;
    const char *name = NULL;
    if (r == PB_OK)
        r = pb_json_string(j, it, "variable", 1, &name);
    if (r == PB_OK && strict && m->variables[v].name && strcmp(name, m->variables[v].name) != 0)
        r = pb_json_fail_at(j, "variable", PB_ERR_INVALID_INPUT,
                            "coverage record %zu names variable '%s', the variables list '%s' "
                            "there",
                            v, name, m->variables[v].name);
    if (r == PB_OK)
        r = pb_json_finite(j, it, "area", 1, &c->area, NULL);
    if (r == PB_OK)
        r = pb_json_finite(j, it, "painted_area", 1, &c->painted_area, NULL);
    if (r == PB_OK && !(c->area >= 0.0))
        r = pb_json_fail_at(j, "area", PB_ERR_INVALID_INPUT, "area %.17g is negative", c->area);
    if (r == PB_OK && !(c->painted_area >= 0.0 && c->painted_area <= c->area))
        r = pb_json_fail_at(j, "painted_area", PB_ERR_INVALID_INPUT,
                            "painted_area %.17g is not in [0, area %.17g]", c->painted_area,
                            c->area);
    if (r == PB_OK)
        r = parse_unreached(j, it, sd, c);
    if (r == PB_OK)
        r = parse_quads(j, it, sd, c);
    return r;
}

pb_result pb_manifest_parse_coverage(pb_json *j, const cJSON *it, const pb_manifest *m,
                                     pb_manifest_subdiv *sd, int strict)
{
    const cJSON *table = NULL;
    size_t count = 0;
    pb_result r = pb_json_array(j, it, "coverage", 0, &table, &count);
    if (r != PB_OK || !table)
        return r;
    const size_t nv = m->variable_count;
    if (count != nv)
        return pb_json_fail_at(
            j, "coverage", PB_ERR_INVALID_INPUT, "coverage lists %zu %s for %zu %s", count,
            pb_plural(count, "record", "records"), nv, pb_plural(nv, "variable", "variables"));
    sd->coverage = pb_calloc_array(nv ? nv : 1, sizeof *sd->coverage);
    if (!sd->coverage)
        return pb_error_set(j->err, PB_ERR_NO_MEMORY, NULL, 0, "manifest: out of memory");
    size_t v = 0, mark = pb_json_push_key(j, "coverage");
    for (const cJSON *rec = table->child; rec && r == PB_OK; rec = rec->next, v++) {
        size_t old = pb_json_push_index(j, v);
        r = parse_record(j, rec, m, v, sd, &sd->coverage[v], strict);
        pb_json_pop(j, old);
    }
    pb_json_pop(j, mark);
    return r;
}
