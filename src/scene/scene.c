/* Scene files (include/paintbake/scene.h): read the JSON, validate it
 * (scene_json.c), then load what it names.
 *
 * Two passes, like cgltf's parse-then-validate: the JSON pass checks every
 * key and fills the structure without opening a file, so a typo is reported
 * at once and never after minutes of mesh reading; the load pass then reads
 * the meshes (checking each pose's topology against its subdiv's), builds the
 * surfaces, reads the paint images (size and channel checks, sRGB
 * linearisation) and builds their mip pyramids.  Every error of either pass
 * names the scene file and a JSON path; errors of the mesh, subdiv and image
 * code are wrapped with the path of the key that named the file, keeping
 * their own file:line in the message.
 *
 * The finished scene is immutable, so the evaluator may share it across
 * threads.  Partial scenes (a failure midway) are freed by pb_scene_destroy,
 * which therefore tolerates every field being NULL or zero.
 */
#include "scene_internal.h"
#include "scene/scene_budget.h"

#include "core/struct_size.h"
#include "core/checked.h"
#include "core/find_name.h"
#include "core/json.h"
#include "core/names.h"

#include <errno.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PB_SCENE_DEFAULT_MAX_FILE_BYTES ((size_t)64 << 20)

typedef struct load_ctx {
    const char *file;
    const pb_scene_read_options *options;
    pb_mesh_read_options
        mesh_options; /* options->mesh, warnings defaulting to options->diagnostics */
    pb_error *err;
} load_ctx;

#if defined(__GNUC__)
__attribute__((format(printf, 4, 5)))
#endif
static pb_result
lfail(const load_ctx *c, pb_result code, const char *where, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    pb_json_vfail(c->err, code, c->file, where, format, args);
    va_end(args);
    return code;
}

/* Re-files an error of another reader under the scene file and JSON path. */
static pb_result lwrap(const load_ctx *c, const pb_error *inner, const char *where)
{
    char text[PB_ERROR_FILE_SIZE + PB_ERROR_WHERE_SIZE + PB_ERROR_MESSAGE_SIZE + 32];
    pb_error_format(inner, text, sizeof text);
    return lfail(c, inner->code, where, "%s", text);
}

/* "'paint/a.png' (resolved to '/scenes/paint/a.png')", or just the first
 * when they are the same. */
static void describe_path(char *buf, size_t size, const char *written, const char *resolved)
{
    if (strcmp(written, resolved) == 0)
        snprintf(buf, size, "'%s'", written);
    else
        snprintf(buf, size, "'%s' (resolved to '%s')", written, resolved);
}

/* Checks a referenced file can be opened, so a missing file gets one clear
 * message whichever reader would have met it. */
static pb_result check_file(const load_ctx *c, const char *written, const char *resolved,
                            const char *where)
{
    FILE *f = fopen(resolved, "rb");
    if (f != NULL) {
        fclose(f);
        return PB_OK;
    }
    int e = errno;
    char desc[2 * PB_ERROR_FILE_SIZE];
    describe_path(desc, sizeof desc, written, resolved);
    /* ENOMEM: fopen's buffer, the file is fine */
    pb_result r = pb_error_set_errno(c->err, e, c->file, 0, "cannot open %s", desc);
    pb_error_set_where(c->err, "%s", where);
    return r;
}

