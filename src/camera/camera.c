/* Paint-view cameras (include/paintbake/camera.h).
 *
 * A camera is kept as its rigid world_to_camera matrix plus the derived
 * world-space frame (eye, forward, up, right), so projecting a point costs
 * one 3x4 matrix product and a divide, and the feathering direction needs no
 * inverse.  Both constructors validate their input completely, because the
 * numbers come from a scene file: callers only add the file and JSON path.
 *
 * Intrinsics reduce, for a given image size, to one scale and a principal
 * point offset (get_intrinsics), whatever form they were given in (field of
 * view, film back with a film fit, orthographic size), so projection,
 * Jacobian and pixel ray share one formula.
 */
#include "paintbake/camera.h"

#include <math.h>
#include <string.h>

#define PB_PI 3.14159265358979323846

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    double x = a[1] * b[2] - a[2] * b[1];
    double y = a[2] * b[0] - a[0] * b[2];
    double z = a[0] * b[1] - a[1] * b[0];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

static double length3(const double a[3])
{
    return sqrt(dot3(a, a));
}

static int finite3(const double a[3])
{
    return isfinite(a[0]) && isfinite(a[1]) && isfinite(a[2]);
}

static pb_result check_param(pb_projection projection, double param, pb_camera *camera,
                             pb_error *err)
{
    if (projection == PB_PROJECTION_PERSPECTIVE) {
        if (!(param > 0.0 && param < 180.0))
            return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                                "fov_y_deg must be in (0,180), got %.17g", param);
        camera->fov_y_deg = param;
        camera->tan_half_fov_y = tan(0.5 * param * (PB_PI / 180.0));
        camera->ortho_height = 0.0;
    } else if (projection == PB_PROJECTION_ORTHOGRAPHIC) {
        if (!(param > 0.0) || !isfinite(param))
            return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                                "ortho_height must be a finite number > 0, got %.17g", param);
        camera->ortho_height = param;
        camera->fov_y_deg = 0.0;
        camera->tan_half_fov_y = 0.0;
    } else {
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "unknown projection %d",
                            (int)projection);
    }
    camera->projection = projection;
    return PB_OK;
}

/* Fills the matrices from the world-space frame (right, up, forward, eye). */
static void build_matrices(pb_camera *c)
{
    const double *rows[3] = {c->right, c->up, NULL};
    double back[3] = {-c->forward[0], -c->forward[1], -c->forward[2]};
    rows[2] = back;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            c->world_to_camera[4 * i + j] = rows[i][j];
            c->camera_to_world[4 * j + i] = rows[i][j];
        }
        c->world_to_camera[4 * i + 3] = -dot3(rows[i], c->eye);
        c->camera_to_world[4 * i + 3] = c->eye[i];
    }
    for (int j = 0; j < 4; j++) {
        c->world_to_camera[12 + j] = j == 3 ? 1.0 : 0.0;
        c->camera_to_world[12 + j] = j == 3 ? 1.0 : 0.0;
    }
}

#define PB_CAMERA_MAX_COORDINATE 1e150

