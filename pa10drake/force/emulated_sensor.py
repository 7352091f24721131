"""``pa10drake ft-sensor``: the emulated wrist force/torque sensor process
of the real-arm path.

    pa10drake ft-sensor [SCENARIO.yaml] [--scenario-text YAML]
        [--lcm-url U] [--rate-hz HZ] [--stiffness N_PER_M]
        [--damping NS_PER_M] [--seed N] [--duration S] [--nan-after S]

(also ``python -m pa10drake.force.emulated_sensor``). It follows the arm through
the driver's ``lcmt_pa10_status`` on PA10_STATUS (``joint_position_measured``
and, for the damping, ``joint_velocity_estimated``) and publishes Drake's
``lcmt_force_torque`` on the scenario's ``force_sensor.lcm_channel`` at
``--rate-hz``, from the latest status; before the first status it publishes
nothing. It exits 0 on SIGINT/SIGTERM or after ``--duration``, 1 if it could
not open LCM, 2 on a usage error (including a scenario it refuses).

The message convention. The sensor sits between the flange and the tool;
its frame S is the flange frame. Each message is the wrench the tool exerts
on the sensor, about the flange origin, expressed in the flange frame, as a
real wrist sensor reports it:

    fx fy fz (N)    = F_S = R_WS^T (F_contact_W + m g_W)
    tx ty tz (N·m)  = p_ST × R_WS^T F_contact_W + c_S × R_WS^T m g_W

plus the scenario's ``force_sensor.bias`` and Gaussian noise of standard
deviation ``noise_n`` (each force) and ``noise_nm`` (each torque). Here
g_W = [0, 0, -9.81] m/s², m is ``tool.mass_kg``, c_S is ``tool.com_mm``
(m, flange frame), p_ST the tool point (``tool.xyz_mm``, m, flange frame),
R_WS the flange's orientation in the world (from the measured angles and
``base_in_world``). It follows from the tool's static equilibrium,
F_sensor_on_tool + F_contact + m g = 0: the reading is -F_sensor_on_tool.
At rest in free space it reads the tool's weight; pressed on a table the
contact force on the tool points up, away from the table.

F_contact_W is the force on the tool from every obstacle with ``touch:
true`` that is a Box: its contact plane is the box's top face (+z of the
box's own frame). With the tool point a depth δ > 0 below that face, within
its x/y extent and not beyond the box's bottom face, the force is
max(0, stiffness·δ + damping·dδ/dt) along the face's outward normal: it
pushes, never pulls. Other obstacles are not touched.

``timestamp`` is in ms since the sensor started (``main`` was entered; a
monotonic clock), at least 1, and one more than the previous message's when
two fall in the same millisecond: strictly increasing (hence ``--rate-hz``
at most 1000). From ``--nan-after`` seconds by the same clock every message
carries NaN in ``fx``, to exercise a receiver's handling of a broken
reading.
"""

import argparse
import dataclasses
import select
import signal
import struct
import sys
import time

import lcm
import numpy as np
from drake import lcmt_force_torque
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from pa10drake.driver.driver import STATUS_CHANNEL
from pa10drake.lcmtypes import lcmt_pa10_status
from pa10drake.pa10 import AddPa10, FLANGE_FRAME_NAME, NUM_JOINTS
from pa10drake.scenario import (
    DEFAULT_LCM_URL, Box, ForceSensor, HardwareArm, LoadScenario)
from pa10drake.force.wrench_sensor import cross

GRAVITY = 9.81  # m/s², along world -z
DEFAULT_RATE_HZ = 1000.0
MAX_RATE_HZ = 1000.0  # timestamps are whole milliseconds
DEFAULT_STIFFNESS = 20000.0  # N/m
_PROG = "pa10drake ft-sensor"
# How long a wait between ticks blocks at most, so that a stop requested by
# a signal is seen promptly even at a low rate.
_MAX_BLOCKING_WAIT = 0.05


def _checked_vector(values, size, name) -> np.ndarray:
    """``values`` as ``size`` finite numbers, or ValueError naming the
    scenario's field ``name``."""
    vector = np.asarray(values, dtype=float).reshape(-1)
    if vector.shape != (size,) or not np.all(np.isfinite(vector)):
        raise ValueError(f"scenario: {name} must be {size} finite numbers, "
                         f"got {values}")
    return vector


