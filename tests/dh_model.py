"""An independent PA10-7C forward kinematics from a standard DH table.

Written from the vendor lengths alone (no URDF, no Drake), so that agreement
with pa10fk checks the model file and the system together.

Standard DH: T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i).

    i   theta   d (mm)   a   alpha
    1   q1      317      0   -90 deg
    2   q2      0        0   +90 deg
    3   q3      450      0   -90 deg
    4   q4      0        0   +90 deg
    5   q5      480      0   -90 deg
    6   q6      0        0   +90 deg
    7   q7      80       0   0

With alpha = -90 deg the next z axis is the base +y, so the pitch joints turn
positively about y as the PA10 convention asks; at q = 0 the product of the
alpha rotations is the identity, so frame 7 is the flange frame.
"""

import numpy as np

DH_TABLE = [  # (d mm, a mm, alpha rad)
    (317.0, 0.0, -np.pi / 2),
    (0.0, 0.0, np.pi / 2),
    (450.0, 0.0, -np.pi / 2),
    (0.0, 0.0, np.pi / 2),
    (480.0, 0.0, -np.pi / 2),
    (0.0, 0.0, np.pi / 2),
    (80.0, 0.0, 0.0),
]


def dh_link(theta, d, a, alpha):
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array([
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0.0, sa, ca, d],
        [0.0, 0.0, 0.0, 1.0],
    ])


def dh_flange_pose(q):
    """4x4 homogeneous pose of the flange in the base frame, mm."""
    T = np.eye(4)
    for theta, (d, a, alpha) in zip(q, DH_TABLE):
        T = T @ dh_link(theta, d, a, alpha)
    return T


def rotation_angle(R):
    """Angle (rad) of a rotation matrix, accurate near zero."""
    skew = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0],
                           R[1, 0] - R[0, 1]])
    return float(np.arctan2(np.linalg.norm(skew), 0.5 * (np.trace(R) - 1.0)))


def rotation_log(R):
    """Axis-angle vector of a rotation matrix (angle < pi)."""
    skew = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0],
                           R[1, 0] - R[0, 1]])
    s = np.linalg.norm(skew)
    angle = np.arctan2(s, 0.5 * (np.trace(R) - 1.0))
    if s < 1e-15:
        return skew
    return skew * (angle / s)
