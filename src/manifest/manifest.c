/* The bake manifest reader, first pass (manifest.h): parse with cJSON and
 * copy every value into plain tables, checking its JSON type, its range and
 * the consistency of its own record (a file's slots against its quad count,
 * a quad row against its position) as it goes; a reference index is
 * checked against the table it points into when that table comes earlier
 * in the document (variables, then files, then subdivs), which keeps the
 * stored indices in range.  The relations between records are the second
 * pass, manifest_validate.c.  Every failure names the manifest in
 * err->file and the JSON path in err->where ("subdivs[0].quads[5][7][1]").
 * The quad rows come from the tree, or, read row by row (manifest_read.c),
 * each from its own small tree, made and freed here one row at a time.
 *
 * Strictly read, every object is also checked for unknown and duplicate
 * keys, those whose values no reader uses (pairs) included; the bake's
 * identity strings (scene, generator, settings and mesh hashes, colour
 * spaces) are copied as recorded, their contents not checked further.  The lenient reading is the
 * same walk with the strict-only parts skipped (manifest.h says which). */
#include "manifest/manifest.h"

#include "core/checked.h"
#include "manifest/manifest_rows.h"
#include "core/json.h"
#include "core/names.h"

#include <stdlib.h>
#include <string.h>

enum { MAX_LEVEL_SIZE = 1 << 17 };

typedef struct parse_ctx {
    pb_json j;
    pb_manifest *m;
    int strict;
    const pb_manifest_rows *rows; /* NULL: the rows are in the tree */
    size_t subdiv_index;          /* of the subdiv being read */
} parse_ctx;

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
static const char *const subdiv_keys[] = {"name",      "face_count", "quad_count",
                                          "mesh_hash", "pairs",      "quad_columns",
                                          "quads",     "coverage",   NULL};
static const char *const pair_keys[] = {"pose",          "view",  "hash", "image_hashes",
                                        "geometry_hash", "tiles", NULL};

static pb_result no_memory(parse_ctx *p)
{
    return pb_error_set(p->j.err, PB_ERR_NO_MEMORY, NULL, 0, "manifest: out of memory");
}

/* The element `index` of array `arr` is an object (with the keys `keys`
 * when strict); the path is at the element. */
static pb_result element_object(parse_ctx *p, const cJSON *it, const char *const *keys)
{
    if (!cJSON_IsObject(it))
        return pb_json_fail(&p->j, PB_ERR_INVALID_INPUT, "expected an object");
    return p->strict ? pb_json_check_keys(&p->j, it, keys) : PB_OK;
}

/* A required string member, copied into *out. */
static pb_result copy_string(parse_ctx *p, const cJSON *obj, const char *key, char **out)
{
    const char *text = NULL;
    pb_result r = pb_json_string(&p->j, obj, key, 1, &text);
    if (r != PB_OK)
        return r;
    return (*out = pb_json_strdup(text)) ? PB_OK : no_memory(p);
}

/* Parses a record of a table (the path is at the record). */
typedef pb_result (*record_fn)(parse_ctx *p, const cJSON *it, void *record);

/* The n elements of array `arr` (member `key` of the root) as a table of
 * `size`-byte records: allocates it zeroed into *out with *count = n (set
 * together, so a failure leaves a destroyable table), then parses each
 * element with fn at path key[i]; fn NULL leaves the records zero. */
static pb_result parse_records(parse_ctx *p, const char *key, const cJSON *arr, size_t n,
                               size_t size, void **out, size_t *count, record_fn fn)
{
    char *records = pb_calloc_array(n ? n : 1, size);
    *out = records;
    if (!records)
        return no_memory(p);
    *count = n;
    pb_result r = PB_OK;
    size_t i = 0, mark = pb_json_push_key(&p->j, key);
    for (const cJSON *it = fn ? arr->child : NULL; it && r == PB_OK; it = it->next, i++) {
        size_t old = pb_json_push_index(&p->j, i);
        r = fn(p, it, records + i * size);
        pb_json_pop(&p->j, old);
    }
    pb_json_pop(&p->j, mark);
    return r;
}

