"""PA10-7C constants and plant construction.

The numbers here are the vendor's (functional specification table 2-1); the
model file ``models/pa10.urdf`` carries the same limits and records where its
masses and inertias come from.
"""

import dataclasses
from pathlib import Path

import numpy as np

from pydrake.geometry import (
    AddContactMaterial, Capsule, CollisionFilterDeclaration, GeometrySet,
    ProximityProperties, SceneGraph)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.plant import CoulombFriction
from pydrake.multibody.tree import (
    ModelInstanceIndex, PdControllerGains, RotationalInertia, SpatialInertia,
    WeldJoint)

JOINT_NAMES = ("S1", "S2", "S3", "E1", "E2", "W1", "W2")
NUM_JOINTS = len(JOINT_NAMES)

# Software limits (rad), symmetric about zero.
POSITION_LIMITS = np.deg2rad([177.0, 94.0, 174.0, 137.0, 255.0, 165.0, 255.0])
# Maximum joint speeds (rad/s).
VELOCITY_LIMITS = np.array([1.0, 1.0, 1.0, 2.0, 2 * np.pi, 2 * np.pi, 2 * np.pi])

# Acceleration limits (rad/s^2) of commanded velocities: our choice, about
# what the PA10's servo amplifiers deliver without saturating (not vendor
# data). The driver and the simulator's dynamic mode both use them.
ACCELERATION_LIMITS = np.array([5.0, 5.0, 8.0, 8.0, 20.0, 20.0, 20.0])

# The velocity servo's tracking time constant (s): each joint's speed
# follows its command to first order with it. Our choice, a stiff velocity
# loop of about 10 Hz bandwidth; one number for the driver's emulated arm
# and the dynamic arm's servo, so that the two lag alike.
VELOCITY_TRACKING_TIME_CONSTANT = 0.015

# Vendor link lengths (mm).
SHOULDER_HEIGHT_MM = 317.0
UPPER_ARM_MM = 450.0
FOREARM_MM = 480.0
WRIST_MM = 80.0

FLANGE_FRAME_NAME = "flange"
BASE_FRAME_NAME = "base"
# The tool is a body of its own, welded to the flange by the wrist
# force/torque sensor's joint: Drake reports that weld's reaction (the
# force on the tool at the flange, in the flange frame), and the tool's
# mass, contacts and pushes all pass through it.
TOOL_BODY_NAME = "tool"
FORCE_SENSOR_JOINT_NAME = "ft_sensor"

# Contact (the dynamic arm's discrete plant: Drake's default lagged
# approximation, point contact as hydroelastic's fallback): the tool and the
# obstacles each get this point stiffness (N/m; Drake combines the two in
# series, so a touch is 1e5 N/m: 0.1 mm under 10 N), Hunt-Crossley
# dissipation (s/m) and Coulomb friction.
CONTACT_STIFFNESS = 2.0e5
CONTACT_DISSIPATION = 50.0
CONTACT_FRICTION = 0.2

# The tool's collision shape: a capsule of this radius (m) along the line
# from the flange to the tool point, from TOOL_CLEARANCE beyond the flange
# face (the W2 housing, link7, encloses what is nearer) to the tool point
# (our choice: a slim gripper or pointer; a tool shorter than 50 mm has no
# shape of its own).
TOOL_RADIUS = 0.02
TOOL_CLEARANCE = 0.01
# Bodies whose collision shapes always overlap or touch, never checked: the
# wrist's W1 housing (link5) and W2 (link7) are 40 mm apart, and the tool
# (on the flange) starts just beyond link7, 40 mm from link6.
UNCHECKED_BODY_PAIRS = (("link5", "link7"), ("link6", TOOL_BODY_NAME))
OBSTACLE_COLOUR = np.array([0.55, 0.45, 0.35, 0.6])
# The tool's capsule is drawn too (it is what touches, and what the mouse
# grabs to push the force loop).
TOOL_COLOUR = np.array([0.30, 0.30, 0.33, 1.0])


def CheckedJointAngles(q, *, what: str, limits=POSITION_LIMITS) -> np.ndarray:
    """``q`` as 7 finite angles (rad) within ``limits``, or ValueError
    naming ``what``, the joint and its limit."""
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.size != NUM_JOINTS or not np.isfinite(q).all():
        raise ValueError(f"{what}: initial positions must be {NUM_JOINTS} "
                         f"finite angles (rad), got {q}")
    outside = np.flatnonzero(np.abs(q) > limits)
    if outside.size:
        i = outside[0]
        raise ValueError(
            f"{what}: initial position of {JOINT_NAMES[i]} (joint {i}) "
            f"{np.rad2deg(q[i]):.2f} deg is outside its software limit "
            f"±{np.rad2deg(limits[i]):.2f} deg")
    return q


