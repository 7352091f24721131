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

import dataclasses
from dataclasses import field
from pathlib import Path

import numpy as np

from pydrake.common.yaml import yaml_load_typed
from pydrake.lcm import DrakeLcmParams
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import SimulatorConfig

from pa10drake.pa10 import NUM_JOINTS

DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"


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


# The arm the control diagram drives (tagged union Scenario.arm).

@dataclasses.dataclass
class KinematicArm:
    """vel_7dof, kinematic: the commanded velocities integrated exactly."""


@dataclasses.dataclass
class DynamicArm:
    """vel_7dof, dynamic: a discrete MultibodyPlant servoed to the
    command (tracking lag, gravity sag)."""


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
    """The posture task: joint centring on ``nominal_deg``."""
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
class PoseTeleop:
    """Meshcat sliders x y z roll pitch yaw (world frame) in move's place,
    starting at the hand's start pose (pose teleoperation)."""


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
    """A fixed obstacle: ``shape`` at ``pose`` (its centre, world frame)."""
    name: str = "obstacle"
    shape: Box | Sphere | Cylinder = field(default_factory=Box)
    pose: Pose = field(default_factory=Pose)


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
    watched."""
    safety_distance_mm: float = 20.0
    influence_distance_mm: float = 100.0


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
    base_in_world: Pose = field(default_factory=lambda: Pose(
        xyz_mm=[400.0, 200.0, 100.0], rpy_deg=[0.0, 0.0, 30.0]))
    # The specification's tool: 150 mm along flange z, Ry(pi) Rz(pi/4),
    # which is Rz(-pi/4) Ry(pi): RollPitchYaw composes Rz(yaw) Ry(pitch)
    # Rx(roll), so rpy 0 180 -45.
    tool: Pose = field(default_factory=lambda: Pose(
        xyz_mm=[0.0, 0.0, 150.0], rpy_deg=[0.0, 180.0, -45.0]))
    frm_ctrl: FrameControllerParams = field(
        default_factory=FrameControllerParams)
    mixer: MixerWeights = field(default_factory=MixerWeights)
    jinv: InverseParams = field(default_factory=InverseParams)
    joint_task: JointVelocities | JointTeleop | Posture | ElbowSwing = field(
        default_factory=JointVelocities)
    target: Waypoints | PoseTeleop = field(default_factory=Waypoints)
    arm: KinematicArm | DynamicArm | HardwareArm = field(
        default_factory=KinematicArm)
    obstacles: list[Obstacle] = field(default_factory=_default_obstacles)
    # The collision guard (null: none, as in the specification).
    collision: CollisionParams | None = field(default_factory=CollisionParams)
    meshcat: bool = True

    def initial_positions(self) -> np.ndarray:
        return np.deg2rad(self.initial_joint_angles_deg)


def LoadScenario(filename=None, *, data=None, text=None,
                 defaults: Scenario | None = None) -> Scenario:
    """A Scenario: ``defaults`` (the embedded default tour, as
    ``diagrams/simulation.yaml``, when None), then the YAML file
    ``filename`` or the YAML string ``data`` merged over it, then the YAML
    string ``text`` merged over that (the command line's
    ``--scenario-text``). Raises ValueError naming what was refused."""
    scenario = defaults if defaults is not None else Scenario()
    if filename is not None:
        path = Path(filename)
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