static pb_result parse_variable(parse_ctx *p, const cJSON *it, void *record)
{
    pb_manifest_variable *var = record;
    pb_json *j = &p->j;
    const char *name = NULL;
    int64_t channels = 0;
    pb_result r = element_object(p, it, variable_keys);
    if (r == PB_OK)
        r = pb_json_string(j, it, "name", 1, &name);
    if (r == PB_OK)
        r = pb_json_int(j, it, "channels", 1, 1, 4, &channels, NULL);
    if (r != PB_OK)
        return r;
    var->name = pb_json_strdup(name);
    var->channels = (uint32_t)channels;
    if (!var->name)
        return no_memory(p);
    const cJSON *names = NULL;
    size_t name_count = 0;
    if ((r = pb_json_array(j, it, "channel_names", 1, &names, &name_count)) != PB_OK)
        return r;
    if (name_count != var->channels + 1)
        return pb_json_fail(j, PB_ERR_INVALID_INPUT,
                            "channel_names has %zu names, expected channels + 1 = %u", name_count,
                            (unsigned)var->channels + 1);
    for (uint32_t c = 0; c <= var->channels; c++) {
        const char *cn = NULL;
        size_t old = pb_json_push_key(j, "channel_names");
        pb_json_push_index(j, c);
        r = pb_json_value_string(j, cJSON_GetArrayItem(names, (int)c), &cn);
        pb_json_pop(j, old);
        if (r != PB_OK)
            return r;
        if (!(var->channel_names[c] = pb_json_strdup(cn)))
            return no_memory(p);
    }
    const cJSON *def = NULL;
    size_t def_count = 0;
    if ((r = pb_json_array(j, it, "default", 1, &def, &def_count)) != PB_OK)
        return r;
    if (def_count != var->channels)
        return pb_json_fail(j, PB_ERR_INVALID_INPUT, "default has %zu %s, expected %u", def_count,
                            pb_plural(def_count, "value", "values"), (unsigned)var->channels);
    for (uint32_t c = 0; c < var->channels; c++) {
        double d = 0.0;
        size_t old = pb_json_push_key(j, "default");
        pb_json_push_index(j, c);
        r = pb_json_value_number(j, cJSON_GetArrayItem(def, (int)c), &d);
        pb_json_pop(j, old);
        if (r != PB_OK)
            return r;
        var->default_value[c] = d;
    }
    return copy_string(p, it, "colorspace", &var->colorspace);
}

/* Lenient: a variable's name, channels, default and colour space, or
 * nothing when one of them is missing or malformed (the incremental bake
 * then reuses nothing of that variable).  Only out of memory fails. */
static pb_result read_variable(parse_ctx *p, const cJSON *it, void *record)
{
    pb_manifest_variable *var = record;
    const cJSON *name = cJSON_GetObjectItemCaseSensitive(it, "name");
    const cJSON *channels = cJSON_GetObjectItemCaseSensitive(it, "channels");
    const cJSON *def = cJSON_GetObjectItemCaseSensitive(it, "default");
    const cJSON *colorspace = cJSON_GetObjectItemCaseSensitive(it, "colorspace");
    if (!cJSON_IsString(name) || !cJSON_IsNumber(channels) || !cJSON_IsString(colorspace) ||
        !(channels->valuedouble >= 1 && channels->valuedouble <= 4) ||
        channels->valuedouble != (double)(int)channels->valuedouble || !cJSON_IsArray(def) ||
        cJSON_GetArraySize(def) != (int)channels->valuedouble)
        return PB_OK;
    uint32_t c = 0;
    for (const cJSON *d = def->child; d; d = d->next, c++) {
        if (!cJSON_IsNumber(d))
            return PB_OK;
        var->default_value[c] = d->valuedouble;
    }
    var->channels = (uint32_t)channels->valuedouble;
    if (!(var->name = pb_json_strdup(name->valuestring)) ||
        !(var->colorspace = pb_json_strdup(colorspace->valuestring)))
        return no_memory(p);
    return PB_OK;
}

/* The top-level table `key` (variables, subdivs) of 1..max records (the
 * count checked only when strict). */
static pb_result parse_table(parse_ctx *p, const cJSON *root, const char *key, size_t max,
                             size_t size, void **out, size_t *count, record_fn fn)
{
    const cJSON *arr = NULL;
    size_t n = 0;
    pb_result r = pb_json_array(&p->j, root, key, 1, &arr, &n);
    if (r != PB_OK)
        return r;
    if (p->strict && (n == 0 || n > max))
        return pb_json_fail_at(&p->j, key, PB_ERR_INVALID_INPUT, "%zu %s (expected 1..%zu)", n, key,
                               max);
    return parse_records(p, key, arr, n, size, out, count, fn);
}

/* A relative path inside the bake: no absolute path, no "..". */
static pb_result parse_file_path(parse_ctx *p, const cJSON *it, pb_manifest_file *f)
{
    const char *path = NULL;
    pb_result r = pb_json_string(&p->j, it, "path", 1, &path);
    if (r != PB_OK)
        return r;
    if (path[0] == '\0' || path[0] == '/' || strstr(path, ".."))
        return pb_json_fail_at(&p->j, "path", PB_ERR_INVALID_INPUT,
                               "'%s' is not a relative path inside the bake", path);
    return (f->path = pb_json_strdup(path)) ? PB_OK : no_memory(p);
}