static pb_result load_pose(const load_ctx *c, const pb_scene_subdiv *sub, pb_scene_pose *pose,
                           const char *where)
{
    pb_error inner;
    pb_error_clear(&inner);
    const pb_mesh *base = pb_subdiv_mesh(sub->subdiv);
    const double *positions = base->positions;
    pb_mesh *mesh = NULL;
    if (strcmp(pose->mesh_path, sub->mesh_path) != 0) {
        pb_result r = check_file(c, pose->mesh_file, pose->mesh_path, where);
        if (r != PB_OK)
            return r;
        char base_desc[2 * PB_ERROR_FILE_SIZE + 32];
        char subdiv_desc[2 * PB_ERROR_FILE_SIZE];
        describe_path(subdiv_desc, sizeof subdiv_desc, sub->mesh_file, sub->mesh_path);
        snprintf(base_desc, sizeof base_desc, "the subdiv's mesh %s", subdiv_desc);
        pb_mesh_read_options pose_options = c->mesh_options;
        pose_options.expect_vertex_count = base->vertex_count;
        pose_options.expect_name = base_desc;
        if (pb_mesh_read_obj(pose->mesh_path, &pose_options, &mesh, &inner) != PB_OK)
            return lwrap(c, &inner, where);
        char why[256];
        if (pb_mesh_topology_differs(base, mesh, "the subdiv's mesh", why, sizeof why)) {
            char da[2 * PB_ERROR_FILE_SIZE], db[2 * PB_ERROR_FILE_SIZE];
            describe_path(da, sizeof da, pose->mesh_file, pose->mesh_path);
            describe_path(db, sizeof db, sub->mesh_file, sub->mesh_path);
            pb_mesh_destroy(mesh);
            return lfail(c, PB_ERR_INVALID_INPUT, where,
                         "pose mesh %s does not have the topology of the subdiv's mesh %s: %s", da,
                         db, why);
        }
        if (pb_mesh_tags_differ(base, mesh) && c->options->diagnostics.warning) {
            char msg[PB_ERROR_MESSAGE_SIZE];
            snprintf(msg, sizeof msg,
                     "%s: the subdivision tags (creases, corners, holes, settings) of pose mesh "
                     "'%s' differ from the subdiv's mesh '%s'; a pose uses the subdiv's tags",
                     where, pose->mesh_file, sub->mesh_file);
            c->options->diagnostics.warning(c->options->diagnostics.user, c->file, 0, msg);
        }
        positions = mesh->positions;
    }
    pb_result r =
        pb_subdiv_create_posed(sub->subdiv, positions, base->vertex_count, &pose->subdiv, &inner);
    pb_mesh_destroy(mesh);
    return r == PB_OK ? PB_OK : lwrap(c, &inner, where);
}

/* An image's channel count against its variable's, and its size against
 * the view's so far (*vw x *vh: the view's own width and height, else the
 * first image's; 0 while neither is known, then set).  `first` is the
 * variable of the first image of the view, or SIZE_MAX for this one.  Both
 * passes call it: the probe with the header's figures, the load with the
 * decoded image's. */
static pb_result check_shape(const load_ctx *c, const pb_scene *scene, const pb_scene_view *view,
                             size_t vi, size_t first, const pb_image_info *shape, uint32_t *vw,
                             uint32_t *vh, const char *where)
{
    const pb_scene_variable *var = &scene->variables[vi];
    char desc[2 * PB_ERROR_FILE_SIZE];
    describe_path(desc, sizeof desc, view->paint_files[vi], view->paint_paths[vi]);
    uint32_t nc = shape->channels;
    if (nc != var->channels && nc != var->channels + 1)
        return lfail(c, PB_ERR_INVALID_INPUT, where,
                     "image %s has %u channel%s; variable '%s' needs %u (or %u with an alpha "
                     "mask)",
                     desc, nc, nc == 1 ? "" : "s", var->name, var->channels, var->channels + 1);
    if (first == SIZE_MAX) {
        if ((*vw != 0 && shape->width != *vw) || (*vh != 0 && shape->height != *vh))
            return lfail(c, PB_ERR_INVALID_INPUT, where,
                         "image %s is %ux%u but the view's width x height is %ux%u", desc,
                         shape->width, shape->height, *vw ? *vw : shape->width,
                         *vh ? *vh : shape->height);
        *vw = shape->width;
        *vh = shape->height;
    } else if (shape->width != *vw || shape->height != *vh) {
        return lfail(c, PB_ERR_INVALID_INPUT, where,
                     "image %s is %ux%u but paint.%s ('%s') is %ux%u: all images of a view "
                     "must have the same size",
                     desc, shape->width, shape->height, scene->variables[first].name,
                     view->paint_files[first], *vw, *vh);
    }
    return PB_OK;
}

