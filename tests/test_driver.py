"""The PA10 driver: its messages, the safety core on the emulated arm, the
LCM loop, and the driver process (cross-process, in a network namespace).

Run as a script, this file is the cross-process test's other side: the
orchestrator (commander and observer) and the commander that gets killed.
"""

import json
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import lcm
import numpy as np
import pytest

from pa10drake.driver import (
    ACCELERATION_LIMITS, BRAKING_MARGIN, COMMAND_CHANNEL, DEFAULT_TIMEOUT,
    STATUS_CHANNEL, BackendFault, DriverCore, EmulatedPa10, LcmDriverLoop)
from pa10drake.driver.main import main as driver_main
from pa10drake.lcmtypes import lcmt_pa10_command
from pa10drake.lcmtypes import lcmt_pa10_status as Status
from pa10drake.pa10 import NUM_JOINTS, POSITION_LIMITS, VELOCITY_LIMITS
from pa10drake.scenario import DEFAULT_LCM_URL

REPO = Path(__file__).resolve().parents[1]
PERIOD = 1e-3
Q0 = np.deg2rad([0.0, 30.0, 0.0, 90.0, 0.0, 60.0, 0.0])
ZERO = np.zeros(NUM_JOINTS)
A_STEP = ACCELERATION_LIMITS * PERIOD
# Float slack on per-tick comparisons.
EPS = 1e-12


def make_command(v, *, seq, session, num_joints=NUM_JOINTS):
    command = lcmt_pa10_command()
    command.utime = int(time.time() * 1e6)
    command.seq = seq
    command.session_id = session
    command.num_joints = num_joints
    command.joint_velocity = [float(x) for x in v]
    return command


class FakeClock:
    """An injected clock: time moves only when a test moves it."""

    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now

    def advance(self, dt):
        self.now += dt


class Bench:
    """A DriverCore on an EmulatedPa10 sharing one injected clock; the
    commander is the test, at 200 Hz unless told otherwise."""

    def __init__(self, q0=Q0, *, timeout=DEFAULT_TIMEOUT,
                 make_arm=EmulatedPa10):
        self.clock = FakeClock()
        self.arm = make_arm(q0, clock=self.clock)
        self.core = DriverCore(self.arm, clock=self.clock, timeout=timeout)
        self.session = 7001
        self.seq = 0

    def send(self, v, *, session=None, seq=None, num_joints=NUM_JOINTS):
        """Submits a command (the next seq unless given); returns the
        driver's verdict."""
        if seq is None:
            self.seq += 1
            seq = self.seq
        return self.core.submit(make_command(
            v, seq=seq, session=self.session if session is None else session,
            num_joints=num_joints))

    def tick(self):
        self.clock.advance(PERIOD)
        return self.core.tick()

    def run(self, seconds, v=None, *, every=5):
        """Ticks for ``seconds``, sending ``v`` every ``every`` ticks (from
        the first), or nothing when ``v`` is None; returns the statuses."""
        statuses = []
        for k in range(int(round(seconds / PERIOD))):
            if v is not None and k % every == 0:
                assert self.send(v) == Status.FAULT_NONE, \
                    self.core.tick().message
            statuses.append(self.tick())
        return statuses

    def start(self):
        """Adopts the bench's session with a zero command."""
        assert self.send(ZERO) == Status.FAULT_NONE
        return self.tick()


def commanded(statuses):
    return np.array([s.joint_velocity_commanded for s in statuses])


def measured(statuses):
    return np.array([s.joint_position_measured for s in statuses])


def bits(shift, joints):
    return sum(1 << (shift + i) for i in joints)


# --- Messages -------------------------------------------------------------

def test_committed_messages_are_what_lcm_gen_makes(tmp_path):
    lcm_gen = Path(sys.executable).with_name("lcm-gen")
    subprocess.run([str(REPO / "lcmtypes" / "generate.sh"), str(tmp_path)],
                   check=True, env={"LCM_GEN": str(lcm_gen), "PATH": "/bin"})
    generated = sorted(p.name for p in tmp_path.glob("*.py"))
    assert generated == ["lcmt_pa10_command.py", "lcmt_pa10_status.py"]
    for name in generated:
        committed = REPO / "pa10drake" / "lcmtypes" / name
        assert committed.read_text() == (tmp_path / name).read_text(), (
            f"{committed} differs from lcm-gen's output: run "
            f"lcmtypes/generate.sh")


