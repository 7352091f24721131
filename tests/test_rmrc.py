"""The wired figure: targets reached in the world frame, limits kept,
redundancy, scenario loading and the builder."""

from pathlib import Path

import numpy as np
import pytest

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from dh_model import rotation_angle
from pydrake.common.yaml import yaml_dump_typed
from pydrake.systems.framework import DiagramBuilder

import pa10drake.pa10
from pa10drake.frames import compose_frames, frame_from_transform
from pa10drake.pa10 import POSITION_LIMITS, VELOCITY_LIMITS
from pa10drake.scenario import (
    DynamicArm, HardwareArm, KinematicArm, LoadScenario, Pose)
from pa10drake.station import AddRmrc, BuildRmrcDiagram, MakeRmrcDiagram
from pa10drake.systems import ForwardKinematics

ARMS = {"kinematic": KinematicArm, "dynamic": DynamicArm}

REPO = Path(__file__).resolve().parent.parent


def world_tool_frame(scenario, q):
    fk = ForwardKinematics(tool=scenario.tool.transform())
    context = fk.CreateDefaultContext()
    fk.GetInputPort("th").FixValue(context, q)
    return compose_frames(frame_from_transform(
                              scenario.base_in_world.transform()),
                          fk.GetOutputPort("frame").Eval(context))


def run_to_target(build, target, time_limit, joint_velocity=None):
    """Runs a fresh Context of ``build``'s diagram toward ``target`` until
    arrival or the time limit; returns (context, arrived)."""
    context = build.diagram.CreateDefaultContext()
    move = build.systems.move
    move.com_move(move.GetMyMutableContextFromRoot(context), target)
    if joint_velocity is not None:
        source = build.systems.joint_task
        source.get_mutable_source_value(
            source.GetMyMutableContextFromRoot(context)).set_value(
                joint_velocity)
    frm_ctrl = build.systems.frm_ctrl
    simulator = Simulator(build.diagram, context)

    def arrived(root_context):
        state = frm_ctrl.GetOutputPort("state").Eval(
            frm_ctrl.GetMyContextFromRoot(root_context))[0]
        if state > 0.5:
            return EventStatus.ReachedTermination(frm_ctrl, "arrived")
        return EventStatus.DidNothing()

    simulator.set_monitor(arrived)
    status = simulator.AdvanceTo(time_limit)
    return context, status.reason() == status.ReturnReason.kReachedTerminationCondition


def hand_error(build, context, target):
    coord_trans = build.systems.coord_trans
    frame = coord_trans.GetOutputPort("out").Eval(
        coord_trans.GetMyContextFromRoot(context))
    position = np.linalg.norm(frame[9:] - target[9:])
    angle = rotation_angle(frame[:9].reshape(3, 3).T
                           @ np.asarray(target[:9]).reshape(3, 3))
    return position, angle


def logged(build, context, name):
    return build.loggers[name].FindLog(context)


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_random_world_targets_reached_within_limits(mode):
    scenario = LoadScenario()
    scenario.arm = ARMS[mode]()
    scenario.frm_ctrl.k_pv = 0.3
    build = BuildRmrcDiagram(scenario, log=True)
    q0 = scenario.initial_positions()
    rng = np.random.default_rng(20261214)
    reached = 0
    worst_position = worst_angle = 0.0
    trials = 50
    for _ in range(trials):
        target = world_tool_frame(scenario, q0 + rng.uniform(-0.15, 0.15, 7))
        context, arrived = run_to_target(build, target, time_limit=6.0)
        position, angle = hand_error(build, context, target)
        if arrived and position <= 2.0 and angle <= 0.01:
            reached += 1
            worst_position = max(worst_position, position)
            worst_angle = max(worst_angle, angle)
        log = logged(build, context, "th")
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
    build = BuildRmrcDiagram(scenario, log=True)
    q0 = scenario.initial_positions()
    target = world_tool_frame(scenario, q0)
    # Hold the hand where it is while the joint task asks E2 to turn.
    pull = np.array([0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0])
    context = build.diagram.CreateDefaultContext()
    move = build.systems.move
    move.com_move(move.GetMyMutableContextFromRoot(context), target)
    source = build.systems.joint_task
    source.get_mutable_source_value(
        source.GetMyMutableContextFromRoot(context)).set_value(pull)
    Simulator(build.diagram, context).AdvanceTo(3.0)
    th = logged(build, context, "th").data()
    position, angle = hand_error(build, context, target)
    # The arm moved in its null space ...
    null_motion = np.linalg.norm(th[:, -1] - q0)
    assert null_motion > 0.1
    # ... while the hand stayed put.
    print(f"redundancy: joints moved {null_motion:.3f} rad, hand error "
          f"{position:.3f} mm, {angle:.5f} rad")
    assert position < 2.0 and angle < 0.01

    # Without the joint task the arm stays still.
    scenario.mixer.joint = [0.0] * 7
    still = BuildRmrcDiagram(scenario, log=True)
    context = still.diagram.CreateDefaultContext()
    move = still.systems.move
    move.com_move(move.GetMyMutableContextFromRoot(context), target)
    Simulator(still.diagram, context).AdvanceTo(1.0)
    th = logged(still, context, "th").data()
    assert np.linalg.norm(th[:, -1] - q0) < 1e-6


