/* paintbake.Camera and paintbake.render(): the preview renderer
 * (pb_render_run) from Python.
 *
 * A Camera is a pb_camera by value (plain, immutable data).  render() shades
 * through a pb_shader made from what it is given: a Scene's live shader
 * (built once per Scene and kept) or a Sampler's baked shader (made for the
 * call: it borrows the sampler, which stays busy, so it cannot be closed
 * under the render).  The render runs with the GIL released and returns a
 * numpy copy of the linear RGBA image.
 */
#include "pbpy.h"

#include <string.h>

PyObject *pbpy_camera_new(const pb_camera *camera)
{
    pbpy_camera *self = PyObject_New(pbpy_camera, &pbpy_camera_type);
    if (self)
        self->camera = *camera;
    return (PyObject *)self;
}

static void camera_dealloc(pbpy_camera *self)
{
    PyObject_Free(self);
}

/* Reads a vector of `n` doubles from any sequence or array. */
static int doubles_arg(PyObject *object, double *out, npy_intp n, const char *name)
{
    PyArrayObject *array = (PyArrayObject *)PyArray_FROMANY(
        object, NPY_FLOAT64, 1, 2, NPY_ARRAY_C_CONTIGUOUS | NPY_ARRAY_ALIGNED);
    if (!array || PyArray_SIZE(array) != n) {
        Py_XDECREF(array);
        PyErr_Format(PyExc_ValueError, "%s must hold %zd numbers", name, (Py_ssize_t)n);
        return -1;
    }
    memcpy(out, PyArray_DATA(array), (size_t)n * sizeof(double));
    Py_DECREF(array);
    return 0;
}

/* fov_y_deg= xor ortho_height= into a projection and its parameter. */
static int projection_args(PyObject *fov, PyObject *ortho, pb_projection *projection, double *param)
{
    int have_fov = fov && fov != Py_None, have_ortho = ortho && ortho != Py_None;
    if (have_fov == have_ortho) {
        PyErr_SetString(PyExc_TypeError,
                        "give exactly one of fov_y_deg= (perspective) and ortho_height=");
        return -1;
    }
    *projection = have_fov ? PB_PROJECTION_PERSPECTIVE : PB_PROJECTION_ORTHOGRAPHIC;
    *param = PyFloat_AsDouble(have_fov ? fov : ortho);
    return *param == -1.0 && PyErr_Occurred() ? -1 : 0;
}

static PyObject *camera_result(pb_result r, const pb_camera *camera, const pb_error *err)
{
    return r == PB_OK ? pbpy_camera_new(camera) : pbpy_raise(err);
}

static PyObject *camera_look_at(PyObject *cls, PyObject *args, PyObject *kwargs)
{
    (void)cls;
    static char *keywords[] = {"eye", "look_at", "up", "fov_y_deg", "ortho_height", NULL};
    PyObject *eye_arg = NULL, *at_arg = NULL, *up_arg = NULL, *fov = NULL, *ortho = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOO|$OO", keywords, &eye_arg, &at_arg, &up_arg,
                                     &fov, &ortho))
        return NULL;
    double eye[3], at[3], up[3], param = 0;
    pb_projection projection = PB_PROJECTION_PERSPECTIVE;
    if (doubles_arg(eye_arg, eye, 3, "eye") < 0 || doubles_arg(at_arg, at, 3, "look_at") < 0 ||
        doubles_arg(up_arg, up, 3, "up") < 0 ||
        projection_args(fov, ortho, &projection, &param) < 0)
        return NULL;
    pb_camera camera;
    memset(&camera, 0, sizeof camera);
    pb_error err;
    pb_error_clear(&err);
    return camera_result(pb_camera_look_at(eye, at, up, projection, param, &camera, &err), &camera,
                         &err);
}

static PyObject *camera_from_matrix(PyObject *cls, PyObject *args, PyObject *kwargs)
{
    (void)cls;
    static char *keywords[] = {"world_to_camera", "fov_y_deg", "ortho_height", NULL};
    PyObject *matrix_arg = NULL, *fov = NULL, *ortho = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "O|$OO", keywords, &matrix_arg, &fov, &ortho))
        return NULL;
    double matrix[16], param = 0;
    pb_projection projection = PB_PROJECTION_PERSPECTIVE;
    if (doubles_arg(matrix_arg, matrix, 16, "world_to_camera") < 0 ||
        projection_args(fov, ortho, &projection, &param) < 0)
        return NULL;
    pb_camera camera;
    memset(&camera, 0, sizeof camera);
    pb_error err;
    pb_error_clear(&err);
    return camera_result(pb_camera_from_matrix(matrix, projection, param, &camera, &err), &camera,
                         &err);
}

static PyObject *doubles_array(const double *values, int rank, npy_intp *dims)
{
    PyObject *array = PyArray_SimpleNew(rank, dims, NPY_FLOAT64);
    if (array)
        memcpy(PyArray_DATA((PyArrayObject *)array), values,
               (size_t)PyArray_SIZE((PyArrayObject *)array) * sizeof(double));
    return array;
}

