"""The PA10 driver core and its emulator, stepped inside a Drake diagram on
the diagram's own DrakeLcm (memq://), for in-process hardware tests. It is
the real DriverCore and EmulatedPa10, clocked by the simulation."""

import numpy as np

from pydrake.systems.framework import LeafSystem

from pa10drake.driver.driver import (
    COMMAND_CHANNEL, STATUS_CHANNEL, DriverCore)
from pa10drake.driver.emulator import EmulatedPa10


class EmulatedDriverSystem(LeafSystem):
    """Ticks a DriverCore every ``period`` of simulated time: commands from
    PA10_COMMAND on ``lcm`` in, status on PA10_STATUS out."""

    def __init__(self, lcm, initial_positions, *, period=1e-3):
        super().__init__()
        self.set_name("emulated_driver")
        self._lcm = lcm
        self._now = 0.0
        clock = lambda: self._now  # noqa: E731 (the simulation's time)
        self.arm = EmulatedPa10(np.asarray(initial_positions), clock=clock)
        self.core = DriverCore(self.arm, period=period, clock=clock)
        self.statuses = []
        lcm.Subscribe(COMMAND_CHANNEL, self.core.receive)
        # A first status before the simulation starts: pa10vel waits for it.
        self._publish(self.core.tick())
        self.DeclarePeriodicPublishEvent(period, 0.0, self._tick)

    def _publish(self, status):
        self.statuses.append(status)
        self._lcm.Publish(STATUS_CHANNEL, status.encode(), self._now)

    def _tick(self, context):
        self._now = context.get_time()
        self._publish(self.core.tick())
