"""The start from the hand's pose: joint angles solved with Drake's
InverseKinematics, and what `pa10drake where` reports of a start."""

import dataclasses

import numpy as np

from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve
from pydrake.systems.framework import DiagramBuilder

from pa10drake.pa10 import FLANGE_FRAME_NAME, TOOL_BODY_NAME

# How closely the solved start must put the tool frame on the pose asked
# for: 0.01 mm and 0.01°.
POSITION_TOLERANCE_M = 1e-5
ORIENTATION_TOLERANCE_RAD = np.deg2rad(0.01)


@dataclasses.dataclass
class _World:
    """A private PA10 model of a scenario in a diagram of its own (the
    minimum-distance constraint queries its SceneGraph)."""
    plant: object
    scene_graph: object
    diagram: object
    context: object  # the diagram's
    plant_context: object

    def tool_in_world(self, X_FT, q) -> RigidTransform:
        self.plant.SetPositions(self.plant_context, q)
        return self.plant.GetFrameByName(FLANGE_FRAME_NAME).CalcPoseInWorld(
            self.plant_context) @ X_FT


def _world(scenario) -> _World:
    from pa10drake.scenario import KinematicArm
    from pa10drake.station import MakeModel
    model = MakeModel(dataclasses.replace(scenario, arm=KinematicArm()))
    builder = DiagramBuilder()
    builder.AddSystem(model.plant)
    builder.AddSystem(model.scene_graph)
    builder.Connect(model.plant.get_geometry_pose_output_port(),
                    model.scene_graph.get_source_pose_port(
                        model.plant.get_source_id()))
    builder.Connect(model.scene_graph.get_query_output_port(),
                    model.plant.get_geometry_query_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return _World(model.plant, model.scene_graph, diagram, context,
                  model.plant.GetMyMutableContextFromRoot(context))


def _touchable_geometries(world, scenario) -> list:
    inspector = world.scene_graph.model_inspector()
    names = {f"obstacle/{o.name}" for o in scenario.obstacles if o.touch}
    return [g for g in world.plant.GetCollisionGeometriesForBody(
        world.plant.world_body()) if inspector.GetName(g) in names]


def SolveInitialJointAngles(scenario) -> np.ndarray:
    """The joint angles (rad) that put the tool frame at
    ``scenario.initial_hand_pose`` (world frame), nearest
    ``initial_joint_angles_deg`` (the default posture unless set), within
    the joint limits and with every checked pair at least the collision
    guard's safety distance apart (the tool may touch a ``touch:``
    obstacle). ValueError with how near the tool gets when no such angles
    exist."""
    from pa10drake.station import ScenarioTransform
    world = _world(scenario)
    X_FT = ScenarioTransform(scenario.tool, "tool")
    X_WT = ScenarioTransform(scenario.initial_hand_pose, "initial_hand_pose")
    touchable = _touchable_geometries(world, scenario)
    if touchable:
        tool = world.plant.GetCollisionGeometriesForBody(
            world.plant.GetBodyByName(TOOL_BODY_NAME))
        world.scene_graph.collision_filter_manager(
            world.scene_graph.GetMyMutableContextFromRoot(world.context)
        ).Apply(CollisionFilterDeclaration().ExcludeBetween(
            GeometrySet(tool), GeometrySet(touchable)))
    nominal = np.deg2rad(scenario.initial_joint_angles_deg)
    safety = (scenario.collision.safety_distance_mm / 1000.0
              if scenario.collision is not None else 0.0)

    def solve(exact, guess):
        ik = InverseKinematics(world.plant, world.plant_context,
                               with_joint_limits=True)
        flange = world.plant.GetFrameByName(FLANGE_FRAME_NAME)
        W = world.plant.world_frame()
        p = X_WT.translation()
        if exact:
            ik.AddPositionConstraint(flange, X_FT.translation(), W,
                                     p - POSITION_TOLERANCE_M,
                                     p + POSITION_TOLERANCE_M)
            ik.AddOrientationConstraint(W, X_WT.rotation(), flange,
                                        X_FT.rotation(),
                                        ORIENTATION_TOLERANCE_RAD)
        else:
            ik.AddPositionCost(W, p, flange, X_FT.translation(),
                               1e4 * np.eye(3))
            ik.AddOrientationCost(W, X_WT.rotation(), flange,
                                  X_FT.rotation(), 1e2)
        if safety > 0:
            ik.AddMinimumDistanceLowerBoundConstraint(safety)
        q = ik.q()
        ik.prog().AddQuadraticErrorCost(1e-2 * np.eye(len(q)), nominal, q)
        ik.prog().SetInitialGuess(q, guess)
        result = Solve(ik.prog())
        return result.is_success(), result.GetSolution(q)

    found, q = solve(exact=True, guess=nominal)
    if found:
        return q
    # From far off the solver may miss what is there: the nearest it can
    # get (the pose as a cost, the limits and clearances still
    # constraints), which may be the pose itself.
    near, q = solve(exact=False, guess=nominal)
    X = world.tool_in_world(X_FT, q)
    off = 1000.0 * np.linalg.norm(X.translation() - X_WT.translation())
    turn = np.rad2deg((X.rotation().inverse() @ X_WT.rotation())
                      .ToAngleAxis().angle())
    if near and off <= 1000.0 * POSITION_TOLERANCE_M and \
            turn <= np.rad2deg(ORIENTATION_TOLERANCE_RAD):
        return q
    rpy = np.rad2deg(RollPitchYaw(X.rotation()).vector())
    raise ValueError(
        f"scenario: initial_hand_pose: out of reach within the joint limits "
        f"and {1000 * safety:g} mm from every checked pair: the nearest the "
        f"tool gets is {off:.1f} mm and {turn:.1f}° away (xyz_mm "
        f"{np.round(1000 * X.translation(), 1).tolist()}, rpy_deg "
        f"{np.round(rpy, 1).tolist()})" + ("" if near else
                                          ", and even that is not certain"))


def WhereReport(scenario) -> str:
    """`pa10drake where`: the start's joint angles and tool pose (world
    frame), every checked pair's clearance there, nearest first, and how
    far the tool point is from each obstacle it may touch."""
    from pa10drake.station import ScenarioTransform
    world = _world(scenario)
    q = scenario.initial_positions()
    X_FT = ScenarioTransform(scenario.tool, "tool")
    X = world.tool_in_world(X_FT, q)
    source = ("solved from initial_hand_pose"
              if scenario.initial_hand_pose is not None
              else "initial_joint_angles_deg")
    lines = [
        f"start ({source}): joints (deg) "
        + " ".join(f"{v:.2f}" for v in np.rad2deg(q)),
        f"tool frame (world): xyz_mm "
        + " ".join(f"{v:.1f}" for v in 1000 * X.translation())
        + "  rpy_deg "
        + " ".join(f"{v:.1f}" for v in
                   np.rad2deg(RollPitchYaw(X.rotation()).vector()))]
    query = world.scene_graph.get_query_output_port().Eval(
        world.scene_graph.GetMyContextFromRoot(world.context))
    inspector = query.inspector()
    touchable = set(_touchable_geometries(world, scenario))
    tool_geometries = set(world.plant.GetCollisionGeometriesForBody(
        world.plant.GetBodyByName(TOOL_BODY_NAME)))

    def label(geometry):
        body = world.plant.GetBodyFromFrameId(inspector.GetFrameId(geometry))
        return (inspector.GetName(geometry)
                if body.index() == world.plant.world_body().index()
                else body.name())

    nearest = {}
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(np.inf):
        if {pair.id_A, pair.id_B} & touchable and \
                {pair.id_A, pair.id_B} & tool_geometries:
            continue
        names = tuple(sorted((label(pair.id_A), label(pair.id_B))))
        nearest[names] = min(1000.0 * pair.distance,
                             nearest.get(names, np.inf))
    safety = (scenario.collision.safety_distance_mm
              if scenario.collision is not None else None)
    lines.append(f"clearance of every checked pair (safety "
                 f"{'none' if safety is None else f'{safety:g} mm'}):")
    for (a, b), d in sorted(nearest.items(), key=lambda item: item[1]):
        flag = "  < safety" if safety is not None and d < safety else ""
        lines.append(f"  {a} – {b}: {d:.1f} mm{flag}")
    to_point = query.ComputeSignedDistanceToPoint(X.translation(), np.inf)
    for geometry in sorted(touchable, key=inspector.GetName):
        nearest_point = [r for r in to_point if r.id_G == geometry][0]
        # Above: the surface's nearest point straight below the tool point.
        where = "above" if nearest_point.grad_W[2] > 0.99 else "from"
        lines.append(f"the tool point is {1000 * nearest_point.distance:.1f}"
                     f" mm {where} {inspector.GetName(geometry)} (touch: "
                     f"true)")
    return "\n".join(lines)
