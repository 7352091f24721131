"""Builders of the specification's diagrams (figure 2-1, simulation;
figure 2-3, the real arm over LCM).

The builder dispatches on the scenario's option types: each option's adder
adds its system and returns the ports it provides, which AddRmrc wires.
"""

import contextlib
import dataclasses

import numpy as np

from drake import lcmt_force_torque
from pydrake import geometry
from pydrake.common import RandomDistribution
from pydrake.lcm import DrakeLcm
from pydrake.math import RigidTransform
from pydrake.systems.framework import (
    Diagram, DiagramBuilder, InputPort, OutputPort)
from pydrake.systems.lcm import LcmSubscriberSystem
from pydrake.systems.primitives import (
    ConstantVectorSource, LogVectorOutput, RandomSource)
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from pa10drake import log_contract
from pa10drake.frames import frame_from_transform
from pa10drake.pa10 import (
    FLANGE_FRAME_NAME, NUM_JOINTS, POSITION_LIMITS, Pa10Model, MakePa10Model)
from pa10drake.scenario import (
    HARDWARE_MAX_UNCHANGED_S, SIMULATION_MAX_UNCHANGED_S, Box,
    CollisionParams, Cylinder, DynamicArm, ElbowSwing, ForceSensor,
    GamepadTeleop, HardwareArm, JointTeleop, JointVelocities, KinematicArm,
    LoadScenario, Posture, PoseTeleop, PressAndSlide, Scenario, Sphere,
    Waypoints)
from pa10drake.systems import (
    AdmittanceController, ArmSimulator, CollisionGuard, CoordinateTransform,
    ElbowSwivel, ForceMarkers, ForceTorqueReceiver, ForwardKinematics,
    FrameController, GamepadTarget, JacobianInverse, JacobianTransform, JointJacobian, Mixer, MoveCommand,
    Pa10Display, Pa10Hardware, PoseSliders, PostureTask, PressAndSlidePath,
    ProtectiveStop, ScriptedPushes, TaskFrameRotation, VelocitySliders,
    WrenchConditioner, WrenchSensor)
from pa10drake.systems.admittance_controller import AXES
from pa10drake.systems.collision_guard import PairWords
from pa10drake.systems.hardware import SharedMessageSerializer
from pa10drake.systems.jacobian_inverse import default_row_scale

