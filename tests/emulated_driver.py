"""The PA10 driver core and its emulator, stepped inside a Drake diagram on
the diagram's own DrakeLcm (memq://), for in-process hardware tests. It is
the real DriverCore and EmulatedPa10, clocked by the simulation.

Commands reach the driver through an LcmSubscriberSystem, never through
``DrakeLcm.Subscribe``: Drake calls a Subscribe handler from
``HandleSubscriptions`` inside ``Simulator.AdvanceTo``, which runs without
the GIL, and pydrake builds the handler's ``bytes`` before taking it (a
segmentation fault on Python 3.12+). The subscriber's Python serializer and
the systems' event callbacks take the GIL themselves."""

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.lcm import LcmSubscriberSystem

from pa10drake.driver.driver import (
    COMMAND_CHANNEL, STATUS_CHANNEL, DriverCore)
from pa10drake.driver.emulator import EmulatedPa10
from pa10drake.lcmtypes import lcmt_pa10_command
from pa10drake.station import BuildRmrcDiagram


def _identity(command):
    return (command.session_id, command.seq, command.utime)


class EmulatedDriverSystem(LeafSystem):
    """Ticks a DriverCore every ``period`` of simulated time: the latest
    command on input ``command`` in (each new one submitted once), status
    on PA10_STATUS of ``lcm`` out. ``commands`` lists what was submitted.

    .. pydrake_system::

        name: emulated_driver
        input_ports:
        - command
    """

    def __init__(self, lcm, initial_positions, *, period=1e-3):
        super().__init__()
        self.set_name("emulated_driver")
        self._lcm = lcm
        self._now = 0.0
        clock = lambda: self._now  # noqa: E731 (the simulation's time)
        self.arm = EmulatedPa10(np.asarray(initial_positions), clock=clock)
        self.core = DriverCore(self.arm, period=period, clock=clock)
        self.statuses = []
        self.commands = []
        self._command = self.DeclareAbstractInputPort(
            "command", AbstractValue.Make(lcmt_pa10_command()))
        self._last = _identity(lcmt_pa10_command())
        # A first status before the simulation starts: pa10vel waits for it.
        self._publish(self.core.tick())
        self.DeclarePeriodicPublishEvent(period, 0.0, self._tick)

    def _publish(self, status):
        self.statuses.append(status)
        self._lcm.Publish(STATUS_CHANNEL, status.encode(), self._now)

    def _tick(self, context):
        self._now = context.get_time()
        command = self._command.Eval(context)
        if _identity(command) != self._last:
            self._last = _identity(command)
            self.commands.append(command)
            self.core.submit(command)
        self._publish(self.core.tick())


def AddEmulatedDriver(builder, lcm, initial_positions, **kwargs):
    """Adds the emulated driver and its PA10_COMMAND subscriber on ``lcm``
    (polled by pa10vel's LcmInterfaceSystem); returns the driver system."""
    subscriber = builder.AddNamedSystem(
        "command_subscriber", LcmSubscriberSystem.Make(
            COMMAND_CHANNEL, lcmt_pa10_command, lcm,
            use_cpp_serializer=False))
    driver = builder.AddSystem(
        EmulatedDriverSystem(lcm, initial_positions, **kwargs))
    builder.Connect(subscriber.get_output_port(),
                    driver.GetInputPort("command"))
    return driver


def HardwareWithEmulatedDriver(scenario):
    """The scenario's hardware diagram (``BuildRmrcDiagram`` on memq://,
    with its loggers) beside an emulated driver starting at the scenario's
    angles, in one root diagram; returns (simulator, the hardware build,
    the driver)."""
    lcm = DrakeLcm("memq://")
    build = BuildRmrcDiagram(scenario, lcm=lcm, log=True)
    builder = DiagramBuilder()
    builder.AddSystem(build.diagram)
    # After pa10vel subscribed: memq:// delivers only to subscribers.
    driver = AddEmulatedDriver(builder, lcm, scenario.initial_positions())
    return Simulator(builder.Build()), build, driver
