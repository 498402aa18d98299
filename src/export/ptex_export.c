/* pb_export_ptex (include/paintbake/export.h): a bake's quads, levels and
 * topology mapped onto Ptex files written by ptex_writer.c.
 *
 * Design: everything comes through the public API, so the export follows
 * the documented bake format rather than the baker's internals: the
 * sampler gives the quads, their K and, with pb_sampler_grid at rate 2^j in
 * centers mode, level j of a quad exactly as stored (converted back to the
 * file's type without loss: every stored value is a float of that type);
 * the scene gives the control mesh (adjacency, metadata); bake_identity.c
 * the manifest fields the sampler does not expose.  Faces are streamed one
 * at a time in ptex order: a face's levels are read, converted and handed
 * to the writer, which compresses them at once; a Ptex face level j is the
 * bake's level K - j (Ptex counts from the finest).
 */
#define _POSIX_C_SOURCE 200809L

#include "paintbake/export.h"

#include "core/texel.h"
#include "export/ptex_export_internal.h"

#include "core/struct_size.h"
#include "paintbake/sampler.h"
#include "paintbake/scene.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

typedef struct export_ctx {
    const char *out_dir;
    const pb_export_ptex_options *options;
    pb_sampler *sampler;
    pb_scene *scene;
    pb_bake_identity id;
    pb_export_progress progress;
    pb_export_ptex_stats *stats;
    float *grid;           /* one level as floats */
    unsigned char *levels; /* every level of a face in the file's type */
    size_t grid_cap, levels_cap;
} export_ctx;

/* A printf-formatted path (caller frees), or NULL out of memory. */
static char *format_path(const char *format, ...) __attribute__((format(printf, 1, 2)));
static char *format_path(const char *format, ...)
{
    va_list a;
    va_start(a, format);
    int n = vsnprintf(NULL, 0, format, a);
    va_end(a);
    char *p = n >= 0 ? malloc((size_t)n + 1) : NULL;
    if (p) {
        va_start(a, format);
        vsnprintf(p, (size_t)n + 1, format, a);
        va_end(a);
    }
    return p;
}

static double now_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* A name used as a path component: no '/', not "." or "..", not empty. */
static pb_result check_name(const char *name, const char *what, pb_error *err)
{
    if (!name[0] || strchr(name, '/') || strcmp(name, ".") == 0 || strcmp(name, "..") == 0)
        return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                            "%s name '%s' cannot be a file name", what, name);
    return PB_OK;
}

static pb_result make_dir(const char *path, pb_error *err)
{
    if (mkdir(path, 0777) == 0 || errno == EEXIST) {
        struct stat st;
        if (stat(path, &st) == 0 && S_ISDIR(st.st_mode))
            return PB_OK;
        return pb_error_set(err, PB_ERR_IO, path, 0, "exists and is not a directory");
    }
    return pb_error_set(err, PB_ERR_IO, path, 0, "cannot create the directory: %s",
                        strerror(errno));
}

static pb_result read_scene(const char *path, pb_scene **out, pb_error *err)
{
    /* Paint images are not needed; a scene whose views take their size
     * from their images cannot be read without them, so it is read whole. */
    pb_scene_read_options o;
    memset(&o, 0, sizeof o);
    o.flags = PB_SCENE_READ_NO_IMAGES;
    if (pb_scene_read(path, &o, out, NULL) == PB_OK)
        return PB_OK;
    return pb_scene_read(path, NULL, out, err);
}