def test_default_tour_visits_every_waypoint_in_order():
    scenario = LoadScenario()
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(scenario.duration)
    context = simulator.get_context()
    state = logged(build, context, "state").data()[0]
    target = logged(build, context, "target").data()
    frame = logged(build, context, "frame").data()
    arrivals = np.flatnonzero(np.diff(state) > 0.5) + 1
    assert len(arrivals) >= len(scenario.target.poses)
    for k, pose in enumerate(scenario.target.poses):
        i = arrivals[k]
        np.testing.assert_allclose(target[:, i],
                                   frame_from_transform(pose.transform()),
                                   atol=1e-9)
        assert np.linalg.norm(frame[9:, i] - target[9:, i]) <= 1.0


def test_scenario_file_is_the_embedded_default():
    assert yaml_dump_typed(LoadScenario(REPO / "diagrams" / "simulation.yaml")
                           ) == yaml_dump_typed(LoadScenario())


@pytest.mark.parametrize("name", sorted(
    p.name for p in (REPO / "diagrams").glob("*.yaml")))
def test_every_scenario_file_loads_and_steps(name):
    scenario = LoadScenario(REPO / "diagrams" / name)
    if isinstance(scenario.arm, HardwareArm):  # needs a driver: test_hardware
        return
    from pydrake.geometry import Meshcat
    meshcat = Meshcat() if scenario.meshcat else None
    build = BuildRmrcDiagram(scenario, meshcat, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(0.05)
    th = build.loggers["th"].FindLog(simulator.get_context()).data()
    assert np.all(np.isfinite(th)) and th.shape[1] >= 50


def test_scenario_refuses_unknown_keys_and_tags():
    with pytest.raises(ValueError, match="no_such_field"):
        LoadScenario(data="no_such_field: 1\n")
    with pytest.raises(ValueError, match="'Flying'.*'arm'"):
        LoadScenario(data="arm: !Flying {}\n")
    # Only the chosen option's fields: a kinematic arm has no LCM.
    with pytest.raises(ValueError, match="lcm"):
        LoadScenario(data="arm: !KinematicArm {lcm: {lcm_url: 'memq://'}}\n")
    with pytest.raises(ValueError, match="dwell_time"):
        LoadScenario(data="target: !PoseTeleop {dwell_time: 1}\n")
    with pytest.raises(ValueError, match="no such file"):
        LoadScenario("/nonexistent.yaml")
    with pytest.raises(ValueError, match=r"--scenario-text.*nonsense"):
        LoadScenario(text="{nonsense: 1}")


@pytest.mark.parametrize("text, field", [
    ("frm_ctrl: {v_m: -5}", "frm_ctrl.*v_m"),
    ("mixer: {joint: [1, 2]}", "mixer"),
    ("jinv: {priority: fastest}", "jinv: priority"),
    ("jinv: {joint_limits: {margin_deg: -1}}", "jinv: joint_limits.margin_deg"),
    ("jinv: {joint_limits: {time_constant: 0}}",
     "jinv: limit_time_constant"),
    ("initial_joint_angles_deg: [0, 120, 0, 0, 0, 0, 0]",
     "initial_joint_angles_deg: vel_7dof: initial position of S2"),
    ("target: !Waypoints {poses: [{xyz_mm: [1, .nan, 3]}]}",
     r"target.poses\[0\]: xyz_mm"),
    ("target: !Waypoints {dwell_time: -1}", "target: move: dwell_time"),
    ("base_in_world: {rpy_deg: [0, .inf, 0]}", "base_in_world: rpy_deg"),
    ("joint_task: !Posture {gain: 0}", "joint_task: posture: gain"),
    ("joint_task: !ElbowSwing {period: 0}", "joint_task: elbow: period"),
    ("joint_task: !JointVelocities {velocity: [1, 2]}", "joint_task"),
    ("arm: !HardwareArm {command_period: 0}",
     "arm: pa10vel: command_period"),
    ("arm: !HardwareArm {wait_timeout: -1}", "arm: pa10vel: wait_timeout"),
    ("{arm: !DynamicArm {}, time_step: 0}", "time_step"),
])
def test_builder_refuses_bad_values_naming_the_field(text, field):
    scenario = LoadScenario(text=text)
    with pytest.raises(ValueError, match=f"^scenario: {field}"):
        MakeRmrcDiagram(scenario)


def test_scenario_text_is_merged_over_the_file():
    scenario = LoadScenario(
        REPO / "diagrams" / "hardware.yaml",
        text="{arm: !HardwareArm {command_period: 0.01}, frm_ctrl: {v_m: 50}}")
    assert scenario.arm.command_period == 0.01
    assert scenario.arm.lcm.lcm_url == "udpm://239.255.76.67:7667?ttl=0"
    assert scenario.frm_ctrl.v_m == 50 and scenario.frm_ctrl.k_pr == 200
    assert len(scenario.target.poses) == 4
    # A new tag replaces the option with that option's defaults.
    assert isinstance(LoadScenario(text="arm: !DynamicArm {}").arm,
                      DynamicArm)


@pytest.mark.parametrize("arm", [KinematicArm, DynamicArm])
def test_one_pa10_model_per_build_shared_by_every_system(arm, monkeypatch):
    parses = []
    add_pa10 = pa10drake.pa10.AddPa10
    monkeypatch.setattr(pa10drake.pa10, "AddPa10",
                        lambda *a, **k: parses.append(1) or add_pa10(*a, **k))
    from pydrake.geometry import Meshcat
    scenario = LoadScenario(REPO / "diagrams" / "elbow_swing.yaml")
    scenario.arm = arm()
    builder = DiagramBuilder()
    systems = AddRmrc(builder, scenario)
    assert len(parses) == 1
    plant = systems.model.plant
    assert systems.pa10fk.plant() is plant
    assert systems.joint_task._plant is plant
    if arm is DynamicArm:
        assert systems.arm.plant() is plant
    build = BuildRmrcDiagram(scenario, Meshcat())
    assert len(parses) == 2  # one more build, one more model
    # pa10disp has no accessor for its tool_fk.
    assert build.display.GetSubsystemByName("tool_fk").plant() is \
        build.systems.pa10fk.plant()


def test_diagram_names_follow_the_specification():
    diagram = MakeRmrcDiagram(LoadScenario())
    assert diagram.get_name() == "rmrc"
    names = {s.get_name() for s in diagram.GetSystems()}
    assert {"move", "frm_ctrl", "coord_trans", "pa10fk", "tr_jacob", "mixer",
            "jinv", "j_jacob", "vel_7dof"} <= names


def test_pose_units():
    frame = frame_from_transform(
        Pose(xyz_mm=[1.0, 2.0, 3.0], rpy_deg=[0.0, 0.0, 90.0]).transform())
    np.testing.assert_allclose(frame[9:], [1, 2, 3])
    np.testing.assert_allclose(frame[:9], [0, -1, 0, 1, 0, 0, 0, 0, 1],
                               atol=1e-12)


def readme_scenario_blocks():
    """The ```yaml blocks of the scenario reference, docs/scenarios.md."""
    text = (REPO / "docs" / "scenarios.md").read_text()
    return [block.split("```")[0] for block in text.split("```yaml\n")[1:]]


def test_every_readme_scenario_block_is_a_complete_file_that_builds():
    """Every block of docs/scenarios.md (the README links it) loads and
    builds; the first is the default scenario written out."""
    from pydrake.geometry import Meshcat
    from pydrake.lcm import DrakeLcm
    blocks = readme_scenario_blocks()
    assert len(blocks) >= 10  # the full file, 3 arms, 4 joint tasks, ...
    meshcat = Meshcat()
    for block in blocks:
        scenario = LoadScenario(data=block)
        diagram = MakeRmrcDiagram(scenario, meshcat, lcm=DrakeLcm("memq://"))
        assert diagram.get_name() == "rmrc", block
        meshcat.DeleteAddedControls()
    first = LoadScenario(data=blocks[0])
    assert yaml_dump_typed(first) == yaml_dump_typed(LoadScenario())
