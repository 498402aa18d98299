/* Overflow-checked size arithmetic and allocation.  Every size that comes
 * from a file goes through these before it reaches malloc, so a crafted
 * size fails cleanly instead of wrapping. */
#ifndef PB_CORE_CHECKED_H
#define PB_CORE_CHECKED_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

/* a*b into *out; false on overflow. */
static inline bool pb_mul_size(size_t a, size_t b, size_t *out)
{
    if (a != 0 && b > SIZE_MAX / a)
        return false;
    *out = a * b;
    return true;
}

static inline bool pb_add_size(size_t a, size_t b, size_t *out)
{
    if (b > SIZE_MAX - a)
        return false;
    *out = a + b;
    return true;
}

/* calloc of count*size bytes with the product checked; NULL on overflow. */
static inline void *pb_calloc_array(size_t count, size_t size)
{
    size_t bytes;
    if (!pb_mul_size(count, size, &bytes))
        return NULL;
    return calloc(bytes ? count : 1, bytes ? size : 1);
}

/* realloc to count*size bytes with the product checked; NULL on overflow
 * (the old block is then left as it was). */
static inline void *pb_realloc_array(void *ptr, size_t count, size_t size)
{
    size_t bytes;
    if (!pb_mul_size(count, size, &bytes))
        return NULL;
    return realloc(ptr, bytes ? bytes : 1);
}

/* Grows *array (of *cap elements of elem_size bytes) to hold at least
 * `need`, doubling from `first`; false when out of memory or on overflow
 * (the array is then left as it was). */
static inline bool pb_grow_array(void **array, size_t *cap, size_t need, size_t elem_size,
                                 size_t first)
{
    if (need <= *cap)
        return true;
    size_t n = *cap ? *cap : first;
    while (n < need) {
        if (n > SIZE_MAX / 2)
            return false;
        n *= 2;
    }
    void *p = pb_realloc_array(*array, n, elem_size);
    if (!p)
        return false;
    *array = p;
    *cap = n;
    return true;
}

#endif
