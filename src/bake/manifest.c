/* The bake manifest, written as a stream with one line per quad (so a large
 * bake's manifest stays diffable and is never held in memory as a cJSON
 * tree), and read back with cJSON.  The reader only trusts what it checks:
 * the version, the types of every field it uses, file indices against the
 * file list; anything else makes the incremental bake start from scratch. */
#define _POSIX_C_SOURCE 200809L
#include "bake/manifest.h"
#include "core/atomic_file.h"
#include "core/checked.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

struct pb_bake_manifest_writer {
    FILE *f;             /* on a copy of file.fd */
    pb_atomic_file file; /* the temporary beside path */
    char *path;
    size_t var_count;
    int first_subdiv, first_quad;
};

static void put_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
        if (*p == '"' || *p == '\\')
            fprintf(f, "\\%c", *p);
        else if (*p < 0x20)
            fprintf(f, "\\u%04x", *p);
        else
            fputc(*p, f);
    }
    fputc('"', f);
}

static void put_hash(FILE *f, uint64_t h)
{
    char hex[17];
    pb_bake_hash_hex(h, hex);
    fprintf(f, "\"%s\"", hex);
}

static const char *data_name(pb_texture_data d)
{
    switch (d) {
    case PB_TEXTURE_FLOAT:
        return "float";
    case PB_TEXTURE_UINT8:
        return "uint8";
    case PB_TEXTURE_UINT16:
        return "uint16";
    default:
        return "half";
    }
}

