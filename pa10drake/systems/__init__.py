"""The specification's components, one Drake system per file."""

from pa10drake.systems.admittance_controller import AdmittanceController
from pa10drake.systems.arm_simulator import ArmSimulator
from pa10drake.systems.collision_guard import CollisionGuard
from pa10drake.systems.coordinate_transform import CoordinateTransform
from pa10drake.systems.display import Pa10Display
from pa10drake.systems.display_markers import Pa10Markers
from pa10drake.systems.elbow_swivel import ElbowSwivel
from pa10drake.systems.force_markers import ForceMarkers
from pa10drake.systems.force_torque_receiver import ForceTorqueReceiver
from pa10drake.systems.forward_kinematics import ForwardKinematics
from pa10drake.systems.gamepad_target import GamepadTarget
from pa10drake.systems.hardware import Pa10Hardware
from pa10drake.systems.hardware_command_sender import Pa10CommandSender
from pa10drake.systems.hardware_status_receiver import Pa10StatusReceiver
from pa10drake.systems.frame_controller import FrameController
from pa10drake.systems.jacobian_inverse import JacobianInverse
from pa10drake.systems.jacobian_transform import JacobianTransform
from pa10drake.systems.joint_integrator import JointIntegrator
from pa10drake.systems.joint_jacobian import JointJacobian
from pa10drake.systems.mixer import Mixer
from pa10drake.systems.move_command import MoveCommand
from pa10drake.systems.pose_sliders import PoseSliders
from pa10drake.systems.posture_task import PostureTask
from pa10drake.systems.press_slide import PressAndSlidePath
from pa10drake.systems.protective_stop import ProtectiveStop
from pa10drake.systems.scripted_pushes import ScriptedPushes
from pa10drake.systems.task_frame import TaskFrameRotation
from pa10drake.systems.velocity_sliders import (
    SPEC_DEFAULT_CHANNEL, VelocitySliders)
from pa10drake.systems.wrench_conditioner import WrenchConditioner
from pa10drake.systems.wrench_sensor import WrenchSensor

__all__ = [
    "AdmittanceController", "ForceMarkers", "ForceTorqueReceiver", "PressAndSlidePath",
    "ProtectiveStop", "ScriptedPushes", "TaskFrameRotation",
    "WrenchConditioner", "WrenchSensor",
    "ArmSimulator", "CollisionGuard", "CoordinateTransform", "ElbowSwivel", "PostureTask", "ForwardKinematics",
    "FrameController", "GamepadTarget", "JacobianInverse", "JacobianTransform",
    "JointIntegrator", "JointJacobian", "Mixer", "MoveCommand", "Pa10Display",
    "Pa10CommandSender", "Pa10Hardware", "Pa10Markers", "Pa10StatusReceiver",
    "PoseSliders", "SPEC_DEFAULT_CHANNEL", "VelocitySliders",
]
