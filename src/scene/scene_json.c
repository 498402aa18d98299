/* The JSON pass of the scene reader: parse with cJSON, then walk the tree
 * once, validating every key against the format (docs/scene-format.md) and
 * filling the pb_scene structure, before any mesh or image is opened.
 *
 * The walker keeps the JSON path of the value it is looking at in a small
 * stack (jctx.path), so every error names the scene file and the exact path
 * ("subdivs[0].poses[1].views[3].camera.fov_y_deg") without threading
 * strings through the calls.  Objects are checked for unknown and duplicate
 * keys (cJSON keeps duplicates; we reject them) before their members are
 * read.  Strictness is the point: a typo in a key is an error, not a silently
 * ignored setting.
 */
#include "scene_internal.h"

#include "core/checked.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { PB_SCENE_MAX_NAME = 128, PB_SCENE_MAX_IMAGE_SIZE = 65536 };

typedef struct jctx {
    const char *file;
    const char *base_dir;
    pb_error *err;
    size_t len;
    char path[PB_ERROR_WHERE_SIZE];
} jctx;

static size_t jpush_key(jctx *c, const char *key)
{
    size_t old = c->len;
    if (c->len < sizeof c->path) {
        int n = snprintf(c->path + c->len, sizeof c->path - c->len, "%s%s", c->len ? "." : "", key);
        if (n > 0)
            c->len = c->len + (size_t)n < sizeof c->path ? c->len + (size_t)n : sizeof c->path - 1;
    }
    return old;
}

static size_t jpush_index(jctx *c, size_t index)
{
    size_t old = c->len;
    if (c->len < sizeof c->path) {
        int n = snprintf(c->path + c->len, sizeof c->path - c->len, "[%zu]", index);
        if (n > 0)
            c->len = c->len + (size_t)n < sizeof c->path ? c->len + (size_t)n : sizeof c->path - 1;
    }
    return old;
}

static void jpop(jctx *c, size_t old)
{
    c->len = old;
    c->path[old] = '\0';
}

pb_result pb_scene_vfail(pb_error *err, pb_result code, const char *file, const char *where,
                         const char *format, va_list args)
{
    char message[PB_ERROR_MESSAGE_SIZE];
    vsnprintf(message, sizeof message, format, args);
    pb_error_set(err, code, file, 0, "%s", message);
    pb_error_set_where(err, "%s", where);
    return code;
}

#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
static pb_result
jfail(jctx *c, pb_result code, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    pb_scene_vfail(c->err, code, c->file, c->path, format, args);
    va_end(args);
    return code;
}

/* The error at the path of member `key` of the current value. */
#if defined(__GNUC__)
__attribute__((format(printf, 4, 5)))
#endif
static pb_result
jfail_at(jctx *c, const char *key, pb_result code, const char *format, ...)
{
    size_t old = jpush_key(c, key);
    va_list args;
    va_start(args, format);
    pb_scene_vfail(c->err, code, c->file, c->path, format, args);
    va_end(args);
    jpop(c, old);
    return code;
}

#if defined(__clang_analyzer__)
/* The analyzer does not inline variadic functions, so it took every jfail
 * as possibly "returning PB_OK"; the same model as pb_error_set's (core.h). */
#define jfail(c, code, ...) pb_error_set_model_((code), jfail((c), (code), __VA_ARGS__))
#define jfail_at(c, key, code, ...)                                                                \
    pb_error_set_model_((code), jfail_at((c), (key), (code), __VA_ARGS__))
#endif

static const char *type_name(const cJSON *v)
{
    if (cJSON_IsNumber(v))
        return "a number";
    if (cJSON_IsString(v))
        return "a string";
    if (cJSON_IsArray(v))
        return "an array";
    if (cJSON_IsObject(v))
        return "an object";
    if (cJSON_IsBool(v))
        return "a boolean";
    if (cJSON_IsNull(v))
        return "null";
    return "an invalid value";
}

static char *dup_string(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d)
        memcpy(d, s, n);
    return d;
}

static pb_result no_memory(jctx *c)
{
    return jfail(c, PB_ERR_NO_MEMORY, "out of memory");
}

/* Checks that the current value is an object whose keys are all in
 * `allowed` (NULL-terminated) and unique. */
