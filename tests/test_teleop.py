"""A person at the controls: no bursts when the simulation falls behind,
the pages' stop and home buttons."""

import time

import numpy as np
import pytest

from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from test_display import click, wait_for_clicks

from pa10drake.cli import _run
from pa10drake.scenario import LoadScenario
from pa10drake.station import BuildRmrcDiagram, MakeRmrcDiagram

S1 = "S1 (rad/s)"


@pytest.fixture
def meshcat():
    return Meshcat()


def held_input_travel(drop_lag, stall_s=0.5, hold_s=1.0):
    """Joint teleop at real time: the machine stalls for ``stall_s`` (the
    simulation falls that far behind), then S1's slider is held at 0.5
    rad/s for ``hold_s`` of wall time. Returns S1's travel (rad)."""
    scenario = LoadScenario("diagrams/joint_teleop.yaml")
    scenario.duration = 3.0
    meshcat = Meshcat()
    build = BuildRmrcDiagram(scenario, meshcat)
    simulator = Simulator(build.diagram)
    simulator.set_target_realtime_rate(1.0)
    arm = build.systems.arm
    events = {}

    def monitor(context):
        now = time.monotonic()
        if "stalled" not in events and context.get_time() >= 0.3:
            time.sleep(stall_s)
            events["stalled"] = True
            events["pressed"] = time.monotonic()
            meshcat.SetSliderValue(S1, 0.5)
        elif "pressed" in events and "released" not in events and \
                now - events["pressed"] >= hold_s:
            events["released"] = now
            meshcat.SetSliderValue(S1, 0.0)
            events["th_released"] = arm.GetOutputPort("th").Eval(
                arm.GetMyContextFromRoot(context))[0]
        return EventStatus.DidNothing()

    simulator.set_monitor(monitor)
    simulator.Initialize()
    move = build.systems.move
    _run(simulator, scenario, move, move.GetMyContextFromRoot(
        simulator.get_context()), drop_lag=drop_lag)
    th = arm.GetOutputPort("th").Eval(arm.GetMyContextFromRoot(
        simulator.get_context()))
    assert th[0] == pytest.approx(events["th_released"], abs=1e-3)
    return th[0]


def test_a_held_input_moves_the_arm_no_longer_than_it_was_held():
    # Dropping the lag: 1 s of wall time held moves S1 at most 0.5 rad
    # (plus a step), however slow the machine (slower only moves it less).
    assert held_input_travel(drop_lag=True) <= 0.5 * 1.0 + 0.01


@pytest.mark.realtime
def test_without_dropping_the_lag_a_held_input_would_move_it_further():
    # Wall-clock: catching up (Drake's pacing, as the scripted tours do)
    # runs 1.5 s of simulated time in the held second, on a machine fast
    # enough to catch up (CI's busy one ran this at 0.42-0.85× real time
    # and moved 0.57 rad).
    assert held_input_travel(drop_lag=False) > 0.5 * 1.3


def test_home_in_joint_mode_drives_the_joints_back_to_the_start(meshcat):
    scenario = LoadScenario("diagrams/joint_teleop.yaml")
    build = BuildRmrcDiagram(scenario, meshcat)
    simulator = Simulator(build.diagram)
    arm = build.systems.arm
    context = arm.GetMyContextFromRoot(simulator.get_context())
    meshcat.SetSliderValue("E1 (rad/s)", 0.5)
    meshcat.SetSliderValue("W2 (rad/s)", -1.0)
    simulator.AdvanceTo(1.0)
    moved = arm.GetOutputPort("th").Eval(context) - \
        scenario.initial_positions()
    assert moved[3] == pytest.approx(0.5, abs=0.01)
    click(meshcat, "home (start posture)")
    wait_for_clicks(meshcat, "home (start posture)", 1)
    simulator.AdvanceTo(12.0)
    np.testing.assert_allclose(arm.GetOutputPort("th").Eval(context),
                               scenario.initial_positions(),
                               atol=np.deg2rad(0.1))
    assert meshcat.GetSliderValue("E1 (rad/s)") == 0.0


