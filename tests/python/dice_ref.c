/* dice_ref: the C API's dice of a mesh, every double printed exactly (%a),
 * for the Python tests' bit-for-bit comparison of Subdiv.dice.
 *
 *   dice_ref MESH.obj RATE centers|vertices
 *
 * prints, for every ptex face with surface in order and every grid point,
 * `ptex Px Py Pz dPdu... dPdv... Nx Ny Nz` with each value as a hexadecimal
 * float (which float.fromhex reads back exactly).
 */
#include <paintbake/mesh.h>
#include <paintbake/subdiv.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int dice_all(const pb_subdiv *subdiv, uint32_t rate, pb_sample_mode mode, pb_error *err)
{
    const size_t points = pb_grid_point_count(rate, mode);
    double *buffer = malloc(points * 12 * sizeof *buffer);
    pb_dice_workspace *workspace = NULL;
    if (!buffer || pb_dice_workspace_create(&workspace, err) != PB_OK) {
        free(buffer);
        return 1;
    }
    pb_grid grid = {buffer, buffer + points * 3, buffer + points * 6, buffer + points * 9};
    int status = 0;
    for (uint32_t ptex = 0; ptex < pb_subdiv_quad_count(subdiv) && status == 0; ptex++) {
        if (!pb_subdiv_ptex_has_surface(subdiv, ptex))
            continue;
        if (pb_subdiv_dice(subdiv, ptex, rate, mode, workspace, &grid, err) != PB_OK) {
            status = 1;
            break;
        }
        for (size_t i = 0; i < points; i++) {
            printf("%u", (unsigned)ptex);
            const double *arrays[4] = {grid.P, grid.dPdu, grid.dPdv, grid.N};
            for (int a = 0; a < 4; a++)
                for (int c = 0; c < 3; c++)
                    printf(" %a", arrays[a][i * 3 + (size_t)c]);
            printf("\n");
        }
    }
    pb_dice_workspace_destroy(workspace);
    free(buffer);
    return status;
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: dice_ref MESH.obj RATE centers|vertices\n");
        return 2;
    }
    const uint32_t rate = (uint32_t)strtoul(argv[2], NULL, 10);
    const pb_sample_mode mode =
        strcmp(argv[3], "vertices") == 0 ? PB_SAMPLE_VERTICES : PB_SAMPLE_CENTERS;
    pb_error err;
    pb_error_clear(&err);
    pb_mesh *mesh = NULL;
    pb_subdiv *subdiv = NULL;
    int status = 1;
    if (pb_mesh_read_obj(argv[1], NULL, &mesh, &err) == PB_OK &&
        pb_subdiv_create(mesh, &subdiv, &err) == PB_OK)
        status = dice_all(subdiv, rate, mode, &err);
    if (status != 0) {
        char text[2048];
        fprintf(stderr, "dice_ref: %s\n", pb_error_format(&err, text, sizeof text));
    }
    pb_subdiv_destroy(subdiv);
    pb_mesh_destroy(mesh);
    return status;
}