/* The scene's subdiv of the bake's subdiv `s`, checked against the bake. */
static pb_result match_subdiv(export_ctx *x, size_t s, const pb_subdiv **out, pb_error *err)
{
    const char *name = pb_sampler_subdiv_name(x->sampler, s);
    size_t index;
    pb_result r = pb_scene_find_subdiv(x->scene, name, &index, err);
    if (r != PB_OK) {
        pb_error_set(err, r, x->scene->path, 0,
                     "no subdiv '%s' of the bake: pass the scene it was baked from (--scene)",
                     name);
        return r;
    }
    const pb_subdiv *sd = x->scene->subdivs[index].subdiv;
    size_t quads = pb_sampler_quad_count(x->sampler, s);
    if (pb_subdiv_quad_count(sd) != quads)
        return pb_error_set(err, PB_ERR_INVALID_INPUT, x->scene->path, 0,
                            "subdiv '%s' has %zu ptex quads here, the bake %zu: pass the scene it "
                            "was baked from (--scene)",
                            name, pb_subdiv_quad_count(sd), quads);
    for (uint32_t p = 0; p < quads; p++) {
        pb_sampler_quad q;
        uint32_t face, quad;
        if ((r = pb_sampler_get_quad(x->sampler, s, p, &q, err)) != PB_OK ||
            (r = pb_subdiv_ptex_quad(sd, p, &face, &quad, err)) != PB_OK)
            return r;
        if (q.face != face || q.quad != quad)
            return pb_error_set(err, PB_ERR_INVALID_INPUT, x->scene->path, 0,
                                "subdiv '%s': ptex quad %u is (face %u, quad %u) here, (%u, %u) in "
                                "the bake: pass the scene it was baked from (--scene)",
                                name, p, face, quad, q.face, q.quad);
    }
    *out = sd;
    return PB_OK;
}

static void to_file_type(pb_texture_data data, const float *in, size_t n, unsigned char *out)
{
    for (size_t i = 0; i < n; i++) {
        float f = in[i];
        switch (data) {
        case PB_TEXTURE_HALF: {
            uint16_t h = pb_float_to_half(f);
            memcpy(out + 2 * i, &h, 2);
            break;
        }
        case PB_TEXTURE_UINT16: {
            double d = f <= 0 ? 0 : f >= 1 ? 65535.0 : floor((double)f * 65535.0 + 0.5);
            uint16_t u = (uint16_t)d;
            memcpy(out + 2 * i, &u, 2);
            break;
        }
        case PB_TEXTURE_UINT8:
            out[i] = (unsigned char)(f <= 0 ? 0 : f >= 1 ? 255 : floor((double)f * 255.0 + 0.5));
            break;
        case PB_TEXTURE_FLOAT:
            memcpy(out + 4 * i, &f, 4);
            break;
        }
    }
}

static int grow(void *ptr, size_t *cap, size_t need)
{
    void **p = ptr;
    if (need <= *cap)
        return 1;
    void *n = realloc(*p, need);
    if (!n)
        return 0;
    *p = n;
    *cap = need;
    return 1;
}

/* Every level of quad `ptex` (K = k) into the writer. */
static pb_result write_quad(export_ctx *x, pb_ptex_writer *w, size_t s, size_t v, uint32_t ptex,
                            uint32_t k, const pb_ptex_face_links *links, pb_error *err)
{
    const void *level_ptrs[16];
    if (k >= sizeof level_ptrs / sizeof level_ptrs[0])
        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0, "a 2^%u face is over Ptex's 2^15", k);
    uint32_t ch = pb_sampler_variable_channels(x->sampler, v) + 1;
    size_t vb = pb_ptex_value_bytes(pb_ptex_data_type(x->id.data)), total = 0;
    for (uint32_t j = 0; j <= k; j++)
        total += (size_t)1 << (2 * j);
    size_t finest = (size_t)1 << (2 * k);
    if (!grow(&x->grid, &x->grid_cap, finest * ch * sizeof(float)) ||
        !grow(&x->levels, &x->levels_cap, total * ch * vb))
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory for a 2^%u face", k);
    size_t offset = 0;
    for (uint32_t j = 0; j <= k; j++) {
        uint32_t rate = 1u << (k - j);
        pb_result r =
            pb_sampler_grid(x->sampler, s, ptex, rate, PB_SAMPLE_CENTERS, v, x->grid, err);
        if (r != PB_OK)
            return r;
        size_t n = (size_t)rate * rate * ch;
        to_file_type(x->id.data, x->grid, n, x->levels + offset);
        level_ptrs[j] = x->levels + offset;
        offset += n * vb;
        if (x->stats)
            x->stats->texels += (uint64_t)rate * rate;
    }
    return pb_ptex_writer_face(w, ptex, k, links, level_ptrs, err);
}

static pb_result put_string(pb_ptex_writer *w, const char *key, const char *value, pb_error *err)
{
    return pb_ptex_writer_meta(w, key, PB_PTEX_META_STRING, value, strlen(value) + 1, err);
}