# The names of the signals the diagram exports and --log records, in order
# (pa10drake/log_contract.py declares them, by capability).
LOGGED_SIGNALS = log_contract.NAMES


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
    # The model's SceneGraph's query when the arm holds it (the dynamic arm
    # steps the model's plant, its contacts from that SceneGraph); else
    # None, and the SceneGraph joins the diagram posed from display_th.
    query_object: OutputPort | None = None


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
    input for frm_ctrl's state (None for sliders, which do not advance);
    the input for the current hand frame of a target that starts (or holds)
    where the hand is (else None)."""
    system: MoveCommand | PoseSliders | PressAndSlidePath | GamepadTarget
    frame: OutputPort
    state: InputPort | None
    cur_frm: InputPort | None = None


@dataclasses.dataclass
class ForceSystems:
    """The wrist sensor's systems (see AddRmrc): the sensor (ft_sensor in
    simulation, ft_receiver on the real arm), ft_cond, force_stop, and with
    a force task force_ctrl (else None)."""
    sensor: WrenchSensor | ForceTorqueReceiver
    conditioner: WrenchConditioner
    stop: ProtectiveStop
    controller: AdmittanceController | None


@dataclasses.dataclass
class RmrcSystems:
    """The systems AddRmrc added, by seed name, and what they share."""
    # The target: waypoints, sliders, the gamepad or the press-and-slide path.
    move: MoveCommand | PoseSliders | GamepadTarget | PressAndSlidePath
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
    # The model's SceneGraph's query output in the diagram, or None.
    query_object: OutputPort | None
    arm_ports: ArmPorts
    model: Pa10Model  # the one PA10 model of this arm, shared
    force: ForceSystems | None = None  # the wrist sensor, if any
    pushes: ScriptedPushes | None = None

    def command(self) -> OutputPort:
        """The joint velocities the arm is sent: force_stop's, else the
        guard's, else jinv's."""
        last = (self.force.stop if self.force is not None
                else self.guard or self.jinv)
        return last.GetOutputPort("vel")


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
    tool_mass, tool_com = _tool_load(scenario.tool)
    obstacles = ObstacleGeometries(scenario)
    dynamic = isinstance(scenario.arm, DynamicArm)
    with _scenario_field("time_step"):
        if dynamic and not scenario.time_step > 0:
            raise ValueError(f"must be > 0, got {scenario.time_step}")
        return MakePa10Model(
            base_in_world=X_WB,
            time_step=scenario.time_step if dynamic else 0.0,
            servoed=dynamic, tool=X_FT, tool_mass=tool_mass,
            tool_com=tool_com, obstacles=obstacles)


def _tool_load(tool) -> tuple[float, np.ndarray]:
    """The tool's mass (kg) and centre of gravity (m, flange frame); a plain
    Pose is a massless tool."""
    mass = getattr(tool, "mass_kg", 0.0)
    com_mm = getattr(tool, "com_mm", [0.0, 0.0, 0.0])
    with _scenario_field("tool"):
        com = np.asarray(com_mm, dtype=float)
        if not (np.isfinite(mass) and mass >= 0):
            raise ValueError(f"mass_kg must be >= 0, got {mass}")
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise ValueError(f"com_mm must be 3 finite numbers, got "
                             f"{com_mm}")
    return float(mass), com / 1000.0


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


@dataclasses.dataclass
class Workspace:
    """Where the tool point can go (world frame, mm): within ``reach`` of
    the shoulder (S2's axis) and above ``floor`` (the top of the obstacle
    under the base plus the safety distance, else the sphere's bottom)."""
    shoulder: np.ndarray
    reach: float
    floor: float

    def ranges(self) -> list:
        """(low, high) for x, y, z: the box around the reachable part of
        the sphere."""
        low = self.shoulder - self.reach
        high = self.shoulder + self.reach
        low[2] = max(low[2], self.floor)
        return [(float(a), float(b)) for a, b in zip(low, high)]

    def shortfall(self, p_mm) -> float:
        """How far (mm) the point ``p_mm`` lies outside (0 inside)."""
        beyond = np.linalg.norm(np.asarray(p_mm) - self.shoulder) - self.reach
        return float(max(beyond, self.floor - p_mm[2], 0.0))


def ReachableWorkspace(scenario: Scenario, model: Pa10Model | None = None
                       ) -> Workspace:
    """The scenario's Workspace: the stretched arm's tool point from the
    shoulder gives the reach; the obstacles under the base the floor."""
    model = model if model is not None else MakeModel(scenario)
    plant = model.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, np.zeros(NUM_JOINTS))
    shoulder = plant.GetJointByName("S2").frame_on_child().CalcPoseInWorld(
        context).translation() * 1000.0
    X_FT = _transform(scenario.tool, "tool")
    tool = (plant.GetFrameByName(FLANGE_FRAME_NAME).CalcPoseInWorld(context)
            @ X_FT).translation() * 1000.0
    reach = float(np.linalg.norm(tool - shoulder))
    base = np.asarray(scenario.base_in_world.xyz_mm, dtype=float)
    safety = (scenario.collision or CollisionParams()).safety_distance_mm
    floor = shoulder[2] - reach
    for _, shape, X_WO in ObstacleGeometries(scenario):
        half = np.abs(X_WO.rotation().matrix()) @ _half_extents(shape)
        centre = X_WO.translation()
        top = (centre[2] + half[2]) * 1000.0
        under = np.all(np.abs(base[:2] / 1000.0 - centre[:2]) <= half[:2])
        if under and top <= base[2] + 1e-6:
            floor = max(floor, top + safety)
    return Workspace(shoulder, reach, floor)


def _half_extents(shape) -> np.ndarray:
    """Half the axis-aligned box around a Box, Sphere or Cylinder (m)."""
    if isinstance(shape, geometry.Box):
        return np.array([shape.width(), shape.depth(), shape.height()]) / 2
    if isinstance(shape, geometry.Sphere):
        return np.full(3, shape.radius())
    return np.array([shape.radius(), shape.radius(), shape.length() / 2])


