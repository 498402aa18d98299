/* `paintbake sample`: baked paint of one variable on every micropolygon of
 * one subdiv, read through the sampler (paintbake/sampler.h) and printed in
 * exactly the format and order of `paintbake eval`, so that the two outputs
 * can be diffed: the same header line, the same `# hole` lines, %.9g.
 *
 * The bake is shaded through the pb_shader interface (the sampler's
 * "baked" backend), the same calls `paintbake eval` makes on the live
 * shader; quads are formatted on several threads and written in ptex order
 * by the ordered writer, so the output is the same for every thread count.
 */
#define _POSIX_C_SOURCE 200809L
#include "cli_util.h"
#include "commands.h"

#include <paintbake/paint.h>
#include <paintbake/paintbake.h>
#include <paintbake/sampler.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define SAMPLE_MAX_LEVEL 12u
enum { UNIT_POINTS = 16384 };

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake sample OUT --subdiv NAME --var VAR (--level K | --rate N)\n"
            "                        [--vertices] [--threads N] [--cache-mb M] [-o FILE]\n"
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
            "  -o, --output FILE  write to FILE instead of standard output (through a\n"
            "                     temporary file: on failure FILE is left as it was)\n"
            "  -h, --help         print this help and exit\n"
            "\n"
            "Exit status: 0 on success, 1 when the bake cannot be read or names no such\n"
            "subdiv or variable, 2 on a usage error.\n",
            SAMPLE_MAX_LEVEL, (unsigned)PB_MAX_DICE_RATE, pb_cpu_count());
}

typedef struct sample_options {
    const char *bake_path, *subdiv_name, *var_name, *output_path;
    int have_level, have_rate, vertices;
    uint32_t level, rate, cache_mb;
    unsigned threads;
} sample_options;

static int parse_options(int argc, char **argv, sample_options *o)
{
    memset(o, 0, sizeof *o);
    o->threads = pb_cpu_count();
    pb_args args;
    pb_args_init(&args, "sample", argc, argv);
    while (pb_args_next(&args)) {
        const char *value = NULL;
        uint32_t number = 0;
        if (pb_args_flag(&args, "--help") || pb_args_flag(&args, "-h")) {
            if (args.failed)
                return PB_EXIT_USAGE;
            print_help(stdout);
            return -1;
        } else if (pb_args_value(&args, "--subdiv", &value)) {
            o->subdiv_name = value;
        } else if (pb_args_value(&args, "--var", &value)) {
            o->var_name = value;
        } else if (pb_args_value(&args, "--level", &value)) {
            if (pb_args_u32(&args, "--level", value, 0, SAMPLE_MAX_LEVEL, &o->level))
                o->have_level = 1;
        } else if (pb_args_value(&args, "--rate", &value)) {
            if (pb_args_u32(&args, "--rate", value, 1, PB_MAX_DICE_RATE, &o->rate))
                o->have_rate = 1;
        } else if (pb_args_flag(&args, "--vertices")) {
            o->vertices = 1;
        } else if (pb_args_value(&args, "--threads", &value)) {
            if (pb_args_u32(&args, "--threads", value, 1, 1024, &number))
                o->threads = number;
        } else if (pb_args_value(&args, "--cache-mb", &value)) {
            pb_args_u32(&args, "--cache-mb", value, 1, 1u << 20, &o->cache_mb);
        } else if (pb_args_value(&args, "--output", &value) || pb_args_value(&args, "-o", &value)) {
            if (value && value[0] == '\0')
                pb_usage_error(&args, "--output: empty file name");
            o->output_path = value;
        } else if (pb_args_is_positional(&args)) {
            if (o->bake_path)
                return pb_usage_error(&args, "one bake only (got '%s' and '%s')", o->bake_path,
                                      args.arg);
            o->bake_path = args.arg;
        } else {
            return pb_args_unknown(&args);
        }
        if (args.failed)
            return PB_EXIT_USAGE;
    }
    if (!o->bake_path)
        return pb_usage_error(&args, "no bake given (usage: paintbake sample OUT --subdiv NAME "
                                     "--var VAR --level K)");
    if (!o->subdiv_name)
        return pb_usage_error(&args, "--subdiv NAME is required");
    if (!o->var_name)
        return pb_usage_error(&args, "--var VAR is required");
    if (o->have_level && o->have_rate)
        return pb_usage_error(&args, "give --level or --rate, not both");
    if (!o->have_level && !o->have_rate)
        return pb_usage_error(&args, "give --level K or --rate N");
    if (o->have_level)
        o->rate = 1u << o->level;
    return PB_EXIT_OK;
}

