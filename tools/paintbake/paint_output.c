/* The shared paint listing of `paintbake eval` and `paintbake sample`
 * (paint_output.h).  Quads are grouped into units of about UNIT_POINTS
 * points, shaded and formatted on several threads (one shader workspace
 * each) and written in ptex order by the ordered writer, so the output is
 * the same for every thread count. */
#define _POSIX_C_SOURCE 200809L
#include "paint_output.h"

#include "cli_util.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { UNIT_POINTS = 16384 };

typedef struct listing_job {
    const cli_paint_listing *listing;
    uint32_t channels;
    size_t quad_count, quads_per_unit, points;
} listing_job;

typedef struct listing_thread {
    pb_shader_workspace *workspace;
    float *values;
} listing_thread;

static pb_result format_unit(void *user, void *state, size_t unit, cli_text *text, pb_error *err)
{
    const listing_job *job = user;
    const cli_paint_listing *l = job->listing;
    listing_thread *t = state;
    size_t first = unit * job->quads_per_unit, end = first + job->quads_per_unit;
    if (end > job->quad_count)
        end = job->quad_count;
    const uint32_t stride = job->channels + 1;
    for (size_t q = first; q < end; q++) {
        uint32_t ptex = (uint32_t)q;
        int hole = 0;
        uint32_t face = 0, quad = 0;
        pb_result r = l->hole(l->hole_user, ptex, &hole, &face, &quad, err);
        if (r != PB_OK)
            return r;
        if (hole) {
            cli_text_printf(text, "# hole ptexface %u controlface %u subquad %u\n", (unsigned)ptex,
                            (unsigned)face, (unsigned)quad);
            continue;
        }
        r = pb_shader_shade_grid(l->shader, l->subdiv, ptex, l->rate, l->mode, l->variable,
                                 t->workspace, t->values, err);
        if (r != PB_OK) {
            if (err && err->where[0] == '\0')
                pb_error_set_where(err, "ptex face %u", (unsigned)ptex);
            return r;
        }
        for (size_t k = 0; k < job->points; k++) {
            double u, v;
            pb_grid_point_uv(l->rate, l->mode, k, &u, &v);
            if (cli_text_reserve(text, (size_t)(stride + 3) * 32) == NULL)
                return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
            cli_text_u32(text, ptex);
            text->data[text->size++] = ' ';
            cli_text_g9(text, u);
            text->data[text->size++] = ' ';
            cli_text_g9(text, v);
            for (uint32_t c = 0; c < stride; c++) {
                text->data[text->size++] = ' ';
                cli_text_g9(text, (double)t->values[k * stride + c]);
            }
            text->data[text->size++] = '\n';
        }
    }
    return PB_OK;
}

static pb_result write_to(FILE *out, const listing_job *job, size_t unit_count,
                          unsigned thread_count, void **states, pb_error *err)
{
    const cli_paint_listing *l = job->listing;
    static char out_buffer[1 << 20];
    setvbuf(out, out_buffer, _IOFBF, sizeof out_buffer);
    if (fprintf(out, "# paintbake paint: subdiv=%s var=%s channels=%u rate=%u mode=%s\n",
                pb_shader_subdiv_name(l->shader, l->subdiv),
                pb_shader_variable_name(l->shader, l->variable), (unsigned)job->channels,
                (unsigned)l->rate, l->mode == PB_SAMPLE_VERTICES ? "vertices" : "centers") < 0)
        return pb_error_set(err, PB_ERR_IO, NULL, 0, "cannot write output");
    return cli_write_units_ordered(out, unit_count, thread_count, format_unit, (void *)job, states,
                                   err);
}

pb_result cli_paint_listing_write(const cli_paint_listing *l, pb_error *err)
{
    listing_job job = {l, pb_shader_variable_channels(l->shader, l->variable),
                       pb_shader_quad_count(l->shader, l->subdiv), 0,
                       pb_grid_point_count(l->rate, l->mode)};
    job.quads_per_unit = job.points >= UNIT_POINTS ? 1 : UNIT_POINTS / job.points;
    size_t unit_count = (job.quad_count + job.quads_per_unit - 1) / job.quads_per_unit;
    unsigned thread_count = l->thread_count ? l->thread_count : 1;
    if (thread_count > unit_count)
        thread_count = unit_count ? (unsigned)unit_count : 1;

    pb_result r = PB_OK;
    listing_thread *threads = calloc(thread_count, sizeof(*threads));
    void **states = calloc(thread_count, sizeof(*states));
    FILE *out = stdout;
    if (!threads || !states)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    for (unsigned t = 0; r == PB_OK && t < thread_count; t++) {
        threads[t].values = calloc(job.points * (job.channels + 1), sizeof(float));
        if (!threads[t].values)
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
        else
            r = pb_shader_workspace_create(l->shader, &threads[t].workspace, err);
        states[t] = &threads[t];
    }
    pb_output_file *file = NULL;
    if (r == PB_OK && l->output_path)
        r = pb_output_file_open(l->output_path, &file, &out, err);
    if (r == PB_OK) {
        r = write_to(out, &job, unit_count, thread_count, states, err);
        if (file)
            r = pb_output_file_close(file, r, err);
        else if (fflush(out) != 0 && r == PB_OK)
            r = pb_error_set(err, PB_ERR_IO, "<stdout>", 0, "cannot write: %s", strerror(errno));
    }
    if (threads) {
        for (unsigned t = 0; t < thread_count; t++) {
            pb_shader_workspace_destroy(threads[t].workspace);
            free(threads[t].values);
        }
    }
    free(threads);
    free(states);
    return r;
}
