/* paintbake subdiv: split a Catmull-Clark subdivision surface into faces and
 * quads, and dice any quad into a grid of micropolygons on the exact limit
 * surface.
 *
 * Split: control face f (0-based, file order) gives one quad (quad id 0) if
 * it has 4 vertices, else n quads, quad id k being the sub-quad at its k-th
 * corner.  Quads are also numbered flat in that order ("ptex faces"), with
 * the numbering and (u,v) orientation of OpenSubdiv's Far::PtexIndices; see
 * docs/subdiv-conventions.md.  A hole face keeps its ids but has no surface.
 *
 * Dice: a quad at rate n gives an n x n grid of micropolygon centres
 * ((i+0.5)/n, (j+0.5)/n) or the (n+1)^2 grid vertices (i/n, j/n), row by row
 * (v outer, u inner), each with the limit position, dP/du and dP/dv (with
 * respect to the quad's own u, v in [0,1]) and the unit normal.  The result
 * is exact: bicubic B-spline patches where the surface is regular, local
 * refinement toward extraordinary vertices and semi-sharp creases until every
 * sample lies on a regular patch, and limit masks at extraordinary vertices.
 *
 * Ownership: the caller owns every pb_subdiv and pb_dice_workspace it
 * creates and destroys them; what a surface returns (its mesh, its
 * positions) is borrowed from it.  Dicing writes into arrays the caller
 * owns (pb_grid).
 *
 * Threads: a pb_subdiv is immutable once created and may be shared by any
 * number of threads; each thread dices with its own pb_dice_workspace (a
 * workspace is used by one thread at a time).
 */
#ifndef PAINTBAKE_SUBDIV_H
#define PAINTBAKE_SUBDIV_H

#include "paintbake/core.h"
#include "paintbake/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct pb_subdiv pb_subdiv;
typedef struct pb_dice_workspace pb_dice_workspace;

typedef enum pb_sample_mode {
    PB_SAMPLE_CENTERS = 0, /* rate^2 micropolygon centres */
    PB_SAMPLE_VERTICES = 1 /* (rate+1)^2 grid vertices */
} pb_sample_mode;

/* Largest dicing rate accepted (a 4096 x 4096 grid). */
#define PB_MAX_DICE_RATE 4096u

/* Builds the surface of `mesh` into *out_subdiv (NULL on failure).  The
 * mesh is copied: the caller may destroy it afterwards.  Errors:
 * PB_ERR_INVALID_ARGUMENT (NULL), PB_ERR_LIMIT (a mesh too large to
 * subdivide), PB_ERR_NO_MEMORY. */
PB_API pb_result pb_subdiv_create(const pb_mesh *mesh, pb_subdiv **out_subdiv, pb_error *err);

/* A surface with the topology and tags of `base` and other vertex positions
 * (a pose).  `positions` holds base's vertex count * 3 doubles and is
 * copied; `base` may be destroyed before the pose.  Errors:
 * PB_ERR_INVALID_ARGUMENT (NULL), PB_ERR_INVALID_INPUT (another vertex
 * count, a non-finite coordinate), PB_ERR_NO_MEMORY. */
PB_API pb_result pb_subdiv_create_posed(const pb_subdiv *base, const double *positions,
                                        size_t vertex_count, pb_subdiv **out_subdiv, pb_error *err);

/* Frees a surface.  Accepts NULL. */
PB_API void pb_subdiv_destroy(pb_subdiv *subdiv);

/* The mesh the surface was built from (borrowed, valid while subdiv lives).
 * A posed surface shares its base's mesh, so the mesh's positions are the
 * base's: use pb_subdiv_positions() for the pose's own. */
PB_API const pb_mesh *pb_subdiv_mesh(const pb_subdiv *subdiv);

/* The control vertex positions of this surface (vertex count * 3 doubles,
 * borrowed): the pose's own for a posed surface. */
PB_API const double *pb_subdiv_positions(const pb_subdiv *subdiv);

/* Number of control faces, and of quads (ptex faces) over all faces. */
PB_API size_t pb_subdiv_face_count(const pb_subdiv *subdiv);
PB_API size_t pb_subdiv_quad_count(const pb_subdiv *subdiv);

