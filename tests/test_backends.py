"""Backends plugged into `pa10drake driver` from outside: `--backend
MODULE:CLASS|NAME`, `--list-backends`, `--check-backend`, with the tests'
own backends (tests/backends_for_tests.py, none of them the emulator) and
a backend registered under the entry-point group by a dist the test makes.
Every case runs the real command; the hardware path runs driver and
`pa10drake hw` in a network namespace (tests/test_hardware_processes.py's
helpers), skipped with the reason where one cannot be made."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from backends_for_tests import INJECTED_FAULT
from test_hardware_processes import NEEDS_NAMESPACE, in_namespace, pa10drake

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parent
DRIVER = [sys.executable, "-m", "pa10drake.cli", "driver"]
START_DEG = "0,30,0,90,0,60,0"

needs_namespace = NEEDS_NAMESPACE


def driver(*args, path=(), stdin=None, timeout=120):
    """Runs `pa10drake driver ARGS` with tests/ (and ``path``) on the
    Python path."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(TESTS), *map(str, path)]))
    return subprocess.run(DRIVER + list(args), capture_output=True,
                          text=True, env=env, input=stdin, timeout=timeout,
                          cwd=REPO)


def check_lines(result):
    """{check name: line} of a --check-backend run."""
    lines = {}
    for line in result.stdout.splitlines():
        verdict, _, rest = line.partition(" ")
        if verdict in ("PASS", "FAIL"):
            lines[rest.split(":")[0]] = line
    return lines


# The checks against the wall clock: on a loaded machine (make test beside
# other work) a call can take longer than its budget. The suite checks the
# rest and that these are run; test_the_emulator_keeps_the_timing_budget
# (realtime, run alone in CI) that they pass.
TIMING = {"read time", "write time"}


def failed_checks(result):
    """The names of the checks a --check-backend run failed; its exit code
    and last line agree with them."""
    failed = {name for name, line in check_lines(result).items()
              if line.startswith("FAIL")}
    assert result.returncode == (1 if failed else 0), \
        result.stdout + result.stderr
    if failed:
        assert result.stderr.strip().splitlines()[-1].endswith(
            ", ".join(name for name in check_lines(result)
                      if name in failed)), result.stderr
    return failed


# ---------------------------------------------------------------- names

def test_list_backends_shows_the_emulator():
    result = driver("--list-backends")
    assert result.returncode == 0, result.stderr
    assert "emulator  pa10drake.driver.emulator:EmulatedPa10" in \
        result.stdout.splitlines()


def make_dist(root):
    """A dist on ``root`` (a directory for the Python path) whose
    entry_points.txt registers the tests' servo as `test-servo`: a real
    entry point, as pip would install it."""
    info = root / "pa10_test_backends-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: pa10-test-backends\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[pa10drake.backends]\n"
        "test-servo = backends_for_tests:FirstOrderServo\n")
    return root


def test_a_registered_backend_is_listed_and_runs_by_name(tmp_path):
    path = [make_dist(tmp_path)]
    listed = driver("--list-backends", path=path)
    assert listed.returncode == 0, listed.stderr
    assert "test-servo  backends_for_tests:FirstOrderServo" in \
        listed.stdout.splitlines()
    assert "emulator" in listed.stdout
    record = tmp_path / "record.json"
    run = driver("--backend", "test-servo", "--backend-option",
                 f"record={record}", "--lcm-url", "memq://", "--duration",
                 "0.3", path=path)
    assert run.returncode == 0, run.stderr
    assert "backend test-servo (backends_for_tests:FirstOrderServo)" in \
        run.stdout
    writes = json.loads(record.read_text())["writes"]
    assert len(writes) >= 100  # ticking (1 kHz for 0.3 s, less when late)
    checked = driver("--check-backend", "test-servo", "--check-ticks", "300",
                     path=path)
    assert len(check_lines(checked)) == 12
    assert failed_checks(checked) <= TIMING, checked.stdout


@pytest.mark.parametrize("args, words", [
    (["--backend", "no_such_backend_module:Arm"],
     "no module named 'no_such_backend_module' on the Python path"),
    (["--backend", "backends_for_tests:NoSuchClass"],
     "module backends_for_tests has no attribute 'NoSuchClass'"),
    (["--backend", "backends_for_tests:NotABackend"],
     "is not a subclass of pa10drake.driver.backend.Pa10Backend"),
    (["--backend", "backends_for_tests:Unfinished"],
     "Unfinished does not implement position_limits, read"),
    (["--backend", "backends_for_tests:FirstOrderServo", "--backend-option",
      "stiffness=3"],
     "FirstOrderServo(stiffness='3'): got an unexpected keyword argument "
     "'stiffness' (it takes: initial_positions_deg, fault_after_s"),
    (["--backend", "no-such-name"],
     "backend 'no-such-name': no such registered backend (registered under "
     "pa10drake.backends: emulator"),
    (["--backend", "backends_for_tests:"], "expected MODULE:CLASS"),
    (["--backend", "backends_for_tests:FirstOrderServo", "--backend-option",
      "stiffness"], "--backend-option 'stiffness': expected KEY=VALUE"),
    (["--backend", "backends_for_tests:FirstOrderServo",
      "--initial-positions-deg", "0", "0", "0", "0", "0", "0", "0"],
     "--initial-positions-deg applies only to --emulate"),
    (["--check-backend", "emulator", "--initial-positions-deg", "0", "0",
      "0", "0", "0", "0", "0"],
     "--initial-positions-deg applies only to --emulate"),
    (["--emulate", "--backend", "emulator"], "not allowed with argument"),
    ([], "choose the arm: --emulate (the emulated PA10; no vendor backend"),
])
def test_bad_backend_values_exit_2_naming_what_was_wrong(args, words):
    result = driver(*args, "--lcm-url", "memq://", "--duration", "0.1")
    assert result.returncode == 2, result.stdout + result.stderr
    assert words in result.stderr, result.stderr


