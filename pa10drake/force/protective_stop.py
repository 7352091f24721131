"""force_stop: the arm stops, and stays stopped, on an excessive force."""

import numpy as np

from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from pa10drake import _kernels
from pa10drake.pa10 import NUM_JOINTS

RUNNING, FORCE, TORQUE = 0, 1, 2
RESET_BUTTON = "Reset protective stop"
# The discrete state's layout: the reason (RUNNING until a stop), when, and
# the force (N) or torque (N·m) that tripped it (stop_step writes them).
_REASON = 0


class ProtectiveStop(LeafSystem):
    """Passes the joint velocities to the arm until the external force on
    the tool exceeds its limit; then zero, latched until ``reset``.

    .. pydrake_system::

        name: force_stop
        input_ports:
        - vel
        - wrench
        output_ports:
        - vel
        - stopped

    ``wrench`` (6, N and N·m) is the external wrench on the tool (ft_cond's
    ``compensated``: unfiltered, so that a spike is not smoothed away).
    Every ``period``, a force |F| above ``limit_n`` or a torque |τ| above
    ``limit_nm`` latches a stop: ``vel`` (7, rad/s) is zero from then on and
    ``stopped`` (1) is FORCE (1) or TORQUE (2), RUNNING (0) before;
    ``reason`` says it in words. A reading that is not finite is no reading
    (ft_cond stops the force loop for it), not a stop. ``reset`` (a
    service) clears the latch; with ``meshcat``, so does a click on its
    button RESET_BUTTON after the stop (clicks before it do not count). The
    limits are numeric parameters.
    """

    def __init__(self, *, limit_n=150.0, limit_nm=15.0, period=1e-3,
                 meshcat=None):
        super().__init__()
        self.set_name("force_stop")
        self._limits = self.DeclareNumericParameter(BasicVector(
            self._checked_limits(limit_n, limit_nm)))
        self._state = self.DeclareDiscreteState(np.zeros(3))
        # The reset button's click count when the stop latched.
        self._clicks = self.DeclareDiscreteState(1)
        self._meshcat = meshcat
        if meshcat is not None:
            meshcat.AddButton(RESET_BUTTON)
        self._zero = np.zeros(NUM_JOINTS)
        self._vel = self.DeclareVectorInputPort("vel", NUM_JOINTS)
        self._wrench = self.DeclareVectorInputPort("wrench", 6)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        state = {self.discrete_state_ticket(self._state)}
        self.DeclareVectorOutputPort(
            "vel", NUM_JOINTS, self._calc_vel, prerequisites_of_calc=state
            | {self.input_port_ticket(self._vel.get_index())})
        self.DeclareVectorOutputPort(
            "stopped", 1, lambda context, output: output.SetAtIndex(
                0, context.get_discrete_state(self._state).GetAtIndex(
                    _REASON)), prerequisites_of_calc=state)

    @staticmethod
    def _checked_limits(limit_n, limit_nm) -> np.ndarray:
        for name, value in (("limit_n", limit_n), ("limit_nm", limit_nm)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"force_stop: {name} must be > 0, got "
                                 f"{value}")
        return np.array([limit_n, limit_nm], dtype=float)

    def set_limits(self, context, limit_n, limit_nm):
        """ValueError naming the limit (both kept) when one is bad."""
        context.get_mutable_numeric_parameter(self._limits).SetFromVector(
            self._checked_limits(limit_n, limit_nm))

    def reset(self, context):
        """Clears a latched stop: the arm may move again."""
        context.get_mutable_discrete_state(self._state).SetFromVector(
            np.zeros(3))

    def reason(self, context) -> str:
        """The stop in words, or "" while running."""
        reason, when, value = context.get_discrete_state(
            self._state).CopyToVector()
        limit_n, limit_nm = context.get_numeric_parameter(
            self._limits).CopyToVector()
        if reason == FORCE:
            return (f"protective stop at t = {when:.3f} s: force on the tool "
                    f"{value:.1f} N above the limit {limit_n:g} N")
        if reason == TORQUE:
            return (f"protective stop at t = {when:.3f} s: torque on the "
                    f"tool {value:.2f} N·m above the limit {limit_nm:g} N·m")
        return ""

    def _update(self, context, discrete_state):
        # The check, compiled (_kernels.stop_step), on the state's copy.
        state = discrete_state.get_mutable_value(self._state)
        was_running = state[_REASON] == RUNNING
        _kernels.stop_step(
            self._wrench.Eval(context),
            context.get_numeric_parameter(self._limits).get_value(),
            context.get_time(), state)
        if self._meshcat is not None and state[_REASON] != RUNNING:
            clicks = self._meshcat.GetButtonClicks(RESET_BUTTON)
            seen = discrete_state.get_mutable_value(self._clicks)
            if was_running:
                seen[0] = clicks
            elif clicks > seen[0]:
                state[:] = 0.0
        return EventStatus.Succeeded()

    def _calc_vel(self, context, output):
        if context.get_discrete_state(self._state).GetAtIndex(_REASON):
            output.SetFromVector(self._zero)
        else:
            output.SetFromVector(self._vel.Eval(context))
