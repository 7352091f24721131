"""Press and slide on the real-arm path from start to end, across processes
(`pa10drake driver --emulate`, the emulated wrist sensor `pa10drake
ft-sensor`, `pa10drake hw`, in a network namespace): no motion before the
sensor's readings are OK, the approach's limit, the back-off at the end of
the run, and a protective stop reset from the terminal."""

import numpy as np
import pytest

from test_hardware_processes import NEEDS_NAMESPACE, in_namespace, pa10drake

from pa10drake.force.wrench_conditioner import OK

# Three real-time processes: run on a quiet machine (CI runs the realtime
# tests alone, after the suites).
pytestmark = [
    pytest.mark.realtime,
    NEEDS_NAMESPACE,
]

SCENARIO = "diagrams/hardware_press.yaml"
# The tool 12 mm above the table's top, pointing down.
NEAR_TABLE = "0 45 0 100 0 35 0"


def press(tmp_path, duration, *, start=NEAR_TABLE, sensor_after=0.0,
          text="{}", stdin="< /dev/null"):
    """The three processes: the driver's arm at ``start`` (degrees), the
    sensor process started ``sensor_after`` s after `pa10drake hw`;
    returns (hw's log, hw's output)."""
    log = tmp_path / "hw.npz"
    result = in_namespace(
        f"{pa10drake('driver', '--emulate', '--duration', str(duration + 30))}"
        f" --initial-positions-deg {start} > {tmp_path}/driver.out 2>&1 & "
        f"DRIVER=$!; sleep 1; "
        f"(sleep {sensor_after}; exec {pa10drake('ft-sensor', SCENARIO)}) "
        f"> {tmp_path}/sensor.out 2>&1 & SENSOR=$!; "
        f"{stdin} {pa10drake('hw', SCENARIO, '--duration', str(duration), '--log', str(log), '--scenario-text', repr(text))}; "
        f"RC=$?; kill $DRIVER $SENSOR; wait; exit $RC", timeout=180)
    assert result.returncode == 0, result.stdout + result.stderr
    return np.load(log), result.stdout + result.stderr


def test_nothing_moves_before_the_sensor_then_it_presses_and_backs_off(
        tmp_path):
    data, output = press(tmp_path, 6.0, sensor_after=2.0)
    t, hand, status = data["t"], data["frame"][:, 9:], data["force_status"]
    first_ok = np.argmax(status == OK)
    # The sensor process starts 2 s after hw's, which spends up to 0.6 s
    # of them starting (imports, the diagram) on a loaded machine.
    assert t[first_ok] > 1.0
    still = np.linalg.norm(hand[:first_ok] - hand[0], axis=1).max()
    turned = np.rad2deg(np.abs(data["th"][:first_ok] - data["th"][0]).max())
    assert still < 0.1 and turned < 0.01
    assert np.all(data["force_vel"][:first_ok] == 0.0)
    assert "press and slide: waits for the sensor's readings to be OK" in \
        output
    # It pressed, then backed off 20 mm at the end: the force ~0 N.
    fz, z = data["force"][:, 2], hand[:, 2]
    pressing = np.flatnonzero(fz > 5.0)
    assert pressing.size
    end = np.searchsorted(t, 6.0)
    lifted = z[-1] - z[end - 1]
    print(f"still {still:.4f} mm for the {t[first_ok]:.2f} s without the "
          f"sensor; pressed {fz[end - 1]:.2f} N; backed off {lifted:.2f} mm;"
          f" then {fz[-1]:.2f} N")
    assert fz[end - 1] == pytest.approx(10.0, abs=2.0)
    assert lifted == pytest.approx(20.0, abs=1.0)
    assert abs(fz[-1]) < 1.0
    assert "press and slide: backed off 20 mm; done" in output


def test_an_approach_with_no_surface_stops_after_max_approach_mm(tmp_path):
    # The tool 160 mm above the table; the approach may go 60 mm.
    data, output = press(tmp_path, 6.0, start="0 30 0 100 0 50 0",
                         text="{force_task: !PressAndSlide "
                              "{max_approach_mm: 60, "
                              "approach_speed_mm_s: 40}}")
    z = data["frame"][:, 11]
    began = z[np.argmax(data["force_vel"][:, 2] != 0.0)]
    low = z.min()
    print(f"went {began - low:.2f} mm down without contact")
    # 60 mm, and what the lagging arm coasts (61.0-62.0 mm measured).
    assert 59.5 < began - low < 65.0
    assert "press and slide: no contact within 60 mm; the arm holds" in \
        output


def test_a_protective_stop_is_reset_from_the_terminal(tmp_path):
    # A 5 N limit: the 10 N press trips it at contact; `reset` typed in
    # hw's terminal 5 s into the run resets it.
    data, output = press(tmp_path, 8.0, text="{force_sensor: {limit_n: 5}}",
                         stdin="(sleep 6; echo reset) |")
    assert "the arm is stopped until reset" in output
    assert "protective stop reset from the terminal" in output
    stopped = data["stopped"]
    first = np.argmax(stopped > 0)
    assert stopped[first] > 0 and np.any(stopped[first:] == 0)
