/* paintbake sampler: the runtime side of a bake (docs/bake-format.md).
 *
 * A renderer opens a bake once (pb_sampler_open on OUT or OUT/manifest.json)
 * and then asks for paint per quad grid (pb_sampler_grid) or per point
 * (pb_sampler_point), or wraps the sampler in a pb_shader
 * (pb_sampler_create_shader) so that code written against
 * pb_shader_shade_grid (paintbake/shader.h) shades baked paint unchanged.
 *
 * Lookups follow the dicing rate n (1/du, 1/dv for a point):
 *  - at n = 2^j <= 2^K (K = the quad's finest baked level) in the bake's
 *    sample mode, a grid is a straight copy of the quad's level-j block and a
 *    point at a micropolygon centre (vertex, for a vertices bake) returns
 *    the stored texel: bit for bit what the file holds;
 *  - otherwise values are interpolated bilinearly on the sample lattice of
 *    the quad's own block (centres or vertices), clamped to the block, so
 *    texels of two quads are never mixed; a rate between two power-of-two
 *    levels blends them linearly in log2(rate); a rate above 2^K uses level
 *    K, a rate below 1 level 0.
 *
 * Memory: decoded tiles are kept in a cache bounded by options.cache_bytes,
 * the least recently used evicted first; the bound holds after every call,
 * even for a cap smaller than one tile (such a tile is read, used and
 * dropped).  Tiles are held as 32-bit floats, or in the file's type
 * (options.compact_tiles: by default once the files' tiles outgrow the
 * cap).  Outside the cap the sampler keeps a small,
 * fixed amount per open texture file, per file descriptor and per thread
 * that has looked up (src/sampler/sampler.c lists it).  A cache hit never
 * allocates; a miss allocates the tile it reads.
 *
 * Files: texture files are opened on first use.  At most
 * options.max_open_files of them hold file descriptors at once; beyond it
 * the files read least recently close theirs and reopen on their next
 * miss, after checking that the path still names the file first opened.
 * A file replaced since fails that lookup with PB_ERR_IO rather than mixing
 * two bakes.
 *
 * Ownership: the caller owns the pb_sampler and closes it with
 * pb_sampler_close.  Names, tables and file records it returns are
 * borrowed and valid until then.  A shader made by pb_sampler_create_shader
 * borrows the sampler, which must outlive it.
 *
 * Threads: a pb_sampler is internally synchronised: any number of threads
 * may look up on one handle at once, and a lookup whose tiles are cached
 * never waits for another thread's file I/O.  The manifest's tables are
 * immutable after pb_sampler_open.  pb_sampler_close may not run
 * concurrently with any other call on the handle.
 *
 * Errors: a missing, truncated or corrupt manifest or texture file, a
 * version this build does not know (PB_ERR_VERSION), or a lookup outside
 * the bake (unknown subdiv, variable, face, quad or ptex id, or a hole:
 * PB_ERR_NOT_FOUND) return a code and fill the caller's pb_error with the
 * file and the JSON path, level or tile.  A texture file that fails to open
 * keeps failing with the same error on every lookup that needs it.
 */
#ifndef PAINTBAKE_SAMPLER_H
#define PAINTBAKE_SAMPLER_H

#include "paintbake/core.h"
#include "paintbake/shader.h"
#include "paintbake/subdiv.h"
#include "paintbake/texture.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct pb_sampler pb_sampler;