def _add_arm(builder, config, scenario, model, lcm, meshcat) -> ArmPorts:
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
    dynamic = isinstance(config, DynamicArm)
    if dynamic and not (np.isfinite(config.mouse_stiffness)
                        and config.mouse_stiffness >= 0):
        raise ValueError(f"scenario: arm: mouse_stiffness must be >= 0, got "
                         f"{config.mouse_stiffness}")
    with _scenario_field("initial_joint_angles_deg"):
        arm = builder.AddSystem(ArmSimulator(
            mode="dynamic" if dynamic else "kinematic",
            initial_positions=scenario.initial_positions(),
            time_step=scenario.time_step, plant=model.plant,
            scene_graph=model.scene_graph if dynamic else None,
            meshcat=meshcat, pushes=bool(scenario.pushes),
            mouse_stiffness=config.mouse_stiffness if dynamic else 0.0))
    return ArmPorts(
        arm, arm.GetInputPort("vel"), arm.GetOutputPort("th2"),
        arm.GetOutputPort("th"),
        arm.GetOutputPort("query_object") if dynamic else None)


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
            slider = builder.AddSystem(VelocitySliders(
                meshcat, home=scenario.initial_positions()))
            return JointTaskPorts(slider, slider.GetOutputPort("out"),
                                  slider.GetInputPort("th"))
        if isinstance(config, Posture):
            # The real arm starts wherever it was left: its posture task
            # holds that posture, so it never moves a still arm.
            task = builder.AddSystem(PostureTask(
                nominal=np.deg2rad(config.nominal_deg), gain=config.gain,
                nominal_from_start=isinstance(scenario.arm, HardwareArm)))
        elif isinstance(config, ElbowSwing):
            task = builder.AddSystem(ElbowSwivel(
                amplitude=np.deg2rad(config.amplitude_deg),
                period=config.period, gain=config.gain, plant=model.plant))
        else:
            raise ValueError(f"unknown option {config!r}")
        return JointTaskPorts(task, task.GetOutputPort("vel"),
                              task.GetInputPort("th"))


