/* Reading a bake's manifest.json (docs/bake-format.md, section 5), for
 * every part that reads one (private): the sampler reads it strictly, the
 * incremental bake leniently.  Below both: it uses only core and the
 * public core.h / texture.h, so neither depends on the other.
 *
 * The result is plain data in the manner of cgltf: tables a caller reads
 * directly, and may take over (a caller that moves an array out sets the
 * pointer to NULL; pb_manifest_destroy frees what is left). */
#ifndef PB_MANIFEST_MANIFEST_H
#define PB_MANIFEST_MANIFEST_H

#include "paintbake/core.h"
#include "paintbake/texture.h"

#include "core/levels.h"

#include <stddef.h>
#include <stdint.h>

enum {
    PB_MANIFEST_VERSION = 1, /* the "paintbake_bake" version this build reads */
    PB_MANIFEST_MAX_VARIABLES = 1024,
    PB_MANIFEST_MAX_SUBDIVS = 65536
};

/* Strict (0): every key the format defines is checked, unknown and
 * duplicate keys are refused, and every relation between quads, files and
 * variables holds, so a lookup may index the tables without checks.
 *
 * Lenient: what an incremental bake reuses and nothing else: the file
 * paths, the subdiv names and their quad rows (with the quads' hashes,
 * which the strict reading leaves unread), each quad's file indices
 * checked against the file list, and what each variable is (its name,
 * channels, default and colour space; all left zero, name NULL, when any
 * of them is malformed).  Unknown keys, the variables' channel names, the
 * files' other fields and the relations between them are not looked at,
 * so a manifest of another build of the same version still serves. */
#define PB_MANIFEST_LENIENT 1u
/* The quad rows are read one at a time from the text, each its own small
 * cJSON tree, and the rest of the document as one tree; a text whose rows
 * cannot be taken apart that way (or any failure of that reading) is read
 * as one tree, which gives every error's message.  This flag reads it as
 * one tree from the start: the tests compare the two readings with it. */
#define PB_MANIFEST_WHOLE_TREE 2u

typedef struct pb_manifest_variable {
    char *name;
    uint32_t channels; /* C, 1..4; files hold C + 1 (coverage last) */
    char *channel_names[5];
    double default_value[4]; /* as recorded (the scene's doubles) */
    char *colorspace;        /* "linear", "srgb" */
} pb_manifest_variable;

typedef struct pb_manifest_file {
    char *path; /* relative to the bake directory, as written */
    size_t subdiv, variable;
    int32_t k;
    uint32_t quad_count, cols, rows;
    uint64_t bytes;
    pb_texture_size levels[PB_MAX_K + 1]; /* k + 1 per-quad levels, finest first */
} pb_manifest_file;

typedef struct pb_manifest_quad {
    uint32_t face, quad;
    int32_t k; /* -1: a hole */
    uint32_t col, row;
} pb_manifest_quad;

/* A pose-view pair's dirty-region record (lenient only): its pose and
 * view names (NULL when not strings), its hash, each variable's image
 * hash (image_hashes, 0 for no image; NULL when the record is missing or
 * malformed), and when the manifest has them (has_tiles), its geometry
 * hash and one hash per tile x tile block of each variable's image (NULL
 * for none). */
typedef struct pb_manifest_pair {
    char *pose, *view;
    uint64_t hash, geometry_hash;
    uint64_t *image_hashes; /* [variable] */
    int has_tiles;
    uint32_t tile_size, tile_cols, tile_rows;
    uint64_t **tiles; /* [variable] */
} pb_manifest_pair;

/* A subdiv's coverage of one variable (docs/bake-format.md, section 5):
 * the surface area of the quads baked, the area painted (coverage > 0.5)
 * and the ptex ids, ascending, of the quads with no painted texel. */
typedef struct pb_manifest_coverage {
    double area, painted_area;
    size_t unreached_count;
    uint32_t *unreached;
    /* Per quad, by ptex (NULL when the record has none: an older build's):
     * its area and its painted area, -1 for a quad with no painted texel;
     * what an incremental bake takes for a quad it reuses. */
    double *quad_area, *quad_painted;
} pb_manifest_coverage;

typedef struct pb_manifest_subdiv {
    char *name;
    size_t face_count, quad_count;
    pb_manifest_quad *quads; /* quad_count, by ptex id */
    uint32_t *quad_files;    /* quad_count * variable_count file indices (a hole's are 0) */
    uint32_t *face_first;    /* face_count: ptex of quad 0 of each face (strict only) */
    uint32_t *face_quads;    /* face_count: quads of each face (strict only) */
    uint64_t *quad_hashes;   /* quad_count (lenient only, else NULL) */
    size_t pair_count;       /* lenient only, else 0 */
    pb_manifest_pair *pairs;
    char *mesh_hash; /* as the bake recorded it (strict only) */
    /* [variable], or NULL for a bake recorded without coverage (older
     * builds): optional in both readings */
    pb_manifest_coverage *coverage;
} pb_manifest_subdiv;

typedef struct pb_manifest {
    int vertices; /* sample mode: 1 vertices, 0 centers (strict only) */
    int perquad;  /* layout: 1 perquad, 0 atlas (strict only) */
    /* The bake's identity, as recorded (strict only, else NULL / half). */
    char *scene, *generator, *settings_hash;
    pb_texture_data data;
    uint32_t max_resolution, probe_rate; /* as recorded (strict only; 0 when absent) */
    size_t variable_count, file_count, subdiv_count;
    pb_manifest_variable *variables; /* lenient: no channel names */
    pb_manifest_file *files;         /* lenient: only the paths */
    pb_manifest_subdiv *subdivs;
} pb_manifest;

/* Parses and validates `text` (text_size bytes followed by a NUL), the
 * manifest `file` (named in every error, with the JSON path in
 * err->where).  flags: 0 or PB_MANIFEST_LENIENT, and PB_MANIFEST_WHOLE_TREE. */
pb_result pb_manifest_parse(const char *file, const char *text, size_t text_size, unsigned flags,
                            pb_manifest **out, pb_error *err);
/* Reads the file at `path` (at most 1 GiB) and parses it. */
pb_result pb_manifest_read(const char *path, unsigned flags, pb_manifest **out, pb_error *err);
/* Accepts NULL and partly filled manifests. */
void pb_manifest_destroy(pb_manifest *m);

/* A hash as the bake writes it (16 lower-case hex digits, pb_bake_hash_hex)
 * into *out: 1, or 0 when `text` is not one. */
int pb_manifest_parse_hash(const char *text, uint64_t *out);

/* The subdiv named `name`, or NULL. */
const pb_manifest_subdiv *pb_manifest_find_subdiv(const pb_manifest *m, const char *name);
/* 1 if `path` is a readable manifest of any version ("paintbake_bake" key
 * holding a number). */
int pb_manifest_is_bake(const char *path);

/* The optional "coverage" member of subdiv object `it` into sd->coverage
 * (manifest_coverage.c); the path is at the subdiv.  Needs the variables
 * and sd->quad_count. */
struct pb_json;
struct cJSON;
pb_result pb_manifest_parse_coverage(struct pb_json *j, const struct cJSON *it,
                                     const pb_manifest *m, pb_manifest_subdiv *sd, int strict);

/* The second pass (manifest_validate.c), run by pb_manifest_parse: the
 * relations between the parsed tables; fills face_first and face_quads. */
pb_result pb_manifest_validate(pb_manifest *m, const char *file, unsigned flags, pb_error *err);

#endif
