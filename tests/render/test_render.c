/* The preview renderer (paintbake/render.h) through the library: a flat
 * painted grid seen from its own view reproduces the paint image; baked and
 * live renders agree; coverage and lighting against ray-cast and analytic
 * references; the image is the same for any thread count; dicing rates are
 * mostly not powers of two; paint follows the reference pose (Pref) when
 * another pose is drawn; back faces, the near plane, and errors. */
#include "render_fixture.h"

#include <paintbake/bake.h>
#include <paintbake/sampler.h>

static pb_render_options own_view(const pb_scene *scene, pb_render_lighting lighting)
{
    pb_render_options o;
    memset(&o, 0, sizeof o);
    o.camera = scene->subdivs[0].poses[0].views[0].camera;
    o.width = RF_SIZE;
    o.height = RF_SIZE;
    o.lighting = lighting;
    o.thread_count = 2;
    return o;
}

static pb_render_options look_at(const double eye[3], const double at[3], double fov, uint32_t w,
                                 uint32_t h)
{
    pb_render_options o;
    memset(&o, 0, sizeof o);
    const double up[3] = {0, 1, 0};
    PB_CHECK(pb_camera_look_at(eye, at, up, PB_PROJECTION_PERSPECTIVE, fov, &o.camera, NULL) ==
             PB_OK);
    o.width = w;
    o.height = h;
    o.thread_count = 2;
    return o;
}

/* Where the ray through pixel centre (i, j) meets the plane z = 0, or 0 if
 * it does not in front of the camera. */
static int hit_plane(const pb_camera *cam, uint32_t w, uint32_t h, uint32_t i, uint32_t j,
                     double P[3])
{
    double org[3], dir[3];
    pb_camera_pixel_ray(cam, w, h, i + 0.5, j + 0.5, org, dir);
    if (dir[2] == 0.0)
        return 0;
    double t = -org[2] / dir[2];
    if (!(t > 0.0))
        return 0;
    for (int k = 0; k < 3; k++)
        P[k] = org[k] + t * dir[k];
    return 1;
}

/* Pixels whose coverage differs from the ray-cast coverage of the square
 * [-1,1]^2 at z = 0, and pixels whose centre is within `band` (world units)
 * of the square's border, where a different answer is allowed. */
static void compare_coverage(const pb_image *img, const pb_camera *cam, double band, size_t *wrong,
                             size_t *expected)
{
    *wrong = 0;
    *expected = 0;
    for (uint32_t j = 0; j < img->height; j++)
        for (uint32_t i = 0; i < img->width; i++) {
            double P[3];
            int hit = hit_plane(cam, img->width, img->height, i, j, P);
            int in = hit && fabs(P[0]) <= 1.0 && fabs(P[1]) <= 1.0;
            int near_edge = hit && fabs(fabs(P[0]) - 1.0) < band && fabs(P[1]) <= 1.0 + band;
            near_edge |= hit && fabs(fabs(P[1]) - 1.0) < band && fabs(P[0]) <= 1.0 + band;
            int got = img->pixels[((size_t)j * img->width + i) * 4 + 3] == 1.0f;
            *expected += in;
            if (got != in && !near_edge)
                (*wrong)++;
        }
}

/* The unlit live render from the painted view is the paint image: every
 * pixel centre sees the surface point the view projected there.  What
 * separates them is the renderer's interpolation across micropolygons of
 * about a pixel and the live lookup's footprint filter, a blur of about a
 * pixel: on this paint (features >= 10 pixels) ~55 dB, max error 0.005.
 * The same paint shifted by a quarter of a pixel scores 46 dB, by half a
 * pixel 40 dB, flipped upside down 14 dB (computed from rf_paint), so
 * 48 dB and a max error of 0.012 catch any misplacement of the paint. */
