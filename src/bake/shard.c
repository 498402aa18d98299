/* Shards of a bake (docs/farm.md): a shard's share of the plan (split by
 * shard_split.c), the shard file each shard writes beside its manifest, and
 * the checks a merge makes on a set of shards before it reads any texel.
 *
 * Design.  Every shard plans the whole bake (K and hash of every quad: the
 * cheap part) and then keeps the quads of its own set, so shards need no
 * coordination and a re-run of a shard gives the same bytes.  The split is
 * longest processing time first over integer costs, which every machine of
 * one build computes identically.  The shard file records what a merge must
 * agree on (scene, scene hash, output options, shard count); its presence
 * is the shard's completeness, because it is written inside the bake's
 * temporary directory and appears only with the atomic swap. */
#define _POSIX_C_SOURCE 200809L
#include "bake/shard.h"
#include "bake/manifest.h"
#include "core/checked.h"
#include "manifest/manifest.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

pb_texture_data pb_bake_shard_store_data(const pb_bake_options *o)
{
    return o->shard_count > 0 && o->format == PB_TEXTURE_EXR && o->layout == PB_BAKE_LAYOUT_ATLAS &&
                   o->sample == PB_SAMPLE_CENTERS
               ? PB_TEXTURE_FLOAT
               : o->data;
}

pb_result pb_bake_plan_shard(bake_plan *b, pb_error *err)
{
    if (b->o.shard_count == 0)
        return PB_OK;
    const size_t n = b->work_count ? b->work_count : 1;
    uint64_t *costs = pb_calloc_array(n, sizeof *costs);
    uint32_t *shard = pb_calloc_array(n, sizeof *shard);
    pb_result r = costs && shard ? PB_OK
                                 : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0,
                                                "bake: out of memory (shards)");
    for (size_t i = 0; r == PB_OK && i < b->work_count; i++) {
        const bake_quad *bq = pb_bake_plan_quad(b, b->work[i]);
        costs[i] = pb_bake_shard_cost((uint32_t)bq->k, b->o.sample, bq->seen);
        b->total_cost += costs[i];
    }
    if (r == PB_OK)
        r = pb_bake_shard_split(costs, b->work_count, b->o.shard_count, shard, err);
    size_t kept = 0;
    for (size_t i = 0; r == PB_OK && i < b->work_count; i++) {
        if (shard[i] == b->o.shard_index) {
            b->shard_cost += costs[i];
            b->work[kept++] = b->work[i];
        } else {
            b->subs[b->work[i].subdiv].quads[b->work[i].ptex].k = -1;
            b->other_shard_count++;
        }
    }
    if (r == PB_OK)
        b->work_count = kept;
    free(costs);
    free(shard);
    return r;
}

uint64_t pb_bake_plan_scene_hash(const bake_plan *b)
{
    uint64_t h = b->settings_hash;
    for (size_t s = 0; s < b->sub_count; s++) {
        h = pb_bake_hash_u64(h, b->subs[s].mesh_hash);
        for (size_t p = 0; p < b->subs[s].pair_count; p++)
            h = pb_bake_hash_u64(h, b->subs[s].pair_hashes[p]);
    }
    return h;
}

pb_result pb_bake_write_shard_file(const bake_plan *b, const char *tmp_dir, pb_error *err)
{
    const char **names = pb_calloc_array(b->sub_count + 1, sizeof *names);
    uint32_t **ptex = pb_calloc_array(b->sub_count + 1, sizeof *ptex);
    size_t *counts = pb_calloc_array(b->sub_count + 1, sizeof *counts);
    size_t path_size = strlen(tmp_dir) + sizeof PB_BAKE_SHARD_FILE + 1;
    char *path = malloc(path_size);
    pb_result r = names && ptex && counts && path
                      ? PB_OK
                      : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    size_t quads = 0;
    for (size_t s = 0; r == PB_OK && s < b->sub_count; s++) {
        const bake_subdiv *bs = &b->subs[s];
        names[s] = bs->sd->name;
        ptex[s] = pb_calloc_array(bs->quad_count ? bs->quad_count : 1, sizeof **ptex);
        if (!ptex[s]) {
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
            break;
        }
        for (size_t q = 0; q < bs->quad_count; q++)
            if (bs->quads[q].k >= 0)
                ptex[s][counts[s]++] = (uint32_t)q;
        quads += counts[s];
    }
    if (r == PB_OK) {
        snprintf(path, path_size, "%s/%s", tmp_dir, PB_BAKE_SHARD_FILE);
        pb_bake_shard_desc d;
        memset(&d, 0, sizeof d);
        d.scene_path = b->scene->path;
        d.scene_hash = pb_bake_plan_scene_hash(b);
        d.options = &b->o;
        d.stored_data = b->store_data;
        d.cost = b->shard_cost;
        d.total_cost = b->total_cost;
        d.quad_count = quads;
        d.total_quads = quads + b->other_shard_count;
        d.subdiv_count = b->sub_count;
        d.subdiv_names = names;
        d.ptex = (const uint32_t *const *)ptex;
        d.ptex_counts = counts;
        r = pb_bake_shard_write(path, &d, err);
    }
    for (size_t s = 0; ptex && s < b->sub_count; s++)
        free(ptex[s]);
    free(ptex);
    free(names);
    free(counts);
    free(path);
    return r;
}

