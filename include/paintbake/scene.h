/* paintbake scene: the JSON scene file of a projection-paint setup, read,
 * validated and loaded into a transparent, read-only tree (like cgltf).
 *
 * A scene holds paint variables (Cs, Ks, ...), subdivision surfaces, each
 * with reference poses, each pose with painted views (a camera, an image size
 * and per-variable paint images), and global evaluation options.  The format
 * is specified in docs/scene-format.md.
 *
 * pb_scene_read() parses, validates every key (unknown keys, types, ranges,
 * duplicate names, references), reads the meshes, builds the subdivision
 * surfaces, reads the paint images and checks their sizes and channel
 * counts, all before it returns.  Errors name the scene file in err->file
 * and the JSON path in err->where ("subdivs[0].poses[1].views[3].camera.
 * fov_y_deg"); JSON syntax errors give err->line (and the column in the
 * message).  Files a scene refers to are resolved relative to the scene
 * file's directory.
 *
 * Threads: a pb_scene is immutable once pb_scene_read() returns; any number
 * of threads may read it (and evaluate its subdivs with their own dice
 * workspaces, sample its mip pyramids) concurrently.  Only
 * pb_scene_destroy() ends its life.  pb_scene_read() itself is reentrant
 * except that cJSON records the position of a JSON syntax error in a
 * process-wide variable too (we never read it; two threads failing at once
 * race on it harmlessly).
 */
#ifndef PAINTBAKE_SCENE_H
#define PAINTBAKE_SCENE_H

#include "paintbake/camera.h"
#include "paintbake/core.h"
#include "paintbake/image.h"
#include "paintbake/mesh.h"
#include "paintbake/subdiv.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The newest scene format version this build reads ("paintbake": 2); it
 * reads version 1 too (docs/scene-format.md says how one upgrades). */
#define PB_SCENE_VERSION 2
#define PB_SCENE_MAX_CHANNELS 4

/* The side limit of a view's occlusion depth map (16384 x 16384 floats =
 * 1 GiB), which is the view's size times the depth-map supersampling
 * (pb_live_options.depth_supersample, default PB_SCENE_DEFAULT_DEPTH_SUPERSAMPLE). */
#define PB_SCENE_MAX_DEPTH_SIDE 16384u
#define PB_SCENE_DEFAULT_DEPTH_SUPERSAMPLE 2u

typedef enum pb_colorspace {
    PB_COLORSPACE_LINEAR = 0, /* values used as stored (default: right for data like Ks) */
    PB_COLORSPACE_SRGB = 1    /* colour channels linearised at load, alpha never */
} pb_colorspace;

typedef enum pb_composite {
    PB_COMPOSITE_BLEND = 0, /* weighted average of all pose-view pairs (default) */
    PB_COMPOSITE_OVER = 1   /* views in file order, each over the earlier ones by its weight */
} pb_composite;

typedef struct pb_scene_variable {
    char *name;
    uint32_t channels;                           /* 1..4 */
    double default_value[PB_SCENE_MAX_CHANNELS]; /* `channels` used, rest 0 */
    pb_colorspace colorspace;
} pb_scene_variable;