PB_TEST(flat_live_matches_paint)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(rf_write_flat_scene(dir));
    pb_shader *live = pt_live(scene);
    PB_CHECK(live != NULL);
    if (!live)
        return;
    pb_render_options o = own_view(scene, PB_RENDER_UNLIT);
    pb_render_stats st;
    pb_image *img = rf_render(scene->subdivs[0].poses[0].subdiv, live, 0, &o, &st);
    PB_CHECK(img != NULL);
    if (img) {
        PB_CHECK(img->width == RF_SIZE && img->height == RF_SIZE && img->channels == 4);
        const pb_image *paint = scene->subdivs[0].poses[0].views[0].paint[0];
        double max_err = 0.0;
        size_t n = 0;
        double psnr = rf_psnr(img, paint->pixels, 3, 2, &max_err, &n);
        fprintf(stderr, "live vs paint: PSNR %.2f dB, max %.4f over %zu pixels\n", psnr, max_err,
                n);
        PB_CHECK(n > 80 * 80);
        PB_CHECK(psnr >= 48.0);
        PB_CHECK(max_err <= 0.012);
        /* coverage: the square as a ray caster sees it (0.005 world units
         * is a fifth of a pixel here) */
        size_t wrong, expected;
        compare_coverage(img, &o.camera, 0.005, &wrong, &expected);
        PB_CHECK(wrong == 0);
        PB_CHECK(rf_covered(img) >= expected - 4 * 96 && rf_covered(img) <= expected + 4 * 96);
        PB_CHECK(st.pixels_covered == rf_covered(img));
        /* the background is the option's colour with alpha 0 */
        PB_CHECK(img->pixels[3] == 0.0f && img->pixels[0] == 0.0f);
        PB_CHECK(st.quads_drawn == 16 && st.quads_culled == 0 && st.quads_holes == 0);
        PB_CHECK(st.points_shaded >= 16u * 4u);
    }
    pb_image_destroy(img);
    pb_shader_destroy(live);
    pb_scene_destroy(scene);
}

/* A 1-channel variable is drawn grey: m is painted with Cs's red channel,
 * so its render is Cs's red in all three channels. */
PB_TEST(one_channel_is_grey)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(rf_write_flat_scene(dir));
    pb_shader *live = pt_live(scene);
    PB_CHECK(live != NULL);
    if (!live)
        return;
    pb_render_options o = own_view(scene, PB_RENDER_UNLIT);
    pb_image *cs = rf_render(scene->subdivs[0].poses[0].subdiv, live, 0, &o, NULL);
    pb_image *m = rf_render(scene->subdivs[0].poses[0].subdiv, live, 1, &o, NULL);
    PB_CHECK(cs && m);
    if (cs && m) {
        size_t bad = 0;
        for (size_t p = 0; p < (size_t)RF_SIZE * RF_SIZE; p++) {
            const float *a = cs->pixels + 4 * p, *b = m->pixels + 4 * p;
            if (a[3] != b[3] || b[0] != b[1] || b[0] != b[2] || fabsf(a[0] - b[0]) > 1e-6f)
                bad++;
        }
        PB_CHECK(bad == 0);
    }
    pb_image_destroy(cs);
    pb_image_destroy(m);
    pb_shader_destroy(live);
    pb_scene_destroy(scene);
}

static pb_shader *bake_and_open(const pb_scene *scene, const char *out, pb_sampler **sampler)
{
    pb_bake_options bo;
    memset(&bo, 0, sizeof bo);
    bo.thread_count = 2;
    pb_error err;
    pb_shader *shader = NULL;
    if (pb_bake_run(scene, &bo, out, NULL, NULL, NULL, &err) != PB_OK ||
        pb_sampler_open(out, NULL, sampler, &err) != PB_OK ||
        pb_sampler_create_shader(*sampler, &shader, &err) != PB_OK) {
        char buf[2048];
        fprintf(stderr, "bake: %s\n", pb_error_format(&err, buf, sizeof buf));
        return NULL;
    }
    return shader;
}

/* Baked against live, from the painted view and from an oblique one (where
 * rates are arbitrary, so the sampler interpolates within and between
 * levels).  The bake stores each quad at the power of two where a texel is
 * about a paint pixel and resamples on lookup, another blur of about a
 * pixel: measured 50 dB (own view) and 47 dB (oblique).  The bounds, 44
 * and 42 dB, are below that by a margin and above what a quarter-pixel
 * misplacement of the paint scores (46 dB from the painted view, see
 * flat_live_matches_paint; a wrong quad or orientation is far below). */
