"""path: the target hand frame moving along a timed path of poses."""

import numpy as np

from pydrake.math import RotationMatrix
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from pa10drake.force.admittance_controller import RUNNING
from pa10drake.frames import validate_frame

# A part of a path faster than this share of frm_ctrl's v_m is slowed to it:
# the lookahead then stays inside frm_ctrl's speed limit.
SPEED_SHARE = 0.9

# The discrete state: started (0/1: the first pose reached), the time along
# the path (s), the time pressed (s; with the phase input), advancing (0/1).
_STARTED, _TAU, _PRESSED, _ADVANCING = range(4)


def CombinedLengths(frames, k_pr) -> np.ndarray:
    """Each step's length between consecutive 12-value frames in frm_ctrl's
    measure: sqrt(|Δp|² + (k_pr θ)²), mm."""
    lengths = []
    for a, b in zip(frames[:-1], frames[1:]):
        R = a[:9].reshape(3, 3).T @ b[:9].reshape(3, 3)
        angle = RotationMatrix.ProjectToRotationMatrix(R).ToAngleAxis().angle()
        lengths.append(np.hypot(np.linalg.norm(b[9:] - a[9:]), k_pr * angle))
    return np.asarray(lengths, dtype=float)


def PathTimes(frames, *, times=None, speed_mm_s=None, k_pr=200.0,
              v_m=200.0) -> np.ndarray:
    """The time (s, from 0) of each frame: ``times`` as given, or at
    ``speed_mm_s`` of frm_ctrl's combined measure; every step at most
    SPEED_SHARE of ``v_m``."""
    lengths = CombinedLengths(frames, k_pr)
    if speed_mm_s is not None:
        steps = lengths / speed_mm_s
    else:
        steps = np.diff(np.asarray(times, dtype=float))
    steps = np.maximum(steps, lengths / (SPEED_SHARE * v_m))
    return np.r_[0.0, np.cumsum(steps)]


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]],
                     [-w[1], w[0], 0.0]])


def _exp(w) -> np.ndarray:
    """The rotation matrix of the rotation vector ``w`` (Rodrigues)."""
    angle = np.linalg.norm(w)
    if angle < 1e-12:
        return np.eye(3) + _skew(w)
    K = _skew(w / angle)
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K


