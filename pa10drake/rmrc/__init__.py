"""The specification's computing components and what they compute on:
frm_ctrl, tr_jacob, mixer, jinv, vel_7dof (with the kinematic arm's
integrator), pa10fk, coord_trans, move, j_jacob, the null-space joint tasks
(posture, elbow swivel) and the dynamic arm's scripted pushes. The
specification's other three, pa10disp, slider and pa10vel, stand in the
rooms of their capability (display, teleop, hardware)."""

from pa10drake.rmrc.arm_simulator import ArmSimulator
from pa10drake.rmrc.coordinate_transform import CoordinateTransform
from pa10drake.rmrc.elbow_swivel import ElbowSwivel
from pa10drake.rmrc.forward_kinematics import ForwardKinematics
from pa10drake.rmrc.frame_controller import FrameController
from pa10drake.rmrc.jacobian_inverse import JacobianInverse
from pa10drake.rmrc.jacobian_transform import JacobianTransform
from pa10drake.rmrc.joint_integrator import JointIntegrator
from pa10drake.rmrc.joint_jacobian import JointJacobian
from pa10drake.rmrc.mixer import Mixer
from pa10drake.rmrc.move_command import MoveCommand
from pa10drake.rmrc.posture_task import PostureTask
from pa10drake.rmrc.scripted_pushes import ScriptedPushes

__all__ = [
    "ArmSimulator", "CoordinateTransform", "ElbowSwivel", "ForwardKinematics",
    "FrameController", "JacobianInverse", "JacobianTransform",
    "JointIntegrator", "JointJacobian", "Mixer", "MoveCommand", "PostureTask",
    "ScriptedPushes",
]
