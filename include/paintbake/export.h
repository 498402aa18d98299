/* paintbake export: a bake rewritten as Ptex files (docs/ptex-export.md).
 *
 * pb_export_ptex writes one file OUT/<subdiv>/<variable>.ptx per subdiv and
 * variable of a centers-mode bake: a quad-mesh Ptex texture with one face
 * per ptex quad in ptex order, the bake's data type, the variable's
 * channels plus its coverage as the alpha channel, each face 2^K x 2^K and
 * every reduction level the bake's own coarser level (never a box filter
 * of the finest), the face adjacency of the subdiv's control mesh as
 * OpenSubdiv's Far::PtexIndices gives it, holes as constant faces of zero
 * coverage, and the mesh (PtexFaceVertCounts, PtexFaceVertIndices,
 * PtexVertPositions) and the bake's identity as metadata.  The files are
 * written by paintbake's own code from the published Ptex format; no Ptex
 * library is needed.
 *
 * The bake is read through the sampler (pb_sampler_grid at power-of-two
 * rates returns the stored texels exactly), the topology from the scene the
 * bake was made from: the manifest records its path as given to the bake;
 * options->scene_path overrides it.  Its subdivs must match the bake's
 * (face and quad counts, every quad's face and quad ids), else
 * PB_ERR_INVALID_INPUT.
 *
 * Vertices-mode bakes are refused (PB_ERR_UNSUPPORTED): a Ptex face's
 * texels are cell-centred ((i + 0.5) / n), the vertices lattice (i / n)
 * is not, and no Ptex reader would interpolate it right.
 *
 * Memory: one face's levels at a time (as floats and in the file's type),
 * the sampler's tile cache (options->cache_bytes) and about 100 bytes per
 * face plus 12 per stored level; the faces' compressed blocks go to a
 * spill file beside the output.  Each file is written to a temporary
 * beside it (OUT/<subdiv>/.<variable>.ptx.tmp-<pid>), fsynced and renamed
 * over the target; a failure removes the temporary and leaves any earlier
 * file in place.  Files of other subdivs and variables written before a
 * failure stay.
 *
 * Threads: one call uses the calling thread only; the progress callback is
 * called on it.  The library never prints.
 */
#ifndef PAINTBAKE_EXPORT_H
#define PAINTBAKE_EXPORT_H

#include "paintbake/core.h"

#include <signal.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Progress of an export, after every face. */
typedef struct pb_export_progress {
    size_t file_index, file_count; /* the file being written, of all */
    const char *subdiv, *variable; /* its names */
    size_t faces_done, face_count; /* in this file */
    size_t faces_done_total, face_count_total;
} pb_export_progress;

typedef void (*pb_export_progress_fn)(void *user, const pb_export_progress *progress);

/* Zero-initialised (or NULL) = defaults. */
typedef struct pb_export_ptex_options {
    size_t struct_size; /* sizeof(pb_export_ptex_options), or 0 for this version's (core.h) */
    /* The scene the bake was made from; NULL = the path the manifest
     * records (relative to the current directory, as the bake was given). */
    const char *scene_path;
    /* zlib level of the data blocks, 1..9; 0 = 6 (libPtex's). */
    int zip_level;
    /* The sampler's tile cache while reading the bake
     * (pb_sampler_options.cache_bytes); 0 = 32 MiB, which holds the tiles
     * a face's levels share with the next faces of an atlas. */
    size_t cache_bytes;
    pb_export_progress_fn progress;
    void *progress_user;
    /* When nonzero, the export stops with PB_ERR_CANCELLED at the next
     * face (polled; may be set from a signal handler). */
    const volatile sig_atomic_t *abort_flag;
} pb_export_ptex_options;

typedef struct pb_export_ptex_stats {
    size_t files;          /* written */
    size_t faces;          /* over all files */
    size_t constant_faces; /* of those, stored as one value (holes included) */
    uint64_t texels;       /* stored, every level, every file */
    uint64_t bytes;        /* of the files written */
    double seconds;        /* wall time */
    double scene_seconds;  /* of which reading the scene (with its paint images when its
                            * views take their sizes from them) */
} pb_export_ptex_stats;

/* Exports the bake at `bake_path` (its directory or manifest.json) into
 * `out_dir` (created if absent, with its <subdiv> folders).  `stats` may be
 * NULL.  Errors: those of pb_sampler_open and pb_scene_read;
 * PB_ERR_UNSUPPORTED (vertices bake); PB_ERR_INVALID_INPUT (the scene does
 * not match the bake); PB_ERR_IO (writing, with the file); texture read
 * errors of the bake's files; PB_ERR_CANCELLED. */
PB_API pb_result pb_export_ptex(const char *bake_path, const char *out_dir,
                                const pb_export_ptex_options *options, pb_export_ptex_stats *stats,
                                pb_error *err);

#ifdef __cplusplus
}
#endif
#endif