/* One painted view of a pose. */
typedef struct pb_scene_view {
    char *name;
    uint32_t width, height; /* the image size the camera projects into: 1..65536 each,
                             * width*height <= PB_IMAGE_DEFAULT_MAX_PIXELS */
    pb_camera camera;
    /* Per variable (scene->variable_count entries, indexed like
     * scene->variables): the paint image, or NULL where the view paints
     * nothing of that variable (or when images were not loaded, see
     * PB_SCENE_READ_NO_IMAGES).  An image has the variable's channel count
     * (no mask) or one more (its last channel is alpha: the painter's mask,
     * scaling this view's paint weight); its size is width x height.  Values
     * are as pb_image_read() delivers them (integers normalised to [0,1]),
     * with srgb variables' colour channels already linearised. */
    pb_image **paint;
    /* Per variable: the mip pyramid of paint[v] (NULL where paint[v] is),
     * built at load with PB_MIP_ALPHA_LAST when the image has the mask
     * channel and PB_MIP_ALPHA_NONE when it does not; pb_mip_sample() on it
     * returns the variable's channels and then, if paint_has_alpha[v], alpha. */
    pb_mip_pyramid **paint_mips;
    /* Per variable: 1 if paint[v] carries the alpha (mask) channel. */
    uint8_t *paint_has_alpha;
    /* Per variable: the paint file as written in the scene, and resolved
     * against the scene file's directory; NULL where the view paints nothing. */
    char **paint_files;
    char **paint_paths;
    /* Version-2 scenes give a view once per pose for every subdiv: each
     * painted subdiv's pose holds a copy, and the copies of the second and
     * later subdivs share the arrays above with the first's, which
     * `paint_owner` points at (NULL: the view owns its arrays). */
    const struct pb_scene_view *paint_owner;
} pb_scene_view;

typedef struct pb_scene_pose {
    char *name;
    char *mesh_file; /* the pose mesh as written (the subdiv's when omitted) */
    char *mesh_path; /* ... and resolved against the scene file's directory */
    /* The surface in this pose: the subdiv's topology and tags with the pose
     * mesh's positions (pb_subdiv_create_posed).  Note pb_subdiv_mesh() of it
     * returns the shared base control mesh, i.e. the subdiv's positions. */
    pb_subdiv *subdiv;
    size_t view_count;
    pb_scene_view *views;
} pb_scene_pose;

typedef struct pb_scene_subdiv {
    char *name;
    char *mesh_file;   /* the control mesh (OBJ) as written in the scene */
    char *mesh_path;   /* ... and resolved against the scene file's directory */
    pb_subdiv *subdiv; /* the base surface; pb_subdiv_mesh() gives its control mesh */
    size_t pose_count; /* >= 1 */
    pb_scene_pose *poses;
    /* 1: the subdiv hides what is behind it in every view of its poses but
     * receives no paint ("occluder_only": a proxy, a hand in front of the
     * face); its views paint nothing. */
    int occluder_only;
} pb_scene_subdiv;

/* One view of the whole asset: the views named `view_name` of the poses
 * named `pose_name` of every subdiv (docs/scene-format.md, "Assets").  Its
 * depth map holds every subdiv that has the pose, so any subdiv hides any
 * other; its camera and size are those of each member view (the reader
 * refuses members that differ). */
typedef struct pb_scene_asset_view {
    const char *pose_name, *view_name; /* borrowed from the first member */
    const pb_scene_view *view;         /* the first member view: camera, width, height */
    /* Per subdiv (scene->subdiv_count entries): the index of the pose named
     * pose_name in that subdiv, or SIZE_MAX when it has none; and the index
     * of the view named view_name in that pose, or SIZE_MAX. */
    size_t *pose_of_subdiv;
    size_t *view_of_subdiv;
} pb_scene_asset_view;

typedef struct pb_scene_options {
    double feather_start_deg; /* default 60; 0 <= start < end <= 90 */
    double feather_end_deg;   /* default 85 */
    /* Depth bias of the occlusion test, in world units of view depth (the
     * distance along the camera's -Z axis; see camera.h): a point is visible
     * when its depth <= the depth map's + bias.  Default 0.002, >= 0. */
    double occlusion_bias;
    uint32_t occlusion_filter; /* PCF kernel width in depth-map pixels: odd, 1..31, default 3 */
    pb_composite composite;    /* default blend */
    uint32_t
        max_resolution; /* highest bake resolution per quad: power of two 1..4096, default 256 */
} pb_scene_options;

typedef struct pb_scene {
    char *path;            /* the scene file as given to pb_scene_read() */
    int version;           /* the file's "paintbake": 1 or 2 */
    size_t variable_count; /* >= 1 */
    pb_scene_variable *variables;
    size_t subdiv_count; /* >= 1 */
    pb_scene_subdiv *subdivs;
    pb_scene_options options;
    /* The views of the asset, in order of their first appearance (subdivs in
     * order, poses in order, views in order). */
    size_t asset_view_count;
    pb_scene_asset_view *asset_views;
} pb_scene;

