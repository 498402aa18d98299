/* paintbake.Sampler: reads a bake back (pb_sampler_open) by grid or by point.
 *
 * The C sampler is internally synchronised, so every lookup runs with the
 * GIL released and any number of Python threads may share one Sampler.
 * point() is vectorised: its arguments are numpy arrays (or scalars, which
 * broadcast), converted once and then looked up in one C loop over
 * pb_sampler_point, so a million lookups cost about what the same C loop
 * does.  close() refuses to run while a lookup of another thread is in
 * flight (`busy` counts them, changed only under the GIL).
 */
#include "pbpy.h"

#include <math.h>
#include <string.h>

pb_sampler *pbpy_sampler_handle(pbpy_sampler *self)
{
    if (!self->sampler)
        PyErr_SetString(PyExc_ValueError, "the Sampler is closed");
    return self->sampler;
}

static pb_result find_sampler_subdiv(const void *sampler, const char *name, size_t *out,
                                     pb_error *err)
{
    return pb_sampler_find_subdiv(sampler, name, out, err);
}

static pb_result find_sampler_variable(const void *sampler, const char *name, size_t *out,
                                       pb_error *err)
{
    return pb_sampler_find_variable(sampler, name, out, err);
}

int pbpy_sampler_subdiv_arg(const pb_sampler *sampler, PyObject *arg, size_t *out)
{
    return pbpy_name_or_index(arg, sampler, find_sampler_subdiv, pb_sampler_subdiv_count(sampler),
                              "subdiv", out);
}

int pbpy_sampler_variable_arg(const pb_sampler *sampler, PyObject *arg, size_t *out)
{
    return pbpy_name_or_index(arg, sampler, find_sampler_variable,
                              pb_sampler_variable_count(sampler), "variable", out);
}

static int sampler_init(pbpy_sampler *self, PyObject *args, PyObject *kwargs)
{
    static char *keywords[] = {"path", "cache_bytes", "max_open_files", "compact_tiles", NULL};
    PyObject *path = NULL;
    Py_ssize_t cache_bytes = 0, max_open_files = 0;
    int compact = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "O&|$nnp", keywords, PyUnicode_FSConverter,
                                     &path, &cache_bytes, &max_open_files, &compact))
        return -1;
    if (cache_bytes < 0 || max_open_files < 0) {
        Py_DECREF(path);
        PyErr_SetString(PyExc_ValueError, "cache_bytes and max_open_files must be >= 0");
        return -1;
    }
    if (self->sampler) {
        Py_DECREF(path);
        PyErr_SetString(PyExc_RuntimeError, "Sampler.__init__ called twice");
        return -1;
    }
    pb_sampler_options options;
    memset(&options, 0, sizeof options);
    options.cache_bytes = (size_t)cache_bytes;
    options.max_open_files = (size_t)max_open_files;
    options.compact_tiles = compact;
    pb_error err;
    pb_error_clear(&err);
    pb_result r;
    pb_sampler *sampler = NULL;
    Py_BEGIN_ALLOW_THREADS r = pb_sampler_open(PyBytes_AS_STRING(path), &options, &sampler, &err);
    Py_END_ALLOW_THREADS Py_DECREF(path);
    if (r != PB_OK) {
        pbpy_raise(&err);
        return -1;
    }
    self->sampler = sampler;
    return 0;
}

