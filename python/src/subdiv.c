/* paintbake.Subdiv: a Catmull-Clark limit surface split into quads (ptex
 * faces), diced into numpy arrays.
 *
 * dice() fills (quads, points, 3) float64 arrays in one call with the GIL
 * released: the C surface is immutable and the call has its own dice
 * workspace, so Python threads may dice one Subdiv at once.  Quads without
 * surface (holes) are NaN, with has_surface saying which they are, so the
 * arrays stay indexed by ptex id.  A Subdiv read from a scene borrows the
 * scene's surface and keeps the Scene object alive.
 */
#include "pbpy.h"

#include <math.h>
#include <string.h>

static PyTypeObject dice_result_type;

static PyStructSequence_Field dice_result_fields[] = {
    {"P", "limit positions"},
    {"dPdu", "dP/du (with respect to the quad's own u in [0, 1])"},
    {"dPdv", "dP/dv"},
    {"N", "unit normals"},
    {NULL, NULL},
};

static PyStructSequence_Desc dice_result_desc = {
    "paintbake.DiceResult",
    "The grids of a dice: P, dPdu, dPdv, N, float64 arrays of (quads, points, 3)\n"
    "(or (points, 3) for one ptex face); points row by row, v outer, u inner.",
    dice_result_fields,
    4,
};

static PyObject *subdiv_wrap(pb_subdiv *subdiv, int owned, PyObject *owner, Py_ssize_t subdiv_index,
                             Py_ssize_t pose_index)
{
    pbpy_subdiv *self = PyObject_New(pbpy_subdiv, &pbpy_subdiv_type);
    if (!self) {
        if (owned)
            pb_subdiv_destroy(subdiv);
        return NULL;
    }
    self->subdiv = subdiv;
    self->owned = owned;
    self->owner = owner;
    Py_XINCREF(owner);
    self->subdiv_index = subdiv_index;
    self->pose_index = pose_index;
    return (PyObject *)self;
}

PyObject *pbpy_subdiv_borrowed(PyObject *scene, pb_subdiv *subdiv, Py_ssize_t subdiv_index,
                               Py_ssize_t pose_index)
{
    return subdiv_wrap(subdiv, 0, scene, subdiv_index, pose_index);
}

static PyObject *subdiv_new(PyTypeObject *type, PyObject *args, PyObject *kwargs)
{
    (void)type;
    static char *keywords[] = {"mesh", NULL};
    pbpy_mesh *mesh = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "O!", keywords, &pbpy_mesh_type, &mesh))
        return NULL;
    pb_subdiv *subdiv = NULL;
    pb_error err;
    pb_error_clear(&err);
    pb_result r;
    Py_BEGIN_ALLOW_THREADS r = pb_subdiv_create(mesh->mesh, &subdiv, &err);
    Py_END_ALLOW_THREADS if (r != PB_OK) return pbpy_raise(&err);
    return subdiv_wrap(subdiv, 1, NULL, -1, -1);
}

static void subdiv_dealloc(pbpy_subdiv *self)
{
    if (self->owned)
        pb_subdiv_destroy(self->subdiv);
    Py_XDECREF(self->owner);
    PyObject_Free(self);
}

static PyObject *subdiv_posed(pbpy_subdiv *self, PyObject *args, PyObject *kwargs)
{
    static char *keywords[] = {"positions", NULL};
    PyObject *arg = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "O", keywords, &arg))
        return NULL;
    PyArrayObject *positions = (PyArrayObject *)PyArray_FROMANY(
        arg, NPY_FLOAT64, 1, 2, NPY_ARRAY_C_CONTIGUOUS | NPY_ARRAY_ALIGNED);
    if (!positions)
        return NULL;
    size_t vertex_count = pb_subdiv_mesh(self->subdiv)->vertex_count;
    if ((size_t)PyArray_SIZE(positions) != vertex_count * 3) {
        PyErr_Format(PyExc_ValueError, "positions must hold %zu x 3 values, not %zd", vertex_count,
                     (Py_ssize_t)PyArray_SIZE(positions));
        Py_DECREF(positions);
        return NULL;
    }
    pb_subdiv *posed = NULL;
    pb_error err;
    pb_error_clear(&err);
    pb_result r;
    Py_BEGIN_ALLOW_THREADS r =
        pb_subdiv_create_posed(self->subdiv, PyArray_DATA(positions), vertex_count, &posed, &err);
    Py_END_ALLOW_THREADS Py_DECREF(positions);
    if (r != PB_OK)
        return pbpy_raise(&err);
    return subdiv_wrap(posed, 1, (PyObject *)self, -1, -1);
}

