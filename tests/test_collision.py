"""The collision guard: clearance kept to obstacles and within the arm,
the motion along an obstacle continued, nothing changed far from all."""

import os

import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, given, seed, settings, strategies as st

from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator

from emulated_driver import HardwareWithEmulatedDriver
from pa10drake.scenario import (
    Box, DynamicArm, JointLimits, JointVelocities,
    KinematicArm, LoadScenario, Obstacle, Pose, Sphere)
from pa10drake.frames import frame_from_transform
from pa10drake.station import (
    BuildRmrcDiagram, MakeRmrcDiagram, StartHandFrame)

TABLE_TOP_MM = 100.0
SAFETY_MM = 20.0
UNDER_THE_TABLE = Pose(xyz_mm=[900.0, 450.0, 50.0], rpy_deg=[0.0, 0.0, 75.0])


def run(scenario, duration, root=None):
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    return {name: build.loggers[name].FindLog(context).data()
            for name in ("th", "vel", "frame", "min_distance",
                         "active_constraints")}


@pytest.mark.parametrize("arm", [KinematicArm, DynamicArm])
def test_a_target_under_the_table_stops_the_tool_above_it_and_slides(arm):
    scenario = LoadScenario()
    scenario.arm = arm()
    scenario.target.poses = [UNDER_THE_TABLE]
    log = run(scenario, 6.0)
    tool = log["frame"][9:]
    print(f"{arm.__name__}: tool ends at {tool[:, -1].round(2)} mm, lowest "
          f"{tool[2].min():.3f} mm, smallest clearance "
          f"{log['min_distance'].min():.3f} mm")
    # The tool (pointing down, its capsule ending at the tool point) stops
    # the safety distance above the table top, never below ...
    assert tool[2].min() >= TABLE_TOP_MM + SAFETY_MM - 1.0
    assert tool[2, -1] == pytest.approx(TABLE_TOP_MM + SAFETY_MM, abs=1.0)
    # ... and has slid over to the point above the target.
    np.testing.assert_allclose(tool[:2, -1], UNDER_THE_TABLE.xyz_mm[:2],
                               atol=1.0)
    assert log["min_distance"].min() >= SAFETY_MM - 0.5
    assert log["active_constraints"].max() >= 1
    assert log["active_constraints"].min() >= 0  # never stopped


def test_folding_the_wrist_stops_the_tool_at_the_safety_distance():
    # A constant joint task turning W1 at 1 rad/s folds the tool toward the
    # forearm (self-collision between non-adjacent bodies).
    scenario = LoadScenario()
    scenario.mixer.cartesian = [0.0] * 6
    scenario.mixer.joint = [1.0] * 7
    scenario.joint_task = JointVelocities(velocity=[0, 0, 0, 0, 0, 1.0, 0])
    log = run(scenario, 3.0)
    w1 = np.rad2deg(log["th"][5])
    print(f"W1 from 60 deg stops at {w1[-1]:.1f} deg (limit 165), "
          f"clearance {log['min_distance'][0, -1]:.3f} mm")
    assert w1[-1] < 150.0  # held well before its limit
    assert log["min_distance"][0, -1] == pytest.approx(SAFETY_MM, abs=0.5)
    assert log["min_distance"].min() >= SAFETY_MM - 0.5