PB_TEST(baked_matches_live)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(rf_write_flat_scene(dir));
    pb_shader *live = pt_live(scene);
    char out[600];
    snprintf(out, sizeof out, "%s/bake", dir);
    pb_sampler *sampler = NULL;
    pb_shader *baked = scene ? bake_and_open(scene, out, &sampler) : NULL;
    PB_CHECK(live && baked);
    if (live && baked) {
        const pb_subdiv *g = scene->subdivs[0].poses[0].subdiv;
        const double eye[3] = {1.5, -2.0, 3.5}, at[3] = {0.1, 0.1, 0};
        pb_render_options views[2] = {own_view(scene, PB_RENDER_UNLIT),
                                      look_at(eye, at, 40.0, 160, 120)};
        views[1].lighting = PB_RENDER_UNLIT;
        const double bound[2] = {44.0, 42.0};
        for (int v = 0; v < 2; v++) {
            pb_image *a = rf_render(g, live, 0, &views[v], NULL);
            pb_image *b = rf_render(g, baked, 0, &views[v], NULL);
            PB_CHECK(a && b);
            if (a && b) {
                double max_err = 0.0;
                size_t n = 0;
                double psnr = rf_psnr(a, b->pixels, 4, 2, &max_err, &n);
                fprintf(stderr, "view %d: baked vs live PSNR %.2f dB, max %.4f over %zu pixels\n",
                        v, psnr, max_err, n);
                PB_CHECK(n > 2000);
                PB_CHECK(psnr >= bound[v]);
                PB_CHECK(rf_covered(a) == rf_covered(b));
            }
            pb_image_destroy(a);
            pb_image_destroy(b);
        }
    }
    pb_shader_destroy(baked);
    pb_sampler_close(sampler);
    pb_shader_destroy(live);
    pb_scene_destroy(scene);
}

/* A torus (curved, extraordinary-free but with back faces and overlaps) and
 * the flat grid, lit: the images are bit-identical for 1, 2, 3 and 5
 * threads (the threads' buffers merge by depth and ptex id). */
PB_TEST(threads_identical)
{
    const char *dir = pt_temp_dir();
    pt_write_image(dir, "paint.png", RF_SIZE, RF_SIZE, 3, rf_paint, NULL, 1);
    char json[2048];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3}],\n"
             " \"subdivs\": [{\"name\": \"torus\", \"mesh\": \"%s/catmark_torus.obj\", "
             "\"poses\": [{\"name\": \"ref\", \"views\": [\n"
             "  {\"name\": \"front\", \"camera\": {\"eye\": [0,0,6], \"look_at\": [0,0,0], "
             "\"fov_y_deg\": 35}, \"paint\": {\"Cs\": \"paint.png\"}}]}]}]}\n",
             PB_TEST_MESHES);
    pb_scene *scene = pt_read_scene(dir, json);
    pb_shader *live = pt_live(scene);
    PB_CHECK(live != NULL);
    if (!live)
        return;
    const double eye[3] = {1.8, 2.4, 2.2}, at[3] = {0, 0, 0};
    pb_render_options o = look_at(eye, at, 45.0, 200, 150);
    pb_image *ref = NULL;
    const unsigned counts[4] = {1, 2, 3, 5};
    for (int k = 0; k < 4; k++) {
        o.thread_count = counts[k];
        pb_render_stats st;
        pb_image *img = rf_render(scene->subdivs[0].poses[0].subdiv, live, 0, &o, &st);
        PB_CHECK(img != NULL);
        if (!img)
            continue;
        PB_CHECK(st.threads_used == counts[k]);
        fprintf(stderr, "%u threads: %zu pixels covered\n", counts[k], rf_covered(img));
        PB_CHECK(rf_covered(img) > 5000);
        if (!ref)
            ref = img;
        else {
            PB_CHECK(memcmp(ref->pixels, img->pixels, (size_t)200 * 150 * 4 * sizeof(float)) == 0);
            pb_image_destroy(img);
        }
    }
    pb_image_destroy(ref);
    pb_shader_destroy(live);
    pb_scene_destroy(scene);
}

/* Two sheets of 2 x 2 quads, side by side in the reference pose (so the
 * view paints them differently) and drawn on top of each other: every
 * pixel is a depth tie, which the lower ptex ids (sheet A) must win, for
 * any thread count: the image is that of sheet A alone (B moved away). */