def test_messages_round_trip_and_constants():
    command = make_command([0.1] * 7, seq=3, session=9)
    decoded = lcmt_pa10_command.decode(command.encode())
    assert (decoded.seq, decoded.session_id, decoded.num_joints) == (3, 9, 7)
    assert list(decoded.joint_velocity) == [0.1] * 7
    status = Bench().tick()
    decoded = Status.decode(status.encode())
    assert decoded.state == Status.WAITING
    assert list(decoded.velocity_limit) == list(VELOCITY_LIMITS)
    assert list(decoded.acceleration_limit) == list(ACCELERATION_LIMITS)
    assert (Status.IDLE, Status.WAITING, Status.RUNNING, Status.STOPPING,
            Status.FAULT) == (0, 1, 2, 3, 4)
    assert (Status.LIMIT_SPEED_SHIFT, Status.LIMIT_POSITION_SHIFT,
            Status.LIMIT_ACCELERATION_SHIFT) == (0, 8, 16)


# --- The emulated arm ------------------------------------------------------

def test_emulator_tracks_to_first_order_and_integrates():
    clock = FakeClock()
    arm = EmulatedPa10(Q0, clock=clock)
    tau = arm.tracking_time_constant
    u = np.array([0.5, -0.5, 0.2, 1.0, 2.0, -3.0, 0.1])
    arm.write_velocities(u)
    clock.advance(tau)
    reading = arm.read()
    np.testing.assert_allclose(reading.velocities, u * (1 - np.exp(-1)))
    # q + τ v is the integral of the command.
    np.testing.assert_allclose(
        reading.positions + tau * reading.velocities, Q0 + u * tau)
    assert reading.fault == ""


def test_emulator_stops_at_its_limits_with_a_fault():
    clock = FakeClock()
    arm = EmulatedPa10(Q0, clock=clock)
    arm.write_velocities(np.r_[1.5, np.zeros(6)])
    assert "overspeed: S1" in arm.read().fault
    arm = EmulatedPa10(Q0, clock=clock)
    arm.write_velocities(VELOCITY_LIMITS)
    for _ in range(4000):
        clock.advance(PERIOD)
        reading = arm.read()
    assert "reached its software limit" in reading.fault
    assert np.all(np.abs(reading.positions) <= POSITION_LIMITS)
    with pytest.raises(ValueError, match="outside its software limit"):
        EmulatedPa10(np.r_[3.2, np.zeros(6)])


# --- The safety core, in-process --------------------------------------------

def test_valid_commands_move_the_arm():
    bench = Bench()
    assert bench.start().state == Status.RUNNING
    v = np.array([0.2, -0.1, 0.3, 0.4, -0.5, 0.6, -0.7])
    statuses = bench.run(1.0, v)
    assert all(s.state == Status.RUNNING for s in statuses)
    assert statuses[-1].session_id == bench.session
    np.testing.assert_allclose(statuses[-1].joint_velocity_commanded, v)
    np.testing.assert_allclose(statuses[-1].joint_velocity_requested, v)
    # The arm covers the commanded distance but for the ramp and the lag.
    moved = measured(statuses)[-1] - Q0
    np.testing.assert_allclose(moved, v * 1.0, atol=0.03)
    assert np.all(np.sign(moved) == np.sign(v))


def _steady_bench():
    """A bench moving steadily at V1."""
    bench = Bench()
    bench.start()
    bench.run(0.3, V1)
    return bench