@dataclasses.dataclass(frozen=True)
class ContactPlane:
    """The top face of a touchable box: its frame P in the world (origin at
    the face's centre, z the outward normal), the face's half extents along
    P's x and y (m), and the box's thickness (m)."""
    name: str
    X_WP: RigidTransform
    half_extents: np.ndarray
    thickness: float

    def __post_init__(self):
        # The pose as numpy arrays: depth() runs at every reading, and
        # pydrake's RigidTransform products cost tens of µs each.
        object.__setattr__(self, "_R_WP", self.X_WP.rotation().matrix())
        object.__setattr__(self, "_p_WP", self.X_WP.translation().copy())

    @property
    def height(self) -> float:
        """The face centre's height in the world (m)."""
        return float(self._p_WP[2])

    @property
    def normal_W(self) -> np.ndarray:
        return self._R_WP[:, 2].copy()

    def depth(self, p_WT) -> float:
        """How far (m) the point ``p_WT`` is below the face, inside the box;
        0 when it is above the face, beside it or past the bottom face."""
        p_PT = (np.asarray(p_WT, dtype=float) - self._p_WP) @ self._R_WP
        depth = -p_PT[2]
        if (0.0 < depth <= self.thickness
                and abs(p_PT[0]) <= self.half_extents[0]
                and abs(p_PT[1]) <= self.half_extents[1]):
            return float(depth)
        return 0.0


def ContactPlanes(obstacles) -> list[ContactPlane]:
    """The contact planes of the scenario's ``obstacles``: the top face of
    each touchable Box."""
    planes = []
    for index, obstacle in enumerate(obstacles):
        if not (obstacle.touch and isinstance(obstacle.shape, Box)):
            continue
        field_name = f"obstacles[{index}] ({obstacle.name})"
        size = _checked_vector(obstacle.shape.size_mm, 3,
                               f"{field_name}.shape.size_mm") / 1000.0
        if not np.all(size > 0):
            raise ValueError(f"scenario: {field_name}.shape.size_mm must be "
                             f"> 0, got {obstacle.shape.size_mm}")
        try:
            X_WO = obstacle.pose.transform()
        except ValueError as e:
            raise ValueError(f"scenario: {field_name}.pose: {e}") from None
        X_OP = RigidTransform([0.0, 0.0, size[2] / 2])
        planes.append(ContactPlane(name=obstacle.name, X_WP=X_WO @ X_OP,
                                   half_extents=size[:2] / 2,
                                   thickness=float(size[2])))
    return planes


