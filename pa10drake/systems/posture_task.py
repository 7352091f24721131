"""posture: a joint-centring task, toward a nominal posture."""

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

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
    nominal posture (default: the middle of every joint's range, zero) and
    the gain (1/s, default 1) are numeric parameters of the Context.
    """

    def __init__(self, *, nominal=None, gain=1.0):
        super().__init__()
        self.set_name("posture")
        nominal = np.zeros(NUM_JOINTS) if nominal is None else nominal
        self._params_index = self.DeclareNumericParameter(BasicVector(
            np.r_[self._checked(nominal, gain)]))
        self._th = self.DeclareVectorInputPort("th", NUM_JOINTS)
        self._vel = self.DeclareVectorOutputPort(
            "vel", NUM_JOINTS, self._calc_vel,
            prerequisites_of_calc={
                self.input_port_ticket(self._th.get_index()),
                self.all_parameters_ticket()})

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
        context.get_mutable_numeric_parameter(
            self._params_index).SetFromVector(self._checked(nominal, gain))

    def _calc_vel(self, context, output):
        params = context.get_numeric_parameter(self._params_index).get_value()
        q = self._th.Eval(context)
        v = params[NUM_JOINTS] * (params[:NUM_JOINTS] - q)
        ratio = (np.abs(v) / VELOCITY_LIMITS).max()
        output.SetFromVector(v / ratio if ratio > 1.0 else v)
