"""Scenarios: what a diagram is built from, loaded from YAML.

Loaded with Drake's ``yaml_load_typed`` into the dataclasses below, the way
Drake's ``examples/hardware_sim`` loads its scenario: unknown keys and
unknown tags are refused, and each choice is a tagged union whose tag names
the option (``arm: !DynamicArm {}``), so a file holds only the fields of the
options it chose. An untagged mapping means the first option.

Lengths are in mm, angles in degrees (rpy: Drake's RollPitchYaw, about the
fixed x, y, z axes in turn), times in seconds. The values are checked where
they are used, once: by the systems' constructors when MakeRmrcDiagram
builds the scenario, each error naming the scenario's field.
"""

import contextlib
import dataclasses
from dataclasses import field
import pathlib

import numpy as np

from pydrake.common.yaml import yaml_load_typed
from pydrake.lcm import DrakeLcmParams
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import SimulatorConfig

from pa10drake.pa10 import NUM_JOINTS

DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"


@contextlib.contextmanager
def ScenarioField(name):
    """Names the scenario field in a ValueError raised by a constructor
    (the builders' manner: every refusal says which field)."""
    try:
        yield
    except ValueError as e:
        message = str(e)  # constructors' messages start with their name
        if message.startswith("scenario: "):  # a field already named
            raise
        if not message.startswith(name.split(".")[0]):
            message = f"{name}: {message}"
        raise ValueError(f"scenario: {message}") from None


def ScenarioTransform(pose, name) -> RigidTransform:
    """``pose.transform()``, a refusal naming the field ``name``."""
    with ScenarioField(name):
        return pose.transform()


def ToolLoad(tool) -> tuple[float, np.ndarray]:
    """The tool's mass (kg) and centre of gravity (m, flange frame); a plain
    Pose is a massless tool."""
    mass = getattr(tool, "mass_kg", 0.0)
    com_mm = getattr(tool, "com_mm", [0.0, 0.0, 0.0])
    with ScenarioField("tool"):
        com = np.asarray(com_mm, dtype=float)
        if not (np.isfinite(mass) and mass >= 0):
            raise ValueError(f"mass_kg must be >= 0, got {mass}")
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise ValueError(f"com_mm must be 3 finite numbers, got "
                             f"{com_mm}")
    return float(mass), com / 1000.0


@dataclasses.dataclass
class Pose:
    """A frame: position in mm, orientation as roll-pitch-yaw in degrees."""
    xyz_mm: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def transform(self) -> RigidTransform:
        """The pose as a RigidTransform (metres); ValueError unless both
        parts are three finite numbers."""
        for name in ("xyz_mm", "rpy_deg"):
            values = np.asarray(getattr(self, name), dtype=float)
            if values.shape != (3,) or not np.all(np.isfinite(values)):
                raise ValueError(f"{name} must be 3 finite numbers, got "
                                 f"{getattr(self, name)}")
        return RigidTransform(RollPitchYaw(np.deg2rad(self.rpy_deg)),
                              np.asarray(self.xyz_mm) / 1000.0)


@dataclasses.dataclass
class Tool(Pose):
    """The tool: its frame in the flange frame (the tool point), and the
    load it puts on the wrist's force/torque sensor: ``mass_kg`` at
    ``com_mm``, its centre of gravity in the flange (sensor) frame. The
    default is a massless pointer; give a real tool its mass so that the
    dynamic arm carries it and the sensor's gravity compensation removes
    it."""
    mass_kg: float = 0.0
    com_mm: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


# The arm the control diagram drives (tagged union Scenario.arm).

@dataclasses.dataclass
class KinematicArm:
    """vel_7dof, kinematic: the commanded velocities integrated exactly."""


@dataclasses.dataclass
class DynamicArm:
    """vel_7dof, dynamic: a discrete MultibodyPlant servoed as the PA10's
    velocity servo (the emulated driver's first-order lag; held still under
    gravity, a push taken back), in contact with what it touches.
    With Meshcat on Drake 1.56 or later, ctrl-drag on a body in the page
    pulls it: Drake's mouse spring, a force of the body's mass times
    ``mouse_stiffness`` (1/s²; 0: off) times the drag (drag the tool, and
    give it a mass, to push the force loop)."""
    mouse_stiffness: float = 100.0


@dataclasses.dataclass
class HardwareArm:
    """pa10vel: the real arm through its driver process, over LCM
    (``lcm``: Drake's DrakeLcmParams; ttl=0 keeps it on this host)."""
    lcm: DrakeLcmParams = field(
        default_factory=lambda: DrakeLcmParams(lcm_url=DEFAULT_LCM_URL))
    command_period: float = 0.005  # between commands
    wait_timeout: float = 5.0  # for the driver's first status