static PyObject *camera_get(pbpy_camera *self, void *which)
{
    const pb_camera *c = &self->camera;
    npy_intp matrix[2] = {4, 4}, vector = 3;
    switch ((int)(intptr_t)which) {
    case 0:
        return PyUnicode_FromString(c->projection == PB_PROJECTION_ORTHOGRAPHIC ? "orthographic"
                                                                                : "perspective");
    case 1:
        return doubles_array(c->world_to_camera, 2, matrix);
    case 2:
        return doubles_array(c->camera_to_world, 2, matrix);
    case 3:
        return doubles_array(c->eye, 1, &vector);
    case 4:
        return doubles_array(c->forward, 1, &vector);
    case 5:
        return doubles_array(c->up, 1, &vector);
    case 6:
        return doubles_array(c->right, 1, &vector);
    case 7:
        return PyFloat_FromDouble(c->fov_y_deg);
    default:
        return PyFloat_FromDouble(c->ortho_height);
    }
}

static PyObject *camera_project(pbpy_camera *self, PyObject *args)
{
    PyObject *point_arg = NULL;
    unsigned int width = 0, height = 0;
    if (!PyArg_ParseTuple(args, "OII", &point_arg, &width, &height))
        return NULL;
    double P[3], x = 0, y = 0, depth = 0;
    if (doubles_arg(point_arg, P, 3, "P") < 0)
        return NULL;
    pb_camera_project(&self->camera, width, height, P, &x, &y, &depth);
    return Py_BuildValue("(ddd)", x, y, depth);
}

static PyMethodDef camera_methods[] = {
    {"look_at", (PyCFunction)(void (*)(void))camera_look_at,
     METH_VARARGS | METH_KEYWORDS | METH_CLASS,
     "Camera.look_at(eye, look_at, up, *, fov_y_deg=None, ortho_height=None) -> Camera\n\n"
     "A perspective (fov_y_deg: the full vertical field of view) or orthographic\n"
     "camera at `eye` looking at `look_at`."},
    {"from_matrix", (PyCFunction)(void (*)(void))camera_from_matrix,
     METH_VARARGS | METH_KEYWORDS | METH_CLASS,
     "Camera.from_matrix(world_to_camera, *, fov_y_deg=None, ortho_height=None) -> Camera\n\n"
     "A camera from a rigid row-major 4x4 world-to-camera matrix."},
    {"project", (PyCFunction)camera_project, METH_VARARGS,
     "project(P, width, height) -> (x, y, depth)\n\n"
     "Pixel position and view depth of world point P (x, y NaN behind the camera)."},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef camera_getset[] = {
    {"projection", (getter)camera_get, NULL, "'perspective' or 'orthographic'.", (void *)0},
    {"world_to_camera", (getter)camera_get, NULL, "4x4 float64, row-major.", (void *)1},
    {"camera_to_world", (getter)camera_get, NULL, "4x4 float64, its inverse.", (void *)2},
    {"eye", (getter)camera_get, NULL, "The camera origin.", (void *)3},
    {"forward", (getter)camera_get, NULL, "The unit direction it looks along.", (void *)4},
    {"up", (getter)camera_get, NULL, "The unit direction of image up.", (void *)5},
    {"right", (getter)camera_get, NULL, "The unit direction of image right.", (void *)6},
    {"fov_y_deg", (getter)camera_get, NULL, "Perspective: full vertical field of view.", (void *)7},
    {"ortho_height", (getter)camera_get, NULL, "Orthographic: world height of the image.",
     (void *)8},
    {NULL, NULL, NULL, NULL, NULL},
};

PyTypeObject pbpy_camera_type = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "paintbake.Camera",
    .tp_basicsize = sizeof(pbpy_camera),
    .tp_dealloc = (destructor)camera_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "A pinhole or orthographic camera (immutable).  Make one with\n"
              "Camera.look_at() or Camera.from_matrix(), or take a scene view's.",
    .tp_methods = camera_methods,
    .tp_getset = camera_getset,
};

static PyObject *render_stats_dict(const pb_render_stats *s)
{
    return Py_BuildValue(
        "{s:d,s:d,s:d,s:d,s:K,s:K,s:K,s:K,s:K,s:K,s:I,s:I,s:I}", "dice_seconds", s->dice_seconds,
        "shade_seconds", s->shade_seconds, "raster_seconds", s->raster_seconds, "wall_seconds",
        s->wall_seconds, "quads_drawn", (unsigned long long)s->quads_drawn, "quads_culled",
        (unsigned long long)s->quads_culled, "quads_backfacing",
        (unsigned long long)s->quads_backfacing, "quads_holes", (unsigned long long)s->quads_holes,
        "points_shaded", (unsigned long long)s->points_shaded, "pixels_covered",
        (unsigned long long)s->pixels_covered, "min_rate", (unsigned)s->min_rate, "max_rate_used",
        (unsigned)s->max_rate_used, "threads_used", (unsigned)s->threads_used);
}

typedef struct render_args {
    PyObject *geometry, *paint, *subdiv, *variable, *camera, *lighting, *ambient, *background;
    unsigned int width, height, max_rate, threads;
    double mp_size;
    int cull_backfaces, show_coverage, want_stats;
} render_args;

