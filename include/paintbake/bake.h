/* paintbake bake: turn the live projection paint of a scene into per-quad
 * mipmaps stored in standard texture files, once, so that rendering never
 * projects paint again (docs/bake-format.md specifies the output).
 *
 * A bake, for every subdiv of the scene:
 *  1. chooses each quad's highest baking resolution 2^K: the rate at which
 *     one micropolygon spans about one paint pixel in the pose-view pair
 *     that sees the quad largest (pb_bake_quad_extent), rounded up to a
 *     power of two and clamped to max_resolution (K = 0 where no view sees
 *     the quad);
 *  2. shades every quad at every rate 2^j, j = 0..K, for every variable,
 *     with the live shader (pb_shader_shade_grid, whose footprint follows
 *     the rate, so coarse levels are filtered paint, not box-filtered fine
 *     levels), channels plus coverage;
 *  3. stores the levels as texture files (pb_texture_writer): an atlas per
 *     (subdiv, variable, K) or one file per quad, and writes a manifest
 *     (OUT/manifest.json) that lists every file and every quad's K, file and
 *     slot, with hashes of the inputs that produced it.
 *
 * Output is atomic (docs/bake-format.md, section 6): under a lock,
 * OUT.lock beside OUT, everything is written into a directory beside the
 * target (OUT.tmp-<host>-<pid>-<random>, whose first file is the marker
 * PB_BAKE_TMP_MARKER), the manifest last, made durable by one syncfs(),
 * and swapped into place at the end; a failed or killed bake leaves a
 * previous OUT untouched.  Where the file system lacks RENAME_EXCHANGE a
 * kill between the two renames of the commit leaves OUT missing, with
 * both bakes complete beside it: the next bake into OUT, or
 * pb_bake_recover, restores it first, then removes what killed bakes left.
 *
 * Threads: pb_bake_run uses options->thread_count worker threads that take
 * quads from a shared counter and write disjoint slots of preallocated
 * buffers, so the files are bit-identical for any thread count.  The
 * progress callback is called on the thread that called pb_bake_run, never
 * on a worker.  The scene is only read.  The library never prints.
 *
 * Ownership: the scene, the options (and their pattern string) and the
 * caller's stats are borrowed for the call; nothing outlives it but the
 * files written.
 */
#ifndef PAINTBAKE_BAKE_H
#define PAINTBAKE_BAKE_H

#include "paintbake/core.h"
#include "paintbake/scene.h"
#include "paintbake/subdiv.h"
#include "paintbake/texture.h"

#include <signal.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The manifest format version this build writes and reads
 * ("paintbake_bake": 1). */
#define PB_BAKE_MANIFEST_VERSION 1

/* Probe rate of the resolution estimate when options->probe_rate is 0. */
#define PB_BAKE_DEFAULT_PROBE_RATE 8u

/* The marker file a bake writes first into its temporary directory: only
 * directories holding it are ever removed as stale. */
#define PB_BAKE_TMP_MARKER ".paintbake-bake-tmp"

/* The default file-name pattern of the per-quad layout. */
#define PB_BAKE_DEFAULT_PATTERN "{subdiv}/{var}/{face}_{quad}.{ext}"

typedef enum pb_bake_layout {
    PB_BAKE_LAYOUT_ATLAS = 0, /* one file per (subdiv, variable, K), its quads side by side */
    PB_BAKE_LAYOUT_PERQUAD    /* one mipmapped file per (quad, variable) */
} pb_bake_layout;

enum {
    /* Reuse quads of the previous bake in the output directory whose input
     * hash is unchanged: their levels are read back from the old files
     * instead of being shaded again.  Without a readable previous manifest
     * every quad is shaded (not an error). */
    PB_BAKE_INCREMENTAL = 1u << 0,
    /* With source_dirs: every quad must be found in a source (a merge of
     * shards); a quad in none fails the bake instead of being shaded, and
     * each source must be a shard of this scene (its shard.json's scene
     * hash equals the bake's). */
    PB_BAKE_SOURCES_ONLY = 1u << 1,
    /* Commit with two renames through OUT.old-*, as on file systems without
     * RENAME_EXCHANGE (NFS and others), even where the exchange works: for
     * tests of that path (docs/bake-format.md, section 6). */
    PB_BAKE_NO_EXCHANGE = 1u << 2
};

