"""The PA10 driver: the 1 kHz loop and all the safety logic.

``DriverCore`` is the safety logic alone: it validates commands, runs the
watchdog, limits every velocity it sends and reports status, stepped one
tick at a time by whoever owns the clock; it knows nothing of LCM, so tests
step it in-process with an injected clock. ``LcmDriverLoop`` is the thin
process around it: commands from ``PA10_COMMAND`` in, status to
``PA10_STATUS`` out, ticking at the rate by a monotonic clock.
"""

import struct
import time

import numpy as np

from pa10drake.driver.backend import Pa10Backend
from pa10drake.lcmtypes import lcmt_pa10_command, lcmt_pa10_status
from pa10drake.pa10 import (
    ACCELERATION_LIMITS, JOINT_NAMES, NUM_JOINTS, stopping_speed)

COMMAND_CHANNEL = "PA10_COMMAND"
STATUS_CHANNEL = "PA10_STATUS"

DEFAULT_RATE = 1000.0
DEFAULT_TIMEOUT = 0.050

# The driver brakes to stop this far (rad) inside each software limit, so a
# tick that runs late near the limit does not carry the arm into the
# servo's own limit stop.
BRAKING_MARGIN = np.deg2rad(0.5)
# The arm counts as stopped once zero is commanded and every joint is
# slower than this (rad/s).
STOPPED_SPEED = 0.01
# A session's first command must ask for less than this (rad/s) on every
# joint: zero, up to rounding.
ZERO_START_SPEED = 1e-9
_ROOM_RESOLUTION = 1e-9

Status = lcmt_pa10_status


def _limit_bits(mask, shift):
    return sum(1 << (shift + int(i)) for i in np.flatnonzero(mask))


