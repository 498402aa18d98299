/* The subdiv test meshes (tests/data/subdiv) as surfaces, for the suites
 * that run a check over every one of them (raster, subdiv). */
#ifndef PB_TESTS_SUBDIV_MESHES_H
#define PB_TESTS_SUBDIV_MESHES_H

#include <paintbake/mesh.h>
#include <paintbake/subdiv.h>

#include <stdio.h>
#include <string.h>

/* Reads data/subdiv/`name` when it is an .obj that makes a surface with
 * vertices (the data includes meshes that are errors on purpose): 1 and
 * both outputs set, else 0 and nothing to free. */
static inline int pb_test_read_subdiv_mesh(const char *name, pb_mesh **out_mesh,
                                           pb_subdiv **out_subdiv)
{
    size_t len = strlen(name);
    *out_mesh = NULL;
    *out_subdiv = NULL;
    if (len < 5 || strcmp(name + len - 4, ".obj") != 0)
        return 0;
    char path[1024];
    snprintf(path, sizeof path, "%s/subdiv/%s", PB_TEST_DATA, name);
    if (pb_mesh_read_obj(path, NULL, out_mesh, NULL) != PB_OK ||
        pb_subdiv_create(*out_mesh, out_subdiv, NULL) != PB_OK || (*out_mesh)->vertex_count == 0) {
        pb_subdiv_destroy(*out_subdiv);
        pb_mesh_destroy(*out_mesh);
        *out_mesh = NULL;
        *out_subdiv = NULL;
        return 0;
    }
    return 1;
}

#endif
