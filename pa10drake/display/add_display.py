"""AddDisplay: pa10disp and its marks added to a builder for a scenario."""

import numpy as np

from pa10drake.display.force_markers import ForceMarkers
from pa10drake.display.pa10disp import Pa10Display
from pa10drake.display.taught_markers import DrawTargetPoses
from pa10drake.frames import frame_from_transform
from pa10drake.hardware.pa10vel import Pa10Hardware
from pa10drake.rmrc.move_command import MoveCommand
from pa10drake.teach.path_target import PathTarget
from pa10drake.scenario import CollisionParams, PressAndSlide, Waypoints


def AddDisplay(builder, systems, scenario, meshcat, workspace):
    """Adds pa10disp for ``scenario`` in ``meshcat`` on the diagram's
    SceneGraph (``systems``: AddRmrc's, their query_object in the diagram),
    drawing the arm, the target, the command's limits, the guard's pair,
    ``workspace`` (the reachable one) and, with the wrist sensor, the
    wrench (force_markers). Returns pa10disp."""
    arm = systems.arm_ports
    collision = scenario.collision or CollisionParams()
    limits = scenario.jinv.joint_limits
    display = builder.AddSystem(Pa10Display(
        meshcat, base_in_world=scenario.base_in_world.transform(),
        tool=scenario.tool.transform(), model=systems.model,
        safety_distance=collision.safety_distance_mm,
        influence_distance=collision.influence_distance_mm,
        held_margin=0.0 if limits is None else np.deg2rad(limits.margin_deg),
        workspace=workspace))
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
    _draw_target_poses(systems, scenario, meshcat)
    if systems.force is not None:
        _add_force_markers(builder, systems, scenario, meshcat)
    return display


def _draw_target_poses(systems, scenario, meshcat):
    """A waypoints target's poses as small triads, a path's as a line (a
    replay's taught ones among them)."""
    move = systems.move
    if isinstance(move, PathTarget):
        DrawTargetPoses(meshcat, move.path(move.CreateDefaultContext())
                        .frames, path=True)
    elif isinstance(move, MoveCommand) and isinstance(
            scenario.target, Waypoints) and scenario.target.poses:
        DrawTargetPoses(meshcat, move.waypoints(move.CreateDefaultContext()),
                        path=False)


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
