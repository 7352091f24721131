"""The wired figure: targets reached in the world frame, limits kept,
redundancy, scenario loading."""

from pathlib import Path

import numpy as np
import pytest

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from dh_model import rotation_angle
from pa10drake.frames import compose_frames
from pa10drake.pa10 import POSITION_LIMITS, VELOCITY_LIMITS
from pa10drake.scenario import LoadScenario, Pose
from pa10drake.station import MakeRmrcDiagram
from pa10drake.systems import ForwardKinematics

REPO = Path(__file__).resolve().parent.parent


def world_tool_frame(scenario, q):
    fk = ForwardKinematics(tool=scenario.tool.frame())
    context = fk.CreateDefaultContext()
    fk.GetInputPort("th").FixValue(context, q)
    return compose_frames(scenario.base_in_world.frame(),
                          fk.GetOutputPort("frame").Eval(context))


def run_to_target(diagram, target, time_limit, joint_velocity=None):
    """Runs a fresh Context toward ``target`` until arrival or the time
    limit; returns (context, arrived)."""
    context = diagram.CreateDefaultContext()
    move = diagram.GetSubsystemByName("move")
    move.com_move(move.GetMyMutableContextFromRoot(context), target)
    if joint_velocity is not None:
        source = diagram.GetSubsystemByName("joint_velocity")
        source.get_mutable_source_value(
            source.GetMyMutableContextFromRoot(context)).set_value(
                joint_velocity)
    frm_ctrl = diagram.GetSubsystemByName("frm_ctrl")
    simulator = Simulator(diagram, context)

    def arrived(root_context):
        state = frm_ctrl.GetOutputPort("state").Eval(
            frm_ctrl.GetMyContextFromRoot(root_context))[0]
        if state > 0.5:
            return EventStatus.ReachedTermination(frm_ctrl, "arrived")
        return EventStatus.DidNothing()

    simulator.set_monitor(arrived)
    status = simulator.AdvanceTo(time_limit)
    return context, status.reason() == status.ReturnReason.kReachedTerminationCondition


def hand_error(diagram, context, target):
    frame = diagram.GetSubsystemByName("coord_trans").GetOutputPort(
        "out").Eval(diagram.GetSubsystemByName("coord_trans")
                    .GetMyContextFromRoot(context))
    position = np.linalg.norm(frame[9:] - target[9:])
    angle = rotation_angle(frame[:9].reshape(3, 3).T
                           @ np.asarray(target[:9]).reshape(3, 3))
    return position, angle


def logged(diagram, context, name):
    return diagram.GetSubsystemByName(f"log_{name}").FindLog(context)


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_random_world_targets_reached_within_limits(mode):
    scenario = LoadScenario()
    scenario.arm.kind = mode
    scenario.frm_ctrl.k_pv = 0.3
    diagram = MakeRmrcDiagram(scenario, log=True)
    q0 = scenario.initial_positions()
    rng = np.random.default_rng(20261214)
    reached = 0
    worst_position = worst_angle = 0.0
    trials = 50
    for _ in range(trials):
        target = world_tool_frame(scenario, q0 + rng.uniform(-0.15, 0.15, 7))
        context, arrived = run_to_target(diagram, target, time_limit=6.0)
        position, angle = hand_error(diagram, context, target)
        if arrived and position <= 2.0 and angle <= 0.01:
            reached += 1
            worst_position = max(worst_position, position)
            worst_angle = max(worst_angle, angle)
        log = logged(diagram, context, "th")
        th = log.data()
        assert np.all(np.abs(th) <= POSITION_LIMITS[:, None] + 1e-12)
        speed = np.abs(np.diff(th, axis=1)) / np.diff(log.sample_times())
        assert np.all(speed <= VELOCITY_LIMITS[:, None] * (1 + 1e-9))
    print(f"{mode}: {reached}/{trials} reached; worst {worst_position:.3f} mm"
          f", {worst_angle:.5f} rad")
    assert reached >= 0.95 * trials