static void sampler_dealloc(pbpy_sampler *self)
{
    pb_sampler_close(self->sampler);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyObject *sampler_close(pbpy_sampler *self, PyObject *unused)
{
    (void)unused;
    if (self->busy > 0) {
        PyErr_SetString(PyExc_RuntimeError, "the Sampler is in use by another thread");
        return NULL;
    }
    pb_sampler_close(self->sampler);
    self->sampler = NULL;
    Py_RETURN_NONE;
}

static PyObject *sampler_enter(pbpy_sampler *self, PyObject *unused)
{
    (void)unused;
    if (!pbpy_sampler_handle(self))
        return NULL;
    return Py_NewRef(self);
}

static PyObject *sampler_exit(pbpy_sampler *self, PyObject *args)
{
    (void)args;
    return sampler_close(self, NULL);
}

/* The grid of one ptex face, or NaN for a hole, into `out`. */
static pb_result grid_quads(pb_sampler *s, size_t subdiv, uint32_t first, size_t count,
                            uint32_t rate, pb_sample_mode mode, size_t variable, float *out,
                            pb_error *err)
{
    const size_t block = pb_sampler_grid_output_count(s, variable, rate, mode);
    for (size_t q = 0; q < count; q++) {
        pb_sampler_quad rec;
        pb_result r = pb_sampler_get_quad(s, subdiv, first + (uint32_t)q, &rec, err);
        if (r != PB_OK)
            return r;
        float *at = out + q * block;
        if (rec.k < 0 && count > 1) {
            for (size_t i = 0; i < block; i++)
                at[i] = NAN;
            continue;
        }
        r = pb_sampler_grid(s, subdiv, first + (uint32_t)q, rate, mode, variable, at, err);
        if (r != PB_OK)
            return r;
    }
    return PB_OK;
}

static PyObject *sampler_grid(pbpy_sampler *self, PyObject *args, PyObject *kwargs)
{
    static char *keywords[] = {"subdiv", "variable", "ptex", "rate", "level", "mode", NULL};
    PyObject *subdiv_arg = NULL, *var_arg = NULL, *ptex_arg = Py_None, *rate_arg = NULL,
             *level = NULL, *mode_arg = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OO|OO$OO", keywords, &subdiv_arg, &var_arg,
                                     &ptex_arg, &rate_arg, &level, &mode_arg))
        return NULL;
    pb_sampler *s = pbpy_sampler_handle(self);
    size_t subdiv = 0, variable = 0;
    uint32_t rate = 0;
    pb_sample_mode mode = PB_SAMPLE_CENTERS;
    if (!s || pbpy_sampler_subdiv_arg(s, subdiv_arg, &subdiv) < 0 ||
        pbpy_sampler_variable_arg(s, var_arg, &variable) < 0 ||
        pbpy_grid_args(level, rate_arg, mode_arg, &rate, &mode) < 0)
        return NULL;
    const size_t quads = pb_sampler_quad_count(s, subdiv);
    uint32_t first = 0;
    size_t count = quads;
    npy_intp dims[3] = {(npy_intp)quads, (npy_intp)pb_grid_point_count(rate, mode),
                        (npy_intp)pb_sampler_variable_channels(s, variable) + 1};
    int rank = 3;
    if (ptex_arg != Py_None) {
        unsigned long ptex = PyLong_AsUnsignedLong(ptex_arg);
        if (ptex == (unsigned long)-1 && PyErr_Occurred())
            return NULL;
        if (ptex > UINT32_MAX)
            return pbpy_raise_code(PB_ERR_NOT_FOUND, "ptex face out of range");
        first = (uint32_t)ptex;
        count = 1;
        rank = 2;
        dims[0] = dims[1];
        dims[1] = dims[2];
    }
    PyObject *array = PyArray_SimpleNew(rank, dims, NPY_FLOAT32);
    if (!array)
        return NULL;
    float *out = PyArray_DATA((PyArrayObject *)array);
    pb_error err;
    pb_error_clear(&err);
    pb_result r;
    self->busy++;
    Py_BEGIN_ALLOW_THREADS r = grid_quads(s, subdiv, first, count, rate, mode, variable, out, &err);
    Py_END_ALLOW_THREADS self->busy--;
    if (r != PB_OK) {
        Py_DECREF(array);
        return pbpy_raise(&err);
    }
    return array;
}

/* One argument of point(): a 0-d or 1-d array of `type`, with its length
 * and element stride (0 for a scalar, which broadcasts). */
