"""The integrator inside vel_7dof: joint velocities → joint angles, with the
arm's speed and software limits."""

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

from pa10drake import _kernels
from pa10drake.pa10 import (
    NUM_JOINTS, POSITION_LIMITS, VELOCITY_LIMITS, CheckedJointAngles)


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
    command holding NaN or inf is treated as zero: the arm stops (at once
    without ``acceleration_limits``, else braking at them).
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
        self._start_limits = np.asarray(start_limits, dtype=float)
        self._v_max = np.asarray(velocity_limits, dtype=float)
        self._a_max = (None if acceleration_limits is None
                       else np.asarray(acceleration_limits, dtype=float))
        q0 = np.zeros(NUM_JOINTS) if initial_positions is None else \
            self.checked_positions(initial_positions)
        # Angles and applied velocities are state groups of their own, so
        # ``position`` is a state output port: no calculation at all.
        self._q_index = self.DeclareDiscreteState(BasicVector(q0))
        self._v_index = self.DeclareDiscreteState(NUM_JOINTS)
        self._vel = self.DeclareVectorInputPort("vel", NUM_JOINTS)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0,
                                                self._update)
        self._position = self.DeclareStateOutputPort("position",
                                                     self._q_index)
        self._state = self.DeclareVectorOutputPort(
            "state", 2 * NUM_JOINTS, self._calc_state,
            prerequisites_of_calc={self.xd_ticket()})

    def checked_positions(self, q) -> np.ndarray:
        """``q`` as 7 angles, or ValueError naming what is wrong."""
        return CheckedJointAngles(q, what="vel_7dof",
                                  limits=self._start_limits)

    def set_positions(self, context, q):
        """Sets the joint angles (and zero velocity) in ``context``."""
        q = self.checked_positions(q)
        context.get_mutable_discrete_state(self._q_index).SetFromVector(q)
        context.get_mutable_discrete_state(self._v_index).SetZero()

    def _update(self, context, discrete_state):
        # Clip, limit the acceleration, brake before the limits, clamp.
        x = context.get_discrete_state()
        _kernels.integrate_joints(
            x.get_value(self._q_index), x.get_value(self._v_index),
            self._vel.Eval(context), self._q_max, self._v_max, self._a_max,
            self._period, discrete_state.get_mutable_value(self._q_index),
            discrete_state.get_mutable_value(self._v_index))

    def _calc_state(self, context, output):
        x = context.get_discrete_state()
        state = output.get_mutable_value()
        state[:NUM_JOINTS] = x.get_value(self._q_index)
        state[NUM_JOINTS:] = x.get_value(self._v_index)