static PyObject *subdiv_face_count(pbpy_subdiv *self, void *unused)
{
    (void)unused;
    return PyLong_FromSize_t(pb_subdiv_face_count(self->subdiv));
}

static PyObject *subdiv_quad_count(pbpy_subdiv *self, void *unused)
{
    (void)unused;
    return PyLong_FromSize_t(pb_subdiv_quad_count(self->subdiv));
}

static PyObject *subdiv_positions(pbpy_subdiv *self, void *unused)
{
    (void)unused;
    npy_intp dims[2] = {(npy_intp)pb_subdiv_mesh(self->subdiv)->vertex_count, 3};
    PyObject *array = PyArray_SimpleNew(2, dims, NPY_FLOAT64);
    if (array)
        memcpy(PyArray_DATA((PyArrayObject *)array), pb_subdiv_positions(self->subdiv),
               (size_t)dims[0] * 3 * sizeof(double));
    return array;
}

static PyObject *subdiv_name(pbpy_subdiv *self, void *unused)
{
    (void)unused;
    if (self->subdiv_index < 0)
        Py_RETURN_NONE;
    const pb_scene *scene = ((pbpy_scene *)self->owner)->scene;
    const pb_scene_subdiv *s = &scene->subdivs[self->subdiv_index];
    if (self->pose_index >= 0)
        return PyUnicode_FromString(s->poses[self->pose_index].name);
    return PyUnicode_FromString(s->name);
}

static PyObject *subdiv_poses(pbpy_subdiv *self, void *unused)
{
    (void)unused;
    if (self->subdiv_index < 0 || self->pose_index >= 0)
        return PyList_New(0);
    return pbpy_scene_poses(self->owner, (size_t)self->subdiv_index);
}

static PyObject *subdiv_has_surface(pbpy_subdiv *self, void *unused)
{
    (void)unused;
    npy_intp n = (npy_intp)pb_subdiv_quad_count(self->subdiv);
    PyObject *array = PyArray_SimpleNew(1, &n, NPY_BOOL);
    if (!array)
        return NULL;
    npy_bool *out = PyArray_DATA((PyArrayObject *)array);
    for (npy_intp i = 0; i < n; i++)
        out[i] = pb_subdiv_ptex_has_surface(self->subdiv, (uint32_t)i) != 0;
    return array;
}

static PyObject *subdiv_ptex_map(pbpy_subdiv *self, PyObject *unused)
{
    (void)unused;
    npy_intp dims[2] = {(npy_intp)pb_subdiv_quad_count(self->subdiv), 2};
    PyObject *array = PyArray_SimpleNew(2, dims, NPY_UINT32);
    if (!array)
        return NULL;
    uint32_t *out = PyArray_DATA((PyArrayObject *)array);
    for (npy_intp i = 0; i < dims[0]; i++) {
        pb_error err;
        pb_error_clear(&err);
        if (pb_subdiv_ptex_quad(self->subdiv, (uint32_t)i, &out[2 * i], &out[2 * i + 1], &err) !=
            PB_OK) {
            Py_DECREF(array);
            return pbpy_raise(&err);
        }
    }
    return array;
}

static PyObject *subdiv_ptex_face(pbpy_subdiv *self, PyObject *args)
{
    unsigned int face = 0, quad = 0;
    if (!PyArg_ParseTuple(args, "II", &face, &quad))
        return NULL;
    uint32_t ptex = 0;
    pb_error err;
    pb_error_clear(&err);
    if (pb_subdiv_ptex_face(self->subdiv, face, quad, &ptex, &err) != PB_OK)
        return pbpy_raise(&err);
    return PyLong_FromUnsignedLong(ptex);
}