def test_folding_the_elbow_stops_the_forearm_at_the_safety_distance():
    # E1 at its 137° limit leaves the forearm's W1 housing (link5) 29 mm
    # from the upper arm (link3): with a 40 mm safety distance a constant
    # joint task folding E1 at 1 rad/s is stopped by the upper arm, before
    # the limit. No tool: the default one passes 25 mm from the W1 housing.
    scenario = LoadScenario()
    scenario.tool = Pose()
    scenario.collision.safety_distance_mm = 40.0
    scenario.mixer.cartesian = [0.0] * 6
    scenario.mixer.joint = [1.0] * 7
    scenario.joint_task = JointVelocities(velocity=[0, 0, 0, 1.0, 0, 0, 0])
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(3.0)
    context = simulator.get_context()
    e1 = np.rad2deg(build.loggers["th"].FindLog(context).data()[3])
    distance = build.loggers["min_distance"].FindLog(context).data()[0]
    guard = build.systems.guard
    closest = guard.GetOutputPort("closest_pair").Eval(
        guard.GetMyContextFromRoot(context))
    print(f"E1 from 90 deg stops at {e1[-1]:.1f} deg (limit 137), "
          f"clearance {distance[-1]:.3f} mm")
    assert e1[-1] < 136.0  # held before its limit
    assert e1[-1] > 120.0  # by the upper arm, not by something far away
    assert distance[-1] == pytest.approx(40.0, abs=0.5)
    assert distance.min() >= 40.0 - 0.5
    assert closest[0] == pytest.approx(distance[-1])
    # The nearest pair: the upper arm (link3) and the forearm (link5).
    assert set(guard.nearest_bodies(guard.GetMyContextFromRoot(context))) \
        == {"link3", "link5"}


def test_far_from_everything_the_guard_changes_no_bit():
    # The default tour never comes within reach of a damper: the joint
    # velocities are those of the diagram without the guard, to the bit.
    guarded = run(LoadScenario(), 8.0)
    scenario = LoadScenario()
    scenario.collision = None
    free = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(free.diagram)
    simulator.AdvanceTo(8.0)
    context = simulator.get_context()
    for name in ("th", "vel"):
        np.testing.assert_array_equal(
            guarded[name], free.loggers[name].FindLog(context).data())
    assert guarded["active_constraints"].max() == 0


@pytest.mark.parametrize("text, field", [
    ("obstacles: [{shape: !Box {size_mm: [100, 0, 100]}}]",
     r"obstacles\[0\].shape: size_mm"),
    ("obstacles: [{shape: !Sphere {radius_mm: -1}}]",
     r"obstacles\[0\].shape: lengths"),
    ("obstacles: [{pose: {xyz_mm: [0, .nan, 0]}}]",
     r"obstacles\[0\].pose: xyz_mm"),
    ("obstacles: [{name: a}, {name: a, pose: {xyz_mm: [0, 0, 900]}}]",
     r"obstacles\[1\].name"),
    ("collision: {safety_distance_mm: 50, influence_distance_mm: 40}",
     "collision: guard: influence_distance_mm"),
])
def test_bad_obstacles_and_guard_settings_name_the_field(text, field):
    with pytest.raises(ValueError, match=f"^scenario: {field}"):
        MakeRmrcDiagram(LoadScenario(text=text))


def test_an_unknown_shape_is_refused_at_load():
    with pytest.raises(ValueError, match="'Cone'"):
        LoadScenario(text="obstacles: [{shape: !Cone {}}]")


def test_the_real_arm_stops_above_the_table_too():
    # The hardware diagram with the emulated driver: the guard works on the
    # measured angles.
    scenario = LoadScenario("diagrams/hardware.yaml")
    scenario.target.poses = [UNDER_THE_TABLE]
    scenario.meshcat = False
    simulator, build, _ = HardwareWithEmulatedDriver(scenario)
    simulator.AdvanceTo(6.0)
    context = simulator.get_context()
    tool = build.loggers["frame"].FindLog(context).data()[9:]
    distance = build.loggers["min_distance"].FindLog(context).data()
    print(f"real arm: tool ends at {tool[:, -1].round(2)} mm, smallest "
          f"clearance {distance.min():.3f} mm")
    assert tool[2].min() >= TABLE_TOP_MM + SAFETY_MM - 1.0
    assert tool[2, -1] == pytest.approx(TABLE_TOP_MM + SAFETY_MM, abs=1.0)


def meshcat_visible(meshcat, path):
    return msgpack.unpackb(meshcat._GetPackedProperty(path, "visible"))[
        "value"]