class EmulatedFtSensor:
    """The reading of the emulated wrist sensor for given joint angles (the
    model, without LCM; the convention is the module's).

    Args:
        scenario: a Scenario; its ``base_in_world``, ``tool``,
            ``obstacles`` and ``force_sensor`` (None: ForceSensor()).
        stiffness: of the contact (N/m), > 0.
        damping: of the contact (N·s/m), >= 0.
        seed: of the noise's numpy Generator.

    Raises ValueError naming the scenario's field or the argument it
    refuses.
    """

    def __init__(self, scenario, *, stiffness=DEFAULT_STIFFNESS, damping=0.0,
                 seed=0):
        if not (np.isfinite(stiffness) and stiffness > 0):
            raise ValueError(f"stiffness must be > 0, got {stiffness}")
        if not (np.isfinite(damping) and damping >= 0):
            raise ValueError(f"damping must be >= 0, got {damping}")
        sensor = scenario.force_sensor or ForceSensor()
        self.bias = _checked_vector(sensor.bias, 6, "force_sensor.bias")
        for name in ("noise_n", "noise_nm"):
            value = getattr(sensor, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"scenario: force_sensor.{name} must be "
                                 f">= 0, got {value}")
        self.channel = sensor.lcm_channel
        self._noise_scale = np.array([sensor.noise_n] * 3
                                     + [sensor.noise_nm] * 3)
        tool = scenario.tool
        if not (np.isfinite(tool.mass_kg) and tool.mass_kg >= 0):
            raise ValueError(f"scenario: tool.mass_kg must be >= 0, got "
                             f"{tool.mass_kg}")
        self._weight_W = np.array([0.0, 0.0, -GRAVITY * tool.mass_kg])
        self._p_SC = _checked_vector(tool.com_mm, 3, "tool.com_mm") / 1000.0
        try:
            X_WB = scenario.base_in_world.transform()
        except ValueError as e:
            raise ValueError(f"scenario: base_in_world: {e}") from None
        try:
            # The tool point in the sensor (flange) frame, m.
            self._p_ST = tool.transform().translation().copy()
        except ValueError as e:
            raise ValueError(f"scenario: tool: {e}") from None
        self.contact_planes = ContactPlanes(scenario.obstacles)
        self._stiffness = float(stiffness)
        self._damping = float(damping)
        self._rng = np.random.default_rng(seed)
        # The bare arm, one plant context reused: kinematics only (the
        # tool's load is computed here, not by the plant).
        self._plant = MultibodyPlant(time_step=0.0)
        AddPa10(self._plant, X_WB=X_WB)
        self._plant.Finalize()
        self._plant_context = self._plant.CreateDefaultContext()
        self._flange = self._plant.GetFrameByName(FLANGE_FRAME_NAME)

    def wrench(self, q, v=None) -> np.ndarray:
        """The noiseless reading [fx fy fz, tx ty tz] (bias included) at
        joint angles ``q`` (rad); ``v`` (rad/s, None: at rest) gives the
        contact's damping its rate of penetration."""
        plant, context = self._plant, self._plant_context
        plant.SetPositions(context, np.asarray(q, dtype=float))
        X_WS = self._flange.CalcPoseInWorld(context).GetAsMatrix34()
        R_WS = X_WS[:, :3]
        p_WT = R_WS @ self._p_ST + X_WS[:, 3]
        F_contact_W = np.zeros(3)
        for plane in self.contact_planes:
            depth = plane.depth(p_WT)
            if depth <= 0.0:
                continue
            magnitude = self._stiffness * depth
            if self._damping > 0.0 and v is not None:
                magnitude += self._damping * self._penetration_rate(plane, v)
            F_contact_W += max(magnitude, 0.0) * plane.normal_W
        # Row vector times R_WS: R_WS^T times the vector, from W to S.
        F_contact_S = F_contact_W @ R_WS
        weight_S = self._weight_W @ R_WS
        force = F_contact_S + weight_S
        torque = cross(self._p_ST, F_contact_S) + cross(self._p_SC, weight_S)
        return np.concatenate([force, torque]) + self.bias

    def reading(self, q, v=None) -> np.ndarray:
        """``wrench(q, v)`` plus the sensor's noise."""
        return (self.wrench(q, v)
                + self._noise_scale * self._rng.standard_normal(6))

    def _penetration_rate(self, plane, v):
        # dδ/dt = -n · v_WT, the tool point's velocity from the Jacobian
        # (the context already holds q).
        plant, context = self._plant, self._plant_context
        J_WT = plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kV, self._flange,
            self._p_ST, plant.world_frame(),
            plant.world_frame())
        return -float(plane.normal_W @ (J_WT @ np.asarray(v, dtype=float)))


