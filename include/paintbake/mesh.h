/* paintbake mesh: Catmull-Clark control meshes and the OBJ reader.
 *
 * A pb_mesh is plain data (transparent, read-only once created): vertex
 * positions, faces of any size (3 or more vertices), and the subdivision
 * tags OpenSubdiv's regression shapes carry (creases, corners, holes,
 * boundary interpolation, crease method, triangle rule).  It is created
 * only through pb_mesh_create() or a reader, which validate it, so every
 * pb_mesh a caller holds is well formed.
 *
 * Ownership: a mesh from pb_mesh_create or a reader is the caller's, freed
 * with pb_mesh_destroy; its arrays belong to it.  What a description or
 * the options point to is only read during the call.
 *
 * Threads: immutable after creation: share a mesh freely across threads.
 * The readers are reentrant; warnings go to the caller's diagnostics sink
 * on the calling thread.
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

/* Sharpness at or above this is infinite (OpenSubdiv's Sdc::Crease::SHARPNESS_INFINITE). */
#define PB_SHARPNESS_INFINITE 10.0f

/* The subdivision rules of a mesh, as plain values (OpenSubdiv's
 * Sdc::Options). */
typedef struct pb_mesh_settings {
    pb_boundary_interp boundary;
    pb_crease_method crease_method;
    pb_triangle_rule triangles;
} pb_mesh_settings;

/* The defaults: EDGE_AND_CORNER, UNIFORM, CATMARK (what OpenSubdiv's
 * regression shapes assume when a file has no tag). */
static inline pb_mesh_settings pb_mesh_settings_default(void)
{
    pb_mesh_settings s = {PB_BOUNDARY_EDGE_AND_CORNER, PB_CREASE_UNIFORM, PB_TRIANGLES_CATMARK};
    return s;
}

/* Bits of pb_mesh.settings_stated: the settings a mesh file gave with a tag. */
enum {
    PB_MESH_STATED_BOUNDARY = 1u << 0,      /* `t interpolateboundary` */
    PB_MESH_STATED_CREASE_METHOD = 1u << 1, /* `t creasemethod` */
    PB_MESH_STATED_TRIANGLES = 1u << 2      /* `t smoothtriangles` */
};

/* The description pb_mesh_create() copies from (OpenSubdiv's
 * Far::TopologyDescriptor, in doubles).  All arrays are borrowed. */
typedef struct pb_mesh_desc {
    size_t vertex_count;
    const double *positions; /* vertex_count * 3 */
    size_t face_count;
    const uint32_t *face_sizes;    /* face_count, each >= 3 */
    const uint32_t *face_vertices; /* sum(face_sizes), 0-based */
    size_t crease_count;
    const uint32_t *crease_vertices; /* crease_count * 2: the edge's two vertices */
    const float *crease_sharpness;   /* crease_count; negative is taken as 0 */
    size_t corner_count;
    const uint32_t *corner_vertices; /* corner_count */
    const float *corner_sharpness;   /* corner_count; negative is taken as 0 */
    size_t hole_count;
    const uint32_t *hole_faces;       /* hole_count */
    const pb_mesh_settings *settings; /* copied; NULL = pb_mesh_settings_default() */
} pb_mesh_desc;