pb_result pb_camera_look_at(const double eye[3], const double look_at[3], const double up[3],
                            pb_projection projection, double param, pb_camera *out_camera,
                            pb_error *err)
{
    if (eye == NULL || look_at == NULL || up == NULL || out_camera == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "NULL argument");
    pb_camera c;
    memset(&c, 0, sizeof c);
    if (!finite3(eye) || !finite3(look_at) || !finite3(up))
        return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                            "eye, look_at and up must be finite");
    /* Their differences are squared and multiplied below: beyond 1e150 the
     * products overflow and every later check would fail for a wrong
     * reason ("up is parallel ..."). */
    const double *const points[3] = {eye, look_at, up};
    static const char *const point_names[3] = {"eye", "look_at", "up"};
    for (int p = 0; p < 3; p++)
        for (int i = 0; i < 3; i++)
            if (fabs(points[p][i]) > PB_CAMERA_MAX_COORDINATE)
                return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                                    "%s %c = %g is too large to compute with (coordinates up to "
                                    "%g are accepted)",
                                    point_names[p], "xyz"[i], points[p][i],
                                    PB_CAMERA_MAX_COORDINATE);
    pb_result r = check_param(projection, param, &c, err);
    if (r != PB_OK)
        return r;
    double f[3] = {look_at[0] - eye[0], look_at[1] - eye[1], look_at[2] - eye[2]};
    double fl = length3(f);
    if (!(fl > 0.0))
        return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                            "eye and look_at are the same point");
    double ul = length3(up);
    if (!(ul > 0.0))
        return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0, "up is the zero vector");
    for (int i = 0; i < 3; i++)
        f[i] /= fl;
    double un[3] = {up[0] / ul, up[1] / ul, up[2] / ul};
    double right[3];
    cross3(f, un, right);
    double rl = length3(right);
    /* sin(angle) below 1e-6: the image's up is undefined or numerically unstable. */
    if (!(rl > 1e-6))
        return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                            "up is parallel to the view direction (look_at - eye)");
    for (int i = 0; i < 3; i++)
        right[i] /= rl;
    double u[3];
    cross3(right, f, u);
    memcpy(c.eye, eye, sizeof c.eye);
    memcpy(c.forward, f, sizeof c.forward);
    memcpy(c.right, right, sizeof c.right);
    memcpy(c.up, u, sizeof c.up);
    build_matrices(&c);
    *out_camera = c;
    return PB_OK;
}

pb_result pb_camera_from_matrix(const double m[16], pb_projection projection, double param,
                                pb_camera *out_camera, pb_error *err)
{
    if (m == NULL || out_camera == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "NULL argument");
    pb_camera c;
    memset(&c, 0, sizeof c);
    for (int i = 0; i < 16; i++)
        if (!isfinite(m[i]))
            return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                                "world_to_camera[%d] is not finite", i);
    if (m[12] != 0.0 || m[13] != 0.0 || m[14] != 0.0 || m[15] != 1.0)
        return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                            "world_to_camera's last row must be 0 0 0 1");
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double d = dot3(&m[4 * i], &m[4 * j]) - (i == j ? 1.0 : 0.0);
            if (!(fabs(d) <= 1e-6))
                return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                                    "world_to_camera is not a rigid transform: rows %d and %d of "
                                    "its rotation are not orthonormal (error %.3g > 1e-6)",
                                    i, j, fabs(d));
        }
    double x[3];
    cross3(&m[0], &m[4], x);
    if (dot3(x, &m[8]) < 0.0)
        return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                            "world_to_camera is not a rigid transform: its rotation is a "
                            "reflection (determinant -1)");
    pb_result r = check_param(projection, param, &c, err);
    if (r != PB_OK)
        return r;
    for (int i = 0; i < 3; i++) {
        c.right[i] = m[i];
        c.up[i] = m[4 + i];
        c.forward[i] = -m[8 + i];
        /* eye = -R^T t */
        c.eye[i] = -(m[i] * m[3] + m[4 + i] * m[7] + m[8 + i] * m[11]);
    }
    /* Keep the caller's matrix exactly; derive the inverse from it. */
    build_matrices(&c);
    memcpy(c.world_to_camera, m, sizeof c.world_to_camera);
    *out_camera = c;
    return PB_OK;
}

void pb_camera_to_camera_space(const pb_camera *camera, const double P[3], double out_c[3])
{
    const double *m = camera->world_to_camera;
    double x = m[0] * P[0] + m[1] * P[1] + m[2] * P[2] + m[3];
    double y = m[4] * P[0] + m[5] * P[1] + m[6] * P[2] + m[7];
    double z = m[8] * P[0] + m[9] * P[1] + m[10] * P[2] + m[11];
    out_c[0] = x;
    out_c[1] = y;
    out_c[2] = z;
}

/* Pixels per unit of a span that `fit` maps onto a width x height image,
 * given the pixels per unit if the horizontal span filled the width (sw)
 * and if the vertical span filled the height (sh); 0 means not given. */
