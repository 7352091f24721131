"""AddCollisionGuard: the collision guard added to a builder from the
scenario's collision settings and obstacles."""

from pa10drake.guard.collision_guard import CollisionGuard, PairWords
from pa10drake.scenario import HardwareArm, ScenarioField


def AddCollisionGuard(builder, scenario, model, jinv, *, command, y_jacob,
                      th) -> CollisionGuard:
    """Adds the guard for ``scenario.collision`` on ``model`` (the diagram's
    PA10 model: its plant and SceneGraph, with the scenario's obstacles):
    ``command`` (jinv's joint velocities) in, bounded by the pairs' distances
    at ``th`` (the arm's angles), solved again through ``jinv`` on the
    rows ``y_jacob`` (the mixer's); touchable obstacles are left out. A
    simulation that starts with a pair inside the safety distance is
    refused (the real arm starts where it is: the guard recovers from
    there). Returns the guard; its ``vel`` is the guarded command."""
    touchable = [f"obstacle/{obstacle.name}"
                 for obstacle in scenario.obstacles if obstacle.touch]
    with ScenarioField("collision"):
        guard = builder.AddSystem(CollisionGuard(
            model.plant, model.scene_graph, jinv,
            safety_distance=scenario.collision.safety_distance_mm,
            influence_distance=scenario.collision.influence_distance_mm,
            touchable=touchable))
    if not isinstance(scenario.arm, HardwareArm):
        _check_start_clearance(guard, scenario)
    builder.Connect(command, guard.GetInputPort("vel"))
    builder.Connect(y_jacob, guard.GetInputPort("y_jacob"))
    builder.Connect(th, guard.GetInputPort("th"))
    return guard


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
