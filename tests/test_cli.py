"""The pa10drake command as a user runs it."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
PA10DRAKE = [sys.executable, "-m", "pa10drake.cli"]


def run(*args):
    return subprocess.run([sys.executable, "-m", "pa10drake.cli", *args],
                          capture_output=True, text=True, timeout=300)


def test_help_lists_commands():
    result = run("--help")
    assert result.returncode == 0
    assert "info" in result.stdout and "sim" in result.stdout


def test_info_prints_joints_and_flange():
    result = run("info")
    assert result.returncode == 0, result.stderr
    for name in ("S1", "S2", "S3", "E1", "E2", "W1", "W2"):
        assert name in result.stdout
    assert "0.0 0.0 1327.0" in result.stdout


def test_sim_writes_the_log_of_the_design(tmp_path):
    log = tmp_path / "run.npz"
    plot = tmp_path / "run.png"
    result = subprocess.run(
        [sys.executable, "-m", "pa10drake.cli", "sim", "--no-meshcat",
         "--duration", "12", "--log", str(log), "--plot", str(plot)],
        capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert result.returncode == 0, result.stderr
    data = np.load(log)
    n = data["t"].size
    assert n > 11000
    assert data["th"].shape == (n, 7)
    assert data["vel"].shape == (n, 7)
    assert data["frame"].shape == (n, 12)
    assert data["target"].shape == (n, 12)
    assert data["state"].shape == (n,)
    assert np.sum(np.diff(data["state"]) > 0.5) >= 1
    assert plot.stat().st_size > 10000
    assert "arrivals:" in result.stdout
    # The guard's part of the summary, from the same log.
    smallest = data["min_distance"].min()
    assert (f"clearance: smallest {smallest:.1f} mm (safety 20 mm); guard "
            f"constraints active in "
            f"{np.count_nonzero(data['active_constraints'] > 0)} of {n} "
            f"steps") in result.stdout


def test_sim_refuses_a_bad_scenario(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("frm_ctrl: {k_pv: 0}\n")
    result = run("sim", str(bad), "--no-meshcat")
    assert result.returncode == 2
    assert "scenario: frm_ctrl" in result.stderr and "k_pv" in result.stderr


def test_hw_without_a_driver_says_so(tmp_path):
    scenario = tmp_path / "hw.yaml"
    scenario.write_text(
        'arm: !HardwareArm {lcm: {lcm_url: "memq://"}, wait_timeout: 0.5}\n')
    result = run("hw", str(scenario), "--no-meshcat", "--duration", "1")
    assert result.returncode == 2
    assert "no status from the PA10 driver" in result.stderr
    assert "`pa10drake driver` (--emulate or --backend)" in result.stderr


def test_sim_refuses_a_hardware_scenario():
    result = run("sim", "diagrams/hardware.yaml", "--no-meshcat")
    assert result.returncode == 2
    assert "pa10drake hw" in result.stderr


def test_scenario_text_overrides_the_file(tmp_path):
    # The default tour with a dynamic arm and a slower hand, from the command
    # line alone; a wrong tag there is refused with the option named.
    log = tmp_path / "run.npz"
    result = run("sim", "diagrams/simulation.yaml", "--no-meshcat",
                 "--duration", "0.5", "--log", str(log), "--scenario-text",
                 "{arm: !DynamicArm {}, frm_ctrl: {v_m: 50}}")
    assert result.returncode == 0, result.stderr
    speed = np.linalg.norm(np.diff(np.load(log)["frame"][:, 9:], axis=0),
                           axis=1) / 1e-3
    assert 40.0 < speed[-100:].min() and speed[-100:].max() <= 50.0
    dot = tmp_path / "d.dot"
    result = run("diagram", "--out", str(dot), "--depth", "2",
                 "--scenario-text", "{arm: !DynamicArm {}}")
    assert result.returncode == 0, result.stderr
    assert "plant" in dot.read_text()  # the dynamic arm's MultibodyPlant
    result = run("diagram", "--out", str(dot),
                 "--scenario-text", "{arm: !Flying {}}")
    assert result.returncode == 2
    assert "Flying" in result.stderr and "'arm'" in result.stderr


PROBE = """
import socket, sys, time
def reaches(address):
    try:
        socket.create_connection((address, 7000), timeout=1).close()
        return True
    except OSError:
        return False
end = time.time() + 90
while not reaches("127.0.0.1") and time.time() < end:
    time.sleep(0.2)