static pb_result load_view(const load_ctx *c, const pb_scene *scene, pb_scene_view *view,
                           const char *view_where)
{
    char where[PB_ERROR_WHERE_SIZE + 160]; /* path + a name; truncated into err->where */
    size_t first = SIZE_MAX;
    int no_images = (c->options->flags & PB_SCENE_READ_NO_IMAGES) != 0;
    for (size_t vi = 0; vi < scene->variable_count; vi++) {
        if (view->paint_paths[vi] == NULL || no_images)
            continue;
        const pb_scene_variable *var = &scene->variables[vi];
        snprintf(where, sizeof where, "%s.paint.%s", view_where, var->name);
        pb_result r = check_file(c, view->paint_files[vi], view->paint_paths[vi], where);
        if (r != PB_OK)
            return r;
        pb_error inner;
        pb_error_clear(&inner);
        if (pb_image_read(view->paint_paths[vi], NULL, &view->paint[vi], &inner) != PB_OK)
            return lwrap(c, &inner, where);
        pb_image *img = view->paint[vi];
        pb_image_info shape = {img->width, img->height, img->channels};
        r = check_shape(c, scene, view, vi, first, &shape, &view->width, &view->height, where);
        if (r != PB_OK)
            return r;
        if (first == SIZE_MAX)
            first = vi;
        view->paint_has_alpha[vi] = img->channels == var->channels + 1;
        if (var->colorspace == PB_COLORSPACE_SRGB)
            pb_image_srgb_to_linear(img, var->channels);
        pb_mip_options mo;
        memset(&mo, 0, sizeof mo);
        mo.alpha = view->paint_has_alpha[vi] ? PB_MIP_ALPHA_LAST : PB_MIP_ALPHA_NONE;
        if (pb_mip_create(img, &mo, &view->paint_mips[vi], &inner) != PB_OK)
            return lwrap(c, &inner, where);
    }
    if (view->width == 0 || view->height == 0)
        return lfail(c, PB_ERR_INVALID_INPUT, view_where,
                     "width and height are required when paint images are not read");
    return PB_OK;
}

/* The JSON path of view v of pose p of subdiv s, as both passes name it. */
static void format_view_path(char *buf, size_t size, const pb_scene *scene, size_t s, size_t p,
                             size_t v)
{
    if (scene->version == 1)
        snprintf(buf, size, "subdivs[%zu].poses[%zu].views[%zu]", s, p, v);
    else
        snprintf(buf, size, "poses[%zu].views[%zu]", p, v);
}

/* One view's part of the budget: its images' headers, read and checked as
 * the load will check the decoded images (check_shape), the side of its
 * depth map, and the bytes of both into *bytes (0 for a view that paints
 * nothing). */
static pb_result probe_view(const load_ctx *c, const pb_scene *scene, const pb_scene_view *view,
                            const char *view_at, uint32_t supersample, size_t *bytes)
{
    char where[PB_ERROR_WHERE_SIZE + 160];
    size_t first = SIZE_MAX;
    uint32_t vw = view->width, vh = view->height;
    *bytes = 0;
    for (size_t vi = 0; vi < scene->variable_count; vi++) {
        if (view->paint_paths[vi] == NULL)
            continue;
        snprintf(where, sizeof where, "%s.paint.%s", view_at, scene->variables[vi].name);
        pb_result r = check_file(c, view->paint_files[vi], view->paint_paths[vi], where);
        if (r != PB_OK)
            return r;
        pb_error inner;
        pb_error_clear(&inner);
        pb_image_info info;
        if (pb_image_read_info(view->paint_paths[vi], NULL, &info, &inner) != PB_OK)
            return lwrap(c, &inner, where);
        r = check_shape(c, scene, view, vi, first, &info, &vw, &vh, where);
        if (r != PB_OK)
            return r;
        *bytes += pb_scene_paint_image_bytes(info.width, info.height, info.channels);
        if (first != SIZE_MAX)
            continue;
        first = vi;
        uint64_t dw = (uint64_t)vw * supersample, dh = (uint64_t)vh * supersample;
        if (dw > PB_SCENE_MAX_DEPTH_SIDE || dh > PB_SCENE_MAX_DEPTH_SIDE) {
            char desc[2 * PB_ERROR_FILE_SIZE];
            describe_path(desc, sizeof desc, view->paint_files[vi], view->paint_paths[vi]);
            return lfail(c, PB_ERR_LIMIT, where,
                         "image %s is %ux%u: the depth map of its view would be %llux%llu "
                         "(supersampled %ux), over the side limit of %u",
                         desc, vw, vh, (unsigned long long)dw, (unsigned long long)dh, supersample,
                         PB_SCENE_MAX_DEPTH_SIDE);
        }
    }
    if (first != SIZE_MAX)
        *bytes += pb_scene_depth_map_bytes(vw, vh, supersample);
    return PB_OK;
}

/* The first pass over the paint, before load_scene decodes a pixel: every
 * image's header and the budget (scene_budget.c).  The view at which the
 * sum passes the budget is the one named. */
