"""The force loop in a real browser: Meshcat's mouse spring (Drake 1.56 and
later) pushes the dynamic arm's tool, the wrist sensor feels it and the
hand follows under hand guiding."""

import time

import numpy as np
import pytest

from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator

from browser import chromium
from test_force import hold_start_pose

from pa10drake.scenario import LoadScenario
from pa10drake.station import BuildRmrcDiagram, StartHandFrame
from pa10drake.rmrc.arm_simulator import MOUSE_SPRING_AVAILABLE

pytestmark = [
    pytest.mark.skipif(not MOUSE_SPRING_AVAILABLE,
                       reason="this Drake has no Meshcat mouse spring "
                              "(Drake 1.56 and later do)"),
    pytest.mark.skipif(chromium() is None,
                       reason="no Chromium here (apt-get install chromium)"),
]
WIDTH, HEIGHT = 480, 360  # small: software WebGL shares the two cores
FIELD_OF_VIEW_DEG = 75.0  # Meshcat's perspective camera (vertical)


def pixel(p_W, camera, target):
    """Where the world point p_W appears on the page (Meshcat's camera at
    ``camera`` looking at ``target``, z up)."""
    forward = (target - camera) / np.linalg.norm(target - camera)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    v = p_W - camera
    focal = (HEIGHT / 2) / np.tan(np.deg2rad(FIELD_OF_VIEW_DEG) / 2)
    return (WIDTH / 2 + focal * (v @ right) / (v @ forward),
            HEIGHT / 2 - focal * (v @ up) / (v @ forward))


def run_for(simulator, seconds, step=0.02):
    """Advances at about real time, so the page and the simulation meet."""
    end = simulator.get_context().get_time() + seconds
    while simulator.get_context().get_time() < end - 1e-9:
        start = time.monotonic()
        simulator.AdvanceTo(simulator.get_context().get_time() + step)
        time.sleep(max(0.0, step - (time.monotonic() - start)))


def test_ctrl_drag_on_the_tool_pushes_the_hand_under_hand_guiding():
    sync_playwright = pytest.importorskip(
        "playwright.sync_api", reason="needs playwright (the test extra)"
    ).sync_playwright
    scenario = hold_start_pose(LoadScenario(text=(
        "{arm: !DynamicArm {}, tool: {mass_kg: 1.0, com_mm: [0, 0, 75]}, "
        "force_task: !HandGuiding {}}")))
    X_WT = StartHandFrame(scenario)
    # The middle of the tool (its frame's z points back along it), seen
    # from the side (world -y).
    p_grab = X_WT.translation() + X_WT.rotation().matrix() @ [0, 0, 0.06]
    camera = p_grab + np.array([0.0, -0.8, 0.15])
    meshcat = Meshcat()
    meshcat.SetCameraPose(camera, p_grab)
    build = BuildRmrcDiagram(scenario, meshcat, log=True)
    diagram = build.diagram
    simulator = Simulator(diagram)
    simulator.Initialize()
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=chromium(), args=["--no-sandbox", "--disable-gpu"])
        page = browser.new_page(viewport={"width": WIDTH, "height": HEIGHT})
        page.goto(meshcat.web_url())
        run_for(simulator, 0.8)  # the scene arrives, the tare is done
        u, v = pixel(p_grab, camera, p_grab)
        page.mouse.move(u, v)
        page.keyboard.down("Control")
        page.mouse.down()
        pressed = simulator.get_context().get_time()
        for k in range(1, 21):  # 40 px (about 0.14 m) towards world +x, held
            page.mouse.move(u + 2 * k, v)
            run_for(simulator, 0.05)
        run_for(simulator, 0.5)
        page.mouse.up()
        page.keyboard.up("Control")
        released = simulator.get_context().get_time()
        run_for(simulator, 0.8)
        browser.close()
    log = build.LogArrays(simulator.get_context())
    t, force, hand = log["t"], log["force"], log["frame"][:, 9:]
    before = t < pressed
    assert np.abs(force[before, :3]).max() < 0.1
    # The sensor felt the pull along +x, and the hand followed it.
    dragging = (t > pressed) & (t < released)
    assert force[dragging, 0].max() > 2.0
    assert np.abs(force[dragging, 1:3]).max() < 0.5 * force[dragging, 0].max()
    moved = hand[t < released][-1] - hand[np.searchsorted(t, pressed)]
    assert moved[0] > 30.0
    assert np.abs(moved[1:]).max() < 0.2 * moved[0]
    # Let go: no force, and the hand stops where it was left.
    after = t > released + 0.4
    assert np.abs(force[after, :3]).max() < 0.1
    assert np.ptp(hand[after, 0]) < 1.0
