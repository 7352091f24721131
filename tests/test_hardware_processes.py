"""The hardware path across processes: `pa10drake driver --emulate` and
`pa10drake hw`, inside a network namespace each test creates (multicast on
its own loopback, nothing leaves it)."""

import json
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

PA10DRAKE = [sys.executable, "-m", "pa10drake.cli"]


def _can_unshare():
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return False
    probe = subprocess.run(
        ["unshare", "-n", "sh", "-c",
         "ip link set lo up && ip route add 224.0.0.0/4 dev lo"],
        capture_output=True)
    return probe.returncode == 0


# The tests that run processes in a network namespace of their own.
NEEDS_NAMESPACE = pytest.mark.skipif(
    not _can_unshare(),
    reason="cannot create a network namespace here (unshare -n needs "
           "root or user namespaces)")
pytestmark = NEEDS_NAMESPACE

LISTENER = textwrap.dedent("""
    import json, select, sys, time
    import lcm
    from pa10drake.lcmtypes import lcmt_pa10_status
    out, seconds = sys.argv[1], float(sys.argv[2])
    lc = lcm.LCM("udpm://239.255.76.67:7667?ttl=0")
    rows = []
    def on_status(channel, data):
        s = lcmt_pa10_status.decode(data)
        rows.append([time.time(), s.state, s.session_id,
                     list(s.joint_velocity_commanded),
                     list(s.joint_position_measured)])
    lc.subscribe("PA10_STATUS", on_status)
    end = time.time() + seconds
    while time.time() < end:
        if select.select([lc.fileno()], [], [], 0.05)[0]:
            lc.handle()
    json.dump(rows, open(out, "w"))
""")


def in_namespace(script, timeout=120):
    """Runs a shell script in a fresh network namespace with multicast on
    its loopback."""
    return subprocess.run(
        ["unshare", "-n", "sh", "-c",
         "ip link set lo up && ip route add 224.0.0.0/4 dev lo && " + script],
        capture_output=True, text=True, timeout=timeout)


def pa10drake(*args):
    return " ".join(PA10DRAKE + list(args))


def test_driver_and_hw_reach_a_waypoint(tmp_path):
    log = tmp_path / "hw.npz"
    result = in_namespace(
        f"{pa10drake('driver', '--emulate', '--duration', '14')} "
        f"> {tmp_path}/driver.out 2>&1 & "
        f"sleep 1; {pa10drake('hw', '--no-meshcat', '--duration', '10', '--log', str(log))}; "
        f"wait")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "late steps" in result.stdout
    data = np.load(log)
    arrival = np.flatnonzero(np.diff(data["state"]) > 0.5)
    assert arrival.size >= 1
    i = arrival[0] + 1
    assert np.linalg.norm(data["frame"][i, 9:] - data["target"][i, 9:]) <= 1.0
    print(result.stdout)
    print((tmp_path / "driver.out").read_text())


def test_killed_commander_stops_the_arm_within_half_a_second(tmp_path):
    listener = tmp_path / "listener.py"
    listener.write_text(LISTENER)
    statuses = tmp_path / "statuses.json"
    kill_time = tmp_path / "kill_time"
    result = in_namespace(
        f"{sys.executable} {listener} {statuses} 9 & "
        f"{pa10drake('driver', '--emulate', '--duration', '10')} "
        f"> {tmp_path}/driver.out 2>&1 & "
        f"sleep 1; {pa10drake('hw', '--no-meshcat', '--duration', '20')} "
        f"> {tmp_path}/hw.out 2>&1 & HW=$!; "
        f"sleep 4; python3 -c 'import time; print(time.time())' > {kill_time};"
        f" kill -9 $HW; wait")
    assert result.returncode == 0, result.stdout + result.stderr
    rows = json.loads(statuses.read_text())
    killed = float(kill_time.read_text())
    before = [r for r in rows if r[0] < killed]
    after = [r for r in rows if r[0] >= killed]
    # It was moving when killed ...
    assert max(np.abs(r[3]).max() for r in before[-200:]) > 0.01
    # ... and the driver's commanded velocity is zero within 0.5 s.
    stopped = next(r[0] for r in after if not np.any(r[3]))
    print(f"commanded zero {stopped - killed:.3f} s after kill -9")
    assert stopped - killed <= 0.5
    assert all(not np.any(r[3]) for r in after if r[0] > stopped)