static PyObject *subdiv_ptex_quad(pbpy_subdiv *self, PyObject *args)
{
    unsigned int ptex = 0;
    if (!PyArg_ParseTuple(args, "I", &ptex))
        return NULL;
    uint32_t face = 0, quad = 0;
    pb_error err;
    pb_error_clear(&err);
    if (pb_subdiv_ptex_quad(self->subdiv, ptex, &face, &quad, &err) != PB_OK)
        return pbpy_raise(&err);
    return Py_BuildValue("(II)", (unsigned)face, (unsigned)quad);
}

static PyObject *subdiv_face_quad_count(pbpy_subdiv *self, PyObject *args)
{
    unsigned int face = 0;
    if (!PyArg_ParseTuple(args, "I", &face))
        return NULL;
    return PyLong_FromUnsignedLong(pb_subdiv_face_quad_count(self->subdiv, face));
}

/* Four new float64 arrays of `shape` (rank 2 or 3), or -1 with them released. */
static int new_grid_arrays(int rank, npy_intp *shape, PyObject *arrays[4], pb_grid *grid)
{
    for (int i = 0; i < 4; i++)
        arrays[i] = PyArray_SimpleNew(rank, shape, NPY_FLOAT64);
    for (int i = 0; i < 4; i++) {
        if (!arrays[i]) {
            for (int j = 0; j < 4; j++)
                Py_CLEAR(arrays[j]);
            return -1;
        }
    }
    grid->P = PyArray_DATA((PyArrayObject *)arrays[0]);
    grid->dPdu = PyArray_DATA((PyArrayObject *)arrays[1]);
    grid->dPdv = PyArray_DATA((PyArrayObject *)arrays[2]);
    grid->N = PyArray_DATA((PyArrayObject *)arrays[3]);
    return 0;
}

static PyObject *dice_result(PyObject *arrays[4])
{
    PyObject *result = PyStructSequence_New(&dice_result_type);
    if (!result) {
        for (int i = 0; i < 4; i++)
            Py_DECREF(arrays[i]);
        return NULL;
    }
    for (int i = 0; i < 4; i++)
        PyStructSequence_SET_ITEM(result, i, arrays[i]);
    return result;
}

/* Dices ptex faces first..first+count-1 into consecutive blocks of `grid`;
 * a quad without surface gets NaN. */
static pb_result dice_range(const pb_subdiv *subdiv, uint32_t first, size_t count, uint32_t rate,
                            pb_sample_mode mode, const pb_grid *grid, pb_error *err)
{
    pb_dice_workspace *workspace = NULL;
    pb_result r = pb_dice_workspace_create(&workspace, err);
    const size_t block = pb_grid_point_count(rate, mode) * 3;
    for (size_t q = 0; q < count && r == PB_OK; q++) {
        pb_grid at = {grid->P + q * block, grid->dPdu + q * block, grid->dPdv + q * block,
                      grid->N + q * block};
        const uint32_t ptex = first + (uint32_t)q;
        if (!pb_subdiv_ptex_has_surface(subdiv, ptex)) {
            for (size_t i = 0; i < block; i++)
                at.P[i] = at.dPdu[i] = at.dPdv[i] = at.N[i] = NAN;
            continue;
        }
        r = pb_subdiv_dice(subdiv, ptex, rate, mode, workspace, &at, err);
    }
    pb_dice_workspace_destroy(workspace);
    return r;
}