class DriverCore:
    """The driver's safety logic for one arm, one tick at a time.

    Each ``tick()`` reads the arm, works out the velocity to send, sends it
    and returns the ``lcmt_pa10_status`` to publish. Commands arrive between
    ticks through ``receive()`` (encoded bytes) or ``submit()`` (a decoded
    ``lcmt_pa10_command``); their receipt time, by ``clock``, is what the
    watchdog measures.

    Sessions. The core starts in WAITING. A session is adopted from its
    first valid command, which must ask for zero velocity: a commander left
    running from an earlier run, already streaming motion, is refused
    (REJECTED_NONZERO_START). While a session is active, other session ids
    are refused (REJECTED_FOREIGN_SESSION); once it has gone stale and the
    arm has stopped (IDLE), a new session starting from zero is adopted,
    which is how the driver outlives a commander's restart.

    Validation. A command is refused, with its reason in the status'
    ``fault_code`` and ``message`` for one timeout afterwards, when it does
    not decode, has other than 7 joints (or an array of another length),
    holds NaN or inf, has session id 0, comes from a foreign session, or
    does not increase the session's seq. A refused command changes nothing:
    not the target, not the watchdog.

    Every tick the target (the last accepted command while it is younger
    than ``timeout``, else zero) is limited in this order: the whole vector
    scaled into the speed limits (direction kept), each joint's change held
    to ``acceleration_limits · period``, each joint braked to stop
    ``BRAKING_MARGIN`` inside its software limit (on the servo's resting
    position q + τ v, τ its tracking time constant, stopping from the
    current velocity at the acceleration limit). Stale commands thus ramp
    to zero (STOPPING) and the arm comes to rest (IDLE). ``request_stop()``
    does the same for a shutdown and refuses all later commands;
    ``finished`` turns true once the arm is at rest. A fault of the arm
    latches FAULT: zero is sent from then on and every command refused.

    Args:
        backend: the arm (a ``Pa10Backend``).
        period: the tick period (s) the acceleration limits are applied over.
        timeout: the watchdog's command timeout (s).
        clock: the time source (s), ``time.monotonic`` by default.
        acceleration_limits: rad/s², per joint.
    """

    def __init__(self, backend: Pa10Backend, *, period=1.0 / DEFAULT_RATE,
                 timeout=DEFAULT_TIMEOUT, clock=time.monotonic,
                 acceleration_limits=ACCELERATION_LIMITS):
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"driver: period must be > 0 s, got {period}")
        if not (np.isfinite(timeout) and timeout > 0):
            raise ValueError(f"driver: timeout must be > 0 s, got {timeout}")
        self._backend = backend
        self._period = float(period)
        self._timeout = float(timeout)
        self._clock = clock
        self._v_max = np.asarray(backend.velocity_limits, dtype=float)
        self._a_max = np.asarray(acceleration_limits, dtype=float)
        self._q_brake = np.maximum(
            np.asarray(backend.position_limits, dtype=float) - BRAKING_MARGIN,
            0.0)
        self._tau = float(backend.tracking_time_constant)

        self._state = Status.WAITING
        self._session_id = 0
        self._last_seq = None
        self._last_accept_time = None
        self._requested = np.zeros(NUM_JOINTS)
        self._commanded = np.zeros(NUM_JOINTS)
        self._limit_flags = 0
        self._fault_code = Status.FAULT_NONE
        self._message = ""
        self._rejection_time = None
        self._fault_latched = False
        self._stop_reason = None
        self._tick_seq = 0
        self._num_accepted = 0
        self._num_rejected = 0
        self._positions = np.zeros(NUM_JOINTS)
        self._velocities = np.zeros(NUM_JOINTS)
        self._read_backend()

    @property
    def period(self) -> float:
        return self._period

    @property
    def timeout(self) -> float:
        return self._timeout

    @property
    def acceleration_limits(self) -> np.ndarray:
        return self._a_max.copy()

    @property
    def state(self) -> int:
        """The driver state after the last tick (lcmt_pa10_status.IDLE …)."""
        return self._state

    @property
    def commanded_velocities(self) -> np.ndarray:
        """What the last tick sent to the arm."""
        return self._commanded.copy()

    @property
    def finished(self) -> bool:
        """A stop was requested and the arm has come to rest."""
        return self._stop_reason is not None and self._state in (
            Status.IDLE, Status.WAITING, Status.FAULT)

    @property
    def stop_reason(self) -> str | None:
        return self._stop_reason

    def request_stop(self, reason: str) -> None:
        """Ramps the arm to zero and refuses every later command (shutdown).
        Safe to call from a signal handler."""
        if self._stop_reason is None:
            self._stop_reason = reason

    def receive(self, data: bytes) -> int:
        """Handles an encoded ``lcmt_pa10_command``; returns FAULT_NONE when
        it was accepted, else the reason it was refused."""
        try:
            command = lcmt_pa10_command.decode(data)
        except (ValueError, struct.error) as e:
            return self._reject(Status.REJECTED_UNDECODABLE,
                                f"undecodable command ({len(data)} bytes): "
                                f"{e}")
        return self.submit(command)

    def submit(self, command: lcmt_pa10_command) -> int:
        """Handles a decoded command; returns FAULT_NONE when it was
        accepted, else the reason it was refused."""
        seq, session = command.seq, command.session_id
        name = f"command seq {seq} of session {session}"
        velocities = list(command.joint_velocity)
        if command.num_joints != NUM_JOINTS or \
                len(velocities) != command.num_joints:
            return self._reject(
                Status.REJECTED_WRONG_SIZE,
                f"{name} has num_joints {command.num_joints} and "
                f"{len(velocities)} velocities, expected {NUM_JOINTS}")
        if session == 0:
            return self._reject(Status.REJECTED_BAD_SESSION_ID,
                                f"{name}: session id 0 is reserved")
        v = np.asarray(velocities, dtype=float)
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            return self._reject(
                Status.REJECTED_NOT_FINITE,
                f"{name} asks {JOINT_NAMES[bad[0]]} for {v[bad[0]]}")
        if self._fault_latched:
            self._num_rejected += 1  # The fault's own code stays shown.
            return Status.REJECTED_DRIVER_FAULT
        if self._stop_reason is not None:
            return self._reject(Status.REJECTED_SHUTTING_DOWN,
                                f"{name}: driver is stopping "
                                f"({self._stop_reason})")
        now = self._clock()
        if session != self._session_id:
            if self._session_id != 0 and not (
                    self._is_stale(now) and self._state == Status.IDLE):
                return self._reject(
                    Status.REJECTED_FOREIGN_SESSION,
                    f"{name} refused: session {self._session_id} is active")
            fastest = np.argmax(np.abs(v))
            if abs(v[fastest]) >= ZERO_START_SPEED:
                return self._reject(
                    Status.REJECTED_NONZERO_START,
                    f"{name} refused: a session must begin with zero "
                    f"velocity (start-up guard against a commander left "
                    f"running), it asks {JOINT_NAMES[fastest]} for "
                    f"{v[fastest]:.6g} rad/s")
            self._session_id = session
        elif seq <= self._last_seq:
            return self._reject(
                Status.REJECTED_SEQ_NOT_INCREASING,
                f"{name} refused: seq not after {self._last_seq}")
        self._last_seq = seq
        self._last_accept_time = now
        self._requested = v
        self._num_accepted += 1
        return Status.FAULT_NONE

    def tick(self) -> lcmt_pa10_status:
        """Reads the arm, limits and sends the velocity, and returns the
        status of this tick."""
        now = self._clock()
        self._read_backend()
        fresh = (not self._fault_latched and self._stop_reason is None
                 and not self._is_stale(now))
        if self._fault_latched:
            self._commanded = np.zeros(NUM_JOINTS)
            self._limit_flags = 0
        else:
            target = self._requested if fresh else np.zeros(NUM_JOINTS)
            self._commanded, self._limit_flags = self._limited(target)
        try:
            self._backend.write_velocities(self._commanded)
        except Exception as e:  # Whatever the arm raises, it is a fault.
            self._latch_fault(f"backend write failed: {e}")
            self._commanded = np.zeros(NUM_JOINTS)
        self._state = self._next_state(fresh)
        if (not self._fault_latched and self._rejection_time is not None
                and now - self._rejection_time > self._timeout):
            self._fault_code, self._message = Status.FAULT_NONE, ""
            self._rejection_time = None
        return self._status(now)

    def _is_stale(self, now):
        return (self._last_accept_time is None
                or now - self._last_accept_time > self._timeout)

    def _read_backend(self):
        try:
            reading = self._backend.read()
        except Exception as e:  # Whatever the arm raises, it is a fault.
            self._latch_fault(f"backend read failed: {e}")
            return
        q = np.asarray(reading.positions, dtype=float).reshape(-1)
        v = np.asarray(reading.velocities, dtype=float).reshape(-1)
        if q.size != NUM_JOINTS or v.size != NUM_JOINTS or \
                not (np.isfinite(q).all() and np.isfinite(v).all()):
            self._latch_fault(f"backend read gave positions {q}, "
                              f"velocities {v}")
            return
        self._positions, self._velocities = q, v
        if reading.fault:
            self._latch_fault(reading.fault)

    def _limited(self, target):
        """``target`` within the speed, acceleration and position limits,
        and the limit_flags that say which limits acted."""
        speed_limited = np.abs(target) > self._v_max
        if speed_limited.any():
            target = target * np.min(self._v_max[speed_limited]
                                     / np.abs(target[speed_limited]))
        step = self._a_max * self._period
        v = np.minimum(np.maximum(target, self._commanded - step),
                       self._commanded + step)
        acceleration_limited = v != target
        # Brake on where the lagging servo would come to rest. Less than a
        # nanoradian of room counts as none, so that rounding noise in
        # q + τ v cannot keep a joint braked at its limit creeping.
        q_rest = self._positions + self._tau * self._velocities
        room_up, room_down = self._q_brake - q_rest, self._q_brake + q_rest
        room_up[room_up < _ROOM_RESOLUTION] = 0.0
        room_down[room_down < _ROOM_RESOLUTION] = 0.0
        braked = np.minimum(
            np.maximum(v, -stopping_speed(room_down, self._a_max,
                                          self._period)),
            stopping_speed(room_up, self._a_max, self._period))
        position_limited = braked != v
        flags = (_limit_bits(speed_limited, Status.LIMIT_SPEED_SHIFT)
                 | _limit_bits(acceleration_limited,
                               Status.LIMIT_ACCELERATION_SHIFT)
                 | _limit_bits(position_limited, Status.LIMIT_POSITION_SHIFT))
        return braked, flags

    def _next_state(self, fresh):
        if self._fault_latched:
            return Status.FAULT
        if fresh:
            return Status.RUNNING
        at_rest = (not self._commanded.any()
                   and np.all(np.abs(self._velocities) < STOPPED_SPEED))
        if not at_rest:
            return Status.STOPPING
        return Status.IDLE if self._session_id else Status.WAITING

    def _reject(self, code, message):
        self._num_rejected += 1
        self._fault_code, self._message = code, message
        self._rejection_time = self._clock()
        return code

    def _latch_fault(self, message):
        if not self._fault_latched:
            self._fault_latched = True
            self._fault_code, self._message = Status.FAULT_BACKEND, message
            self._rejection_time = None
        try:
            self._backend.write_velocities(np.zeros(NUM_JOINTS))
        except Exception:  # Best effort: the arm is already in fault.
            pass

    def _status(self, now):
        status = lcmt_pa10_status()
        status.utime = int(now * 1e6)
        status.seq = self._tick_seq
        self._tick_seq += 1
        status.session_id = self._session_id
        status.num_joints = NUM_JOINTS
        status.joint_position_measured = self._positions.tolist()
        status.joint_velocity_estimated = self._velocities.tolist()
        status.joint_velocity_requested = self._requested.tolist()
        status.joint_velocity_commanded = self._commanded.tolist()
        status.state = self._state
        status.fault_code = self._fault_code
        status.limit_flags = self._limit_flags
        status.last_command_seq = (-1 if self._last_seq is None
                                   else self._last_seq)
        status.command_age_us = (
            -1 if self._last_accept_time is None
            else int((now - self._last_accept_time) * 1e6))
        status.velocity_limit = self._v_max.tolist()
        status.acceleration_limit = self._a_max.tolist()
        status.late_ticks = 0
        status.num_commands_accepted = self._num_accepted
        status.num_commands_rejected = self._num_rejected
        status.message = self._message
        return status