/* The folder of an incremental bake's depth-map cache inside OUT: one
 * compressed file per view of the asset, named by the hash of the map's
 * inputs (docs/bake-format.md, section 6). */
#define PB_BAKE_DEPTH_CACHE_FOLDER ".depth-cache"

/* The file a shard writes beside its manifest (docs/farm.md). */
#define PB_BAKE_SHARD_FILE "shard.json"
#define PB_BAKE_SHARD_VERSION 1

/* Zero-initialised (or NULL) = defaults. */
typedef struct pb_bake_options {
    size_t struct_size;       /* sizeof(pb_bake_options), or 0 for this version's (core.h) */
    pb_bake_layout layout;    /* default atlas */
    pb_texture_format format; /* default TIFF */
    pb_texture_data data;     /* default half; uint8/uint16 need TIFF */
    pb_texture_compression compression; /* default: the texture layer's (zip) */
    pb_sample_mode sample;              /* default centers */
    /* Highest per-quad resolution: a power of two 1..PB_MAX_DICE_RATE;
     * 0 = the scene's options.max_resolution. */
    uint32_t max_resolution;
    /* Rate of the probe grid of the resolution estimate; 0 = 8; 1..64. */
    uint32_t probe_rate;
    /* Worker threads; 0 = 1.  (The CLI passes the number of cores.) */
    unsigned thread_count;
    uint32_t flags; /* PB_BAKE_* */
    /* Per-quad layout: the file name of a (quad, variable) relative to the
     * output directory, with placeholders {subdiv} {var} {face} {quad}
     * {ptex} {ext} ("tx" or "exr").  NULL = PB_BAKE_DEFAULT_PATTERN.  It
     * must be relative, without "..", and name a distinct file per quad
     * and variable ({face} and {quad}, or {ptex}, plus {var} and {subdiv}
     * when the scene has several). */
    const char *pattern;
    /* Seconds between progress callbacks; 0 = 0.1. */
    double progress_interval;
    /* zlib level of zip compression, 1 (fastest) .. 9 (smallest); 0 = the
     * texture layer's default, PB_TEXTURE_DEFAULT_ZIP_LEVEL (see
     * pb_texture_desc.zip_level; other compressions ignore it). */
    int zip_level;
    /* Cancellation: when non-NULL, pb_bake_run's thread polls *abort_flag
     * (about every 20 ms while workers run, and between stages); once it is
     * non-zero the bake stops, removes its temporary directory and fails
     * with PB_ERR_CANCELLED ("bake cancelled").  A signal handler may set
     * it: it is only read on the thread that called pb_bake_run. */
    const volatile sig_atomic_t *abort_flag;
    /* Sharding (docs/farm.md): with shard_count > 0 the bake plans every
     * quad as usual, splits them into shard_count sets of about equal
     * estimated cost (texels times the pose-view pairs that see the quad)
     * and bakes set shard_index only (0-based); the other quads are left
     * out as holes are, and PB_BAKE_SHARD_FILE describes the shard.  Every
     * shard computes the same split, so the sets are disjoint and cover
     * every quad.  0 = not a shard (no shard file). */
    uint32_t shard_index, shard_count;
    /* Directories of earlier bakes or shards (docs/farm.md) whose quads are
     * copied instead of shaded when their hash, K and variables match, like
     * PB_BAKE_INCREMENTAL's reuse of OUT; with PB_BAKE_SOURCES_ONLY a merge
     * of shards. */
    const char *const *source_dirs;
    size_t source_count;
    /* Notes that are not errors, on pb_bake_run's thread: a depth-map cache
     * file of an incremental bake that was not used, and why (it is
     * rendered again).  Zero: none. */
    pb_diagnostics diagnostics;
} pb_bake_options;

typedef enum pb_bake_stage {
    PB_BAKE_STAGE_SETUP = 0, /* hashing the inputs */
    PB_BAKE_STAGE_RATES,     /* choosing every quad's K */
    PB_BAKE_STAGE_REUSE,     /* incremental: reading unchanged quads back */
    PB_BAKE_STAGE_SHADER,    /* building the live shader (its depth maps); skipped when
                              * every quad was reused */
    PB_BAKE_STAGE_SHADE,     /* shading quads (atlas files are written as their K groups
                              * complete) */
    PB_BAKE_STAGE_WRITE,     /* the manifest and the swap into place */
    PB_BAKE_STAGE_DONE
} pb_bake_stage;

