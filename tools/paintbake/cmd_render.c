/* `paintbake render`: a preview of one paint variable on a subdiv, drawn by
 * the micropolygon renderer (paintbake/render.h) from live projection paint
 * or from a bake, into a PNG (8-bit sRGB) or OpenEXR image.
 *
 * Everything that can be wrong with the input (names, the --mesh topology,
 * the camera, the bake) is checked before the shader is built and before
 * anything is written; the image is written through a temporary file, so a
 * failure leaves an existing output untouched.  The one-line summary goes to
 * standard output, as `paintbake bake` does it.
 */
#define _POSIX_C_SOURCE 200809L
#include "bake_stale.h"
#include "cli_util.h"
#include "commands.h"

#include <paintbake/paintbake.h>
#include <paintbake/render.h>
#include <paintbake/sampler.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake render SCENE.json --subdiv NAME --var VAR (--live | --baked OUT)\n"
            "                        (--view NAME | --camera EYE,LOOKAT,UP,FOV --width W\n"
            "                        --height H) [--pose NAME | --mesh POSED.obj]\n"
            "                        [--mp-size S] [--max-rate N] [--unlit] [--ambient A]\n"
            "                        [--cull-backfaces] [--coverage] [--threads N]\n"
            "                        -o IMAGE.png|IMAGE.exr\n"
            "\n"
            "Renders variable VAR on subdiv NAME with the preview micropolygon renderer:\n"
            "every quad is diced at a rate from its size on screen (about one micropolygon\n"
            "per S pixels), its grid vertices are shaded with the paint (found from the\n"
            "scene's reference poses, as a renderer's Pref), lit by a head light and drawn\n"
            "into a z-buffer, one sample at each pixel centre.  1 channel is drawn grey,\n"
            "3 or 4 as RGB (2: the first as grey).\n"
            "\n"
            "options:\n"
            "  --subdiv NAME        the subdiv to draw (required)\n"
            "  --var VAR            the paint variable (required)\n"
            "  --live               shade the scene's live projection paint\n"
            "  --baked OUT          shade the bake in directory OUT (the scene's paint images\n"
            "                       are then not read, unless one is newer than the bake:\n"
            "                       then a warning says when the bake is older than the\n"
            "                       scene, as 'paintbake status' would)\n"
            "  --pose NAME          draw this pose of the subdiv (default: its first pose)\n"
            "  --mesh POSED.obj     draw this OBJ instead, which must have the subdiv's\n"
            "                       topology (same vertices, faces and face vertices); its\n"
            "                       creases, corners and holes are the subdiv's (a warning\n"
            "                       says when the OBJ's own differ)\n"
            "  --view NAME          look through this view of the pose (with --mesh: of the\n"
            "                       first pose that has it); its image size is the default\n"
            "  --camera E,L,U,FOV   a perspective camera: eye, look-at point and up (3\n"
            "                       numbers each) and the full vertical field of view in\n"
            "                       degrees, 10 numbers separated by commas\n"
            "  --width W, --height H  the image size (1..%u; required with --camera)\n"
            "  --mp-size S          micropolygon size in pixels, 0.05..64 (default 1)\n"
            "  --max-rate N         largest dicing rate, 1..%u (default 256)\n"
            "  --unlit              the paint as it is, without lighting\n"
            "  --ambient A          the light's ambient share, 0..1 (default 0.2)\n"
            "  --cull-backfaces     skip grids facing away from the eye (closed surfaces)\n"
            "  --coverage           what is left to paint in magenta: surface no view paints\n"
            "                       (coverage 0.5 or less) is drawn (1, 0, 1), lit like the\n"
            "                       paint; painted surface is drawn as usual\n"
            "  --threads N          threads (default: all %u cores); the image is identical\n"
            "                       for every N\n"
            "  -o, --output FILE    the image: .png (8-bit sRGB RGBA) or .exr (half RGBA,\n"
            "                       linear); alpha is 1 where the surface is (required)\n"
            "%s"
            "  -h, --help           print this help and exit\n"
            "\n"
            "Prints one summary line on standard output: quads drawn, points shaded, the\n"
            "dicing rates and the time spent dicing, shading and rasterising (with --live,\n"
            "and building the depth maps).  Exit status:\n"
            "0 on success, 1 on bad input (scene, bake, names, mesh) or a failed write, 2 on\n"
            "a usage error.\n",
            PB_RENDER_MAX_SIZE, (unsigned)PB_MAX_DICE_RATE, cli_cpu_count(),
            CLI_PAINT_MEMORY_HELP("                       "));
}