V1 = np.array([0.3, 0.0, -0.2, 0.0, 0.5, 0.0, 0.0])
V2 = np.full(NUM_JOINTS, 0.8)
# Each bad command carries the next seq unless the seq is what is wrong.
MALFORMED = {
    "nan": (Status.REJECTED_NOT_FINITE,
            lambda b: b.send(np.r_[np.nan, V2[1:]], seq=b.seq + 1)),
    "inf": (Status.REJECTED_NOT_FINITE,
            lambda b: b.send(np.r_[V2[:6], -np.inf], seq=b.seq + 1)),
    "num_joints 6": (Status.REJECTED_WRONG_SIZE,
                     lambda b: b.send(V2[:6], seq=b.seq + 1, num_joints=6)),
    "array shorter than num_joints": (
        Status.REJECTED_WRONG_SIZE,
        lambda b: b.core.submit(make_command(V2[:6], seq=b.seq + 1,
                                             session=b.session,
                                             num_joints=NUM_JOINTS))),
    "replayed seq": (Status.REJECTED_SEQ_NOT_INCREASING,
                     lambda b: b.send(V2, seq=b.seq)),
    "older seq": (Status.REJECTED_SEQ_NOT_INCREASING,
                  lambda b: b.send(V2, seq=b.seq - 10)),
    "foreign session": (Status.REJECTED_FOREIGN_SESSION,
                        lambda b: b.send(ZERO, seq=b.seq + 1,
                                         session=b.session + 1)),
    "session 0": (Status.REJECTED_BAD_SESSION_ID,
                  lambda b: b.send(V2, seq=b.seq + 1, session=0)),
    "undecodable bytes": (Status.REJECTED_UNDECODABLE,
                          lambda b: b.core.receive(b"\x00" * 20)),
    "a status": (Status.REJECTED_UNDECODABLE,
                 lambda b: b.core.receive(Bench().tick().encode())),
    "truncated": (Status.REJECTED_UNDECODABLE,
                  lambda b: b.core.receive(make_command(
                      V2, seq=b.seq + 1, session=b.session).encode()[:-8])),
}


@pytest.mark.parametrize("kind", MALFORMED)
def test_malformed_commands_are_refused_and_change_nothing(kind):
    code, submit = MALFORMED[kind]
    bench = _steady_bench()
    np.testing.assert_allclose(bench.core.commanded_velocities, V1)
    rejected_before = bench.tick().num_commands_rejected
    # The last valid command, then 30 ms later the bad one.
    bench.send(V1)
    statuses = bench.run(0.030)
    assert submit(bench) == code
    statuses += bench.run(0.018)
    after = bench.tick()
    assert after.fault_code == code and after.message
    assert after.num_commands_rejected == rejected_before + 1
    assert after.last_command_seq == bench.seq
    np.testing.assert_allclose(after.joint_velocity_requested, V1)
    np.testing.assert_allclose(commanded(statuses + [after]),
                               np.tile(V1, (len(statuses) + 1, 1)))
    # Not refreshed by the bad command, the watchdog fires 50 ms after the
    # last valid one.
    statuses = bench.run(0.003)
    assert statuses[-1].state == Status.STOPPING
    # The reason is shown for one timeout after the refusal.
    statuses = bench.run(0.060)
    assert statuses[-1].fault_code == Status.FAULT_NONE
    assert statuses[-1].message == ""


def test_watchdog_ramps_to_zero_then_idles():
    bench = Bench()
    bench.start()
    v = np.array([0.5, 0.3, -0.4, 1.0, 3.0, -2.0, 1.0])
    bench.run(0.5, v)
    bench.send(v)
    statuses = bench.run(1.0)
    v_cmd = commanded(statuses)
    states = [s.state for s in statuses]
    ages = np.array([s.command_age_us for s in statuses])
    # Fresh for the timeout, then stale.
    fresh_ticks = int(DEFAULT_TIMEOUT / PERIOD)
    assert set(states[:fresh_ticks - 1]) == {Status.RUNNING}
    assert np.all(np.diff(ages) > 0)
    decel_ticks = int(np.ceil(np.max(np.abs(v) / A_STEP)))
    stopped = np.flatnonzero(~v_cmd.any(axis=1))[0]
    assert stopped <= fresh_ticks + decel_ticks + 1
    assert not v_cmd[stopped:].any()
    first_stopping = states.index(Status.STOPPING)
    first_idle = states.index(Status.IDLE)
    assert fresh_ticks - 1 <= first_stopping <= fresh_ticks + 1
    assert set(states[first_stopping:first_idle]) == {Status.STOPPING}
    assert set(states[first_idle:]) == {Status.IDLE}
    assert np.all(np.abs(statuses[first_idle].joint_velocity_estimated)
                  < 0.01)
    # The ramp down is at the acceleration limit, never faster.
    assert np.all(np.abs(np.diff(v_cmd, axis=0)) <= A_STEP + EPS)
    assert statuses[first_stopping + 5].limit_flags & bits(
        Status.LIMIT_ACCELERATION_SHIFT, range(NUM_JOINTS))