static pb_result parse_levels(parse_ctx *p, const cJSON *it, pb_manifest_file *f)
{
    pb_json *j = &p->j;
    const cJSON *levels = NULL;
    size_t level_count = 0;
    pb_result r = pb_json_array(j, it, "levels", 1, &levels, &level_count);
    if (r != PB_OK)
        return r;
    if (level_count != (size_t)f->k + 1)
        return pb_json_fail(j, PB_ERR_INVALID_INPUT, "%zu %s for K = %lld (expected K + 1)",
                            level_count, pb_plural(level_count, "level", "levels"),
                            (long long)f->k);
    size_t mark = pb_json_push_key(j, "levels");
    int32_t l = 0;
    for (const cJSON *size = levels->child; size && r == PB_OK; size = size->next, l++) {
        size_t old = pb_json_push_index(j, (size_t)l);
        int64_t w = 0, h = 0;
        if (!cJSON_IsArray(size) || cJSON_GetArraySize(size) != 2)
            r = pb_json_fail(j, PB_ERR_INVALID_INPUT, "expected [width, height]");
        if (r == PB_OK)
            r = pb_json_value_int(j, size->child, 1, MAX_LEVEL_SIZE, &w);
        if (r == PB_OK)
            r = pb_json_value_int(j, size->child->next, 1, MAX_LEVEL_SIZE, &h);
        f->levels[l].width = (uint32_t)w;
        f->levels[l].height = (uint32_t)h;
        pb_json_pop(j, old);
    }
    pb_json_pop(j, mark);
    return r;
}

static pb_result parse_file(parse_ctx *p, const cJSON *it, void *record)
{
    pb_manifest_file *f = record;
    pb_json *j = &p->j;
    pb_result r = element_object(p, it, file_keys);
    if (r == PB_OK)
        r = parse_file_path(p, it, f);
    if (r != PB_OK || !p->strict)
        return r;
    int64_t subdiv = 0, variable = 0, k = 0, quad_count = 0, cols = 0, rows = 0, bytes = 0;
    if ((r = pb_json_int(j, it, "subdiv", 1, 0, INT32_MAX, &subdiv, NULL)) != PB_OK ||
        (r = pb_json_int(j, it, "variable", 1, 0, (int64_t)p->m->variable_count - 1, &variable,
                         NULL)) != PB_OK ||
        (r = pb_json_int(j, it, "K", 1, 0, PB_MAX_K, &k, NULL)) != PB_OK ||
        (r = pb_json_int(j, it, "quad_count", 1, 1, INT32_MAX, &quad_count, NULL)) != PB_OK ||
        (r = pb_json_int(j, it, "cols", 1, 1, MAX_LEVEL_SIZE, &cols, NULL)) != PB_OK ||
        (r = pb_json_int(j, it, "rows", 1, 1, MAX_LEVEL_SIZE, &rows, NULL)) != PB_OK ||
        (r = pb_json_int(j, it, "bytes", 1, 0, INT64_MAX / 2, &bytes, NULL)) != PB_OK)
        return r;
    if ((uint64_t)cols * (uint64_t)rows < (uint64_t)quad_count)
        return pb_json_fail(j, PB_ERR_INVALID_INPUT, "%lld x %lld slots for %lld quads",
                            (long long)cols, (long long)rows, (long long)quad_count);
    f->subdiv = (size_t)subdiv;
    f->variable = (size_t)variable;
    f->k = (int32_t)k;
    f->quad_count = (uint32_t)quad_count;
    f->cols = (uint32_t)cols;
    f->rows = (uint32_t)rows;
    f->bytes = (uint64_t)bytes;
    return parse_levels(p, it, f);
}

static pb_result parse_files(parse_ctx *p, const cJSON *root)
{
    pb_manifest *m = p->m;
    const cJSON *files = NULL;
    size_t n = 0;
    pb_result r = pb_json_array(&p->j, root, "files", 1, &files, &n);
    if (r != PB_OK)
        return r;
    if (n > ((size_t)1 << 31))
        return pb_json_fail_at(&p->j, "files", PB_ERR_LIMIT, "too many files (%zu)", n);
    void *records = NULL;
    r = parse_records(p, "files", files, n, sizeof *m->files, &records, &m->file_count, parse_file);
    m->files = records;
    return r;
}