typedef struct render_cli {
    const char *scene_path, *subdiv_name, *var_name, *pose_name, *mesh_path, *view_name;
    const char *baked_path, *output_path;
    int live, have_camera, exr;
    double camera[10];
    uint32_t width, height; /* 0: not given */
    pb_render_options options;
} render_cli;

/* "a,b,c,..." -> exactly `count` strict numbers. */
static int parse_numbers(cli_args *args, const char *name, const char *text, double *out,
                         size_t count)
{
    char buf[1024];
    if (strlen(text) >= sizeof buf) {
        cli_usage_error(args, "%s: the value is too long", name);
        return 0;
    }
    memcpy(buf, text, strlen(text) + 1);
    size_t got = 0;
    char *p = buf;
    for (;;) {
        char *comma = strchr(p, ',');
        if (comma)
            *comma = '\0';
        if (got == count) {
            cli_usage_error(args, "%s: more than %zu numbers in '%s'", name, count, text);
            return 0;
        }
        if (cli_parse_double(p, -1e300, 1e300, &out[got]) != CLI_NUMBER_OK) {
            cli_usage_error(args, "%s: '%s' is not a number (in '%s')", name, p, text);
            return 0;
        }
        got++;
        if (!comma)
            break;
        p = comma + 1;
    }
    if (got != count) {
        cli_usage_error(args, "%s: %zu %s in '%s', expected %zu", name, got,
                        cli_plural(got, "number", "numbers"), text, count);
        return 0;
    }
    return 1;
}

static int has_suffix(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    return n > m && strcasecmp(s + n - m, suffix) == 0;
}

