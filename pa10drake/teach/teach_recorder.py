"""teach: the hand's poses recorded while a person moves the arm."""

import copy
import dataclasses

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from pa10drake.frames import IDENTITY_FRAME, validate_frame
from pa10drake.parameter_table import Parameter, ParameterTable

# The hand counts as moving once it is this far (mm) or turned this much
# (deg) from where it rested: the path starts there.
MOTION_MM, MOTION_DEG = 0.5, 0.25
# The hand's speed is averaged over this (s) before its peak is kept: the
# speed a person showed, not the arm's jolt under a sudden push.
SPEED_WINDOW_S = 0.25
# Slower than this (mm/s, frm_ctrl's combined measure) the hand is at rest.
RESTING_MM_S = 1.0

PARAMETERS = ParameterTable("teach", "TR", [
    # a path pose each this far or this much turn (inf: not that measure)
    Parameter("path_every_mm", "mm", np.inf, "> 0"),
    Parameter("path_every_deg", "deg", np.inf, "> 0"),
    Parameter("k_pr", "mm", 200.0, "> 0"),  # frm_ctrl's radian length
    # the tool frame's rotation in the flange (sensor) frame, row-major
    Parameter("tool_rotation", "", tuple(np.eye(3).reshape(-1)), "", size=9),
])


@dataclasses.dataclass(frozen=True)
class TaughtPose:
    """A recorded pose: at time ``t`` (s), the tool frame (12, world, mm),
    the joint angles (7, rad) and the external force on the tool (3, world,
    N; None without the wrist sensor): on the path its mean since the
    path's previous pose, else the reading then. ``asked``: a pose asked
    for (RecordPose), not one of the path's own."""
    t: float
    frame: np.ndarray
    th: np.ndarray
    force: np.ndarray | None
    asked: bool = False


def _turn_deg(a, b) -> float:
    """The angle (deg) between the rotations of frames ``a`` and ``b``."""
    R = a[:9].reshape(3, 3).T @ b[:9].reshape(3, 3)
    return float(np.rad2deg(np.arccos(np.clip((np.trace(R) - 1) / 2,
                                              -1.0, 1.0))))


class TeachRecord:
    """What a teaching run recorded (TeachRecorder's abstract state): the
    poses asked for, the path, the hand's peak speed. Its poses are never
    changed once made, so a copy shares them."""

    def __init__(self):
        self.poses = []  # TaughtPose, asked for
        self.path = []  # TaughtPose, every so far
        self.rest = None  # where the hand rested before its first motion
        self.previous = None  # the last update's
        self.last_moving = None  # the last update's while the hand moved
        self.moving = False  # in the last update
        self.recent = ()  # the tool point's travel (mm) in the window
        self.peak_speed = 0.0  # mm/s, the tool point's
        self.force_sum = np.zeros(3)  # N·s since the last path pose
        self.force_time = 0.0  # s

    def __deepcopy__(self, memo):
        twin = copy.copy(self)
        twin.poses = list(self.poses)
        twin.path = list(self.path)
        return twin