/* The pose-view pairs of a subdiv: only their keys (no reader uses them
 * but the bake's own hashes do). */
static pb_result check_pairs(parse_ctx *p, const cJSON *subdiv)
{
    const cJSON *pairs = cJSON_GetObjectItemCaseSensitive(subdiv, "pairs");
    if (pairs == NULL)
        return PB_OK;
    size_t mark = pb_json_push_key(&p->j, "pairs");
    pb_result r = pb_json_value_array(&p->j, pairs, NULL);
    size_t k = 0;
    for (const cJSON *it = r == PB_OK ? pairs->child : NULL; it && r == PB_OK; it = it->next, k++) {
        size_t old = pb_json_push_index(&p->j, k);
        r = element_object(p, it, pair_keys);
        pb_json_pop(&p->j, old);
    }
    pb_json_pop(&p->j, mark);
    return r;
}

int pb_manifest_parse_hash(const char *text, uint64_t *out)
{
    if (!text || strlen(text) != 16)
        return 0;
    uint64_t v = 0;
    for (int i = 0; i < 16; i++) {
        char c = text[i];
        int d = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
        if (d < 0)
            return 0;
        v = v << 4 | (uint64_t)d;
    }
    *out = v;
    return 1;
}

/* A pair's "image_hashes", one per variable (null for no image): into
 * pr->image_hashes, left NULL when malformed.  Only out of memory fails. */
static pb_result read_image_hashes(const cJSON *it, size_t nv, pb_manifest_pair *pr)
{
    const cJSON *images = cJSON_GetObjectItemCaseSensitive(it, "image_hashes");
    if (!cJSON_IsArray(images) || (size_t)cJSON_GetArraySize(images) != nv)
        return PB_OK;
    uint64_t *h = pb_calloc_array(nv ? nv : 1, sizeof *h);
    if (!h)
        return PB_ERR_NO_MEMORY;
    size_t v = 0;
    for (const cJSON *e = images->child; e; e = e->next, v++)
        if (!cJSON_IsNull(e) &&
            (!cJSON_IsString(e) || !pb_manifest_parse_hash(e->valuestring, &h[v]) || !h[v])) {
            free(h);
            return PB_OK;
        }
    pr->image_hashes = h;
    return PB_OK;
}

/* The dirty-region record of one pair (lenient): anything missing or
 * malformed leaves has_tiles 0, which only means the incremental bake
 * cannot use the tiles of that pair. */
static pb_result read_pair_tiles(const cJSON *it, size_t nv, pb_manifest_pair *pr)
{
    const cJSON *pose = cJSON_GetObjectItemCaseSensitive(it, "pose");
    const cJSON *view = cJSON_GetObjectItemCaseSensitive(it, "view");
    if (cJSON_IsString(pose) && cJSON_IsString(view) &&
        (!(pr->pose = pb_json_strdup(pose->valuestring)) ||
         !(pr->view = pb_json_strdup(view->valuestring))))
        return PB_ERR_NO_MEMORY;
    pb_result r = read_image_hashes(it, nv, pr);
    if (r != PB_OK)
        return r;
    const cJSON *hash = cJSON_GetObjectItemCaseSensitive(it, "hash");
    const cJSON *geometry = cJSON_GetObjectItemCaseSensitive(it, "geometry_hash");
    const cJSON *tiles = cJSON_GetObjectItemCaseSensitive(it, "tiles");
    if (!cJSON_IsString(hash) || !pb_manifest_parse_hash(hash->valuestring, &pr->hash) ||
        !cJSON_IsString(geometry) ||
        !pb_manifest_parse_hash(geometry->valuestring, &pr->geometry_hash) ||
        !cJSON_IsObject(tiles))
        return PB_OK;
    const cJSON *size = cJSON_GetObjectItemCaseSensitive(tiles, "size");
    const cJSON *cols = cJSON_GetObjectItemCaseSensitive(tiles, "columns");
    const cJSON *rows = cJSON_GetObjectItemCaseSensitive(tiles, "rows");
    const cJSON *hashes = cJSON_GetObjectItemCaseSensitive(tiles, "hashes");
    if (!cJSON_IsNumber(size) || !cJSON_IsNumber(cols) || !cJSON_IsNumber(rows) ||
        !(size->valuedouble >= 1 && size->valuedouble <= 4096) ||
        !(cols->valuedouble >= 0 && cols->valuedouble <= 65535) ||
        !(rows->valuedouble >= 0 && rows->valuedouble <= 65535) || !cJSON_IsArray(hashes) ||
        (size_t)cJSON_GetArraySize(hashes) != nv)
        return PB_OK;
    pr->tile_size = (uint32_t)size->valuedouble;
    pr->tile_cols = (uint32_t)cols->valuedouble;
    pr->tile_rows = (uint32_t)rows->valuedouble;
    const size_t n = (size_t)pr->tile_cols * pr->tile_rows;
    pr->tiles = pb_calloc_array(nv ? nv : 1, sizeof *pr->tiles);
    if (!pr->tiles)
        return PB_ERR_NO_MEMORY;
    size_t v = 0;
    for (const cJSON *h = hashes->child; h; h = h->next, v++) {
        if (cJSON_IsNull(h))
            continue;
        if (!cJSON_IsString(h) || strlen(h->valuestring) != 16 * n)
            return PB_OK;
        if (!(pr->tiles[v] = pb_calloc_array(n ? n : 1, sizeof(uint64_t))))
            return PB_ERR_NO_MEMORY;
        for (size_t i = 0; i < n; i++) {
            char hex[17];
            memcpy(hex, h->valuestring + 16 * i, 16);
            hex[16] = '\0';
            if (!pb_manifest_parse_hash(hex, &pr->tiles[v][i]))
                return PB_OK;
        }
    }
    pr->has_tiles = 1;
    return PB_OK;
}