static double fit_scale(pb_film_fit fit, double sw, double sh)
{
    if (sw == 0.0)
        return sh;
    if (sh == 0.0)
        return sw;
    switch (fit) {
    case PB_FILM_FIT_HORIZONTAL:
        return sw;
    case PB_FILM_FIT_VERTICAL:
        return sh;
    case PB_FILM_FIT_OVERSCAN:
        return fmin(sw, sh);
    case PB_FILM_FIT_FILL:
    default:
        return fmax(sw, sh);
    }
}

/* USD's UsdGeomCamera defaults (35 mm academy), for apertures not given. */
#define PB_DEFAULT_H_APERTURE_MM 20.955
#define PB_DEFAULT_V_APERTURE_MM 15.2908

static double h_aperture(const pb_camera_lens *l)
{
    return l->horizontal_aperture_mm > 0.0 ? l->horizontal_aperture_mm : PB_DEFAULT_H_APERTURE_MM;
}

static double v_aperture(const pb_camera_lens *l)
{
    return l->vertical_aperture_mm > 0.0 ? l->vertical_aperture_mm : PB_DEFAULT_V_APERTURE_MM;
}

/* The projection's intrinsics for one image size: x = W/2 + s * cx + ox and
 * y = H/2 - s * cy + oy, where (cx, cy) is the camera-space point divided by
 * its depth (perspective) or not (orthographic).  Pixels are square, so one
 * scale serves both axes. */
typedef struct intrinsics {
    double s, ox, oy;
} intrinsics;

/* The forms set by pb_camera_set_lens (a film back, an ortho size). */
static intrinsics lens_intrinsics(const pb_camera *camera, uint32_t width, uint32_t height)
{
    const pb_camera_lens *l = &camera->lens;
    double W = (double)width, H = (double)height;
    intrinsics k = {0.0, 0.0, 0.0};
    if (l->model == PB_LENS_FILM_BACK) {
        double mm = fit_scale(l->film_fit, W / h_aperture(l), H / v_aperture(l));
        k.s = mm * l->focal_length_mm;
        k.ox = -mm * l->horizontal_aperture_offset_mm;
        k.oy = mm * l->vertical_aperture_offset_mm;
    } else {
        k.s = fit_scale(l->film_fit, l->ortho_width > 0.0 ? W / l->ortho_width : 0.0,
                        l->ortho_height > 0.0 ? H / l->ortho_height : 0.0);
    }
    return k;
}

/* Called for every projected point: the field-of-view form (every camera
 * without a lens) stays small enough to be inlined into the projections,
 * as its scale was before the lens forms came. */
static inline intrinsics get_intrinsics(const pb_camera *camera, uint32_t width, uint32_t height)
{
    pb_lens_model model = camera->lens.model;
    if (model == PB_LENS_FILM_BACK || model == PB_LENS_ORTHO_SIZE)
        return lens_intrinsics(camera, width, height);
    intrinsics k = {0.0, 0.0, 0.0};
    double H = (double)height;
    if (camera->projection == PB_PROJECTION_ORTHOGRAPHIC) {
        k.s = H / camera->ortho_height;
    } else {
        double t = camera->tan_half_fov_y;
        if (t == 0.0)
            t = tan(0.5 * camera->fov_y_deg * (PB_PI / 180.0));
        k.s = 0.5 * H / t;
    }
    return k;
}

/* Depth inside the lens's clipping range (and in front of the camera). */
static int depth_visible(const pb_camera *camera, double d)
{
    const pb_camera_lens *l = &camera->lens;
    return d > 0.0 && d >= l->near_clip && (l->far_clip == 0.0 || d <= l->far_clip);
}

static pb_result check_length(double v, const char *name, int optional, pb_error *err)
{
    if ((optional && v == 0.0) || (v > 0.0 && isfinite(v)))
        return PB_OK;
    return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                        "%s must be a finite number > 0, got %.17g", name, v);
}

