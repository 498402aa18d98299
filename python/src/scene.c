/* paintbake.Scene: a projection-paint scene file (pb_scene_read) and its live
 * paint.
 *
 * The scene tree is immutable, so its subdivs, poses, views and variables
 * are presented as Subdiv objects that borrow the scene's surfaces (keeping
 * the Scene alive) and plain dicts and lists built on access.  eval() shades
 * with the live shader (pb_shader_create_live), built once on first use
 * (its depth maps are the expensive part) and shared by every later eval()
 * and render(): a pb_shader is immutable, so threads may shade with it at
 * once, each call with its own workspace.
 */
#include "pbpy.h"

#include <math.h>
#include <string.h>

static pb_result find_scene_subdiv(const void *scene, const char *name, size_t *out, pb_error *err)
{
    return pb_scene_find_subdiv(scene, name, out, err);
}

static pb_result find_scene_variable(const void *scene, const char *name, size_t *out,
                                     pb_error *err)
{
    return pb_scene_find_variable(scene, name, out, err);
}

int pbpy_scene_subdiv_arg(const pb_scene *scene, PyObject *arg, size_t *out)
{
    return pbpy_name_or_index(arg, scene, find_scene_subdiv, scene->subdiv_count, "subdiv", out);
}

int pbpy_scene_variable_arg(const pb_scene *scene, PyObject *arg, size_t *out)
{
    return pbpy_name_or_index(arg, scene, find_scene_variable, scene->variable_count, "variable",
                              out);
}

static PyObject *scene_read(PyObject *cls, PyObject *args, PyObject *kwargs)
{
    static char *keywords[] = {"path", "no_images", "max_file_bytes", NULL};
    PyObject *path = NULL;
    int no_images = 0;
    Py_ssize_t max_file_bytes = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "O&|$pn", keywords, PyUnicode_FSConverter, &path,
                                     &no_images, &max_file_bytes))
        return NULL;
    pb_scene_read_options options;
    memset(&options, 0, sizeof options);
    options.flags = no_images ? PB_SCENE_READ_NO_IMAGES : 0;
    options.max_file_bytes = max_file_bytes > 0 ? (size_t)max_file_bytes : 0;
    pb_scene *scene = NULL;
    pb_error err;
    pb_error_clear(&err);
    pb_result r;
    Py_BEGIN_ALLOW_THREADS r = pb_scene_read(PyBytes_AS_STRING(path), &options, &scene, &err);
    Py_END_ALLOW_THREADS Py_DECREF(path);
    if (r != PB_OK)
        return pbpy_raise(&err);
    pbpy_scene *self = (pbpy_scene *)((PyTypeObject *)cls)->tp_alloc((PyTypeObject *)cls, 0);
    if (!self) {
        pb_scene_destroy(scene);
        return NULL;
    }
    self->scene = scene;
    self->live = NULL;
    return (PyObject *)self;
}