static int parse_options(int argc, char **argv, render_cli *o)
{
    memset(o, 0, sizeof *o);
    o->options.thread_count = cli_cpu_count();
    cli_args args;
    cli_args_init(&args, "render", argc, argv);
    while (cli_args_next(&args)) {
        const char *value = NULL;
        uint32_t number = 0;
        double real = 0.0;
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : -1;
        } else if (cli_args_value(&args, "--subdiv", &value)) {
            o->subdiv_name = value;
        } else if (cli_args_value(&args, "--var", &value)) {
            o->var_name = value;
        } else if (cli_args_value(&args, "--pose", &value)) {
            o->pose_name = value;
        } else if (cli_args_value(&args, "--mesh", &value)) {
            o->mesh_path = value;
        } else if (cli_args_value(&args, "--view", &value)) {
            o->view_name = value;
        } else if (cli_args_value(&args, "--camera", &value)) {
            if (parse_numbers(&args, "--camera", value, o->camera, 10))
                o->have_camera = 1;
        } else if (cli_args_value(&args, "--width", &value)) {
            cli_args_u32(&args, "--width", value, 1, PB_RENDER_MAX_SIZE, &o->width);
        } else if (cli_args_value(&args, "--height", &value)) {
            cli_args_u32(&args, "--height", value, 1, PB_RENDER_MAX_SIZE, &o->height);
        } else if (cli_args_flag(&args, "--live")) {
            o->live = 1;
        } else if (cli_args_value(&args, "--baked", &value)) {
            o->baked_path = value;
        } else if (cli_args_value(&args, "--mp-size", &value)) {
            if (cli_args_double(&args, "--mp-size", value, 0.05, 64.0, &real))
                o->options.mp_size = real;
        } else if (cli_args_value(&args, "--max-rate", &value)) {
            if (cli_args_u32(&args, "--max-rate", value, 1, PB_MAX_DICE_RATE, &number))
                o->options.max_rate = number;
        } else if (cli_args_flag(&args, "--unlit")) {
            o->options.lighting = PB_RENDER_UNLIT;
        } else if (cli_args_value(&args, "--ambient", &value)) {
            /* 0 in the options means the default (zero-initialised
             * options), so --ambient 0 asks for none explicitly */
            if (cli_args_double(&args, "--ambient", value, 0.0, 1.0, &real))
                o->options.ambient = real > 0.0 ? real : PB_RENDER_AMBIENT_NONE;
        } else if (cli_args_flag(&args, "--cull-backfaces")) {
            o->options.cull_backfaces = 1;
        } else if (cli_args_flag(&args, "--coverage")) {
            o->options.show_coverage = 1;
        } else if (cli_args_threads(&args, &o->options.thread_count)) {
            /* set, or a usage error */
        } else if (cli_args_value(&args, "--output", &value) ||
                   cli_args_value(&args, "-o", &value)) {
            o->output_path = value;
        } else if (cli_args_paint_memory(&args, NULL)) {
            /* the budget of the scene read: cli_library.c */
        } else if (cli_args_positional(&args, "scene", &o->scene_path)) {
            /* taken, or a second one refused */
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }
    if (!o->scene_path)
        return cli_usage_error(&args, "no scene given (usage: paintbake render SCENE.json --subdiv "
                                      "NAME --var VAR --live --view NAME -o IMAGE.png)");
    if (!o->subdiv_name)
        return cli_usage_error(&args, "--subdiv NAME is required");
    if (!o->var_name)
        return cli_usage_error(&args, "--var VAR is required");
    if (o->live == (o->baked_path != NULL))
        return cli_usage_error(&args, "give --live or --baked OUT (one of them)");
    if (o->baked_path && o->baked_path[0] == '\0')
        return cli_usage_error(&args, "--baked: empty directory name");
    if (o->pose_name && o->mesh_path)
        return cli_usage_error(&args, "give --pose or --mesh, not both");
    if (o->mesh_path && o->mesh_path[0] == '\0')
        return cli_usage_error(&args, "--mesh: empty file name");
    if (o->have_camera == (o->view_name != NULL))
        return cli_usage_error(&args,
                               "give --view NAME or --camera EYE,LOOKAT,UP,FOV (one of them)");
    if (o->have_camera && (!o->width || !o->height))
        return cli_usage_error(&args, "--camera needs --width W and --height H");
    if (!o->output_path)
        return cli_usage_error(&args, "-o IMAGE.png or -o IMAGE.exr is required");
    if (has_suffix(o->output_path, ".exr"))
        o->exr = 1;
    else if (!has_suffix(o->output_path, ".png"))
        return cli_usage_error(&args, "-o %s: the image name must end in .png or .exr",
                               o->output_path);
    return CLI_EXIT_OK;
}

/* The surface to draw: a pose of the subdiv, or --mesh made into one. */
static pb_result load_geometry(const render_cli *o, const pb_scene_subdiv *sd,
                               const pb_scene_pose *pose, pb_subdiv **owned, const pb_subdiv **out,
                               pb_error *err)
{
    *owned = NULL;
    if (!o->mesh_path) {
        *out = pose->subdiv;
        return PB_OK;
    }
    pb_mesh_read_options mo;
    memset(&mo, 0, sizeof mo);
    mo.diagnostics.warning = cli_print_warning;
    pb_mesh *mesh = NULL;
    pb_result r = pb_mesh_read_obj(o->mesh_path, &mo, &mesh, err);
    if (r != PB_OK)
        return r;
    const pb_mesh *base = pb_subdiv_mesh(sd->subdiv);
    char why[256];
    if (pb_mesh_topology_differs(base, mesh, "the subdiv's mesh", why, sizeof why)) {
        r = pb_error_set(err, PB_ERR_INVALID_INPUT, o->mesh_path, 0,
                         "--mesh does not have the topology of subdiv '%s' (%s): %s", sd->name,
                         sd->mesh_file, why);
    } else {
        if (pb_mesh_tags_differ(base, mesh)) { /* as the scene reader warns of a pose mesh */
            char msg[PB_ERROR_MESSAGE_SIZE];
            snprintf(msg, sizeof msg,
                     "the subdivision tags (creases, corners, holes, settings) differ from "
                     "those of subdiv '%s' (%s); the subdiv's tags are used",
                     sd->name, sd->mesh_file);
            cli_print_warning(NULL, o->mesh_path, 0, msg);
        }
        r = pb_subdiv_create_posed(sd->subdiv, mesh->positions, mesh->vertex_count, owned, err);
    }
    if (r != PB_OK && err && err->file[0] == '\0')
        snprintf(err->file, sizeof err->file, "%s", o->mesh_path);
    pb_mesh_destroy(mesh);
    *out = *owned;
    return r;
}