static pb_result check_lens(const pb_camera *camera, const pb_camera_lens *l, pb_error *err)
{
    pb_result r = PB_OK;
    if (l->model == PB_LENS_FILM_BACK) {
        if (camera->projection != PB_PROJECTION_PERSPECTIVE)
            return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                                "focal_length_mm: a film back is for a perspective camera");
        r = check_length(l->focal_length_mm, "focal_length_mm", 0, err);
        if (r == PB_OK)
            r = check_length(l->horizontal_aperture_mm, "horizontal_aperture_mm", 1, err);
        if (r == PB_OK)
            r = check_length(l->vertical_aperture_mm, "vertical_aperture_mm", 1, err);
        if (r == PB_OK && !isfinite(l->horizontal_aperture_offset_mm))
            r = pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                             "horizontal_aperture_offset_mm must be finite");
        if (r == PB_OK && !isfinite(l->vertical_aperture_offset_mm))
            r = pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                             "vertical_aperture_offset_mm must be finite");
    } else if (l->model == PB_LENS_ORTHO_SIZE) {
        if (camera->projection != PB_PROJECTION_ORTHOGRAPHIC)
            return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                                "ortho_width: an ortho size is for an orthographic camera");
        r = check_length(l->ortho_width, "ortho_width", 1, err);
        if (r == PB_OK)
            r = check_length(l->ortho_height, "ortho_height", 1, err);
        if (r == PB_OK && l->ortho_width == 0.0 && l->ortho_height == 0.0)
            r = pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                             "an orthographic camera needs ortho_width or ortho_height");
    } else if (l->model != PB_LENS_FIELD_OF_VIEW) {
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "unknown lens model %d",
                            (int)l->model);
    }
    if (r != PB_OK)
        return r;
    if ((unsigned)l->film_fit > (unsigned)PB_FILM_FIT_OVERSCAN)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "unknown film fit %d",
                            (int)l->film_fit);
    if (!(l->near_clip >= 0.0) || !isfinite(l->near_clip))
        return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                            "near_clip must be a finite number >= 0, got %.17g", l->near_clip);
    if (l->far_clip != 0.0 && !(l->far_clip > l->near_clip))
        return pb_error_set(err, PB_ERR_INVALID_INPUT, NULL, 0,
                            "far_clip must be greater than near_clip (%.17g), got %.17g",
                            l->near_clip, l->far_clip);
    return PB_OK;
}

pb_result pb_camera_set_lens(pb_camera *camera, const pb_camera_lens *lens, pb_error *err)
{
    if (camera == NULL || lens == NULL)
        return pb_error_set(err, PB_ERR_INVALID_ARGUMENT, NULL, 0, "NULL argument");
    pb_result r = check_lens(camera, lens, err);
    if (r != PB_OK)
        return r;
    camera->lens = *lens;
    if (lens->model == PB_LENS_FILM_BACK) {
        /* The aperture's vertical field of view: what a field-of-view reader
         * of this camera sees, exact for a vertical fit or a matching aspect. */
        camera->tan_half_fov_y = 0.5 * v_aperture(lens) / lens->focal_length_mm;
        camera->fov_y_deg = 2.0 * atan(camera->tan_half_fov_y) * (180.0 / PB_PI);
    } else if (lens->model == PB_LENS_ORTHO_SIZE && lens->ortho_height > 0.0) {
        camera->ortho_height = lens->ortho_height;
    }
    return PB_OK;
}

int pb_camera_project(const pb_camera *camera, uint32_t width, uint32_t height, const double P[3],
                      double *x, double *y, double *depth)
{
    double c[3];
    pb_camera_to_camera_space(camera, P, c);
    double d = -c[2];
    if (depth)
        *depth = d;
    if (!depth_visible(camera, d)) {
        if (x)
            *x = NAN;
        if (y)
            *y = NAN;
        return 0;
    }
    intrinsics k = get_intrinsics(camera, width, height);
    double s = k.s;
    if (camera->projection == PB_PROJECTION_PERSPECTIVE)
        s /= d;
    /* The offsets are +0.0 for the field-of-view form, which leaves every
     * sum exactly as it was without them. */
    if (x)
        *x = 0.5 * (double)width + s * c[0] + k.ox;
    if (y)
        *y = 0.5 * (double)height - s * c[1] + k.oy;
    return 1;
}

