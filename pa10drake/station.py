"""Builders of the specification's diagrams (figure 2-1, simulation;
figure 2-3, the real arm over LCM)."""

import dataclasses

import numpy as np

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from pa10drake.frames import compose_frames
from pa10drake.pa10 import POSITION_LIMITS
from pa10drake.scenario import LoadScenario, Scenario, ValidateScenario
from pa10drake.systems import (
    ArmSimulator, CoordinateTransform, ForwardKinematics, FrameController,
    ElbowSwivel, JacobianInverse, JacobianTransform, JointJacobian, Mixer,
    MoveCommand, Pa10Display, Pa10Hardware, PoseSliders, PostureTask,
    VelocitySliders)

# Loggers MakeRmrcDiagram(log=True) adds: name → (system, output port).
LOGGED_SIGNALS = {
    "th": ("vel_7dof", "th"),
    "vel": ("jinv", "vel"),
    "frame": ("coord_trans", "out"),
    "target": ("move", "frame"),
    "state": ("frm_ctrl", "state"),
    "diagnostics": ("jinv", "diagnostics"),
}


@dataclasses.dataclass
class RmrcSystems:
    """The systems AddRmrc added, by seed name."""
    move: MoveCommand | PoseSliders  # the target: waypoints or sliders
    frm_ctrl: FrameController
    coord_trans: CoordinateTransform
    pa10fk: ForwardKinematics
    tr_jacob: JacobianTransform
    mixer: Mixer
    jinv: JacobianInverse
    j_jacob: JointJacobian
    arm: object
    joint_input: object  # feeds j_jacob: constant source, slider, posture, elbow


def MakeArm(scenario: Scenario, *, lcm=None):
    """The arm of the scenario: vel_7dof (kinematic or dynamic) in
    simulation, pa10vel (over LCM, ``lcm`` or the scenario's URL) on the
    hardware path."""
    if scenario.arm.kind == "hardware":
        return Pa10Hardware(lcm_url=scenario.arm.lcm_url, lcm=lcm,
                            command_period=scenario.arm.command_period,
                            wait_timeout=scenario.arm.wait_timeout)
    return ArmSimulator(mode=scenario.arm.kind,
                        initial_positions=scenario.initial_positions(),
                        time_step=scenario.time_step)


def ArmAnglesPort(arm):
    """The arm's port for pa10fk: vel_7dof's th2, pa10vel's th."""
    return arm.GetOutputPort("th2" if arm.HasOutputPort("th2") else "th")


def StartHandFrame(scenario: Scenario) -> np.ndarray:
    """The tool frame in the world (12 values, mm) at the scenario's start
    posture, base and tool."""
    fk = ForwardKinematics(tool=scenario.tool.frame())
    context = fk.CreateDefaultContext()
    fk.GetInputPort("th").FixValue(context, scenario.initial_positions())
    return compose_frames(scenario.base_in_world.frame(),
                          fk.GetOutputPort("frame").Eval(context))


def _make_jinv(params, k_pr) -> JacobianInverse:
    # One number for a radian's length: frm_ctrl's k_pr also scales jinv's
    # rows in radians (set_param changes only frm_ctrl's, at run time).
    if not params.joint_limits:
        return JacobianInverse(priority=params.priority, length_scale=k_pr)
    return JacobianInverse(
        priority=params.priority, length_scale=k_pr,
        position_limits=POSITION_LIMITS - np.deg2rad(params.limit_margin_deg),
        limit_time_constant=params.limit_time_constant)


