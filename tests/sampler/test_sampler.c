/* The runtime sampler: a small scene is baked with pb_bake_run,
 * then read back through pb_sampler and checked against the texels stored
 * in the files (read independently with pb_texture_read_level and the
 * manifest through cJSON), against an independent bilinear reference on
 * those texels, against the live shader, across threads and cache caps,
 * and on damaged input. */
#include "bake/bake_fixture.h"

#include <paintbake/sampler.h>
#include <float.h>
#include <pthread.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <tiffio.h>

/* ---- helpers -------------------------------------------------------------- */

/* cap: the tile cache's bytes, max_open: files holding descriptors (0 for
 * the defaults); compact: tiles held in the files' type, not as floats. */
static pb_sampler *open_sampler_with(const char *out, size_t cap, size_t max_open, int compact)
{
    pb_sampler_options o;
    memset(&o, 0, sizeof o);
    o.cache_bytes = cap;
    o.max_open_files = max_open;
    o.compact_tiles = compact;
    pb_sampler *s = NULL;
    pb_error err;
    if (pb_sampler_open(out, &o, &s, &err) != PB_OK) {
        char buf[2048];
        fprintf(stderr, "sampler: %s\n", pb_error_format(&err, buf, sizeof buf));
        return NULL;
    }
    return s;
}

static pb_sampler *open_sampler(const char *out, size_t cap)
{
    return open_sampler_with(out, cap, 0, 0);
}

/* Bakes the two-view grid scene (4 x 4 quads) with paint of `front` and
 * 2 * front pixels a side and max_res front (64: K = 4 and 6; 256: K = 6
 * and 8, blocks larger than the 64 x 64 tiles) into dir/out; returns the
 * scene (caller destroys). */
static pb_scene *bake_grid_sized(const char *dir, pb_bake_layout layout, pb_sample_mode mode,
                                 pb_texture_format format, pb_texture_data data, uint32_t front,
                                 char *out, size_t out_size)
{
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, 4, front, 2 * front, 0.0, (int)front));
    PB_CHECK(scene != NULL);
    if (!scene)
        return NULL;
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.layout = layout;
    o.sample = mode;
    o.format = format;
    o.data = data;
    o.thread_count = 2;
    snprintf(out, out_size, "%s/out", dir);
    pb_bake_stats st;
    int ok = bf_bake(scene, &o, out, &st);
    PB_CHECK(ok);
    if (!ok) {
        pb_scene_destroy(scene);
        return NULL;
    }
    return scene;
}

static pb_scene *bake_grid(const char *dir, pb_bake_layout layout, pb_sample_mode mode,
                           pb_texture_format format, pb_texture_data data, char *out,
                           size_t out_size)
{
    return bake_grid_sized(dir, layout, mode, format, data, 64, out, out_size);
}

/* The manifest's path (relative to the bake) of the file holding variable
 * `var` of quad `ptex` of the first subdiv. */
static const char *quad_file_path(const cJSON *root, uint32_t ptex, size_t var)
{
    const cJSON *q = cJSON_GetArrayItem(
        cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(root, "subdivs"), 0), "quads"),
        (int)ptex);
    const cJSON *file = cJSON_GetArrayItem(cJSON_GetObjectItem(root, "files"),
                                           bf_int(cJSON_GetArrayItem(q, 7), (int)var));
    return cJSON_GetObjectItem(file, "path")->valuestring;
}

/* One quad's stored level-j block, read from the file named by the
 * manifest (independently of the sampler). */
typedef struct stored_block {
    float *texels; /* b * b * stride */
    uint32_t b, stride;
} stored_block;

static int read_block(const char *out, const cJSON *root, uint32_t ptex, size_t var, int j,
                      stored_block *blk)
{
    const cJSON *sub = cJSON_GetArrayItem(cJSON_GetObjectItem(root, "subdivs"), 0);
    const cJSON *q = cJSON_GetArrayItem(cJSON_GetObjectItem(sub, "quads"), (int)ptex);
    int k = bf_int(q, 3), col = bf_int(q, 4), row = bf_int(q, 5);
    int vertices = strcmp(cJSON_GetObjectItem(root, "sample")->valuestring, "vertices") == 0;
    if (k < 0 || j > k)
        return 0;
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", out, quad_file_path(root, ptex, var));
    uint32_t w, h, ch;
    float *level = bf_read_level(path, (size_t)(k - j), &w, &h, &ch);
    if (!level)
        return 0;
    uint32_t b = (1u << j) + (uint32_t)vertices;
    blk->b = b;
    blk->stride = ch;
    blk->texels = malloc((size_t)b * b * ch * sizeof(float));
    for (uint32_t y = 0; y < b; y++)
        memcpy(blk->texels + (size_t)y * b * ch,
               level + (((size_t)row * b + y) * w + (size_t)col * b) * ch,
               (size_t)b * ch * sizeof(float));
    free(level);
    return 1;
}

/* The reference bilinear lookup of a stored block at (u, v), clamped to the
 * block (written from the format spec, not from the sampler). */
static void ref_bilinear(const stored_block *blk, int vertices, double u, double v, double *out)
{
    double n = vertices ? blk->b - 1 : blk->b;
    double x = u * n - (vertices ? 0 : 0.5), y = v * n - (vertices ? 0 : 0.5);
    double hi = blk->b - 1;
    x = fmin(fmax(x, 0), hi);
    y = fmin(fmax(y, 0), hi);
    int x0 = (int)floor(x), y0 = (int)floor(y);
    int x1 = x0 + 1 > (int)hi ? (int)hi : x0 + 1, y1 = y0 + 1 > (int)hi ? (int)hi : y0 + 1;
    double fx = x - x0, fy = y - y0;
    for (uint32_t c = 0; c < blk->stride; c++) {
#define T(xx, yy) ((double)blk->texels[((size_t)(yy)*blk->b + (size_t)(xx)) * blk->stride + c])
        out[c] = (1 - fy) * ((1 - fx) * T(x0, y0) + fx * T(x1, y0)) +
                 fy * ((1 - fx) * T(x0, y1) + fx * T(x1, y1));
#undef T
    }
}

/* ---- power-of-two lookups are the stored texels --------------------------- */

static void check_exact_bake(const char *out, pb_sample_mode mode, int compact);

static void check_exact(pb_bake_layout layout, pb_sample_mode mode, pb_texture_format format,
                        pb_texture_data data)
{
    const char *dir = pt_temp_dir();
    char out[600];
    pb_scene *scene = bake_grid(dir, layout, mode, format, data, out, sizeof out);
    if (!scene)
        return;
    for (int compact = 0; compact <= 1; compact++)
        check_exact_bake(out, mode, compact);
    pb_scene_destroy(scene);
}

/* check_exact on one bake, tiles cached in the files' type or as floats. */
static void check_exact_bake(const char *out, pb_sample_mode mode, int compact)
{
    pb_sampler *s = open_sampler_with(out, 0, 0, compact);
    PB_CHECK(s != NULL);
    cJSON *root = bf_manifest(out);
    if (!s || !root)
        return;
    PB_CHECK(pb_sampler_sample_mode(s) == mode);
    PB_CHECK(pb_sampler_quad_count(s, 0) == 16 && pb_sampler_variable_count(s) == 2);
    size_t blocks = 0, bad = 0, points = 0, k6 = 0;
    for (uint32_t ptex = 0; ptex < 16; ptex++) {
        pb_sampler_quad rec;
        PB_CHECK(pb_sampler_get_quad(s, 0, ptex, &rec, NULL) == PB_OK);
        k6 += rec.k == 6;
        for (size_t var = 0; var < 2; var++)
            for (int j = 0; j <= rec.k; j++) {
                stored_block blk;
                PB_CHECK(read_block(out, root, ptex, var, j, &blk));
                uint32_t rate = 1u << j;
                size_t n = pb_sampler_grid_output_count(s, var, rate, mode);
                PB_CHECK(n == (size_t)blk.b * blk.b * blk.stride);
                float *grid = malloc(n * sizeof(float));
                pb_error err;
                PB_CHECK(pb_sampler_grid(s, 0, ptex, rate, mode, var, grid, &err) == PB_OK);
                if (memcmp(grid, blk.texels, n * sizeof(float)) != 0)
                    bad++;
                /* points at the lattice sites (centres / vertices) at du = 2^-j */
                for (uint32_t t = 0; t < blk.b * blk.b; t += 7) {
                    double u, v;
                    pb_grid_point_uv(rate, mode, t, &u, &v);
                    float one[5];
                    PB_CHECK(pb_sampler_point(s, 0, rec.face, rec.quad, var, u, v, 1.0 / rate,
                                              1.0 / rate, one, &err) == PB_OK);
                    if (memcmp(one, blk.texels + (size_t)t * blk.stride,
                               blk.stride * sizeof(float)) != 0)
                        bad++;
                    points++;
                }
                blocks++;
                free(grid);
                free(blk.texels);
            }
    }
    PB_CHECK(bad == 0);
    PB_CHECK(k6 > 0 && k6 < 16); /* both K = 4 and K = 6 quads were exercised */
    fprintf(stderr, "%zu blocks, %zu points bit-exact (tiles cached as %s)\n", blocks, points,
            compact ? "in the files' type" : "floats");
    cJSON_Delete(root);
    pb_sampler_close(s);
}

PB_TEST(exact_atlas_centers_tiff_half)
{
    check_exact(PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF, PB_TEXTURE_HALF);
}

PB_TEST(exact_atlas_vertices_tiff_float)
{
    check_exact(PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_VERTICES, PB_TEXTURE_TIFF, PB_TEXTURE_FLOAT);
}

PB_TEST(exact_atlas_centers_exr_half)
{
    check_exact(PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_EXR, PB_TEXTURE_HALF);
}

PB_TEST(exact_perquad_vertices_exr_float)
{
    check_exact(PB_BAKE_LAYOUT_PERQUAD, PB_SAMPLE_VERTICES, PB_TEXTURE_EXR, PB_TEXTURE_FLOAT);
}

PB_TEST(exact_atlas_centers_tiff_uint8)
{
    check_exact(PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF, PB_TEXTURE_UINT8);
}

PB_TEST(exact_perquad_centers_tiff_uint16)
{
    check_exact(PB_BAKE_LAYOUT_PERQUAD, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF, PB_TEXTURE_UINT16);
}

/* ---- the baked shader against the live one -------------------------------- */

