"""Scenarios: what a diagram is built from, loaded from YAML.

Loaded with Drake's ``yaml_load_typed`` into the dataclasses below; unknown
keys are refused. Lengths are in mm, angles in degrees (rpy: Drake's
RollPitchYaw, about the fixed x, y, z axes in turn).
"""

import dataclasses
from dataclasses import field
from pathlib import Path

import numpy as np

from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw

from pa10drake.frames import frame_from_transform
from pa10drake.pa10 import NUM_JOINTS, POSITION_LIMITS

ARM_KINDS = ("kinematic", "dynamic", "hardware")
JOINT_INPUTS = ("constant", "sliders", "posture", "elbow")
TARGET_INPUTS = ("waypoints", "sliders")
PRIORITIES = ("weighted", "strict")
DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"


@dataclasses.dataclass
class Pose:
    """A frame: position in mm, orientation as roll-pitch-yaw in degrees."""
    xyz_mm: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def transform(self) -> RigidTransform:
        return RigidTransform(RollPitchYaw(np.deg2rad(self.rpy_deg)),
                              np.asarray(self.xyz_mm) / 1000.0)

    def frame(self) -> np.ndarray:
        """The 12-value frame (mm)."""
        return frame_from_transform(self.transform())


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
class InverseParams:
    """jinv: "weighted" mixing (the specification's) or "strict" priority
    of the Cartesian rows over the joint rows; with ``joint_limits`` jinv
    keeps the joints ``limit_margin_deg`` inside their limits, approaching
    them with time constant ``limit_time_constant`` (s), and hands the
    motion a joint at its limit cannot make to the others."""
    priority: str = "weighted"
    joint_limits: bool = False
    limit_margin_deg: float = 1.0
    limit_time_constant: float = 0.2


@dataclasses.dataclass
class PostureParams:
    """The posture task (joint_input: posture): joint centring."""
    nominal_deg: list[float] = field(default_factory=lambda: [0.0] * 7)
    gain: float = 1.0


@dataclasses.dataclass
class ElbowParams:
    """The elbow-swivel task (joint_input: elbow): a sinusoidal swing of
    the arm angle about its start value."""
    amplitude_deg: float = 45.0
    period: float = 8.0
    gain: float = 2.0


@dataclasses.dataclass
class Arm:
    """Which arm the control diagram drives: a simulated one (kinematic,
    dynamic) or the real one through its driver (hardware, over LCM)."""
    kind: str = "kinematic"
    lcm_url: str = DEFAULT_LCM_URL
    # Hardware: seconds between commands; seconds to wait for the driver.
    command_period: float = 0.005
    wait_timeout: float = 5.0


def _default_waypoints():
    # A tour around the default start pose (tool at about 955 520 337 mm in
    # the world, rpy 0 0 75): up and across, out and tilted, in and
    # rolled, and back.
    return [
        Pose(xyz_mm=[950.0, 720.0, 500.0], rpy_deg=[0.0, 0.0, 105.0]),
        Pose(xyz_mm=[1100.0, 400.0, 300.0], rpy_deg=[15.0, 0.0, 75.0]),
        Pose(xyz_mm=[800.0, 300.0, 450.0], rpy_deg=[0.0, -20.0, 45.0]),
        Pose(xyz_mm=[950.0, 520.0, 340.0], rpy_deg=[0.0, 0.0, 75.0]),
    ]


@dataclasses.dataclass
class Scenario:
    """Everything MakeRmrcDiagram and the command line need."""
    time_step: float = 0.001
    duration: float = 30.0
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
    # What feeds j_jacob (the mixer's joint task): "constant" joint
    # velocities (rad/s, below), Meshcat "sliders" (joint teleoperation),
    # the "posture" task or the "elbow" swivel task.
    joint_input: str = "constant"
    joint_velocity: list[float] = field(
        default_factory=lambda: [0.0] * NUM_JOINTS)
    jinv: InverseParams = field(default_factory=InverseParams)
    posture: PostureParams = field(default_factory=PostureParams)
    elbow: ElbowParams = field(default_factory=ElbowParams)
    # Where frm_ctrl's target comes from: move with the "waypoints" below,
    # or Meshcat "sliders" for x y z roll pitch yaw (pose teleoperation,
    # which takes no waypoints).
    target_input: str = "waypoints"
    waypoints: list[Pose] = field(default_factory=_default_waypoints)
    dwell_time: float = 0.5
    loop_waypoints: bool = False
    arm: Arm = field(default_factory=Arm)
    meshcat: bool = True

    def initial_positions(self) -> np.ndarray:
        return np.deg2rad(self.initial_joint_angles_deg)


def _check(condition, message):
    if not condition:
        raise ValueError(f"scenario: {message}")


def _check_pose(pose: Pose, name: str):
    for key in ("xyz_mm", "rpy_deg"):
        values = np.asarray(getattr(pose, key), dtype=float)
        _check(values.shape == (3,) and np.all(np.isfinite(values)),
               f"{name}.{key} must be 3 finite numbers, got "
               f"{getattr(pose, key)}")


