/* Bump allocation in a chain of blocks; see arena.h. */
#include "subdiv/arena.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

struct pb_arena_block {
    pb_arena_block *next;
    size_t size;
    size_t used;
    _Alignas(16) unsigned char data[];
};

static pb_arena_block *new_block(size_t size)
{
    pb_arena_block *b = malloc(sizeof *b + size);
    if (b) {
        b->next = NULL;
        b->size = size;
        b->used = 0;
    }
    return b;
}

void *pb_arena_alloc(pb_arena *arena, size_t bytes)
{
    if (bytes > SIZE_MAX - 64)
        return NULL;
    bytes = (bytes + 15) & ~(size_t)15;
    pb_arena_block *b = arena->current;
    while (b && b->size - b->used < bytes) {
        /* Move on to a kept block if it is big enough, else insert a new one. */
        if (b->next && b->next->size >= bytes) {
            b = b->next;
            b->used = 0;
            break;
        }
        size_t size = b->size * 2 > bytes ? b->size * 2 : bytes;
        pb_arena_block *fresh = new_block(size);
        if (!fresh)
            return NULL;
        fresh->next = b->next;
        b->next = fresh;
        b = fresh;
    }
    if (!b) {
        b = new_block(bytes > 65536 ? bytes : 65536);
        if (!b)
            return NULL;
        arena->first = b;
    }
    arena->current = b;
    void *p = b->data + b->used;
    b->used += bytes;
    memset(p, 0, bytes);
    return p;
}

pb_arena_mark pb_arena_get_mark(const pb_arena *arena)
{
    pb_arena_mark m = {arena->current, arena->current ? arena->current->used : 0};
    return m;
}

void pb_arena_release(pb_arena *arena, pb_arena_mark mark)
{
    if (mark.block == NULL) {
        arena->current = arena->first;
        if (arena->first)
            arena->first->used = 0;
        return;
    }
    arena->current = mark.block;
    mark.block->used = mark.used;
}

void pb_arena_free(pb_arena *arena)
{
    pb_arena_block *b = arena->first;
    while (b) {
        pb_arena_block *next = b->next;
        free(b);
        b = next;
    }
    arena->first = arena->current = NULL;
}