class TeachRecorder(LeafSystem):
    """Records the hand's poses: those asked for, and a path.

    .. pydrake_system::

        name: teach
        input_ports:
        - frame
        - th
        - wrench (optional)

    ``frame`` (12, world, mm; coord_trans's) and ``th`` (7, rad) are the
    hand and the arm; ``wrench`` (6, the sensor frame; ft_cond's) the
    external wrench on the tool, kept as a force in the world with each
    pose (``tool``, the tool frame in the flange frame, turns it). Every
    ``period`` an update records, with ``path_every_mm`` or
    ``path_every_deg`` (None: not that measure), a path pose each time the
    hand has travelled that far or turned that much since the last, and
    where it comes to rest and moves off again, from the pose it rested at
    before it first moved; and the peak of the tool point's speed,
    averaged over 0.25 s. The hand rests while it moves slower than
    1 mm/s in frm_ctrl's measure, sqrt(v² + (k_pr ω)²).
    ``RecordPose`` records the hand's pose now, ``DropLastPose`` forgets
    the last; ``Finish`` ends the path where the hand last moved. All of it
    is the TeachRecord in the context's abstract state.
    """

    def __init__(self, *, path_every_mm=None, path_every_deg=None,
                 tool=IDENTITY_FRAME, k_pr=200.0, period=0.01):
        super().__init__()
        self.set_name("teach")
        for name, value in (("path_every_mm", path_every_mm),
                            ("path_every_deg", path_every_deg)):
            if value is not None and not (np.isfinite(value) and value > 0):
                raise ValueError(f"teach: {name} must be > 0 (or null), got "
                                 f"{value}")
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"teach: period must be > 0, got {period}")
        self._records_path = path_every_mm is not None or \
            path_every_deg is not None
        self._period = float(period)
        self._params_index = self.DeclareNumericParameter(BasicVector(
            PARAMETERS.vector(
                path_every_mm=np.inf if path_every_mm is None
                else path_every_mm,
                path_every_deg=np.inf if path_every_deg is None
                else path_every_deg,
                k_pr=PARAMETERS.check("k_pr", k_pr),
                tool_rotation=validate_frame(tool, "teach: tool")[:9])))
        self._frame = self.DeclareVectorInputPort("frame", 12)
        self._th = self.DeclareVectorInputPort("th", 7)
        self._wrench = self.DeclareVectorInputPort("wrench", 6)
        self._record_index = self.DeclareAbstractState(
            AbstractValue.Make(TeachRecord()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)

    def records_path(self) -> bool:
        """Whether a path is recorded (path_every_mm or path_every_deg)."""
        return self._records_path

    def record(self, context) -> TeachRecord:
        """The record in ``context`` (not to be changed)."""
        return context.get_abstract_state(self._record_index).get_value()

    def _mutable_record(self, context) -> TeachRecord:
        return context.get_mutable_abstract_state(
            self._record_index).get_mutable_value()

    def _params(self, context) -> dict:
        return PARAMETERS.read(context.get_numeric_parameter(
            self._params_index).get_value())

    def _now(self, context) -> TaughtPose:
        frame = self._frame.Eval(context).copy()
        force = None
        if self._wrench.HasValue(context):
            R_FT = self._params(context)["tool_rotation"].reshape(3, 3)
            R_WF = frame[:9].reshape(3, 3) @ R_FT.T
            force = R_WF @ self._wrench.Eval(context)[:3]
        return TaughtPose(context.get_time(), frame,
                          self._th.Eval(context).copy(), force)

    def RecordPose(self, context) -> tuple[int, TaughtPose]:
        """Records the hand's pose now (also on the path, once it moves);
        returns its number (from 1) and the pose."""
        record = self._mutable_record(context)
        pose = dataclasses.replace(self._now(context), asked=True)
        record.poses.append(pose)
        if record.path and pose.t > record.path[-1].t:
            record.path.append(self._with_mean_force(record, pose))
        return len(record.poses), pose

    def DropLastPose(self, context) -> tuple[int, TaughtPose] | None:
        """Forgets the last pose asked for; its number and the pose, or
        None when there is none."""
        record = self._mutable_record(context)
        if not record.poses:
            return None
        pose = record.poses.pop()
        record.path = [p for p in record.path
                       if not (p.asked and p.t == pose.t)]
        return len(record.poses) + 1, pose

    def Finish(self, context) -> TeachRecord:
        """Ends the path at the pose the hand last moved to (if it moved)
        and returns the record."""
        record = self._mutable_record(context)
        end = record.last_moving
        if record.path and end is not None and end.t > record.path[-1].t:
            last = record.path[-1]
            if np.linalg.norm(end.frame[9:] - last.frame[9:]) > 0.05 or \
                    _turn_deg(last.frame, end.frame) > 0.05:
                record.path.append(self._with_mean_force(record, end))
        return record

    def _update(self, context, state):
        record = state.get_mutable_abstract_state(
            self._record_index).get_mutable_value()
        params = self._params(context)
        now = self._now(context)
        previous = record.previous
        record.previous = now
        if previous is None:
            record.rest = now
            return EventStatus.Succeeded()
        travel = np.hypot(
            np.linalg.norm(now.frame[9:] - previous.frame[9:]),
            params["k_pr"] * np.deg2rad(_turn_deg(previous.frame, now.frame)))
        speed = travel / self._period
        # The peak of the tool point's speed: the dynamic arm's tool wobbles
        # in turn under a push, which frm_ctrl's measure would count.
        window = max(int(round(SPEED_WINDOW_S / self._period)), 1)
        record.recent = (record.recent + (np.linalg.norm(
            now.frame[9:] - previous.frame[9:]),))[-window:]
        if len(record.recent) == window:
            record.peak_speed = max(record.peak_speed, sum(record.recent) /
                                    (window * self._period))
        was_moving, record.moving = record.moving, speed > RESTING_MM_S
        if record.moving:
            record.last_moving = now
        if not self._records_path:
            return EventStatus.Succeeded()
        if not record.path:
            rest = record.rest
            if np.linalg.norm(now.frame[9:] - rest.frame[9:]) > MOTION_MM or \
                    _turn_deg(rest.frame, now.frame) > MOTION_DEG:
                # The path starts where the hand rested, the moment before.
                record.path = [dataclasses.replace(rest, t=previous.t), now]
            return EventStatus.Succeeded()
        if now.force is not None:
            record.force_sum = record.force_sum + now.force * self._period
            record.force_time += self._period
        last = record.path[-1]
        if record.moving != was_moving and previous.t > last.t:
            # Where the hand came to rest, and where it moved off again: a
            # pause is a pause in the replay.
            record.path.append(self._with_mean_force(record, previous))
        elif np.linalg.norm(now.frame[9:] - last.frame[9:]) >= \
                params["path_every_mm"] or \
                _turn_deg(last.frame, now.frame) >= params["path_every_deg"]:
            record.path.append(self._with_mean_force(record, now))
        return EventStatus.Succeeded()

    @staticmethod
    def _with_mean_force(record, pose) -> TaughtPose:
        """``pose`` with the mean force since the path's previous pose (and
        the sum started again)."""
        if record.force_time > 0:
            pose = dataclasses.replace(
                pose, force=record.force_sum / record.force_time)
        record.force_sum = np.zeros(3)
        record.force_time = 0.0
        return pose
