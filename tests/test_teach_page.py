"""Teaching from the page: `pa10drake sim --teach` with its Meshcat page
open in Chromium, a pose recorded by the page's button and by an injected
pad's A, dropped by X; the taught poses drawn in the page, then in the
replay's."""

import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from browser import chromium
from gamepad_page import INIT_SCRIPT, connect_pad, set_pad
from test_teach import GUIDED, read_lines, wait_for

from pa10drake.scenario import LoadScenario, Waypoints
from pa10drake.teach.teach_controls import (
    PAD_DROP, PAD_RECORD, RECORD_BUTTON)

REPO = Path(__file__).resolve().parent.parent
PA10DRAKE = [sys.executable, "-m", "pa10drake.cli"]

# The page's tree: the triads of the poses being taught (``taught``) or of
# a replay's target (``target_poses``), by number.
POSES_JS = """(root) => {
  const node = viewer.scene_tree.children[root];
  if (!node || !node.children['poses']) return [];
  return Object.keys(node.children['poses'].children).sort();
}"""


def drawn(page, root):
    return page.evaluate(POSES_JS, root)


@pytest.fixture
def page():
    sync_playwright = pytest.importorskip(
        "playwright.sync_api", reason="needs playwright (the test extra)"
    ).sync_playwright
    if chromium() is None:
        pytest.skip("no Chromium here (apt-get install chromium)")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=chromium(), args=["--no-sandbox", "--disable-gpu"])
        page = browser.new_page(viewport={"width": 800, "height": 600})
        page.add_init_script(INIT_SCRIPT)
        yield page
        browser.close()


def start_run(args):
    process = subprocess.Popen(
        PA10DRAKE + [str(a) for a in args], stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        cwd=REPO)
    lines = []
    threading.Thread(target=read_lines, args=(process.stdout, lines),
                     daemon=True).start()
    return process, lines


def count_said(lines, text):
    return sum(text in line for _, line in list(lines))


def said_time(line):
    return float(line.split()[2])


def press(page, lines, button, said):
    """Presses and releases the pad's ``button``; the line that says it."""
    before = count_said(lines, said)
    set_pad(page, buttons={button: 1.0})
    deadline = time.monotonic() + 30
    while count_said(lines, said) == before and time.monotonic() < deadline:
        time.sleep(0.05)
    set_pad(page, buttons={button: 0.0})
    found = [line for _, line in list(lines) if said in line]
    assert len(found) == before + 1, "\n".join(line for _, line in lines)
    time.sleep(0.3)
    return found[-1]


# The push moves the hand from here (s of simulated time): after the page
# has loaded on a slow machine.
PUSHED_AT_S = 12.0


def test_poses_taught_from_the_page_button_and_the_pad(tmp_path, page):
    scenario = tmp_path / "guide.yaml"
    scenario.write_text(GUIDED + f"""
duration: 60.0
pushes:
- {{t0_s: {PUSHED_AT_S}, duration_s: 2.0, force_n: [10, 0, 0]}}
""")
    taught = tmp_path / "taught.yaml"
    process, lines = start_run(["sim", scenario, "--rate", "1", "--teach",
                                taught])
    try:
        url = wait_for(lines, "Meshcat: ", 120).split("Meshcat: ")[1]
        page.goto(url)
        wait_for(lines, "sim: running", 120)
        page.get_by_text(RECORD_BUTTON).wait_for(timeout=60_000)
        opener = page.get_by_text("Open Controls")
        if opener.is_visible():
            opener.click()
        # Pose 1, the start, from the page's button.
        page.get_by_text(RECORD_BUTTON).click()
        first = wait_for(lines, "taught pose 1:", 30)
        assert said_time(first) < PUSHED_AT_S, first
        # Pose 2 from the pad's A once the push is over; taken too early,
        # X drops it and A takes it again.
        connect_pad(page)
        for _ in range(120):
            line = press(page, lines, PAD_RECORD, "taught pose 2:")
            if said_time(line) > PUSHED_AT_S + 2.5:
                break
            press(page, lines, PAD_DROP, "dropped taught pose 2")
            time.sleep(1.0)
        assert said_time(line) > PUSHED_AT_S + 2.5
        # Pose 1 came before the push: A's first pose 2 too, and X dropped
        # it.
        assert count_said(lines, "dropped taught pose 2") >= 1
        # Drawn in the page as they were taught.
        deadline = time.monotonic() + 30
        while drawn(page, "taught") != ["1", "2"] and \
                time.monotonic() < deadline:
            time.sleep(0.2)
        assert drawn(page, "taught") == ["1", "2"]
        process.send_signal(signal.SIGINT)  # ends the run, writing the file
        assert process.wait(timeout=120) == 0
    finally:
        process.kill()
    said = [line for _, line in lines if "taught pose" in line]
    print("\n".join(said))
    replay = LoadScenario(taught)
    assert isinstance(replay.target, Waypoints)
    assert len(replay.target.poses) == 2
    moved = np.subtract(replay.target.poses[1].xyz_mm,
                        replay.target.poses[0].xyz_mm)
    print(f"pose 2 is {np.linalg.norm(moved):.1f} mm from pose 1")
    assert moved[0] > 30.0
    # The replay's page draws them too.
    process, lines = start_run(["sim", taught, "--rate", "1", "--duration",
                                "10", "--scenario-text",
                                "{arm: !KinematicArm {}}"])
    try:
        url = wait_for(lines, "Meshcat: ", 120).split("Meshcat: ")[1]
        page.goto(url)
        deadline = time.monotonic() + 60
        while drawn(page, "target_poses") != ["1", "2"] and \
                time.monotonic() < deadline:
            time.sleep(0.2)
        assert drawn(page, "target_poses") == ["1", "2"]
        assert process.wait(timeout=120) == 0
    finally:
        process.kill()