static pb_result probe_paint(const load_ctx *c, const pb_scene *scene)
{
    const pb_scene_read_options *o = c->options;
    uint32_t supersample =
        o->depth_supersample ? o->depth_supersample : PB_SCENE_DEFAULT_DEPTH_SUPERSAMPLE;
    if (supersample > 8)
        return pb_error_set(c->err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_scene_read: depth_supersample %u is out of range 1..8",
                            supersample);
    size_t budget = o->paint_memory ? o->paint_memory : pb_scene_default_paint_memory();
    size_t total = 0, views = 0, over_bytes = 0;
    char over_at[PB_ERROR_WHERE_SIZE] = "";
    char where[PB_ERROR_WHERE_SIZE];
    for (size_t s = 0; s < scene->subdiv_count; s++)
        for (size_t p = 0; p < scene->subdivs[s].pose_count; p++) {
            const pb_scene_pose *pose = &scene->subdivs[s].poses[p];
            for (size_t v = 0; v < pose->view_count; v++) {
                if (pose->views[v].paint_owner)
                    continue;
                format_view_path(where, sizeof where, scene, s, p, v);
                size_t bytes;
                pb_result r = probe_view(c, scene, &pose->views[v], where, supersample, &bytes);
                if (r != PB_OK)
                    return r;
                if (bytes == 0)
                    continue;
                views++;
                total = total > SIZE_MAX - bytes ? SIZE_MAX : total + bytes;
                if (total > budget && over_at[0] == '\0') {
                    snprintf(over_at, sizeof over_at, "%s", where);
                    over_bytes = bytes;
                }
            }
        }
    if (total <= budget)
        return PB_OK;
    char need[32], cap[32], one[48] = "", part[96] = "";
    if (views > 1)
        snprintf(part, sizeof part, " for %zu views (this one's %s takes it past the budget)",
                 views, pb_scene_format_bytes(over_bytes, one, sizeof one));
    return lfail(c, PB_ERR_LIMIT, over_at,
                 "paint needs %s%s, over the paint memory budget of %s (--paint-memory%s)",
                 pb_scene_format_bytes(total, need, sizeof need), part,
                 pb_scene_format_bytes(budget, cap, sizeof cap),
                 o->paint_memory ? "" : ", default half the physical memory");
}

static pb_result load_scene(const load_ctx *c, pb_scene *scene)
{
    char where[PB_ERROR_WHERE_SIZE];
    for (size_t s = 0; s < scene->subdiv_count; s++) {
        pb_scene_subdiv *sub = &scene->subdivs[s];
        snprintf(where, sizeof where, "subdivs[%zu].mesh", s);
        pb_result r = check_file(c, sub->mesh_file, sub->mesh_path, where);
        if (r != PB_OK)
            return r;
        pb_error inner;
        pb_error_clear(&inner);
        pb_mesh *mesh = NULL;
        if (pb_mesh_read_obj(sub->mesh_path, &c->mesh_options, &mesh, &inner) != PB_OK)
            return lwrap(c, &inner, where);
        r = pb_subdiv_create(mesh, &sub->subdiv, &inner);
        pb_mesh_destroy(mesh);
        if (r != PB_OK)
            return lwrap(c, &inner, where);
        for (size_t p = 0; p < sub->pose_count; p++) {
            pb_scene_pose *pose = &sub->poses[p];
            if (scene->version == 1)
                snprintf(where, sizeof where, "subdivs[%zu].poses[%zu].mesh", s, p);
            else if (strcmp(pose->mesh_path, sub->mesh_path) != 0)
                snprintf(where, sizeof where, "poses[%zu].meshes.%s", p, sub->name);
            r = load_pose(c, sub, pose, where);
            if (r != PB_OK)
                return r;
            for (size_t v = 0; v < pose->view_count; v++) {
                pb_scene_view *view = &pose->views[v];
                if (view->paint_owner) { /* loaded with its owner, an earlier subdiv's */
                    view->width = view->paint_owner->width;
                    view->height = view->paint_owner->height;
                    continue;
                }
                format_view_path(where, sizeof where, scene, s, p, v);
                r = load_view(c, scene, view, where);
                if (r != PB_OK)
                    return r;
            }
        }
    }
    return PB_OK;
}