def test_meshcat_draws_the_obstacles_and_the_closest_pair():
    # The scene tree Meshcat holds: the obstacles among the arm's drawing,
    # and the guard's closest pair, red once held at the safety distance,
    # hidden without the guard.
    meshcat = Meshcat()
    scenario = LoadScenario()
    scenario.obstacles.append(Obstacle(
        name="post", shape=Box(size_mm=[50.0, 50.0, 300.0]),
        pose=Pose(xyz_mm=[300.0, 600.0, 250.0])))
    scenario.target.poses = [UNDER_THE_TABLE]
    build = BuildRmrcDiagram(scenario, meshcat)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(4.0)
    for name in ("table", "post"):
        assert meshcat.HasPath(f"pa10disp/arm/obstacle/{name}"), name
    guard = build.systems.guard
    closest = guard.GetOutputPort("closest_pair").Eval(
        guard.GetMyContextFromRoot(simulator.get_context()))
    # The tool point held above the table: the pair's points 20 mm apart,
    # one on the table top.
    assert closest[0] == pytest.approx(SAFETY_MM, abs=0.5)
    assert np.linalg.norm(closest[1:4] - closest[4:]) == pytest.approx(
        closest[0], abs=1e-6)
    assert min(closest[3], closest[6]) == pytest.approx(TABLE_TOP_MM,
                                                        abs=1e-6)
    assert meshcat_visible(meshcat, "pa10disp/closest_pair")
    rod = msgpack.unpackb(meshcat._GetPackedObject(
        "pa10disp/closest_pair/rod/bar"))
    colour = rod["object"]["materials"][0]["color"]
    assert colour == 0xE50000  # red: held at the safety distance
    # A ball at each witness point, redrawn when an end moves by more than
    # 0.5 mm.
    ends = [msgpack.unpackb(meshcat._GetPackedTransform(
        f"pa10disp/closest_pair/{end}"))["matrix"][12:15] for end in "ab"]
    np.testing.assert_allclose(np.ravel(ends) * 1000.0, closest[1:],
                               atol=0.5)
    # Lifted off the table the red clears: the nearest pair is then the
    # tool beside the W1 housing, 25 mm apart, drawn orange.
    move = build.systems.move
    move.com_move(move.GetMyMutableContextFromRoot(
        simulator.get_mutable_context()), frame_from_transform(
            StartHandFrame(scenario)))
    simulator.AdvanceTo(8.0)
    closest = guard.GetOutputPort("closest_pair").Eval(
        guard.GetMyContextFromRoot(simulator.get_context()))
    assert closest[0] > SAFETY_MM + 1.0
    rod = msgpack.unpackb(meshcat._GetPackedObject(
        "pa10disp/closest_pair/rod/bar"))
    assert rod["object"]["materials"][0]["color"] == 0xFF9900  # orange

    unguarded = Meshcat()
    scenario.collision = None
    diagram = MakeRmrcDiagram(scenario, unguarded)
    Simulator(diagram).AdvanceTo(0.1)
    assert unguarded.HasPath("pa10disp/arm/obstacle/post")
    assert not meshcat_visible(unguarded, "pa10disp/closest_pair")


# Random obstacles, targets, base placements and tools, both arm modes, both
# priorities, with and without joint limits. PA10_SOAK=N (make soak) runs N.
SOAK = int(os.environ.get("PA10_SOAK", "0"))
EXAMPLES = SOAK if SOAK else 12
COUNTS = {"tried": 0, "violations": 0}

obstacle = st.builds(
    lambda kind, x, y, z, size: Obstacle(
        name="thing", shape=Box(size_mm=[size] * 3) if kind == "box"
        else Sphere(radius_mm=size / 2),
        pose=Pose(xyz_mm=[x, y, z])),
    st.sampled_from(["box", "sphere"]), st.floats(500, 1200),
    st.floats(0, 800), st.floats(150, 700), st.floats(60, 250))