/* Lenient: the pairs' hashes and tiles, for the incremental bake. */
static pb_result read_pairs(parse_ctx *p, const cJSON *subdiv, pb_manifest_subdiv *sd)
{
    const cJSON *pairs = cJSON_GetObjectItemCaseSensitive(subdiv, "pairs");
    if (!cJSON_IsArray(pairs))
        return PB_OK;
    size_t n = (size_t)cJSON_GetArraySize(pairs);
    sd->pairs = pb_calloc_array(n ? n : 1, sizeof *sd->pairs);
    if (!sd->pairs)
        return no_memory(p);
    sd->pair_count = n;
    size_t k = 0;
    for (const cJSON *it = pairs->child; it; it = it->next, k++)
        if (cJSON_IsObject(it) && read_pair_tiles(it, p->m->variable_count, &sd->pairs[k]) != PB_OK)
            return no_memory(p);
    return PB_OK;
}

/* One row [ptex, face, quad, K, col, row, hash, files] of subdiv sd at
 * position q; the path is at the row. */
static pb_result parse_quad(parse_ctx *p, const cJSON *row, pb_manifest_subdiv *sd, size_t q)
{
    pb_json *j = &p->j;
    const size_t nv = p->m->variable_count;
    if (!cJSON_IsArray(row) || cJSON_GetArraySize(row) != 8)
        return pb_json_fail(j, PB_ERR_INVALID_INPUT,
                            "expected [ptex, face, quad, K, col, row, hash, files]");
    int64_t v[6] = {0};
    const cJSON *item = row->child;
    pb_result r = PB_OK;
    for (int c = 0; c < 6 && r == PB_OK; c++, item = item->next) {
        size_t old = pb_json_push_index(j, (size_t)c);
        int64_t lo = c >= 3 ? -1 : 0;
        int64_t hi = c == 3 ? PB_MAX_K : INT32_MAX;
        r = pb_json_value_int(j, item, lo, hi, &v[c]);
        pb_json_pop(j, old);
    }
    if (r != PB_OK)
        return r;
    if (v[0] != (int64_t)q) {
        size_t old = pb_json_push_index(j, 0);
        r = pb_json_fail(j, PB_ERR_INVALID_INPUT, "ptex %lld listed at position %zu",
                         (long long)v[0], q);
        pb_json_pop(j, old);
        return r;
    }
    pb_manifest_quad *rec = &sd->quads[q];
    rec->face = (uint32_t)v[1];
    rec->quad = (uint32_t)v[2];
    rec->k = (int32_t)v[3];
    const cJSON *hash = item, *fl = item->next;
    size_t mark = pb_json_push_index(j, 7);
    if (!cJSON_IsArray(fl))
        r = pb_json_fail(j, PB_ERR_INVALID_INPUT, "expected an array of file indices");
    else if (rec->k < 0 && cJSON_GetArraySize(fl) != 0)
        r = pb_json_fail(j, PB_ERR_INVALID_INPUT, "a hole (K = -1) lists files");
    pb_json_pop(j, mark);
    if (r != PB_OK || rec->k < 0)
        return r;
    if (v[4] < 0 || v[5] < 0)
        return pb_json_fail(j, PB_ERR_INVALID_INPUT, "col/row -1 on a quad with K = %d",
                            (int)rec->k);
    rec->col = (uint32_t)v[4];
    rec->row = (uint32_t)v[5];
    if (sd->quad_hashes && (!cJSON_IsString(hash) ||
                            !pb_manifest_parse_hash(hash->valuestring, &sd->quad_hashes[q]))) {
        mark = pb_json_push_index(j, 6);
        r = pb_json_fail(j, PB_ERR_INVALID_INPUT, "expected a hash of 16 hex digits");
        pb_json_pop(j, mark);
        return r;
    }
    mark = pb_json_push_index(j, 7);
    if ((size_t)cJSON_GetArraySize(fl) != nv)
        r = pb_json_fail(j, PB_ERR_INVALID_INPUT, "%d files for %zu variables",
                         cJSON_GetArraySize(fl), nv);
    size_t var = 0;
    for (const cJSON *fi = fl->child; fi && r == PB_OK; fi = fi->next, var++) {
        size_t old = pb_json_push_index(j, var);
        int64_t index = 0;
        r = pb_json_value_int(j, fi, 0, (int64_t)p->m->file_count - 1, &index);
        sd->quad_files[q * nv + var] = (uint32_t)index;
        pb_json_pop(j, old);
    }
    pb_json_pop(j, mark);
    return r;
}

