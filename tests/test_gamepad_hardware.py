"""The gamepad on the real-arm path: `pa10drake driver --emulate` in one
process, the hardware diagram with `target: !GamepadTeleop` and its page in
Chromium (a pad injected) in another, in a network namespace."""

import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from browser import chromium
from test_hardware_processes import _can_unshare, in_namespace, pa10drake

# Wall-clock: the emulated arm moves in real time, and with another suite on
# the two cores the commands reach the driver late (135-181 mm/s and 56 mm
# of coasting measured so): run on a quiet machine (CI runs the realtime
# tests alone, after the suites).
pytestmark = [
    pytest.mark.realtime,
    pytest.mark.skipif(not _can_unshare(),
                       reason="cannot create a network namespace here "
                              "(unshare -n needs root or user namespaces)"),
    pytest.mark.skipif(chromium() is None,
                       reason="no Chromium here (apt-get install chromium)"),
]

# The page drawn 10 times a second: software WebGL in a Chromium on the
# two cores the diagram and the driver run on takes one of them at 60 (the
# pad's times are taken from the server's receipt, not the page's frames).
SLOW_FRAMES = """
    const draw = window.requestAnimationFrame.bind(window);
    window.requestAnimationFrame = callback =>
        setTimeout(() => draw(callback), 100);
"""

SESSION = textwrap.dedent("""
    import sys, time
    import numpy as np
    sys.path.insert(0, sys.argv[1])
    from playwright.sync_api import sync_playwright
    from pydrake.geometry import Meshcat
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import EventStatus
    from browser import chromium
    from test_gamepad_hardware import SLOW_FRAMES
    from gamepad_page import (
        INIT_SCRIPT, connect_pad, pad_event_times, schedule_pad, set_pad)
    from pa10drake.scenario import LoadScenario
    from pa10drake.station import BuildRmrcDiagram
    from pa10drake.teleop.gamepad_target import LEFT_BUMPER, LEFT_X
    # A stick held still for 1.8 s: longer than the real arm's default
    # max_unchanged_s (0.5 s), which the unit tests check.
    scenario = LoadScenario(text="{arm: !HardwareArm {}, "
                                 "target: !GamepadTeleop "
                                 "{max_unchanged_s: 3.0}}")
    meshcat = Meshcat()
    build = BuildRmrcDiagram(scenario, meshcat, log=True)
    simulator = Simulator(build.diagram)
    simulator.set_target_realtime_rate(1.0)
    clock = []  # (wall, simulated, the dead-man button on the server)
    def monitor(context):
        pad = meshcat.GetGamepad()
        held = pad.index is not None and pad.button_values[LEFT_BUMPER] > 0.5
        clock.append((time.time(), context.get_time(), held))
        return EventStatus.DidNothing()
    simulator.set_monitor(monitor)
    simulator.Initialize()
    context = simulator.get_context()
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=chromium(), args=["--no-sandbox", "--disable-gpu"])
        # Small: software WebGL renders every frame of the page, on the
        # cores the diagram and the driver run on.
        page = browser.new_page(viewport={"width": 160, "height": 120})
        page.add_init_script(INIT_SCRIPT)
        page.add_init_script(SLOW_FRAMES)
        page.goto(meshcat.web_url())
        simulator.AdvanceTo(1.5)
        connect_pad(page)
        # -y, toward the base: +y would stretch the arm straight (its
        # elbow singularity) within the 2.4 s the page and the server may
        # take between the press and the release. No dead-man yet.
        set_pad(page, axes={LEFT_X: 1.0})
        # The page's timers press and release the dead-man button while
        # the simulation runs on undisturbed; the page's start held it up,
        # so its lag is dropped first, as `pa10drake sim` does.
        schedule_pad(page, 0.5, buttons={LEFT_BUMPER: 1.0})
        schedule_pad(page, 2.3, buttons={LEFT_BUMPER: 0.0})
        simulator.ResetStatistics()
        simulator.AdvanceTo(context.get_time() + 4.3)
        pressed, released = pad_event_times(page)
        browser.close()
    wall, simulated, held = np.array(clock).T
    log = build.LogArrays(context)
    # The real arm moves in wall time: the log's times as wall clock.
    log["t"] = np.interp(log["t"], simulated, wall)
    # The server's receipt of the press and of the release (the page, on
    # the same two cores, draws and sends its pad a frame or more later).
    received = wall[np.flatnonzero(np.diff(held))[:2] + 1]
    np.savez(sys.argv[2], **log, pressed=pressed, released=released,
             received=received, wall=wall, simulated=simulated)
""")



def test_the_pad_drives_the_real_arm_over_lcm_and_stops_on_release(
        tmp_path):
    session = tmp_path / "session.py"
    session.write_text(SESSION)
    out = tmp_path / "pad.npz"
    tests = Path(__file__).resolve().parent
    result = in_namespace(
        f"{pa10drake('driver', '--emulate', '--duration', '40')} "
        f"--realtime-priority 40 "
        f"> {tmp_path}/driver.out 2>&1 & DRIVER=$!; sleep 1; "
        f"{sys.executable} {session} {tests} {out}; kill $DRIVER; wait",
        timeout=180)
    assert result.returncode == 0, result.stdout + result.stderr
    data = np.load(out)
    t, hand = data["t"], data["frame"][:, 9:]

    def at(time):
        return hand[min(np.searchsorted(t, time), t.size - 1)]

    # The measured hand (the driver's angles through pa10fk; times on the
    # wall clock, as the arm moves): still before the dead-man button, -y
    # at v_m (200 mm/s) while it is held (measured past the emulated arm's
    # start-up), then at rest where it coasted to, not pulled back. The
    # driver runs under SCHED_FIFO, as docs/real_arm.md has a real arm's.
    assert data["received"].size == 2, data["received"]
    pressed, released = data["received"]
    still = at(pressed) - hand[0]
    assert np.abs(still).max() < 0.5
    # The speed: a line through the hand's y in the middle of the motion,
    # from the server's receipt of the press and of the release.
    middle = (t > pressed + 0.4) & (t < released - 0.2)
    speed = -np.polyfit(t[middle], hand[middle, 1], 1)[0]
    assert speed == pytest.approx(200.0, rel=0.05)
    moved = at(pressed + 0.3) - at(released)
    assert np.abs(moved[[0, 2]]).max() < 0.05 * moved[1]
    coasted = at(released) - at(released + 0.5)
    assert 0 <= coasted[1] < 40.0
    rest = hand[t > released + 0.5]
    assert np.ptp(rest, axis=0).max() < 0.5
    wall, simulated = data["wall"], data["simulated"]
    held = (wall > pressed + 0.4) & (wall < released - 0.2)
    rate = np.ptp(simulated[held]) / np.ptp(wall[held])
    page = np.array([data["pressed"], data["released"]])
    print(f"over LCM: {speed:.1f} mm/s while held ({rate:.2f}x real time), "
          f"coasted {coasted[1]:.1f} mm after the release, then "
          f"within {np.ptp(rest, axis=0).max():.2f} mm; the server received "
          f"the press and the release {np.round(data['received'] - page, 3)}"
          f" s after the page")
