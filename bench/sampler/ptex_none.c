/* bench_sampler built without a Ptex install: the comparison is left out. */
#include "ptex_lookup.h"

int pb_bench_ptex_available(void)
{
    return 0;
}

pb_bench_ptex *pb_bench_ptex_create(const char *path, size_t cap_bytes, int get_per_lookup)
{
    (void)path;
    (void)cap_bytes;
    (void)get_per_lookup;
    return NULL;
}

void pb_bench_ptex_lookup(pb_bench_ptex *p, uint32_t face, float u, float v, float w, float *out)
{
    (void)p;
    (void)face;
    (void)u;
    (void)v;
    (void)w;
    out[0] = out[1] = out[2] = out[3] = 0.0f;
}

void pb_bench_ptex_stats(pb_bench_ptex *p, uint64_t *mem_used, uint64_t *peak_mem_used,
                         uint64_t *block_reads)
{
    (void)p;
    *mem_used = *peak_mem_used = *block_reads = 0;
}

void pb_bench_ptex_destroy(pb_bench_ptex *p)
{
    (void)p;
}