@seed(int(os.environ.get("PA10_SOAK_SEED", "15")))
@settings(max_examples=EXAMPLES, deadline=None, derandomize=not SOAK,
          suppress_health_check=list(HealthCheck))
@given(obstacles=st.lists(obstacle, min_size=1, max_size=3),
       target=st.tuples(st.floats(600, 1150), st.floats(100, 800),
                        st.floats(0, 600)),
       base_yaw=st.floats(-40, 40), tool_mm=st.floats(60, 220),
       arm=st.sampled_from([KinematicArm, DynamicArm]),
       priority=st.sampled_from(["weighted", "strict"]),
       limits=st.booleans())
def test_random_worlds_never_come_closer_than_the_safety_distance(
        obstacles, target, base_yaw, tool_mm, arm, priority, limits):
    scenario = LoadScenario()
    scenario.base_in_world.rpy_deg = [0.0, 0.0, base_yaw]
    scenario.tool.xyz_mm = [0.0, 0.0, tool_mm]
    for i, extra in enumerate(obstacles):
        extra.name = f"thing{i}"
    scenario.obstacles = scenario.obstacles + obstacles
    scenario.arm = arm()
    scenario.jinv.priority = priority
    scenario.jinv.joint_limits = JointLimits() if limits else None
    if priority == "strict":
        scenario.mixer.joint = [1.0] * 7
    scenario.target.poses = [Pose(xyz_mm=list(target),
                                  rpy_deg=[0.0, 0.0, 75.0])]
    try:
        build = BuildRmrcDiagram(scenario, log=True)
    except ValueError as e:
        # An obstacle placed on the arm: refused, naming the pair.
        assert str(e).startswith("scenario: initial_joint_angles_deg: ")
        assert " mm inside " in str(e) or " mm from " in str(e), e
        return
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(0.0)
    context = simulator.get_context()
    guard = build.systems.guard
    start = guard.GetOutputPort("min_distance").Eval(
        guard.GetMyContextFromRoot(context))[0]
    assert start >= SAFETY_MM
    simulator.AdvanceTo(2.0)
    distance = build.loggers["min_distance"].FindLog(context).data()
    COUNTS["tried"] += 1
    COUNTS["violations"] += int(distance.min() < SAFETY_MM - 0.5)
    assert distance.min() >= SAFETY_MM - 0.5


def test_random_worlds_counts():
    print(f"\n  collision guard, random worlds: {COUNTS['tried']} tried, "
          f"{COUNTS['violations']} violations")
    assert COUNTS["tried"] >= 1 and COUNTS["violations"] == 0


def test_the_display_shows_the_pair_the_guard_holds_not_the_wrist():
    # On the way down to the table the guard slows the tool while the tool
    # beside the W1 housing (25 mm, inside the wrist) is still the closest
    # pair: the page shows the tool and the table, and so do the words.
    scenario = LoadScenario()
    scenario.target.poses = [UNDER_THE_TABLE]
    meshcat = Meshcat()
    build = BuildRmrcDiagram(scenario, meshcat)
    simulator = Simulator(build.diagram)
    guard = build.systems.guard
    context = guard.GetMyContextFromRoot(simulator.get_context())
    seen = 0
    for k in range(1, 300):
        simulator.AdvanceTo(0.01 * k)
        if guard.GetOutputPort("active").Eval(context)[0] <= 0:
            continue
        closest = guard.GetOutputPort("closest_pair").Eval(context)
        shown = guard.GetOutputPort("shown_pair").Eval(context)
        pairs = guard.holding_pairs(context)
        assert pairs and pairs[0][:2] == ("tool", "obstacle/table")
        assert shown[0] == pytest.approx(pairs[0][2])
        assert min(shown[3], shown[6]) == pytest.approx(TABLE_TOP_MM,
                                                        abs=1e-6)
        if shown[0] > closest[0] + 1.0:  # the wrist is nearer
            seen += 1
    assert seen > 10
