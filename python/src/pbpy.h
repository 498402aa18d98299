/* Shared declarations of the paintbake CPython extension (_paintbake).
 *
 * The extension is built only on the public C API (include/paintbake).  Each
 * object has its own file (mesh, subdiv, scene, bake, sampler, render,
 * errors); this header is what they share: the types other files need to
 * construct or read, and the argument converters.  Every C call that may take
 * long runs with the GIL released; the objects it reads are immutable (mesh,
 * subdiv, scene) or internally synchronised (sampler), so Python threads may
 * share them.
 */
#ifndef PBPY_H
#define PBPY_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#define PY_ARRAY_UNIQUE_SYMBOL pbpy_ARRAY_API
#ifndef PBPY_MODULE_FILE
#define NO_IMPORT_ARRAY
#endif
#include <numpy/arrayobject.h>

#include <paintbake/paintbake.h>

/* ---- errors (errors.c) ------------------------------------------------- */

/* Creates paintbake.Error and one subclass per pb_result code in `module`. */
int pbpy_errors_init(PyObject *module);
/* Raises the exception of err->code (code, message, file, line, location
 * attributes) and returns NULL. */
PyObject *pbpy_raise(const pb_error *err);
/* The same for a code without a filled record. */
PyObject *pbpy_raise_code(pb_result code, const char *message);
PyObject *pbpy_raise_error_py(PyObject *self, PyObject *args, PyObject *kwargs);

/* ---- mesh (mesh.c) ----------------------------------------------------- */

typedef struct pbpy_mesh {
    PyObject_HEAD pb_mesh *mesh;
} pbpy_mesh;
extern PyTypeObject pbpy_mesh_type;
int pbpy_mesh_init_type(PyObject *module);

/* ---- subdiv (subdiv.c) ------------------------------------------------- */

/* A surface: made from a Mesh or posed from another Subdiv (owned, and
 * `owner` is the base a pose shares its mesh with), or borrowed from a Scene
 * (`owner` keeps the scene alive; subdiv_index and pose_index say where). */
typedef struct pbpy_subdiv {
    PyObject_HEAD pb_subdiv *subdiv;
    int owned;                           /* destroy subdiv with the object */
    PyObject *owner;                     /* kept alive while this lives; may be NULL */
    Py_ssize_t subdiv_index, pose_index; /* in the owner Scene; -1 otherwise */
} pbpy_subdiv;
extern PyTypeObject pbpy_subdiv_type;
int pbpy_subdiv_init_type(PyObject *module);
PyObject *pbpy_subdiv_borrowed(PyObject *scene, pb_subdiv *subdiv, Py_ssize_t subdiv_index,
                               Py_ssize_t pose_index);
PyObject *pbpy_grid_uv(PyObject *self, PyObject *args, PyObject *kwargs);

/* ---- camera (render.c) ------------------------------------------------- */

typedef struct pbpy_camera {
    PyObject_HEAD pb_camera camera;
} pbpy_camera;
extern PyTypeObject pbpy_camera_type;
PyObject *pbpy_camera_new(const pb_camera *camera);

/* ---- scene (scene.c) --------------------------------------------------- */

typedef struct pbpy_scene {
    PyObject_HEAD pb_scene *scene;
    pb_shader *live; /* built on first use (eval, render), then shared */
} pbpy_scene;
extern PyTypeObject pbpy_scene_type;
int pbpy_scene_init_type(PyObject *module);
/* The scene's live shader, built on first use; NULL with an exception set. */
pb_shader *pbpy_scene_live_shader(pbpy_scene *scene);
/* A subdiv or variable of a scene by name (str) or index (int). */
int pbpy_scene_subdiv_arg(const pb_scene *scene, PyObject *arg, size_t *out);
int pbpy_scene_variable_arg(const pb_scene *scene, PyObject *arg, size_t *out);
/* The poses of subdiv `subdiv_index` of a Scene object, as a list of dicts. */
PyObject *pbpy_scene_poses(PyObject *scene, size_t subdiv_index);

/* ---- bake (bake.c) ----------------------------------------------------- */

PyObject *pbpy_bake(PyObject *self, PyObject *args, PyObject *kwargs);

/* ---- sampler (sampler.c) ----------------------------------------------- */

typedef struct pbpy_sampler {
    PyObject_HEAD pb_sampler *sampler;
    Py_ssize_t busy; /* calls running with the GIL released; close() waits for none */
} pbpy_sampler;
extern PyTypeObject pbpy_sampler_type;
int pbpy_sampler_init_type(PyObject *module);
/* The open handle, or NULL with ValueError when closed. */
pb_sampler *pbpy_sampler_handle(pbpy_sampler *self);
int pbpy_sampler_subdiv_arg(const pb_sampler *sampler, PyObject *arg, size_t *out);
int pbpy_sampler_variable_arg(const pb_sampler *sampler, PyObject *arg, size_t *out);

/* ---- render (render.c) ------------------------------------------------- */

int pbpy_render_init_types(PyObject *module);
PyObject *pbpy_render(PyObject *self, PyObject *args, PyObject *kwargs);

/* ---- shared converters (module.c) -------------------------------------- */

/* "centers" / "vertices" (or a pb_sample_mode int) into *out. */
int pbpy_mode_arg(PyObject *arg, pb_sample_mode *out);
const char *pbpy_mode_name(pb_sample_mode mode);
/* A grid's rate from level= (2^level) or rate=, exactly one given, and its
 * mode from mode= (NULL: centers). */
int pbpy_grid_args(PyObject *level, PyObject *rate, PyObject *mode, uint32_t *out_rate,
                   pb_sample_mode *out_mode);
/* One of `names` (NULL-terminated) into its index, for enum-valued options;
 * `what` names the option in the error. */
int pbpy_choice_arg(PyObject *arg, const char *what, const char *const *names, int *out);
/* A name (str) or an index (int) resolved by `find` / checked against `count`. */
typedef pb_result (*pbpy_find_fn)(const void *owner, const char *name, size_t *out_index,
                                  pb_error *err);
int pbpy_name_or_index(PyObject *arg, const void *owner, pbpy_find_fn find, size_t count,
                       const char *what, size_t *out);
/* A new list of `count` items made by item(user, i) (new references); NULL
 * (with the exception set) when any is NULL. */
PyObject *pbpy_list(size_t count, PyObject *(*item)(const void *user, size_t i), const void *user);
/* Builds a dict from alternating const char * keys and new references,
 * NULL-terminated; steals the values, returns NULL (values released) on
 * failure. */
PyObject *pbpy_dict(const char *key, ...);

#endif
