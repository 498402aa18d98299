/* The demo's paint images (demo_paint.h).
 *
 * The view is rendered with the library's micropolygon rasteriser at 2 x 2
 * supersampling, every grid vertex carrying the rest-pose position of the
 * same (ptex, u, v) (the pose and the rest surface are diced at the same
 * rate) and how squarely it faces the camera.  The pattern is evaluated per
 * subpixel and averaged, so the grid lines are anti-aliased like a painter's
 * would be. */
#include "demo_paint.h"

#include "demo_draw.h"

#include <paintbake/raster.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define SUPERSAMPLE 2u
#define MAX_RATE 64u
#define ATTRS 4u /* rest position, facing */

/* Grid spacing of the pattern, in rest-pose world units (the character is
 * about 2 units tall). */
#define CELL 0.1
#define LINE_HALF_WIDTH 0.006

static double smoothstep(double e0, double e1, double x)
{
    double t = (x - e0) / (e1 - e0);
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    return t * t * (3 - 2 * t);
}

/* The base coat at rest position r, in sRGB (as a painter picks colours). */
static void pattern_color(const float *r, float out[3])
{
    static const float skin[3] = {0.93f, 0.76f, 0.62f}, teal[3] = {0.20f, 0.62f, 0.66f},
                       indigo[3] = {0.28f, 0.34f, 0.66f}, orange[3] = {0.93f, 0.56f, 0.22f};
    const float *base = r[1] > 1.56f                         ? skin
                        : fabsf(r[0]) > 0.36f && r[1] > 1.2f ? teal
                        : r[1] < 0.9f                        ? indigo
                                                             : orange;
    int parity = 0;
    double line = 1.0;
    for (int d = 0; d < 3; d++) {
        double t = r[d] / CELL;
        parity += (int)floor(t);
        double f = fabs(t - floor(t + 0.5)) * CELL; /* distance to the nearest grid plane */
        line = fmin(line, smoothstep(LINE_HALF_WIDTH * 0.5, LINE_HALF_WIDTH * 1.5, f));
    }
    float shade = (parity & 1) ? 0.72f : 1.0f;
    for (int c = 0; c < 3; c++)
        out[c] = (float)((base[c] * shade) * (0.15 + 0.85 * line));
}

/* The 1-channel variable at rest position r: soft dots on a lattice. */
static float pattern_mask(const float *r)
{
    const double spacing = 0.08, radius = 0.022;
    double d2 = 0.0;
    for (int d = 0; d < 3; d++) {
        double t = r[d] / spacing;
        double f = (t - floor(t + 0.5)) * spacing;
        d2 += f * f;
    }
    return (float)(1.0 - smoothstep(radius * 0.7, radius, sqrt(d2)));
}

static uint32_t next_random(uint32_t *state)
{
    *state = *state * 1664525u + 1013904223u;
    return *state >> 8;
}

static double uniform(uint32_t *state)
{
    return (double)next_random(state) / (double)(1u << 24);
}

typedef struct render_buffers {
    pb_raster_target target;
    double *grid;  /* P, N of the pose, P of the rest surface: 9 per point */
    double *xyd;   /* 3 per point */
    float *attrs;  /* ATTRS per point */
    float *cover;  /* per output pixel: surface coverage */
    float *facing; /* per output pixel: mean facing of covered subpixels */
} render_buffers;

