/* The rasteriser's tessellation step, private to the library: exported
 * (PB_API) for its tests and benchmarks, not installed.  pb_raster_subdiv
 * (paintbake/raster.h) is this step followed by pb_raster_grid for every
 * quad; a benchmark that wants the exact triangles a depth map draws calls
 * it itself.
 */
#ifndef PB_RASTER_GRID_H
#define PB_RASTER_GRID_H

#include "paintbake/raster.h"

/* Reusable scratch for pb_raster_face_grid: a dicing workspace and the
 * grid buffers, grown as needed.  One per thread. */
typedef struct pb_raster_scratch {
    pb_dice_workspace *dice;
    double *geom; /* capacity * 12: P, dP/du, dP/dv, N */
    double *xyd;  /* capacity * 3: pixel x, pixel y, depth (-1 where not projectable) */
    size_t capacity;
} pb_raster_scratch;

PB_API pb_result pb_raster_scratch_create(pb_raster_scratch **out, pb_error *err);
PB_API void pb_raster_scratch_destroy(pb_raster_scratch *scratch);

/* One face made ready to rasterise: its rate (pb_raster_face_rate with
 * options' mp_size and max_rate; 0 = culled, nothing else is written), its
 * grid diced at that rate in vertices mode into scratch (P only, or with
 * dP/du, dP/dv and N when `derivatives`; *out_grid points into scratch,
 * may be NULL), and every vertex projected into scratch->xyd, with depth -1
 * where the camera cannot project it (the rasteriser drops triangles with
 * such a vertex).  This is the one tessellation pb_raster_subdiv draws. */
PB_API pb_result pb_raster_face_grid(const pb_subdiv *subdiv, uint32_t ptex,
                                     const pb_camera *camera, uint32_t width, uint32_t height,
                                     const pb_raster_options *options, int derivatives,
                                     pb_raster_scratch *scratch, uint32_t *out_rate,
                                     pb_grid *out_grid, pb_error *err);

/* The coarse dicing pb_raster_face_rate measures a face with: 8 x 8
 * vertices (rate 7, vertices mode), P only. */
#define PB_RASTER_COARSE_RATE 7u
#define PB_RASTER_COARSE_POINTS 64u

/* pb_raster_face_rate from the face's coarse grid P (PB_RASTER_COARSE_POINTS
 * points, as pb_subdiv_dice gives them): the coarse grid depends on the
 * surface only, so views of one surface can share it.  0 = culled. */
PB_API uint32_t pb_raster_rate_of_coarse(const double *P, const pb_camera *camera, uint32_t width,
                                         uint32_t height, double mp_size, uint32_t max_rate);

/* options (NULL = defaults) checked (struct_size) and with every default
 * filled in and max_rate clamped to PB_MAX_DICE_RATE, as every drawing call
 * uses them.  Error: PB_ERR_INVALID_ARGUMENT. */
PB_API pb_result pb_raster_options_resolve(const pb_raster_options *options, pb_raster_options *out,
                                           pb_error *err);

/* 1 when no point of the surface can reach a pixel of a width x height
 * target seen by camera (a test on the control hull; raster.c says why). */
PB_API int pb_raster_surface_off_target(const pb_subdiv *subdiv, const pb_camera *camera,
                                        uint32_t width, uint32_t height);

/* Renders `subdiv` into `count` depth-only targets (no attributes), target k
 * (whose depth buffer it writes) through cameras[k]: each target gets exactly the depths that
 * pb_raster_subdiv(subdiv, cameras[k], targets[k], options) gives it, bit for
 * bit (the same triangles in the same order), but the tessellation is
 * shared: each quad is diced coarsely once for all targets, and finely once
 * per distinct rate the targets ask of it (a face evaluated by adaptive
 * refinement is refined once for all those rates together).  The views of
 * one pose of a surface thus cost one tessellation and `count` projections
 * and rasterisations.  Errors as pb_raster_subdiv, and
 * PB_ERR_INVALID_ARGUMENT for a target with attributes. */
PB_API pb_result pb_raster_subdiv_views(const pb_subdiv *subdiv, size_t count,
                                        const pb_camera *cameras, pb_raster_target *targets,
                                        const pb_raster_options *options, pb_error *err);

/* For the tests and benchmarks: pb_raster_grid's skipping of blocks of
 * micropolygons hidden behind what is already drawn (raster.c) on or off,
 * for the whole process (on by default; the results must not change). */
PB_API void pb_raster_set_hidden_culling(int enabled);
/* The blocks skipped so far in this process: the total of the counts the
 * threads have flushed, plus the calling thread's own not yet flushed. */
PB_API size_t pb_raster_hidden_blocks_skipped(void);
/* Adds the calling thread's count of skipped blocks to the process total
 * (pb_raster_subdiv and pb_raster_subdiv_views do it as they return). */
PB_API void pb_raster_flush_counts(void);
/* For the tests and benchmarks: pb_raster_grid's depth-only path (a grid
 * with no attributes and no ids: each vertex's validity and 1/depth worked
 * out once, not in each of the six triangles around it; raster.c) on or
 * off for the whole process (on by default; off draws the grid triangle by
 * triangle; the results must not change). */
PB_API void pb_raster_set_depth_grid(int enabled);

#endif
