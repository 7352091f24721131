"""Builders of the specification's diagrams (figure 2-1, simulation;
figure 2-3, the real arm over LCM).

The builder dispatches on the scenario's option types: each option's adder
adds its system and returns the ports it provides, which AddRmrc wires.
"""

import dataclasses

import numpy as np

from pydrake import geometry
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram, DiagramBuilder, OutputPort
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from pa10drake import log_contract
from pa10drake.display import Pa10Display
from pa10drake.display.add_display import AddDisplay
from pa10drake.frames import frame_from_transform
from pa10drake.force import PressAndSlidePath
from pa10drake.force.add_force_loop import (
    AddForceLoop, AddTaskFrame, ForceAxes, ForceSystems)
from pa10drake.guard import CollisionGuard
from pa10drake.guard.add_collision_guard import AddCollisionGuard
from pa10drake.hardware import Pa10Hardware
from pa10drake.hardware.add_hardware_arm import AddHardwareArm
from pa10drake.pa10 import (
    FLANGE_FRAME_NAME, NUM_JOINTS, POSITION_LIMITS, Pa10Model, MakePa10Model)
from pa10drake.ports import ArmPorts, JointTaskPorts, TargetPorts
from pa10drake.rmrc import (
    ArmSimulator, CoordinateTransform, ElbowSwivel, ForwardKinematics,
    FrameController, JacobianInverse, JacobianTransform, JointJacobian, Mixer,
    MoveCommand, PostureTask, ScriptedPushes)
from pa10drake.scenario import (
    Box, CollisionParams, Cylinder, DynamicArm, ElbowSwing, ForceSensor,
    GamepadTeleop, HardwareArm, JointTeleop, JointVelocities, KinematicArm,
    LoadScenario, Path, Posture, PoseTeleop, PressAndSlide, Scenario,
    ScenarioField, ScenarioTransform, Sphere, ToolLoad, Waypoints)
from pa10drake.teach.path_target import PathTarget, PathTimes
from pa10drake.teach.teach_recorder import TeachRecorder
from pa10drake.teleop import GamepadTarget, PoseSliders
from pa10drake.teleop.add_teleop import (
    AddGamepadTeleop, AddJointTeleop, AddPoseTeleop)

# The names of the signals the diagram exports and --log records, in order
# (pa10drake/log_contract.py declares them, by capability).
LOGGED_SIGNALS = log_contract.NAMES


@dataclasses.dataclass
class RmrcSystems:
    """The systems AddRmrc added, by seed name, and what they share."""
    # The target: waypoints, sliders, the gamepad, a path or the
    # press-and-slide path.
    move: (MoveCommand | PoseSliders | GamepadTarget | PathTarget
           | PressAndSlidePath)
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
    with ScenarioField(f"{name}.shape"):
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
                          ScenarioTransform(obstacle.pose, f"{name}.pose")))
    return obstacles


def MakeModel(scenario: Scenario) -> Pa10Model:
    """The scenario's PA10, parsed once: base at base_in_world, the tool's
    collision capsule, the obstacles; discrete and servoed when the arm is
    dynamic (the arm steps this very plant)."""
    X_WB = ScenarioTransform(scenario.base_in_world, "base_in_world")
    X_FT = ScenarioTransform(scenario.tool, "tool")
    tool_mass, tool_com = ToolLoad(scenario.tool)
    obstacles = ObstacleGeometries(scenario)
    dynamic = isinstance(scenario.arm, DynamicArm)
    with ScenarioField("time_step"):
        if dynamic and not scenario.time_step > 0:
            raise ValueError(f"must be > 0, got {scenario.time_step}")
        return MakePa10Model(
            base_in_world=X_WB,
            time_step=scenario.time_step if dynamic else 0.0,
            servoed=dynamic, tool=X_FT, tool_mass=tool_mass,
            tool_com=tool_com, obstacles=obstacles)


