"""pushes: scripted external wrenches on the simulated tool."""

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from pa10drake.pa10 import TOOL_BODY_NAME


class ScriptedPushes(LeafSystem):
    """Wrenches on the tool body over given intervals of time.

    .. pydrake_system::

        name: pushes
        output_ports:
        - applied_spatial_force

    ``pushes`` is a sequence of (t0, duration, force (3, N, world frame),
    torque (3, N·m, world frame)); each acts on the plant's tool body at
    ``p_BQ`` (m, in the tool body's frame: the tool point) while t0 ≤ t <
    t0 + duration, those that overlap adding up. The output is Drake's list
    of ExternallyAppliedSpatialForce, for the dynamic arm's
    ``applied_spatial_force`` input (an empty list when none acts).
    """

    def __init__(self, plant, pushes, *, p_BQ=(0.0, 0.0, 0.0)):
        super().__init__()
        self.set_name("pushes")
        self._body = plant.GetBodyByName(TOOL_BODY_NAME).index()
        self._p_BQ = np.asarray(p_BQ, dtype=float)
        self._pushes = []
        for i, (t0, duration, force, torque) in enumerate(pushes):
            force, torque = (np.asarray(v, dtype=float).reshape(-1)
                             for v in (force, torque))
            if not (np.isfinite(t0) and t0 >= 0 and np.isfinite(duration)
                    and duration > 0):
                raise ValueError(f"pushes[{i}]: t0_s must be >= 0 and "
                                 f"duration_s > 0, got {t0}, {duration}")
            if force.shape != (3,) or torque.shape != (3,) or not np.all(
                    np.isfinite(np.r_[force, torque])):
                raise ValueError(f"pushes[{i}]: force_n and torque_nm must "
                                 f"be 3 finite numbers each")
            self._pushes.append((float(t0), float(t0 + duration), force,
                                 torque))
        self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_forces, prerequisites_of_calc={self.time_ticket()})

    def _calc_forces(self, context, output):
        t = context.get_time()
        acting = [(force, torque) for t0, t1, force, torque in self._pushes
                  if t0 <= t < t1]
        forces = []
        if acting:
            push = ExternallyAppliedSpatialForce()
            push.body_index = self._body
            push.p_BoBq_B = self._p_BQ
            push.F_Bq_W = SpatialForce(sum(torque for _, torque in acting),
                                       sum(force for force, _ in acting))
            forces.append(push)
        output.set_value(forces)