PB_TEST(baked_shader_matches_live)
{
    const char *dir = pt_temp_dir();
    char out[600];
    pb_scene *scene = bake_grid(dir, PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF,
                                PB_TEXTURE_HALF, out, sizeof out);
    if (!scene)
        return;
    pb_shader *live = pt_live(scene);
    pb_sampler *s = open_sampler(out, 0);
    pb_shader *baked = NULL;
    PB_CHECK(live && s && pb_sampler_create_shader(s, &baked, NULL) == PB_OK);
    if (!live || !baked)
        return;
    PB_CHECK(strcmp(pb_shader_backend_name(baked), "baked") == 0);
    PB_CHECK(pb_shader_quad_count(baked, 0) == 16);
    PB_CHECK(strcmp(pb_shader_variable_name(baked, 0), "Cs") == 0);
    PB_CHECK(pb_shader_variable_channels(baked, 0) == 3);
    pb_shader_workspace *wl = NULL, *wb = NULL;
    PB_CHECK(pb_shader_workspace_create(live, &wl, NULL) == PB_OK);
    PB_CHECK(pb_shader_workspace_create(baked, &wb, NULL) == PB_OK);
    size_t bad = 0, values = 0;
    for (uint32_t ptex = 0; ptex < 16; ptex++)
        for (size_t var = 0; var < 2; var++) {
            /* power-of-two rates 1..16 (every quad has K >= 4): half precision */
            for (uint32_t rate = 1; rate <= 16; rate *= 2) {
                float *a = pt_shade(live, wl, ptex, rate, PB_SAMPLE_CENTERS, var);
                float *b = pt_shade(baked, wb, ptex, rate, PB_SAMPLE_CENTERS, var);
                PB_CHECK(a && b);
                size_t n = pb_shader_grid_output_count(live, var, rate, PB_SAMPLE_CENTERS);
                for (size_t i = 0; a && b && i < n; i++, values++)
                    if (!bf_close(b[i], a[i], PB_TEXTURE_HALF)) {
                        if (bad++ < 5)
                            fprintf(stderr, "ptex %u rate %u [%zu]: baked %.9g live %.9g\n", ptex,
                                    rate, i, b[i], a[i]);
                    }
                free(a);
                free(b);
            }
        }
    PB_CHECK(bad == 0);
    PB_CHECK(values > 0);
    fprintf(stderr, "%zu values within half precision\n", values);
    pb_shader_workspace_destroy(wl);
    pb_shader_workspace_destroy(wb);
    pb_shader_destroy(baked);
    pb_shader_destroy(live);
    pb_sampler_close(s);
    pb_scene_destroy(scene);
}

/* ---- non-power-of-two lookups stay inside the quad ------------------------ */

static double step_paint(double x, double y, int c, const void *user)
{
    (void)y;
    (void)c;
    (void)user;
    /* 0 on the left half of the image, 1 on the right: the boundary between
     * the quads at x = 0 of the mesh is at image column 64 of 128 */
    return x < 64 ? 0.0 : 1.0;
}

