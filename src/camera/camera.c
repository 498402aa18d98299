/* Paint-view cameras (include/paintbake/camera.h).
 *
 * A camera is kept as its rigid world_to_camera matrix plus the derived
 * world-space frame (eye, forward, up, right), so projecting a point costs
 * one 3x4 matrix product and a divide, and the feathering direction needs no
 * inverse.  Both constructors validate their input completely, because the
 * numbers come from a scene file: callers only add the file and JSON path.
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

/* Pixels per world unit: at depth 1 for perspective, everywhere for ortho. */
static double pixel_scale(const pb_camera *camera, uint32_t height)
{
    if (camera->projection == PB_PROJECTION_ORTHOGRAPHIC)
        return (double)height / camera->ortho_height;
    double t = camera->tan_half_fov_y;
    if (t == 0.0)
        t = tan(0.5 * camera->fov_y_deg * (PB_PI / 180.0));
    return 0.5 * (double)height / t;
}

int pb_camera_project(const pb_camera *camera, uint32_t width, uint32_t height, const double P[3],
                      double *x, double *y, double *depth)
{
    double c[3];
    pb_camera_to_camera_space(camera, P, c);
    double d = -c[2];
    if (depth)
        *depth = d;
    if (!(d > 0.0)) {
        if (x)
            *x = NAN;
        if (y)
            *y = NAN;
        return 0;
    }
    double s = pixel_scale(camera, height);
    if (camera->projection == PB_PROJECTION_PERSPECTIVE)
        s /= d;
    if (x)
        *x = 0.5 * (double)width + s * c[0];
    if (y)
        *y = 0.5 * (double)height - s * c[1];
    return 1;
}

int pb_camera_project_jacobian(const pb_camera *camera, uint32_t width, uint32_t height,
                               const double P[3], double out_J[9])
{
    (void)width;
    double c[3];
    pb_camera_to_camera_space(camera, P, c);
    double d = -c[2];
    if (!(d > 0.0)) {
        for (int i = 0; i < 9; i++)
            out_J[i] = 0.0;
        return 0;
    }
    double s = pixel_scale(camera, height);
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
    double s = pixel_scale(camera, height);
    double cx = (x - 0.5 * (double)width) / s;
    double cy = (0.5 * (double)height - y) / s;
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
