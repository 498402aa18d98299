/* pb_bake_status_check: whether a bake matches a scene, and what an
 * incremental bake would redo, without shading anything.
 *
 * Design.  The status is the incremental bake's own decision, stopped
 * before it reads or shades: the same plan (plan.c: the input hashes, then
 * the resolution probe and the footprints, which need neither depth maps
 * nor shading), built with the options the bake recorded, so every quad's
 * K and hash are what `bake --incremental` would compute, and the same
 * per-quad rule (pb_bake_count_reusable, reuse.c).  Only the description of
 * what changed is this file's: the manifest read strictly gives the bake's
 * identity (settings hash, variable names, mesh hashes, options), read
 * leniently its pairs' hashes and tiles, and each is compared with the
 * plan's.  Pairs are matched by pose and view names, so a view added to a
 * pose is named as added instead of shifting every later pair.  A view
 * that the subdivs of an asset share (a version-2 scene) is listed once:
 * its paint is the same image for all of them. */
#define _GNU_SOURCE
#include "bake/run.h"

#include "core/checked.h"
#include "core/struct_size.h"

#include <string.h>

struct pb_bake_status_storage {
    char **strings;
    size_t string_count, string_capacity, change_capacity;
    int shared_views; /* a version-2 scene: the subdivs share each view's paint */
};

/* A copy of `s` owned by the status; NULL for NULL, or when out of memory
 * (*failed set). */
static const char *keep_string(pb_bake_status *st, const char *s, int *failed)
{
    struct pb_bake_status_storage *m = st->storage;
    if (!s)
        return NULL;
    if (m->string_count == m->string_capacity) {
        size_t cap = m->string_capacity ? 2 * m->string_capacity : 16;
        char **grown = pb_realloc_array(m->strings, cap, sizeof *grown);
        if (!grown) {
            *failed = 1;
            return NULL;
        }
        m->strings = grown;
        m->string_capacity = cap;
    }
    char *copy = strdup(s);
    if (!copy)
        *failed = 1;
    else
        m->strings[m->string_count++] = copy;
    return copy;
}

static int same_name(const char *a, const char *b)
{
    return (!a && !b) || (a && b && strcmp(a, b) == 0);
}

/* Appends change `c` (its names copied), unless the same change of a view
 * is listed already (an asset's view, seen from another subdiv). */
static pb_result add_change(pb_bake_status *st, pb_bake_change c, pb_error *err)
{
    const int of_view = c.kind >= PB_BAKE_CHANGE_VIEW_ADDED && st->storage->shared_views;
    for (size_t i = 0; of_view && i < st->change_count; i++) {
        pb_bake_change *o = &st->changes[i];
        if (o->kind == c.kind && same_name(o->pose, c.pose) && same_name(o->view, c.view) &&
            same_name(o->variable, c.variable)) {
            o->tiles = o->tiles > c.tiles ? o->tiles : c.tiles;
            return PB_OK;
        }
    }
    struct pb_bake_status_storage *m = st->storage;
    if (st->change_count == m->change_capacity) {
        size_t cap = m->change_capacity ? 2 * m->change_capacity : 8;
        pb_bake_change *grown = pb_realloc_array(st->changes, cap, sizeof *grown);
        if (!grown)
            return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake status: out of memory");
        st->changes = grown;
        m->change_capacity = cap;
    }
    int failed = 0;
    c.subdiv = keep_string(st, c.subdiv, &failed);
    c.pose = keep_string(st, c.pose, &failed);
    c.view = keep_string(st, c.view, &failed);
    c.variable = keep_string(st, c.variable, &failed);
    c.file = keep_string(st, c.file, &failed);
    if (failed)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake status: out of memory");
    st->changes[st->change_count++] = c;
    return PB_OK;
}

static pb_bake_change change_of(pb_bake_change_kind kind)
{
    pb_bake_change c;
    memset(&c, 0, sizeof c);
    c.kind = kind;
    return c;
}

/* The index of the variable named `name` in the bake, or SIZE_MAX. */
static size_t old_variable(const pb_manifest *ident, const char *name)
{
    for (size_t v = 0; v < ident->variable_count; v++)
        if (ident->variables[v].name && strcmp(ident->variables[v].name, name) == 0)
            return v;
    return SIZE_MAX;
}

