/* The text output of `paintbake dice` (see dice_output.h).
 *
 * Work is cut into units of a few thousand grid points so that the ordered
 * writer (cli_ordered_writer.c) can dice and format units on several threads while
 * writing them in ptex order.  Quads of up to 65536 points (rate 256) are
 * diced whole with pb_subdiv_dice, small ones grouped into one unit; a bigger
 * quad is cut into bands of rows evaluated with pb_subdiv_eval at the (u,v)
 * pb_grid_point_uv gives, so memory stays bounded even at rate 4096. */
#include "dice_output.h"

#include "cli_util.h"

#include <stdlib.h>
#include <string.h>

/* Quads are grouped into units of about GROUP_POINTS points (small enough
 * that a mesh of a few quads still spreads over the threads); a quad of up to
 * WHOLE_QUAD_POINTS points is diced whole; bigger ones go in bands of rows of
 * about GROUP_POINTS points. */
enum { GROUP_POINTS = 16384, WHOLE_QUAD_POINTS = 65536, MAP_UNIT_QUADS = 65536 };

const char *cli_boundary_name(pb_boundary_interp boundary)
{
    switch (boundary) {
    case PB_BOUNDARY_NONE:
        return "none";
    case PB_BOUNDARY_EDGE_AND_CORNER:
        return "edge-and-corner";
    case PB_BOUNDARY_EDGE_ONLY:
        return "edge-only";
    }
    return "unknown";
}

const char *cli_crease_method_name(pb_crease_method method)
{
    switch (method) {
    case PB_CREASE_UNIFORM:
        return "normal";
    case PB_CREASE_CHAIKIN:
        return "chaikin";
    }
    return "unknown";
}

const char *cli_triangle_rule_name(pb_triangle_rule rule)
{
    switch (rule) {
    case PB_TRIANGLES_CATMARK:
        return "catmark";
    case PB_TRIANGLES_SMOOTH:
        return "smooth";
    }
    return "unknown";
}

const char *cli_setting_source_name(cli_setting_source source)
{
    switch (source) {
    case CLI_SETTING_DEFAULT:
        return "default";
    case CLI_SETTING_TAG:
        return "tag";
    case CLI_SETTING_COMMAND_LINE:
        return "command-line";
    }
    return "unknown";
}

pb_result cli_dice_write_header(FILE *out, const pb_subdiv *subdiv,
                                const cli_setting_sources *sources, uint32_t rate,
                                const char *mode_name, pb_error *err)
{
    const pb_mesh_settings *s = &pb_subdiv_mesh(subdiv)->settings;
    int n = fprintf(
        out, "# paintbake dice: boundary=%s(%s) creasemethod=%s(%s) triangles=%s(%s)",
        cli_boundary_name(s->boundary), cli_setting_source_name(sources->boundary),
        cli_crease_method_name(s->crease_method), cli_setting_source_name(sources->crease_method),
        cli_triangle_rule_name(s->triangles), cli_setting_source_name(sources->triangles));
    if (n >= 0 && rate > 0)
        n = fprintf(out, " rate=%u", (unsigned)rate);
    if (n >= 0)
        n = fprintf(out, " mode=%s\n", mode_name);
    if (n < 0)
        return pb_error_set(err, PB_ERR_IO, NULL, 0, "cannot write output");
    return PB_OK;
}

/* ---- dicing units ------------------------------------------------------ */

typedef struct dice_job {
    const pb_subdiv *subdiv;
    uint32_t rate;
    pb_sample_mode mode;
    size_t quad_count;
    size_t row_points;     /* points per grid row */
    size_t rows;           /* rows per quad */
    size_t quads_per_unit; /* > 0: units are groups of whole quads */
    size_t rows_per_unit;  /* else: units are bands of one quad's rows */
    size_t bands_per_quad;
    size_t max_points; /* largest number of points one call evaluates */
} dice_job;

typedef struct dice_thread {
    pb_dice_workspace *workspace;
    double *P, *dPdu, *dPdv, *uv;
    size_t quads, holes, points;
} dice_thread;

static pb_result format_hole(const dice_job *job, uint32_t ptex, cli_text *text, pb_error *err)
{
    uint32_t face = 0, quad = 0;
    pb_result r = pb_subdiv_ptex_quad(job->subdiv, ptex, &face, &quad, err);
    if (r != PB_OK)
        return r;
    cli_text_printf(text, "# hole ptexface %u controlface %u subquad %u\n", (unsigned)ptex,
                    (unsigned)face, (unsigned)quad);
    return PB_OK;
}

