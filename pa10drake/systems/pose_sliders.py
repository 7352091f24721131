"""pose_slider: the target hand frame from Meshcat sliders (pose teleop)."""

import numpy as np

from pydrake.math import RollPitchYaw, RotationMatrix

from pa10drake.frames import frame_from_rotation_position, validate_frame
from pa10drake.systems.reset_sliders import ResetSliders

HOME_BUTTON = "home"
# Slider labels: position in mm, then roll, pitch, yaw in degrees (about
# the fixed x, y, z axes, as in the scenario's poses).
LABELS = ("x (mm)", "y (mm)", "z (mm)", "roll (deg)", "pitch (deg)",
          "yaw (deg)")
# mm or degrees: Meshcat (and the browser) round a slider's value to k ·
# step, exact for a binary fraction: a typed 236.7 shows as 236.75, never
# as 236.70000000000002.
STEP = 0.25


class PoseSliders(ResetSliders):
    """Six Meshcat sliders, x y z and roll pitch yaw, for the target frame.

    .. pydrake_system::

        name: pose_slider
        output_ports:
        - frame

    It stands where ``move`` does in the figure: ``frame`` (12, mm) is the
    target for frm_ctrl, read from the sliders at every evaluation. The
    sliders start at ``frame`` (e.g. the hand's pose at the start) rounded
    to their steps of 0.25 mm and 0.25°, so the arm settles by at most half
    that before a slider moves; positions range ``reach_mm`` either side of
    it, angles over ±180°. The "home" button puts every slider back at the
    start pose; the output reads that pose from the click on.
    """

    def __init__(self, meshcat, frame, *, reach_mm=800.0, poll_period=0.05):
        frame = validate_frame(frame, "pose_slider frame")
        if not (np.isfinite(reach_mm) and reach_mm > 0):
            raise ValueError(f"pose_slider: reach_mm must be > 0, got "
                             f"{reach_mm}")
        rpy = RollPitchYaw(RotationMatrix(frame[:9].reshape(3, 3))).vector()
        home = np.round(np.r_[frame[9:], np.rad2deg(rpy)] / STEP) * STEP
        sliders = [(label, value - reach_mm, value + reach_mm, STEP)
                   if i < 3 else (label, -180.0, 180.0, STEP)
                   for i, (label, value) in enumerate(zip(LABELS, home))]
        super().__init__(meshcat, sliders, home, HOME_BUTTON,
                         poll_period=poll_period)
        self.set_name("pose_slider")
        self._home_frame = _frame_of(home)
        self._frame = self.DeclareVectorOutputPort(
            "frame", 12, self._calc_frame,
            prerequisites_of_calc={self.time_ticket(), self.xd_ticket()})

    def _calc_frame(self, context, output):
        output.SetFromVector(self._home_frame if self.reset_pending(context)
                             else _frame_of(self.slider_values()))


def _frame_of(values):
    """The 12-value frame of x y z (mm), roll pitch yaw (degrees)."""
    R = RollPitchYaw(np.deg2rad(values[3:])).ToRotationMatrix()
    return frame_from_rotation_position(R.matrix(), values[:3])