PB_TEST(ties_go_to_lower_ptex)
{
    const char *dir = pt_temp_dir();
    char path[600];
    pt_path(path, sizeof path, dir, "sheets.obj");
    FILE *f = fopen(path, "w");
    PB_CHECK(f != NULL);
    if (!f)
        return;
    for (int sheet = 0; sheet < 2; sheet++)
        for (int j = 0; j <= 2; j++)
            for (int i = 0; i <= 2; i++)
                fprintf(f, "v %d %d 0\n", i - 1 + 3 * sheet, j - 1);
    for (int sheet = 0; sheet < 2; sheet++)
        for (int j = 0; j < 2; j++)
            for (int i = 0; i < 2; i++) {
                int v = 9 * sheet + 3 * j + i + 1;
                fprintf(f, "f %d %d %d %d\n", v, v + 1, v + 4, v + 3);
            }
    fclose(f);
    pt_write_image(dir, "paint.png", 256, 128, 3, rf_paint, NULL, 1);
    pb_scene *scene = pt_read_scene(
        dir, "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3}],\n"
             " \"subdivs\": [{\"name\": \"sheets\", \"mesh\": \"sheets.obj\", \"poses\": "
             "[{\"name\": \"ref\", \"views\": [\n"
             "  {\"name\": \"wide\", \"camera\": {\"eye\": [1.5,0,6], \"look_at\": [1.5,0,0], "
             "\"fov_y_deg\": 30}, \"paint\": {\"Cs\": \"paint.png\"}}]}]}]}\n");
    pb_shader *live = pt_live(scene);
    PB_CHECK(live != NULL);
    if (!live)
        return;
    const pb_subdiv *ref = scene->subdivs[0].poses[0].subdiv;
    double on[18 * 3], away[18 * 3];
    memcpy(on, pb_subdiv_positions(ref), sizeof on);
    memcpy(away, on, sizeof away);
    for (int k = 9; k < 18; k++) {
        on[3 * k] -= 3.0;
        away[3 * k] += 30.0;
    }
    pb_subdiv *stacked = NULL, *alone = NULL;
    PB_CHECK(pb_subdiv_create_posed(ref, on, 18, &stacked, NULL) == PB_OK);
    PB_CHECK(pb_subdiv_create_posed(ref, away, 18, &alone, NULL) == PB_OK);
    const double eye[3] = {0.3, -0.4, 3.0}, at[3] = {0, 0, 0};
    pb_render_options o = look_at(eye, at, 50.0, 120, 100);
    o.thread_count = 1;
    pb_image *want = rf_render(alone, live, 0, &o, NULL);
    PB_CHECK(want && rf_covered(want) > 3000);
    for (unsigned t = 1; want && t <= 4; t++) {
        o.thread_count = t;
        pb_image *got = rf_render(stacked, live, 0, &o, NULL);
        PB_CHECK(got != NULL);
        if (got) {
            size_t differ = 0;
            for (size_t p = 0; p < (size_t)120 * 100 * 4; p++)
                differ += got->pixels[p] != want->pixels[p];
            if (differ)
                fprintf(stderr, "%u threads: %zu values differ\n", t, differ);
            PB_CHECK(differ == 0);
        }
        pb_image_destroy(got);
    }
    pb_image_destroy(want);
    pb_subdiv_destroy(stacked);
    pb_subdiv_destroy(alone);
    pb_shader_destroy(live);
    pb_scene_destroy(scene);
}

/* Rates follow screen size: under an oblique perspective camera the 16
 * quads get different rates, most of them not powers of two, and a smaller
 * mp_size dices finer. */
PB_TEST(rates_not_powers_of_two)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(rf_write_flat_scene(dir));
    pb_shader *live = pt_live(scene);
    PB_CHECK(live != NULL);
    if (!live)
        return;
    const double eye[3] = {1.5, -2.0, 3.5}, at[3] = {0.1, 0.1, 0};
    pb_render_options o = look_at(eye, at, 40.0, 320, 240);
    pb_render_stats st, fine;
    pb_image *a = rf_render(scene->subdivs[0].poses[0].subdiv, live, 0, &o, &st);
    o.mp_size = 0.5;
    pb_image *b = rf_render(scene->subdivs[0].poses[0].subdiv, live, 0, &o, &fine);
    PB_CHECK(a && b);
    fprintf(stderr, "rates %u..%u, %llu of %llu grids powers of two\n", st.min_rate,
            st.max_rate_used, (unsigned long long)st.power_of_two_grids,
            (unsigned long long)st.quads_drawn);
    PB_CHECK(st.quads_drawn == 16);
    PB_CHECK(st.min_rate < st.max_rate_used);
    PB_CHECK(st.power_of_two_grids * 2 < st.quads_drawn);
    PB_CHECK(fine.min_rate >= 2 * st.min_rate - 1 &&
             fine.max_rate_used >= 2 * st.max_rate_used - 1);
    PB_CHECK(fine.points_shaded > 3 * st.points_shaded);
    pb_image_destroy(a);
    pb_image_destroy(b);
    pb_shader_destroy(live);
    pb_scene_destroy(scene);
}

