/* Frame arithmetic: validity of a 12-value frame, the rotation log (the
 * axis-angle vector, accurate near 0 and near a half-turn), composition,
 * points and vectors through a frame, 3 × 3 products and cross products.
 *
 * Tested by tests/test_kernels.py::
 * test_frame_control_rotation_error_matches_drake_angle_axis and
 * test_frame_control_exact_half_turn_is_a_half_turn_about_the_axis (the log
 * against Drake's AngleAxis), tests/test_components.py::
 * test_coord_trans_matches_rigid_transform_composition (compose against
 * RigidTransform), and tests/test_components.py::
 * test_frm_ctrl_garbage_gives_zero_velocity_and_state_zero (validity). */

#include "frames.h"

#include "arguments.h"

#include <math.h>
#include <string.h>

int frame_is_valid(const double *f)
{
    const double tol = 1e-6;
    if (!all_finite_values(f, 12)) {
        return 0;
    }
    double a = f[0], b = f[1], c = f[2], d = f[3], e = f[4], g = f[5];
    double h = f[6], i = f[7], k = f[8];
    if (fabs(a * a + b * b + c * c - 1.0) > tol ||
        fabs(d * d + e * e + g * g - 1.0) > tol ||
        fabs(h * h + i * i + k * k - 1.0) > tol ||
        fabs(a * d + b * e + c * g) > tol ||
        fabs(a * h + b * i + c * k) > tol ||
        fabs(d * h + e * i + g * k) > tol) {
        return 0;
    }
    return a * (e * k - g * i) - b * (d * k - g * h) + c * (d * i - e * h) > 0;
}

/* The log near a half-turn, where sin is too small to divide by:
 * R + Rᵀ = 2 cos I + 2 (1 − cos) a aᵀ; the best-conditioned column of the
 * symmetric part gives the axis, skew its sign. */
static void half_turn_log(const double *R, const double *skew,
                          double cos_angle, double angle, double *w)
{
    double B[9];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            B[3 * r + c] = 0.5 * (R[3 * r + c] + R[3 * c + r]) -
                           (r == c ? cos_angle : 0.0);
        }
    }
    int k = 0;
    for (int j = 1; j < 3; ++j) {
        if (B[4 * j] > B[4 * k]) {
            k = j;
        }
    }
    double axis[3] = {B[k], B[3 + k], B[6 + k]};
    double norm = sqrt(axis[0] * axis[0] + axis[1] * axis[1] +
                       axis[2] * axis[2]);
    double sign = (axis[0] * skew[0] + axis[1] * skew[1] +
                   axis[2] * skew[2]) < 0 ? -1.0 : 1.0;
    for (int j = 0; j < 3; ++j) {
        w[j] = sign * axis[j] / norm * angle;
    }
}

void rotation_log(const double *R, double *w)
{
    double skew[3] = {0.5 * (R[7] - R[5]), 0.5 * (R[2] - R[6]),
                      0.5 * (R[3] - R[1])};
    double sin_angle = sqrt(skew[0] * skew[0] + skew[1] * skew[1] +
                            skew[2] * skew[2]);
    double cos_angle = 0.5 * (R[0] + R[4] + R[8] - 1.0);
    double angle = atan2(sin_angle, cos_angle);
    if (sin_angle < 1e-12 && cos_angle > 0) {
        memcpy(w, skew, sizeof skew);
        return;
    }
    if (sin_angle < 1e-12 || cos_angle < -0.9) {
        half_turn_log(R, skew, cos_angle, angle, w);
        return;
    }
    for (int j = 0; j < 3; ++j) {
        w[j] = skew[j] * (angle / sin_angle);
    }
}

void compose(const double *a, const double *b, double *out)
{
    double f[12];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            f[3 * r + c] = a[3 * r] * b[c] + a[3 * r + 1] * b[3 + c] +
                           a[3 * r + 2] * b[6 + c];
        }
        f[9 + r] = a[3 * r] * b[9] + a[3 * r + 1] * b[10] +
                   a[3 * r + 2] * b[11] + a[9 + r];
    }
    memcpy(out, f, sizeof f);
}

void transform_point(const double *X, const double *p, double *out)
{
    double v[3];
    for (int r = 0; r < 3; ++r) {
        v[r] = X[3 * r] * p[0] + X[3 * r + 1] * p[1] + X[3 * r + 2] * p[2] +
               X[9 + r];
    }
    memcpy(out, v, sizeof v);
}

void inverse_transform_point(const double *X, const double *p, double *out)
{
    double d[3] = {p[0] - X[9], p[1] - X[10], p[2] - X[11]};
    for (int c = 0; c < 3; ++c) {
        out[c] = X[c] * d[0] + X[3 + c] * d[1] + X[6 + c] * d[2];
    }
}

void rotate(const double *X, const double *v, double *out)
{
    double w[3];
    for (int r = 0; r < 3; ++r) {
        w[r] = X[3 * r] * v[0] + X[3 * r + 1] * v[1] + X[3 * r + 2] * v[2];
    }
    memcpy(out, w, sizeof w);
}

void multiply3(const double *a, const double *b, double *out)
{
    double m[9];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            m[3 * r + c] = a[3 * r] * b[c] + a[3 * r + 1] * b[3 + c] +
                           a[3 * r + 2] * b[6 + c];
        }
    }
    memcpy(out, m, sizeof m);
}

void cross3(const double *a, const double *b, double *out)
{
    double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                   a[0] * b[1] - a[1] * b[0]};
    memcpy(out, c, sizeof c);
}
