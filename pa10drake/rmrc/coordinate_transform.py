"""coord_trans: a frame expressed in another coordinate system."""

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

from pa10drake import _kernels
from pa10drake.frames import IDENTITY_FRAME, validate_frame


class CoordinateTransform(LeafSystem):
    """out = T ∘ in, for 12-value frames (mm).

    .. pydrake_system::

        name: coord_trans
        input_ports:
        - in
        output_ports:
        - out

    R_out = R_T R_in and p_out = R_T p_in + p_T. T (a 12-value frame, mm) is
    a numeric parameter, identity by default, set with ``set_trans``. Given
    the base-in-world frame it turns the hand frame from pa10fk (base) into
    the world frame the targets are written in.
    """

    def __init__(self, *, trans=IDENTITY_FRAME):
        super().__init__()
        self.set_name("coord_trans")
        self._trans_index = self.DeclareNumericParameter(
            BasicVector(validate_frame(trans, "coord_trans trans")))
        self._in = self.DeclareVectorInputPort("in", 12)
        self._out = self.DeclareVectorOutputPort("out", 12, self._calc_out)

    def set_trans(self, context, frame):
        """Sets T in ``context``; a bad frame raises ValueError and the old T
        stays."""
        values = validate_frame(frame, "coord_trans.set_trans frame")
        context.get_mutable_numeric_parameter(
            self._trans_index).SetFromVector(values)

    def get_trans(self, context) -> np.ndarray:
        """T in ``context``."""
        return context.get_numeric_parameter(self._trans_index).CopyToVector()

    def _calc_out(self, context, output):
        _kernels.compose_frame(
            context.get_numeric_parameter(self._trans_index).get_value(),
            self._in.Eval(context), output.get_mutable_value())