class PathTarget(LeafSystem):
    """The target frame along a path of poses, each at its time.

    .. pydrake_system::

        name: path
        input_ports:
        - state (optional)
        - phase (optional)
        output_ports:
        - frame

    ``frame`` (12, world, mm) is ``frames[0]`` until ``state`` (frm_ctrl's
    arrival) reads 1 (at once without ``state``); then the path: positions
    interpolated linearly and rotations along the shortest arc between
    consecutive frames, each frame at its time in ``times`` (s, from 0),
    and from the last time on the last frame. While moving, the frame is
    led by ``k_pv`` times the path's velocity (the position by k_pv·v, the
    rotation by the rotation vector k_pv·ω), so that frm_ctrl, whose hand
    velocity is the error over k_pv, moves the hand at the path's velocity
    on the path instead of k_pv·v behind it. With ``phase`` (force_ctrl's)
    the time along the path runs only once the phase has read RUNNING for
    ``settle_s`` and pauses while it reads anything else, as the press
    does. The progress and the frame are discrete state, updated every
    ``period``.
    """

    def __init__(self, frames, times, *, k_pv=1.0, settle_s=0.0,
                 period=1e-3):
        super().__init__()
        self.set_name("path")
        frames = np.array([validate_frame(f, f"path: pose {i}")
                           for i, f in enumerate(frames)]).reshape(-1, 12)
        times = np.asarray(times, dtype=float).reshape(-1)
        if len(frames) < 1:
            raise ValueError("path: poses: at least one pose is needed")
        if times.shape != (len(frames),) or not np.all(np.isfinite(times)) \
                or np.any(np.diff(times) < 0):
            raise ValueError(f"path: times must be {len(frames)} finite "
                             f"times, not decreasing, got {times.tolist()}")
        for name, value in (("k_pv", k_pv), ("settle_s", settle_s),
                            ("period", period)):
            if not (np.isfinite(value) and value >= 0) or (
                    name != "settle_s" and value == 0):
                raise ValueError(f"path: {name} must be "
                                 f"{'>= 0' if name == 'settle_s' else '> 0'}"
                                 f", got {value}")
        self._frames = frames
        self._times = times - times[0]
        self._k_pv = float(k_pv)
        self._settle = float(settle_s)
        self._period = float(period)
        self._segments = self._segments_of(frames, self._times)
        self._starts = np.array([segment[0] for segment in self._segments])
        self._state_index = self.DeclareDiscreteState(BasicVector(
            np.zeros(4)))
        # The target is a state group of its own, set with the progress: a
        # state output port, no calculation per step.
        self._frame_index = self.DeclareDiscreteState(BasicVector(
            frames[0]))
        self._state = self.DeclareVectorInputPort("state", 1)
        self._phase = self.DeclareVectorInputPort("phase", 1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._advance)
        self.DeclareStateOutputPort("frame", self._frame_index)

    @staticmethod
    def _segments_of(frames, times):
        """Per step: its start time, duration, start rotation and position,
        linear velocity (mm/s), the body-frame rotation vector over the
        step and the angular velocity in the world (rad/s)."""
        segments = []
        for k in range(len(frames) - 1):
            duration = times[k + 1] - times[k]
            if duration <= 0:
                continue
            R0 = frames[k][:9].reshape(3, 3)
            R1 = frames[k + 1][:9].reshape(3, 3)
            turn = RotationMatrix.ProjectToRotationMatrix(
                R0.T @ R1).ToAngleAxis()
            phi = turn.axis() * turn.angle()
            segments.append((times[k], duration, R0, frames[k][9:],
                             (frames[k + 1][9:] - frames[k][9:]) / duration,
                             phi, R0 @ phi / duration))
        return segments

    def duration(self) -> float:
        """The path's time from its first pose to its last (s)."""
        return float(self._times[-1])

    def frames(self) -> np.ndarray:
        """The path's poses (N × 12, world, mm)."""
        return self._frames.copy()

    def progress(self, context) -> float:
        """The time along the path (s; 0 before it starts)."""
        return float(context.get_discrete_state(self._state_index)
                     .GetAtIndex(_TAU))

    def ProgressText(self, context) -> str:
        """"path pose k/N": the pose the path is heading for."""
        k = int(np.searchsorted(self._times, self.progress(context),
                                side="right"))
        return f"path pose {min(k + 1, len(self._times))}/{len(self._times)}"

    def _advance(self, context, discrete_state):
        x = discrete_state.get_mutable_value(self._state_index)
        if not x[_STARTED]:
            arrived = (not self._state.HasValue(context)
                       or self._state.Eval(context)[0] >= 0.5)
            x[_STARTED] = float(arrived)
        if self._phase.HasValue(context):
            pressing = self._phase.Eval(context)[0] == RUNNING
            if pressing:
                x[_PRESSED] += self._period
            pressing = pressing and x[_PRESSED] >= self._settle
        else:
            pressing = True
        end = self._times[-1]
        x[_ADVANCING] = float(x[_STARTED] and pressing and x[_TAU] < end)
        if x[_ADVANCING]:
            x[_TAU] = min(x[_TAU] + self._period, end)
        self._set_frame(x, discrete_state.get_mutable_value(
            self._frame_index))
        return EventStatus.Succeeded()

    def _set_frame(self, x, frame):
        """The target at the progress ``x`` into ``frame``."""
        if not self._segments or x[_TAU] >= self._times[-1]:
            frame[:] = self._frames[-1 if x[_STARTED] else 0]
            return
        k = max(int(np.searchsorted(self._starts, x[_TAU], side="right"))
                - 1, 0)
        t0, duration, R0, p0, v, phi, omega = self._segments[k]
        s = min(max((x[_TAU] - t0) / duration, 0.0), 1.0)
        R = R0 @ _exp(s * phi)
        p = p0 + v * (s * duration)
        if x[_ADVANCING]:
            R = _exp(self._k_pv * omega) @ R
            p = p + self._k_pv * v
        frame[:9] = R.reshape(-1)
        frame[9:] = p
