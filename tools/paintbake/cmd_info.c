/* `paintbake info FILE|OUT`: describes a bake (its manifest, read and
 * validated by the sampler, and its coverage report) or one texture file (read by the texture
 * layer): layout, sample mode, variables, levels, quads per file, bytes.
 * Only headers are read, never pixel data. */
#define _POSIX_C_SOURCE 200809L
#include "cli_util.h"
#include "commands.h"
#include "coverage_report.h"
#include "info_mesh.h"

#include <paintbake/paintbake.h>
#include <paintbake/sampler.h>
#include <paintbake/texture.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static void print_help(FILE *out)
{
    fprintf(out, "usage: paintbake info FILE|OUT\n"
                 "\n"
                 "Describes a bake (directory OUT or its manifest.json: sample mode, layout,\n"
                 "variables, subdivs with their quads and K, and every texture file with its K,\n"
                 "quads, slot grid, level sizes and bytes, then per subdiv and variable the\n"
                 "share of surface area painted and the quads no view reaches, as `bake`\n"
                 "prints them) or one texture file written by paintbake (format, layout, data\n"
                 "type, channels, tiles, levels, metadata).\n"
                 "\n"
                 "options:\n"
                 "  -h, --help  print this help and exit\n"
                 "\n"
                 "Exit status: 0 on success, 1 when the input cannot be read, 2 on a usage\n"
                 "error.\n");
}

static const char *data_name(pb_texture_data d)
{
    switch (d) {
    case PB_TEXTURE_FLOAT:
        return "float";
    case PB_TEXTURE_UINT8:
        return "uint8";
    case PB_TEXTURE_UINT16:
        return "uint16";
    default:
        return "half";
    }
}

static const char *compression_name(pb_texture_compression c)
{
    switch (c) {
    case PB_TEXTURE_COMPRESSION_NONE:
        return "none";
    case PB_TEXTURE_COMPRESSION_ZIPS:
        return "zips";
    case PB_TEXTURE_COMPRESSION_RLE:
        return "rle";
    case PB_TEXTURE_COMPRESSION_PIZ:
        return "piz";
    default:
        return "zip";
    }
}

static int info_texture(const char *path)
{
    pb_error err;
    pb_texture *tex = NULL;
    if (pb_texture_open(path, NULL, &tex, &err) != PB_OK)
        return cli_report_error(&err);
    const pb_texture_info *info = pb_texture_get_info(tex);
    struct stat st;
    long long bytes = stat(path, &st) == 0 ? (long long)st.st_size : -1;
    printf("file: %s\n", path);
    printf("format: %s  layout: %s  data: %s  compression: %s  bytes: %lld\n",
           info->format == PB_TEXTURE_EXR ? "exr" : "tiff",
           info->layout == PB_TEXTURE_LAYOUT_MIPMAP ? "mipmap" : "subimages", data_name(info->data),
           compression_name(info->compression), bytes);
    printf("channels: %u (", (unsigned)info->channel_count);
    for (uint32_t c = 0; c < info->channel_count; c++)
        printf("%s%s", c ? " " : "", info->channel_names ? info->channel_names[c] : "?");
    printf(")  tiles: %u x %u\n", (unsigned)info->tile_width, (unsigned)info->tile_height);
    printf("%s: %zu (%zu supplied)\n",
           info->layout == PB_TEXTURE_LAYOUT_MIPMAP ? "levels" : "images", info->level_count,
           info->supplied_level_count);
    for (size_t l = 0; l < info->level_count; l++)
        printf("  %zu: %u x %u (%u x %u tiles)%s\n", l, (unsigned)info->levels[l].width,
               (unsigned)info->levels[l].height, (unsigned)info->levels[l].tiles_x,
               (unsigned)info->levels[l].tiles_y,
               l >= info->supplied_level_count ? " generated (mixes quads)" : "");
    for (size_t m = 0; m < info->meta_count; m++) {
        const pb_texture_meta *meta = &info->meta[m];
        if (meta->type == PB_TEXTURE_META_INT)
            printf("meta %s: %d\n", meta->key, (int)meta->int_value);
        else if (strlen(meta->string_value) <= 200)
            printf("meta %s: %s\n", meta->key, meta->string_value);
        else
            printf("meta %s: (%zu bytes)\n", meta->key, strlen(meta->string_value));
    }
    pb_texture_close(tex);
    return CLI_EXIT_OK;
}

