/* `paintbake eval`: live projection paint of one variable on every
 * micropolygon of one subdiv, printed in `paintbake dice` order.
 *
 * The scene is read and the live shader built (depth maps, on --threads
 * threads) before anything is printed, so a bad scene or name writes
 * nothing.  Quads are shaded and formatted on several threads, one shader
 * workspace each, and written in ptex order by the ordered writer, so the
 * output is the same for every thread count.  The header line is the one
 * `paintbake sample` prints for a bake, so the two outputs can be diffed.
 */
#define _POSIX_C_SOURCE 200809L
#include "cli_util.h"
#include "commands.h"

#include <paintbake/paint.h>
#include <paintbake/paintbake.h>
#include <paintbake/scene.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EVAL_MAX_LEVEL 12u
enum { UNIT_POINTS = 16384 };

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake eval SCENE.json --subdiv NAME --var VAR (--level K | --rate N)\n"
            "                      [--vertices] [--threads N] [-o FILE]\n"
            "\n"
            "Evaluates the live projection paint of variable VAR (docs/live-paint.md) on\n"
            "every micropolygon of subdiv NAME of the scene, diced at rate N (or 2^K), and\n"
            "prints, for every quad in ptex order and row by row (v outer, u inner), one line\n"
            "  ptexface u v c_0 ... c_{n-1} coverage\n"
            "(%%.9g): the variable's n channels (its default where nothing paints) and the\n"
            "coverage 1 - prod(1 - w) over all pose-view pairs.  The order is that of\n"
            "'paintbake dice'; a quad without surface prints\n"
            "'# hole ptexface P controlface F subquad k'.  The first line is a header:\n"
            "  # paintbake paint: subdiv=NAME var=VAR channels=n rate=N mode=centers|vertices\n"
            "\n"
            "options:\n"
            "  --subdiv NAME      the subdiv to evaluate (required)\n"
            "  --var VAR          the paint variable (required)\n"
            "  --level K          grid rate 2^K, K in 0..%u\n"
            "  --rate N           grid rate N, N in 1..%u\n"
            "  --vertices         evaluate the (N+1)^2 grid vertices instead of the N^2\n"
            "                     micropolygon centres\n"
            "  --threads N        threads for depth maps and shading (default: all %u cores);\n"
            "                     the output is identical for every N\n"
            "  -o, --output FILE  write to FILE instead of standard output\n"
            "  -h, --help         print this help and exit\n"
            "\n"
            "Exit status: 0 on success, 1 when the scene cannot be read or names an unknown\n"
            "subdiv or variable, 2 on a usage error.\n",
            EVAL_MAX_LEVEL, (unsigned)PB_MAX_DICE_RATE, pb_cpu_count());
}

typedef struct eval_options {
    const char *scene_path, *subdiv_name, *var_name, *output_path;
    int have_level, have_rate, vertices;
    uint32_t level, rate;
    unsigned threads;
} eval_options;

static int parse_options(int argc, char **argv, eval_options *o)
{
    memset(o, 0, sizeof *o);
    o->threads = pb_cpu_count();
    pb_args args;
    pb_args_init(&args, "eval", argc, argv);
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
            if (pb_args_u32(&args, "--level", value, 0, EVAL_MAX_LEVEL, &o->level))
                o->have_level = 1;
        } else if (pb_args_value(&args, "--rate", &value)) {
            if (pb_args_u32(&args, "--rate", value, 1, PB_MAX_DICE_RATE, &o->rate))
                o->have_rate = 1;
        } else if (pb_args_flag(&args, "--vertices")) {
            o->vertices = 1;
        } else if (pb_args_value(&args, "--threads", &value)) {
            if (pb_args_u32(&args, "--threads", value, 1, 1024, &number))
                o->threads = number;
        } else if (pb_args_value(&args, "--output", &value) || pb_args_value(&args, "-o", &value)) {
            if (value && value[0] == '\0')
                pb_usage_error(&args, "--output: empty file name");
            o->output_path = value;
        } else if (pb_args_is_positional(&args)) {
            if (o->scene_path)
                return pb_usage_error(&args, "one scene only (got '%s' and '%s')", o->scene_path,
                                      args.arg);
            o->scene_path = args.arg;
        } else {
            return pb_args_unknown(&args);
        }
        if (args.failed)
            return PB_EXIT_USAGE;
    }
    if (!o->scene_path)
        return pb_usage_error(&args, "no scene given (usage: paintbake eval SCENE.json --subdiv "
                                     "NAME --var VAR --level K)");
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

typedef struct eval_job {
    const pb_shader *shader;
    const pb_subdiv *surface; /* the subdiv's base surface: holes and the ptex map */
    size_t subdiv, variable;
    uint32_t channels, rate;
    pb_sample_mode mode;
    size_t quad_count, quads_per_unit, points;
} eval_job;