/* ---- names of the options ------------------------------------------------- */

static const char *const layout_names[] = {"atlas", "perquad", NULL};
static const char *const format_names[] = {"tiff", "exr", NULL};
static const char *const sample_names[] = {"centers", "vertices", NULL};
static const char *const data_names[] = {"half", "float", "uint8", "uint16", NULL};
static const char *const compression_names[] = {"default", "none", "zip", "zips",
                                                "rle",     "piz",  NULL};

/* The name of enum value `value` in `names` ("?" out of range). */
static const char *name_of(const char *const *names, int value)
{
    for (int i = 0; names[i]; i++)
        if (i == value)
            return names[i];
    return "?";
}

/* The index of `name` in `names`, or -1. */
static int index_of(const char *const *names, const char *name)
{
    for (int i = 0; name && names[i]; i++)
        if (strcmp(names[i], name) == 0)
            return i;
    return -1;
}

/* ---- writing -------------------------------------------------------------- */

pb_result pb_bake_shard_write(const char *path, const pb_bake_shard_desc *d, pb_error *err)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot create the shard file: %s",
                            strerror(errno));
    const pb_bake_options *o = d->options;
    char hash[17];
    pb_bake_hash_hex(d->scene_hash, hash);
    fprintf(f, "{\n\"paintbake_shard\": %d,\n\"generator\": \"paintbake %s\",\n",
            PB_BAKE_SHARD_VERSION, pb_version_string());
    fprintf(f, "\"shard\": %u,\n\"shards\": %u,\n\"scene\": ", (unsigned)o->shard_index,
            (unsigned)o->shard_count);
    pb_bake_json_string(f, d->scene_path ? d->scene_path : "");
    fprintf(f, ",\n\"scene_hash\": \"%s\",\n", hash);
    fprintf(f,
            "\"options\": {\"layout\": \"%s\", \"format\": \"%s\", \"sample\": \"%s\", "
            "\"data\": \"%s\", \"compression\": \"%s\", \"zip_level\": %d, "
            "\"max_resolution\": %u, \"probe_rate\": %u, \"pattern\": ",
            name_of(layout_names, (int)o->layout), name_of(format_names, (int)o->format),
            name_of(sample_names, (int)o->sample), name_of(data_names, (int)o->data),
            name_of(compression_names, (int)o->compression), o->zip_level,
            (unsigned)o->max_resolution, (unsigned)o->probe_rate);
    if (o->layout == PB_BAKE_LAYOUT_PERQUAD)
        pb_bake_json_string(f, o->pattern);
    else
        fprintf(f, "null");
    fprintf(f, "},\n\"stored_data\": \"%s\",\n", name_of(data_names, (int)d->stored_data));
    fprintf(f,
            "\"quad_count\": %zu,\n\"total_quads\": %zu,\n\"cost\": %llu,\n\"total_cost\": "
            "%llu,\n\"quads\": [",
            d->quad_count, d->total_quads, (unsigned long long)d->cost,
            (unsigned long long)d->total_cost);
    for (size_t s = 0; s < d->subdiv_count; s++) {
        fprintf(f, "%s\n {\"subdiv\": ", s ? "," : "");
        pb_bake_json_string(f, d->subdiv_names[s]);
        fprintf(f, ", \"ptex\": [");
        for (size_t i = 0; i < d->ptex_counts[s]; i++)
            fprintf(f, "%s%s%u", i ? "," : "", i && i % 16 == 0 ? "\n  " : "",
                    (unsigned)d->ptex[s][i]);
        fprintf(f, "]}");
    }
    fprintf(f, "\n]\n}\n");
    int bad = ferror(f);
    if (fclose(f) != 0 || bad)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot write the shard file: %s",
                            strerror(errno));
    return PB_OK;
}