typedef struct sample_job {
    const pb_sampler *sampler;
    const pb_shader *shader;
    size_t subdiv, variable;
    uint32_t channels, rate;
    pb_sample_mode mode;
    size_t quad_count, quads_per_unit, points;
} sample_job;

typedef struct sample_thread {
    pb_shader_workspace *workspace;
    float *values;
} sample_thread;

static pb_result format_unit(void *user, void *state, size_t unit, pb_text *text, pb_error *err)
{
    const sample_job *job = user;
    sample_thread *t = state;
    size_t first = unit * job->quads_per_unit, end = first + job->quads_per_unit;
    if (end > job->quad_count)
        end = job->quad_count;
    const uint32_t stride = job->channels + 1;
    for (size_t q = first; q < end; q++) {
        uint32_t ptex = (uint32_t)q;
        pb_sampler_quad rec;
        pb_result r = pb_sampler_get_quad(job->sampler, job->subdiv, ptex, &rec, err);
        if (r != PB_OK)
            return r;
        if (rec.k < 0) {
            pb_text_printf(text, "# hole ptexface %u controlface %u subquad %u\n", (unsigned)ptex,
                           (unsigned)rec.face, (unsigned)rec.quad);
            continue;
        }
        r = pb_shader_shade_grid(job->shader, job->subdiv, ptex, job->rate, job->mode,
                                 job->variable, t->workspace, t->values, err);
        if (r != PB_OK) {
            if (err && err->where[0] == '\0')
                pb_error_set_where(err, "ptex face %u", (unsigned)ptex);
            return r;
        }
        for (size_t k = 0; k < job->points; k++) {
            double u, v;
            pb_grid_point_uv(job->rate, job->mode, k, &u, &v);
            if (pb_text_reserve(text, (size_t)(stride + 3) * 32) == NULL)
                return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
            pb_text_u32(text, ptex);
            text->data[text->size++] = ' ';
            pb_text_g9(text, u);
            text->data[text->size++] = ' ';
            pb_text_g9(text, v);
            for (uint32_t c = 0; c < stride; c++) {
                text->data[text->size++] = ' ';
                pb_text_g9(text, (double)t->values[k * stride + c]);
            }
            text->data[text->size++] = '\n';
        }
    }
    return PB_OK;
}

