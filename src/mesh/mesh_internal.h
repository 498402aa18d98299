/* Private to src/mesh: the validating constructor with a machine-readable
 * fault, so the OBJ reader can map "face 12" or "crease 3" back to the line
 * of the file that defined it. */
#ifndef PB_MESH_INTERNAL_H
#define PB_MESH_INTERNAL_H

/* The largest |coordinate| of a control vertex.  Subdivision, normals and
 * the camera's distances square and sum coordinates: at 1e150 a squared
 * length is 1e300, still finite, while near 1e308 the limit surface
 * overflows to infinity and NaN. */
#define PB_MESH_MAX_COORDINATE 1e150

#include "paintbake/mesh.h"

typedef enum pb_mesh_fault_kind {
    PB_MESH_FAULT_NONE = 0,
    PB_MESH_FAULT_VERTEX,
    PB_MESH_FAULT_FACE,
    PB_MESH_FAULT_CREASE,
    PB_MESH_FAULT_CORNER,
    PB_MESH_FAULT_HOLE
} pb_mesh_fault_kind;

/* Which item of the description a failure is about (index into the
 * description's arrays, before creases, corners and holes are merged). */
typedef struct pb_mesh_fault {
    pb_mesh_fault_kind kind;
    size_t index;
} pb_mesh_fault;

/* Arrays a reader hands to the mesh instead of having them copied: they
 * must be desc->positions and desc->face_vertices, from malloc.  A field
 * set to NULL on return was taken over (the mesh owns it, or freed it if
 * creation failed after validation); one left as it was is still the
 * caller's. */
typedef struct pb_mesh_adopt {
    double *positions;
    uint32_t *face_vertices;
} pb_mesh_adopt;

/* pb_mesh_create() that also says which item failed (`fault` may be NULL)
 * and can take arrays over (`adopt` may be NULL). */
pb_result pb_mesh_create_checked(const pb_mesh_desc *desc, pb_mesh **out_mesh, pb_error *err,
                                 pb_mesh_fault *fault, pb_mesh_adopt *adopt);

#endif
