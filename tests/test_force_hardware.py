"""The force loop on the real-arm path across processes: `pa10drake driver
--emulate`, the emulated wrist sensor `pa10drake ft-sensor` (a contact plane
at the table's top) and `pa10drake hw`, in a network namespace."""

import numpy as np
import pytest

from test_hardware_processes import NEEDS_NAMESPACE, in_namespace, pa10drake

from pa10drake.force.wrench_conditioner import NOT_FINITE, OK, STALE

# Three real-time processes: run on a quiet machine (CI runs the realtime
# tests alone, after the suites; beside them one run held RMS 1.9 N).
pytestmark = [
    pytest.mark.realtime,
    NEEDS_NAMESPACE,
]

SCENARIO = "diagrams/hardware_press.yaml"
START = ["--initial-positions-deg", "0", "45", "0", "100", "0", "35", "0"]


def press(tmp_path, duration, sensor_args):
    log = tmp_path / "hw.npz"
    result = in_namespace(
        f"{pa10drake('driver', '--emulate', *START, '--duration', str(duration + 30))}"
        f" > {tmp_path}/driver.out 2>&1 & DRIVER=$!; "
        f"{pa10drake('ft-sensor', SCENARIO, *sensor_args)}"
        f" > {tmp_path}/sensor.out 2>&1 & SENSOR=$!; "
        f"sleep 1; {pa10drake('hw', SCENARIO, '--duration', str(duration), '--log', str(log))}; "
        f"kill $DRIVER $SENSOR; wait", timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    return np.load(log), result.stdout + result.stderr


def zero_within_two_periods(data, code, duration, after=0.0):
    """The force loop's output is zero from two steps after the first step
    with ``code`` (after ``after`` s) until the reading is OK again or the
    run's ``duration`` ends (then the tool backs off, which needs no
    reading: it moves away from the surface)."""
    status, t = data["force_status"], data["t"]
    first = np.argmax((status == code) & (t > after))
    assert status[first] == code
    recovered = np.flatnonzero((status == OK) & (t > t[first]))
    end = min(recovered[0] if recovered.size else t.size,
              np.searchsorted(t, duration))
    assert np.all(data["force_vel"][first + 2:end] == 0.0)
    return t[first]


def test_press_and_slide_over_lcm_holds_the_force(tmp_path):
    data, output = press(tmp_path, 13, [])
    t, fz = data["t"], data["force"][:, 2]
    # On a loaded machine the sensor process may miss the 50 ms timeout
    # now and then: the loop holds through it (judged on the OK steps).
    fresh = data["force_status"] == OK
    assert np.mean(fresh[t > 0.31]) > 0.95
    contact = t[np.argmax(fz > 5.0)]
    # Until the run's 13 s; then the tool backs off (tested with the
    # phases).
    holding = (t > contact + 1.0) & (t < 13.0) & fresh
    assert np.ptp(t[holding]) > 10.0
    # Three processes sharing two cores with a test suite are not real
    # time: the loop is judged as the issue asks, RMS within 1 N, and at
    # least 95 % of the steps within 10 ± 1 N (on a quiet machine: all of
    # them, 0.01 N off at most; the in-process test checks the settling).
    error = np.abs(fz[holding] - 10.0)
    rms = np.sqrt(np.mean(error ** 2))
    print(f"\n  over LCM: contact at {contact:.3f} s; from 1 s after it "
          f"{error.max():.2f} N off at most, RMS {rms:.2f} N, "
          f"{np.mean(error < 1.0):.1%} of steps within 1 N; "
          f"{np.mean(fresh[t > 0.31]):.1%} of steps fresh")
    assert rms < 1.0
    assert np.mean(error < 1.0) > 0.95
    # It slid 200 mm at 20 mm/s while pressing (from 1 s after contact).
    x = data["frame"][:, 9]
    assert x[-1] - x[np.searchsorted(t, contact)] == pytest.approx(
        200.0, abs=2.0)
    # The diagram slides its target at 20 mm/s of its own time; the arm,
    # the emulator in another process, follows it: frm_ctrl's lag k_pv·v
    # (4 mm on a quiet machine), and what a busy VM starves the driver's
    # loop of now and then (once in CI the arm fell 11 mm further behind
    # over 8 s, a polyfit of it read 18.8 mm/s, and it caught up: the
    # 200 mm all slid).
    target = data["target"][:, 9]
    sliding = (t > contact + 4.0) & (t < contact + 10.0)
    assert np.polyfit(t[sliding], target[sliding], 1)[0] == pytest.approx(
        20.0, rel=0.01)
    behind = np.abs(target[sliding] - x[sliding])
    print(f"  the arm {behind.mean():.2f} mm from the sliding target on "
          f"average, {behind.max():.2f} mm at most")
    assert behind.max() < 20.0
    assert data["min_distance"].min() >= 20.0 - 1e-6
    assert np.all(data["stopped"] == 0)
    assert "force task: contact at" in output


def test_a_silent_sensor_over_lcm_stops_the_force_loop(tmp_path):
    # The sensor stops after 5 s of its own clock; the run's 7 s of
    # diagram time take at least 7 s: the reading goes stale in it.
    data, output = press(tmp_path, 7, ["--duration", "5"])
    stale = zero_within_two_periods(data, STALE, 7, after=0.31)
    assert stale < 7.0
    assert "force sensor reading stale" in output
    assert np.all(data["stopped"] == 0)


def test_a_non_finite_reading_over_lcm_stops_the_force_loop(tmp_path):
    data, output = press(tmp_path, 6, ["--nan-after", "4"])
    zero_within_two_periods(data, NOT_FINITE, 6)
    assert not np.any(data["force_status"][data["t"] > 0.31] == STALE)
    assert "force sensor reading not finite" in output
    assert np.all(np.isfinite(data["vel"]))
    assert np.all(data["stopped"] == 0)
