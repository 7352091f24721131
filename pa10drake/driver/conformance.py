"""Checks a ``Pa10Backend`` against the driver's contract
(``pa10drake driver --check-backend``).

Every check runs, whatever failed before it, and gives one ``Check``: its
name, PASS or FAIL, and the numbers. Without ``motion`` the arm is only held
still: the backend is read and sent zero velocities once per tick, as the
driver does, for ``ticks`` ticks. The checks and their bounds:

- ``position limits``: 7 finite values > 0, one per joint, the arm held
  within ±limit (symmetric about zero: a (lower, upper) pair is refused),
  none beyond the PA10-7C's software limits (pa10drake.pa10; a limit in
  degrees would be).
- ``velocity limits``: 7 finite values > 0, none beyond the PA10-7C's.
- ``tracking time constant``: finite, 0 < τ ≤ ``MAX_TIME_CONSTANT`` (0.2 s;
  the driver brakes on q + τ·v, so a τ far from the servo's misjudges
  where the arm comes to rest).
- ``read``: every ``read()`` returned a ``JointReading`` (never raised).
- ``angles``: 7 finite angles within ±position limits on every read.
- ``velocities``: 7 finite velocities on every read.
- ``fault``: no read reported a ``JointReading.fault``.
- ``write``: every ``write_velocities(zeros)`` returned (never raised).
- ``read time``, ``write time``: the median, 99th and 99.9th percentile
  and worst duration of each call, within 20 %, 50 %, 100 % and 500 % of
  the tick period (``TIME_BUDGETS``: 0.2, 0.5, 1 and 5 ms at 1 kHz). A call
  that blocks (waiting on the arm's controller, a socket, a lock) counts
  its wall-clock time; one that never blocked counts its CPU time, the rest
  having been taken by the machine (another process, the hypervisor), which
  ``--realtime-priority`` and a quiet machine cure and a faster backend
  does not; calls the scheduler interrupted are left out, unless they are
  more than 10 % of the calls (then the machine is too busy to tell, and
  they count). The wall-clock worst is shown beside.
- ``still``: under zero commands no angle moved more than ``STILL_ANGLE``
  (0.05 deg) and every velocity stayed below the driver's STOPPED_SPEED
  (0.01 rad/s).
- ``motion`` (only when asked): W2 moved ``MOTION_ANGLE`` (1 deg) at
  ``MOTION_SPEED`` (0.05 rad/s) away from its nearer limit and back through
  the driver's own safety logic (DriverCore), each leg ended on the
  measured angle (so late ticks do not change where it ends): it moved the
  commanded way by 1 deg within 10 %, its velocity reading followed the command within
  20 %, no other joint moved more than STILL_ANGLE, and it came back within
  STILL_ANGLE.
- ``close``: ``close()`` returned without raising.
"""

import math
import resource
import time
from typing import NamedTuple

import numpy as np

from pa10drake.driver.driver import STOPPED_SPEED, DriverCore
from pa10drake.lcmtypes import lcmt_pa10_command, lcmt_pa10_status
from pa10drake.pa10 import (
    JOINT_NAMES, NUM_JOINTS, POSITION_LIMITS, VELOCITY_LIMITS)

DEFAULT_TICKS = 3000
# Each call's median, 99th and 99.9th percentile and worst duration, as a
# share of the tick period: the driver's own work (command handling,
# limits, status publishing) needs the rest of the tick, at most one call in
# a thousand may run past it, and none may stall the loop for more than five
# ticks (a tenth of the default 50 ms watchdog).
TIME_BUDGETS = (0.2, 0.5, 1.0, 5.0)
# Calls the scheduler interrupted are left out of the timing while they are
# at most this share of the calls; more, and the machine is too busy to
# tell the backend from it (a backend that spins is interrupted often).
MAX_PREEMPTED_SHARE = 0.1
MAX_TIME_CONSTANT = 0.2
STILL_ANGLE = np.deg2rad(0.05)
MOTION_JOINT = JOINT_NAMES.index("W2")
MOTION_ANGLE = np.deg2rad(1.0)
MOTION_SPEED = 0.05
# Room (rad) the motion needs between the joint and its limit.
MOTION_ROOM = 2 * MOTION_ANGLE
_LIMIT_SLACK = 1e-9