static pb_result check_object(jctx *c, const cJSON *obj, const char *const *allowed)
{
    if (!cJSON_IsObject(obj))
        return jfail(c, PB_ERR_INVALID_INPUT, "must be an object, got %s", type_name(obj));
    for (const cJSON *m = obj->child; m != NULL; m = m->next) {
        int known = 0;
        for (const char *const *a = allowed; *a != NULL && !known; a++)
            known = strcmp(*a, m->string) == 0;
        if (!known) {
            char list[256];
            size_t used = 0;
            list[0] = '\0';
            for (const char *const *a = allowed; *a != NULL; a++) {
                int n =
                    snprintf(list + used, sizeof list - used, "%s%s", a == allowed ? "" : ", ", *a);
                if (n < 0 || (size_t)n >= sizeof list - used)
                    break;
                used += (size_t)n;
            }
            return jfail_at(c, m->string, PB_ERR_INVALID_INPUT, "unknown key (allowed here: %s)",
                            list);
        }
        for (const cJSON *p = obj->child; p != m; p = p->next)
            if (strcmp(p->string, m->string) == 0)
                return jfail_at(c, m->string, PB_ERR_INVALID_INPUT, "duplicate key");
    }
    return PB_OK;
}

static const cJSON *member(const cJSON *obj, const char *key)
{
    return cJSON_GetObjectItemCaseSensitive(obj, key);
}

static pb_result missing(jctx *c, const char *key)
{
    return jfail_at(c, key, PB_ERR_INVALID_INPUT, "required key is missing");
}

/* A string member; *out NULL when absent and not required. */
static pb_result get_string(jctx *c, const cJSON *obj, const char *key, int required,
                            const char **out)
{
    const cJSON *v = member(obj, key);
    *out = NULL;
    if (v == NULL)
        return required ? missing(c, key) : PB_OK;
    if (!cJSON_IsString(v) || v->valuestring == NULL)
        return jfail_at(c, key, PB_ERR_INVALID_INPUT, "must be a string, got %s", type_name(v));
    *out = v->valuestring;
    return PB_OK;
}

/* A number member; *present says whether it was there. */
static pb_result get_number(jctx *c, const cJSON *obj, const char *key, int required, double *out,
                            int *present)
{
    const cJSON *v = member(obj, key);
    if (present)
        *present = v != NULL;
    if (v == NULL)
        return required ? missing(c, key) : PB_OK;
    if (!cJSON_IsNumber(v))
        return jfail_at(c, key, PB_ERR_INVALID_INPUT, "must be a number, got %s", type_name(v));
    if (!isfinite(v->valuedouble))
        return jfail_at(c, key, PB_ERR_INVALID_INPUT, "must be a finite number");
    *out = v->valuedouble;
    return PB_OK;
}

/* An integer member in [lo, hi]; *out keeps its value when absent. */
static pb_result get_uint(jctx *c, const cJSON *obj, const char *key, int required, uint32_t lo,
                          uint32_t hi, uint32_t *out, int *present)
{
    double d = 0.0;
    int here = 0;
    pb_result r = get_number(c, obj, key, required, &d, &here);
    if (present)
        *present = here;
    if (r != PB_OK || !here)
        return r;
    if (d != floor(d))
        return jfail_at(c, key, PB_ERR_INVALID_INPUT, "must be an integer, got %.17g", d);
    if (d < (double)lo || d > (double)hi)
        return jfail_at(c, key, PB_ERR_INVALID_INPUT, "must be in [%u,%u], got %.17g", lo, hi, d);
    *out = (uint32_t)d;
    return PB_OK;
}