def _add_target(builder, config, scenario, model, meshcat) -> TargetPorts:
    task = scenario.force_task
    if isinstance(task, PressAndSlide):
        if not isinstance(config, Waypoints):
            raise ValueError(f"scenario: target: !{type(config).__name__} "
                             f"and force_task: !PressAndSlide both set the "
                             f"hand's target; choose one")
        with _scenario_field("force_task"):
            path = builder.AddSystem(PressAndSlidePath(
                StartHandFrame(scenario, model), slide_mm=task.slide_mm,
                speed_mm_s=task.slide_speed_mm_s, settle_s=task.settle_s,
                period=scenario.time_step))
        return TargetPorts(path, path.GetOutputPort("frame"), None,
                           path.GetInputPort("cur_frm"))
    if isinstance(config, Waypoints):
        poses = [_transform(pose, f"target.poses[{i}]")
                 for i, pose in enumerate(config.poses)]
    with _scenario_field("target"):
        if isinstance(config, PoseTeleop):
            if meshcat is None:
                raise ValueError("!PoseTeleop needs Meshcat (run without "
                                 "--no-meshcat)")
            sliders = builder.AddSystem(PoseSliders(
                meshcat, StartHandFrame(scenario, model),
                ranges_mm=_slider_ranges(scenario, model)))
            return TargetPorts(sliders, sliders.GetOutputPort("frame"), None,
                               sliders.GetInputPort("cur_frm"))
        if isinstance(config, GamepadTeleop):
            if meshcat is None:
                raise ValueError("!GamepadTeleop needs Meshcat (run without "
                                 "--no-meshcat)")
            limits = scenario.frm_ctrl
            pad = builder.AddSystem(GamepadTarget(
                meshcat, StartHandFrame(scenario, model),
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
        if not isinstance(config, Waypoints):
            raise ValueError(f"unknown option {config!r}")
        move = builder.AddSystem(MoveCommand(
            waypoints=poses,
            dwell_time=config.dwell_time, loop=config.loop,
            period=scenario.time_step))
        return TargetPorts(move, move.GetOutputPort("frame"),
                           move.GetInputPort("state"))


def MaxUnchangedSeconds(scenario: Scenario) -> float:
    """How long one unchanged reading of the scenario's gamepad drives (s):
    its max_unchanged_s, by default shorter on the real arm."""
    value = scenario.target.max_unchanged_s
    if value is not None:
        return value
    return (HARDWARE_MAX_UNCHANGED_S if isinstance(scenario.arm, HardwareArm)
            else SIMULATION_MAX_UNCHANGED_S)


def _slider_ranges(scenario, model) -> list:
    """The pose sliders' ranges: the reachable workspace, widened to hold
    the start."""
    start = StartHandFrame(scenario, model).translation() * 1000.0
    return [(min(low, p), max(high, p)) for (low, high), p in zip(
        ReachableWorkspace(scenario, model).ranges(), start)]


def _make_jinv(params, k_pr, *, force=False) -> JacobianInverse:
    # One number for a radian's length: frm_ctrl's k_pr also scales jinv's
    # rows in radians (set_param changes only frm_ctrl's, at run time).
    # With the force loop the mixer stacks two hand sequences (12 rows, the
    # primary ones) before the joint rows.
    layout = {} if not force else dict(
        rows=19, primary_rows=12, row_scale=np.r_[
            default_row_scale(6, k_pr), default_row_scale(13, k_pr)])
    limits = params.joint_limits
    if limits is None:
        return JacobianInverse(priority=params.priority, length_scale=k_pr,
                               **layout)
    margin = np.deg2rad(limits.margin_deg)
    if not (np.isfinite(margin) and 0 <= margin < POSITION_LIMITS.min()):
        raise ValueError(f"joint_limits.margin_deg must be >= 0 and below "
                         f"the smallest limit, got {limits.margin_deg}")
    return JacobianInverse(
        priority=params.priority, length_scale=k_pr,
        position_limits=POSITION_LIMITS - margin,
        limit_time_constant=limits.time_constant, **layout)


def AddRmrc(builder: DiagramBuilder, scenario: Scenario, *, meshcat=None,
            lcm=None, prefix: str = "") -> RmrcSystems:
    """Adds the RMRC figure to ``builder`` and wires it:
    move → frm_ctrl ← coord_trans ← pa10fk.frame; frm_ctrl.vel, pa10fk.jacob
    → tr_jacob → mixer.cartesian; joint task → j_jacob → mixer.joint;
    mixer → jinv → arm; the arm's angles → pa10fk (and to the joint task and
    jinv when they take them). The base-in-world frame goes to coord_trans
    and tr_jacob, the tool to pa10fk, targets are in the world frame. One
    PA10 model (MakeModel) serves pa10fk, the dynamic arm and the elbow
    task. ``!JointTeleop``, ``!PoseTeleop`` and ``!GamepadTeleop`` need
    ``meshcat``; a
    ``!HardwareArm`` uses ``lcm`` (a DrakeLcm) if given. ``prefix`` goes
    before every system's name, so several arms can share one builder (e.g.
    "arm1/", "arm2/"). Raises ValueError naming the scenario field a value
    was refused in."""
    model = MakeModel(scenario)
    X_WB = _transform(scenario.base_in_world, "base_in_world")
    X_FT = _transform(scenario.tool, "tool")
    task = scenario.force_task
    sensor = scenario.force_sensor
    if sensor is None and task is not None:
        sensor = ForceSensor()
    if sensor is not None and isinstance(scenario.arm, KinematicArm):
        raise ValueError("scenario: force_sensor: the kinematic arm feels "
                         "nothing; use arm: !DynamicArm {} (or the real "
                         "arm, !HardwareArm)")
    if scenario.pushes and not isinstance(scenario.arm, DynamicArm):
        raise ValueError("scenario: pushes: scripted pushes act on the "
                         "dynamic arm's plant; use arm: !DynamicArm {}")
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
    force_axes = None if task is None else ForceAxes(task)
    with _scenario_field("mixer"):
        cartesian = scenario.mixer.cartesian
        values = np.asarray(cartesian, dtype=float).reshape(-1)
        if force_axes is not None and values.size in (1, 6):
            # The axes the force loop drives leave the trajectory.
            cartesian = values * (1.0 - force_axes)
        mixer = add(Mixer(cartesian_weight=cartesian,
                          joint_weight=scenario.mixer.joint,
                          force_weight=force_axes))
    with _scenario_field("jinv"):
        jinv = add(_make_jinv(scenario.jinv, scenario.frm_ctrl.k_pr,
                              force=task is not None))
    j_jacob = add(JointJacobian())
    arm = _add_arm(named, scenario.arm, scenario, model, lcm, meshcat)
    joint_task = _add_joint_task(named, scenario.joint_task, scenario, model,
                                 meshcat)

    connect = builder.Connect
    connect(target.frame, frm_ctrl.GetInputPort("ref_frm"))
    if target.state is not None:
        connect(frm_ctrl.GetOutputPort("state"), target.state)
    connect(pa10fk.GetOutputPort("frame"), coord_trans.GetInputPort("in"))
    connect(coord_trans.GetOutputPort("out"), frm_ctrl.GetInputPort("cur_frm"))
    if target.cur_frm is not None:
        connect(coord_trans.GetOutputPort("out"), target.cur_frm)
    connect(frm_ctrl.GetOutputPort("vel"), tr_jacob.GetInputPort("vel"))
    connect(pa10fk.GetOutputPort("jacob"), tr_jacob.GetInputPort("jacob"))
    cartesian_rows = tr_jacob.GetOutputPort("y_jacob")
    if task is not None and task.frame == "tool":
        cartesian_rows = _in_tool_frame(named, "task_frame", cartesian_rows,
                                        coord_trans)
    connect(cartesian_rows, mixer.GetInputPort("cartesian"))
    if joint_task.th is not None:
        connect(arm.th, joint_task.th)
    connect(joint_task.vel, j_jacob.GetInputPort("vel"))
    connect(j_jacob.GetOutputPort("y_jacob"), mixer.GetInputPort("joint"))
    connect(mixer.GetOutputPort("out"), jinv.GetInputPort("y_jacob"))
    if scenario.jinv.joint_limits is not None:
        connect(arm.th, jinv.GetInputPort("th"))
    connect(arm.th, pa10fk.GetInputPort("th"))
    # The SceneGraph is in the diagram when something reads it at run
    # time: the dynamic arm's contacts (the arm holds it), the display (the
    # guard reads the model's shapes and filters once, when built).
    query_object = arm.query_object
    if meshcat is not None and query_object is None:
        query_object = _add_geometry(named, model, arm)
    guard = None
    command = jinv.GetOutputPort("vel")
    if scenario.collision is not None:
        touchable = [f"obstacle/{obstacle.name}"
                     for obstacle in scenario.obstacles if obstacle.touch]
        with _scenario_field("collision"):
            guard = add(CollisionGuard(
                model.plant, model.scene_graph, jinv,
                safety_distance=scenario.collision.safety_distance_mm,
                influence_distance=scenario.collision.influence_distance_mm,
                touchable=touchable))
        if not isinstance(scenario.arm, HardwareArm):
            _check_start_clearance(guard, scenario)
        connect(command, guard.GetInputPort("vel"))
        connect(mixer.GetOutputPort("out"), guard.GetInputPort("y_jacob"))
        connect(arm.th, guard.GetInputPort("th"))
        command = guard.GetOutputPort("vel")
    force = None
    if sensor is not None:
        force = _add_force_loop(named, scenario, sensor, model, arm,
                                coord_trans, pa10fk, mixer, X_WB, X_FT, lcm,
                                meshcat)
        connect(command, force.stop.GetInputPort("vel"))
        command = force.stop.GetOutputPort("vel")
        if isinstance(task, PressAndSlide):
            connect(force.controller.GetOutputPort("phase"),
                    target.system.GetInputPort("phase"))
    connect(command, arm.vel)
    pushes = None
    if scenario.pushes:
        with _scenario_field("pushes"):
            pushes = add(ScriptedPushes(
                model.plant, [(push.t0_s, push.duration_s, push.force_n,
                               push.torque_nm) for push in scenario.pushes],
                p_BQ=X_FT.translation()))
        connect(pushes.GetOutputPort("applied_spatial_force"),
                arm.system.GetInputPort("applied_spatial_force"))
    return RmrcSystems(
        move=target.system, frm_ctrl=frm_ctrl, coord_trans=coord_trans,
        pa10fk=pa10fk, tr_jacob=tr_jacob, mixer=mixer, jinv=jinv,
        j_jacob=j_jacob, arm=arm.system, joint_task=joint_task.system,
        guard=guard, query_object=query_object, arm_ports=arm, model=model,
        force=force, pushes=pushes)


def _check_start_clearance(guard, scenario):
    """A simulation starts where the scenario says: refused when a checked
    pair starts inside the safety distance (the guard would spend the run
    pushing it out), unless the scenario allows it. The real arm starts
    where it is; the guard recovers from there."""
    if scenario.collision.allow_unsafe_start:
        return
    pairs = guard.pairs_within_safety(scenario.initial_positions())
    if not pairs:
        return
    safety = guard.safety_distance()
    more = (f" (and {len(pairs) - 1} more pair{'s' * (len(pairs) > 2)})"
            if len(pairs) > 1 else "")
    raise ValueError(
        f"scenario: initial_joint_angles_deg: "
        f"{PairWords(*pairs[0])} (safety {safety:g} mm){more}; start "
        f"elsewhere, move the "
        f"obstacle, or set collision: {{allow_unsafe_start: true}} to start "
        f"there on purpose (the guard then pushes the arm out first)")


def ForceAxes(task) -> np.ndarray:
    """The mixer's weights of the force rows (the axes of the control frame
    the force loop drives)."""
    with _scenario_field("force_task"):
        if isinstance(task, PressAndSlide):
            axis = task.axis.lstrip("+-")
            if axis not in AXES or len(task.axis) > 2:
                raise ValueError(f"axis must be one of x y z -x -y -z, got "
                                 f"{task.axis!r}")
            axes = np.zeros(6)
            axes[AXES[axis]] = 1.0
            return axes
        axes = np.asarray(task.axes, dtype=float)
        if axes.shape != (6,) or not np.all((axes >= 0) & (axes <= 1)):
            raise ValueError(f"axes must be 6 weights in [0, 1], got "
                             f"{task.axes}")
        return axes


def _in_tool_frame(builder, name, rows, coord_trans):
    """A hand sequence turned into the tool frame's axes."""
    rotation = builder.AddNamedSystem(name, TaskFrameRotation())
    builder.Connect(rows, rotation.GetInputPort("y_jacob"))
    builder.Connect(coord_trans.GetOutputPort("out"),
                    rotation.GetInputPort("frame"))
    return rotation.GetOutputPort("y_jacob")


def _admittance(task, X_FT, period) -> AdmittanceController:
    """force_ctrl for the scenario's force task."""
    tool = frame_from_transform(X_FT)
    if isinstance(task, PressAndSlide):
        if not (np.isfinite(task.force_n) and task.force_n > 0):
            raise ValueError(f"force_n must be > 0, got {task.force_n}")
        axis = AXES[task.axis.lstrip("+-")]
        sign = -1.0 if task.axis.startswith("-") else 1.0
        # The surface pushes back on the tool against the pressing axis.
        reference = np.zeros(6)
        reference[axis] = -sign * task.force_n
        mass = np.full(6, task.mass)
        damping = np.full(6, task.damping)
        return AdmittanceController(
            control_frame=task.frame, tool=tool, mass=mass, damping=damping,
            wrench_ref=reference, max_speed_mm_s=task.max_speed_mm_s,
            max_acceleration_mm_s2=task.max_acceleration_mm_s2,
            approach_axis=task.axis,
            approach_speed=task.approach_speed_mm_s,
            contact_n=task.contact_n, max_approach_mm=task.max_approach_mm,
            retract_mm=task.retract_mm, period=period)
    return AdmittanceController(
        control_frame=task.frame, tool=tool, mass=task.mass,
        damping=task.damping, stiffness=task.stiffness,
        damping_ratio=task.damping_ratio,
        max_speed_mm_s=task.max_speed_mm_s,
        max_angular_speed=task.max_angular_speed,
        max_acceleration_mm_s2=task.max_acceleration_mm_s2,
        max_angular_acceleration=task.max_angular_acceleration,
        period=period)


def _add_force_loop(builder, scenario, sensor, model, arm, coord_trans,
                    pa10fk, mixer, X_WB, X_FT, lcm, meshcat) -> ForceSystems:
    """The wrist sensor (the dynamic arm's weld, or LCM from the sensor
    process on the real arm), ft_cond, force_stop, and with a force task
    force_ctrl → force_jacob (→ force_frame) → mixer.force."""
    connect = builder.Connect
    period = scenario.time_step
    with _scenario_field("force_sensor"):
        if isinstance(scenario.arm, HardwareArm):
            # Decoded once, copied by sharing (not deepcopy) at every step.
            subscriber = builder.AddNamedSystem(
                "ft_subscriber", LcmSubscriberSystem(
                    sensor.lcm_channel,
                    SharedMessageSerializer(lcmt_force_torque),
                    arm.system.lcm()))
            source = builder.AddSystem(ForceTorqueReceiver(
                poll_period=period))
            connect(subscriber.get_output_port(),
                    source.GetInputPort("lcmt_force_torque"))
        else:
            source = builder.AddSystem(WrenchSensor(
                model.plant, bias=sensor.bias, noise_n=sensor.noise_n,
                noise_nm=sensor.noise_nm))
            connect(arm.system.GetOutputPort("reaction_forces"),
                    source.GetInputPort("reaction_forces"))
            if sensor.noise_n > 0 or sensor.noise_nm > 0:
                noise = builder.AddNamedSystem("ft_noise", RandomSource(
                    RandomDistribution.kGaussian, 6, period))
                connect(noise.get_output_port(), source.GetInputPort("noise"))
        tool_mass, tool_com = _tool_load(scenario.tool)
        conditioner = builder.AddSystem(WrenchConditioner(
            tool=frame_from_transform(X_FT), mass_kg=tool_mass,
            com_mm=tool_com * 1000.0, filter_hz=sensor.filter_hz,
            deadband_n=sensor.deadband_n, deadband_nm=sensor.deadband_nm,
            timeout_s=sensor.timeout_s, tare_at_s=sensor.tare_at_s,
            period=period))
        stop = builder.AddSystem(ProtectiveStop(
            limit_n=sensor.limit_n, limit_nm=sensor.limit_nm, period=period,
            meshcat=meshcat))
    connect(source.GetOutputPort("wrench"), conditioner.GetInputPort("wrench"))
    connect(source.GetOutputPort("sample_time"),
            conditioner.GetInputPort("sample_time"))
    connect(coord_trans.GetOutputPort("out"), conditioner.GetInputPort("frame"))
    connect(conditioner.GetOutputPort("compensated"),
            stop.GetInputPort("wrench"))
    task = scenario.force_task
    controller = None
    if task is not None:
        with _scenario_field("force_task"):
            controller = builder.AddSystem(_admittance(task, X_FT, period))
        for name in ("wrench", "status"):
            connect(conditioner.GetOutputPort(name),
                    controller.GetInputPort(name))
        connect(coord_trans.GetOutputPort("out"),
                controller.GetInputPort("frame"))
        # The force loop's hand velocity as a Jacobian sequence, as
        # tr_jacob makes the trajectory's.
        force_jacob = builder.AddNamedSystem(
            "force_jacob", JacobianTransform(trans=X_WB))
        connect(controller.GetOutputPort("vel"),
                force_jacob.GetInputPort("vel"))
        connect(pa10fk.GetOutputPort("jacob"),
                force_jacob.GetInputPort("jacob"))
        rows = force_jacob.GetOutputPort("y_jacob")
        if task.frame == "tool":
            rows = _in_tool_frame(builder, "force_frame", rows, coord_trans)
        connect(rows, mixer.GetInputPort("force"))
    return ForceSystems(source, conditioner, stop, controller)


def _add_geometry(builder, model, arm) -> OutputPort:
    """The model's SceneGraph in the diagram, posed from the arm's angles
    (arm_geometry, on the model's plant outside the diagram); its query
    output."""
    scene_graph = builder.AddNamedSystem("scene_graph", model.scene_graph)
    to_pose = builder.AddNamedSystem(
        "arm_geometry", MultibodyPositionToGeometryPose(model.plant))
    builder.Connect(arm.display_th, to_pose.get_input_port())
    builder.Connect(to_pose.get_output_port(), scene_graph.get_source_pose_port(
        model.plant.get_source_id()))
    return scene_graph.get_query_output_port()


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
        held_margin=0.0 if limits is None else np.deg2rad(limits.margin_deg),
        workspace=ReachableWorkspace(scenario, systems.model)))
    builder.Connect(systems.command(), display.GetInputPort("vel"))
    if isinstance(systems.arm, Pa10Hardware):
        builder.Connect(systems.arm.GetOutputPort("driver_state"),
                        display.GetInputPort("driver_state"))
    builder.Connect(systems.query_object, display.GetInputPort("query_object"))
    if systems.guard is not None:
        builder.Connect(systems.guard.GetOutputPort("shown_pair"),
                        display.GetInputPort("closest_pair"))
    builder.Connect(arm.display_th, display.GetInputPort("th"))
    if not isinstance(scenario.target, Waypoints) or \
            scenario.target.poses or \
            isinstance(scenario.force_task, PressAndSlide):
        builder.Connect(systems.move.GetOutputPort("frame"),
                        display.GetInputPort("target"))
    if systems.force is not None:
        _add_force_markers(builder, systems, scenario, meshcat)


