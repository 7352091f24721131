"""initial_hand_pose: the start solved from the tool's pose with Drake's
InverseKinematics; `pa10drake where`."""

import subprocess
import sys

import numpy as np
import pytest

from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.analysis import Simulator

from pa10drake.pa10 import POSITION_LIMITS
from pa10drake.scenario import LoadScenario
from pa10drake.station import BuildRmrcDiagram, StartHandFrame

PA10DRAKE = [sys.executable, "-m", "pa10drake.cli"]


def pose_text(X):
    xyz = (1000 * X.translation()).tolist()
    rpy = np.rad2deg(RollPitchYaw(X.rotation()).vector()).tolist()
    return f"{{xyz_mm: {xyz}, rpy_deg: {rpy}}}"


def test_the_default_starts_hand_pose_gives_back_the_default_angles():
    default = LoadScenario()
    X = StartHandFrame(default)
    scenario = LoadScenario(text=f"{{initial_hand_pose: {pose_text(X)}}}")
    q = scenario.initial_positions()
    np.testing.assert_allclose(np.rad2deg(q), default.initial_joint_angles_deg,
                               atol=0.05)


@pytest.mark.parametrize("near", [[0, 30, 0, 90, 0, 60, 0],
                                  [30, 30, -30, 90, 0, 60, 0]])
def test_the_diagram_starts_with_the_tool_at_the_pose(near):
    # The same pose from two postures: the redundant arm's nearest solution.
    text = ("{initial_hand_pose: {xyz_mm: [900, 450, 400], rpy_deg: [0, 10, "
            f"60]}}, initial_joint_angles_deg: {near}}}")
    scenario = LoadScenario(text=text)
    q = scenario.initial_positions()
    assert np.all(np.abs(q) <= POSITION_LIMITS)
    build = BuildRmrcDiagram(scenario)
    # The diagram's own hand frame before its first step (coord_trans:
    # world, mm).
    coord_trans = build.systems.coord_trans
    frame = coord_trans.GetOutputPort("out").Eval(
        coord_trans.GetMyContextFromRoot(build.diagram.CreateDefaultContext()))
    np.testing.assert_allclose(frame[9:], [900, 450, 400], atol=0.01)
    rpy = RollPitchYaw(RotationMatrix(frame[:9].reshape(3, 3))).vector()
    np.testing.assert_allclose(np.rad2deg(rpy), [0, 10, 60], atol=0.01)
    start = StartHandFrame(scenario)
    np.testing.assert_allclose(1000 * start.translation(), frame[9:],
                               atol=1e-6)
    # Nearest the posture asked for: S1 follows it.
    print(f"near {near}: {np.round(np.rad2deg(q), 2)}")
    assert abs(np.rad2deg(q[0]) - near[0]) < 25.0


def test_a_start_too_near_the_table_is_refused_unless_the_table_is_touchable():
    # The tool point 10 mm above the table (its top at z = 100 mm): inside
    # the guard's 20 mm.
    pose = "{xyz_mm: [900, 450, 110], rpy_deg: [0, 0, 60]}"
    scenario = LoadScenario(text=f"{{initial_hand_pose: {pose}}}")
    with pytest.raises(ValueError, match="initial_hand_pose: out of reach "
                       "within the joint limits and 20 mm"):
        scenario.initial_positions()
    touchable = LoadScenario(text=(
        f"{{initial_hand_pose: {pose}, obstacles: [{{name: table, shape: "
        "!Box {size_mm: [1600, 1400, 50]}, pose: {xyz_mm: [700, 300, 75]}, "
        "touch: true}]}"))
    np.testing.assert_allclose(
        1000 * StartHandFrame(touchable).translation(), [900, 450, 110],
        atol=0.01)


def test_out_of_reach_says_how_near_the_tool_gets():
    result = subprocess.run(
        [*PA10DRAKE, "sim", "--no-meshcat", "--scenario-text",
         "{initial_hand_pose: {xyz_mm: [2400, 200, 417], rpy_deg: [0, 90, 0]}}"],
        capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert "initial_hand_pose: out of reach" in result.stderr
    # The shoulder is at (400, 200, 417) mm and the arm reaches about 1.2 m
    # (to the tool point): the nearest is about 0.8 m short.
    near = float(result.stderr.split("the nearest the tool gets is ")[1]
                 .split(" mm")[0])
    assert 600.0 < near < 1000.0


def test_where_prints_the_start_the_clearances_and_the_touchable_gap():
    result = subprocess.run(
        [*PA10DRAKE, "where", "diagrams/press_and_slide.yaml"],
        capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    out = result.stdout
    print(out)
    assert "start (initial_joint_angles_deg): joints (deg) 0.00 45.00" in out
    assert "tool frame (world): xyz_mm 914.0 496.8 112.0" in out
    pairs = [line for line in out.splitlines() if line.startswith("  ")]
    distances = [float(line.split(": ")[1].split(" mm")[0]) for line in pairs]
    assert distances == sorted(distances) and len(pairs) > 20
    # The guard's own nearest pair at the start agrees.
    scenario = LoadScenario("diagrams/press_and_slide.yaml")
    build = BuildRmrcDiagram(scenario)
    context = build.diagram.CreateDefaultContext()
    guard = build.systems.guard
    nearest = guard.GetOutputPort("min_distance").Eval(
        guard.GetMyContextFromRoot(context))[0]
    assert distances[0] == pytest.approx(nearest, abs=0.1)
    # The table is touchable there: the tool point's 12 mm above it.
    assert "the tool point is 12.0 mm above obstacle/table" in out


def test_the_force_guides_fixture_example_presses_on_its_fixture():
    from pathlib import Path
    guide = (Path(__file__).resolve().parent.parent / "docs" / "force.md"
             ).read_text()
    section = guide.split("## Writing a force scenario")[1]
    block = section.split("```yaml\n")[1].split("```")[0]
    scenario = LoadScenario(data=block)
    assert scenario.initial_hand_pose is not None
    assert [o.name for o in scenario.obstacles] == ["table", "fixture"]
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(scenario.duration)
    context = simulator.get_context()
    t = build.loggers["force"].FindLog(context).sample_times()
    force = build.loggers["force"].FindLog(context).data()[2]
    z = build.loggers["frame"].FindLog(context).data()[11]
    contact = t[np.argmax(force > scenario.force_task.contact_n)]
    sliding = t > contact + scenario.force_task.settle_s + 0.5
    print(f"contact at {contact:.2f} s; then {force[sliding].mean():.2f} N "
          f"mean, the tool at z {z[sliding].mean():.2f} mm")
    assert 0.3 < contact < 1.5
    assert force[sliding].mean() == pytest.approx(15.0, abs=0.1)
    # On the fixture's top (z = 160 mm), not the table's (z = 100 mm).
    assert z[sliding].mean() == pytest.approx(160.0, abs=0.5)
