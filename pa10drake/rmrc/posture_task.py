"""posture: a joint-centring task, toward a nominal posture."""

import numpy as np

from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from pa10drake.pa10 import NUM_JOINTS, POSITION_LIMITS, VELOCITY_LIMITS


class PostureTask(LeafSystem):
    """Joint velocities that pull the arm toward a nominal posture.

    .. pydrake_system::

        name: posture
        input_ports:
        - th
        output_ports:
        - vel

    ``vel`` = gain · (q_nominal − th), scaled down whole into the speed
    limits. Fed to j_jacob → mixer.joint it keeps a redundant arm centred
    (away from its joint limits) instead of letting it wander in the null
    space; with jinv's strict priority it never disturbs the hand. The
    nominal posture (default: the middle of every joint's range, zero) is
    discrete state, the gain (1/s, default 1) a numeric parameter. With
    ``nominal_from_start`` the nominal is the posture ``th`` reads when
    the simulation is initialized (on the real arm: where the driver
    reports it), so the task never moves a still arm.
    """

    def __init__(self, *, nominal=None, gain=1.0, nominal_from_start=False):
        super().__init__()
        self.set_name("posture")
        nominal = np.zeros(NUM_JOINTS) if nominal is None else nominal
        values = self._checked(nominal, gain)
        self._nominal_index = self.DeclareDiscreteState(BasicVector(
            values[:NUM_JOINTS]))
        self._gain_index = self.DeclareNumericParameter(BasicVector(
            values[NUM_JOINTS:]))
        self._th = self.DeclareVectorInputPort("th", NUM_JOINTS)
        if nominal_from_start:
            self.DeclareInitializationDiscreteUpdateEvent(self._start_here)
        self._vel = self.DeclareVectorOutputPort(
            "vel", NUM_JOINTS, self._calc_vel,
            prerequisites_of_calc={
                self.input_port_ticket(self._th.get_index()),
                self.xd_ticket(), self.all_parameters_ticket()})

    @staticmethod
    def _checked(nominal, gain):
        nominal = np.asarray(nominal, dtype=float).reshape(-1)
        if (nominal.size != NUM_JOINTS or not np.isfinite(nominal).all()
                or np.any(np.abs(nominal) > POSITION_LIMITS)):
            raise ValueError(f"posture: nominal must be {NUM_JOINTS} angles "
                             f"within the software limits, got {nominal}")
        if not (np.isfinite(gain) and gain > 0):
            raise ValueError(f"posture: gain must be > 0, got {gain}")
        return np.r_[nominal, gain]

    def set_posture(self, context, nominal, gain):
        """Sets the nominal posture (rad) and the gain (1/s) in
        ``context``; bad values raise ValueError and change nothing."""
        values = self._checked(nominal, gain)
        context.get_mutable_discrete_state(self._nominal_index).SetFromVector(
            values[:NUM_JOINTS])
        context.get_mutable_numeric_parameter(
            self._gain_index).SetFromVector(values[NUM_JOINTS:])

    def nominal(self, context) -> np.ndarray:
        """The nominal posture (rad) in ``context``."""
        return context.get_discrete_state(self._nominal_index).CopyToVector()

    def _start_here(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._nominal_index).SetFromVector(
            self._th.Eval(context))
        return EventStatus.Succeeded()

    def _calc_vel(self, context, output):
        nominal = context.get_discrete_state(self._nominal_index).get_value()
        gain = context.get_numeric_parameter(self._gain_index)[0]
        q = self._th.Eval(context)
        v = gain * (nominal - q)
        ratio = (np.abs(v) / VELOCITY_LIMITS).max()
        output.SetFromVector(v / ratio if ratio > 1.0 else v)