/* Drawing another pose: the grid moved by d and the camera moved by d give
 * the image of the reference pose, because the paint is found from the
 * reference pose (Pref), not from the drawn positions. */
PB_TEST(paint_follows_reference_pose)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(rf_write_flat_scene(dir));
    pb_shader *live = pt_live(scene);
    PB_CHECK(live != NULL);
    if (!live)
        return;
    const pb_subdiv *ref = scene->subdivs[0].poses[0].subdiv;
    const pb_mesh *mesh = pb_subdiv_mesh(ref);
    double *moved = malloc(mesh->vertex_count * 3 * sizeof(double));
    const double d[3] = {0.375, -0.25, 0.5};
    for (size_t i = 0; i < mesh->vertex_count * 3; i++)
        moved[i] = pb_subdiv_positions(ref)[i] + d[i % 3];
    pb_subdiv *posed = NULL;
    PB_CHECK(pb_subdiv_create_posed(ref, moved, mesh->vertex_count, &posed, NULL) == PB_OK);
    const double eye[3] = {0, 0, 5}, at[3] = {0, 0, 0};
    const double eye2[3] = {d[0], d[1], 5 + d[2]}, at2[3] = {d[0], d[1], d[2]};
    pb_render_options o1 = look_at(eye, at, 30.0, RF_SIZE, RF_SIZE);
    pb_render_options o2 = look_at(eye2, at2, 30.0, RF_SIZE, RF_SIZE);
    o1.lighting = o2.lighting = PB_RENDER_UNLIT;
    pb_image *a = rf_render(ref, live, 0, &o1, NULL);
    pb_image *b = posed ? rf_render(posed, live, 0, &o2, NULL) : NULL;
    PB_CHECK(a && b);
    if (a && b) {
        double max_err = 0.0;
        size_t n = 0;
        rf_psnr(a, b->pixels, 4, 1, &max_err, &n);
        PB_CHECK(n > 80 * 80);
        PB_CHECK(max_err < 1e-4);
        long dc = (long)rf_covered(a) - (long)rf_covered(b);
        PB_CHECK(labs(dc) <= 4);
        /* and the posed surface seen from the reference camera shows the
         * paint shifted: the pose really moved */
        pb_image *c = rf_render(posed, live, 0, &o1, NULL);
        PB_CHECK(c != NULL);
        if (c) {
            double psnr = rf_psnr(a, c->pixels, 4, 1, NULL, NULL);
            PB_CHECK(psnr < 25.0);
        }
        pb_image_destroy(c);
    }
    pb_image_destroy(a);
    pb_image_destroy(b);
    pb_subdiv_destroy(posed);
    free(moved);
    pb_shader_destroy(live);
    pb_scene_destroy(scene);
}

/* The head light: lit / unlit = ambient + (1 - ambient) |N . L| with L the
 * direction from the surface point to the eye, here N = +z and the point
 * the ray through the pixel centre hits; the light is interpolated from
 * the grid vertices, so it matches to the curvature of cos over a
 * micropolygon (< 1e-4 at this size).  Orthographic: N . L = 1, lit =
 * unlit exactly. */