/* --view with --pose: the view of that pose. */
static pb_result find_view_in_pose(const render_cli *o, const pb_scene_subdiv *sd,
                                   const pb_scene_pose *pose, const pb_scene_view **out_view,
                                   pb_error *err)
{
    for (size_t v = 0; v < pose->view_count; v++)
        if (strcmp(pose->views[v].name, o->view_name) == 0) {
            *out_view = &pose->views[v];
            return PB_OK;
        }
    char names[256];
    return pb_error_set(
        err, PB_ERR_NOT_FOUND, NULL, 0,
        "pose '%s' of subdiv '%s' has no view named '%s' (it has: %s)", pose->name, sd->name,
        o->view_name,
        cli_name_list(names, sizeof names, pose->views, pose->view_count, sizeof *pose->views, 0));
}

/* --view without --pose: the one pose that has the view (with --mesh the
 * first, as the mesh replaces the pose's positions anyway); several poses
 * having it is an error naming them, so a preview never silently shows
 * another pose than the painter meant. */
static pb_result find_view_in_any_pose(const render_cli *o, const pb_scene_subdiv *sd,
                                       const pb_scene_pose **out_pose,
                                       const pb_scene_view **out_view, pb_error *err)
{
    char having[512] = "";
    size_t used = 0, found = 0;
    for (size_t p = 0; p < sd->pose_count; p++)
        for (size_t v = 0; v < sd->poses[p].view_count; v++) {
            if (strcmp(sd->poses[p].views[v].name, o->view_name) != 0)
                continue;
            if (found++ == 0) {
                *out_pose = &sd->poses[p];
                *out_view = &sd->poses[p].views[v];
            }
            int n = snprintf(having + used, sizeof having - used, "%s'%s'", used ? ", " : "",
                             sd->poses[p].name);
            if (n > 0 && (size_t)n < sizeof having - used)
                used += (size_t)n;
        }
    if (found == 1 || (found > 1 && o->mesh_path))
        return PB_OK;
    *out_view = NULL;
    if (found > 1)
        return pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0,
                            "view '%s' is in several poses of subdiv '%s' (%s): give --pose NAME",
                            o->view_name, sd->name, having);
    for (size_t p = 0; p < sd->pose_count; p++) {
        char names[256];
        int n = snprintf(having + used, sizeof having - used, "%spose '%s' has: %s",
                         used ? "; " : "", sd->poses[p].name,
                         sd->poses[p].view_count
                             ? cli_name_list(names, sizeof names, sd->poses[p].views,
                                             sd->poses[p].view_count, sizeof *sd->poses[p].views, 0)
                             : "no views");
        if (n > 0 && (size_t)n < sizeof having - used)
            used += (size_t)n;
    }
    return pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0,
                        "no pose of subdiv '%s' has a view named '%s' (%s)", sd->name, o->view_name,
                        having);
}

/* Finds the pose to draw and the view to look through (NULL with --camera). */
static pb_result find_pose_view(const render_cli *o, const pb_scene_subdiv *sd,
                                const pb_scene_pose **out_pose, const pb_scene_view **out_view,
                                pb_error *err)
{
    *out_pose = &sd->poses[0];
    *out_view = NULL;
    if (o->pose_name) {
        size_t p = 0;
        while (p < sd->pose_count && strcmp(sd->poses[p].name, o->pose_name) != 0)
            p++;
        char names[256];
        if (p == sd->pose_count)
            return pb_error_set(err, PB_ERR_NOT_FOUND, NULL, 0,
                                "subdiv '%s' has no pose named '%s' (it has: %s)", sd->name,
                                o->pose_name,
                                cli_name_list(names, sizeof names, sd->poses, sd->pose_count,
                                              sizeof *sd->poses, 0));
        *out_pose = &sd->poses[p];
    }
    if (!o->view_name)
        return PB_OK;
    if (o->pose_name)
        return find_view_in_pose(o, sd, *out_pose, out_view, err);
    return find_view_in_any_pose(o, sd, out_pose, out_view, err);
}