/* An array member of exactly `count` numbers. */
static pb_result get_numbers(jctx *c, const cJSON *obj, const char *key, int required, size_t count,
                             double *out, int *present)
{
    const cJSON *v = member(obj, key);
    if (present)
        *present = v != NULL;
    if (v == NULL)
        return required ? missing(c, key) : PB_OK;
    if (!cJSON_IsArray(v))
        return jfail_at(c, key, PB_ERR_INVALID_INPUT, "must be an array of %zu numbers, got %s",
                        count, type_name(v));
    size_t n = (size_t)cJSON_GetArraySize(v);
    if (n != count)
        return jfail_at(c, key, PB_ERR_INVALID_INPUT, "must have %zu numbers, got %zu", count, n);
    size_t i = 0;
    size_t old = jpush_key(c, key);
    for (const cJSON *e = v->child; e != NULL; e = e->next, i++) {
        if (!cJSON_IsNumber(e) || !isfinite(e->valuedouble)) {
            size_t o2 = jpush_index(c, i);
            pb_result r =
                cJSON_IsNumber(e)
                    ? jfail(c, PB_ERR_INVALID_INPUT, "must be a finite number")
                    : jfail(c, PB_ERR_INVALID_INPUT, "must be a number, got %s", type_name(e));
            jpop(c, o2);
            jpop(c, old);
            return r;
        }
        out[i] = e->valuedouble;
    }
    jpop(c, old);
    return PB_OK;
}

/* An array member (possibly empty); *out NULL when absent and not required. */
static pb_result get_array(jctx *c, const cJSON *obj, const char *key, int required,
                           const cJSON **out)
{
    const cJSON *v = member(obj, key);
    *out = NULL;
    if (v == NULL)
        return required ? missing(c, key) : PB_OK;
    if (!cJSON_IsArray(v))
        return jfail_at(c, key, PB_ERR_INVALID_INPUT, "must be an array, got %s", type_name(v));
    *out = v;
    return PB_OK;
}

/* Names are used on command lines and in file names of baked textures:
 * 1..128 characters from [A-Za-z0-9_.-], not starting with '.' or '-'. */
