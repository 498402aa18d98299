/* `paintbake views`: render every view of every pose, grey-shaded, as the
 * PNG images painters paint over.
 *
 * Each view is rendered with the micropolygon rasteriser (paintbake/raster.h) at
 * twice the view's resolution in each direction and box-filtered down to
 * it, so silhouettes are antialiased.  Shading is a headlight: ambient plus
 * Lambert with the light at the camera, so what faces the camera is bright
 * and the shading itself shows which regions will feather off.  Back-facing
 * surface (seen through holes or on open meshes) is drawn darker.  Output is
 * gray + alpha (alpha = the surface's pixel coverage), 8-bit, sRGB-encoded.
 *
 * The scene is read without its paint images (they may not exist yet); if
 * that fails because a view takes its size from its images, it is read
 * again with them.
 */
#define _POSIX_C_SOURCE 200809L
#include "cli_util.h"
#include "commands.h"
#include "info_mesh.h"

#include <paintbake/raster.h>

#include <paintbake/image.h>
#include <paintbake/paintbake.h>
#include <paintbake/scene.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define VIEWS_SUPERSAMPLE 2u

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake views SCENE.json -o DIR [--strict]\n"
            "\n"
            "Renders every view of every pose of every subdiv in the scene, grey-shaded\n"
            "(ambient + Lambert, lit from the camera) at the view's resolution, and writes\n"
            "DIR/<subdiv>/<pose>/<view>.png (8-bit gray + alpha, sRGB): the images painters\n"
            "paint over.  DIR and the folders in it are created as needed (DIR's parent must\n"
            "exist, as for every command); existing files are replaced.\n"
            "\n"
            "options:\n"
            "  -o, --output DIR   the output directory (required)\n"
            "  --strict           a view that sees no quad of any subdiv is an error\n"
            "                     (exit 1, nothing written), not a warning\n"
            "%s"
            "  -h, --help         print this help and exit\n"
            "\n"
            "Exit status: 0 on success, 1 when the scene cannot be read or an image cannot\n"
            "be written, 2 on a usage error.\n",
            CLI_PAINT_MEMORY_HELP("                     "));
}

static int make_dir(const char *path, pb_error *err)
{
    if (mkdir(path, 0777) == 0 || errno == EEXIST) {
        struct stat st;
        if (stat(path, &st) == 0 && S_ISDIR(st.st_mode))
            return 1;
        pb_error_set(err, PB_ERR_IO, path, 0, "exists and is not a directory");
        return 0;
    }
    pb_error_set(err, PB_ERR_IO, path, 0, "cannot create directory: %s", strerror(errno));
    return 0;
}

typedef struct shade_ctx {
    const pb_camera *camera;
} shade_ctx;

static void headlight(void *user, size_t count, const pb_grid *grid, float *out)
{
    const shade_ctx *ctx = user;
    for (size_t k = 0; k < count; k++) {
        double dir[3];
        pb_camera_direction_to_eye(ctx->camera, grid->P + 3 * k, dir);
        const double *n = grid->N + 3 * k;
        double c = n[0] * dir[0] + n[1] * dir[1] + n[2] * dir[2];
        out[k] = (float)(c >= 0.0 ? 0.12 + 0.88 * c : 0.05 + 0.25 * -c);
    }
}

static pb_result render_view(const pb_scene_pose *pose, const pb_scene_view *view, const char *path,
                             pb_error *err)
{
    const uint32_t s = VIEWS_SUPERSAMPLE;
    const uint32_t W = view->width * s, H = view->height * s;
    float *depth = malloc((size_t)W * H * sizeof(float));
    float *shade = malloc((size_t)W * H * sizeof(float));
    pb_image *image = NULL;
    pb_result r = PB_OK;
    if (!depth || !shade)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    if (r == PB_OK)
        r = pb_image_create(view->width, view->height, 2, &image, err);
    if (r == PB_OK) {
        pb_raster_target target = {
            W, H, depth, shade, 1, view->camera.projection == PB_PROJECTION_PERSPECTIVE, 0.0};
        const float background = 0.0f;
        pb_raster_clear(&target, &background);
        shade_ctx ctx = {&view->camera};
        pb_raster_options options;
        memset(&options, 0, sizeof options);
        options.mp_size = 1.0;
        options.shade = headlight;
        options.shade_user = &ctx;
        r = pb_raster_subdiv(pose->subdiv, &view->camera, &target, &options, err);
    }
    if (r == PB_OK) {
        for (uint32_t j = 0; j < view->height; j++)
            for (uint32_t i = 0; i < view->width; i++) {
                double sum = 0.0;
                unsigned covered = 0;
                for (uint32_t b = 0; b < s; b++)
                    for (uint32_t a = 0; a < s; a++) {
                        size_t p = (size_t)(j * s + b) * W + (i * s + a);
                        if (isfinite(depth[p])) {
                            sum += shade[p];
                            covered++;
                        }
                    }
                float *px = image->pixels + ((size_t)j * view->width + i) * 2;
                px[0] = covered ? (float)(sum / covered) : 0.0f;
                px[1] = (float)covered / (float)(s * s);
            }
        r = pb_image_write_png(path, image, 8, 1, err);
    }
    pb_image_destroy(image);
    free(depth);
    free(shade);
    return r;
}