def stopping_speed(distance, acceleration, period):
    """The fastest velocity (per joint) from which a joint commanded at it
    this step, then slower by ``acceleration · period`` every step until
    zero, travels at most ``distance``.

    In units of a·dt for speed and a·dt² for distance D, the steps x, x − 1,
    …, x − n (n = floor x) cover (n + 1) x − n (n + 1) / 2 = D.
    """
    speed_step = acceleration * period
    D = np.maximum(distance, 0.0) / (speed_step * period)
    n = np.floor(np.sqrt(0.25 + 2.0 * D) - 0.5)
    return speed_step * (D + 0.5 * n * (n + 1)) / (n + 1)


def ModelDirectory() -> Path:
    """The directory holding ``pa10.urdf`` and ``package.xml``.

    In a checkout it is ``models/`` beside the package; in an installed wheel
    it is ``pa10drake/models``.
    """
    here = Path(__file__).resolve().parent
    for candidate in (here / "models", here.parent / "models"):
        if (candidate / "pa10.urdf").is_file():
            return candidate
    raise FileNotFoundError(
        f"pa10.urdf not found in {here / 'models'} or {here.parent / 'models'}")


def ModelFile() -> Path:
    """The PA10-7C model file."""
    return ModelDirectory() / "pa10.urdf"


def AddPa10(plant: MultibodyPlant, *, name: str = "pa10",
            X_WB: RigidTransform | None = None) -> ModelInstanceIndex:
    """Adds a PA10 to an unfinalized ``plant`` with its base welded to the
    world frame (at ``X_WB``, identity by default), and returns its model
    instance."""
    parser = Parser(plant)
    parser.SetAutoRenaming(True)
    parser.package_map().AddPackageXml(str(ModelDirectory() / "package.xml"))
    (instance,) = parser.AddModels(str(ModelFile()))
    if name != "pa10":
        plant.RenameModelInstance(instance, name)
    plant.WeldFrames(plant.world_frame(),
                     plant.GetFrameByName(BASE_FRAME_NAME, instance),
                     X_WB if X_WB is not None else RigidTransform())
    return instance


def MakePa10Plant(time_step: float = 0.0) -> MultibodyPlant:
    """A finalized MultibodyPlant holding one PA10, base welded to the world.

    The world frame is the PA10 base frame; the frame ``flange`` is the
    mechanical interface; the joints are named S1..W2.
    """
    plant = MultibodyPlant(time_step=time_step)
    AddPa10(plant)
    plant.Finalize()
    return plant


@dataclasses.dataclass
class Pa10Model:
    """One parsed PA10 for a whole diagram: a finalized ``plant`` whose
    frame ``base`` is welded at ``base_in_world`` in its world, registered
    with ``scene_graph`` (not yet in any diagram: the system that draws or
    queries the geometry adds it). Systems that need the kinematics share
    the plant, each with its own plant Context in its own Context."""
    plant: MultibodyPlant
    scene_graph: SceneGraph | None  # None: made without geometry
    instance: ModelInstanceIndex


def MakePa10Model(*, base_in_world: RigidTransform | None = None,
                  time_step: float = 0.0, servoed: bool = False,
                  tool: RigidTransform | None = None, tool_mass: float = 0.0,
                  tool_com=(0.0, 0.0, 0.0),
                  obstacles=(), geometry: bool = True) -> Pa10Model:
    """Parses the PA10 once into a Pa10Model. ``time_step`` > 0 makes the
    plant discrete (the dynamic arm steps it); ``servoed`` declares its
    joint actuators PD-controlled (with placeholder gains, which the
    dynamic arm sets from the mass matrix: Drake reads them every step).
    ``tool``, ``tool_mass``, ``tool_com`` and ``obstacles`` are as in
    AddPa10CollisionWorld; the
    UNCHECKED_BODY_PAIRS are filtered out. ``geometry=False`` registers no SceneGraph at all (a
    plant only for kinematics or dynamics without contact)."""
    scene_graph = SceneGraph() if geometry else None
    plant = MultibodyPlant(time_step=time_step)
    plant.set_name("plant")
    if geometry:
        plant.RegisterAsSourceForSceneGraph(scene_graph)
    instance = AddPa10(plant, X_WB=base_in_world)
    if servoed:
        for name in JOINT_NAMES:
            plant.GetJointActuatorByName(f"{name}_motor").set_controller_gains(
                PdControllerGains(p=1.0, d=1.0))
    AddPa10CollisionWorld(plant, instance, tool=tool, tool_mass=tool_mass,
                          tool_com=tool_com, obstacles=obstacles)
    plant.Finalize()
    if not geometry:
        return Pa10Model(plant=plant, scene_graph=None, instance=instance)
    FilterPa10Collisions(plant, scene_graph, instance)
    return Pa10Model(plant=plant, scene_graph=scene_graph, instance=instance)


