"""pose_slider: the target hand frame from Meshcat sliders (pose teleop)."""

import numpy as np

from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.framework import BasicVector, EventStatus

from pa10drake.frames import frame_from_rotation_position, validate_frame
from pa10drake.teleop.reset_sliders import ResetSliders

HOME_BUTTON = "home"
STOP_BUTTON = "stop (hold here)"
FINE_BUTTON = "pose fine / coarse"
# Slider labels: position in mm, then roll, pitch, yaw in degrees (about
# the fixed x, y, z axes, as in the scenario's poses).
LABELS = ("x (mm)", "y (mm)", "z (mm)", "roll (deg)", "pitch (deg)",
          "yaw (deg)")
FINE_LABELS = tuple(label.replace(")", ", fine)") for label in LABELS)
# mm or degrees: Meshcat (and the browser) round a slider's value to k ·
# step, exact for a binary fraction: a typed 236.7 shows as 236.75, never
# as 236.70000000000002.
STEP = 0.25
# Fine sliders: ±40 mm and ±8° about where they start, in 1/16 steps:
# on Meshcat's 92 px bar 0.87 mm and 0.17° per pixel of travel.
FINE_STEP = 1 / 16
FINE_SPAN = (40.0, 40.0, 40.0, 8.0, 8.0, 8.0)


