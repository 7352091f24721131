"""Builders of the specification's diagrams (figure 2-1, simulation;
figure 2-3, the real arm over LCM).

The builder dispatches on the scenario's option types: each option's adder
adds its system and returns the ports it provides, which AddRmrc wires.
"""

import contextlib
import dataclasses

import numpy as np

from pydrake import geometry
from pydrake.lcm import DrakeLcm
from pydrake.math import RigidTransform
from pydrake.systems.framework import (
    Diagram, DiagramBuilder, InputPort, OutputPort)
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from pa10drake.pa10 import (
    FLANGE_FRAME_NAME, NUM_JOINTS, POSITION_LIMITS, Pa10Model, MakePa10Model)
from pa10drake.scenario import (
    Box, CollisionParams, Cylinder, DynamicArm, ElbowSwing, HardwareArm, JointTeleop,
    JointVelocities, KinematicArm, LoadScenario, Posture, PoseTeleop,
    Scenario, Sphere, Waypoints)
from pa10drake.systems import (
    ArmSimulator, CollisionGuard, CoordinateTransform, ElbowSwivel, ForwardKinematics,
    FrameController, JacobianInverse, JacobianTransform, JointJacobian, Mixer,
    MoveCommand, Pa10Display, Pa10Hardware, PoseSliders, PostureTask,
    VelocitySliders)

# The signals MakeRmrcDiagram(log=True) records, each in a vector logger
# named log_<name>: the arm's angles, the joint velocities it is sent (the
# guard's), jinv's diagnostics, the hand frame (coord_trans), the target
# (move), frm_ctrl's state, and the guard's smallest distance (mm) and
# number of active constraints.
LOGGED_SIGNALS = ("th", "vel", "frame", "target", "state", "diagnostics",
                  "min_distance", "active_constraints")


@contextlib.contextmanager
def _scenario_field(name):
    """Names the scenario field in a ValueError raised by a constructor."""
    try:
        yield
    except ValueError as e:
        message = str(e)  # constructors' messages start with their name
        if not message.startswith(name.split(".")[0]):
            message = f"{name}: {message}"
        raise ValueError(f"scenario: {message}") from None


def _transform(pose, name) -> RigidTransform:
    with _scenario_field(name):
        return pose.transform()


@dataclasses.dataclass
class ArmPorts:
    """What an arm adder provides."""
    system: ArmSimulator | Pa10Hardware
    vel: InputPort  # the joint velocity command
    th: OutputPort  # angles for pa10fk, the tasks and jinv
    display_th: OutputPort  # angles for pa10disp
    # The poses of the model's geometry when the arm steps the model's
    # plant itself (the dynamic arm); else None, posed from display_th.
    geometry_pose: OutputPort | None = None


@dataclasses.dataclass
class JointTaskPorts:
    """What a joint-task adder provides: j_jacob's joint velocities, and
    the task's input for the arm's angles (None if it takes none)."""
    system: object
    vel: OutputPort
    th: InputPort | None


@dataclasses.dataclass
class TargetPorts:
    """What a target adder provides: frm_ctrl's target frame, and move's
    input for frm_ctrl's state (None for sliders, which do not advance)."""
    system: MoveCommand | PoseSliders
    frame: OutputPort
    state: InputPort | None


@dataclasses.dataclass
class RmrcSystems:
    """The systems AddRmrc added, by seed name, and what they share."""
    move: MoveCommand | PoseSliders  # the target: waypoints or sliders
    frm_ctrl: FrameController
    coord_trans: CoordinateTransform
    pa10fk: ForwardKinematics
    tr_jacob: JacobianTransform
    mixer: Mixer
    jinv: JacobianInverse
    j_jacob: JointJacobian
    arm: ArmSimulator | Pa10Hardware
    joint_task: object  # feeds j_jacob: constant, sliders, posture, elbow
    guard: CollisionGuard | None  # None with collision: null
    scene_graph: object  # the model's SceneGraph in the diagram, or None
    arm_ports: ArmPorts
    model: Pa10Model  # the one PA10 model of this arm, shared