PB_TEST(non_power_of_two_stays_in_quad)
{
    const char *dir = pt_temp_dir();
    const double zero[3] = {0, 0, 0};
    pt_write_grid_obj(dir, "grid.obj", 2, 1.0, 0.0, zero);
    pt_write_image(dir, "step.exr", 128, 128, 1, step_paint, NULL, 0);
    /* a view framing exactly the grid [-1,1]^2 at depth 5 */
    char json[2048];
    snprintf(json, sizeof json,
             "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1}],"
             " \"subdivs\": [{\"name\": \"g\", \"mesh\": \"grid.obj\", \"poses\": [{\"name\": "
             "\"ref\", \"views\": [{\"name\": \"f\", \"camera\": {\"eye\": [0,0,5], "
             "\"look_at\": [0,0,0], \"fov_y_deg\": %.17g}, \"paint\": {\"m\": \"step.exr\"}}]}]}],"
             " \"options\": {\"max_resolution\": 16}}",
             2.0 * atan(1.0 / 5.0) * 180.0 / PT_PI);
    pb_scene *scene = pt_read_scene(dir, json);
    PB_CHECK(scene != NULL);
    if (!scene)
        return;
    char out[600];
    snprintf(out, sizeof out, "%s/out", dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.data = PB_TEXTURE_FLOAT;
    PB_CHECK(bf_bake(scene, &o, out, NULL));
    pb_sampler *s = open_sampler(out, 0);
    cJSON *root = bf_manifest(out);
    PB_CHECK(s && root);
    if (!s || !root)
        return;
    size_t checked = 0, outside = 0, off_ref = 0, not_point = 0;
    double left_max = -1, right_min = 2;
    const uint32_t rates[] = {3, 5, 6, 7, 11, 13};
    for (uint32_t ptex = 0; ptex < 4; ptex++) {
        pb_sampler_quad rec;
        PB_CHECK(pb_sampler_get_quad(s, 0, ptex, &rec, NULL) == PB_OK);
        /* the quad's own range over all its levels */
        double lo = INFINITY, hi = -INFINITY;
        stored_block blocks[13];
        for (int j = 0; j <= rec.k; j++) {
            PB_CHECK(read_block(out, root, ptex, 0, j, &blocks[j]));
            for (size_t t = 0; t < (size_t)blocks[j].b * blocks[j].b; t++) {
                lo = fmin(lo, blocks[j].texels[t * 2]);
                hi = fmax(hi, blocks[j].texels[t * 2]);
            }
        }
        /* quads 0 and 2 are left of x = 0 (black), 1 and 3 right (white) */
        if (ptex % 2 == 0)
            left_max = fmax(left_max, hi);
        else
            right_min = fmin(right_min, lo);
        for (size_t ri = 0; ri < sizeof rates / sizeof rates[0]; ri++) {
            uint32_t rate = rates[ri];
            float grid[14 * 14 * 2];
            PB_CHECK(pb_sampler_grid(s, 0, ptex, rate, PB_SAMPLE_CENTERS, 0, grid, NULL) == PB_OK);
            double level = log2((double)rate);
            int j0 = (int)floor(level);
            double t = level - j0;
            if (j0 >= rec.k) {
                j0 = rec.k;
                t = 0;
            }
            for (size_t p = 0; p < (size_t)rate * rate; p++) {
                double u, v, a[2], b[2];
                pb_grid_point_uv(rate, PB_SAMPLE_CENTERS, p, &u, &v);
                ref_bilinear(&blocks[j0], 0, u, v, a);
                if (t > 0) {
                    ref_bilinear(&blocks[j0 + 1], 0, u, v, b);
                    for (int c = 0; c < 2; c++)
                        a[c] += (b[c] - a[c]) * t;
                }
                for (int c = 0; c < 2; c++)
                    if (fabs(a[c] - grid[p * 2 + c]) > 1e-6)
                        off_ref++;
                if (grid[p * 2] < lo || grid[p * 2] > hi)
                    outside++;
                /* the grid is its points looked up one by one */
                float one[2];
                PB_CHECK(pb_sampler_point(s, 0, rec.face, rec.quad, 0, u, v, 1.0 / rate, 1.0 / rate,
                                          one, NULL) == PB_OK);
                if (memcmp(one, grid + p * 2, sizeof one) != 0)
                    not_point++;
                checked++;
            }
        }
        for (int j = 0; j <= rec.k; j++)
            free(blocks[j].texels);
    }
    fprintf(stderr, "left quads max %.9g, right quads min %.9g, %zu points\n", left_max, right_min,
            checked);
    /* the paint really is very different on the two sides */
    PB_CHECK(left_max < 0.5 && right_min > 0.5);
    PB_CHECK(outside == 0);
    PB_CHECK(off_ref == 0);
    PB_CHECK(not_point == 0);
    cJSON_Delete(root);
    pb_sampler_close(s);
    pb_scene_destroy(scene);
}

/* Smooth paint seen by one view a little wider than the 2 x 2 grid (so
 * that no grid vertex lies on the image border, where paint gives out):
 * 0.1 + 0.5 x / 128 + 0.2 sin(y / 20) over a 128-pixel image spanning 2.5
 * units, each quad QUAD_PX = 51.2 pixels wide, so
 * |df/dx| <= 0.5/128 and |df/dy| <= 0.01 per pixel, |f''| <= 0.2/400.  At
 * rates that are not powers of two, and in the other sample mode than the
 * bake's, the baked lookup interpolates levels j and j + 1 (weights 1 - t,
 * t).  Its error against the live shader is bounded, per level, by
 *  - the bilinear curvature term h^2/8 |f''| for a lattice spacing of
 *    h = QUAD_PX / 2^j pixels;
 *  - for a centers bake, outside the texel-centre lattice (the outer half
 *    texel of a block, where the lookup is clamped flat so as never to read
 *    the neighbouring quad): the slope times the distance to the lattice
 *    (a vertices lattice reaches the quad's edges: no clamp);
 * blended with the weights, plus the difference of the live shader's box
 * footprints on the sine (period 126 px, boxes up to 17 px: < 0.01).
 * "Interior" below = no clamp at either level. */
#define FOOTPRINT_TOLERANCE 0.01
#define QUAD_PX 51.2

static double clamp_distance(double u, uint32_t n)
{
    double lo = 0.5 / n, hi = 1.0 - 0.5 / n;
    return u < lo ? lo - u : u > hi ? u - hi : 0.0;
}

/* The bound above at (u, v); *clamped says whether any level clamps. */
static double interp_bound(double u, double v, uint32_t rate, pb_sample_mode bake_mode,
                           int *clamped)
{
    double level = log2((double)rate);
    int j0 = (int)floor(level);
    double t = level - j0, bound = 0;
    *clamped = 0;
    for (int e = 0; e < 2; e++) {
        double w = e == 0 ? 1 - t : t;
        uint32_t n = 1u << (j0 + e);
        double h = QUAD_PX / n, term = h * h / 8.0 * (0.2 / 400.0);
        if (bake_mode == PB_SAMPLE_CENTERS) {
            double c = QUAD_PX * (clamp_distance(u, n) * 0.5 / 128.0 + clamp_distance(v, n) * 0.01);
            if (w > 0 && c > 0)
                *clamped = 1;
            term += c;
        }
        bound += w * term;
    }
    return FOOTPRINT_TOLERANCE + bound * 1.05;
}

static double smooth_paint(double x, double y, int c, const void *user)
{
    (void)c;
    (void)user;
    return 0.1 + 0.5 * x / 128.0 + 0.2 * sin(y / 20.0);
}

static void check_smooth(pb_sample_mode bake_mode)
{
    const char *dir = pt_temp_dir();
    const double zero[3] = {0, 0, 0};
    pt_write_grid_obj(dir, "grid.obj", 2, 1.0, 0.0, zero);
    pt_write_image(dir, "smooth.exr", 128, 128, 1, smooth_paint, NULL, 0);
    char json[2048];
    snprintf(
        json, sizeof json,
        "{\"paintbake\": 1, \"variables\": [{\"name\": \"m\", \"channels\": 1}],"
        " \"subdivs\": [{\"name\": \"g\", \"mesh\": \"grid.obj\", \"poses\": [{\"name\": "
        "\"ref\", \"views\": [{\"name\": \"f\", \"camera\": {\"eye\": [0,0,5], "
        "\"look_at\": [0,0,0], \"fov_y_deg\": %.17g}, \"paint\": {\"m\": \"smooth.exr\"}}]}]}],"
        " \"options\": {\"max_resolution\": 64}}",
        2.0 * atan(1.25 / 5.0) * 180.0 / PT_PI);
    pb_scene *scene = pt_read_scene(dir, json);
    pb_shader *live = pt_live(scene);
    PB_CHECK(live != NULL);
    if (!live)
        return;
    char out[600];
    snprintf(out, sizeof out, "%s/out", dir);
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.data = PB_TEXTURE_FLOAT;
    o.sample = bake_mode;
    PB_CHECK(bf_bake(scene, &o, out, NULL));
    pb_sampler *s = open_sampler(out, 0);
    pb_shader *baked = NULL;
    PB_CHECK(s && pb_sampler_create_shader(s, &baked, NULL) == PB_OK);
    if (!baked)
        return;
    pb_shader_workspace *wl = NULL, *wb = NULL;
    PB_CHECK(pb_shader_workspace_create(live, &wl, NULL) == PB_OK);
    PB_CHECK(pb_shader_workspace_create(baked, &wb, NULL) == PB_OK);
    const uint32_t rates[] = {3, 5, 6, 12, 24, 48};
    double worst = 0, sum = 0;
    size_t count = 0, over = 0, edge = 0, interior = 0, not_point = 0;
    for (uint32_t ptex = 0; ptex < 4; ptex++)
        for (size_t ri = 0; ri < sizeof rates / sizeof rates[0]; ri++)
            for (int mode = 0; mode < 2; mode++) {
                /* the other mode than the bake's: interpolated too */
                if (mode == 1 && rates[ri] > 12)
                    continue;
                pb_sample_mode m = (pb_sample_mode)mode;
                float *a = pt_shade(live, wl, ptex, rates[ri], m, 0);
                float *b = pt_shade(baked, wb, ptex, rates[ri], m, 0);
                PB_CHECK(a && b);
                size_t n = pb_grid_point_count(rates[ri], m);
                for (size_t i = 0; a && b && i < n; i++) {
                    double u, v;
                    pb_grid_point_uv(rates[ri], m, i, &u, &v);
                    /* the mesh's outer edge projects onto the image border,
                     * where the live paint may give out (coverage < 1) */
                    if (a[i * 2 + 1] != 1.0f) {
                        edge++;
                        continue;
                    }
                    float one[2];
                    PB_CHECK(pb_sampler_point(s, 0, ptex, 0, 0, u, v, 1.0 / rates[ri],
                                              1.0 / rates[ri], one, NULL) == PB_OK);
                    if (memcmp(one, b + i * 2, sizeof one) != 0)
                        not_point++;
                    int clamped;
                    double bound = interp_bound(u, v, rates[ri], bake_mode, &clamped);
                    double d = fabs((double)a[i * 2] - (double)b[i * 2]);
                    if (d > bound) {
                        if (over++ < 5)
                            fprintf(stderr,
                                    "ptex %u rate %u mode %d (%g, %g): live %.6g baked "
                                    "%.6g, bound %.3g\n",
                                    ptex, rates[ri], mode, u, v, a[i * 2], b[i * 2], bound);
                    }
                    if (!clamped) {
                        worst = fmax(worst, d); /* interior: no clamp at either level */
                        interior++;
                    }
                    sum += d;
                    count++;
                }
                free(a);
                free(b);
            }
    fprintf(stderr,
            "%zu points (%zu on the image border skipped): mean |baked - live| %.3g, worst in "
            "the interior (%zu points) %.3g\n",
            count, edge, sum / count, interior, worst);
    PB_CHECK(edge < count / 20);
    PB_CHECK(interior > count / 2);
    PB_CHECK(not_point == 0); /* grids equal their points looked up one by one */
    PB_CHECK(over == 0);
    PB_CHECK(sum / count < 0.005);
    pb_shader_workspace_destroy(wl);
    pb_shader_workspace_destroy(wb);
    pb_shader_destroy(baked);
    pb_shader_destroy(live);
    pb_sampler_close(s);
    pb_scene_destroy(scene);
}

PB_TEST(interpolated_matches_live_on_smooth_paint)
{
    check_smooth(PB_SAMPLE_CENTERS);
}

PB_TEST(interpolated_matches_live_on_smooth_paint_vertices)
{
    check_smooth(PB_SAMPLE_VERTICES);
}

/* ---- threads and the cache cap -------------------------------------------- */

enum { LOOKUPS = 4000, GRID_EVERY = 40, GRID_FLOATS = 21 * 21 * 4 };

typedef struct lookup {
    uint32_t face, quad;
    size_t var;
    double u, v, du, dv;
} lookup;

typedef struct thread_job {
    pb_sampler *s;
    const lookup *lookups;
    float *results; /* LOOKUPS * 4 */
    float *grids;   /* LOOKUPS / GRID_EVERY * GRID_FLOATS */
    size_t first, step;
    int failures;
} thread_job;

static void *run_lookups(void *arg)
{
    thread_job *job = arg;
    for (size_t i = job->first; i < LOOKUPS; i += job->step) {
        const lookup *l = &job->lookups[i];
        pb_error err;
        if (pb_sampler_point(job->s, 0, l->face, l->quad, l->var, l->u, l->v, l->du, l->dv,
                             job->results + i * 4, &err) != PB_OK)
            job->failures++;
        /* every GRID_EVERY-th lookup also shades a whole grid at rate 2..20 */
        if (i % GRID_EVERY == 0) {
            uint32_t rate = 2 + (uint32_t)(i / GRID_EVERY) % 19;
            pb_sample_mode mode =
                (i / GRID_EVERY) % 3 == 0 ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
            if (pb_sampler_grid(job->s, 0, l->face, rate, mode, l->var,
                                job->grids + (i / GRID_EVERY) * GRID_FLOATS, &err) != PB_OK)
                job->failures++;
        }
    }
    return NULL;
}

/* The same LOOKUPS lookups for every run (filled once, before any thread). */
static const lookup *the_lookups(void)
{
    static lookup ls[LOOKUPS];
    static int made;
    if (made)
        return ls;
    made = 1;
    uint64_t x = 12345;
    for (size_t i = 0; i < LOOKUPS; i++) {
        double r[6];
        for (int k = 0; k < 6; k++) {
            x = x * 6364136223846793005ull + 1442695040888963407ull;
            r[k] = (double)(x >> 11) / 9007199254740992.0;
        }
        ls[i].face = (uint32_t)(r[0] * 16);
        ls[i].quad = 0;
        ls[i].var = r[1] < 0.5 ? 0 : 1;
        ls[i].u = r[2];
        ls[i].v = r[3];
        ls[i].du = pow(2.0, -7.0 * r[4]);
        ls[i].dv = ls[i].du * (0.5 + r[5]);
    }
    return ls;
}

/* What one run of the lookups gives: every lookup's point, and the grid
 * of every GRID_EVERY-th. */
typedef struct run_output {
    float *points, *grids;
} run_output;

enum { POINT_FLOATS = LOOKUPS * 4, ALL_GRID_FLOATS = LOOKUPS / GRID_EVERY * GRID_FLOATS };

static run_output output_new(void)
{
    return (run_output){calloc(POINT_FLOATS, sizeof(float)),
                        calloc(ALL_GRID_FLOATS, sizeof(float))};
}

static void output_free(run_output o)
{
    free(o.points);
    free(o.grids);
}

static int same_points(run_output a, run_output b)
{
    return memcmp(a.points, b.points, POINT_FLOATS * sizeof(float)) == 0;
}

static int same_grids(run_output a, run_output b)
{
    return memcmp(a.grids, b.grids, ALL_GRID_FLOATS * sizeof(float)) == 0;
}

static int run_threads(const char *out, size_t cap, size_t max_open, int compact, run_output o,
                       unsigned threads, pb_sampler_stats *stats)
{
    const lookup *ls = the_lookups();
    pb_sampler *s = open_sampler_with(out, cap, max_open, compact);
    if (!s)
        return 0;
    pthread_t tid[8];
    thread_job jobs[8];
    for (unsigned t = 0; t < threads; t++) {
        jobs[t] = (thread_job){s, ls, o.points, o.grids, t, threads, 0};
        pthread_create(&tid[t], NULL, run_lookups, &jobs[t]);
    }
    int failures = 0;
    for (unsigned t = 0; t < threads; t++) {
        pthread_join(tid[t], NULL);
        failures += jobs[t].failures;
    }
    pb_sampler_get_stats(s, stats);
    pb_sampler_close(s);
    return failures == 0;
}

PB_TEST(threads_match_one_thread)
{
    const char *dir = pt_temp_dir();
    char out[600];
    pb_scene *scene = bake_grid(dir, PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF,
                                PB_TEXTURE_HALF, out, sizeof out);
    if (!scene)
        return;
    run_output one = output_new(), eight = output_new(), eight_small = output_new();
    pb_sampler_stats st1, st8, st_small;
    PB_CHECK(run_threads(out, 0, 0, 0, one, 1, &st1));
    PB_CHECK(run_threads(out, 0, 0, 0, eight, 8, &st8));
    /* and with a cap of a few tiles, so threads evict each other's tiles */
    PB_CHECK(run_threads(out, 200000, 0, 0, eight_small, 8, &st_small));
    /* tiles held in the files' type (half): the same values (each stored
     * value becomes the same float), in half the bytes */
    run_output compact = output_new();
    pb_sampler_stats st_compact;
    PB_CHECK(run_threads(out, 0, 0, 1, compact, 8, &st_compact));
    PB_CHECK(same_points(one, compact));
    PB_CHECK(same_grids(one, compact));
    PB_CHECK(st_compact.tiles_cached == st1.tiles_cached &&
             2 * st_compact.cache_bytes == st1.cache_bytes);
    output_free(compact);
    PB_CHECK(same_points(one, eight));
    PB_CHECK(same_points(one, eight_small));
    PB_CHECK(same_grids(one, eight));
    PB_CHECK(same_grids(one, eight_small));
    PB_CHECK(st_small.cache_peak <= 200000 && st_small.evictions > 0);
    fprintf(stderr, "1 thread: %llu hits %llu misses; 8 threads small cap: %llu evictions\n",
            (unsigned long long)st1.hits, (unsigned long long)st1.misses,
            (unsigned long long)st_small.evictions);
    output_free(one);
    output_free(eight);
    output_free(eight_small);
    pb_scene_destroy(scene);
}

PB_TEST(cache_cap_smaller_than_bake)
{
    const char *dir = pt_temp_dir();
    char out[600];
    pb_scene *scene = bake_grid(dir, PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF,
                                PB_TEXTURE_HALF, out, sizeof out);
    if (!scene)
        return;
    cJSON *root = bf_manifest(out);
    /* unbounded first: how many bytes the whole bake takes as tiles */
    const size_t caps[] = {(size_t)1 << 30, 150000, 70000, 1000};
    size_t full = 0;
    for (size_t ci = 0; ci < sizeof caps / sizeof caps[0]; ci++) {
        pb_sampler *s = open_sampler(out, caps[ci]);
        PB_CHECK(s != NULL);
        if (!s)
            break;
        size_t bad = 0;
        pb_sampler_stats st;
        /* two passes over every block of every quad, coarse to fine */
        for (int pass = 0; pass < 2; pass++)
            for (uint32_t ptex = 0; ptex < 16; ptex++)
                for (size_t var = 0; var < 2; var++) {
                    pb_sampler_quad rec;
                    pb_sampler_get_quad(s, 0, ptex, &rec, NULL);
                    for (int j = 0; j <= rec.k; j++) {
                        stored_block blk;
                        PB_CHECK(read_block(out, root, ptex, var, j, &blk));
                        size_t n = (size_t)blk.b * blk.b * blk.stride;
                        float *grid = malloc(n * sizeof(float));
                        PB_CHECK(pb_sampler_grid(s, 0, ptex, 1u << j, PB_SAMPLE_CENTERS, var, grid,
                                                 NULL) == PB_OK);
                        bad += memcmp(grid, blk.texels, n * sizeof(float)) != 0;
                        free(grid);
                        free(blk.texels);
                        pb_sampler_get_stats(s, &st);
                        if (st.cache_bytes > caps[ci])
                            bad++;
                    }
                }
        pb_sampler_get_stats(s, &st);
        fprintf(stderr,
                "cap %zu: %zu bytes held, peak %zu, %zu tiles, %llu hits, %llu misses, %llu "
                "evictions\n",
                caps[ci], st.cache_bytes, st.cache_peak, st.tiles_cached,
                (unsigned long long)st.hits, (unsigned long long)st.misses,
                (unsigned long long)st.evictions);
        PB_CHECK(bad == 0);
        PB_CHECK(st.cache_peak <= caps[ci] && st.cache_cap == caps[ci]);
        if (ci == 0) {
            full = st.cache_bytes;
            PB_CHECK(st.evictions == 0 && st.hits > 0);
        } else {
            PB_CHECK(caps[ci] < full);
            PB_CHECK(st.evictions > 0);
        }
        pb_sampler_close(s);
    }
    cJSON_Delete(root);
    pb_scene_destroy(scene);
}

/* The default tile storage (compact_tiles 0) is automatic: floats while the
 * bake's tiles fit the cap as floats (the same tiles and bytes as
 * compact_tiles -1, floats always), the file's type (half: half the bytes
 * a tile) once they do not (every file here has more than 5 tiles, 320 KB
 * as floats, over the caps of 150 KB and 70 KB).  The grids, at a stored
 * level and between levels, are the unbounded float sampler's bit for bit
 * in every case, and the cap holds. */
static size_t grids_differing(pb_sampler *s, pb_sampler *reference, float *a, float *b)
{
    size_t bad = 0;
    for (int pass = 0; pass < 2; pass++)
        for (uint32_t ptex = 0; ptex < 16; ptex++) {
            const uint32_t rates[] = {64, 24, 16};
            for (size_t ri = 0; ri < 3; ri++) {
                const pb_result ra =
                    pb_sampler_grid(s, 0, ptex, rates[ri], PB_SAMPLE_CENTERS, 0, a, NULL);
                const pb_result rb =
                    pb_sampler_grid(reference, 0, ptex, rates[ri], PB_SAMPLE_CENTERS, 0, b, NULL);
                const size_t n = pb_sampler_grid_output_count(s, 0, rates[ri], PB_SAMPLE_CENTERS);
                bad += ra != rb || (ra == PB_OK && memcmp(a, b, n * sizeof(float)) != 0);
            }
        }
    return bad;
}

PB_TEST(compact_tiles_automatic_under_a_cap)
{
    const char *dir = pt_temp_dir();
    char out[600];
    pb_scene *scene = bake_grid(dir, PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF,
                                PB_TEXTURE_HALF, out, sizeof out);
    if (!scene)
        return;
    pb_sampler *reference = open_sampler_with(out, (size_t)1 << 30, 0, -1);
    PB_CHECK(reference != NULL);
    const size_t n = 65 * 65 * 4;
    float *a = malloc(n * sizeof(float)), *b = malloc(n * sizeof(float));
    const size_t caps[] = {(size_t)1 << 30, 150000, 70000};
    for (size_t ci = 0; reference && a && b && ci < 3; ci++) {
        pb_sampler *automatic = open_sampler_with(out, caps[ci], 0, 0);
        pb_sampler *floats = open_sampler_with(out, caps[ci], 0, -1);
        PB_CHECK(automatic && floats);
        if (!automatic || !floats) {
            pb_sampler_close(automatic);
            pb_sampler_close(floats);
            break;
        }
        PB_CHECK(grids_differing(automatic, reference, a, b) == 0);
        PB_CHECK(grids_differing(floats, reference, a, b) == 0);
        pb_sampler_stats sa, sf;
        pb_sampler_get_stats(automatic, &sa);
        pb_sampler_get_stats(floats, &sf);
        fprintf(stderr, "cap %zu: automatic %zu tiles, %zu bytes; floats %zu tiles, %zu bytes\n",
                caps[ci], sa.tiles_cached, sa.cache_bytes, sf.tiles_cached, sf.cache_bytes);
        PB_CHECK(sa.cache_peak <= caps[ci] && sf.cache_peak <= caps[ci]);
        PB_CHECK(sa.tiles_cached > 0 && sf.tiles_cached > 0);
        if (ci == 0) {
            PB_CHECK(sa.tiles_cached == sf.tiles_cached && sa.cache_bytes == sf.cache_bytes);
        } else { /* half tiles: more of them under the cap (the bake's files have
                  * tiles of 16 and 64 texels, so bytes per tile is no measure) */
            PB_CHECK(sa.tiles_cached > sf.tiles_cached);
        }
        pb_sampler_close(automatic);
        pb_sampler_close(floats);
    }
    free(a);
    free(b);
    pb_sampler_close(reference);
    pb_scene_destroy(scene);
}

/* A per-quad bake has a file per quad and variable (32 here): with 3 files
 * allowed descriptors and a cache of a few tiles, lookups close and reopen
 * files all the time and still give what an unbounded sampler gives, on 1
 * thread and on 8. */
static void check_open_files_capped(pb_texture_format format)
{
    const char *dir = pt_temp_dir();
    char out[600];
    pb_scene *scene = bake_grid(dir, PB_BAKE_LAYOUT_PERQUAD, PB_SAMPLE_CENTERS, format,
                                PB_TEXTURE_HALF, out, sizeof out);
    if (!scene)
        return;
    run_output want = output_new(), got = output_new();
    pb_sampler_stats st;
    PB_CHECK(run_threads(out, 0, 0, 0, want, 1, &st));
    PB_CHECK(st.files_open == 32 && st.files_with_descriptors == 32 && st.max_open_files >= 16);
    for (unsigned threads = 1; threads <= 8; threads += 7) {
        memset(got.points, 0, POINT_FLOATS * sizeof(float));
        memset(got.grids, 0, ALL_GRID_FLOATS * sizeof(float));
        PB_CHECK(run_threads(out, 20000, 3, 0, got, threads, &st));
        PB_CHECK(same_points(want, got));
        PB_CHECK(same_grids(want, got));
        PB_CHECK(st.files_open == 32 && st.max_open_files == 3 && st.misses > 32);
        /* one thread never reads while the budget closes: the cap is exact */
        PB_CHECK(threads > 1 || st.files_with_descriptors <= 3);
        fprintf(stderr, "%u thread(s), 3 files open at most: %zu open at the end, %llu misses\n",
                threads, st.files_with_descriptors, (unsigned long long)st.misses);
    }
    output_free(want);
    output_free(got);
    pb_scene_destroy(scene);
}

/* The default cap follows the process's descriptor limit: in a child
 * allowed 24 descriptors, fewer than the bake's 32 files, the default
 * sampler still reads every file, and gives the parent's values. */
PB_TEST(open_files_default_follows_rlimit)
{
    const char *dir = pt_temp_dir();
    char out[600];
    pb_scene *scene = bake_grid(dir, PB_BAKE_LAYOUT_PERQUAD, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF,
                                PB_TEXTURE_HALF, out, sizeof out);
    if (!scene)
        return;
    run_output want = output_new();
    pb_sampler_stats st;
    PB_CHECK(run_threads(out, 0, 0, 0, want, 1, &st));
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) {
        struct rlimit rl = {24, 24};
        run_output got = output_new();
        int ok = setrlimit(RLIMIT_NOFILE, &rl) == 0 && run_threads(out, 0, 0, 0, got, 1, &st) &&
                 st.files_open == 32 && st.max_open_files == 16 &&
                 st.files_with_descriptors <= 16 && same_points(want, got) && same_grids(want, got);
        _exit(ok ? 0 : 1);
    }
    int status = -1;
    PB_CHECK(pid > 0 && waitpid(pid, &status, 0) == pid);
    PB_CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    output_free(want);
    pb_scene_destroy(scene);
}