typedef struct point_arg {
    PyArrayObject *array;
    const char *data;
    npy_intp length, stride;
} point_arg;

static int point_arg_from(PyObject *object, int type, const char *name, point_arg *out)
{
    out->array = (PyArrayObject *)PyArray_FROMANY(object, type, 0, 1, NPY_ARRAY_ALIGNED);
    if (!out->array) {
        PyErr_Format(PyExc_TypeError, "%s must be a scalar or a 1-d array of %s", name,
                     type == NPY_INT64 ? "integers" : "numbers");
        return -1;
    }
    out->data = PyArray_BYTES(out->array);
    out->length = PyArray_SIZE(out->array);
    out->stride =
        PyArray_NDIM(out->array) == 0 || out->length == 1 ? 0 : PyArray_STRIDE(out->array, 0);
    return 0;
}

#define POINT_ARG(a, i, type) (*(const type *)((a).data + (i) * (a).stride))

typedef struct point_job {
    pb_sampler *sampler;
    size_t subdiv, variable;
    point_arg args[6]; /* face, quad, u, v, du, dv */
    npy_intp count;
    size_t width; /* channels + 1 */
    float *out;
} point_job;

static pb_result point_loop(const point_job *job, pb_error *err)
{
    for (npy_intp i = 0; i < job->count; i++) {
        const int64_t face = POINT_ARG(job->args[0], i, int64_t);
        const int64_t quad = POINT_ARG(job->args[1], i, int64_t);
        pb_result r;
        if (face < 0 || face > UINT32_MAX || quad < 0 || quad > UINT32_MAX) {
            r = pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0, "face %lld quad %lld out of range",
                             (long long)face, (long long)quad);
        } else {
            r = pb_sampler_point(
                job->sampler, job->subdiv, (uint32_t)face, (uint32_t)quad, job->variable,
                POINT_ARG(job->args[2], i, double), POINT_ARG(job->args[3], i, double),
                POINT_ARG(job->args[4], i, double), POINT_ARG(job->args[5], i, double),
                job->out + (size_t)i * job->width, err);
        }
        if (r != PB_OK) {
            if (err->where[0] == '\0')
                pb_error_set_where(err, "lookup %lld", (long long)i);
            return r;
        }
    }
    return PB_OK;
}

static PyObject *sampler_point(pbpy_sampler *self, PyObject *args, PyObject *kwargs)
{
    static char *keywords[] = {"subdiv", "variable", "face", "quad", "u", "v", "du", "dv", NULL};
    static const char *const names[6] = {"face", "quad", "u", "v", "du", "dv"};
    PyObject *subdiv_arg = NULL, *var_arg = NULL, *objects[6] = {NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOOOOOOO", keywords, &subdiv_arg, &var_arg,
                                     &objects[0], &objects[1], &objects[2], &objects[3],
                                     &objects[4], &objects[5]))
        return NULL;
    point_job job;
    memset(&job, 0, sizeof job);
    job.sampler = pbpy_sampler_handle(self);
    if (!job.sampler || pbpy_sampler_subdiv_arg(job.sampler, subdiv_arg, &job.subdiv) < 0 ||
        pbpy_sampler_variable_arg(job.sampler, var_arg, &job.variable) < 0)
        return NULL;
    PyObject *result = NULL;
    int ok = 1;
    job.count = 1;
    for (int i = 0; i < 6 && ok; i++) {
        ok = point_arg_from(objects[i], i < 2 ? NPY_INT64 : NPY_FLOAT64, names[i], &job.args[i]) ==
             0;
        if (ok && job.args[i].length != 1) {
            if (job.count != 1 && job.args[i].length != job.count) {
                PyErr_Format(PyExc_ValueError,
                             "%s has %zd values where the others have %zd (give one "
                             "length, or scalars)",
                             names[i], (Py_ssize_t)job.args[i].length, (Py_ssize_t)job.count);
                ok = 0;
            }
            job.count = job.args[i].length;
        }
    }
    if (ok) {
        for (int i = 0; i < 6; i++)
            if (job.args[i].length == 0)
                job.count = 0;
        job.width = pb_sampler_variable_channels(job.sampler, job.variable) + 1;
        npy_intp dims[2] = {job.count, (npy_intp)job.width};
        result = PyArray_SimpleNew(2, dims, NPY_FLOAT32);
    }
    if (result) {
        job.out = PyArray_DATA((PyArrayObject *)result);
        pb_error err;
        pb_error_clear(&err);
        pb_result r;
        self->busy++;
        Py_BEGIN_ALLOW_THREADS r = point_loop(&job, &err);
        Py_END_ALLOW_THREADS self->busy--;
        if (r != PB_OK) {
            Py_CLEAR(result);
            pbpy_raise(&err);
        }
    }
    for (int i = 0; i < 6; i++)
        Py_XDECREF(job.args[i].array);
    return result;
}