/* What a bake did (also the argument of the progress callback, partially
 * filled while it runs). */
typedef struct pb_bake_stats {
    pb_bake_stage stage;
    size_t quad_count;            /* all quads (ptex faces) of all subdivs */
    size_t hole_count;            /* quads without surface (not baked) */
    size_t quads_done;            /* quads shaded or reused so far */
    size_t quads_shaded;          /* quads evaluated with the live shader, for some variable */
    size_t quads_reused;          /* quads copied from the previous bake or the sources */
    size_t quads_other_shards;    /* a shard: quads left to the other shards */
    size_t file_count;            /* texture files written (the manifest not counted) */
    uint64_t bytes;               /* bytes of the texture files and the manifest */
    uint64_t texels;              /* texels stored over all files and levels (per channel set) */
    uint64_t micropolygons;       /* grid points shaded (each variable counted) */
    uint64_t micropolygons_total; /* ... that the shading stage will shade in all */
    double seconds;               /* wall time since pb_bake_run started */
    /* Wall seconds of each stage: setup = hashing the inputs plus building
     * the live shader (stage SHADER); plan = grouping, file names,
     * directories and the atlas buffers, between the rates and the reuse;
     * write = the manifest and the swap (atlas files are written inside
     * the shade stage, see file_write_seconds). */
    double setup_seconds, rate_seconds, plan_seconds, reuse_seconds, shade_seconds, write_seconds;
    /* Thread-seconds spent inside pb_shader_shade_grid, summed over workers
     * (the paint evaluation), and writing texture files (compression, I/O;
     * atlas files are written by the worker that stores a group's last
     * quad, while the others still shade, so this overlaps shade_seconds). */
    double shade_grid_seconds, file_write_seconds;
    /* CPU time, which a loaded machine distorts less than wall time: of the
     * whole process during pb_bake_run (all threads; includes any other
     * thread of the caller's process), of the process while the live shader
     * was built (its depth maps), and of the workers' threads inside
     * pb_shader_shade_grid. */
    double cpu_seconds, setup_cpu_seconds, shade_grid_cpu_seconds;
    unsigned thread_count;
    /* Stage SHADER: the live shader's depth maps rendered so far, of how
     * many (one per view of the asset that paints something). */
    size_t depth_maps_done, depth_map_count;
    /* Incremental bakes: depth maps taken from the previous bake's cache
     * (OUT/.depth-cache, docs/bake-format.md, section 6) and rendered. */
    size_t depth_maps_cached, depth_maps_rendered;
    /* (quad, variable) pairs shaded at some level: an incremental bake
     * after a variable was added shades each quad for that variable only,
     * so this equals quads_shaded there, where a full bake of V variables
     * has V * quads_shaded. */
    size_t quad_variables_shaded;
} pb_bake_stats;

/* Called on pb_bake_run's thread about every progress_interval seconds and
 * once at each stage change.  `stats` is valid during the call only. */
typedef void (*pb_bake_progress_fn)(void *user, const pb_bake_stats *stats);

/* Bakes every subdiv and variable of `scene` into directory `out_dir`
 * (created, its parent must exist; or replaced if it is empty or holds
 * exactly a previous bake: its manifest, the files the manifest lists and
 * their folders; anything else is refused with PB_ERR_INVALID_ARGUMENT,
 * naming a file that would be lost, so a typo cannot delete a user's
 * files).  A symbolic link is followed: the bake goes into its target.
 * Another bake holding OUT.lock fails this one with PB_ERR_IO.
 * The scene must have been read with its paint images.  `options`,
 * `progress` and `stats` may be NULL.  Errors: PB_ERR_INVALID_ARGUMENT
 * (bad option, pattern, out_dir), PB_ERR_UNSUPPORTED (uint8/uint16 in
 * OpenEXR), PB_ERR_IO, PB_ERR_NO_MEMORY, PB_ERR_LIMIT, and errors of the
 * shader and the texture layer passed on; on any error the previous
 * out_dir is untouched and the temporary directory is removed. */
PB_API pb_result pb_bake_run(const pb_scene *scene, const pb_bake_options *options,
                             const char *out_dir, pb_bake_progress_fn progress, void *user,
                             pb_bake_stats *stats, pb_error *err);

