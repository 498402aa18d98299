/* paintbake's errors as Python exceptions.
 *
 * One class per pb_result code, all under paintbake.Error, so a caller can
 * catch every library failure at once or one kind alone.  Where a code has a
 * natural built-in counterpart the class also derives from it (a bad argument
 * is a ValueError, a missing file an OSError, an unknown name a LookupError,
 * an allocation failure a MemoryError), so code written against the built-in
 * classes keeps working.  An instance carries the pb_error record as
 * attributes: code, message, file, line, location (pb_error.where); str() is
 * pb_error_format's "file:line: where: message".
 */
#include "pbpy.h"

typedef struct error_class {
    pb_result code;
    const char *name; /* attribute of the module */
    PyObject **builtin;
    const char *doc;
} error_class;

static const error_class classes[] = {
    {PB_ERR_INVALID_ARGUMENT, "InvalidArgumentError", &PyExc_ValueError,
     "The caller broke the contract: a bad option, rate, index or value."},
    {PB_ERR_IO, "IoError", &PyExc_OSError, "A file could not be opened, read or written."},
    {PB_ERR_PARSE, "ParseError", NULL, "Malformed input: syntax, numbers, structure."},
    {PB_ERR_INVALID_INPUT, "InvalidInputError", NULL,
     "Well-formed but meaningless input (a bad index, topology, a missing key)."},
    {PB_ERR_LIMIT, "LimitError", NULL, "A size or count over a limit, or one that would overflow."},
    {PB_ERR_NO_MEMORY, "NoMemoryError", &PyExc_MemoryError, "An allocation failed."},
    {PB_ERR_UNSUPPORTED, "UnsupportedError", NULL, "A valid feature this build does not handle."},
    {PB_ERR_NOT_FOUND, "NotFoundError", &PyExc_LookupError,
     "An unknown name or id (subdiv, variable, face, quad, ptex face), or a hole."},
    {PB_ERR_CORRUPT, "CorruptError", NULL, "A file paintbake wrote does not read back as written."},
    {PB_ERR_VERSION, "VersionError", NULL, "A file version this build does not know."},
    {PB_ERR_INTERNAL, "InternalError", NULL, "A bug in paintbake."},
    {PB_ERR_CANCELLED, "CancelledError", NULL,
     "The operation was asked to stop (a bake whose progress callback returned False)."},
};

enum { CLASS_COUNT = sizeof classes / sizeof classes[0] };

static PyObject *base_error;
static PyObject *class_objects[CLASS_COUNT];

int pbpy_errors_init(PyObject *module)
{
    base_error = PyErr_NewExceptionWithDoc(
        "paintbake.Error",
        "Base class of every paintbake failure.\n\n"
        "Attributes: code (int, the pb_result), message (str), file (str, may be\n"
        "empty), line (int, 0 when none), location (str: a JSON path, tile,\n"
        "face or level inside the file; may be empty).",
        PyExc_Exception, NULL);
    if (!base_error || PyModule_AddObjectRef(module, "Error", base_error) < 0)
        return -1;
    for (size_t i = 0; i < CLASS_COUNT; i++) {
        char qualified[64];
        snprintf(qualified, sizeof qualified, "paintbake.%s", classes[i].name);
        PyObject *bases = classes[i].builtin ? PyTuple_Pack(2, base_error, *classes[i].builtin)
                                             : PyTuple_Pack(1, base_error);
        if (!bases)
            return -1;
        PyObject *dict = Py_BuildValue("{s:i}", "code", (int)classes[i].code);
        if (!dict) {
            Py_DECREF(bases);
            return -1;
        }
        class_objects[i] = PyErr_NewExceptionWithDoc(qualified, classes[i].doc, bases, dict);
        Py_DECREF(bases);
        Py_DECREF(dict);
        if (!class_objects[i] ||
            PyModule_AddObjectRef(module, classes[i].name, class_objects[i]) < 0)
            return -1;
    }
    static const struct {
        const char *name;
        pb_result code;
    } codes[] = {
        {"OK", PB_OK},
        {"ERR_INVALID_ARGUMENT", PB_ERR_INVALID_ARGUMENT},
        {"ERR_IO", PB_ERR_IO},
        {"ERR_PARSE", PB_ERR_PARSE},
        {"ERR_INVALID_INPUT", PB_ERR_INVALID_INPUT},
        {"ERR_LIMIT", PB_ERR_LIMIT},
        {"ERR_NO_MEMORY", PB_ERR_NO_MEMORY},
        {"ERR_UNSUPPORTED", PB_ERR_UNSUPPORTED},
        {"ERR_NOT_FOUND", PB_ERR_NOT_FOUND},
        {"ERR_CORRUPT", PB_ERR_CORRUPT},
        {"ERR_VERSION", PB_ERR_VERSION},
        {"ERR_INTERNAL", PB_ERR_INTERNAL},
        {"ERR_CANCELLED", PB_ERR_CANCELLED},
    };
    for (size_t i = 0; i < sizeof codes / sizeof codes[0]; i++)
        if (PyModule_AddIntConstant(module, codes[i].name, (long)codes[i].code) < 0)
            return -1;
    return 0;
}