print("loopback", reaches("127.0.0.1"), "other", reaches("10.213.0.1"))
"""


@pytest.mark.parametrize("host, other_reaches", [(None, False), ("*", True)])
def test_meshcat_listens_on_loopback_unless_asked(tmp_path, host,
                                                  other_reaches):
    from test_hardware_processes import _can_unshare, in_namespace, pa10drake
    if not _can_unshare():
        pytest.skip("cannot create a network namespace here")
    probe = tmp_path / "probe.py"
    probe.write_text(PROBE)
    flags = ["--duration", "30", "--rate", "1"] + (
        ["--meshcat-host", f"'{host}'"] if host else [])
    result = in_namespace(
        "ip addr add 10.213.0.1/32 dev lo && "  # a second, non-loopback address
        f"{pa10drake('sim', *flags)} > {tmp_path}/sim.out 2>&1 & SIM=$!; "
        f"{sys.executable} {probe}; kill $SIM; wait", timeout=150)
    assert result.returncode == 0, result.stdout + result.stderr
    assert f"loopback True other {other_reaches}" in result.stdout, (
        result.stdout + (tmp_path / "sim.out").read_text())


def test_the_real_arm_with_teleop_needs_a_second_yes_for_a_remote_page():
    result = subprocess.run(
        PA10DRAKE + ["hw", "diagrams/pose_teleop.yaml", "--meshcat-host",
                     "0.0.0.0"],
        capture_output=True, text=True, timeout=120, cwd=REPO)
    assert result.returncode == 2
    assert "--allow-remote-teleop" in result.stderr


def test_sim_says_what_holds_the_arm_once_per_change():
    # A target under the table: out of reach (below the table top plus the
    # safety distance, 120 mm), then the guard holds the tool above it.
    result = run("sim", "--no-meshcat", "--duration", "6", "--scenario-text",
                 "{target: {poses: [{xyz_mm: [950, 520, 50], "
                 "rpy_deg: [0, 0, 75]}]}}")
    assert result.returncode == 0, result.stderr
    lines = [line for line in result.stdout.splitlines()
             if line.startswith("t = ")]
    assert "target out of reach by 70.0 mm" in lines[0]
    held = [line for line in lines if "the collision guard holds the arm "
            "back: tool is " in line and "mm from obstacle 'table'" in line]
    assert len(held) == 1 and "(safety 20 mm)" in held[0]
    assert len(lines) <= 4  # one line per change, not per step
    # A joint driven into its limit: said when it gets there.
    result = run("sim", "--no-meshcat", "--duration", "4", "--scenario-text",
                 "{target: {poses: []}, mixer: {cartesian: [0, 0, 0, 0, 0, "
                 "0], joint: [1, 1, 1, 1, 1, 1, 1]}, joint_task: {velocity: "
                 "[1.0, 0, 0, 0, 0, 0, 0]}, obstacles: []}")
    assert result.returncode == 0, result.stderr
    limit = [line for line in result.stdout.splitlines()
             if "S1 held at its limit (+177.0°, limit ±177°)" in line]
    assert len(limit) == 1
    t = float(limit[0].split()[2])
    assert t == pytest.approx(np.deg2rad(177.0), abs=0.02)


def test_the_page_shows_each_reason_as_a_button():
    import io
    from pydrake.geometry import Meshcat
    from pydrake.systems.analysis import Simulator
    from pa10drake.scenario import LoadScenario
    from pa10drake.station import BuildRmrcDiagram, ReachableWorkspace
    from pa10drake.status import ArmStatus
    scenario = LoadScenario(text="{target: {poses: [{xyz_mm: [950, 520, 50],"
                                 " rpy_deg: [0, 0, 75]}]}}")
    meshcat = Meshcat()
    build = BuildRmrcDiagram(scenario, meshcat)
    simulator = Simulator(build.diagram)
    out = io.StringIO()
    status = ArmStatus(build, simulator.get_context(), scenario,
                       ReachableWorkspace(scenario), meshcat, out=out)
    for k in range(1, 301):
        simulator.AdvanceTo(0.01 * k)
        status.check(0.01 * k)
    # Both reasons, each a button of its own; nothing else.
    for label in ("arm: target out of reach", "arm: guard holds: tool–table"):
        assert meshcat.GetButtonClicks(label) == 0
    with pytest.raises(RuntimeError):
        meshcat.GetButtonClicks("arm: nothing holds it")
    assert out.getvalue().count("\n") == 2


def test_the_real_arm_with_no_deadman_button_needs_a_yes():
    result = run("hw", "diagrams/gamepad_teleop.yaml", "--scenario-text",
                 "{target: !GamepadTeleop {deadman: false}}")
    assert result.returncode == 2
    assert "no dead-man button" in result.stderr
    assert "--allow-no-deadman" in result.stderr


def _started(process):
    """Reads the run's stderr up to its start line (a busy machine may take
    many seconds to build the diagram) and returns what it read."""
    lines = []
    for line in process.stderr:
        lines.append(line)
        if "Ctrl-C ends the run" in line:
            return "".join(lines)
    raise AssertionError("no start line; stderr: " + "".join(lines))


def test_the_first_ctrl_c_ends_the_run_with_its_log_the_second_quits(
        tmp_path):
    import signal
    import time
    log = tmp_path / "run.npz"
    process = subprocess.Popen(
        [*PA10DRAKE, "sim", "--no-meshcat", "--rate", "1", "--log", str(log)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        stdin=subprocess.DEVNULL)
    assert "sim: running " in _started(process)
    time.sleep(2.0)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=120)
    assert process.returncode == 0, err
    assert "SIGINT: ending the run" in err
    assert "ended by SIGINT" in out
    t = np.load(log)["t"]
    assert 0.2 < t[-1] < 25.0
    # Twice (here while press and slide backs off, which takes a second):
    # out at once, with Python's KeyboardInterrupt.
    process = subprocess.Popen(
        [*PA10DRAKE, "sim", "diagrams/press_and_slide.yaml", "--no-meshcat",
         "--rate", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        stdin=subprocess.DEVNULL)
    _started(process)
    time.sleep(2.0)
    process.send_signal(signal.SIGINT)
    time.sleep(0.3)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=60)
    assert process.returncode != 0
    assert "backing off" in out and "backed off" not in out
    assert "ended by" not in out
