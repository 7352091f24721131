"""The force loop on the real-arm path at real time, fed by the test's own
sensor publisher: `pa10drake driver --emulate`, a small process of the
test's publishing lcmt_force_torque at 1 kHz (not the project's ft-sensor
emulator), and `pa10drake hw`, in a network namespace.

The scenario is the test's own: hand guiding along the tool's z axis (the
pressing axis of diagrams/hardware_press.yaml at its start posture: the
tool points down), the tool's frame turned as the flange's and weighing
nothing, no tare, so that the reading the publisher sends is the external
force the admittance sees; the other five axes hold the start pose. A
steady F along z then moves the hand at F / D (D the admittance's
damping), with no reference to subtract and no contact to push back: the
cleanest measure of the loop's speed against real time. (Press and slide
would hold 10 N as its reference and move at (F - F_ref) / D = 0.)

One run plays the publisher's plan, each phase timed from the driver's
first RUNNING status (the diagram's session started): 0 N, 10 N for 2 s
(F / D), NaN (the loop holds), 10 N, silence (stale: holds), 10 N, a
reading over force_sensor.limit_n (the protective stop latches), 10 N (the
arm stays stopped). "Holds": within 50 ms hw's command drops to the
trajectory's corrections alone (measured 3-15 ms), and the hand, braked by
the driver within its acceleration limits, is below 1 mm/s along the force
axis about 100 ms after (at 50 ms it still moves at 27-51 mm/s: the
driver's deceleration, not the diagram's).

The arm is measured as it moved, by the wall clock: the publisher also
records the driver's statuses (their utime is the driver's monotonic
clock, the publisher's too), and the hand's path comes from the measured
angles through the independent DH model. hw runs without --log (its
loggers would evaluate the whole command chain every 1 ms instead of every
5 ms: docs/benchmarks.md) and reports its late steps.
"""

import json
import sys
import textwrap

import numpy as np
import pytest
from pydrake.math import RollPitchYaw

from dh_model import dh_flange_pose
from test_hardware_processes import NEEDS_NAMESPACE, in_namespace, pa10drake

from pa10drake.lcmtypes import lcmt_pa10_status
from pa10drake.scenario import LoadScenario
from pa10drake.station import StartHandFrame

pytestmark = [
    pytest.mark.realtime,
    NEEDS_NAMESPACE,
]

START_DEG = [0.0, 45.0, 0.0, 100.0, 0.0, 35.0, 0.0]
TOOL_MM = 150.0  # the tool point on the flange's z axis
CHANNEL = "TEST_FORCE_TORQUE"
DAMPING = 100.0  # N·s/m along the tool's z (HandGuiding's default)
FORCE_N = 10.0
SPEED = FORCE_N / DAMPING * 1000.0  # F / D, mm/s
LIMIT_N = 150.0
TIMEOUT_S = 0.05
# The publisher's plan after the session starts: (seconds, fz) with fz a
# number (N), "nan" or "silent".
PLAN = [(0.5, 0.0), (2.0, FORCE_N), (0.4, "nan"), (0.5, FORCE_N),
        (0.4, "silent"), (0.5, FORCE_N), (0.1, 200.0), (0.5, FORCE_N)]
DURATION = 6.5  # the hw run (s); the plan takes 4.9 s from the start

SCENARIO = """
duration: %(duration)s
initial_joint_angles_deg: %(start)s
tool: {xyz_mm: [0.0, 0.0, %(tool)s], rpy_deg: [0.0, 0.0, 0.0], mass_kg: 0.0}
collision: null
obstacles: []
arm: !HardwareArm {}
target: %(target)s
force_sensor: {lcm_channel: %(channel)s, tare_at_s: null,
               timeout_s: %(timeout)s, limit_n: %(limit)s}
force_task: !HandGuiding
  frame: tool
  axes: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
  damping: [%(damping)s, %(damping)s, %(damping)s, 2.0, 2.0, 2.0]
meshcat: false
"""

