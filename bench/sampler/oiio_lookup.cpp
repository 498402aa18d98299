// bench_sampler's OpenImageIO side: TextureSystem::texture on the bake's
// atlas files, the way a renderer would call it (a handle per file and a
// per-thread info looked up once, so no file-name lookup per call).
#include "oiio_lookup.h"

#include <OpenImageIO/texture.h>
#include <OpenImageIO/ustring.h>

#include <cstdio>
#include <vector>

using namespace OIIO;

struct pb_bench_oiio {
    TextureSystem *ts = nullptr;
    TextureSystem::Perthread *thread = nullptr;
    std::vector<TextureSystem::TextureHandle *> handles;
    TextureOpt opt;
};

extern "C" int pb_bench_oiio_available(void)
{
    return 1;
}

extern "C" pb_bench_oiio *pb_bench_oiio_create(const char *const *paths, size_t count,
                                               size_t cap_bytes)
{
    auto *o = new pb_bench_oiio;
    o->ts = TextureSystem::create(false);
    // By default room for every tile of the bake, as our cache has: hits only.
    o->ts->attribute("max_memory_MB", cap_bytes ? float((double)cap_bytes / 1048576.0) : 1024.0f);
    o->ts->attribute("autotile", 0);
    o->thread = o->ts->get_perthread_info();
    for (size_t i = 0; i < count; i++) {
        o->handles.push_back(o->ts->get_texture_handle(ustring(paths[i]), o->thread));
        if (!o->handles.back()) {
            std::fprintf(stderr, "bench_sampler: OpenImageIO cannot open %s: %s\n", paths[i],
                         o->ts->geterror().c_str());
            pb_bench_oiio_destroy(o);
            return nullptr;
        }
    }
    o->opt.mipmode = TextureOpt::MipModeTrilinear;
    o->opt.interpmode = TextureOpt::InterpBilinear;
    o->opt.swrap = TextureOpt::WrapClamp;
    o->opt.twrap = TextureOpt::WrapClamp;
    return o;
}

extern "C" double pb_bench_oiio_cap_bytes(pb_bench_oiio *o)
{
    float mb = 0.0f;
    o->ts->getattribute("max_memory_MB", TypeFloat, &mb);
    return (double)mb * 1048576.0;
}

extern "C" void pb_bench_oiio_lookup(pb_bench_oiio *o, int file, float s, float t, float ds,
                                     float dt, float *out)
{
    if (!o->ts->texture(o->handles[(size_t)file], o->thread, o->opt, s, t, ds, 0.0f, 0.0f, dt, 4,
                        out))
        out[0] = out[1] = out[2] = out[3] = -1.0f;
}

extern "C" void pb_bench_oiio_destroy(pb_bench_oiio *o)
{
    if (!o)
        return;
    if (o->ts)
        TextureSystem::destroy(o->ts);
    delete o;
}
