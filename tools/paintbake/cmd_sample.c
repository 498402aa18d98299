/* `paintbake sample`: baked paint of one variable on every micropolygon of
 * one subdiv, read through the sampler (paintbake/sampler.h) and printed in
 * exactly the format and order of `paintbake eval`, so that the two outputs
 * can be diffed: the same header line, the same `# hole` lines, %.9g.
 *
 * The bake is shaded through the pb_shader interface (the sampler's
 * "baked" backend), by the same writer as `paintbake eval`'s live listing
 * (paint_output.c), so the format cannot drift between the two.
 */
#define _POSIX_C_SOURCE 200809L
#include "bake_stale.h"
#include "cli_util.h"
#include "commands.h"
#include "paint_output.h"

#include <paintbake/paint.h>
#include <paintbake/paintbake.h>
#include <paintbake/sampler.h>
#include <paintbake/scene.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SAMPLE_MAX_LEVEL 12u

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake sample OUT --subdiv NAME --var VAR (--level K | --rate N)\n"
            "                        [--vertices] [--threads N] [--cache-mb M] [--compact-tiles]\n"
            "                        [--force] [--scene SCENE.json] [-o FILE]\n"
            "\n"
            "Reads the bake in directory OUT (or OUT/manifest.json; docs/bake-format.md) and\n"
            "prints variable VAR on every micropolygon of subdiv NAME diced at rate N (or\n"
            "2^K), in the format and order of 'paintbake eval', so the two can be diffed:\n"
            "a header line\n"
            "  # paintbake paint: subdiv=NAME var=VAR channels=n rate=N mode=centers|vertices\n"
            "then, for every quad in ptex order and row by row (v outer, u inner), one line\n"
            "  ptexface u v c_0 ... c_{n-1} coverage\n"
            "(%%.9g), and '# hole ptexface P controlface F subquad k' for a quad without\n"
            "surface.  At a power-of-two rate up to a quad's baked resolution in the bake's\n"
            "sample mode the values are the stored texels; otherwise they are interpolated\n"
            "within the quad (bilinear, blending the two nearest levels).\n"
            "\n"
            "options:\n"
            "  --subdiv NAME      the subdiv (required)\n"
            "  --var VAR          the paint variable (required)\n"
            "  --level K          grid rate 2^K, K in 0..%u\n"
            "  --rate N           grid rate N, N in 1..%u\n"
            "  --vertices         the (N+1)^2 grid vertices instead of the N^2 centres\n"
            "  --threads N        threads (default: all %u cores); the output is identical\n"
            "                     for every N\n"
            "  --cache-mb M       tile cache cap in MiB (default 256)\n"
            "  --compact-tiles    cache tiles in the files' type always (default: as 32-bit\n"
            "                     floats while they fit the cache, in the files' type beyond)\n"
            "                     (half the memory for half files, a conversion per read)\n"
            "  --force            write a listing estimated over 1 GiB (refused without it:\n"
            "                     --level 9 of a large bake is gigabytes of text)\n"
            "  --scene SCENE.json warn (on standard error, once) when the bake is older than\n"
            "                     this scene, as 'paintbake status' would say, and name a\n"
            "                     subdiv the bake lacks because the scene marks it occluder_only\n"
            "  -o, --output FILE  write to FILE instead of standard output (through a\n"
            "                     temporary file: on failure FILE is left as it was)\n"
            "  -h, --help         print this help and exit\n"
            "\n"
            "Exit status: 0 on success, 1 when the bake cannot be read or names no such\n"
            "subdiv or variable, 2 on a usage error.\n",
            SAMPLE_MAX_LEVEL, (unsigned)PB_MAX_DICE_RATE, cli_cpu_count());
}

typedef struct sample_options {
    const char *bake_path, *subdiv_name, *var_name;
    const char *scene_path; /* --scene: warn when the bake is older than it */
    cli_grid_args grid;
    uint32_t cache_mb;
    int compact_tiles;
    int force; /* --force: no size cap */
} sample_options;

static int parse_options(int argc, char **argv, sample_options *o)
{
    memset(o, 0, sizeof *o);
    cli_grid_args_init(&o->grid);
    cli_args args;
    cli_args_init(&args, "sample", argc, argv);
    while (cli_args_next(&args)) {
        const char *value = NULL;
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : -1;
        } else if (cli_args_value(&args, "--subdiv", &value)) {
            o->subdiv_name = value;
        } else if (cli_args_value(&args, "--var", &value)) {
            o->var_name = value;
        } else if (cli_args_grid(&args, &o->grid, SAMPLE_MAX_LEVEL)) {
            /* --level --rate --vertices --threads -o: cli_args.c */
        } else if (cli_args_value(&args, "--cache-mb", &value)) {
            cli_args_u32(&args, "--cache-mb", value, 1, 1u << 20, &o->cache_mb);
        } else if (cli_args_flag(&args, "--compact-tiles")) {
            o->compact_tiles = 1;
        } else if (cli_args_flag(&args, "--force")) {
            o->force = 1;
        } else if (cli_args_value(&args, "--scene", &value)) {
            o->scene_path = value;
        } else if (cli_args_positional(&args, "bake", &o->bake_path)) {
            /* taken, or a second one refused */
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }
    if (!o->bake_path)
        return cli_usage_error(&args, "no bake given (usage: paintbake sample OUT --subdiv NAME "
                                      "--var VAR --level K)");
    if (!o->subdiv_name)
        return cli_usage_error(&args, "--subdiv NAME is required");
    if (!o->var_name)
        return cli_usage_error(&args, "--var VAR is required");
    return cli_grid_args_finish(&args, &o->grid);
}

