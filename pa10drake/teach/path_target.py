"""path: the target hand frame moving along a timed path of poses."""

import dataclasses

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.math import RotationMatrix
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from pa10drake.force.admittance_controller import RUNNING, WAITING
from pa10drake.frames import validate_frame
from pa10drake.parameter_table import Parameter, ParameterTable

# A part of a path faster than this share of frm_ctrl's v_m is slowed to it:
# the lead then stays inside frm_ctrl's speed limit.
SPEED_SHARE = 0.9

PARAMETERS = ParameterTable("path", "PT", [
    # frm_ctrl's: the lead is k_pv times the path's velocity
    Parameter("k_pv", "s", 1.0, "> 0"),
    Parameter("k_pr", "mm", 200.0, "> 0"),  # a radian's length
    # the path waits while the hand is further than this from it
    Parameter("follow_mm", "mm", 10.0, "> 0"),
    # each axis' share of that distance (the force loop's axes: 0)
    Parameter("follow_weights", "", (1.0,) * 6, ">= 0", size=6),
    Parameter("follow_in_tool", "", 0.0, "0 world axes, 1 the hand's"),
    # with phase: pressing this long before the path runs
    Parameter("settle_s", "s", 0.0, ">= 0"),
])

# The discrete progress: started (0/1: the first pose reached), the time
# along the path (s), the time pressed (s; with the phase input), advancing
# (0/1: the time ran in the last update).
_STARTED, _TAU, _PRESSED, _ADVANCING = range(4)


def _rotation_vector(R) -> np.ndarray:
    """The rotation vector (rad) of a rotation matrix."""
    turn = RotationMatrix.ProjectToRotationMatrix(R).ToAngleAxis()
    return turn.axis() * turn.angle()


def CombinedLengths(frames, k_pr) -> np.ndarray:
    """Each step's length between consecutive 12-value frames in frm_ctrl's
    measure: sqrt(|Δp|² + (k_pr θ)²), mm."""
    return np.array([
        np.hypot(np.linalg.norm(b[9:] - a[9:]), k_pr * np.linalg.norm(
            _rotation_vector(a[:9].reshape(3, 3).T @ b[:9].reshape(3, 3))))
        for a, b in zip(frames[:-1], frames[1:])], dtype=float)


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


@dataclasses.dataclass(frozen=True)
class TimedPath:
    """Poses (N × 12, world, mm) at times (N, s from 0), with each step's
    start time, duration, start rotation and position, linear velocity
    (mm/s), body-frame rotation vector over the step and angular velocity
    in the world (rad/s), computed once."""
    frames: np.ndarray
    times: np.ndarray
    steps: tuple
    starts: np.ndarray

    @staticmethod
    def Make(frames, times) -> "TimedPath":
        steps = []
        for k in range(len(frames) - 1):
            duration = times[k + 1] - times[k]
            if duration <= 0:
                continue
            R0 = frames[k][:9].reshape(3, 3)
            phi = _rotation_vector(R0.T @ frames[k + 1][:9].reshape(3, 3))
            steps.append((times[k], duration, R0, frames[k][9:],
                          (frames[k + 1][9:] - frames[k][9:]) / duration,
                          phi, R0 @ phi / duration))
        return TimedPath(frames, times, tuple(steps),
                         np.array([step[0] for step in steps]))

    def At(self, tau, lead=0.0) -> np.ndarray:
        """The frame at time ``tau`` along the path, led by ``lead`` (s)
        times its velocity there (12, world, mm)."""
        frame = np.empty(12)
        if not self.steps or tau >= self.times[-1]:
            frame[:] = self.frames[-1 if tau > 0 else 0]
            return frame
        k = max(int(np.searchsorted(self.starts, tau, side="right")) - 1, 0)
        t0, duration, R0, p0, v, phi, omega = self.steps[k]
        s = min(max((tau - t0) / duration, 0.0), 1.0)
        R = _exp(lead * omega) @ R0 @ _exp(s * phi)
        frame[:9] = R.reshape(-1)
        frame[9:] = p0 + v * (s * duration + lead)
        return frame


