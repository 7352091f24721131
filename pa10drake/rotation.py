"""Small rotation helpers for the per-step hot path."""

import math

import numpy as np


def rotation_log(R: np.ndarray) -> np.ndarray:
    """The axis-angle vector (axis times angle, angle in [0, pi]) of a
    rotation matrix, accurate near 0 and near pi."""
    skew = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0],
                           R[1, 0] - R[0, 1]])
    sin_angle = np.sqrt(skew @ skew)
    cos_angle = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    angle = np.arctan2(sin_angle, cos_angle)
    if sin_angle < 1e-12:
        if cos_angle > 0:
            return skew
        # Half-turn: R = 2 a aᵀ - I; take the best-conditioned column.
        B = 0.5 * (R + np.eye(3))
        k = int(np.argmax(np.diag(B)))
        axis = B[:, k] / np.sqrt(B[k, k])
        return axis * angle
    if cos_angle < -0.9:
        # Near a half-turn the sine is small; the symmetric part is exact.
        B = 0.5 * (R + R.T) - cos_angle * np.eye(3)
        k = int(np.argmax(np.diag(B)))
        axis = B[:, k] / np.linalg.norm(B[:, k])
        if axis @ skew < 0:
            axis = -axis
        return axis * angle
    return skew * (angle / sin_angle)


def frame_is_valid(frame, tolerance: float = 1e-6) -> bool:
    """True if a 12-value frame (a list of floats) is finite and its
    rotation orthonormal within ``tolerance`` and proper. Plain Python: on
    nine numbers it is several times faster than numpy."""
    if not all(map(math.isfinite, frame)):
        return False
    a, b, c, d, e, f, g, h, i = frame[:9]
    if (abs(a * a + b * b + c * c - 1.0) > tolerance
            or abs(d * d + e * e + f * f - 1.0) > tolerance
            or abs(g * g + h * h + i * i - 1.0) > tolerance
            or abs(a * d + b * e + c * f) > tolerance
            or abs(a * g + b * h + c * i) > tolerance
            or abs(d * g + e * h + f * i) > tolerance):
        return False
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) > 0


def rotation_error_log(ref, cur):
    """log(R_ref R_curᵀ) as a list of 3, for row-major rotations given as
    the first nine entries of two lists. Plain Python for the common case;
    near a half-turn it falls back to rotation_log."""
    r0, r1, r2 = ref[0:3], ref[3:6], ref[6:9]
    c0, c1, c2 = cur[0:3], cur[3:6], cur[6:9]

    def dot(u, v):
        return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]

    # R = R_ref R_curᵀ: R[i][j] = row i of R_ref · row j of R_cur.
    wx = 0.5 * (dot(r2, c1) - dot(r1, c2))
    wy = 0.5 * (dot(r0, c2) - dot(r2, c0))
    wz = 0.5 * (dot(r1, c0) - dot(r0, c1))
    cos_angle = 0.5 * (dot(r0, c0) + dot(r1, c1) + dot(r2, c2) - 1.0)
    if cos_angle < -0.9:
        R = np.array(ref[:9]).reshape(3, 3) @ np.array(cur[:9]).reshape(3, 3).T
        return rotation_log(R).tolist()
    sin_angle = math.sqrt(wx * wx + wy * wy + wz * wz)
    if sin_angle < 1e-12:
        return [wx, wy, wz]
    scale = math.atan2(sin_angle, cos_angle) / sin_angle
    return [wx * scale, wy * scale, wz * scale]