# Publishes the plan at 1 kHz by the monotonic clock (0 N before the
# session starts) and records the driver's statuses and when each phase
# began; writes them as JSON when done.
PUBLISHER = textwrap.dedent("""
    import json, math, select, sys, time
    import lcm
    from drake import lcmt_force_torque
    from pa10drake.lcmtypes import lcmt_pa10_status
    channel, plan, seconds, out = (sys.argv[1], json.loads(sys.argv[2]),
                                   float(sys.argv[3]), sys.argv[4])
    lc = lcm.LCM("udpm://239.255.76.67:7667?ttl=0")
    session, statuses = [], []
    def on_status(name, data):
        s = lcmt_pa10_status.decode(data)
        statuses.append([s.utime * 1e-6, s.state]
                        + list(s.joint_position_measured)
                        + list(s.joint_velocity_commanded)
                        + list(s.joint_velocity_requested))
        if not session and s.state == lcmt_pa10_status.RUNNING:
            session.append(time.monotonic())
    lc.subscribe("PA10_STATUS", on_status)
    def fz_at(now):
        if not session:
            return 0.0
        elapsed = now - session[0]
        for duration, fz in plan:
            if elapsed < duration:
                return fz
            elapsed -= duration
        return 0.0
    start = deadline = time.monotonic()
    stamp = 0
    while time.monotonic() - start < seconds:
        while True:
            delay = deadline - time.monotonic()
            if delay <= 0:
                break
            if select.select([lc.fileno()], [], [], delay)[0]:
                lc.handle_timeout(0)
        now = time.monotonic()
        if now - deadline > 0.001:
            deadline = now
        deadline += 0.001
        fz = fz_at(now)
        if fz == "silent":
            continue
        message = lcmt_force_torque()
        stamp = max(stamp + 1, int((now - start) * 1e3))
        message.timestamp = stamp
        message.fz = math.nan if fz == "nan" else fz
        lc.publish(channel, message.encode())
    json.dump(dict(session=session, statuses=statuses), open(out, "w"))
""")


def scenario_text():
    """The scenario, its target the hand's start pose (held)."""
    fields = dict(duration=DURATION, start=START_DEG, tool=TOOL_MM,
                  channel=CHANNEL, timeout=TIMEOUT_S, limit=LIMIT_N,
                  damping=DAMPING)
    X_WT = StartHandFrame(LoadScenario(text=SCENARIO % dict(
        fields, target="!Waypoints {poses: []}")))
    hold = dict(xyz_mm=(X_WT.translation() * 1000.0).tolist(),
                rpy_deg=np.rad2deg(RollPitchYaw(X_WT.rotation()).vector())
                .tolist())
    return SCENARIO % dict(
        fields, target=f"!Waypoints {{poses: [{json.dumps(hold)}]}}")


class Arm:
    """The driver's statuses as the publisher saw them: ``t`` (s, the
    monotonic clock, from the session's start), the tool point ``p`` (mm,
    base frame, from the measured angles), the driver's ``state``, the
    velocities hw's latest command asked for (``requested``) and those the
    driver sent (``commanded``: the request within its limits)."""

    def __init__(self, recorded):
        rows = np.array(recorded["statuses"])
        self.t = rows[:, 0] - recorded["session"][0]
        self.state = rows[:, 1]
        self.p = np.array([(dh_flange_pose(q) @ [0.0, 0.0, TOOL_MM, 1.0])[:3]
                           for q in rows[:, 2:9]])
        self.commanded = rows[:, 9:16]
        self.requested = rows[:, 16:23]

    def speed(self, t0, t1):
        """The hand's mean speed (mm/s) over [t0, t1] s."""
        i, j = np.searchsorted(self.t, [t0, t1])
        j = min(max(j, i + 1), self.t.size - 1)  # statuses a loaded
        # machine delivered late may leave a gap
        return np.linalg.norm(self.p[j] - self.p[i]) / (self.t[j] - self.t[i])

    def first(self, after, condition):
        """The first status time after ``after`` where ``condition`` (an
        array over the statuses) holds."""
        i = np.flatnonzero(condition & (self.t > after))
        assert i.size, f"never after {after:.3f} s"
        return self.t[i[0]]

    def axial_speed(self, t0, t1):
        """The hand's mean speed (mm/s) over [t0, t1] s along the force
        axis: the tool's z, the direction the steady force moved it (the
        trajectory holds the other axes, correcting them at about 1 mm/s
        while the force loop holds)."""
        i, j = np.searchsorted(self.t, [t0, t1])
        j = min(max(j, i + 1), self.t.size - 1)
        on = phase_start(1)
        a, b = np.searchsorted(self.t, [on + 0.5, on + 1.9])
        axis = self.p[b] - self.p[a]
        axis /= np.linalg.norm(axis)
        return abs((self.p[j] - self.p[i]) @ axis) / (self.t[j] - self.t[i])

    def stopped_at(self, after):
        """When the hand, from ``after``, first moves slower than 1 mm/s
        along the force axis (over 10 ms) and stays so for 50 ms."""
        for t in self.t[self.t > after]:
            if all(self.axial_speed(s, s + 0.01) < 1.0
                   for s in np.arange(t, t + 0.05, 0.01)):
                return t
        raise AssertionError(f"the hand never stopped after {after:.3f} s")


