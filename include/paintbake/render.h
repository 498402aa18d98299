/* paintbake render: a small micropolygon preview renderer.
 *
 * The REYES loop in its plainest form, for previews and for measuring the
 * pipeline end to end: every quad (ptex face) of a surface in the pose being
 * drawn is diced at a rate chosen from its size on screen (about one
 * micropolygon per `mp_size` pixels, so rates are mostly not powers of two),
 * its grid vertices are shaded through a pb_shader (live projection paint or
 * a bake: the renderer cannot tell), lit with a head light, and rasterised
 * into a z-buffer (paintbake/raster.h: two triangles per micropolygon, the
 * shaded values interpolated across them).
 *
 * The geometry drawn and the paint are separate inputs, as in a renderer:
 * `geometry` is the surface in the frame's pose (any pose of the shader's
 * subdiv: same topology, e.g. pb_subdiv_create_posed), while the shader
 * finds the paint from the reference poses it was built with (a renderer's
 * Pref).  Both are addressed by the same ptex ids.  Ptex faces without
 * surface (holes) are skipped; quads off screen or behind the eye are culled
 * before dicing; a quad straddling the camera plane is diced at rate >= 16
 * and its micropolygons with a vertex behind the eye are dropped.
 *
 * Colour (show_coverage aside): a 1-channel variable is drawn grey, 2 channels as grey (the first),
 * 3 or 4 as RGB (the first three).  Values are linear; the output image is
 * linear float RGBA (alpha = 1 where the surface covers the pixel centre,
 * 0 on the background), to be written with pb_image_write_png(...,
 * encode_srgb=1) or pb_image_write_exr.
 *
 * Ownership: the image pb_render_run makes is the caller's
 * (pb_image_destroy); the shader and geometry are borrowed for the call.
 *
 * Threads: pb_render_run uses options->thread_count threads, the calling
 * thread being one of them (each with its own shader and dice workspaces
 * and image buffers); the image is the same for any thread count.  The
 * shader and geometry are only read, so several renders may share them.
 */
#ifndef PAINTBAKE_RENDER_H
#define PAINTBAKE_RENDER_H

#include "paintbake/camera.h"
#include "paintbake/core.h"
#include "paintbake/image.h"
#include "paintbake/paint.h"
#include "paintbake/subdiv.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Surfaces are two-sided: a micropolygon seen from behind is drawn (and lit
 * as if its normal were flipped toward the eye) unless cull_backfaces is
 * set. */
/* pb_render_options.ambient for no ambient light (0 is the default, 0.2). */
#define PB_RENDER_AMBIENT_NONE (-1.0)

typedef enum pb_render_lighting {
    PB_RENDER_LIT = 0, /* colour * (ambient + (1 - ambient) * |N . L|), L = to the eye */
    PB_RENDER_UNLIT    /* the shaded colour as is (for comparing paint, not shapes) */
} pb_render_lighting;

/* Largest image pb_render_run makes (width * height), e.g. 8192 x 8192. */
#define PB_RENDER_MAX_PIXELS ((size_t)1 << 26)
/* Largest image side. */
#define PB_RENDER_MAX_SIZE 16384u

/* Zero-initialised fields take the defaults given. */
typedef struct pb_render_options {
    size_t struct_size;     /* sizeof(pb_render_options), or 0 for this version's (core.h) */
    pb_camera camera;       /* required */
    uint32_t width, height; /* required, 1..16384 each */
    double mp_size;         /* target micropolygon edge in pixels; 0 = 1.0 */
    uint32_t max_rate;      /* largest dicing rate; 0 = 256 (<= PB_MAX_DICE_RATE) */
    pb_render_lighting lighting;
    double ambient;      /* LIT only: in [0, 1]; 0 = 0.2, PB_RENDER_AMBIENT_NONE = none */
    float background[3]; /* linear RGB of uncovered pixels (alpha 0 there) */
    /* 0 = 1.  Each thread holds its own depth, owner and colour buffers
     * (20 bytes a pixel); no more threads than quads run. */
    unsigned thread_count;
    /* 1: a grid whose normal faces away from the eye at every vertex is
     * dropped after dicing, before it is shaded (right for closed surfaces,
     * where the front hides it anyway; it saves about half the shading). */
    int cull_backfaces;
    /* 1: what is left to paint is drawn magenta: every point whose shaded
     * coverage is 0.5 or less (no view paints it) is coloured (1, 0, 1)
     * instead of its paint, lit as the paint is; the rest as usual. */
    int show_coverage;
} pb_render_options;

/* What a render did.  The *_seconds of the stages are thread-seconds summed
 * over the render threads (so they add up to about wall_seconds x threads);
 * wall_seconds is the whole call. */
typedef struct pb_render_stats {
    double dice_seconds;   /* choosing rates, dicing, projecting */
    double shade_seconds;  /* inside pb_shader_shade_grid */
    double raster_seconds; /* lighting, rasterising, merging the threads' buffers */
    double wall_seconds;
    uint64_t quads_drawn;             /* quads diced, shaded and rasterised */
    uint64_t quads_culled;            /* off screen or behind the camera */
    uint64_t quads_backfacing;        /* dropped by cull_backfaces */
    uint64_t quads_holes;             /* ptex faces without surface (never drawn) */
    uint64_t points_shaded;           /* grid vertices shaded */
    uint64_t pixels_covered;          /* pixels where the surface is */
    uint32_t min_rate, max_rate_used; /* over the quads drawn; 0 when none was */
    uint64_t power_of_two_grids;      /* drawn grids whose rate was a power of two */
    unsigned threads_used;
} pb_render_stats;

/* Renders `geometry` (ptex faces of subdiv `subdiv` of `shader`, the same
 * topology) shading variable `variable` into a new width x height x 4 image
 * (*out_image, the caller destroys it; NULL on failure).  `stats` may be
 * NULL.  Pixels are point-sampled at their centres (no antialiasing); where
 * two grids meet a pixel centre at exactly the same depth, the lower ptex
 * id wins, so the image is the same for every thread count.  Errors:
 * PB_ERR_INVALID_ARGUMENT (NULL, bad option or camera, a variable or subdiv
 * index out of range, a quad count differing from the shader's),
 * PB_ERR_LIMIT (image over PB_RENDER_MAX_SIZE or PB_RENDER_MAX_PIXELS),
 * PB_ERR_NO_MEMORY, and the shader's errors passed on (a bake that fails to
 * read) with err->where naming the ptex face: the first failing face in
 * ptex order, whatever the thread count. */
PB_API pb_result pb_render_run(const pb_subdiv *geometry, const pb_shader *shader, size_t subdiv,
                               size_t variable, const pb_render_options *options,
                               pb_image **out_image, pb_render_stats *stats, pb_error *err);

#ifdef __cplusplus
}
#endif
#endif