static void format_points(const dice_job *job, const dice_thread *t, uint32_t ptex,
                          size_t first_index, size_t count, cli_text *text)
{
    for (size_t i = 0; i < count; i++) {
        double u, v;
        pb_grid_point_uv(job->rate, job->mode, first_index + i, &u, &v);
        if (cli_text_reserve(text, 13 * 32) == NULL)
            return;
        cli_text_u32(text, ptex);
        const double values[11] = {u,
                                   v,
                                   t->P[3 * i],
                                   t->P[3 * i + 1],
                                   t->P[3 * i + 2],
                                   t->dPdu[3 * i],
                                   t->dPdu[3 * i + 1],
                                   t->dPdu[3 * i + 2],
                                   t->dPdv[3 * i],
                                   t->dPdv[3 * i + 1],
                                   t->dPdv[3 * i + 2]};
        for (int k = 0; k < 11; k++) {
            text->data[text->size++] = ' ';
            cli_text_g9(text, values[k]);
        }
        text->data[text->size++] = '\n';
    }
}

static pb_result format_unit(void *user, void *state, size_t unit, cli_text *text, pb_error *err)
{
    const dice_job *job = user;
    dice_thread *t = state;
    pb_grid grid = {t->P, t->dPdu, t->dPdv, NULL};
    if (job->quads_per_unit > 0) {
        size_t first = unit * job->quads_per_unit;
        size_t end = first + job->quads_per_unit;
        if (end > job->quad_count)
            end = job->quad_count;
        size_t count = pb_grid_point_count(job->rate, job->mode);
        for (size_t q = first; q < end; q++) {
            uint32_t ptex = (uint32_t)q;
            if (!pb_subdiv_ptex_has_surface(job->subdiv, ptex)) {
                pb_result r = format_hole(job, ptex, text, err);
                if (r != PB_OK)
                    return r;
                t->holes++;
                continue;
            }
            pb_result r =
                pb_subdiv_dice(job->subdiv, ptex, job->rate, job->mode, t->workspace, &grid, err);
            if (r != PB_OK) {
                pb_error_set_where(err, "ptex face %u", (unsigned)ptex);
                return r;
            }
            format_points(job, t, ptex, 0, count, text);
            t->quads++;
            t->points += count;
        }
        return PB_OK;
    }

    uint32_t ptex = (uint32_t)(unit / job->bands_per_quad);
    size_t band = unit % job->bands_per_quad;
    if (!pb_subdiv_ptex_has_surface(job->subdiv, ptex)) {
        if (band != 0)
            return PB_OK;
        t->holes++;
        return format_hole(job, ptex, text, err);
    }
    size_t row0 = band * job->rows_per_unit;
    size_t row1 = row0 + job->rows_per_unit;
    if (row1 > job->rows)
        row1 = job->rows;
    size_t first_index = row0 * job->row_points;
    size_t count = (row1 - row0) * job->row_points;
    for (size_t i = 0; i < count; i++)
        pb_grid_point_uv(job->rate, job->mode, first_index + i, &t->uv[2 * i], &t->uv[2 * i + 1]);
    pb_result r = pb_subdiv_eval(job->subdiv, ptex, count, t->uv, t->workspace, &grid, err);
    if (r != PB_OK) {
        pb_error_set_where(err, "ptex face %u", (unsigned)ptex);
        return r;
    }
    format_points(job, t, ptex, first_index, count, text);
    if (band == 0)
        t->quads++;
    t->points += count;
    return PB_OK;
}

static void thread_free(dice_thread *t)
{
    pb_dice_workspace_destroy(t->workspace);
    free(t->P);
    free(t->dPdu);
    free(t->dPdv);
    free(t->uv);
}