class LcmFtSensorLoop:
    """An ``EmulatedFtSensor`` on LCM: PA10_STATUS in, ``lcmt_force_torque``
    on the sensor's channel out.

    ``run()`` publishes at ``rate_hz`` by a monotonic clock, handling
    statuses as they arrive between ticks; a tick more than a period late
    restarts the schedule from now rather than bursting to catch up.
    Statuses that do not decode, or whose angles are not 7 finite numbers,
    are counted and otherwise ignored.

    Args:
        sensor: the emulated sensor.
        lcm_instance: an ``lcm.LCM``.
        rate_hz: messages per second, in (0, MAX_RATE_HZ].
        nan_after: seconds after ``start`` from which ``fx`` is NaN (None:
            never).
        start: the process's start by ``clock`` (timestamps count from it).
        clock: the time source (s).
    """

    def __init__(self, sensor: EmulatedFtSensor, lcm_instance, *,
                 rate_hz=DEFAULT_RATE_HZ, nan_after=None, start=None,
                 clock=time.monotonic):
        if not (np.isfinite(rate_hz) and 0 < rate_hz <= MAX_RATE_HZ):
            raise ValueError(f"rate must be in (0, {MAX_RATE_HZ:g}] Hz, got "
                             f"{rate_hz}")
        self._sensor = sensor
        self._lcm = lcm_instance
        self._period = 1.0 / rate_hz
        self._nan_after = nan_after
        self._clock = clock
        self._start = clock() if start is None else start
        self._q = None
        self._v = None
        self._last_timestamp = 0
        self._stop_reason = None
        self.published = 0
        self.statuses = 0
        self.bad_statuses = 0
        self._subscription = lcm_instance.subscribe(STATUS_CHANNEL,
                                                    self._on_status)

    @property
    def stop_reason(self) -> str | None:
        return self._stop_reason

    def request_stop(self, reason: str) -> None:
        """Ends ``run()`` at its next tick. Safe to call from a signal
        handler."""
        if self._stop_reason is None:
            self._stop_reason = reason

    def run(self, *, duration=None) -> None:
        """Publishes until a stop is requested (after ``duration`` seconds
        from the start, if given, it requests one itself)."""
        deadline = self._clock()
        while True:
            self._handle_statuses_until(deadline)
            now = self._clock()
            if duration is not None and now - self._start >= duration:
                self.request_stop(f"duration {duration:g} s elapsed")
            if self._stop_reason is not None:
                return
            if now - deadline > self._period:
                deadline = now
            if self._q is not None:
                self._publish(now)
            deadline += self._period

    def close(self) -> None:
        """Unsubscribes from the status channel."""
        self._lcm.unsubscribe(self._subscription)

    def _handle_statuses_until(self, deadline):
        while self._stop_reason is None:
            delay = deadline - self._clock()
            if delay <= 0:
                return
            ready, _, _ = select.select([self._lcm.fileno()], [], [],
                                        min(delay, _MAX_BLOCKING_WAIT))
            if ready:
                self._lcm.handle_timeout(0)

    def _on_status(self, channel, data):
        try:
            status = lcmt_pa10_status.decode(data)
        except (ValueError, struct.error):
            self.bad_statuses += 1
            return
        q = np.asarray(status.joint_position_measured, dtype=float)
        v = np.asarray(status.joint_velocity_estimated, dtype=float)
        if q.shape != (NUM_JOINTS,) or not np.all(np.isfinite(q)):
            self.bad_statuses += 1
            return
        if self.statuses == 0:
            print(f"{_PROG}: first status; publishing on "
                  f"{self._sensor.channel}", flush=True)
        self.statuses += 1
        self._q = q
        self._v = (v if v.shape == (NUM_JOINTS,) and np.all(np.isfinite(v))
                   else None)

    def _publish(self, now):
        elapsed = now - self._start
        message = lcmt_force_torque()
        message.timestamp = max(self._last_timestamp + 1,
                                int(elapsed * 1e3))
        self._last_timestamp = message.timestamp
        wrench = self._sensor.reading(self._q, self._v)
        if self._nan_after is not None and elapsed >= self._nan_after:
            wrench[0] = np.nan
        (message.fx, message.fy, message.fz,
         message.tx, message.ty, message.tz) = wrench.tolist()
        self._lcm.publish(self._sensor.channel, message.encode())
        self.published += 1


