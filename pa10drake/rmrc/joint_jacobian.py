"""j_jacob: a joint-velocity task as a Jacobian sequence."""

import numpy as np

from pydrake.systems.framework import LeafSystem

from pa10drake.pa10 import NUM_JOINTS


class JointJacobian(LeafSystem):
    """The joint sequence: row i is [vel_i, e_i] (e_i the i-th unit vector).

    .. pydrake_system::

        name: j_jacob
        input_ports:
        - vel
        output_ports:
        - y_jacob

    ``vel`` (7, rad/s) are commanded joint velocities; ``y_jacob`` (56) the
    seven rows, for the mixer's ``joint`` input.
    """

    def __init__(self):
        super().__init__()
        self.set_name("j_jacob")
        self._vel = self.DeclareVectorInputPort("vel", NUM_JOINTS)
        self._y_jacob = self.DeclareVectorOutputPort(
            "y_jacob", NUM_JOINTS * (NUM_JOINTS + 1), self._calc_y_jacob,
            prerequisites_of_calc={
                self.input_port_ticket(self._vel.get_index())})
        self._identity = np.eye(NUM_JOINTS)

    def _calc_y_jacob(self, context, output):
        table = output.get_mutable_value().reshape(NUM_JOINTS, NUM_JOINTS + 1)
        table[:, 0] = self._vel.Eval(context)
        table[:, 1:] = self._identity