/* The mesh (Ptex's standard keys) and the bake's identity. */
static pb_result write_meta(export_ctx *x, pb_ptex_writer *w, size_t s, size_t v,
                            const pb_subdiv *sd, pb_error *err)
{
    const pb_mesh *m = pb_subdiv_mesh(sd);
    size_t corners = m->face_offsets[m->face_count];
    int32_t *ints = malloc((m->face_count > corners ? m->face_count : corners) * 4 + 4);
    float *pos = malloc(m->vertex_count * 3 * sizeof(float) + 4);
    pb_result r =
        ints && pos ? PB_OK : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    if (r == PB_OK) {
        for (size_t f = 0; f < m->face_count; f++)
            ints[f] = (int32_t)pb_mesh_face_size(m, f);
        r = pb_ptex_writer_meta(w, "PtexFaceVertCounts", PB_PTEX_META_INT32, ints, m->face_count,
                                err);
    }
    if (r == PB_OK) {
        for (size_t i = 0; i < corners; i++)
            ints[i] = (int32_t)m->face_vertices[i];
        r = pb_ptex_writer_meta(w, "PtexFaceVertIndices", PB_PTEX_META_INT32, ints, corners, err);
    }
    if (r == PB_OK) {
        const double *p = pb_subdiv_positions(sd);
        for (size_t i = 0; i < m->vertex_count * 3; i++)
            pos[i] = (float)p[i];
        r = pb_ptex_writer_meta(w, "PtexVertPositions", PB_PTEX_META_FLOAT, pos,
                                m->vertex_count * 3, err);
    }
    free(ints);
    free(pos);
    int32_t coverage = (int32_t)pb_sampler_variable_channels(x->sampler, v);
    if (r == PB_OK)
        r = put_string(w, "paintbake:generator", x->id.generator, err);
    if (r == PB_OK)
        r = put_string(w, "paintbake:scene", x->id.scene, err);
    if (r == PB_OK)
        r = put_string(w, "paintbake:settings_hash", x->id.settings_hash, err);
    if (r == PB_OK)
        r = put_string(w, "paintbake:mesh_hash", x->id.mesh_hash[s], err);
    if (r == PB_OK)
        r = put_string(w, "paintbake:subdiv", pb_sampler_subdiv_name(x->sampler, s), err);
    if (r == PB_OK)
        r = put_string(w, "paintbake:variable", pb_sampler_variable_name(x->sampler, v), err);
    if (r == PB_OK)
        r = put_string(w, "paintbake:colorspace", x->id.colorspace[v], err);
    if (r == PB_OK)
        r = pb_ptex_writer_meta(w, "paintbake:coverage_channel", PB_PTEX_META_INT32, &coverage, 1,
                                err);
    return r;
}

/* The faces of subdiv s, variable v, in ptex order. */
static pb_result write_faces(export_ctx *x, pb_ptex_writer *w, size_t s, size_t v,
                             const pb_ptex_face_links *links, pb_error *err)
{
    uint32_t c = pb_sampler_variable_channels(x->sampler, v);
    size_t quads = pb_sampler_quad_count(x->sampler, s);
    for (uint32_t p = 0; p < quads; p++) {
        if (x->options && x->options->abort_flag && *x->options->abort_flag)
            return pb_error_set(err, PB_ERR_CANCELLED, NULL, 0, "export cancelled");
        pb_sampler_quad q;
        pb_result r = pb_sampler_get_quad(x->sampler, s, p, &q, err);
        if (r == PB_OK && q.k < 0) {
            float hole[PB_BAKE_ID_MAX_CHANNELS + 1] = {0};
            unsigned char pixel[4 * (PB_BAKE_ID_MAX_CHANNELS + 1)];
            for (uint32_t i = 0; i < c && i < PB_BAKE_ID_MAX_CHANNELS; i++)
                hole[i] = (float)x->id.default_value[v][i];
            to_file_type(x->id.data, hole, c + 1, pixel);
            r = pb_ptex_writer_constant_face(w, p, &links[p], pixel, err);
        } else if (r == PB_OK) {
            r = write_quad(x, w, s, v, p, (uint32_t)q.k, &links[p], err);
        }
        if (r != PB_OK) {
            pb_error_set_where(err, "subdiv %s, variable %s, ptex face %u",
                               pb_sampler_subdiv_name(x->sampler, s),
                               pb_sampler_variable_name(x->sampler, v), p);
            return r;
        }
        x->progress.faces_done = p + 1;
        x->progress.faces_done_total++;
        if (x->options && x->options->progress)
            x->options->progress(x->options->progress_user, &x->progress);
    }
    return PB_OK;
}

