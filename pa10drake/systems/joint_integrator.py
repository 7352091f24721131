"""The integrator inside vel_7dof: joint velocities → joint angles, with the
arm's speed and software limits."""

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

from pa10drake.pa10 import (
    NUM_JOINTS, POSITION_LIMITS, VELOCITY_LIMITS, CheckedJointAngles,
    stopping_speed)


class JointIntegrator(LeafSystem):
    """Exact discrete integration of commanded joint velocities.

    .. pydrake_system::

        name: integrator
        input_ports:
        - vel
        output_ports:
        - position
        - state

    Every ``period`` the commanded velocity is held for the step (zero-order
    hold, so q_next = q + period · v is exact): each joint's speed is clipped
    to its limit; with ``acceleration_limits`` the change of speed per step
    is bounded and each joint brakes in time to stop at its software limit
    (stopping within the distance left); the new angle is clamped to the
    limit (a start beyond ``position_limits`` but within ``start_limits`` may
    stay there, never move further out). A
    command holding NaN or inf is treated as zero: the arm holds still.
    ``position`` (7) are the angles; ``state`` (14) is [q; v] with v the
    velocity actually applied, for a servo that follows it.
    """

    def __init__(self, *, initial_positions=None, period=1e-3,
                 position_limits=POSITION_LIMITS,
                 start_limits=POSITION_LIMITS,
                 velocity_limits=VELOCITY_LIMITS,
                 acceleration_limits=None):
        super().__init__()
        self.set_name("integrator")
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"vel_7dof: time_step must be > 0, got {period}")
        self._period = float(period)
        self._q_max = np.asarray(position_limits, dtype=float)
        self._q_min = -self._q_max
        self._start_limits = np.asarray(start_limits, dtype=float)
        self._v_max = np.asarray(velocity_limits, dtype=float)
        self._v_min = -self._v_max
        self._a_max = (None if acceleration_limits is None
                       else np.asarray(acceleration_limits, dtype=float))
        q0 = np.zeros(NUM_JOINTS) if initial_positions is None else \
            self.checked_positions(initial_positions)
        self._xd_index = self.DeclareDiscreteState(
            BasicVector(np.r_[q0, np.zeros(NUM_JOINTS)]))
        self._vel = self.DeclareVectorInputPort("vel", NUM_JOINTS)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0,
                                                self._update)
        self._position = self.DeclareVectorOutputPort(
            "position", NUM_JOINTS, self._calc_position,
            prerequisites_of_calc={self.xd_ticket()})
        self._state = self.DeclareStateOutputPort("state", self._xd_index)

    def checked_positions(self, q) -> np.ndarray:
        """``q`` as 7 angles, or ValueError naming what is wrong."""
        return CheckedJointAngles(q, what="vel_7dof",
                                  limits=self._start_limits)

    def set_positions(self, context, q):
        """Sets the joint angles (and zero velocity) in ``context``."""
        context.get_mutable_discrete_state(self._xd_index).SetFromVector(
            np.r_[self.checked_positions(q), np.zeros(NUM_JOINTS)])

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._xd_index).get_value()
        q = x[:NUM_JOINTS]
        v = self._vel.Eval(context)
        if not np.isfinite(v).all():
            v = np.zeros(NUM_JOINTS)
        v = np.minimum(np.maximum(v, self._v_min), self._v_max)
        dt = self._period
        if self._a_max is not None:
            v_prev = x[NUM_JOINTS:]
            dv = self._a_max * dt
            v = np.minimum(np.maximum(v, v_prev - dv), v_prev + dv)
            # Brake so the joint stops at the limit, decelerating by at most
            # a·dt per step.
            v = np.minimum(v, stopping_speed(self._q_max - q, self._a_max,
                                             dt))
            v = np.maximum(v, -stopping_speed(self._q_max + q, self._a_max,
                                              dt))
        # A start outside narrowed limits may stay, but never move outward.
        q_next = np.minimum(np.maximum(q + dt * v, np.minimum(self._q_min, q)),
                            np.maximum(self._q_max, q))
        x_next = discrete_state.get_mutable_vector(self._xd_index)\
            .get_mutable_value()
        x_next[NUM_JOINTS:] = (q_next - q) * (1.0 / dt)
        x_next[:NUM_JOINTS] = q_next

    def _calc_position(self, context, output):
        output.SetFromVector(
            context.get_discrete_state(self._xd_index).get_value()[
                :NUM_JOINTS])