# What feeds j_jacob, the mixer's joint task (tagged union
# Scenario.joint_task).

@dataclasses.dataclass
class JointVelocities:
    """Constant joint velocities (rad/s)."""
    velocity: list[float] = field(default_factory=lambda: [0.0] * NUM_JOINTS)


@dataclasses.dataclass
class JointTeleop:
    """Meshcat sliders, one per joint (joint teleoperation)."""


@dataclasses.dataclass
class Posture:
    """The posture task: joint centring on ``nominal_deg``. On the real arm
    (``!HardwareArm``) the nominal is the posture the driver reports at the
    start instead, so the task never moves a still arm."""
    nominal_deg: list[float] = field(default_factory=lambda: [0.0] * 7)
    gain: float = 1.0


@dataclasses.dataclass
class ElbowSwing:
    """The elbow-swivel task: a sinusoidal swing of the arm angle about its
    start value."""
    amplitude_deg: float = 45.0
    period: float = 8.0
    gain: float = 2.0


# Where frm_ctrl's target comes from (tagged union Scenario.target).

def _default_tour():
    # Around the default start pose (tool at about 955 520 337 mm in the
    # world, rpy 0 0 75): up and across, out and tilted, in and rolled,
    # and back.
    return [
        Pose(xyz_mm=[950.0, 720.0, 500.0], rpy_deg=[0.0, 0.0, 105.0]),
        Pose(xyz_mm=[1100.0, 400.0, 300.0], rpy_deg=[15.0, 0.0, 75.0]),
        Pose(xyz_mm=[800.0, 300.0, 450.0], rpy_deg=[0.0, -20.0, 45.0]),
        Pose(xyz_mm=[950.0, 520.0, 340.0], rpy_deg=[0.0, 0.0, 75.0]),
    ]


@dataclasses.dataclass
class Waypoints:
    """move: hand poses in the world frame, reached one after another, each
    held ``dwell_time``; with ``loop`` the tour starts over."""
    poses: list[Pose] = field(default_factory=_default_tour)
    dwell_time: float = 0.5
    loop: bool = False


@dataclasses.dataclass
class Path:
    """A path the hand passes through without stopping (a taught one:
    ``pa10drake sim|hw --teach``): first to ``poses[0]`` as move goes to a
    waypoint, then along the poses, each reached at its time in
    ``times_s`` (s, not decreasing; the first is the path's start) or,
    with ``speed_mm_s``, at that speed of frm_ctrl's combined measure (mm
    and k_pr mm per radian). A part faster than 90 % of frm_ctrl's v_m is
    slowed to it. With ``force_task: !PressAndSlide`` the press slides
    along the path (its pressing axis left to the force loop) in place of
    ``slide_mm``."""
    poses: list[Pose] = field(default_factory=list)
    times_s: list[float] = field(default_factory=list)
    speed_mm_s: float | None = None


@dataclasses.dataclass
class PoseTeleop:
    """Meshcat sliders x y z roll pitch yaw (world frame) in move's place,
    starting at the hand's start pose (pose teleoperation)."""


@dataclasses.dataclass
class GamepadTeleop:
    """A gamepad in the Meshcat page drives the hand (in move's place): the
    left bumper held is the dead-man button (``deadman: false``: none), B
    stops and holds, BACK switches between the world and the tool frame
    (``frame``: the one to start in); sticks, triggers and the D-pad give
    the twist (docs/meshcat.md, Teleoperation: the mapping), with a radial
    ``deadzone``, up to ``max_speed_mm_s`` and ``max_angular_speed``
    (rad/s; null: frm_ctrl's v_m and v_m / k_pr). One unchanged reading
    drives for at most ``max_unchanged_s`` (null: 3 s in simulation,
    HARDWARE_MAX_UNCHANGED_S on the real arm, where a page that froze with
    a stick held moves the hand at most that long)."""
    frame: str = "world"
    deadzone: float = 0.1
    deadman: bool = True
    max_speed_mm_s: float | None = None
    max_angular_speed: float | None = None
    max_unchanged_s: float | None = None


# How long one unchanged reading of the pad drives (s), in simulation and on
# the real arm.
SIMULATION_MAX_UNCHANGED_S = 3.0
HARDWARE_MAX_UNCHANGED_S = 0.5


# The world around the arm: obstacles (tagged union Obstacle.shape).