static PyObject *sampler_stats(pbpy_sampler *self, void *unused)
{
    (void)unused;
    pb_sampler *s = pbpy_sampler_handle(self);
    if (!s)
        return NULL;
    pb_sampler_stats st;
    memset(&st, 0, sizeof st);
    pb_sampler_get_stats(s, &st);
    return Py_BuildValue(
        "{s:n,s:n,s:n,s:n,s:K,s:K,s:K,s:n,s:n,s:n,s:n}", "cache_bytes", (Py_ssize_t)st.cache_bytes,
        "cache_cap", (Py_ssize_t)st.cache_cap, "cache_peak", (Py_ssize_t)st.cache_peak,
        "tiles_cached", (Py_ssize_t)st.tiles_cached, "hits", (unsigned long long)st.hits, "misses",
        (unsigned long long)st.misses, "evictions", (unsigned long long)st.evictions, "files_open",
        (Py_ssize_t)st.files_open, "files_with_descriptors", (Py_ssize_t)st.files_with_descriptors,
        "max_open_files", (Py_ssize_t)st.max_open_files, "cache_retired",
        (Py_ssize_t)st.cache_retired);
}

typedef struct name_source {
    const pb_sampler *sampler;
    const char *(*name)(const pb_sampler *, size_t);
} name_source;

static PyObject *name_item(const void *user, size_t i)
{
    const name_source *source = user;
    return PyUnicode_FromString(source->name(source->sampler, i));
}

static PyObject *name_list(const pb_sampler *s, size_t count,
                           const char *(*name)(const pb_sampler *, size_t))
{
    name_source source = {s, name};
    return pbpy_list(count, name_item, &source);
}

static PyObject *sampler_subdivs(pbpy_sampler *self, void *unused)
{
    (void)unused;
    pb_sampler *s = pbpy_sampler_handle(self);
    return s ? name_list(s, pb_sampler_subdiv_count(s), pb_sampler_subdiv_name) : NULL;
}

static PyObject *sampler_variables(pbpy_sampler *self, void *unused)
{
    (void)unused;
    pb_sampler *s = pbpy_sampler_handle(self);
    return s ? name_list(s, pb_sampler_variable_count(s), pb_sampler_variable_name) : NULL;
}

static PyObject *sampler_sample_mode(pbpy_sampler *self, void *unused)
{
    (void)unused;
    pb_sampler *s = pbpy_sampler_handle(self);
    return s ? PyUnicode_FromString(pbpy_mode_name(pb_sampler_sample_mode(s))) : NULL;
}

static PyObject *sampler_layout(pbpy_sampler *self, void *unused)
{
    (void)unused;
    pb_sampler *s = pbpy_sampler_handle(self);
    return s ? PyUnicode_FromString(pb_sampler_layout_name(s)) : NULL;
}