/* Zero-initialised (or NULL) = defaults. */
typedef struct pb_sampler_options {
    size_t struct_size; /* sizeof(pb_sampler_options), or 0 for this version's (core.h) */
    /* Bytes of decoded tiles kept in memory; 0 = 256 MiB.  The cap covers
     * the decoded tiles (as floats, or in the file's type with
     * compact_tiles) and nothing else: no compressed copy of a tile is
     * kept, and what each open file holds to read a tile (one tile's
     * compressed and decoded bytes per libtiff handle) is outside it, as
     * "Memory" above says.  Below the working set of the lookups, every
     * miss decodes a whole tile (BENCHMARKS.md, "Sampler": what that costs
     * at a quarter of it).  Evicted tiles leave the cap at once but are
     * freed in batches: pb_sampler_stats.cache_retired. */
    size_t cache_bytes;
    /* Limits for every texture file (see pb_texture_open). */
    pb_texture_open_options texture;
    /* Texture files holding descriptors at once (a per-quad bake has a file
     * per quad and variable, more than a process may open); 0 = an eighth
     * of the process's RLIMIT_NOFILE, between 16 and 512.  See "Files"
     * above for what happens beyond it. */
    size_t max_open_files;
    /* How tiles are held.  > 0: in the file's type (half, uint8, uint16),
     * so the cache's bytes hold two (four) times as many tiles, at the
     * price of a conversion on every read (grids are slower, BENCHMARKS.md
     * "Sampler").  < 0: always as 32-bit floats.  0, the default:
     * automatic, floats while every tile of the files opened so far fits
     * cache_bytes as floats (the whole bake, under the default cap, for
     * most bakes), the file's type for the files opened beyond that, where
     * the cap binds and twice the tiles is worth the conversion.  A value
     * is turned into the same float either way. */
    int compact_tiles;
} pb_sampler_options;

/* Cache counters since pb_sampler_open (a consistent snapshot). */
typedef struct pb_sampler_stats {
    size_t cache_bytes;            /* bytes of tiles (and their records) held now, <= cache_cap */
    size_t cache_cap;              /* the configured cap */
    size_t cache_peak;             /* the most bytes held at the end of any lookup */
    size_t tiles_cached;           /* tiles held now */
    uint64_t hits, misses;         /* tile requests found in / read into the cache */
    uint64_t evictions;            /* tiles dropped to respect the cap */
    size_t files_open;             /* texture files opened so far */
    size_t files_with_descriptors; /* of those, holding descriptors now */
    size_t max_open_files;         /* the cap on those (options.max_open_files) */
    /* Bytes of the tiles evicted since the last batch of them was freed,
     * outside cache_bytes.  Evicted tiles are freed in batches, once a
     * sixteenth of the cap is waiting (freeing costs a system call, and a
     * tile is freed only when no lookup that began before its eviction
     * still runs): so tiles held come to at most about cache_cap * 17 / 16,
     * and a sampler that goes idle after evicting keeps these bytes until
     * its next miss or its close. */
    size_t cache_retired;
} pb_sampler_stats;

/* Opens a bake: `path` is its directory or its manifest.json.  Parses and
 * validates the whole manifest (version, required keys, types, index
 * ranges, each file's level sizes against its K and slot grid); opens no
 * texture file.  Errors: PB_ERR_IO (missing), PB_ERR_PARSE (not JSON),
 * PB_ERR_VERSION, PB_ERR_INVALID_INPUT (a key missing or wrong, with its
 * JSON path in err->where), PB_ERR_LIMIT, PB_ERR_NO_MEMORY. */
PB_API pb_result pb_sampler_open(const char *path, const pb_sampler_options *options,
                                 pb_sampler **out_sampler, pb_error *err);

/* Accepts NULL.  No lookup may be running, no shader of it alive. */
PB_API void pb_sampler_close(pb_sampler *sampler);

/* The bake's sample mode (centers or vertices). */
PB_API pb_sample_mode pb_sampler_sample_mode(const pb_sampler *sampler);

/* Subdivs and variables, in manifest order.  Names are borrowed.  Out of
 * range: NULL / 0. */
PB_API size_t pb_sampler_subdiv_count(const pb_sampler *sampler);
PB_API const char *pb_sampler_subdiv_name(const pb_sampler *sampler, size_t subdiv);
PB_API size_t pb_sampler_quad_count(const pb_sampler *sampler, size_t subdiv);
PB_API size_t pb_sampler_variable_count(const pb_sampler *sampler);
PB_API const char *pb_sampler_variable_name(const pb_sampler *sampler, size_t variable);
PB_API uint32_t pb_sampler_variable_channels(const pb_sampler *sampler, size_t variable);
/* The index of the subdiv / variable called `name` into *out_index, as
 * pb_shader_find_*: PB_ERR_INVALID_ARGUMENT (NULL sampler, name or
 * out_index), PB_ERR_NOT_FOUND "no subdiv named 'x' (the bake has: a, b)"
 * with the manifest in err->file. */
