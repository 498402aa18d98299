/* Private to src/bake: splitting a bake into shards and the shard file
 * (PB_BAKE_SHARD_FILE, docs/farm.md), shard.c. */
#ifndef PB_BAKE_SHARD_H
#define PB_BAKE_SHARD_H

#include "bake/plan.h"

/* The estimated shading cost of a quad: the texels of all its levels (each
 * is one shaded point per variable) times the pose-view pairs that see it
 * (each is projected and filtered at every point), at least 1. */
uint64_t pb_bake_shard_cost(uint32_t k, pb_sample_mode sample, uint32_t seen_pairs);

/* Splits `count` items of the given costs into `shard_count` sets of about
 * equal total cost: longest processing time first (items by decreasing
 * cost, ties by index, each to the shard with the least cost so far, ties
 * to the lowest shard), so the largest set exceeds the mean by less than
 * the largest item.  Deterministic: every shard computes the same split.
 * out_shard[i] is item i's shard. */
pb_result pb_bake_shard_split(const uint64_t *costs, size_t count, uint32_t shard_count,
                              uint32_t *out_shard, pb_error *err);

/* What a shard writes into PB_BAKE_SHARD_FILE. */
typedef struct pb_bake_shard_desc {
    const char *scene_path;         /* as given to pb_scene_read */
    uint64_t scene_hash;            /* settings, meshes and pose-view pairs */
    const pb_bake_options *options; /* resolved; shard_index / shard_count used */
    pb_texture_data stored_data;    /* the data type of the shard's own files */
    uint64_t cost, total_cost;      /* of this shard, of the whole bake */
    size_t quad_count, total_quads; /* idem */
    size_t subdiv_count;
    const char *const *subdiv_names;
    const uint32_t *const *ptex; /* per subdiv: this shard's ptex ids, ascending */
    const size_t *ptex_counts;
} pb_bake_shard_desc;

/* Writes `path` (inside the bake's temporary directory: the swap makes it
 * durable and visible with the rest). */
pb_result pb_bake_shard_write(const char *path, const pb_bake_shard_desc *desc, pb_error *err);

/* The data type a bake's files are written in: options->data, except for
 * the shards of an OpenEXR atlas of centres, whose mip tail below the
 * per-quad levels the texture writer filters across quads from the values
 * it is given: they store float, so that the merge filters exactly what a
 * one-machine bake does. */
pb_texture_data pb_bake_shard_store_data(const pb_bake_options *options);

/* A shard (plan->o.shard_count > 0) keeps the quads of its own set and
 * leaves the others out as holes are (K = -1: no slot, no file, a hole's
 * manifest row), counting them in plan->other_shard_count.  Between the
 * rates and the layout; nothing for a whole bake. */
pb_result pb_bake_plan_shard(bake_plan *plan, pb_error *err);

/* The hash of a bake's inputs: the settings hash, then every subdiv's mesh
 * hash and pose-view pair hashes. */
uint64_t pb_bake_plan_scene_hash(const bake_plan *plan);

/* Writes the shard file of a shard's plan into `tmp_dir`. */
pb_result pb_bake_write_shard_file(const bake_plan *plan, const char *tmp_dir, pb_error *err);

/* Reads the scene hash of the shard in `dir`; errors name the file. */
pb_result pb_bake_shard_read_hash(const char *dir, uint32_t *out_index, uint32_t *out_count,
                                  uint64_t *out_scene_hash, pb_error *err);

#endif