static PyObject *subdiv_dice(pbpy_subdiv *self, PyObject *args, PyObject *kwargs)
{
    static char *keywords[] = {"level", "rate", "mode", "ptex", NULL};
    PyObject *level = NULL, *rate_arg = NULL, *mode_arg = NULL, *ptex_arg = Py_None;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "|$OOOO", keywords, &level, &rate_arg, &mode_arg,
                                     &ptex_arg))
        return NULL;
    uint32_t rate = 0;
    pb_sample_mode mode = PB_SAMPLE_CENTERS;
    if (pbpy_grid_args(level, rate_arg, mode_arg, &rate, &mode) < 0)
        return NULL;
    const size_t quads = pb_subdiv_quad_count(self->subdiv);
    uint32_t first = 0;
    size_t count = quads;
    npy_intp shape[3] = {(npy_intp)quads, (npy_intp)pb_grid_point_count(rate, mode), 3};
    int rank = 3;
    if (ptex_arg != Py_None) {
        unsigned long ptex = PyLong_AsUnsignedLong(ptex_arg);
        if (ptex == (unsigned long)-1 && PyErr_Occurred())
            return NULL;
        if (ptex >= quads)
            return pbpy_raise_code(PB_ERR_NOT_FOUND, "ptex face out of range");
        first = (uint32_t)ptex;
        count = 1;
        rank = 2;
        shape[0] = shape[1];
        shape[1] = 3;
    }
    PyObject *arrays[4];
    pb_grid grid;
    if (new_grid_arrays(rank, shape, arrays, &grid) < 0)
        return NULL;
    pb_error err;
    pb_error_clear(&err);
    pb_result r;
    Py_BEGIN_ALLOW_THREADS r = dice_range(self->subdiv, first, count, rate, mode, &grid, &err);
    Py_END_ALLOW_THREADS if (r != PB_OK)
    {
        for (int i = 0; i < 4; i++)
            Py_DECREF(arrays[i]);
        return pbpy_raise(&err);
    }
    return dice_result(arrays);
}

static PyObject *subdiv_eval(pbpy_subdiv *self, PyObject *args, PyObject *kwargs)
{
    static char *keywords[] = {"ptex", "uv", NULL};
    unsigned int ptex = 0;
    PyObject *uv_arg = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "IO", keywords, &ptex, &uv_arg))
        return NULL;
    PyArrayObject *uv = (PyArrayObject *)PyArray_FROMANY(
        uv_arg, NPY_FLOAT64, 1, 2, NPY_ARRAY_C_CONTIGUOUS | NPY_ARRAY_ALIGNED);
    if (!uv)
        return NULL;
    if (PyArray_SIZE(uv) % 2 != 0 || PyArray_DIM(uv, PyArray_NDIM(uv) - 1) != 2) {
        Py_DECREF(uv);
        PyErr_SetString(PyExc_ValueError, "uv must be an (n, 2) array");
        return NULL;
    }
    npy_intp shape[2] = {PyArray_SIZE(uv) / 2, 3};
    PyObject *arrays[4];
    pb_grid grid;
    if (new_grid_arrays(2, shape, arrays, &grid) < 0) {
        Py_DECREF(uv);
        return NULL;
    }
    pb_error err;
    pb_error_clear(&err);
    pb_result r;
    Py_BEGIN_ALLOW_THREADS pb_dice_workspace *workspace = NULL;
    r = pb_dice_workspace_create(&workspace, &err);
    if (r == PB_OK)
        r = pb_subdiv_eval(self->subdiv, ptex, (size_t)shape[0], PyArray_DATA(uv), workspace, &grid,
                           &err);
    pb_dice_workspace_destroy(workspace);
    Py_END_ALLOW_THREADS Py_DECREF(uv);
    if (r != PB_OK) {
        for (int i = 0; i < 4; i++)
            Py_DECREF(arrays[i]);
        return pbpy_raise(&err);
    }
    return dice_result(arrays);
}

PyObject *pbpy_grid_uv(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    static char *keywords[] = {"level", "rate", "mode", NULL};
    PyObject *level = NULL, *rate_arg = NULL, *mode_arg = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "|$OOO", keywords, &level, &rate_arg, &mode_arg))
        return NULL;
    uint32_t rate = 0;
    pb_sample_mode mode = PB_SAMPLE_CENTERS;
    if (pbpy_grid_args(level, rate_arg, mode_arg, &rate, &mode) < 0)
        return NULL;
    npy_intp dims[2] = {(npy_intp)pb_grid_point_count(rate, mode), 2};
    PyObject *array = PyArray_SimpleNew(2, dims, NPY_FLOAT64);
    if (!array)
        return NULL;
    double *uv = PyArray_DATA((PyArrayObject *)array);
    for (npy_intp i = 0; i < dims[0]; i++)
        pb_grid_point_uv(rate, mode, (size_t)i, &uv[2 * i], &uv[2 * i + 1]);
    return array;
}

