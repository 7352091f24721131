"""The marks pa10disp draws besides the arm: target and tool triads, a
fading trail of the tool point and the collision guard's closest pair."""

import numpy as np

from pydrake.geometry import Cylinder, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from pa10drake.frames import (
    IDENTITY_FRAME, MM_PER_M, compose_frames, transform_from_frame,
    validate_frame)

_AXIS_COLOURS = (Rgba(0.9, 0.1, 0.1, 1), Rgba(0.1, 0.8, 0.1, 1),
                 Rgba(0.1, 0.2, 0.9, 1))
_AXIS_POSES = (
    RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [0.5, 0, 0]),
    RigidTransform(RotationMatrix.MakeXRotation(np.pi / 2), [0, 0.5, 0]),
    RigidTransform([0, 0, 0.5]),
)


# The closest pair within the influence distance, and held at the safety
# distance.
_NEAR_COLOUR = Rgba(1.0, 0.6, 0.0, 1.0)
_HELD_COLOUR = Rgba(0.9, 0.0, 0.0, 1.0)


def AddTriad(meshcat, path, *, length=0.1, radius=0.004, opacity=1.0):
    """Draws x, y, z axes (red, green, blue) of ``length`` metres at
    ``path``; move them with meshcat.SetTransform(path, X)."""
    for axis, (colour, X) in zip("xyz", zip(_AXIS_COLOURS, _AXIS_POSES)):
        rgba = Rgba(colour.r(), colour.g(), colour.b(), opacity)
        meshcat.SetObject(f"{path}/{axis}", Cylinder(radius, length), rgba)
        meshcat.SetTransform(f"{path}/{axis}", RigidTransform(
            X.rotation(), X.translation() * length))


def RodPose(a, b) -> tuple[RigidTransform, float]:
    """The pose and length of a rod (along its z) from a to b."""
    length = np.linalg.norm(b - a)
    R = (RotationMatrix.MakeFromOneVector((b - a) / length, 2)
         if length > 1e-9 else RotationMatrix())
    return RigidTransform(R, (a + b) / 2), max(length, 1e-9)


