/* The words of a bake's status (bake_stale.h), and the stale warning of the
 * commands that read a bake beside a scene.
 *
 * The warning must cost a render nothing when the bake is current, and
 * comparing hashes needs the paint images decoded, which `render --baked`
 * otherwise never reads.  So it first compares modification times: a bake
 * is taken as current when every file its scene names is older than its
 * manifest (written last, once the bake is complete).  Only a newer or
 * missing file makes it read the scene with its images and compare the
 * hashes, so a file merely touched gives no warning.  A file saved while
 * the bake ran, after the bake read it, can go unnoticed by the first test:
 * `paintbake status` always compares the contents. */
#define _POSIX_C_SOURCE 200809L
#include "bake_stale.h"

#include "cli_text.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

const char *cli_bake_change_text(const pb_bake_change *c, const pb_scene *scene, char *buf,
                                 size_t size)
{
    char *start = buf;
    if (c->kind >= PB_BAKE_CHANGE_VIEW_ADDED && c->subdiv && scene && scene->version < 2 &&
        scene->subdiv_count > 1) {
        int n = snprintf(buf, size, "subdiv '%s': ", c->subdiv);
        if (n > 0 && (size_t)n < size) {
            buf += n;
            size -= (size_t)n;
        }
    }
    switch (c->kind) {
    case PB_BAKE_CHANGE_SETTINGS:
        snprintf(buf, size,
                 "the scene's options or a variable's channels, default or colour "
                 "space changed");
        break;
    case PB_BAKE_CHANGE_VARIABLE_ADDED:
    case PB_BAKE_CHANGE_VARIABLE_REMOVED:
        snprintf(buf, size, "variable '%s' %s", c->variable,
                 c->kind == PB_BAKE_CHANGE_VARIABLE_ADDED ? "added" : "removed");
        break;
    case PB_BAKE_CHANGE_SUBDIV_ADDED:
    case PB_BAKE_CHANGE_SUBDIV_REMOVED:
        snprintf(buf, size, "subdiv '%s' %s", c->subdiv,
                 c->kind == PB_BAKE_CHANGE_SUBDIV_ADDED ? "added" : "removed");
        break;
    case PB_BAKE_CHANGE_MESH:
        snprintf(buf, size, "mesh '%s' changed", c->file ? c->file : c->subdiv);
        break;
    case PB_BAKE_CHANGE_VIEW_ADDED:
    case PB_BAKE_CHANGE_VIEW_REMOVED:
        snprintf(buf, size, "view '%s' of pose '%s' %s", c->view, c->pose,
                 c->kind == PB_BAKE_CHANGE_VIEW_ADDED ? "added" : "removed");
        break;
    case PB_BAKE_CHANGE_VIEW_GEOMETRY:
        snprintf(buf, size, "view '%s' of pose '%s': camera, image size, pose or images changed",
                 c->view, c->pose);
        break;
    default:
        snprintf(buf, size, "view '%s' of pose '%s': paint of variable %s changed in %zu %s",
                 c->view, c->pose, c->variable, c->tiles, cli_plural(c->tiles, "tile", "tiles"));
        break;
    }
    return start;
}

const char *cli_bake_status_summary(const pb_bake_status *st, char *buf, size_t size)
{
    if (st->up_to_date) {
        snprintf(buf, size, "up to date");
        return buf;
    }
    size_t views = 0, variables = 0, meshes = 0, subdivs = 0, settings = 0;
    for (size_t i = 0; i < st->change_count; i++) {
        pb_bake_change_kind k = st->changes[i].kind;
        int same_view_listed = 0;
        for (size_t j = 0; j < i && k >= PB_BAKE_CHANGE_VIEW_ADDED; j++)
            same_view_listed |= st->changes[j].kind >= PB_BAKE_CHANGE_VIEW_ADDED &&
                                strcmp(st->changes[j].pose, st->changes[i].pose) == 0 &&
                                strcmp(st->changes[j].view, st->changes[i].view) == 0;
        views += k >= PB_BAKE_CHANGE_VIEW_ADDED && !same_view_listed;
        variables += k == PB_BAKE_CHANGE_VARIABLE_ADDED || k == PB_BAKE_CHANGE_VARIABLE_REMOVED;
        subdivs += k == PB_BAKE_CHANGE_SUBDIV_ADDED || k == PB_BAKE_CHANGE_SUBDIV_REMOVED;
        meshes += k == PB_BAKE_CHANGE_MESH;
        settings += k == PB_BAKE_CHANGE_SETTINGS;
    }
    const struct {
        size_t n;
        const char *one, *many;
    } parts[] = {{settings, "the settings", "the settings"},
                 {variables, "variable", "variables"},
                 {subdivs, "subdiv", "subdivs"},
                 {meshes, "mesh", "meshes"},
                 {views, "view", "views"}};
    size_t used = (size_t)snprintf(buf, size, "stale:");
    const char *sep = " ";
    for (size_t i = 0; i < sizeof parts / sizeof parts[0] && used < size; i++) {
        if (!parts[i].n)
            continue;
        if (i == 0)
            used += (size_t)snprintf(buf + used, size - used, "%s%s", sep, parts[i].one);
        else
            used += (size_t)snprintf(buf + used, size - used, "%s%zu %s", sep, parts[i].n,
                                     cli_plural(parts[i].n, parts[i].one, parts[i].many));
        sep = ", ";
    }
    if (used < size && st->change_count)
        snprintf(buf + used, size - used, " changed");
    else if (used < size)
        snprintf(buf + used, size - used, " %zu %s to re-shade", st->quads_to_shade,
                 cli_plural(st->quads_to_shade, "quad", "quads"));
    return buf;
}

