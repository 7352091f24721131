#!/usr/bin/env python3
"""Where a step spends its time, callback by callback.

Wraps every Python callback of the systems (output calculations, cache
entries, discrete updates; the LCM messages' Python serializer and
``copy.deepcopy``, which Drake calls to copy a Python value held in a
Context) in a timer before the diagram is built, runs it, and prints each
callback's own time per step (the time of callbacks it evaluates in turn
taken out), how often it runs per step, and what is left: the Simulator and
Drake's framework in C++. A callback's own time includes Drake's work to
reach the callbacks it evaluates (the dispatch, not their bodies); the
timers add about 0.2 µs per callback.

Figures (``--figure``):

* kinematic: the kinematic figure of step_cost.py, 1 ms steps;
* hardware-tour, hardware-force: the real-arm path (pa10vel) on in-memory
  LCM (memq://), with the driver's core and its emulator ticking in the
  same diagram every 1 ms, as `pa10drake driver --emulate` does in its own
  process: the default tour, or press and slide
  (diagrams/hardware_press.yaml) with the emulated wrist sensor publishing
  lcmt_force_torque every 1 ms. The driver's and the sensor's callbacks
  are timed apart ("outside hw") and are not part of the step's cost.
  Per 1 ms of diagram time (``--steps`` of them, after ``--warm-up`` ms):
  the Simulator's steps (its periodic events and the steps the LCM
  messages add) and each callback's time.
"""

import argparse
import collections
import copy
import importlib
import inspect
import pkgutil
import platform
import sys
import time
from importlib import metadata
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from step_cost import make_figure, per_step_us  # noqa: E402

from drake import lcmt_force_torque  # noqa: E402
from pydrake.common.value import AbstractValue  # noqa: E402
from pydrake.lcm import DrakeLcm  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402
from pydrake.systems.framework import DiagramBuilder, LeafSystem  # noqa: E402
from pydrake.systems import lcm as systems_lcm  # noqa: E402

import pa10drake.systems  # noqa: E402
from pa10drake.driver.driver import (  # noqa: E402
    COMMAND_CHANNEL, STATUS_CHANNEL, DriverCore)
from pa10drake.driver.emulator import EmulatedPa10  # noqa: E402
from pa10drake.force.emulated_sensor import EmulatedFtSensor  # noqa: E402
from pa10drake.lcmtypes import lcmt_pa10_command  # noqa: E402
from pa10drake.scenario import HardwareArm, LoadScenario, Waypoints  # noqa: E402
from pa10drake.station import MakeRmrcDiagram  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PRESS = ROOT / "diagrams" / "hardware_press.yaml"
OUTSIDE = "outside hw: "  # the key prefix of the driver's and sensor's

own_seconds = collections.Counter()
calls = collections.Counter()
_nested = []  # per active callback: the time of the callbacks inside it


def timed(function, key):
    def wrapper(*args, **kwargs):
        _nested.append(0.0)
        start = time.thread_time()
        try:
            return function(*args, **kwargs)
        finally:
            elapsed = time.thread_time() - start
            own_seconds[key] += elapsed - _nested.pop()
            calls[key] += 1
            if _nested:
                _nested[-1] += elapsed
    return wrapper


def system_classes():
    """Every LeafSystem class of pa10drake.systems."""
    for info in pkgutil.iter_modules(pa10drake.systems.__path__):
        module = importlib.import_module(f"pa10drake.systems.{info.name}")
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if issubclass(cls, LeafSystem) and cls.__module__ == \
                    module.__name__:
                yield cls


def instrument(classes, prefix=""):
    """Times every private method (callbacks and the helpers they call,
    each its own time) of ``classes``."""
    for cls in classes:
        for name, member in list(vars(cls).items()):
            if inspect.isfunction(member) and name.startswith("_") and \
                    not name.startswith("__"):
                setattr(cls, name, timed(member,
                                         f"{prefix}{cls.__name__}.{name}"))