static PyObject *subdiv_repr(pbpy_subdiv *self)
{
    PyObject *name = subdiv_name(self, NULL);
    if (!name)
        return NULL;
    PyObject *repr = PyUnicode_FromFormat("<paintbake.Subdiv %R: %zu faces, %zu quads>", name,
                                          pb_subdiv_face_count(self->subdiv),
                                          pb_subdiv_quad_count(self->subdiv));
    Py_DECREF(name);
    return repr;
}

static PyMethodDef subdiv_methods[] = {
    {"dice", (PyCFunction)(void (*)(void))subdiv_dice, METH_VARARGS | METH_KEYWORDS,
     "dice(*, level=None, rate=None, mode='centers', ptex=None) -> DiceResult\n\n"
     "Dices every quad (or ptex face `ptex` alone) at rate 2**level or `rate`:\n"
     "rate**2 micropolygon centres or (rate+1)**2 grid vertices.  P, dPdu, dPdv, N\n"
     "are float64 (quads, points, 3); quads without surface are NaN."},
    {"eval", (PyCFunction)(void (*)(void))subdiv_eval, METH_VARARGS | METH_KEYWORDS,
     "eval(ptex, uv) -> DiceResult\n\n"
     "The limit surface at arbitrary (u, v) points ((n, 2) in [0, 1]) of one ptex face."},
    {"posed", (PyCFunction)(void (*)(void))subdiv_posed, METH_VARARGS | METH_KEYWORDS,
     "posed(positions) -> Subdiv\n\n"
     "This surface's topology and tags with other control vertex positions."},
    {"ptex_map", (PyCFunction)subdiv_ptex_map, METH_NOARGS,
     "ptex_map() -> numpy.ndarray\n\n"
     "(quads, 2) uint32: the (control face, quad id) of every ptex face."},
    {"ptex_face", (PyCFunction)subdiv_ptex_face, METH_VARARGS,
     "ptex_face(face, quad) -> int\n\nThe ptex face of quad `quad` of control face `face`."},
    {"ptex_quad", (PyCFunction)subdiv_ptex_quad, METH_VARARGS,
     "ptex_quad(ptex) -> (face, quad)\n\nThe control face and quad id of a ptex face."},
    {"face_quad_count", (PyCFunction)subdiv_face_quad_count, METH_VARARGS,
     "face_quad_count(face) -> int\n\nQuads of a control face (0 out of range)."},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef subdiv_getset[] = {
    {"face_count", (getter)subdiv_face_count, NULL, "Number of control faces.", NULL},
    {"quad_count", (getter)subdiv_quad_count, NULL, "Number of quads (ptex faces).", NULL},
    {"positions", (getter)subdiv_positions, NULL,
     "(vertices, 3) float64: this surface's control positions (a pose's own).", NULL},
    {"has_surface", (getter)subdiv_has_surface, NULL,
     "(quads,) bool: False for holes (and boundary faces under boundary none).", NULL},
    {"name", (getter)subdiv_name, NULL, "The scene's name for it, or None.", NULL},
    {"poses", (getter)subdiv_poses, NULL,
     "A scene subdiv's reference poses: a list of dicts (name, mesh_file,\n"
     "mesh_path, subdiv, views); [] otherwise.",
     NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

PyTypeObject pbpy_subdiv_type = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "paintbake.Subdiv",
    .tp_basicsize = sizeof(pbpy_subdiv),
    .tp_dealloc = (destructor)subdiv_dealloc,
    .tp_repr = (reprfunc)subdiv_repr,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Subdiv(mesh)\n\nThe Catmull-Clark limit surface of a Mesh (immutable; share it\n"
              "across threads).",
    .tp_methods = subdiv_methods,
    .tp_getset = subdiv_getset,
    .tp_new = subdiv_new,
};

int pbpy_subdiv_init_type(PyObject *module)
{
    if (PyType_Ready(&pbpy_subdiv_type) < 0 ||
        PyStructSequence_InitType2(&dice_result_type, &dice_result_desc) < 0)
        return -1;
    if (PyModule_AddObjectRef(module, "DiceResult", (PyObject *)&dice_result_type) < 0)
        return -1;
    return PyModule_AddObjectRef(module, "Subdiv", (PyObject *)&pbpy_subdiv_type);
}