static int info_bake(const char *path)
{
    pb_error err;
    pb_sampler *s = NULL;
    if (pb_sampler_open(path, NULL, &s, &err) != PB_OK)
        return cli_report_error(&err);
    printf("bake: %s\n", path);
    printf("sample: %s  layout: %s  files: %zu\n",
           pb_sampler_sample_mode(s) == PB_SAMPLE_VERTICES ? "vertices" : "centers",
           pb_sampler_layout_name(s), pb_sampler_file_count(s));
    printf("variables: %zu\n", pb_sampler_variable_count(s));
    for (size_t v = 0; v < pb_sampler_variable_count(s); v++)
        printf("  %s: %u channel%s + coverage\n", pb_sampler_variable_name(s, v),
               (unsigned)pb_sampler_variable_channels(s, v),
               pb_sampler_variable_channels(s, v) == 1 ? "" : "s");
    printf("subdivs: %zu\n", pb_sampler_subdiv_count(s));
    for (size_t i = 0; i < pb_sampler_subdiv_count(s); i++) {
        size_t holes = 0, per_k[13] = {0};
        for (uint32_t q = 0; q < pb_sampler_quad_count(s, i); q++) {
            pb_sampler_quad rec;
            if (pb_sampler_get_quad(s, i, q, &rec, NULL) != PB_OK)
                continue;
            if (rec.k < 0)
                holes++;
            else if (rec.k <= 12)
                per_k[rec.k]++;
        }
        printf("  %s: %zu quad%s, %zu hole%s; quads per K:", pb_sampler_subdiv_name(s, i),
               pb_sampler_quad_count(s, i), pb_sampler_quad_count(s, i) == 1 ? "" : "s", holes,
               holes == 1 ? "" : "s");
        for (int k = 0; k <= 12; k++)
            if (per_k[k])
                printf(" K%d=%zu", k, per_k[k]);
        printf("\n");
    }
    unsigned long long total = 0;
    for (size_t f = 0; f < pb_sampler_file_count(s); f++) {
        pb_sampler_file_info fi;
        if (pb_sampler_get_file(s, f, &fi, NULL) != PB_OK)
            continue;
        total += fi.bytes;
        printf("file %s: subdiv %s var %s K=%u quads=%u slots=%ux%u bytes=%llu levels:", fi.path,
               pb_sampler_subdiv_name(s, fi.subdiv), pb_sampler_variable_name(s, fi.variable),
               (unsigned)fi.k, (unsigned)fi.quad_count, (unsigned)fi.cols, (unsigned)fi.rows,
               (unsigned long long)fi.bytes);
        for (size_t l = 0; l < fi.level_count; l++)
            printf(" %ux%u", (unsigned)fi.levels[l].width, (unsigned)fi.levels[l].height);
        printf("\n");
    }
    printf("total texture bytes: %llu\n", total);
    pb_sampler_close(s);
    return cli_print_bake_coverage(path);
}

int cmd_info(int argc, char **argv)
{
    const char *path = NULL;
    cli_args args;
    cli_args_init(&args, "info", argc, argv);
    while (cli_args_next(&args)) {
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : CLI_EXIT_OK;
        } else if (cli_args_positional(&args, "file or bake", &path)) {
            /* taken, or a second one refused */
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }
    if (!path)
        return cli_usage_error(&args, "no file given (usage: paintbake info FILE|OUT)");
    int handled = 0, status = cli_info_asset(path, &handled); /* a mesh or a scene */
    if (handled)
        return status;
    struct stat st;
    size_t n = strlen(path);
    int is_bake = (stat(path, &st) == 0 && S_ISDIR(st.st_mode)) ||
                  (n >= 5 && strcmp(path + n - 5, ".json") == 0);
    fflush(stdout);
    return is_bake ? info_bake(path) : info_texture(path);
}
