"""tr_jacob: the Jacobian in another coordinate system, as a sequence."""

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

from pa10drake import _kernels
from pa10drake.frames import IDENTITY_FRAME, validate_frame
from pa10drake.pa10 import NUM_JOINTS


class JacobianTransform(LeafSystem):
    """The Cartesian Jacobian sequence: hand velocity and rotated Jacobian.

    .. pydrake_system::

        name: tr_jacob
        input_ports:
        - vel
        - jacob
        output_ports:
        - y_jacob

    J' = diag(R, R) J, with R the rotation of the frame set by ``set_trans``
    (a numeric parameter, identity by default); ``y_jacob`` row i (of 6) is
    [vel_i, J'_i] (48 values). Given the base-in-world frame, J' maps joint
    velocities to hand velocities in the world frame, where frm_ctrl works.
    """

    def __init__(self, *, trans=IDENTITY_FRAME):
        super().__init__()
        self.set_name("tr_jacob")
        self._trans_index = self.DeclareNumericParameter(
            BasicVector(validate_frame(trans, "tr_jacob trans")))
        self._vel = self.DeclareVectorInputPort("vel", 6)
        self._jacob = self.DeclareVectorInputPort("jacob", 6 * NUM_JOINTS)
        self._y_jacob = self.DeclareVectorOutputPort(
            "y_jacob", 6 * (NUM_JOINTS + 1), self._calc_y_jacob)

    def set_trans(self, context, frame):
        """Sets the transform in ``context``; a bad frame raises ValueError
        and the old transform stays."""
        values = validate_frame(frame, "tr_jacob.set_trans frame")
        context.get_mutable_numeric_parameter(
            self._trans_index).SetFromVector(values)

    def get_trans(self, context) -> np.ndarray:
        """The transform in ``context``."""
        return context.get_numeric_parameter(self._trans_index).CopyToVector()

    def _calc_y_jacob(self, context, output):
        _kernels.jacobian_rows(
            context.get_numeric_parameter(self._trans_index).get_value(),
            self._vel.Eval(context), self._jacob.Eval(context),
            output.get_mutable_value())