/* ---- coverage report ----------------------------------------------------
 * What share of each subdiv's surface the views paint, per variable, as a
 * bake records it in its manifest (docs/bake-format.md, section 5).  A
 * texel is painted when its stored coverage is over 0.5.  Areas are of the
 * limit surface of the subdiv's control mesh (not a pose), each texel of a
 * quad's finest level weighed by the area of its (u, v) box, so the texel
 * areas of a quad sum to the quad's area whatever its K.  Only the quads
 * in the bake count: not holes, and in a shard not the other shards'
 * quads.  Quads reused by an incremental bake or a merge are measured from
 * their stored texels like shaded ones, so the figures do not depend on
 * how the bake was made, nor on the thread count. */

/* A texel (or a rendered point) is painted when its coverage is over this. */
#define PB_BAKE_PAINTED_COVERAGE 0.5f

/* A quad by its ptex id and its control face and sub-quad. */
typedef struct pb_bake_quad_id {
    uint32_t ptex, face, quad;
} pb_bake_quad_id;

typedef struct pb_bake_coverage_entry {
    const char *subdiv, *variable;
    double area;         /* surface area of the quads in the bake */
    double painted_area; /* ... of their painted texels, 0 <= painted_area <= area */
    /* painted_area / area, or 0 for a subdiv without area; exactly 1 only
     * when every texel is painted */
    double painted_share;
    size_t unreached_count;           /* quads with no painted texel */
    const pb_bake_quad_id *unreached; /* ... by ascending ptex id */
} pb_bake_coverage_entry;

typedef struct pb_bake_coverage {
    int recorded; /* 0: a bake of an older build, without the record */
    size_t count; /* subdivs x variables, subdiv-major, in manifest order */
    pb_bake_coverage_entry *entries;
} pb_bake_coverage;

/* Reads the coverage report of the bake in directory `bake` (or its
 * manifest.json), validating the manifest as the sampler does.  A bake
 * without the record is not an error: (*out)->recorded is 0 and count 0.
 * *out is the caller's (pb_bake_coverage_free).  Errors: those of
 * pb_sampler_open's manifest reading (PB_ERR_NOT_FOUND, PB_ERR_IO,
 * PB_ERR_PARSE, PB_ERR_INVALID_INPUT, PB_ERR_VERSION), PB_ERR_NO_MEMORY. */
PB_API pb_result pb_bake_coverage_read(const char *bake, pb_bake_coverage **out, pb_error *err);
/* Accepts NULL. */
PB_API void pb_bake_coverage_free(pb_bake_coverage *coverage);
/* What an incremental bake (PB_BAKE_INCREMENTAL) of `scene` with
 * `options` into `out_dir` would do, without shading, reading a texture or
 * writing anything: *out_shaded gets the quads it would shade (for at
 * least one variable or level), *out_reused those it would read back
 * whole from the previous bake in `out_dir` (its
 * manifest.json; none without a readable one), by the same rules as the
 * bake (docs/bake-format.md, section 6), assuming the old texture files
 * are readable (a bake shades a quad whose old blocks cannot be read).
 * Holes and a shard's other quads are in neither count.  It takes no lock:
 * a bake running at the same time may change the answer.  Errors: those
 * of pb_bake_run's planning (bad option, PB_ERR_NO_MEMORY, PB_ERR_LIMIT). */
PB_API pb_result pb_bake_plan_reuse_count(const pb_scene *scene, const pb_bake_options *options,
                                          const char *out_dir, size_t *out_shaded,
                                          size_t *out_reused, pb_error *err);

/* A set of shards that merge into one bake (docs/farm.md). */
typedef struct pb_bake_shard_set {
    uint32_t shard_count;
    char *scene_path;        /* the scene as the shards were given it */
    uint64_t scene_hash;     /* of the inputs they were baked from */
    pb_bake_options options; /* their output options (layout ... probe_rate, pattern) */
    char *pattern;           /* storage of options.pattern */
} pb_bake_shard_set;