class PoseSliders(ResetSliders):
    """Six Meshcat sliders, x y z and roll pitch yaw, for the target frame.

    .. pydrake_system::

        name: pose_slider
        input_ports:
        - cur_frm (optional)
        output_ports:
        - frame

    It stands where ``move`` does in the figure: ``frame`` (12, mm) is the
    target for frm_ctrl. It holds a pose until a slider moves: the hand
    where it is when the simulation is initialized (``cur_frm`` then: on
    the real arm, the driver's measured pose; ``frame`` without
    ``cur_frm``), exactly, not rounded to the sliders' steps of 0.25 mm and
    0.25°, so an untouched arm does not move at all. The sliders show that
    pose (rounded, and within their ranges); once one reads otherwise,
    ``frame`` is the sliders' pose, read at every evaluation. Positions
    range over ``ranges_mm`` (three (low, high) pairs, e.g. the reachable
    workspace above the table; default ``reach_mm`` either side of the
    start), angles over ±180°.

    "home" goes back to the start pose (held exactly again). "stop (hold
    here)" holds the hand where it is: from the click ``frame`` is the
    hand's current frame ``cur_frm`` (the world frame, mm), held, and the
    sliders move there. "pose fine / coarse" swaps the sliders for fine
    ones, ±40 mm and ±8° about their values in 1/16 steps (under 1 mm and
    0.2° per pixel), and back, keeping a held pose. Between a click and the
    next poll the output already reads the new target. The held pose, the
    start pose and the values the sliders show for each are discrete state.
    """

    def __init__(self, meshcat, frame, *, reach_mm=800.0, ranges_mm=None,
                 poll_period=0.05):
        frame = validate_frame(frame, "pose_slider frame")
        if not (np.isfinite(reach_mm) and reach_mm > 0):
            raise ValueError(f"pose_slider: reach_mm must be > 0, got "
                             f"{reach_mm}")
        home = _slider_values(frame, STEP)
        if ranges_mm is None:
            ranges_mm = [(v - reach_mm, v + reach_mm) for v in home[:3]]
        ranges = np.asarray(ranges_mm, dtype=float)
        if ranges.shape != (3, 2) or not np.all(
                (ranges[:, 0] <= home[:3]) & (home[:3] <= ranges[:, 1])):
            raise ValueError(f"pose_slider: ranges_mm must be three (low, "
                             f"high) pairs around the start {home[:3]}, got "
                             f"{ranges_mm}")
        self._coarse = [(label, *np.round(bounds / STEP) * STEP, STEP)
                        for label, bounds in zip(LABELS[:3], ranges)] + [
                            (label, -180.0, 180.0, STEP)
                            for label in LABELS[3:]]
        super().__init__(meshcat, self._coarse, home, HOME_BUTTON,
                         poll_period=poll_period)
        self.set_name("pose_slider")
        meshcat.AddButton(STOP_BUTTON)
        meshcat.AddButton(FINE_BUTTON)
        initial = np.zeros(_SIZE)
        initial[_HOLD] = initial[_HOME] = frame
        initial[_HOLD_VALUES] = initial[_HOME_VALUES] = home
        self._state_index = self.DeclareDiscreteState(BasicVector(initial))
        self.DeclareInitializationDiscreteUpdateEvent(self._hold_start)
        self.DeclarePeriodicDiscreteUpdateEvent(poll_period, 0.0,
                                                self._poll_buttons)
        self._cur_frm = self.DeclareVectorInputPort("cur_frm", 12)
        self._frame = self.DeclareVectorOutputPort(
            "frame", 12, self._calc_frame,
            prerequisites_of_calc={self.time_ticket(), self.xd_ticket(),
                                   self._cur_frm.ticket()})

    def is_fine(self, context) -> bool:
        return bool(self._state(context)[_FINE] > 0.5)

    def ranges(self):
        """The coarse sliders' (label, low, high, step)."""
        return list(self._coarse)

    def _state(self, context):
        return context.get_discrete_state(self._state_index).get_value()

    def _clicks(self):
        return (self._meshcat.GetButtonClicks(STOP_BUTTON),
                self._meshcat.GetButtonClicks(FINE_BUTTON))

    def _stop_pending(self, context) -> bool:
        return self._clicks()[0] > self._state(context)[_STOPS]

    def _holding(self, state) -> bool:
        """Whether the sliders still show the held pose."""
        return np.array_equal(self.slider_values(), state[_HOLD_VALUES])

    def _hold_start(self, context, discrete_state):
        if not self._cur_frm.HasValue(context):
            return EventStatus.DidNothing()
        state = discrete_state.get_mutable_vector(
            self._state_index).get_mutable_value()
        state[_HOLD] = state[_HOME] = self._cur_frm.Eval(context)
        state[_HOLD_VALUES] = state[_HOME_VALUES] = self._show(
            _slider_values(state[_HOME], STEP), fine=state[_FINE] > 0.5,
            home=None)
        return EventStatus.Succeeded()

    def _poll_buttons(self, context, discrete_state):
        state = discrete_state.get_mutable_vector(
            self._state_index).get_mutable_value()
        stops, fines = self._clicks()
        if stops <= state[_STOPS] and fines <= state[_FINES]:
            return EventStatus.DidNothing()
        holding = self._holding(state)
        values = np.asarray(self.slider_values())
        if stops > state[_STOPS] and self._cur_frm.HasValue(context):
            state[_HOLD] = self._cur_frm.Eval(context)
            values = _slider_values(state[_HOLD])
            holding = True
        if fines > state[_FINES]:
            state[_FINE] = 1.0 - state[_FINE]
        shown = self._show(values, fine=state[_FINE] > 0.5,
                           home=state[_HOME_VALUES])
        if holding:
            state[_HOLD_VALUES] = shown
        state[_STOPS], state[_FINES] = stops, fines
        return EventStatus.Succeeded()

    def _show(self, values, *, fine, home):
        """The sliders (coarse, or fine about ``values``) set to ``values``
        (rounded to their steps, within their ranges); returns what they
        show. New coarse sliders reset to ``home`` (None: ``values``)."""
        if fine:
            step = FINE_STEP
            values = np.round(values / step) * step
            sliders = [(label, v - span, v + span, step)
                       for label, v, span in zip(FINE_LABELS, values,
                                                 FINE_SPAN)]
        else:
            sliders = self._coarse
            values = np.clip(np.round(values / STEP) * STEP,
                             [low for _, low, _, _ in sliders],
                             [high for _, _, high, _ in sliders])
        if fine or self.labels()[0] != LABELS[0]:
            # New ranges; coarse sliders already there just move.
            self.replace_sliders(sliders, values if fine or home is None
                                 else home)
        for label, value in zip(self.labels(), values):
            self._meshcat.SetSliderValue(label, value)
        return np.asarray(self.slider_values())

    def _poll_button(self, context, discrete_state):
        # home: the coarse sliders back at the start pose, held.
        if not self.reset_pending(context):
            return EventStatus.DidNothing()
        state = discrete_state.get_mutable_vector(
            self._state_index).get_mutable_value()
        state[_FINE] = 0.0
        state[_HOLD] = state[_HOME]
        state[_HOLD_VALUES] = self._show(state[_HOME_VALUES], fine=False,
                                         home=state[_HOME_VALUES])
        discrete_state.get_mutable_vector(self._clicks_index).SetAtIndex(
            0, self._meshcat.GetButtonClicks(self._button))
        return EventStatus.Succeeded()

    def _calc_frame(self, context, output):
        state = self._state(context)
        if self.reset_pending(context):
            output.SetFromVector(state[_HOME])
        elif self._stop_pending(context) and self._cur_frm.HasValue(context):
            output.SetFromVector(self._cur_frm.Eval(context))
        elif self._holding(state):
            output.SetFromVector(state[_HOLD])
        else:
            output.SetFromVector(_frame_of(self.slider_values()))


# The discrete state: fine (0/1), stop and fine clicks seen, the held pose
# (12) and what the sliders show for it (6), the start pose (12) and its
# slider values (6).
_FINE, _STOPS, _FINES = range(3)
_HOLD, _HOLD_VALUES = slice(3, 15), slice(15, 21)
_HOME, _HOME_VALUES = slice(21, 33), slice(33, 39)
_SIZE = 39


def _slider_values(frame, step=None):
    """x y z (mm), roll pitch yaw (degrees) of a 12-value frame, rounded
    to ``step`` if given."""
    rpy = RollPitchYaw(RotationMatrix.ProjectToRotationMatrix(
        np.asarray(frame[:9]).reshape(3, 3))).vector()
    values = np.r_[frame[9:], np.rad2deg(rpy)]
    return values if step is None else np.round(values / step) * step


def _frame_of(values):
    """The 12-value frame of x y z (mm), roll pitch yaw (degrees)."""
    R = RollPitchYaw(np.deg2rad(values[3:])).ToRotationMatrix()
    return frame_from_rotation_position(R.matrix(), values[:3])