class Pa10Markers(LeafSystem):
    """Draws the target frame, the tool frame and the tool point's trail.

    .. pydrake_system::

        name: markers
        input_ports:
        - tool_frame
        - target (optional)
        - closest_pair (optional)

    ``tool_frame`` (12, base frame, mm; pa10fk's ``frame``) and ``target``
    (12, world frame, mm; move's ``frame``) are drawn as triads;
    ``closest_pair`` (7, mm; the collision guard's) as a rod between its
    two witness points with a ball at each (30 mm across: 6 px or more at
    Meshcat's default distance), shown while its distance is below
    ``influence_distance`` (mm), orange, red once within 1 mm of
    ``safety_distance`` (the guard holds it there). With ``workspace`` (a
    station.Workspace) a target out of the arm's reach gets a red ball
    around it. The tool
    point leaves a trail of ``trail_segments`` segments of
    ``segment_seconds`` each, older ones fainter. Drawing happens in a
    periodic publish event, timed into Meshcat's recording when one is on.
    The trail is per-run scratch held by this system (it is drawing, not
    state any computation reads); a new run clears it.
    """

    def __init__(self, meshcat, *, base_in_world=IDENTITY_FRAME,
                 prefix="pa10disp", publish_period=1 / 32,
                 trail_segments=8, segment_seconds=2.0,
                 safety_distance=20.0, influence_distance=100.0,
                 workspace=None):
        super().__init__()
        self.set_name("markers")
        self._meshcat = meshcat
        self._prefix = prefix
        self._X_WB_frame = validate_frame(base_in_world,
                                          "markers base_in_world")
        self._tool_frame = self.DeclareVectorInputPort("tool_frame", 12)
        self._target = self.DeclareVectorInputPort("target", 12)
        self._closest_pair = self.DeclareVectorInputPort("closest_pair", 7)
        self._safety = float(safety_distance)
        self._influence = float(influence_distance)
        self._segments = int(trail_segments)
        self._segment_seconds = float(segment_seconds)
        self._trail = []
        self._trail_start = 0.0
        self._closest_drawn = (None, None, None)
        self._workspace = workspace
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._draw)
        self.DeclareInitializationPublishEvent(self._start)
        AddTriad(meshcat, f"{prefix}/tool", length=0.08, radius=0.003)
        AddTriad(meshcat, f"{prefix}/target", length=0.12, radius=0.005,
                 opacity=0.6)
        meshcat.SetObject(f"{prefix}/target/out_of_reach", Sphere(0.03),
                          Rgba(0.9, 0.0, 0.0, 0.45))
        meshcat.SetProperty(f"{prefix}/target/out_of_reach", "visible",
                            False)
        meshcat.SetProperty(f"{prefix}/closest_pair", "visible", False)

    def _start(self, context):
        for k in range(self._segments):
            self._meshcat.Delete(f"{self._prefix}/trail/{k}")
        self._trail = []
        self._trail_start = context.get_time()
        self._closest_drawn = (None, None, None)  # shown, colour, ends
        self._draw(context)

    def _draw(self, context):
        t = context.get_time()
        X_WT_frame = compose_frames(self._X_WB_frame,
                                    self._tool_frame.Eval(context))
        X_WT = transform_from_frame(X_WT_frame)
        self._meshcat.SetTransform(f"{self._prefix}/tool", X_WT, t)
        if self._target.HasValue(context):
            target = self._target.Eval(context)
            self._meshcat.SetProperty(f"{self._prefix}/target", "visible",
                                      True, t)
            self._meshcat.SetTransform(f"{self._prefix}/target",
                                       transform_from_frame(target), t)
            if self._workspace is not None:
                self._meshcat.SetProperty(
                    f"{self._prefix}/target/out_of_reach", "visible",
                    self._workspace.shortfall(target[9:]) > 0, t)
        else:
            self._meshcat.SetProperty(f"{self._prefix}/target", "visible",
                                      False, t)
        self._extend_trail(t, X_WT_frame[9:] / MM_PER_M)
        self._draw_closest_pair(t, context)

    def _draw_closest_pair(self, t, context):
        # Sent only when it changes (shown, colour, an end moved by more
        # than 0.5 mm): a new browser gets the whole scene, and a line
        # redrawn at every publish would crowd the websocket.
        path = f"{self._prefix}/closest_pair"
        shown = self._closest_pair.HasValue(context)
        if shown:
            closest = self._closest_pair.Eval(context)
            shown = closest[0] < self._influence
        drawn_shown, drawn_colour, drawn_ends = self._closest_drawn
        if shown != drawn_shown:
            self._meshcat.SetProperty(path, "visible", bool(shown), t)
        if not shown:
            self._closest_drawn = (False, drawn_colour, drawn_ends)
            return
        ends = closest[1:].reshape(2, 3) / MM_PER_M
        colour = (_HELD_COLOUR if closest[0] <= self._safety + 1.0
                  else _NEAR_COLOUR)
        if colour is not drawn_colour:
            # Browsers draw lines one pixel wide: a rod and two balls.
            for end in ("a", "b"):
                self._meshcat.SetObject(f"{path}/{end}", Sphere(0.015),
                                        colour)
            # Unit length, scaled to the pair's distance.
            self._meshcat.SetObject(f"{path}/rod/bar", Cylinder(0.006, 1.0),
                                    colour)
        if (colour is not drawn_colour or drawn_ends is None
                or np.abs(ends - drawn_ends).max() > 5e-4):
            for end, point in zip("ab", ends):
                self._meshcat.SetTransform(f"{path}/{end}",
                                           RigidTransform(point), t)
            X_WR, length = RodPose(*ends)
            self._meshcat.SetTransform(f"{path}/rod", X_WR, t)
            self._meshcat.SetProperty(f"{path}/rod/bar", "scale",
                                      [1.0, 1.0, length], t)
            drawn_colour, drawn_ends = colour, ends
        self._closest_drawn = (True, drawn_colour, drawn_ends)

    def _extend_trail(self, t, p_WT):
        segment = int((t - self._trail_start) / self._segment_seconds)
        if not self._trail or segment != self._trail[-1][0]:
            previous = self._trail[-1][1][-1:] if self._trail else []
            self._trail.append((segment, list(previous)))
            self._trail = self._trail[-self._segments:]
            for age, (k, points) in enumerate(reversed(self._trail[:-1]), 1):
                self._set_segment(k, points, age)
        self._trail[-1][1].append(p_WT)
        # Slots are reused modulo the segment count: the oldest is redrawn.
        self._set_segment(segment, self._trail[-1][1], 0)

    def _set_segment(self, k, points, age):
        if len(points) < 2:
            return
        alpha = 1.0 - age / self._segments
        self._meshcat.SetLine(f"{self._prefix}/trail/{k % self._segments}",
                              np.array(points).T, line_width=3.0,
                              rgba=Rgba(1.0, 0.55, 0.0, max(alpha, 0.1)))