def test_redundancy_joint_task_moves_arm_without_spoiling_hand():
    scenario = LoadScenario()
    scenario.frm_ctrl.k_pv = 0.3
    scenario.mixer.joint = [0.1] * 7
    diagram = MakeRmrcDiagram(scenario, log=True)
    q0 = scenario.initial_positions()
    target = world_tool_frame(scenario, q0)
    # Hold the hand where it is while the joint task asks E2 to turn.
    pull = np.array([0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0])
    context = diagram.CreateDefaultContext()
    diagram.GetSubsystemByName("move").com_move(
        diagram.GetSubsystemByName("move").GetMyMutableContextFromRoot(
            context), target)
    source = diagram.GetSubsystemByName("joint_velocity")
    source.get_mutable_source_value(
        source.GetMyMutableContextFromRoot(context)).set_value(pull)
    Simulator(diagram, context).AdvanceTo(3.0)
    th = logged(diagram, context, "th").data()
    position, angle = hand_error(diagram, context, target)
    # The arm moved in its null space ...
    null_motion = np.linalg.norm(th[:, -1] - q0)
    assert null_motion > 0.1
    # ... while the hand stayed put.
    print(f"redundancy: joints moved {null_motion:.3f} rad, hand error "
          f"{position:.3f} mm, {angle:.5f} rad")
    assert position < 2.0 and angle < 0.01

    # Without the joint task the arm stays still.
    scenario.mixer.joint = [0.0] * 7
    still = MakeRmrcDiagram(scenario, log=True)
    context = still.CreateDefaultContext()
    still.GetSubsystemByName("move").com_move(
        still.GetSubsystemByName("move").GetMyMutableContextFromRoot(context),
        target)
    Simulator(still, context).AdvanceTo(1.0)
    th = logged(still, context, "th").data()
    assert np.linalg.norm(th[:, -1] - q0) < 1e-6


def test_default_tour_visits_every_waypoint_in_order():
    scenario = LoadScenario()
    diagram = MakeRmrcDiagram(scenario, log=True)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(scenario.duration)
    context = simulator.get_context()
    state = logged(diagram, context, "state").data()[0]
    target = logged(diagram, context, "target").data()
    frame = logged(diagram, context, "frame").data()
    arrivals = np.flatnonzero(np.diff(state) > 0.5) + 1
    assert len(arrivals) >= len(scenario.waypoints)
    for k, pose in enumerate(scenario.waypoints):
        i = arrivals[k]
        np.testing.assert_allclose(target[:, i], pose.frame(), atol=1e-9)
        assert np.linalg.norm(frame[9:, i] - target[9:, i]) <= 1.0


def test_scenario_file_is_the_embedded_default():
    assert LoadScenario(REPO / "diagrams" / "simulation.yaml") == LoadScenario()


@pytest.mark.parametrize("name", sorted(
    p.name for p in (REPO / "diagrams").glob("*.yaml")))
def test_every_scenario_file_loads_and_steps(name):
    scenario = LoadScenario(REPO / "diagrams" / name)
    if scenario.arm.kind == "hardware":  # needs a driver: tests/test_hardware
        return
    from pydrake.geometry import Meshcat
    meshcat = Meshcat() if scenario.meshcat else None
    diagram = MakeRmrcDiagram(scenario, meshcat, log=True)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.05)
    th = diagram.GetSubsystemByName("log_th").FindLog(
        simulator.get_context()).data()
    assert np.all(np.isfinite(th)) and th.shape[1] >= 50


def test_scenario_refuses_bad_input():
    with pytest.raises(ValueError, match="unknown"):
        LoadScenario(data="no_such_field: 1\n")
    with pytest.raises(ValueError, match="frm_ctrl.v_m"):
        LoadScenario(data="frm_ctrl: {v_m: -5}\n")
    with pytest.raises(ValueError, match="arm.kind"):
        LoadScenario(data="arm: {kind: flying}\n")
    with pytest.raises(ValueError, match="initial_joint_angles_deg"):
        LoadScenario(data="initial_joint_angles_deg: [0, 120, 0, 0, 0, 0, 0]\n")
    with pytest.raises(ValueError, match=r"waypoints\[0\].xyz_mm"):
        LoadScenario(data="waypoints: [{xyz_mm: [1, .nan, 3]}]\n")
    with pytest.raises(ValueError, match="no such file"):
        LoadScenario("/nonexistent.yaml")


def test_diagram_names_follow_the_specification():
    diagram = MakeRmrcDiagram(LoadScenario())
    assert diagram.get_name() == "rmrc"
    names = {s.get_name() for s in diagram.GetSystems()}
    assert {"move", "frm_ctrl", "coord_trans", "pa10fk", "tr_jacob", "mixer",
            "jinv", "j_jacob", "vel_7dof"} <= names


def test_pose_frame_units():
    frame = Pose(xyz_mm=[1.0, 2.0, 3.0], rpy_deg=[0.0, 0.0, 90.0]).frame()
    np.testing.assert_allclose(frame[9:], [1, 2, 3])
    np.testing.assert_allclose(frame[:9], [0, -1, 0, 1, 0, 0, 0, 0, 1],
                               atol=1e-12)
