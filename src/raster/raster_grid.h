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

#endif
