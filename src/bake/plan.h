/* Private to src/bake: the plan of a bake (plan.c).
 *
 * The plan is everything a bake decides before it shades: the resolved
 * options, the channel names, the input hashes, every quad's K, hash and
 * slot, the (subdiv, K) groups with their atlas grids, and the file list.
 * pb_bake_plan_create(), pb_bake_plan_rates() and pb_bake_plan_layout()
 * build it in that order; after that every stage reads it through a
 * `const bake_plan *` and keeps what it changes in its own state. */
#ifndef PB_BAKE_PLAN_H
#define PB_BAKE_PLAN_H

#include "bake/bake_internal.h"
#include "bake/manifest.h"
#include "core/levels.h"
#include "core/parallel.h"

typedef struct bake_quad {
    uint32_t face, quad;
    int32_t k;               /* -1: a hole (not baked) */
    uint32_t slot;           /* index in its group */
    uint64_t hash;           /* recorded in the manifest (pb_bake_hash_quad) */
    uint64_t seen_hash;      /* of the pairs that see it (pb_bake_probe_quad) */
    uint64_t view_seen_hash; /* of the same pairs' view hashes (pb_bake_hash_pair_view) */
    uint32_t seen;           /* pose-view pairs that see it */
} bake_quad;

typedef struct bake_group {
    uint32_t k, cols, rows, count;
    size_t *file_index; /* per variable (atlas layout) */
} bake_group;

/* The side, in pixels, of the paint tiles whose hashes tell an incremental
 * bake where an image changed (docs/bake-format.md, section 6). */
#define PB_BAKE_TILE 32u

/* Level j's box is stored for the levels 0 .. PB_BAKE_READ_LEVELS - 1;
 * the finer levels read within the last one (footprint.c). */
#define PB_BAKE_READ_LEVELS 4u

/* The tiles tx0..tx1 x ty0..ty1 of a pair's images that a quad's shading
 * can read at any level, i.e. level 0's (tx0 > tx1: none), and whether the
 * pair sees the quad (its hash is then part of the quad's,
 * docs/bake-format.md, section 1).  The boxes of the finer levels are
 * nested in it: shrink[j - 1] holds, 4 bits per side (x0, y0, x1, y1 from
 * the low bits), how many tiles level j's box is inside level j - 1's on
 * that side (at most 15: a smaller inset is still a bound), so a level's
 * box costs 2 bytes instead of 8 (pb_bake_reads_level). */
typedef struct bake_reads {
    uint16_t tx0, ty0, tx1, ty1;
    uint16_t shrink[PB_BAKE_READ_LEVELS - 1];
    uint8_t seen;
} bake_reads;

/* The box of `rd` that level j (rate 2^j) can read. */
static inline bake_reads pb_bake_reads_level(bake_reads rd, uint32_t j)
{
    for (uint32_t l = 1; l <= j && l < PB_BAKE_READ_LEVELS && rd.tx0 <= rd.tx1; l++) {
        const unsigned s = rd.shrink[l - 1];
        rd.tx0 = (uint16_t)(rd.tx0 + (s & 15u));
        rd.ty0 = (uint16_t)(rd.ty0 + (s >> 4 & 15u));
        rd.tx1 = (uint16_t)(rd.tx1 - (s >> 8 & 15u));
        rd.ty1 = (uint16_t)(rd.ty1 - (s >> 12 & 15u));
    }
    return rd;
}

typedef struct bake_subdiv {
    const pb_scene_subdiv *sd;
    size_t quad_count;
    bake_quad *quads; /* indexed by ptex id */
    int group_of_k[PB_MAX_K + 1];
    size_t group_count;
    bake_group groups[PB_MAX_K + 1];
    uint64_t mesh_hash;
    size_t pair_count;
    uint64_t *pair_hashes;
    uint64_t *pair_views;   /* [pair]: pb_bake_hash_pair_view */
    uint64_t *image_hashes; /* [pair * V + v] */
    size_t *quad_files;     /* perquad: [ptex * V + v], SIZE_MAX for holes */
    /* dirty regions (footprint.c) */
    uint64_t *pair_geometry;   /* [pair]: pb_bake_hash_pair_geometry */
    uint32_t *tile_cols;       /* [pair] */
    uint32_t *tile_rows;       /* [pair] */
    uint64_t **tile_hashes;    /* [pair * V + v], NULL where no image */
    pb_bake_landing *landings; /* [ptex * pair_count + pair], from the rates */
    bake_reads *reads;         /* [ptex * pair_count + pair] */
} bake_subdiv;

/* A quad to bake. */
typedef struct bake_work {
    uint32_t subdiv, ptex;
} bake_work;

