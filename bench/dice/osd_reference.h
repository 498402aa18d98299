/* The OpenSubdiv side of bench_dice, behind a C interface so the harness
 * (bench_dice.c) stays C11 and builds without OpenSubdiv.  Compiled only
 * when libosd-dev is present (PB_BENCH_HAVE_OSD). */
#ifndef PB_BENCH_OSD_REFERENCE_H
#define PB_BENCH_OSD_REFERENCE_H

#include "paintbake/mesh.h"

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Far::TopologyRefiner::RefineUniform to `level` + PrimvarRefiner::Interpolate
 * of positions through every level + PrimvarRefiner::Limit (position and both
 * tangents) at the last level, all in doubles, one thread. */
typedef struct osd_uniform_result {
    double create_s;        /* TopologyRefinerFactory::Create (level 0) */
    double refine_s;        /* RefineUniform */
    double interpolate_s;   /* Interpolate, levels 1..level */
    double limit_s;         /* Limit at the last level */
    size_t refined_faces;   /* faces of the last level */
    size_t unique_vertices; /* vertices of the last level = limit points computed */
    double refine_cpu_s;    /* CPU time (user + system) of Create + RefineUniform */
    double primvar_cpu_s;   /* CPU time of Interpolate + Limit */
    double rss_mb;          /* resident memory added by the refiner and the buffers */
    double checksum;        /* keeps the work observable */
} osd_uniform_result;

/* Returns 0 on success, else writes a message into `message`. */
int osd_run_uniform(const pb_mesh *mesh, int level, osd_uniform_result *out, char *message,
                    size_t message_size);

/* A level-0 TopologyRefiner and a Bfr::RefinerSurfaceFactory (its cache
 * kept across runs) for per-face evaluation.  `approx_level` 0 keeps Bfr's
 * default options (what a renderer uses: Gregory patches within 2^-2 of an
 * extraordinary vertex); 1..10 sets both approximation levels, 10 being as
 * close to the exact limit surface as Bfr gets. */
typedef struct osd_bfr osd_bfr;

osd_bfr *osd_bfr_create(const pb_mesh *mesh, int approx_level, char *message, size_t message_size);
void osd_bfr_destroy(osd_bfr *bfr);

typedef struct osd_bfr_result {
    double seconds;
    double cpu_s;  /* CPU time (user + system) */
    size_t points; /* grid points evaluated (ptex faces with a surface * grid size) */
    double checksum;
} osd_bfr_result;

/* Evaluates every ptex face's grid at `rate` with Bfr::Surface (position,
 * both derivatives, and the unit normal so the outputs match pb_subdiv_dice):
 * the (rate+1)^2 vertices if `vertices`, else the rate^2 centres. */
int osd_bfr_run(osd_bfr *bfr, unsigned rate, int vertices, osd_bfr_result *out);

/* One ptex face's grid (control face `face`, sub-quad `quad`), positions only
 * into P (3 per point, row by row), for a cross-check of what is measured.
 * Returns the point count, 0 if the face has no surface. */
size_t osd_bfr_grid(osd_bfr *bfr, unsigned face, unsigned quad, unsigned rate, int vertices,
                    double *P);

/* OPENSUBDIV_VERSION_NUMBER of the headers compiled against (30500 = 3.5.0). */
int osd_version_number(void);

#ifdef __cplusplus
}
#endif
#endif
