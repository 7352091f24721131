"""The emulated PA10: the arm's velocity servo, simulated."""

import time

import numpy as np

from pa10drake.driver.backend import BackendFault, JointReading, Pa10Backend
from pa10drake.pa10 import (
    JOINT_NAMES, NUM_JOINTS, POSITION_LIMITS, VELOCITY_LIMITS,
    VELOCITY_TRACKING_TIME_CONSTANT, CheckedJointAngles)
# Float slack on the speed check, so that a command scaled exactly to the
# limit is not an overspeed.
_SPEED_TOLERANCE = 1e-9


class EmulatedPa10(Pa10Backend):
    """The PA10-7C's velocity servo, simulated in real (or injected) time.

    Each joint's velocity v follows the commanded velocity u to first order,
    dv/dt = (u − v) / τ, and the angle integrates v. Between calls u is held
    (zero-order hold) and the motion is integrated exactly, over whatever
    time ``clock`` says has passed; so ``q + τ v`` advances by exactly
    ``u · dt``, which is what the driver's braking relies on.

    The emulated controller enforces the arm's limits as a protective stop:
    a command faster than ``velocity_limits`` or a joint reaching past
    ``position_limits`` halts the arm at once (the joint clamped at its
    limit) and latches a fault, reported in every later ``read()``. Treating
    both as a stop, the strictest reading of a servo's protection, makes a
    driver that lets either through show up as a fault rather than being
    silently clamped. Only the end of each interval is checked against the
    position limits, which at the driver's 1 ms ticks is the same thing.

    Args:
        initial_positions: the starting angles (rad), 7 values within the
            limits; default all zero.
        clock: the time source (s), ``time.monotonic`` by default; tests
            inject their own.
        time_constant: τ (s), default the PA10 model's
            VELOCITY_TRACKING_TIME_CONSTANT (the dynamic arm's too).
        position_limits, velocity_limits: the limits the emulated controller
            enforces (default the PA10's, pa10drake.pa10).
    """

    def __init__(self, initial_positions=None, *, clock=time.monotonic,
                 time_constant=VELOCITY_TRACKING_TIME_CONSTANT,
                 position_limits=POSITION_LIMITS,
                 velocity_limits=VELOCITY_LIMITS):
        self._clock = clock
        if not (np.isfinite(time_constant) and time_constant > 0):
            raise ValueError(f"emulator: time constant must be > 0 s, got "
                             f"{time_constant}")
        self._tau = float(time_constant)
        self._q_max = np.array(position_limits, dtype=float)
        self._v_max = np.array(velocity_limits, dtype=float)
        self._q = CheckedJointAngles(
            np.zeros(NUM_JOINTS) if initial_positions is None
            else initial_positions, what="emulator", limits=self._q_max)
        self._v = np.zeros(NUM_JOINTS)
        self._u = np.zeros(NUM_JOINTS)
        self._time = clock()
        self._fault = ""

    @property
    def position_limits(self) -> np.ndarray:
        return self._q_max.copy()

    @property
    def velocity_limits(self) -> np.ndarray:
        return self._v_max.copy()

    @property
    def tracking_time_constant(self) -> float:
        return self._tau

    @property
    def fault(self) -> str:
        """Why the emulated arm stopped; empty while healthy."""
        return self._fault

    def read(self) -> JointReading:
        self._advance()
        return JointReading(self._q.copy(), self._v.copy(), self._fault)

    def write_velocities(self, velocities) -> None:
        u = np.asarray(velocities, dtype=float).reshape(-1)
        if u.size != NUM_JOINTS:
            raise BackendFault(f"emulator: expected {NUM_JOINTS} velocities, "
                               f"got {u.size}")
        self._advance()
        if self._fault:
            return
        if not np.isfinite(u).all():
            self._stop("non-finite velocity command")
            return
        over = np.flatnonzero(
            np.abs(u) > self._v_max * (1.0 + _SPEED_TOLERANCE))
        if over.size:
            i = over[0]
            self._stop(f"overspeed: {JOINT_NAMES[i]} commanded {u[i]:.4f} "
                       f"rad/s, limit {self._v_max[i]:.4f}")
            return
        self._u = u

    def _advance(self):
        now = self._clock()
        dt = now - self._time
        self._time = now
        if dt <= 0.0 or self._fault:
            return
        decay = np.exp(-dt / self._tau)
        lag = self._v - self._u
        q_next = self._q + self._u * dt + lag * self._tau * (1.0 - decay)
        self._v = self._u + lag * decay
        outside = np.flatnonzero(np.abs(q_next) > self._q_max)
        self._q = np.clip(q_next, -self._q_max, self._q_max)
        if outside.size:
            i = outside[0]
            self._stop(f"{JOINT_NAMES[i]} reached its software limit "
                       f"±{np.rad2deg(self._q_max[i]):.2f} deg")

    def _stop(self, reason):
        self._fault = f"emulator protective stop: {reason}"
        self._u = np.zeros(NUM_JOINTS)
        self._v = np.zeros(NUM_JOINTS)