PB_TEST(head_light)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(rf_write_flat_scene(dir));
    pb_shader *live = pt_live(scene);
    PB_CHECK(live != NULL);
    if (!live)
        return;
    const pb_subdiv *g = scene->subdivs[0].poses[0].subdiv;
    const double eye[3] = {0.8, -0.6, 1.6}, at[3] = {0, 0, 0};
    /* 0.25, and none at all (PB_RENDER_AMBIENT_NONE: lit = |N . L| unlit) */
    static const double ambients[2] = {0.25, PB_RENDER_AMBIENT_NONE};
    for (int t = 0; t < 2; t++) {
        const double a = ambients[t] < 0.0 ? 0.0 : ambients[t];
        pb_render_options o = look_at(eye, at, 70.0, 160, 160);
        o.ambient = ambients[t];
        pb_image *lit = rf_render(g, live, 0, &o, NULL);
        o.lighting = PB_RENDER_UNLIT;
        pb_image *unlit = rf_render(g, live, 0, &o, NULL);
        PB_CHECK(lit && unlit);
        if (lit && unlit) {
            double worst = 0.0;
            size_t n = 0;
            for (uint32_t j = 0; j < 160; j++)
                for (uint32_t i = 0; i < 160; i++) {
                    double P[3];
                    if (!rf_inside(lit, i, j, 1) || !hit_plane(&o.camera, 160, 160, i, j, P))
                        continue;
                    double L[3];
                    pb_camera_direction_to_eye(&o.camera, P, L);
                    double want = a + (1.0 - a) * fabs(L[2]);
                    const float *pa = lit->pixels + ((size_t)j * 160 + i) * 4;
                    const float *pb = unlit->pixels + ((size_t)j * 160 + i) * 4;
                    for (int c = 0; c < 3; c++)
                        worst = fmax(worst, fabs(pa[c] - want * pb[c]));
                    n++;
                }
            fprintf(stderr, "head light, ambient %g: max error %.2e over %zu pixels\n", a, worst,
                    n);
            PB_CHECK(n > 5000);
            PB_CHECK(worst < 2e-4);
        }
        pb_image_destroy(lit);
        pb_image_destroy(unlit);
    }

    pb_render_options ortho = look_at(eye, at, 70.0, 96, 96);
    const double up[3] = {0, 1, 0}, e2[3] = {0.3, 0.2, 4}, a2[3] = {0.3, 0.2, 0};
    PB_CHECK(pb_camera_look_at(e2, a2, up, PB_PROJECTION_ORTHOGRAPHIC, 2.5, &ortho.camera, NULL) ==
             PB_OK);
    pb_image *lit = rf_render(g, live, 0, &ortho, NULL);
    ortho.lighting = PB_RENDER_UNLIT;
    pb_image *unlit = rf_render(g, live, 0, &ortho, NULL);
    PB_CHECK(lit && unlit && rf_covered(lit) > 2000);
    if (lit && unlit)
        PB_CHECK(memcmp(lit->pixels, unlit->pixels, (size_t)96 * 96 * 4 * sizeof(float)) == 0);
    pb_image_destroy(lit);
    pb_image_destroy(unlit);
    pb_shader_destroy(live);
    pb_scene_destroy(scene);
}

/* The eye just above the grid, looking along it: the grid straddles the
 * camera plane (quads partly behind the eye).  Coverage still matches a ray
 * caster everywhere but within a band of the border; nothing behind the eye
 * leaks into the image. */
PB_TEST(near_plane_straddle)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(rf_write_flat_scene(dir));
    pb_shader *live = pt_live(scene);
    PB_CHECK(live != NULL);
    if (!live)
        return;
    const double eye[3] = {0.1, -0.3, 0.25}, at[3] = {0.1, 1.0, 0.0};
    pb_render_options o = look_at(eye, at, 90.0, 160, 120);
    pb_render_stats st;
    pb_image *img = rf_render(scene->subdivs[0].poses[0].subdiv, live, 0, &o, &st);
    PB_CHECK(img != NULL);
    if (img) {
        size_t wrong, expected;
        compare_coverage(img, &o.camera, 0.01, &wrong, &expected);
        fprintf(stderr,
                "near plane: %zu of %zu pixels wrong, %llu quads drawn, %llu culled, rates "
                "%u..%u\n",
                wrong, expected, (unsigned long long)st.quads_drawn,
                (unsigned long long)st.quads_culled, st.min_rate, st.max_rate_used);
        PB_CHECK(expected > 5000);
        PB_CHECK(wrong <= expected / 500);
        PB_CHECK(st.quads_culled > 0 && st.quads_drawn > 0);
        PB_CHECK(st.max_rate_used >= 16);
    }
    pb_image_destroy(img);
    pb_shader_destroy(live);
    pb_scene_destroy(scene);
}

/* Back faces: the open grid seen from behind is drawn (two-sided, lit as if
 * facing the eye) unless cull_backfaces; a closed cube looks the same with
 * and without culling, which skips the grids facing away. */