def test_acceleration_limit_holds_every_tick():
    bench = Bench()
    bench.start()
    rng = np.random.default_rng(5)
    statuses = []
    for _ in range(40):
        v = rng.uniform(-1.5, 1.5, NUM_JOINTS) * VELOCITY_LIMITS
        statuses += bench.run(rng.uniform(0.02, 0.15), v)
        if rng.uniform() < 0.2:
            statuses += bench.run(0.1)  # Let the watchdog fire.
    v_cmd = commanded(statuses)
    assert np.all(np.abs(np.diff(v_cmd, axis=0)) <= A_STEP + EPS)
    assert np.all(np.abs(v_cmd) <= VELOCITY_LIMITS + EPS)
    # The emulated arm, lagging the command, accelerates no faster either.
    v_arm = np.array([s.joint_velocity_estimated for s in statuses])
    assert np.all(np.abs(np.diff(v_arm, axis=0)) <= A_STEP + EPS)
    assert np.ptp(v_cmd, axis=0).min() > 1.0  # It really was pushed around.
    assert bench.arm.fault == ""


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_full_speed_into_the_software_limits_stops_short(direction):
    # Starting well back, so every joint has room to reach full speed.
    bench = Bench(-direction * 0.3 * POSITION_LIMITS)
    bench.start()
    statuses = bench.run(4.5, direction * VELOCITY_LIMITS)
    assert bench.arm.fault == ""
    q = measured(statuses)
    v_cmd = commanded(statuses)
    braking_limit = POSITION_LIMITS - BRAKING_MARGIN
    assert np.all(np.abs(q) <= braking_limit + EPS)
    # Every joint ran at full speed, and came to rest just at the margin.
    assert np.all(np.abs(v_cmd).max(axis=0) >= VELOCITY_LIMITS - EPS)
    np.testing.assert_allclose(q[-1], direction * braking_limit, atol=1e-4)
    assert not v_cmd[-1].any()
    flags = np.array([s.limit_flags for s in statuses])
    for i in range(NUM_JOINTS):
        braking = np.flatnonzero(
            flags & (1 << (Status.LIMIT_POSITION_SHIFT + i)))
        assert braking.size, f"joint {i} never braked"
        # From the first braking tick the speed only ramps down, at no more
        # than the acceleration limit.
        speed = np.abs(v_cmd[braking[0] - 1:, i])
        assert np.all(np.diff(speed) <= EPS)
        assert np.all(np.diff(speed) >= -A_STEP[i] - EPS)


def test_speed_limit_scales_the_whole_vector_keeping_its_direction():
    bench = Bench()
    bench.start()
    request = np.array([3.0, 0.5, -0.2, 0.0, 10.0, 0.0, 0.0])
    statuses = bench.run(1.0, request)
    v_cmd = np.array(statuses[-1].joint_velocity_commanded)
    scale = min(VELOCITY_LIMITS[0] / 3.0, VELOCITY_LIMITS[4] / 10.0)
    np.testing.assert_allclose(v_cmd, scale * request)
    np.testing.assert_allclose(
        v_cmd / np.linalg.norm(v_cmd), request / np.linalg.norm(request))
    assert statuses[-1].limit_flags == bits(Status.LIMIT_SPEED_SHIFT, [0, 4])
    np.testing.assert_allclose(statuses[-1].joint_velocity_requested,
                               request)


def test_start_up_guard_refuses_a_stream_already_moving():
    bench = Bench()
    moving = np.r_[0.4, np.zeros(6)]
    for _ in range(20):
        assert bench.send(moving) == Status.REJECTED_NONZERO_START
        statuses = bench.run(0.005)
    assert statuses[-1].state == Status.WAITING
    assert statuses[-1].session_id == 0
    assert "zero velocity" in statuses[-1].message
    assert not commanded(statuses).any()
    np.testing.assert_allclose(statuses[-1].joint_position_measured, Q0)
    # A tiny but nonzero start is motion too.
    assert bench.send(np.r_[1e-6, np.zeros(6)]) == \
        Status.REJECTED_NONZERO_START
    assert bench.send(ZERO) == Status.FAULT_NONE
    assert bench.tick().state == Status.RUNNING