static pb_scene *read_scene(const render_cli *o, pb_error *err)
{
    pb_scene *scene = NULL;
    if (o->live) {
        cli_read_scene(o->scene_path, 0, &scene, err);
        return scene;
    }
    /* A bake needs no paint images, but a view that takes its size from its
     * images cannot be read without them: then read them after all, and
     * report that read's error (it is the scene's, not the flag's). */
    pb_error first;
    if (cli_read_scene(o->scene_path, PB_SCENE_READ_NO_IMAGES, &scene, &first) == PB_OK)
        return scene;
    cli_read_scene(o->scene_path, 0, &scene, err);
    return scene;
}

static pb_result make_shader(const render_cli *o, const pb_scene *scene, pb_sampler **sampler,
                             pb_shader **shader, pb_error *err)
{
    if (o->live)
        return cli_create_live_shader(scene, o->options.thread_count, shader, err);
    return cli_open_baked_shader(o->baked_path, 0, 0, sampler, shader, err);
}

static void print_summary(const render_cli *o, const pb_render_stats *s, double depth_seconds)
{
    uint64_t npot = s->quads_drawn - s->power_of_two_grids;
    printf("rendered %ux%u: %llu %s drawn (%llu culled, %llu back-facing, %llu %s), %llu "
           "%s shaded, "
           "rates %u..%u (%.0f%% of grids not a power of two), dice %.3f s, shade %.3f s, raster "
           "%.3f s (thread-seconds), %.3f s on %u %s",
           (unsigned)o->options.width, (unsigned)o->options.height,
           (unsigned long long)s->quads_drawn, cli_plural(s->quads_drawn, "quad", "quads"),
           (unsigned long long)s->quads_culled, (unsigned long long)s->quads_backfacing,
           (unsigned long long)s->quads_holes, cli_plural(s->quads_holes, "hole", "holes"),
           (unsigned long long)s->points_shaded, cli_plural(s->points_shaded, "point", "points"),
           (unsigned)s->min_rate, (unsigned)s->max_rate_used,
           s->quads_drawn ? 100.0 * (double)npot / (double)s->quads_drawn : 0.0, s->dice_seconds,
           s->shade_seconds, s->raster_seconds, s->wall_seconds, s->threads_used,
           cli_plural(s->threads_used, "thread", "threads"));
    if (o->live) /* built before the render, on the same threads */
        printf(", depth maps %.3f s", depth_seconds);
    printf("\n");
}