/* Reads PB_BAKE_SHARD_FILE of each directory and checks that they are the
 * complete set of shards of one bake: each readable (a missing file means
 * the shard was not baked or did not finish; all such directories are
 * named), of the same scene, inputs, options and shard count, each index
 * once, none missing (the missing indices are named).  On success *out
 * holds the scene path and the options to run the merge with
 * (pb_bake_run with source_dirs = dirs and PB_BAKE_SOURCES_ONLY); free it
 * with pb_bake_shard_set_free.  Errors: PB_ERR_NOT_FOUND (a shard file or
 * a shard missing), PB_ERR_INVALID_ARGUMENT (a mismatch), PB_ERR_PARSE,
 * PB_ERR_IO, PB_ERR_NO_MEMORY. */
PB_API pb_result pb_bake_shards_check(const char *const *dirs, size_t dir_count,
                                      pb_bake_shard_set *out, pb_error *err);
PB_API void pb_bake_shard_set_free(pb_bake_shard_set *set);

/* What pb_bake_recover did. */
typedef enum pb_bake_restored {
    PB_BAKE_RESTORED_NOTHING = 0, /* OUT was there (or no complete bake was left) */
    PB_BAKE_RESTORED_NEW,         /* OUT was missing: the interrupted bake, complete, became OUT */
    PB_BAKE_RESTORED_PREVIOUS     /* OUT was missing: the previous bake went back into OUT */
} pb_bake_restored;

typedef struct pb_bake_recovery {
    pb_bake_restored restored;
    size_t removed_dirs; /* leftover temporary directories of killed bakes removed */
    int broke_lock;      /* a killed bake's OUT.lock was removed */
} pb_bake_recovery;

/* Finishes or undoes what a killed bake left beside `out_dir`, under its
 * lock, exactly as the next pb_bake_run into it would: a bake killed
 * between the two renames of the fallback swap leaves OUT missing, and it
 * is restored (the new bake if it was complete, else the previous one);
 * then the killed bakes' temporary directories are removed.  Nothing else
 * is touched.  `report` may be NULL.  Errors: PB_ERR_IO (the lock is held
 * by a live bake, or a rename failed), PB_ERR_NO_MEMORY. */
PB_API pb_result pb_bake_recover(const char *out_dir, pb_bake_recovery *report, pb_error *err);

/* ---- status: does a bake match its scene? --------------------------------- */

/* What changed between a bake's inputs (its manifest's hashes) and a scene. */
typedef enum pb_bake_change_kind {
    PB_BAKE_CHANGE_SETTINGS = 0,     /* a scene option, or a variable's channels, default or
                                      * colour space (every quad re-shades) */
    PB_BAKE_CHANGE_VARIABLE_ADDED,   /* `variable` (every quad re-shades) */
    PB_BAKE_CHANGE_VARIABLE_REMOVED, /* `variable` (every quad re-shades) */
    PB_BAKE_CHANGE_SUBDIV_ADDED,     /* `subdiv` */
    PB_BAKE_CHANGE_SUBDIV_REMOVED,   /* `subdiv` */
    PB_BAKE_CHANGE_MESH,             /* the control mesh `file` of `subdiv` */
    PB_BAKE_CHANGE_VIEW_ADDED,       /* view `view` of pose `pose` */
    PB_BAKE_CHANGE_VIEW_REMOVED,     /* view `view` of pose `pose` */
    PB_BAKE_CHANGE_VIEW_GEOMETRY,    /* the camera, image size, pose positions or the set of
                                      * images of view `view` of pose `pose` */
    PB_BAKE_CHANGE_PAINT             /* the paint of `variable` in view `view` of pose `pose`,
                                      * in `tiles` of its `tile_count` 32x32 tiles */
} pb_bake_change_kind;

typedef struct pb_bake_change {
    pb_bake_change_kind kind;
    /* Names, owned by the status (NULL where the kind has none).  A change
     * of a view shared by several subdivs (a version-2 scene,
     * docs/scene-format.md, "Assets") is listed once, under the first. */
    const char *subdiv, *pose, *view, *variable, *file;
    size_t tiles, tile_count;
} pb_bake_change;

enum {
    /* Compare the recorded input hashes only: no resolution probe and no
     * footprints, so quads_counted is 0 (what a renderer's stale warning
     * needs: milliseconds beyond hashing the paint images). */
    PB_BAKE_STATUS_INPUTS_ONLY = 1u << 0
};