PB_TEST(open_files_capped_perquad_tiff)
{
    check_open_files_capped(PB_TEXTURE_TIFF);
}

PB_TEST(open_files_capped_perquad_exr)
{
    check_open_files_capped(PB_TEXTURE_EXR);
}

/* ---- errors --------------------------------------------------------------- */

static void copy_file(const char *from, const char *to)
{
    size_t n;
    char *data = pt_read_file(from, &n);
    FILE *f = fopen(to, "wb");
    if (!data || !f || fwrite(data, 1, n, f) != n)
        exit(2);
    fclose(f);
    free(data);
}

static void write_manifest(const char *out, const char *text)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/manifest.json", out);
    FILE *f = fopen(path, "wb");
    if (!f || fputs(text, f) < 0)
        exit(2);
    fclose(f);
}

/* Replaces the first occurrence of `from` in the manifest by `to`. */
static void edit_manifest(const char *out, const char *original, const char *from, const char *to)
{
    const char *at = strstr(original, from);
    PB_CHECK(at != NULL);
    if (!at)
        return;
    size_t n = strlen(original) + strlen(to) + 1;
    char *text = malloc(n);
    snprintf(text, n, "%.*s%s%s", (int)(at - original), original, to, at + strlen(from));
    write_manifest(out, text);
    free(text);
}

static pb_result open_expect(const char *out, pb_error *err)
{
    pb_sampler *s = NULL;
    pb_error_clear(err);
    pb_result r = pb_sampler_open(out, NULL, &s, err);
    pb_sampler_close(s);
    return r;
}

