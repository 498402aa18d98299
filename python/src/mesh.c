/* paintbake.Mesh: a control mesh read from an OBJ file (pb_mesh_read_obj)
 * or parsed from text.
 *
 * A pb_mesh is immutable, so the object is a handle and its properties are
 * numpy copies: the caller may change them without touching the mesh the
 * surfaces were built from.  The reader's warnings (unknown tags) are turned
 * into Python warnings after the read, on the calling thread, because the
 * read itself runs without the GIL.
 */
#include "pbpy.h"

#include <stdlib.h>
#include <string.h>

/* Warnings collected while the GIL is released, issued after. */
typedef struct warning_list {
    char **lines;
    size_t count, capacity;
} warning_list;

static void collect_warning(void *user, const char *file, long line, const char *message)
{
    warning_list *list = user;
    if (list->count == list->capacity) {
        size_t capacity = list->capacity ? list->capacity * 2 : 8;
        char **grown = realloc(list->lines, capacity * sizeof *grown);
        if (!grown)
            return;
        list->lines = grown;
        list->capacity = capacity;
    }
    size_t size = strlen(file ? file : "") + strlen(message) + 32;
    char *text = malloc(size);
    if (!text)
        return;
    snprintf(text, size, "%s:%ld: %s", file ? file : "", line, message);
    list->lines[list->count++] = text;
}

static int issue_warnings(warning_list *list)
{
    int rc = 0;
    for (size_t i = 0; i < list->count; i++) {
        if (rc == 0 && PyErr_WarnEx(PyExc_UserWarning, list->lines[i], 1) < 0)
            rc = -1;
        free(list->lines[i]);
    }
    free(list->lines);
    memset(list, 0, sizeof *list);
    return rc;
}

static PyObject *wrap_mesh(PyTypeObject *type, pb_mesh *mesh)
{
    pbpy_mesh *self = (pbpy_mesh *)type->tp_alloc(type, 0);
    if (!self) {
        pb_mesh_destroy(mesh);
        return NULL;
    }
    self->mesh = mesh;
    return (PyObject *)self;
}

/* The reader options with the warnings collected into `warnings`. */
static void collecting_options(pb_mesh_read_options *options, warning_list *warnings)
{
    memset(warnings, 0, sizeof *warnings);
    options->diagnostics.warning = collect_warning;
    options->diagnostics.user = warnings;
}

/* After a read: its warnings issued, then the Mesh or the exception. */
static PyObject *finish_read(PyObject *cls, pb_result r, pb_mesh *mesh, warning_list *warnings,
                             const pb_error *err)
{
    if (issue_warnings(warnings) < 0) {
        pb_mesh_destroy(mesh);
        return NULL;
    }
    if (r != PB_OK)
        return pbpy_raise(err);
    return wrap_mesh((PyTypeObject *)cls, mesh);
}

static int parse_limits(PyObject *kwargs_limits[4], pb_mesh_read_options *options)
{
    size_t *fields[4] = {&options->limits.max_vertices, &options->limits.max_faces,
                         &options->limits.max_face_vertices, &options->limits.max_file_bytes};
    for (int i = 0; i < 4; i++) {
        if (!kwargs_limits[i] || kwargs_limits[i] == Py_None)
            continue;
        size_t value = PyLong_AsSize_t(kwargs_limits[i]);
        if (value == (size_t)-1 && PyErr_Occurred())
            return -1;
        *fields[i] = value;
    }
    return 0;
}

static PyObject *mesh_read(PyObject *cls, PyObject *args, PyObject *kwargs)
{
    static char *keywords[] = {
        "path", "max_vertices", "max_faces", "max_face_vertices", "max_file_bytes", NULL};
    PyObject *path = NULL, *limits[4] = {NULL, NULL, NULL, NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "O&|$OOOO", keywords, PyUnicode_FSConverter,
                                     &path, &limits[0], &limits[1], &limits[2], &limits[3]))
        return NULL;
    pb_mesh_read_options options;
    memset(&options, 0, sizeof options);
    if (parse_limits(limits, &options) < 0) {
        Py_DECREF(path);
        return NULL;
    }
    warning_list warnings;
    collecting_options(&options, &warnings);
    pb_mesh *mesh = NULL;
    pb_error err;
    pb_error_clear(&err);
    pb_result r;
    Py_BEGIN_ALLOW_THREADS r = pb_mesh_read_obj(PyBytes_AS_STRING(path), &options, &mesh, &err);
    Py_END_ALLOW_THREADS Py_DECREF(path);
    return finish_read(cls, r, mesh, &warnings, &err);
}

