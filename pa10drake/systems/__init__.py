"""Every system of pa10drake, importable from one place: the
specification's components (pa10drake.rmrc, with pa10disp in
pa10drake.display, slider in pa10drake.teleop and pa10vel in
pa10drake.hardware) and each capability's (pa10drake.guard,
pa10drake.force, pa10drake.teleop, pa10drake.display). Each lives in its
room, one system per file; docs/development.md has the picture."""

from pa10drake.display import ForceMarkers, Pa10Display, Pa10Markers
from pa10drake.force import (
    AdmittanceController, ForceTorqueReceiver, PressAndSlidePath,
    ProtectiveStop, TaskFrameRotation, WrenchConditioner, WrenchSensor)
from pa10drake.guard import CollisionGuard
from pa10drake.hardware import (
    Pa10CommandSender, Pa10Hardware, Pa10StatusReceiver)
from pa10drake.rmrc import (
    ArmSimulator, CoordinateTransform, ElbowSwivel, ForwardKinematics,
    FrameController, JacobianInverse, JacobianTransform, JointIntegrator,
    JointJacobian, Mixer, MoveCommand, PostureTask, ScriptedPushes)
from pa10drake.teleop import GamepadTarget, PoseSliders, VelocitySliders
from pa10drake.teleop.velocity_sliders import SPEC_DEFAULT_CHANNEL

__all__ = [
    "AdmittanceController", "ArmSimulator", "CollisionGuard",
    "CoordinateTransform", "ElbowSwivel", "ForceMarkers",
    "ForceTorqueReceiver", "ForwardKinematics", "FrameController",
    "GamepadTarget", "JacobianInverse", "JacobianTransform",
    "JointIntegrator", "JointJacobian", "Mixer", "MoveCommand",
    "Pa10CommandSender", "Pa10Display", "Pa10Hardware", "Pa10Markers",
    "Pa10StatusReceiver", "PoseSliders", "PostureTask", "PressAndSlidePath",
    "ProtectiveStop", "SPEC_DEFAULT_CHANNEL", "ScriptedPushes",
    "TaskFrameRotation", "VelocitySliders", "WrenchConditioner",
    "WrenchSensor",
]
