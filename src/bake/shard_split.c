/* The cost-balanced split of a bake's quads into shards (shard.h): every
 * shard computes it from the same plan, so it must be deterministic and
 * exact, hence integer costs and a total order on ties.  Longest processing
 * time first is the classic greedy for this (within 4/3 of the optimum, and
 * the largest set exceeds the mean by less than the largest item), and its
 * O(n log n + n log N) with a heap is negligible beside the plan. */
#include "bake/shard.h"
#include "core/checked.h"

#include <stdlib.h>

uint64_t pb_bake_shard_cost(uint32_t k, pb_sample_mode sample, uint32_t seen_pairs)
{
    uint64_t texels = 0;
    for (uint32_t j = 0; j <= k; j++) {
        uint64_t side = (1ull << j) + (sample == PB_SAMPLE_VERTICES ? 1 : 0);
        texels += side * side;
    }
    return texels * (seen_pairs ? seen_pairs : 1);
}

typedef struct split_item {
    uint64_t cost;
    size_t index;
} split_item;

static int compare_items(const void *pa, const void *pb_)
{
    const split_item *a = pa, *b = pb_;
    if (a->cost != b->cost)
        return a->cost > b->cost ? -1 : 1;
    return a->index < b->index ? -1 : a->index > b->index;
}

typedef struct shard_load {
    uint64_t cost;
    uint32_t shard;
} shard_load;

static int load_less(const shard_load *a, const shard_load *b)
{
    return a->cost < b->cost || (a->cost == b->cost && a->shard < b->shard);
}

/* Restores the min-heap property below slot i. */
static void sift_down(shard_load *heap, size_t n, size_t i)
{
    for (;;) {
        size_t least = i, l = 2 * i + 1, r = l + 1;
        if (l < n && load_less(&heap[l], &heap[least]))
            least = l;
        if (r < n && load_less(&heap[r], &heap[least]))
            least = r;
        if (least == i)
            return;
        shard_load t = heap[i];
        heap[i] = heap[least];
        heap[least] = t;
        i = least;
    }
}

pb_result pb_bake_shard_split(const uint64_t *costs, size_t count, uint32_t shard_count,
                              uint32_t *out_shard, pb_error *err)
{
    if (shard_count == 0)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "bake: 0 shards");
    split_item *items = pb_calloc_array(count ? count : 1, sizeof *items);
    shard_load *heap = pb_calloc_array(shard_count, sizeof *heap);
    if (!items || !heap) {
        free(items);
        free(heap);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "bake: out of memory (shards)");
    }
    for (size_t i = 0; i < count; i++)
        items[i] = (split_item){costs[i], i};
    qsort(items, count, sizeof *items, compare_items);
    /* all loads 0, in shard order: already a heap */
    for (uint32_t s = 0; s < shard_count; s++)
        heap[s] = (shard_load){0, s};
    for (size_t i = 0; i < count; i++) {
        out_shard[items[i].index] = heap[0].shard;
        heap[0].cost += items[i].cost;
        sift_down(heap, shard_count, 0);
    }
    free(items);
    free(heap);
    return PB_OK;
}