/* Settings and variables; *same_variables: the two lists are equal. */
static pb_result compare_settings(pb_bake_status *st, const bake_plan *b, const pb_manifest *ident,
                                  int *same_variables, pb_error *err)
{
    const pb_scene *scene = b->scene;
    pb_result r = PB_OK;
    *same_variables = ident->variable_count == scene->variable_count;
    for (size_t v = 0; v < scene->variable_count && r == PB_OK; v++) {
        size_t o = old_variable(ident, scene->variables[v].name);
        *same_variables &= o == v;
        if (o == SIZE_MAX) {
            pb_bake_change c = change_of(PB_BAKE_CHANGE_VARIABLE_ADDED);
            c.variable = scene->variables[v].name;
            r = add_change(st, c, err);
        }
    }
    for (size_t v = 0; v < ident->variable_count && r == PB_OK; v++) {
        size_t n = SIZE_MAX;
        if (pb_scene_find_variable(scene, ident->variables[v].name, &n, NULL) != PB_OK) {
            pb_bake_change c = change_of(PB_BAKE_CHANGE_VARIABLE_REMOVED);
            c.variable = ident->variables[v].name;
            r = add_change(st, c, err);
        }
    }
    char hex[17];
    pb_bake_hash_hex(b->settings_hash, hex);
    if (r == PB_OK && *same_variables && strcmp(hex, ident->settings_hash) != 0)
        r = add_change(st, change_of(PB_BAKE_CHANGE_SETTINGS), err);
    return r;
}

/* The old pair of pose `pose`, view `view` (by names; by position when the
 * manifest names none), or NULL. */
static const pb_manifest_pair *old_pair(const pb_manifest_subdiv *os, size_t index,
                                        const char *pose, const char *view)
{
    for (size_t i = 0; i < os->pair_count; i++)
        if (os->pairs[i].pose && os->pairs[i].view && strcmp(os->pairs[i].pose, pose) == 0 &&
            strcmp(os->pairs[i].view, view) == 0)
            return &os->pairs[i];
    if (index < os->pair_count && !os->pairs[index].pose)
        return &os->pairs[index];
    return NULL;
}

/* What changed in one pair of a subdiv found in both. */
static pb_result compare_pair(pb_bake_status *st, const bake_plan *b, const bake_subdiv *bs,
                              size_t pair, const pb_manifest *ident, const pb_manifest_pair *was,
                              int same_variables, pb_bake_change c, pb_error *err)
{
    if (same_variables && was->hash == bs->pair_hashes[pair])
        return PB_OK;
    const int tiles_match = was->has_tiles && was->tile_size == PB_BAKE_TILE &&
                            was->tile_cols == bs->tile_cols[pair] &&
                            was->tile_rows == bs->tile_rows[pair];
    if (same_variables && (!tiles_match || was->geometry_hash != bs->pair_geometry[pair])) {
        c.kind = PB_BAKE_CHANGE_VIEW_GEOMETRY;
        return add_change(st, c, err);
    }
    if (!tiles_match)
        return PB_OK; /* the variables changed (listed): the geometry hash, which
                       * holds every variable, cannot tell more */
    const size_t n = (size_t)bs->tile_cols[pair] * bs->tile_rows[pair];
    for (size_t v = 0; v < b->var_count; v++) {
        const size_t o = old_variable(ident, b->scene->variables[v].name);
        const uint64_t *now = bs->tile_hashes[pair * b->var_count + v];
        const uint64_t *then = o < ident->variable_count ? was->tiles[o] : NULL;
        if (!now || !then)
            continue; /* an image added or removed is a geometry change */
        size_t changed = 0;
        for (size_t t = 0; t < n; t++)
            changed += now[t] != then[t];
        if (changed) {
            c.kind = PB_BAKE_CHANGE_PAINT;
            c.variable = b->scene->variables[v].name;
            c.tiles = changed;
            c.tile_count = n;
            pb_result r = add_change(st, c, err);
            if (r != PB_OK)
                return r;
        }
    }
    return PB_OK;
}

