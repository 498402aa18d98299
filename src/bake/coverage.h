/* Private to src/bake: the coverage report of a bake (coverage.c), what
 * share of each subdiv's surface some view paints, per variable, and which
 * quads no view reaches (docs/bake-format.md, section 5, "coverage").
 *
 * Every quad stored into the bake, shaded or reused, is measured from its
 * finest level as stored (pb_bake_cover_quad, on whichever thread
 * stores it, into the quad's own slots); the totals are summed in ptex
 * order at the end, so the figures are the same for any thread count and
 * for a full or an incremental bake. */
#ifndef PB_BAKE_COVERAGE_H
#define PB_BAKE_COVERAGE_H

#include "bake/run.h"

#include <stdint.h>

typedef struct bake_coverage_subdiv {
    double *area;     /* [ptex]: limit-surface area of the quad */
    double *painted;  /* [ptex * V + v]: area of its painted texels */
    uint8_t *reached; /* [ptex * V + v]: 1 when some texel is painted */
    uint8_t *stored;  /* [ptex]: 1 once the quad is in this bake */
} bake_coverage_subdiv;

typedef struct bake_coverage {
    size_t var_count, sub_count;
    bake_coverage_subdiv *subs;
} bake_coverage;

/* Per subdiv and variable, the totals pb_bake_cover_totals sums (the
 * manifest's record, bake/manifest.h). */
typedef pb_bake_manifest_coverage bake_coverage_total;

pb_result pb_bake_cover_init(bake_coverage *c, const bake_plan *plan, pb_error *err);
void pb_bake_cover_free(bake_coverage *c);

/* Measures quad (s, ptex) from the finest level of each variable in `qs`:
 * the area of every texel of level K (its cell of the quad's (u, v)
 * square, or the half and quarter cells at the borders for vertices),
 * which of them are painted once their coverage is rounded to the stored
 * data type, and whether any is.  Safe on several threads for distinct
 * quads. */
pb_result pb_bake_cover_quad(bake_coverage *c, const bake_plan *plan, size_t s, uint32_t ptex,
                             const quad_scratch *qs, pb_error *err);

/* Whether the old bake's coverage records of subdiv `os` hold the per-quad
 * figures (a bake of this build writes them), for every variable. */
int pb_bake_cover_old_available(const pb_manifest_subdiv *os, size_t var_count);
/* Quad (s, ptex), reused from the old bake with the same texels and
 * geometry, takes its figures from the old records (which
 * pb_bake_cover_old_available accepted): the same numbers its measure
 * would give, without its texels. */
void pb_bake_cover_from_old(bake_coverage *c, const bake_plan *plan, size_t s, uint32_t ptex,
                            const pb_manifest_subdiv *os);

/* The totals of subdiv s, variable v over the quads stored, and the
 * per-quad figures (quad_painted -1: none painted); free out->unreached,
 * out->quad_area and out->quad_painted. */
pb_result pb_bake_cover_totals(const bake_coverage *c, const bake_plan *plan, size_t s, size_t v,
                               bake_coverage_total *out, pb_error *err);

#endif
