/* `paintbake info MESH.obj | SCENE.json`: what a TD needs to set up views
 * of an asset: counts, bounds, centre, a guess of the up axis, and for a
 * scene, per view of the asset how many quads of each subdiv it sees.
 *
 * "Sees" is counted cheaply: a quad is seen when its limit centre projects
 * into the view's image (inside the clipping range), with no occlusion: it
 * is what finds a camera aimed at nothing, not a coverage figure (a bake's
 * coverage report says that).  The up axis is a guess by the extents (the
 * taller of Y and Z), printed as such: DCCs disagree (Maya and USD are Y-up,
 * Blender and 3ds Max Z-up) and a mesh does not record it.
 */
#define _POSIX_C_SOURCE 200809L
#include "info_mesh.h"

#include "cli_library.h"
#include "commands.h"

#include <math.h>
#include <paintbake/paintbake.h>
#include <paintbake/scene.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int ends_with(const char *s, const char *tail)
{
    size_t n = strlen(s), t = strlen(tail);
    return n >= t && strcmp(s + n - t, tail) == 0;
}

/* A bake's manifest is JSON too: a scene file has "subdivs" and no
 * "paintbake_bake" among its first bytes. */
static int is_scene_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return 0;
    char buf[4097];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    return strstr(buf, "\"subdivs\"") != NULL && strstr(buf, "paintbake_bake") == NULL;
}

static void print_bounds(const char *indent, const double lo[3], const double hi[3])
{
    printf("%sbounds: [%.6g, %.6g, %.6g] .. [%.6g, %.6g, %.6g]\n", indent, lo[0], lo[1], lo[2],
           hi[0], hi[1], hi[2]);
    double c[3] = {0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])};
    double e[3] = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
    printf("%scentre: [%.6g, %.6g, %.6g]  size: %.6g x %.6g x %.6g\n", indent, c[0], c[1], c[2],
           e[0], e[1], e[2]);
    int z_up = e[2] > e[1];
    double radius = 0.5 * sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    double d = radius / sin(15.0 * 3.14159265358979323846 / 180.0);
    printf("%sup axis (a guess: the taller of Y and Z): %s\n", indent,
           z_up ? "+Z (as Blender, 3ds Max)" : "+Y (as Maya, USD)");
    printf("%sa front view that frames it (fov_y_deg 30): \"eye\": [%.6g, %.6g, %.6g], "
           "\"look_at\": [%.6g, %.6g, %.6g], \"up\": %s\n",
           indent, c[0], z_up ? c[1] - d : c[1], z_up ? c[2] : c[2] + d, c[0], c[1], c[2],
           z_up ? "[0,0,1]" : "[0,1,0]");
}

static void grow_bounds(const pb_mesh *m, double lo[3], double hi[3])
{
    for (size_t v = 0; v < m->vertex_count; v++)
        for (int a = 0; a < 3; a++) {
            double x = m->positions[3 * v + (size_t)a];
            lo[a] = x < lo[a] ? x : lo[a];
            hi[a] = x > hi[a] ? x : hi[a];
        }
}

static int info_obj(const char *path)
{
    pb_mesh *mesh = NULL;
    pb_subdiv *subdiv = NULL;
    pb_error err;
    pb_mesh_read_options mo = {0};
    mo.diagnostics.warning = cli_print_warning;
    if (pb_mesh_read_obj(path, &mo, &mesh, &err) != PB_OK ||
        pb_subdiv_create(mesh, &subdiv, &err) != PB_OK) {
        pb_mesh_destroy(mesh);
        return cli_report_error(&err);
    }
    printf("mesh: %s\n", path);
    printf("vertices: %zu  faces: %zu  quads (ptex faces): %zu  creases: %zu  corners: %zu  "
           "holes: %zu\n",
           mesh->vertex_count, mesh->face_count, pb_subdiv_quad_count(subdiv), mesh->crease_count,
           mesh->corner_count, mesh->hole_count);
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    grow_bounds(mesh, lo, hi);
    if (mesh->vertex_count)
        print_bounds("", lo, hi);
    pb_subdiv_destroy(subdiv);
    pb_mesh_destroy(mesh);
    return CLI_EXIT_OK;
}

/* Quads of `surface` whose limit centre projects into the view. */
static size_t quads_seen(const pb_subdiv *surface, const pb_scene_view *view, pb_dice_workspace *ws)
{
    size_t seen = 0;
    for (uint32_t q = 0; q < pb_subdiv_quad_count(surface); q++) {
        double P[3];
        pb_grid grid = {P, NULL, NULL, NULL};
        double x, y;
        if (pb_subdiv_ptex_has_surface(surface, q) &&
            pb_subdiv_dice(surface, q, 1, PB_SAMPLE_CENTERS, ws, &grid, NULL) == PB_OK &&
            pb_camera_project(&view->camera, view->width, view->height, P, &x, &y, NULL) &&
            x >= 0.0 && y >= 0.0 && x < (double)view->width && y < (double)view->height)
            seen++;
    }
    return seen;
}

static int info_scene(const char *path)
{
    pb_scene *scene = NULL;
    pb_error err;
    pb_dice_workspace *ws = NULL;
    if (cli_read_scene(path, 0, &scene, &err) != PB_OK ||
        pb_dice_workspace_create(&ws, &err) != PB_OK) {
        pb_scene_destroy(scene);
        return cli_report_error(&err);
    }
    printf("scene: %s (version %d)\n", path, scene->version);
    printf("variables: %zu  subdivs: %zu  views of the asset: %zu\n", scene->variable_count,
           scene->subdiv_count, scene->asset_view_count);
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (size_t s = 0; s < scene->subdiv_count; s++) {
        const pb_scene_subdiv *sd = &scene->subdivs[s];
        const pb_mesh *m = pb_subdiv_mesh(sd->subdiv);
        printf("subdiv %s%s: %zu vertices, %zu faces, %zu quads, %zu pose%s\n", sd->name,
               sd->occluder_only ? " (occluder only)" : "", m->vertex_count, m->face_count,
               pb_subdiv_quad_count(sd->subdiv), sd->pose_count, sd->pose_count == 1 ? "" : "s");
        grow_bounds(m, lo, hi);
    }
    print_bounds("asset ", lo, hi);
    for (size_t a = 0; a < scene->asset_view_count; a++) {
        const pb_scene_asset_view *av = &scene->asset_views[a];
        printf("view %s of pose %s (%ux%u):", av->view_name, av->pose_name, av->view->width,
               av->view->height);
        size_t total = 0;
        for (size_t s = 0; s < scene->subdiv_count; s++) {
            size_t p = av->pose_of_subdiv[s];
            if (p == SIZE_MAX)
                continue;
            size_t n = quads_seen(scene->subdivs[s].poses[p].subdiv, av->view, ws);
            total += n;
            printf(" %s %zu/%zu", scene->subdivs[s].name, n,
                   pb_subdiv_quad_count(scene->subdivs[s].subdiv));
        }
        printf(" quads in the image%s\n", total ? "" : " (it sees nothing: check its camera)");
    }
    pb_dice_workspace_destroy(ws);
    pb_scene_destroy(scene);
    return CLI_EXIT_OK;
}

int cli_info_asset(const char *path, int *handled)
{
    *handled = 0;
    if (ends_with(path, ".obj") || ends_with(path, ".OBJ")) {
        *handled = 1;
        return info_obj(path);
    }
    if (ends_with(path, ".json") && is_scene_file(path)) {
        *handled = 1;
        return info_scene(path);
    }
    return CLI_EXIT_OK;
}