@dataclasses.dataclass
class Box:
    size_mm: list[float] = field(default_factory=lambda: [100.0] * 3)


@dataclasses.dataclass
class Sphere:
    radius_mm: float = 50.0


@dataclasses.dataclass
class Cylinder:
    """Its axis along the pose's z."""
    radius_mm: float = 50.0
    length_mm: float = 100.0


@dataclasses.dataclass
class Obstacle:
    """A fixed obstacle: ``shape`` at ``pose`` (its centre, world frame).
    With ``touch`` the tool may touch it (the collision guard does not keep
    the tool off it; every other pair stays guarded): a surface to press
    on. The dynamic arm's tool makes contact with it through Drake's
    contact model."""
    name: str = "obstacle"
    shape: Box | Sphere | Cylinder = field(default_factory=Box)
    pose: Pose = field(default_factory=Pose)
    touch: bool = False


def _default_obstacles():
    # A table under the arm, its top at the base's mounting surface (the
    # default base is 100 mm above the world's origin).
    return [Obstacle(name="table", shape=Box(size_mm=[1600.0, 1400.0, 50.0]),
                     pose=Pose(xyz_mm=[700.0, 300.0, 75.0]))]


@dataclasses.dataclass
class CollisionParams:
    """The collision guard: no checked pair (arm or tool against an
    obstacle, link against non-adjacent link) comes closer than
    ``safety_distance_mm``; pairs within ``influence_distance_mm`` are
    watched. A simulation whose start has a pair inside the safety
    distance is refused, unless ``allow_unsafe_start`` (the guard then
    first pushes the arm out); the real arm starts where it is."""
    safety_distance_mm: float = 20.0
    influence_distance_mm: float = 100.0
    allow_unsafe_start: bool = False


@dataclasses.dataclass
class ForceSensor:
    """The wrist force/torque sensor between the flange and the tool, and
    how its readings are conditioned (ft_cond) and watched (force_stop).

    Simulation (the dynamic arm): the reaction at the sensor's weld, plus
    ``bias`` (N and N·m, fx fy fz tx ty tz) and white noise of standard
    deviation ``noise_n`` / ``noise_nm``. Hardware: ``lcmt_force_torque``
    messages on ``lcm_channel``. Conditioning: a tare at ``tare_at_s``
    (the arm at rest; null: none), the tool's gravity removed, a
    first-order low-pass at ``filter_hz``, a deadband of ``deadband_n`` /
    ``deadband_nm``; the force loop waits for the tare. A reading older than ``timeout_s`` or not finite
    zeroes the force loop; a force above ``limit_n`` (or a torque above
    ``limit_nm``) stops the arm until reset."""
    bias: list[float] = field(default_factory=lambda: [0.0] * 6)
    noise_n: float = 0.0
    noise_nm: float = 0.0
    tare_at_s: float | None = 0.3
    filter_hz: float = 30.0
    deadband_n: float = 0.0
    deadband_nm: float = 0.0
    timeout_s: float = 0.05
    limit_n: float = 150.0
    limit_nm: float = 15.0
    lcm_channel: str = "PA10_FORCE_TORQUE"


@dataclasses.dataclass
class Push:
    """A scripted push (simulation, the dynamic arm): ``force_n`` (world
    frame) and ``torque_nm`` on the tool at the tool point, from ``t0_s``
    for ``duration_s``."""
    t0_s: float = 1.0
    duration_s: float = 1.0
    force_n: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    torque_nm: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


# The force loop (tagged union Scenario.force_task): an admittance, per hand
# axis of its control frame ("tool" or "world"), turning the measured
# external wrench on the tool, less the reference, into a hand velocity:
# M dv/dt + D v + K x = F - F_ref, x the hand's displacement from where the
# loop started. Units: kg, N·s/m, N/m for the three linear axes (mm/s on
# the ports), kg·m², N·m·s/rad, N·m/rad for the three angular ones. With
# ``damping_ratio`` (not null) D = 2 ζ sqrt(K M) on the axes with K > 0.
# ``axes`` are the mixer's weights of the force rows: 1 hands that axis of
# the control frame to the force loop (its trajectory row is weighted
# 1 - axes), 0 leaves it to the trajectory.

