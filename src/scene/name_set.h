/* A set of names for the scene reader's "name used twice" checks: a
 * hashed lookup, so a file with n views costs O(n), not the O(n^2) of
 * comparing each name with every earlier one (300,000 views took minutes). */
#ifndef PB_SCENE_NAME_SET_H
#define PB_SCENE_NAME_SET_H

#include <stdbool.h>
#include <stddef.h>

typedef struct pb_name_set {
    const char **names; /* borrowed: they must outlive the set */
    size_t *indices;
    size_t capacity; /* a power of two, at least twice the names added */
} pb_name_set;

/* Room for `count` names.  false when out of memory. */
bool pb_name_set_init(pb_name_set *set, size_t count);

/* Adds `name` with its `index`; if the name is there already, returns
 * false and sets *first to the index it was added with. */
bool pb_name_set_add(pb_name_set *set, const char *name, size_t index, size_t *first);

void pb_name_set_free(pb_name_set *set);

#endif
