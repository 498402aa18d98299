/* paintbake paint: the live projection-paint backend of the shading
 * interface (paintbake/shader.h, included here).
 *
 * The live backend implements the projection paint of docs/live-paint.md:
 * for every pose-view pair that paints the variable, the micropolygon's
 * position in that pose is projected into the view, the paint is looked up
 * with a filtered anisotropic mip lookup whose footprint is the projected
 * micropolygon, occluded paint is blocked by a depth map of the pose,
 * feathered off toward silhouettes, weighted by the painter's alpha mask,
 * and all pairs are composited ("blend" or "over").
 *
 * Ownership: the live shader is the caller's (pb_shader_destroy); it
 * borrows the scene, which must outlive it.  Depth maps it returns are
 * borrowed from it.
 *
 * Threads: as every pb_shader (paintbake/shader.h): immutable once created,
 * shaded by any number of threads at once, each with its own workspace.
 * pb_shader_create_live itself runs its depth maps on
 * options->thread_count threads and returns when they are done.
 */
#ifndef PAINTBAKE_PAINT_H
#define PAINTBAKE_PAINT_H

#include "paintbake/core.h"
#include "paintbake/scene.h"
#include "paintbake/shader.h"
#include "paintbake/subdiv.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A store of finished depth maps (a cache kept between runs): before it
 * renders the depth map of asset view `asset_view` (an index of
 * scene->asset_views) at width x height pixels, pb_shader_create_live
 * calls take(user, asset_view, width, height, depth); when it returns 1 it
 * has filled depth (width * height floats, as the map would be rendered)
 * and the map is not rendered.  Otherwise the map is rendered and
 * give(user, asset_view, width, height, depth) is offered it (borrowed for
 * the call).  Either may be NULL.  They are called on the threads that
 * render the maps, at most once each per asset view, concurrently for
 * different asset views.  A map taken must be exactly the one rendering
 * would give: the store answers for that (its key must hold every input of
 * the map, paintbake's bake holds them in its depth-map cache). */
typedef struct pb_live_depth_store {
    int (*take)(void *user, size_t asset_view, uint32_t width, uint32_t height, float *depth);
    void (*give)(void *user, size_t asset_view, uint32_t width, uint32_t height,
                 const float *depth);
    void *user;
} pb_live_depth_store;

/* Options of the live backend; zero-initialised (or NULL) = defaults. */
typedef struct pb_live_options {
    size_t struct_size; /* sizeof(pb_live_options), or 0 for this version's (core.h) */
    /* Depth maps are rendered at (view width x s) x (view height x s)
     * pixels; the scene's occlusion.filter counts depth-map pixels.  0 = 2;
     * 1..8. */
    uint32_t depth_supersample;
    /* Threads rendering the depth maps inside pb_shader_create_live (one
     * pose-view pair per task; the maps are identical for any count).
     * 0 = 1. */
    unsigned thread_count;
    /* Progress of the depth maps, for a caller whose users wait on them (a
     * bake): when non-NULL, the calling thread renders no map but calls
     * progress(progress_user, maps_done, map_count, err) about every
     * progress_period seconds (0 = 0.1) while they render, and once with
     * maps_done == map_count at the end; a result other than PB_OK stops the
     * rendering (no further map starts) and is what pb_shader_create_live
     * returns, so a caller can cancel.  The maps do not depend on it. */
    pb_result (*progress)(void *progress_user, size_t maps_done, size_t map_count, pb_error *err);
    void *progress_user;
    double progress_period;
    /* Finished depth maps to take instead of rendering them, and to give
     * the rendered ones to; NULL: render every map. */
    const pb_live_depth_store *depth_store;
} pb_live_options;

/* Builds a live shader for every subdiv and variable of `scene` (borrowed;
 * it must outlive the shader): one depth map per pose-view pair that paints
 * at least one variable, rendered from the pose's limit surface.  The
 * scene's paint mip pyramids are used as loaded.  A scene read with
 * PB_SCENE_READ_NO_IMAGES yields a shader that paints nothing (every point
 * gets the default with coverage 0).  Errors: PB_ERR_INVALID_ARGUMENT (bad
 * option), PB_ERR_NO_MEMORY, PB_ERR_LIMIT (a depth map too large). */
PB_API pb_result pb_shader_create_live(const pb_scene *scene, const pb_live_options *options,
                                       pb_shader **out_shader, pb_error *err);

/* Live backend only: the depth map of pose `pose`, view `view` of subdiv
 * `subdiv` (borrowed, row 0 at the top, view depth per pixel, +INFINITY
 * where no surface is), and its size; NULL when the shader is not live, an
 * index is out of range, or the pair paints nothing (no map was built). */
PB_API const float *pb_shader_live_depth_map(const pb_shader *shader, size_t subdiv, size_t pose,
                                             size_t view, uint32_t *out_width,
                                             uint32_t *out_height);

/* Which views of the asset can paint anything: out_seen[a] (one entry per
 * scene->asset_views[a]) is set to 1 when some quad of a subdiv that
 * receives paint (not occluder_only) and has the view's pose is not proved
 * by the per-quad culling of live paint to be behind the camera (or outside
 * its clipping range), wholly outside its image, or turned away from it
 * past the feather's end angle; 0 when every quad is, so that the view
 * paints nothing whatever its images hold.  Occlusion is not considered.
 * Errors: PB_ERR_NO_MEMORY. */
PB_API pb_result pb_live_views_seen(const pb_scene *scene, uint8_t *out_seen, pb_error *err);

#ifdef __cplusplus
}
#endif
#endif
