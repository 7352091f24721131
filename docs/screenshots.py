#!/usr/bin/env python3
"""docs/meshcat.md's pictures of the three teleoperation pages, controls
open, and docs/teach.md's of a path being taught.

Runs diagrams/joint_teleop.yaml, diagrams/pose_teleop.yaml and
diagrams/gamepad_teleop.yaml in this process with a Meshcat of its own,
opens each page in headless Chromium (through Playwright, on the system's
`chromium`), opens the controls as a user would, moves the sliders (or a
gamepad injected into the page) and saves docs/joint_teleop.png,
docs/pose_teleop.png and docs/gamepad_teleop.png; then diagrams/teach.yaml
guided by scripted pushes, three poses recorded on the way, as
docs/teach_path.png. Needs `pip install
playwright` (no browser download: it drives /usr/bin/chromium or
CHROMIUM=path).

    .venv/bin/python docs/screenshots.py
"""

import os
import shutil
import time
from pathlib import Path

import numpy as np

from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator

from pa10drake.scenario import LoadScenario, Obstacle, Pose, Sphere
from pa10drake.station import (
    BuildRmrcDiagram, MakeRmrcDiagram, ReachableWorkspace)
from pa10drake.status import ArmStatus
from pa10drake.teleop.gamepad_target import LEFT_BUMPER, LEFT_Y

DOCS = Path(__file__).resolve().parent
REPO = DOCS.parent


def run_for(simulator, seconds, step=0.05):
    """Advances ``simulator`` by ``seconds``, at about real time, so the
    page keeps receiving the scene."""
    end = simulator.get_context().get_time() + seconds
    while simulator.get_context().get_time() < end - 1e-9:
        start = time.monotonic()
        simulator.AdvanceTo(simulator.get_context().get_time() + step)
        time.sleep(max(0.0, step - (time.monotonic() - start)))


def shoot(browser, scenario_file, moves, out):
    """Opens the page of ``scenario_file``, the controls, applies ``moves``
    (a function of meshcat and simulator) and saves a picture."""
    meshcat = Meshcat()
    # Closer than Meshcat's default view: the arm and its controls.
    meshcat.SetCameraPose(np.array([1.9, -1.2, 1.1]),
                          np.array([0.7, 0.3, 0.45]))
    scenario = LoadScenario(str(REPO / "diagrams" / scenario_file))
    simulator = Simulator(MakeRmrcDiagram(scenario, meshcat))
    simulator.Initialize()
    page = browser.new_page(viewport={"width": 1280, "height": 760})
    page.goto(meshcat.web_url())
    run_for(simulator, 1.0)
    page.get_by_text("Open Controls").click()
    moves(meshcat, simulator)
    run_for(simulator, 0.5)
    page.screenshot(path=str(out))
    page.close()
    print(f"wrote {out}")


def joint_teleop(meshcat, simulator):
    # E1 folded to its limit (a red band), W2 at its full speed (amber),
    # then the fine sliders.
    meshcat.SetSliderValue("E1 (rad/s)", 1.0)
    meshcat.SetSliderValue("W2 (rad/s)", 6.28125)
    run_for(simulator, 3.0)


def pose_teleop(meshcat, simulator):
    # The hand lowered toward the table and turned: the guard's closest
    # pair shows while the tool nears the top.
    z = meshcat.GetSliderValue("z (mm)")
    meshcat.SetSliderValue("z (mm)", z - 180.0)
    meshcat.SetSliderValue("yaw (deg)", meshcat.GetSliderValue("yaw (deg)")
                           + 20.0)
    run_for(simulator, 6.0)


def gamepad_teleop(browser, out):
    """The pad pushes the hand along +x into a ball beside it: the guard
    holds the tool off it, the pair is drawn, and the page says so."""
    import sys
    sys.path.insert(0, str(REPO / "tests"))
    from gamepad_page import INIT_SCRIPT, connect_pad, set_pad
    meshcat = Meshcat()
    # Close to the hand and the ball, from the front-right.
    meshcat.SetCameraPose(np.array([1.75, -0.45, 0.85]),
                          np.array([1.0, 0.45, 0.4]))
    scenario = LoadScenario(str(REPO / "diagrams" / "gamepad_teleop.yaml"))
    scenario.obstacles.append(Obstacle(
        name="ball", shape=Sphere(radius_mm=60.0),
        pose=Pose(xyz_mm=[1160.0, 520.0, 340.0])))
    build = BuildRmrcDiagram(scenario, meshcat)
    simulator = Simulator(build.diagram)
    simulator.Initialize()
    status = ArmStatus(build, simulator.get_context(), scenario,
                       ReachableWorkspace(scenario), meshcat)

    def run(seconds):
        for _ in range(int(seconds / 0.05)):
            run_for(simulator, 0.05, step=0.01)
            status.check(simulator.get_context().get_time())

    page = browser.new_page(viewport={"width": 1280, "height": 760})
    page.add_init_script(INIT_SCRIPT)
    page.goto(meshcat.web_url())
    run(1.0)
    page.get_by_text("Open Controls").click()
    connect_pad(page)
    set_pad(page, axes={LEFT_Y: -0.5}, buttons={LEFT_BUMPER: 1.0})
    run(2.0)
    page.screenshot(path=str(out))
    page.close()
    print(f"wrote {out}")


def teach_path(browser, out):
    """diagrams/teach.yaml guided by scripted pushes (as a person would
    push the tool), a pose recorded at each pause: the page draws the path
    and the poses as they are taught."""
    from pa10drake.teach.teach_controls import TeachControls
    meshcat = Meshcat()
    # From the front-left, above the hand's way.
    meshcat.SetCameraPose(np.array([1.22, 0.12, 0.62]),
                          np.array([1.03, 0.58, 0.40]))
    scenario = LoadScenario(str(REPO / "diagrams" / "teach.yaml"), text=(
        "{pushes: [{t0_s: 0.5, duration_s: 1.2, force_n: [12, 0, 0]}, "
        "{t0_s: 2.2, duration_s: 1.2, force_n: [0, 10, 5]}, "
        "{t0_s: 3.9, duration_s: 1.2, force_n: [-6, 4, -8]}]}"))
    build = BuildRmrcDiagram(scenario, meshcat, teach=True)
    simulator = Simulator(build.diagram)
    simulator.Initialize()
    context = simulator.get_context()
    controls = TeachControls(build, context, meshcat)
    page = browser.new_page(viewport={"width": 1280, "height": 760})
    page.goto(meshcat.web_url())
    for t in np.arange(0.05, 6.0, 0.05):
        run_for(simulator, 0.05, step=0.01)
        controls.check(t)
        if any(abs(t - pause) < 0.025 for pause in (0.3, 2.0, 3.7, 5.6)):
            controls.record(t)
    controls.Finish()
    page.get_by_text("Open Controls").click()
    run_for(simulator, 0.5)
    page.screenshot(path=str(out))
    page.close()
    print(f"wrote {out}")


def main():
    from playwright.sync_api import sync_playwright
    chromium = os.environ.get("CHROMIUM") or shutil.which("chromium")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=chromium, args=["--no-sandbox", "--disable-gpu"])
        shoot(browser, "joint_teleop.yaml", joint_teleop,
              DOCS / "joint_teleop.png")
        shoot(browser, "pose_teleop.yaml", pose_teleop,
              DOCS / "pose_teleop.png")
        gamepad_teleop(browser, DOCS / "gamepad_teleop.png")
        teach_path(browser, DOCS / "teach_path.png")
        browser.close()


if __name__ == "__main__":
    main()
