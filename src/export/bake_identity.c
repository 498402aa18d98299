/* The few manifest fields a Ptex export records that the sampler's API
 * does not expose (ptex_export_internal.h).
 *
 * Design: the sampler has already opened and validated the whole manifest
 * (pb_sampler_open) before this runs, so this reader only looks the fields
 * up, in the order and count the sampler reported, and names the key when
 * one is missing or of the wrong type.  It reads the manifest a second time
 * rather than reaching into the sampler's private tables, so the export
 * depends on the documented format (docs/bake-format.md) alone.
 */
#include "export/ptex_export_internal.h"

#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char *dup_str(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d)
        memcpy(d, s, n);
    return d;
}

static pb_result string_at(const cJSON *obj, const char *key, const char *file, const char *where,
                           char **out, pb_error *err)
{
    const cJSON *it = cJSON_GetObjectItemCaseSensitive(obj, key);
    if (!cJSON_IsString(it)) {
        pb_error_set(err, PB_ERR_INVALID_INPUT, file, 0, "missing or not a string");
        pb_error_set_where(err, "%s%s", where, key);
        return PB_ERR_INVALID_INPUT;
    }
    *out = dup_str(it->valuestring);
    return *out ? PB_OK : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
}

static char *read_text(const char *path, pb_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        pb_error_set(err, PB_ERR_IO, path, 0, "cannot open the bake's manifest");
        return NULL;
    }
    char *text = NULL;
    size_t size = 0, cap = 0, n;
    char buf[65536];
    while ((n = fread(buf, 1, sizeof buf, f)) > 0) {
        if (size + n + 1 > cap) {
            cap = (size + n + 1) * 2;
            char *t = realloc(text, cap);
            if (!t) {
                free(text);
                fclose(f);
                pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
                return NULL;
            }
            text = t;
        }
        memcpy(text + size, buf, n);
        size += n;
    }
    int bad = ferror(f);
    fclose(f);
    if (bad || !text) {
        free(text);
        pb_error_set(err, PB_ERR_IO, path, 0, "cannot read the bake's manifest");
        return NULL;
    }
    text[size] = '\0';
    return text;
}

static pb_result parse_data(const char *name, pb_texture_data *out)
{
    static const struct {
        const char *name;
        pb_texture_data data;
    } types[] = {{"half", PB_TEXTURE_HALF},
                 {"float", PB_TEXTURE_FLOAT},
                 {"uint8", PB_TEXTURE_UINT8},
                 {"uint16", PB_TEXTURE_UINT16}};
    for (size_t i = 0; i < sizeof types / sizeof types[0]; i++)
        if (strcmp(name, types[i].name) == 0) {
            *out = types[i].data;
            return PB_OK;
        }
    return PB_ERR_INVALID_INPUT;
}

static pb_result read_variables(const cJSON *root, const char *path, pb_bake_identity *id,
                                pb_error *err)
{
    const cJSON *vars = cJSON_GetObjectItemCaseSensitive(root, "variables");
    size_t n = cJSON_IsArray(vars) ? (size_t)cJSON_GetArraySize(vars) : 0;
    id->variable_count = n;
    id->colorspace = calloc(n ? n : 1, sizeof *id->colorspace);
    id->default_value = calloc(n ? n : 1, sizeof *id->default_value);
    if (!id->colorspace || !id->default_value)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    for (size_t v = 0; v < n; v++) {
        const cJSON *var = cJSON_GetArrayItem(vars, (int)v);
        char where[64];
        snprintf(where, sizeof where, "variables[%zu].", v);
        pb_result r = string_at(var, "colorspace", path, where, &id->colorspace[v], err);
        if (r != PB_OK)
            return r;
        const cJSON *def = cJSON_GetObjectItemCaseSensitive(var, "default");
        for (int c = 0; c < PB_BAKE_ID_MAX_CHANNELS; c++) {
            const cJSON *x = cJSON_IsArray(def) ? cJSON_GetArrayItem(def, c) : NULL;
            id->default_value[v][c] = x && cJSON_IsNumber(x) ? x->valuedouble : 0.0;
        }
    }
    return PB_OK;
}

static pb_result read_subdivs(const cJSON *root, const char *path, pb_bake_identity *id,
                              pb_error *err)
{
    const cJSON *subs = cJSON_GetObjectItemCaseSensitive(root, "subdivs");
    size_t n = cJSON_IsArray(subs) ? (size_t)cJSON_GetArraySize(subs) : 0;
    id->subdiv_count = n;
    id->mesh_hash = calloc(n ? n : 1, sizeof *id->mesh_hash);
    if (!id->mesh_hash)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    for (size_t s = 0; s < n; s++) {
        char where[64];
        snprintf(where, sizeof where, "subdivs[%zu].", s);
        pb_result r = string_at(cJSON_GetArrayItem(subs, (int)s), "mesh_hash", path, where,
                                &id->mesh_hash[s], err);
        if (r != PB_OK)
            return r;
    }
    return PB_OK;
}

pb_result pb_bake_identity_read(const char *manifest_path, pb_bake_identity *out, pb_error *err)
{
    memset(out, 0, sizeof *out);
    char *text = read_text(manifest_path, err);
    if (!text)
        return err ? err->code : PB_ERR_IO;
    cJSON *root = cJSON_Parse(text);
    free(text);
    if (!root)
        return pb_error_set(err, PB_ERR_PARSE, manifest_path, 0, "not JSON");
    char *data = NULL;
    pb_result r = string_at(root, "scene", manifest_path, "", &out->scene, err);
    if (r == PB_OK)
        r = string_at(root, "generator", manifest_path, "", &out->generator, err);
    if (r == PB_OK)
        r = string_at(root, "settings_hash", manifest_path, "", &out->settings_hash, err);
    if (r == PB_OK)
        r = string_at(root, "data", manifest_path, "", &data, err);
    if (r == PB_OK && parse_data(data, &out->data) != PB_OK) {
        r = pb_error_set(err, PB_ERR_INVALID_INPUT, manifest_path, 0,
                         "unknown data type '%s' (half, float, uint8, uint16)", data);
        pb_error_set_where(err, "data");
    }
    if (r == PB_OK)
        r = read_variables(root, manifest_path, out, err);
    if (r == PB_OK)
        r = read_subdivs(root, manifest_path, out, err);
    free(data);
    cJSON_Delete(root);
    if (r != PB_OK)
        pb_bake_identity_free(out);
    return r;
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