int pb_cmd_sample(int argc, char **argv)
{
    sample_options o;
    int status = parse_options(argc, argv, &o);
    if (status != PB_EXIT_OK)
        return status < 0 ? PB_EXIT_OK : status;

    pb_error err;
    pb_error_clear(&err);
    pb_sampler_options sampler_options;
    memset(&sampler_options, 0, sizeof sampler_options);
    sampler_options.cache_bytes = (size_t)o.cache_mb << 20;
    pb_sampler *sampler = NULL;
    if (pb_sampler_open(o.bake_path, &sampler_options, &sampler, &err) != PB_OK)
        return pb_report_error(&err);

    sample_job job;
    memset(&job, 0, sizeof job);
    int exit_code = PB_EXIT_OK;
    pb_shader *shader = NULL;
    sample_thread *threads = NULL;
    void **states = NULL;
    FILE *out = stdout;
    char *tmp_path = NULL;
    unsigned thread_count = 0;
    pb_result r = pb_sampler_find_subdiv(sampler, o.subdiv_name, &job.subdiv, &err);
    if (r == PB_OK)
        r = pb_sampler_find_variable(sampler, o.var_name, &job.variable, &err);
    if (r == PB_OK)
        r = pb_sampler_create_shader(sampler, &shader, &err);
    if (r != PB_OK) {
        exit_code = pb_report_error(&err);
        goto done;
    }
    job.sampler = sampler;
    job.shader = shader;
    job.channels = pb_sampler_variable_channels(sampler, job.variable);
    job.rate = o.rate;
    job.mode = o.vertices ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
    job.quad_count = pb_sampler_quad_count(sampler, job.subdiv);
    job.points = pb_grid_point_count(job.rate, job.mode);
    job.quads_per_unit = job.points >= UNIT_POINTS ? 1 : UNIT_POINTS / job.points;
    size_t unit_count = (job.quad_count + job.quads_per_unit - 1) / job.quads_per_unit;

    thread_count = o.threads;
    if (thread_count > unit_count)
        thread_count = unit_count ? (unsigned)unit_count : 1;
    threads = calloc(thread_count, sizeof *threads);
    states = calloc(thread_count, sizeof *states);
    if (!threads || !states) {
        pb_error_set(&err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
        exit_code = pb_report_error(&err);
        goto done;
    }
    for (unsigned t = 0; t < thread_count; t++) {
        threads[t].values = calloc(job.points * (job.channels + 1), sizeof(float));
        if (!threads[t].values ||
            pb_shader_workspace_create(shader, &threads[t].workspace, &err) != PB_OK) {
            if (!threads[t].values)
                pb_error_set(&err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
            exit_code = pb_report_error(&err);
            goto done;
        }
        states[t] = &threads[t];
    }

    /* Texture files are opened and read lazily, so a damaged bake can fail
     * half way through: -o FILE is written to a temporary file beside it and
     * renamed over it only when everything was written, so a failure leaves
     * an existing FILE untouched. */
    if (o.output_path) {
        size_t n = strlen(o.output_path) + 32;
        tmp_path = malloc(n);
        if (!tmp_path) {
            pb_error_set(&err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
            exit_code = pb_report_error(&err);
            goto done;
        }
        snprintf(tmp_path, n, "%s.pbtmp-%ld", o.output_path, (long)getpid());
        out = fopen(tmp_path, "wb");
        if (!out) {
            out = stdout;
            pb_error_set(&err, PB_ERR_IO, o.output_path, 0, "cannot create: %s", strerror(errno));
            exit_code = pb_report_error(&err);
            goto done;
        }
    }
    static char out_buffer[1 << 20];
    setvbuf(out, out_buffer, _IOFBF, sizeof out_buffer);
    if (fprintf(out, "# paintbake paint: subdiv=%s var=%s channels=%u rate=%u mode=%s\n",
                pb_sampler_subdiv_name(sampler, job.subdiv),
                pb_sampler_variable_name(sampler, job.variable), (unsigned)job.channels,
                (unsigned)job.rate, o.vertices ? "vertices" : "centers") < 0)
        r = pb_error_set(&err, PB_ERR_IO, NULL, 0, "cannot write output");
    else
        r = pb_write_units_ordered(out, unit_count, thread_count, format_unit, &job, states, &err);
    if (fflush(out) != 0 && r == PB_OK)
        r = pb_error_set(&err, PB_ERR_IO, o.output_path ? o.output_path : "<stdout>", 0,
                         "cannot write: %s", strerror(errno));
    if (out != stdout && fclose(out) != 0 && r == PB_OK)
        r = pb_error_set(&err, PB_ERR_IO, o.output_path, 0, "cannot write: %s", strerror(errno));
    out = stdout;
    if (r == PB_OK && tmp_path && rename(tmp_path, o.output_path) != 0)
        r = pb_error_set(&err, PB_ERR_IO, o.output_path, 0, "cannot write: %s", strerror(errno));
    if (r != PB_OK) {
        if (tmp_path)
            remove(tmp_path);
        exit_code = pb_report_error(&err);
    }

done:
    if (out != stdout) {
        fclose(out);
        remove(tmp_path);
    }
    free(tmp_path);
    if (threads) {
        for (unsigned t = 0; t < thread_count; t++) {
            pb_shader_workspace_destroy(threads[t].workspace);
            free(threads[t].values);
        }
    }
    free(threads);
    free(states);
    pb_shader_destroy(shader);
    pb_sampler_close(sampler);
    return exit_code;
}
