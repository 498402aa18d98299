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

/* How the image's aspect is reconciled with a film back's (Maya's filmFit;
 * Blender's sensor_fit without AUTO).  Pixels are always square. */
typedef enum pb_film_fit {
    PB_FILM_FIT_FILL = 0, /* default: the aperture covers the whole image, the excess is cropped */
    PB_FILM_FIT_HORIZONTAL, /* the horizontal aperture spans the image width */
    PB_FILM_FIT_VERTICAL,   /* the vertical aperture spans the image height */
    PB_FILM_FIT_OVERSCAN    /* the whole aperture is inside the image */
} pb_film_fit;

typedef enum pb_lens_model {
    PB_LENS_FIELD_OF_VIEW = 0, /* the constructors' form: fov_y_deg or ortho_height */
    PB_LENS_FILM_BACK = 1, /* perspective: focal length and apertures in mm (USD, Maya, Blender) */
    PB_LENS_ORTHO_SIZE = 2 /* orthographic: world width and/or height the image spans */
} pb_lens_model;

/* The intrinsics of a camera beyond the field-of-view form, applied to a
 * placed camera by pb_camera_set_lens (docs/scene-format.md gives every
 * formula).  A zeroed lens is the field-of-view form with no clipping.
 *
 * PB_LENS_FILM_BACK (perspective cameras), USD's UsdGeomCamera convention:
 * with s the pixels per millimetre of film,
 *     x = W/2 + s * (f * cx / d - horizontal_aperture_offset_mm)
 *     y = H/2 - s * (f * cy / d - vertical_aperture_offset_mm)
 * where (cx, cy) is the camera-space point, d its depth and f the focal
 * length; s = W / horizontal_aperture_mm or H / vertical_aperture_mm, the
 * larger of the two for PB_FILM_FIT_FILL, the smaller for OVERSCAN.  When
 * the image's aspect equals the aperture's, every fit gives the same s.
 * An aperture of 0 takes USD's default (20.955 x 15.2908 mm).
 *
 * PB_LENS_ORTHO_SIZE (orthographic cameras): the image spans ortho_width x
 * ortho_height world units; one of them may be 0 (not given), otherwise the
 * film fit reconciles them with the image's aspect as for a film back.
 *
 * near_clip, far_clip (any model; 0 = none): a point whose depth is not in
 * [near_clip, far_clip] does not project (pb_camera_project returns 0), so
 * a view neither paints it nor holds it in its depth map. */
typedef struct pb_camera_lens {
    pb_lens_model model;
    double focal_length_mm;
    double horizontal_aperture_mm, vertical_aperture_mm;
    double horizontal_aperture_offset_mm, vertical_aperture_offset_mm;
    double ortho_width, ortho_height;
    pb_film_fit film_fit;
    double near_clip, far_clip;
} pb_camera_lens;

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
    /* The intrinsics set by pb_camera_set_lens; zero (the field-of-view
     * form, no clipping) for a camera built by the constructors alone. */
    pb_camera_lens lens;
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

/* Replaces the intrinsics of a placed camera (built by pb_camera_look_at or
 * pb_camera_from_matrix) by `lens`; the placement is kept.  The model must
 * suit the camera's projection (a film back is perspective, an ortho size
 * orthographic).  Errors (PB_ERR_INVALID_INPUT, naming the field, e.g.
 * "focal_length_mm must be a finite number > 0"): a length <= 0 or not
 * finite, an offset not finite, near_clip < 0, far_clip <= near_clip when
 * given, an unknown model or fit.  On error the camera is unchanged. */
PB_API pb_result pb_camera_set_lens(pb_camera *camera, const pb_camera_lens *lens, pb_error *err);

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