def AddRmrc(builder: DiagramBuilder, scenario: Scenario, *,
            arm=None, meshcat=None, prefix: str = "") -> RmrcSystems:
    """Adds the RMRC figure to ``builder`` and wires it:
    move → frm_ctrl ← coord_trans ← pa10fk.frame; frm_ctrl.vel, pa10fk.jacob
    → tr_jacob → mixer.cartesian; j_jacob → mixer.joint; mixer → jinv → arm;
    arm.th2 → pa10fk. The base-in-world frame goes to coord_trans and
    tr_jacob, the tool to pa10fk, targets are in the world frame. With
    ``joint_input: sliders`` j_jacob is fed by Meshcat sliders (``slider``),
    with ``target_input: sliders`` the target by pose sliders
    (``pose_slider``, in move's place, starting at the hand's start pose);
    both need ``meshcat``. With ``jinv: {joint_limits: true}`` the arm's
    angles go to jinv too. ``prefix`` goes before every system's name, so
    several arms can share one builder (e.g. "arm1/", "arm2/")."""
    ValidateScenario(scenario)
    if scenario.target_input == "sliders" and meshcat is None:
        raise ValueError("scenario: target_input 'sliders' needs Meshcat "
                         "(run without --no-meshcat)")
    if scenario.joint_input == "sliders":
        if meshcat is None:
            raise ValueError("scenario: joint_input 'sliders' needs Meshcat "
                             "(run without --no-meshcat)")
        joint_source = VelocitySliders(meshcat)
    elif scenario.joint_input == "posture":
        joint_source = PostureTask(
            nominal=np.deg2rad(scenario.posture.nominal_deg),
            gain=scenario.posture.gain)
    elif scenario.joint_input == "elbow":
        joint_source = ElbowSwivel(
            center=ElbowSwivel.SwivelAngle(scenario.initial_positions()),
            amplitude=np.deg2rad(scenario.elbow.amplitude_deg),
            period=scenario.elbow.period, gain=scenario.elbow.gain)
    else:
        joint_source = ConstantVectorSource(
            np.asarray(scenario.joint_velocity, float))
        joint_source.set_name("joint_velocity")
    X_WB = scenario.base_in_world.frame()
    if scenario.target_input == "sliders":
        target_source = PoseSliders(meshcat, StartHandFrame(scenario))
    else:
        target_source = MoveCommand(
            waypoints=[w.frame() for w in scenario.waypoints],
            dwell_time=scenario.dwell_time, loop=scenario.loop_waypoints,
            period=scenario.time_step)
    params = scenario.frm_ctrl
    add = builder.AddSystem
    systems = RmrcSystems(
        move=add(target_source),
        frm_ctrl=add(FrameController(
            k_pv=params.k_pv, v_m=params.v_m, k_pr=params.k_pr,
            tolerance=params.tolerance)),
        coord_trans=add(CoordinateTransform(trans=X_WB)),
        pa10fk=add(ForwardKinematics(tool=scenario.tool.frame())),
        tr_jacob=add(JacobianTransform(trans=X_WB)),
        mixer=add(Mixer(cartesian_weight=scenario.mixer.cartesian,
                        joint_weight=scenario.mixer.joint)),
        jinv=add(_make_jinv(scenario.jinv, scenario.frm_ctrl.k_pr)),
        j_jacob=add(JointJacobian()),
        arm=add(arm if arm is not None else MakeArm(scenario)),
        joint_input=add(joint_source),
    )
    if prefix:
        for field in dataclasses.fields(systems):
            system = getattr(systems, field.name)
            system.set_name(prefix + system.get_name())
    connect = builder.Connect
    s = systems
    connect(s.move.GetOutputPort("frame"), s.frm_ctrl.GetInputPort("ref_frm"))
    connect(s.pa10fk.GetOutputPort("frame"), s.coord_trans.GetInputPort("in"))
    connect(s.coord_trans.GetOutputPort("out"),
            s.frm_ctrl.GetInputPort("cur_frm"))
    if s.move.HasInputPort("state"):  # move advances through waypoints
        connect(s.frm_ctrl.GetOutputPort("state"),
                s.move.GetInputPort("state"))
    connect(s.frm_ctrl.GetOutputPort("vel"), s.tr_jacob.GetInputPort("vel"))
    connect(s.pa10fk.GetOutputPort("jacob"), s.tr_jacob.GetInputPort("jacob"))
    connect(s.tr_jacob.GetOutputPort("y_jacob"),
            s.mixer.GetInputPort("cartesian"))
    if s.joint_input.HasInputPort("th"):  # a task of the arm's posture
        connect(ArmAnglesPort(s.arm), s.joint_input.GetInputPort("th"))
    # Tasks name their joint velocities "vel"; slider and the constant
    # source have one output.
    connect(s.joint_input.GetOutputPort("vel")
            if s.joint_input.HasOutputPort("vel")
            else s.joint_input.get_output_port(0),
            s.j_jacob.GetInputPort("vel"))
    connect(s.j_jacob.GetOutputPort("y_jacob"), s.mixer.GetInputPort("joint"))
    connect(s.mixer.GetOutputPort("out"), s.jinv.GetInputPort("y_jacob"))
    connect(s.jinv.GetOutputPort("vel"), s.arm.GetInputPort("vel"))
    if s.jinv.HasInputPort("th"):  # jinv keeps to the joint limits
        connect(ArmAnglesPort(s.arm), s.jinv.GetInputPort("th"))
    connect(ArmAnglesPort(s.arm), s.pa10fk.GetInputPort("th"))
    return systems


def MakeRmrcDiagram(scenario: Scenario | None = None, meshcat=None, *,
                    log: bool = False, lcm=None) -> Diagram:
    """The specification's figure as a Diagram named "rmrc".

    ``scenario`` defaults to the embedded default tour. With ``meshcat``,
    pa10disp draws the arm (``th``) and the target there. With ``log``, vector
    loggers named ``log_th``, ``log_vel``, ``log_frame``, ``log_target``,
    ``log_state`` and ``log_diagnostics`` (jinv's) record every step (see
    LOGGED_SIGNALS). With a hardware
    scenario the arm is pa10vel (``lcm`` is an optional DrakeLcm to use);
    every other subsystem and connection is the same.
    """
    scenario = scenario if scenario is not None else LoadScenario()
    builder = DiagramBuilder()
    arm = MakeArm(scenario, lcm=lcm)
    systems = AddRmrc(builder, scenario, arm=arm, meshcat=meshcat)
    if meshcat is not None:
        display = builder.AddSystem(Pa10Display(
            meshcat, base_in_world=scenario.base_in_world.frame(),
            tool=scenario.tool.frame()))
        builder.Connect(systems.arm.GetOutputPort("th"),
                        display.GetInputPort("th"))
        if scenario.waypoints or scenario.target_input == "sliders":
            builder.Connect(systems.move.GetOutputPort("frame"),
                            display.GetInputPort("target"))
    if log:
        for name, (system, port) in LOGGED_SIGNALS.items():
            logger = LogVectorOutput(
                getattr(systems, "arm" if system == "vel_7dof" else system)
                .GetOutputPort(port), builder, scenario.time_step)
            logger.set_name(f"log_{name}")
    diagram = builder.Build()
    diagram.set_name("rmrc")
    return diagram