pb_result pb_bake_manifest_begin(const char *path, const pb_bake_manifest_input *in,
                                 pb_bake_manifest_writer **out, pb_error *err)
{
    *out = NULL;
    pb_bake_manifest_writer *w = calloc(1, sizeof *w);
    if (!w)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    w->file.fd = -1;
    size_t n = strlen(path);
    w->path = malloc(n + 1);
    if (!w->path) {
        pb_bake_manifest_abort(w);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    memcpy(w->path, path, n + 1);
    /* written into a temporary beside path, renamed at the finish */
    pb_result r = pb_atomic_file_open(&w->file, w->path, "manifest", true, err);
    int fd = r == PB_OK ? pb_atomic_file_dup(&w->file, err) : -1;
    if (r == PB_OK && fd < 0)
        r = PB_ERR_IO;
    if (fd >= 0 && (w->f = fdopen(fd, "w")) == NULL) {
        r = pb_error_set(err, PB_ERR_IO, path, 0, "cannot create the manifest: %s",
                         strerror(errno));
        close(fd);
    }
    if (r != PB_OK) {
        pb_bake_manifest_abort(w);
        return r;
    }
    w->var_count = in->scene->variable_count;
    w->first_subdiv = 1;
    FILE *f = w->f;
    const pb_bake_options *o = in->options;
    fprintf(f, "{\n\"paintbake_bake\": %d,\n\"generator\": \"paintbake %s\",\n\"scene\": ",
            PB_BAKE_MANIFEST_VERSION, pb_version_string());
    put_string(f, in->scene->path ? in->scene->path : "");
    fprintf(f,
            ",\n\"sample\": \"%s\",\n\"layout\": \"%s\",\n\"format\": \"%s\",\n\"data\": "
            "\"%s\",\n\"max_resolution\": %u,\n\"probe_rate\": %u,\n",
            o->sample == PB_SAMPLE_VERTICES ? "vertices" : "centers",
            o->layout == PB_BAKE_LAYOUT_ATLAS ? "atlas" : "perquad",
            o->format == PB_TEXTURE_EXR ? "exr" : "tiff", data_name(o->data),
            (unsigned)o->max_resolution, (unsigned)o->probe_rate);
    if (o->layout == PB_BAKE_LAYOUT_PERQUAD) {
        fprintf(f, "\"pattern\": ");
        put_string(f, o->pattern);
        fprintf(f, ",\n");
    }
    fprintf(f, "\"hash_algorithm\": \"fnv1a64\",\n\"settings_hash\": ");
    put_hash(f, in->settings_hash);
    fprintf(f, ",\n\"variables\": [");
    for (size_t v = 0; v < in->scene->variable_count; v++) {
        const pb_scene_variable *var = &in->scene->variables[v];
        fprintf(f, "%s\n  {\"name\": ", v ? "," : "");
        put_string(f, var->name);
        fprintf(f, ", \"channels\": %u, \"channel_names\": [", (unsigned)var->channels);
        for (uint32_t c = 0; c <= var->channels; c++) {
            fprintf(f, "%s", c ? ", " : "");
            put_string(f, in->channel_names[v][c]);
        }
        fprintf(f, "], \"default\": [");
        for (uint32_t c = 0; c < var->channels; c++)
            fprintf(f, "%s%.17g", c ? ", " : "", var->default_value[c]);
        fprintf(f, "], \"colorspace\": \"%s\"}",
                var->colorspace == PB_COLORSPACE_SRGB ? "srgb" : "linear");
    }
    fprintf(f, "\n],\n\"files\": [");
    for (size_t i = 0; i < in->file_count; i++) {
        const pb_bake_file *bf = &in->files[i];
        fprintf(f, "%s\n  {\"path\": ", i ? "," : "");
        put_string(f, bf->path);
        fprintf(f,
                ", \"subdiv\": %zu, \"variable\": %zu, \"K\": %u, \"quad_count\": %u, \"cols\": "
                "%u, \"rows\": %u, \"bytes\": %llu, \"levels\": [",
                bf->subdiv, bf->variable, (unsigned)bf->k, (unsigned)bf->quad_count,
                (unsigned)bf->cols, (unsigned)bf->rows, (unsigned long long)bf->bytes);
        for (size_t l = 0; l < bf->level_count; l++)
            fprintf(f, "%s[%u, %u]", l ? ", " : "", (unsigned)bf->level_sizes[l].width,
                    (unsigned)bf->level_sizes[l].height);
        fprintf(f, "]}");
    }
    fprintf(f, "\n],\n\"subdivs\": [");
    *out = w;
    return PB_OK;
}

pb_result pb_bake_manifest_subdiv_begin(pb_bake_manifest_writer *w, const pb_scene_subdiv *sd,
                                        size_t quad_count, uint64_t mesh_hash,
                                        const uint64_t *pair_hashes, const uint64_t *image_hashes,
                                        pb_error *err)
{
    (void)err;
    FILE *f = w->f;
    fprintf(f, "%s\n {\"name\": ", w->first_subdiv ? "" : ",");
    w->first_subdiv = 0;
    put_string(f, sd->name);
    fprintf(f, ", \"face_count\": %zu, \"quad_count\": %zu, \"mesh_hash\": ",
            pb_subdiv_face_count(sd->subdiv), quad_count);
    put_hash(f, mesh_hash);
    fprintf(f, ",\n  \"pairs\": [");
    size_t pair = 0;
    for (size_t p = 0; p < sd->pose_count; p++)
        for (size_t v = 0; v < sd->poses[p].view_count; v++, pair++) {
            fprintf(f, "%s\n   {\"pose\": ", pair ? "," : "");
            put_string(f, sd->poses[p].name);
            fprintf(f, ", \"view\": ");
            put_string(f, sd->poses[p].views[v].name);
            fprintf(f, ", \"hash\": ");
            put_hash(f, pair_hashes[pair]);
            fprintf(f, ", \"image_hashes\": [");
            for (size_t i = 0; i < w->var_count; i++) {
                uint64_t h = image_hashes[pair * w->var_count + i];
                fprintf(f, "%s", i ? ", " : "");
                if (h)
                    put_hash(f, h);
                else
                    fprintf(f, "null");
            }
            fprintf(f, "]}");
        }
    fprintf(f, "],\n  \"quad_columns\": [\"ptex\", \"face\", \"quad\", \"K\", \"col\", "
               "\"row\", \"hash\", \"files\"],\n  \"quads\": [");
    w->first_quad = 1;
    return PB_OK;
}

pb_result pb_bake_manifest_quad_write(pb_bake_manifest_writer *w, const pb_bake_manifest_quad *q,
                                      pb_error *err)
{
    (void)err;
    FILE *f = w->f;
    fprintf(f, "%s\n   [%u, %u, %u, ", w->first_quad ? "" : ",", (unsigned)q->ptex,
            (unsigned)q->face, (unsigned)q->quad);
    w->first_quad = 0;
    if (q->k < 0) {
        fprintf(f, "-1, -1, -1, null, []]");
        return PB_OK;
    }
    fprintf(f, "%d, %u, %u, ", (int)q->k, (unsigned)q->col, (unsigned)q->row);
    put_hash(f, q->hash);
    fprintf(f, ", [");
    for (size_t v = 0; v < q->file_count; v++)
        fprintf(f, "%s%zu", v ? ", " : "", q->files[v]);
    fprintf(f, "]]");
    return PB_OK;
}

pb_result pb_bake_manifest_subdiv_end(pb_bake_manifest_writer *w, pb_error *err)
{
    (void)err;
    fprintf(w->f, "\n  ]}");
    return PB_OK;
}

pb_result pb_bake_manifest_finish(pb_bake_manifest_writer *w, uint64_t *out_bytes, pb_error *err)
{
    fprintf(w->f, "\n]\n}\n");
    int bad = fflush(w->f) != 0 || ferror(w->f);
    long size = ftell(w->f);
    int e = errno;
    bad |= fclose(w->f) != 0;
    w->f = NULL;
    if (bad)
        return pb_error_set(err, PB_ERR_IO, w->path, 0, "cannot write the manifest: %s",
                            strerror(e));
    /* synced, renamed into place, the directory synced (core/atomic_file.h) */
    pb_result r = pb_atomic_file_commit(&w->file, err);
    if (r != PB_OK)
        return r;
    if (out_bytes)
        *out_bytes = size > 0 ? (uint64_t)size : 0;
    return PB_OK;
}

void pb_bake_manifest_abort(pb_bake_manifest_writer *w)
{
    if (!w)
        return;
    if (w->f)
        fclose(w->f);
    pb_atomic_file_discard(&w->file);
    free(w->path);
    free(w);
}

/* ---- reading ---------------------------------------------------------------- */

static char *read_text(const char *path, size_t max)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    char *buf = NULL;
    size_t n = 0, cap = 0;
    for (;;) {
        if (n + 65536 + 1 > cap) {
            cap = cap ? cap * 2 : 131072;
            if (cap > max + 65537) {
                free(buf);
                fclose(f);
                return NULL;
            }
            char *nb = realloc(buf, cap);
            if (!nb) {
                free(buf);
                fclose(f);
                return NULL;
            }
            buf = nb;
        }
        size_t got = fread(buf + n, 1, 65536, f);
        n += got;
        if (got < 65536)
            break;
    }
    int bad = ferror(f);
    fclose(f);
    if (bad) {
        free(buf);
        return NULL;
    }
    buf[n] = '\0';
    return buf;
}