typedef struct eval_thread {
    pb_shader_workspace *workspace;
    float *values;
} eval_thread;

static pb_result format_unit(void *user, void *state, size_t unit, pb_text *text, pb_error *err)
{
    const eval_job *job = user;
    eval_thread *t = state;
    size_t first = unit * job->quads_per_unit, end = first + job->quads_per_unit;
    if (end > job->quad_count)
        end = job->quad_count;
    const uint32_t stride = job->channels + 1;
    for (size_t q = first; q < end; q++) {
        uint32_t ptex = (uint32_t)q;
        if (!pb_subdiv_ptex_has_surface(job->surface, ptex)) {
            uint32_t face = 0, quad = 0;
            pb_result r = pb_subdiv_ptex_quad(job->surface, ptex, &face, &quad, err);
            if (r != PB_OK)
                return r;
            pb_text_printf(text, "# hole ptexface %u controlface %u subquad %u\n", (unsigned)ptex,
                           (unsigned)face, (unsigned)quad);
            continue;
        }
        pb_result r = pb_shader_shade_grid(job->shader, job->subdiv, ptex, job->rate, job->mode,
                                           job->variable, t->workspace, t->values, err);
        if (r != PB_OK) {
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

int pb_cmd_eval(int argc, char **argv)
{
    eval_options o;
    int status = parse_options(argc, argv, &o);
    if (status != PB_EXIT_OK)
        return status < 0 ? PB_EXIT_OK : status;

    pb_error err;
    pb_error_clear(&err);
    pb_scene_read_options read_options;
    memset(&read_options, 0, sizeof read_options);
    read_options.diagnostics.warning = pb_print_warning;
    read_options.mesh.diagnostics.warning = pb_print_warning;
    pb_scene *scene = NULL;
    if (pb_scene_read(o.scene_path, &read_options, &scene, &err) != PB_OK)
        return pb_report_error(&err);

    eval_job job;
    memset(&job, 0, sizeof job);
    int exit_code = PB_EXIT_OK;
    pb_shader *shader = NULL;
    eval_thread *threads = NULL;
    void **states = NULL;
    FILE *out = stdout;
    unsigned thread_count = 0;
    pb_result r = pb_scene_subdiv_index(scene, o.subdiv_name, &job.subdiv, &err);
    if (r == PB_OK)
        r = pb_scene_variable_index(scene, o.var_name, &job.variable, &err);
    if (r != PB_OK) {
        if (err.file[0] == '\0')
            snprintf(err.file, sizeof err.file, "%s", o.scene_path);
        exit_code = pb_report_error(&err);
        goto done;
    }
    pb_live_options live_options;
    memset(&live_options, 0, sizeof live_options);
    live_options.thread_count = o.threads;
    if (pb_shader_create_live(scene, &live_options, &shader, &err) != PB_OK) {
        exit_code = pb_report_error(&err);
        goto done;
    }
    job.shader = shader;
    job.surface = scene->subdivs[job.subdiv].subdiv;
    job.channels = scene->variables[job.variable].channels;
    job.rate = o.rate;
    job.mode = o.vertices ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
    job.quad_count = pb_subdiv_quad_count(job.surface);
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
            if (threads[t].values)
                pb_error_set(&err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
            exit_code = pb_report_error(&err);
            goto done;
        }
        states[t] = &threads[t];
    }

    if (o.output_path) {
        out = fopen(o.output_path, "wb");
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
                scene->subdivs[job.subdiv].name, scene->variables[job.variable].name,
                (unsigned)job.channels, (unsigned)job.rate,
                o.vertices ? "vertices" : "centers") < 0)
        r = pb_error_set(&err, PB_ERR_IO, NULL, 0, "cannot write output");
    else
        r = pb_write_units_ordered(out, unit_count, thread_count, format_unit, &job, states, &err);
    if (fflush(out) != 0 && r == PB_OK)
        r = pb_error_set(&err, PB_ERR_IO, o.output_path ? o.output_path : "<stdout>", 0,
                         "cannot write: %s", strerror(errno));
    if (out != stdout && fclose(out) != 0 && r == PB_OK)
        r = pb_error_set(&err, PB_ERR_IO, o.output_path, 0, "cannot write: %s", strerror(errno));
    out = stdout;
    if (r != PB_OK) {
        if (o.output_path)
            remove(o.output_path);
        if (err.file[0] == '\0')
            snprintf(err.file, sizeof err.file, "%s", o.scene_path);
        exit_code = pb_report_error(&err);
    }

done:
    if (out != stdout)
        fclose(out);
    if (threads) {
        for (unsigned t = 0; t < thread_count; t++) {
            pb_shader_workspace_destroy(threads[t].workspace);
            free(threads[t].values);
        }
    }
    free(threads);
    free(states);
    pb_shader_destroy(shader);
    pb_scene_destroy(scene);
    return exit_code;
}
