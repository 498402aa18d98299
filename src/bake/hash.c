/* Input hashes of a bake: 64-bit FNV-1a over the exact bytes of whatever
 * determines a quad's baked values.  FNV-1a is a change detector, not a
 * cryptographic hash: it tells an incremental bake that an input changed,
 * it does not defend against someone forging inputs.  Numbers are hashed
 * through fixed-width little-endian encodings so the hash does not depend
 * on struct padding. */
#include "bake/bake_internal.h"

#include "core/checked.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FNV_PRIME 0x100000001b3ull

uint64_t pb_bake_hash_bytes(uint64_t hash, const void *bytes, size_t size)
{
    const unsigned char *p = bytes;
    for (size_t i = 0; i < size; i++) {
        hash ^= p[i];
        hash *= FNV_PRIME;
    }
    return hash;
}

uint64_t pb_bake_hash_u64(uint64_t hash, uint64_t value)
{
    unsigned char b[8];
    for (int i = 0; i < 8; i++)
        b[i] = (unsigned char)(value >> (8 * i));
    return pb_bake_hash_bytes(hash, b, 8);
}

uint64_t pb_bake_hash_double(uint64_t hash, double value)
{
    uint64_t bits;
    if (value == 0.0)
        value = 0.0; /* -0 and +0 give the same values downstream */
    memcpy(&bits, &value, sizeof bits);
    return pb_bake_hash_u64(hash, bits);
}

uint64_t pb_bake_hash_string(uint64_t hash, const char *text)
{
    size_t n = text ? strlen(text) : 0;
    hash = pb_bake_hash_u64(hash, n);
    return pb_bake_hash_bytes(hash, text ? text : "", n);
}

/* The scene options, the live shader's options, the sample mode and the
 * data type: what every variable's values depend on. */
static uint64_t hash_options(uint64_t h, const pb_scene *scene, pb_sample_mode sample,
                             pb_texture_data data)
{
    const pb_scene_options *o = &scene->options;
    h = pb_bake_hash_double(h, o->feather_start_deg);
    h = pb_bake_hash_double(h, o->feather_end_deg);
    h = pb_bake_hash_double(h, o->occlusion_bias);
    h = pb_bake_hash_u64(h, o->occlusion_filter);
    h = pb_bake_hash_u64(h, (uint64_t)o->composite);
    h = pb_bake_hash_u64(h, 2u); /* the live shader's depth supersampling (its default) */
    h = pb_bake_hash_u64(h, (uint64_t)sample);
    return pb_bake_hash_u64(h, (uint64_t)data);
}

uint64_t pb_bake_hash_settings(const pb_scene *scene, pb_sample_mode sample, pb_texture_data data)
{
    uint64_t h = pb_bake_hash_string(PB_BAKE_HASH_INIT, "paintbake_bake settings 1");
    h = hash_options(h, scene, sample, data);
    h = pb_bake_hash_u64(h, scene->variable_count);
    for (size_t v = 0; v < scene->variable_count; v++) {
        const pb_scene_variable *var = &scene->variables[v];
        h = pb_bake_hash_string(h, var->name);
        h = pb_bake_hash_u64(h, var->channels);
        for (uint32_t c = 0; c < var->channels; c++)
            h = pb_bake_hash_double(h, var->default_value[c]);
        h = pb_bake_hash_u64(h, (uint64_t)var->colorspace);
    }
    return h;
}

uint64_t pb_bake_hash_quad_settings(const pb_scene *scene, pb_sample_mode sample,
                                    pb_texture_data data)
{
    uint64_t h = pb_bake_hash_string(PB_BAKE_HASH_INIT, "paintbake_bake quad settings 2");
    return hash_options(h, scene, sample, data);
}

static uint64_t hash_u32_array(uint64_t h, const uint32_t *a, size_t n)
{
    h = pb_bake_hash_u64(h, n);
    for (size_t i = 0; i < n; i++)
        h = pb_bake_hash_u64(h, a[i]);
    return h;
}

