"""The teleoperation targets and joint task added to a builder from a
scenario's ``!PoseTeleop``, ``!GamepadTeleop`` and ``!JointTeleop``: each
needs the Meshcat page."""

from pa10drake.ports import JointTaskPorts, TargetPorts
from pa10drake.scenario import (
    HARDWARE_MAX_UNCHANGED_S, SIMULATION_MAX_UNCHANGED_S, HardwareArm,
    Scenario, ScenarioField)
from pa10drake.teleop.gamepad_target import GamepadTarget
from pa10drake.teleop.pose_sliders import PoseSliders
from pa10drake.teleop.velocity_sliders import VelocitySliders


def _needs_meshcat(meshcat, option):
    if meshcat is None:
        raise ValueError(f"!{option} needs Meshcat (run without "
                         f"--no-meshcat)")


def AddPoseTeleop(builder, meshcat, start, ranges_mm) -> TargetPorts:
    """The pose sliders in ``meshcat``, starting at ``start`` (the hand's
    start frame, a RigidTransform) within ``ranges_mm`` (x, y, z)."""
    with ScenarioField("target"):
        _needs_meshcat(meshcat, "PoseTeleop")
        sliders = builder.AddSystem(PoseSliders(meshcat, start,
                                                ranges_mm=ranges_mm))
    return TargetPorts(sliders, sliders.GetOutputPort("frame"), None,
                       sliders.GetInputPort("cur_frm"))


def AddGamepadTeleop(builder, config, scenario, meshcat, start
                     ) -> TargetPorts:
    """The gamepad target for ``config`` (a GamepadTeleop), its speeds by
    default frm_ctrl's, starting at ``start``."""
    with ScenarioField("target"):
        _needs_meshcat(meshcat, "GamepadTeleop")
        limits = scenario.frm_ctrl
        pad = builder.AddSystem(GamepadTarget(
            meshcat, start,
            max_speed_mm_s=(limits.v_m if config.max_speed_mm_s is None
                            else config.max_speed_mm_s),
            max_angular_speed=(limits.v_m / limits.k_pr
                               if config.max_angular_speed is None
                               else config.max_angular_speed),
            lookahead=limits.k_pv, deadzone=config.deadzone,
            deadman=config.deadman, control_frame=config.frame,
            max_unchanged_s=MaxUnchangedSeconds(scenario)))
    return TargetPorts(pad, pad.GetOutputPort("frame"), None,
                       pad.GetInputPort("cur_frm"))


def AddJointTeleop(builder, scenario, meshcat) -> JointTaskPorts:
    """The specification's velocity sliders in ``meshcat`` as the joint
    task, homed at the scenario's start angles."""
    with ScenarioField("joint_task"):
        _needs_meshcat(meshcat, "JointTeleop")
        slider = builder.AddSystem(VelocitySliders(
            meshcat, home=scenario.initial_positions()))
    return JointTaskPorts(slider, slider.GetOutputPort("out"),
                          slider.GetInputPort("th"))


def MaxUnchangedSeconds(scenario: Scenario) -> float:
    """How long one unchanged reading of the scenario's gamepad drives (s):
    its max_unchanged_s, by default shorter on the real arm."""
    value = scenario.target.max_unchanged_s
    if value is not None:
        return value
    return (HARDWARE_MAX_UNCHANGED_S if isinstance(scenario.arm, HardwareArm)
            else SIMULATION_MAX_UNCHANGED_S)
