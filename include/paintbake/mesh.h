/* paintbake mesh: Catmull-Clark control meshes and the OBJ reader.
 *
 * A pb_mesh is plain data (transparent, read-only once created): vertex
 * positions, faces of any size (3 or more vertices), and the subdivision
 * tags OpenSubdiv's regression shapes carry (creases, corners, holes,
 * boundary interpolation, crease method, triangle rule).  It is created
 * only through pb_mesh_create() or a reader, which validate it, so every
 * pb_mesh a caller holds is well formed.  Immutable after creation: share
 * it freely across threads.
 */
#ifndef PAINTBAKE_MESH_H
#define PAINTBAKE_MESH_H

#include "paintbake/core.h"

#ifdef __cplusplus
extern "C" {
#endif

/* OpenSubdiv's Sdc options, under the numbering of the OBJ tags. */
typedef enum pb_boundary_interp {
    PB_BOUNDARY_NONE = 0,            /* faces touching a boundary have no surface */
    PB_BOUNDARY_EDGE_AND_CORNER = 1, /* boundary edges sharp, valence-2 corners sharp (default) */
    PB_BOUNDARY_EDGE_ONLY = 2        /* boundary edges sharp, corners smooth */
} pb_boundary_interp;

typedef enum pb_crease_method {
    PB_CREASE_UNIFORM = 0, /* "normal": sharpness decreases by 1 per level (default) */
    PB_CREASE_CHAIKIN = 1  /* semi-sharp sharpness averaged along the crease */
} pb_crease_method;

typedef enum pb_triangle_rule {
    PB_TRIANGLES_CATMARK = 0, /* plain Catmull-Clark (default) */
    PB_TRIANGLES_SMOOTH = 1   /* OpenSubdiv's TRI_SUB_SMOOTH edge weights */
} pb_triangle_rule;

/* Where a setting came from, for the header line of `paintbake dice`. */
typedef enum pb_setting_source {
    PB_SETTING_DEFAULT = 0,
    PB_SETTING_TAG = 1,
    PB_SETTING_COMMAND_LINE = 2
} pb_setting_source;

/* Sharpness at or above this is infinite (OpenSubdiv's Sdc::Crease::SHARPNESS_INFINITE). */
#define PB_SHARPNESS_INFINITE 10.0f

typedef struct pb_mesh_settings {
    pb_boundary_interp boundary;
    pb_crease_method crease_method;
    pb_triangle_rule triangles;
    pb_setting_source boundary_source;
    pb_setting_source crease_method_source;
    pb_setting_source triangles_source;
} pb_mesh_settings;

/* The description pb_mesh_create() copies from (OpenSubdiv's
 * Far::TopologyDescriptor, in doubles).  All arrays are borrowed. */
typedef struct pb_mesh_desc {
    size_t vertex_count;
    const double *positions;            /* vertex_count * 3 */
    size_t face_count;
    const uint32_t *face_sizes;         /* face_count, each >= 3 */
    const uint32_t *face_vertices;      /* sum(face_sizes), 0-based */
    size_t crease_count;
    const uint32_t *crease_vertices;    /* crease_count * 2: the edge's two vertices */
    const float *crease_sharpness;      /* crease_count, >= 0 */
    size_t corner_count;
    const uint32_t *corner_vertices;    /* corner_count */
    const float *corner_sharpness;      /* corner_count, >= 0 */
    size_t hole_count;
    const uint32_t *hole_faces;         /* hole_count */
    pb_mesh_settings settings;          /* zero-initialised = defaults */
} pb_mesh_desc;

typedef struct pb_mesh {
    size_t vertex_count;
    double *positions;         /* vertex_count * 3 */
    size_t face_count;
    uint32_t *face_offsets;    /* face_count + 1: face f is face_vertices[offsets[f] .. offsets[f+1]) */
    uint32_t *face_vertices;
    size_t crease_count;
    uint32_t *crease_vertices; /* 2 per crease */
    float *crease_sharpness;
    size_t corner_count;
    uint32_t *corner_vertices;
    float *corner_sharpness;
    size_t hole_count;
    uint32_t *hole_faces;      /* sorted, unique */
    pb_mesh_settings settings;
} pb_mesh;

/* Limits a reader enforces before it allocates; zero fields mean defaults
 * (2^26 vertices, 2^26 faces, 2^28 face-vertices, 2^31 bytes of file). */
typedef struct pb_mesh_limits {
    size_t max_vertices;
    size_t max_faces;
    size_t max_face_vertices;
    size_t max_file_bytes;
} pb_mesh_limits;

typedef struct pb_mesh_read_options {
    pb_mesh_limits limits;
    pb_diagnostics diagnostics; /* unknown tags and ignored lines are reported here */
} pb_mesh_read_options;

/* Validates `desc` and copies it into a new mesh.  Errors name the face,
 * crease, corner or hole by index in err->where ("face 12", "crease 3"):
 * vertex index out of range, a face with fewer than 3 vertices or a repeated
 * vertex, a crease on an edge no face has, negative or NaN sharpness,
 * non-finite coordinates, an empty mesh, counts that overflow. */
PB_API pb_result pb_mesh_create(const pb_mesh_desc *desc, pb_mesh **out_mesh, pb_error *err);

/* Reads a Wavefront OBJ control mesh with OpenSubdiv's `t` tag lines.
 * `options` may be NULL.  Errors carry the file name and line number. */
PB_API pb_result pb_mesh_read_obj(const char *path, const pb_mesh_read_options *options,
                                  pb_mesh **out_mesh, pb_error *err);

/* The same from text in memory; `name` is used in messages. */
PB_API pb_result pb_mesh_parse_obj(const char *text, size_t text_size, const char *name,
                                   const pb_mesh_read_options *options, pb_mesh **out_mesh,
                                   pb_error *err);

/* Frees a mesh.  Accepts NULL. */
PB_API void pb_mesh_destroy(pb_mesh *mesh);

/* Number of vertices of face f (no range check: f < face_count). */
static inline uint32_t pb_mesh_face_size(const pb_mesh *mesh, size_t f)
{
    return mesh->face_offsets[f + 1] - mesh->face_offsets[f];
}

#ifdef __cplusplus
}
#endif
#endif