/* Split: the ptex face of (face, quad), or PB_ERR_NOT_FOUND. */
PB_API pb_result pb_subdiv_ptex_face(const pb_subdiv *subdiv, uint32_t face, uint32_t quad,
                                     uint32_t *out_ptex, pb_error *err);

/* Split: the (face, quad) of a ptex face, or PB_ERR_NOT_FOUND. */
PB_API pb_result pb_subdiv_ptex_quad(const pb_subdiv *subdiv, uint32_t ptex, uint32_t *out_face,
                                     uint32_t *out_quad, pb_error *err);

/* Quads of control face `face` (1 for a quad, n for an n-gon); 0 if out of range. */
PB_API uint32_t pb_subdiv_face_quad_count(const pb_subdiv *subdiv, uint32_t face);

/* Whether ptex face `ptex` has a surface (false for holes, for faces that
 * touch a boundary under PB_BOUNDARY_NONE, and for ids out of range). */
PB_API int pb_subdiv_ptex_has_surface(const pb_subdiv *subdiv, uint32_t ptex);

/* Whether pb_subdiv_dice evaluates ptex face `ptex` as one regular B-spline
 * patch directly (a few multiply-adds per point, nothing per call) rather
 * than by adaptive refinement, whose cost per call is the refinement of the
 * face's neighbourhood; pb_subdiv_eval gives such a face's grid points the
 * same bits as pb_subdiv_dice only when this is 0.  0 for ids out of range. */
PB_API int pb_subdiv_ptex_is_regular(const pb_subdiv *subdiv, uint32_t ptex);

/* Per-thread scratch for dicing; it grows to the largest neighbourhood it
 * met, and keeps the refined neighbourhoods of the last faces it evaluated
 * that are not one regular patch (at most 8 MiB), so that dicing such a
 * face again, at another rate or in another chunk of points, refines only
 * what it did not reach before.  A workspace is not tied to one surface.
 * Errors: PB_ERR_INVALID_ARGUMENT (NULL), PB_ERR_NO_MEMORY.
 * pb_dice_workspace_destroy accepts NULL. */
PB_API pb_result pb_dice_workspace_create(pb_dice_workspace **out_workspace, pb_error *err);
PB_API void pb_dice_workspace_destroy(pb_dice_workspace *workspace);

/* Output of a dice: caller-owned arrays of pb_grid_point_count() entries,
 * xyz interleaved.  Any pointer may be NULL to skip that output. */
typedef struct pb_grid {
    double *P;
    double *dPdu;
    double *dPdv;
    double *N;
} pb_grid;

/* Points in a grid of `rate` in `mode`: rate^2 or (rate+1)^2. */
PB_API size_t pb_grid_point_count(uint32_t rate, pb_sample_mode mode);

/* The (u,v) of point `index` of a grid (row by row, v outer, u inner). */
PB_API void pb_grid_point_uv(uint32_t rate, pb_sample_mode mode, size_t index, double *out_u,
                             double *out_v);

/* Dices ptex face `ptex` at `rate` (1..PB_MAX_DICE_RATE) into `out`, whose
 * non-NULL arrays hold pb_grid_point_count(rate, mode) points.  Errors:
 * PB_ERR_INVALID_ARGUMENT (NULL, a rate or mode out of range, a ptex face
 * without surface), PB_ERR_NOT_FOUND (a ptex id out of range),
 * PB_ERR_NO_MEMORY (the workspace could not grow); `out` is then
 * unspecified. */
PB_API pb_result pb_subdiv_dice(const pb_subdiv *subdiv, uint32_t ptex, uint32_t rate,
                                pb_sample_mode mode, pb_dice_workspace *workspace,
                                const pb_grid *out, pb_error *err);

/* Evaluates `count` arbitrary points (uv: 2 per point, each in [0,1]) of one
 * ptex face into `out` (arrays of `count` entries).  Errors as for
 * pb_subdiv_dice, and PB_ERR_INVALID_ARGUMENT for a (u,v) outside [0,1]. */
PB_API pb_result pb_subdiv_eval(const pb_subdiv *subdiv, uint32_t ptex, size_t count,
                                const double *uv, pb_dice_workspace *workspace, const pb_grid *out,
                                pb_error *err);

#ifdef __cplusplus
}
#endif
#endif