pb_result pb_scene_read(const char *path, const pb_scene_read_options *options,
                        pb_scene **out_scene, pb_error *err)
{
    if (out_scene)
        *out_scene = NULL;
    if (path == NULL || out_scene == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "NULL argument");
    if (PB_CHECK_OPTIONS(options, pb_scene_read_options, err) != PB_OK)
        return PB_ERR_INVALID_ARGUMENT;
    pb_scene_read_options defaults;
    memset(&defaults, 0, sizeof defaults);
    if (options == NULL)
        options = &defaults;
    size_t max_bytes =
        options->max_file_bytes ? options->max_file_bytes : PB_SCENE_DEFAULT_MAX_FILE_BYTES;
    char *text = NULL;
    size_t size = 0;
    pb_result r = pb_json_read_file(path, "the scene file", max_bytes, &text, &size, err);
    if (r != PB_OK)
        return r;

    pb_scene *scene = calloc(1, sizeof *scene);
    const char *slash = strrchr(path, '/');
    size_t dir_len = slash ? (size_t)(slash - path) + 1 : 0;
    char *dir = malloc(dir_len + 1);
    size_t path_len = strlen(path);
    if (scene)
        scene->path = malloc(path_len + 1);
    if (scene == NULL || dir == NULL || scene->path == NULL) {
        free(text);
        free(dir);
        pb_scene_destroy(scene);
        return pb_error_set(err, PB_ERR_NO_MEMORY, path, 0, "out of memory");
    }
    memcpy(scene->path, path, path_len + 1);
    memcpy(dir, path, dir_len);
    dir[dir_len] = '\0';

    r = pb_scene_parse_json(path, text, size, dir, scene, err);
    free(text);
    free(dir);
    if (r == PB_OK) {
        load_ctx c = {path, options, options->mesh, err};
        if (c.mesh_options.diagnostics.warning == NULL)
            c.mesh_options.diagnostics = options->diagnostics;
        if ((options->flags & PB_SCENE_READ_NO_IMAGES) == 0)
            r = probe_paint(&c, scene);
        if (r == PB_OK)
            r = load_scene(&c, scene);
    }
    if (r == PB_OK)
        r = pb_scene_build_asset_views(scene, err);
    if (r != PB_OK) {
        pb_scene_destroy(scene);
        return r;
    }
    *out_scene = scene;
    return PB_OK;
}

void pb_scene_destroy_view(pb_scene_view *view, size_t variable_count)
{
    if (view->paint_owner) {
        free(view->name);
        return;
    }
    for (size_t i = 0; i < variable_count; i++) {
        if (view->paint)
            pb_image_destroy(view->paint[i]);
        if (view->paint_mips)
            pb_mip_destroy(view->paint_mips[i]);
        if (view->paint_files)
            free(view->paint_files[i]);
        if (view->paint_paths)
            free(view->paint_paths[i]);
    }
    free(view->paint);
    free(view->paint_mips);
    free(view->paint_has_alpha);
    free(view->paint_files);
    free(view->paint_paths);
    free(view->name);
}

void pb_scene_destroy(pb_scene *scene)
{
    if (scene == NULL)
        return;
    pb_scene_free_asset_views(scene);
    for (size_t s = 0; s < scene->subdiv_count; s++) {
        pb_scene_subdiv *sub = &scene->subdivs[s];
        for (size_t p = 0; p < sub->pose_count; p++) {
            pb_scene_pose *pose = &sub->poses[p];
            for (size_t v = 0; v < pose->view_count; v++)
                pb_scene_destroy_view(&pose->views[v], scene->variable_count);
            free(pose->views);
            pb_subdiv_destroy(pose->subdiv);
            free(pose->name);
            free(pose->mesh_file);
            free(pose->mesh_path);
        }
        free(sub->poses);
        pb_subdiv_destroy(sub->subdiv);
        free(sub->name);
        free(sub->mesh_file);
        free(sub->mesh_path);
    }
    free(scene->subdivs);
    for (size_t i = 0; i < scene->variable_count; i++)
        free(scene->variables[i].name);
    free(scene->variables);
    free(scene->path);
    free(scene);
}

pb_result pb_scene_find_variable(const pb_scene *scene, const char *name, size_t *out_index,
                                 pb_error *err)
{
    if (!scene)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_scene_find_variable: NULL argument");
    return pb_find_name("pb_scene_find_variable", scene->variables, scene->variable_count,
                        sizeof(pb_scene_variable), offsetof(pb_scene_variable, name), "variable",
                        "scene", NULL, name, out_index, err);
}

pb_result pb_scene_find_subdiv(const pb_scene *scene, const char *name, size_t *out_index,
                               pb_error *err)
{
    if (!scene)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0,
                            "pb_scene_find_subdiv: NULL argument");
    return pb_find_name("pb_scene_find_subdiv", scene->subdivs, scene->subdiv_count,
                        sizeof(pb_scene_subdiv), offsetof(pb_scene_subdiv, name), "subdiv", "scene",
                        NULL, name, out_index, err);
}

size_t pb_scene_view_pair_count(const pb_scene *scene, size_t subdiv_index)
{
    if (subdiv_index >= scene->subdiv_count)
        return 0;
    size_t n = 0;
    const pb_scene_subdiv *s = &scene->subdivs[subdiv_index];
    for (size_t p = 0; p < s->pose_count; p++)
        n += s->poses[p].view_count;
    return n;
}
