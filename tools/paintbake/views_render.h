/* The images of `paintbake views` (views_render.c): a view of some of a
 * scene's subdivs in one pose, grey-shaded, and optionally which subdiv
 * each pixel shows. */
#ifndef CLI_VIEWS_RENDER_H
#define CLI_VIEWS_RENDER_H

#include <paintbake/image.h>
#include <paintbake/scene.h>

#include <stddef.h>
#include <stdint.h>

/* One surface to draw: its posed surface, its object id (> 0) and whether
 * it is drawn flat (an occluder) instead of lit. */
typedef struct cli_views_object {
    const pb_subdiv *surface;
    uint32_t id;
    int flat;
} cli_views_object;

/* Grey shade of an occluder: darker than anything lit and facing the camera
 * (0.12 and up), so a painter sees where paint will not go. */
#define CLI_VIEWS_OCCLUDER_GREY 0.25f

/* Renders `objects` together (one z-buffer: a nearer object hides a farther
 * one) through `view`'s camera into *out_image, gray + alpha at the view's
 * size (linear values, the caller encodes them), and, when out_ids is not
 * NULL, into *out_ids a one-channel image holding in each pixel the id
 * that most of its subsamples show, 0 for the background, divided by 65535
 * (so a 16-bit PNG stores the id itself). */
pb_result cli_views_render(const pb_scene_view *view, const cli_views_object *objects,
                           size_t object_count, pb_image **out_image, pb_image **out_ids,
                           pb_error *err);

#endif
