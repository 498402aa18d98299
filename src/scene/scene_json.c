/* The JSON pass of the scene reader: parse with cJSON, then walk the tree
 * once, validating every key against the format (docs/scene-format.md) and
 * filling the pb_scene structure, before any mesh or image is opened.
 *
 * The walker is a core/json.h cursor: it keeps the JSON path of the value
 * it is looking at, so every error names the scene file and the exact path
 * ("subdivs[0].poses[1].views[3].camera.fov_y_deg") without threading
 * strings through the calls.  Objects are checked for unknown and duplicate
 * keys (cJSON keeps duplicates; we reject them) before their members are
 * read.  Strictness is the point: a typo in a key is an error, not a silently
 * ignored setting.
 */
#include "scene/name_set.h"
#include "scene_json_internal.h"

#include "core/checked.h"
#include "core/json.h"

#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { PB_SCENE_MAX_NAME = 128, PB_SCENE_MAX_IMAGE_SIZE = 65536 };

pb_result pb_scene_json_no_memory(jctx *c)
{
    return pb_json_fail(&c->j, PB_ERR_NO_MEMORY, "out of memory");
}

static const cJSON *member(const cJSON *obj, const char *key)
{
    return cJSON_GetObjectItemCaseSensitive(obj, key);
}

static pb_result missing(jctx *c, const char *key)
{
    return pb_json_fail_at(&c->j, key, PB_ERR_INVALID_INPUT, "required key is missing");
}

/* An integer member in [lo, hi]; *out keeps its value when absent. */
static pb_result get_uint(jctx *c, const cJSON *obj, const char *key, int required, uint32_t lo,
                          uint32_t hi, uint32_t *out, int *present)
{
    int64_t value = 0;
    int here = 0;
    pb_result r = pb_json_int(&c->j, obj, key, required, lo, hi, &value, &here);
    if (present)
        *present = here;
    if (r == PB_OK && here)
        *out = (uint32_t)value;
    return r;
}

/* Names are used on command lines and in file names of baked textures:
 * 1..128 characters from [A-Za-z0-9_.-], not starting with '.' or '-'. */
