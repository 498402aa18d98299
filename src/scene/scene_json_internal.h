/* Private to scene_json.c and scene_json_v2.c: the JSON walker's context and
 * the element parsers both format versions share. */
#ifndef PB_SCENE_JSON_INTERNAL_H
#define PB_SCENE_JSON_INTERNAL_H

#include "scene_internal.h"

#include "core/json.h"

#include <cjson/cJSON.h>

typedef struct jctx {
    pb_json j; /* file, error, path */
    const char *base_dir;
    size_t variable_count;
} jctx;

pb_result pb_scene_json_no_memory(jctx *c);
/* The "name" member: 1..128 characters of [A-Za-z0-9_.-], not starting with '.' or '-'. */
pb_result pb_scene_json_name(jctx *c, const cJSON *obj, char **out);
/* A file path member, stored as written and resolved against c->base_dir. */
pb_result pb_scene_json_path(jctx *c, const cJSON *obj, const char *key, int required,
                             char **out_written, char **out_resolved);
/* "occluder_only": an optional boolean, 0 when absent. */
pb_result pb_scene_json_occluder_only(jctx *c, const cJSON *v, int *out);
/* A subdiv's keys of both versions: name, mesh, occluder_only. */
pb_result pb_scene_json_subdiv_surface(jctx *c, const cJSON *v, pb_scene_subdiv *sub);

/* Parses array member `key` of named elements (each struct starts with its
 * `char *name`), rejecting a name used twice; see scene_json.c. */
typedef pb_result (*element_fn)(jctx *c, const cJSON *v, void *element, const void *user);
pb_result pb_scene_json_named_array(jctx *c, const cJSON *obj, const char *key, size_t min_count,
                                    const char *what, const char *scope, size_t elem_size,
                                    void **out_elements, size_t *out_count, element_fn fn,
                                    const void *user);
/* One view (element_fn; user: the pb_scene, its variables already read). */
pb_result pb_scene_json_view(jctx *c, const cJSON *v, void *element, const void *user);

/* Version 2 (scene_json_v2.c): a subdiv (name, mesh, occluder_only; no
 * poses), and the top-level "poses", which it distributes over the subdivs
 * in the in-memory shape of version 1. */
pb_result pb_scene_parse_subdiv_v2(jctx *c, const cJSON *v, void *element, const void *user);
pb_result pb_scene_parse_poses_v2(jctx *c, const cJSON *root, pb_scene *scene);

#endif