typedef struct pb_mesh {
    size_t vertex_count;
    double *positions; /* vertex_count * 3 */
    size_t face_count;
    uint32_t
        *face_offsets; /* face_count + 1: face f is face_vertices[offsets[f] .. offsets[f+1]) */
    uint32_t *face_vertices;
    size_t crease_count;
    uint32_t *crease_vertices; /* 2 per crease; each edge once, an edge of some face */
    float *crease_sharpness;   /* >= 0, not NaN; >= PB_SHARPNESS_INFINITE is infinite */
    size_t corner_count;
    uint32_t *corner_vertices; /* each vertex once */
    float *corner_sharpness;   /* >= 0, not NaN */
    size_t hole_count;
    uint32_t *hole_faces; /* sorted, unique */
    pb_mesh_settings settings;
    /* PB_MESH_STATED_* bits: the settings the OBJ file gave by a tag (the
     * others are the defaults); 0 for a mesh from pb_mesh_create. */
    uint32_t settings_stated;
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
    size_t struct_size; /* sizeof(pb_mesh_read_options), or 0 for this version's (core.h) */
    pb_mesh_limits limits;
    pb_diagnostics diagnostics; /* unknown tags and ignored lines are reported here */
    /* A pose of a known mesh: when not 0, the number of vertices the file
     * must have.  Another count is PB_ERR_INVALID_INPUT "N vertices, but
     * <expect_name> has M", said before the faces' indices are checked
     * against the file's own vertices, so a pose short of vertices gets
     * the same message as one with too many (not an index out of range). */
    size_t expect_vertex_count;
    const char *expect_name; /* NULL = "the mesh it poses" */
} pb_mesh_read_options;

/* Validates `desc` and copies it into a new mesh.  Errors name the face,
 * crease, corner or hole by index in err->where ("face 12", "crease 3
 * (vertices 4-9)", "vertex 7", "hole 2 (face 40)"); err->line is 0.
 *   PB_ERR_INVALID_INPUT: vertex index out of range, a face with fewer than
 *     3 vertices or a repeated vertex, a crease on a vertex pair that is not
 *     an edge of any face, NaN sharpness, a non-finite coordinate, a hole
 *     index out of range, an empty mesh ("no faces" / "no vertices"), a
 *     setting outside its enum.
 *   PB_ERR_LIMIT: counts that overflow size_t or the uint32 indices (more
 *     than 2^32-1 vertices, faces or face-vertices in all).
 *   PB_ERR_INVALID_ARGUMENT: NULL desc/out_mesh, or a NULL array whose
 *     count is not 0.
 * Accepted as OpenSubdiv accepts them: non-manifold topology (an edge of 3
 * or more faces, fans meeting at a vertex, an edge used twice in the same
 * direction) and vertices no face uses.  Negative sharpness is clamped to
 * 0 (as OpenSubdiv's regression harness does).  A crease given twice for the
 * same unordered edge, or a corner twice for a vertex, is kept once, in the
 * place and vertex order of its first mention, with the sharpness of its
 * last (as repeated Far sharpness assignments behave).  Holes are sorted
 * and made unique.  Checks are linear or hashed in the mesh size. */
PB_API pb_result pb_mesh_create(const pb_mesh_desc *desc, pb_mesh **out_mesh, pb_error *err);

/* Reads a Wavefront OBJ control mesh with OpenSubdiv's `t` tag lines.
 * `options` may be NULL.  Errors carry the file name (the path) in
 * err->file and the 1-based line in err->line (0 for "no faces", limits on
 * the whole file and I/O errors), and show the offending token.
 *
 * Statements: `v x y z [w ...]`; `f` with `v`, `v/vt`, `v//vn` or `v/vt/vn`
 * corners, 1-based indices (a positive index may name a vertex defined
 * later in the file, as OpenSubdiv's reader allows) or negative ones
 * (relative to the vertices read so far); `vt vn vp g o s usemtl mtllib l p`
 * and `#` comments are skipped; other statements are skipped with a
 * warning.  CRLF, tabs, blank lines and `\` line continuation are fine.
 *
 * Tags, read as OpenSubdiv's regression harness reads them
 * (regression/common/shape_utils.cpp, far_utils.h), with 0-based indices:
 * `t crease nI/nF/0 v0 v1 v2 v3 ... s...` (the pair starting at int j has
 * sharpness floats[j] if nF > 1, else floats[0]), `t corner` (one vertex per
 * int, same rule), `t hole` (face indices), `t interpolateboundary 1/0/0 k`
 * (0 none, 1 edge-and-corner, 2 edge-only), `t creasemethod 0/0/1
 * normal|chaikin`, `t smoothtriangles 0/0/1 catmark|smooth`.  A setting
 * without its tag takes the default; mesh->settings_stated says which tags
 * the file gave.
 * Other tag names (vertexedit, edgeedit, faceedit...) are skipped with a
 * warning to options->diagnostics.  Stricter than OpenSubdiv's harness: a
 * known tag that is malformed (counts that do not parse, fewer or more
 * values than announced, an odd crease int count, too few sharpness values
 * for the rule above, a negative index, an unknown string, an int out of
 * range) is an error at its line, where OpenSubdiv drops or misreads it.
 *
 * Codes: PB_ERR_IO (cannot open or read), PB_ERR_PARSE (syntax: a number or
 * face corner that does not parse, a malformed tag, an embedded NUL byte),
 * PB_ERR_INVALID_INPUT (NaN/infinite coordinates, index 0 or out of range,
 * the topology and tag errors of pb_mesh_create, reported at the line of
 * the face or tag), PB_ERR_LIMIT (over options->limits or overflowing). */