def test_stop_in_pose_mode_holds_the_hand_where_it_is(meshcat):
    scenario = LoadScenario("diagrams/pose_teleop.yaml")
    build = BuildRmrcDiagram(scenario, meshcat, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(0.5)
    x = meshcat.GetSliderValue("x (mm)")
    meshcat.SetSliderValue("x (mm)", x + 300.0)
    simulator.AdvanceTo(1.5)
    click(meshcat, "stop (hold here)")
    wait_for_clicks(meshcat, "stop (hold here)", 1)
    stopped = simulator.get_context().get_time()
    simulator.AdvanceTo(3.0)
    log = build.loggers["frame"].FindLog(simulator.get_context())
    t, hand = log.sample_times(), log.data()[9:].T
    at_stop = hand[np.searchsorted(t, stopped)]
    assert at_stop[0] - hand[0, 0] > 100.0  # it was moving
    # From the click on, the hand stays within the sliders' rounding.
    assert np.abs(hand[t > stopped + 0.01] - at_stop).max() < 0.5
    assert abs(meshcat.GetSliderValue("x (mm)") - hand[-1, 0]) <= 0.125


def page_stop_latencies(scenario_file, button, start_moving, trials=3):
    """The scenario at real time with its page in Chromium: ``trials``
    times the arm is set moving (``start_moving(meshcat)``) and the page's
    ``button`` clicked; returns the seconds from each click (the input event
    that completes it, the mouse button's release, by the browser's own
    time stamp; the page's button acts on it) to the first step the arm was
    still: with the Cartesian task on (pose teleop) the hand speed frm_ctrl
    commands below 1 mm/s (the posture task may go on in the null space),
    else every joint command below 0.001 rad/s."""
    import gc
    import threading
    from browser import chromium
    sync_playwright = pytest.importorskip(
        "playwright.sync_api", reason="needs playwright (the test extra)"
    ).sync_playwright
    if chromium() is None:
        pytest.skip("no Chromium here (apt-get install chromium)")
    meshcat = Meshcat()
    build = BuildRmrcDiagram(LoadScenario(scenario_file), meshcat)
    simulator = Simulator(build.diagram)
    simulator.set_target_realtime_rate(1.0)
    frm_ctrl = build.systems.frm_ctrl
    cartesian = any(LoadScenario(scenario_file).mixer.cartesian)
    arm = build.systems.arm
    steps = []

    def monitor(context):
        hand = frm_ctrl.GetOutputPort("vel").Eval(
            frm_ctrl.GetMyContextFromRoot(context))
        joints = arm.GetInputPort("vel").Eval(arm.GetMyContextFromRoot(
            context))
        steps.append((time.time(), np.linalg.norm(hand[:3]) < 1.0
                      if cartesian else np.abs(joints).max() < 1e-3,
                      meshcat.GetButtonClicks(button)))
        return EventStatus.DidNothing()

    simulator.set_monitor(monitor)
    simulator.Initialize()
    url = meshcat.web_url()
    requests, clicks = [], []

    def browse():  # Meshcat is the main thread's; the page is this one's
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(
                executable_path=chromium(),
                args=["--no-sandbox", "--disable-gpu"])
            # Small: software WebGL on two loaded cores renders a frame in
            # 30 ms or more, and a click waits for the frame being drawn.
            page = browser.new_page(viewport={"width": 480, "height": 360})
            page.goto(url)
            time.sleep(3.0)
            page.get_by_text("Open Controls").click()
            page.evaluate("window.clicks = []; document.addEventListener("
                          "'mouseup', e => window.clicks.push("
                          "performance.timeOrigin + e.timeStamp), true)")
            for _ in range(trials):
                requests.append(True)
                time.sleep(1.5)
                page.get_by_text(button, exact=True).click()
                time.sleep(1.0)
            clicks.extend(t / 1000 for t in page.evaluate("window.clicks"))
            browser.close()

    # A Meshcat must be destroyed on the thread that made it: no garbage
    # collection (of earlier tests' diagrams) while the page's thread runs.
    gc.collect()
    gc.disable()
    try:
        thread = threading.Thread(target=browse)
        thread.start()
        while thread.is_alive():
            simulator.AdvanceTo(simulator.get_context().get_time() + 0.05)
            if requests:
                requests.pop()
                start_moving(meshcat)
    finally:
        gc.enable()
    assert len(clicks) == trials
    latencies, ours = [], []
    for k, clicked in enumerate(clicks, start=1):
        still = min(t for t, still, _ in steps if t >= clicked and still)
        seen = min(t for t, _, count in steps if count >= k)
        latencies.append(still - clicked)
        ours.append(still - seen)
    return latencies, ours


@pytest.mark.realtime
def test_the_pages_stop_buttons_stop_the_arm_within_100_ms():
    # Wall-clock: run on a quiet machine (CI runs the realtime tests alone).
    turns = []

    def turn_e1(meshcat):  # back and forth, within E1's range
        turns.append(0.5 if len(turns) % 2 == 0 else -0.5)
        meshcat.SetSliderValue("E1 (rad/s)", turns[-1])

    moves = []

    def move_x(meshcat):  # back and forth, within the sliders' range
        moves.append(150.0 if len(moves) % 2 == 0 else -150.0)
        meshcat.SetSliderValue("x (mm)", meshcat.GetSliderValue("x (mm)")
                               + moves[-1])

    joint, joint_ours = page_stop_latencies(
        "diagrams/joint_teleop.yaml", "stop", turn_e1, trials=8)
    pose, pose_ours = page_stop_latencies(
        "diagrams/pose_teleop.yaml", "stop (hold here)", move_x, trials=8)
    p95 = np.percentile(joint + pose, 95)
    ours = np.percentile(joint_ours + pose_ours, 95)
    print(f"stop latencies (s): joint {np.round(joint, 3)}, "
          f"pose {np.round(pose, 3)}; 95th percentile {p95:.3f}; from the "
          f"server's receipt of the click: 95th percentile {ours:.3f}, at "
          f"most {max(joint_ours + pose_ours):.3f}")
    # From the click to the server is the browser's (a frame of software
    # WebGL on two cores: 95th percentile 68 ms on Drake 1.51's page, 93 to
    # 143 ms on 1.58's); from the server to a still arm is the diagram's.
    assert ours <= 0.1
    assert p95 <= 0.3


def test_fine_pose_sliders_move_under_1_mm_and_0_2_degrees_per_pixel():
    from browser import chromium
    sync_playwright = pytest.importorskip(
        "playwright.sync_api", reason="needs playwright (the test extra)"
    ).sync_playwright
    if chromium() is None:
        pytest.skip("no Chromium here (apt-get install chromium)")
    from pa10drake.station import ReachableWorkspace
    scenario = LoadScenario("diagrams/pose_teleop.yaml")
    meshcat = Meshcat()
    build = BuildRmrcDiagram(scenario, meshcat)
    simulator = Simulator(build.diagram)
    simulator.Initialize()
    sliders = build.systems.move
    # The coarse sliders span the reachable workspace above the table.
    for (label, low, high, _), (wlow, whigh) in zip(
            sliders.ranges()[:3], ReachableWorkspace(scenario).ranges()):
        assert (low, high) == (wlow, whigh), label

    def run_for(seconds):
        for _ in range(int(seconds / 0.05)):
            simulator.AdvanceTo(simulator.get_context().get_time() + 0.05)
            time.sleep(0.05)

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=chromium(), args=["--no-sandbox", "--disable-gpu"])
        page = browser.new_page(viewport={"width": 800, "height": 600})
        page.goto(meshcat.web_url())
        run_for(1.5)
        page.get_by_text("Open Controls").click()
        page.get_by_text("pose fine / coarse", exact=True).click()
        run_for(1.0)
        moved = {}
        for label in ("x (mm, fine)", "yaw (deg, fine)"):
            before = meshcat.GetSliderValue(label)
            bar = page.locator("li.cr", has_text=label).locator(".slider")
            box = bar.bounding_box()
            # Press at the bar's middle (the value it started at: fine
            # sliders are centred on it), drag 20 px to the right.
            x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
            page.mouse.move(x, y)
            page.mouse.down()
            page.mouse.move(x + 20, y, steps=10)
            page.mouse.up()
            run_for(0.5)
            moved[label] = meshcat.GetSliderValue(label) - before
        browser.close()
    assert sliders.is_fine(sliders.GetMyContextFromRoot(
        simulator.get_context()))
    assert 0 < moved["x (mm, fine)"] <= 20 * 1.0
    assert 0 < moved["yaw (deg, fine)"] <= 20 * 0.2


def test_a_target_out_of_reach_is_marked_on_the_target(meshcat):
    from test_collision import meshcat_visible
    scenario = LoadScenario("diagrams/pose_teleop.yaml")
    diagram = MakeRmrcDiagram(scenario, meshcat)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.2)
    path = "pa10disp/target/out_of_reach"
    assert not meshcat_visible(meshcat, path)
    # The far corner of the sliders. box: 1,642 mm from the shoulder.
    meshcat.SetSliderValue("x (mm)", 1560.0)
    meshcat.SetSliderValue("y (mm)", 1360.0)
    simulator.AdvanceTo(0.4)
    assert meshcat_visible(meshcat, path)
    meshcat.SetSliderValue("x (mm)", 1000.0)
    meshcat.SetSliderValue("y (mm)", 500.0)
    simulator.AdvanceTo(0.6)
    assert not meshcat_visible(meshcat, path)