def StartHandFrame(scenario: Scenario, model: Pa10Model | None = None
                   ) -> RigidTransform:
    """The tool frame in the world at the scenario's start posture, base and
    tool (on ``model``, the scenario's by default)."""
    model = model if model is not None else MakeModel(scenario)
    plant = model.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, scenario.initial_positions())
    X_FT = ScenarioTransform(scenario.tool, "tool")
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
    shoulder gives the reach; the obstacles under the base the floor (the
    safety distance above it, none above one the tool may touch)."""
    model = model if model is not None else MakeModel(scenario)
    plant = model.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, np.zeros(NUM_JOINTS))
    shoulder = plant.GetJointByName("S2").frame_on_child().CalcPoseInWorld(
        context).translation() * 1000.0
    X_FT = ScenarioTransform(scenario.tool, "tool")
    tool = (plant.GetFrameByName(FLANGE_FRAME_NAME).CalcPoseInWorld(context)
            @ X_FT).translation() * 1000.0
    reach = float(np.linalg.norm(tool - shoulder))
    base = np.asarray(scenario.base_in_world.xyz_mm, dtype=float)
    safety = (scenario.collision or CollisionParams()).safety_distance_mm
    floor = shoulder[2] - reach
    for obstacle, (_, shape, X_WO) in zip(scenario.obstacles,
                                          ObstacleGeometries(scenario)):
        half = np.abs(X_WO.rotation().matrix()) @ _half_extents(shape)
        centre = X_WO.translation()
        top = (centre[2] + half[2]) * 1000.0
        under = np.all(np.abs(base[:2] / 1000.0 - centre[:2]) <= half[:2])
        if under and top <= base[2] + 1e-6:
            # The tool may touch a touchable one: down to its top.
            floor = max(floor, top + (0.0 if obstacle.touch else safety))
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
        return AddHardwareArm(builder, config, lcm)
    if not isinstance(config, (KinematicArm, DynamicArm)):
        raise ValueError(f"scenario: arm: unknown option {config!r}")
    dynamic = isinstance(config, DynamicArm)
    if dynamic and not (np.isfinite(config.mouse_stiffness)
                        and config.mouse_stiffness >= 0):
        raise ValueError(f"scenario: arm: mouse_stiffness must be >= 0, got "
                         f"{config.mouse_stiffness}")
    with ScenarioField("initial_joint_angles_deg"):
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
    with ScenarioField("joint_task"):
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
            return AddJointTeleop(builder, scenario, meshcat)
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
    if isinstance(config, Path):
        path = builder.AddSystem(_path_target(config, scenario, task))
        return TargetPorts(path, path.GetOutputPort("frame"),
                           path.GetInputPort("state"),
                           path.GetInputPort("cur_frm"))
    if isinstance(task, PressAndSlide):
        if not isinstance(config, Waypoints):
            raise ValueError(f"scenario: target: !{type(config).__name__} "
                             f"and force_task: !PressAndSlide both set the "
                             f"hand's target; choose one")
        with ScenarioField("force_task"):
            path = builder.AddSystem(PressAndSlidePath(
                StartHandFrame(scenario, model), slide_mm=task.slide_mm,
                speed_mm_s=task.slide_speed_mm_s, settle_s=task.settle_s,
                period=scenario.time_step))
        return TargetPorts(path, path.GetOutputPort("frame"), None,
                           path.GetInputPort("cur_frm"))
    if isinstance(config, Waypoints):
        poses = [ScenarioTransform(pose, f"target.poses[{i}]")
                 for i, pose in enumerate(config.poses)]
    if isinstance(config, PoseTeleop):
        return AddPoseTeleop(builder, meshcat, StartHandFrame(scenario, model),
                             _slider_ranges(scenario, model))
    if isinstance(config, GamepadTeleop):
        return AddGamepadTeleop(builder, config, scenario, meshcat,
                                StartHandFrame(scenario, model))
    with ScenarioField("target"):
        if not isinstance(config, Waypoints):
            raise ValueError(f"unknown option {config!r}")
        move = builder.AddSystem(MoveCommand(
            waypoints=poses,
            dwell_time=config.dwell_time, loop=config.loop,
            period=scenario.time_step))
        return TargetPorts(move, move.GetOutputPort("frame"),
                           move.GetInputPort("state"))


def _path_target(config, scenario, task) -> PathTarget:
    """path for ``target: !Path``: its poses at their times (or speed), no
    part faster than frm_ctrl's v_m allows; pressing with a press and
    slide task."""
    frames = [frame_from_transform(ScenarioTransform(
        pose, f"target.poses[{i}]")) for i, pose in enumerate(config.poses)]
    with ScenarioField("target"):
        if not frames:
            raise ValueError("poses: a path needs at least one pose")
        speed = config.speed_mm_s
        if speed is not None and not (np.isfinite(speed) and speed > 0):
            raise ValueError(f"speed_mm_s must be > 0 (or null), got {speed}")
        times = np.asarray(config.times_s, dtype=float).reshape(-1)
        if speed is None and (times.shape != (len(frames),) or not np.all(
                np.isfinite(times)) or np.any(np.diff(times) < 0)):
            raise ValueError(
                f"times_s must be {len(frames)} times (s, one per pose, not "
                f"decreasing), or give speed_mm_s; got {config.times_s}")
        params = scenario.frm_ctrl
        times = PathTimes(frames, times=times, speed_mm_s=speed,
                          k_pr=params.k_pr, v_m=params.v_m)
        pressing = isinstance(task, PressAndSlide)
        # The path waits for the hand on the axes frm_ctrl drives.
        arrival = _arrival(scenario)
        return PathTarget(
            frames, times, k_pv=params.k_pv, k_pr=params.k_pr,
            follow_weights=arrival.get("arrival_weights", np.ones(6)),
            follow_frame=arrival.get("arrival_frame", "world"),
            settle_s=task.settle_s if pressing else 0.0,
            period=scenario.time_step)


def _slider_ranges(scenario, model) -> list:
    """The pose sliders' ranges: the reachable workspace, widened to hold
    the start."""
    start = StartHandFrame(scenario, model).translation() * 1000.0
    return [(min(low, p), max(high, p)) for (low, high), p in zip(
        ReachableWorkspace(scenario, model).ranges(), start)]


def _make_jinv(params, k_pr, mixer) -> JacobianInverse:
    # jinv's rows are the mixer's (with the force loop two hand sequences
    # before the joint rows, the hand's the primary ones). One number for a
    # radian's length: frm_ctrl's k_pr also scales jinv's rows in radians
    # (set_param changes only frm_ctrl's, at run time).
    layout = dict(rows=mixer.rows(), primary_rows=mixer.hand_rows(),
                  row_scale=mixer.row_scale(k_pr))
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


def _force_sensor(scenario):
    """The scenario's wrist sensor (a force task implies the default one),
    or None; refused on an arm that cannot carry it."""
    sensor = scenario.force_sensor
    if sensor is None and scenario.force_task is not None:
        sensor = ForceSensor()
    if sensor is not None and isinstance(scenario.arm, KinematicArm):
        raise ValueError("scenario: force_sensor: the kinematic arm feels "
                         "nothing; use arm: !DynamicArm {} (or the real "
                         "arm, !HardwareArm)")
    if scenario.pushes and not isinstance(scenario.arm, DynamicArm):
        raise ValueError("scenario: pushes: scripted pushes act on the "
                         "dynamic arm's plant; use arm: !DynamicArm {}")
    return sensor


def _cartesian_weights(scenario):
    """The mixer's weights of the trajectory's rows (the force loop's axes
    taken from them) and of the force loop's rows (None without it)."""
    task = scenario.force_task
    force_axes = None if task is None else ForceAxes(task)
    with ScenarioField("mixer"):
        cartesian = scenario.mixer.cartesian
        values = np.asarray(cartesian, dtype=float).reshape(-1)
        if force_axes is not None and values.size in (1, 6):
            # The axes the force loop drives leave the trajectory.
            cartesian = values * (1.0 - force_axes)
    return cartesian, force_axes


