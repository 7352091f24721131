"""The dynamic arm's velocity servo: the PA10's first-order velocity
tracking as the reference its joints are held to."""

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

from pa10drake import _kernels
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
    feed-forward for inverse dynamics. Both outputs are state of the
    update (one compiled call, _kernels.servo_step), for the step after
    it. ``desired_state`` (14) is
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
        self._gain = 1.0 / float(integral_time)
        self._integral_limits = np.asarray(integral_limits, dtype=float)
        q0 = np.asarray(initial_positions, dtype=float)
        # [q_r; v_r; i], and what the outputs give, state of the same update
        # (one compiled call, _kernels.servo_step; no output callbacks).
        zeros = np.zeros(NUM_JOINTS)
        self._servo = self.DeclareDiscreteState(BasicVector(
            np.r_[q0, zeros, zeros]))
        self._desired = self.DeclareDiscreteState(BasicVector(
            np.r_[q0, zeros]))
        self._acceleration = self.DeclareDiscreteState(NUM_JOINTS)
        self._command = self.DeclareVectorInputPort("command", 2 * NUM_JOINTS)
        self._measured = self.DeclareVectorInputPort("measured_state",
                                                     2 * NUM_JOINTS)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0,
                                                self._update)
        self.DeclareStateOutputPort("desired_state", self._desired)
        self.DeclareStateOutputPort("desired_acceleration",
                                    self._acceleration)

    def integral_limits(self) -> np.ndarray:
        """The integral action's bound per joint (rad)."""
        return self._integral_limits.copy()

    def integral(self, context) -> np.ndarray:
        """The integral action (rad per joint) in ``context``."""
        return context.get_discrete_state(self._servo).get_value()[
            2 * NUM_JOINTS:].copy()

    def set_positions(self, context, q):
        """The reference at rest at angles ``q``, no integral action."""
        q = np.asarray(q, dtype=float)
        zeros = np.zeros(NUM_JOINTS)
        x = context.get_mutable_discrete_state()
        x.get_mutable_vector(self._servo).SetFromVector(np.r_[q, zeros, zeros])
        x.get_mutable_vector(self._desired).SetFromVector(np.r_[q, zeros])
        x.get_mutable_vector(self._acceleration).SetZero()

    def _update(self, context, discrete_state):
        _kernels.servo_step(
            self._command.Eval(context), self._measured.Eval(context),
            discrete_state.get_mutable_value(self._servo), self._tau,
            self._period, self._gain, self._integral_limits,
            discrete_state.get_mutable_value(self._desired),
            discrete_state.get_mutable_value(self._acceleration))