static uint64_t hash_float_array(uint64_t h, const float *a, size_t n)
{
    h = pb_bake_hash_u64(h, n);
    for (size_t i = 0; i < n; i++)
        h = pb_bake_hash_double(h, (double)a[i]);
    return h;
}

uint64_t pb_bake_hash_mesh(const pb_subdiv *subdiv)
{
    const pb_mesh *m = pb_subdiv_mesh(subdiv);
    uint64_t h = PB_BAKE_HASH_INIT;
    h = pb_bake_hash_string(h, "mesh");
    h = pb_bake_hash_u64(h, m->vertex_count);
    for (size_t i = 0; i < m->vertex_count * 3; i++)
        h = pb_bake_hash_double(h, m->positions[i]);
    h = hash_u32_array(h, m->face_offsets, m->face_count + 1);
    h = hash_u32_array(h, m->face_vertices, m->face_offsets[m->face_count]);
    h = hash_u32_array(h, m->crease_vertices, m->crease_count * 2);
    h = hash_float_array(h, m->crease_sharpness, m->crease_count);
    h = hash_u32_array(h, m->corner_vertices, m->corner_count);
    h = hash_float_array(h, m->corner_sharpness, m->corner_count);
    h = hash_u32_array(h, m->hole_faces, m->hole_count);
    h = pb_bake_hash_u64(h, (uint64_t)m->settings.boundary);
    h = pb_bake_hash_u64(h, (uint64_t)m->settings.crease_method);
    h = pb_bake_hash_u64(h, (uint64_t)m->settings.triangles);
    return h;
}

uint64_t pb_bake_hash_image(const pb_image *image)
{
    if (!image)
        return 0;
    uint64_t h = PB_BAKE_HASH_INIT;
    h = pb_bake_hash_u64(h, image->width);
    h = pb_bake_hash_u64(h, image->height);
    h = pb_bake_hash_u64(h, image->channels);
    /* the loaded floats (after sRGB linearisation): what the shader reads */
    return pb_bake_hash_bytes(
        h, image->pixels, (size_t)image->width * image->height * image->channels * sizeof(float));
}

static uint64_t hash_pose_positions(uint64_t h, const pb_scene_pose *pose)
{
    const pb_mesh *m = pb_subdiv_mesh(pose->subdiv);
    const double *pos = pb_subdiv_positions(pose->subdiv);
    for (size_t i = 0; i < m->vertex_count * 3; i++)
        h = pb_bake_hash_double(h, pos[i]);
    return h;
}

/* The camera and the image size of a view. */
static uint64_t hash_camera(uint64_t h, const pb_scene_view *view)
{
    const pb_camera *c = &view->camera;
    h = pb_bake_hash_u64(h, (uint64_t)c->projection);
    for (int i = 0; i < 16; i++)
        h = pb_bake_hash_double(h, c->world_to_camera[i]);
    h = pb_bake_hash_double(h, c->projection == PB_PROJECTION_PERSPECTIVE ? c->fov_y_deg
                                                                          : c->ortho_height);
    /* Production intrinsics join the hash only when given, so a
     * field-of-view camera hashes as it always did. */
    const pb_camera_lens *l = &c->lens;
    if (l->model != PB_LENS_FIELD_OF_VIEW || l->near_clip != 0.0 || l->far_clip != 0.0) {
        const double lens[9] = {l->focal_length_mm,
                                l->horizontal_aperture_mm,
                                l->vertical_aperture_mm,
                                l->horizontal_aperture_offset_mm,
                                l->vertical_aperture_offset_mm,
                                l->ortho_width,
                                l->ortho_height,
                                l->near_clip,
                                l->far_clip};
        h = pb_bake_hash_u64(h, (uint64_t)l->model << 8 | (uint64_t)l->film_fit);
        for (int i = 0; i < 9; i++)
            h = pb_bake_hash_double(h, lens[i]);
    }
    h = pb_bake_hash_u64(h, view->width);
    h = pb_bake_hash_u64(h, view->height);
    return h;
}