def _add_force_markers(builder, systems, scenario, meshcat):
    """The measured force (and the force loop's reference) as arrows at the
    sensor, the sensor's state in words in the page."""
    force = systems.force
    task = scenario.force_task
    markers = builder.AddSystem(ForceMarkers(
        meshcat, tool=frame_from_transform(scenario.tool.transform()),
        control_frame="world" if task is None else task.frame,
        newtons_per_metre=50.0))
    connect = builder.Connect
    connect(systems.coord_trans.GetOutputPort("out"),
            markers.GetInputPort("frame"))
    for name in ("wrench", "status"):
        connect(force.conditioner.GetOutputPort(name),
                markers.GetInputPort(name))
    connect(force.stop.GetOutputPort("stopped"),
            markers.GetInputPort("stopped"))
    if force.controller is not None:
        connect(force.controller.GetOutputPort("wrench_ref"),
                markers.GetInputPort("wrench_ref"))


@dataclasses.dataclass
class RmrcBuild:
    """BuildRmrcDiagram's result: the Diagram, the systems AddRmrc added
    (for their services: a tare, a reset, a retract), and with ``log`` the
    vector loggers by signal name."""
    diagram: Diagram
    systems: RmrcSystems
    loggers: dict

    def LogArrays(self, context) -> dict:
        """The loggers' records in ``context`` (the root's) as the arrays
        of ``--log``'s npz: ``t``, each signal (one value per sample: an
        array of N, else N×columns), and with the guard ``guard_pairs``."""
        arrays = {}
        for logged in log_contract.SIGNALS:
            logger = self.loggers.get(logged.name)
            if logger is None:  # not this scenario's capability
                continue
            log = logger.FindLog(context)
            arrays["t"] = log.sample_times()
            data = log.data().T
            arrays[logged.name] = data[:, 0] if logged.columns == 1 else data
        if self.systems.guard is not None:
            # The names of the pairs guard_state's indices refer to.
            arrays["guard_pairs"] = np.array([
                f"{a} and {b}" for a, b in self.systems.guard.pair_labels()])
        return arrays