typedef struct bake_plan {
    const pb_scene *scene;
    pb_bake_options o; /* resolved */
    const char *ext;   /* "tx" or "exr" */
    size_t var_count;
    char ***channel_names; /* per variable: C + 1 names */
    bake_subdiv *subs;
    size_t sub_count;
    pb_bake_file *files;
    size_t file_count, file_capacity;
    uint64_t settings_hash;
    uint64_t quad_settings_hash; /* pb_bake_hash_quad_settings */
    /* every quad with surface; after pb_bake_plan_layout, largest K first */
    bake_work *work;
    size_t work_count;
    size_t quad_count, hole_count;
    uint32_t max_k; /* over all groups */
    /* the data type of the files written: o.data, but float for the shards
     * of an OpenEXR atlas of centres (shard.c) */
    pb_texture_data store_data;
    /* a shard (o.shard_count > 0): its estimated cost, the whole bake's, and
     * the quads left to the other shards (shard.c) */
    uint64_t shard_cost, total_cost;
    size_t other_shard_count;
    /* set before the rates by a bake with no earlier bake to reuse: the
     * footprints (bake_reads) have no reader and are not made */
    int footprints_unread;
} bake_plan;

/* Side of a quad's block at rate 2^j: grid centres, or vertices. */
static inline uint32_t pb_bake_block_size(uint32_t j, pb_sample_mode mode)
{
    return (1u << j) + (mode == PB_SAMPLE_VERTICES ? 1u : 0u);
}

/* The tile side of file f: in an atlas of centres, a quad's
 * finest block (2^k) clamped to 16..64, so that a reader's miss at the
 * finest level inflates one quad's block and no neighbour's (TIFF wants
 * tile sides that are multiples of 16; a 64 x 64 tile of K = 5 blocks
 * held 4 quads, of K = 4 blocks 16).  One side per file, not per level:
 * an OpenEXR mipmap has one tile description for all its levels, and the
 * coarser levels, a quarter of the bytes each, matter little to a miss.
 * Vertex blocks (2^k + 1) meet tiles of any size unaligned, and a
 * per-quad file is one quad already: both keep the texture layer's
 * default (docs/bake-format.md, section 4). */
static inline uint32_t pb_bake_file_tile(const bake_plan *plan, const pb_bake_file *f)
{
    if (f->ptex != UINT32_MAX || plan->o.sample == PB_SAMPLE_VERTICES)
        return PB_TEXTURE_DEFAULT_TILE;
    const uint32_t block = 1u << f->k;
    return block < 16u ? 16u : block > PB_TEXTURE_DEFAULT_TILE ? PB_TEXTURE_DEFAULT_TILE : block;
}

static inline const bake_quad *pb_bake_plan_quad(const bake_plan *plan, bake_work w)
{
    return &plan->subs[w.subdiv].quads[w.ptex];
}

/* The group of a baked quad of subdiv `bs`. */
static inline const bake_group *pb_bake_quad_group(const bake_subdiv *bs, const bake_quad *bq)
{
    return &bs->groups[bs->group_of_k[bq->k]];
}

/* `in` (NULL: defaults) with every default filled in and every value
 * checked. */
pb_result pb_bake_resolve_options(const pb_scene *scene, const pb_bake_options *in,
                                  pb_bake_options *o, pb_error *err);

/* The setup stage: channel names, input hashes, the quads and their
 * faces.  *out is set, even on failure (then to destroy). */
pb_result pb_bake_plan_create(const pb_scene *scene, const pb_bake_options *resolved,
                              bake_plan **out, pb_error *err);

/* The rates stage, on the plan's threads: every quad's K and input hash.
 * `monitor` (with `monitor_ctx`) runs on the calling thread every `period`
 * seconds at most, as in pb_parallel. */
pb_result pb_bake_plan_rates(bake_plan *plan, pb_parallel_monitor_fn monitor, void *monitor_ctx,
                             double period, pb_error *err);

/* After the rates: every quad's bake_reads (footprint.c). */
pb_result pb_bake_plan_footprints(bake_plan *plan, pb_error *err);
/* Frees every quad's bake_reads once their only readers, the reuse stages
 * (reuse.c, reuse_sources.c), are done: 16 bytes per quad and pair that the
 * shading would otherwise hold to the end. */
void pb_bake_plan_drop_reads(bake_plan *plan);

/* A shard's share of the quads (pb_bake_plan_shard, shard.c), then groups
 * by (subdiv, K) with their atlas grids, the file list (names, level
 * sizes) and the work list sorted largest K first. */
pb_result pb_bake_plan_layout(bake_plan *plan, pb_error *err);

void pb_bake_plan_destroy(bake_plan *plan);

#endif