static PyObject *sampler_closed(pbpy_sampler *self, void *unused)
{
    (void)unused;
    return PyBool_FromLong(self->sampler == NULL);
}

static PyObject *file_item(const void *sampler, size_t i)
{
    pb_sampler_file_info info;
    pb_error err;
    pb_error_clear(&err);
    if (pb_sampler_get_file(sampler, i, &info, &err) != PB_OK)
        return pbpy_raise(&err);
    return Py_BuildValue("{s:s,s:n,s:n,s:I,s:I,s:I,s:I,s:K}", "path", info.path, "subdiv",
                         (Py_ssize_t)info.subdiv, "variable", (Py_ssize_t)info.variable, "k",
                         (unsigned)info.k, "quad_count", (unsigned)info.quad_count, "cols",
                         (unsigned)info.cols, "rows", (unsigned)info.rows, "bytes",
                         (unsigned long long)info.bytes);
}

static PyObject *sampler_files(pbpy_sampler *self, void *unused)
{
    (void)unused;
    pb_sampler *s = pbpy_sampler_handle(self);
    return s ? pbpy_list(pb_sampler_file_count(s), file_item, s) : NULL;
}

static PyObject *sampler_channels(pbpy_sampler *self, PyObject *arg)
{
    pb_sampler *s = pbpy_sampler_handle(self);
    size_t variable = 0;
    if (!s || pbpy_sampler_variable_arg(s, arg, &variable) < 0)
        return NULL;
    return PyLong_FromUnsignedLong(pb_sampler_variable_channels(s, variable));
}

static PyObject *sampler_quad_count(pbpy_sampler *self, PyObject *arg)
{
    pb_sampler *s = pbpy_sampler_handle(self);
    size_t subdiv = 0;
    if (!s || pbpy_sampler_subdiv_arg(s, arg, &subdiv) < 0)
        return NULL;
    return PyLong_FromSize_t(pb_sampler_quad_count(s, subdiv));
}

static PyObject *sampler_quads(pbpy_sampler *self, PyObject *arg)
{
    pb_sampler *s = pbpy_sampler_handle(self);
    size_t subdiv = 0;
    if (!s || pbpy_sampler_subdiv_arg(s, arg, &subdiv) < 0)
        return NULL;
    npy_intp dims[2] = {(npy_intp)pb_sampler_quad_count(s, subdiv), 3};
    PyObject *array = PyArray_SimpleNew(2, dims, NPY_INT64);
    if (!array)
        return NULL;
    int64_t *out = PyArray_DATA((PyArrayObject *)array);
    for (npy_intp i = 0; i < dims[0]; i++) {
        pb_sampler_quad rec;
        pb_error err;
        pb_error_clear(&err);
        if (pb_sampler_get_quad(s, subdiv, (uint32_t)i, &rec, &err) != PB_OK) {
            Py_DECREF(array);
            return pbpy_raise(&err);
        }
        out[3 * i] = rec.face;
        out[3 * i + 1] = rec.quad;
        out[3 * i + 2] = rec.k;
    }
    return array;
}

static PyObject *sampler_ptex(pbpy_sampler *self, PyObject *args)
{
    PyObject *subdiv_arg = NULL;
    unsigned int face = 0, quad = 0;
    if (!PyArg_ParseTuple(args, "OII", &subdiv_arg, &face, &quad))
        return NULL;
    pb_sampler *s = pbpy_sampler_handle(self);
    size_t subdiv = 0;
    if (!s || pbpy_sampler_subdiv_arg(s, subdiv_arg, &subdiv) < 0)
        return NULL;
    uint32_t ptex = 0;
    pb_error err;
    pb_error_clear(&err);
    if (pb_sampler_ptex(s, subdiv, face, quad, &ptex, &err) != PB_OK)
        return pbpy_raise(&err);
    return PyLong_FromUnsignedLong(ptex);
}