int cmd_render(int argc, char **argv)
{
    render_cli o;
    int status = parse_options(argc, argv, &o);
    if (status != CLI_EXIT_OK)
        return status < 0 ? CLI_EXIT_OK : status;

    pb_error err;
    pb_error_clear(&err);
    pb_scene *scene = read_scene(&o, &err);
    if (!scene)
        return cli_report_error(&err);

    int exit_code = CLI_EXIT_OK;
    pb_sampler *sampler = NULL;
    pb_shader *shader = NULL;
    pb_subdiv *owned = NULL;
    pb_image *image = NULL;
    const pb_subdiv *geometry = NULL;
    const pb_scene_pose *pose = NULL;
    const pb_scene_view *view = NULL;
    size_t scene_subdiv = 0, scene_var = 0, subdiv = 0, var = 0;
    pb_result r = pb_scene_find_subdiv(scene, o.subdiv_name, &scene_subdiv, &err);
    if (r == PB_OK)
        r = pb_scene_find_variable(scene, o.var_name, &scene_var, &err);
    if (r == PB_OK)
        r = find_pose_view(&o, &scene->subdivs[scene_subdiv], &pose, &view, &err);
    if (r != PB_OK) {
        if (err.file[0] == '\0')
            snprintf(err.file, sizeof err.file, "%s", o.scene_path);
        exit_code = cli_report_error(&err);
        goto done;
    }
    if (view) {
        o.options.camera = view->camera;
        o.options.width = o.width ? o.width : view->width;
        o.options.height = o.height ? o.height : view->height;
    } else {
        o.options.width = o.width;
        o.options.height = o.height;
        if (pb_camera_look_at(o.camera, o.camera + 3, o.camera + 6, PB_PROJECTION_PERSPECTIVE,
                              o.camera[9], &o.options.camera, &err) != PB_OK) {
            fprintf(stderr, "paintbake render: --camera: %s\nTry 'paintbake render --help'.\n",
                    err.message);
            exit_code = CLI_EXIT_USAGE;
            goto done;
        }
    }
    if (o.options.width > PB_RENDER_MAX_SIZE || o.options.height > PB_RENDER_MAX_SIZE ||
        (size_t)o.options.width * o.options.height > PB_RENDER_MAX_PIXELS) {
        pb_error_set(&err, PB_ERR_LIMIT, o.scene_path, 0,
                     "view '%s' is %ux%u pixels: over the renderer's limit (sides <= %u, at "
                     "most %zu pixels); give --width and --height",
                     view ? view->name : "", (unsigned)o.options.width, (unsigned)o.options.height,
                     PB_RENDER_MAX_SIZE, PB_RENDER_MAX_PIXELS);
        exit_code = cli_report_error(&err);
        goto done;
    }
    if (load_geometry(&o, &scene->subdivs[scene_subdiv], pose, &owned, &geometry, &err) != PB_OK) {
        exit_code = cli_report_error(&err);
        goto done;
    }

    double depth_start = cli_wall_seconds();
    r = make_shader(&o, scene, &sampler, &shader, &err);
    double depth_seconds = cli_wall_seconds() - depth_start;
    if (r == PB_OK && o.live) {
        subdiv = scene_subdiv;
        var = scene_var;
    } else if (r == PB_OK) {
        r = pb_shader_find_subdiv(shader, o.subdiv_name, &subdiv, &err);
        if (r == PB_OK)
            r = pb_shader_find_variable(shader, o.var_name, &var, &err);
        if (r == PB_OK && pb_shader_quad_count(shader, subdiv) != pb_subdiv_quad_count(geometry))
            r = pb_error_set(&err, PB_ERR_INVALID_INPUT, NULL, 0,
                             "subdiv '%s' of the bake has %zu %s, of the scene %zu: the bake "
                             "is not of this scene",
                             o.subdiv_name, pb_shader_quad_count(shader, subdiv),
                             cli_plural(pb_shader_quad_count(shader, subdiv), "quad", "quads"),
                             pb_subdiv_quad_count(geometry));
        if (r != PB_OK && err.file[0] == '\0')
            snprintf(err.file, sizeof err.file, "%s", o.baked_path);
        if (r == PB_OK)
            cli_warn_if_stale("render", o.baked_path, scene);
    }
    pb_render_stats stats;
    memset(&stats, 0, sizeof stats);
    if (r == PB_OK)
        r = pb_render_run(geometry, shader, subdiv, var, &o.options, &image, &stats, &err);
    if (r == PB_OK)
        r = o.exr ? pb_image_write_exr(o.output_path, image, 1, &err)
                  : pb_image_write_png(o.output_path, image, 8, 1, &err);
    if (r != PB_OK) {
        exit_code = cli_report_error(&err);
        goto done;
    }
    print_summary(&o, &stats, depth_seconds);
    if (fflush(stdout) != 0) {
        fprintf(stderr, "paintbake render: cannot write the summary\n");
        exit_code = CLI_EXIT_FAILURE;
    }

done:
    pb_image_destroy(image);
    pb_shader_destroy(shader);
    pb_sampler_close(sampler);
    pb_subdiv_destroy(owned);
    pb_scene_destroy(scene);
    return exit_code;
}
