"""mixer: weighted stacking of task Jacobian sequences."""

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

from pa10drake import _kernels
from pa10drake.pa10 import NUM_JOINTS

_COLUMNS = NUM_JOINTS + 1
# Task name → (rows, default weight), in the order they are stacked.
TASKS = {"cartesian": (6, 1.0), "joint": (NUM_JOINTS, 0.0)}
# With the force loop (sensor feedback): its six hand rows follow the
# trajectory's, so that the hand's twelve rows come first (jinv's primary
# rows under strict priority).
FORCE_TASKS = {"cartesian": (6, 1.0), "force": (6, 0.0),
               "joint": (NUM_JOINTS, 0.0)}
# The tasks of the hand: three translation rows (mm), then three rotation
# rows (rad).
HAND_TASKS = ("cartesian", "force")


class Mixer(LeafSystem):
    """Stacks the Cartesian and joint sequences, each row weighted.

    .. pydrake_system::

        name: mixer
        input_ports:
        - cartesian
        - force (with force_weight)
        - joint
        output_ports:
        - out

    ``out`` (13 × 8 = 104) holds the 6 ``cartesian`` rows, then the 7
    ``joint`` rows, each row (its b and its A alike) multiplied by its weight.
    Weights are numeric parameters of the Context: "cartesian" (6, default 1)
    and "joint" (7, default 0), set with ``set_weight`` (a list, or one
    number for every row). An unconnected input contributes zero rows.

    With ``force_weight`` (not None) the mixer also takes the force loop's
    Cartesian sequence (the specification's sensor feedback) on ``force``
    (6 × 8), stacked after the cartesian rows: ``out`` (19 × 8 = 152) is
    cartesian, force, joint. Weighting a hand axis 1 in one task and 0 in
    the other hands that axis to it: the weights select which axes follow
    the trajectory and which the force.
    """

    def __init__(self, *, cartesian_weight=1.0, joint_weight=0.0,
                 force_weight=None):
        super().__init__()
        self.set_name("mixer")
        self._tasks = TASKS if force_weight is None else FORCE_TASKS
        weights = {"cartesian": cartesian_weight, "joint": joint_weight,
                   "force": force_weight}
        self._inputs = {}
        self._weight_index = {}
        for name in self._tasks:
            rows = self._tasks[name][0]
            self._weight_index[name] = self.DeclareNumericParameter(
                BasicVector(self._checked_weight(name, weights[name])))
            self._inputs[name] = self.DeclareVectorInputPort(
                name, rows * _COLUMNS)
        self._rows = sum(rows for rows, _ in self._tasks.values())
        self._out = self.DeclareVectorOutputPort(
            "out", self._rows * _COLUMNS, self._calc_out)

    def rows(self) -> int:
        """The number of rows of ``out``."""
        return self._rows

    def hand_rows(self) -> int:
        """How many of ``out``'s rows, the first, are the hand's (jinv's
        primary rows under strict priority)."""
        return sum(rows for name, (rows, _) in self._tasks.items()
                   if name in HAND_TASKS)

    def row_scale(self, length_scale) -> np.ndarray:
        """Each row of ``out`` in jinv's units: 1 for a hand translation
        row (mm), ``length_scale`` (mm per rad) for every row in radians."""
        return np.concatenate([
            np.r_[np.ones(3), np.full(rows - 3, float(length_scale))]
            if name in HAND_TASKS else np.full(rows, float(length_scale))
            for name, (rows, _) in self._tasks.items()])

    def _checked_weight(self, name, weight) -> np.ndarray:
        rows = self._tasks[name][0]
        try:
            values = np.asarray(weight, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError(f"mixer.set_weight: weight for {name!r} must be "
                             f"numbers, got {weight!r}") from None
        if values.size == 1:
            values = np.full(rows, values[0])
        if values.size != rows:
            raise ValueError(
                f"mixer.set_weight: {name!r} takes 1 or {rows} weights, got "
                f"{values.size}")
        if not np.all(np.isfinite(values)) or np.any(values < 0):
            raise ValueError(
                f"mixer.set_weight: weights for {name!r} must be finite and "
                f">= 0, got {values.tolist()}")
        return values

    def get_keys(self):
        """The task names: ["cartesian", "joint"] (with the force loop
        ["cartesian", "force", "joint"])."""
        return list(self._tasks)

    def set_weight(self, context, name, weight):
        """Sets the weights of task ``name`` in ``context``. Raises
        ValueError (old weights kept) for an unknown name, a wrong count, or
        negative or non-finite weights."""
        if not isinstance(name, str) or name not in self._tasks:
            raise ValueError(f"mixer.set_weight: unknown task {name!r}; the "
                             f"tasks are {self.get_keys()}")
        values = self._checked_weight(name, weight)
        context.get_mutable_numeric_parameter(
            self._weight_index[name]).SetFromVector(values)

    def get_weight(self, context, name):
        """The weights of task ``name`` as a list; [] for an unknown name."""
        if not isinstance(name, str) or name not in self._tasks:
            return []
        return context.get_numeric_parameter(
            self._weight_index[name]).CopyToVector().tolist()

    def _calc_out(self, context, output):
        out = output.get_mutable_value()
        first = 0
        for name, (rows, _) in self._tasks.items():
            port = self._inputs[name]
            # A task of weight zero, or unconnected, gives zero rows (its
            # input is not even evaluated then).
            weights = context.get_numeric_parameter(
                self._weight_index[name]).get_value()
            rows_in = (port.Eval(context) if _kernels.any_nonzero(weights)
                       and port.HasValue(context) else None)
            _kernels.weight_rows(out, first, _COLUMNS, weights, rows_in)
            first += rows
