/* The images `paintbake views` writes (views_render.h).
 *
 * Each view is rendered with the micropolygon rasteriser (paintbake/raster.h) at
 * twice the view's resolution in each direction and box-filtered down to
 * it, so silhouettes are antialiased.  Shading is a headlight: ambient plus
 * Lambert with the light at the camera, so what faces the camera is bright
 * and the shading itself shows which regions will feather off.  Back-facing
 * surface (seen through holes or on open meshes) is drawn darker; an
 * occluder is drawn flat.  Output is gray + alpha (alpha = the surface's
 * pixel coverage).
 *
 * Every object is drawn into the same depth buffer with two attributes,
 * its shade and its id; the id is constant over an object, so the
 * rasteriser's interpolation returns it up to rounding, and rounding gives
 * it back exactly.  A pixel's id is the one most of its subsamples show
 * (the background counting as id 0; a tie goes to the first in raster
 * order), so on a silhouette it is the object that covers most of it.
 */
#define _POSIX_C_SOURCE 200809L
#include "views_render.h"

#include <paintbake/raster.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define VIEWS_SUPERSAMPLE 2u

typedef struct shade_ctx {
    const pb_camera *camera;
    float id;
    int flat;
} shade_ctx;

static void headlight(void *user, size_t count, const pb_grid *grid, float *out)
{
    const shade_ctx *ctx = user;
    for (size_t k = 0; k < count; k++) {
        double dir[3];
        pb_camera_direction_to_eye(ctx->camera, grid->P + 3 * k, dir);
        const double *n = grid->N + 3 * k;
        double c = n[0] * dir[0] + n[1] * dir[1] + n[2] * dir[2];
        out[2 * k] = ctx->flat ? CLI_VIEWS_OCCLUDER_GREY
                               : (float)(c >= 0.0 ? 0.12 + 0.88 * c : 0.05 + 0.25 * -c);
        out[2 * k + 1] = ctx->id;
    }
}

/* The id most of the n subsample ids show. */
static uint32_t majority(const uint32_t *ids, unsigned n)
{
    uint32_t best = ids[0];
    unsigned best_count = 0;
    for (unsigned a = 0; a < n; a++) {
        unsigned count = 0;
        for (unsigned b = 0; b < n; b++)
            count += ids[b] == ids[a];
        if (count > best_count) {
            best = ids[a];
            best_count = count;
        }
    }
    return best;
}

/* Box-filters the supersampled buffers into the images. */
static void resolve(const pb_scene_view *view, const float *depth, const float *attrs,
                    pb_image *image, pb_image *ids)
{
    const uint32_t s = VIEWS_SUPERSAMPLE, W = view->width * s;
    for (uint32_t j = 0; j < view->height; j++)
        for (uint32_t i = 0; i < view->width; i++) {
            double sum = 0.0;
            unsigned covered = 0;
            uint32_t sample_ids[VIEWS_SUPERSAMPLE * VIEWS_SUPERSAMPLE];
            for (uint32_t b = 0; b < s; b++)
                for (uint32_t a = 0; a < s; a++) {
                    size_t p = (size_t)(j * s + b) * W + (i * s + a);
                    uint32_t id = 0;
                    if (isfinite(depth[p])) {
                        sum += attrs[2 * p];
                        covered++;
                        id = (uint32_t)lrintf(attrs[2 * p + 1]);
                    }
                    sample_ids[b * s + a] = id;
                }
            size_t pixel = (size_t)j * view->width + i;
            float *px = image->pixels + pixel * 2;
            px[0] = covered ? (float)(sum / covered) : 0.0f;
            px[1] = (float)covered / (float)(s * s);
            if (ids)
                ids->pixels[pixel] = (float)majority(sample_ids, s * s) / 65535.0f;
        }
}

pb_result cli_views_render(const pb_scene_view *view, const cli_views_object *objects,
                           size_t object_count, pb_image **out_image, pb_image **out_ids,
                           pb_error *err)
{
    const uint32_t s = VIEWS_SUPERSAMPLE;
    const uint32_t W = view->width * s, H = view->height * s;
    *out_image = NULL;
    if (out_ids)
        *out_ids = NULL;
    float *depth = malloc((size_t)W * H * sizeof(float));
    float *attrs = malloc((size_t)W * H * 2 * sizeof(float));
    pb_result r = PB_OK;
    if (!depth || !attrs)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    if (r == PB_OK)
        r = pb_image_create(view->width, view->height, 2, out_image, err);
    if (r == PB_OK && out_ids)
        r = pb_image_create(view->width, view->height, 1, out_ids, err);
    pb_raster_target target = {
        W, H, depth, attrs, 2, view->camera.projection == PB_PROJECTION_PERSPECTIVE, 0.0};
    if (r == PB_OK) {
        const float background[2] = {0.0f, 0.0f};
        pb_raster_clear(&target, background);
    }
    for (size_t o = 0; r == PB_OK && o < object_count; o++) {
        shade_ctx ctx = {&view->camera, (float)objects[o].id, objects[o].flat};
        pb_raster_options options;
        memset(&options, 0, sizeof options);
        options.mp_size = 1.0;
        options.shade = headlight;
        options.shade_user = &ctx;
        r = pb_raster_subdiv(objects[o].surface, &view->camera, &target, &options, err);
    }
    if (r == PB_OK)
        resolve(view, depth, attrs, *out_image, out_ids ? *out_ids : NULL);
    free(depth);
    free(attrs);
    if (r != PB_OK) {
        pb_image_destroy(*out_image);
        *out_image = NULL;
        if (out_ids) {
            pb_image_destroy(*out_ids);
            *out_ids = NULL;
        }
    }
    return r;
}