def BuildRmrcDiagram(scenario: Scenario | None = None, meshcat=None, *,
                     log: bool = False, lcm=None) -> RmrcBuild:
    """The specification's figure as a Diagram named "rmrc".

    ``scenario`` defaults to the embedded default tour. The Diagram exports
    as output ports, by name, the signals of the log contract its
    capabilities have (pa10drake/log_contract.py: ``th``, ``vel``,
    ``frame``, ``target``, ``state``, ``diagnostics``; with the guard
    ``min_distance``, ``active_constraints``, ``guard_state``; with the
    wrist sensor ``wrench_raw``, ``wrench``, ``force_status``, ``stopped``;
    with a force task ``force``, ``wrench_ref``, ``force_vel``), and
    ``driver_state`` with a ``!HardwareArm``, ``gamepad_status`` with a
    ``!GamepadTeleop``. With ``meshcat``, pa10disp draws the arm (the arm's
    ``th``) and the target there, on the diagram's one PA10 model, whose
    SceneGraph joins the diagram as ``scene_graph`` (posed by
    ``arm_geometry`` from the angles; the dynamic arm holds it inside
    vel_7dof, posed by its plant). With ``log``, vector loggers
    ``log_<name>`` record every step each of those signals. With a
    ``!HardwareArm`` the arm is pa10vel (``lcm`` is an optional DrakeLcm to
    use); every other subsystem and connection is the same.
    """
    scenario = scenario if scenario is not None else LoadScenario()
    builder = DiagramBuilder()
    systems = AddRmrc(builder, scenario, meshcat=meshcat, lcm=lcm)
    if meshcat is not None:
        _add_display(builder, systems, scenario, meshcat)
    loggers = {}
    for signal in log_contract.PresentSignals(systems):
        port = signal.port(systems)
        builder.ExportOutput(port, signal.name)
        if log:
            loggers[signal.name] = LogVectorOutput(port, builder,
                                                   scenario.time_step)
            loggers[signal.name].set_name(f"log_{signal.name}")
    if isinstance(scenario.arm, HardwareArm):
        builder.ExportOutput(systems.arm.GetOutputPort("driver_state"),
                             "driver_state")
    if isinstance(systems.move, GamepadTarget):
        builder.ExportOutput(systems.move.GetOutputPort("status"),
                             "gamepad_status")
    diagram = builder.Build()
    diagram.set_name("rmrc")
    return RmrcBuild(diagram=diagram, systems=systems, loggers=loggers)


def MakeRmrcDiagram(scenario: Scenario | None = None, meshcat=None, *,
                    log: bool = False, lcm=None) -> Diagram:
    """BuildRmrcDiagram's Diagram (see there): the specification's figure,
    its signals exported by name, with ``log`` recorded."""
    return BuildRmrcDiagram(scenario, meshcat, log=log, lcm=lcm).diagram