def test_commander_restart_new_session_adopted_once_the_old_is_stale():
    bench = Bench()
    old, new = 11, 22
    bench.session = old
    bench.start()
    bench.run(0.3, V1)
    # While the old session is fresh, then stale but still stopping, the
    # new one is refused.
    assert bench.send(ZERO, session=new) == Status.REJECTED_FOREIGN_SESSION
    statuses = bench.run(0.055)
    assert statuses[-1].state == Status.STOPPING
    assert bench.send(ZERO, session=new) == Status.REJECTED_FOREIGN_SESSION
    statuses = bench.run(0.5)
    assert statuses[-1].state == Status.IDLE
    # Idle: the new session is adopted, but only from a zero command.
    assert bench.send(V1, session=new) == Status.REJECTED_NONZERO_START
    assert bench.send(ZERO, session=new, seq=1) == Status.FAULT_NONE
    bench.session = new
    statuses = bench.run(0.5, -V1)
    assert statuses[-1].session_id == new
    assert statuses[-1].state == Status.RUNNING
    np.testing.assert_allclose(statuses[-1].joint_velocity_commanded, -V1)
    # The old commander, come back, is now the foreign one.
    assert bench.send(ZERO, session=old) == Status.REJECTED_FOREIGN_SESSION


def test_stop_request_ramps_to_zero_and_refuses_commands():
    bench = Bench()
    bench.start()
    v = np.array([0.5, 0.0, 0.0, -1.5, 0.0, 0.0, 4.01])
    bench.run(0.5, v)
    bench.core.request_stop("SIGTERM")
    statuses = []
    while not bench.core.finished:
        assert bench.send(v) == Status.REJECTED_SHUTTING_DOWN
        statuses.append(bench.tick())
        assert len(statuses) < 1000
    v_cmd = commanded(statuses)
    assert statuses[0].state == Status.STOPPING
    assert statuses[-1].state == Status.IDLE
    assert not v_cmd[-1].any()
    assert np.all(np.abs(np.diff(v_cmd, axis=0)) <= A_STEP + EPS)
    # The ramp starts at once and takes as long as the fastest joint needs.
    assert np.count_nonzero(v_cmd.any(axis=1)) == int(np.ceil(
        np.max(np.abs(v) / A_STEP))) - 1


class FailingArm(EmulatedPa10):
    """The emulated arm whose reads fail once ``failing`` is set."""
    failing = False

    def read(self):
        if self.failing:
            raise BackendFault("encoder link lost")
        return super().read()


def test_a_fault_of_the_arm_latches_fault_and_sends_zero():
    bench = Bench(make_arm=FailingArm)
    bench.start()
    bench.run(0.3, V1)
    bench.arm.failing = True
    status = bench.tick()
    assert status.state == Status.FAULT
    assert status.fault_code == Status.FAULT_BACKEND
    assert "encoder link lost" in status.message
    assert not any(status.joint_velocity_commanded)
    assert bench.send(ZERO) == Status.REJECTED_DRIVER_FAULT
    bench.arm.failing = False  # Latched: recovery needs a restart.
    statuses = bench.run(0.1)
    assert {s.state for s in statuses} == {Status.FAULT}
    assert statuses[-1].fault_code == Status.FAULT_BACKEND


# --- The LCM loop, in-process -----------------------------------------------

def test_loop_over_memq_decodes_both_directions():
    lc = lcm.LCM("memq://")
    bench = Bench()
    loop = LcmDriverLoop(bench.core, lc)
    received = []
    lc.subscribe(STATUS_CHANNEL,
                 lambda channel, data: received.append(Status.decode(data)))
    v = np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    for seq in range(1, 301):
        if seq % 5 == 1:
            lc.publish(COMMAND_CHANNEL, make_command(
                ZERO if seq == 1 else v, seq=seq, session=5).encode())
        bench.clock.advance(PERIOD)
        loop.step()
        lc.handle_timeout(0)
    assert len(received) == 300
    first = received[0]
    assert (first.session_id, first.last_command_seq, first.state) == \
        (5, 1, Status.RUNNING)
    last = received[-1]
    assert last.last_command_seq == 296
    np.testing.assert_allclose(last.joint_velocity_commanded, v)
    assert last.joint_position_measured[6] > 0.2
    loop.close()


def test_loop_run_keeps_time_and_counts_late_ticks():
    bench = Bench()
    clock = bench.clock
    loop = LcmDriverLoop(bench.core, lcm.LCM("memq://"))
    naps = []

    def sleep(dt):
        # Every 25th nap oversleeps by 0.7 ms, one by 3 ms.
        naps.append(dt)
        late = 0.003 if len(naps) == 100 else (
            0.0007 if len(naps) % 25 == 0 else 0.0)
        clock.advance(dt + late)

    start = clock()
    status = loop.run(duration=0.5, clock=clock, sleep=sleep)
    assert bench.core.finished and status.state == Status.WAITING
    assert clock() - start == pytest.approx(0.5, abs=2 * PERIOD)
    assert loop.late_ticks == status.late_ticks == len(naps) // 25
    assert loop.worst_lateness == pytest.approx(0.003)
    # After the 3 ms stall the schedule restarts rather than bursting:
    # every tick but the last is followed by a nap.
    assert loop.ticks == len(naps) + 1
    assert min(naps) > 0.2 * PERIOD