PB_TEST(errors_manifest)
{
    const char *dir = pt_temp_dir();
    char out[600];
    pb_scene *scene = bake_grid(dir, PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF,
                                PB_TEXTURE_HALF, out, sizeof out);
    if (!scene)
        return;
    char manifest[1024];
    snprintf(manifest, sizeof manifest, "%s/manifest.json", out);
    size_t size;
    char *original = pt_read_file(manifest, &size);
    pb_error err;

    /* opens by directory and by manifest path */
    PB_CHECK(open_expect(out, &err) == PB_OK);
    PB_CHECK(open_expect(manifest, &err) == PB_OK);

    char missing[700];
    snprintf(missing, sizeof missing, "%s/nothing", dir);
    PB_CHECK(open_expect(missing, &err) == PB_ERR_IO);
    PB_CHECK_STR_CONTAINS(err.file, "nothing");
    PB_CHECK(open_expect(dir, &err) == PB_ERR_IO); /* a directory without a manifest */
    PB_CHECK_STR_CONTAINS(err.message, "not a bake directory");

    /* truncated manifest: not JSON */
    char *cut = malloc(size / 2 + 1);
    memcpy(cut, original, size / 2);
    cut[size / 2] = '\0';
    write_manifest(out, cut);
    free(cut);
    PB_CHECK(open_expect(out, &err) == PB_ERR_PARSE);
    PB_CHECK_STR_CONTAINS(err.file, "manifest.json");

    edit_manifest(out, original, "\"paintbake_bake\": 1", "\"paintbake_bake\": 2");
    PB_CHECK(open_expect(out, &err) == PB_ERR_VERSION);
    PB_CHECK_STR_CONTAINS(err.message, "version 2");
    PB_CHECK_STR_CONTAINS(err.where, "paintbake_bake");

    edit_manifest(out, original, "\"paintbake_bake\": 1", "\"paintbake_cake\": 1");
    PB_CHECK(open_expect(out, &err) == PB_ERR_INVALID_INPUT);

    /* a key the format does not have, at the top and inside a file entry */
    edit_manifest(out, original, "\"probe_rate\"", "\"colour\": 1, \"probe_rate\"");
    PB_CHECK(open_expect(out, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.where, "colour");
    PB_CHECK_STR_CONTAINS(err.message, "unknown key (allowed here: paintbake_bake, generator,");
    edit_manifest(out, original, "\"K\": ", "\"k\": 1, \"K\": ");
    PB_CHECK(open_expect(out, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.where, "files[0].k");
    /* also inside the pairs, which the sampler does not read, and twice */
    edit_manifest(out, original, "\"view\": ", "\"weight\": 1, \"view\": ");
    PB_CHECK(open_expect(out, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.where, "subdivs[0].pairs[0].weight");
    PB_CHECK_STR_CONTAINS(err.message, "allowed here: pose, view, hash, image_hashes");
    edit_manifest(out, original, "\"K\": ", "\"K\": 1, \"K\": ");
    PB_CHECK(open_expect(out, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.where, "files[0].K");
    PB_CHECK_STR_CONTAINS(err.message, "duplicate key");

    edit_manifest(out, original, "\"sample\": \"centers\"", "\"sample\": \"edges\"");
    PB_CHECK(open_expect(out, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.message, "edges");

    edit_manifest(out, original, "\"K\": ", "\"K\": 9, \"K_was\": ");
    PB_CHECK(open_expect(out, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.where, "files[0]");

    edit_manifest(out, original, "\"channels\": 3", "\"channels\": \"three\"");
    PB_CHECK(open_expect(out, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.where, "variables[0].channels");

    /* a quad pointing at a file index that does not exist */
    edit_manifest(out, original, "[0, 1]]", "[0, 99]]");
    PB_CHECK(open_expect(out, &err) == PB_ERR_INVALID_INPUT);
    PB_CHECK_STR_CONTAINS(err.where, "subdivs[0].quads[");
    PB_CHECK_STR_CONTAINS(err.where, "[7]");

    write_manifest(out, original);
    PB_CHECK(open_expect(out, &err) == PB_OK);
    free(original);
    pb_scene_destroy(scene);
}

PB_TEST(errors_texture_files_and_ids)
{
    const char *dir = pt_temp_dir();
    char out[600];
    pb_scene *scene = bake_grid(dir, PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF,
                                PB_TEXTURE_HALF, out, sizeof out);
    if (!scene)
        return;
    cJSON *root = bf_manifest(out);
    /* the Cs file of quad 0 (K = 4, the wide view) */
    const char *file = quad_file_path(root, 0, 0);
    char path[1024], saved[1100];
    snprintf(path, sizeof path, "%s/%s", out, file);
    snprintf(saved, sizeof saved, "%s.saved", path);
    copy_file(path, saved);
    float grid[16 * 16 * 4];
    pb_error err;

    pb_sampler *s = open_sampler(out, 0);
    PB_CHECK(s != NULL);
    if (!s)
        return;
    /* unknown ids */
    PB_CHECK(pb_sampler_grid(s, 1, 0, 4, PB_SAMPLE_CENTERS, 0, grid, &err) == PB_ERR_NOT_FOUND);
    PB_CHECK(pb_sampler_grid(s, 0, 16, 4, PB_SAMPLE_CENTERS, 0, grid, &err) == PB_ERR_NOT_FOUND);
    PB_CHECK_STR_CONTAINS(err.message, "ptex face 16");
    PB_CHECK(pb_sampler_grid(s, 0, 0, 4, PB_SAMPLE_CENTERS, 2, grid, &err) == PB_ERR_NOT_FOUND);
    PB_CHECK(pb_sampler_point(s, 0, 16, 0, 0, 0.5, 0.5, 0.1, 0.1, grid, &err) == PB_ERR_NOT_FOUND);
    PB_CHECK_STR_CONTAINS(err.message, "face 16");
    PB_CHECK(pb_sampler_point(s, 0, 3, 1, 0, 0.5, 0.5, 0.1, 0.1, grid, &err) == PB_ERR_NOT_FOUND);
    PB_CHECK(pb_sampler_point(s, 0, 3, 0, 0, 1.5, 0.5, 0.1, 0.1, grid, &err) ==
             PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(pb_sampler_point(s, 0, 3, 0, 0, 0.5, 0.5, 0.0, 0.1, grid, &err) ==
             PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(pb_sampler_grid(s, 0, 0, 0, PB_SAMPLE_CENTERS, 0, grid, &err) ==
             PB_ERR_INVALID_ARGUMENT);
    size_t id;
    PB_CHECK(pb_sampler_find_subdiv(s, "nope", &id, &err) == PB_ERR_NOT_FOUND);
    PB_CHECK_STR_CONTAINS(err.message, "no subdiv named 'nope' (the bake has: ");
    PB_CHECK_STR_CONTAINS(err.file, "manifest.json");
    PB_CHECK(pb_sampler_find_variable(s, NULL, &id, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(strcmp(err.message, "pb_sampler_find_variable: NULL argument") == 0);
    /* options of an unknown size are refused before the bake is read */
    pb_sampler *other = (pb_sampler *)1;
    pb_sampler_options bad_size = {.struct_size = sizeof(pb_sampler_options) + 8};
    PB_CHECK(pb_sampler_open(out, &bad_size, &other, &err) == PB_ERR_INVALID_ARGUMENT);
    PB_CHECK(other == NULL);
    PB_CHECK_STR_CONTAINS(err.message, "pb_sampler_options.struct_size is ");
    PB_CHECK(pb_sampler_find_variable(s, "m", &id, &err) == PB_OK && id == 1);
    pb_sampler_close(s);

    /* a missing texture file: the manifest opens, the lookup fails and keeps failing */
    remove(path);
    s = open_sampler(out, 0);
    PB_CHECK(s != NULL);
    for (int i = 0; s && i < 2; i++) {
        pb_error_clear(&err);
        PB_CHECK(pb_sampler_grid(s, 0, 0, 4, PB_SAMPLE_CENTERS, 0, grid, &err) == PB_ERR_IO);
        PB_CHECK_STR_CONTAINS(err.file, file);
    }
    /* the other variable's file still works */
    PB_CHECK(s && pb_sampler_grid(s, 0, 0, 4, PB_SAMPLE_CENTERS, 1, grid, &err) == PB_OK);
    pb_sampler_close(s);

    /* truncated: half the file */
    size_t n;
    char *bytes = pt_read_file(saved, &n);
    FILE *f = fopen(path, "wb");
    fwrite(bytes, 1, n / 2, f);
    fclose(f);
    s = open_sampler(out, 0);
    pb_result r = PB_OK;
    for (uint32_t j = 0; s && j <= 4 && r == PB_OK; j++) {
        pb_error_clear(&err);
        r = pb_sampler_grid(s, 0, 0, 1u << (4 - j), PB_SAMPLE_CENTERS, 0, grid, &err);
    }
    PB_CHECK(r != PB_OK);
    PB_CHECK(err.message[0] != '\0');
    fprintf(stderr, "truncated: %s: %s\n", pb_result_string(r), err.message);
    pb_sampler_close(s);

    /* corrupt: bytes flipped in the second half (tile data) */
    for (size_t i = n / 2; i < n; i += 7)
        bytes[i] ^= 0x5a;
    f = fopen(path, "wb");
    fwrite(bytes, 1, n, f);
    fclose(f);
    s = open_sampler(out, 0);
    r = PB_OK;
    for (uint32_t ptex = 0; s && ptex < 16 && r == PB_OK; ptex++)
        for (uint32_t j = 0; j <= 4 && r == PB_OK; j++) {
            pb_error_clear(&err);
            r = pb_sampler_grid(s, 0, ptex, 1u << j, PB_SAMPLE_CENTERS, 0, grid, &err);
            if (r == PB_ERR_NOT_FOUND) /* quads of another file */
                r = PB_OK;
        }
    PB_CHECK(r != PB_OK);
    PB_CHECK(err.message[0] != '\0');
    fprintf(stderr, "corrupt: %s: %s\n", pb_result_string(r), err.message);
    pb_sampler_close(s);
    free(bytes);

    /* not a texture at all */
    f = fopen(path, "wb");
    PB_CHECK(f && fputs("hello\n", f) >= 0);
    fclose(f);
    s = open_sampler(out, 0);
    PB_CHECK(s && pb_sampler_grid(s, 0, 0, 4, PB_SAMPLE_CENTERS, 0, grid, &err) != PB_OK);
    pb_sampler_close(s);

    copy_file(saved, path);
    s = open_sampler(out, 0);
    PB_CHECK(s && pb_sampler_grid(s, 0, 0, 4, PB_SAMPLE_CENTERS, 0, grid, &err) == PB_OK);
    pb_sampler_close(s);
    cJSON_Delete(root);
    pb_scene_destroy(scene);
}

/* A damaged tile, not a damaged directory: the first tile of the finest
 * level of a K = 6 file is overwritten after its zlib header with 0xff (an
 * invalid deflate block type), found through libtiff's tile offsets.  The
 * file opens; the lookup that needs the tile fails with PB_ERR_CORRUPT
 * naming the file, level and tile; lookups of other tiles still work. */
PB_TEST(errors_corrupt_tile)
{
    const char *dir = pt_temp_dir();
    char out[600];
    pb_scene *scene = bake_grid(dir, PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF,
                                PB_TEXTURE_HALF, out, sizeof out);
    if (!scene)
        return;
    char path[1024];
    snprintf(path, sizeof path, "%s/grid/Cs.k6.tx", out);
    TIFF *tif = TIFFOpen(path, "r");
    PB_CHECK(tif != NULL);
    if (!tif)
        return;
    uint64_t *offsets = NULL, *counts = NULL;
    PB_CHECK(TIFFGetField(tif, TIFFTAG_TILEOFFSETS, &offsets) == 1);
    PB_CHECK(TIFFGetField(tif, TIFFTAG_TILEBYTECOUNTS, &counts) == 1);
    uint64_t offset = offsets ? offsets[0] : 0, count = counts ? counts[0] : 0;
    TIFFClose(tif);
    PB_CHECK(count > 8);
    size_t n;
    char *bytes = pt_read_file(path, &n);
    PB_CHECK(bytes && offset + count <= n);
    if (!bytes || offset + count > n)
        return;
    memset(bytes + offset + 2, 0xff, (size_t)count - 2);
    FILE *f = fopen(path, "wb");
    PB_CHECK(f && fwrite(bytes, 1, n, f) == n);
    fclose(f);
    free(bytes);

    pb_sampler *s = open_sampler(out, 0);
    PB_CHECK(s != NULL);
    if (!s)
        return;
    /* the K = 6 quads, and which of them sits in slot (0, 0) (tile 0) */
    size_t failed = 0, fine = 0;
    float *grid = malloc(64 * 64 * 4 * sizeof(float));
    for (uint32_t ptex = 0; ptex < 16; ptex++) {
        pb_sampler_quad rec;
        pb_sampler_get_quad(s, 0, ptex, &rec, NULL);
        if (rec.k != 6)
            continue;
        pb_error err;
        pb_error_clear(&err);
        pb_result r = pb_sampler_grid(s, 0, ptex, 64, PB_SAMPLE_CENTERS, 0, grid, &err);
        if (r != PB_OK) {
            failed++;
            PB_CHECK(r == PB_ERR_CORRUPT);
            PB_CHECK_STR_CONTAINS(err.file, "Cs.k6.tx");
            PB_CHECK_STR_CONTAINS(err.where, "tile (0, 0)");
            fprintf(stderr, "corrupt tile: %s: %s: %s\n", pb_result_string(r), err.where,
                    err.message);
        } else {
            fine++;
        }
        /* coarser levels live in other tiles */
        PB_CHECK(pb_sampler_grid(s, 0, ptex, 16, PB_SAMPLE_CENTERS, 0, grid, &err) == PB_OK);
    }
    PB_CHECK(failed == 1 && fine == 3);
    free(grid);
    pb_sampler_close(s);
    pb_scene_destroy(scene);
}

/* Silent damage: the same atlas baked uncompressed, so flipped bytes in the
 * first tile of the finest level still decode (only the texture layer's
 * tile checksum notices).  64 bytes in the middle of that tile are flipped;
 * the lookup that needs it fails with PB_ERR_CORRUPT naming the file and
 * tile, the other quads' lookups work. */
PB_TEST(errors_silently_damaged_tile)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = pt_read_scene_file(bf_write_scene(dir, 4, 64, 128, 0.0, 64));
    PB_CHECK(scene != NULL);
    if (!scene)
        return;
    pb_bake_options o;
    memset(&o, 0, sizeof o);
    o.compression = PB_TEXTURE_COMPRESSION_NONE;
    char out[600];
    snprintf(out, sizeof out, "%s/out", dir);
    PB_CHECK(bf_bake(scene, &o, out, NULL));
    char path[1024];
    snprintf(path, sizeof path, "%s/grid/Cs.k6.tx", out);
    TIFF *tif = TIFFOpen(path, "r");
    PB_CHECK(tif != NULL);
    if (!tif) {
        pb_scene_destroy(scene);
        return;
    }
    uint64_t *offsets = NULL, *counts = NULL;
    PB_CHECK(TIFFGetField(tif, TIFFTAG_TILEOFFSETS, &offsets) == 1);
    PB_CHECK(TIFFGetField(tif, TIFFTAG_TILEBYTECOUNTS, &counts) == 1);
    uint64_t offset = offsets ? offsets[0] : 0, count = counts ? counts[0] : 0;
    TIFFClose(tif);
    size_t n;
    char *bytes = pt_read_file(path, &n);
    PB_CHECK(bytes && count > 128 && offset + count <= n);
    if (!bytes || count <= 128 || offset + count > n) {
        free(bytes);
        pb_scene_destroy(scene);
        return;
    }
    for (size_t i = 0; i < 64; i++)
        bytes[offset + count / 2 + i] ^= 0x01;
    FILE *f = fopen(path, "wb");
    PB_CHECK(f && fwrite(bytes, 1, n, f) == n);
    if (f)
        fclose(f);
    free(bytes);
    pb_sampler *s = open_sampler(out, 0);
    PB_CHECK(s != NULL);
    if (!s) {
        pb_scene_destroy(scene);
        return;
    }
    size_t failed = 0, fine = 0;
    float *grid = malloc(64 * 64 * 4 * sizeof(float));
    for (uint32_t ptex = 0; ptex < 16; ptex++) {
        pb_sampler_quad rec;
        pb_sampler_get_quad(s, 0, ptex, &rec, NULL);
        if (rec.k != 6)
            continue;
        pb_error err;
        pb_error_clear(&err);
        pb_result r = pb_sampler_grid(s, 0, ptex, 64, PB_SAMPLE_CENTERS, 0, grid, &err);
        if (r != PB_OK) {
            failed++;
            PB_CHECK(r == PB_ERR_CORRUPT);
            PB_CHECK_STR_CONTAINS(err.file, "Cs.k6.tx");
            PB_CHECK_STR_CONTAINS(err.where, "tile (0, 0)");
            PB_CHECK_STR_CONTAINS(err.message, "CRC-32");
        } else {
            fine++;
        }
    }
    PB_CHECK(failed == 1 && fine >= 1);
    free(grid);
    pb_sampler_close(s);
    pb_scene_destroy(scene);
}

/* ---- the CLI -------------------------------------------------------------- */

/* Runs `paintbake ARGS` and returns its standard output (caller frees) and
 * exit status. */
static char *run_cli(const char *args, int *status)
{
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "'%s' %s 2>/dev/null", PB_CLI_PATH, args);
    FILE *p = popen(cmd, "r");
    if (!p)
        return NULL;
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    size_t got;
    while ((got = fread(buf + n, 1, cap - n - 1, p)) > 0) {
        n += got;
        if (cap - n < 4096)
            buf = realloc(buf, cap *= 2);
    }
    buf[n] = '\0';
    int st = pclose(p);
    *status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    return buf;
}

/* Triangles (3 quads each) and a hole, baked in float: `paintbake sample`
 * prints byte for byte what `paintbake eval` prints at every power-of-two
 * level up to K (header, hole lines, values), in both modes; the library
 * reports the hole as NOT_FOUND and maps (face, quad) to ptex ids. */
PB_TEST(cli_sample_equals_eval_with_holes)
{
    const char *dir = pt_temp_dir();
    pb_scene *scene = bf_read_holes_scene(dir);
    PB_CHECK(scene != NULL);
    if (!scene)
        return;
    for (int mode = 0; mode < 2; mode++) {
        pb_bake_options o;
        memset(&o, 0, sizeof o);
        o.sample = (pb_sample_mode)mode;
        o.data = PB_TEXTURE_FLOAT;
        char out[600];
        snprintf(out, sizeof out, "%s/out%d", dir, mode);
        PB_CHECK(bf_bake(scene, &o, out, NULL));
        pb_sampler *s = open_sampler(out, 0);
        PB_CHECK(s != NULL);
        if (!s)
            continue;
        /* faces 0, 1 are triangles (ptex 0-2, 3-5); face 6 (ptex 10) is the hole */
        uint32_t ptex = 0;
        PB_CHECK(pb_sampler_quad_count(s, 0) == 14);
        PB_CHECK(pb_sampler_ptex(s, 0, 1, 2, &ptex, NULL) == PB_OK && ptex == 5);
        PB_CHECK(pb_sampler_ptex(s, 0, 2, 0, &ptex, NULL) == PB_OK && ptex == 6);
        PB_CHECK(pb_sampler_ptex(s, 0, 2, 1, &ptex, NULL) == PB_ERR_NOT_FOUND);
        float grid[4 * 4 * 4];
        pb_error err;
        PB_CHECK(pb_sampler_grid(s, 0, 10, 2, o.sample, 0, grid, &err) == PB_ERR_NOT_FOUND);
        PB_CHECK_STR_CONTAINS(err.message, "hole");
        PB_CHECK(pb_sampler_point(s, 0, 6, 0, 0, 0.5, 0.5, 0.5, 0.5, grid, &err) ==
                 PB_ERR_NOT_FOUND);
        PB_CHECK(pb_sampler_point(s, 0, 0, 2, 0, 0.5, 0.5, 0.5, 0.5, grid, &err) == PB_OK);
        int kmin = 12;
        for (uint32_t q = 0; q < 14; q++) {
            pb_sampler_quad rec;
            pb_sampler_get_quad(s, 0, q, &rec, NULL);
            if (rec.k >= 0 && rec.k < kmin)
                kmin = rec.k;
        }
        pb_sampler_close(s);
        PB_CHECK(kmin >= 1 && kmin <= 3);
        char scene_path[600];
        snprintf(scene_path, sizeof scene_path, "%s/scene.json", dir);
        for (int level = 0; level <= kmin; level++) {
            char args[2048];
            int st_eval = -1, st_sample = -1;
            snprintf(args, sizeof args, "eval '%s' --subdiv m --var Cs --level %d %s --threads 2",
                     scene_path, level, mode ? "--vertices" : "");
            char *a = run_cli(args, &st_eval);
            snprintf(args, sizeof args, "sample '%s' --subdiv m --var Cs --level %d %s --threads 2",
                     out, level, mode ? "--vertices" : "");
            char *b = run_cli(args, &st_sample);
            PB_CHECK(st_eval == 0 && st_sample == 0);
            PB_CHECK(a && b && strcmp(a, b) == 0);
            PB_CHECK_STR_CONTAINS(b, "# hole ptexface 10 controlface 6 subquad 0\n");
            if (a && b && strcmp(a, b) != 0)
                fprintf(stderr, "mode %d level %d: eval and sample differ\n", mode, level);
            /* tiles cached in the files' type: the same output */
            snprintf(args, sizeof args,
                     "sample '%s' --subdiv m --var Cs --level %d %s --compact-tiles --cache-mb 1",
                     out, level, mode ? "--vertices" : "");
            int st_compact = -1;
            char *c = run_cli(args, &st_compact);
            PB_CHECK(st_compact == 0 && b && c && strcmp(b, c) == 0);
            free(a);
            free(b);
            free(c);
        }
        /* info on the bake and on one file */
        int st = -1;
        char args[1024];
        snprintf(args, sizeof args, "info '%s'", out);
        char *info = run_cli(args, &st);
        PB_CHECK(st == 0);
        PB_CHECK_STR_CONTAINS(info, mode ? "sample: vertices" : "sample: centers");
        PB_CHECK_STR_CONTAINS(info, "m: 14 quads, 1 hole;");
        free(info);
    }
    /* a failure half way (a texture file gone) leaves an existing -o file as it was */
    char gone[700], canary[700], args[2048];
    snprintf(gone, sizeof gone, "%s/out0/m/Cs.k3.tx", dir);
    PB_CHECK(remove(gone) == 0);
    pt_write_text(dir, "canary.txt", "keep me\n");
    snprintf(canary, sizeof canary, "%s/canary.txt", dir);
    snprintf(args, sizeof args, "sample '%s/out0' --subdiv m --var Cs --level 1 -o '%s'", dir,
             canary);
    int st = -1;
    free(run_cli(args, &st));
    PB_CHECK(st == 1);
    char *kept = pt_read_file(canary, NULL);
    PB_CHECK(kept && strcmp(kept, "keep me\n") == 0);
    free(kept);
    char *bad = run_cli("sample /nonexistent/bake --subdiv m --var Cs --level 1", &st);
    PB_CHECK(st == 1);
    free(bad);
    bad = run_cli("sample /tmp --subdiv m --var Cs", &st);
    PB_CHECK(st == 2);
    free(bad);
    pb_scene_destroy(scene);
}

/* ---- the per-thread memo of point lookups ------------------------------ */

/* Point lookups that stay in one quad are served from a per-thread copy of
 * its blocks; a sampler closed and another opened (often at the same
 * address, with tables at the same addresses) must not be served the first
 * one's texels.  The two bakes are of one scene, in half and in float, so
 * the stored values differ in their low bits only. */
PB_TEST(point_memo_not_reused_across_samplers)
{
    char out_half[600], out_float[600];
    pb_scene *a = bake_grid(pt_temp_dir(), PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF,
                            PB_TEXTURE_HALF, out_half, sizeof out_half);
    pb_scene *b = bake_grid(pt_temp_dir(), PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS, PB_TEXTURE_TIFF,
                            PB_TEXTURE_FLOAT, out_float, sizeof out_float);
    cJSON *root_half = a ? bf_manifest(out_half) : NULL;
    cJSON *root_float = b ? bf_manifest(out_float) : NULL;
    PB_CHECK(root_half && root_float);
    if (!root_half || !root_float)
        return;
    /* a level-2 texel (4 x 4 block: the memo holds it) whose half and float
     * values differ */
    const int j = 2;
    const uint32_t rate = 1u << j;
    uint32_t ptex = 0, site = 0;
    int found = 0;
    stored_block h, f;
    memset(&h, 0, sizeof h);
    memset(&f, 0, sizeof f);
    for (ptex = 0; ptex < 16 && !found; ptex++) {
        PB_CHECK(read_block(out_half, root_half, ptex, 0, j, &h));
        PB_CHECK(read_block(out_float, root_float, ptex, 0, j, &f));
        for (site = 0; site < rate * rate && !found; site++)
            found = memcmp(h.texels + site * h.stride, f.texels + site * f.stride,
                           h.stride * sizeof(float)) != 0;
        if (!found) {
            free(h.texels);
            free(f.texels);
        }
    }
    PB_CHECK(found);
    if (!found)
        return;
    ptex--;
    site--;
    double u, v;
    pb_grid_point_uv(rate, PB_SAMPLE_CENTERS, site, &u, &v);
    pb_sampler *s = open_sampler(out_half, 0);
    PB_CHECK(s != NULL);
    pb_sampler_quad rec;
    PB_CHECK(s && pb_sampler_get_quad(s, 0, ptex, &rec, NULL) == PB_OK);
    if (!s)
        return;
    float one[5];
    for (int i = 0; i < 4; i++) { /* the third fills the memo, the fourth reads it */
        PB_CHECK(pb_sampler_point(s, 0, rec.face, rec.quad, 0, u, v, 1.0 / rate, 1.0 / rate, one,
                                  NULL) == PB_OK);
        PB_CHECK(memcmp(one, h.texels + site * h.stride, h.stride * sizeof(float)) == 0);
    }
    const void *first = s;
    pb_sampler_close(s);
    s = open_sampler(out_float, 0);
    PB_CHECK(s != NULL);
    if (s) {
        fprintf(stderr, "second sampler %s the first's address\n",
                (const void *)s == first ? "reuses" : "does not reuse");
        for (int i = 0; i < 4; i++) {
            PB_CHECK(pb_sampler_point(s, 0, rec.face, rec.quad, 0, u, v, 1.0 / rate, 1.0 / rate,
                                      one, NULL) == PB_OK);
            PB_CHECK(memcmp(one, f.texels + site * f.stride, f.stride * sizeof(float)) == 0);
        }
        pb_sampler_close(s);
    }
    free(h.texels);
    free(f.texels);
    cJSON_Delete(root_half);
    cJSON_Delete(root_float);
    pb_scene_destroy(a);
    pb_scene_destroy(b);
}

/* The grid scene baked as a half TIFF atlas into a new directory, its
 * manifest and a sampler on it (0, checked, when any fails). */
typedef struct half_atlas {
    char out[600];
    pb_scene *scene;
    cJSON *root;
    pb_sampler *s;
} half_atlas;

static int half_atlas_open_sized(half_atlas *h, uint32_t front)
{
    h->scene = bake_grid_sized(pt_temp_dir(), PB_BAKE_LAYOUT_ATLAS, PB_SAMPLE_CENTERS,
                               PB_TEXTURE_TIFF, PB_TEXTURE_HALF, front, h->out, sizeof h->out);
    h->root = h->scene ? bf_manifest(h->out) : NULL;
    h->s = h->root ? open_sampler(h->out, 0) : NULL;
    PB_CHECK(h->s != NULL);
    return h->s != NULL;
}

static int half_atlas_open(half_atlas *h)
{
    return half_atlas_open_sized(h, 64);
}

static void half_atlas_close(half_atlas *h)
{
    pb_sampler_close(h->s);
    cJSON_Delete(h->root);
    pb_scene_destroy(h->scene);
}

/* pb_sampler_point checks its arguments on their bits (sampler_point.c):
 * the edges of each range, against the documented rule (u, v in [0, 1],
 * du, dv positive and finite, NaN refused), -0.0 included, and the values
 * at the extreme widths against the stored texels of the coarsest and the
 * finest level. */
PB_TEST(point_arguments_at_their_bounds)
{
    half_atlas h;
    if (!half_atlas_open(&h))
        return;
    pb_sampler *s = h.s;
    pb_sampler_quad rec;
    PB_CHECK(pb_sampler_get_quad(s, 0, 0, &rec, NULL) == PB_OK);
    const double above_one = nextafter(1.0, 2.0), tiny = 4.9406564584124654e-324;
    const double bad_uv[] = {above_one, -tiny, -1.0, 2.0, NAN, -NAN, INFINITY, -INFINITY};
    const double bad_width[] = {0.0, -0.0, -tiny, -1.0, INFINITY, -INFINITY, NAN, -NAN};
    float a[5], b[5];
    pb_error err;
    for (size_t i = 0; i < sizeof bad_uv / sizeof bad_uv[0]; i++)
        for (int which = 0; which < 2; which++) {
            const double u = which ? 0.5 : bad_uv[i], v = which ? bad_uv[i] : 0.5;
            PB_CHECK(pb_sampler_point(s, 0, rec.face, rec.quad, 0, u, v, 0.25, 0.25, a, &err) ==
                     PB_ERR_INVALID_ARGUMENT);
            PB_CHECK_STR_CONTAINS(err.message, "outside [0, 1]^2");
        }
    for (size_t i = 0; i < sizeof bad_width / sizeof bad_width[0]; i++)
        for (int which = 0; which < 2; which++) {
            const double du = which ? 0.25 : bad_width[i], dv = which ? bad_width[i] : 0.25;
            PB_CHECK(pb_sampler_point(s, 0, rec.face, rec.quad, 0, 0.5, 0.5, du, dv, a, &err) ==
                     PB_ERR_INVALID_ARGUMENT);
            PB_CHECK_STR_CONTAINS(err.message, "must be positive and finite");
        }
    /* -0.0 is in [0, 1]: the lookup at +0.0 */
    PB_CHECK(pb_sampler_point(s, 0, rec.face, rec.quad, 0, -0.0, -0.0, 0.3, 0.3, a, &err) == PB_OK);
    PB_CHECK(pb_sampler_point(s, 0, rec.face, rec.quad, 0, 0.0, 0.0, 0.3, 0.3, b, &err) == PB_OK);
    PB_CHECK(memcmp(a, b, 4 * sizeof(float)) == 0);
    PB_CHECK(pb_sampler_point(s, 0, rec.face, rec.quad, 0, 1.0, 1.0, 0.3, 0.3, a, &err) == PB_OK);
    /* the widest width reads level 0 (one texel), the smallest positive one
     * the finest level: a texel centre there is the stored texel */
    stored_block coarse, fine;
    PB_CHECK(read_block(h.out, h.root, 0, 0, 0, &coarse));
    PB_CHECK(read_block(h.out, h.root, 0, 0, rec.k, &fine));
    PB_CHECK(pb_sampler_point(s, 0, rec.face, rec.quad, 0, 0.7, 0.2, DBL_MAX, DBL_MAX, a, &err) ==
             PB_OK);
    PB_CHECK(memcmp(a, coarse.texels, coarse.stride * sizeof(float)) == 0);
    const uint32_t n = 1u << rec.k;
    const double u = (3 + 0.5) / n, v = (n - 2 + 0.5) / n;
    PB_CHECK(pb_sampler_point(s, 0, rec.face, rec.quad, 0, u, v, tiny, tiny, a, &err) == PB_OK);
    PB_CHECK(memcmp(a, fine.texels + ((size_t)(n - 2) * fine.b + 3) * fine.stride,
                    fine.stride * sizeof(float)) == 0);
    free(coarse.texels);
    free(fine.texels);
    half_atlas_close(&h);
}

/* A width 2^-j reads level j (beyond K: level K) whether the rate comes
 * from the exponent of equal widths (sampler_point.c's width_levels) or
 * from the divisions (unequal widths, the smaller one deciding): a texel
 * centre of that level is its stored texel. */
PB_TEST(point_power_of_two_widths_read_their_level)
{
    half_atlas h;
    if (!half_atlas_open(&h))
        return;
    pb_sampler *s = h.s;
    const uint32_t ptex = 5;
    pb_sampler_quad rec;
    PB_CHECK(pb_sampler_get_quad(s, 0, ptex, &rec, NULL) == PB_OK);
    for (int j = 0; j <= rec.k + 2; j++) {
        const int level = j < rec.k ? j : rec.k;
        stored_block blk;
        PB_CHECK(read_block(h.out, h.root, ptex, 0, level, &blk));
        const uint32_t n = 1u << level, x = n / 3, y = n - 1 - n / 4;
        const double u = (x + 0.5) / n, v = (y + 0.5) / n, w = ldexp(1.0, -j);
        const double widths[3][2] = {{w, w}, {w, 2 * w}, {4 * w, w}};
        for (int k = 0; k < 3; k++) {
            float got[5];
            PB_CHECK(pb_sampler_point(s, 0, rec.face, rec.quad, 0, u, v, widths[k][0], widths[k][1],
                                      got, NULL) == PB_OK);
            PB_CHECK(memcmp(got, blk.texels + ((size_t)y * blk.b + x) * blk.stride,
                            blk.stride * sizeof(float)) == 0);
        }
        free(blk.texels);
    }
    half_atlas_close(&h);
}

/* Random point lookups take specialised paths for the common files (4
 * channels in manifest order, centres, power-of-two tiles held as float or
 * half) and fall back to the general one where a tile is not cached or a
 * footprint crosses tiles (sampler_point.c).  Through each tile type and a
 * cache too small to hold a tile (every in-place read fails), in a random
 * order of quads with runs of the same quad between: a texel centre at
 * width 2^-j is the stored texel; halfway between two centres of a row it
 * is their float lerp at 0.5; at widths 2^-j and 2^-(j+1) (unequal: the
 * divisions, the finer deciding) it is level j + 1's centre; at rate
 * 1.5 * 2^j, level j's centre blended at log2(1 / width) - j with level j + 1's
 * four texels around it, each pair at 0.5 (interp.h's order). */
static float lerp_half(float a, float b)
{
    return a + (b - a) * 0.5f;
}

static int specialised_point_ok(pb_sampler *s, const pb_sampler_quad *rec, const stored_block *lo,
                                const stored_block *hi, int j, uint32_t x, uint32_t y)
{
    const uint32_t n = 1u << j, c = lo->stride;
    const float *t = lo->texels + ((size_t)y * lo->b + x) * c;
    const double u = (x + 0.5) / n, v = (y + 0.5) / n, w = ldexp(1.0, -j);
    float got[5], want[5];
    int ok = pb_sampler_point(s, 0, rec->face, rec->quad, 0, u, v, w, w, got, NULL) == PB_OK &&
             memcmp(got, t, c * sizeof(float)) == 0;
    if (x + 1 < n) {
        ok &= pb_sampler_point(s, 0, rec->face, rec->quad, 0, (x + 1.0) / n, v, w, w, got, NULL) ==
              PB_OK;
        for (uint32_t k = 0; k < c; k++)
            want[k] = lerp_half(t[k], t[c + k]);
        ok &= memcmp(got, want, c * sizeof(float)) == 0;
    }
    if (!hi)
        return ok;
    const float *f00 = hi->texels + ((size_t)(2 * y) * hi->b + 2 * x) * c;
    const float *f01 = f00 + (size_t)hi->b * c;
    ok &= pb_sampler_point(s, 0, rec->face, rec->quad, 0, (2 * x + 1.5) / (2 * n),
                           (2 * y + 1.5) / (2 * n), w, w / 2, got, NULL) == PB_OK &&
          memcmp(got, f01 + c, c * sizeof(float)) == 0;
    const double rate = 1.5 * n;
    const float blend = (float)(log2(1.0 / (1.0 / rate)) - j); /* the rate of width 1 / rate */
    ok &= pb_sampler_point(s, 0, rec->face, rec->quad, 0, u, v, 1.0 / rate, 1.0 / rate, got,
                           NULL) == PB_OK;
    for (uint32_t k = 0; k < c; k++) {
        const float fine = lerp_half(lerp_half(f00[k], f01[k]), lerp_half(f00[c + k], f01[c + k]));
        want[k] = t[k] + (fine - t[k]) * blend;
    }
    return ok && memcmp(got, want, c * sizeof(float)) == 0;
}

/* On blocks within one tile (K = 4 and 6, every level), and with blocks
 * larger than the tiles (K = 8, the three finest levels: the kinds' WIDE
 * copies, whose levels 7 and 8 are placed from the lattice, across tile
 * borders too, and level 6 from the quad's record). */
static void check_specialised_paths(uint32_t front, int want_k, int finest_levels)
{
    half_atlas h;
    if (!half_atlas_open_sized(&h, front))
        return;
    int most_k = 0;
    for (size_t p = 0; p < pb_sampler_quad_count(h.s, 0); p++) {
        pb_sampler_quad rec;
        PB_CHECK(pb_sampler_get_quad(h.s, 0, p, &rec, NULL) == PB_OK);
        most_k = rec.k > most_k ? rec.k : most_k;
    }
    PB_CHECK(most_k == want_k);
    pb_sampler *samplers[3] = {h.s, open_sampler_with(h.out, 0, 0, 1), open_sampler(h.out, 1)};
    PB_CHECK(samplers[1] && samplers[2]);
    const size_t quads = pb_sampler_quad_count(h.s, 0);
    uint64_t x = 4711;
    for (int which = 0; which < 3 && samplers[1] && samplers[2]; which++) {
        int failures = 0;
        for (int i = 0; i < 96; i++) {
            x = x * 6364136223846793005ull + 1442695040888963407ull;
            const uint32_t ptex = (uint32_t)((x >> 33) % quads);
            pb_sampler_quad rec;
            PB_CHECK(pb_sampler_get_quad(h.s, 0, ptex, &rec, NULL) == PB_OK);
            if (rec.k < 0)
                continue;
            const int j = finest_levels && rec.k >= finest_levels
                              ? rec.k - (int)((x >> 20) % (uint64_t)finest_levels)
                              : (int)((x >> 20) % (uint64_t)(rec.k + 1));
            stored_block lo, hi;
            const int has_hi = j < rec.k;
            PB_CHECK(read_block(h.out, h.root, ptex, 0, j, &lo));
            PB_CHECK(!has_hi || read_block(h.out, h.root, ptex, 0, j + 1, &hi));
            const uint32_t n = 1u << j;
            const int runs = i % 4 == 0 ? 4 : 1; /* runs of the memo and its blocks between */
            for (int r = 0; r < runs; r++)
                failures +=
                    !specialised_point_ok(samplers[which], &rec, &lo, has_hi ? &hi : NULL, j,
                                          (uint32_t)(x >> 8) % n, (uint32_t)(x >> 14) % n);
            free(lo.texels);
            if (has_hi)
                free(hi.texels);
        }
        PB_CHECK(failures == 0);
    }
    pb_sampler_close(samplers[1]);
    pb_sampler_close(samplers[2]);
    half_atlas_close(&h);
}

PB_TEST(point_specialised_paths_read_stored_texels)
{
    check_specialised_paths(64, 6, 0);
}

PB_TEST(point_specialised_paths_blocks_wider_than_tiles)
{
    check_specialised_paths(256, 8, 3);
}

/* Each thread's memo is its own heap block, freed when the thread ends.
 * Waves of short-lived threads look up texel centres at a power-of-two
 * rate, quad by quad in grid order (the blocks in the memo from the third
 * lookup in a quad on) and in a random order (read in place), each
 * against the texel stored in the file; every other thread also opens a
 * sampler of its own on the same bake, alternates between the two, and
 * closes its own before it ends. */
enum { MEMO_J = 2, MEMO_QUADS = 16, MEMO_THREADS = 32, MEMO_WAVE = 4 };

typedef struct memo_job {
    pb_sampler *shared;
    const char *out;
    const stored_block *blocks; /* MEMO_QUADS, level MEMO_J */
    const pb_sampler_quad *recs;
    unsigned index;
    int failures;
} memo_job;

static int memo_lookup(pb_sampler *s, const memo_job *job, uint32_t ptex, uint32_t site)
{
    const uint32_t rate = 1u << MEMO_J;
    double u, v;
    pb_grid_point_uv(rate, PB_SAMPLE_CENTERS, site, &u, &v);
    float got[5];
    const stored_block *blk = &job->blocks[ptex];
    return pb_sampler_point(s, 0, job->recs[ptex].face, job->recs[ptex].quad, 0, u, v, 1.0 / rate,
                            1.0 / rate, got, NULL) == PB_OK &&
           memcmp(got, blk->texels + (size_t)site * blk->stride, blk->stride * sizeof(float)) == 0;
}

static void *memo_thread(void *arg)
{
    memo_job *job = arg;
    pb_sampler *own = job->index % 2 ? open_sampler_with(job->out, 0, 0, 0) : NULL;
    if (job->index % 2 && !own)
        job->failures++;
    const uint32_t sites = 1u << (2 * MEMO_J);
    uint64_t x = 977u + job->index;
    for (uint32_t k = 0; k < MEMO_QUADS; k++) {
        const uint32_t ptex = (k + job->index) % MEMO_QUADS;
        pb_sampler *s = own && k % 2 ? own : job->shared;
        for (uint32_t site = 0; site < sites; site++)
            job->failures += !memo_lookup(s, job, ptex, site);
        for (uint32_t i = 0; i < 8; i++) {
            x = x * 6364136223846793005ull + 1442695040888963407ull;
            job->failures +=
                !memo_lookup(i % 2 && own ? own : job->shared, job,
                             (uint32_t)(x >> 33) % MEMO_QUADS, (uint32_t)(x >> 20) % sites);
        }
    }
    if (own)
        pb_sampler_close(own);
    return NULL;
}

PB_TEST(point_memo_per_thread_lifetime)
{
    half_atlas h;
    if (!half_atlas_open(&h))
        return;
    pb_sampler *s = h.s;
    stored_block blocks[MEMO_QUADS];
    pb_sampler_quad recs[MEMO_QUADS];
    for (uint32_t p = 0; p < MEMO_QUADS; p++) {
        PB_CHECK(pb_sampler_get_quad(s, 0, p, &recs[p], NULL) == PB_OK);
        PB_CHECK(read_block(h.out, h.root, p, 0, MEMO_J, &blocks[p]));
    }
    int failures = 0;
    for (unsigned wave = 0; wave < MEMO_THREADS / MEMO_WAVE; wave++) {
        pthread_t tid[MEMO_WAVE];
        memo_job jobs[MEMO_WAVE];
        for (unsigned t = 0; t < MEMO_WAVE; t++) {
            jobs[t] = (memo_job){s, h.out, blocks, recs, wave * MEMO_WAVE + t, 0};
            PB_CHECK(pthread_create(&tid[t], NULL, memo_thread, &jobs[t]) == 0);
        }
        for (unsigned t = 0; t < MEMO_WAVE; t++) {
            pthread_join(tid[t], NULL);
            failures += jobs[t].failures;
        }
    }
    PB_CHECK(failures == 0);
    /* and the calling thread, after them all */
    memo_job here = {s, h.out, blocks, recs, 0, 0};
    memo_thread(&here);
    PB_CHECK(here.failures == 0);
    for (uint32_t p = 0; p < MEMO_QUADS; p++)
        free(blocks[p].texels);
    half_atlas_close(&h);
}

/* With one file allowed descriptors, reading quad 1 closes quad 0's file;
 * quad 0 then reopens it, unless the file was replaced meanwhile: then an
 * error naming it, never the new file's texels under the old file's
 * checks. */
static void check_replaced_while_closed(pb_texture_format format)
{
    const char *dir = pt_temp_dir();
    char out[600];
    pb_scene *scene = bake_grid(dir, PB_BAKE_LAYOUT_PERQUAD, PB_SAMPLE_CENTERS, format,
                                PB_TEXTURE_HALF, out, sizeof out);
    if (!scene)
        return;
    cJSON *root = bf_manifest(out);
    const char *file = quad_file_path(root, 0, 0);
    char path[1024], copy[1100];
    snprintf(path, sizeof path, "%s/%s", out, file);
    snprintf(copy, sizeof copy, "%s.copy", path);
    enum { RATE = 16, FLOATS = RATE * RATE * 4 };
    float first[FLOATS], again[FLOATS], other[FLOATS];
    pb_error err;
    pb_sampler_stats st;
    pb_sampler *s = open_sampler_with(out, 1, 1, 0); /* and no tile stays cached */
    PB_CHECK(s != NULL);
    if (!s)
        return;
    PB_CHECK(pb_sampler_grid(s, 0, 0, RATE, PB_SAMPLE_CENTERS, 0, first, &err) == PB_OK);
    PB_CHECK(pb_sampler_grid(s, 0, 1, RATE, PB_SAMPLE_CENTERS, 0, other, &err) == PB_OK);
    pb_sampler_get_stats(s, &st);
    PB_CHECK(st.files_open == 2 && st.files_with_descriptors == 1);
    uint64_t misses = st.misses;
    PB_CHECK(pb_sampler_grid(s, 0, 0, RATE, PB_SAMPLE_CENTERS, 0, again, &err) == PB_OK);
    PB_CHECK(memcmp(first, again, sizeof first) == 0); /* reopened */
    pb_sampler_get_stats(s, &st);
    PB_CHECK(st.misses > misses && st.files_with_descriptors == 1);
    PB_CHECK(pb_sampler_grid(s, 0, 1, RATE, PB_SAMPLE_CENTERS, 0, other, &err) == PB_OK);
    copy_file(path, copy); /* the same bytes, another file */
    PB_CHECK(rename(copy, path) == 0);
    PB_CHECK(pb_sampler_grid(s, 0, 0, RATE, PB_SAMPLE_CENTERS, 0, again, &err) == PB_ERR_IO);
    PB_CHECK_STR_CONTAINS(err.message, "the file changed since it was opened");
    PB_CHECK_STR_CONTAINS(err.file, file);
    pb_sampler_close(s);
    s = open_sampler(out, 0); /* a new sampler reads the file there now */
    PB_CHECK(s != NULL);
    if (s) {
        PB_CHECK(pb_sampler_grid(s, 0, 0, RATE, PB_SAMPLE_CENTERS, 0, again, &err) == PB_OK);
        PB_CHECK(memcmp(first, again, sizeof first) == 0);
        pb_sampler_close(s);
    }
    cJSON_Delete(root);
    pb_scene_destroy(scene);
}

PB_TEST(errors_file_replaced_while_closed_tiff)
{
    check_replaced_while_closed(PB_TEXTURE_TIFF);
}

PB_TEST(errors_file_replaced_while_closed_exr)
{
    check_replaced_while_closed(PB_TEXTURE_EXR);
}

int main(int argc, char **argv)
{
    (void)bf_check_values; /* the fixture's baker check, not needed here */
    return pb_test_main(argc, argv);
}