def test_a_constructor_that_raises_exits_1_with_its_words():
    result = driver("--backend", "backends_for_tests:FailsToStart",
                    "--lcm-url", "memq://", "--duration", "0.1")
    assert result.returncode == 1, result.stdout + result.stderr
    assert "FailsToStart() failed: BackendFault: test servo: servo power " \
        "is off" in result.stderr


# ---------------------------------------------------------------- checks

@pytest.mark.parametrize("spec", [
    "emulator", "pa10drake.driver.emulator:EmulatedPa10",
    "backends_for_tests:FirstOrderServo"])
def test_check_backend_passes_good_backends(spec):
    result = driver("--check-backend", spec)
    print(result.stdout)
    lines = check_lines(result)
    assert set(lines) == {
        "position limits", "velocity limits", "tracking time constant",
        "read", "angles", "velocities", "fault", "write", "read time",
        "write time", "still", "close"}, lines
    assert "of 3000 calls" in lines["read time"]
    assert failed_checks(result) <= TIMING, result.stdout


@pytest.mark.realtime
def test_the_emulator_keeps_the_timing_budget():
    # Wall-clock: on the quiet machine (CI runs the realtime tests alone).
    result = driver("--check-backend", "emulator")
    print(result.stdout)
    assert failed_checks(result) == set(), result.stdout
    assert "passed all 12 checks" in result.stdout


def test_check_motion_moves_w2_one_degree_and_back_only_on_yes(tmp_path):
    record = tmp_path / "record.json"
    option = ["--backend-option", f"record={record}",
              "--backend-option", f"initial_positions_deg={START_DEG}"]
    declined = driver("--check-backend", "backends_for_tests:FirstOrderServo",
                      *option, "--check-ticks", "200", "--check-motion",
                      stdin="no\n")
    assert declined.returncode == 1, declined.stdout + declined.stderr
    assert "Type yes to move the arm" in declined.stdout
    assert "FAIL motion: not run: the answer was 'no', not 'yes'" in \
        declined.stdout
    assert "failed 1 of 13 checks: motion" in declined.stderr
    writes = json.loads(record.read_text())["writes"]
    assert writes and not any(any(v) for _, v in writes)  # zeros only

    moved = driver("--check-backend", "backends_for_tests:FirstOrderServo",
                   *option, "--check-ticks", "200", "--check-motion",
                   stdin="yes\n")
    print(moved.stdout)
    assert failed_checks(moved) <= TIMING, moved.stdout
    # W2 starts at 0: it moves up, away from neither limit in particular.
    assert "PASS motion: W2 commanded +1 deg at 0.05 rad/s" in moved.stdout
    u = np.array([v for _, v in json.loads(record.read_text())["writes"]])
    assert np.abs(u[:, :6]).max() == 0.0
    assert u[:, 6].max() == pytest.approx(0.05)
    assert u[:, 6].min() == pytest.approx(-0.05)


def test_check_backend_names_every_fault_of_a_broken_backend():
    result = driver("--check-backend",
                    "backends_for_tests:SixAnglesNanVelocitySlowRead",
                    "--check-ticks", "200")
    print(result.stdout)
    assert result.returncode == 1
    lines = check_lines(result)
    assert lines["angles"].startswith(
        "FAIL angles: 6 angles (expected 7) on 200 of 200 reads")
    assert lines["velocities"].startswith(
        "FAIL velocities: non-finite velocities on 200 of 200 reads "
        "(first: S3 = nan)")
    assert lines["read time"].startswith("FAIL read time: median 5.")
    assert lines["close"].startswith("PASS")  # the checks went on
    assert failed_checks(result) - {"write time"} == {
        "angles", "velocities", "read time", "still"}


@pytest.mark.parametrize("backend, failed, words", [
    ("AsymmetricLimits", "position limits",
     "FAIL position limits: asymmetric: lower -177 -94"),
    ("DriftingArm", "still",
     "FAIL still: under zero commands the largest drift"),
    ("CloseRaises", "close",
     "FAIL close: raised BackendFault: test servo: cannot engage the "
     "brakes"),
])
def test_check_backend_names_the_fault(backend, failed, words):
    result = driver("--check-backend", f"backends_for_tests:{backend}",
                    "--check-ticks", "300")
    assert words in result.stdout, result.stdout
    assert failed_checks(result) - TIMING == {failed}


