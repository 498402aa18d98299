/* paintbake.bake(): pb_bake_run with keyword options, a progress callback and
 * Python's KeyboardInterrupt.
 *
 * The bake runs with the GIL released.  pb_bake_run calls its progress
 * function on the calling thread (never on a worker) about every
 * progress_interval seconds, so that function takes the GIL back for a
 * moment: it runs pending signal handlers (PyErr_CheckSignals, where Ctrl-C
 * becomes KeyboardInterrupt) and the caller's callback.  An exception from
 * either, or a callback returning False, sets pb_bake_options.abort_flag;
 * the bake then removes its temporary directory and returns
 * PB_ERR_CANCELLED, and the pending exception (KeyboardInterrupt, the
 * callback's) is raised, or CancelledError when the callback asked to stop.
 * The previous output directory is untouched either way.
 */
#include "pbpy.h"

#include <signal.h>
#include <string.h>

static const char *const stage_names[] = {"setup", "rates", "reuse", "shader",
                                          "shade", "write", "done"};

static PyObject *stats_dict(const pb_bake_stats *s)
{
    const char *stage = (unsigned)s->stage < sizeof stage_names / sizeof stage_names[0]
                            ? stage_names[s->stage]
                            : "";
    return pbpy_dict(
        "stage", PyUnicode_FromString(stage), "quad_count", PyLong_FromSize_t(s->quad_count),
        "hole_count", PyLong_FromSize_t(s->hole_count), "quads_done",
        PyLong_FromSize_t(s->quads_done), "quads_shaded", PyLong_FromSize_t(s->quads_shaded),
        "quads_reused", PyLong_FromSize_t(s->quads_reused), "file_count",
        PyLong_FromSize_t(s->file_count), "bytes", PyLong_FromUnsignedLongLong(s->bytes), "texels",
        PyLong_FromUnsignedLongLong(s->texels), "micropolygons",
        PyLong_FromUnsignedLongLong(s->micropolygons), "micropolygons_total",
        PyLong_FromUnsignedLongLong(s->micropolygons_total), "seconds",
        PyFloat_FromDouble(s->seconds), "shade_seconds", PyFloat_FromDouble(s->shade_seconds),
        "cpu_seconds", PyFloat_FromDouble(s->cpu_seconds), "thread_count",
        PyLong_FromUnsignedLong(s->thread_count), NULL);
}

typedef struct bake_call {
    PyThreadState *saved; /* this thread's state while the GIL is released */
    PyObject *progress;   /* the callback, or NULL */
    volatile sig_atomic_t abort;
} bake_call;

static void on_progress(void *user, const pb_bake_stats *stats)
{
    bake_call *call = user;
    PyEval_RestoreThread(call->saved);
    if (!call->abort) {
        if (PyErr_CheckSignals() < 0) {
            call->abort = 1;
        } else if (call->progress) {
            PyObject *arg = stats_dict(stats);
            PyObject *result = arg ? PyObject_CallOneArg(call->progress, arg) : NULL;
            Py_XDECREF(arg);
            if (!result || result == Py_False)
                call->abort = 1;
            Py_XDECREF(result);
        }
    }
    call->saved = PyEval_SaveThread();
}

typedef struct bake_choices {
    PyObject *layout, *format, *data, *compression, *sample;
} bake_choices;

static int parse_choices(const bake_choices *c, pb_bake_options *o)
{
    static const char *const layouts[] = {"atlas", "perquad", NULL};
    static const char *const formats[] = {"tiff", "exr", NULL};
    static const char *const datas[] = {"half", "float", "uint8", "uint16", NULL};
    static const char *const compressions[] = {"default", "none", "zip", "zips",
                                               "rle",     "piz",  NULL};
    int value = 0;
    if (c->layout) {
        if (pbpy_choice_arg(c->layout, "layout", layouts, &value) < 0)
            return -1;
        o->layout = (pb_bake_layout)value;
    }
    if (c->format) {
        if (pbpy_choice_arg(c->format, "format", formats, &value) < 0)
            return -1;
        o->format = (pb_texture_format)value;
    }
    if (c->data) {
        if (pbpy_choice_arg(c->data, "data", datas, &value) < 0)
            return -1;
        o->data = (pb_texture_data)value;
    }
    if (c->compression) {
        if (pbpy_choice_arg(c->compression, "compression", compressions, &value) < 0)
            return -1;
        o->compression = (pb_texture_compression)value;
    }
    if (c->sample && pbpy_mode_arg(c->sample, &o->sample) < 0)
        return -1;
    return 0;
}

PyObject *pbpy_bake(PyObject *self, PyObject *args, PyObject *kwargs)
{
    (void)self;
    static char *keywords[] = {"scene",          "out",
                               "progress",       "layout",
                               "format",         "data",
                               "compression",    "sample",
                               "max_resolution", "probe_rate",
                               "threads",        "incremental",
                               "pattern",        "progress_interval",
                               "zip_level",      NULL};
    pbpy_scene *scene = NULL;
    PyObject *out = NULL, *progress = Py_None;
    bake_choices choices;
    memset(&choices, 0, sizeof choices);
    unsigned int max_resolution = 0, probe_rate = 0, threads = 0;
    int incremental = 0, zip_level = 0;
    const char *pattern = NULL;
    double progress_interval = 0;
    if (!PyArg_ParseTupleAndKeywords(
            args, kwargs, "O!O&|$OOOOOOIIIpzdi", keywords, &pbpy_scene_type, &scene,
            PyUnicode_FSConverter, &out, &progress, &choices.layout, &choices.format, &choices.data,
            &choices.compression, &choices.sample, &max_resolution, &probe_rate, &threads,
            &incremental, &pattern, &progress_interval, &zip_level))
        return NULL;
    pb_bake_options options;
    memset(&options, 0, sizeof options);
    if (parse_choices(&choices, &options) < 0) {
        Py_DECREF(out);
        return NULL;
    }
    if (progress != Py_None && !PyCallable_Check(progress)) {
        Py_DECREF(out);
        PyErr_SetString(PyExc_TypeError, "progress must be callable");
        return NULL;
    }
    options.max_resolution = max_resolution;
    options.probe_rate = probe_rate;
    options.thread_count = threads;
    options.flags = incremental ? PB_BAKE_INCREMENTAL : 0;
    options.pattern = pattern;
    options.progress_interval = progress_interval;
    options.zip_level = zip_level;

    bake_call call;
    memset(&call, 0, sizeof call);
    call.progress = progress == Py_None ? NULL : progress;
    options.abort_flag = &call.abort;
    pb_bake_stats stats;
    memset(&stats, 0, sizeof stats);
    pb_error err;
    pb_error_clear(&err);
    /* The scene object (and so the C scene) stays alive: the caller's
     * reference is held for the call's duration. */
    call.saved = PyEval_SaveThread();
    pb_result r = pb_bake_run(scene->scene, &options, PyBytes_AS_STRING(out), on_progress, &call,
                              &stats, &err);
    PyEval_RestoreThread(call.saved);
    Py_DECREF(out);
    /* KeyboardInterrupt or the callback's exception wins over the code it
     * caused (and over a bake that completed before it was seen). */
    if (PyErr_Occurred())
        return NULL;
    if (r != PB_OK)
        return pbpy_raise(&err);
    return stats_dict(&stats);
}
