/* paintbake camera: the pinhole and orthographic cameras of paint views.
 *
 * Conventions (docs/scene-format.md has a diagram):
 * - Camera space is right-handed: the camera looks down -Z, +Y is up, +X is
 *   right.  world_to_camera is a rigid transform (rotation + translation),
 *   row-major, applied to column vectors: c = M * (P, 1).
 * - Image space: pixel (0,0) is the top-left pixel; pixel (i,j) covers
 *   [i,i+1) x [j,j+1) and its centre is (i+0.5, j+0.5); x grows right, y
 *   grows down.  The optical axis hits the image centre (width/2, height/2).
 * - Pixels are square: the aspect ratio is width/height.  A perspective
 *   camera's fov_y_deg is the FULL vertical field of view; an orthographic
 *   camera's ortho_height is the world-space height the image spans.
 * - Depth is the distance along the camera's -Z axis (-c.z), in world units,
 *   for both projections (not the Euclidean distance to the eye).  Points
 *   with depth <= 0 are behind the camera and do not project.
 *
 * A pb_camera is plain data: once built it is immutable and may be shared
 * by any number of threads.  The projection functions never allocate.
 */
#ifndef PAINTBAKE_CAMERA_H
#define PAINTBAKE_CAMERA_H

#include "paintbake/core.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum pb_projection {
    PB_PROJECTION_PERSPECTIVE = 0,
    PB_PROJECTION_ORTHOGRAPHIC = 1
} pb_projection;

typedef struct pb_camera {
    pb_projection projection;
    double world_to_camera[16]; /* row-major rigid transform, last row 0 0 0 1 */
    double camera_to_world[16]; /* its inverse */
    double eye[3];              /* camera origin in world space */
    double forward[3];          /* unit world direction the camera looks along (camera -Z) */
    double up[3];               /* unit world direction of camera +Y */
    double right[3];            /* unit world direction of camera +X */
    double fov_y_deg;           /* perspective only: full vertical field of view, (0,180) */
    double ortho_height;        /* orthographic only: world height of the image, > 0 */
    /* perspective only: tan(fov_y_deg / 2), filled by the constructors so
     * projecting a point costs no tan(); 0 (a hand-filled struct) means
     * "compute it from fov_y_deg". */
    double tan_half_fov_y;
} pb_camera;

/* Builds a camera at `eye` looking at `look_at`, with `up` giving the
 * image's up direction (it need not be perpendicular to the view direction;
 * it is orthogonalised).  `param` is fov_y_deg for a perspective camera,
 * ortho_height for an orthographic one.  Errors (PB_ERR_INVALID_INPUT, with
 * a message only; callers set file/where): eye == look_at, up (nearly)
 * parallel to the view direction or zero, non-finite numbers, fov outside
 * (0,180), ortho_height <= 0. */
PB_API pb_result pb_camera_look_at(const double eye[3], const double look_at[3], const double up[3],
                                   pb_projection projection, double param, pb_camera *out_camera,
                                   pb_error *err);

/* Builds a camera from a row-major world_to_camera matrix, which must be
 * rigid: its upper 3x3 orthonormal with determinant +1 (each entry of
 * R*R^T within 1e-6 of the identity) and its last row 0 0 0 1.  `param` as
 * for pb_camera_look_at. */
PB_API pb_result pb_camera_from_matrix(const double world_to_camera[16], pb_projection projection,
                                       double param, pb_camera *out_camera, pb_error *err);

/* World point -> camera-space point (x, y, z), z < 0 in front of the camera. */
PB_API void pb_camera_to_camera_space(const pb_camera *camera, const double P[3], double out_c[3]);

/* Projects world point P into an image of width x height pixels: (*x, *y)
 * in continuous pixel coordinates (see the conventions above) and *depth the
 * view depth (-c.z).  Returns 1 if the point is in front of the camera
 * (depth > 0), else 0 (then *x and *y are NaN; *depth is still written).
 * The point may land outside [0,width] x [0,height]; the caller checks.
 * Any output pointer may be NULL. */
PB_API int pb_camera_project(const pb_camera *camera, uint32_t width, uint32_t height,
                             const double P[3], double *x, double *y, double *depth);

/* The Jacobian of the projection at P (which must be in front of the
 * camera): row-major 3x3, rows d(x)/dP, d(y)/dP, d(depth)/dP, so a small
 * world-space offset dP moves the projection by J * dP.  Returns 0 (and
 * writes zeros) if P is not in front of the camera. */
PB_API int pb_camera_project_jacobian(const pb_camera *camera, uint32_t width, uint32_t height,
                                      const double P[3], double out_J[9]);

/* Projects a derivative vector dP at P into pixel space: out_dxy = the first
 * two rows of the Jacobian times dP (e.g. dP/du*du -> the pixel footprint of
 * one micropolygon step in u).  Returns 0 (zeros written) if P is not in
 * front of the camera. */
PB_API int pb_camera_project_vector(const pb_camera *camera, uint32_t width, uint32_t height,
                                    const double P[3], const double dP[3], double out_dxy[2]);

/* The unit world direction from surface point P toward the camera (for
 * feathering: cos(angle) = dot(N, dir)).  Perspective: normalize(eye - P)
 * (returns 0 and writes -forward if P == eye); orthographic: -forward,
 * independent of P.  Returns 1 otherwise. */
PB_API int pb_camera_direction_to_eye(const pb_camera *camera, const double P[3],
                                      double out_dir[3]);

/* The ray through continuous pixel position (x, y): a world-space origin
 * and unit direction.  Perspective: origin = eye; orthographic: origin on
 * the camera plane (depth 0), direction = forward.  A point at ray
 * parameter t has depth t * dot(dir, forward). */
PB_API void pb_camera_pixel_ray(const pb_camera *camera, uint32_t width, uint32_t height, double x,
                                double y, double out_origin[3], double out_dir[3]);

#ifdef __cplusplus
}
#endif
#endif
