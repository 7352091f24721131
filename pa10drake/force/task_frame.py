"""task_frame: a Cartesian Jacobian sequence turned into a task frame."""

from pydrake.systems.framework import LeafSystem

from pa10drake import _kernels
from pa10drake.pa10 import NUM_JOINTS

_COLUMNS = NUM_JOINTS + 1


class TaskFrameRotation(LeafSystem):
    """Expresses a Cartesian sequence's rows in the axes of a moving frame.

    .. pydrake_system::

        name: task_frame
        input_ports:
        - y_jacob
        - frame
        output_ports:
        - y_jacob

    ``y_jacob`` in (6 × 8) holds the rows [b_i, A_i] of a hand velocity
    (linear rows 0-2, angular 3-5) in the world frame; ``frame`` (12) the
    task frame in the world (the tool frame: pa10fk's through coord_trans).
    The output holds the same rows turned into the task frame's axes (b and
    A of the linear rows by R_WCᵀ, likewise the angular rows). A rotation of
    rows changes no least-squares solution; it lets the mixer's per-row
    weights choose axes of the task frame (the tool's x, y, z) instead of
    the world's.
    """

    def __init__(self):
        super().__init__()
        self.set_name("task_frame")
        self._y_jacob = self.DeclareVectorInputPort("y_jacob", 6 * _COLUMNS)
        self._frame = self.DeclareVectorInputPort("frame", 12)
        self.DeclareVectorOutputPort("y_jacob", 6 * _COLUMNS,
                                     self._calc_y_jacob)

    def _calc_y_jacob(self, context, output):
        _kernels.task_frame_rows(self._y_jacob.Eval(context),
                                 self._frame.Eval(context),
                                 output.get_mutable_value())