static PyObject *class_of(pb_result code)
{
    for (size_t i = 0; i < CLASS_COUNT; i++)
        if (classes[i].code == code)
            return class_objects[i];
    return base_error;
}

static int set_string(PyObject *object, const char *name, const char *value)
{
    PyObject *s = PyUnicode_DecodeFSDefault(value);
    if (!s)
        return -1;
    int rc = PyObject_SetAttrString(object, name, s);
    Py_DECREF(s);
    return rc;
}

PyObject *pbpy_raise(const pb_error *err)
{
    /* A Python exception already pending (a callback raised, a
     * KeyboardInterrupt) says more than the code it caused. */
    if (PyErr_Occurred())
        return NULL;
    char text[PB_ERROR_FILE_SIZE + PB_ERROR_WHERE_SIZE + PB_ERROR_MESSAGE_SIZE + 64];
    pb_error_format(err, text, sizeof text);
    if (text[0] == '\0')
        snprintf(text, sizeof text, "%s", pb_result_string(err->code));
    PyObject *cls = class_of(err->code);
    PyObject *message = PyUnicode_DecodeFSDefault(text);
    if (!message)
        return NULL;
    PyObject *exc = PyObject_CallOneArg(cls, message);
    Py_DECREF(message);
    if (!exc)
        return NULL;
    PyObject *code = PyLong_FromLong((long)err->code);
    PyObject *line = PyLong_FromLong(err->line);
    int failed = !code || !line || PyObject_SetAttrString(exc, "code", code) < 0 ||
                 PyObject_SetAttrString(exc, "line", line) < 0 ||
                 set_string(exc, "message", err->message) < 0 ||
                 set_string(exc, "file", err->file) < 0 ||
                 set_string(exc, "location", err->where) < 0;
    Py_XDECREF(code);
    Py_XDECREF(line);
    if (failed) {
        Py_DECREF(exc);
        return NULL;
    }
    PyErr_SetObject(cls, exc);
    Py_DECREF(exc);
    return NULL;
}

PyObject *pbpy_raise_code(pb_result code, const char *message)
{
    pb_error err;
    pb_error_clear(&err);
    pb_error_set(&err, code, NULL, 0, "%s", message);
    return pbpy_raise(&err);
}

/* paintbake._raise_error(code, message, file="", line=0, location=""): raises
 * the exception a C failure with that record would raise, through the same
 * path; for tests of the codes no input reaches (internal, no memory). */
PyObject *pbpy_raise_error_py(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    static char *keywords[] = {"code", "message", "file", "line", "location", NULL};
    int code = 0;
    const char *message = "", *file = "", *location = "";
    long line = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "is|sls", keywords, &code, &message, &file,
                                     &line, &location))
        return NULL;
    if (code <= PB_OK || code > PB_ERR_CANCELLED) {
        PyErr_Format(PyExc_ValueError, "no pb_result code %d", code);
        return NULL;
    }
    pb_error err;
    pb_error_clear(&err);
    pb_error_set(&err, (pb_result)code, file[0] ? file : NULL, line, "%s", message);
    if (location[0])
        pb_error_set_where(&err, "%s", location);
    return pbpy_raise(&err);
}