def ValidateScenario(scenario: Scenario) -> Scenario:
    """Returns ``scenario`` after checking every field; raises ValueError
    naming the field and the value otherwise."""
    _check(np.isfinite(scenario.time_step) and scenario.time_step > 0,
           f"time_step must be > 0, got {scenario.time_step}")
    _check(np.isfinite(scenario.duration) and scenario.duration > 0,
           f"duration must be > 0, got {scenario.duration}")
    q0 = np.asarray(scenario.initial_joint_angles_deg, dtype=float)
    _check(q0.shape == (NUM_JOINTS,) and np.all(np.isfinite(q0)),
           f"initial_joint_angles_deg must be {NUM_JOINTS} finite angles, "
           f"got {scenario.initial_joint_angles_deg}")
    _check(np.all(np.abs(np.deg2rad(q0)) <= POSITION_LIMITS),
           f"initial_joint_angles_deg {q0.tolist()} pass a software limit "
           f"{np.rad2deg(POSITION_LIMITS).round(1).tolist()}")
    _check_pose(scenario.base_in_world, "base_in_world")
    _check_pose(scenario.tool, "tool")
    for name in ("k_pv", "v_m", "k_pr", "tolerance"):
        value = getattr(scenario.frm_ctrl, name)
        _check(np.isfinite(value) and value > 0,
               f"frm_ctrl.{name} must be > 0, got {value}")
    for name, rows in (("cartesian", 6), ("joint", NUM_JOINTS)):
        w = np.asarray(getattr(scenario.mixer, name), dtype=float)
        _check(w.size in (1, rows) and np.all(np.isfinite(w))
               and np.all(w >= 0),
               f"mixer.{name} must be 1 or {rows} finite weights >= 0, got "
               f"{getattr(scenario.mixer, name)}")
    qdot = np.asarray(scenario.joint_velocity, dtype=float)
    _check(qdot.shape == (NUM_JOINTS,) and np.all(np.isfinite(qdot)),
           f"joint_velocity must be {NUM_JOINTS} finite numbers, got "
           f"{scenario.joint_velocity}")
    _check(scenario.joint_input in JOINT_INPUTS,
           f"joint_input must be one of {JOINT_INPUTS}, got "
           f"{scenario.joint_input!r}")
    _check(scenario.jinv.priority in PRIORITIES,
           f"jinv.priority must be one of {PRIORITIES}, got "
           f"{scenario.jinv.priority!r}")
    _check(isinstance(scenario.jinv.joint_limits, bool),
           f"jinv.joint_limits must be true or false, got "
           f"{scenario.jinv.joint_limits!r}")
    margin = scenario.jinv.limit_margin_deg
    _check(np.isfinite(margin) and 0 <= np.deg2rad(margin)
           < POSITION_LIMITS.min(),
           f"jinv.limit_margin_deg must be >= 0 and below the smallest "
           f"limit, got {margin}")
    _check(np.isfinite(scenario.jinv.limit_time_constant)
           and scenario.jinv.limit_time_constant > 0,
           f"jinv.limit_time_constant must be > 0, got "
           f"{scenario.jinv.limit_time_constant}")
    nominal = np.asarray(scenario.posture.nominal_deg, dtype=float)
    _check(nominal.shape == (NUM_JOINTS,) and np.all(np.isfinite(nominal))
           and np.all(np.abs(np.deg2rad(nominal)) <= POSITION_LIMITS),
           f"posture.nominal_deg must be {NUM_JOINTS} angles within the "
           f"limits, got {scenario.posture.nominal_deg}")
    for name, value in (("posture.gain", scenario.posture.gain),
                        ("elbow.period", scenario.elbow.period),
                        ("elbow.gain", scenario.elbow.gain)):
        _check(np.isfinite(value) and value > 0,
               f"{name} must be > 0, got {value}")
    _check(np.isfinite(scenario.elbow.amplitude_deg),
           f"elbow.amplitude_deg must be finite, got "
           f"{scenario.elbow.amplitude_deg}")
    _check(scenario.target_input in TARGET_INPUTS,
           f"target_input must be one of {TARGET_INPUTS}, got "
           f"{scenario.target_input!r}")
    _check(scenario.target_input != "sliders" or not scenario.waypoints,
           "target_input 'sliders' takes no waypoints (set waypoints: [])")
    for i, pose in enumerate(scenario.waypoints):
        _check_pose(pose, f"waypoints[{i}]")
    _check(np.isfinite(scenario.dwell_time) and scenario.dwell_time >= 0,
           f"dwell_time must be >= 0, got {scenario.dwell_time}")
    _check(scenario.arm.kind in ARM_KINDS,
           f"arm.kind must be one of {ARM_KINDS}, got {scenario.arm.kind!r}")
    for name in ("command_period", "wait_timeout"):
        value = getattr(scenario.arm, name)
        _check(np.isfinite(value) and value > 0,
               f"arm.{name} must be > 0, got {value}")
    return scenario


def LoadScenario(filename=None, data=None) -> Scenario:
    """Loads a Scenario from a YAML file or string; with neither, the
    embedded default (the tour of ``diagrams/simulation.yaml``)."""
    if filename is None and data is None:
        return ValidateScenario(Scenario())
    if filename is not None:
        path = Path(filename)
        if not path.is_file():
            raise ValueError(f"scenario: no such file {path}")
        data = path.read_text()
    try:
        scenario = yaml_load_typed(schema=Scenario, data=data)
    except RuntimeError as e:
        raise ValueError(f"scenario: {e}") from None
    return ValidateScenario(scenario)
