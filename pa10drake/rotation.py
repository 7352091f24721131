"""Small rotation helpers on 3x3 numpy arrays, for the per-step hot path."""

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


def is_rotation(R: np.ndarray, tolerance: float = 1e-6) -> bool:
    """True if R is finite, orthonormal within ``tolerance`` and proper."""
    if not np.all(np.isfinite(R)):
        return False
    if np.max(np.abs(R @ R.T - np.eye(3))) > tolerance:
        return False
    return np.linalg.det(R) > 0