def phase_start(index):
    """When PLAN[index] begins (s from the session's start)."""
    return sum(duration for duration, _ in PLAN[:index])


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("force_realtime")
    scenario = tmp_path / "guide.yaml"
    scenario.write_text(scenario_text())
    publisher = tmp_path / "publisher.py"
    publisher.write_text(PUBLISHER)
    recorded = tmp_path / "recorded.json"
    start = " ".join(str(a) for a in START_DEG)
    result = in_namespace(
        f"{pa10drake('driver', '--emulate', '--initial-positions-deg', start, '--duration', str(DURATION + 30))}"
        f" > {tmp_path}/driver.out 2>&1 & DRIVER=$!; "
        f"{sys.executable} {publisher} {CHANNEL} '{json.dumps(PLAN)}'"
        f" {DURATION + 4} {recorded} > {tmp_path}/publisher.out 2>&1 & "
        f"PUBLISHER=$!; sleep 1; "
        f"{pa10drake('hw', str(scenario), '--no-meshcat')}; "
        f"wait $PUBLISHER; kill $DRIVER; wait", timeout=180)
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    assert recorded.exists(), output + (tmp_path / "publisher.out").read_text()
    return Arm(json.loads(recorded.read_text())), output


def late_steps(output):
    """(late, steps) from hw's report."""
    line = next(line for line in output.splitlines()
                if "behind real time)" in line)
    late, steps = (int(n) for n in line.split(": ")[-1].split(" of "))
    return late, steps


def realtime_rate(output):
    """The ``× real time`` of hw's summary line."""
    line = next(line for line in output.splitlines()
                if line.startswith("hw: ") and "× real time" in line)
    return float(line.split("(")[1].split("×")[0])


def test_the_run_keeps_real_time(run):
    """Issue 28 measured the force loop at 0.80× real time with every step
    late (Drake 1.51) and 84 % of its steps late (1.58). Now it holds 1.00×,
    and how many steps fall a command period behind is the machine's: on a
    quiet stretch of it, 2026-12-20, 2 of 13,728 and 3 of 14,028 here, and
    over 60 s of press and slide 11 of 136,792 (1.58) and 48 of 132,958
    (1.51) where the plain tour had 6 and 4; CI, the same day, 1.2 % and
    1.5 %, the tour just after 0.06 % and 0.3 %; on a bad stretch 25 %
    here, and 28 % for the press with the sensor process where the tour had
    8 %. The late steps follow the VM's stalls (hw not running for
    10-15 ms while its own CPU time stands still: docs/benchmarks.md, "Real
    time with the force loop"), so the bound is set between the worst
    stretch seen and the issue's state, which it catches."""
    _, output = run
    late, steps = late_steps(output)
    rate = realtime_rate(output)
    print(f"\n  {rate:.2f}× real time; late steps {late} of {steps} "
          f"({late / steps:.2%})")
    assert rate >= 0.98
    assert late / steps <= 0.5


