/* The demo's paint: what a painter would have painted over one rendered
 * view of the character, generated in code.
 *
 * The base coat is a 3D pattern of the surface's REST position (a checker
 * with dark grid lines, one colour per body part), so it is the same
 * wherever several views or poses see one surface point: seams between
 * views and blur show up as broken or soft grid lines, not as noise.  Over
 * it go image-space marks that only this view has: brush strokes and a
 * label in block letters.  The painter's mask (alpha) covers the part of
 * the body this view looks at squarely. */
#ifndef CLI_DEMO_PAINT_H
#define CLI_DEMO_PAINT_H

#include <paintbake/camera.h>
#include <paintbake/image.h>
#include <paintbake/subdiv.h>

typedef struct demo_paint_view {
    const pb_subdiv *pose; /* the surface as the view saw it */
    const pb_subdiv *rest; /* the same topology at rest: the pattern follows it */
    const pb_camera *camera;
    uint32_t width, height;
    const char *label;   /* block letters on the body, or NULL */
    const char *caption; /* a smaller line under the label, or NULL */
    unsigned strokes;    /* brush strokes (0: the base coat only) */
    uint32_t seed;       /* of the strokes' random walk */
} demo_paint_view;

/* Paints one view: *out_color RGBA (linear colour, straight alpha = the
 * mask), *out_mask Y + A (the 1-channel variable: dots of the rest
 * position, and the strokes; the same alpha).  The caller destroys both. */
pb_result demo_paint_render(const demo_paint_view *view, pb_image **out_color, pb_image **out_mask,
                            pb_error *err);

#endif
