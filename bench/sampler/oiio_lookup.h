/* bench_sampler's OpenImageIO side, behind a C interface: oiio_lookup.cpp
 * when libopenimageio-dev is present, oiio_none.c (nothing available)
 * otherwise. */
#ifndef PB_BENCH_OIIO_LOOKUP_H
#define PB_BENCH_OIIO_LOOKUP_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct pb_bench_oiio pb_bench_oiio;

/* 1 when this build has the OpenImageIO side. */
int pb_bench_oiio_available(void);

/* A private TextureSystem with a handle per file (paths[i] = file i of the
 * bake) and a tile cache of `cap_bytes` (0: 1 GiB, room for every tile);
 * NULL on failure (printed). */
pb_bench_oiio *pb_bench_oiio_create(const char *const *paths, size_t count, size_t cap_bytes);

/* The cache size the TextureSystem reports using, in bytes (it may raise a
 * small request to its own minimum). */
double pb_bench_oiio_cap_bytes(pb_bench_oiio *o);

/* TextureSystem::texture of 4 channels of file `file` at (s, t) with the
 * footprint ds x dt (trilinear MIP, bilinear, clamp). */
void pb_bench_oiio_lookup(pb_bench_oiio *o, int file, float s, float t, float ds, float dt,
                          float *out);

void pb_bench_oiio_destroy(pb_bench_oiio *o);

#ifdef __cplusplus
}
#endif
#endif