/* Finishes `w` into a temporary beside `path`, fsyncs it and renames it
 * into place; the temporary is removed on failure. */
static pb_result commit_file(pb_ptex_writer *w, const char *dir, const char *path, const char *var,
                             uint64_t *bytes, pb_error *err)
{
    char *tmp = format_path("%s/.%s.ptx.tmp-%ld", dir, var, (long)getpid());
    if (!tmp)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0666);
    if (fd < 0) {
        pb_error_set(err, PB_ERR_IO, tmp, 0, "cannot create: %s", strerror(errno));
        free(tmp);
        return PB_ERR_IO;
    }
    pb_result r = pb_ptex_writer_finish(w, fd, tmp, bytes, err);
    if (r == PB_OK && fsync(fd) != 0)
        r = pb_error_set(err, PB_ERR_IO, tmp, 0, "fsync failed: %s", strerror(errno));
    if (close(fd) != 0 && r == PB_OK)
        r = pb_error_set(err, PB_ERR_IO, tmp, 0, "close failed: %s", strerror(errno));
    if (r == PB_OK && rename(tmp, path) != 0)
        r = pb_error_set(err, PB_ERR_IO, path, 0, "cannot rename the temporary into place: %s",
                         strerror(errno));
    if (r != PB_OK)
        unlink(tmp);
    free(tmp);
    if (r != PB_OK)
        return r;
    int dfd = open(dir, O_RDONLY);
    if (dfd >= 0) {
        fsync(dfd);
        close(dfd);
    }
    return PB_OK;
}

static pb_result export_file(export_ctx *x, size_t s, size_t v, const pb_subdiv *sd,
                             const pb_ptex_face_links *links, const char *dir, pb_error *err)
{
    const char *var = pb_sampler_variable_name(x->sampler, v);
    uint32_t c = pb_sampler_variable_channels(x->sampler, v);
    size_t quads = pb_sampler_quad_count(x->sampler, s);
    int zip = x->options && x->options->zip_level ? x->options->zip_level : 6;
    char *path = format_path("%s/%s.ptx", dir, var);
    if (!path)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    x->progress.variable = var;
    x->progress.faces_done = 0;
    x->progress.face_count = quads;
    pb_ptex_writer *w = NULL;
    pb_result r =
        pb_ptex_writer_open(dir, x->id.data, c + 1, (int32_t)c, (uint32_t)quads, zip, &w, err);
    if (r == PB_OK)
        r = write_faces(x, w, s, v, links, err);
    if (r == PB_OK)
        r = write_meta(x, w, s, v, sd, err);
    uint64_t bytes = 0;
    if (r == PB_OK)
        r = commit_file(w, dir, path, var, &bytes, err);
    if (r == PB_OK && x->stats) {
        x->stats->files++;
        x->stats->faces += quads;
        x->stats->bytes += bytes;
    }
    if (x->stats && w)
        x->stats->constant_faces += pb_ptex_writer_constant_faces(w);
    pb_ptex_writer_close(w);
    free(path);
    x->progress.file_index++;
    return r;
}

static pb_result export_subdiv(export_ctx *x, size_t s, pb_error *err)
{
    const pb_subdiv *sd = NULL;
    const char *name = pb_sampler_subdiv_name(x->sampler, s);
    pb_result r = check_name(name, "subdiv", err);
    if (r == PB_OK)
        r = match_subdiv(x, s, &sd, err);
    if (r != PB_OK)
        return r;
    size_t quads = pb_sampler_quad_count(x->sampler, s);
    pb_ptex_face_links *links = malloc(quads * sizeof *links);
    if (!links)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    r = pb_ptex_adjacency(pb_subdiv_mesh(sd), links, quads, err);
    char *dir = format_path("%s/%s", x->out_dir, name);
    if (r == PB_OK && !dir)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    if (r == PB_OK)
        r = make_dir(dir, err);
    x->progress.subdiv = name;
    for (size_t v = 0; r == PB_OK && v < pb_sampler_variable_count(x->sampler); v++) {
        r = check_name(pb_sampler_variable_name(x->sampler, v), "variable", err);
        if (r == PB_OK)
            r = export_file(x, s, v, sd, links, dir, err);
    }
    free(links);
    free(dir);
    return r;
}