PB_TEST(back_faces)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(rf_write_flat_scene(dir));
    pb_shader *live = pt_live(scene);
    PB_CHECK(live != NULL);
    if (!live)
        return;
    const double eye[3] = {0.3, 0.2, -4.0}, at[3] = {0, 0, 0};
    pb_render_options o = look_at(eye, at, 40.0, 120, 120);
    pb_render_stats st;
    pb_image *two = rf_render(scene->subdivs[0].poses[0].subdiv, live, 0, &o, &st);
    PB_CHECK(two && rf_covered(two) > 3000 && st.quads_backfacing == 0);
    o.cull_backfaces = 1;
    pb_image *one = rf_render(scene->subdivs[0].poses[0].subdiv, live, 0, &o, &st);
    PB_CHECK(one && rf_covered(one) == 0 && st.quads_backfacing == 16 && st.points_shaded == 0);
    pb_image_destroy(two);
    pb_image_destroy(one);
    pb_shader_destroy(live);
    pb_scene_destroy(scene);

    pt_write_image(dir, "paint.png", RF_SIZE, RF_SIZE, 3, rf_paint, NULL, 1);
    char json[2048];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"Cs\", \"channels\": 3}],\n"
             " \"subdivs\": [{\"name\": \"cube\", \"mesh\": \"%s/catmark_cube.obj\", "
             "\"poses\": [{\"name\": \"ref\", \"views\": [\n"
             "  {\"name\": \"front\", \"camera\": {\"eye\": [1,2,5], \"look_at\": [0,0,0], "
             "\"fov_y_deg\": 35}, \"paint\": {\"Cs\": \"paint.png\"}}]}]}]}\n",
             PB_TEST_MESHES);
    scene = pt_read_scene(dir, json);
    live = pt_live(scene);
    PB_CHECK(live != NULL);
    if (!live)
        return;
    const double eye2[3] = {2.0, 1.5, 3.0};
    o = look_at(eye2, at, 45.0, 160, 160);
    pb_render_stats s_two, s_one;
    two = rf_render(scene->subdivs[0].poses[0].subdiv, live, 0, &o, &s_two);
    o.cull_backfaces = 1;
    one = rf_render(scene->subdivs[0].poses[0].subdiv, live, 0, &o, &s_one);
    PB_CHECK(two && one);
    if (two && one) {
        size_t differ = 0;
        for (size_t p = 0; p < (size_t)160 * 160; p++)
            differ += memcmp(two->pixels + 4 * p, one->pixels + 4 * p, 4 * sizeof(float)) != 0;
        fprintf(stderr,
                "cube: %zu of %zu covered pixels differ with culling; %llu of %llu "
                "grids culled\n",
                differ, rf_covered(two), (unsigned long long)s_one.quads_backfacing,
                (unsigned long long)s_two.quads_drawn);
        PB_CHECK(rf_covered(two) > 5000);
        PB_CHECK(differ <= rf_covered(two) / 200);
        PB_CHECK(s_one.quads_backfacing >= 2 && s_one.points_shaded < s_two.points_shaded);
    }
    pb_image_destroy(two);
    pb_image_destroy(one);
    pb_shader_destroy(live);
    pb_scene_destroy(scene);
}

/* A hole face (OpenSubdiv's `t hole`) has no surface: it is skipped, not
 * shaded (the shader would refuse it), and the background shows there. */
PB_TEST(holes_are_skipped)
{
    const char *dir = pt_temp_dir();
    rf_write_flat_scene(dir);
    char path[600];
    pt_path(path, sizeof path, dir, "grid.obj");
    FILE *f = fopen(path, "a");
    PB_CHECK(f != NULL);
    if (!f)
        return;
    fputs("t hole 1/0/0 5\n", f); /* row 1, column 1: x, y in [-0.5, 0] */
    fclose(f);
    pt_path(path, sizeof path, dir, "scene.json");
    pb_scene *scene = pt_read_scene_file(path);
    pb_shader *live = pt_live(scene);
    PB_CHECK(live != NULL);
    if (!live)
        return;
    pb_render_options o = own_view(scene, PB_RENDER_UNLIT);
    pb_render_stats st;
    pb_image *img = rf_render(scene->subdivs[0].poses[0].subdiv, live, 0, &o, &st);
    PB_CHECK(img != NULL);
    if (img) {
        PB_CHECK(st.quads_holes == 1 && st.quads_drawn == 15);
        double x, y;
        const double centre[3] = {-0.25, -0.25, 0}, other[3] = {0.25, 0.25, 0};
        PB_CHECK(pb_camera_project(&o.camera, RF_SIZE, RF_SIZE, centre, &x, &y, NULL));
        PB_CHECK(img->pixels[((size_t)y * RF_SIZE + (size_t)x) * 4 + 3] == 0.0f);
        PB_CHECK(pb_camera_project(&o.camera, RF_SIZE, RF_SIZE, other, &x, &y, NULL));
        PB_CHECK(img->pixels[((size_t)y * RF_SIZE + (size_t)x) * 4 + 3] == 1.0f);
        const pb_image *paint = scene->subdivs[0].poses[0].views[0].paint[0];
        double psnr = rf_psnr(img, paint->pixels, 3, 2, NULL, NULL);
        PB_CHECK(psnr >= 48.0);
    }
    pb_image_destroy(img);
    pb_shader_destroy(live);
    pb_scene_destroy(scene);
}