/* Zero-initialised (or NULL) = defaults. */
typedef struct pb_bake_status_options {
    size_t struct_size;    /* sizeof(pb_bake_status_options), or 0 for this version's (core.h) */
    uint32_t flags;        /* PB_BAKE_STATUS_* */
    unsigned thread_count; /* of the resolution probe; 0 = 1 */
} pb_bake_status_options;

typedef struct pb_bake_status {
    int up_to_date;      /* no change, and (when counted) no quad to re-shade */
    size_t change_count; /* in the order: settings and variables, subdivs, meshes, views */
    pb_bake_change *changes;
    int quads_counted;     /* 0 with PB_BAKE_STATUS_INPUTS_ONLY */
    size_t quad_count;     /* quads with surface in the scene */
    size_t quads_to_shade; /* of them, those `bake --incremental` would shade again */
    struct pb_bake_status_storage *storage;
} pb_bake_status;

/* Compares the bake in directory `bake_dir` (its manifest.json) with
 * `scene`, read with its paint images, without shading anything: the
 * settings, variables, subdivs and meshes by their hashes, every pose-view
 * pair by its geometry hash and its paint by 32x32 tiles; then, unless
 * PB_BAKE_STATUS_INPUTS_ONLY, it plans the quads as a bake with the bake's
 * recorded options would (sample mode, data type, max_resolution,
 * probe_rate; resolution probe and footprints, no depth maps) and counts
 * the quads an incremental bake would shade again, by the rule of the
 * incremental reuse itself (docs/bake-format.md, section 6).  The count
 * assumes the old texture files are readable.  *out is freed with
 * pb_bake_status_free.  Errors: PB_ERR_INVALID_ARGUMENT (NULL arguments, a
 * scene read without images), the manifest reader's (PB_ERR_IO,
 * PB_ERR_PARSE, PB_ERR_INVALID_INPUT, PB_ERR_VERSION naming the manifest
 * and its field), PB_ERR_NO_MEMORY, and the resolution probe's. */
PB_API pb_result pb_bake_status_check(const pb_scene *scene, const char *bake_dir,
                                      const pb_bake_status_options *options, pb_bake_status *out,
                                      pb_error *err);
/* The scene path the bake in `bake_dir` records (its manifest's "scene",
 * as the bake was given it: relative to the directory it ran in) into
 * *out_path, malloc'ed; NULL when it records none.  Errors: the manifest
 * reader's, PB_ERR_NO_MEMORY. */
PB_API pb_result pb_bake_recorded_scene(const char *bake_dir, char **out_path, pb_error *err);
/* Frees what pb_bake_status_check filled in (accepts a zeroed status). */
PB_API void pb_bake_status_free(pb_bake_status *status);

/* The resolution estimate of one quad (ptex face `ptex` of subdiv
 * `subdiv_index`): the largest projected length, in paint pixels, of
 * dP/du and dP/dv over the (probe_rate+1)^2 grid vertices of the quad in
 * every pose, projected into every view of that pose that paints at least
 * one variable, counting only points in front of the camera, facing it
 * (dot(N, direction to the eye) > 0) and projecting inside the image.  This
 * is the rate n at which one micropolygon edge (dP/du / n) spans one paint
 * pixel.  0 when no view sees the quad.  `workspace` is the caller's
 * (one thread at a time); probe_rate 0 = 8.  Errors: PB_ERR_NOT_FOUND
 * (index out of range, a hole), PB_ERR_INVALID_ARGUMENT, PB_ERR_NO_MEMORY. */
PB_API pb_result pb_bake_quad_extent(const pb_scene *scene, size_t subdiv_index, uint32_t ptex,
                                     uint32_t probe_rate, pb_dice_workspace *workspace,
                                     double *out_extent, pb_error *err);

/* The K of an extent: the smallest K with 2^K >= extent, clamped to
 * [0, log2(max_resolution)]; 0 for extents <= 1 (and for NaN). */
PB_API uint32_t pb_bake_level_for_extent(double extent, uint32_t max_resolution);

/* The 64-bit FNV-1a hash of `size` bytes continuing from `hash` (start with
 * PB_BAKE_HASH_INIT).  A change detector for incremental bakes, not a
 * cryptographic hash. */
#define PB_BAKE_HASH_INIT 0xcbf29ce484222325ull
PB_API uint64_t pb_bake_hash_bytes(uint64_t hash, const void *bytes, size_t size);

#ifdef __cplusplus
}
#endif
#endif