/* The pose's positions, the camera and the image size of a pair, and the
 * other subdivs its depth map holds (`occluders`, 0 for none: then the
 * hash is the one of a single-subdiv scene). */
static uint64_t hash_pose_camera(uint64_t h, const pb_scene_pose *pose, const pb_scene_view *view,
                                 uint64_t occluders)
{
    h = hash_camera(hash_pose_positions(h, pose), view);
    return occluders ? pb_bake_hash_u64(h, occluders) : h;
}

pb_result pb_bake_hash_asset_geometry(const pb_scene *scene, uint64_t **out, size_t **members,
                                      pb_error *err)
{
    const size_t A = scene->asset_view_count, S = scene->subdiv_count;
    uint64_t *mesh = pb_calloc_array(S ? S : 1, sizeof *mesh);
    *out = pb_calloc_array(A ? A : 1, sizeof **out);
    *members = pb_calloc_array(A ? A : 1, sizeof **members);
    if (!mesh || !*out || !*members) {
        free(mesh);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory");
    }
    for (size_t s = 0; s < S; s++)
        mesh[s] = pb_bake_hash_mesh(scene->subdivs[s].subdiv);
    for (size_t a = 0; a < A; a++) {
        const pb_scene_asset_view *av = &scene->asset_views[a];
        uint64_t h = pb_bake_hash_string(PB_BAKE_HASH_INIT, "asset geometry");
        for (size_t s = 0; s < S; s++) {
            const size_t p = av->pose_of_subdiv[s];
            if (p == SIZE_MAX)
                continue;
            h = pb_bake_hash_u64(h, s);
            h = pb_bake_hash_u64(h, mesh[s]);
            h = hash_pose_positions(h, &scene->subdivs[s].poses[p]);
            (*members)[a]++;
        }
        (*out)[a] = h;
    }
    free(mesh);
    return PB_OK;
}

uint64_t pb_bake_hash_depth_inputs(const pb_scene *scene, size_t asset, uint64_t asset_geometry)
{
    uint64_t h = pb_bake_hash_string(PB_BAKE_HASH_INIT, "depth map");
    h = hash_camera(h, scene->asset_views[asset].view);
    return pb_bake_hash_u64(h, asset_geometry);
}

size_t pb_bake_asset_view_of(const pb_scene *scene, size_t subdiv, size_t pose, size_t view)
{
    for (size_t a = 0; a < scene->asset_view_count; a++)
        if (scene->asset_views[a].pose_of_subdiv[subdiv] == pose &&
            scene->asset_views[a].view_of_subdiv[subdiv] == view)
            return a;
    return SIZE_MAX;
}

uint64_t pb_bake_hash_pair_view(const pb_scene_pose *pose, const pb_scene_view *view,
                                uint64_t occluders)
{
    uint64_t h = pb_bake_hash_string(PB_BAKE_HASH_INIT, "pair view");
    return hash_pose_camera(h, pose, view, occluders);
}

uint64_t pb_bake_hash_pair(const pb_scene_pose *pose, const pb_scene_view *view,
                           size_t variable_count, const uint64_t *image_hashes, uint64_t occluders)
{
    uint64_t h = PB_BAKE_HASH_INIT;
    h = pb_bake_hash_string(h, "pair");
    h = hash_pose_camera(h, pose, view, occluders);
    for (size_t v = 0; v < variable_count; v++) {
        h = pb_bake_hash_u64(h, image_hashes[v]);
        h = pb_bake_hash_u64(h, view->paint_has_alpha ? view->paint_has_alpha[v] : 0);
    }
    return h;
}

