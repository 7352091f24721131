"""A start inside the safety distance: refused in simulation, naming the
pair (unless the scenario allows it); recovered from on the real arm,
whose start is where it is, and in a simulation that allows it."""

import subprocess
import sys

import numpy as np
import pytest

from pydrake.systems.analysis import Simulator

from emulated_driver import HardwareWithEmulatedDriver
from test_hardware_processes import _can_unshare, in_namespace, pa10drake
from pa10drake.scenario import LoadScenario
from pa10drake.station import BuildRmrcDiagram, MakeRmrcDiagram
from pa10drake.guard.collision_guard import (
    MODE_WORDS, PASSES, RECOVERS, STOPPED_NOT_FINITE)

SAFETY_MM = 20.0
TABLE = ("{name: table, shape: !Box {size_mm: [1600, 1400, 50]}, "
         "pose: {xyz_mm: [700, 300, 75]}}")
# A ball placed by hand on the upper arm: link3 31.3 mm inside it.
BALL_ON_LINK3 = (f"obstacles: [{TABLE}, {{name: ball, shape: !Sphere "
                 f"{{radius_mm: 60}}, pose: {{xyz_mm: [519.9, 442.4, "
                 f"806.7]}}}}]")
# A ball over the forearm and wrist: link5 29.9 mm inside it, link6 at
# its surface (three pairs under the safety distance at once).
BALL_ON_WRIST = (f"obstacles: [{TABLE}, {{name: ball, shape: !Sphere "
                 f"{{radius_mm: 73.6}}, pose: {{xyz_mm: [973.6, 539.4, "
                 f"672.3]}}}}]")
# The wrist folded back: the tool 30.4 mm into the forearm (link5).
SELF_CONTACT_DEG = [0.0, 30.0, 0.0, 94.6, 28.3, 153.2, 0.0]
SELF_CONTACT = f"initial_joint_angles_deg: {SELF_CONTACT_DEG}"
STARTS = {"ball on link3": BALL_ON_LINK3, "ball on the wrist": BALL_ON_WRIST,
          "self-contact": SELF_CONTACT}
ALLOWED = "collision: {allow_unsafe_start: true}"


