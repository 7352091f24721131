"""pose_slider: the target hand frame from Meshcat sliders (pose teleop)."""

import numpy as np

from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.framework import BasicVector, EventStatus

from pa10drake.frames import frame_from_rotation_position, validate_frame
from pa10drake.systems.reset_sliders import ResetSliders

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
    target for frm_ctrl, read from the sliders at every evaluation. The
    sliders start at ``frame`` (e.g. the hand's pose at the start) rounded
    to their steps of 0.25 mm and 0.25°, so the arm settles by at most half
    that before a slider moves. Positions range over ``ranges_mm`` (three
    (low, high) pairs, e.g. the reachable workspace above the table;
    default ``reach_mm`` either side of the start), angles over ±180°.

    "home" puts every slider back at the start pose. "stop (hold here)"
    holds the hand where it is: from the click ``frame`` is the hand's
    current frame ``cur_frm`` (the world frame, mm), and the sliders move
    there. "pose fine / coarse" swaps the sliders for fine ones, ±40 mm and
    ±8° about their values in 1/16 steps (under 1 mm and 0.2° per pixel),
    and back. Between a click and the next poll the output already reads
    the new target.
    """

    def __init__(self, meshcat, frame, *, reach_mm=800.0, ranges_mm=None,
                 poll_period=0.05):
        frame = validate_frame(frame, "pose_slider frame")
        if not (np.isfinite(reach_mm) and reach_mm > 0):
            raise ValueError(f"pose_slider: reach_mm must be > 0, got "
                             f"{reach_mm}")
        rpy = RollPitchYaw(RotationMatrix(frame[:9].reshape(3, 3))).vector()
        home = np.round(np.r_[frame[9:], np.rad2deg(rpy)] / STEP) * STEP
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
        self._home = home
        self._home_frame = _frame_of(home)
        meshcat.AddButton(STOP_BUTTON)
        meshcat.AddButton(FINE_BUTTON)
        # [fine (0/1), stop clicks seen, fine clicks seen].
        self._state_index = self.DeclareDiscreteState(
            BasicVector(np.zeros(3)))
        self.DeclarePeriodicDiscreteUpdateEvent(poll_period, 0.0,
                                                self._poll_buttons)
        self._cur_frm = self.DeclareVectorInputPort("cur_frm", 12)
        self._frame = self.DeclareVectorOutputPort(
            "frame", 12, self._calc_frame,
            prerequisites_of_calc={self.time_ticket(), self.xd_ticket(),
                                   self._cur_frm.ticket()})

    def is_fine(self, context) -> bool:
        return bool(self._state(context)[0] > 0.5)

    def ranges(self):
        """The coarse sliders' (label, low, high, step)."""
        return list(self._coarse)

    def _state(self, context):
        return context.get_discrete_state(self._state_index).get_value()

    def _clicks(self):
        return (self._meshcat.GetButtonClicks(STOP_BUTTON),
                self._meshcat.GetButtonClicks(FINE_BUTTON))

    def _stop_pending(self, context) -> bool:
        return self._clicks()[0] > self._state(context)[1]

    def _hand_values(self, context):
        """The hand's frame as slider values (mm, degrees), or the sliders'
        own values without ``cur_frm``."""
        if not self._cur_frm.HasValue(context):
            return np.asarray(self.slider_values())
        cur = self._cur_frm.Eval(context)
        rpy = RollPitchYaw(RotationMatrix.ProjectToRotationMatrix(
            cur[:9].reshape(3, 3))).vector()
        return np.r_[cur[9:], np.rad2deg(rpy)]

    def _poll_buttons(self, context, discrete_state):
        state = discrete_state.get_mutable_vector(
            self._state_index).get_mutable_value()
        stops, fines = self._clicks()
        if stops <= state[1] and fines <= state[2]:
            return EventStatus.DidNothing()
        values = np.asarray(self.slider_values())
        if stops > state[1]:
            values = self._hand_values(context)
        if fines > state[2]:
            state[0] = 1.0 - state[0]
        self._show(values, fine=state[0] > 0.5)
        state[1], state[2] = stops, fines
        return EventStatus.Succeeded()

    def _show(self, values, *, fine):
        """The sliders (coarse, or fine about ``values``) set to
        ``values``."""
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
            self.replace_sliders(sliders, values if fine else self._home)
        for label, value in zip(self.labels(), values):
            self._meshcat.SetSliderValue(label, value)

    def _poll_button(self, context, discrete_state):
        # home: the coarse sliders back at the start pose.
        if not self.reset_pending(context):
            return EventStatus.DidNothing()
        if self.labels()[0] != LABELS[0]:
            self.replace_sliders(self._coarse, self._home)
            discrete_state.get_mutable_vector(
                self._state_index).SetAtIndex(0, 0.0)
        return super()._poll_button(context, discrete_state)

    def _calc_frame(self, context, output):
        if self.reset_pending(context):
            output.SetFromVector(self._home_frame)
        elif self._stop_pending(context):
            output.SetFromVector(self._cur_frm.Eval(context)
                                 if self._cur_frm.HasValue(context)
                                 else _frame_of(self.slider_values()))
        else:
            output.SetFromVector(_frame_of(self.slider_values()))


def _frame_of(values):
    """The 12-value frame of x y z (mm), roll pitch yaw (degrees)."""
    R = RollPitchYaw(np.deg2rad(values[3:])).ToRotationMatrix()
    return frame_from_rotation_position(R.matrix(), values[:3])