/* The pose-view pairs of a subdiv found in both: added, removed, changed. */
static pb_result compare_views(pb_bake_status *st, const bake_plan *b, const bake_subdiv *bs,
                               const pb_manifest *ident, const pb_manifest_subdiv *os,
                               int same_variables, pb_error *err)
{
    const pb_scene_subdiv *sd = bs->sd;
    pb_result r = PB_OK;
    size_t pair = 0;
    for (size_t p = 0; p < sd->pose_count; p++)
        for (size_t v = 0; v < sd->poses[p].view_count && r == PB_OK; v++, pair++) {
            pb_bake_change c = change_of(PB_BAKE_CHANGE_VIEW_ADDED);
            c.subdiv = sd->name;
            c.pose = sd->poses[p].name;
            c.view = sd->poses[p].views[v].name;
            const pb_manifest_pair *was = old_pair(os, pair, c.pose, c.view);
            r = was ? compare_pair(st, b, bs, pair, ident, was, same_variables, c, err)
                    : add_change(st, c, err);
        }
    for (size_t i = 0; i < os->pair_count && r == PB_OK; i++) {
        const pb_manifest_pair *was = &os->pairs[i];
        int found = !was->pose || !was->view;
        for (size_t p = 0; p < sd->pose_count && !found; p++)
            for (size_t v = 0; v < sd->poses[p].view_count && !found; v++)
                found = strcmp(sd->poses[p].name, was->pose) == 0 &&
                        strcmp(sd->poses[p].views[v].name, was->view) == 0;
        if (!found) {
            pb_bake_change c = change_of(PB_BAKE_CHANGE_VIEW_REMOVED);
            c.subdiv = sd->name;
            c.pose = was->pose;
            c.view = was->view;
            r = add_change(st, c, err);
        }
    }
    return r;
}

/* Subdivs added and removed, meshes, then the views of each subdiv. */
static pb_result compare_inputs(pb_bake_status *st, const bake_plan *b, const pb_manifest *ident,
                                const pb_manifest *old, pb_error *err)
{
    int same_variables = 0;
    pb_result r = compare_settings(st, b, ident, &same_variables, err);
    for (size_t s = 0; s < b->sub_count && r == PB_OK; s++)
        if (!pb_manifest_find_subdiv(ident, b->subs[s].sd->name)) {
            pb_bake_change c = change_of(PB_BAKE_CHANGE_SUBDIV_ADDED);
            c.subdiv = b->subs[s].sd->name;
            r = add_change(st, c, err);
        }
    for (size_t s = 0; s < ident->subdiv_count && r == PB_OK; s++) {
        size_t n = 0;
        if (pb_scene_find_subdiv(b->scene, ident->subdivs[s].name, &n, NULL) != PB_OK) {
            pb_bake_change c = change_of(PB_BAKE_CHANGE_SUBDIV_REMOVED);
            c.subdiv = ident->subdivs[s].name;
            r = add_change(st, c, err);
        }
    }
    for (size_t s = 0; s < b->sub_count && r == PB_OK; s++) {
        const bake_subdiv *bs = &b->subs[s];
        const pb_manifest_subdiv *is = pb_manifest_find_subdiv(ident, bs->sd->name);
        char hex[17];
        pb_bake_hash_hex(bs->mesh_hash, hex);
        if (is && (!is->mesh_hash || strcmp(hex, is->mesh_hash) != 0)) {
            pb_bake_change c = change_of(PB_BAKE_CHANGE_MESH);
            c.subdiv = bs->sd->name;
            c.file = bs->sd->mesh_file;
            r = add_change(st, c, err);
        }
    }
    for (size_t s = 0; s < b->sub_count && r == PB_OK; s++) {
        const pb_manifest_subdiv *os = pb_manifest_find_subdiv(old, b->subs[s].sd->name);
        if (os)
            r = compare_views(st, b, &b->subs[s], ident, os, same_variables, err);
    }
    return r;
}

/* The options the bake recorded, as pb_bake_run resolves them. */
static pb_result recorded_options(const pb_scene *scene, const pb_manifest *ident,
                                  unsigned thread_count, pb_bake_options *o, pb_error *err)
{
    pb_bake_options in;
    memset(&in, 0, sizeof in);
    in.sample = ident->vertices ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
    in.layout = ident->perquad ? PB_BAKE_LAYOUT_PERQUAD : PB_BAKE_LAYOUT_ATLAS;
    in.data = ident->data;
    in.max_resolution = ident->max_resolution;
    in.probe_rate = ident->probe_rate;
    in.thread_count = thread_count;
    return pb_bake_resolve_options(scene, &in, o, err);
}