@dataclasses.dataclass
class HandGuiding:
    """The hand yields to a push (and returns where it started if
    stiffness > 0); the other axes follow the target."""
    frame: str = "world"
    axes: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0,
                                                       0.0, 0.0, 0.0])
    mass: list[float] = field(default_factory=lambda: [5.0, 5.0, 5.0,
                                                       0.05, 0.05, 0.05])
    damping: list[float] = field(default_factory=lambda: [100.0, 100.0, 100.0,
                                                          2.0, 2.0, 2.0])
    stiffness: list[float] = field(default_factory=lambda: [0.0] * 6)
    damping_ratio: list[float] | None = None
    # The external wrench the hand settles at (N, N·m, the control frame):
    # [0, 0, 10, 0, 0, 0] in the world presses down with 10 N, so that the
    # tool guided on a surface keeps pressing on it (the surface pushes
    # back up; teaching in contact, docs/teach.md).
    wrench_ref: list[float] = field(default_factory=lambda: [0.0] * 6)
    max_speed_mm_s: float = 200.0
    max_angular_speed: float = 1.0
    max_acceleration_mm_s2: float = 2000.0
    max_angular_acceleration: float = 10.0
    # The tool's mass (tool: mass_kg) taken off the virtual mass: the
    # sensor feels the tool's inertia as part of the push.
    compensate_tool_inertia: bool = False


@dataclasses.dataclass
class PressAndSlide:
    """Press on a surface with ``force_n`` along ``axis`` of the control
    frame (one of x, y, z, -x, -y, -z) and slide along it: approach at
    ``approach_speed_mm_s`` until the force reaches ``contact_n``, hold
    the force, and ``settle_s`` after contact move the target by
    ``slide_mm`` (world frame) at ``slide_speed_mm_s``. The target is the
    hand's start pose, then the slide: ``target:`` is not used, unless it
    is a ``!Path``: then the slide is along the path. The
    pressing axis follows the force loop (damping ``damping`` N·s/m,
    virtual mass ``mass`` kg), the other five axes the target. The task
    starts where the tool is and waits, the arm still, until the sensor's
    readings are OK; an approach that has gone ``max_approach_mm`` without
    contact stops there; at the end of the run the tool backs off
    ``retract_mm`` against the pressing direction (at the approach speed)
    before the arm stops. ``integral_gain`` (1/s, 0: off) adds the
    integral of the force error on the pressing axis, which removes a
    steady error (anti-windup: it holds out of contact, while the loop
    holds and at the caps); ``compensate_tool_inertia`` takes the tool's
    mass off the virtual mass."""
    force_n: float = 10.0
    axis: str = "-z"
    frame: str = "world"
    contact_n: float = 2.0
    approach_speed_mm_s: float = 20.0
    settle_s: float = 1.0
    slide_mm: list[float] = field(default_factory=lambda: [200.0, 0.0, 0.0])
    slide_speed_mm_s: float = 20.0
    mass: float = 2.0
    damping: float = 1000.0
    max_speed_mm_s: float = 50.0
    max_acceleration_mm_s2: float = 500.0
    max_approach_mm: float = 100.0
    retract_mm: float = 20.0
    integral_gain: float = 0.0
    compensate_tool_inertia: bool = False


@dataclasses.dataclass
class Teach:
    """What ``pa10drake sim|hw --teach OUT.yaml`` records besides the poses
    asked for (the page's button, the pad's A, Enter in the terminal): with
    ``path_every_mm`` or ``path_every_deg`` (null: not that measure) the
    hand's path, a pose each time the hand has travelled that far or turned
    that much since the last, from its first motion to the end of the run.
    Where the wrist sensor read more than ``contact_n`` across the path's
    direction, the path was taught in contact: OUT.yaml presses along it
    with the force taught."""
    path_every_mm: float | None = None
    path_every_deg: float | None = None
    contact_n: float = 2.0


@dataclasses.dataclass
class FrameControllerParams:
    """frm_ctrl's parameters (the specification's defaults)."""
    k_pv: float = 1.0
    v_m: float = 200.0
    k_pr: float = 200.0
    tolerance: float = 1.0


@dataclasses.dataclass
class MixerWeights:
    cartesian: list[float] = field(default_factory=lambda: [1.0] * 6)
    joint: list[float] = field(default_factory=lambda: [0.0] * NUM_JOINTS)


@dataclasses.dataclass
class JointLimits:
    """jinv keeps the joints ``margin_deg`` inside their software limits,
    approaching them with time constant ``time_constant``, and hands the
    motion a joint at its limit cannot make to the others."""
    margin_deg: float = 1.0
    time_constant: float = 0.2


@dataclasses.dataclass
class InverseParams:
    """jinv: "weighted" mixing (the specification's) or "strict" priority
    of the Cartesian rows over the joint rows; ``joint_limits`` (absent:
    none) as above."""
    priority: str = "weighted"
    joint_limits: JointLimits | None = None