# ---------------------------------------------------------------- the hardware path

def driver_line(*options, duration):
    """The shell words of `pa10drake driver` on the tests' servo."""
    return (f"PYTHONPATH={TESTS} "
            + pa10drake("driver", "--backend",
                        "backends_for_tests:FirstOrderServo",
                        "--backend-option",
                        f"initial_positions_deg={START_DEG}", *options,
                        "--duration", str(duration)))


def hw_line(*options):
    return pa10drake("hw", "diagrams/hardware.yaml", "--no-meshcat",
                     *options)


@needs_namespace
def test_the_tests_servo_runs_the_default_tour_on_the_hardware_path(
        tmp_path):
    log = tmp_path / "hw.npz"
    result = in_namespace(
        f"cd {REPO} && {driver_line(duration=14)} > {tmp_path}/driver.out "
        f"2>&1 & sleep 1; cd {REPO} && "
        f"{hw_line('--duration', '10', '--log', str(log))}; wait")
    driver_out = (tmp_path / "driver.out").read_text()
    print(result.stdout, driver_out)
    assert result.returncode == 0, result.stdout + result.stderr + driver_out
    assert "backend backends_for_tests:FirstOrderServo on" in driver_out
    data = np.load(log)
    arrival = np.flatnonzero(np.diff(data["state"]) > 0.5)
    assert arrival.size >= 1
    i = arrival[0] + 1
    assert np.linalg.norm(data["frame"][i, 9:] - data["target"][i, 9:]) <= 1.0


@needs_namespace
@pytest.mark.parametrize("how", ["report", "raise"])
def test_an_injected_fault_latches_and_both_processes_say_it(tmp_path, how):
    record = tmp_path / "record.json"
    fault_driver = driver_line(
        "--backend-option", "fault_after_s=1.0", "--backend-option",
        f"fault_how={how}", "--backend-option", f"record={record}",
        duration=10)
    result = in_namespace(
        f"cd {REPO} && ({fault_driver} > {tmp_path}/driver.out "
        f"2> {tmp_path}/driver.err; echo $? > {tmp_path}/driver.rc) & "
        f"sleep 1; cd {REPO} && "
        f"{hw_line('--duration', '6')}; wait")
    driver_err = (tmp_path / "driver.err").read_text()
    print(result.stdout, driver_err)
    assert result.returncode == 0, result.stdout + result.stderr
    # The driver: exit 1, the backend's words at once and at the end.
    assert (tmp_path / "driver.rc").read_text().strip() == "1"
    words = INJECTED_FAULT if how == "report" else \
        f"backend read failed: {INJECTED_FAULT}"
    assert f"FAULT (latched, zero velocity sent from now on; restart the " \
        f"driver to clear it): {words}" in driver_err
    assert f"ended in FAULT: {words}" in driver_err
    # pa10drake hw: the driver faulted, and why.
    assert f"the driver faulted (FAULT latches: zero velocity until the " \
        f"driver restarts): {words}" in result.stdout
    # The backend: moving before its fault, zero from the fault on.
    recorded = json.loads(record.read_text())
    fault_at = recorded["fault_at"]
    assert fault_at is not None
    before = [v for t, v in recorded["writes"] if t < fault_at]
    after = [v for t, v in recorded["writes"] if t > fault_at]
    assert any(any(v) for v in before)
    assert len(after) > 1000  # the driver went on writing, for seconds
    assert not any(any(v) for v in after)


@pytest.mark.parametrize("signal_name", ["SIGINT", "SIGTERM"])
def test_a_signal_stops_a_plugged_in_backend_cleanly(tmp_path, signal_name):
    record = tmp_path / "record.json"
    env = dict(os.environ, PYTHONPATH=str(TESTS))
    process = subprocess.Popen(
        DRIVER + ["--backend", "backends_for_tests:FirstOrderServo",
                  "--backend-option", f"record={record}", "--lcm-url",
                  "memq://"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        cwd=REPO)
    started = process.stdout.readline()
    assert "backend backends_for_tests:FirstOrderServo on memq://" in started
    process.send_signal(getattr(signal, signal_name))
    out, err = process.communicate(timeout=30)
    assert process.returncode == 0, err
    assert f"stopped ({signal_name})" in out
    assert json.loads(record.read_text())["writes"]  # close() ran


def test_realtime_priority_applies_to_the_checks_too():
    result = driver("--check-backend", "backends_for_tests:FirstOrderServo",
                    "--check-ticks", "100", "--realtime-priority", "10")
    if result.returncode == 1 and \
            "cannot set SCHED_FIFO priority 10" in result.stderr:
        pytest.skip("no privilege for SCHED_FIFO here: " + result.stderr)
    assert failed_checks(result) <= TIMING, result.stdout