/* Bad arguments are refused with a reason; a bake whose texture files are
 * gone fails with the sampler's error and the first failing ptex face, for
 * any thread count. */
PB_TEST(errors)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(rf_write_flat_scene(dir));
    pb_shader *live = pt_live(scene);
    PB_CHECK(live != NULL);
    if (!live)
        return;
    const pb_subdiv *g = scene->subdivs[0].poses[0].subdiv;
    pb_render_options o = own_view(scene, PB_RENDER_LIT);
    pb_image *img = (pb_image *)1;
    pb_error err;
    PB_CHECK(pb_render_run(g, live, 1, 0, &o, &img, NULL, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(img == NULL);
    PB_CHECK(pb_render_run(g, live, 0, 2, &o, &img, NULL, &err) == PB_ERR_INVALID_ARGUMENT);
    pb_render_options bad = o;
    bad.width = 0;
    PB_CHECK(pb_render_run(g, live, 0, 0, &bad, &img, NULL, &err) == PB_ERR_INVALID_ARGUMENT);
    bad.width = 16384;
    bad.height = 16384;
    PB_CHECK(pb_render_run(g, live, 0, 0, &bad, &img, NULL, &err) == PB_ERR_LIMIT);
    bad = o;
    bad.ambient = 1.5;
    PB_CHECK(pb_render_run(g, live, 0, 0, &bad, &img, NULL, &err) == PB_ERR_INVALID_ARGUMENT);
    bad = o;
    bad.max_rate = PB_MAX_DICE_RATE + 1;
    PB_CHECK(pb_render_run(g, live, 0, 0, &bad, &img, NULL, &err) == PB_ERR_INVALID_ARGUMENT);
    bad = o;
    memset(&bad.camera, 0, sizeof bad.camera);
    PB_CHECK(pb_render_run(g, live, 0, 0, &bad, &img, NULL, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK_STR_CONTAINS(err.message, "camera");
    /* another topology: the cube's 6 quads against the grid's 16 */
    pb_mesh *cube = NULL;
    pb_subdiv *cs = NULL;
    PB_CHECK(pb_mesh_read_obj(PB_TEST_MESHES "/catmark_cube.obj", NULL, &cube, NULL) == PB_OK);
    PB_CHECK(cube && pb_subdiv_create(cube, &cs, NULL) == PB_OK);
    PB_CHECK(pb_render_run(cs, live, 0, 0, &o, &img, NULL, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK_STR_CONTAINS(err.message, "quads");
    pb_subdiv_destroy(cs);
    pb_mesh_destroy(cube);

    char out[600], cmd[1400];
    snprintf(out, sizeof out, "%s/bake", dir);
    pb_sampler *sampler = NULL;
    pb_shader *baked = bake_and_open(scene, out, &sampler);
    PB_CHECK(baked != NULL);
    snprintf(cmd, sizeof cmd, "rm -rf '%s'/grid", out);
    PB_CHECK(system(cmd) == 0);
    for (unsigned t = 1; baked && t <= 3; t += 2) {
        o.thread_count = t;
        pb_error_clear(&err);
        pb_result r = pb_render_run(g, baked, 0, 0, &o, &img, NULL, &err);
        char buf[2048];
        fprintf(stderr, "%u threads: %s\n", t, pb_error_format(&err, buf, sizeof buf));
        PB_CHECK(r == PB_ERR_IO && img == NULL);
        PB_CHECK_STR_CONTAINS(err.where, "ptex face 0");
    }
    pb_shader_destroy(baked);
    pb_sampler_close(sampler);
    pb_shader_destroy(live);
    pb_scene_destroy(scene);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