class Check(NamedTuple):
    """One check's outcome."""
    name: str
    passed: bool
    detail: str

    def line(self) -> str:
        return f"{'PASS' if self.passed else 'FAIL'} {self.name}: {self.detail}"


def _deg(values):
    return " ".join(f"{v:g}" for v in np.round(np.rad2deg(values), 2))


def _vector(value):
    return np.asarray(value, dtype=float)


def _property(backend, name):
    """(value, None) or (None, the words of what it raised)."""
    try:
        return getattr(backend, name), None
    except Exception as e:  # Whatever the backend raises.
        return None, f"reading it raised {type(e).__name__}: {e}"


def CheckPositionLimits(backend) -> Check:
    """7 finite limits > 0, symmetric, within the PA10-7C's."""
    name = "position limits"
    value, error = _property(backend, "position_limits")
    if error:
        return Check(name, False, error)
    try:
        limits = _vector(value)
    except (TypeError, ValueError) as e:
        return Check(name, False, f"{value!r} is not a vector: {e}")
    if limits.ndim == 2 and limits.shape in ((2, NUM_JOINTS),
                                             (NUM_JOINTS, 2)):
        lower, upper = (limits if limits.shape[0] == 2 else limits.T)
        words = ("asymmetric" if not np.allclose(-lower, upper)
                 else "a (lower, upper) pair")
        return Check(name, False,
                     f"{words}: lower {_deg(lower)} deg, upper {_deg(upper)} "
                     f"deg; the interface takes one limit per joint, the arm "
                     f"held within ±limit (symmetric about zero)")
    if limits.shape != (NUM_JOINTS,):
        return Check(name, False, f"{limits.size} values (shape "
                     f"{limits.shape}), expected {NUM_JOINTS}, one per joint")
    problems = []
    if not np.isfinite(limits).all():
        problems.append("not all finite")
    elif not (limits > 0).all():
        problems.append("not all > 0 (one limit per joint, ±limit about "
                        "zero)")
    wide = np.flatnonzero(limits > POSITION_LIMITS + _LIMIT_SLACK)
    if wide.size:
        problems.append("beyond the PA10-7C's software limits at "
                        + ", ".join(JOINT_NAMES[i] for i in wide)
                        + f" (±{_deg(POSITION_LIMITS)} deg; radians, not "
                        f"degrees?)")
    detail = f"±{_deg(limits)} deg"
    if problems:
        return Check(name, False, f"{detail}: " + "; ".join(problems))
    return Check(name, True, f"{detail}, within the PA10-7C's")


def CheckVelocityLimits(backend) -> Check:
    """7 finite limits > 0, within the PA10-7C's."""
    name = "velocity limits"
    value, error = _property(backend, "velocity_limits")
    if error:
        return Check(name, False, error)
    try:
        limits = _vector(value)
    except (TypeError, ValueError) as e:
        return Check(name, False, f"{value!r} is not a vector: {e}")
    if limits.shape != (NUM_JOINTS,):
        return Check(name, False, f"{limits.size} values (shape "
                     f"{limits.shape}), expected {NUM_JOINTS}, one per joint")
    detail = " ".join(f"{v:.4g}" for v in limits) + " rad/s"
    if not np.isfinite(limits).all() or not (limits > 0).all():
        return Check(name, False, f"{detail}: not all finite and > 0")
    fast = np.flatnonzero(limits > VELOCITY_LIMITS + _LIMIT_SLACK)
    if fast.size:
        return Check(name, False, f"{detail}: beyond the PA10-7C's at "
                     + ", ".join(JOINT_NAMES[i] for i in fast) + " ("
                     + " ".join(f"{v:.4g}" for v in VELOCITY_LIMITS)
                     + " rad/s)")
    return Check(name, True, f"{detail}, within the PA10-7C's")