class LcmDriverLoop:
    """A ``DriverCore`` on LCM: ``PA10_COMMAND`` in, ``PA10_STATUS`` out.

    ``step()`` is one tick: it drains every command waiting on the LCM
    instance without blocking, ticks the core and publishes its status.
    ``run()`` steps at the core's rate by a monotonic clock, sleeping to
    each deadline, until the core has finished stopping; a tick that starts
    more than half a period after its deadline counts as late (reported in
    every status as ``late_ticks``), and after one a full period late the
    schedule restarts from now rather than bursting to catch up.

    Args:
        core: the driver's safety logic.
        lcm_instance: an ``lcm.LCM`` (``memq://`` in tests).
        max_messages_per_tick: how many queued messages one tick handles at
            most, so a flood cannot stall the loop.
    """

    def __init__(self, core: DriverCore, lcm_instance, *,
                 max_messages_per_tick=100):
        self._core = core
        self._lcm = lcm_instance
        self._max_messages = int(max_messages_per_tick)
        self._subscription = lcm_instance.subscribe(
            COMMAND_CHANNEL, lambda channel, data: core.receive(data))
        self.ticks = 0
        self.late_ticks = 0
        self.worst_lateness = 0.0

    def step(self) -> lcmt_pa10_status:
        """Handles the waiting commands, ticks, publishes the status."""
        for _ in range(self._max_messages):
            if self._lcm.handle_timeout(0) <= 0:
                break
        status = self._core.tick()
        status.late_ticks = self.late_ticks
        self._lcm.publish(STATUS_CHANNEL, status.encode())
        self.ticks += 1
        return status

    def run(self, *, duration=None, clock=time.monotonic,
            sleep=time.sleep) -> lcmt_pa10_status:
        """Ticks until the core has finished a requested stop (after
        ``duration`` seconds, if given, it requests one itself) and returns
        the last status published, the arm at rest."""
        period = self._core.period
        start = deadline = clock()
        while True:
            now = clock()
            lateness = now - deadline
            self.worst_lateness = max(self.worst_lateness, lateness)
            if lateness > 0.5 * period:
                self.late_ticks += 1
            if lateness > period:
                deadline = now
            if duration is not None and now - start >= duration:
                self._core.request_stop(f"duration {duration} s elapsed")
            status = self.step()
            if self._core.finished:
                return status
            deadline += period
            delay = deadline - clock()
            if delay > 0:
                sleep(delay)

    def close(self) -> None:
        """Unsubscribes from the command channel."""
        self._lcm.unsubscribe(self._subscription)