def _shape(obstacle, name):
    """The pydrake Shape of a scenario obstacle (m)."""
    config = obstacle.shape
    with _scenario_field(f"{name}.shape"):
        if isinstance(config, Box):
            size = np.asarray(config.size_mm, dtype=float)
            if size.shape != (3,) or not np.all(np.isfinite(size) & (size > 0)):
                raise ValueError(f"size_mm must be 3 lengths > 0, got "
                                 f"{config.size_mm}")
            return geometry.Box(*(size / 1000.0))
        values = ([config.radius_mm] if isinstance(config, Sphere)
                  else [config.radius_mm, config.length_mm])
        if not all(np.isfinite(v) and v > 0 for v in values):
            raise ValueError(f"lengths must be > 0, got {values}")
        if isinstance(config, Sphere):
            return geometry.Sphere(config.radius_mm / 1000.0)
        if isinstance(config, Cylinder):
            return geometry.Cylinder(config.radius_mm / 1000.0,
                                     config.length_mm / 1000.0)
        raise ValueError(f"unknown shape {config!r}")


def ObstacleGeometries(scenario: Scenario) -> list:
    """The scenario's obstacles as (name, pydrake Shape, pose in the
    world), checked, with the field named when one is wrong."""
    obstacles = []
    for i, obstacle in enumerate(scenario.obstacles):
        name = f"obstacles[{i}]"
        if obstacle.name in [other[0] for other in obstacles]:
            raise ValueError(f"scenario: {name}.name: {obstacle.name!r} "
                             f"names another obstacle too")
        obstacles.append((obstacle.name, _shape(obstacle, name),
                          _transform(obstacle.pose, f"{name}.pose")))
    return obstacles


def MakeModel(scenario: Scenario) -> Pa10Model:
    """The scenario's PA10, parsed once: base at base_in_world, the tool's
    collision capsule, the obstacles; discrete and servoed when the arm is
    dynamic (the arm steps this very plant)."""
    X_WB = _transform(scenario.base_in_world, "base_in_world")
    X_FT = _transform(scenario.tool, "tool")
    obstacles = ObstacleGeometries(scenario)
    dynamic = isinstance(scenario.arm, DynamicArm)
    with _scenario_field("time_step"):
        if dynamic and not scenario.time_step > 0:
            raise ValueError(f"must be > 0, got {scenario.time_step}")
        return MakePa10Model(
            base_in_world=X_WB,
            time_step=scenario.time_step if dynamic else 0.0,
            servoed=dynamic, tool=X_FT, obstacles=obstacles)


def StartHandFrame(scenario: Scenario, model: Pa10Model | None = None
                   ) -> RigidTransform:
    """The tool frame in the world at the scenario's start posture, base and
    tool (on ``model``, the scenario's by default)."""
    model = model if model is not None else MakeModel(scenario)
    plant = model.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, scenario.initial_positions())
    X_FT = _transform(scenario.tool, "tool")
    return plant.GetFrameByName(FLANGE_FRAME_NAME).CalcPoseInWorld(
        context) @ X_FT


def _add_arm(builder, config, scenario, model, lcm) -> ArmPorts:
    if isinstance(config, HardwareArm):
        with _scenario_field("arm"):
            arm = builder.AddSystem(Pa10Hardware(
                lcm=lcm if lcm is not None else DrakeLcm(config.lcm),
                command_period=config.command_period,
                wait_timeout=config.wait_timeout))
        th = arm.GetOutputPort("th")
        return ArmPorts(arm, arm.GetInputPort("vel"), th, th)
    if not isinstance(config, (KinematicArm, DynamicArm)):
        raise ValueError(f"scenario: arm: unknown option {config!r}")
    mode = "dynamic" if isinstance(config, DynamicArm) else "kinematic"
    with _scenario_field("initial_joint_angles_deg"):
        arm = builder.AddSystem(ArmSimulator(
            mode=mode, initial_positions=scenario.initial_positions(),
            time_step=scenario.time_step, plant=model.plant))
    return ArmPorts(
        arm, arm.GetInputPort("vel"), arm.GetOutputPort("th2"),
        arm.GetOutputPort("th"), arm.GetOutputPort("geometry_pose")
        if isinstance(config, DynamicArm) else None)


