/* The _paintbake extension module: its function table, its initialisation
 * (numpy's C API, the types and the exception classes of the other files),
 * and the argument converters every object shares (sample modes, rates,
 * names or indices, enum-valued options), so each is parsed one way.
 */
#define PBPY_MODULE_FILE
#include "pbpy.h"

#include <stdarg.h>

int pbpy_mode_arg(PyObject *arg, pb_sample_mode *out)
{
    static const char *const names[] = {"centers", "vertices", NULL};
    int mode = 0;
    if (pbpy_choice_arg(arg, "mode", names, &mode) < 0)
        return -1;
    *out = (pb_sample_mode)mode;
    return 0;
}

const char *pbpy_mode_name(pb_sample_mode mode)
{
    return mode == PB_SAMPLE_VERTICES ? "vertices" : "centers";
}

int pbpy_choice_arg(PyObject *arg, const char *what, const char *const *names, int *out)
{
    if (PyUnicode_Check(arg)) {
        const char *s = PyUnicode_AsUTF8(arg);
        if (!s)
            return -1;
        for (int i = 0; names[i]; i++) {
            if (strcmp(s, names[i]) == 0) {
                *out = i;
                return 0;
            }
        }
    }
    PyObject *choices = PyUnicode_FromString("");
    for (int i = 0; choices && names[i]; i++) {
        PyObject *next = PyUnicode_FromFormat("%U%s'%s'", choices, i ? ", " : "", names[i]);
        Py_SETREF(choices, next);
    }
    if (choices) {
        PyErr_Format(PyExc_ValueError, "%s must be one of %U, not %R", what, choices, arg);
        Py_DECREF(choices);
    }
    return -1;
}

static int rate_args(PyObject *level, PyObject *rate, uint32_t *out)
{
    int have_level = level && level != Py_None, have_rate = rate && rate != Py_None;
    if (have_level == have_rate) {
        PyErr_SetString(PyExc_TypeError, "give exactly one of level= and rate=");
        return -1;
    }
    long value = PyLong_AsLong(have_level ? level : rate);
    if (value == -1 && PyErr_Occurred())
        return -1;
    if (have_level) {
        if (value < 0 || value > 12) {
            PyErr_Format(PyExc_ValueError, "level must be in 0..12, not %ld", value);
            return -1;
        }
        *out = 1u << value;
        return 0;
    }
    if (value < 1 || value > (long)PB_MAX_DICE_RATE) {
        PyErr_Format(PyExc_ValueError, "rate must be in 1..%u, not %ld", (unsigned)PB_MAX_DICE_RATE,
                     value);
        return -1;
    }
    *out = (uint32_t)value;
    return 0;
}

int pbpy_grid_args(PyObject *level, PyObject *rate, PyObject *mode, uint32_t *out_rate,
                   pb_sample_mode *out_mode)
{
    *out_mode = PB_SAMPLE_CENTERS;
    if (rate_args(level, rate, out_rate) < 0)
        return -1;
    return mode ? pbpy_mode_arg(mode, out_mode) : 0;
}

PyObject *pbpy_list(size_t count, PyObject *(*item)(const void *user, size_t i), const void *user)
{
    PyObject *list = PyList_New((Py_ssize_t)count);
    for (size_t i = 0; list && i < count; i++) {
        PyObject *value = item(user, i);
        if (!value) {
            Py_CLEAR(list);
            break;
        }
        PyList_SET_ITEM(list, (Py_ssize_t)i, value);
    }
    return list;
}

