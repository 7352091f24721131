"""Taught poses as small triads and a taught path as a line in the Meshcat
page: while teaching (pa10drake.teach) and for a replay's target."""

import numpy as np

from pydrake.geometry import Cylinder, Rgba

from pa10drake.display.markers import AddTriad, RodPose
from pa10drake.frames import transform_from_frame

# Where they are drawn in the page's tree: what is being taught, and a
# target's poses (a replay's taught ones).
TAUGHT_PATH = "/taught"
TARGET_PATH = "/target_poses"
TRIAD_LENGTH_M = 0.05
PATH_RGBA = Rgba(0.95, 0.55, 0.05, 1.0)
PATH_RADIUS_M = 0.002


def DrawTaughtPose(meshcat, number, frame, root=TAUGHT_PATH):
    """Pose ``number`` (from 1; a 12-value frame, world, mm) as a small
    triad under ``root``."""
    path = f"{root}/poses/{number}"
    AddTriad(meshcat, path, length=TRIAD_LENGTH_M, radius=0.0025,
             opacity=0.8)
    meshcat.SetTransform(path, transform_from_frame(frame))


def DeleteTaughtPose(meshcat, number):
    meshcat.Delete(f"{TAUGHT_PATH}/poses/{number}")


def DrawTaughtPath(meshcat, frames, drawn=0, root=TAUGHT_PATH) -> int:
    """The positions of ``frames`` (N × 12, world, mm) as a line of thin
    rods under ``root`` (a browser draws a WebGL line one pixel wide), from
    the ``drawn``-th on (those before are drawn already; 0 draws it anew);
    returns how many are drawn now."""
    if drawn == 0:
        meshcat.Delete(f"{root}/path")
    points = np.asarray(frames, dtype=float).reshape(-1, 12)[:, 9:] / 1000.0
    for k in range(max(drawn, 1), len(points)):
        X, length = RodPose(points[k - 1], points[k])
        path = f"{root}/path/{k}"
        meshcat.SetObject(path, Cylinder(PATH_RADIUS_M, length), PATH_RGBA)
        meshcat.SetTransform(path, X)
    return len(points)


def DrawTargetPoses(meshcat, frames, *, path):
    """A target's poses under TARGET_PATH: with ``path`` the line through
    them and triads at its ends, else a triad at each."""
    frames = np.asarray(frames, dtype=float).reshape(-1, 12)
    if path:
        DrawTaughtPath(meshcat, frames, root=TARGET_PATH)
        frames = frames[[0, -1]] if len(frames) > 1 else frames
    for number, frame in enumerate(frames, start=1):
        DrawTaughtPose(meshcat, number, frame, root=TARGET_PATH)