def _add_joint_task(builder, config, scenario, model, meshcat
                    ) -> JointTaskPorts:
    with _scenario_field("joint_task"):
        if isinstance(config, JointVelocities):
            velocity = np.asarray(config.velocity, dtype=float)
            if velocity.shape != (NUM_JOINTS,) or not np.all(
                    np.isfinite(velocity)):
                raise ValueError(f"velocity must be {NUM_JOINTS} finite "
                                 f"numbers (rad/s), got {config.velocity}")
            source = builder.AddNamedSystem(
                "joint_velocity", ConstantVectorSource(velocity))
            return JointTaskPorts(source, source.get_output_port(), None)
        if isinstance(config, JointTeleop):
            if meshcat is None:
                raise ValueError("!JointTeleop needs Meshcat (run without "
                                 "--no-meshcat)")
            slider = builder.AddSystem(VelocitySliders(meshcat))
            return JointTaskPorts(slider, slider.GetOutputPort("out"), None)
        if isinstance(config, Posture):
            task = builder.AddSystem(PostureTask(
                nominal=np.deg2rad(config.nominal_deg), gain=config.gain))
        elif isinstance(config, ElbowSwing):
            task = builder.AddSystem(ElbowSwivel(
                center=ElbowSwivel.SwivelAngle(scenario.initial_positions(),
                                               model.plant),
                amplitude=np.deg2rad(config.amplitude_deg),
                period=config.period, gain=config.gain, plant=model.plant))
        else:
            raise ValueError(f"unknown option {config!r}")
        return JointTaskPorts(task, task.GetOutputPort("vel"),
                              task.GetInputPort("th"))


def _add_target(builder, config, scenario, model, meshcat) -> TargetPorts:
    if isinstance(config, Waypoints):
        poses = [_transform(pose, f"target.poses[{i}]")
                 for i, pose in enumerate(config.poses)]
    with _scenario_field("target"):
        if isinstance(config, PoseTeleop):
            if meshcat is None:
                raise ValueError("!PoseTeleop needs Meshcat (run without "
                                 "--no-meshcat)")
            sliders = builder.AddSystem(PoseSliders(
                meshcat, StartHandFrame(scenario, model)))
            return TargetPorts(sliders, sliders.GetOutputPort("frame"), None)
        if not isinstance(config, Waypoints):
            raise ValueError(f"unknown option {config!r}")
        move = builder.AddSystem(MoveCommand(
            waypoints=poses,
            dwell_time=config.dwell_time, loop=config.loop,
            period=scenario.time_step))
        return TargetPorts(move, move.GetOutputPort("frame"),
                           move.GetInputPort("state"))


def _make_jinv(params, k_pr) -> JacobianInverse:
    # One number for a radian's length: frm_ctrl's k_pr also scales jinv's
    # rows in radians (set_param changes only frm_ctrl's, at run time).
    limits = params.joint_limits
    if limits is None:
        return JacobianInverse(priority=params.priority, length_scale=k_pr)
    margin = np.deg2rad(limits.margin_deg)
    if not (np.isfinite(margin) and 0 <= margin < POSITION_LIMITS.min()):
        raise ValueError(f"joint_limits.margin_deg must be >= 0 and below "
                         f"the smallest limit, got {limits.margin_deg}")
    return JacobianInverse(
        priority=params.priority, length_scale=k_pr,
        position_limits=POSITION_LIMITS - margin,
        limit_time_constant=limits.time_constant)