/* The members named `key` of object obj. */
static size_t member_count(const cJSON *obj, const char *key)
{
    size_t n = 0;
    for (const cJSON *m = obj->child; m; m = m->next)
        n += m->string && strcmp(m->string, key) == 0;
    return n;
}

/* The rows of block b, each parsed on its own (the path is at "quads").
 * A row that is not one complete JSON value fails without a message of
 * its own: the caller reads the whole tree again for that. */
static pb_result parse_row_block(parse_ctx *p, const pb_manifest_row_block *b,
                                 pb_manifest_subdiv *sd)
{
    size_t pos = b->begin;
    pb_result r = PB_OK;
    for (size_t q = 0; q < b->count && r == PB_OK; q++) {
        const char *text = NULL, *end = NULL;
        size_t size = 0;
        pb_manifest_rows_next(p->rows, b, &pos, &text, &size);
        cJSON *row = cJSON_ParseWithLengthOpts(text, size, &end, 0);
        size_t old = pb_json_push_index(&p->j, q);
        if (!row || end != text + size)
            r = pb_json_fail(&p->j, PB_ERR_PARSE, "not valid JSON");
        else
            r = parse_quad(p, row, sd, q);
        pb_json_pop(&p->j, old);
        cJSON_Delete(row);
    }
    return r;
}

static pb_result parse_subdiv(parse_ctx *p, const cJSON *it, void *record)
{
    pb_manifest_subdiv *sd = record;
    pb_json *j = &p->j;
    const pb_manifest_row_block *block =
        p->rows ? pb_manifest_rows_block(p->rows, p->subdiv_index) : NULL;
    p->subdiv_index++;
    pb_result r = element_object(p, it, subdiv_keys);
    if (r == PB_OK && p->strict)
        r = check_pairs(p, it);
    if (r == PB_OK && !p->strict)
        r = read_pairs(p, it, sd);
    const char *name = NULL;
    int64_t face_count = 0, quad_count = 0;
    const cJSON *quads = NULL;
    size_t listed = 0;
    if (r == PB_OK)
        r = pb_json_string(j, it, "name", 1, &name);
    if (r == PB_OK && p->strict)
        r = pb_json_int(j, it, "face_count", 1, 0, INT32_MAX, &face_count, NULL);
    if (r == PB_OK && p->strict)
        r = pb_json_int(j, it, "quad_count", 1, 0, INT32_MAX, &quad_count, NULL);
    if (r == PB_OK)
        r = pb_json_array(j, it, "quads", 1, &quads, &listed);
    if (r == PB_OK && block) { /* the split left that array empty, and it is the only one */
        if (listed != 0 || member_count(it, "quads") != 1)
            r = pb_json_fail_at(j, "quads", PB_ERR_PARSE, "not the array the rows came from");
        listed = block->count;
    }
    if (r != PB_OK)
        return r;
    if (!(sd->name = pb_json_strdup(name)))
        return no_memory(p);
    if (p->strict && (r = copy_string(p, it, "mesh_hash", &sd->mesh_hash)) != PB_OK)
        return r;
    if (!p->strict)
        quad_count = (int64_t)listed;
    else if (listed != (size_t)quad_count)
        return pb_json_fail(j, PB_ERR_INVALID_INPUT, "quads lists %zu %s, quad_count is %lld",
                            listed, pb_plural(listed, "quad", "quads"), (long long)quad_count);
    sd->face_count = (size_t)face_count;
    sd->quad_count = (size_t)quad_count;
    const size_t nv = p->m->variable_count;
    size_t qf_count = 0;
    if (!pb_mul_size(sd->quad_count, nv, &qf_count))
        return pb_json_fail(j, PB_ERR_LIMIT, "too many quads");
    sd->quads = pb_calloc_array(sd->quad_count ? sd->quad_count : 1, sizeof *sd->quads);
    sd->quad_files = pb_calloc_array(qf_count ? qf_count : 1, sizeof *sd->quad_files);
    if (!p->strict)
        sd->quad_hashes =
            pb_calloc_array(sd->quad_count ? sd->quad_count : 1, sizeof *sd->quad_hashes);
    if (!sd->quads || !sd->quad_files || (!p->strict && !sd->quad_hashes))
        return no_memory(p);
    size_t q = 0, mark = pb_json_push_key(j, "quads");
    if (block)
        r = parse_row_block(p, block, sd);
    for (const cJSON *row = block ? NULL : quads->child; row && r == PB_OK; row = row->next, q++) {
        size_t old = pb_json_push_index(j, q);
        r = parse_quad(p, row, sd, q);
        pb_json_pop(j, old);
    }
    pb_json_pop(j, mark);
    if (r == PB_OK)
        r = pb_manifest_parse_coverage(j, it, p->m, sd, p->strict);
    return r;
}

