"""Teleoperation in the Meshcat page: the specification's velocity sliders
(slider), the pose sliders, the gamepad, and the sliders' reset."""

from pa10drake.teleop.gamepad_target import GamepadTarget
from pa10drake.teleop.pose_sliders import PoseSliders
from pa10drake.teleop.velocity_sliders import VelocitySliders

__all__ = [
    "GamepadTarget", "PoseSliders", "VelocitySliders",
]