pb_result cli_dice_write(FILE *out, const pb_subdiv *subdiv, const cli_setting_sources *sources,
                         uint32_t rate, pb_sample_mode mode, unsigned thread_count,
                         cli_dice_stats *stats, pb_error *err)
{
    if (rate < 1 || rate > PB_MAX_DICE_RATE)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "rate %u is out of range 1..%u",
                            (unsigned)rate, (unsigned)PB_MAX_DICE_RATE);
    dice_job job;
    memset(&job, 0, sizeof job);
    job.subdiv = subdiv;
    job.rate = rate;
    job.mode = mode;
    job.quad_count = pb_subdiv_quad_count(subdiv);
    job.row_points = mode == PB_SAMPLE_VERTICES ? (size_t)rate + 1 : rate;
    job.rows = job.row_points;
    size_t quad_points = pb_grid_point_count(rate, mode);
    size_t unit_count;
    if (quad_points <= WHOLE_QUAD_POINTS) {
        job.quads_per_unit = quad_points >= GROUP_POINTS ? 1 : GROUP_POINTS / quad_points;
        unit_count = (job.quad_count + job.quads_per_unit - 1) / job.quads_per_unit;
        job.max_points = quad_points;
    } else {
        job.rows_per_unit = GROUP_POINTS / job.row_points;
        if (job.rows_per_unit == 0)
            job.rows_per_unit = 1;
        job.bands_per_quad = (job.rows + job.rows_per_unit - 1) / job.rows_per_unit;
        unit_count = job.quad_count * job.bands_per_quad;
        job.max_points = job.rows_per_unit * job.row_points;
    }
    if (thread_count < 1)
        thread_count = 1;
    if ((size_t)thread_count > unit_count && unit_count > 0)
        thread_count = (unsigned)unit_count;

    pb_result r = cli_dice_write_header(out, subdiv, sources, rate,
                                        mode == PB_SAMPLE_VERTICES ? "vertices" : "centers", err);
    if (r != PB_OK)
        return r;

    dice_thread *threads = calloc(thread_count, sizeof *threads);
    void **states = calloc(thread_count, sizeof *states);
    if (threads == NULL || states == NULL)
        r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    for (unsigned i = 0; r == PB_OK && i < thread_count; i++) {
        dice_thread *t = &threads[i];
        states[i] = t;
        r = pb_dice_workspace_create(&t->workspace, err);
        if (r != PB_OK)
            break;
        t->P = malloc(job.max_points * 3 * sizeof(double));
        t->dPdu = malloc(job.max_points * 3 * sizeof(double));
        t->dPdv = malloc(job.max_points * 3 * sizeof(double));
        if (job.quads_per_unit == 0)
            t->uv = malloc(job.max_points * 2 * sizeof(double));
        if (!t->P || !t->dPdu || !t->dPdv || (job.quads_per_unit == 0 && !t->uv))
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    }
    if (r == PB_OK)
        r = cli_write_units_ordered(out, unit_count, thread_count, format_unit, &job, states, err);

    cli_dice_stats total = {0, 0, 0};
    if (threads) {
        for (unsigned i = 0; i < thread_count; i++) {
            total.quads += threads[i].quads;
            total.holes += threads[i].holes;
            total.points += threads[i].points;
            thread_free(&threads[i]);
        }
    }
    free(threads);
    free(states);
    if (stats)
        *stats = total;
    return r;
}

static pb_result format_map_unit(void *user, void *state, size_t unit, cli_text *text,
                                 pb_error *err)
{
    (void)state;
    const pb_subdiv *subdiv = user;
    size_t quad_count = pb_subdiv_quad_count(subdiv);
    size_t first = unit * MAP_UNIT_QUADS;
    size_t end = first + MAP_UNIT_QUADS < quad_count ? first + MAP_UNIT_QUADS : quad_count;
    for (size_t p = first; p < end; p++) {
        uint32_t face = 0, quad = 0;
        pb_result r = pb_subdiv_ptex_quad(subdiv, (uint32_t)p, &face, &quad, err);
        if (r != PB_OK)
            return r;
        cli_text_u32(text, (uint32_t)p);
        cli_text_append(text, " ", 1);
        cli_text_u32(text, face);
        cli_text_append(text, " ", 1);
        cli_text_u32(text, quad);
        cli_text_append(text, "\n", 1);
    }
    return PB_OK;
}

pb_result cli_dice_write_map(FILE *out, const pb_subdiv *subdiv, const cli_setting_sources *sources,
                             pb_error *err)
{
    pb_result r = cli_dice_write_header(out, subdiv, sources, 0, "map", err);
    if (r != PB_OK)
        return r;
    size_t quad_count = pb_subdiv_quad_count(subdiv);
    size_t unit_count = (quad_count + MAP_UNIT_QUADS - 1) / MAP_UNIT_QUADS;
    return cli_write_units_ordered(out, unit_count, 1, format_map_unit, (void *)subdiv, NULL, err);
}