def CheckTimeConstant(backend) -> Check:
    """0 < τ ≤ MAX_TIME_CONSTANT."""
    name = "tracking time constant"
    value, error = _property(backend, "tracking_time_constant")
    if error:
        return Check(name, False, error)
    try:
        tau = float(value)
    except (TypeError, ValueError):
        return Check(name, False, f"{value!r} is not a number (s)")
    ok = math.isfinite(tau) and 0 < tau <= MAX_TIME_CONSTANT
    return Check(name, ok, f"{tau * 1e3:g} ms "
                 f"({'within' if ok else 'outside'} 0 < τ ≤ "
                 f"{MAX_TIME_CONSTANT * 1e3:g} ms)")


def LimitChecks(backend) -> list:
    """The checks the driver needs to pass before it runs a backend: its
    position and velocity limits and its time constant."""
    return [CheckPositionLimits(backend), CheckVelocityLimits(backend),
            CheckTimeConstant(backend)]


def _context_switches():
    """(voluntary, involuntary) context switches of this thread so far."""
    usage = resource.getrusage(resource.RUSAGE_THREAD)
    return usage.ru_nvcsw, usage.ru_nivcsw


class _Calls:
    """How long each call of one kind took the backend (s).

    A call that blocked (gave up the CPU: a voluntary context switch, as
    waiting on a device, a socket or a lock does) is charged its wall-clock
    time; one that never blocked is charged its CPU time, the rest of its
    wall-clock time having been taken by the machine (another process, the
    hypervisor), not spent by the backend. A call during which the
    scheduler took the CPU away (an involuntary switch) is left out (on a
    virtual machine its CPU time can include the time it was away), unless
    more than MAX_PREEMPTED_SHARE of the calls were."""

    def __init__(self):
        self.charged, self.wall, self.preempted = [], [], []
        self.errors = []

    def time(self, call):
        """Runs ``call()``; returns its value, or None if it raised (the
        words kept)."""
        voluntary, involuntary = _context_switches()
        cpu = time.thread_time()
        start = time.perf_counter()
        try:
            return call()
        except Exception as e:  # Whatever the backend raises.
            self.errors.append(f"{type(e).__name__}: {e}")
            return None
        finally:
            wall = time.perf_counter() - start
            cpu = time.thread_time() - cpu
            after = _context_switches()
            self.wall.append(wall)
            self.charged.append(wall if after[0] != voluntary
                                else min(cpu, wall))
            self.preempted.append(after[1] != involuntary)

    def check(self, name, period) -> Check:
        charged, wall = np.array(self.charged), np.array(self.wall)
        preempted = np.array(self.preempted, dtype=bool)
        leave_out = preempted.mean() <= MAX_PREEMPTED_SHARE
        counted = charged[~preempted] if leave_out else charged
        figures = (np.median(counted), np.percentile(counted, 99),
                   np.percentile(counted, 99.9), counted.max())
        budgets = [share * period for share in TIME_BUDGETS]
        ok = all(f <= b for f, b in zip(figures, budgets))
        words = ", ".join(
            f"{label} {f * 1e3:.3f} ms (≤ {b * 1e3:g})"
            for label, f, b in zip(("median", "p99", "p99.9", "worst"),
                                   figures, budgets))
        left_out = (f"{np.count_nonzero(preempted)} preempted left out"
                    if leave_out else
                    f"{np.count_nonzero(preempted)} preempted, counted: "
                    f"more than {MAX_PREEMPTED_SHARE:.0%}")
        return Check(name, ok, f"{words} over {counted.size} of "
                     f"{charged.size} calls (wall-clock worst "
                     f"{wall.max() * 1e3:.3f} ms; {left_out})")


def _count_line(what, count, total, first):
    return f"{what} on {count} of {total} reads (first: {first})"