enum {
    /* Do not read paint images: every view's paint[] and paint_mips[] are
     * NULL (paint_paths are still resolved; the files are not opened, need
     * not exist), so a view that does not give both width and height is
     * then an error.  For `paintbake views`, which renders the images
     * painters paint over before any paint exists. */
    PB_SCENE_READ_NO_IMAGES = 1u << 0
};

/* Zero-initialised = defaults. */
typedef struct pb_scene_read_options {
    size_t struct_size;        /* sizeof(pb_scene_read_options), or 0 for this version's (core.h) */
    uint32_t flags;            /* PB_SCENE_READ_* */
    size_t max_file_bytes;     /* the scene JSON file; 0 = 64 MiB */
    pb_mesh_read_options mesh; /* used for every mesh the scene reads; when its
                                * diagnostics are unset, `diagnostics` gets them */
    pb_diagnostics diagnostics; /* non-fatal warnings (e.g. a pose mesh's own
                                 * subdivision tags, which are ignored) */
    /* The paint memory budget, in bytes: what the paint images, their mip
     * pyramids and the depth maps of their views will take, summed from the
     * images' headers before any pixel is decoded; a scene over it is
     * PB_ERR_LIMIT.  0 = half the physical memory (sysconf; the library
     * reads no environment); SIZE_MAX = no budget.  Not used with
     * PB_SCENE_READ_NO_IMAGES. */
    size_t paint_memory;
    /* The depth-map supersampling the paint will be shaded with
     * (pb_live_options.depth_supersample), for the budget and for the
     * depth-map side limit, both checked from the headers.  0 =
     * PB_SCENE_DEFAULT_DEPTH_SUPERSAMPLE; 1..8. */
    uint32_t depth_supersample;
} pb_scene_read_options;

/* Reads, validates and loads the scene at `path`.  `options` may be NULL.
 * On failure *out_scene is NULL and `err` says why and where:
 * PB_ERR_IO (a file cannot be read), PB_ERR_PARSE (JSON syntax: err->line),
 * PB_ERR_VERSION ("paintbake" is not 1 or 2), PB_ERR_INVALID_INPUT (unknown
 * key, wrong type, missing key, out of range, duplicate name, unknown
 * variable, size or channel mismatch, pose topology differing from the
 * subdiv's), PB_ERR_LIMIT (scene file over max_file_bytes, a view or image
 * too large, a view whose depth map would be over PB_SCENE_MAX_DEPTH_SIDE,
 * paint over the paint memory budget: all checked from the images' headers
 * before any pixel is decoded), PB_ERR_NO_MEMORY; errors from
 * the mesh and image readers are passed on with the JSON path of the key
 * that named the file. */
PB_API pb_result pb_scene_read(const char *path, const pb_scene_read_options *options,
                               pb_scene **out_scene, pb_error *err);

/* Frees a scene and everything it loaded.  Accepts NULL. */
PB_API void pb_scene_destroy(pb_scene *scene);

/* The index of the variable / subdiv named `name` into *out_index, as
 * pb_shader_find_*: PB_ERR_INVALID_ARGUMENT (NULL scene, name or
 * out_index), PB_ERR_NOT_FOUND "no variable named 'x' (the scene has: a,
 * b)"; err may be NULL. */
PB_API pb_result pb_scene_find_variable(const pb_scene *scene, const char *name, size_t *out_index,
                                        pb_error *err);
PB_API pb_result pb_scene_find_subdiv(const pb_scene *scene, const char *name, size_t *out_index,
                                      pb_error *err);

/* Total number of pose-view pairs of subdiv `subdiv_index`. */
PB_API size_t pb_scene_view_pair_count(const pb_scene *scene, size_t subdiv_index);

#ifdef __cplusplus
}
#endif
#endif
