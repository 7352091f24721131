"""The specification's wire formats and their conversion to Drake types.

* frame (12): rotation matrix row-major (r11 r12 r13 r21 ... r33), then the
  position x y z in millimetres.
* Jacobian sequence (rows x 8): for each row i the task velocity b_i, then
  the seven Jacobian entries A_i.
"""

import numpy as np

from pydrake.math import RigidTransform, RotationMatrix

FRAME_SIZE = 12
SEQUENCE_COLUMNS = 8
ORTHONORMAL_TOLERANCE = 1e-6
MM_PER_M = 1000.0

IDENTITY_FRAME = np.array([1.0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0])


def validate_frame(frame, name: str = "frame") -> np.ndarray:
    """Returns ``frame`` as a float array of 12 after checking it, or raises
    ValueError saying what is wrong: its length, a non-finite entry, or a
    rotation that is not orthonormal (within 1e-6) or not right-handed. A
    RigidTransform (metres; what a scenario's poses become) is taken as its
    frame."""
    if isinstance(frame, RigidTransform):
        frame = frame_from_transform(frame)
    try:
        values = np.asarray(frame, dtype=float).reshape(-1)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: not a sequence of numbers ({e})") from None
    if values.size != FRAME_SIZE:
        raise ValueError(
            f"{name}: expected {FRAME_SIZE} values (9 rotation, 3 position "
            f"in mm), got {values.size}")
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise ValueError(
            f"{name}: non-finite value {values[bad[0]]} at index {bad[0]}")
    R = values[:9].reshape(3, 3)
    orthonormality_error = np.max(np.abs(R @ R.T - np.eye(3)))
    if orthonormality_error > ORTHONORMAL_TOLERANCE:
        raise ValueError(
            f"{name}: rotation is not orthonormal (max |R Rᵀ - I| = "
            f"{orthonormality_error:.3g} > {ORTHONORMAL_TOLERANCE})")
    if np.linalg.det(R) < 0:
        raise ValueError(f"{name}: rotation is a reflection (det R < 0)")
    return values


def transform_from_frame(frame, name: str = "frame") -> RigidTransform:
    """The RigidTransform (metres) of a validated 12-value frame (mm)."""
    values = validate_frame(frame, name)
    R = values[:9].reshape(3, 3)
    # Project onto SO(3) so Drake's stricter internal check always passes.
    R = RotationMatrix.ProjectToRotationMatrix(R)
    return RigidTransform(R, values[9:] / MM_PER_M)


def frame_from_transform(X: RigidTransform) -> np.ndarray:
    """The 12-value frame (mm) of a RigidTransform (metres)."""
    out = np.empty(FRAME_SIZE)
    out[:9] = X.rotation().matrix().reshape(-1)
    out[9:] = X.translation() * MM_PER_M
    return out


def frame_from_rotation_position(R, p_mm) -> np.ndarray:
    """A 12-value frame from a 3x3 rotation and a position in mm."""
    out = np.empty(FRAME_SIZE)
    out[:9] = np.asarray(R, dtype=float).reshape(-1)
    out[9:] = p_mm
    return out


def compose_frames(frame_AB, frame_BC) -> np.ndarray:
    """frame_AC = frame_AB ∘ frame_BC, on 12-value frames (mm)."""
    R_AB = np.asarray(frame_AB[:9]).reshape(3, 3)
    R_BC = np.asarray(frame_BC[:9]).reshape(3, 3)
    return frame_from_rotation_position(
        R_AB @ R_BC, R_AB @ np.asarray(frame_BC[9:]) + frame_AB[9:])


def pack_sequence(b, A) -> np.ndarray:
    """A Jacobian sequence (rows x 8, flat) from task velocities b (rows) and
    a Jacobian A (rows x 7)."""
    b = np.asarray(b, dtype=float).reshape(-1)
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != b.size or A.shape[1] != SEQUENCE_COLUMNS - 1:
        raise ValueError(
            f"pack_sequence: need b of n rows and A of n x "
            f"{SEQUENCE_COLUMNS - 1}, got b {b.shape} and A {A.shape}")
    return np.column_stack([b, A]).reshape(-1)


def unpack_sequence(sequence):
    """(b, A) from a flat Jacobian sequence of rows x 8 values."""
    values = np.asarray(sequence, dtype=float).reshape(-1)
    if values.size % SEQUENCE_COLUMNS:
        raise ValueError(
            f"unpack_sequence: length {values.size} is not a multiple of "
            f"{SEQUENCE_COLUMNS}")
    table = values.reshape(-1, SEQUENCE_COLUMNS)
    return table[:, 0].copy(), table[:, 1:].copy()