int pb_camera_project_jacobian(const pb_camera *camera, uint32_t width, uint32_t height,
                               const double P[3], double out_J[9])
{
    double c[3];
    pb_camera_to_camera_space(camera, P, c);
    double d = -c[2];
    if (!(d > 0.0)) {
        for (int i = 0; i < 9; i++)
            out_J[i] = 0.0;
        return 0;
    }
    double s = get_intrinsics(camera, width, height).s;
    /* d(x, y, depth) / d(camera-space point), row-major. */
    double A[9];
    if (camera->projection == PB_PROJECTION_PERSPECTIVE) {
        double k = s / d;
        A[0] = k, A[1] = 0.0, A[2] = k * c[0] / d;
        A[3] = 0.0, A[4] = -k, A[5] = -k * c[1] / d;
    } else {
        A[0] = s, A[1] = 0.0, A[2] = 0.0;
        A[3] = 0.0, A[4] = -s, A[5] = 0.0;
    }
    A[6] = 0.0, A[7] = 0.0, A[8] = -1.0;
    const double *m = camera->world_to_camera;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            out_J[3 * i + j] = A[3 * i] * m[j] + A[3 * i + 1] * m[4 + j] + A[3 * i + 2] * m[8 + j];
    return 1;
}

int pb_camera_project_vector(const pb_camera *camera, uint32_t width, uint32_t height,
                             const double P[3], const double dP[3], double out_dxy[2])
{
    double J[9];
    int ok = pb_camera_project_jacobian(camera, width, height, P, J);
    out_dxy[0] = J[0] * dP[0] + J[1] * dP[1] + J[2] * dP[2];
    out_dxy[1] = J[3] * dP[0] + J[4] * dP[1] + J[5] * dP[2];
    return ok;
}

int pb_camera_direction_to_eye(const pb_camera *camera, const double P[3], double out_dir[3])
{
    if (camera->projection == PB_PROJECTION_PERSPECTIVE) {
        double v[3] = {camera->eye[0] - P[0], camera->eye[1] - P[1], camera->eye[2] - P[2]};
        double l = length3(v);
        if (l > 0.0) {
            out_dir[0] = v[0] / l;
            out_dir[1] = v[1] / l;
            out_dir[2] = v[2] / l;
            return 1;
        }
        out_dir[0] = -camera->forward[0];
        out_dir[1] = -camera->forward[1];
        out_dir[2] = -camera->forward[2];
        return 0;
    }
    out_dir[0] = -camera->forward[0];
    out_dir[1] = -camera->forward[1];
    out_dir[2] = -camera->forward[2];
    return 1;
}

void pb_camera_pixel_ray(const pb_camera *camera, uint32_t width, uint32_t height, double x,
                         double y, double out_origin[3], double out_dir[3])
{
    intrinsics k = get_intrinsics(camera, width, height);
    double s = k.s;
    double cx = (x - 0.5 * (double)width - k.ox) / s;
    double cy = (0.5 * (double)height + k.oy - y) / s;
    if (camera->projection == PB_PROJECTION_PERSPECTIVE) {
        double d[3];
        for (int i = 0; i < 3; i++)
            d[i] = camera->right[i] * cx + camera->up[i] * cy + camera->forward[i];
        double l = length3(d);
        for (int i = 0; i < 3; i++) {
            out_origin[i] = camera->eye[i];
            out_dir[i] = d[i] / l;
        }
    } else {
        for (int i = 0; i < 3; i++) {
            out_origin[i] = camera->eye[i] + camera->right[i] * cx + camera->up[i] * cy;
            out_dir[i] = camera->forward[i];
        }
    }
}