@dataclasses.dataclass
class Scenario:
    """Everything MakeRmrcDiagram and the command line need."""
    time_step: float = 0.001  # the control period
    duration: float = 30.0
    # Drake's simulator settings (pa10drake sim: --rate overrides the
    # real-time rate; headless runs go as fast as possible).
    simulator_config: SimulatorConfig = field(default_factory=SimulatorConfig)
    initial_joint_angles_deg: list[float] = field(
        default_factory=lambda: [0.0, 30.0, 0.0, 90.0, 0.0, 60.0, 0.0])
    # The start as the tool frame's pose (world frame) instead: the angles
    # nearest initial_joint_angles_deg that put it there, solved with
    # Drake's InverseKinematics (pa10drake.initial_pose).
    initial_hand_pose: Pose | None = None
    base_in_world: Pose = field(default_factory=lambda: Pose(
        xyz_mm=[400.0, 200.0, 100.0], rpy_deg=[0.0, 0.0, 30.0]))
    # The specification's tool: 150 mm along flange z, Ry(pi) Rz(pi/4),
    # which is Rz(-pi/4) Ry(pi): RollPitchYaw composes Rz(yaw) Ry(pitch)
    # Rx(roll), so rpy 0 180 -45.
    tool: Tool = field(default_factory=lambda: Tool(
        xyz_mm=[0.0, 0.0, 150.0], rpy_deg=[0.0, 180.0, -45.0]))
    frm_ctrl: FrameControllerParams = field(
        default_factory=FrameControllerParams)
    mixer: MixerWeights = field(default_factory=MixerWeights)
    jinv: InverseParams = field(default_factory=InverseParams)
    joint_task: JointVelocities | JointTeleop | Posture | ElbowSwing = field(
        default_factory=JointVelocities)
    target: Waypoints | PoseTeleop | GamepadTeleop | Path = field(
        default_factory=Waypoints)
    arm: KinematicArm | DynamicArm | HardwareArm = field(
        default_factory=KinematicArm)
    obstacles: list[Obstacle] = field(default_factory=_default_obstacles)
    # The collision guard (null: none, as in the specification).
    collision: CollisionParams | None = field(default_factory=CollisionParams)
    # The wrist force/torque sensor (null: none; a force task adds the
    # default one), the force loop (null: none) and scripted pushes.
    force_sensor: ForceSensor | None = None
    force_task: HandGuiding | PressAndSlide | None = None
    pushes: list[Push] = field(default_factory=list)
    # What --teach records (null: the poses asked for only).
    teach: Teach | None = None
    meshcat: bool = True

    def initial_positions(self) -> np.ndarray:
        """The start's joint angles (rad): initial_joint_angles_deg, or
        with initial_hand_pose the angles solved for it (once per set of
        the fields it depends on)."""
        if self.initial_hand_pose is None:
            return np.deg2rad(self.initial_joint_angles_deg)
        from pa10drake.initial_pose import SolveInitialJointAngles
        key = repr((self.initial_hand_pose, self.initial_joint_angles_deg,
                    self.base_in_world, self.tool, self.obstacles,
                    self.collision))
        solved = getattr(self, "_solved_start", None)
        if solved is None or solved[0] != key:
            solved = (key, SolveInitialJointAngles(self))
            self._solved_start = solved
        return solved[1].copy()


def LoadScenario(filename=None, *, data=None, text=None,
                 defaults: Scenario | None = None) -> Scenario:
    """A Scenario: ``defaults`` (the embedded default tour, as
    ``diagrams/simulation.yaml``, when None), then the YAML file
    ``filename`` or the YAML string ``data`` merged over it, then the YAML
    string ``text`` merged over that (the command line's
    ``--scenario-text``). Raises ValueError naming what was refused."""
    scenario = defaults if defaults is not None else Scenario()
    if filename is not None:
        path = pathlib.Path(filename)
        if not path.is_file():
            raise ValueError(f"scenario: no such file {path}")
        data = path.read_text()
    file_label = f" {filename}" if filename is not None else ""
    for label, yaml in ((file_label, data), (" (--scenario-text)", text)):
        if yaml is None:
            continue
        try:
            scenario = yaml_load_typed(schema=Scenario, data=yaml,
                                       defaults=scenario)
        except RuntimeError as e:
            raise ValueError(f"scenario{label}: {e}") from None
        except AssertionError as e:  # Drake's loader asserts on a scalar
            raise ValueError(f"scenario{label}: a mapping was expected "
                             f"where the YAML has {e}") from None
    return scenario