def _arrival(scenario) -> dict:
    """frm_ctrl's arrival weights and their frame: its rows' weights in the
    mixer, relative to the largest (all 1 where the trajectory has every
    axis alike, as without a force task)."""
    cartesian, _ = _cartesian_weights(scenario)
    weights = np.asarray(cartesian, dtype=float).reshape(-1)
    if weights.size not in (1, 6) or not np.all(np.isfinite(weights)) or \
            np.any(weights < 0):
        return {}  # the mixer refuses them, naming its field
    weights = np.broadcast_to(weights, (6,)).copy()
    if weights.max() > 0:
        weights /= weights.max()
    frame = "world" if scenario.force_task is None \
        else scenario.force_task.frame
    if frame not in ("world", "tool"):
        return {}  # force_ctrl refuses it, naming its field
    return dict(arrival_weights=weights, arrival_frame=frame)


def _add_mixer_and_jinv(builder, scenario):
    """The mixer (the force loop's axes taken from the trajectory's rows)
    and jinv (its row layout for the hand sequences the mixer stacks)."""
    cartesian, force_axes = _cartesian_weights(scenario)
    with ScenarioField("mixer"):
        mixer = builder.AddSystem(Mixer(cartesian_weight=cartesian,
                                        joint_weight=scenario.mixer.joint,
                                        force_weight=force_axes))
    with ScenarioField("jinv"):
        jinv = builder.AddSystem(_make_jinv(
            scenario.jinv, scenario.frm_ctrl.k_pr, mixer))
    return mixer, jinv


