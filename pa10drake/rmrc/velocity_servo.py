"""The dynamic arm's velocity servo: the PA10's first-order velocity
tracking as the reference its joints are held to."""

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

from pa10drake.pa10 import NUM_JOINTS, VELOCITY_TRACKING_TIME_CONSTANT

# The integral action's time constant (s): a push's deflection is taken
# back within a few of them. Our choice: 0.1 s, ten times slower than the
# PD's 8 Hz, so the PID stays well damped (stable above 1 / (2 · 2π · 8)).
SERVO_INTEGRAL_TIME = 0.1


class VelocityServo(LeafSystem):
    """The servo's reference: the command's velocity followed to first
    order, as the real arm's servo and the driver emulator follow it.

    .. pydrake_system::

        name: servo
        input_ports:
        - command
        - measured_state
        output_ports:
        - desired_state
        - desired_acceleration

    ``command`` is the shaped command, [q; u] (14): the integrator's
    ``state``, of which this uses the velocity u. Every ``period`` the
    reference velocity v_r follows u, dv_r/dt = (u − v_r) / τ with τ
    ``time_constant``, integrated exactly over the step (u held), and the
    reference angle q_r integrates v_r; so the reference comes to rest
    where the command does, as the real arm's servo (and the driver's
    braking) expects. ``desired_acceleration`` (7) is (u − v_r) / τ, the
    feed-forward for inverse dynamics. ``desired_state`` (14) is
    [q_r + i; v_r] for the joints' PD: i, the integral action on the
    measured angles' error q_r − q (``measured_state``, [q; v]) over
    ``integral_time``, takes back what a push or a model error leaves.
    ``integral_limits`` (rad, per joint) is the angle at which the PD alone
    asks for the motor's whole torque: the integral stays within it, and
    holds while a joint's error and integral together reach it (a shove
    beyond the motors, a blocked joint), so that it does not wind up.
    """

    def __init__(self, *, initial_positions, integral_limits, period=1e-3,
                 time_constant=VELOCITY_TRACKING_TIME_CONSTANT,
                 integral_time=SERVO_INTEGRAL_TIME):
        super().__init__()
        self.set_name("servo")
        if not (np.isfinite(time_constant) and time_constant > 0):
            raise ValueError(f"servo: time constant must be > 0 s, got "
                             f"{time_constant}")
        self._period = float(period)
        self._tau = float(time_constant)
        self._decay = float(np.exp(-self._period / self._tau))
        self._gain = self._period / float(integral_time)
        self._integral_limits = np.asarray(integral_limits, dtype=float)
        q0 = np.asarray(initial_positions, dtype=float)
        self._q_index = self.DeclareDiscreteState(BasicVector(q0))
        self._v_index = self.DeclareDiscreteState(NUM_JOINTS)
        self._i_index = self.DeclareDiscreteState(NUM_JOINTS)
        self._command = self.DeclareVectorInputPort("command", 2 * NUM_JOINTS)
        self._measured = self.DeclareVectorInputPort("measured_state",
                                                     2 * NUM_JOINTS)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0,
                                                self._update)
        self.DeclareVectorOutputPort(
            "desired_state", 2 * NUM_JOINTS, self._calc_desired_state,
            prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort(
            "desired_acceleration", NUM_JOINTS, self._calc_acceleration,
            prerequisites_of_calc={self.xd_ticket(),
                                   self._command.ticket()})

    def integral_limits(self) -> np.ndarray:
        """The integral action's bound per joint (rad)."""
        return self._integral_limits.copy()

    def set_positions(self, context, q):
        """The reference at rest at angles ``q``, no integral action."""
        x = context.get_mutable_discrete_state()
        x.get_mutable_vector(self._q_index).SetFromVector(q)
        x.get_mutable_vector(self._v_index).SetZero()
        x.get_mutable_vector(self._i_index).SetZero()

    def _update(self, context, discrete_state):
        x = context.get_discrete_state()
        q, v = x.get_value(self._q_index), x.get_value(self._v_index)
        u = self._command.Eval(context)[NUM_JOINTS:]
        lag = v - u
        discrete_state.set_value(self._q_index, q + self._period * u
                                 + lag * self._tau * (1.0 - self._decay))
        discrete_state.set_value(self._v_index, u + lag * self._decay)
        # Conditional integration: a joint whose PD already asks for the
        # motor's whole torque (a shove, a blocked joint) holds its integral.
        integral = x.get_value(self._i_index)
        error = q - self._measured.Eval(context)[:NUM_JOINTS]
        held = np.abs(error + integral) >= self._integral_limits
        discrete_state.set_value(self._i_index, np.clip(
            integral + np.where(held, 0.0, self._gain * error),
            -self._integral_limits, self._integral_limits))

    def _calc_desired_state(self, context, output):
        x = context.get_discrete_state()
        state = output.get_mutable_value()
        state[:NUM_JOINTS] = x.get_value(self._q_index) \
            + x.get_value(self._i_index)
        state[NUM_JOINTS:] = x.get_value(self._v_index)

    def _calc_acceleration(self, context, output):
        u = self._command.Eval(context)[NUM_JOINTS:]
        v = context.get_discrete_state().get_value(self._v_index)
        output.set_value((u - v) * (1.0 / self._tau))