static PyMethodDef sampler_methods[] = {
    {"grid", (PyCFunction)(void (*)(void))sampler_grid, METH_VARARGS | METH_KEYWORDS,
     "grid(subdiv, variable, ptex=None, rate=None, *, level=None, mode='centers')\n"
     "    -> numpy.ndarray\n\n"
     "The baked paint of ptex face `ptex` diced at `rate` (or 2**level): float32\n"
     "(points, channels + 1), points in dice order, the last column the coverage\n"
     "(pb_sampler_grid's layout).  ptex=None: every quad, (quads, points,\n"
     "channels + 1), holes NaN."},
    {"point", (PyCFunction)(void (*)(void))sampler_point, METH_VARARGS | METH_KEYWORDS,
     "point(subdiv, variable, face, quad, u, v, du, dv) -> numpy.ndarray\n\n"
     "Vectorised point lookups: face, quad (integers) and u, v, du, dv (floats)\n"
     "are 1-d arrays of one length N or scalars.  Returns float32 (N, channels + 1)."},
    {"channels", (PyCFunction)sampler_channels, METH_O,
     "channels(variable) -> int\n\nThe channel count of a variable (coverage not counted)."},
    {"quad_count", (PyCFunction)sampler_quad_count, METH_O,
     "quad_count(subdiv) -> int\n\nQuads (ptex faces) of a subdiv."},
    {"quads", (PyCFunction)sampler_quads, METH_O,
     "quads(subdiv) -> numpy.ndarray\n\n"
     "(quads, 3) int64: control face, quad id and finest level K of every ptex\n"
     "face (K = -1 for a hole)."},
    {"ptex", (PyCFunction)sampler_ptex, METH_VARARGS,
     "ptex(subdiv, face, quad) -> int\n\nThe ptex id of quad `quad` of control face `face`."},
    {"close", (PyCFunction)sampler_close, METH_NOARGS,
     "close()\n\nCloses the bake's files now (else when the object is freed)."},
    {"__enter__", (PyCFunction)sampler_enter, METH_NOARGS, NULL},
    {"__exit__", (PyCFunction)sampler_exit, METH_VARARGS, NULL},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef sampler_getset[] = {
    {"stats", (getter)sampler_stats, NULL, "dict: the tile cache's counters.", NULL},
    {"subdivs", (getter)sampler_subdivs, NULL, "list of subdiv names, manifest order.", NULL},
    {"variables", (getter)sampler_variables, NULL, "list of variable names.", NULL},
    {"sample_mode", (getter)sampler_sample_mode, NULL, "'centers' or 'vertices'.", NULL},
    {"layout", (getter)sampler_layout, NULL, "'atlas' or 'perquad'.", NULL},
    {"files", (getter)sampler_files, NULL, "list of dicts: the bake's texture files.", NULL},
    {"closed", (getter)sampler_closed, NULL, "True after close().", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

PyTypeObject pbpy_sampler_type = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "paintbake.Sampler",
    .tp_basicsize = sizeof(pbpy_sampler),
    .tp_dealloc = (destructor)sampler_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Sampler(path, *, cache_bytes=0, max_open_files=0, compact_tiles=False)\n\n"
              "Opens a bake (its directory or manifest.json) for lookups.  cache_bytes\n"
              "caps the tile cache (0 = 256 MiB).  compact_tiles=True holds tiles in the\n"
              "files' type always; by default they are floats while they fit the cap.\n"
              "Thread-safe: threads may share one.\n"
              "A context manager: `with Sampler(path) as s:` closes it at the end.",
    .tp_methods = sampler_methods,
    .tp_getset = sampler_getset,
    .tp_init = (initproc)sampler_init,
    .tp_new = PyType_GenericNew,
};

int pbpy_sampler_init_type(PyObject *module)
{
    if (PyType_Ready(&pbpy_sampler_type) < 0)
        return -1;
    return PyModule_AddObjectRef(module, "Sampler", (PyObject *)&pbpy_sampler_type);
}
