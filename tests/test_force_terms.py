"""The force loop's two optional terms: the integral on the pressing axis
(a steady error removed) and the tool's inertia taken off the virtual mass
(the time constant M / D)."""

from pathlib import Path

import numpy as np
import pytest

from pydrake.math import RollPitchYaw
from pydrake.systems.analysis import Simulator

from pa10drake.scenario import LoadScenario, Pose, Waypoints
from pa10drake.station import BuildRmrcDiagram, StartHandFrame

GUIDE = Path(__file__).resolve().parent.parent / "docs" / "force.md"


def fixture_example():
    """The force guide's fixture example (Writing a force scenario)."""
    section = GUIDE.read_text().split("## Writing a force scenario")[1]
    return section.split("```yaml\n")[1].split("```")[0]


# The fixture's top tilted 4° about y: rising along the slide (+x), so the
# pressing axis must keep moving up, 15 mm/s · tan 4° = 1.05 mm/s, which a
# pure damper (D = 1000 N·s/m) pays for with a steady 1.05 N.
SLOPE = ("obstacles: [{name: table, shape: !Box {size_mm: [1600, 1400, 50]},"
         " pose: {xyz_mm: [700, 300, 75]}}, {name: fixture, shape: !Box "
         "{size_mm: [300, 200, 60]}, pose: {xyz_mm: [950, 450, 130], "
         "rpy_deg: [0, -4, 0]}, touch: true}]")


def sliding_force(text):
    """The pressing force (N) while the fixture example slides."""
    scenario = LoadScenario(data=fixture_example(), text=text)
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(scenario.duration)
    log = build.loggers["force"].FindLog(simulator.get_context())
    t, force = log.sample_times(), log.data()[2]
    task = scenario.force_task
    contact = t[np.argmax(force > task.contact_n)]
    start = contact + task.settle_s + 1.0
    end = contact + task.settle_s + \
        np.linalg.norm(task.slide_mm) / task.slide_speed_mm_s
    return force[(t > start) & (t < end)]


@pytest.mark.parametrize("gain", [0.0, 10.0])
def test_the_integral_removes_the_steady_error_of_a_rising_surface(gain):
    force = sliding_force(
        "{%s, force_task: !PressAndSlide {integral_gain: %g}}" % (SLOPE, gain))
    error = force - 15.0
    print(f"integral_gain {gain:g}: mean {force.mean():.4f} N, RMS error "
          f"{np.sqrt(np.mean(error ** 2)):.4f} N")
    if gain == 0:
        assert error.mean() == pytest.approx(1000 * 0.015 * np.tan(
            np.deg2rad(4.0)), rel=0.1)
    else:
        assert abs(error.mean()) < 0.02


def test_the_integral_is_refused_below_zero():
    scenario = LoadScenario(data=fixture_example(), text=(
        "{force_task: !PressAndSlide {integral_gain: -1}}"))
    with pytest.raises(ValueError, match="integral_gain must be >= 0"):
        BuildRmrcDiagram(scenario)


def guided_time_constant(compensate):
    """Hand guiding, M 16 kg / D 80 N·s/m, a 1 kg tool pushed 12 N along
    x: the fitted time constant (s) of the loop's hand velocity."""
    scenario = LoadScenario(text=(
        "{arm: !DynamicArm {}, meshcat: false, "
        "tool: {mass_kg: 1.0, com_mm: [0, 0, 75]}, "
        "force_task: !HandGuiding {mass: [16, 16, 16, 0.05, 0.05, 0.05], "
        "damping: [80, 80, 80, 2, 2, 2], compensate_tool_inertia: %s}, "
        "pushes: [{t0_s: 0.5, duration_s: 2.0, force_n: [12, 0, 0]}]}"
        % str(compensate).lower()))
    X = StartHandFrame(scenario)
    scenario.target = Waypoints(poses=[Pose(
        xyz_mm=list(X.translation() * 1000.0),
        rpy_deg=list(np.rad2deg(RollPitchYaw(X.rotation()).vector())))])
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(2.5)
    log = build.LogArrays(simulator.get_context())
    t, v = log["t"], log["force_vel"][:, 0]
    steady = 12.0 / 80.0 * 1000.0
    rising = (t > 0.55) & (t < 1.3)
    slope, _ = np.polyfit(t[rising], np.log(steady - v[rising]), 1)
    return -1.0 / slope, v[(t > 2.3) & (t < 2.5)].mean()


def test_the_tools_inertia_taken_off_the_virtual_mass():
    plain, plain_speed = guided_time_constant(False)
    compensated, speed = guided_time_constant(True)
    print(f"1 kg tool, M/D = 0.2 s: time constant {plain:.4f} s, "
          f"compensated {compensated:.4f} s; {plain_speed:.1f} and "
          f"{speed:.1f} mm/s at the end (F/D = 150)")
    assert plain == pytest.approx(17.0 / 80.0, rel=0.03)  # (M + m) / D
    assert compensated == pytest.approx(0.2, rel=0.02)
    assert speed == pytest.approx(150.0, rel=0.02)


def test_the_compensated_mass_must_stay_above_the_tools():
    scenario = LoadScenario(text=(
        "{arm: !DynamicArm {}, tool: {mass_kg: 2.0}, force_task: "
        "!HandGuiding {mass: [1.5, 1.5, 1.5, 0.05, 0.05, 0.05], "
        "compensate_tool_inertia: true}}"))
    with pytest.raises(ValueError, match="above the tool's mass 2 kg"):
        BuildRmrcDiagram(scenario)