static pb_result get_name(jctx *c, const cJSON *obj, char **out)
{
    const char *s;
    pb_result r = get_string(c, obj, "name", 1, &s);
    if (r != PB_OK)
        return r;
    size_t n = strlen(s);
    if (n == 0 || n > PB_SCENE_MAX_NAME)
        return jfail_at(c, "name", PB_ERR_INVALID_INPUT, "must have 1 to %d characters",
                        PB_SCENE_MAX_NAME);
    for (size_t i = 0; i < n; i++) {
        char ch = s[i];
        int ok = (ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') ||
                 ch == '_' || ((ch == '.' || ch == '-') && i > 0);
        if (!ok)
            return jfail_at(c, "name", PB_ERR_INVALID_INPUT,
                            "'%s': names use only letters, digits, '_', '.' and '-' (not first)",
                            s);
    }
    *out = dup_string(s);
    return *out ? PB_OK : no_memory(c);
}

/* A file path member: stored as written and resolved. */
static pb_result get_path(jctx *c, const cJSON *obj, const char *key, int required,
                          char **out_written, char **out_resolved)
{
    const char *s;
    pb_result r = get_string(c, obj, key, required, &s);
    if (r != PB_OK || s == NULL)
        return r;
    if (s[0] == '\0')
        return jfail_at(c, key, PB_ERR_INVALID_INPUT, "must not be empty");
    *out_written = dup_string(s);
    *out_resolved = pb_scene_resolve_path(c->base_dir, s);
    return *out_written && *out_resolved ? PB_OK : no_memory(c);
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
typedef pb_result (*element_fn)(jctx *c, const cJSON *v, void *element, const void *user);

static pb_result parse_named_array(jctx *c, const cJSON *obj, const char *key, size_t min_count,
                                   const char *what, const char *scope, size_t elem_size,
                                   void **out_elements, size_t *out_count, element_fn fn,
                                   const void *user)
{
    const cJSON *arr;
    pb_result r = get_array(c, obj, key, 1, &arr);
    if (r != PB_OK)
        return r;
    size_t n = (size_t)cJSON_GetArraySize(arr);
    if (n < min_count)
        return jfail_at(c, key, PB_ERR_INVALID_INPUT, "must have at least one %s", what);
    char *elements = pb_calloc_array(n, elem_size);
    *out_elements = elements;
    if (elements == NULL)
        return no_memory(c);
    size_t old = jpush_key(c, key);
    size_t i = 0;
    for (const cJSON *e = arr->child; e != NULL && r == PB_OK; e = e->next, i++) {
        size_t o2 = jpush_index(c, i);
        *out_count = i + 1;
        r = fn(c, e, elements + i * elem_size, user);
        const char *name = r == PB_OK ? *(char *const *)(elements + i * elem_size) : NULL;
        for (size_t j = 0; j < i && r == PB_OK; j++)
            if (strcmp(*(char *const *)(elements + j * elem_size), name) == 0)
                r = jfail_at(c, "name", PB_ERR_INVALID_INPUT,
                             "duplicate %s name '%s'%s (also %s[%zu])", what, name, scope, key, j);
        jpop(c, o2);
    }
    jpop(c, old);
    return r;
}

/* ---- variables ----------------------------------------------------------- */

static pb_result parse_variable(jctx *c, const cJSON *v, void *element, const void *user)
{
    (void)user;
    pb_scene_variable *var = element;
    static const char *const keys[] = {"name", "channels", "default", "colorspace", NULL};
    pb_result r = check_object(c, v, keys);
    if (r == PB_OK)
        r = get_name(c, v, &var->name);
    if (r == PB_OK)
        r = get_uint(c, v, "channels", 1, 1, PB_SCENE_MAX_CHANNELS, &var->channels, NULL);
    if (r == PB_OK)
        r = get_numbers(c, v, "default", 0, var->channels, var->default_value, NULL);
    const char *cs = NULL;
    if (r == PB_OK)
        r = get_string(c, v, "colorspace", 0, &cs);
    if (r == PB_OK && cs != NULL) {
        if (strcmp(cs, "linear") == 0)
            var->colorspace = PB_COLORSPACE_LINEAR;
        else if (strcmp(cs, "srgb") == 0)
            var->colorspace = PB_COLORSPACE_SRGB;
        else
            r = jfail_at(c, "colorspace", PB_ERR_INVALID_INPUT,
                         "must be \"linear\" or \"srgb\", got \"%s\"", cs);
    }
    return r;
}

/* ---- cameras ------------------------------------------------------------- */

static pb_result parse_camera(jctx *c, const cJSON *v, pb_camera *camera)
{
    static const char *const keys[] = {"projection", "eye",          "look_at",         "up",
                                       "fov_y_deg",  "ortho_height", "world_to_camera", NULL};
    pb_result r = check_object(c, v, keys);
    if (r != PB_OK)
        return r;
    pb_projection projection = PB_PROJECTION_PERSPECTIVE;
    const char *ps;
    r = get_string(c, v, "projection", 0, &ps);
    if (r != PB_OK)
        return r;
    if (ps != NULL) {
        if (strcmp(ps, "perspective") == 0)
            projection = PB_PROJECTION_PERSPECTIVE;
        else if (strcmp(ps, "orthographic") == 0)
            projection = PB_PROJECTION_ORTHOGRAPHIC;
        else
            return jfail_at(c, "projection", PB_ERR_INVALID_INPUT,
                            "must be \"perspective\" or \"orthographic\", got \"%s\"", ps);
    }
    double param = 0.0;
    if (projection == PB_PROJECTION_PERSPECTIVE) {
        if (member(v, "ortho_height"))
            return jfail_at(c, "ortho_height", PB_ERR_INVALID_INPUT,
                            "only an orthographic camera has ortho_height");
        r = get_number(c, v, "fov_y_deg", 1, &param, NULL);
        if (r == PB_OK && !(param > 0.0 && param < 180.0))
            r = jfail_at(c, "fov_y_deg", PB_ERR_INVALID_INPUT, "must be in (0,180), got %.17g",
                         param);
    } else {
        if (member(v, "fov_y_deg"))
            return jfail_at(c, "fov_y_deg", PB_ERR_INVALID_INPUT,
                            "only a perspective camera has fov_y_deg");
        r = get_number(c, v, "ortho_height", 1, &param, NULL);
        if (r == PB_OK && !(param > 0.0))
            r = jfail_at(c, "ortho_height", PB_ERR_INVALID_INPUT, "must be > 0, got %.17g", param);
    }
    if (r != PB_OK)
        return r;

    pb_error inner;
    pb_error_clear(&inner);
    if (member(v, "world_to_camera")) {
        static const char *const excluded[] = {"eye", "look_at", "up", NULL};
        for (const char *const *k = excluded; *k; k++)
            if (member(v, *k))
                return jfail_at(c, *k, PB_ERR_INVALID_INPUT,
                                "cannot be combined with world_to_camera");
        double m[16];
        r = get_numbers(c, v, "world_to_camera", 1, 16, m, NULL);
        if (r != PB_OK)
            return r;
        if (pb_camera_from_matrix(m, projection, param, camera, &inner) != PB_OK)
            return jfail_at(c, "world_to_camera", inner.code, "%s", inner.message);
        return PB_OK;
    }
    double eye[3], at[3], up[3] = {0.0, 1.0, 0.0};
    int has_up = 0;
    r = get_numbers(c, v, "eye", 1, 3, eye, NULL);
    if (r == PB_OK)
        r = get_numbers(c, v, "look_at", 1, 3, at, NULL);
    if (r == PB_OK)
        r = get_numbers(c, v, "up", 0, 3, up, &has_up);
    if (r != PB_OK)
        return r;
    if (eye[0] == at[0] && eye[1] == at[1] && eye[2] == at[2])
        return jfail_at(c, "look_at", PB_ERR_INVALID_INPUT, "must differ from eye");
    if (pb_camera_look_at(eye, at, up, projection, param, camera, &inner) != PB_OK)
        return jfail_at(c, "up", inner.code, "%s%s", inner.message,
                        has_up ? "" : " (up defaults to [0,1,0]: give an up for this camera)");
    return PB_OK;
}

/* ---- views, poses, subdivs ----------------------------------------------- */

static pb_result parse_view(jctx *c, const cJSON *v, void *element, const void *user)
{
    const pb_scene *scene = user;
    pb_scene_view *view = element;
    static const char *const keys[] = {"name", "width", "height", "camera", "paint", NULL};
    pb_result r = check_object(c, v, keys);
    if (r == PB_OK)
        r = get_name(c, v, &view->name);
    int has_w = 0, has_h = 0;
    if (r == PB_OK)
        r = get_uint(c, v, "width", 0, 1, PB_SCENE_MAX_IMAGE_SIZE, &view->width, &has_w);
    if (r == PB_OK)
        r = get_uint(c, v, "height", 0, 1, PB_SCENE_MAX_IMAGE_SIZE, &view->height, &has_h);
    if (r != PB_OK)
        return r;
    /* The evaluator renders a depth map at the view's size: cap it like an image. */
    if (has_w && has_h && (uint64_t)view->width * view->height > PB_IMAGE_DEFAULT_MAX_PIXELS)
        return jfail(c, PB_ERR_LIMIT, "width x height (%ux%u) is more than %zu pixels", view->width,
                     view->height, (size_t)PB_IMAGE_DEFAULT_MAX_PIXELS);
    const cJSON *cam = member(v, "camera");
    if (cam == NULL)
        return missing(c, "camera");
    size_t old = jpush_key(c, "camera");
    r = parse_camera(c, cam, &view->camera);
    jpop(c, old);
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
        return no_memory(c);

    const cJSON *paint = member(v, "paint");
    size_t painted = 0;
    if (paint != NULL) {
        old = jpush_key(c, "paint");
        if (!cJSON_IsObject(paint)) {
            r = jfail(c, PB_ERR_INVALID_INPUT,
                      "must be an object mapping variable names to image files, got %s",
                      type_name(paint));
            jpop(c, old);
            return r;
        }
        for (const cJSON *m = paint->child; m != NULL && r == PB_OK; m = m->next) {
            for (const cJSON *p = paint->child; p != m; p = p->next)
                if (strcmp(p->string, m->string) == 0) {
                    r = jfail_at(c, m->string, PB_ERR_INVALID_INPUT, "duplicate key");
                    break;
                }
            if (r != PB_OK)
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
                r = jfail_at(c, m->string, PB_ERR_INVALID_INPUT,
                             "unknown variable '%s' (the scene's variables: %s)", m->string, list);
                break;
            }
            r = get_path(c, paint, m->string, 1, &view->paint_files[vi], &view->paint_paths[vi]);
            painted++;
        }
        jpop(c, old);
        if (r != PB_OK)
            return r;
    }
    if (painted == 0 && (!has_w || !has_h))
        return jfail(c, PB_ERR_INVALID_INPUT,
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
    pb_result r = check_object(c, v, keys);
    if (r == PB_OK)
        r = get_name(c, v, &pose->name);
    if (r == PB_OK)
        r = get_path(c, v, "mesh", 0, &pose->mesh_file, &pose->mesh_path);
    if (r != PB_OK)
        return r;
    if (pose->mesh_file == NULL) {
        pose->mesh_file = dup_string(sub->mesh_file);
        pose->mesh_path = dup_string(sub->mesh_path);
        if (!pose->mesh_file || !pose->mesh_path)
            return no_memory(c);
    }
    void *views = NULL;
    r = parse_named_array(c, v, "views", 0, "view", " in this pose", sizeof *pose->views, &views,
                          &pose->view_count, parse_view, pu->scene);
    pose->views = views;
    return r;
}

static pb_result parse_subdiv(jctx *c, const cJSON *v, void *element, const void *user)
{
    pb_scene_subdiv *sub = element;
    static const char *const keys[] = {"name", "mesh", "poses", NULL};
    pb_result r = check_object(c, v, keys);
    if (r == PB_OK)
        r = get_name(c, v, &sub->name);
    if (r == PB_OK)
        r = get_path(c, v, "mesh", 1, &sub->mesh_file, &sub->mesh_path);
    if (r != PB_OK)
        return r;
    pose_user pu = {user, sub};
    void *poses = NULL;
    r = parse_named_array(c, v, "poses", 1, "pose", " in this subdiv", sizeof *sub->poses, &poses,
                          &sub->pose_count, parse_pose, &pu);
    sub->poses = poses;
    return r;
}

/* ---- options ------------------------------------------------------------- */

static pb_result parse_options(jctx *c, const cJSON *v, pb_scene_options *o)
{
    static const char *const keys[] = {"feather", "occlusion", "composite", "max_resolution", NULL};
    pb_result r = check_object(c, v, keys);
    if (r != PB_OK)
        return r;
    const cJSON *f = member(v, "feather");
    if (f != NULL) {
        static const char *const fkeys[] = {"start_deg", "end_deg", NULL};
        size_t old = jpush_key(c, "feather");
        r = check_object(c, f, fkeys);
        if (r == PB_OK)
            r = get_number(c, f, "start_deg", 0, &o->feather_start_deg, NULL);
        if (r == PB_OK)
            r = get_number(c, f, "end_deg", 0, &o->feather_end_deg, NULL);
        if (r == PB_OK && !(o->feather_start_deg >= 0.0 && o->feather_start_deg < 90.0))
            r = jfail_at(c, "start_deg", PB_ERR_INVALID_INPUT, "must be in [0,90), got %.17g",
                         o->feather_start_deg);
        if (r == PB_OK && !(o->feather_end_deg > 0.0 && o->feather_end_deg <= 90.0))
            r = jfail_at(c, "end_deg", PB_ERR_INVALID_INPUT, "must be in (0,90], got %.17g",
                         o->feather_end_deg);
        if (r == PB_OK && !(o->feather_start_deg < o->feather_end_deg))
            r = jfail_at(c, "end_deg", PB_ERR_INVALID_INPUT,
                         "must be greater than start_deg (%.17g), got %.17g", o->feather_start_deg,
                         o->feather_end_deg);
        jpop(c, old);
        if (r != PB_OK)
            return r;
    }
    const cJSON *occ = member(v, "occlusion");
    if (occ != NULL) {
        static const char *const okeys[] = {"bias", "filter", NULL};
        size_t old = jpush_key(c, "occlusion");
        r = check_object(c, occ, okeys);
        if (r == PB_OK)
            r = get_number(c, occ, "bias", 0, &o->occlusion_bias, NULL);
        if (r == PB_OK && !(o->occlusion_bias >= 0.0))
            r = jfail_at(c, "bias", PB_ERR_INVALID_INPUT, "must be >= 0, got %.17g",
                         o->occlusion_bias);
        if (r == PB_OK)
            r = get_uint(c, occ, "filter", 0, 1, 31, &o->occlusion_filter, NULL);
        if (r == PB_OK && o->occlusion_filter % 2 == 0)
            r = jfail_at(c, "filter", PB_ERR_INVALID_INPUT, "must be odd, got %u",
                         o->occlusion_filter);
        jpop(c, old);
        if (r != PB_OK)
            return r;
    }
    const char *comp;
    r = get_string(c, v, "composite", 0, &comp);
    if (r != PB_OK)
        return r;
    if (comp != NULL) {
        if (strcmp(comp, "blend") == 0)
            o->composite = PB_COMPOSITE_BLEND;
        else if (strcmp(comp, "over") == 0)
            o->composite = PB_COMPOSITE_OVER;
        else
            return jfail_at(c, "composite", PB_ERR_INVALID_INPUT,
                            "must be \"blend\" or \"over\", got \"%s\"", comp);
    }
    r = get_uint(c, v, "max_resolution", 0, 1, 4096, &o->max_resolution, NULL);
    if (r == PB_OK && (o->max_resolution & (o->max_resolution - 1)) != 0)
        r = jfail_at(c, "max_resolution", PB_ERR_INVALID_INPUT, "must be a power of two, got %u",
                     o->max_resolution);
    return r;
}

/* ---- top level ----------------------------------------------------------- */

static pb_result syntax_error(jctx *c, const char *text, size_t text_size, const char *at)
{
    size_t offset = at != NULL && at >= text && at <= text + text_size ? (size_t)(at - text) : 0;
    long line = 1, column = 1;
    for (size_t i = 0; i < offset; i++) {
        if (text[i] == '\n') {
            line++;
            column = 1;
        } else if (((unsigned char)text[i] & 0xC0) != 0x80) {
            column++; /* columns count characters: UTF-8 continuation bytes are not one */
        }
    }
    pb_error_set(c->err, PB_ERR_PARSE, c->file, line, "JSON syntax error at line %ld, column %ld",
                 line, column);
    return PB_ERR_PARSE;
}

static pb_result parse_root(jctx *c, const cJSON *root, pb_scene *scene)
{
    if (!cJSON_IsObject(root))
        return jfail(c, PB_ERR_INVALID_INPUT, "the scene must be a JSON object, got %s",
                     type_name(root));
    /* The version first: a newer file may use keys this build does not know. */
    const cJSON *ver = member(root, "paintbake");
    if (ver == NULL)
        return jfail_at(c, "paintbake", PB_ERR_INVALID_INPUT,
                        "required key is missing (the format version: \"paintbake\": %d)",
                        PB_SCENE_VERSION);
    if (!cJSON_IsNumber(ver))
        return jfail_at(c, "paintbake", PB_ERR_INVALID_INPUT, "must be a number, got %s",
                        type_name(ver));
    if (ver->valuedouble != (double)PB_SCENE_VERSION)
        return jfail_at(c, "paintbake", PB_ERR_VERSION,
                        "unsupported scene version %.17g (this build reads version %d)",
                        ver->valuedouble, PB_SCENE_VERSION);
    static const char *const keys[] = {"paintbake", "variables", "subdivs", "options", NULL};
    pb_result r = check_object(c, root, keys);
    if (r != PB_OK)
        return r;

    void *elements = NULL;
    r = parse_named_array(c, root, "variables", 1, "variable", "", sizeof *scene->variables,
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
        size_t old = jpush_key(c, "options");
        r = parse_options(c, opts, &scene->options);
        jpop(c, old);
        if (r != PB_OK)
            return r;
    }

    elements = NULL;
    r = parse_named_array(c, root, "subdivs", 1, "subdiv", "", sizeof *scene->subdivs, &elements,
                          &scene->subdiv_count, parse_subdiv, scene);
    scene->subdivs = elements;
    return r;
}

pb_result pb_scene_parse_json(const char *file, const char *text, size_t text_size,
                              const char *base_dir, pb_scene *scene, pb_error *err)
{
    jctx c;
    memset(&c, 0, sizeof c);
    c.file = file;
    c.base_dir = base_dir;
    c.err = err;
    const char *nul = memchr(text, '\0', text_size);
    if (nul != NULL)
        return syntax_error(&c, text, text_size, nul);
    /* A UTF-8 byte order mark, as some editors write, is not JSON; skip it. */
    size_t skip = text_size >= 3 && memcmp(text, "\xEF\xBB\xBF", 3) == 0 ? 3 : 0;
    const char *end = NULL;
    /* text_size + 1: cJSON requires the terminating NUL inside the length
     * to accept the document as complete (require_null_terminated). */
    cJSON *root = cJSON_ParseWithLengthOpts(text + skip, text_size - skip + 1, &end, 1);
    if (root == NULL)
        return syntax_error(&c, text, text_size, end);
    pb_result r = parse_root(&c, root, scene);
    cJSON_Delete(root);
    return r;
}