static void scene_dealloc(pbpy_scene *self)
{
    pb_shader_destroy(self->live);
    pb_scene_destroy(self->scene);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

pb_shader *pbpy_scene_live_shader(pbpy_scene *self)
{
    if (self->live)
        return self->live;
    pb_shader *shader = NULL;
    pb_error err;
    pb_error_clear(&err);
    pb_result r;
    pb_live_options options;
    memset(&options, 0, sizeof options);
    Py_BEGIN_ALLOW_THREADS r = pb_shader_create_live(self->scene, &options, &shader, &err);
    Py_END_ALLOW_THREADS if (r != PB_OK)
    {
        pbpy_raise(&err);
        return NULL;
    }
    /* Another thread may have built one while this one did. */
    if (self->live)
        pb_shader_destroy(shader);
    else
        self->live = shader;
    return self->live;
}

static PyObject *scene_path(pbpy_scene *self, void *unused)
{
    (void)unused;
    return PyUnicode_DecodeFSDefault(self->scene->path);
}

static const char *const colorspace_names[] = {"linear", "srgb"};

static PyObject *variable_item(const void *scene, size_t v)
{
    const pb_scene_variable *var = &((const pb_scene *)scene)->variables[v];
    PyObject *defaults = PyTuple_New(var->channels);
    for (uint32_t c = 0; defaults && c < var->channels; c++)
        PyTuple_SET_ITEM(defaults, c, PyFloat_FromDouble(var->default_value[c]));
    return pbpy_dict("name", PyUnicode_FromString(var->name), "channels",
                     PyLong_FromUnsignedLong(var->channels), "default", defaults, "colorspace",
                     PyUnicode_FromString(colorspace_names[var->colorspace]), NULL);
}

static PyObject *scene_variables(pbpy_scene *self, void *unused)
{
    (void)unused;
    return pbpy_list(self->scene->variable_count, variable_item, self->scene);
}

static PyObject *subdiv_item(const void *scene_object, size_t i)
{
    const pbpy_scene *self = scene_object;
    return pbpy_subdiv_borrowed((PyObject *)self, self->scene->subdivs[i].subdiv, (Py_ssize_t)i,
                                -1);
}

static PyObject *scene_subdivs(pbpy_scene *self, void *unused)
{
    (void)unused;
    return pbpy_list(self->scene->subdiv_count, subdiv_item, self);
}

/* {variable name: path} of the variables a view paints. */
static PyObject *view_paint(const pb_scene *s, const pb_scene_view *view, int resolved)
{
    PyObject *dict = PyDict_New();
    for (size_t v = 0; dict && v < s->variable_count; v++) {
        const char *file = resolved ? view->paint_paths[v] : view->paint_files[v];
        if (!file)
            continue;
        PyObject *value = PyUnicode_DecodeFSDefault(file);
        if (!value || PyDict_SetItemString(dict, s->variables[v].name, value) < 0)
            Py_CLEAR(dict);
        Py_XDECREF(value);
    }
    return dict;
}

typedef struct pose_source {
    PyObject *scene_object;
    const pb_scene *scene;
    size_t subdiv_index;
    const pb_scene_pose *pose; /* for view_item */
} pose_source;

static PyObject *view_item(const void *user, size_t v)
{
    const pose_source *source = user;
    const pb_scene_view *view = &source->pose->views[v];
    return pbpy_dict(
        "name", PyUnicode_FromString(view->name), "width", PyLong_FromUnsignedLong(view->width),
        "height", PyLong_FromUnsignedLong(view->height), "camera", pbpy_camera_new(&view->camera),
        "paint_files", view_paint(source->scene, view, 0), "paint_paths",
        view_paint(source->scene, view, 1), NULL);
}

static PyObject *pose_item(const void *user, size_t p)
{
    const pose_source *source = user;
    const pb_scene_pose *pose = &source->scene->subdivs[source->subdiv_index].poses[p];
    pose_source views = *source;
    views.pose = pose;
    return pbpy_dict("name", PyUnicode_FromString(pose->name), "mesh_file",
                     PyUnicode_DecodeFSDefault(pose->mesh_file), "mesh_path",
                     PyUnicode_DecodeFSDefault(pose->mesh_path), "subdiv",
                     pbpy_subdiv_borrowed(source->scene_object, pose->subdiv,
                                          (Py_ssize_t)source->subdiv_index, (Py_ssize_t)p),
                     "views", pbpy_list(pose->view_count, view_item, &views), NULL);
}

PyObject *pbpy_scene_poses(PyObject *scene_object, size_t subdiv_index)
{
    const pb_scene *s = ((pbpy_scene *)scene_object)->scene;
    pose_source source = {scene_object, s, subdiv_index, NULL};
    return pbpy_list(s->subdivs[subdiv_index].pose_count, pose_item, &source);
}

static const char *const composite_names[] = {"blend", "over"};

static PyObject *scene_options(pbpy_scene *self, void *unused)
{
    (void)unused;
    const pb_scene_options *o = &self->scene->options;
    return Py_BuildValue("{s:d,s:d,s:d,s:I,s:s,s:I}", "feather_start_deg", o->feather_start_deg,
                         "feather_end_deg", o->feather_end_deg, "occlusion_bias", o->occlusion_bias,
                         "occlusion_filter", (unsigned)o->occlusion_filter, "composite",
                         composite_names[o->composite], "max_resolution",
                         (unsigned)o->max_resolution);
}

static PyObject *scene_subdiv(pbpy_scene *self, PyObject *arg)
{
    size_t index = 0;
    if (pbpy_scene_subdiv_arg(self->scene, arg, &index) < 0)
        return NULL;
    return pbpy_subdiv_borrowed((PyObject *)self, self->scene->subdivs[index].subdiv,
                                (Py_ssize_t)index, -1);
}

/* Shades every quad of `subdiv` into consecutive blocks of `out`, NaN for
 * quads without surface. */
static pb_result shade_all(const pb_shader *shader, const pb_subdiv *surface, size_t subdiv,
                           size_t variable, uint32_t rate, pb_sample_mode mode, float *out,
                           pb_error *err)
{
    pb_shader_workspace *workspace = NULL;
    pb_result r = pb_shader_workspace_create(shader, &workspace, err);
    const size_t block = pb_shader_grid_output_count(shader, variable, rate, mode);
    const size_t quads = pb_subdiv_quad_count(surface);
    for (size_t q = 0; q < quads && r == PB_OK; q++) {
        float *at = out + q * block;
        if (!pb_subdiv_ptex_has_surface(surface, (uint32_t)q)) {
            for (size_t i = 0; i < block; i++)
                at[i] = NAN;
            continue;
        }
        r = pb_shader_shade_grid(shader, subdiv, (uint32_t)q, rate, mode, variable, workspace, at,
                                 err);
    }
    pb_shader_workspace_destroy(workspace);
    return r;
}

static PyObject *scene_eval(pbpy_scene *self, PyObject *args, PyObject *kwargs)
{
    static char *keywords[] = {"subdiv", "variable", "rate", "level", "mode", NULL};
    PyObject *subdiv_arg = NULL, *var_arg = NULL, *rate_arg = NULL, *level = NULL, *mode_arg = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OO|O$OO", keywords, &subdiv_arg, &var_arg,
                                     &rate_arg, &level, &mode_arg))
        return NULL;
    size_t subdiv = 0, variable = 0;
    uint32_t rate = 0;
    pb_sample_mode mode = PB_SAMPLE_CENTERS;
    if (pbpy_scene_subdiv_arg(self->scene, subdiv_arg, &subdiv) < 0 ||
        pbpy_scene_variable_arg(self->scene, var_arg, &variable) < 0 ||
        pbpy_grid_args(level, rate_arg, mode_arg, &rate, &mode) < 0)
        return NULL;
    pb_shader *shader = pbpy_scene_live_shader(self);
    if (!shader)
        return NULL;
    const pb_subdiv *surface = self->scene->subdivs[subdiv].subdiv;
    npy_intp dims[3] = {(npy_intp)pb_subdiv_quad_count(surface),
                        (npy_intp)pb_grid_point_count(rate, mode),
                        (npy_intp)self->scene->variables[variable].channels + 1};
    PyObject *array = PyArray_SimpleNew(3, dims, NPY_FLOAT32);
    if (!array)
        return NULL;
    float *out = PyArray_DATA((PyArrayObject *)array);
    pb_error err;
    pb_error_clear(&err);
    pb_result r;
    Py_BEGIN_ALLOW_THREADS r = shade_all(shader, surface, subdiv, variable, rate, mode, out, &err);
    Py_END_ALLOW_THREADS if (r != PB_OK)
    {
        Py_DECREF(array);
        return pbpy_raise(&err);
    }
    return array;
}

