/* The JSON pass of version-2 scenes (docs/scene-format.md, "Version 2"):
 * poses at the top level, each naming one mesh per subdiv and its views
 * once for the whole asset.
 *
 * It fills the same in-memory shape as version 1 (per-subdiv poses, per-pose
 * views), so the load pass, the live shader and the baker need not know
 * which version a file was: every subdiv gets every pose, and every painted
 * subdiv's pose a copy of the views.  The first painted subdiv owns the
 * views' paint arrays and the others' copies point at it (paint_owner), so a
 * paint image is read and mip-mapped once however many subdivs it paints.
 * An occluder_only subdiv gets the poses (it is in the depth maps) but no
 * views.
 */
#include "scene_json_internal.h"

#include "core/checked.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

pb_result pb_scene_parse_subdiv_v2(jctx *c, const cJSON *v, void *element, const void *user)
{
    (void)user;
    pb_scene_subdiv *sub = element;
    static const char *const keys[] = {"name", "mesh", "occluder_only", NULL};
    pb_result r = pb_json_check_object(&c->j, v, keys);
    return r == PB_OK ? pb_scene_json_subdiv_surface(c, v, sub) : r;
}

/* A top-level pose while it is parsed: its views, and per subdiv the pose
 * mesh as written and resolved (NULL where "meshes" names none). */
typedef struct asset_pose {
    char *name;
    char **mesh_files, **mesh_paths;
    size_t view_count;
    pb_scene_view *views;
} asset_pose;

static pb_result parse_meshes(jctx *c, const cJSON *meshes, const pb_scene *scene, asset_pose *ap)
{
    if (!cJSON_IsObject(meshes))
        return pb_json_fail(&c->j, PB_ERR_INVALID_INPUT,
                            "must be an object mapping subdiv names to pose meshes, got %s",
                            pb_json_type_name(meshes));
    pb_result r = PB_OK;
    for (const cJSON *m = meshes->child; m != NULL && r == PB_OK; m = m->next) {
        if ((r = pb_json_check_unique(&c->j, meshes, m)) != PB_OK)
            break;
        size_t s;
        pb_error inner;
        if (pb_scene_find_subdiv(scene, m->string, &s, &inner) != PB_OK)
            return pb_json_fail_at(&c->j, m->string, PB_ERR_INVALID_INPUT, "%s", inner.message);
        r = pb_scene_json_path(c, meshes, m->string, 1, &ap->mesh_files[s], &ap->mesh_paths[s]);
    }
    return r;
}

static pb_result parse_pose(jctx *c, const cJSON *v, void *element, const void *user)
{
    const pb_scene *scene = user;
    asset_pose *ap = element;
    static const char *const keys[] = {"name", "meshes", "views", NULL};
    pb_result r = pb_json_check_object(&c->j, v, keys);
    if (r == PB_OK)
        r = pb_scene_json_name(c, v, &ap->name);
    if (r != PB_OK)
        return r;
    ap->mesh_files = pb_calloc_array(scene->subdiv_count, sizeof(char *));
    ap->mesh_paths = pb_calloc_array(scene->subdiv_count, sizeof(char *));
    if (!ap->mesh_files || !ap->mesh_paths)
        return pb_scene_json_no_memory(c);
    const cJSON *meshes = cJSON_GetObjectItemCaseSensitive(v, "meshes");
    if (meshes != NULL) {
        size_t old = pb_json_push_key(&c->j, "meshes");
        r = parse_meshes(c, meshes, scene, ap);
        pb_json_pop(&c->j, old);
        if (r != PB_OK)
            return r;
    }
    void *views = NULL;
    r = pb_scene_json_named_array(c, v, "views", 0, "view", " in this pose", sizeof *ap->views,
                                  &views, &ap->view_count, pb_scene_json_view, scene);
    ap->views = views;
    return r;
}

static char *copy_or_null(const char *s)
{
    return s ? pb_json_strdup(s) : NULL;
}

/* Subdiv s's copy of pose `ap`; *owner is the first painted subdiv's copy,
 * which owns the views' paint arrays (NULL until one has taken them). */
static pb_result distribute_pose(jctx *c, const pb_scene_subdiv *sub, size_t s, asset_pose *ap,
                                 pb_scene_pose *pose, const pb_scene_pose **owner)
{
    pose->name = copy_or_null(ap->name);
    if (ap->mesh_files[s]) {
        pose->mesh_file = ap->mesh_files[s];
        pose->mesh_path = ap->mesh_paths[s];
        ap->mesh_files[s] = ap->mesh_paths[s] = NULL;
    } else {
        pose->mesh_file = copy_or_null(sub->mesh_file);
        pose->mesh_path = copy_or_null(sub->mesh_path);
    }
    if (!pose->name || !pose->mesh_file || !pose->mesh_path)
        return pb_scene_json_no_memory(c);
    if (sub->occluder_only)
        return PB_OK;
    if (*owner == NULL) {
        pose->views = ap->views;
        pose->view_count = ap->view_count;
        ap->views = NULL;
        ap->view_count = 0;
        *owner = pose;
        return PB_OK;
    }
    const pb_scene_pose *o = *owner;
    if (o->view_count == 0)
        return PB_OK;
    pose->views = pb_calloc_array(o->view_count, sizeof *pose->views);
    if (!pose->views)
        return pb_scene_json_no_memory(c);
    for (size_t v = 0; v < o->view_count; v++) {
        pose->views[v] = o->views[v];
        pose->views[v].paint_owner = &o->views[v];
        pose->views[v].name = copy_or_null(o->views[v].name);
        pose->view_count = v + 1; /* a destroyable prefix */
        if (!pose->views[v].name)
            return pb_scene_json_no_memory(c);
    }
    return PB_OK;
}

static void free_asset_poses(asset_pose *poses, size_t count, const pb_scene *scene)
{
    for (size_t p = 0; poses && p < count; p++) {
        asset_pose *ap = &poses[p];
        for (size_t s = 0; s < scene->subdiv_count; s++) {
            if (ap->mesh_files)
                free(ap->mesh_files[s]);
            if (ap->mesh_paths)
                free(ap->mesh_paths[s]);
        }
        free(ap->mesh_files);
        free(ap->mesh_paths);
        for (size_t v = 0; v < ap->view_count; v++)
            pb_scene_destroy_view(&ap->views[v], scene->variable_count);
        free(ap->views);
        free(ap->name);
    }
    free(poses);
}

pb_result pb_scene_parse_poses_v2(jctx *c, const cJSON *root, pb_scene *scene)
{
    void *elements = NULL;
    size_t count = 0;
    pb_result r = pb_scene_json_named_array(c, root, "poses", 1, "pose", "", sizeof(asset_pose),
                                            &elements, &count, parse_pose, scene);
    asset_pose *poses = elements;
    for (size_t s = 0; r == PB_OK && s < scene->subdiv_count; s++) {
        pb_scene_subdiv *sub = &scene->subdivs[s];
        sub->poses = pb_calloc_array(count, sizeof *sub->poses);
        if (!sub->poses) {
            free_asset_poses(poses, count, scene);
            return pb_scene_json_no_memory(c);
        }
    }
    for (size_t p = 0; r == PB_OK && p < count; p++) {
        const pb_scene_pose *owner = NULL;
        for (size_t s = 0; r == PB_OK && s < scene->subdiv_count; s++) {
            pb_scene_subdiv *sub = &scene->subdivs[s];
            sub->pose_count = p + 1;
            r = distribute_pose(c, sub, s, &poses[p], &sub->poses[p], &owner);
        }
    }
    free_asset_poses(poses, count, scene);
    return r;
}