static PyObject *mesh_parse(PyObject *cls, PyObject *args, PyObject *kwargs)
{
    static char *keywords[] = {"text", "name", NULL};
    Py_buffer text;
    const char *name = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "s*|z", keywords, &text, &name))
        return NULL;
    pb_mesh_read_options options;
    memset(&options, 0, sizeof options);
    warning_list warnings;
    collecting_options(&options, &warnings);
    pb_mesh *mesh = NULL;
    pb_error err;
    pb_error_clear(&err);
    pb_result r = pb_mesh_parse_obj(text.buf, (size_t)text.len, name, &options, &mesh, &err);
    PyBuffer_Release(&text);
    return finish_read(cls, r, mesh, &warnings, &err);
}

static void mesh_dealloc(pbpy_mesh *self)
{
    pb_mesh_destroy(self->mesh);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* A new 1-D or 2-D numpy array holding a copy of `count` x `width` values. */
static PyObject *copy_array(const void *data, size_t count, int width, int typenum)
{
    npy_intp dims[2] = {(npy_intp)count, width};
    PyObject *array = PyArray_SimpleNew(width > 1 ? 2 : 1, dims, typenum);
    if (array && count)
        memcpy(PyArray_DATA((PyArrayObject *)array), data,
               count * (size_t)width * (size_t)PyArray_ITEMSIZE((PyArrayObject *)array));
    return array;
}

static PyObject *mesh_vertex_count(pbpy_mesh *self, void *unused)
{
    (void)unused;
    return PyLong_FromSize_t(self->mesh->vertex_count);
}

static PyObject *mesh_face_count(pbpy_mesh *self, void *unused)
{
    (void)unused;
    return PyLong_FromSize_t(self->mesh->face_count);
}

static PyObject *mesh_positions(pbpy_mesh *self, void *unused)
{
    (void)unused;
    return copy_array(self->mesh->positions, self->mesh->vertex_count, 3, NPY_FLOAT64);
}

static PyObject *mesh_face_sizes(pbpy_mesh *self, void *unused)
{
    (void)unused;
    const pb_mesh *m = self->mesh;
    npy_intp n = (npy_intp)m->face_count;
    PyObject *array = PyArray_SimpleNew(1, &n, NPY_UINT32);
    if (!array)
        return NULL;
    uint32_t *sizes = PyArray_DATA((PyArrayObject *)array);
    for (size_t f = 0; f < m->face_count; f++)
        sizes[f] = pb_mesh_face_size(m, f);
    return array;
}

static PyObject *mesh_face_vertices(pbpy_mesh *self, void *unused)
{
    (void)unused;
    const pb_mesh *m = self->mesh;
    return copy_array(m->face_vertices, m->face_offsets[m->face_count], 1, NPY_UINT32);
}

static PyObject *mesh_creases(pbpy_mesh *self, void *unused)
{
    (void)unused;
    const pb_mesh *m = self->mesh;
    npy_intp dims[2] = {(npy_intp)m->crease_count, 2};
    PyObject *vertices = PyArray_SimpleNew(2, dims, NPY_UINT32);
    if (vertices && m->crease_count)
        memcpy(PyArray_DATA((PyArrayObject *)vertices), m->crease_vertices,
               m->crease_count * 2 * sizeof(uint32_t));
    return Py_BuildValue("(NN)", vertices,
                         copy_array(m->crease_sharpness, m->crease_count, 1, NPY_FLOAT32));
}

static PyObject *mesh_corners(pbpy_mesh *self, void *unused)
{
    (void)unused;
    const pb_mesh *m = self->mesh;
    return Py_BuildValue("(NN)", copy_array(m->corner_vertices, m->corner_count, 1, NPY_UINT32),
                         copy_array(m->corner_sharpness, m->corner_count, 1, NPY_FLOAT32));
}

static PyObject *mesh_holes(pbpy_mesh *self, void *unused)
{
    (void)unused;
    return copy_array(self->mesh->hole_faces, self->mesh->hole_count, 1, NPY_UINT32);
}

static const char *const boundary_names[] = {"none", "edge-and-corner", "edge-only", NULL};
static const char *const crease_names[] = {"normal", "chaikin", NULL};
static const char *const triangle_names[] = {"catmark", "smooth", NULL};
/* Where a setting came from: the mesh file's tag, or the default. */
static const char *stated(const pb_mesh *mesh, unsigned bit)
{
    return (mesh->settings_stated & bit) ? "tag" : "default";
}

static PyObject *mesh_settings(pbpy_mesh *self, void *unused)
{
    (void)unused;
    const pb_mesh *m = self->mesh;
    const pb_mesh_settings *s = &m->settings;
    return Py_BuildValue(
        "{s:s,s:s,s:s,s:s,s:s,s:s}", "boundary", boundary_names[s->boundary], "boundary_source",
        stated(m, PB_MESH_STATED_BOUNDARY), "crease_method", crease_names[s->crease_method],
        "crease_method_source", stated(m, PB_MESH_STATED_CREASE_METHOD), "triangles",
        triangle_names[s->triangles], "triangles_source", stated(m, PB_MESH_STATED_TRIANGLES));
}

static PyObject *mesh_repr(pbpy_mesh *self)
{
    return PyUnicode_FromFormat("<paintbake.Mesh %zu vertices, %zu faces>",
                                self->mesh->vertex_count, self->mesh->face_count);
}

static PyMethodDef mesh_methods[] = {
    {"read", (PyCFunction)(void (*)(void))mesh_read, METH_VARARGS | METH_KEYWORDS | METH_CLASS,
     "Mesh.read(path, *, max_vertices=None, max_faces=None, max_face_vertices=None,\n"
     "          max_file_bytes=None) -> Mesh\n\n"
     "Reads a Wavefront OBJ control mesh with OpenSubdiv's 't' tag lines.\n"
     "Unknown tags give a UserWarning.  Limits default to the C reader's."},
    {"parse", (PyCFunction)(void (*)(void))mesh_parse, METH_VARARGS | METH_KEYWORDS | METH_CLASS,
     "Mesh.parse(text, name=None) -> Mesh\n\n"
     "The same from OBJ text (str or bytes); `name` is used in errors."},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef mesh_getset[] = {
    {"vertex_count", (getter)mesh_vertex_count, NULL, "Number of control vertices.", NULL},
    {"face_count", (getter)mesh_face_count, NULL, "Number of control faces.", NULL},
    {"positions", (getter)mesh_positions, NULL, "(vertices, 3) float64 copy.", NULL},
    {"face_sizes", (getter)mesh_face_sizes, NULL, "(faces,) uint32: vertices per face.", NULL},
    {"face_vertices", (getter)mesh_face_vertices, NULL,
     "uint32: every face's vertex indices, faces in order.", NULL},
    {"creases", (getter)mesh_creases, NULL,
     "(vertices (n, 2) uint32, sharpness (n,) float32) of the crease edges.", NULL},
    {"corners", (getter)mesh_corners, NULL,
     "(vertices (n,) uint32, sharpness (n,) float32) of the corner tags.", NULL},
    {"holes", (getter)mesh_holes, NULL, "(n,) uint32: the hole faces, sorted.", NULL},
    {"settings", (getter)mesh_settings, NULL,
     "dict: boundary, crease_method, triangles and where each came from.", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

PyTypeObject pbpy_mesh_type = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "paintbake.Mesh",
    .tp_basicsize = sizeof(pbpy_mesh),
    .tp_dealloc = (destructor)mesh_dealloc,
    .tp_repr = (reprfunc)mesh_repr,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "A Catmull-Clark control mesh (immutable).  Make one with Mesh.read(path)\n"
              "or Mesh.parse(text).",
    .tp_methods = mesh_methods,
    .tp_getset = mesh_getset,
};

int pbpy_mesh_init_type(PyObject *module)
{
    if (PyType_Ready(&pbpy_mesh_type) < 0)
        return -1;
    return PyModule_AddObjectRef(module, "Mesh", (PyObject *)&pbpy_mesh_type);
}
