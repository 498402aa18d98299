/* bench_sampler built without OpenImageIO: the comparison is left out. */
#include "oiio_lookup.h"

int pb_bench_oiio_available(void)
{
    return 0;
}

pb_bench_oiio *pb_bench_oiio_create(const char *const *paths, size_t count, size_t cap_bytes)
{
    (void)paths;
    (void)count;
    (void)cap_bytes;
    return NULL;
}

double pb_bench_oiio_cap_bytes(pb_bench_oiio *o)
{
    (void)o;
    return 0.0;
}

void pb_bench_oiio_lookup(pb_bench_oiio *o, int file, float s, float t, float ds, float dt,
                          float *out)
{
    (void)o;
    (void)file;
    (void)s;
    (void)t;
    (void)ds;
    (void)dt;
    out[0] = out[1] = out[2] = out[3] = 0.0f;
}

void pb_bench_oiio_destroy(pb_bench_oiio *o)
{
    (void)o;
}