def instrument_framework():
    """The LCM messages' Python serializers and copy.deepcopy (a Python
    value in a Context, an output port or an update is copied with it)."""
    for serializer in systems_lcm.SerializerInterface.__subclasses__():
        prefix = OUTSIDE if serializer is DriverCommandSerializer else ""
        for name in ("Deserialize", "Serialize"):
            setattr(serializer, name, timed(
                getattr(serializer, name),
                f"{prefix}{serializer.__name__}.{name}"))
    copy.deepcopy = timed(copy.deepcopy, "copy.deepcopy")


class _SharedCommand(lcmt_pa10_command):
    __slots__ = ()

    def __deepcopy__(self, memo):
        return self


class DriverCommandSerializer(systems_lcm.SerializerInterface):
    """The emulated driver's commands, decoded once and copied by sharing
    (the real driver decodes bytes; copy.deepcopy here would be counted
    as the diagram's)."""

    def __init__(self):
        systems_lcm.SerializerInterface.__init__(self)

    def CreateDefaultValue(self):
        return AbstractValue.Make(_SharedCommand())

    def Deserialize(self, buffer, abstract_value):
        command = lcmt_pa10_command.decode(buffer)
        command.__class__ = _SharedCommand
        abstract_value.set_value(command)

    def Serialize(self, abstract_value):
        return abstract_value.get_value().encode()


class EmulatedDriver(LeafSystem):
    """`pa10drake driver --emulate` ticking every ``period`` of diagram
    time: the latest command (each new one submitted once), the status
    published on ``lcm``."""

    def __init__(self, lcm, initial_positions, period=1e-3):
        super().__init__()
        self._lcm = lcm
        self._now = 0.0
        clock = lambda: self._now  # noqa: E731 (the diagram's time)
        self._core = DriverCore(EmulatedPa10(initial_positions, clock=clock),
                                period=period, clock=clock)
        self._command = self.DeclareAbstractInputPort(
            "command", AbstractValue.Make(lcmt_pa10_command()))
        self._last = None
        self.positions = np.asarray(initial_positions, dtype=float)
        self.velocities = np.zeros(7)
        self._publish_status()
        self.DeclarePeriodicPublishEvent(period, 0.0, self._tick)

    def _publish_status(self):
        status = self._core.tick()
        self.positions = np.asarray(status.joint_position_measured)
        self.velocities = np.asarray(status.joint_velocity_estimated)
        self._lcm.Publish(STATUS_CHANNEL, status.encode(), self._now)

    def _tick(self, context):
        self._now = context.get_time()
        command = self._command.Eval(context)
        identity = (command.session_id, command.seq)
        if identity != self._last:
            self._last = identity
            self._core.submit(command)
        self._publish_status()


class EmulatedSensor(LeafSystem):
    """`pa10drake ft-sensor` every ``period``: the reading at the driver's
    angles, on ``channel``."""

    def __init__(self, lcm, scenario, driver, period=1e-3):
        super().__init__()
        self._lcm = lcm
        self._sensor = EmulatedFtSensor(scenario)
        self._driver = driver
        self._stamp = 0
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)

    def _publish(self, context):
        message = lcmt_force_torque()
        self._stamp += 1
        message.timestamp = self._stamp
        (message.fx, message.fy, message.fz, message.tx, message.ty,
         message.tz) = self._sensor.reading(
            self._driver.positions, self._driver.velocities).tolist()
        self._lcm.Publish(self._sensor.channel, message.encode(),
                          context.get_time())


def hardware_scenario(case):
    if case == "hardware-force":
        return LoadScenario(PRESS)
    scenario = LoadScenario()
    scenario.arm = HardwareArm()
    scenario.target = Waypoints(poses=scenario.target.poses, loop=True)
    scenario.meshcat = False
    return scenario