pb_result pb_scene_json_name(jctx *c, const cJSON *obj, char **out)
{
    const char *s;
    pb_result r = pb_json_string(&c->j, obj, "name", 1, &s);
    if (r != PB_OK)
        return r;
    size_t n = strlen(s);
    if (n == 0 || n > PB_SCENE_MAX_NAME)
        return pb_json_fail_at(&c->j, "name", PB_ERR_INVALID_INPUT, "must have 1 to %d characters",
                               PB_SCENE_MAX_NAME);
    for (size_t i = 0; i < n; i++) {
        char ch = s[i];
        int ok = (ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') ||
                 ch == '_' || ((ch == '.' || ch == '-') && i > 0);
        if (!ok)
            return pb_json_fail_at(
                &c->j, "name", PB_ERR_INVALID_INPUT,
                "'%s': names use only letters, digits, '_', '.' and '-' (not first)", s);
    }
    *out = pb_json_strdup(s);
    return *out ? PB_OK : pb_scene_json_no_memory(c);
}

/* A file path member: stored as written and resolved. */
pb_result pb_scene_json_path(jctx *c, const cJSON *obj, const char *key, int required,
                             char **out_written, char **out_resolved)
{
    const char *s;
    pb_result r = pb_json_string(&c->j, obj, key, required, &s);
    if (r != PB_OK || s == NULL)
        return r;
    if (s[0] == '\0')
        return pb_json_fail_at(&c->j, key, PB_ERR_INVALID_INPUT, "must not be empty");
    *out_written = pb_json_strdup(s);
    *out_resolved = pb_scene_resolve_path(c->base_dir, s);
    return *out_written && *out_resolved ? PB_OK : pb_scene_json_no_memory(c);
}

char *pb_scene_resolve_path(const char *base_dir, const char *written)
{
    size_t a = written[0] == '/' ? 0 : strlen(base_dir);
    size_t b = strlen(written);
    char *s = malloc(a + b + 1);
    if (s == NULL)
        return NULL;
    memcpy(s, base_dir, a);
    memcpy(s + a, written, b + 1);
    return s;
}

/* Walks the array member `key` of `obj` (required; at least `min_count`
 * elements): allocates *out_elements (count x elem_size, zeroed), parses each
 * element with `fn` under the path key[i], and rejects a name used twice.
 * Every element struct starts with its `char *name` (pb_scene_variable,
 * _subdiv, _pose, _view all do).  *out_count counts the elements begun, so a
 * failure leaves a destroyable prefix. */
pb_result pb_scene_json_named_array(jctx *c, const cJSON *obj, const char *key, size_t min_count,
                                    const char *what, const char *scope, size_t elem_size,
                                    void **out_elements, size_t *out_count, element_fn fn,
                                    const void *user)
{
    const cJSON *arr;
    pb_result r = pb_json_array(&c->j, obj, key, 1, &arr, NULL);
    if (r != PB_OK)
        return r;
    size_t n = (size_t)cJSON_GetArraySize(arr);
    if (n < min_count)
        return pb_json_fail_at(&c->j, key, PB_ERR_INVALID_INPUT, "must have at least one %s", what);
    char *elements = pb_calloc_array(n, elem_size);
    *out_elements = elements;
    if (elements == NULL)
        return pb_scene_json_no_memory(c);
    pb_name_set seen;
    if (!pb_name_set_init(&seen, n))
        return pb_scene_json_no_memory(c);
    size_t old = pb_json_push_key(&c->j, key);
    size_t i = 0, j = 0;
    for (const cJSON *e = arr->child; e != NULL && r == PB_OK; e = e->next, i++) {
        size_t o2 = pb_json_push_index(&c->j, i);
        *out_count = i + 1;
        r = fn(c, e, elements + i * elem_size, user);
        const char *name = r == PB_OK ? *(char *const *)(elements + i * elem_size) : NULL;
        if (r == PB_OK && !pb_name_set_add(&seen, name, i, &j))
            r = pb_json_fail_at(&c->j, "name", PB_ERR_INVALID_INPUT,
                                "duplicate %s name '%s'%s (also %s[%zu])", what, name, scope, key,
                                j);
        pb_json_pop(&c->j, o2);
    }
    pb_json_pop(&c->j, old);
    pb_name_set_free(&seen);
    return r;
}

/* ---- variables ----------------------------------------------------------- */

static pb_result parse_variable(jctx *c, const cJSON *v, void *element, const void *user)
{
    (void)user;
    pb_scene_variable *var = element;
    static const char *const keys[] = {"name", "channels", "default", "colorspace", NULL};
    pb_result r = pb_json_check_object(&c->j, v, keys);
    if (r == PB_OK)
        r = pb_scene_json_name(c, v, &var->name);
    if (r == PB_OK)
        r = get_uint(c, v, "channels", 1, 1, PB_SCENE_MAX_CHANNELS, &var->channels, NULL);
    if (r == PB_OK)
        r = pb_json_finites(&c->j, v, "default", 0, var->channels, var->default_value, NULL);
    const char *cs = NULL;
    if (r == PB_OK)
        r = pb_json_string(&c->j, v, "colorspace", 0, &cs);
    if (r == PB_OK && cs != NULL) {
        if (strcmp(cs, "linear") == 0)
            var->colorspace = PB_COLORSPACE_LINEAR;
        else if (strcmp(cs, "srgb") == 0)
            var->colorspace = PB_COLORSPACE_SRGB;
        else
            r = pb_json_fail_at(&c->j, "colorspace", PB_ERR_INVALID_INPUT,
                                "must be \"linear\" or \"srgb\", got \"%s\"", cs);
    }
    return r;
}

/* ---- cameras ------------------------------------------------------------- */

/* An optional positive length; 0 when absent. */
static pb_result lens_length(jctx *c, const cJSON *v, const char *key, double *out)
{
    int present = 0;
    *out = 0.0;
    pb_result r = pb_json_finite(&c->j, v, key, 0, out, &present);
    if (r == PB_OK && present && !(*out > 0.0))
        r = pb_json_fail_at(&c->j, key, PB_ERR_INVALID_INPUT, "must be > 0, got %.17g", *out);
    return r;
}

/* Keys of one intrinsics form that the other form must not give. */
static pb_result refuse_keys(jctx *c, const cJSON *v, const char *const *keys, const char *who)
{
    for (const char *const *k = keys; *k; k++)
        if (member(v, *k))
            return pb_json_fail_at(&c->j, *k, PB_ERR_INVALID_INPUT, "only %s has %s", who, *k);
    return PB_OK;
}

static const char *const film_back_keys[] = {"horizontal_aperture_mm", "vertical_aperture_mm",
                                             "horizontal_aperture_offset_mm",
                                             "vertical_aperture_offset_mm", NULL};

/* The perspective intrinsics: fov_y_deg, or a film back (focal_length_mm
 * and its apertures, docs/scene-format.md). */
static pb_result parse_perspective(jctx *c, const cJSON *v, pb_camera_lens *lens, double *param)
{
    static const char *const ortho_keys[] = {"ortho_height", "ortho_width", NULL};
    pb_result r = refuse_keys(c, v, ortho_keys, "an orthographic camera");
    if (r != PB_OK)
        return r;
    if (!member(v, "focal_length_mm")) {
        r = refuse_keys(c, v, film_back_keys, "a film-back camera (with focal_length_mm)");
        if (r == PB_OK)
            r = pb_json_finite(&c->j, v, "fov_y_deg", 1, param, NULL);
        if (r == PB_OK && !(*param > 0.0 && *param < 180.0))
            r = pb_json_fail_at(&c->j, "fov_y_deg", PB_ERR_INVALID_INPUT,
                                "must be in (0,180), got %.17g", *param);
        return r;
    }
    if (member(v, "fov_y_deg"))
        return pb_json_fail_at(&c->j, "fov_y_deg", PB_ERR_INVALID_INPUT,
                               "cannot be combined with focal_length_mm");
    lens->model = PB_LENS_FILM_BACK;
    *param = 60.0; /* the placement's; pb_camera_set_lens replaces it */
    r = lens_length(c, v, "focal_length_mm", &lens->focal_length_mm);
    if (r == PB_OK)
        r = lens_length(c, v, "horizontal_aperture_mm", &lens->horizontal_aperture_mm);
    if (r == PB_OK)
        r = lens_length(c, v, "vertical_aperture_mm", &lens->vertical_aperture_mm);
    if (r == PB_OK)
        r = pb_json_finite(&c->j, v, "horizontal_aperture_offset_mm", 0,
                           &lens->horizontal_aperture_offset_mm, NULL);
    if (r == PB_OK)
        r = pb_json_finite(&c->j, v, "vertical_aperture_offset_mm", 0,
                           &lens->vertical_aperture_offset_mm, NULL);
    return r;
}

/* The orthographic intrinsics: ortho_height and/or ortho_width. */
static pb_result parse_orthographic(jctx *c, const cJSON *v, pb_camera_lens *lens, double *param)
{
    static const char *const perspective_keys[] = {"fov_y_deg", "focal_length_mm", NULL};
    pb_result r = refuse_keys(c, v, perspective_keys, "a perspective camera");
    if (r == PB_OK)
        r = refuse_keys(c, v, film_back_keys, "a film-back camera (with focal_length_mm)");
    if (r != PB_OK)
        return r;
    if (!member(v, "ortho_width")) {
        r = pb_json_finite(&c->j, v, "ortho_height", 1, param, NULL);
        if (r == PB_OK && !(*param > 0.0))
            r = pb_json_fail_at(&c->j, "ortho_height", PB_ERR_INVALID_INPUT,
                                "must be > 0, got %.17g", *param);
        return r;
    }
    lens->model = PB_LENS_ORTHO_SIZE;
    r = lens_length(c, v, "ortho_width", &lens->ortho_width);
    if (r == PB_OK)
        r = lens_length(c, v, "ortho_height", &lens->ortho_height);
    *param = lens->ortho_height > 0.0 ? lens->ortho_height : 1.0;
    return r;
}

/* film_fit, near_clip and far_clip, for either projection. */
static pb_result parse_fit_and_clipping(jctx *c, const cJSON *v, pb_camera_lens *lens)
{
    static const char *const fits[] = {"fill", "horizontal", "vertical", "overscan"};
    const char *fit;
    pb_result r = pb_json_string(&c->j, v, "film_fit", 0, &fit);
    if (r != PB_OK)
        return r;
    if (fit) {
        if (lens->model == PB_LENS_FIELD_OF_VIEW)
            return pb_json_fail_at(&c->j, "film_fit", PB_ERR_INVALID_INPUT,
                                   "only a film back or an ortho_width camera has a film fit");
        size_t i = 0;
        while (i < 4 && strcmp(fit, fits[i]) != 0)
            i++;
        if (i == 4)
            return pb_json_fail_at(&c->j, "film_fit", PB_ERR_INVALID_INPUT,
                                   "must be \"fill\", \"horizontal\", \"vertical\" or "
                                   "\"overscan\", got \"%s\"",
                                   fit);
        lens->film_fit = (pb_film_fit)i;
    }
    int has_near = 0, has_far = 0;
    r = pb_json_finite(&c->j, v, "near_clip", 0, &lens->near_clip, &has_near);
    if (r == PB_OK && has_near && !(lens->near_clip >= 0.0))
        r = pb_json_fail_at(&c->j, "near_clip", PB_ERR_INVALID_INPUT, "must be >= 0, got %.17g",
                            lens->near_clip);
    if (r == PB_OK)
        r = pb_json_finite(&c->j, v, "far_clip", 0, &lens->far_clip, &has_far);
    if (r == PB_OK && has_far && !(lens->far_clip > lens->near_clip))
        r = pb_json_fail_at(&c->j, "far_clip", PB_ERR_INVALID_INPUT,
                            "must be greater than near_clip (%.17g), got %.17g", lens->near_clip,
                            lens->far_clip);
    return r;
}

/* Builds the placement (look-at or world_to_camera), then applies the
 * intrinsics when they are not the field-of-view form. */
static pb_result place_camera(jctx *c, const cJSON *v, pb_projection projection, double param,
                              pb_camera *camera);

static pb_result parse_camera(jctx *c, const cJSON *v, pb_camera *camera)
{
    static const char *const keys[] = {"projection",
                                       "eye",
                                       "look_at",
                                       "up",
                                       "fov_y_deg",
                                       "ortho_height",
                                       "world_to_camera",
                                       "focal_length_mm",
                                       "horizontal_aperture_mm",
                                       "vertical_aperture_mm",
                                       "horizontal_aperture_offset_mm",
                                       "vertical_aperture_offset_mm",
                                       "film_fit",
                                       "ortho_width",
                                       "near_clip",
                                       "far_clip",
                                       NULL};
    pb_result r = pb_json_check_object(&c->j, v, keys);
    if (r != PB_OK)
        return r;
    pb_projection projection = PB_PROJECTION_PERSPECTIVE;
    const char *ps;
    r = pb_json_string(&c->j, v, "projection", 0, &ps);
    if (r != PB_OK)
        return r;
    if (ps != NULL) {
        if (strcmp(ps, "perspective") == 0)
            projection = PB_PROJECTION_PERSPECTIVE;
        else if (strcmp(ps, "orthographic") == 0)
            projection = PB_PROJECTION_ORTHOGRAPHIC;
        else
            return pb_json_fail_at(&c->j, "projection", PB_ERR_INVALID_INPUT,
                                   "must be \"perspective\" or \"orthographic\", got \"%s\"", ps);
    }
    double param = 0.0;
    pb_camera_lens lens;
    memset(&lens, 0, sizeof lens);
    r = projection == PB_PROJECTION_PERSPECTIVE ? parse_perspective(c, v, &lens, &param)
                                                : parse_orthographic(c, v, &lens, &param);
    if (r == PB_OK)
        r = parse_fit_and_clipping(c, v, &lens);
    if (r == PB_OK)
        r = place_camera(c, v, projection, param, camera);
    if (r != PB_OK)
        return r;
    pb_error inner;
    pb_error_clear(&inner);
    if (pb_camera_set_lens(camera, &lens, &inner) != PB_OK)
        return pb_json_fail(&c->j, inner.code, "%s", inner.message);
    return PB_OK;
}

static pb_result place_camera(jctx *c, const cJSON *v, pb_projection projection, double param,
                              pb_camera *camera)
{
    pb_result r;
    pb_error inner;
    pb_error_clear(&inner);
    if (member(v, "world_to_camera")) {
        static const char *const excluded[] = {"eye", "look_at", "up", NULL};
        for (const char *const *k = excluded; *k; k++)
            if (member(v, *k))
                return pb_json_fail_at(&c->j, *k, PB_ERR_INVALID_INPUT,
                                       "cannot be combined with world_to_camera");
        double m[16];
        r = pb_json_finites(&c->j, v, "world_to_camera", 1, 16, m, NULL);
        if (r != PB_OK)
            return r;
        if (pb_camera_from_matrix(m, projection, param, camera, &inner) != PB_OK)
            return pb_json_fail_at(&c->j, "world_to_camera", inner.code, "%s", inner.message);
        return PB_OK;
    }
    double eye[3], at[3], up[3] = {0.0, 1.0, 0.0};
    int has_up = 0;
    r = pb_json_finites(&c->j, v, "eye", 1, 3, eye, NULL);
    if (r == PB_OK)
        r = pb_json_finites(&c->j, v, "look_at", 1, 3, at, NULL);
    if (r == PB_OK)
        r = pb_json_finites(&c->j, v, "up", 0, 3, up, &has_up);
    if (r != PB_OK)
        return r;
    if (eye[0] == at[0] && eye[1] == at[1] && eye[2] == at[2])
        return pb_json_fail_at(&c->j, "look_at", PB_ERR_INVALID_INPUT, "must differ from eye");
    if (pb_camera_look_at(eye, at, up, projection, param, camera, &inner) != PB_OK)
        return pb_json_fail_at(&c->j, "up", inner.code, "%s%s", inner.message,
                               has_up ? ""
                                      : " (up defaults to [0,1,0]: give an up for this camera)");
    return PB_OK;
}

/* ---- views, poses, subdivs ----------------------------------------------- */

pb_result pb_scene_json_view(jctx *c, const cJSON *v, void *element, const void *user)
{
    const pb_scene *scene = user;
    pb_scene_view *view = element;
    static const char *const keys[] = {"name", "width", "height", "camera", "paint", NULL};
    pb_result r = pb_json_check_object(&c->j, v, keys);
    if (r == PB_OK)
        r = pb_scene_json_name(c, v, &view->name);
    int has_w = 0, has_h = 0;
    if (r == PB_OK)
        r = get_uint(c, v, "width", 0, 1, PB_SCENE_MAX_IMAGE_SIZE, &view->width, &has_w);
    if (r == PB_OK)
        r = get_uint(c, v, "height", 0, 1, PB_SCENE_MAX_IMAGE_SIZE, &view->height, &has_h);
    if (r != PB_OK)
        return r;
    /* The evaluator renders a depth map at the view's size: cap it like an image. */
    if (has_w && has_h && (uint64_t)view->width * view->height > PB_IMAGE_DEFAULT_MAX_PIXELS)
        return pb_json_fail(&c->j, PB_ERR_LIMIT, "width x height (%ux%u) is more than %zu pixels",
                            view->width, view->height, (size_t)PB_IMAGE_DEFAULT_MAX_PIXELS);
    const cJSON *cam = member(v, "camera");
    if (cam == NULL)
        return missing(c, "camera");
    size_t old = pb_json_push_key(&c->j, "camera");
    r = parse_camera(c, cam, &view->camera);
    pb_json_pop(&c->j, old);
    if (r != PB_OK)
        return r;

    size_t nv = scene->variable_count;
    view->paint = pb_calloc_array(nv, sizeof(pb_image *));
    view->paint_mips = pb_calloc_array(nv, sizeof(pb_mip_pyramid *));
    view->paint_has_alpha = pb_calloc_array(nv, sizeof *view->paint_has_alpha);
    view->paint_files = pb_calloc_array(nv, sizeof *view->paint_files);
    view->paint_paths = pb_calloc_array(nv, sizeof *view->paint_paths);
    if (!view->paint || !view->paint_mips || !view->paint_has_alpha || !view->paint_files ||
        !view->paint_paths)
        return pb_scene_json_no_memory(c);

    const cJSON *paint = member(v, "paint");
    size_t painted = 0;
    if (paint != NULL) {
        old = pb_json_push_key(&c->j, "paint");
        if (!cJSON_IsObject(paint)) {
            r = pb_json_fail(&c->j, PB_ERR_INVALID_INPUT,
                             "must be an object mapping variable names to image files, got %s",
                             pb_json_type_name(paint));
            pb_json_pop(&c->j, old);
            return r;
        }
        for (const cJSON *m = paint->child; m != NULL && r == PB_OK; m = m->next) {
            if ((r = pb_json_check_unique(&c->j, paint, m)) != PB_OK)
                break;
            size_t vi;
            if (pb_scene_find_variable(scene, m->string, &vi, NULL) != PB_OK) {
                char list[256];
                size_t used = 0;
                list[0] = '\0';
                for (size_t i = 0; i < nv; i++) {
                    int n = snprintf(list + used, sizeof list - used, "%s%s", i ? ", " : "",
                                     scene->variables[i].name);
                    if (n < 0 || (size_t)n >= sizeof list - used)
                        break;
                    used += (size_t)n;
                }
                r = pb_json_fail_at(&c->j, m->string, PB_ERR_INVALID_INPUT,
                                    "unknown variable '%s' (the scene's variables: %s)", m->string,
                                    list);
                break;
            }
            r = pb_scene_json_path(c, paint, m->string, 1, &view->paint_files[vi],
                                   &view->paint_paths[vi]);
            painted++;
        }
        pb_json_pop(&c->j, old);
        if (r != PB_OK)
            return r;
    }
    if (painted == 0 && (!has_w || !has_h))
        return pb_json_fail(&c->j, PB_ERR_INVALID_INPUT,
                            "a view that paints no image must give width and height");
    return PB_OK;
}

typedef struct pose_user {
    const pb_scene *scene;
    const pb_scene_subdiv *sub;
} pose_user;

static pb_result parse_pose(jctx *c, const cJSON *v, void *element, const void *user)
{
    const pose_user *pu = user;
    const pb_scene_subdiv *sub = pu->sub;
    pb_scene_pose *pose = element;
    static const char *const keys[] = {"name", "mesh", "views", NULL};
    pb_result r = pb_json_check_object(&c->j, v, keys);
    if (r == PB_OK)
        r = pb_scene_json_name(c, v, &pose->name);
    if (r == PB_OK)
        r = pb_scene_json_path(c, v, "mesh", 0, &pose->mesh_file, &pose->mesh_path);
    if (r != PB_OK)
        return r;
    if (pose->mesh_file == NULL) {
        pose->mesh_file = pb_json_strdup(sub->mesh_file);
        pose->mesh_path = pb_json_strdup(sub->mesh_path);
        if (!pose->mesh_file || !pose->mesh_path)
            return pb_scene_json_no_memory(c);
    }
    void *views = NULL;
    r = pb_scene_json_named_array(c, v, "views", 0, "view", " in this pose", sizeof *pose->views,
                                  &views, &pose->view_count, pb_scene_json_view, pu->scene);
    pose->views = views;
    return r;
}

/* "occluder_only": an optional boolean, 0 when absent. */
pb_result pb_scene_json_occluder_only(jctx *c, const cJSON *v, int *out)
{
    const cJSON *m = member(v, "occluder_only");
    *out = 0;
    if (m == NULL)
        return PB_OK;
    if (!cJSON_IsBool(m))
        return pb_json_fail_at(&c->j, "occluder_only", PB_ERR_INVALID_INPUT,
                               "must be true or false, got %s", pb_json_type_name(m));
    *out = cJSON_IsTrue(m) ? 1 : 0;
    return PB_OK;
}

/* An occluder receives no paint: a paint image in one of its views is a
 * mistake (the paint would be thrown away), so it is refused. */
static pb_result pb_scene_json_refuse_occluder_paint(jctx *c, const pb_scene_subdiv *sub)
{
    for (size_t p = 0; p < sub->pose_count; p++)
        for (size_t w = 0; w < sub->poses[p].view_count; w++)
            for (size_t i = 0; i < c->variable_count; i++)
                if (sub->poses[p].views[w].paint_files[i]) {
                    char key[96];
                    snprintf(key, sizeof key, "poses[%zu].views[%zu].paint", p, w);
                    return pb_json_fail_at(&c->j, key, PB_ERR_INVALID_INPUT,
                                           "subdiv '%s' is occluder_only and receives no paint",
                                           sub->name);
                }
    return PB_OK;
}

pb_result pb_scene_json_subdiv_surface(jctx *c, const cJSON *v, pb_scene_subdiv *sub)
{
    pb_result r = pb_scene_json_name(c, v, &sub->name);
    if (r == PB_OK)
        r = pb_scene_json_path(c, v, "mesh", 1, &sub->mesh_file, &sub->mesh_path);
    if (r == PB_OK)
        r = pb_scene_json_occluder_only(c, v, &sub->occluder_only);
    return r;
}

static pb_result parse_subdiv(jctx *c, const cJSON *v, void *element, const void *user)
{
    pb_scene_subdiv *sub = element;
    static const char *const keys[] = {"name", "mesh", "poses", "occluder_only", NULL};
    pb_result r = pb_json_check_object(&c->j, v, keys);
    if (r == PB_OK)
        r = pb_scene_json_subdiv_surface(c, v, sub);
    if (r != PB_OK)
        return r;
    pose_user pu = {user, sub};
    void *poses = NULL;
    r = pb_scene_json_named_array(c, v, "poses", 1, "pose", " in this subdiv", sizeof *sub->poses,
                                  &poses, &sub->pose_count, parse_pose, &pu);
    sub->poses = poses;
    if (r == PB_OK && sub->occluder_only)
        r = pb_scene_json_refuse_occluder_paint(c, sub);
    return r;
}

/* ---- options ------------------------------------------------------------- */

static pb_result parse_options(jctx *c, const cJSON *v, pb_scene_options *o)
{
    static const char *const keys[] = {"feather", "occlusion", "composite", "max_resolution", NULL};
    pb_result r = pb_json_check_object(&c->j, v, keys);
    if (r != PB_OK)
        return r;
    const cJSON *f = member(v, "feather");
    if (f != NULL) {
        static const char *const fkeys[] = {"start_deg", "end_deg", NULL};
        size_t old = pb_json_push_key(&c->j, "feather");
        r = pb_json_check_object(&c->j, f, fkeys);
        if (r == PB_OK)
            r = pb_json_finite(&c->j, f, "start_deg", 0, &o->feather_start_deg, NULL);
        if (r == PB_OK)
            r = pb_json_finite(&c->j, f, "end_deg", 0, &o->feather_end_deg, NULL);
        if (r == PB_OK && !(o->feather_start_deg >= 0.0 && o->feather_start_deg < 90.0))
            r = pb_json_fail_at(&c->j, "start_deg", PB_ERR_INVALID_INPUT,
                                "must be in [0,90), got %.17g", o->feather_start_deg);
        if (r == PB_OK && !(o->feather_end_deg > 0.0 && o->feather_end_deg <= 90.0))
            r = pb_json_fail_at(&c->j, "end_deg", PB_ERR_INVALID_INPUT,
                                "must be in (0,90], got %.17g", o->feather_end_deg);
        if (r == PB_OK && !(o->feather_start_deg < o->feather_end_deg))
            r = pb_json_fail_at(&c->j, "end_deg", PB_ERR_INVALID_INPUT,
                                "must be greater than start_deg (%.17g), got %.17g",
                                o->feather_start_deg, o->feather_end_deg);
        pb_json_pop(&c->j, old);
        if (r != PB_OK)
            return r;
    }
    const cJSON *occ = member(v, "occlusion");
    if (occ != NULL) {
        static const char *const okeys[] = {"bias", "filter", NULL};
        size_t old = pb_json_push_key(&c->j, "occlusion");
        r = pb_json_check_object(&c->j, occ, okeys);
        if (r == PB_OK)
            r = pb_json_finite(&c->j, occ, "bias", 0, &o->occlusion_bias, NULL);
        if (r == PB_OK && !(o->occlusion_bias >= 0.0))
            r = pb_json_fail_at(&c->j, "bias", PB_ERR_INVALID_INPUT, "must be >= 0, got %.17g",
                                o->occlusion_bias);
        if (r == PB_OK)
            r = get_uint(c, occ, "filter", 0, 1, 31, &o->occlusion_filter, NULL);
        if (r == PB_OK && o->occlusion_filter % 2 == 0)
            r = pb_json_fail_at(&c->j, "filter", PB_ERR_INVALID_INPUT, "must be odd, got %u",
                                o->occlusion_filter);
        pb_json_pop(&c->j, old);
        if (r != PB_OK)
            return r;
    }
    const char *comp;
    r = pb_json_string(&c->j, v, "composite", 0, &comp);
    if (r != PB_OK)
        return r;
    if (comp != NULL) {
        if (strcmp(comp, "blend") == 0)
            o->composite = PB_COMPOSITE_BLEND;
        else if (strcmp(comp, "over") == 0)
            o->composite = PB_COMPOSITE_OVER;
        else
            return pb_json_fail_at(&c->j, "composite", PB_ERR_INVALID_INPUT,
                                   "must be \"blend\" or \"over\", got \"%s\"", comp);
    }
    r = get_uint(c, v, "max_resolution", 0, 1, 4096, &o->max_resolution, NULL);
    if (r == PB_OK && (o->max_resolution & (o->max_resolution - 1)) != 0)
        r = pb_json_fail_at(&c->j, "max_resolution", PB_ERR_INVALID_INPUT,
                            "must be a power of two, got %u", o->max_resolution);
    return r;
}

/* ---- top level ----------------------------------------------------------- */

static pb_result parse_root(jctx *c, const cJSON *root, pb_scene *scene)
{
    if (!cJSON_IsObject(root))
        return pb_json_fail(&c->j, PB_ERR_INVALID_INPUT, "the scene must be a JSON object, got %s",
                            pb_json_type_name(root));
    /* The version first: a newer file may use keys this build does not know. */
    const cJSON *ver = member(root, "paintbake");
    if (ver == NULL)
        return pb_json_fail_at(&c->j, "paintbake", PB_ERR_INVALID_INPUT,
                               "required key is missing (the format version: \"paintbake\": %d)",
                               PB_SCENE_VERSION);
    if (!cJSON_IsNumber(ver))
        return pb_json_fail_at(&c->j, "paintbake", PB_ERR_INVALID_INPUT, "must be a number, got %s",
                               pb_json_type_name(ver));
    if (ver->valuedouble != 1.0 && ver->valuedouble != 2.0)
        return pb_json_fail_at(
            &c->j, "paintbake", PB_ERR_VERSION,
            "unsupported scene version %.17g (this build reads versions 1 and %d)",
            ver->valuedouble, PB_SCENE_VERSION);
    scene->version = ver->valuedouble == 2.0 ? 2 : 1;
    static const char *const keys_v1[] = {"paintbake", "variables", "subdivs", "options", NULL};
    static const char *const keys_v2[] = {"paintbake", "variables", "subdivs",
                                          "poses",     "options",   NULL};
    pb_result r = pb_json_check_object(&c->j, root, scene->version == 2 ? keys_v2 : keys_v1);
    if (r != PB_OK)
        return r;

    void *elements = NULL;
    r = pb_scene_json_named_array(c, root, "variables", 1, "variable", "", sizeof *scene->variables,
                                  &elements, &scene->variable_count, parse_variable, NULL);
    scene->variables = elements;
    if (r != PB_OK)
        return r;

    /* The documented defaults, then whatever "options" overrides. */
    scene->options.feather_start_deg = 60.0;
    scene->options.feather_end_deg = 85.0;
    scene->options.occlusion_bias = 0.002;
    scene->options.occlusion_filter = 3;
    scene->options.composite = PB_COMPOSITE_BLEND;
    scene->options.max_resolution = 256;
    const cJSON *opts = member(root, "options");
    if (opts != NULL) {
        size_t old = pb_json_push_key(&c->j, "options");
        r = parse_options(c, opts, &scene->options);
        pb_json_pop(&c->j, old);
        if (r != PB_OK)
            return r;
    }

    c->variable_count = scene->variable_count;
    elements = NULL;
    r = pb_scene_json_named_array(
        c, root, "subdivs", 1, "subdiv", "", sizeof *scene->subdivs, &elements,
        &scene->subdiv_count, scene->version == 2 ? pb_scene_parse_subdiv_v2 : parse_subdiv, scene);
    scene->subdivs = elements;
    if (r == PB_OK && scene->version == 2)
        r = pb_scene_parse_poses_v2(c, root, scene);
    return r;
}

pb_result pb_scene_parse_json(const char *file, const char *text, size_t text_size,
                              const char *base_dir, pb_scene *scene, pb_error *err)
{
    jctx c;
    pb_json_init(&c.j, file, PB_JSON_MUST_BE, err);
    c.base_dir = base_dir;
    c.variable_count = 0;
    cJSON *root = NULL;
    pb_result r = pb_json_parse(&c.j, text, text_size, 1, &root);
    if (r != PB_OK)
        return r;
    r = parse_root(&c, root, scene);
    cJSON_Delete(root);
    return r;
}