static pb_result rasterise(const demo_paint_view *view, render_buffers *rb, pb_error *err)
{
    const uint32_t W = rb->target.width, H = rb->target.height;
    const size_t points = pb_grid_point_count(MAX_RATE, PB_SAMPLE_VERTICES);
    pb_dice_workspace *ws = NULL;
    pb_result r = pb_dice_workspace_create(&ws, err);
    const size_t quads = pb_subdiv_quad_count(view->pose);
    for (uint32_t ptex = 0; r == PB_OK && ptex < quads; ptex++) {
        if (!pb_subdiv_ptex_has_surface(view->pose, ptex))
            continue;
        uint32_t rate = 0;
        r = pb_raster_face_rate(view->pose, ptex, view->camera, W, H, 1.0, MAX_RATE, ws, &rate,
                                err);
        if (r != PB_OK || rate == 0)
            continue;
        double *P = rb->grid, *N = rb->grid + 3 * points, *R = rb->grid + 6 * points;
        pb_grid pose_grid = {P, NULL, NULL, N}, rest_grid = {R, NULL, NULL, NULL};
        r = pb_subdiv_dice(view->pose, ptex, rate, PB_SAMPLE_VERTICES, ws, &pose_grid, err);
        if (r == PB_OK)
            r = pb_subdiv_dice(view->rest, ptex, rate, PB_SAMPLE_VERTICES, ws, &rest_grid, err);
        const size_t count = pb_grid_point_count(rate, PB_SAMPLE_VERTICES);
        for (size_t k = 0; r == PB_OK && k < count; k++) {
            double *v = rb->xyd + 3 * k, dir[3];
            pb_camera_project(view->camera, W, H, P + 3 * k, v, v + 1, v + 2);
            pb_camera_direction_to_eye(view->camera, P + 3 * k, dir);
            const double *n = N + 3 * k;
            float *a = rb->attrs + ATTRS * k;
            for (int d = 0; d < 3; d++)
                a[d] = (float)R[3 * k + d];
            a[3] = (float)(n[0] * dir[0] + n[1] * dir[1] + n[2] * dir[2]);
        }
        if (r == PB_OK)
            pb_raster_grid(&rb->target, rate, rb->xyd, rb->attrs);
    }
    pb_dice_workspace_destroy(ws);
    return r;
}

/* Averages the subpixels into the base coat and the mask's dots. */
static void resolve(const demo_paint_view *view, render_buffers *rb, pb_image *color,
                    pb_image *mask)
{
    const uint32_t s = SUPERSAMPLE, W = rb->target.width;
    for (uint32_t j = 0; j < view->height; j++)
        for (uint32_t i = 0; i < view->width; i++) {
            float rgb[3] = {0, 0, 0}, dots = 0, facing = 0;
            unsigned covered = 0;
            for (uint32_t b = 0; b < s; b++)
                for (uint32_t a = 0; a < s; a++) {
                    size_t p = (size_t)(j * s + b) * W + (i * s + a);
                    if (!isfinite(rb->target.depth[p]))
                        continue;
                    const float *at = rb->target.attrs + ATTRS * p;
                    float c[3];
                    pattern_color(at, c);
                    for (int d = 0; d < 3; d++)
                        rgb[d] += pb_srgb_to_linear(c[d]);
                    dots += pattern_mask(at);
                    facing += at[3];
                    covered++;
                }
            const size_t px = (size_t)j * view->width + i;
            float *cp = color->pixels + 4 * px, *mp = mask->pixels + 2 * px;
            rb->cover[px] = (float)covered / (float)(s * s);
            rb->facing[px] = covered ? facing / (float)covered : 0.0f;
            for (int d = 0; d < 3; d++)
                cp[d] = covered ? rgb[d] / (float)covered : 0.0f;
            mp[0] = covered ? dots / (float)covered : 0.0f;
            /* The painter covers what the view sees squarely; the live
             * shader's feathering fades the rest anyway. */
            float region = (float)smoothstep(0.3, 0.55, rb->facing[px]) * rb->cover[px];
            cp[3] = region;
            mp[1] = region;
        }
}

/* Brush strokes: random walks from points on the body, drawn into the
 * colour and (as value 1) into the mask. */
static void paint_strokes(const demo_paint_view *view, const render_buffers *rb, pb_image *color,
                          pb_image *mask)
{
    static const float palette[5][3] = {
        {0.85f, 0.08f, 0.10f}, {1.0f, 0.88f, 0.15f},  {0.98f, 0.98f, 0.95f},
        {0.10f, 0.45f, 0.18f}, {0.75f, 0.15f, 0.70f},
    };
    uint32_t state = view->seed * 2654435761u + 12345u;
    const double size = view->width < view->height ? view->width : view->height;
    for (unsigned s = 0; s < view->strokes; s++) {
        double xy[2 * 10];
        double x = 0, y = 0;
        int found = 0;
        for (int tries = 0; tries < 200 && !found; tries++) {
            x = uniform(&state) * view->width;
            y = uniform(&state) * view->height;
            size_t p = (size_t)y * view->width + (size_t)x;
            found = rb->facing[p] > 0.6f && rb->cover[p] >= 1.0f;
        }
        if (!found)
            continue;
        double angle = uniform(&state) * 6.283185307179586,
               step = size * (0.025 + 0.02 * uniform(&state));
        size_t n = 6 + next_random(&state) % 5;
        for (size_t k = 0; k < n; k++) {
            xy[2 * k] = x;
            xy[2 * k + 1] = y;
            angle += (uniform(&state) - 0.5) * 0.9;
            x += step * cos(angle);
            y += step * sin(angle);
        }
        const float *c = palette[s % 5];
        float rgba[4] = {pb_srgb_to_linear(c[0]), pb_srgb_to_linear(c[1]), pb_srgb_to_linear(c[2]),
                         1.0f};
        const float ya[2] = {1.0f, 1.0f};
        double radius = size * (0.007 + 0.008 * uniform(&state));
        demo_stroke(color, xy, n, radius, rgba);
        demo_stroke(mask, xy, n, radius, ya);
    }
}

