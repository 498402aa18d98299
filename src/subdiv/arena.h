/* A bump allocator with marks, used for the local meshes of adaptive
 * evaluation.  Blocks are kept after a release and reused, so a dice workspace
 * stops allocating once it has met its largest neighbourhood. */
#ifndef PB_SUBDIV_ARENA_H
#define PB_SUBDIV_ARENA_H

#include <stddef.h>

typedef struct pb_arena_block pb_arena_block;

typedef struct pb_arena {
    pb_arena_block *first;
    pb_arena_block *current;
} pb_arena;

typedef struct pb_arena_mark {
    pb_arena_block *block;
    size_t used;
} pb_arena_mark;

/* Zeroed, 16-byte aligned memory; NULL when out of memory. */
void *pb_arena_alloc(pb_arena *arena, size_t bytes);
pb_arena_mark pb_arena_get_mark(const pb_arena *arena);
void pb_arena_release(pb_arena *arena, pb_arena_mark mark);
void pb_arena_free(pb_arena *arena);

#endif
