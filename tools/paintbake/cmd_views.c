/* `paintbake views`: render every view of the asset, grey-shaded, as the
 * PNG images painters paint over (the rendering: views_render.c).
 *
 * One image per view of the asset (pose and view name) shows every subdiv
 * of the pose together, as the view's paint will land on them: what is in
 * front hides what is behind, and an occluder is drawn flat grey.  With
 * --object-id an id image beside it says which subdiv each pixel shows (a
 * painter's mask per object), and a JSON legend maps the ids to the
 * subdivs' names; the ids are the subdivs' scene order + 1, the same in
 * every view, so a script can read them once.  --per-subdiv keeps the
 * layout of earlier versions, one image per subdiv and view of that subdiv
 * alone, for pipelines that read it.
 *
 * The scene is read without its paint images (they may not exist yet); if
 * that fails because a view takes its size from its images, it is read
 * again with them.  A view that sees nothing is reported before anything
 * is written (view_check.c).
 */
#define _POSIX_C_SOURCE 200809L
#include "cli_util.h"
#include "commands.h"
#include "view_check.h"
#include "views_render.h"

#include <paintbake/image.h>
#include <paintbake/paintbake.h>
#include <paintbake/scene.h>
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static void print_help(FILE *out)
{
    fprintf(
        out,
        "usage: paintbake views SCENE.json -o DIR [--object-id] [--per-subdiv] [--strict]\n"
        "\n"
        "Renders every view of the asset (each view of each pose) with every subdiv of\n"
        "the pose in it, grey-shaded (ambient + Lambert, lit from the camera; occluder_only\n"
        "subdivs flat grey) at the view's resolution, and writes\n"
        "  DIR/<pose>/<view>.png          8-bit gray + alpha, sRGB: the image painters\n"
        "                                 paint over\n"
        "With --object-id, beside it:\n"
        "  DIR/<pose>/<view>.id.png       16-bit gray: per pixel the id of the subdiv it\n"
        "                                 shows (the subdiv's index in the scene + 1), 0\n"
        "                                 where no subdiv is\n"
        "  DIR/<pose>/<view>.id.json      the legend: {\"image\", \"pose\", \"view\",\n"
        "                                 \"background\": 0, \"objects\": [{\"id\", \"subdiv\",\n"
        "                                 \"occluder_only\"}]}\n"
        "DIR and the folders in it are created as needed (DIR's parent must exist, as\n"
        "for every command); existing files are replaced.\n"
        "\n"
        "options:\n"
        "  -o, --output DIR   the output directory (required)\n"
        "  --object-id        also write the id image and its legend\n"
        "  --per-subdiv       instead, one image per subdiv and view, of that subdiv alone:\n"
        "                     DIR/<subdiv>/<pose>/<view>.png (the layout before version 2\n"
        "                     scenes; not with --object-id)\n"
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

/* printf into path; PB_ERR_LIMIT when it does not fit. */
static pb_result format_path(char *path, size_t size, pb_error *err, const char *format, ...)
    __attribute__((format(printf, 4, 5)));
static pb_result format_path(char *path, size_t size, pb_error *err, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    int n = vsnprintf(path, size, format, ap);
    va_end(ap);
    if (n < 0 || (size_t)n >= size)
        return pb_error_set(err, PB_ERR_LIMIT, NULL, 0, "output path too long");
    return PB_OK;
}

static void json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (const unsigned char *c = (const unsigned char *)s; *c; c++) {
        if (*c == '"' || *c == '\\')
            fprintf(f, "\\%c", *c);
        else if (*c < 0x20)
            fprintf(f, "\\u%04x", *c);
        else
            fputc(*c, f);
    }
    fputc('"', f);
}

/* The legend of one id image: every subdiv of the pose with its id. */
static pb_result write_legend(const char *path, const char *image_name, const pb_scene *scene,
                              const pb_scene_asset_view *av, pb_error *err)
{
    pb_output_file *file = NULL;
    FILE *f = NULL;
    pb_result r = pb_output_file_open(path, &file, &f, err);
    if (r != PB_OK)
        return r;
    fprintf(f, "{\"image\": ");
    json_string(f, image_name);
    fprintf(f, ", \"pose\": ");
    json_string(f, av->pose_name);
    fprintf(f, ", \"view\": ");
    json_string(f, av->view_name);
    fprintf(f, ", \"background\": 0,\n \"objects\": [");
    int first = 1;
    for (size_t s = 0; s < scene->subdiv_count; s++) {
        if (av->pose_of_subdiv[s] == SIZE_MAX)
            continue;
        fprintf(f, "%s\n  {\"id\": %zu, \"subdiv\": ", first ? "" : ",", s + 1);
        json_string(f, scene->subdivs[s].name);
        fprintf(f, ", \"occluder_only\": %s}", scene->subdivs[s].occluder_only ? "true" : "false");
        first = 0;
    }
    fprintf(f, "]}\n");
    return pb_output_file_close(file, PB_OK, err);
}

/* Writes `image` as an 8-bit sRGB PNG at path, naming the file in an error
 * that has none. */
static pb_result write_png(const char *path, const pb_image *image, int bits, int srgb,
                           pb_error *err)
{
    pb_result r = pb_image_write_png(path, image, bits, srgb, err);
    if (r != PB_OK && err->file[0] == '\0')
        snprintf(err->file, sizeof err->file, "%.*s", (int)sizeof err->file - 1, path);
    return r;
}

/* DIR/<pose>/<view>.png (and its id image and legend) for every view of
 * the asset. */
static pb_result write_asset_views(const pb_scene *scene, const char *dir, int object_id,
                                   pb_error *err)
{
    char path[4096], name[1024];
    cli_views_object *objects = calloc(scene->subdiv_count, sizeof *objects);
    if (!objects)
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    pb_result r = PB_OK;
    for (size_t a = 0; r == PB_OK && a < scene->asset_view_count; a++) {
        const pb_scene_asset_view *av = &scene->asset_views[a];
        size_t count = 0;
        for (size_t s = 0; s < scene->subdiv_count; s++)
            if (av->pose_of_subdiv[s] != SIZE_MAX)
                objects[count++] =
                    (cli_views_object){scene->subdivs[s].poses[av->pose_of_subdiv[s]].subdiv,
                                       (uint32_t)(s + 1), scene->subdivs[s].occluder_only};
        pb_image *image = NULL, *ids = NULL;
        r = format_path(path, sizeof path, err, "%s/%s", dir, av->pose_name);
        if (r == PB_OK && !make_dir(path, err))
            r = PB_ERR_IO;
        if (r == PB_OK)
            r = cli_views_render(av->view, objects, count, &image, object_id ? &ids : NULL, err);
        if (r == PB_OK)
            r = format_path(path, sizeof path, err, "%s/%s/%s.png", dir, av->pose_name,
                            av->view_name);
        if (r == PB_OK && (r = write_png(path, image, 8, 1, err)) == PB_OK)
            printf("%s\n", path);
        if (r == PB_OK && object_id) {
            r = format_path(name, sizeof name, err, "%s.id.png", av->view_name);
            if (r == PB_OK)
                r = format_path(path, sizeof path, err, "%s/%s/%s", dir, av->pose_name, name);
            if (r == PB_OK && (r = write_png(path, ids, 16, 0, err)) == PB_OK)
                printf("%s\n", path);
            if (r == PB_OK)
                r = format_path(path, sizeof path, err, "%s/%s/%s.id.json", dir, av->pose_name,
                                av->view_name);
            if (r == PB_OK && (r = write_legend(path, name, scene, av, err)) == PB_OK)
                printf("%s\n", path);
        }
        pb_image_destroy(image);
        pb_image_destroy(ids);
    }
    free(objects);
    return r;
}

/* DIR/<subdiv>/<pose>/<view>.png, each subdiv alone (--per-subdiv). */
static pb_result write_subdiv_views(const pb_scene *scene, const char *dir, pb_error *err)
{
    char path[4096];
    pb_result r = PB_OK;
    for (size_t s = 0; r == PB_OK && s < scene->subdiv_count; s++) {
        const pb_scene_subdiv *sd = &scene->subdivs[s];
        r = format_path(path, sizeof path, err, "%s/%s", dir, sd->name);
        if (r == PB_OK && !make_dir(path, err))
            r = PB_ERR_IO;
        for (size_t p = 0; r == PB_OK && p < sd->pose_count; p++) {
            const pb_scene_pose *pose = &sd->poses[p];
            r = format_path(path, sizeof path, err, "%s/%s/%s", dir, sd->name, pose->name);
            if (r == PB_OK && !make_dir(path, err))
                r = PB_ERR_IO;
            const cli_views_object object = {pose->subdiv, (uint32_t)(s + 1), 0};
            for (size_t v = 0; r == PB_OK && v < pose->view_count; v++) {
                const pb_scene_view *view = &pose->views[v];
                pb_image *image = NULL;
                r = format_path(path, sizeof path, err, "%s/%s/%s/%s.png", dir, sd->name,
                                pose->name, view->name);
                if (r == PB_OK)
                    r = cli_views_render(view, &object, 1, &image, NULL, err);
                if (r == PB_OK && (r = write_png(path, image, 8, 1, err)) == PB_OK)
                    printf("%s\n", path);
                pb_image_destroy(image);
            }
        }
    }
    return r;
}

int cmd_views(int argc, char **argv)
{
    const char *scene_path = NULL, *dir = NULL;
    int strict = 0, object_id = 0, per_subdiv = 0;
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
        } else if (cli_args_flag(&args, "--object-id")) {
            object_id = 1;
        } else if (cli_args_flag(&args, "--per-subdiv")) {
            per_subdiv = 1;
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
    if (object_id && per_subdiv)
        return cli_usage_error(&args, "--object-id is for the images of every subdiv together, "
                                      "not --per-subdiv (each image of one subdiv has one id)");

    pb_error err, full_err;
    pb_error_clear(&err);
    pb_scene *scene = NULL;
    if (cli_read_scene(scene_path, PB_SCENE_READ_NO_IMAGES, &scene, &err) != PB_OK &&
        cli_read_scene(scene_path, 0, &scene, &full_err) != PB_OK)
        return cli_report_error(&err);

    int exit_code = CLI_EXIT_OK;
    if (cli_warn_blind_views(scene_path, scene, strict) && strict) {
        exit_code = CLI_EXIT_FAILURE; /* nothing written */
    } else if (!make_dir(dir, &err) ||
               (per_subdiv ? write_subdiv_views(scene, dir, &err)
                           : write_asset_views(scene, dir, object_id, &err)) != PB_OK) {
        exit_code = cli_report_error(&err);
    }
    pb_scene_destroy(scene);
    return exit_code;
}