def AddRmrc(builder: DiagramBuilder, scenario: Scenario, *, meshcat=None,
            lcm=None, prefix: str = "") -> RmrcSystems:
    """Adds the RMRC figure to ``builder`` and wires it:
    move → frm_ctrl ← coord_trans ← pa10fk.frame; frm_ctrl.vel, pa10fk.jacob
    → tr_jacob → mixer.cartesian; joint task → j_jacob → mixer.joint;
    mixer → jinv → arm; the arm's angles → pa10fk (and to the joint task and
    jinv when they take them). The base-in-world frame goes to coord_trans
    and tr_jacob, the tool to pa10fk, targets are in the world frame. One
    PA10 model (MakeModel) serves pa10fk, the dynamic arm and the elbow
    task. ``!JointTeleop`` and ``!PoseTeleop`` need ``meshcat``; a
    ``!HardwareArm`` uses ``lcm`` (a DrakeLcm) if given. ``prefix`` goes
    before every system's name, so several arms can share one builder (e.g.
    "arm1/", "arm2/"). Raises ValueError naming the scenario field a value
    was refused in."""
    model = MakeModel(scenario)
    X_WB = _transform(scenario.base_in_world, "base_in_world")
    X_FT = _transform(scenario.tool, "tool")
    named = _PrefixedBuilder(builder, prefix)
    add = named.AddSystem
    target = _add_target(named, scenario.target, scenario, model, meshcat)
    with _scenario_field("frm_ctrl"):
        frm_ctrl = add(FrameController(
            k_pv=scenario.frm_ctrl.k_pv, v_m=scenario.frm_ctrl.v_m,
            k_pr=scenario.frm_ctrl.k_pr,
            tolerance=scenario.frm_ctrl.tolerance))
    coord_trans = add(CoordinateTransform(trans=X_WB))
    pa10fk = add(ForwardKinematics(model.plant, tool=X_FT))
    tr_jacob = add(JacobianTransform(trans=X_WB))
    with _scenario_field("mixer"):
        mixer = add(Mixer(cartesian_weight=scenario.mixer.cartesian,
                          joint_weight=scenario.mixer.joint))
    with _scenario_field("jinv"):
        jinv = add(_make_jinv(scenario.jinv, scenario.frm_ctrl.k_pr))
    j_jacob = add(JointJacobian())
    arm = _add_arm(named, scenario.arm, scenario, model, lcm)
    joint_task = _add_joint_task(named, scenario.joint_task, scenario, model,
                                 meshcat)

    connect = builder.Connect
    connect(target.frame, frm_ctrl.GetInputPort("ref_frm"))
    if target.state is not None:
        connect(frm_ctrl.GetOutputPort("state"), target.state)
    connect(pa10fk.GetOutputPort("frame"), coord_trans.GetInputPort("in"))
    connect(coord_trans.GetOutputPort("out"), frm_ctrl.GetInputPort("cur_frm"))
    connect(frm_ctrl.GetOutputPort("vel"), tr_jacob.GetInputPort("vel"))
    connect(pa10fk.GetOutputPort("jacob"), tr_jacob.GetInputPort("jacob"))
    connect(tr_jacob.GetOutputPort("y_jacob"), mixer.GetInputPort("cartesian"))
    if joint_task.th is not None:
        connect(arm.th, joint_task.th)
    connect(joint_task.vel, j_jacob.GetInputPort("vel"))
    connect(j_jacob.GetOutputPort("y_jacob"), mixer.GetInputPort("joint"))
    connect(mixer.GetOutputPort("out"), jinv.GetInputPort("y_jacob"))
    if scenario.jinv.joint_limits is not None:
        connect(arm.th, jinv.GetInputPort("th"))
    connect(arm.th, pa10fk.GetInputPort("th"))
    # The SceneGraph is in the diagram when something reads it at run
    # time: the display, the dynamic arm's contacts (the guard reads the
    # model's shapes and filters once, when built).
    scene_graph = None
    if meshcat is not None or arm.geometry_pose is not None:
        scene_graph = _add_geometry(named, model, arm)
    guard = None
    if scenario.collision is None:
        connect(jinv.GetOutputPort("vel"), arm.vel)
    else:
        with _scenario_field("collision"):
            guard = add(CollisionGuard(
                model.plant, model.scene_graph, jinv,
                safety_distance=scenario.collision.safety_distance_mm,
                influence_distance=scenario.collision.influence_distance_mm))
        connect(jinv.GetOutputPort("vel"), guard.GetInputPort("vel"))
        connect(mixer.GetOutputPort("out"), guard.GetInputPort("y_jacob"))
        connect(arm.th, guard.GetInputPort("th"))
        connect(guard.GetOutputPort("vel"), arm.vel)
    return RmrcSystems(
        move=target.system, frm_ctrl=frm_ctrl, coord_trans=coord_trans,
        pa10fk=pa10fk, tr_jacob=tr_jacob, mixer=mixer, jinv=jinv,
        j_jacob=j_jacob, arm=arm.system, joint_task=joint_task.system,
        guard=guard, scene_graph=scene_graph, arm_ports=arm, model=model)


def _add_geometry(builder, model, arm):
    """The model's SceneGraph in the diagram, posed by the dynamic arm's
    plant itself (which gets its contacts from it), else from the arm's
    angles (arm_geometry, on the model's plant outside the diagram)."""
    scene_graph = builder.AddNamedSystem("scene_graph", model.scene_graph)
    geometry_pose = arm.geometry_pose
    if geometry_pose is None:
        to_pose = builder.AddNamedSystem(
            "arm_geometry", MultibodyPositionToGeometryPose(model.plant))
        builder.Connect(arm.display_th, to_pose.get_input_port())
        geometry_pose = to_pose.get_output_port()
    else:
        builder.Connect(scene_graph.get_query_output_port(),
                        arm.system.GetInputPort("geometry_query"))
    builder.Connect(geometry_pose, scene_graph.get_source_pose_port(
        model.plant.get_source_id()))
    return scene_graph


