"""The real arm where it was left: `pa10drake driver --emulate` started at a
posture other than the scenario's, then `pa10drake hw` with no page open,
no pad and no sensor process; nothing that waits for a person or the
sensor moves the arm. Across processes, in a network namespace."""

import numpy as np
import pytest

from test_hardware_processes import NEEDS_NAMESPACE, in_namespace, pa10drake

pytestmark = NEEDS_NAMESPACE

# Where the owner left the arm: every joint away from the scenarios' angles.
LEFT_AT_DEG = (15.0, 40.0, -10.0, 85.0, 5.0, 50.0, -5.0)


def run_hw_from_elsewhere(tmp_path, scenario, *extra, seconds=4.0):
    """The driver's emulated arm at LEFT_AT_DEG, `pa10drake hw SCENARIO`
    for ``seconds``; returns (the log, hw's output)."""
    log = tmp_path / "hw.npz"
    start = " ".join(f"{q:g}" for q in LEFT_AT_DEG)
    result = in_namespace(
        f"{pa10drake('driver', '--emulate', '--duration', '60')} "
        f"--initial-positions-deg {start} > {tmp_path}/driver.out 2>&1 & "
        f"DRIVER=$!; sleep 1; "
        f"{pa10drake('hw', scenario, '--duration', str(seconds), '--log', str(log), *extra)} "
        f"< /dev/null; RC=$?; kill $DRIVER; wait; exit $RC",
        timeout=240)
    assert result.returncode == 0, result.stdout + result.stderr
    return np.load(log), result.stdout + result.stderr


@pytest.mark.parametrize("scenario", [
    "diagrams/gamepad_teleop.yaml", "diagrams/pose_teleop.yaml",
    "diagrams/joint_teleop.yaml"])
def test_a_teleop_scenario_does_not_move_an_arm_left_elsewhere(
        tmp_path, scenario):
    log, out = run_hw_from_elsewhere(tmp_path, scenario)
    th, hand = log["th"], log["frame"][:, 9:]
    assert np.allclose(th[0], np.deg2rad(LEFT_AT_DEG), atol=1e-6)
    moved_mm = np.linalg.norm(hand - hand[0], axis=1).max()
    turned_deg = np.rad2deg(np.abs(th - th[0]).max())
    print(f"{scenario}: hand {moved_mm:.4f} mm, joints {turned_deg:.5f} deg")
    assert moved_mm < 1.0
    assert turned_deg < 0.1
    # It says, in one line, that the arm is not where the scenario starts.
    said = [line for line in out.splitlines()
            if "the arm starts away from the scenario" in line]
    assert len(said) == 1, out
    assert "S1 +15.0°" in said[0] and "W2 -5.0°" in said[0]


def test_press_and_slide_with_no_sensor_holds_the_arm_and_says_why(tmp_path):
    log, out = run_hw_from_elsewhere(tmp_path, "diagrams/hardware_press.yaml")
    th, hand = log["th"], log["frame"][:, 9:]
    moved_mm = np.linalg.norm(hand - hand[0], axis=1).max()
    turned_deg = np.rad2deg(np.abs(th - th[0]).max())
    print(f"press with no sensor: hand {moved_mm:.4f} mm, joints "
          f"{turned_deg:.5f} deg")
    assert moved_mm < 1.0
    assert turned_deg < 0.1
    assert "force sensor reading stale" in out
    assert "press and slide: waits for the sensor's readings to be OK" in out
    # Nothing was pressed, so nothing is backed off.
    assert "done (nothing pressed, nothing to back off)" in out


def test_a_scripted_tour_still_moves_from_where_the_arm_is(tmp_path):
    log, out = run_hw_from_elsewhere(tmp_path, "diagrams/hardware.yaml",
                                     "--no-meshcat", seconds=3.0)
    hand = log["frame"][:, 9:]
    assert np.linalg.norm(hand[-1] - hand[0]) > 100.0
    assert "the arm starts away from the scenario" in out


# Wall-clock: how soon the driver commands zero (CI runs the realtime
# tests alone, on the quiet machine).
@pytest.mark.realtime
def test_ctrl_c_in_hw_ends_the_run_and_the_driver_ramps_the_arm_at_once(
        tmp_path):
    import json
    import sys
    from test_hardware_processes import LISTENER
    listener = tmp_path / "listener.py"
    listener.write_text(LISTENER)
    statuses = tmp_path / "statuses.json"
    signalled = tmp_path / "signalled"
    log = tmp_path / "hw.npz"
    result = in_namespace(
        f"{sys.executable} {listener} {statuses} 9 & "
        f"{pa10drake('driver', '--emulate', '--duration', '10')} "
        f"> {tmp_path}/driver.out 2>&1 & "
        f"sleep 1; {pa10drake('hw', '--no-meshcat', '--duration', '20', '--log', str(log))} "
        f"> {tmp_path}/hw.out 2>&1 < /dev/null & HW=$!; "
        f"sleep 4; python3 -c 'import time; print(time.time())' > {signalled};"
        f" kill -INT $HW; wait $HW; echo hw=$?; wait", timeout=120)
    assert "hw=0" in result.stdout, result.stdout + result.stderr
    out = (tmp_path / "hw.out").read_text()
    assert "ended by SIGINT" in out
    assert np.load(log)["t"][-1] < 10.0
    rows = json.loads(statuses.read_text())
    at = float(signalled.read_text())
    after = [r for r in rows if r[0] >= at]
    moving = max(np.abs(r[3]).max() for r in rows if r[0] < at)
    # The driver ramps at its acceleration limit from the zero command hw
    # sends as it ends, without waiting for its 50 ms watchdog.
    stopped = next(r[0] for r in after if not np.any(r[3]))
    print(f"moving at {moving:.3f} rad/s; commanded zero "
          f"{stopped - at:.3f} s after SIGINT")
    assert moving > 0.01
    assert stopped - at <= 0.25