def AddPa10CollisionWorld(plant: MultibodyPlant, instance: ModelInstanceIndex,
                          *, tool: RigidTransform | None = None,
                          tool_mass: float = 0.0, tool_com=(0.0, 0.0, 0.0),
                          obstacles=()) -> None:
    """Adds, on an unfinalized ``plant`` holding the PA10 ``instance``, the
    tool body (TOOL_BODY_NAME: ``tool_mass`` kg at ``tool_com``, m in the
    flange frame) welded to the flange by the force/torque sensor's joint
    FORCE_SENSOR_JOINT_NAME, its capsule (collision and visual; TOOL_RADIUS, from
    TOOL_CLEARANCE beyond the flange to the tool point of ``tool``, the tool
    frame in the flange frame) and the ``obstacles``, a sequence of (name,
    Shape, pose in the world), fixed to the world, drawn and collided
    with."""
    # The tool's load on the sensor: a point mass at its centre of gravity.
    tool_body = plant.AddRigidBody(
        TOOL_BODY_NAME, instance, SpatialInertia.MakeFromCentralInertia(
            float(tool_mass), np.asarray(tool_com, dtype=float),
            RotationalInertia(0.0, 0.0, 0.0)) if tool_mass > 0
        else SpatialInertia.Zero())
    plant.AddJoint(WeldJoint(
        FORCE_SENSOR_JOINT_NAME, plant.GetFrameByName(FLANGE_FRAME_NAME,
                                                      instance),
        tool_body.body_frame(), RigidTransform()))
    proximity = ProximityProperties()
    AddContactMaterial(dissipation=CONTACT_DISSIPATION,
                       point_stiffness=CONTACT_STIFFNESS,
                       friction=CoulombFriction(CONTACT_FRICTION,
                                                CONTACT_FRICTION),
                       properties=proximity)
    # The capsule's segment runs from ``start`` to ``end`` along the line:
    # its surface from TOOL_CLEARANCE beyond the flange to the tool point.
    start = TOOL_RADIUS + TOOL_CLEARANCE
    reach = 0.0 if tool is None else float(np.linalg.norm(tool.translation()))
    end = reach - TOOL_RADIUS
    if end > start:
        axis = tool.translation() / reach
        # The capsule's axis is its z: turn z onto the flange→tool line.
        X_FC = RigidTransform(_rotation_taking_z_to(axis),
                              axis * (start + end) / 2)
        plant.RegisterCollisionGeometry(
            tool_body, X_FC, Capsule(TOOL_RADIUS, end - start), "tool",
            proximity)
        plant.RegisterVisualGeometry(
            tool_body, X_FC, Capsule(TOOL_RADIUS, end - start), "tool",
            TOOL_COLOUR)
    for name, shape, X_WO in obstacles:
        plant.RegisterCollisionGeometry(plant.world_body(), X_WO, shape,
                                        f"obstacle/{name}", proximity)
        plant.RegisterVisualGeometry(plant.world_body(), X_WO, shape,
                                     f"obstacle/{name}", OBSTACLE_COLOUR)


def FilterPa10Collisions(plant: MultibodyPlant, scene_graph: SceneGraph,
                         instance: ModelInstanceIndex) -> None:
    """Excludes the UNCHECKED_BODY_PAIRS of the PA10 ``instance`` (on the
    finalized ``plant``) from ``scene_graph``'s collision queries."""
    filters = scene_graph.collision_filter_manager()
    for a, b in UNCHECKED_BODY_PAIRS:
        filters.Apply(CollisionFilterDeclaration().ExcludeBetween(
            *(GeometrySet(plant.GetCollisionGeometriesForBody(
                plant.GetBodyByName(body, instance))) for body in (a, b))))

def _rotation_taking_z_to(axis) -> RotationMatrix:
    z = np.asarray(axis, dtype=float)
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return RotationMatrix(np.column_stack([x, np.cross(z, x), z]))