/* The manifest of a bake given as its directory or its manifest.json. */
static char *manifest_path(const char *bake_path)
{
    struct stat st;
    if (stat(bake_path, &st) == 0 && S_ISDIR(st.st_mode))
        return format_path("%s/manifest.json", bake_path);
    return format_path("%s", bake_path);
}

static pb_result open_inputs(export_ctx *x, const char *bake_path, pb_error *err)
{
    pb_sampler_options so;
    memset(&so, 0, sizeof so);
    so.cache_bytes = x->options && x->options->cache_bytes ? x->options->cache_bytes : 32u << 20;
    pb_result r = pb_sampler_open(bake_path, &so, &x->sampler, err);
    if (r != PB_OK)
        return r;
    if (pb_sampler_sample_mode(x->sampler) != PB_SAMPLE_CENTERS)
        return pb_error_set(err, PB_ERR_UNSUPPORTED, bake_path, 0,
                            "a vertices-mode bake cannot be exported to Ptex: a Ptex face's texels "
                            "are cell-centred ((i+0.5)/n), the vertices lattice (i/n) is not; "
                            "bake with --sample centers");
    char *mpath = manifest_path(bake_path);
    if (!mpath)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    r = pb_bake_identity_read(mpath, &x->id, err);
    free(mpath);
    if (r != PB_OK)
        return r;
    if (x->id.variable_count != pb_sampler_variable_count(x->sampler) ||
        x->id.subdiv_count != pb_sampler_subdiv_count(x->sampler))
        return pb_error_set(err, PB_ERR_INTERNAL, bake_path, 0,
                            "the manifest's variables or subdivs changed while reading");
    const char *given = x->options ? x->options->scene_path : NULL;
    double t0 = now_seconds();
    r = read_scene(given ? given : x->id.scene, &x->scene, err);
    if (x->stats)
        x->stats->scene_seconds = now_seconds() - t0;
    if (r != PB_OK && !given && err) {
        static const char hint[] =
            " (the scene path the bake recorded; give the scene with --scene)";
        size_t used = strlen(err->message);
        if (used + sizeof hint <= sizeof err->message)
            memcpy(err->message + used, hint, sizeof hint);
    }
    return r;
}

pb_result pb_export_ptex(const char *bake_path, const char *out_dir,
                         const pb_export_ptex_options *options, pb_export_ptex_stats *stats,
                         pb_error *err)
{
    if (!bake_path || !out_dir)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "NULL bake or output path");
    if (PB_CHECK_OPTIONS(options, pb_export_ptex_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    double t0 = now_seconds();
    export_ctx x;
    memset(&x, 0, sizeof x);
    x.out_dir = out_dir;
    x.options = options;
    x.stats = stats;
    if (stats)
        memset(stats, 0, sizeof *stats);
    pb_result r = open_inputs(&x, bake_path, err);
    if (r == PB_OK)
        r = make_dir(out_dir, err);
    if (r == PB_OK) {
        size_t subdivs = pb_sampler_subdiv_count(x.sampler);
        x.progress.file_count = subdivs * pb_sampler_variable_count(x.sampler);
        for (size_t s = 0; s < subdivs; s++)
            x.progress.face_count_total +=
                pb_sampler_quad_count(x.sampler, s) * pb_sampler_variable_count(x.sampler);
        for (size_t s = 0; r == PB_OK && s < subdivs; s++)
            r = export_subdiv(&x, s, err);
    }
    pb_sampler_close(x.sampler);
    pb_scene_destroy(x.scene);
    pb_bake_identity_free(&x.id);
    free(x.grid);
    free(x.levels);
    if (stats)
        stats->seconds = now_seconds() - t0;
    return r;
}
