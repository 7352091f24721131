"""Taught poses as small triads and a taught path as a line in the Meshcat
page: while teaching (pa10drake.teach) and for a replay's target."""

import numpy as np

from pydrake.geometry import Rgba

from pa10drake.display.markers import AddTriad
from pa10drake.frames import transform_from_frame

# Where they are drawn in the page's tree.
TAUGHT_PATH = "/taught"
TRIAD_LENGTH_M = 0.04
PATH_RGBA = Rgba(0.95, 0.55, 0.05, 1.0)


def DrawTaughtPose(meshcat, number, frame):
    """Pose ``number`` (from 1; a 12-value frame, world, mm) as a small
    triad."""
    path = f"{TAUGHT_PATH}/poses/{number}"
    AddTriad(meshcat, path, length=TRIAD_LENGTH_M, radius=0.0025,
             opacity=0.8)
    meshcat.SetTransform(path, transform_from_frame(frame))


def DeleteTaughtPose(meshcat, number):
    meshcat.Delete(f"{TAUGHT_PATH}/poses/{number}")


def DrawTaughtPath(meshcat, frames):
    """The positions of ``frames`` (N × 12, world, mm) as one line."""
    points = np.asarray(frames, dtype=float).reshape(-1, 12)[:, 9:] / 1000.0
    if len(points) < 2:
        return
    meshcat.SetLine(f"{TAUGHT_PATH}/path", points.T.copy(order="F"),
                    line_width=3.0, rgba=PATH_RGBA)


def DrawTargetPoses(meshcat, frames, *, path):
    """A target's poses: with ``path`` the line through them and triads at
    its ends, else a triad at each."""
    frames = np.asarray(frames, dtype=float).reshape(-1, 12)
    if path:
        DrawTaughtPath(meshcat, frames)
        frames = frames[[0, -1]] if len(frames) > 1 else frames
    for number, frame in enumerate(frames, start=1):
        DrawTaughtPose(meshcat, number, frame)