class PathTarget(LeafSystem):
    """The target frame along a path of poses, each at its time.

    .. pydrake_system::

        name: path
        input_ports:
        - state (optional)
        - cur_frm (optional)
        - phase (optional)
        output_ports:
        - frame

    ``frame`` (12, world, mm) is ``frames[0]`` until ``state`` (frm_ctrl's
    arrival) reads 1 (at once without ``state``); then the path: positions
    interpolated linearly and rotations along the shortest arc between
    consecutive frames, each frame at its time in ``times`` (s, from 0),
    and from the last time on the last frame. While the path runs the
    frame is led by ``k_pv`` times the path's velocity (the position by
    k_pv·v, the rotation by the rotation vector k_pv·ω), so that frm_ctrl,
    whose hand velocity is the error over k_pv, moves the hand at the
    path's velocity on the path instead of k_pv·v behind it.

    The time along the path waits while the hand (``cur_frm``) is more
    than ``follow_mm`` from the path's pose at that time (frm_ctrl's
    measure, each axis weighted by ``follow_weights``, in the world's axes
    or with ``follow_in_tool`` the hand's): held by the collision guard or
    a joint limit, stopped by the driver, the hand finds the path where it
    left it instead of a target far ahead. With ``phase`` (force_ctrl's)
    the frame is the hand's own while the phase is WAITING (the arm holds
    until the force loop runs), and the time runs only once the phase has
    read RUNNING for ``settle_s``, pausing while it reads anything else,
    as the press does. The path is an abstract parameter, the gains
    numeric ones; the progress and the frame are discrete state, updated
    every ``period``.
    """

    def __init__(self, frames, times, *, k_pv=PARAMETERS.default("k_pv"),
                 k_pr=PARAMETERS.default("k_pr"),
                 follow_mm=PARAMETERS.default("follow_mm"),
                 follow_weights=PARAMETERS.default("follow_weights"),
                 follow_frame="world",
                 settle_s=PARAMETERS.default("settle_s"), period=1e-3):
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
        if follow_frame not in ("world", "tool"):
            raise ValueError(f"path: follow_frame must be 'world' or "
                             f"'tool', got {follow_frame!r}")
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"path: period must be > 0, got {period}")
        values = {name: PARAMETERS.check(name, value) for name, value in
                  dict(k_pv=k_pv, k_pr=k_pr, follow_mm=follow_mm,
                       settle_s=settle_s).items()}
        weights = np.asarray(follow_weights, dtype=float).reshape(-1)
        if weights.shape != (6,) or not np.all(np.isfinite(weights)) or \
                np.any(weights < 0):
            raise ValueError(f"path: follow_weights must be 6 numbers >= 0, "
                             f"got {follow_weights}")
        self._period = float(period)
        self._path_index = self.DeclareAbstractParameter(AbstractValue.Make(
            TimedPath.Make(frames, times - times[0])))
        self._params_index = self.DeclareNumericParameter(BasicVector(
            PARAMETERS.vector(follow_weights=weights,
                              follow_in_tool=float(follow_frame == "tool"),
                              **values)))
        self._progress_index = self.DeclareDiscreteState(BasicVector(
            np.zeros(4)))
        # The target is a state group of its own, set with the progress: a
        # state output port, no calculation per step.
        self._frame_index = self.DeclareDiscreteState(BasicVector(
            frames[0]))
        self._state = self.DeclareVectorInputPort("state", 1)
        self._cur_frm = self.DeclareVectorInputPort("cur_frm", 12)
        self._phase = self.DeclareVectorInputPort("phase", 1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._advance)
        self.DeclareStateOutputPort("frame", self._frame_index)

    def path(self, context) -> TimedPath:
        """The path in ``context``: its poses and times."""
        return context.get_abstract_parameter(self._path_index).get_value()

    def progress(self, context) -> float:
        """The time along the path (s; 0 before it starts)."""
        return float(context.get_discrete_state(self._progress_index)
                     .GetAtIndex(_TAU))

    def ProgressText(self, context) -> str:
        """"path pose k/N": the pose the path is heading for."""
        times = self.path(context).times
        started = context.get_discrete_state(self._progress_index) \
            .GetAtIndex(_STARTED)
        k = int(np.searchsorted(times, self.progress(context),
                                side="right")) if started else 0
        return f"path pose {min(k + 1, len(times))}/{len(times)}"

    def _hand_far(self, context, params, reference) -> bool:
        """Whether the hand is further than follow_mm from ``reference``."""
        if not self._cur_frm.HasValue(context):
            return False
        hand = self._cur_frm.Eval(context)
        R_hand = hand[:9].reshape(3, 3)
        error = np.r_[reference[9:] - hand[9:], params["k_pr"] * (
            _rotation_vector(reference[:9].reshape(3, 3) @ R_hand.T))]
        if params["follow_in_tool"]:
            error = np.r_[R_hand.T @ error[:3], R_hand.T @ error[3:]]
        return np.linalg.norm(params["follow_weights"] * error) > \
            params["follow_mm"]

    def _advance(self, context, discrete_state):
        progress = discrete_state.get_mutable_value(self._progress_index)
        frame = discrete_state.get_mutable_value(self._frame_index)
        params = PARAMETERS.read(context.get_numeric_parameter(
            self._params_index).get_value())
        path = self.path(context)
        pressing = True
        if self._phase.HasValue(context):
            phase = self._phase.Eval(context)[0]
            if phase == WAITING and not progress[_STARTED] and \
                    self._cur_frm.HasValue(context):
                frame[:] = self._cur_frm.Eval(context)  # the arm holds
                return EventStatus.Succeeded()
            if phase == RUNNING:
                progress[_PRESSED] += self._period
            pressing = phase == RUNNING and \
                progress[_PRESSED] >= params["settle_s"]
        if not progress[_STARTED]:
            progress[_STARTED] = float(not self._state.HasValue(context) or
                                       self._state.Eval(context)[0] >= 0.5)
        tau = progress[_TAU]
        advancing = bool(progress[_STARTED]) and pressing and \
            tau < path.times[-1] and not self._hand_far(
                context, params, path.At(tau))
        progress[_ADVANCING] = float(advancing)
        if advancing:
            progress[_TAU] = min(tau + self._period, path.times[-1])
        frame[:] = path.At(progress[_TAU], params["k_pv"] if advancing
                           else 0.0) if progress[_STARTED] else \
            path.frames[0]
        return EventStatus.Succeeded()