static void paint_text(const demo_paint_view *view, pb_image *color)
{
    const uint32_t size = view->width < view->height ? view->width : view->height;
    /* The torso's centre projects onto the chest, back or side, or onto
     * the head from above. */
    const double anchor[3] = {0.0, 1.25, 0.0};
    double ax = 0, ay = 0;
    if (!pb_camera_project(view->camera, view->width, view->height, anchor, &ax, &ay, NULL))
        return;
    const float ink[4] = {pb_srgb_to_linear(0.08f), pb_srgb_to_linear(0.06f),
                          pb_srgb_to_linear(0.20f), 1.0f};
    int scale = (int)(size / 110u) > 1 ? (int)(size / 110u) : 1;
    if (view->label) {
        int w = demo_text_width(view->label, scale);
        demo_text(color, (int)ax - w / 2, (int)ay - DEMO_TEXT_HEIGHT * scale, scale, view->label,
                  ink);
    }
    if (view->caption) {
        int small = scale > 1 ? scale / 2 : 1;
        int w = demo_text_width(view->caption, small);
        demo_text(color, (int)ax - w / 2, (int)ay + 2 * small, small, view->caption, ink);
    }
}

pb_result demo_paint_render(const demo_paint_view *view, pb_image **out_color, pb_image **out_mask,
                            pb_error *err)
{
    *out_color = NULL;
    *out_mask = NULL;
    const uint32_t W = view->width * SUPERSAMPLE, H = view->height * SUPERSAMPLE;
    const size_t points = pb_grid_point_count(MAX_RATE, PB_SAMPLE_VERTICES);
    const size_t pixels = (size_t)view->width * view->height;
    render_buffers rb;
    memset(&rb, 0, sizeof rb);
    rb.target.width = W;
    rb.target.height = H;
    rb.target.depth = malloc((size_t)W * H * sizeof(float));
    rb.target.attrs = malloc((size_t)W * H * ATTRS * sizeof(float));
    rb.target.attr_count = ATTRS;
    rb.target.perspective = view->camera->projection == PB_PROJECTION_PERSPECTIVE;
    rb.grid = malloc(points * 9 * sizeof(double));
    rb.xyd = malloc(points * 3 * sizeof(double));
    rb.attrs = malloc(points * ATTRS * sizeof(float));
    rb.cover = malloc(pixels * sizeof(float));
    rb.facing = malloc(pixels * sizeof(float));
    pb_image *color = NULL, *mask = NULL;
    pb_result r = PB_OK;
    if (!rb.target.depth || !rb.target.attrs || !rb.grid || !rb.xyd || !rb.attrs || !rb.cover ||
        !rb.facing)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory painting a view");
    if (r == PB_OK)
        r = pb_image_create(view->width, view->height, 4, &color, err);
    if (r == PB_OK)
        r = pb_image_create(view->width, view->height, 2, &mask, err);
    if (r == PB_OK) {
        pb_raster_clear(&rb.target, NULL);
        r = rasterise(view, &rb, err);
    }
    if (r == PB_OK) {
        resolve(view, &rb, color, mask);
        paint_strokes(view, &rb, color, mask);
        paint_text(view, color);
        /* Marks that ran off the body paint nothing (and must not bleed into
         * the silhouette through the paint filter). */
        for (size_t p = 0; p < pixels; p++) {
            color->pixels[4 * p + 3] = fminf(color->pixels[4 * p + 3], rb.cover[p]);
            mask->pixels[2 * p + 1] = fminf(mask->pixels[2 * p + 1], rb.cover[p]);
        }
    }
    free(rb.target.depth);
    free(rb.target.attrs);
    free(rb.grid);
    free(rb.xyd);
    free(rb.attrs);
    free(rb.cover);
    free(rb.facing);
    if (r != PB_OK) {
        pb_image_destroy(color);
        pb_image_destroy(mask);
        return r;
    }
    *out_color = color;
    *out_mask = mask;
    return PB_OK;
}
