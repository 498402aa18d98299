/* Reading a bake's manifest.json (docs/bake-format.md, section 5) for the
 * sampler.
 *
 * Strict, in the cgltf manner: parse with cJSON, then validate every key the
 * sampler relies on (types, integer ranges, cross references between
 * quads, files and variables, each file's level sizes against its K and slot
 * grid) before anything is used, so that a lookup can index the tables
 * without further checks.  Every failure names the manifest in err->file
 * and the JSON path in err->where ("subdivs[0].quads[5][7][1]").  As in the
 * scene reader, every object is checked for unknown and duplicate keys, also
 * those whose values the sampler does not use (pairs); those values (hashes,
 * generator) are not checked further.
 */
#include "sampler/sampler_internal.h"

#include "core/checked.h"
#include "core/names.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct parse_ctx {
    pb_sampler *s;
    pb_error *err;
} parse_ctx;

static pb_result bad(parse_ctx *p, pb_result code, const char *where, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

static pb_result bad(parse_ctx *p, pb_result code, const char *where, const char *format, ...)
{
    char message[512];
    va_list ap;
    va_start(ap, format);
    vsnprintf(message, sizeof message, format, ap);
    va_end(ap);
    pb_error_set(p->err, code, p->s->manifest_path, 0, "%s", message);
    pb_error_set_where(p->err, "%s", where);
    return code;
}

static char *dup_string(const char *text)
{
    if (!text)
        return NULL;
    size_t n = strlen(text) + 1;
    char *out = malloc(n);
    if (out)
        memcpy(out, text, n);
    return out;
}

/* An integer member (or array item when key is NULL) in [min, max]. */
static pb_result get_int(parse_ctx *p, const cJSON *item, const char *where, int64_t min,
                         int64_t max, int64_t *out)
{
    if (!item)
        return bad(p, PB_ERR_INVALID_INPUT, where, "missing integer");
    if (!cJSON_IsNumber(item) || !isfinite(item->valuedouble) ||
        item->valuedouble != floor(item->valuedouble))
        return bad(p, PB_ERR_INVALID_INPUT, where, "expected an integer");
    if (item->valuedouble < (double)min || item->valuedouble > (double)max)
        return bad(p, PB_ERR_INVALID_INPUT, where, "%.17g is outside [%lld, %lld]",
                   item->valuedouble, (long long)min, (long long)max);
    *out = (int64_t)item->valuedouble;
    return PB_OK;
}

static pb_result member_int(parse_ctx *p, const cJSON *obj, const char *key, const char *prefix,
                            int64_t min, int64_t max, int64_t *out)
{
    char where[PB_ERROR_WHERE_SIZE];
    snprintf(where, sizeof where, "%s%s%s", prefix, prefix[0] ? "." : "", key);
    return get_int(p, cJSON_GetObjectItemCaseSensitive(obj, key), where, min, max, out);
}

static pb_result member_string(parse_ctx *p, const cJSON *obj, const char *key, const char *prefix,
                               const char **out)
{
    char where[PB_ERROR_WHERE_SIZE];
    snprintf(where, sizeof where, "%s%s%s", prefix, prefix[0] ? "." : "", key);
    const cJSON *item = cJSON_GetObjectItemCaseSensitive(obj, key);
    if (!item)
        return bad(p, PB_ERR_INVALID_INPUT, where, "missing string");
    if (!cJSON_IsString(item) || !item->valuestring)
        return bad(p, PB_ERR_INVALID_INPUT, where, "expected a string");
    *out = item->valuestring;
    return PB_OK;
}

static pb_result member_array(parse_ctx *p, const cJSON *obj, const char *key, const char *prefix,
                              const cJSON **out, size_t *count)
{
    char where[PB_ERROR_WHERE_SIZE];
    snprintf(where, sizeof where, "%s%s%s", prefix, prefix[0] ? "." : "", key);
    const cJSON *item = cJSON_GetObjectItemCaseSensitive(obj, key);
    if (!item)
        return bad(p, PB_ERR_INVALID_INPUT, where, "missing array");
    if (!cJSON_IsArray(item))
        return bad(p, PB_ERR_INVALID_INPUT, where, "expected an array");
    *out = item;
    *count = (size_t)cJSON_GetArraySize(item);
    return PB_OK;
}

/* Keys of docs/bake-format.md, section 5.  A key the format does not have
 * is refused: a manifest of another (unversioned) variant, or a typo in a
 * hand-edited one, must not be half understood. */
static const char *const top_keys[] = {
    "paintbake_bake", "generator",      "scene",      "sample",  "layout",         "format",
    "data",           "max_resolution", "probe_rate", "pattern", "hash_algorithm", "settings_hash",
    "variables",      "files",          "subdivs",    NULL};
static const char *const variable_keys[] = {"name",    "channels",   "channel_names",
                                            "default", "colorspace", NULL};
static const char *const file_keys[] = {"path", "subdiv", "variable", "K",      "quad_count",
                                        "cols", "rows",   "bytes",    "levels", NULL};
static const char *const subdiv_keys[] = {"name",  "face_count",   "quad_count", "mesh_hash",
                                          "pairs", "quad_columns", "quads",      NULL};
static const char *const pair_keys[] = {"pose", "view", "hash", "image_hashes", NULL};

static pb_result check_keys(parse_ctx *p, const cJSON *obj, const char *const *known,
                            const char *prefix)
{
    const cJSON *item = NULL;
    cJSON_ArrayForEach(item, obj)
    {
        int found = 0;
        for (const char *const *k = known; *k && !found; k++)
            found = item->string && strcmp(item->string, *k) == 0;
        int twice = 0;
        for (const cJSON *o = obj->child; found && o != item && !twice; o = o->next)
            twice = o->string && strcmp(o->string, item->string) == 0;
        if (found && !twice)
            continue;
        char where[PB_ERROR_WHERE_SIZE];
        snprintf(where, sizeof where, "%s%s%.100s", prefix, prefix[0] ? "." : "",
                 item->string ? item->string : "?");
        if (twice)
            return bad(p, PB_ERR_INVALID_INPUT, where, "duplicate key");
        char list[256];
        size_t used = 0;
        list[0] = '\0';
        for (const char *const *k = known; *k; k++) {
            int n = snprintf(list + used, sizeof list - used, "%s%s", k == known ? "" : ", ", *k);
            if (n < 0 || (size_t)n >= sizeof list - used)
                break;
            used += (size_t)n;
        }
        return bad(p, PB_ERR_INVALID_INPUT, where, "unknown key (allowed here: %s)", list);
    }
    return PB_OK;
}

/* The pose-view pairs of a subdiv: only their keys (the sampler does not use
 * them, an incremental bake does). */
static pb_result check_pairs(parse_ctx *p, const cJSON *subdiv, const char *prefix)
{
    const cJSON *pairs = cJSON_GetObjectItemCaseSensitive(subdiv, "pairs");
    if (pairs == NULL)
        return PB_OK;
    char where[PB_ERROR_WHERE_SIZE];
    snprintf(where, sizeof where, "%s.pairs", prefix);
    if (!cJSON_IsArray(pairs))
        return bad(p, PB_ERR_INVALID_INPUT, where, "expected an array");
    size_t j = 0;
    const cJSON *it = NULL;
    cJSON_ArrayForEach(it, pairs)
    {
        snprintf(where, sizeof where, "%s.pairs[%zu]", prefix, j++);
        if (!cJSON_IsObject(it))
            return bad(p, PB_ERR_INVALID_INPUT, where, "expected an object");
        pb_result r = check_keys(p, it, pair_keys, where);
        if (r != PB_OK)
            return r;
    }
    return PB_OK;
}

static pb_result parse_variables(parse_ctx *p, const cJSON *root)
{
    pb_sampler *s = p->s;
    const cJSON *vars = NULL;
    size_t n = 0;
    pb_result r = member_array(p, root, "variables", "", &vars, &n);
    if (r != PB_OK)
        return r;
    if (n == 0 || n > 1024)
        return bad(p, PB_ERR_INVALID_INPUT, "variables", "%zu variables (expected 1..1024)", n);
    s->variables = pb_calloc_array(n, sizeof *s->variables);
    if (!s->variables)
        return pb_error_set(p->err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    s->variable_count = n;
    for (size_t v = 0; v < n; v++) {
        char where[64];
        snprintf(where, sizeof where, "variables[%zu]", v);
        const cJSON *it = cJSON_GetArrayItem(vars, (int)v);
        if (!cJSON_IsObject(it))
            return bad(p, PB_ERR_INVALID_INPUT, where, "expected an object");
        if ((r = check_keys(p, it, variable_keys, where)) != PB_OK)
            return r;
        const char *name = NULL;
        int64_t channels = 0;
        if ((r = member_string(p, it, "name", where, &name)) != PB_OK ||
            (r = member_int(p, it, "channels", where, 1, 4, &channels)) != PB_OK)
            return r;
        pb_sampler_variable *var = &s->variables[v];
        var->name = dup_string(name);
        var->channels = (uint32_t)channels;
        if (!var->name)
            return pb_error_set(p->err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
        for (size_t u = 0; u < v; u++)
            if (strcmp(s->variables[u].name, name) == 0)
                return bad(p, PB_ERR_INVALID_INPUT, where, "variable '%s' listed twice", name);
        const cJSON *names = NULL;
        size_t name_count = 0;
        if ((r = member_array(p, it, "channel_names", where, &names, &name_count)) != PB_OK)
            return r;
        if (name_count != var->channels + 1)
            return bad(p, PB_ERR_INVALID_INPUT, where,
                       "channel_names has %zu names, expected channels + 1 = %u", name_count,
                       (unsigned)var->channels + 1);
        for (uint32_t c = 0; c <= var->channels; c++) {
            const cJSON *cn = cJSON_GetArrayItem(names, (int)c);
            if (!cJSON_IsString(cn) || !cn->valuestring) {
                char w[160];
                snprintf(w, sizeof w, "%s.channel_names[%u]", where, (unsigned)c);
                return bad(p, PB_ERR_INVALID_INPUT, w, "expected a string");
            }
            var->channel_names[c] = dup_string(cn->valuestring);
            if (!var->channel_names[c])
                return pb_error_set(p->err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
        }
        const cJSON *def = NULL;
        size_t def_count = 0;
        if ((r = member_array(p, it, "default", where, &def, &def_count)) != PB_OK)
            return r;
        if (def_count != var->channels)
            return bad(p, PB_ERR_INVALID_INPUT, where, "default has %zu %s, expected %u", def_count,
                       pb_plural(def_count, "value", "values"), (unsigned)var->channels);
        for (uint32_t c = 0; c < var->channels; c++) {
            const cJSON *d = cJSON_GetArrayItem(def, (int)c);
            if (!cJSON_IsNumber(d)) {
                char w[160];
                snprintf(w, sizeof w, "%s.default[%u]", where, (unsigned)c);
                return bad(p, PB_ERR_INVALID_INPUT, w, "expected a number");
            }
            var->default_value[c] = (float)d->valuedouble;
        }
    }
    return PB_OK;
}

/* The size of per-quad level l (j = k - l) of a file with this slot grid. */
static void expected_level(const pb_sampler *s, const pb_sampler_file *f, int32_t l, uint64_t *w,
                           uint64_t *h)
{
    uint64_t b = (uint64_t)1 << (f->k - l);
    if (s->mode == PB_SAMPLE_VERTICES)
        b += 1;
    *w = f->cols * b;
    *h = f->rows * b;
}

static pb_result parse_files(parse_ctx *p, const cJSON *root)
{
    pb_sampler *s = p->s;
    const cJSON *files = NULL;
    size_t n = 0;
    pb_result r = member_array(p, root, "files", "", &files, &n);
    if (r != PB_OK)
        return r;
    if (n > ((size_t)1 << 31))
        return bad(p, PB_ERR_LIMIT, "files", "too many files (%zu)", n);
    s->files = pb_calloc_array(n ? n : 1, sizeof *s->files);
    if (!s->files)
        return pb_error_set(p->err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    s->file_count = n;
    for (size_t i = 0; i < n; i++) {
        char where[64];
        snprintf(where, sizeof where, "files[%zu]", i);
        const cJSON *it = cJSON_GetArrayItem(files, (int)i);
        if (!cJSON_IsObject(it))
            return bad(p, PB_ERR_INVALID_INPUT, where, "expected an object");
        if ((r = check_keys(p, it, file_keys, where)) != PB_OK)
            return r;
        pb_sampler_file *f = &s->files[i];
        atomic_init(&f->state, 0);
        const char *path = NULL;
        int64_t subdiv = 0, variable = 0, k = 0, quad_count = 0, cols = 0, rows = 0, bytes = 0;
        if ((r = member_string(p, it, "path", where, &path)) != PB_OK ||
            (r = member_int(p, it, "subdiv", where, 0, INT32_MAX, &subdiv)) != PB_OK ||
            (r = member_int(p, it, "variable", where, 0, (int64_t)s->variable_count - 1,
                            &variable)) != PB_OK ||
            (r = member_int(p, it, "K", where, 0, PB_MAX_K, &k)) != PB_OK ||
            (r = member_int(p, it, "quad_count", where, 1, INT32_MAX, &quad_count)) != PB_OK ||
            (r = member_int(p, it, "cols", where, 1, 1 << 17, &cols)) != PB_OK ||
            (r = member_int(p, it, "rows", where, 1, 1 << 17, &rows)) != PB_OK ||
            (r = member_int(p, it, "bytes", where, 0, INT64_MAX / 2, &bytes)) != PB_OK)
            return r;
        /* a relative path inside the bake: no absolute path, no ".." */
        if (path[0] == '\0' || path[0] == '/' || strstr(path, "..")) {
            char w[80];
            snprintf(w, sizeof w, "%s.path", where);
            return bad(p, PB_ERR_INVALID_INPUT, w, "'%s' is not a relative path inside the bake",
                       path);
        }
        if ((uint64_t)cols * (uint64_t)rows < (uint64_t)quad_count)
            return bad(p, PB_ERR_INVALID_INPUT, where, "%lld x %lld slots for %lld quads",
                       (long long)cols, (long long)rows, (long long)quad_count);
        f->subdiv = (size_t)subdiv;
        f->variable = (size_t)variable;
        f->k = (int32_t)k;
        f->quad_count = (uint32_t)quad_count;
        f->cols = (uint32_t)cols;
        f->rows = (uint32_t)rows;
        f->bytes = (uint64_t)bytes;
        f->rel_path = dup_string(path);
        size_t dn = strlen(s->dir), pn = strlen(path);
        f->path = malloc(dn + pn + 2);
        if (!f->rel_path || !f->path)
            return pb_error_set(p->err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
        memcpy(f->path, s->dir, dn);
        f->path[dn] = '/';
        memcpy(f->path + dn + 1, path, pn + 1);

        const cJSON *levels = NULL;
        size_t level_count = 0;
        if ((r = member_array(p, it, "levels", where, &levels, &level_count)) != PB_OK)
            return r;
        if (level_count != (size_t)k + 1)
            return bad(p, PB_ERR_INVALID_INPUT, where, "%zu %s for K = %lld (expected K + 1)",
                       level_count, pb_plural(level_count, "level", "levels"), (long long)k);
        for (int32_t l = 0; l <= f->k; l++) {
            char w[160];
            snprintf(w, sizeof w, "%s.levels[%d]", where, (int)l);
            const cJSON *size = cJSON_GetArrayItem(levels, l);
            int64_t lw = 0, lh = 0;
            if (!cJSON_IsArray(size) || cJSON_GetArraySize(size) != 2)
                return bad(p, PB_ERR_INVALID_INPUT, w, "expected [width, height]");
            if ((r = get_int(p, cJSON_GetArrayItem(size, 0), w, 1, 1 << 17, &lw)) != PB_OK ||
                (r = get_int(p, cJSON_GetArrayItem(size, 1), w, 1, 1 << 17, &lh)) != PB_OK)
                return r;
            uint64_t ew, eh;
            expected_level(s, f, l, &ew, &eh);
            if ((uint64_t)lw != ew || (uint64_t)lh != eh)
                return bad(p, PB_ERR_INVALID_INPUT, w,
                           "level is %lld x %lld; K = %d with %u x %u slots in %s mode needs "
                           "%llu x %llu",
                           (long long)lw, (long long)lh, (int)f->k, (unsigned)f->cols,
                           (unsigned)f->rows,
                           s->mode == PB_SAMPLE_VERTICES ? "vertices" : "centers",
                           (unsigned long long)ew, (unsigned long long)eh);
            f->levels[l].width = (uint32_t)lw;
            f->levels[l].height = (uint32_t)lh;
        }
    }
    return PB_OK;
}

static pb_result parse_subdivs(parse_ctx *p, const cJSON *root)
{
    pb_sampler *s = p->s;
    const cJSON *subdivs = NULL;
    size_t n = 0;
    pb_result r = member_array(p, root, "subdivs", "", &subdivs, &n);
    if (r != PB_OK)
        return r;
    if (n == 0 || n > 65536)
        return bad(p, PB_ERR_INVALID_INPUT, "subdivs", "%zu subdivs (expected 1..65536)", n);
    s->subdivs = pb_calloc_array(n, sizeof *s->subdivs);
    if (!s->subdivs)
        return pb_error_set(p->err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
    s->subdiv_count = n;
    for (size_t i = 0; i < s->file_count; i++)
        if (s->files[i].subdiv >= n) {
            char w[64];
            snprintf(w, sizeof w, "files[%zu].subdiv", i);
            return bad(p, PB_ERR_INVALID_INPUT, w, "subdiv %zu of %zu", s->files[i].subdiv, n);
        }
    const size_t nv = s->variable_count;
    for (size_t si = 0; si < n; si++) {
        char where[64];
        snprintf(where, sizeof where, "subdivs[%zu]", si);
        const cJSON *it = cJSON_GetArrayItem(subdivs, (int)si);
        if (!cJSON_IsObject(it))
            return bad(p, PB_ERR_INVALID_INPUT, where, "expected an object");
        if ((r = check_keys(p, it, subdiv_keys, where)) != PB_OK ||
            (r = check_pairs(p, it, where)) != PB_OK)
            return r;
        pb_sampler_subdiv *sd = &s->subdivs[si];
        const char *name = NULL;
        int64_t face_count = 0, quad_count = 0;
        const cJSON *quads = NULL;
        size_t listed = 0;
        if ((r = member_string(p, it, "name", where, &name)) != PB_OK ||
            (r = member_int(p, it, "face_count", where, 0, INT32_MAX, &face_count)) != PB_OK ||
            (r = member_int(p, it, "quad_count", where, 0, INT32_MAX, &quad_count)) != PB_OK ||
            (r = member_array(p, it, "quads", where, &quads, &listed)) != PB_OK)
            return r;
        sd->name = dup_string(name);
        if (!sd->name)
            return pb_error_set(p->err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
        for (size_t u = 0; u < si; u++)
            if (strcmp(s->subdivs[u].name, name) == 0)
                return bad(p, PB_ERR_INVALID_INPUT, where, "subdiv '%s' listed twice", name);
        if (listed != (size_t)quad_count)
            return bad(p, PB_ERR_INVALID_INPUT, where, "quads lists %zu %s, quad_count is %lld",
                       listed, pb_plural(listed, "quad", "quads"), (long long)quad_count);
        sd->face_count = (size_t)face_count;
        sd->quad_count = (size_t)quad_count;
        size_t qf_count = 0;
        if (!pb_mul_size(sd->quad_count, nv, &qf_count))
            return bad(p, PB_ERR_LIMIT, where, "too many quads");
        sd->quads = pb_calloc_array(sd->quad_count ? sd->quad_count : 1, sizeof *sd->quads);
        sd->quad_files = pb_calloc_array(qf_count ? qf_count : 1, sizeof *sd->quad_files);
        sd->face_first =
            pb_calloc_array(sd->face_count ? sd->face_count : 1, sizeof *sd->face_first);
        sd->face_quads =
            pb_calloc_array(sd->face_count ? sd->face_count : 1, sizeof *sd->face_quads);
        if (!sd->quads || !sd->quad_files || !sd->face_first || !sd->face_quads)
            return pb_error_set(p->err, PB_ERR_NO_MEMORY, NULL, 0, "sampler: out of memory");
        int64_t prev_face = -1;
        for (size_t q = 0; q < sd->quad_count; q++) {
            char w[160];
            snprintf(w, sizeof w, "%s.quads[%zu]", where, q);
            const cJSON *row = cJSON_GetArrayItem(quads, (int)q);
            if (!cJSON_IsArray(row) || cJSON_GetArraySize(row) != 8)
                return bad(p, PB_ERR_INVALID_INPUT, w,
                           "expected [ptex, face, quad, K, col, row, hash, files]");
            char wi[200];
            int64_t v[6] = {0};
            for (int c = 0; c < 6; c++) {
                snprintf(wi, sizeof wi, "%s[%d]", w, c);
                int64_t lo = c == 3 || c >= 4 ? -1 : 0;
                int64_t hi = c == 3 ? (int64_t)PB_MAX_K : INT32_MAX;
                r = get_int(p, cJSON_GetArrayItem(row, c), wi, lo, hi, &v[c]);
                if (r != PB_OK)
                    return r;
            }
            if (v[0] != (int64_t)q) {
                snprintf(wi, sizeof wi, "%s[0]", w);
                return bad(p, PB_ERR_INVALID_INPUT, wi, "ptex %lld listed at position %zu",
                           (long long)v[0], q);
            }
            /* faces in order, their quads numbered 0, 1, ... */
            if (v[1] >= face_count || v[1] < prev_face ||
                (v[1] == prev_face && v[2] != (int64_t)sd->face_quads[v[1]]) ||
                (v[1] != prev_face && v[2] != 0)) {
                snprintf(wi, sizeof wi, "%s[1]", w);
                return bad(p, PB_ERR_INVALID_INPUT, wi,
                           "face %lld quad %lld out of order (faces must be ascending, below "
                           "face_count %lld, quads numbered from 0)",
                           (long long)v[1], (long long)v[2], (long long)face_count);
            }
            if (v[1] != prev_face)
                sd->face_first[v[1]] = (uint32_t)q;
            sd->face_quads[v[1]]++;
            prev_face = v[1];
            pb_sampler_quad_rec *rec = &sd->quads[q];
            rec->face = (uint32_t)v[1];
            rec->quad = (uint32_t)v[2];
            rec->k = (int32_t)v[3];
            const cJSON *fl = cJSON_GetArrayItem(row, 7);
            snprintf(wi, sizeof wi, "%s[7]", w);
            if (!cJSON_IsArray(fl))
                return bad(p, PB_ERR_INVALID_INPUT, wi, "expected an array of file indices");
            if (rec->k < 0) {
                if (cJSON_GetArraySize(fl) != 0)
                    return bad(p, PB_ERR_INVALID_INPUT, wi, "a hole (K = -1) lists files");
                continue;
            }
            if (v[4] < 0 || v[5] < 0)
                return bad(p, PB_ERR_INVALID_INPUT, w, "col/row -1 on a quad with K = %d",
                           (int)rec->k);
            rec->col = (uint32_t)v[4];
            rec->row = (uint32_t)v[5];
            if ((size_t)cJSON_GetArraySize(fl) != nv)
                return bad(p, PB_ERR_INVALID_INPUT, wi, "%d files for %zu variables",
                           cJSON_GetArraySize(fl), nv);
            for (size_t var = 0; var < nv; var++) {
                char wf[240];
                snprintf(wf, sizeof wf, "%s[%zu]", wi, var);
                int64_t fi = 0;
                r = get_int(p, cJSON_GetArrayItem(fl, (int)var), wf, 0, (int64_t)s->file_count - 1,
                            &fi);
                if (r != PB_OK)
                    return r;
                const pb_sampler_file *f = &s->files[fi];
                if (f->subdiv != si || f->variable != var || f->k != rec->k)
                    return bad(p, PB_ERR_INVALID_INPUT, wf,
                               "file %lld holds subdiv %zu, variable %zu, K %d; the quad needs "
                               "subdiv %zu, variable %zu, K %d",
                               (long long)fi, f->subdiv, f->variable, (int)f->k, si, var,
                               (int)rec->k);
                if (rec->col >= f->cols || rec->row >= f->rows ||
                    (uint64_t)rec->row * f->cols + rec->col >= f->quad_count)
                    return bad(p, PB_ERR_INVALID_INPUT, w,
                               "slot (%u, %u) outside file %lld's %u x %u grid of %u quads",
                               (unsigned)rec->col, (unsigned)rec->row, (long long)fi,
                               (unsigned)f->cols, (unsigned)f->rows, (unsigned)f->quad_count);
                sd->quad_files[q * nv + var] = (uint32_t)fi;
            }
        }
    }
    return PB_OK;
}

pb_result pb_sampler_parse_manifest(pb_sampler *s, const char *text, pb_error *err)
{
    parse_ctx p = {s, err};
    cJSON *root = cJSON_Parse(text);
    if (!root) {
        const char *at = cJSON_GetErrorPtr();
        long line = 1;
        if (at && at >= text)
            for (const char *c = text; c < at; c++)
                line += *c == '\n';
        return pb_error_set(err, PB_ERR_PARSE, s->manifest_path, line, "not valid JSON");
    }
    pb_result r = PB_OK;
    if (!cJSON_IsObject(root)) {
        r = bad(&p, PB_ERR_INVALID_INPUT, "", "the manifest is not a JSON object");
        goto done;
    }
    const cJSON *version = cJSON_GetObjectItemCaseSensitive(root, "paintbake_bake");
    if (!version) {
        r = bad(&p, PB_ERR_INVALID_INPUT, "paintbake_bake",
                "not a paintbake bake manifest (no paintbake_bake key)");
        goto done;
    }
    if (!cJSON_IsNumber(version) || version->valuedouble != PB_SAMPLER_MANIFEST_VERSION) {
        r = bad(&p, PB_ERR_VERSION, "paintbake_bake",
                "manifest version %s; this build reads version %d",
                cJSON_IsNumber(version) ? "other than 1" : "not a number",
                PB_SAMPLER_MANIFEST_VERSION);
        if (cJSON_IsNumber(version))
            pb_error_set(err, PB_ERR_VERSION, s->manifest_path, 0,
                         "manifest version %.17g; this build reads version %d",
                         version->valuedouble, PB_SAMPLER_MANIFEST_VERSION);
        pb_error_set_where(err, "paintbake_bake");
        goto done;
    }
    if ((r = check_keys(&p, root, top_keys, "")) != PB_OK)
        goto done;
    const char *sample = "", *layout = "";
    if ((r = member_string(&p, root, "sample", "", &sample)) != PB_OK ||
        (r = member_string(&p, root, "layout", "", &layout)) != PB_OK)
        goto done;
    if (strcmp(sample, "centers") == 0)
        s->mode = PB_SAMPLE_CENTERS;
    else if (strcmp(sample, "vertices") == 0)
        s->mode = PB_SAMPLE_VERTICES;
    else {
        r = bad(&p, PB_ERR_INVALID_INPUT, "sample", "unknown sample mode '%s'", sample);
        goto done;
    }
    if (strcmp(layout, "atlas") == 0)
        s->perquad = 0;
    else if (strcmp(layout, "perquad") == 0)
        s->perquad = 1;
    else {
        r = bad(&p, PB_ERR_INVALID_INPUT, "layout", "unknown layout '%s'", layout);
        goto done;
    }
    if ((r = parse_variables(&p, root)) != PB_OK || (r = parse_files(&p, root)) != PB_OK ||
        (r = parse_subdivs(&p, root)) != PB_OK)
        goto done;
done:
    cJSON_Delete(root);
    return r;
}