/* ---- reading -------------------------------------------------------------- */

/* One parsed shard file; `json` owns the strings the other fields point to. */
typedef struct shard_file {
    cJSON *json;
    char *path;
    uint32_t index, count;
    const char *scene;
    uint64_t scene_hash;
    const cJSON *options;
} shard_file;

static char *join_path(const char *dir, const char *name)
{
    size_t n = strlen(dir) + strlen(name) + 2;
    char *p = malloc(n);
    if (p)
        snprintf(p, n, "%s/%s", dir, name);
    return p;
}

static char *read_text(const char *path, pb_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        pb_error_set(err, errno == ENOENT ? PB_ERR_NOT_FOUND : PB_ERR_IO, path, 0,
                     errno == ENOENT ? "no shard file: this shard was not baked, or its bake "
                                       "did not finish"
                                     : "cannot read the shard file: %s",
                     strerror(errno));
        return NULL;
    }
    size_t cap = 4096, n = 0;
    char *text = malloc(cap);
    while (text) {
        size_t got = fread(text + n, 1, cap - n - 1, f);
        n += got;
        if (n < cap - 1)
            break;
        char *bigger = cap < ((size_t)1 << 30) ? realloc(text, cap * 2) : NULL;
        if (!bigger) {
            free(text);
            text = NULL;
        } else {
            text = bigger;
            cap *= 2;
        }
    }
    int bad = ferror(f);
    fclose(f);
    if (!text || bad) {
        free(text);
        pb_error_set(err, bad ? PB_ERR_IO : PB_ERR_NO_MEMORY, path, 0,
                     bad ? "cannot read the shard file" : "shard file too large");
        return NULL;
    }
    text[n] = '\0';
    return text;
}

static const cJSON *field(const cJSON *obj, const char *key, int (*is)(const cJSON *))
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(obj, key);
    return v && is(v) ? v : NULL;
}

static pb_result shard_file_read(const char *dir, shard_file *sf, pb_error *err)
{
    memset(sf, 0, sizeof *sf);
    sf->path = join_path(dir, PB_BAKE_SHARD_FILE);
    if (!sf->path)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "merge: out of memory");
    char *text = read_text(sf->path, err);
    if (!text)
        return err ? err->code : PB_ERR_IO;
    sf->json = cJSON_Parse(text);
    free(text);
    if (!sf->json || !cJSON_IsObject(sf->json))
        return pb_error_set(err, PB_ERR_PARSE, sf->path, 0, "not a JSON object");
    const cJSON *version = field(sf->json, "paintbake_shard", cJSON_IsNumber);
    if (!version || version->valuedouble != PB_BAKE_SHARD_VERSION)
        return pb_error_set(err, PB_ERR_PARSE, sf->path, 0,
                            "paintbake_shard: missing or not version %d", PB_BAKE_SHARD_VERSION);
    const cJSON *index = field(sf->json, "shard", cJSON_IsNumber);
    const cJSON *count = field(sf->json, "shards", cJSON_IsNumber);
    const cJSON *scene = field(sf->json, "scene", cJSON_IsString);
    const cJSON *hash = field(sf->json, "scene_hash", cJSON_IsString);
    sf->options = field(sf->json, "options", cJSON_IsObject);
    const char *bad = !index         ? "shard"
                      : !count       ? "shards"
                      : !scene       ? "scene"
                      : !hash        ? "scene_hash"
                      : !sf->options ? "options"
                                     : NULL;
    if (bad)
        return pb_error_set(err, PB_ERR_PARSE, sf->path, 0, "%s: missing or of the wrong type",
                            bad);
    if (count->valuedouble < 1 || count->valuedouble > 1e6 || index->valuedouble < 0 ||
        index->valuedouble >= count->valuedouble ||
        index->valuedouble != (double)(uint32_t)index->valuedouble ||
        count->valuedouble != (double)(uint32_t)count->valuedouble)
        return pb_error_set(err, PB_ERR_PARSE, sf->path, 0, "shard %g of %g: out of range",
                            index->valuedouble, count->valuedouble);
    sf->index = (uint32_t)index->valuedouble;
    sf->count = (uint32_t)count->valuedouble;
    sf->scene = scene->valuestring;
    if (!pb_manifest_parse_hash(hash->valuestring, &sf->scene_hash))
        return pb_error_set(err, PB_ERR_PARSE, sf->path, 0, "scene_hash: not 16 hex digits");
    return PB_OK;
}