static int images_loaded(const pb_scene *scene)
{
    for (size_t s = 0; s < scene->subdiv_count; s++)
        for (size_t p = 0; p < scene->subdivs[s].pose_count; p++)
            for (size_t v = 0; v < scene->subdivs[s].poses[p].view_count; v++) {
                const pb_scene_view *view = &scene->subdivs[s].poses[p].views[v];
                for (size_t i = 0; view->paint_paths && i < scene->variable_count; i++)
                    if (view->paint_paths[i] && (!view->paint || !view->paint[i]))
                        return 0;
            }
    return 1;
}

pb_result pb_bake_status_check(const pb_scene *scene, const char *bake_dir,
                               const pb_bake_status_options *options, pb_bake_status *out,
                               pb_error *err)
{
    pb_error_clear(err);
    if (!out)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_bake_status_check: NULL status");
    memset(out, 0, sizeof *out);
    if (!scene || !bake_dir || !bake_dir[0])
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_bake_status_check: NULL scene or empty bake directory");
    if (PB_CHECK_OPTIONS(options, pb_bake_status_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    if (!images_loaded(scene))
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, scene->path, 0,
                            "bake status: the scene was read without its paint images");
    if (!(out->storage = calloc(1, sizeof *out->storage)))
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake status: out of memory");
    out->storage->shared_views = scene->version >= 2;
    char *path = pb_bake_format("%s/manifest.json", bake_dir);
    pb_manifest *ident = NULL, *old = NULL;
    bake_plan *plan = NULL;
    pb_bake_options o;
    pb_result r =
        path ? PB_OK : pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake status: out of memory");
    if (r == PB_OK)
        r = pb_manifest_read(path, 0, &ident, err);
    if (r == PB_OK)
        r = pb_manifest_read(path, PB_MANIFEST_LENIENT, &old, err);
    if (r == PB_OK)
        r = recorded_options(scene, ident, options ? options->thread_count : 0, &o, err);
    if (r == PB_OK)
        r = pb_bake_plan_create(scene, &o, &plan, err);
    if (r == PB_OK)
        r = compare_inputs(out, plan, ident, old, err);
    const int count = r == PB_OK && !(options && (options->flags & PB_BAKE_STATUS_INPUTS_ONLY));
    if (count)
        r = pb_bake_plan_rates(plan, NULL, NULL, 0.1, err);
    if (r == PB_OK) {
        out->quad_count = plan->work_count;
        out->quads_counted = count;
        out->quads_to_shade = count ? plan->work_count - pb_bake_count_reusable(plan, old) : 0;
        out->up_to_date = out->change_count == 0 && out->quads_to_shade == 0;
    }
    pb_bake_plan_destroy(plan);
    pb_manifest_destroy(old);
    pb_manifest_destroy(ident);
    free(path);
    if (r != PB_OK)
        pb_bake_status_free(out);
    return r;
}

pb_result pb_bake_recorded_scene(const char *bake_dir, char **out_path, pb_error *err)
{
    pb_error_clear(err);
    if (!out_path)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_bake_recorded_scene: NULL out_path");
    *out_path = NULL;
    char *path = bake_dir ? pb_bake_format("%s/manifest.json", bake_dir) : NULL;
    if (!path)
        return pb_error_set(err, bake_dir ? PB_ERR_NO_MEMORY : PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_bake_recorded_scene: %s",
                            bake_dir ? "out of memory" : "NULL bake directory");
    pb_manifest *ident = NULL;
    pb_result r = pb_manifest_read(path, 0, &ident, err);
    free(path);
    if (r == PB_OK && ident->scene && ident->scene[0]) {
        *out_path = ident->scene;
        ident->scene = NULL; /* taken over (manifest.h) */
    }
    pb_manifest_destroy(ident);
    return r;
}

void pb_bake_status_free(pb_bake_status *st)
{
    if (!st)
        return;
    for (size_t i = 0; st->storage && i < st->storage->string_count; i++)
        free(st->storage->strings[i]);
    if (st->storage)
        free(st->storage->strings);
    free(st->storage);
    free(st->changes);
    memset(st, 0, sizeof *st);
}
