/* The views of the asset (pb_scene.asset_views): poses with the same name in
 * several subdivs are one pose of the asset, and views with the same name in
 * such a pose are one view of it, whose depth map holds every subdiv of the
 * pose (docs/scene-format.md, "Assets").
 *
 * Built after the load pass, once every view's size is known (it may come
 * from its paint images).  Member views of one asset view must agree on the
 * camera and the size: one depth map serves them all, and a painter paints
 * one image per camera, so a difference is an error naming both members,
 * never a silent choice of one.  Names are matched by strcmp in a double
 * loop: scenes hold tens of views, not thousands.
 */
#include "scene_internal.h"

#include "core/checked.h"
#include "core/json.h"

#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int same_doubles(const double *a, const double *b, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (a[i] != b[i])
            return 0;
    return 1;
}

/* Field by field: the structs have padding, so memcmp would compare garbage. */
static int same_camera(const pb_camera *a, const pb_camera *b)
{
    const pb_camera_lens *la = &a->lens, *lb = &b->lens;
    const double da[] = {a->fov_y_deg,
                         a->ortho_height,
                         la->focal_length_mm,
                         la->horizontal_aperture_mm,
                         la->vertical_aperture_mm,
                         la->horizontal_aperture_offset_mm,
                         la->vertical_aperture_offset_mm,
                         la->ortho_width,
                         la->ortho_height,
                         la->near_clip,
                         la->far_clip};
    const double db[] = {b->fov_y_deg,
                         b->ortho_height,
                         lb->focal_length_mm,
                         lb->horizontal_aperture_mm,
                         lb->vertical_aperture_mm,
                         lb->horizontal_aperture_offset_mm,
                         lb->vertical_aperture_offset_mm,
                         lb->ortho_width,
                         lb->ortho_height,
                         lb->near_clip,
                         lb->far_clip};
    return a->projection == b->projection && la->model == lb->model &&
           la->film_fit == lb->film_fit &&
           same_doubles(a->world_to_camera, b->world_to_camera, 16) &&
           same_doubles(da, db, sizeof da / sizeof da[0]);
}

static size_t find_pose(const pb_scene_subdiv *sub, const char *name)
{
    for (size_t p = 0; p < sub->pose_count; p++)
        if (strcmp(sub->poses[p].name, name) == 0)
            return p;
    return SIZE_MAX;
}

static size_t find_view(const pb_scene_pose *pose, const char *name)
{
    for (size_t v = 0; v < pose->view_count; v++)
        if (strcmp(pose->views[v].name, name) == 0)
            return v;
    return SIZE_MAX;
}

#if defined(__GNUC__)
__attribute__((format(printf, 4, 5)))
#endif
static pb_result
fail(pb_error *err, const pb_scene *scene, const char *where, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    pb_json_vfail(err, PB_ERR_INVALID_INPUT, scene->path, where, format, args);
    va_end(args);
    return PB_ERR_INVALID_INPUT;
}

/* Fills `av` for the view `view_index` of pose `pose_index` of subdiv
 * `first`, its first member, checking every other member against it. */
static pb_result fill_asset_view(pb_scene *scene, size_t first, size_t pose_index,
                                 size_t view_index, pb_scene_asset_view *av, pb_error *err)
{
    const size_t S = scene->subdiv_count;
    const pb_scene_pose *pose = &scene->subdivs[first].poses[pose_index];
    const pb_scene_view *view = &pose->views[view_index];
    av->pose_name = pose->name;
    av->view_name = view->name;
    av->view = view;
    av->pose_of_subdiv = pb_calloc_array(S, sizeof(size_t));
    av->view_of_subdiv = pb_calloc_array(S, sizeof(size_t));
    if (!av->pose_of_subdiv || !av->view_of_subdiv)
        return pb_error_set(err, PB_ERR_NO_MEMORY, scene->path, 0, "out of memory");
    for (size_t s = 0; s < S; s++) {
        const pb_scene_subdiv *sub = &scene->subdivs[s];
        size_t p = find_pose(sub, pose->name);
        size_t v = p == SIZE_MAX ? SIZE_MAX : find_view(&sub->poses[p], view->name);
        av->pose_of_subdiv[s] = p;
        av->view_of_subdiv[s] = v;
        if (v == SIZE_MAX || s == first)
            continue;
        const pb_scene_view *other = &sub->poses[p].views[v];
        char where[PB_ERROR_WHERE_SIZE];
        snprintf(where, sizeof where, "subdivs[%zu].poses[%zu].views[%zu]", s, p, v);
        if (other->width != view->width || other->height != view->height)
            return fail(err, scene, where,
                        "view '%s' of pose '%s' is %ux%u here but %ux%u in subdiv '%s': views "
                        "with one name in one pose are one view of the asset and need one size",
                        view->name, pose->name, other->width, other->height, view->width,
                        view->height, scene->subdivs[first].name);
        if (!same_camera(&other->camera, &view->camera))
            return fail(err, scene, where,
                        "view '%s' of pose '%s' has another camera than in subdiv '%s': views "
                        "with one name in one pose are one view of the asset and need one camera",
                        view->name, pose->name, scene->subdivs[first].name);
    }
    return PB_OK;
}

pb_result pb_scene_build_asset_views(pb_scene *scene, pb_error *err)
{
    size_t total = 0;
    for (size_t s = 0; s < scene->subdiv_count; s++)
        total += pb_scene_view_pair_count(scene, s);
    scene->asset_views = pb_calloc_array(total ? total : 1, sizeof *scene->asset_views);
    if (!scene->asset_views)
        return pb_error_set(err, PB_ERR_NO_MEMORY, scene->path, 0, "out of memory");
    scene->asset_view_count = 0; /* the table is new: the views so far are those filled below */
    for (size_t s = 0; s < scene->subdiv_count; s++) {
        const pb_scene_subdiv *sub = &scene->subdivs[s];
        for (size_t p = 0; p < sub->pose_count; p++) {
            for (size_t v = 0; v < sub->poses[p].view_count; v++) {
                /* a member of an earlier subdiv's asset view? */
                int seen = 0;
                for (size_t a = 0; a < scene->asset_view_count && !seen; a++)
                    seen = scene->asset_views[a].view_of_subdiv[s] == v &&
                           scene->asset_views[a].pose_of_subdiv[s] == p;
                if (seen)
                    continue;
                pb_scene_asset_view *av = &scene->asset_views[scene->asset_view_count++];
                pb_result r = fill_asset_view(scene, s, p, v, av, err);
                if (r != PB_OK)
                    return r;
            }
        }
    }
    return PB_OK;
}

void pb_scene_free_asset_views(pb_scene *scene)
{
    for (size_t a = 0; scene->asset_views && a < scene->asset_view_count; a++) {
        free(scene->asset_views[a].pose_of_subdiv);
        free(scene->asset_views[a].view_of_subdiv);
    }
    free(scene->asset_views);
    scene->asset_views = NULL;
    scene->asset_view_count = 0;
}