# --- The process ------------------------------------------------------------

def test_main_refuses_to_run_without_a_backend(capsys):
    assert driver_main([]) == 2
    assert "no vendor backend" in capsys.readouterr().err


def test_module_help_runs():
    out = subprocess.run([sys.executable, "-m", "pa10drake.driver.main",
                          "--help"], cwd=REPO, capture_output=True,
                         text=True, check=True).stdout
    assert "--emulate" in out and "--timeout-ms" in out


NAMESPACE_SETUP = "ip link set lo up && ip route add 224.0.0.0/4 dev lo"


def _unshare_command():
    """The unshare command that makes a network namespace with multicast on
    loopback here (as root, else in a user namespace), or pytest.skip."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        pytest.skip("cross-process driver test: unshare or ip is not "
                    "installed")
    errors = []
    for unshare in (["unshare", "-n"], ["unshare", "-r", "-n"]):
        probe = subprocess.run(unshare + ["sh", "-c", NAMESPACE_SETUP],
                               capture_output=True, text=True)
        if probe.returncode == 0:
            return unshare
        errors.append(f"{' '.join(unshare)}: {probe.stderr.strip()}")
    pytest.skip("cross-process driver test: cannot create a network "
                "namespace (" + "; ".join(errors) + ")")


def test_driver_process_in_a_network_namespace(capsys):
    run = subprocess.run(
        _unshare_command() + [
            "sh", "-c", NAMESPACE_SETUP + ' && exec "$0" "$@"',
            sys.executable, __file__, "orchestrate"],
        cwd=REPO, capture_output=True, text=True, timeout=60,
        env={"PATH": "/usr/sbin:/usr/bin:/sbin:/bin", "PYTHONPATH": str(REPO),
             "DRAKE_DEPRECATION_RUNTIME_SEVERITY": "error"})
    assert run.returncode == 0, run.stdout + run.stderr
    r = json.loads(run.stdout.strip().splitlines()[-1])

    # (b) The commander killed mid-motion: zero within 0.5 s.
    assert r["victim_speed_at_kill"] > 0.3
    assert r["kill_to_zero_s"] < 0.5
    assert r["foreign_while_old_session_fresh"] == \
        Status.REJECTED_FOREIGN_SESSION
    # (c) Refused, reported, and the arm did not move.
    assert r["refusals"] == {
        "nan": Status.REJECTED_NOT_FINITE,
        "wrong size": Status.REJECTED_WRONG_SIZE,
        "replayed seq": Status.REJECTED_SEQ_NOT_INCREASING,
        "foreign session": Status.REJECTED_FOREIGN_SESSION}
    assert all(r["refusal_messages"].values()), r["refusal_messages"]
    assert r["position_change_during_refusals"] < 1e-9
    assert r["commanded_during_refusals"] == 0.0
    # (d) The restarted commander's session is served.
    assert r["restart_session_served"]
    assert np.all(np.sign(r["moved"]) == np.sign(r["move_velocity"]))
    assert np.allclose(r["moved"], r["moved_as_commanded"], atol=0.03)
    assert np.all(np.abs(r["moved_as_commanded"])
                  <= np.abs(np.multiply(r["move_velocity"], 0.6)) + 0.01)
    # SIGTERM: ramp to zero at the acceleration limit, exit 0.
    assert r["sigterm_returncode"] == 0
    assert Status.STOPPING in r["states_after_sigterm"]
    assert r["final_commanded"] == [0.0] * NUM_JOINTS
    assert r["shutdown_refusal_seen"]
    assert r["worst_decel_per_tick_over_limit"] <= EPS
    summary = re.search(r"(\d+) ticks, (\d+) late", r["driver_summary"])
    assert summary, r["driver_summary"]
    with capsys.disabled():
        latency = np.array(r["latencies_s"]) * 1e3
        print(f"\n  driver process: command-to-status latency over "
              f"{latency.size} commands median {np.median(latency):.2f} ms, "
              f"90% {np.percentile(latency, 90):.2f} ms, max "
              f"{latency.max():.2f} ms; kill -9 to zero "
              f"{r['kill_to_zero_s'] * 1e3:.0f} ms; {summary.group(2)} late "
              f"ticks of {summary.group(1)}")


# --- The other side of the cross-process test ------------------------------

VICTIM_VELOCITY = np.r_[0.5, np.zeros(6)]
MOVE_VELOCITY = np.array([0.3, 0.0, 0.0, -0.3, 0.0, 0.5, 0.0])


class _Link:
    """The orchestrator's LCM: statuses in (kept, with their receipt time
    on the monotonic clock), commands out."""

    def __init__(self):
        self.lc = lcm.LCM(DEFAULT_LCM_URL)
        self.received = []
        self.lc.subscribe(STATUS_CHANNEL, self._on_status)

    def _on_status(self, channel, data):
        self.received.append((time.monotonic(), Status.decode(data)))

    def send(self, v, *, seq, session, num_joints=NUM_JOINTS):
        self.lc.publish(COMMAND_CHANNEL, make_command(
            v, seq=seq, session=session, num_joints=num_joints).encode())
        return time.monotonic()

    def pump_until(self, what, predicate, timeout, *, every=None):
        """Handles statuses until one satisfies ``predicate``, calling
        ``every()`` each 5 ms meanwhile; returns (receipt time, status)."""
        deadline = time.monotonic() + timeout
        next_call = time.monotonic()
        seen = len(self.received)
        while True:
            now = time.monotonic()
            if every is not None and now >= next_call:
                every()
                next_call += 0.005
            self.lc.handle_timeout(1)
            for t, status in self.received[seen:]:
                if predicate(status):
                    return t, status
            seen = len(self.received)
            if now > deadline:
                raise TimeoutError(f"no status with {what} within "
                                   f"{timeout} s")


class _Session:
    """One commander session of the orchestrator."""

    def __init__(self, link, session_id):
        self.link, self.session_id, self.seq = link, session_id, 0
        self.sent = {}  # seq → publish time

    def send(self, v):
        self.seq += 1
        self.sent[self.seq] = self.link.send(v, seq=self.seq,
                                             session=self.session_id)


def _victim(session_id):
    """A commander that starts from zero, then streams VICTIM_VELOCITY at
    200 Hz until it is killed."""
    lc = lcm.LCM(DEFAULT_LCM_URL)
    for seq in range(1, 10 ** 9):
        v = ZERO if seq <= 20 else VICTIM_VELOCITY
        lc.publish(COMMAND_CHANNEL, make_command(
            v, seq=seq, session=session_id).encode())
        time.sleep(0.005)


def _orchestrate():
    """Runs the driver process and its commanders; prints the results as
    one JSON line."""
    r = {}
    link = _Link()
    driver = subprocess.Popen(
        [sys.executable, "-m", "pa10drake.driver.main", "--emulate"],
        stdout=subprocess.PIPE, text=True)
    victim = None
    try:
        link.pump_until("any state", lambda s: True, 20)

        # (b) A commander killed with SIGKILL mid-motion.
        victim = subprocess.Popen([sys.executable, __file__, "victim", "11"])
        _, status = link.pump_until(
            "the victim's session in motion",
            lambda s: s.session_id == 11 and s.state == Status.RUNNING
            and s.joint_velocity_commanded[0] > 0.45, 20)
        r["victim_speed_at_kill"] = status.joint_velocity_commanded[0]
        victim.kill()
        killed = time.monotonic()
        restarted = _Session(link, 22)
        restarted.send(ZERO)
        _, status = link.pump_until(
            "the restarted session refused",
            lambda s: s.num_commands_rejected > 0, 1)
        r["foreign_while_old_session_fresh"] = status.fault_code
        t, _ = link.pump_until(
            "zero commanded", lambda s: not any(s.joint_velocity_commanded),
            2)
        r["kill_to_zero_s"] = t - killed
        link.pump_until("IDLE", lambda s: s.state == Status.IDLE, 2)
        # Let the servo's lag die out, so that at rest means still.
        settle_until = time.monotonic() + 0.5
        link.pump_until("0.5 s at rest",
                        lambda s: time.monotonic() > settle_until, 2)

        # (d) The restarted commander: adopted from zero.
        restarted.send(ZERO)
        _, at_rest = link.pump_until(
            "the restarted session", lambda s: s.session_id == 22
            and s.last_command_seq == restarted.seq, 1)
        keep_alive = lambda: restarted.send(ZERO)  # noqa: E731

        # (c) Bad commands, at rest, between the session's zero commands.
        bad = {
            "nan": lambda: link.send(np.r_[np.nan, V2[1:]], seq=10 ** 6,
                                     session=22),
            "wrong size": lambda: link.send(V2[:6], seq=10 ** 6, session=22,
                                            num_joints=6),
            "replayed seq": lambda: link.send(V2, seq=restarted.seq,
                                              session=22),
            "foreign session": lambda: link.send(V2, seq=10 ** 6,
                                                 session=33),
        }
        r["refusals"], r["refusal_messages"] = {}, {}
        statuses = []
        for kind, send_bad in bad.items():
            rejected = link.received[-1][1].num_commands_rejected
            start = len(link.received)
            send_bad()
            _, status = link.pump_until(
                f"{kind} refused",
                lambda s: s.num_commands_rejected == rejected + 1, 1,
                every=keep_alive)
            r["refusals"][kind] = status.fault_code
            r["refusal_messages"][kind] = status.message
            statuses += [s for _, s in link.received[start:]]
        r["position_change_during_refusals"] = float(np.max(np.abs(
            measured(statuses) - at_rest.joint_position_measured)))
        r["commanded_during_refusals"] = float(
            np.max(np.abs(commanded(statuses))))

        # (d) ... and served: it moves the arm. Meanwhile the
        # command-to-status latency, each command sent at a random phase of
        # the driver's tick (not just after a status arrives).
        start_q = np.array(link.received[-1][1].joint_position_measured)
        window = len(link.received) - 1
        move_until = time.monotonic() + 0.6
        rng = np.random.default_rng(0)

        def move():
            time.sleep(rng.uniform(0.0, 0.001))
            restarted.send(MOVE_VELOCITY)

        link.pump_until("0.6 s of motion",
                        lambda s: time.monotonic() > move_until, 2,
                        every=move)
        status = link.received[-1][1]
        r["restart_session_served"] = (status.session_id == 22
                                       and status.state == Status.RUNNING)
        r["moved"] = (np.array(status.joint_position_measured)
                      - start_q).tolist()
        # What the driver commanded over the window, integrated on the
        # statuses' arrival times: a starved commander (a loaded machine)
        # gets its commands refused as stale for a while, and the arm then
        # moves less than 0.6 s of MOVE_VELOCITY.
        served = link.received[window:]
        r["moved_as_commanded"] = sum(
            (t1 - t0) * np.array(s0.joint_velocity_commanded)
            for (t0, s0), (t1, _) in zip(served, served[1:])).tolist()
        r["move_velocity"] = MOVE_VELOCITY.tolist()
        first_seen = {}
        for t, s in link.received:
            if s.session_id == 22:
                first_seen.setdefault(s.last_command_seq, t)
        r["latencies_s"] = [first_seen[seq] - t
                            for seq, t in restarted.sent.items()
                            if seq in first_seen]

        # SIGTERM mid-motion: a ramp to zero, commands refused, exit 0.
        start = len(link.received)
        driver.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + 5
        next_send = time.monotonic()
        while driver.poll() is None and time.monotonic() < deadline:
            if time.monotonic() >= next_send:
                restarted.send(MOVE_VELOCITY)
                next_send += 0.005
            link.lc.handle_timeout(1)
        r["sigterm_returncode"] = driver.wait(timeout=5)
        while link.lc.handle_timeout(50) > 0:
            pass
        after = [s for _, s in link.received[start:]]
        r["states_after_sigterm"] = sorted({s.state for s in after})
        r["final_commanded"] = list(after[-1].joint_velocity_commanded)
        r["shutdown_refusal_seen"] = any(
            s.fault_code == Status.REJECTED_SHUTTING_DOWN for s in after)
        steps = np.diff([s.seq for s in after])
        decel = -np.diff(np.abs(commanded(after)), axis=0)
        r["worst_decel_per_tick_over_limit"] = float(np.max(
            decel - steps[:, None] * A_STEP[None, :]))
        r["driver_summary"] = driver.stdout.read()
    finally:
        for process in (victim, driver):
            if process is not None and process.poll() is None:
                process.kill()
    print(json.dumps(r))


if __name__ == "__main__":
    if sys.argv[1] == "victim":
        _victim(int(sys.argv[2]))
    else:
        _orchestrate()