int pb_bake_manifest_is_bake(const char *path)
{
    char *text = read_text(path, (size_t)1 << 30);
    if (!text)
        return 0;
    cJSON *root = cJSON_Parse(text);
    free(text);
    int ok = root && cJSON_IsObject(root) &&
             cJSON_IsNumber(cJSON_GetObjectItemCaseSensitive(root, "paintbake_bake"));
    cJSON_Delete(root);
    return ok;
}

void pb_bake_manifest_destroy(pb_bake_manifest *m)
{
    if (!m)
        return;
    for (size_t i = 0; i < m->file_count; i++)
        free(m->files[i].path);
    free(m->files);
    for (size_t s = 0; s < m->subdiv_count; s++) {
        free(m->subdivs[s].name);
        free(m->subdivs[s].quads);
    }
    free(m->subdivs);
    free(m->file_indices);
    free(m);
}

static int get_uint(const cJSON *item, double max, uint32_t *out)
{
    if (!cJSON_IsNumber(item) || !(item->valuedouble >= 0 && item->valuedouble <= max) ||
        item->valuedouble != (double)(uint32_t)item->valuedouble)
        return 0;
    *out = (uint32_t)item->valuedouble;
    return 1;
}

pb_result pb_bake_manifest_read(const char *path, pb_bake_manifest **out, pb_error *err)
{
    *out = NULL;
    char *text = read_text(path, (size_t)1 << 30);
    if (!text)
        return pb_error_set(err, PB_ERR_IO, path, 0, "cannot read the manifest");
    cJSON *root = cJSON_Parse(text);
    free(text);
    pb_bake_manifest *m = calloc(1, sizeof *m);
    pb_result r = PB_OK;
    if (!root || !m) {
        r = pb_error_set(err, root ? PB_ERR_NO_MEMORY : PB_ERR_PARSE, path, 0,
                         "not a readable manifest");
        goto done;
    }
    const cJSON *version = cJSON_GetObjectItemCaseSensitive(root, "paintbake_bake");
    if (!cJSON_IsNumber(version) || version->valuedouble != PB_BAKE_MANIFEST_VERSION) {
        r = pb_error_set(err, PB_ERR_VERSION, path, 0, "manifest version is not %d",
                         PB_BAKE_MANIFEST_VERSION);
        goto done;
    }
    const cJSON *files = cJSON_GetObjectItemCaseSensitive(root, "files");
    const cJSON *subdivs = cJSON_GetObjectItemCaseSensitive(root, "subdivs");
    if (!cJSON_IsArray(files) || !cJSON_IsArray(subdivs)) {
        r = pb_error_set(err, PB_ERR_INVALID_INPUT, path, 0, "manifest without files/subdivs");
        goto done;
    }
    /* the counts are set once their arrays exist: destroy walks them */
    const size_t file_count = (size_t)cJSON_GetArraySize(files);
    m->files = pb_calloc_array(file_count ? file_count : 1, sizeof *m->files);
    if (!m->files) {
        r = pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
        goto done;
    }
    m->file_count = file_count;
    size_t i = 0;
    const cJSON *it;
    cJSON_ArrayForEach(it, files)
    {
        const cJSON *p = cJSON_GetObjectItemCaseSensitive(it, "path");
        if (!cJSON_IsString(p) || !p->valuestring[0] || p->valuestring[0] == '/' ||
            strstr(p->valuestring, "..")) {
            r = pb_error_set(err, PB_ERR_INVALID_INPUT, path, 0, "files[%zu]: bad path", i);
            goto done;
        }
        size_t n = strlen(p->valuestring) + 1;
        m->files[i].path = malloc(n);
        if (!m->files[i].path) {
            r = pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
            goto done;
        }
        memcpy(m->files[i].path, p->valuestring, n);
        i++;
    }
    const size_t subdiv_count = (size_t)cJSON_GetArraySize(subdivs);
    m->subdivs = pb_calloc_array(subdiv_count ? subdiv_count : 1, sizeof *m->subdivs);
    if (!m->subdivs) {
        r = pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
        goto done;
    }
    m->subdiv_count = subdiv_count;
    /* first pass: count file references */
    size_t refs = 0;
    cJSON_ArrayForEach(it, subdivs)
    {
        const cJSON *quads = cJSON_GetObjectItemCaseSensitive(it, "quads");
        const cJSON *q;
        cJSON_ArrayForEach(q, quads)
        {
            const cJSON *fl = cJSON_GetArrayItem(q, 7);
            refs += cJSON_IsArray(fl) ? (size_t)cJSON_GetArraySize(fl) : 0;
        }
    }
    m->file_indices = pb_calloc_array(refs ? refs : 1, sizeof(size_t));
    if (!m->file_indices) {
        r = pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
        goto done;
    }
    size_t ref = 0, s = 0;
    cJSON_ArrayForEach(it, subdivs)
    {
        pb_bake_manifest_subdiv *ms = &m->subdivs[s];
        const cJSON *name = cJSON_GetObjectItemCaseSensitive(it, "name");
        const cJSON *quads = cJSON_GetObjectItemCaseSensitive(it, "quads");
        if (!cJSON_IsString(name) || !cJSON_IsArray(quads)) {
            r = pb_error_set(err, PB_ERR_INVALID_INPUT, path, 0, "subdivs[%zu]: bad entry", s);
            goto done;
        }
        size_t n = strlen(name->valuestring) + 1;
        ms->name = malloc(n);
        ms->quad_count = (size_t)cJSON_GetArraySize(quads);
        ms->quads = pb_calloc_array(ms->quad_count ? ms->quad_count : 1, sizeof *ms->quads);
        if (!ms->name || !ms->quads) {
            r = pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
            goto done;
        }
        memcpy(ms->name, name->valuestring, n);
        size_t qi = 0;
        const cJSON *q;
        cJSON_ArrayForEach(q, quads)
        {
            pb_bake_manifest_quad *mq = &ms->quads[qi];
            uint32_t ptex = 0;
            const cJSON *k = cJSON_GetArrayItem(q, 3);
            if (!cJSON_IsArray(q) || !get_uint(cJSON_GetArrayItem(q, 0), 4e9, &ptex) ||
                ptex != qi || !cJSON_IsNumber(k)) {
                r = pb_error_set(err, PB_ERR_INVALID_INPUT, path, 0,
                                 "subdivs[%zu].quads[%zu]: bad entry", s, qi);
                goto done;
            }
            mq->ptex = ptex;
            mq->k = -1;
            if (k->valuedouble >= 0) {
                uint32_t kk = 0;
                const cJSON *h = cJSON_GetArrayItem(q, 6), *fl = cJSON_GetArrayItem(q, 7);
                if (!get_uint(k, PB_BAKE_MAX_K, &kk) ||
                    !get_uint(cJSON_GetArrayItem(q, 1), 4e9, &mq->face) ||
                    !get_uint(cJSON_GetArrayItem(q, 2), 4e9, &mq->quad) ||
                    !get_uint(cJSON_GetArrayItem(q, 4), 4e9, &mq->col) ||
                    !get_uint(cJSON_GetArrayItem(q, 5), 4e9, &mq->row) || !cJSON_IsString(h) ||
                    !pb_bake_hash_parse(h->valuestring, &mq->hash) || !cJSON_IsArray(fl)) {
                    r = pb_error_set(err, PB_ERR_INVALID_INPUT, path, 0,
                                     "subdivs[%zu].quads[%zu]: bad entry", s, qi);
                    goto done;
                }
                mq->k = (int32_t)kk;
                mq->files = m->file_indices + ref;
                const cJSON *fi;
                cJSON_ArrayForEach(fi, fl)
                {
                    uint32_t idx = 0;
                    if (ref >= refs || !get_uint(fi, 4e9, &idx) || idx >= m->file_count) {
                        r = pb_error_set(err, PB_ERR_INVALID_INPUT, path, 0,
                                         "subdivs[%zu].quads[%zu]: bad file index", s, qi);
                        goto done;
                    }
                    m->file_indices[ref++] = idx;
                    mq->file_count++;
                }
            }
            qi++;
        }
        s++;
    }
done:
    cJSON_Delete(root);
    if (r != PB_OK) {
        pb_bake_manifest_destroy(m);
        return r;
    }
    *out = m;
    return PB_OK;
}

const pb_bake_manifest_quad *pb_bake_manifest_find(const pb_bake_manifest *m, const char *name,
                                                   uint32_t ptex)
{
    for (size_t s = 0; s < m->subdiv_count; s++)
        if (strcmp(m->subdivs[s].name, name) == 0)
            return ptex < m->subdivs[s].quad_count ? &m->subdivs[s].quads[ptex] : NULL;
    return NULL;
}