static int render_options(const render_args *a, pb_render_options *o)
{
    static const char *const lightings[] = {"lit", "unlit", NULL};
    o->camera = ((pbpy_camera *)a->camera)->camera;
    o->width = a->width;
    o->height = a->height;
    o->mp_size = a->mp_size;
    o->max_rate = a->max_rate;
    o->thread_count = a->threads;
    o->cull_backfaces = a->cull_backfaces;
    o->show_coverage = a->show_coverage;
    int lighting = 0;
    if (a->lighting && pbpy_choice_arg(a->lighting, "lighting", lightings, &lighting) < 0)
        return -1;
    o->lighting = (pb_render_lighting)lighting;
    if (a->ambient && a->ambient != Py_None) {
        o->ambient = PyFloat_AsDouble(a->ambient);
        if (o->ambient == -1.0 && PyErr_Occurred())
            return -1;
        if (o->ambient == 0.0)
            o->ambient = PB_RENDER_AMBIENT_NONE; /* 0 asked for: none, not the default */
    }
    if (a->background) {
        double rgb[3];
        if (doubles_arg(a->background, rgb, 3, "background") < 0)
            return -1;
        for (int c = 0; c < 3; c++)
            o->background[c] = (float)rgb[c];
    }
    return 0;
}

PyObject *pbpy_render(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    static char *keywords[] = {
        "geometry", "paint",          "subdiv",        "variable", "camera",  "width",
        "height",   "mp_size",        "max_rate",      "lighting", "ambient", "background",
        "threads",  "cull_backfaces", "show_coverage", "stats",    NULL};
    render_args a;
    memset(&a, 0, sizeof a);
    if (!PyArg_ParseTupleAndKeywords(
            args, kwargs, "O!OOOO!II|$dIOOOIppp", keywords, &pbpy_subdiv_type, &a.geometry,
            &a.paint, &a.subdiv, &a.variable, &pbpy_camera_type, &a.camera, &a.width, &a.height,
            &a.mp_size, &a.max_rate, &a.lighting, &a.ambient, &a.background, &a.threads,
            &a.cull_backfaces, &a.show_coverage, &a.want_stats))
        return NULL;
    pb_render_options options;
    memset(&options, 0, sizeof options);
    if (render_options(&a, &options) < 0)
        return NULL;

    pb_shader *shader = NULL;
    pbpy_sampler *sampler = NULL;
    size_t subdiv = 0, variable = 0;
    pb_error err;
    pb_error_clear(&err);
    if (PyObject_TypeCheck(a.paint, &pbpy_scene_type)) {
        pbpy_scene *scene = (pbpy_scene *)a.paint;
        if (pbpy_scene_subdiv_arg(scene->scene, a.subdiv, &subdiv) < 0 ||
            pbpy_scene_variable_arg(scene->scene, a.variable, &variable) < 0)
            return NULL;
        shader = pbpy_scene_live_shader(scene);
        if (!shader)
            return NULL;
    } else if (PyObject_TypeCheck(a.paint, &pbpy_sampler_type)) {
        sampler = (pbpy_sampler *)a.paint;
        pb_sampler *s = pbpy_sampler_handle(sampler);
        if (!s || pbpy_sampler_subdiv_arg(s, a.subdiv, &subdiv) < 0 ||
            pbpy_sampler_variable_arg(s, a.variable, &variable) < 0)
            return NULL;
        if (pb_sampler_create_shader(s, &shader, &err) != PB_OK)
            return pbpy_raise(&err);
        sampler->busy++;
    } else {
        PyErr_Format(PyExc_TypeError,
                     "paint must be a Scene (live) or a Sampler (baked), not %.100s",
                     Py_TYPE(a.paint)->tp_name);
        return NULL;
    }
    pb_image *image = NULL;
    pb_render_stats stats;
    memset(&stats, 0, sizeof stats);
    pb_result r;
    const pb_subdiv *geometry = ((pbpy_subdiv *)a.geometry)->subdiv;
    Py_BEGIN_ALLOW_THREADS r =
        pb_render_run(geometry, shader, subdiv, variable, &options, &image, &stats, &err);
    Py_END_ALLOW_THREADS if (sampler)
    {
        sampler->busy--;
        pb_shader_destroy(shader);
    }
    if (r != PB_OK)
        return pbpy_raise(&err);
    npy_intp dims[3] = {(npy_intp)image->height, (npy_intp)image->width, (npy_intp)image->channels};
    PyObject *array = PyArray_SimpleNew(3, dims, NPY_FLOAT32);
    if (array)
        memcpy(PyArray_DATA((PyArrayObject *)array), image->pixels,
               (size_t)PyArray_SIZE((PyArrayObject *)array) * sizeof(float));
    pb_image_destroy(image);
    if (!array || !a.want_stats)
        return array;
    return Py_BuildValue("(NN)", array, render_stats_dict(&stats));
}

int pbpy_render_init_types(PyObject *module)
{
    if (PyType_Ready(&pbpy_camera_type) < 0)
        return -1;
    return PyModule_AddObjectRef(module, "Camera", (PyObject *)&pbpy_camera_type);
}
