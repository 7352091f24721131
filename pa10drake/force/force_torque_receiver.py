"""ft_receiver: the wrist sensor's readings from LCM (the real arm)."""

import numpy as np

from drake import lcmt_force_torque
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

# The discrete state: the newest message's timestamp, the context time it
# was first seen (-inf: none yet).
_STAMP, _SEEN_AT = 0, 1


class ForceTorqueReceiver(LeafSystem):
    """Reads Drake's ``lcmt_force_torque`` from an LcmSubscriberSystem.

    .. pydrake_system::

        name: ft_receiver
        input_ports:
        - lcmt_force_torque
        output_ports:
        - wrench
        - sample_time

    ``wrench`` (6) = [fx fy fz (N), tx ty tz (N·m)] of the latest message
    (the sensor's convention: the wrench the tool exerts on the sensor, in
    the sensor frame, which is the flange frame). ``sample_time`` (1, s) is
    the context time at which that message was first seen (every
    ``poll_period`` the receiver looks for a new ``timestamp``): a sensor
    that stops sending leaves it behind, and ft_cond calls the reading stale.
    Before the first message it is -inf (the subscriber's default message,
    timestamp 0, is no reading; sensors count from 1).
    """

    def __init__(self, *, poll_period=1e-3):
        super().__init__()
        self.set_name("ft_receiver")
        self._message = self.DeclareAbstractInputPort(
            "lcmt_force_torque", AbstractValue.Make(lcmt_force_torque()))
        self._state = self.DeclareDiscreteState(BasicVector([0.0, -np.inf]))
        self.DeclarePeriodicDiscreteUpdateEvent(poll_period, 0.0,
                                                self._note_message)
        self.DeclareInitializationDiscreteUpdateEvent(self._note_message)
        self.DeclareVectorOutputPort(
            "wrench", 6, self._calc_wrench, prerequisites_of_calc={
                self.input_port_ticket(self._message.get_index())})
        self.DeclareVectorOutputPort(
            "sample_time", 1, lambda context, output: output.SetAtIndex(
                0, context.get_discrete_state(self._state).GetAtIndex(
                    _SEEN_AT)),
            prerequisites_of_calc={self.discrete_state_ticket(self._state)})

    def _note_message(self, context, discrete_state):
        # The update's state starts as the context's.
        stamp = self._message.Eval(context).timestamp
        x = discrete_state.get_mutable_value(self._state)
        if stamp != x[_STAMP]:
            x[:] = (stamp, context.get_time())
        return EventStatus.Succeeded()

    def _calc_wrench(self, context, output):
        message = self._message.Eval(context)
        output.SetFromVector([message.fx, message.fy, message.fz,
                              message.tx, message.ty, message.tz])