/* What the bake records of itself (strict only): a Ptex export copies it. */
static pb_result parse_identity(parse_ctx *p, const cJSON *root)
{
    static const struct {
        const char *name;
        pb_texture_data data;
    } types[] = {{"half", PB_TEXTURE_HALF},
                 {"float", PB_TEXTURE_FLOAT},
                 {"uint8", PB_TEXTURE_UINT8},
                 {"uint16", PB_TEXTURE_UINT16}};
    pb_manifest *m = p->m;
    const char *data = NULL;
    int64_t max_res = 0, probe = 0;
    pb_result r;
    if ((r = pb_json_int(&p->j, root, "max_resolution", 0, 1, 1 << PB_MAX_K, &max_res, NULL)) !=
            PB_OK ||
        (r = pb_json_int(&p->j, root, "probe_rate", 0, 1, 64, &probe, NULL)) != PB_OK)
        return r;
    m->max_resolution = (uint32_t)max_res;
    m->probe_rate = (uint32_t)probe;
    if ((r = copy_string(p, root, "scene", &m->scene)) != PB_OK ||
        (r = copy_string(p, root, "generator", &m->generator)) != PB_OK ||
        (r = copy_string(p, root, "settings_hash", &m->settings_hash)) != PB_OK ||
        (r = pb_json_string(&p->j, root, "data", 1, &data)) != PB_OK)
        return r;
    for (size_t i = 0; i < sizeof types / sizeof types[0]; i++)
        if (strcmp(data, types[i].name) == 0) {
            m->data = types[i].data;
            return PB_OK;
        }
    return pb_json_fail_at(&p->j, "data", PB_ERR_INVALID_INPUT,
                           "unknown data type '%s' (half, float, uint8, uint16)", data);
}