class _Readings:
    """What the reads returned, judged against the limits."""

    def __init__(self, q_max):
        self._q_max = q_max
        self.total = 0
        self.not_readings = []
        self.angles = {}      # problem kind -> [count, first]
        self.velocities = {}
        self.faults = []
        self.q, self.v = [], []

    @staticmethod
    def _note(problems, kind, first):
        entry = problems.setdefault(kind, [0, first])
        entry[0] += 1

    def add(self, reading):
        self.total += 1
        try:
            positions, velocities = reading.positions, reading.velocities
            fault = reading.fault
            q = _vector(positions).reshape(-1)
            v = _vector(velocities).reshape(-1)
        except (AttributeError, TypeError, ValueError) as e:
            self.not_readings.append(
                f"{type(reading).__name__} ({type(e).__name__}: {e})")
            return
        if fault:
            self.faults.append(str(fault))
        good = True
        if q.size != NUM_JOINTS:
            self._note(self.angles, f"{q.size} angles (expected "
                       f"{NUM_JOINTS})", f"{q}")
            good = False
        elif not np.isfinite(q).all():
            i = np.flatnonzero(~np.isfinite(q))[0]
            self._note(self.angles, "non-finite angles",
                       f"{JOINT_NAMES[i]} = {q[i]}")
            good = False
        elif self._q_max is not None:
            outside = np.flatnonzero(np.abs(q) > self._q_max)
            if outside.size:
                i = outside[0]
                self._note(self.angles, "angles outside ±position limits",
                           f"{JOINT_NAMES[i]} = {np.rad2deg(q[i]):.2f} deg, "
                           f"limit ±{np.rad2deg(self._q_max[i]):.2f}")
        if v.size != NUM_JOINTS:
            self._note(self.velocities, f"{v.size} velocities (expected "
                       f"{NUM_JOINTS})", f"{v}")
            good = False
        elif not np.isfinite(v).all():
            i = np.flatnonzero(~np.isfinite(v))[0]
            self._note(self.velocities, "non-finite velocities",
                       f"{JOINT_NAMES[i]} = {v[i]}")
            good = False
        if good:
            self.q.append(q)
            self.v.append(v)

    def checks(self, read_errors, where_limits):
        total = self.total + len(read_errors)
        if read_errors or self.not_readings:
            problems = []
            if read_errors:
                problems.append(f"raised on {len(read_errors)} of {total} "
                                f"calls (first: {read_errors[0]})")
            if self.not_readings:
                problems.append(f"returned no JointReading on "
                                f"{len(self.not_readings)} of {total} calls "
                                f"(first: {self.not_readings[0]})")
            read = Check("read", False, "; ".join(problems))
        else:
            read = Check("read", True, f"a JointReading on each of {total} "
                         f"calls")
        results = [read]
        for name, problems, what in (
                ("angles", self.angles, f"within {where_limits}"),
                ("velocities", self.velocities, "")):
            if problems:
                results.append(Check(name, False, "; ".join(
                    _count_line(kind, count, self.total, first)
                    for kind, (count, first) in problems.items())))
            elif not self.q:
                results.append(Check(name, False, "no reading to check"))
            else:
                results.append(Check(
                    name, True, f"{NUM_JOINTS} finite values {what}".strip()
                    + f" on each of {self.total} reads"))
        if self.faults:
            results.append(Check(
                "fault", False, f"reported on {len(self.faults)} of "
                f"{self.total} reads (first: {self.faults[0]!r})"))
        else:
            results.append(Check("fault", True, "none reported"))
        return results

    def still_check(self) -> Check:
        if not self.q:
            return Check("still", False, "no usable reading to check")
        q, v = np.array(self.q), np.array(self.v)
        drift = np.abs(q - q[0]).max(axis=0)
        speed = np.abs(v).max(axis=0)
        i, j = int(np.argmax(drift)), int(np.argmax(speed))
        ok = drift[i] < STILL_ANGLE and speed[j] < STOPPED_SPEED
        return Check(
            "still", ok,
            f"under zero commands the largest drift {np.rad2deg(drift[i]):.4f}"
            f" deg ({JOINT_NAMES[i]}, < {np.rad2deg(STILL_ANGLE):g}), the "
            f"largest speed {speed[j]:.4f} rad/s ({JOINT_NAMES[j]}, < "
            f"{STOPPED_SPEED:g}) over {len(self.q)} reads")


