/* Fuzz target: the OBJ control-mesh reader, then the subdivision engine on
 * whatever it accepts.
 *
 * Bytes go to pb_mesh_parse_obj() (the in-memory entry point the file
 * reader shares) under small limits, so a mutated file cannot make the
 * harness itself slow: at most 4096 vertices, 4096 faces and 16384
 * face-vertices.  A mesh that parses is built into a surface and a few of
 * its quads (the first, the last and one in the middle, holes included) are
 * diced at rate 2, centres and vertices, which walks the refinement around
 * extraordinary vertices, creases and boundaries the input made up.  The
 * results must be finite where the quad has a surface. */
#include "fuzz_target.h"

#include <paintbake/mesh.h>
#include <paintbake/subdiv.h>

#include <math.h>
#include <stdlib.h>

enum { RATE = 2, MAX_POINTS = (RATE + 1) * (RATE + 1) };

static void dice_one(const pb_subdiv *subdiv, pb_dice_workspace *ws, uint32_t ptex,
                     int check_finite)
{
    double P[MAX_POINTS * 3], du[MAX_POINTS * 3], dv[MAX_POINTS * 3], N[MAX_POINTS * 3];
    pb_grid grid = {P, du, dv, N};
    for (int mode = 0; mode < 2; mode++) {
        pb_error err;
        pb_result r = pb_subdiv_dice(subdiv, ptex, RATE, (pb_sample_mode)mode, ws, &grid, &err);
        if (r != PB_OK || !check_finite || !pb_subdiv_ptex_has_surface(subdiv, ptex))
            continue;
        size_t n = pb_grid_point_count(RATE, (pb_sample_mode)mode);
        for (size_t i = 0; i < n * 3; i++)
            if (!isfinite(P[i]) || !isfinite(du[i]) || !isfinite(dv[i]))
                abort(); /* moderate control points give a finite limit surface */
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    pb_mesh_read_options options = {0};
    options.limits.max_vertices = 4096;
    options.limits.max_faces = 4096;
    options.limits.max_face_vertices = 16384;
    options.limits.max_file_bytes = 1u << 20;

    pb_mesh *mesh = NULL;
    pb_error err;
    pb_result r = pb_mesh_parse_obj((const char *)data, size, "fuzz.obj", &options, &mesh, &err);
    pb_fuzz_note("obj", r, &err);
    if (r != PB_OK)
        return 0;

    pb_subdiv *subdiv = NULL;
    pb_dice_workspace *ws = NULL;
    r = pb_subdiv_create(mesh, &subdiv, &err);
    pb_fuzz_note("subdiv", r, &err);
    if (r == PB_OK && pb_dice_workspace_create(&ws, &err) == PB_OK) {
        /* Coordinates near DBL_MAX may overflow in the weighted sums, which
         * is not a bug; below 1e30 every result must be finite. */
        int check_finite = 1;
        for (size_t i = 0; i < mesh->vertex_count * 3; i++)
            if (fabs(mesh->positions[i]) > 1e30)
                check_finite = 0;
        size_t quads = pb_subdiv_quad_count(subdiv);
        if (quads > 0) {
            dice_one(subdiv, ws, 0, check_finite);
            dice_one(subdiv, ws, (uint32_t)(quads / 2), check_finite);
            dice_one(subdiv, ws, (uint32_t)(quads - 1), check_finite);
        }
        /* Out of range must be an error, not a crash. */
        double P[3 * 4], du[3 * 4], dv[3 * 4], N[3 * 4];
        pb_grid grid = {P, du, dv, N};
        if (pb_subdiv_dice(subdiv, (uint32_t)quads, 1, PB_SAMPLE_CENTERS, ws, &grid, &err) == PB_OK)
            abort();
    }
    pb_dice_workspace_destroy(ws);
    pb_subdiv_destroy(subdiv);
    pb_mesh_destroy(mesh);
    return 0;
}