int pbpy_name_or_index(PyObject *arg, const void *owner, pbpy_find_fn find, size_t count,
                       const char *what, size_t *out)
{
    if (PyUnicode_Check(arg)) {
        const char *name = PyUnicode_AsUTF8(arg);
        if (!name)
            return -1;
        pb_error err;
        pb_error_clear(&err);
        if (find(owner, name, out, &err) != PB_OK) {
            pbpy_raise(&err);
            return -1;
        }
        return 0;
    }
    if (PyIndex_Check(arg)) {
        Py_ssize_t index = PyNumber_AsSsize_t(arg, PyExc_OverflowError);
        if (index == -1 && PyErr_Occurred())
            return -1;
        if (index < 0 || (size_t)index >= count) {
            pb_error err;
            pb_error_clear(&err);
            pb_error_set(&err, PB_ERR_NOT_FOUND, NULL, 0, "%s index %zd out of range (0..%zu)",
                         what, index, count ? count - 1 : 0);
            pbpy_raise(&err);
            return -1;
        }
        *out = (size_t)index;
        return 0;
    }
    PyErr_Format(PyExc_TypeError, "%s must be a name (str) or an index (int), not %.100s", what,
                 Py_TYPE(arg)->tp_name);
    return -1;
}

PyObject *pbpy_dict(const char *key, ...)
{
    PyObject *dict = PyDict_New();
    va_list ap;
    va_start(ap, key);
    int failed = dict == NULL;
    for (const char *k = key; k; k = va_arg(ap, const char *)) {
        PyObject *value = va_arg(ap, PyObject *);
        if (!value || failed || PyDict_SetItemString(dict, k, value) < 0)
            failed = 1;
        Py_XDECREF(value);
    }
    va_end(ap);
    if (failed) {
        Py_XDECREF(dict);
        if (!PyErr_Occurred())
            PyErr_NoMemory();
        return NULL;
    }
    return dict;
}

static PyObject *version(PyObject *self, PyObject *unused)
{
    (void)self;
    (void)unused;
    return PyUnicode_FromString(pb_version_string());
}

static PyMethodDef module_methods[] = {
    {"version", version, METH_NOARGS, "version() -> str\n\nThe C library's version."},
    {"bake", (PyCFunction)(void (*)(void))pbpy_bake, METH_VARARGS | METH_KEYWORDS,
     "bake(scene, out, *, progress=None, **options) -> dict\n\n"
     "Bakes every subdiv and variable of `scene` into directory `out` (see\n"
     "docs/python.md for the options).  Returns the bake's statistics."},
    {"render", (PyCFunction)(void (*)(void))pbpy_render, METH_VARARGS | METH_KEYWORDS,
     "render(geometry, paint, subdiv, variable, camera, width, height, **options)\n"
     "    -> numpy.ndarray\n\n"
     "Renders `geometry` shaded with `paint` (a Scene: live paint, or a Sampler:\n"
     "a bake) into a float32 (height, width, 4) linear RGBA image."},
    {"grid_uv", (PyCFunction)(void (*)(void))pbpy_grid_uv, METH_VARARGS | METH_KEYWORDS,
     "grid_uv(level=None, rate=None, mode='centers') -> numpy.ndarray\n\n"
     "The (u, v) of every point of a grid, (points, 2) float64, in dice order."},
    {"_raise_error", (PyCFunction)(void (*)(void))pbpy_raise_error_py, METH_VARARGS | METH_KEYWORDS,
     "_raise_error(code, message, file='', line=0, location='')\n\n"
     "Raises the exception of a C failure with this record (for tests)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT,
    "_paintbake",
    "The C extension of paintbake (import paintbake, not this).",
    -1,
    module_methods,
    NULL,
    NULL,
    NULL,
    NULL,
};

PyMODINIT_FUNC PyInit__paintbake(void);

PyMODINIT_FUNC PyInit__paintbake(void)
{
    import_array();
    PyObject *module = PyModule_Create(&module_def);
    if (!module)
        return NULL;
    if (pbpy_errors_init(module) < 0 || pbpy_mesh_init_type(module) < 0 ||
        pbpy_subdiv_init_type(module) < 0 || pbpy_scene_init_type(module) < 0 ||
        pbpy_sampler_init_type(module) < 0 || pbpy_render_init_types(module) < 0 ||
        PyModule_AddIntConstant(module, "MAX_DICE_RATE", (long)PB_MAX_DICE_RATE) < 0) {
        Py_DECREF(module);
        return NULL;
    }
    return module;
}