static void shard_file_free(shard_file *sf)
{
    cJSON_Delete(sf->json);
    free(sf->path);
    memset(sf, 0, sizeof *sf);
}

pb_result pb_bake_shard_read_hash(const char *dir, uint32_t *out_index, uint32_t *out_count,
                                  uint64_t *out_scene_hash, pb_error *err)
{
    shard_file sf;
    pb_result r = shard_file_read(dir, &sf, err);
    if (r == PB_OK) {
        *out_index = sf.index;
        *out_count = sf.count;
        *out_scene_hash = sf.scene_hash;
    }
    shard_file_free(&sf);
    return r;
}

/* The options of a shard file, as pb_bake_options (pattern into `json`). */
static pb_result parse_options(const shard_file *sf, pb_bake_options *o, pb_error *err)
{
    memset(o, 0, sizeof *o);
    const cJSON *opt = sf->options;
    const cJSON *layout = field(opt, "layout", cJSON_IsString);
    const cJSON *format = field(opt, "format", cJSON_IsString);
    const cJSON *sample = field(opt, "sample", cJSON_IsString);
    const cJSON *data = field(opt, "data", cJSON_IsString);
    const cJSON *compression = field(opt, "compression", cJSON_IsString);
    const cJSON *zip = field(opt, "zip_level", cJSON_IsNumber);
    const cJSON *maxres = field(opt, "max_resolution", cJSON_IsNumber);
    const cJSON *probe = field(opt, "probe_rate", cJSON_IsNumber);
    const cJSON *pattern = cJSON_GetObjectItemCaseSensitive(opt, "pattern");
    int l = layout ? index_of(layout_names, layout->valuestring) : -1;
    int f = format ? index_of(format_names, format->valuestring) : -1;
    int s = sample ? index_of(sample_names, sample->valuestring) : -1;
    int d = data ? index_of(data_names, data->valuestring) : -1;
    int c = compression ? index_of(compression_names, compression->valuestring) : -1;
    const char *bad = l < 0     ? "layout"
                      : f < 0   ? "format"
                      : s < 0   ? "sample"
                      : d < 0   ? "data"
                      : c < 0   ? "compression"
                      : !zip    ? "zip_level"
                      : !maxres ? "max_resolution"
                      : !probe  ? "probe_rate"
                                : NULL;
    if (!bad && l == PB_BAKE_LAYOUT_PERQUAD && !cJSON_IsString(pattern))
        bad = "pattern";
    if (bad)
        return pb_error_set(err, PB_ERR_PARSE, sf->path, 0,
                            "options.%s: missing or not a known value", bad);
    o->layout = (pb_bake_layout)l;
    o->format = (pb_texture_format)f;
    o->sample = (pb_sample_mode)s;
    o->data = (pb_texture_data)d;
    o->compression = (pb_texture_compression)c;
    o->zip_level = (int)zip->valuedouble;
    o->max_resolution = (uint32_t)maxres->valuedouble;
    o->probe_rate = (uint32_t)probe->valuedouble;
    o->pattern = l == PB_BAKE_LAYOUT_PERQUAD ? pattern->valuestring : NULL;
    return PB_OK;
}

/* The first key whose value differs between two options objects, or NULL. */
static const char *first_difference(const cJSON *a, const cJSON *b)
{
    for (const cJSON *x = a->child; x; x = x->next) {
        const cJSON *y = cJSON_GetObjectItemCaseSensitive(b, x->string);
        if (!y || !cJSON_Compare(x, y, 1))
            return x->string;
    }
    for (const cJSON *y = b->child; y; y = y->next)
        if (!cJSON_GetObjectItemCaseSensitive(a, y->string))
            return y->string;
    return NULL;
}

/* Appends the numbers of the shards not in `seen` ("1, 3, 7") to `out`. */
static void list_missing(const unsigned char *seen, uint32_t count, char *out, size_t cap)
{
    size_t n = strlen(out), listed = 0;
    for (uint32_t i = 0; i < count && n + 24 < cap; i++) {
        if (seen[i])
            continue;
        if (listed == 32) {
            snprintf(out + n, cap - n, ", ...");
            return;
        }
        n += (size_t)snprintf(out + n, cap - n, "%s%u", listed ? ", " : "", (unsigned)i);
        listed++;
    }
}

/* The checks across shards once each file has been read: one scene (path
 * and hash), one set of options, one count, each index once and all of
 * them present. */
