"""Inside pa10vel: joint velocities → ``lcmt_pa10_command`` messages."""

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from pa10drake.lcmtypes import lcmt_pa10_command
from pa10drake.pa10 import NUM_JOINTS


class Pa10CommandSender(LeafSystem):
    """Builds the command an LcmPublisherSystem sends every ``period``.

    .. pydrake_system::

        name: command_sender
        input_ports:
        - vel
        - velocity_limit
        - ready
        output_ports:
        - command
        - scaled

    ``vel`` (7, rad/s) is checked against the driver's ``velocity_limit``:
    a faster vector is scaled down whole, direction kept, and ``scaled``
    reads 1. A command holding NaN or inf is sent as zero. Unless ``ready``
    (fresh status, the driver RUNNING this session), zero is sent: which is
    also how a session starts (the driver adopts it from a zero command).
    The sequence number is the publish tick, round(t / period) + 1, so it
    increases strictly with time; ``session_id`` is fixed per sender.
    """

    def __init__(self, *, session_id, period=0.005):
        super().__init__()
        self.set_name("command_sender")
        self._session_id = int(session_id)
        self._period = float(period)
        self._vel = self.DeclareVectorInputPort("vel", NUM_JOINTS)
        self._limit = self.DeclareVectorInputPort("velocity_limit",
                                                  NUM_JOINTS)
        self._ready = self.DeclareVectorInputPort("ready", 1)
        self._command = self.DeclareAbstractOutputPort(
            "command", lambda: AbstractValue.Make(lcmt_pa10_command()),
            self._calc_command)
        self._scaled = self.DeclareVectorOutputPort("scaled", 1,
                                                    self._calc_scaled)

    def session_id(self) -> int:
        return self._session_id

    def limited_velocity(self, context):
        """(the velocity to send, whether it was scaled into the limits)."""
        if self._ready.Eval(context)[0] < 0.5:
            return np.zeros(NUM_JOINTS), False
        v = self._vel.Eval(context)
        if not np.isfinite(v).all():
            return np.zeros(NUM_JOINTS), False
        limit = self._limit.Eval(context)
        ratio = (np.abs(v) / limit).max()
        if ratio > 1.0:
            return v / ratio, True
        return v.copy(), False

    def _calc_command(self, context, abstract_value):
        velocity, _ = self.limited_velocity(context)
        command = lcmt_pa10_command()
        command.utime = int(context.get_time() * 1e6)
        command.seq = int(round(context.get_time() / self._period)) + 1
        command.session_id = self._session_id
        command.num_joints = NUM_JOINTS
        command.joint_velocity = velocity.tolist()
        abstract_value.set_value(command)

    def _calc_scaled(self, context, output):
        output.SetAtIndex(0, 1.0 if self.limited_velocity(context)[1] else 0.0)