/* 1 when `path` is missing or modified after `than`. */
static int newer(const char *path, const struct timespec *than)
{
    struct stat s;
    if (!path)
        return 0;
    if (stat(path, &s) != 0)
        return 1;
    return s.st_mtim.tv_sec > than->tv_sec ||
           (s.st_mtim.tv_sec == than->tv_sec && s.st_mtim.tv_nsec > than->tv_nsec);
}

/* Whether a file the scene names is newer than the manifest. */
static int inputs_newer(const pb_scene *scene, const struct timespec *than)
{
    if (newer(scene->path, than))
        return 1;
    for (size_t s = 0; s < scene->subdiv_count; s++) {
        const pb_scene_subdiv *sd = &scene->subdivs[s];
        if (newer(sd->mesh_path, than))
            return 1;
        for (size_t p = 0; p < sd->pose_count; p++) {
            if (newer(sd->poses[p].mesh_path, than))
                return 1;
            for (size_t v = 0; v < sd->poses[p].view_count; v++) {
                const pb_scene_view *view = &sd->poses[p].views[v];
                for (size_t i = 0; view->paint_paths && i < scene->variable_count; i++)
                    if (newer(view->paint_paths[i], than))
                        return 1;
            }
        }
    }
    return 0;
}

static void cannot_tell(const char *command, const char *bake, const pb_error *err)
{
    char why[PB_ERROR_FILE_SIZE + PB_ERROR_WHERE_SIZE + PB_ERROR_MESSAGE_SIZE + 32];
    fprintf(stderr,
            "paintbake %s: warning: cannot tell whether the bake in %s matches its scene: %s\n",
            command, bake, pb_error_format(err, why, sizeof why));
}

/* The hashes of the scene at `scene_path`, read with its images, against
 * the bake's. */
static void compare_hashes(const char *command, const char *bake_dir, const char *scene_path)
{
    pb_error err;
    pb_error_clear(&err);
    pb_scene *full = NULL;
    pb_bake_status st;
    memset(&st, 0, sizeof st);
    pb_bake_status_options so;
    memset(&so, 0, sizeof so);
    so.flags = PB_BAKE_STATUS_INPUTS_ONLY;
    if (pb_scene_read(scene_path, NULL, &full, &err) != PB_OK ||
        pb_bake_status_check(full, bake_dir, &so, &st, &err) != PB_OK) {
        cannot_tell(command, bake_dir, &err);
    } else if (!st.up_to_date) {
        char what[512];
        cli_bake_change_text(&st.changes[0], full, what, sizeof what);
        fprintf(stderr,
                "paintbake %s: warning: the bake in %s is older than its scene: %s%s (run "
                "paintbake bake --incremental)\n",
                command, bake_dir, what, st.change_count > 1 ? ", and other changes" : "");
    }
    pb_bake_status_free(&st);
    pb_scene_destroy(full);
}

char *cli_bake_directory(const char *path)
{
    size_t n = strlen(path);
    const char *leaf = "manifest.json";
    size_t m = strlen(leaf);
    if (n >= m && strcmp(path + n - m, leaf) == 0 && (n == m || path[n - m - 1] == '/'))
        n = n == m ? 0 : n - m - 1;
    char *dir = malloc(n + 2);
    if (dir) {
        memcpy(dir, n ? path : ".", n ? n : 1);
        dir[n ? n : 1] = '\0';
    }
    return dir;
}

void cli_warn_if_stale(const char *command, const char *bake_path, const pb_scene *scene)
{
    char *bake_dir = cli_bake_directory(bake_path);
    const size_t size = bake_dir ? strlen(bake_dir) + sizeof "/manifest.json" : 0;
    char *manifest = bake_dir ? malloc(size) : NULL;
    struct stat ms;
    if (manifest)
        snprintf(manifest, size, "%s/manifest.json", bake_dir);
    /* no bake there is the sampler's error to report */
    if (manifest && scene && scene->path && stat(manifest, &ms) == 0 &&
        inputs_newer(scene, &ms.st_mtim))
        compare_hashes(command, bake_dir, scene->path);
    free(manifest);
    free(bake_dir);
}

void cli_warn_if_stale_path(const char *command, const char *bake_path, const char *scene_path)
{
    pb_scene_read_options ro;
    memset(&ro, 0, sizeof ro);
    ro.flags = PB_SCENE_READ_NO_IMAGES;
    pb_scene *scene = NULL;
    pb_error err;
    pb_error_clear(&err);
    if (pb_scene_read(scene_path, &ro, &scene, &err) != PB_OK)
        pb_scene_read(scene_path, NULL, &scene, &err); /* views sized by their images */
    if (scene)
        cli_warn_if_stale(command, bake_path, scene);
    else
        cannot_tell(command, bake_path, &err);
    pb_scene_destroy(scene);
}
