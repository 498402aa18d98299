// bench_sampler's Ptex side: PtexFilter lookups on the .ptx that
// `paintbake export ptex` writes from the bench's bake, through a private
// PtexCache, the way a renderer reads Ptex.
//
// The filter is f_bilinear with noedgeblend: at a width of 2^-j it reads
// the face's 2^j x 2^j level (its width-to-level rounding picks j exactly
// for a power of two, and never a level finer than the face's own), takes
// the 2 x 2 texels around (u n - 0.5, v n - 0.5) and, with edge blending
// off, folds the weight of texels past the face's edge onto the edge row
// (the clamp border mode): the lattice, clamp and bilinear weights of
// pb_sampler_point on one level.  Ptex has no blend between two levels
// (lookups with Options::lerp on and off come back the same bits), so
// between powers of two it reads the one level nearest in filter width
// where ours blends the two around it.  It is the closest Ptex filter to
// ours: f_box has the same 2 x 2 support at a power-of-two width but
// between powers of two takes the finer level and widens its box to the
// footprint (3 texels), and f_gaussian and the bicubics are 4 texels wide.
#include "ptex_lookup.h"

#include <Ptexture.h>

#include <cstdio>
#include <string>

struct pb_bench_ptex {
    Ptex::PtexCache *cache = nullptr;
    Ptex::PtexTexture *texture = nullptr; // held (get_per_lookup == 0) or the cache's reader
    Ptex::PtexFilter *filter = nullptr;
    std::string path;
    Ptex::String error;
    bool get_per_lookup = false;
};

extern "C" int pb_bench_ptex_available(void)
{
    return 1;
}

extern "C" pb_bench_ptex *pb_bench_ptex_create(const char *path, size_t cap_bytes,
                                               int get_per_lookup)
{
    auto *p = new pb_bench_ptex;
    p->path = path;
    p->get_per_lookup = get_per_lookup != 0;
    p->cache = Ptex::PtexCache::create(0, cap_bytes, false);
    p->texture = p->cache->get(path, p->error);
    if (!p->texture) {
        std::fprintf(stderr, "bench_sampler: Ptex cannot open %s: %s\n", path, p->error.c_str());
        pb_bench_ptex_destroy(p);
        return nullptr;
    }
    Ptex::PtexFilter::Options opt(Ptex::PtexFilter::f_bilinear, false, 0.0f, true);
    p->filter = Ptex::PtexFilter::getFilter(p->texture, opt);
    if (p->get_per_lookup) {
        // The cache keeps its reader (the same object every get returns)
        // until the cache is released; released here, the texture's data
        // may be pruned between lookups.
        p->texture->release();
    }
    return p;
}

extern "C" void pb_bench_ptex_lookup(pb_bench_ptex *p, uint32_t face, float u, float v, float w,
                                     float *out)
{
    if (p->get_per_lookup) {
        Ptex::PtexTexture *t = p->cache->get(p->path.c_str(), p->error);
        p->filter->eval(out, 0, 4, (int)face, u, v, w, 0.0f, 0.0f, w);
        t->release();
    } else {
        p->filter->eval(out, 0, 4, (int)face, u, v, w, 0.0f, 0.0f, w);
    }
}

extern "C" void pb_bench_ptex_stats(pb_bench_ptex *p, uint64_t *mem_used, uint64_t *peak_mem_used,
                                    uint64_t *block_reads)
{
    Ptex::PtexCache::Stats s;
    p->cache->getStats(s);
    *mem_used = s.memUsed;
    *peak_mem_used = s.peakMemUsed;
    *block_reads = s.blockReads;
}

extern "C" void pb_bench_ptex_destroy(pb_bench_ptex *p)
{
    if (!p)
        return;
    if (p->filter)
        p->filter->release();
    if (p->texture && !p->get_per_lookup)
        p->texture->release();
    if (p->cache)
        p->cache->release();
    delete p;
}