PB_API pb_result pb_mesh_read_obj(const char *path, const pb_mesh_read_options *options,
                                  pb_mesh **out_mesh, pb_error *err);

/* The same from `text_size` bytes in memory (no NUL terminator needed; an
 * embedded NUL is an error); `name` (may be NULL) is used as err->file. */
PB_API pb_result pb_mesh_parse_obj(const char *text, size_t text_size, const char *name,
                                   const pb_mesh_read_options *options, pb_mesh **out_mesh,
                                   pb_error *err);

/* Frees a mesh.  Accepts NULL. */
PB_API void pb_mesh_destroy(pb_mesh *mesh);

/* Whether mesh `b` has another topology than mesh `a`, so that b's
 * positions cannot pose a surface built on a (pb_subdiv_create_posed).
 * Topology here is the vertex count, the face count, each face's size and
 * its vertex indices in order (a face whose corners are rotated or
 * reversed differs).  The subdivision tags (creases, corners, holes) and
 * the settings do not count: a pose takes its surface's tags, and a caller
 * that cares compares them with pb_mesh_tags_differ (the scene reader and
 * `paintbake render --mesh` warn when they differ).  Returns 0 if the
 * topologies are the same (`why` is then ""); else nonzero, with the first
 * difference written to `why` (truncated to why_size bytes, NUL-terminated;
 * `why` may be NULL when why_size is 0),
 * describing b against a and calling a `a_name` (NULL: "the other mesh"):
 *   "5 vertices, the subdiv's mesh has 4"
 *   "3 faces, the subdiv's mesh has 2"
 *   "face 1 has 3 vertices, in the subdiv's mesh 4"
 *   "face 1 (0-based) differs: its vertex 2 is 7, in the subdiv's mesh 5"
 * Face and vertex numbers are 0-based.  Linear in the mesh size; reads
 * only, so safe on shared meshes from any thread. */
PB_API int pb_mesh_topology_differs(const pb_mesh *a, const pb_mesh *b, const char *a_name,
                                    char *why, size_t why_size);

/* Whether meshes a and b carry other subdivision tags: what
 * pb_mesh_topology_differs leaves out.  Compared are the creases (each an
 * edge, either way round, with its sharpness), the corners (a vertex and
 * its sharpness) and the holes, as sets, so the order of the tags does not
 * count, and the boundary, crease-method and triangle settings (a default
 * equals the same value given by a tag).  Returns 0 if they are the same,
 * else nonzero.  Reads only, so safe on shared meshes from any thread; it
 * allocates only when the tags come in another order, and if that
 * allocation fails it reports them as different. */
PB_API int pb_mesh_tags_differ(const pb_mesh *a, const pb_mesh *b);

/* Number of vertices of face f (no range check: f < face_count). */
static inline uint32_t pb_mesh_face_size(const pb_mesh *mesh, size_t f)
{
    return mesh->face_offsets[f + 1] - mesh->face_offsets[f];
}

#ifdef __cplusplus
}
#endif
#endif
