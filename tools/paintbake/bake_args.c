/* The output options of a bake, shared by `paintbake bake` and `paintbake
 * farm` (bake_args.h).  Each matched option is also kept as given, so that a
 * farm passes exactly what the user typed to its shards and their output is
 * the one `paintbake bake` with the same options writes. */
#define _POSIX_C_SOURCE 200809L
#include "bake_args.h"

#include "commands.h"

#include <paintbake/subdiv.h>
#include <stdio.h>
#include <string.h>

void cli_bake_args_init(cli_bake_args *bake, pb_bake_options *options)
{
    memset(bake, 0, sizeof *bake);
    bake->options = options;
}

/* Keeps an option as given; a repeated one replaces its earlier value, as
 * the parsed options do. */
static void keep(cli_bake_args *bake, const char *name, const char *value)
{
    for (size_t i = 0; i + 1 < bake->forward_count; i += 2)
        if (strcmp(bake->forward[i], name) == 0) {
            bake->forward[i + 1] = value;
            return;
        }
    if (bake->forward_count + 2 <= CLI_BAKE_ARGS_MAX_FORWARD) {
        bake->forward[bake->forward_count++] = name;
        bake->forward[bake->forward_count++] = value;
    }
}

int cli_bake_args_match(cli_args *args, cli_bake_args *bake)
{
    static const char *const layouts[] = {"atlas", "perquad", NULL};
    static const char *const formats[] = {"tiff", "exr", NULL};
    static const char *const samples[] = {"centers", "vertices", NULL};
    static const char *const datas[] = {"half", "float", "uint8", "uint16", NULL};
    pb_bake_options *o = bake->options;
    const char *value = NULL;
    uint32_t number = 0;
    int choice = 0;
    if (cli_args_value(args, "--layout", &value)) {
        if ((choice = cli_args_choice(args, "--layout", value, layouts)) >= 0)
            o->layout = (pb_bake_layout)choice;
        keep(bake, "--layout", value);
    } else if (cli_args_value(args, "--format", &value)) {
        if ((choice = cli_args_choice(args, "--format", value, formats)) >= 0)
            o->format = (pb_texture_format)choice;
        keep(bake, "--format", value);
    } else if (cli_args_value(args, "--sample", &value)) {
        if ((choice = cli_args_choice(args, "--sample", value, samples)) >= 0)
            o->sample = (pb_sample_mode)choice;
        keep(bake, "--sample", value);
    } else if (cli_args_value(args, "--data", &value)) {
        if ((choice = cli_args_choice(args, "--data", value, datas)) >= 0)
            o->data = (pb_texture_data)choice;
        keep(bake, "--data", value);
    } else if (cli_args_value(args, "--max-res", &value)) {
        if (cli_args_u32(args, "--max-res", value, 1, PB_MAX_DICE_RATE, &number)) {
            if (number & (number - 1))
                cli_usage_error(args, "--max-res: %u is not a power of two", (unsigned)number);
            o->max_resolution = number;
        }
        keep(bake, "--max-res", value);
    } else if (cli_args_value(args, "--compression", &value)) {
        bake->compression = value;
        keep(bake, "--compression", value);
    } else if (cli_args_paint_memory(args, &value)) {
        if (value)
            keep(bake, "--paint-memory", value);
    } else if (cli_args_value(args, "--pattern", &value)) {
        if (value && value[0] == '\0')
            cli_usage_error(args, "--pattern: empty pattern");
        o->pattern = value;
        keep(bake, "--pattern", value);
    } else {
        return 0;
    }
    return 1;
}

int cli_bake_args_finish(cli_args *args, cli_bake_args *bake)
{
    pb_bake_options *o = bake->options;
    if (o->format == PB_TEXTURE_EXR &&
        (o->data == PB_TEXTURE_UINT8 || o->data == PB_TEXTURE_UINT16))
        return cli_usage_error(args,
                               "--data %s: OpenEXR has no 8- or 16-bit integer channels "
                               "(use half or float, or --format tiff)",
                               o->data == PB_TEXTURE_UINT8 ? "uint8" : "uint16");
    if (bake->compression) {
        /* NAME or NAME:LEVEL; parsed once --format is known */
        char name[32];
        const char *colon = strchr(bake->compression, ':');
        size_t len = colon ? (size_t)(colon - bake->compression) : strlen(bake->compression);
        if (len >= sizeof name)
            return cli_usage_error(args, "--compression: unknown compression '%s'",
                                   bake->compression);
        memcpy(name, bake->compression, len);
        name[len] = '\0';
        pb_error cerr;
        pb_error_clear(&cerr);
        if (pb_texture_compression_parse(name, o->format, &o->compression, &cerr) != PB_OK)
            return cli_usage_error(args, "--compression: %s", cerr.message);
        if (colon) {
            uint32_t level = 0;
            if (o->compression != PB_TEXTURE_COMPRESSION_ZIP &&
                o->compression != PB_TEXTURE_COMPRESSION_ZIPS &&
                o->compression != PB_TEXTURE_COMPRESSION_DEFAULT)
                return cli_usage_error(args, "--compression %s: only zip and zips take a level",
                                       bake->compression);
            if (!cli_args_u32(args, "--compression level", colon + 1, 1, 9, &level))
                return CLI_EXIT_USAGE;
            o->zip_level = (int)level;
        }
    }
    if (o->pattern && o->layout != PB_BAKE_LAYOUT_PERQUAD)
        return cli_usage_error(args, "--pattern needs --layout perquad");
    return CLI_EXIT_OK;
}

void cli_bake_args_help(FILE *out)
{
    fprintf(out,
            "  --layout L         atlas (default): one multi-mipmap file per subdiv, variable\n"
            "                     and K; perquad: one mipmapped file per quad and variable\n"
            "  --format F         tiff (default, tiled mipmapped .tx) or exr\n"
            "  --sample S         centers (default: one value per micropolygon) or vertices\n"
            "                     (one per grid vertex, shared along quad edges)\n"
            "  --data T           half (default), float, uint8 or uint16 (the last two TIFF\n"
            "                     only)\n"
            "  --compression C    zip (default), zip:N with a zlib level N of 1..9 (default\n"
            "                     %d: see BENCHMARKS.md), none; OpenEXR also zips[:N], rle,\n"
            "                     piz\n"
            "  --max-res N        highest per-quad resolution, a power of two 1..%u\n"
            "                     (default: the scene's options.max_resolution)\n"
            "  --pattern P        perquad file names (default %s);\n"
            "                     placeholders {subdiv} {var} {face} {quad} {ptex} {ext}\n"
            "%s",
            PB_TEXTURE_DEFAULT_ZIP_LEVEL, (unsigned)PB_MAX_DICE_RATE, PB_BAKE_DEFAULT_PATTERN,
            CLI_PAINT_MEMORY_HELP("                     "));
}

int cli_bake_args_output(cli_args *args, const char **out_dir)
{
    const char *value = NULL;
    if (!cli_args_value(args, "--output", &value) && !cli_args_value(args, "-o", &value))
        return 0;
    if (value && value[0] == '\0')
        cli_usage_error(args, "--output: empty directory name");
    *out_dir = value;
    return 1;
}