int cmd_views(int argc, char **argv)
{
    const char *scene_path = NULL, *dir = NULL;
    int strict = 0;
    cli_args args;
    cli_args_init(&args, "views", argc, argv);
    while (cli_args_next(&args)) {
        const char *value = NULL;
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : CLI_EXIT_OK;
        } else if (cli_args_value(&args, "--output", &value) ||
                   cli_args_value(&args, "-o", &value)) {
            if (value && value[0] == '\0')
                cli_usage_error(&args, "--output: empty directory name");
            dir = value;
        } else if (cli_args_flag(&args, "--strict")) {
            strict = 1;
        } else if (cli_args_paint_memory(&args, NULL)) {
            /* the budget of the scene read: cli_library.c */
        } else if (cli_args_positional(&args, "scene", &scene_path)) {
            /* taken, or a second one refused */
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }
    if (!scene_path)
        return cli_usage_error(&args, "no scene given (usage: paintbake views SCENE.json -o DIR)");
    if (!dir)
        return cli_usage_error(&args, "-o DIR is required");

    pb_error err, full_err;
    pb_error_clear(&err);
    pb_scene *scene = NULL;
    if (cli_read_scene(scene_path, PB_SCENE_READ_NO_IMAGES, &scene, &err) != PB_OK &&
        cli_read_scene(scene_path, 0, &scene, &full_err) != PB_OK)
        return cli_report_error(&err);

    int exit_code = CLI_EXIT_OK;
    char path[4096];
    if (cli_warn_blind_views(scene_path, scene, strict) && strict) {
        exit_code = CLI_EXIT_FAILURE; /* nothing written */
        goto done;
    }
    if (!make_dir(dir, &err)) {
        exit_code = cli_report_error(&err);
        goto done;
    }
    for (size_t s = 0; s < scene->subdiv_count; s++) {
        const pb_scene_subdiv *sd = &scene->subdivs[s];
        snprintf(path, sizeof path, "%s/%s", dir, sd->name);
        if (!make_dir(path, &err)) {
            exit_code = cli_report_error(&err);
            goto done;
        }
        for (size_t p = 0; p < sd->pose_count; p++) {
            const pb_scene_pose *pose = &sd->poses[p];
            snprintf(path, sizeof path, "%s/%s/%s", dir, sd->name, pose->name);
            if (!make_dir(path, &err)) {
                exit_code = cli_report_error(&err);
                goto done;
            }
            for (size_t v = 0; v < pose->view_count; v++) {
                const pb_scene_view *view = &pose->views[v];
                int n = snprintf(path, sizeof path, "%s/%s/%s/%s.png", dir, sd->name, pose->name,
                                 view->name);
                if (n < 0 || (size_t)n >= sizeof path) {
                    pb_error_set(&err, PB_ERR_LIMIT, NULL, 0, "output path too long");
                    exit_code = cli_report_error(&err);
                    goto done;
                }
                if (render_view(pose, view, path, &err) != PB_OK) {
                    if (err.file[0] == '\0')
                        snprintf(err.file, sizeof err.file, "%.*s", (int)sizeof err.file - 1, path);
                    exit_code = cli_report_error(&err);
                    goto done;
                }
                printf("%s\n", path);
            }
        }
    }
done:
    pb_scene_destroy(scene);
    return exit_code;
}
