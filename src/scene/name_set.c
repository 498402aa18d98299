/* Open addressing with linear probing over FNV-1a hashes (name_set.h): the
 * set is sized once for the array it checks, at most half full, so a
 * probe ends in a few steps and nothing is ever resized or removed. */
#include "scene/name_set.h"

#include "core/checked.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static uint64_t hash_name(const char *name)
{
    uint64_t h = UINT64_C(14695981039346656037);
    for (const unsigned char *c = (const unsigned char *)name; *c; c++)
        h = (h ^ *c) * UINT64_C(1099511628211);
    return h;
}

bool pb_name_set_init(pb_name_set *set, size_t count)
{
    size_t capacity = 16;
    while (capacity / 2 < count) {
        if (capacity > SIZE_MAX / 4)
            return false;
        capacity *= 2;
    }
    set->names = pb_calloc_array(capacity, sizeof *set->names);
    set->indices = pb_calloc_array(capacity, sizeof *set->indices);
    set->capacity = capacity;
    if (set->names == NULL || set->indices == NULL) {
        pb_name_set_free(set);
        return false;
    }
    return true;
}

bool pb_name_set_add(pb_name_set *set, const char *name, size_t index, size_t *first)
{
    size_t mask = set->capacity - 1;
    for (size_t at = (size_t)hash_name(name) & mask;; at = (at + 1) & mask) {
        if (set->names[at] == NULL) {
            set->names[at] = name;
            set->indices[at] = index;
            return true;
        }
        if (strcmp(set->names[at], name) == 0) {
            *first = set->indices[at];
            return false;
        }
    }
}

void pb_name_set_free(pb_name_set *set)
{
    free(set->names);
    free(set->indices);
    set->names = NULL;
    set->indices = NULL;
    set->capacity = 0;
}