def _valid_position_limits(backend, limit_check):
    if not limit_check.passed:
        return None
    return _vector(backend.position_limits)


def _lag(backend) -> float:
    """The backend's tracking time constant (s), 0 if it gives none."""
    value, error = _property(backend, "tracking_time_constant")
    try:
        tau = float(value)
    except (TypeError, ValueError):
        return 0.0
    return tau if not error and 0 < tau <= MAX_TIME_CONSTANT else 0.0


def _wait_until(deadline):
    delay = deadline - time.monotonic()
    if delay > 0:
        time.sleep(delay)


def _hold_still(backend, ticks, period, readings):
    """Reads and writes zero once per tick; returns the reads' and writes'
    _Calls."""
    reads, writes = _Calls(), _Calls()
    zeros = np.zeros(NUM_JOINTS)
    deadline = time.monotonic()
    for _ in range(ticks):
        _wait_until(deadline)
        deadline = max(deadline + period, time.monotonic() - period)
        reading = reads.time(backend.read)
        if reading is not None:
            readings.add(reading)
        writes.time(lambda: backend.write_velocities(zeros))
    return reads, writes


def _motion_check(backend, period) -> Check:
    """W2 out by MOTION_ANGLE at MOTION_SPEED and back, through DriverCore."""
    name = "motion"
    try:
        core = DriverCore(backend, period=period)
    except Exception as e:  # Whatever the backend raises.
        return Check(name, False, f"the driver could not take the backend: "
                     f"{type(e).__name__}: {e}")
    j, joint = MOTION_JOINT, JOINT_NAMES[MOTION_JOINT]
    first = core.tick()
    if core.state == lcmt_pa10_status.FAULT:
        return Check(name, False, f"not run: the backend is in fault: "
                     f"{first.message}")
    q0 = np.array(first.joint_position_measured)
    q_max = _vector(backend.position_limits)
    sign = -1.0 if q0[j] > 0 else 1.0  # away from the nearer limit
    if q_max[j] - sign * q0[j] < MOTION_ROOM:
        return Check(name, False, f"not run: {joint} at "
                     f"{np.rad2deg(q0[j]):.2f} deg has less than "
                     f"{np.rad2deg(MOTION_ROOM):g} deg to its limit")
    leg = MOTION_ANGLE / MOTION_SPEED
    # The legs end on the measured angle, not on a count of ticks, so a
    # late tick (a busy machine) does not leave the joint elsewhere: out
    # until 1 deg the commanded way, back until at the start, each stopped
    # a servo lag early (the lagging servo's coast) and given twice its
    # time. (kind, seconds at most, W2's velocity, the way done when).
    lead = MOTION_SPEED * _lag(backend)
    phases = [("hold", 0.1, 0.0, None),
              ("out", 2 * leg, sign * MOTION_SPEED,
               lambda q: sign * q >= MOTION_ANGLE - lead),
              ("hold", 0.3, 0.0, None),
              ("back", 2 * leg, -sign * MOTION_SPEED,
               lambda q: sign * q <= lead),
              ("hold", 0.3, 0.0, None)]
    command = lcmt_pa10_command()
    command.session_id, command.num_joints = 1, NUM_JOINTS
    rows = []  # (phase, q, v)
    ended = []  # the legs that reached their angle
    deadline = time.monotonic()
    for phase, (kind, duration, speed, done) in enumerate(phases):
        for _ in range(max(1, round(duration / period))):
            _wait_until(deadline)
            deadline += period
            command.seq += 1
            velocities = np.zeros(NUM_JOINTS)
            velocities[j] = speed
            command.joint_velocity = velocities.tolist()
            core.submit(command)
            status = core.tick()
            if core.state == lcmt_pa10_status.FAULT:
                return Check(name, False, f"the backend faulted while "
                             f"{joint} moved: {status.message}")
            rows.append((phase, np.array(status.joint_position_measured),
                         np.array(status.joint_velocity_estimated)))
            if done is not None and done(rows[-1][1][j] - q0[j]):
                ended.append(kind)
                break
    phase = np.array([r[0] for r in rows])
    q = np.array([r[1] for r in rows]) - q0
    v = np.array([r[2] for r in rows])
    out = sign * q[phase == 2, j].mean()
    back = abs(q[-1, j])
    # The constant-speed middle of the way out, past the servo's lag.
    outward = np.flatnonzero(phase == 1)
    middle = outward[len(outward) // 4: 3 * len(outward) // 4]
    speed = sign * v[middle, j].mean()
    others = np.delete(np.abs(q).max(axis=0), j).max()
    problems = []
    if "out" not in ended or abs(out - MOTION_ANGLE) > 0.1 * MOTION_ANGLE:
        problems.append("the way out is not 1 deg the commanded way"
                        + (" (a sign flipped?)" if out < 0 else ""))
    if abs(speed - MOTION_SPEED) > 0.2 * MOTION_SPEED:
        problems.append("the velocity reading does not follow the command")
    if others >= STILL_ANGLE:
        problems.append("another joint moved")
    if back >= STILL_ANGLE:
        problems.append(f"{joint} did not come back")
    detail = (f"{joint} commanded {np.rad2deg(sign * MOTION_ANGLE):+g} deg "
              f"at {MOTION_SPEED:g} rad/s: moved {np.rad2deg(sign * out):+.3f}"
              f" deg, read {sign * speed:+.4f} rad/s, back within "
              f"{np.rad2deg(back):.4f} deg, other joints within "
              f"{np.rad2deg(others):.4f} deg")
    if problems:
        return Check(name, False, detail + ": " + "; ".join(problems))
    return Check(name, True, detail)


def CheckBackend(backend, *, ticks=DEFAULT_TICKS, period=1e-3, motion=False,
                 report=print) -> list:
    """Runs every check on a constructed ``backend`` (``motion``: also the
    W2 motion), calling ``report(line)`` for each as it is done, ``close()``
    last; returns the list of ``Check``."""
    results = []

    def done(check):
        results.append(check)
        report(check.line())

    limit_checks = LimitChecks(backend)
    for check in limit_checks:
        done(check)
    q_max = _valid_position_limits(backend, limit_checks[0])
    readings = _Readings(q_max if q_max is not None else POSITION_LIMITS)
    reads, writes = _hold_still(backend, ticks, period, readings)
    for check in readings.checks(
            reads.errors, "±position limits" if q_max is not None
            else "the PA10-7C's limits (the backend's are unusable)"):
        done(check)
    if writes.errors:
        done(Check("write", False, f"raised on {len(writes.errors)} of "
                   f"{len(writes.wall)} calls (first: "
                   f"{writes.errors[0]})"))
    else:
        done(Check("write", True, f"zeros taken on each of "
                   f"{len(writes.wall)} calls"))
    done(reads.check("read time", period))
    done(writes.check("write time", period))
    done(readings.still_check())
    if motion:
        if all(c.passed for c in results):
            done(_motion_check(backend, period))
        else:
            done(Check("motion", False, "not run: the checks above failed"))
    start = time.perf_counter()
    try:
        backend.close()
    except Exception as e:  # Whatever the backend raises.
        done(Check("close", False, f"raised {type(e).__name__}: {e}"))
    else:
        done(Check("close", True, f"returned in "
                   f"{(time.perf_counter() - start) * 1e3:.3f} ms"))
    return results