/* Listings past this need --force. */
#define SAMPLE_MAX_BYTES ((double)(1u << 30))

/* The listing's size, estimated from its lines: a ptex id, u, v and C + 1
 * values of up to %.9g (about 11 bytes each with the separator). */
static double listing_bytes(const pb_sampler *s, size_t subdiv, size_t variable,
                            const cli_grid_args *grid)
{
    double points = (double)pb_grid_point_count(grid->rate, grid->vertices ? PB_SAMPLE_VERTICES
                                                                           : PB_SAMPLE_CENTERS);
    double per_line = 11.0 * (4.0 + pb_sampler_variable_channels(s, variable));
    return (double)pb_sampler_quad_count(s, subdiv) * points * per_line;
}

typedef struct sample_context {
    const pb_sampler *sampler;
    size_t subdiv;
} sample_context;

/* Holes are the manifest's quads without a level. */
static pb_result manifest_hole(void *user, uint32_t ptex, int *out_hole, uint32_t *out_face,
                               uint32_t *out_quad, pb_error *err)
{
    const sample_context *c = user;
    pb_sampler_quad rec;
    pb_result r = pb_sampler_get_quad(c->sampler, c->subdiv, ptex, &rec, err);
    if (r != PB_OK)
        return r;
    *out_hole = rec.k < 0;
    *out_face = rec.face;
    *out_quad = rec.quad;
    return PB_OK;
}

/* A subdiv the bake lacks because the scene marks it occluder_only: say
 * so, rather than only that the bake has no such subdiv.  Any other case
 * (a scene that does not read, a name it lacks too) keeps the bake's error. */
static pb_result explain_occluder(const char *scene_path, const char *name, pb_result r,
                                  pb_error *err)
{
    pb_error scene_err;
    pb_scene *scene = NULL;
    size_t index = 0;
    if (cli_read_scene(scene_path, 0, &scene, &scene_err) != PB_OK)
        return r;
    if (pb_scene_find_subdiv(scene, name, &index, &scene_err) == PB_OK &&
        scene->subdivs[index].occluder_only)
        r = pb_error_set(err, PB_ERR_INVALID_ARGUMENT, scene_path, 0,
                         "subdiv '%s' is occluder_only: it hides the other subdivs but receives "
                         "no paint, so no bake has textures for it",
                         name);
    pb_scene_destroy(scene);
    return r;
}

int cmd_sample(int argc, char **argv)
{
    sample_options o;
    int status = parse_options(argc, argv, &o);
    if (status != CLI_EXIT_OK)
        return status < 0 ? CLI_EXIT_OK : status;

    pb_error err;
    pb_error_clear(&err);
    pb_sampler *sampler = NULL;
    pb_shader *shader = NULL;
    pb_result r =
        cli_open_baked_shader(o.bake_path, o.cache_mb, o.compact_tiles, &sampler, &shader, &err);
    sample_context context = {sampler, 0};
    cli_paint_listing listing;
    memset(&listing, 0, sizeof listing);
    if (r == PB_OK && o.scene_path)
        cli_warn_if_stale_path("sample", o.bake_path, o.scene_path);
    if (r == PB_OK)
        r = pb_sampler_find_subdiv(sampler, o.subdiv_name, &context.subdiv, &err);
    if (r == PB_ERR_NOT_FOUND && o.scene_path)
        r = explain_occluder(o.scene_path, o.subdiv_name, r, &err);
    if (r == PB_OK)
        r = pb_sampler_find_variable(sampler, o.var_name, &listing.variable, &err);
    if (r == PB_OK && !o.force) {
        double bytes = listing_bytes(sampler, context.subdiv, listing.variable, &o.grid);
        if (bytes > SAMPLE_MAX_BYTES) {
            fprintf(stderr,
                    "paintbake sample: the listing would be about %.3g GB (%zu quads at rate "
                    "%u); pass --force to write it anyway\n",
                    bytes / 1e9, pb_sampler_quad_count(sampler, context.subdiv),
                    (unsigned)o.grid.rate);
            pb_shader_destroy(shader);
            pb_sampler_close(sampler);
            return CLI_EXIT_USAGE;
        }
    }
    if (r == PB_OK) {
        listing.shader = shader;
        listing.subdiv = context.subdiv;
        listing.rate = o.grid.rate;
        listing.mode = o.grid.vertices ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
        listing.thread_count = o.grid.threads;
        listing.hole = manifest_hole;
        listing.hole_user = &context;
        listing.output_path = o.grid.output_path;
        r = cli_paint_listing_write(&listing, &err);
    }
    const int exit_code = r == PB_OK ? CLI_EXIT_OK : cli_report_error(&err);
    pb_shader_destroy(shader);
    pb_sampler_close(sampler);
    return exit_code;
}
