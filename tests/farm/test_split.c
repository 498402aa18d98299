/* The split of a bake's quads into shards (src/bake/shard_split.c): the cost of a
 * quad against counted texels, and the longest-processing-time-first split
 * against hand-worked assignments and its textbook bound (the largest shard
 * exceeds the mean by less than the largest item). */
#include "bake/shard.h"
#include "test_util.h"

#include <stdint.h>

PB_TEST(cost_counts_texels_and_pairs)
{
    /* centres, K = 2: 1 + 4 + 16 texels, seen by 3 pairs */
    PB_CHECK(pb_bake_shard_cost(2, PB_SAMPLE_CENTERS, 3) == 63);
    /* vertices, K = 1: 2x2 + 3x3 */
    PB_CHECK(pb_bake_shard_cost(1, PB_SAMPLE_VERTICES, 1) == 13);
    /* a quad no pair sees still costs its texels */
    PB_CHECK(pb_bake_shard_cost(0, PB_SAMPLE_CENTERS, 0) == 1);
    /* K = 12 centres: (4^13 - 1) / 3 */
    PB_CHECK(pb_bake_shard_cost(12, PB_SAMPLE_CENTERS, 1) == 22369621u);
}

PB_TEST(split_hand_worked)
{
    /* by decreasing cost 5 5 4 4 3 3 3 onto 3 shards: 5->0, 5->1, 4->2,
     * 4->2 (4 < 5), 3->0, 3->1 (loads 8 8 8), 3->0 (the lowest of a tie) */
    const uint64_t costs[] = {3, 5, 4, 3, 5, 3, 4};
    const uint32_t want[] = {0, 0, 2, 1, 1, 0, 2};
    uint32_t got[7];
    PB_CHECK(pb_bake_shard_split(costs, 7, 3, got, NULL) == PB_OK);
    for (int i = 0; i < 7; i++)
        PB_CHECK(got[i] == want[i]);
}

PB_TEST(split_ties_by_index)
{
    /* equal costs: items in index order, each to the least-loaded, lowest shard */
    const uint64_t costs[] = {7, 7, 7, 7, 7};
    uint32_t got[5];
    PB_CHECK(pb_bake_shard_split(costs, 5, 2, got, NULL) == PB_OK);
    const uint32_t want[] = {0, 1, 0, 1, 0};
    for (int i = 0; i < 5; i++)
        PB_CHECK(got[i] == want[i]);
}

PB_TEST(split_more_shards_than_items)
{
    const uint64_t costs[] = {1, 9};
    uint32_t got[2];
    PB_CHECK(pb_bake_shard_split(costs, 2, 5, got, NULL) == PB_OK);
    PB_CHECK(got[1] == 0 && got[0] == 1);
    PB_CHECK(pb_bake_shard_split(costs, 0, 3, got, NULL) == PB_OK);
    pb_error err;
    PB_CHECK(pb_bake_shard_split(costs, 2, 0, got, &err) == PB_ERR_INVALID_ARGUMENT);
}

PB_TEST(split_bound_and_determinism)
{
    enum { N = 20000, SHARDS = 37 };
    static uint64_t costs[N];
    static uint32_t a[N], b[N];
    uint64_t state = 12345, total = 0, largest = 0;
    for (int i = 0; i < N; i++) {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        /* costs of quads: texels 4^K for K 0..7 times 1..12 pairs */
        uint32_t k = (uint32_t)(state >> 61) + (uint32_t)((state >> 40) & 1);
        costs[i] = pb_bake_shard_cost(k, PB_SAMPLE_CENTERS, 1 + (uint32_t)((state >> 20) % 12));
        total += costs[i];
        if (costs[i] > largest)
            largest = costs[i];
    }
    PB_CHECK(pb_bake_shard_split(costs, N, SHARDS, a, NULL) == PB_OK);
    PB_CHECK(pb_bake_shard_split(costs, N, SHARDS, b, NULL) == PB_OK);
    uint64_t load[SHARDS] = {0};
    for (int i = 0; i < N; i++) {
        PB_CHECK(a[i] == b[i]);
        PB_CHECK(a[i] < SHARDS);
        load[a[i]] += costs[i];
    }
    uint64_t max = 0, sum = 0;
    for (int s = 0; s < SHARDS; s++) {
        sum += load[s];
        if (load[s] > max)
            max = load[s];
    }
    PB_CHECK(sum == total);
    PB_CHECK((double)max <= (double)total / SHARDS + (double)largest);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