uint64_t pb_bake_hash_quad(uint64_t settings_hash, uint64_t mesh_hash, uint32_t k, uint32_t ptex,
                           uint64_t seen_hash)
{
    uint64_t h = pb_bake_hash_u64(settings_hash, mesh_hash);
    h = pb_bake_hash_u64(h, k);
    h = pb_bake_hash_u64(h, ptex);
    return pb_bake_hash_u64(h, seen_hash);
}

void pb_bake_hash_hex(uint64_t hash, char out[17])
{
    snprintf(out, 17, "%016llx", (unsigned long long)hash);
}

uint64_t pb_bake_hash_pair_geometry(const pb_scene_pose *pose, const pb_scene_view *view,
                                    size_t variable_count, uint64_t occluders)
{
    uint64_t h = PB_BAKE_HASH_INIT;
    h = pb_bake_hash_string(h, "pair geometry");
    h = hash_pose_camera(h, pose, view, occluders);
    for (size_t v = 0; v < variable_count; v++) {
        const pb_image *img = view->paint ? view->paint[v] : NULL;
        h = pb_bake_hash_u64(h, img ? 1u : 0u);
        h = pb_bake_hash_u64(h, img ? img->width : 0u);
        h = pb_bake_hash_u64(h, img ? img->height : 0u);
        h = pb_bake_hash_u64(h, img ? img->channels : 0u);
        h = pb_bake_hash_u64(h, view->paint_has_alpha ? view->paint_has_alpha[v] : 0);
    }
    return h;
}

/* pb_bake_hash_bytes of four byte runs of `size` bytes, `stride` apart,
 * each continuing its own hash: the same values as four calls, whose
 * multiply chains, one byte after another, now overlap. */
static void hash_bytes4(uint64_t *hash, const unsigned char *bytes, size_t stride, size_t size)
{
    uint64_t h0 = hash[0], h1 = hash[1], h2 = hash[2], h3 = hash[3];
    const unsigned char *p0 = bytes, *p1 = bytes + stride, *p2 = bytes + 2 * stride,
                        *p3 = bytes + 3 * stride;
    for (size_t i = 0; i < size; i++) {
        h0 = (h0 ^ p0[i]) * FNV_PRIME;
        h1 = (h1 ^ p1[i]) * FNV_PRIME;
        h2 = (h2 ^ p2[i]) * FNV_PRIME;
        h3 = (h3 ^ p3[i]) * FNV_PRIME;
    }
    hash[0] = h0;
    hash[1] = h1;
    hash[2] = h2;
    hash[3] = h3;
}

/* Each tile's hash runs over its rows in order, so a row of tiles is hashed
 * row of pixels by row of pixels, four tiles side by side at a time. */
void pb_bake_hash_tiles(const pb_image *image, uint32_t tile, uint64_t *out)
{
    const uint32_t cols = (image->width + tile - 1) / tile,
                   rows = (image->height + tile - 1) / tile;
    const size_t px = (size_t)image->channels * sizeof(float);
    const size_t run = tile * px; /* the bytes of a full tile's row */
    const uint32_t full = image->width / tile;
    for (uint32_t ty = 0; ty < rows; ty++) {
        uint64_t *hash = out + (size_t)ty * cols;
        for (uint32_t tx = 0; tx < cols; tx++)
            hash[tx] = PB_BAKE_HASH_INIT;
        const uint32_t y0 = ty * tile;
        const uint32_t h = image->height - y0 < tile ? image->height - y0 : tile;
        for (uint32_t y = y0; y < y0 + h; y++) {
            const unsigned char *row =
                (const unsigned char *)(image->pixels + (size_t)y * image->width * image->channels);
            uint32_t tx = 0;
            for (; tx + 4 <= full; tx += 4)
                hash_bytes4(hash + tx, row + tx * run, run, run);
            for (; tx < cols; tx++) {
                const uint32_t x0 = tx * tile;
                const uint32_t w = image->width - x0 < tile ? image->width - x0 : tile;
                hash[tx] = pb_bake_hash_bytes(hash[tx], row + x0 * px, w * px);
            }
        }
    }
}
