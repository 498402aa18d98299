/* bench_sampler's Ptex side, behind a C interface: ptex_lookup.cpp when
 * the build is given a Ptex install (PB_PTEX_PREFIX, cmake/PbPtex.cmake),
 * ptex_none.c (nothing available) otherwise. */
#ifndef PB_BENCH_PTEX_LOOKUP_H
#define PB_BENCH_PTEX_LOOKUP_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct pb_bench_ptex pb_bench_ptex;

/* 1 when this build has the Ptex side. */
int pb_bench_ptex_available(void);

/* A private PtexCache of `cap_bytes` (0: unlimited) holding the file at
 * `path`, opened raw (premultiply off: level 0 comes back as stored), and a
 * bilinear PtexFilter on it with edge blending off.  `get_per_lookup`:
 * every lookup takes the texture from the cache and releases it after, as
 * a renderer that looks textures up by name does; Ptex prunes only
 * textures nobody holds, so a cap acts only this way.  Otherwise the
 * texture is held from here to pb_bench_ptex_destroy.  NULL on failure
 * (printed). */
pb_bench_ptex *pb_bench_ptex_create(const char *path, size_t cap_bytes, int get_per_lookup);

/* PtexFilter::eval of 4 channels of face `face` at (u, v), filter width w
 * in u and in v (uw1 = w, vw2 = w). */
void pb_bench_ptex_lookup(pb_bench_ptex *p, uint32_t face, float u, float v, float w, float *out);

/* The cache's counters (PtexCache::getStats): bytes held now and at most,
 * and the data blocks read from the file so far. */
void pb_bench_ptex_stats(pb_bench_ptex *p, uint64_t *mem_used, uint64_t *peak_mem_used,
                         uint64_t *block_reads);

void pb_bench_ptex_destroy(pb_bench_ptex *p);

#ifdef __cplusplus
}
#endif
#endif
