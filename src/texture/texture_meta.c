/* What a texture file says about itself (texture_meta.h): names, key and
 * channel-name rules, the reader's metadata list, and the JSON description
 * of TIFF files (docs/texture-files.md).  The writer's checks and both
 * readers apply the same rules, so a file the writer accepts is one the
 * reader opens.  Below the back ends: it calls nothing of the layer but
 * the object definitions. */
#define _POSIX_C_SOURCE 200809L
#include "texture/texture_meta.h"

#include "core/checked.h"
#include "core/json.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *pb_texture_data_name(pb_texture_data data)
{
    switch (data) {
    case PB_TEXTURE_HALF:
        return "half";
    case PB_TEXTURE_FLOAT:
        return "float";
    case PB_TEXTURE_UINT8:
        return "uint8";
    case PB_TEXTURE_UINT16:
        return "uint16";
    }
    return "unknown";
}

const char *pb_texture_layout_name(pb_texture_layout layout)
{
    return layout == PB_TEXTURE_LAYOUT_MIPMAP ? "mipmap" : "subimages";
}

bool pb_texture_meta_key_reserved(const char *key)
{
    return strcmp(key, "version") == 0 || strcmp(key, PB_TEXTURE_CRC_KEY) == 0 ||
           strcmp(key, "layout") == 0 || strcmp(key, "channels") == 0 ||
           strcmp(key, "supplied_levels") == 0 || strcmp(key, "format") == 0 ||
           strcmp(key, "data") == 0;
}

bool pb_texture_valid_meta_key(const char *key)
{
    size_t n = strlen(key);
    if (n == 0 || n > PB_TEXTURE_MAX_META_KEY)
        return false;
    if (!((key[0] >= 'A' && key[0] <= 'Z') || (key[0] >= 'a' && key[0] <= 'z')))
        return false;
    for (size_t i = 0; i < n; i++) {
        char c = key[i];
        if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
              c == '_' || c == '.'))
            return false;
    }
    return true;
}

bool pb_texture_valid_channel_name(const char *name)
{
    size_t n = strlen(name);
    if (n == 0 || n > PB_TEXTURE_MAX_CHANNEL_NAME)
        return false;
    for (size_t i = 0; i < n; i++) {
        char c = name[i];
        if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
              c == '_' || c == '.' || c == '-'))
            return false;
    }
    return true;
}

char *pb_texture_describe_json(const pb_texture_writer *w, const pb_texture_meta *meta,
                               size_t meta_count)
{
    cJSON *root = cJSON_CreateObject();
    if (root == NULL)
        return NULL;
    bool ok = cJSON_AddStringToObject(root, "format", PB_TEXTURE_FORMAT_NAME) &&
              cJSON_AddNumberToObject(root, "version", PB_TEXTURE_FORMAT_VERSION) &&
              cJSON_AddStringToObject(root, "layout", pb_texture_layout_name(w->layout)) &&
              cJSON_AddStringToObject(root, "data", pb_texture_data_name(w->data)) &&
              cJSON_AddNumberToObject(root, "supplied_levels", (double)w->supplied_count);
    cJSON *channels = ok ? cJSON_AddArrayToObject(root, "channels") : NULL;
    ok = channels != NULL;
    for (uint32_t c = 0; ok && c < w->channel_count; c++) {
        cJSON *s = cJSON_CreateString(w->channel_names[c]);
        ok = s && cJSON_AddItemToArray(channels, s);
    }
    cJSON *m = ok ? cJSON_AddObjectToObject(root, "metadata") : NULL;
    ok = m != NULL;
    for (size_t i = 0; ok && i < meta_count; i++)
        ok = meta[i].type == PB_TEXTURE_META_STRING
                 ? cJSON_AddStringToObject(m, meta[i].key, meta[i].string_value) != NULL
                 : cJSON_AddNumberToObject(m, meta[i].key, meta[i].int_value) != NULL;
    char *text = ok ? cJSON_PrintUnformatted(root) : NULL;
    cJSON_Delete(root);
    return text;
}