def make_hardware(case, log=False):
    """The scenario's hardware diagram (with its loggers: `pa10drake hw
    --log`) beside the emulated driver (and sensor) on one memq:// LCM;
    returns a Simulator."""
    scenario = hardware_scenario(case)
    lcm = DrakeLcm("memq://")
    builder = DiagramBuilder()
    builder.AddSystem(MakeRmrcDiagram(scenario, lcm=lcm, log=log))
    # After pa10vel subscribed: memq:// delivers only to subscribers.
    subscriber = builder.AddNamedSystem(
        "command_subscriber", systems_lcm.LcmSubscriberSystem(
            COMMAND_CHANNEL, DriverCommandSerializer(), lcm))
    driver = builder.AddSystem(EmulatedDriver(
        lcm, scenario.initial_positions()))
    builder.Connect(subscriber.get_output_port(),
                    driver.GetInputPort("command"))
    if case == "hardware-force":
        builder.AddSystem(EmulatedSensor(lcm, scenario, driver))
    return Simulator(builder.Build())


def report(steps, total_us, per="step", hw=""):
    """The table; ``hw`` names the diagram whose cost the totals are (the
    callbacks of OUTSIDE, the emulated driver's and sensor's, left out)."""
    inside = sum(seconds for key, seconds in own_seconds.items()
                 if not key.startswith(OUTSIDE)) / steps * 1e6
    outside = sum(seconds for key, seconds in own_seconds.items()
                  if key.startswith(OUTSIDE)) / steps * 1e6
    print(f"{'callback':46} {'µs/' + per:>8} {'calls/' + per:>11}")
    for key, seconds in own_seconds.most_common():
        print(f"{key:46} {seconds / steps * 1e6:8.1f} "
              f"{calls[key] / steps:11.2f}")
    print(f"{'all callbacks' + hw:46} {inside:8.1f}")
    print(f"{'framework (C++) and timers':46} "
          f"{total_us - inside - outside:8.1f}")
    print(f"{per + hw:46} {total_us - outside:8.1f}")


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--figure", default="kinematic", choices=(
        "kinematic", "hardware-tour", "hardware-force"))
    parser.add_argument("--steps", type=int, default=5000,
                        help="1 ms steps timed (default 5000)")
    parser.add_argument("--log", action="store_true",
                        help="hardware figures: with the loggers of "
                        "`pa10drake hw --log`")
    parser.add_argument("--warm-up", type=int, default=1000,
                        help="1 ms steps before (default 1000; the force "
                        "loop's tare is at 300)")
    args = parser.parse_args()
    print(f"Drake {metadata.version('drake')}, Python "
          f"{platform.python_version()}: {args.figure}"
          f"{' --log' if args.log else ''}")
    instrument(system_classes())
    if args.figure == "kinematic":
        from pa10drake.rmrc.joint_integrator import JointIntegrator
        instrument([JointIntegrator])
        figure = make_figure()
        per_step_us(figure, 500)  # warm-up
        own_seconds.clear()
        calls.clear()
        report(args.steps, per_step_us(figure, args.steps))
        return
    instrument([EmulatedDriver, EmulatedSensor], prefix=OUTSIDE)
    instrument_framework()
    simulator = make_hardware(args.figure, log=args.log)
    simulator.Initialize()
    simulator.AdvanceTo(args.warm_up * 1e-3)
    own_seconds.clear()
    calls.clear()
    steps = simulator.get_num_steps_taken()
    updates = simulator.get_num_unrestricted_updates()
    start = time.thread_time()
    simulator.AdvanceTo((args.warm_up + args.steps) * 1e-3)
    total = (time.thread_time() - start) / args.steps * 1e6
    print(f"per 1 ms: {(simulator.get_num_steps_taken() - steps) / args.steps:.2f} "
          f"simulator steps, "
          f"{(simulator.get_num_unrestricted_updates() - updates) / args.steps:.2f} "
          f"of them the LCM messages' (unrestricted updates)")
    report(args.steps, total, per="ms", hw=" (hw)")


if __name__ == "__main__":
    main()
