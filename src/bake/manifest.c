/* The bake manifest, written as a stream with one line per quad (so a large
 * bake's manifest stays diffable and is never held in memory as a cJSON
 * tree).  The reader is src/manifest, shared with the sampler. */
#define _POSIX_C_SOURCE 200809L
#include "bake/manifest.h"
#include "core/atomic_file.h"
#include "core/checked.h"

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
    const pb_scene *scene; /* borrowed: the variables' names */
    int first_subdiv, first_quad;
};

void pb_bake_json_string(FILE *f, const char *s)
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
    if (fd >= 0 && (w->f = fdopen(fd, "w")) == NULL) { /* ENOMEM: the stream's own memory */
        r = pb_error_set_errno(err, errno, path, 0, "cannot create the manifest");
        close(fd);
    }
    if (r != PB_OK) {
        pb_bake_manifest_abort(w);
        return r;
    }
    w->var_count = in->scene->variable_count;
    w->scene = in->scene;
    w->first_subdiv = 1;
    FILE *f = w->f;
    const pb_bake_options *o = in->options;
    fprintf(f, "{\n\"paintbake_bake\": %d,\n\"generator\": \"paintbake %s\",\n\"scene\": ",
            PB_BAKE_MANIFEST_VERSION, pb_version_string());
    pb_bake_json_string(f, in->scene->path ? in->scene->path : "");
    fprintf(f,
            ",\n\"sample\": \"%s\",\n\"layout\": \"%s\",\n\"format\": \"%s\",\n\"data\": "
            "\"%s\",\n\"max_resolution\": %u,\n\"probe_rate\": %u,\n",
            o->sample == PB_SAMPLE_VERTICES ? "vertices" : "centers",
            o->layout == PB_BAKE_LAYOUT_ATLAS ? "atlas" : "perquad",
            o->format == PB_TEXTURE_EXR ? "exr" : "tiff", data_name(o->data),
            (unsigned)o->max_resolution, (unsigned)o->probe_rate);
    if (o->layout == PB_BAKE_LAYOUT_PERQUAD) {
        fprintf(f, "\"pattern\": ");
        pb_bake_json_string(f, o->pattern);
        fprintf(f, ",\n");
    }
    fprintf(f, "\"hash_algorithm\": \"fnv1a64\",\n\"settings_hash\": ");
    put_hash(f, in->settings_hash);
    fprintf(f, ",\n\"variables\": [");
    for (size_t v = 0; v < in->scene->variable_count; v++) {
        const pb_scene_variable *var = &in->scene->variables[v];
        fprintf(f, "%s\n  {\"name\": ", v ? "," : "");
        pb_bake_json_string(f, var->name);
        fprintf(f, ", \"channels\": %u, \"channel_names\": [", (unsigned)var->channels);
        for (uint32_t c = 0; c <= var->channels; c++) {
            fprintf(f, "%s", c ? ", " : "");
            pb_bake_json_string(f, in->channel_names[v][c]);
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
        pb_bake_json_string(f, bf->path);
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

/* The dirty-region fields of a pair: its geometry hash and its images'
 * tile hashes, one string of 16 hex digits per tile, row-major. */
static void put_pair_tiles(FILE *f, const pb_bake_manifest_pairs *pairs, size_t pair, size_t V)
{
    fprintf(f, ", \"geometry_hash\": ");
    put_hash(f, pairs->geometry[pair]);
    const size_t n = (size_t)pairs->tile_cols[pair] * pairs->tile_rows[pair];
    fprintf(f, ", \"tiles\": {\"size\": %u, \"columns\": %u, \"rows\": %u, \"hashes\": [",
            (unsigned)pairs->tile_size, (unsigned)pairs->tile_cols[pair],
            (unsigned)pairs->tile_rows[pair]);
    for (size_t v = 0; v < V; v++) {
        const uint64_t *t = pairs->tile_hashes[pair * V + v];
        fprintf(f, "%s", v ? ", " : "");
        if (!t) {
            fprintf(f, "null");
            continue;
        }
        fputc('"', f);
        for (size_t i = 0; i < n; i++) {
            char hex[17];
            pb_bake_hash_hex(t[i], hex);
            fputs(hex, f);
        }
        fputc('"', f);
    }
    fprintf(f, "]}");
}

pb_result pb_bake_manifest_subdiv_begin(pb_bake_manifest_writer *w, const pb_scene_subdiv *sd,
                                        size_t quad_count, uint64_t mesh_hash,
                                        const pb_bake_manifest_pairs *pairs, pb_error *err)
{
    (void)err;
    FILE *f = w->f;
    fprintf(f, "%s\n {\"name\": ", w->first_subdiv ? "" : ",");
    w->first_subdiv = 0;
    pb_bake_json_string(f, sd->name);
    fprintf(f, ", \"face_count\": %zu, \"quad_count\": %zu, \"mesh_hash\": ",
            pb_subdiv_face_count(sd->subdiv), quad_count);
    put_hash(f, mesh_hash);
    fprintf(f, ",\n  \"pairs\": [");
    size_t pair = 0;
    for (size_t p = 0; p < sd->pose_count; p++)
        for (size_t v = 0; v < sd->poses[p].view_count; v++, pair++) {
            fprintf(f, "%s\n   {\"pose\": ", pair ? "," : "");
            pb_bake_json_string(f, sd->poses[p].name);
            fprintf(f, ", \"view\": ");
            pb_bake_json_string(f, sd->poses[p].views[v].name);
            fprintf(f, ", \"hash\": ");
            put_hash(f, pairs->hashes[pair]);
            fprintf(f, ", \"image_hashes\": [");
            for (size_t i = 0; i < w->var_count; i++) {
                uint64_t h = pairs->image_hashes[pair * w->var_count + i];
                fprintf(f, "%s", i ? ", " : "");
                if (h)
                    put_hash(f, h);
                else
                    fprintf(f, "null");
            }
            fprintf(f, "]");
            put_pair_tiles(f, pairs, pair, w->var_count);
            fprintf(f, "}");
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

pb_result pb_bake_manifest_subdiv_end(pb_bake_manifest_writer *w,
                                      const pb_bake_manifest_coverage *coverage, pb_error *err)
{
    (void)err;
    FILE *f = w->f;
    fprintf(f, "\n  ]");
    if (coverage) {
        fprintf(f, ",\n  \"coverage\": [");
        for (size_t v = 0; v < w->var_count; v++) {
            const pb_bake_manifest_coverage *c = &coverage[v];
            fprintf(f, "%s\n   {\"variable\": ", v ? "," : "");
            pb_bake_json_string(f, w->scene->variables[v].name);
            fprintf(f, ", \"area\": %.17g, \"painted_area\": %.17g, \"unreached\": [", c->area,
                    c->painted_area);
            for (size_t i = 0; i < c->unreached_count; i++)
                fprintf(f, "%s%u", i ? ", " : "", (unsigned)c->unreached[i]);
            fprintf(f, "]");
            if (c->quad_area && c->quad_painted) {
                fprintf(f, ",\n    \"quad_area\": [");
                for (size_t q = 0; q < c->quad_count; q++)
                    fprintf(f, "%s%.17g", q ? ", " : "", c->quad_area[q]);
                fprintf(f, "],\n    \"quad_painted\": [");
                for (size_t q = 0; q < c->quad_count; q++)
                    fprintf(f, "%s%.17g", q ? ", " : "", c->quad_painted[q]);
                fprintf(f, "]");
            }
            fprintf(f, "}");
        }
        fprintf(f, "]");
    }
    fprintf(f, "}");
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
        return pb_error_set_errno(err, e, w->path, 0, "cannot write the manifest");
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
