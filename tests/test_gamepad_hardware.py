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

SESSION = textwrap.dedent("""
    import sys, time
    import numpy as np
    sys.path.insert(0, sys.argv[1])
    from playwright.sync_api import sync_playwright
    from pydrake.geometry import Meshcat
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import EventStatus
    from browser import chromium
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
    clock = []  # (wall, simulated) at every step
    def monitor(context):
        clock.append((time.time(), context.get_time()))
        return EventStatus.DidNothing()
    simulator.set_monitor(monitor)
    simulator.Initialize()
    context = simulator.get_context()
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=chromium(), args=["--no-sandbox", "--disable-gpu"])
        page = browser.new_page(viewport={"width": 480, "height": 360})
        page.add_init_script(INIT_SCRIPT)
        page.goto(meshcat.web_url())
        simulator.AdvanceTo(1.5)
        connect_pad(page)
        set_pad(page, axes={LEFT_X: -1.0})  # +y; no dead-man yet
        # The page's timers press and release the dead-man button while
        # the simulation runs on undisturbed; the page's start held it up,
        # so its lag is dropped first, as `pa10drake sim` does.
        schedule_pad(page, 0.5, buttons={LEFT_BUMPER: 1.0})
        schedule_pad(page, 2.3, buttons={LEFT_BUMPER: 0.0})
        simulator.ResetStatistics()
        simulator.AdvanceTo(context.get_time() + 4.3)
        pressed, released = pad_event_times(page)
        browser.close()
    wall, simulated = np.array(clock).T
    log = build.LogArrays(context)
    # The real arm moves in wall time: the log's times as wall clock.
    log["t"] = np.interp(log["t"], simulated, wall)
    np.savez(sys.argv[2], **log, pressed=pressed, released=released)
""")



def test_the_pad_drives_the_real_arm_over_lcm_and_stops_on_release(
        tmp_path):
    session = tmp_path / "session.py"
    session.write_text(SESSION)
    out = tmp_path / "pad.npz"
    tests = Path(__file__).resolve().parent
    result = in_namespace(
        f"{pa10drake('driver', '--emulate', '--duration', '40')} "
        f"> {tmp_path}/driver.out 2>&1 & DRIVER=$!; sleep 1; "
        f"{sys.executable} {session} {tests} {out}; kill $DRIVER; wait",
        timeout=180)
    assert result.returncode == 0, result.stdout + result.stderr
    data = np.load(out)
    t, hand = data["t"], data["frame"][:, 9:]

    def at(time):
        return hand[min(np.searchsorted(t, time), t.size - 1)]

    # The measured hand (the driver's angles through pa10fk; times on the
    # wall clock, as the arm moves): still before
    # the dead-man button, +y at v_m (200 mm/s) while it is held (measured
    # past the emulated arm's start-up), then at rest where it coasted to,
    # not pulled back.
    pressed, released = float(data["pressed"]), float(data["released"])
    still = at(pressed) - hand[0]
    assert np.abs(still).max() < 0.5
    # The speed: a line through the hand's y in the middle of the motion
    # (the ends are the page's time stamps; the arm sees them a frame or
    # so later).
    middle = (t > pressed + 0.4) & (t < released - 0.2)
    speed = np.polyfit(t[middle], hand[middle, 1], 1)[0]
    assert speed == pytest.approx(200.0, rel=0.05)
    moved = at(released) - at(pressed + 0.3)
    assert np.abs(moved[[0, 2]]).max() < 0.05 * moved[1]
    coasted = at(released + 0.5) - at(released)
    assert 0 <= coasted[1] < 40.0
    rest = hand[t > released + 0.5]
    assert np.ptp(rest, axis=0).max() < 0.5
    print(f"over LCM: {speed:.1f} mm/s while held, coasted "
          f"{coasted[1]:.1f} mm after the release, then "
          f"within {np.ptp(rest, axis=0).max():.2f} mm")
