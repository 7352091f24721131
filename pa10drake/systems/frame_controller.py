"""frm_ctrl: trajectory control, target and current hand frame → hand
velocity."""

import math

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (
    BasicVector, LeafSystem, NumericParameterIndex, ValueProducer)

from pa10drake.rotation import frame_is_valid, rotation_error_log

DEFAULT_K_PV = 1.0     # s, the time constant of the error's decay
DEFAULT_V_M = 200.0    # mm/s, the hand speed limit
DEFAULT_K_PR = 200.0   # mm, converts an angle into a length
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
    else 0.

    A frame on either input that is not finite or whose rotation is not
    orthonormal gives zero ``vel`` and ``state`` 0: nothing moves on garbage.

    The parameters (k_pv, v_m, k_pr) live in the Context: ``set_param`` and
    ``get_param``; the defaults are the specification's 1.0 s, 200 mm/s and
    200 mm.
    """

    def __init__(self, *, k_pv=DEFAULT_K_PV, v_m=DEFAULT_V_M,
                 k_pr=DEFAULT_K_PR, tolerance=DEFAULT_TOLERANCE):
        super().__init__()
        self.set_name("frm_ctrl")
        defaults = [_check_positive(n, v) for n, v in
                    (("k_pv", k_pv), ("v_m", v_m), ("k_pr", k_pr))]
        self._tolerance = _check_positive("tolerance", tolerance)
        self._param_index = self.DeclareNumericParameter(BasicVector(defaults))
        self._ref_frm = self.DeclareVectorInputPort("ref_frm", 12)
        self._cur_frm = self.DeclareVectorInputPort("cur_frm", 12)
        # vel and state share one evaluation of the error per step.
        self._control = self.DeclareCacheEntry(
            description="hand velocity and arrival",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make([[0.0] * 6, 0.0]),
                calc=self._calc_control),
            prerequisites_of_calc={
                self.input_port_ticket(self._ref_frm.get_index()),
                self.input_port_ticket(self._cur_frm.get_index()),
                self.numeric_parameter_ticket(
                    NumericParameterIndex(self._param_index)),
            })
        ticket = {self._control.ticket()}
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
        values = [_check_positive(n, v) for n, v in
                  (("k_pv", k_pv), ("v_m", v_m), ("k_pr", k_pr))]
        context.get_mutable_numeric_parameter(
            self._param_index).SetFromVector(values)

    def get_param(self, context):
        """(k_pv, v_m, k_pr) in ``context``."""
        k_pv, v_m, k_pr = context.get_numeric_parameter(
            self._param_index).get_value()
        return float(k_pv), float(v_m), float(k_pr)

    def _calc_control(self, context, abstract_value):
        # Plain Python on the 12 + 12 numbers: far cheaper than numpy here.
        ref = self._ref_frm.Eval(context).tolist()
        cur = self._cur_frm.Eval(context).tolist()
        control = abstract_value.get_mutable_value()
        if not (frame_is_valid(ref) and frame_is_valid(cur)):
            control[0] = [0.0] * 6
            control[1] = 0.0
            return
        k_pv, v_m, k_pr = context.get_numeric_parameter(
            self._param_index).get_value().tolist()
        w = rotation_error_log(ref, cur)
        e = [ref[9] - cur[9], ref[10] - cur[10], ref[11] - cur[11],
             k_pr * w[0], k_pr * w[1], k_pr * w[2]]
        norm = math.sqrt(sum(x * x for x in e))
        # v = e / k_pv, scaled to v_m when faster.
        gain = 1.0 / k_pv
        if norm * gain > v_m:
            gain = v_m / norm
        control[0] = [e[0] * gain, e[1] * gain, e[2] * gain,
                      w[0] * gain, w[1] * gain, w[2] * gain]
        control[1] = 1.0 if norm <= self._tolerance else 0.0

    def _calc_vel(self, context, output):
        output.SetFromVector(self._control.Eval(context)[0])

    def _calc_state(self, context, output):
        output.SetAtIndex(0, self._control.Eval(context)[1])