class _PrefixedBuilder:
    """What the option adders see of the builder: AddSystem and
    AddNamedSystem put ``prefix`` before the name."""

    def __init__(self, builder, prefix):
        self._builder = builder
        self._prefix = prefix

    def AddSystem(self, system):
        return self._builder.AddNamedSystem(
            self._prefix + system.get_name(), system)

    def AddNamedSystem(self, name, system):
        return self._builder.AddNamedSystem(self._prefix + name, system)

    def Connect(self, source, destination):
        self._builder.Connect(source, destination)


def _add_display(builder, systems, scenario, meshcat):
    """pa10disp on the diagram's SceneGraph."""
    arm = systems.arm_ports
    collision = scenario.collision or CollisionParams()
    limits = scenario.jinv.joint_limits
    display = builder.AddSystem(Pa10Display(
        meshcat, base_in_world=scenario.base_in_world.transform(),
        tool=scenario.tool.transform(), model=systems.model,
        safety_distance=collision.safety_distance_mm,
        influence_distance=collision.influence_distance_mm,
        held_margin=0.0 if limits is None else np.deg2rad(limits.margin_deg)))
    # The command reaching the arm: the guard's, else jinv's.
    command = systems.guard if systems.guard is not None else systems.jinv
    builder.Connect(command.GetOutputPort("vel"), display.GetInputPort("vel"))
    if isinstance(systems.arm, Pa10Hardware):
        builder.Connect(systems.arm.GetOutputPort("driver_state"),
                        display.GetInputPort("driver_state"))
    builder.Connect(systems.scene_graph.get_query_output_port(),
                    display.GetInputPort("query_object"))
    if systems.guard is not None:
        builder.Connect(systems.guard.GetOutputPort("closest_pair"),
                        display.GetInputPort("closest_pair"))
    builder.Connect(arm.display_th, display.GetInputPort("th"))
    if isinstance(scenario.target, PoseTeleop) or scenario.target.poses:
        builder.Connect(systems.move.GetOutputPort("frame"),
                        display.GetInputPort("target"))


def MakeRmrcDiagram(scenario: Scenario | None = None, meshcat=None, *,
                    log: bool = False, lcm=None) -> Diagram:
    """The specification's figure as a Diagram named "rmrc".

    ``scenario`` defaults to the embedded default tour. With ``meshcat``,
    pa10disp draws the arm (the arm's ``th``) and the target there, on the
    diagram's one PA10 model, whose SceneGraph joins the diagram as
    ``scene_graph`` (posed by ``arm_geometry`` from the angles, or by the
    dynamic arm's plant). With ``log``, vector loggers ``log_<name>``
    record every step the signals LOGGED_SIGNALS names. With a
    ``!HardwareArm`` the arm is pa10vel (``lcm`` is an optional DrakeLcm to
    use); every other subsystem and connection is the same.
    """
    scenario = scenario if scenario is not None else LoadScenario()
    builder = DiagramBuilder()
    systems = AddRmrc(builder, scenario, meshcat=meshcat, lcm=lcm)
    if meshcat is not None:
        _add_display(builder, systems, scenario, meshcat)
    if log:
        signals = {
            "th": systems.arm_ports.display_th,
            "vel": (systems.guard or systems.jinv).GetOutputPort("vel"),
            "frame": systems.coord_trans.GetOutputPort("out"),
            "target": systems.move.GetOutputPort("frame"),
            "state": systems.frm_ctrl.GetOutputPort("state"),
            "diagnostics": systems.jinv.GetOutputPort("diagnostics"),
        }
        if systems.guard is not None:
            signals["min_distance"] = systems.guard.GetOutputPort(
                "min_distance")
            signals["active_constraints"] = systems.guard.GetOutputPort(
                "active")
        for name in filter(signals.__contains__, LOGGED_SIGNALS):
            logger = LogVectorOutput(signals[name], builder,
                                     scenario.time_step)
            logger.set_name(f"log_{name}")
    diagram = builder.Build()
    diagram.set_name("rmrc")
    return diagram