def _add_pushes(builder, scenario, model, X_FT, arm):
    """The scenario's scripted pushes on the dynamic arm's tool, or None."""
    if not scenario.pushes:
        return None
    with ScenarioField("pushes"):
        pushes = builder.AddSystem(ScriptedPushes(
            model.plant, [(push.t0_s, push.duration_s, push.force_n,
                           push.torque_nm) for push in scenario.pushes],
            p_BQ=X_FT.translation()))
    builder.Connect(pushes.GetOutputPort("applied_spatial_force"),
                    arm.system.GetInputPort("applied_spatial_force"))
    return pushes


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
    X_WB = ScenarioTransform(scenario.base_in_world, "base_in_world")
    X_FT = ScenarioTransform(scenario.tool, "tool")
    task = scenario.force_task
    sensor = _force_sensor(scenario)
    named = _PrefixedBuilder(builder, prefix)
    add = named.AddSystem
    target = _add_target(named, scenario.target, scenario, model, meshcat)
    with ScenarioField("frm_ctrl"):
        frm_ctrl = add(FrameController(
            k_pv=scenario.frm_ctrl.k_pv, v_m=scenario.frm_ctrl.v_m,
            k_pr=scenario.frm_ctrl.k_pr,
            tolerance=scenario.frm_ctrl.tolerance, **_arrival(scenario)))
    coord_trans = add(CoordinateTransform(trans=X_WB))
    pa10fk = add(ForwardKinematics(model.plant, tool=X_FT))
    tr_jacob = add(JacobianTransform(trans=X_WB))
    mixer, jinv = _add_mixer_and_jinv(named, scenario)
    j_jacob = add(JointJacobian())
    arm = _add_arm(named, scenario.arm, scenario, model, lcm, meshcat)
    joint_task = _add_joint_task(named, scenario.joint_task, scenario, model,
                                 meshcat)

    connect = builder.Connect
    _connect_hand_loop(connect, target, frm_ctrl, coord_trans, pa10fk,
                       tr_jacob)
    cartesian_rows = tr_jacob.GetOutputPort("y_jacob")
    if task is not None and task.frame == "tool":
        cartesian_rows = AddTaskFrame(named, "task_frame", cartesian_rows,
                                      coord_trans)
    connect(cartesian_rows, mixer.GetInputPort("cartesian"))
    _connect_joint_side(connect, arm, joint_task, j_jacob, mixer, jinv,
                        pa10fk)
    # The SceneGraph is in the diagram when something reads it at run
    # time: the dynamic arm's contacts (the arm holds it), the display (the
    # guard reads the model's shapes and filters once, when built).
    query_object = arm.query_object
    if meshcat is not None and query_object is None:
        query_object = _add_geometry(named, model, arm)
    guard = None
    command = jinv.GetOutputPort("vel")
    if scenario.collision is not None:
        guard = AddCollisionGuard(
            named, scenario, model, jinv, command=command,
            y_jacob=mixer.GetOutputPort("out"), th=arm.th)
        command = guard.GetOutputPort("vel")
    force = None
    if sensor is not None:
        force = AddForceLoop(named, scenario, sensor, model, arm,
                             coord_trans, pa10fk, mixer, X_WB, X_FT, meshcat)
        connect(command, force.stop.GetInputPort("vel"))
        command = force.stop.GetOutputPort("vel")
        if isinstance(task, PressAndSlide):
            connect(force.controller.GetOutputPort("phase"),
                    target.system.GetInputPort("phase"))
    connect(command, arm.vel)
    pushes = _add_pushes(named, scenario, model, X_FT, arm)
    return RmrcSystems(
        move=target.system, frm_ctrl=frm_ctrl, coord_trans=coord_trans,
        pa10fk=pa10fk, tr_jacob=tr_jacob, mixer=mixer, jinv=jinv,
        j_jacob=j_jacob, arm=arm.system, joint_task=joint_task.system,
        guard=guard, query_object=query_object, arm_ports=arm, model=model,
        force=force, pushes=pushes)


