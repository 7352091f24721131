"""Driver backends of the tests' own, none of them the emulator: a good one
(a first-order velocity servo written here, with an injected fault and a
record of every command it was sent) and broken ones, each wrong in the
ways ``pa10drake driver --check-backend`` must name. The driver constructs
them from strings (``--backend-option KEY=VALUE``), so every option is
parsed here."""

import json
import time

import numpy as np

from pa10drake.driver.backend import BackendFault, JointReading, Pa10Backend
from pa10drake.pa10 import NUM_JOINTS, POSITION_LIMITS, VELOCITY_LIMITS

SERVO_TIME_CONSTANT = 0.02
INJECTED_FAULT = "test servo: injected amplifier fault"


def _angles_deg(text):
    values = [float(v) for v in text.split(",")]
    if len(values) != NUM_JOINTS:
        raise ValueError(f"initial_positions_deg: expected {NUM_JOINTS} "
                         f"comma-separated angles, got {text!r}")
    return np.deg2rad(values)


class FirstOrderServo(Pa10Backend):
    """Each joint's velocity follows the command to first order (time
    constant SERVO_TIME_CONSTANT), stepped with the monotonic clock at each
    call (explicit Euler, fine at the driver's 1 ms).

    Options (strings): ``initial_positions_deg`` "q1,…,q7" (default all
    zero); ``fault_after_s``: that long after the first non-zero command,
    the servo stops and every later read reports INJECTED_FAULT
    (``fault_how=raise``: read raises BackendFault instead); ``record``: a
    JSON file written at close() with every command received
    (``writes``: [[t, [7 velocities]], …], t from construction) and the
    time the fault began (``fault_at``, null if none)."""

    def __init__(self, initial_positions_deg=None, fault_after_s=None,
                 fault_how="report", record=None):
        if fault_how not in ("report", "raise"):
            raise ValueError(f"fault_how must be report or raise, got "
                             f"{fault_how!r}")
        self._q = (np.zeros(NUM_JOINTS) if initial_positions_deg is None
                   else _angles_deg(initial_positions_deg))
        self._v = np.zeros(NUM_JOINTS)
        self._u = np.zeros(NUM_JOINTS)
        self._start = self._time = time.monotonic()
        self._fault_after = (None if fault_after_s is None
                             else float(fault_after_s))
        self._fault_how = fault_how
        self._moving_since = None
        self._fault_at = None
        self._record = record
        self._writes = []

    @property
    def position_limits(self):
        return POSITION_LIMITS.copy()

    @property
    def velocity_limits(self):
        return VELOCITY_LIMITS.copy()

    @property
    def tracking_time_constant(self):
        return SERVO_TIME_CONSTANT

    def _step(self):
        now = time.monotonic()
        dt, self._time = now - self._time, now
        if self._fault_at is None and self._moving_since is not None and \
                self._fault_after is not None and \
                now - self._moving_since >= self._fault_after:
            self._fault_at = now - self._start
        if self._fault_at is not None:
            self._u[:] = 0.0
            self._v[:] = 0.0
            return
        self._q = np.clip(self._q + self._v * dt, -POSITION_LIMITS,
                          POSITION_LIMITS)
        self._v += (self._u - self._v) * min(1.0, dt / SERVO_TIME_CONSTANT)

    def read(self):
        self._step()
        if self._fault_at is not None and self._fault_how == "raise":
            raise BackendFault(INJECTED_FAULT)
        return JointReading(self._q.copy(), self._v.copy(),
                            INJECTED_FAULT if self._fault_at is not None
                            else "")

    def write_velocities(self, velocities):
        u = np.asarray(velocities, dtype=float)
        self._writes.append([time.monotonic() - self._start, u.tolist()])
        if self._moving_since is None and u.any():
            self._moving_since = time.monotonic()
        self._step()
        if self._fault_at is None:
            self._u = u.copy()

    def close(self):
        if self._record is not None:
            with open(self._record, "w") as f:
                json.dump({"writes": self._writes,
                           "fault_at": self._fault_at}, f)


class SixAnglesNanVelocitySlowRead(FirstOrderServo):
    """Three faults at once: 6 angles, a NaN velocity, 5 ms per read."""

    def read(self):
        time.sleep(0.005)
        reading = super().read()
        v = reading.velocities.copy()
        v[2] = np.nan
        return JointReading(reading.positions[:6], v)


class AsymmetricLimits(FirstOrderServo):
    """Position limits as (lower, upper) rows that are not mirror images."""

    @property
    def position_limits(self):
        return np.array([-POSITION_LIMITS, 0.5 * POSITION_LIMITS])


class DriftingArm(FirstOrderServo):
    """S2 creeps at 0.02 rad/s whatever it is commanded (brakes slipping)."""

    def read(self):
        reading = super().read()
        q, v = reading.positions.copy(), reading.velocities.copy()
        elapsed = time.monotonic() - self._start
        q[1] += 0.02 * elapsed
        v[1] += 0.02
        return JointReading(q, v)


class CloseRaises(FirstOrderServo):
    """close() raises."""

    def close(self):
        raise BackendFault("test servo: cannot engage the brakes")


class FailsToStart(FirstOrderServo):
    """The constructor raises, as a servo that cannot power on does."""

    def __init__(self, **options):
        raise BackendFault("test servo: servo power is off")


class NotABackend:
    """A class that is not a Pa10Backend."""


class Unfinished(Pa10Backend):
    """A Pa10Backend that implements nothing."""