def run(*args):
    return subprocess.run([sys.executable, "-m", "pa10drake.cli", *args],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("start, words", [
    (BALL_ON_LINK3, "link3 is 31.3 mm inside obstacle 'ball' (safety 20 mm)"),
    (SELF_CONTACT, "link5 and tool overlap by 30.4 mm (safety 20 mm)"),
    (SELF_CONTACT.replace("153.2", "124"), "link5 is 11.2 mm from tool (safety 20 mm)"),
])
def test_a_simulation_start_inside_the_safety_distance_is_refused(start,
                                                                  words):
    result = run("sim", "--no-meshcat", "--scenario-text", "{" + start + "}")
    assert result.returncode == 2
    assert result.stderr.startswith(
        "pa10drake: scenario: initial_joint_angles_deg: "), result.stderr
    assert words in result.stderr
    assert "allow_unsafe_start: true" in result.stderr
    assert "sim:" not in result.stdout  # nothing ran


def test_the_refusal_is_the_builders_error_too():
    scenario = LoadScenario(data=BALL_ON_LINK3)
    with pytest.raises(ValueError, match=r"link3 is 31\.3 mm inside obstacle "
                                         r"'ball'"):
        MakeRmrcDiagram(scenario)


def worst_shrink(state):
    """The most any pair under the safety distance that ``state`` (the
    guard's log, 7 × N) names in two steps running came closer in one."""
    worst = 0.0
    for before, after in zip(state.T[:-1], state.T[1:]):
        now = dict(zip(after[1::2], after[2::2]))
        for pair, distance in zip(before[1::2], before[2::2]):
            if pair >= 0 and distance < SAFETY_MM and pair in now:
                worst = max(worst, distance - now[pair])
    return worst


def recovery_figures(build, context):
    log = {name: build.loggers[name].FindLog(context)
           for name in ("min_distance", "active_constraints", "state",
                        "guard_state")}
    t = log["min_distance"].sample_times()
    distance = log["min_distance"].data()[0]
    recovered = np.argmax(distance >= SAFETY_MM - 1.0)
    assert distance[recovered] >= SAFETY_MM - 1.0, "never recovered"
    state = log["guard_state"].data()
    return dict(
        start=distance[0], recovered_s=t[recovered],
        # While under the safety distance a pair's clearance only grows.
        worst_shrink=worst_shrink(state),
        after=distance[recovered:].min(),
        stopped=int(np.sum(log["active_constraints"].data()[0] < 0)),
        recovering=int(np.sum(state[0] == RECOVERS)),
        arrivals=int(np.sum(np.diff(log["state"].data()[0]) > 0.5)))


def check_recovery(figures, name, lagging):
    print(f"\n  {name}: start {figures['start']:.1f} mm, at the safety "
          f"distance less 1 mm after {figures['recovered_s']:.3f} s "
          f"(recovering {figures['recovering']} steps), a pair under the "
          f"safety distance never closer by more than "
          f"{figures['worst_shrink']:.2e} mm in a step, smallest after it "
          f"{figures['after']:.3f} mm, "
          f"{figures['arrivals']} arrivals, stopped {figures['stopped']}")
    assert figures["start"] < -29.0
    assert figures["recovered_s"] < 1.5
    # To first order: a 1 ms step of a turning link moves it off the
    # tangent (µm); an arm that lags its command (the dynamic arm, the
    # real arm's servo) moves on a little after the command stops
    # approaching.
    assert figures["worst_shrink"] <= (0.05 if lagging else 0.005)
    assert figures["after"] >= SAFETY_MM - (1.5 if lagging else 1.0)
    assert figures["stopped"] == 0
    assert figures["arrivals"] >= 1  # then on toward the target


@pytest.mark.parametrize("arm", ["KinematicArm", "DynamicArm"])
@pytest.mark.parametrize("name", list(STARTS))
def test_an_allowed_start_inside_recovers_then_goes_on(arm, name):
    scenario = LoadScenario(data=STARTS[name],
                            text=f"{{{ALLOWED}, arm: !{arm} {{}}}}")
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(8.0)
    check_recovery(recovery_figures(build, simulator.get_context()),
                   f"{name}, {arm}", lagging=arm == "DynamicArm")


@pytest.mark.parametrize("name", list(STARTS))
def test_the_real_arm_recovers_from_where_it_is(name):
    # The hardware diagram refuses nothing: the emulated arm (the real
    # driver core) starts where the scenario's angles put it.
    scenario = LoadScenario("diagrams/hardware.yaml")
    scenario = LoadScenario(data=STARTS[name], defaults=scenario)
    scenario.meshcat = False
    simulator, build, _ = HardwareWithEmulatedDriver(scenario)
    simulator.AdvanceTo(8.0)
    check_recovery(recovery_figures(build, simulator.get_context()),
                   f"{name}, emulated real arm", lagging=True)


def test_the_summary_and_the_log_name_the_pairs(tmp_path):
    log = tmp_path / "run.npz"
    result = run("sim", "--no-meshcat", "--duration", "3", "--log", str(log),
                 "--scenario-text", "{" + BALL_ON_WRIST + ", " + ALLOWED + "}")
    assert result.returncode == 0, result.stderr
    summary = [line for line in result.stdout.splitlines()
               if line.startswith("guard, ")]
    assert len(summary) == 1, result.stdout
    assert f": {MODE_WORDS[RECOVERS]}: link5 and obstacle/ball (closest " \
           f"-29.9 mm)" in summary[0]
    assert summary[0].count("link5 and obstacle/ball") == 1  # two capsules
    assert "link6 and obstacle/ball" in summary[0]
    data = np.load(log)
    state = data["guard_state"]
    assert state.shape == (data["t"].size, 7)
    first = data["guard_pairs"][int(state[0, 1])]
    assert first == "link5 and obstacle/ball" and state[0, 0] == RECOVERS
    assert state[0, 2] == pytest.approx(-29.9, abs=0.05)
    assert state[-1, 0] != RECOVERS


def test_angles_not_finite_stop_the_arm_and_say_why():
    scenario = LoadScenario()
    build = BuildRmrcDiagram(scenario)
    guard = build.systems.guard
    context = guard.CreateDefaultContext()
    guard.GetInputPort("vel").FixValue(context, np.ones(7))
    guard.GetInputPort("y_jacob").FixValue(
        context, np.zeros(guard.GetInputPort("y_jacob").size()))
    guard.GetInputPort("th").FixValue(context, np.full(7, np.nan))
    assert np.all(guard.GetOutputPort("vel").Eval(context) == 0)
    assert guard.mode(context) == STOPPED_NOT_FINITE
    assert guard.GetOutputPort("state").Eval(context)[0] == STOPPED_NOT_FINITE
    assert "not finite" in MODE_WORDS[STOPPED_NOT_FINITE]
    guard.GetInputPort("th").FixValue(context, scenario.initial_positions())
    assert guard.mode(context) == PASSES


@pytest.mark.skipif(not _can_unshare(), reason="no network namespace here")
def test_hw_with_the_driver_process_recovers_and_says_so(tmp_path):
    # `pa10drake driver --emulate` starts at the default angles, link3
    # 31.3 mm inside the ball; `pa10drake hw` runs from there.
    log = tmp_path / "hw.npz"
    result = in_namespace(
        f"{pa10drake('driver', '--emulate', '--duration', '10')} "
        f"> {tmp_path}/driver.out 2>&1 & sleep 1; "
        + pa10drake("hw", "diagrams/hardware.yaml", "--duration", "4",
                    "--log", str(log), "--scenario-text",
                    "'{" + BALL_ON_LINK3 + "}'")
        + "; wait")
    assert result.returncode == 0, result.stdout + result.stderr
    print(result.stdout)
    summary = [line for line in result.stdout.splitlines()
               if line.startswith("guard, ")]
    assert len(summary) == 1
    assert f"{MODE_WORDS[RECOVERS]}: link3 and obstacle/ball" in summary[0]
    assert "the collision guard pushes the arm out of the safety distance: " \
           "link3 is " in result.stdout
    data = np.load(log)
    distance = data["min_distance"]
    assert distance[0] < -29.0 and distance[-1] >= SAFETY_MM - 1.0
    assert np.all(data["active_constraints"] >= 0)


def test_a_pair_no_joint_can_push_out_is_held_and_named(tmp_path):
    # A ball around the shoulder: link1 (turning only about its own axis)
    # 37.5 mm inside it, link2 16.9 mm inside. link2 is pushed out, link1
    # kept from coming closer, and the summary says which is which.
    ball = ("{name: ball, shape: !Sphere {radius_mm: 32.458}, pose: "
            "{xyz_mm: [465.728, 259.201, 392.332]}}")
    log = tmp_path / "run.npz"
    result = run("sim", "--no-meshcat", "--duration", "4", "--log", str(log),
                 "--scenario-text",
                 f"{{obstacles: [{TABLE}, {ball}], {ALLOWED}}}")
    assert result.returncode == 0, result.stderr
    summary = [line for line in result.stdout.splitlines()
               if line.startswith("guard, ")]
    assert len(summary) == 2, result.stdout
    assert MODE_WORDS[RECOVERS] in summary[0]
    assert "holds pairs under the safety distance that no joint can push " \
           "out: link1 and obstacle/ball (closest -35.6 mm)" in summary[1]
    data = np.load(log)
    assert worst_shrink(data["guard_state"].T) <= 0.005
    names = data["guard_pairs"]
    final = dict(zip(names[data["guard_state"][-1, 1::2].astype(int)],
                     data["guard_state"][-1, 2::2]))
    assert final["link2 and obstacle/ball"] >= SAFETY_MM - 1.0
    assert data["active_constraints"].min() >= 0