def test_a_steady_force_moves_the_hand_at_f_over_d(run):
    arm, _ = run
    on = phase_start(1)
    # Steady after the sensor's filter (30 Hz) and the admittance (M / D =
    # 50 ms), by the wall clock.
    speed = arm.speed(on + 0.5, on + 1.9)
    print(f"\n  {FORCE_N:g} N: the hand at {speed:.1f} mm/s by the wall "
          f"clock, F / D = {SPEED:.0f} mm/s ({speed / SPEED - 1:+.1%})")
    assert speed == pytest.approx(SPEED, rel=0.10)
    # Still before the force, and along a straight line while it pushes.
    assert arm.speed(0.1, on) < 0.5
    i, j, k = np.searchsorted(arm.t, [on + 0.5, on + 1.2, on + 1.9])
    bend = np.cross(arm.p[j] - arm.p[i], arm.p[k] - arm.p[i])
    assert np.linalg.norm(bend) / np.linalg.norm(arm.p[k] - arm.p[i]) < 1.0


def held_within(arm, t_hold, name):
    """From ``t_hold`` (s) hw's commands drop to less than 2 % of what they
    asked for before (the force loop's part gone; the trajectory's
    corrections of the other axes stay) within 50 ms (measured 3-15 ms: the
    poll, the force loop's update, up to a command period of 5 ms, LCM and
    the driver's tick), and the hand stops along the force axis within
    200 ms of that (the driver brakes within its acceleration limits and
    the emulated servo lags 15 ms: from 100 mm/s to below 1 mm/s about
    90 ms, 130 ms on a slow day of the machine)."""
    before = np.abs(arm.requested[(arm.t > t_hold - 0.05)
                                  & (arm.t < t_hold)]).max()
    zero = arm.first(t_hold, np.abs(arm.requested).max(axis=1)
                     < 0.02 * before)
    stopped = arm.stopped_at(zero)
    print(f"\n  {name}: the command dropped {(zero - t_hold) * 1e3:.1f} ms "
          f"after, the hand stopped (< 1 mm/s along the force axis) "
          f"{(stopped - t_hold) * 1e3:.0f} ms after (at 50 ms: "
          f"{arm.axial_speed(t_hold + 0.045, t_hold + 0.055):.1f} mm/s, "
          f"from {SPEED:.0f})")
    assert zero - t_hold < 0.05, name
    assert stopped - zero < 0.2, name
    return zero, stopped


def test_a_non_finite_reading_drops_the_command_and_stops_the_hand(run):
    arm, output = run
    assert arm.speed(phase_start(2) - 0.2, phase_start(2)) == \
        pytest.approx(SPEED, rel=0.1)
    held_within(arm, phase_start(2), "NaN")
    assert "reading not finite" in output


def test_silence_drops_the_command_at_the_timeout_and_stops_the_hand(run):
    arm, output = run
    silence = phase_start(4)
    assert arm.speed(silence - 0.2, silence) == pytest.approx(SPEED,
                                                              rel=0.1)
    # Still moving before the timeout, held after it.
    assert arm.speed(silence, silence + TIMEOUT_S - 0.01) > 0.5 * SPEED
    held_within(arm, silence + TIMEOUT_S, "silence")
    assert "reading stale" in output


def test_a_reading_over_the_limit_latches_the_protective_stop(run):
    arm, output = run
    over = phase_start(6)
    assert arm.speed(over - 0.2, over) == pytest.approx(SPEED, rel=0.1)
    zero, stopped = held_within(arm, over, "over the limit")
    # Latched: hw asks for zero (force_stop's output is exactly zero), the
    # driver has braked to zero (from 100 mm/s within its acceleration
    # limits, about 90 ms), and the hand is still from where it stopped,
    # through the 10 N after the stop, to the end of the run.
    running = arm.state == lcmt_pa10_status.RUNNING
    assert np.all(arm.requested[running & (arm.t > over + 0.05)] == 0.0)
    assert np.all(arm.commanded[running & (arm.t > zero + 0.15)] == 0.0)
    assert arm.speed(stopped, arm.t[-1]) < 0.1
    reason = next(line for line in output.splitlines()
                  if "protective stop at" in line)
    print(f"  {reason}")
    assert float(reason.split("force on the tool ")[1].split(" N")[0]) > \
        LIMIT_N