static pb_result check_set(const char *const *dirs, const shard_file *sf, size_t n,
                           unsigned char *seen, pb_error *err)
{
    const shard_file *first = &sf[0];
    for (size_t i = 1; i < n; i++) {
        const shard_file *s = &sf[i];
        if (strcmp(s->scene, first->scene) != 0)
            return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                                "merge: %s and %s are shards of different scenes ('%s', '%s')",
                                dirs[0], dirs[i], first->scene, s->scene);
        const char *key = first_difference(first->options, s->options);
        if (key)
            return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                                "merge: %s and %s were baked with different options (%s)", dirs[0],
                                dirs[i], key);
        if (s->scene_hash != first->scene_hash)
            return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                                "merge: %s and %s were baked from different inputs of '%s' "
                                "(the scene, a mesh or paint changed in between: rebake them)",
                                dirs[0], dirs[i], s->scene);
        if (s->count != first->count)
            return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                                "merge: %s is a shard of %u but %s of %u", dirs[i],
                                (unsigned)s->count, dirs[0], (unsigned)first->count);
    }
    for (size_t i = 0; i < n; i++) {
        if (seen[sf[i].index]) {
            size_t other = 0;
            while (sf[other].index != sf[i].index)
                other++;
            return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                                "merge: %s and %s are both shard %u of %u", dirs[other], dirs[i],
                                (unsigned)sf[i].index, (unsigned)first->count);
        }
        seen[sf[i].index] = 1;
    }
    if (n < first->count) {
        char list[512] = "";
        list_missing(seen, first->count, list, sizeof list);
        return pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0,
                            "merge: %zu of the %u shards missing: %s (shards are numbered 0 to "
                            "%u)",
                            (size_t)first->count - n, (unsigned)first->count, list,
                            (unsigned)first->count - 1);
    }
    return PB_OK;
}

pb_result pb_bake_shards_check(const char *const *dirs, size_t dir_count, pb_bake_shard_set *out,
                               pb_error *err)
{
    memset(out, 0, sizeof *out);
    if (dir_count == 0)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "merge: no shard given");
    shard_file *sf = pb_calloc_array(dir_count, sizeof *sf);
    if (!sf)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "merge: out of memory");
    pb_result r = PB_OK;
    /* every unreadable shard is named, not only the first */
    char list[1024] = "";
    size_t unreadable = 0;
    pb_error first_error;
    pb_error_clear(&first_error);
    for (size_t i = 0; i < dir_count; i++) {
        pb_error e;
        pb_error_clear(&e);
        if (shard_file_read(dirs[i], &sf[i], &e) != PB_OK) {
            if (unreadable++ == 0) {
                first_error = e;
                if (err)
                    *err = e;
                r = e.code;
            }
            size_t n = strlen(list);
            if (n + strlen(dirs[i]) + 8 < sizeof list)
                snprintf(list + n, sizeof list - n, "%s%s", n ? ", " : "", dirs[i]);
        }
    }
    if (unreadable > 1)
        pb_error_set(err, r, NULL, 0, "merge: %zu shards are incomplete or unreadable: %s (%s: %s)",
                     unreadable, list, first_error.file, first_error.message);
    unsigned char *seen = NULL;
    if (r == PB_OK) {
        seen = calloc(sf[0].count, 1);
        r = seen ? check_set(dirs, sf, dir_count, seen, err)
                 : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "merge: out of memory");
    }
    if (r == PB_OK)
        r = parse_options(&sf[0], &out->options, err);
    if (r == PB_OK) {
        size_t plen = out->options.pattern ? strlen(out->options.pattern) : 0;
        out->scene_path = malloc(strlen(sf[0].scene) + 1);
        out->pattern = out->options.pattern ? malloc(plen + 1) : NULL;
        if (!out->scene_path || (out->options.pattern && !out->pattern)) {
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "merge: out of memory");
        } else {
            memcpy(out->scene_path, sf[0].scene, strlen(sf[0].scene) + 1);
            if (out->pattern)
                memcpy(out->pattern, out->options.pattern, plen + 1);
            out->options.pattern = out->pattern;
            out->shard_count = sf[0].count;
            out->scene_hash = sf[0].scene_hash;
        }
    }
    free(seen);
    for (size_t i = 0; i < dir_count; i++)
        shard_file_free(&sf[i]);
    free(sf);
    if (r != PB_OK)
        pb_bake_shard_set_free(out);
    return r;
}

void pb_bake_shard_set_free(pb_bake_shard_set *set)
{
    if (!set)
        return;
    free(set->scene_path);
    free(set->pattern);
    memset(set, 0, sizeof *set);
}