pb_result pb_texture_add_meta(pb_texture *t, const char *key, pb_texture_meta_type type,
                              const char *string_value, int32_t int_value, pb_error *err)
{
    pb_texture_meta *grown = pb_realloc_array(t->meta, t->meta_count + 1, sizeof *grown);
    if (grown == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    t->meta = grown;
    pb_texture_meta *m = t->meta + t->meta_count;
    memset(m, 0, sizeof *m);
    m->type = type;
    m->int_value = int_value;
    m->key = strdup(key);
    if (type == PB_TEXTURE_META_STRING)
        m->string_value = strdup(string_value);
    t->meta_count++;
    if (m->key == NULL || (type == PB_TEXTURE_META_STRING && m->string_value == NULL))
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    return PB_OK;
}

bool pb_texture_set_channels(pb_texture *t, const char *list)
{
    uint32_t n = 0;
    const char *p = list;
    while (*p) {
        const char *end = strchr(p, ',');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        if (n >= PB_TEXTURE_MAX_CHANNELS || len == 0 || len > PB_TEXTURE_MAX_CHANNEL_NAME)
            return false;
        memcpy(t->channel_names[n], p, len);
        t->channel_names[n][len] = '\0';
        if (!pb_texture_valid_channel_name(t->channel_names[n]))
            return false;
        for (uint32_t k = 0; k < n; k++)
            if (strcmp(t->channel_names[k], t->channel_names[n]) == 0)
                return false;
        n++;
        p += len;
        if (*p == ',') {
            p++;
            if (*p == '\0')
                return false;
        }
    }
    if (n == 0)
        return false;
    t->info.channel_count = n;
    return true;
}

/* The description's metadata object: strings and 32-bit integers under
 * valid keys. */
static pb_result parse_metadata(pb_texture *t, pb_json *j, const cJSON *meta, pb_error *err)
{
    for (const cJSON *m = meta->child; m; m = m->next) {
        const char *text = NULL;
        int64_t value = 0;
        pb_result r;
        if (m->string == NULL || !pb_texture_valid_meta_key(m->string))
            return pb_error_set(err, PB_ERR_PARSE, t->path, 0,
                                "texture description: invalid metadata key");
        if (pb_json_value_string(j, m, &text) == PB_OK)
            r = pb_texture_add_meta(t, m->string, PB_TEXTURE_META_STRING, text, 0, err);
        else if (pb_json_value_int(j, m, INT32_MIN, INT32_MAX, &value) == PB_OK)
            r = pb_texture_add_meta(t, m->string, PB_TEXTURE_META_INT, NULL, (int32_t)value, err);
        else
            return pb_error_set(err, PB_ERR_PARSE, t->path, 0,
                                "texture description: metadata '%s' is not a string or a 32-bit "
                                "integer",
                                m->string);
        if (r != PB_OK)
            return r;
    }
    return PB_OK;
}

/* The getters run with no pb_error (j.err NULL): they only return a code,
 * and each field keeps its own message below. */
pb_result pb_texture_parse_json(pb_texture *t, const char *text, pb_error *err)
{
    pb_json j;
    pb_json_init(&j, t->path, PB_JSON_EXPECTED, NULL);
    cJSON *root = NULL;
    /* pb_json_parse tells cJSON's failed allocation from a syntax error */
    const pb_result parsed = pb_json_parse(&j, text, strlen(text), 0, &root);
    const bool no_memory = parsed == PB_ERR_NO_MEMORY;
    pb_result r = PB_OK;
#define FAIL(code, ...)                                                                            \
    do {                                                                                           \
        r = pb_error_set(err, code, t->path, 0, __VA_ARGS__);                                      \
        goto done;                                                                                 \
    } while (0)
    if (no_memory)
        FAIL(PB_ERR_NO_MEMORY, "out of memory reading the ImageDescription");
    if (parsed != PB_OK || pb_json_value_object(&j, root) != PB_OK)
        FAIL(PB_ERR_INVALID_INPUT, "not a paintbake texture: its ImageDescription is not our JSON");
    const char *format = NULL, *layout = NULL, *data = NULL, *crc = NULL;
    if (pb_json_string(&j, root, "format", 1, &format) != PB_OK ||
        strcmp(format, PB_TEXTURE_FORMAT_NAME) != 0)
        FAIL(PB_ERR_INVALID_INPUT, "not a paintbake texture: format is not \"%s\"",
             PB_TEXTURE_FORMAT_NAME);
    double version = 0.0;
    size_t mark = pb_json_push_key(&j, "version");
    pb_result vr =
        pb_json_value_number(&j, cJSON_GetObjectItemCaseSensitive(root, "version"), &version);
    pb_json_pop(&j, mark);
    /* not pb_json_value_int: an infinite version is a VERSION error below */
    if (vr != PB_OK || version != floor(version))
        FAIL(PB_ERR_PARSE, "texture description: version is not an integer");
    if (version < PB_TEXTURE_OLDEST_FORMAT_VERSION || version > PB_TEXTURE_FORMAT_VERSION)
        FAIL(PB_ERR_VERSION, "texture format version %g: this build reads versions %d to %d",
             version, PB_TEXTURE_OLDEST_FORMAT_VERSION, PB_TEXTURE_FORMAT_VERSION);
    t->info.version = (uint32_t)version;
    if (pb_json_string(&j, root, "layout", 1, &layout) == PB_OK && strcmp(layout, "mipmap") == 0)
        t->info.layout = PB_TEXTURE_LAYOUT_MIPMAP;
    else if (layout && strcmp(layout, "subimages") == 0)
        t->info.layout = PB_TEXTURE_LAYOUT_SUBIMAGES;
    else
        FAIL(PB_ERR_PARSE, "texture description: layout is not \"mipmap\" or \"subimages\"");
    bool known = false;
    if (pb_json_string(&j, root, "data", 1, &data) == PB_OK)
        for (int d = PB_TEXTURE_HALF; d <= PB_TEXTURE_UINT16; d++)
            if (strcmp(data, pb_texture_data_name((pb_texture_data)d)) == 0) {
                t->info.data = (pb_texture_data)d;
                known = true;
            }
    if (!known)
        FAIL(PB_ERR_PARSE, "texture description: unknown data type");
    int64_t supplied = 0;
    if (pb_json_int(&j, root, "supplied_levels", 1, 1, 64, &supplied, NULL) != PB_OK)
        FAIL(PB_ERR_PARSE, "texture description: supplied_levels is not 1 to 64");
    t->info.supplied_level_count = (size_t)supplied;
    const cJSON *channels = NULL;
    size_t nc = 0;
    if (pb_json_array(&j, root, "channels", 1, &channels, &nc) != PB_OK || nc < 1 ||
        nc > PB_TEXTURE_MAX_CHANNELS)
        FAIL(PB_ERR_PARSE, "texture description: channels is not a list of 1 to %d names",
             PB_TEXTURE_MAX_CHANNELS);
    size_t c = 0;
    for (const cJSON *s = channels->child; s; s = s->next, c++) {
        const char *name = NULL;
        if (pb_json_value_string(&j, s, &name) != PB_OK || !pb_texture_valid_channel_name(name))
            FAIL(PB_ERR_PARSE, "texture description: channel %d has no valid name", (int)c);
        snprintf(t->channel_names[c], sizeof t->channel_names[c], "%s", name);
        for (size_t k = 0; k < c; k++)
            if (strcmp(t->channel_names[k], t->channel_names[c]) == 0)
                FAIL(PB_ERR_PARSE, "texture description: channel %s appears twice", name);
    }
    t->info.channel_count = (uint32_t)nc;
    if (pb_json_string(&j, root, PB_TEXTURE_CRC_KEY, 0, &crc) != PB_OK)
        FAIL(PB_ERR_PARSE, "texture description: %s is not a string", PB_TEXTURE_CRC_KEY);
    if (crc != NULL && (t->tile_crc_text0 = strdup(crc)) == NULL)
        FAIL(PB_ERR_NO_MEMORY, "out of memory");
    const cJSON *meta = cJSON_GetObjectItemCaseSensitive(root, "metadata");
    if (pb_json_value_object(&j, meta) != PB_OK)
        FAIL(PB_ERR_PARSE, "texture description: metadata is not an object");
    r = parse_metadata(t, &j, meta, err);
#undef FAIL
done:
    cJSON_Delete(root);
    return r;
}
