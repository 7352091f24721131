"""frm_ctrl: trajectory control, target and current hand frame → hand
velocity."""

import numpy as np

from pydrake.systems.framework import (
    BasicVector, LeafSystem, NumericParameterIndex)

from pa10drake import _kernels
from pa10drake.parameter_table import Parameter, ParameterTable

# The numeric parameter vector, the compiled control law's too; the
# defaults are the specification's.
PARAMETERS = ParameterTable("frm_ctrl", "FC", [
    # the time constant of the error's decay
    Parameter("k_pv", "s", 1.0, "> 0"),
    Parameter("v_m", "mm/s", 200.0, "> 0"),  # the hand speed limit
    Parameter("k_pr", "mm", 200.0, "> 0"),  # converts an angle to a length
    # each axis' share of the error that judges arrival (state)
    Parameter("arrival_weights", "", (1.0,) * 6, ">= 0", size=6),
    Parameter("arrival_in_tool", "", 0.0, "0 world axes, 1 the hand's"),
])
_GAINS = ("k_pv", "v_m", "k_pr")
_FRAMES = ("world", "tool")
DEFAULT_TOLERANCE = 1.0  # mm, combined error below which state is 1


def _check_positive(name, value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"frm_ctrl.set_param: {name} must be a number, "
                         f"got {value!r}") from None
    if not np.isfinite(value) or value <= 0:
        raise ValueError(
            f"frm_ctrl.set_param: {name} must be finite and > 0, got {value}")
    return value


class FrameController(LeafSystem):
    """Hand velocity that drives the current hand frame to the target frame.

    .. pydrake_system::

        name: frm_ctrl
        input_ports:
        - ref_frm
        - cur_frm
        output_ports:
        - vel
        - state

    With e = [p_ref − p_cur (mm); k_pr · log(R_ref R_curᵀ)] (mm), v = e / k_pv,
    scaled down to |v| = v_m when faster, ``vel`` = [v_p (mm/s); v_r / k_pr
    (rad/s)], expressed in the frame both inputs are given in. Unsaturated,
    the error decays as exp(−t / k_pv). ``state`` is 1 when |e| ≤ tolerance,
    else 0. With ``arrival_weights`` (6, ≥ 0; in the world's axes, or
    the hand's with ``arrival_frame="tool"``) arrival is |W e| ≤ tolerance
    instead: the axes another task drives (the force loop's, weight 0) do
    not hold up a waypoint; with every weight 1 (the default) it is |e|.

    A frame on either input that is not finite or whose rotation is not
    orthonormal gives zero ``vel`` and ``state`` 0: nothing moves on garbage.

    The parameters (k_pv, v_m, k_pr) live in the Context: ``set_param`` and
    ``get_param``; the defaults are the specification's 1.0 s, 200 mm/s and
    200 mm.
    """

    def __init__(self, *, k_pv=PARAMETERS.default("k_pv"),
                 v_m=PARAMETERS.default("v_m"),
                 k_pr=PARAMETERS.default("k_pr"),
                 tolerance=DEFAULT_TOLERANCE,
                 arrival_weights=PARAMETERS.default("arrival_weights"),
                 arrival_frame="world"):
        super().__init__()
        self.set_name("frm_ctrl")
        defaults = self._checked(k_pv=k_pv, v_m=v_m, k_pr=k_pr)
        defaults[PARAMETERS.index("arrival_weights")] = \
            self._checked_weights(arrival_weights)
        if arrival_frame not in _FRAMES:
            raise ValueError(f"frm_ctrl: arrival_frame must be 'world' or "
                             f"'tool', got {arrival_frame!r}")
        defaults[PARAMETERS.index("arrival_in_tool")] = _FRAMES.index(
            arrival_frame)
        self._tolerance = _check_positive("tolerance", tolerance)
        self._param_index = self.DeclareNumericParameter(BasicVector(defaults))
        self._ref_frm = self.DeclareVectorInputPort("ref_frm", 12)
        self._cur_frm = self.DeclareVectorInputPort("cur_frm", 12)
        ticket = {
            self.input_port_ticket(self._ref_frm.get_index()),
            self.input_port_ticket(self._cur_frm.get_index()),
            self.numeric_parameter_ticket(
                NumericParameterIndex(self._param_index)),
        }
        # Each output runs the compiled control law itself: cheaper than a
        # shared cache entry's extra callback.
        self._vel = self.DeclareVectorOutputPort(
            "vel", 6, self._calc_vel, prerequisites_of_calc=ticket)
        self._state = self.DeclareVectorOutputPort(
            "state", 1, self._calc_state, prerequisites_of_calc=ticket)

    def tolerance(self) -> float:
        """The combined error (mm) below which ``state`` reports arrival."""
        return self._tolerance

    def set_param(self, context, k_pv, v_m, k_pr):
        """Sets the time constant k_pv (s), the speed limit v_m (mm/s) and the
        angle-to-length ratio k_pr (mm) in ``context``. Each must be finite
        and positive; otherwise ValueError, and the old values stay."""
        parameter = context.get_mutable_numeric_parameter(self._param_index)
        values = parameter.CopyToVector()
        gains = self._checked(k_pv=k_pv, v_m=v_m, k_pr=k_pr)
        for name in _GAINS:
            values[PARAMETERS.index(name)] = gains[PARAMETERS.index(name)]
        parameter.SetFromVector(values)

    def get_param(self, context):
        """(k_pv, v_m, k_pr) in ``context``."""
        values = PARAMETERS.read(context.get_numeric_parameter(
            self._param_index).get_value())
        return tuple(float(values[name]) for name in _GAINS)

    def get_arrival_weights(self, context) -> np.ndarray:
        """The arrival weights in ``context``."""
        return PARAMETERS.read(context.get_numeric_parameter(
            self._param_index).get_value())["arrival_weights"].copy()

    def set_arrival_weights(self, context, weights):
        """Sets the 6 arrival weights (≥ 0) in ``context``; ValueError, and
        the old ones stay, otherwise."""
        weights = self._checked_weights(weights)
        parameter = context.get_mutable_numeric_parameter(self._param_index)
        parameter.get_mutable_value()[PARAMETERS.index("arrival_weights")] = \
            weights

    @staticmethod
    def _checked(**values):
        return PARAMETERS.vector(**{name: _check_positive(name, value)
                                    for name, value in values.items()})

    @staticmethod
    def _checked_weights(weights):
        weights = np.asarray(weights, dtype=float).reshape(-1)
        if weights.shape != (6,) or not np.all(np.isfinite(weights)) or \
                np.any(weights < 0):
            raise ValueError(f"frm_ctrl: arrival_weights must be 6 finite "
                             f"numbers >= 0, got {weights}")
        return weights

    def _control(self, context, vel):
        """Writes the hand velocity into ``vel`` (or nothing when None);
        returns the arrival state."""
        return _kernels.frame_control(
            self._ref_frm.Eval(context), self._cur_frm.Eval(context),
            context.get_numeric_parameter(self._param_index).get_value(),
            self._tolerance, vel)

    def _calc_vel(self, context, output):
        self._control(context, output.get_mutable_value())

    def _calc_state(self, context, output):
        output.SetAtIndex(0, self._control(context, None))