/* The version first: a newer manifest may use keys this build does not know. */
static pb_result parse_root(parse_ctx *p, const cJSON *root)
{
    pb_json *j = &p->j;
    if (!cJSON_IsObject(root))
        return pb_json_fail(j, PB_ERR_INVALID_INPUT, "the manifest is not a JSON object");
    const cJSON *version = cJSON_GetObjectItemCaseSensitive(root, "paintbake_bake");
    if (!version)
        return pb_json_fail_at(j, "paintbake_bake", PB_ERR_INVALID_INPUT,
                               "not a paintbake bake manifest (no paintbake_bake key)");
    if (!cJSON_IsNumber(version))
        return pb_json_fail_at(j, "paintbake_bake", PB_ERR_VERSION,
                               "manifest version not a number; this build reads version %d",
                               PB_MANIFEST_VERSION);
    if (version->valuedouble != PB_MANIFEST_VERSION)
        return pb_json_fail_at(j, "paintbake_bake", PB_ERR_VERSION,
                               "manifest version %.17g; this build reads version %d",
                               version->valuedouble, PB_MANIFEST_VERSION);
    if (p->rows && member_count(root, "subdivs") != 1) /* the split took the rows of the first */
        return pb_json_fail_at(j, "subdivs", PB_ERR_PARSE, "not the array the rows came from");
    pb_result r = PB_OK;
    if (p->strict) {
        const char *sample = "", *layout = "";
        if ((r = pb_json_check_keys(j, root, top_keys)) != PB_OK ||
            (r = pb_json_string(j, root, "sample", 1, &sample)) != PB_OK ||
            (r = pb_json_string(j, root, "layout", 1, &layout)) != PB_OK)
            return r;
        if (strcmp(sample, "centers") == 0 || strcmp(sample, "vertices") == 0)
            p->m->vertices = sample[0] == 'v';
        else
            return pb_json_fail_at(j, "sample", PB_ERR_INVALID_INPUT, "unknown sample mode '%s'",
                                   sample);
        if (strcmp(layout, "atlas") == 0 || strcmp(layout, "perquad") == 0)
            p->m->perquad = layout[0] == 'p';
        else
            return pb_json_fail_at(j, "layout", PB_ERR_INVALID_INPUT, "unknown layout '%s'",
                                   layout);
        if ((r = parse_identity(p, root)) != PB_OK)
            return r;
    }
    pb_manifest *m = p->m;
    void *records = NULL;
    /* lenient: the variables' count sets the quads' file lists, and what
     * each is tells the incremental bake which it can reuse */
    r = parse_table(p, root, "variables", PB_MANIFEST_MAX_VARIABLES, sizeof *m->variables, &records,
                    &m->variable_count, p->strict ? parse_variable : read_variable);
    m->variables = records;
    if (r == PB_OK)
        r = parse_files(p, root);
    if (r != PB_OK)
        return r;
    records = NULL;
    r = parse_table(p, root, "subdivs", PB_MANIFEST_MAX_SUBDIVS, sizeof *m->subdivs, &records,
                    &m->subdiv_count, parse_subdiv);
    m->subdivs = records;
    return r;
}

/* The tree is deleted as soon as the tables are filled, before the
 * validation, which needs only the tables. */
pb_result pb_manifest_tables(const char *file, cJSON *root, const pb_manifest_rows *rows,
                             unsigned flags, pb_manifest **out, pb_error *err)
{
    *out = NULL;
    parse_ctx p = {.strict = (flags & PB_MANIFEST_LENIENT) == 0, .rows = rows};
    pb_json_init(&p.j, file, PB_JSON_EXPECTED, err);
    pb_result r = (p.m = calloc(1, sizeof *p.m)) ? parse_root(&p, root) : no_memory(&p);
    cJSON_Delete(root);
    if (r == PB_OK)
        r = pb_manifest_validate(p.m, file, flags, err);
    if (r != PB_OK) {
        pb_manifest_destroy(p.m);
        return r;
    }
    *out = p.m;
    return PB_OK;
}

void pb_manifest_destroy(pb_manifest *m)
{
    if (!m)
        return;
    for (size_t v = 0; m->variables && v < m->variable_count; v++) {
        free(m->variables[v].name);
        for (int c = 0; c < 5; c++)
            free(m->variables[v].channel_names[c]);
        free(m->variables[v].colorspace);
    }
    free(m->variables);
    for (size_t i = 0; m->files && i < m->file_count; i++)
        free(m->files[i].path);
    free(m->files);
    for (size_t i = 0; m->subdivs && i < m->subdiv_count; i++) {
        pb_manifest_subdiv *sd = &m->subdivs[i];
        free(sd->name);
        free(sd->quads);
        free(sd->quad_files);
        free(sd->face_first);
        free(sd->face_quads);
        free(sd->quad_hashes);
        for (size_t k = 0; sd->pairs && k < sd->pair_count; k++) {
            free(sd->pairs[k].pose);
            free(sd->pairs[k].view);
            free(sd->pairs[k].image_hashes);
            for (size_t v = 0; sd->pairs[k].tiles && v < m->variable_count; v++)
                free(sd->pairs[k].tiles[v]);
            free(sd->pairs[k].tiles);
        }
        free(sd->pairs);
        free(sd->mesh_hash);
        for (size_t v = 0; sd->coverage && v < m->variable_count; v++) {
            free(sd->coverage[v].unreached);
            free(sd->coverage[v].quad_area);
            free(sd->coverage[v].quad_painted);
        }
        free(sd->coverage);
    }
    free(m->subdivs);
    free(m->scene);
    free(m->generator);
    free(m->settings_hash);
    free(m);
}

const pb_manifest_subdiv *pb_manifest_find_subdiv(const pb_manifest *m, const char *name)
{
    for (size_t s = 0; s < m->subdiv_count; s++)
        if (m->subdivs[s].name && strcmp(m->subdivs[s].name, name) == 0)
            return &m->subdivs[s];
    return NULL;
}
