"""Inside pa10vel: the driver's status → joint angles, limits, readiness."""

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from pa10drake.lcmtypes import lcmt_pa10_status
from pa10drake.pa10 import NUM_JOINTS

_SEQ = 0          # seq of the newest status seen
_SEEN_AT = 1      # context time it was first seen
_HAVE = 2         # 1 once a status has been seen


class Pa10StatusReceiver(LeafSystem):
    """Reads ``lcmt_pa10_status`` messages from an LcmSubscriberSystem.

    .. pydrake_system::

        name: status_receiver
        input_ports:
        - status
        output_ports:
        - th
        - velocity_limit
        - ready
        - driver_state

    ``th`` (7, rad) are the measured angles of the latest status (the
    subscriber latches it). ``velocity_limit`` (7, rad/s) is what the driver
    reports it enforces. ``ready`` is 1 only while the status is fresh (a new
    one seen within ``stale_after`` seconds, checked every ``poll_period``)
    and the driver is RUNNING the session ``session_id``; the command sender
    sends zero otherwise. ``driver_state`` (3) is [fresh (0/1), the driver's
    state, its fault code] (lcmt_pa10_status constants; 0, 0, 0 before the
    first status).
    """

    def __init__(self, *, session_id, poll_period=1e-3, stale_after=0.05):
        super().__init__()
        self.set_name("status_receiver")
        self._session_id = int(session_id)
        self._stale_after = float(stale_after)
        self._status = self.DeclareAbstractInputPort(
            "status", AbstractValue.Make(lcmt_pa10_status()))
        self._xd_index = self.DeclareDiscreteState(BasicVector([-1, 0, 0]))
        self.DeclarePeriodicDiscreteUpdateEvent(poll_period, 0.0,
                                                self._note_status)
        self.DeclareInitializationDiscreteUpdateEvent(self._note_status)
        self._th = self.DeclareVectorOutputPort(
            "th", NUM_JOINTS, self._calc_th,
            prerequisites_of_calc={
                self.input_port_ticket(self._status.get_index())})
        self._limit = self.DeclareVectorOutputPort(
            "velocity_limit", NUM_JOINTS, self._calc_limit,
            prerequisites_of_calc={
                self.input_port_ticket(self._status.get_index())})
        self._ready = self.DeclareVectorOutputPort(
            "ready", 1, self._calc_ready)
        self.DeclareVectorOutputPort("driver_state", 3,
                                     self._calc_driver_state)

    def _message(self, context) -> lcmt_pa10_status:
        status = self._status.Eval(context)
        if status.num_joints != NUM_JOINTS:
            raise RuntimeError(
                "pa10vel: no status from the PA10 driver yet (run the "
                "diagram with Simulator.Initialize(), which waits for it)")
        return status

    def _note_status(self, context, discrete_state):
        # The update's state starts as the context's.
        status = self._status.Eval(context)
        x = discrete_state.get_mutable_value(self._xd_index)
        if status.num_joints != NUM_JOINTS or status.seq == x[_SEQ]:
            return EventStatus.DidNothing()
        x[:] = (status.seq, context.get_time(), 1.0)
        return EventStatus.Succeeded()

    def is_fresh(self, context) -> bool:
        """A status has been seen within ``stale_after`` seconds."""
        x = context.get_discrete_state(self._xd_index).get_value()
        return bool(x[_HAVE]) and (
            context.get_time() - x[_SEEN_AT] <= self._stale_after)

    def _calc_th(self, context, output):
        output.SetFromVector(self._message(context).joint_position_measured)

    def _calc_limit(self, context, output):
        output.SetFromVector(self._message(context).velocity_limit)

    def _calc_driver_state(self, context, output):
        status = self._status.Eval(context)
        if status.num_joints != NUM_JOINTS:
            output.SetFromVector([0.0, 0.0, 0.0])
            return
        output.SetFromVector([float(self.is_fresh(context)), status.state,
                              status.fault_code])

    def _calc_ready(self, context, output):
        status = self._status.Eval(context)
        ready = (self.is_fresh(context)
                 and status.state == lcmt_pa10_status.RUNNING
                 and status.session_id == self._session_id)
        output.SetAtIndex(0, 1.0 if ready else 0.0)
