/* What the Ptex export's files share inside src/export: the adjacency of a
 * control mesh's ptex faces and the bake identity read from a manifest. */
#ifndef PB_EXPORT_PTEX_EXPORT_INTERNAL_H
#define PB_EXPORT_PTEX_EXPORT_INTERNAL_H

#include "export/ptex_writer.h"

#include "paintbake/mesh.h"
#include "paintbake/texture.h"

/* Fills out[p] for every ptex face p of `mesh` (out_count must be its
 * ptex face count). */
pb_result pb_ptex_adjacency(const pb_mesh *mesh, pb_ptex_face_links *out, size_t out_count,
                            pb_error *err);

enum { PB_BAKE_ID_MAX_CHANNELS = 4 };

/* The fields of a bake's manifest that the sampler does not expose and a
 * Ptex file records: identity, data type, each variable's default and
 * colour space, each subdiv's mesh hash (manifest order). */
typedef struct pb_bake_identity {
    char *scene;         /* as the bake recorded it */
    char *generator;     /* "paintbake X.Y.Z" */
    char *settings_hash; /* 16 hex digits */
    pb_texture_data data;
    size_t variable_count;
    char **colorspace;                                /* per variable: "linear", "srgb" */
    double (*default_value)[PB_BAKE_ID_MAX_CHANNELS]; /* per variable */
    size_t subdiv_count;
    char **mesh_hash; /* per subdiv */
} pb_bake_identity;

/* Reads them from `manifest_path`; errors name the file and the key. */
pb_result pb_bake_identity_read(const char *manifest_path, pb_bake_identity *out, pb_error *err);
void pb_bake_identity_free(pb_bake_identity *id);

#endif
