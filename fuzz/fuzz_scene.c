/* Fuzz target: the JSON scene reader.
 *
 * pb_scene_read() takes a path and resolves the files a scene names against
 * the scene's directory, so on first use the harness writes a small world
 * into its scratch directory: control meshes (quad.obj, a 2x2 grid of quads;
 * pose.obj, the same topology moved; tri.obj, another topology) and paint
 * images of every format and channel count the reader handles (rgb.png,
 * rgba.png, gray.png 4x4; ks.exr, ks.tif 4x4; wide.png 8x4).  Each input is
 * written as scene.json beside them and read twice: without images (as
 * `paintbake views` reads it) and with them, so mutations reach the mesh,
 * pose-topology, image-size and channel checks as well as the JSON ones.
 * Mesh limits are small so a scene naming a mesh cannot be slow; an
 * accepted scene's lookups by name are exercised too.  The seed corpus
 * (fuzz/corpus/fuzz_scene/) uses exactly these file names. */
#include "fuzz_target.h"

#include <paintbake/image.h>
#include <paintbake/scene.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char quad_obj[] = "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\n"
                               "v 0 2 0\nv 1 2 0\nv 2 2 0\n"
                               "f 1 2 5 4\nf 2 3 6 5\nf 4 5 8 7\nf 5 6 9 8\n";
static const char pose_obj[] = "v 0 0 0.5\nv 1 0 0\nv 2 0 0.5\nv 0 1 0\nv 1 1 1\nv 2 1 0\n"
                               "v 0 2 0.5\nv 1 2 0\nv 2 2 0.5\n"
                               "f 1 2 5 4\nf 2 3 6 5\nf 4 5 8 7\nf 5 6 9 8\n";
static const char tri_obj[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

static void write_image(const char *name, uint32_t w, uint32_t h, uint32_t channels, int kind)
{
    pb_image *img = NULL;
    pb_error err;
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", pb_fuzz_dir(), name);
    if (pb_image_create(w, h, channels, &img, &err) != PB_OK)
        abort();
    for (size_t i = 0; i < (size_t)w * h * channels; i++)
        img->pixels[i] = (float)((i * 37) % 101) / 100.0f;
    pb_result r = kind == 0   ? pb_image_write_png(path, img, 8, 0, &err)
                  : kind == 1 ? pb_image_write_exr(path, img, 1, &err)
                              : pb_image_write_tiff(path, img, 16, 0, &err);
    pb_image_destroy(img);
    if (r != PB_OK) {
        fprintf(stderr, "fuzz_scene: cannot write %s: %s\n", path, err.message);
        abort();
    }
}

static void setup(void)
{
    static int done;
    if (done)
        return;
    done = 1;
    pb_fuzz_write("quad.obj", (const uint8_t *)quad_obj, sizeof quad_obj - 1);
    pb_fuzz_write("pose.obj", (const uint8_t *)pose_obj, sizeof pose_obj - 1);
    pb_fuzz_write("tri.obj", (const uint8_t *)tri_obj, sizeof tri_obj - 1);
    write_image("rgb.png", 4, 4, 3, 0);
    write_image("rgba.png", 4, 4, 4, 0);
    write_image("gray.png", 4, 4, 1, 0);
    write_image("wide.png", 8, 4, 3, 0);
    write_image("ks.exr", 4, 4, 1, 1);
    write_image("ks.tif", 4, 4, 1, 2);
}

static void read_scene(const char *path, uint32_t flags)
{
    pb_scene_read_options options = {0};
    options.flags = flags;
    options.max_file_bytes = 1u << 20;
    options.mesh.limits.max_vertices = 1024;
    options.mesh.limits.max_faces = 1024;
    options.mesh.limits.max_face_vertices = 4096;
    pb_scene *scene = NULL;
    pb_error err;
    pb_result r = pb_scene_read(path, &options, &scene, &err);
    pb_fuzz_note(flags ? "scene (no images)" : "scene", r, &err);
    if (r != PB_OK) {
        if (scene)
            abort(); /* the contract: *out_scene is NULL on failure */
        return;
    }
    if (scene->variable_count < 1 || scene->subdiv_count < 1)
        abort();
    size_t index;
    for (size_t v = 0; v < scene->variable_count; v++)
        if (pb_scene_find_variable(scene, scene->variables[v].name, &index, &err) != PB_OK ||
            index != v)
            abort();
    for (size_t s = 0; s < scene->subdiv_count; s++) {
        if (pb_scene_find_subdiv(scene, scene->subdivs[s].name, &index, &err) != PB_OK ||
            index != s)
            abort();
        (void)pb_scene_view_pair_count(scene, s);
    }
    if (pb_scene_find_variable(scene, "no such variable", &index, &err) == PB_OK)
        abort();
    pb_scene_destroy(scene);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    setup();
    char path[1024];
    snprintf(path, sizeof path, "%s", pb_fuzz_write("scene.json", data, size));
    read_scene(path, PB_SCENE_READ_NO_IMAGES);
    read_scene(path, 0);
    return 0;
}
