/* paintbake raster: a micropolygon z-buffer rasteriser.
 *
 * The REYES scheme in its simplest form: every quad (ptex face) of a surface
 * is diced at a rate chosen from its projected size, so micropolygons are
 * about `mp_size` pixels across; each micropolygon is split into two
 * triangles along its (i,j)-(i+1,j+1) diagonal; each triangle covers the
 * pixels whose centres (i+0.5, j+0.5) it contains (a top-left rule settles
 * centres exactly on an edge, so two triangles sharing an edge never both
 * take a pixel), and a pixel keeps the nearest depth.
 *
 * Depth is the camera's view depth (camera.h: -z in camera space).  Under a
 * perspective camera 1/depth, not depth, is affine in screen space, so the
 * rasteriser interpolates 1/depth (and attributes divided by depth) and
 * divides back: the depth written at a pixel centre is the exact depth of the
 * triangle's plane through it, for either projection.
 *
 * The library draws its occlusion depth maps of live paint and the preview
 * renderer's images (paintbake/render.h) with it; a caller can draw its own
 * depth maps and views of a surface (`paintbake views` does).
 *
 * Ownership: every buffer (the target's depth, attributes and owner ids) is
 * the caller's; the rasteriser never allocates except pb_raster_subdiv's
 * per-call scratch, freed before it returns.
 *
 * Errors: only pb_raster_face_rate and pb_raster_subdiv can fail (bad
 * options, dicing errors, out of memory); the drawing calls draw what they
 * can and skip what they cannot (a vertex behind the camera, a non-finite
 * one).
 *
 * Threads: a target is written by one thread at a time; different targets
 * may be rendered on different threads at once (the subdiv is shared, each
 * thread with its own dice workspace).
 */
#ifndef PAINTBAKE_RASTER_H
#define PAINTBAKE_RASTER_H

#include "paintbake/camera.h"
#include "paintbake/core.h"
#include "paintbake/subdiv.h"

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* A render target: a depth buffer and optional attribute (colour) buffer,
 * row by row from the top-left pixel.  Caller-owned memory. */
typedef struct pb_raster_target {
    uint32_t width;
    uint32_t height;
    float *depth; /* width*height, +INFINITY where nothing was drawn */
    float *attrs; /* NULL, or width*height*attr_count, pixel-interleaved */
    uint32_t attr_count;
    int perspective; /* 1: interpolate 1/depth (perspective camera); 0: depth (orthographic) */
    /* 0: exact edges (a pixel centre on an edge two triangles share is taken
     * by exactly one).  > 0: every triangle is grown by this many pixels, so
     * the slivers that T-junctions between quads diced at different rates
     * leave on a curved surface are closed (for depth maps, where a sliver
     * would read as a hole and overlap is harmless). */
    double dilate;
} pb_raster_target;

/* Sets every depth to +INFINITY and every attribute to `background`
 * (attr_count values, or zeros when NULL). */
PB_API void pb_raster_clear(pb_raster_target *target, const float *background);

/* Rasterises one triangle.  v: 3 doubles per vertex (pixel x, pixel y,
 * depth > 0); attr: attr_count floats per vertex, or NULL.  Skipped if a
 * vertex has depth <= 0 or is not finite.  Depth test: a pixel is written
 * where the triangle's depth is less than the stored depth. */
PB_API void pb_raster_triangle(pb_raster_target *target, const double *v0, const double *v1,
                               const double *v2, const float *a0, const float *a1, const float *a2);

/* Rasterises a grid of (rate+1)^2 vertices (row by row, v outer, u inner):
 * xyd 3 doubles per vertex as for pb_raster_triangle, attrs attr_count
 * floats per vertex (or NULL).  Micropolygon (i,j) is split into triangles
 * (i,j),(i+1,j),(i+1,j+1) and (i,j),(i+1,j+1),(i,j+1). */
PB_API void pb_raster_grid(pb_raster_target *target, uint32_t rate, const double *xyd,
                           const float *attrs);

/* pb_raster_grid that also writes `id` into ids[pixel] (width*height
 * entries, caller-owned; NULL = none) wherever it writes a depth, so the
 * owner of every pixel is known: the preview renderer merges the buffers of
 * its threads by (depth, id), which makes the image independent of which
 * thread drew which grid. */
PB_API void pb_raster_grid_ids(pb_raster_target *target, uint32_t rate, const double *xyd,
                               const float *attrs, uint32_t *ids, uint32_t id);

/* Computes per-vertex attributes of a diced grid: `count` points of `grid`
 * (P, dPdu, dPdv, N all filled) -> out (count * attr_count floats). */
typedef void (*pb_raster_shade_fn)(void *user, size_t count, const pb_grid *grid, float *out);

/* Zero-initialised (or NULL) = defaults. */
typedef struct pb_raster_options {
    size_t struct_size;       /* sizeof(pb_raster_options), or 0 for this version's (core.h) */
    double mp_size;           /* target micropolygon edge in target pixels; 0 = 1.0 */
    uint32_t max_rate;        /* largest dicing rate; 0 = 256 */
    pb_raster_shade_fn shade; /* NULL: depth only (target->attr_count must be 0) */
    void *shade_user;
} pb_raster_options;

/* The dicing rate of ptex face `ptex` seen by `camera` in a width x height
 * image: the face is diced coarsely (8x8 vertices), its projected length
 * along u and along v measured, and rate = ceil(longest / mp_size) clamped
 * to [1, max_rate].  *out_rate is 0 when the face is certainly off-image or
 * behind the camera (culled).  A face straddling the camera plane gets at
 * least rate 16 (its triangles behind the camera are dropped). */
PB_API pb_result pb_raster_face_rate(const pb_subdiv *subdiv, uint32_t ptex,
                                     const pb_camera *camera, uint32_t width, uint32_t height,
                                     double mp_size, uint32_t max_rate,
                                     pb_dice_workspace *workspace, uint32_t *out_rate,
                                     pb_error *err);

/* Renders every ptex face with a surface of `subdiv` through `camera` into
 * `target` (which the caller cleared): dice at pb_raster_face_rate, project
 * the vertices, shade them (options->shade) and rasterise.  Allocates its
 * scratch per call.  Errors: PB_ERR_INVALID_ARGUMENT (a bad struct_size,
 * attributes without a shade callback), PB_ERR_NO_MEMORY and the dicing
 * errors of pb_subdiv_dice. */
PB_API pb_result pb_raster_subdiv(const pb_subdiv *subdiv, const pb_camera *camera,
                                  pb_raster_target *target, const pb_raster_options *options,
                                  pb_error *err);

#ifdef __cplusplus
}
#endif
#endif