static PyObject *scene_repr(pbpy_scene *self)
{
    return PyUnicode_FromFormat("<paintbake.Scene %s: %zu subdivs, %zu variables>",
                                self->scene->path, self->scene->subdiv_count,
                                self->scene->variable_count);
}

static PyMethodDef scene_methods[] = {
    {"read", (PyCFunction)(void (*)(void))scene_read, METH_VARARGS | METH_KEYWORDS | METH_CLASS,
     "Scene.read(path, *, no_images=False, max_file_bytes=0) -> Scene\n\n"
     "Reads, validates and loads a scene file (docs/scene-format.md): its meshes,\n"
     "surfaces and paint images (unless no_images)."},
    {"subdiv", (PyCFunction)scene_subdiv, METH_O,
     "subdiv(name_or_index) -> Subdiv\n\nOne subdiv of the scene."},
    {"eval", (PyCFunction)(void (*)(void))scene_eval, METH_VARARGS | METH_KEYWORDS,
     "eval(subdiv, variable, rate=None, *, level=None, mode='centers') -> numpy.ndarray\n\n"
     "The live projection paint of `variable` on every micropolygon of `subdiv`:\n"
     "float32 (quads, points, channels + 1), the last column the coverage; quads\n"
     "without surface are NaN.  The values of 'paintbake eval'."},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef scene_getset[] = {
    {"path", (getter)scene_path, NULL, "The scene file as given.", NULL},
    {"variables", (getter)scene_variables, NULL,
     "list of dicts: name, channels, default, colorspace.", NULL},
    {"subdivs", (getter)scene_subdivs, NULL,
     "list of Subdiv (each with .name and .poses), in file order.", NULL},
    {"options", (getter)scene_options, NULL, "dict: the scene's evaluation options.", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

PyTypeObject pbpy_scene_type = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "paintbake.Scene",
    .tp_basicsize = sizeof(pbpy_scene),
    .tp_dealloc = (destructor)scene_dealloc,
    .tp_repr = (reprfunc)scene_repr,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "A projection-paint scene (immutable).  Make one with Scene.read(path).",
    .tp_methods = scene_methods,
    .tp_getset = scene_getset,
};

int pbpy_scene_init_type(PyObject *module)
{
    if (PyType_Ready(&pbpy_scene_type) < 0)
        return -1;
    return PyModule_AddObjectRef(module, "Scene", (PyObject *)&pbpy_scene_type);
}
