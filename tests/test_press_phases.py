"""Press and slide from start to end (simulation: the dynamic arm, Drake's
contact): it waits, the arm still, until the sensor's readings are OK; an
approach that finds no surface gives up after max_approach_mm; at the end
the tool backs off retract_mm before the arm stops, leaving ~0 N."""

import numpy as np
import pytest

from pydrake.systems.analysis import Simulator

from pa10drake.pa10 import TOOL_BODY_NAME
from pa10drake.scenario import LoadScenario
from pa10drake.station import BuildRmrcDiagram
from pa10drake.force.admittance_controller import (
    APPROACHING, ENDED, NO_CONTACT, RETRACTED, RETRACTING, RUNNING, WAITING)

PRESS = "diagrams/press_and_slide.yaml"


def press(text, **kwargs):
    scenario = LoadScenario(PRESS, text=text)
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    controller = build.systems.force.controller
    return (scenario, build, simulator, controller,
            controller.GetMyContextFromRoot(simulator.get_context()))


def table_push(build, context):
    """The table's push on the tool (N, world z), from Drake's contact."""
    plant = build.systems.arm.plant()
    results = plant.get_contact_results_output_port().Eval(
        plant.GetMyContextFromRoot(context))
    total = 0.0
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        sign = (1.0 if plant.get_body(info.bodyB_index()).name()
                == TOOL_BODY_NAME else -1.0)
        total += sign * info.contact_force()[2]
    return total


def test_the_tool_backs_off_retract_mm_at_the_end_leaving_no_force():
    scenario, build, simulator, controller, ctx = press(
        "{force_task: !PressAndSlide {slide_mm: [40, 0, 0], "
        "retract_mm: 20}}")
    context = simulator.get_context()
    simulator.AdvanceTo(4.0)
    assert controller.phase(ctx) == RUNNING
    pressing = table_push(build, context)
    assert pressing == pytest.approx(10.0, abs=1.0)
    pressed_z = context.get_time(), build.LogArrays(context)[
        "frame"][-1, 11]
    controller.retract(ctx)
    assert controller.phase(ctx) == RETRACTING
    t = context.get_time()
    while controller.phase(ctx) == RETRACTING and t < 8.0:
        t += 0.01
        simulator.AdvanceTo(t)
    assert controller.phase(ctx) == RETRACTED
    simulator.AdvanceTo(t + 0.5)  # the arm comes to rest
    log = build.LogArrays(context)
    z = log["frame"][:, 11]
    lifted = z[-1] - pressed_z[1]
    print(f"pressing {pressing:.2f} N; backed off {lifted:.2f} mm in "
          f"{t - pressed_z[0]:.2f} s, then {table_push(build, context):.3f}"
          f" N on the table")
    assert table_push(build, context) == pytest.approx(0.0, abs=0.01)
    assert lifted == pytest.approx(20.0, abs=1.0)
    # Backed off along the pressing axis only: x and y at the target's.
    np.testing.assert_allclose(log["frame"][-1, 9:11],
                               log["target"][-1, 9:11], atol=0.5)
    assert np.all(log["stopped"] == 0)


def test_an_approach_that_finds_no_surface_gives_up_after_max_approach_mm():
    # The table 300 mm lower: the approach would end in it 300 mm down.
    scenario, build, simulator, controller, ctx = press(
        "{obstacles: [{name: table, shape: !Box {size_mm: [1600, 1400, "
        "50]}, pose: {xyz_mm: [700, 300, -225]}, touch: true}], "
        "force_task: !PressAndSlide {max_approach_mm: 60, "
        "approach_speed_mm_s: 30}}")
    context = simulator.get_context()
    # The sensor tares at first (0.3 s by default); then the approach.
    simulator.AdvanceTo(0.5)
    assert controller.phase(ctx) == APPROACHING
    t = 0.5
    while controller.phase(ctx) == APPROACHING and t < 6.0:
        t += 0.01
        simulator.AdvanceTo(t)
    assert controller.phase(ctx) == NO_CONTACT
    assert "no contact within 60 mm" in controller.PhaseText(ctx)
    simulator.AdvanceTo(t + 2.0)
    log = build.LogArrays(context)
    z = log["frame"][:, 11]
    # From where the approach began (the simulated arm sags first).
    began = z[np.argmax(log["force_vel"][:, 2] != 0.0)]
    print(f"gave up after {began - z[-1]:.1f} mm down, at t = {t:.2f} s")
    # It went 60 mm and holds there.
    assert began - z[-1] == pytest.approx(60.0, abs=1.0)
    assert np.ptp(z[log["t"] > t + 1.0]) < 0.1
    # The end: nothing was pressed, yet it backs off from where it stopped.
    controller.retract(ctx)
    assert controller.phase(ctx) == RETRACTING


def test_the_arm_waits_while_the_sensor_tares_then_approaches():
    scenario, build, simulator, controller, ctx = press(
        "{force_sensor: {tare_at_s: 1.0}}")
    context = simulator.get_context()
    simulator.AdvanceTo(0.9)
    assert controller.phase(ctx) == WAITING
    # The force loop sends nothing and the target is the start pose (the
    # simulated arm's own sag under gravity is frm_ctrl's to hold).
    log = build.LogArrays(context)
    assert np.all(log["force_vel"] == 0.0)
    assert np.all(log["target"] == log["frame"][0])
    simulator.AdvanceTo(1.2)
    assert controller.phase(ctx) in (APPROACHING, RUNNING)
    log = build.LogArrays(context)
    assert np.any(log["force_vel"][log["t"] > 1.0, 2] < 0.0)


def test_a_task_that_never_started_ends_with_nothing_to_back_off():
    scenario, build, simulator, controller, ctx = press(
        "{force_sensor: {tare_at_s: 5.0}}")
    simulator.AdvanceTo(0.5)
    controller.retract(ctx)
    assert controller.phase(ctx) == ENDED
    assert "nothing to back off" in controller.PhaseText(ctx)


def test_sim_backs_off_at_the_end_of_its_duration(tmp_path):
    from pa10drake.cli import main
    log = tmp_path / "press.npz"
    assert main(["sim", PRESS, "--no-meshcat", "--duration", "3.5",
                 "--scenario-text", "{force_task: !PressAndSlide "
                 "{retract_mm: 15}}", "--log", str(log)]) == 0
    data = np.load(log)
    t, z, fz = data["t"], data["frame"][:, 11], data["force"][:, 2]
    pressed = np.searchsorted(t, 3.5)
    assert fz[pressed - 1] == pytest.approx(10.0, abs=2.0)
    # Logged past the duration: the back-off, 15 mm up, then ~0 N.
    assert t[-1] > 3.5 + 0.5
    assert z[-1] - z[pressed] == pytest.approx(15.0, abs=1.0)
    assert abs(fz[-1]) < 1.0