def _parser(prog):
    parser = argparse.ArgumentParser(
        prog=prog,
        description="The emulated wrist force/torque sensor of the real-arm "
        f"path: follows the arm on {STATUS_CHANNEL} and publishes "
        "lcmt_force_torque (the wrench the tool exerts on the sensor, about "
        "the flange origin, in the flange frame: the tool's weight, contact "
        "with the scenario's touchable boxes, bias and noise) on the "
        "scenario's force_sensor.lcm_channel.")
    parser.add_argument(
        "scenario", nargs="?", default=None, metavar="SCENARIO.yaml",
        help="the scenario (default: the built-in one)")
    parser.add_argument(
        "--scenario-text", default=None, metavar="YAML",
        help="YAML merged over the scenario")
    parser.add_argument(
        "--lcm-url", default=None,
        help="LCM provider URL (default: the scenario's HardwareArm "
        f"lcm.lcm_url, else {DEFAULT_LCM_URL})")
    parser.add_argument(
        "--rate-hz", type=float, default=DEFAULT_RATE_HZ, metavar="HZ",
        help=f"messages per second, at most {MAX_RATE_HZ:g} (default "
        f"{DEFAULT_RATE_HZ:g})")
    parser.add_argument(
        "--stiffness", type=float, default=DEFAULT_STIFFNESS,
        metavar="N_PER_M",
        help=f"contact stiffness (default {DEFAULT_STIFFNESS:g})")
    parser.add_argument(
        "--damping", type=float, default=0.0, metavar="NS_PER_M",
        help="contact damping on the rate of penetration (default 0)")
    parser.add_argument(
        "--seed", type=int, default=0,
        help="seed of the noise (default 0)")
    parser.add_argument(
        "--duration", type=float, default=None, metavar="S",
        help="exit after this many seconds (default: run until "
        "SIGINT/SIGTERM)")
    parser.add_argument(
        "--nan-after", type=float, default=None, metavar="S",
        help="from this many seconds after the start, send NaN in fx (to "
        "test receivers; default: never)")
    return parser


def _describe_planes(planes, obstacles):
    described = [f"{plane.name} top at z {plane.height * 1e3:.1f} mm"
                 for plane in planes]
    described += [f"{o.name} ignored (only boxes are touched)"
                  for o in obstacles
                  if o.touch and not isinstance(o.shape, Box)]
    return "; ".join(described) if described else "none"


def main(argv=None, prog=_PROG) -> int:
    """Runs the sensor process; returns the process exit code."""
    start = time.monotonic()
    parser = _parser(prog)
    args = parser.parse_args(argv)
    if args.duration is not None and not args.duration >= 0:
        parser.error(f"--duration must be >= 0, got {args.duration}")
    if args.nan_after is not None and not args.nan_after >= 0:
        parser.error(f"--nan-after must be >= 0, got {args.nan_after}")
    if not 0 < args.rate_hz <= MAX_RATE_HZ:
        parser.error(f"--rate-hz must be in (0, {MAX_RATE_HZ:g}], got "
                     f"{args.rate_hz}")
    try:
        scenario = LoadScenario(args.scenario, text=args.scenario_text)
        sensor = EmulatedFtSensor(scenario, stiffness=args.stiffness,
                                  damping=args.damping, seed=args.seed)
    except ValueError as e:
        parser.error(str(e))
    url = args.lcm_url
    if url is None:
        url = (scenario.arm.lcm.lcm_url
               if isinstance(scenario.arm, HardwareArm) else DEFAULT_LCM_URL)
    try:
        lc = lcm.LCM(url)
    except RuntimeError as e:
        print(f"{prog}: cannot open LCM {url}: {e}", file=sys.stderr)
        return 1
    loop = LcmFtSensorLoop(sensor, lc, rate_hz=args.rate_hz,
                           nan_after=args.nan_after, start=start)

    def stop(signum, frame):
        loop.request_stop(signal.Signals(signum).name)

    previous = {s: signal.signal(s, stop)
                for s in (signal.SIGINT, signal.SIGTERM)}
    print(f"{prog}: emulated wrist sensor on {url}, {sensor.channel} at "
          f"{args.rate_hz:g} Hz, stiffness {args.stiffness:g} N/m, damping "
          f"{args.damping:g} N·s/m; contact planes: "
          f"{_describe_planes(sensor.contact_planes, scenario.obstacles)}",
          flush=True)
    print(f"{prog}: waiting for the first {STATUS_CHANNEL}", flush=True)
    try:
        loop.run(duration=args.duration)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        loop.close()
    print(f"{prog}: stopped ({loop.stop_reason}): {loop.published} messages "
          f"published, {loop.statuses} statuses, {loop.bad_statuses} "
          f"refused", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
