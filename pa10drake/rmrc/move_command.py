"""move: the target hand frame, from com_move or a list of waypoints."""

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from pa10drake.frames import validate_frame

# The target until com_move or waypoints say otherwise (12 values, mm, in
# the frame frm_ctrl's cur_frm is in: the world, in MakeRmrcDiagram): the
# pose of the flange at the zero pose (straight up) of a base at the origin.
HOME_FRAME = np.array([1.0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1327.0])

# The progress state: the current waypoint (-1 when the target is not a
# waypoint: the constructor's frame or a com_move target) and
# the time arrival was first reported (-1 before).
_INDEX, _ARRIVED_AT = 0, 1


def _checked_waypoints(waypoints, what):
    frames = [validate_frame(w, f"{what} waypoint {i}")
              for i, w in enumerate(waypoints)]
    return np.array(frames).reshape(-1, 12)


class MoveCommand(LeafSystem):
    """Outputs the target hand frame; advances through waypoints on arrival.

    .. pydrake_system::

        name: move
        input_ports:
        - state
        output_ports:
        - frame

    ``frame`` (12) is the target last given by ``com_move``, the current
    waypoint, or else the constructor's ``frame`` (HOME_FRAME by default). With waypoints, once ``state`` (frm_ctrl's arrival flag) has
    read 1 for ``dwell_time`` seconds, the next waypoint becomes the target
    (back to the first when ``loop``). ``state`` is sampled by a periodic
    discrete update, so ``frame`` depends on discrete state only, never
    directly on ``state``: the loop move → frm_ctrl → move is well posed.
    """

    def __init__(self, frame=HOME_FRAME, *, waypoints=(), dwell_time=0.0,
                 loop=False, period=1e-3):
        super().__init__()
        self.set_name("move")
        if not (np.isfinite(dwell_time) and dwell_time >= 0):
            raise ValueError(f"move: dwell_time must be >= 0, got "
                             f"{dwell_time}")
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"move: period must be > 0, got {period}")
        self._dwell_time = float(dwell_time)
        self._loop = bool(loop)
        waypoint_array = _checked_waypoints(waypoints, "move")
        progress = np.full(2, -1.0)
        if len(waypoint_array):
            target = waypoint_array[0]
            progress[_INDEX] = 0
        else:
            target = validate_frame(frame, "move frame")
        self._waypoints_index = self.DeclareAbstractParameter(
            AbstractValue.Make(waypoint_array))
        # The target is a state group of its own, so ``frame`` is a state
        # output port: no calculation at all.
        self._target_index = self.DeclareDiscreteState(BasicVector(target))
        self._progress_index = self.DeclareDiscreteState(
            BasicVector(progress))
        self._state = self.DeclareVectorInputPort("state", 1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self._frame = self.DeclareStateOutputPort("frame", self._target_index)

    def com_move(self, context, frame):
        """Makes ``frame`` (12, mm) the target in ``context`` and stops
        following waypoints. A bad frame raises ValueError and the old
        target stays."""
        values = validate_frame(frame, "move.com_move frame")
        progress = context.get_mutable_discrete_state(self._progress_index)
        progress.SetFromVector([-1.0, -1.0])
        context.get_mutable_discrete_state(self._target_index).SetFromVector(
            values)

    def set_waypoints(self, context, waypoints):
        """Replaces the waypoints in ``context`` and targets the first. A bad
        frame raises ValueError and nothing changes."""
        array = _checked_waypoints(waypoints, "move.set_waypoints")
        if not len(array):
            raise ValueError("move.set_waypoints: need at least one waypoint")
        context.get_mutable_abstract_parameter(
            self._waypoints_index).set_value(array)
        progress = context.get_mutable_discrete_state(self._progress_index)
        progress.SetFromVector([0.0, -1.0])
        context.get_mutable_discrete_state(self._target_index).SetFromVector(
            array[0])

    def waypoints(self, context) -> np.ndarray:
        """The waypoints in ``context`` (N x 12)."""
        return context.get_abstract_parameter(
            self._waypoints_index).get_value().copy()

    def waypoint_index(self, context) -> int:
        """The current waypoint, or -1 when the target is not a waypoint."""
        return int(context.get_discrete_state(self._progress_index)
                   .GetAtIndex(_INDEX))

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._progress_index).get_value()
        index = int(x[_INDEX])
        if index < 0:
            return EventStatus.DidNothing()
        arrived = self._state.Eval(context)[0] >= 0.5
        arrived_at = x[_ARRIVED_AT]
        if not arrived and arrived_at < 0:
            return EventStatus.DidNothing()
        t = context.get_time()
        progress = discrete_state.get_mutable_vector(self._progress_index)
        if not arrived:
            progress.SetAtIndex(_ARRIVED_AT, -1.0)
            return EventStatus.Succeeded()
        if arrived_at < 0:
            progress.SetAtIndex(_ARRIVED_AT, t)
            arrived_at = t
        if t - arrived_at < self._dwell_time - 1e-12:
            return EventStatus.Succeeded()
        waypoints = context.get_abstract_parameter(
            self._waypoints_index).get_value()
        following = index + 1
        if following >= len(waypoints):
            if not self._loop or len(waypoints) < 2:
                return EventStatus.Succeeded()
            following = 0
        progress.SetFromVector([following, -1.0])
        discrete_state.get_mutable_vector(self._target_index).SetFromVector(
            waypoints[following])
        return EventStatus.Succeeded()