PB_API pb_result pb_sampler_find_subdiv(const pb_sampler *sampler, const char *name,
                                        size_t *out_index, pb_error *err);
PB_API pb_result pb_sampler_find_variable(const pb_sampler *sampler, const char *name,
                                          size_t *out_index, pb_error *err);

/* One quad of the manifest. */
typedef struct pb_sampler_quad {
    uint32_t face, quad; /* control face and its quad id */
    int32_t k;           /* finest level; -1 for a hole (no surface, not baked) */
} pb_sampler_quad;

/* The record of ptex face `ptex`; PB_ERR_NOT_FOUND out of range. */
PB_API pb_result pb_sampler_get_quad(const pb_sampler *sampler, size_t subdiv, uint32_t ptex,
                                     pb_sampler_quad *out, pb_error *err);

/* The ptex id of quad `quad` of control face `face`; PB_ERR_NOT_FOUND for
 * an unknown face or quad. */
PB_API pb_result pb_sampler_ptex(const pb_sampler *sampler, size_t subdiv, uint32_t face,
                                 uint32_t quad, uint32_t *out_ptex, pb_error *err);

/* Floats pb_sampler_grid writes: pb_grid_point_count(rate, mode) * (C + 1). */
PB_API size_t pb_sampler_grid_output_count(const pb_sampler *sampler, size_t variable,
                                           uint32_t rate, pb_sample_mode mode);

/* The grid of ptex face `ptex` at `rate` (1..PB_MAX_DICE_RATE) in `mode`,
 * laid out as pb_shader_shade_grid's: point k (pb_grid_point_uv order) gets
 * out[k*(C+1) + c] = channel c, out[k*(C+1) + C] = coverage.  Errors:
 * PB_ERR_INVALID_ARGUMENT, PB_ERR_NOT_FOUND (ids, holes), texture errors
 * (PB_ERR_IO, PB_ERR_CORRUPT, ...); `out` is then unspecified. */
PB_API pb_result pb_sampler_grid(pb_sampler *sampler, size_t subdiv, uint32_t ptex, uint32_t rate,
                                 pb_sample_mode mode, size_t variable, float *out, pb_error *err);

/* The paint of one point (u, v) in [0, 1]^2 of quad `quad` of control face
 * `face`, for a micropolygon of size du x dv (the level follows
 * max(1/du, 1/dv); du, dv > 0): C + 1 floats into `out`.  Errors as for
 * pb_sampler_grid (u, v outside [0, 1] or non-finite: INVALID_ARGUMENT). */
PB_API pb_result pb_sampler_point(pb_sampler *sampler, size_t subdiv, uint32_t face, uint32_t quad,
                                  size_t variable, double u, double v, double du, double dv,
                                  float *out, pb_error *err);

PB_API void pb_sampler_get_stats(const pb_sampler *sampler, pb_sampler_stats *out);

/* What the manifest says about the bake and its texture files (for
 * `paintbake info`).  Strings are borrowed from the sampler. */
typedef struct pb_sampler_file_info {
    const char *path; /* relative to the bake directory */
    size_t subdiv, variable;
    uint32_t k; /* the K of its quads */
    uint32_t quad_count, cols, rows;
    uint64_t bytes;     /* as recorded by the baker */
    size_t level_count; /* k + 1 per-quad levels, finest first */
    const pb_texture_size *levels;
} pb_sampler_file_info;

PB_API const char *pb_sampler_layout_name(const pb_sampler *sampler); /* "atlas", "perquad" */
PB_API size_t pb_sampler_file_count(const pb_sampler *sampler);
/* PB_ERR_NOT_FOUND out of range. */
PB_API pb_result pb_sampler_get_file(const pb_sampler *sampler, size_t index,
                                     pb_sampler_file_info *out, pb_error *err);

/* A pb_shader (backend "baked") whose pb_shader_shade_grid is
 * pb_sampler_grid.  Borrows `sampler`: destroy the shader first. */
PB_API pb_result pb_sampler_create_shader(pb_sampler *sampler, pb_shader **out_shader,
                                          pb_error *err);

#ifdef __cplusplus
}
#endif
#endif