def _connect_hand_loop(connect, target, frm_ctrl, coord_trans, pa10fk,
                       tr_jacob):
    """move → frm_ctrl ← coord_trans ← pa10fk.frame (the hand also to a
    target that reads it, frm_ctrl's arrival to one that waits for it);
    frm_ctrl.vel, pa10fk.jacob → tr_jacob."""
    connect(target.frame, frm_ctrl.GetInputPort("ref_frm"))
    if target.state is not None:
        connect(frm_ctrl.GetOutputPort("state"), target.state)
    connect(pa10fk.GetOutputPort("frame"), coord_trans.GetInputPort("in"))
    connect(coord_trans.GetOutputPort("out"), frm_ctrl.GetInputPort("cur_frm"))
    if target.cur_frm is not None:
        connect(coord_trans.GetOutputPort("out"), target.cur_frm)
    connect(frm_ctrl.GetOutputPort("vel"), tr_jacob.GetInputPort("vel"))
    connect(pa10fk.GetOutputPort("jacob"), tr_jacob.GetInputPort("jacob"))


def _connect_joint_side(connect, arm, joint_task, j_jacob, mixer, jinv,
                        pa10fk):
    """joint task → j_jacob → mixer.joint; mixer → jinv; the arm's angles
    → pa10fk, and to the joint task and jinv where they take them."""
    if joint_task.th is not None:
        connect(arm.th, joint_task.th)
    connect(joint_task.vel, j_jacob.GetInputPort("vel"))
    connect(j_jacob.GetOutputPort("y_jacob"), mixer.GetInputPort("joint"))
    connect(mixer.GetOutputPort("out"), jinv.GetInputPort("y_jacob"))
    if jinv.HasInputPort("th"):
        connect(arm.th, jinv.GetInputPort("th"))
    connect(arm.th, pa10fk.GetInputPort("th"))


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


@dataclasses.dataclass
class RmrcBuild:
    """BuildRmrcDiagram's result: the Diagram, the systems AddRmrc added
    (for their services: a tare, a reset, a retract), with ``log`` the
    vector loggers by signal name, and with a Meshcat pa10disp."""
    diagram: Diagram
    systems: RmrcSystems
    loggers: dict
    display: Pa10Display | None = None
    teach: TeachRecorder | None = None  # with teach=True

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


def _add_teach_recorder(builder, systems, scenario) -> TeachRecorder:
    """teach, recording the hand (and with the wrist sensor its force) for
    the scenario's ``teach`` settings."""
    settings = scenario.teach
    with ScenarioField("teach"):
        if settings is not None and settings.path_every_mm is None and \
                settings.path_every_deg is None:
            raise ValueError("path_every_mm or path_every_deg must be set "
                             "to record a path (or teach: null, for the "
                             "poses asked for only)")
        recorder = builder.AddSystem(TeachRecorder(
            path_every_mm=None if settings is None else settings.path_every_mm,
            path_every_deg=None if settings is None
            else settings.path_every_deg,
            tool=frame_from_transform(ScenarioTransform(scenario.tool,
                                                        "tool")),
            k_pr=scenario.frm_ctrl.k_pr))
    builder.Connect(systems.coord_trans.GetOutputPort("out"),
                    recorder.GetInputPort("frame"))
    builder.Connect(systems.arm_ports.display_th, recorder.GetInputPort("th"))
    if systems.force is not None:
        builder.Connect(systems.force.conditioner.GetOutputPort("wrench"),
                        recorder.GetInputPort("wrench"))
    return recorder


def BuildRmrcDiagram(scenario: Scenario | None = None, meshcat=None, *,
                     log: bool = False, lcm=None,
                     teach: bool = False) -> RmrcBuild:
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
    use); every other subsystem and connection is the same. With ``teach``,
    a TeachRecorder (``teach``) records the hand for the scenario's
    ``teach`` settings (pa10drake.teach).
    """
    scenario = scenario if scenario is not None else LoadScenario()
    builder = DiagramBuilder()
    systems = AddRmrc(builder, scenario, meshcat=meshcat, lcm=lcm)
    display = None
    if meshcat is not None:
        display = AddDisplay(builder, systems, scenario, meshcat,
                             ReachableWorkspace(scenario, systems.model))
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
    recorder = _add_teach_recorder(builder, systems, scenario) if teach \
        else None
    diagram = builder.Build()
    diagram.set_name("rmrc")
    return RmrcBuild(diagram=diagram, systems=systems, loggers=loggers,
                     display=display, teach=recorder)


def MakeRmrcDiagram(scenario: Scenario | None = None, meshcat=None, *,
                    log: bool = False, lcm=None) -> Diagram:
    """BuildRmrcDiagram's Diagram (see there): the specification's figure,
    its signals exported by name, with ``log`` recorded."""
    return BuildRmrcDiagram(scenario, meshcat, log=log, lcm=lcm).diagram
