"""guard: jinv's joint velocities kept clear of obstacles and of the arm
itself."""

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject, Role
from pydrake.systems.framework import LeafSystem

from pa10drake import _kernels
from pa10drake.frames import MM_PER_M
from pa10drake.pa10 import JOINT_NAMES, NUM_JOINTS
from pa10drake.systems.cache import WeakValueProducer

DEFAULT_SAFETY_DISTANCE_MM = 20.0
DEFAULT_INFLUENCE_DISTANCE_MM = 100.0
# The velocity damper's time constant (s): a gap above the safety distance
# may close no faster than (d − d_s) / τ, so it shrinks exponentially. An
# arm that follows its command with a lag L overshoots the safety distance
# once L exceeds about τ / e: the dynamic arm and the PA10's velocity loop
# (about 10 Hz) lag by tens of ms, and at τ = 0.1 s a random world found
# 0.53 mm of overshoot on the dynamic arm; 0.2 s leaves a margin.
DEFAULT_DAMPER_TIME_CONSTANT = 0.2
# Rows of the re-solve beyond which the guard gives up and stops the arm.
MAX_ACTIVE_CONSTRAINTS = 6
_TOLERANCE = 1e-9  # mm/s, on a damper
_IMMOVABLE = 1e-6  # mm/rad: a distance no joint changes


class _GuardValue:
    """Per-Context scratch: the geometries seen and the latest results."""

    def __init__(self):
        self.geometries = {}  # see CollisionGuard._learn_geometries
        self.vel = np.zeros(NUM_JOINTS)
        self.min_distance = 0.0
        self.nearest = None  # the SignedDistancePair at min_distance
        self.active = 0


class CollisionGuard(LeafSystem):
    """Keeps the arm (and its tool) at least a safety distance from the
    obstacles and from itself.

    .. pydrake_system::

        name: guard
        input_ports:
        - vel
        - y_jacob
        - th
        - query_object
        output_ports:
        - vel
        - min_distance
        - active
        - closest_pair

    ``vel`` (7, rad/s) is jinv's solution for the mixer's sequence
    ``y_jacob`` at the arm's angles ``th``; ``query_object`` is the
    SceneGraph of the diagram's Pa10Model (``plant``), posed at ``th``.
    Every evaluation takes the signed distances d (mm) of the collision
    pairs within ``influence_distance`` (the model's filters decide which
    pairs: obstacles against the arm and tool, links against non-adjacent
    links) and for each a velocity damper on its rate: ḋ ≥ −(d − d_s) / τ
    (d_s the safety distance, τ ``time_constant``), which lets a gap close
    ever more slowly and never past d_s, and pushes back out of it. When
    ``vel`` keeps every damper it passes unchanged (to the bit); otherwise
    the violated dampers become rows ḋ = −(d − d_s) / τ of the highest
    priority and jinv solves again with the task below them
    (``JacobianInverse.solve_constrained``): the part of the motion that
    does not approach continues, the hand slides along the obstacle.
    Repeated while another damper is violated, up to MAX_ACTIVE_CONSTRAINTS
    rows; what the (damped) solve leaves approaching too fast is then
    scaled down whole, and if nothing suffices the output is zero.
    ``min_distance`` (1, mm) is the smallest d, the influence distance when no pair is
    within it; ``active`` (1) the number of rows of the re-solve (0 when
    ``vel`` passed unchanged; −1 when the arm was stopped);
    ``closest_pair`` (7, mm) [d, witness point on A, witness point on B]
    (world frame) of the pair at ``min_distance``, the points zero when no
    pair is within the influence distance.
    """

    def __init__(self, plant, jinv, *,
                 safety_distance=DEFAULT_SAFETY_DISTANCE_MM,
                 influence_distance=DEFAULT_INFLUENCE_DISTANCE_MM,
                 time_constant=DEFAULT_DAMPER_TIME_CONSTANT):
        super().__init__()
        self.set_name("guard")
        if not (np.isfinite(safety_distance) and safety_distance >= 0):
            raise ValueError(f"guard: safety_distance_mm must be >= 0, got "
                             f"{safety_distance}")
        if not (np.isfinite(influence_distance)
                and influence_distance > safety_distance):
            raise ValueError(f"guard: influence_distance_mm must be above "
                             f"the safety distance {safety_distance}, got "
                             f"{influence_distance}")
        if not (np.isfinite(time_constant) and time_constant > 0):
            raise ValueError(f"guard: time_constant must be > 0, got "
                             f"{time_constant}")
        self._plant = plant
        self._jinv = jinv
        self._safety = float(safety_distance)
        self._influence = float(influence_distance)
        self._rate = 1.0 / float(time_constant)
        self._chain, self._carriers = _serial_chain(plant)
        self._vel = self.DeclareVectorInputPort("vel", NUM_JOINTS)
        self._y_jacob = self.DeclareVectorInputPort(
            "y_jacob", jinv.GetInputPort("y_jacob").size())
        self._th = self.DeclareVectorInputPort("th", NUM_JOINTS)
        self._query = self.DeclareAbstractInputPort(
            "query_object", AbstractValue.Make(QueryObject()))
        inputs = {self.input_port_ticket(port.get_index()) for port in
                  (self._vel, self._y_jacob, self._th, self._query)}
        # The index, not the CacheEntry (see WeakValueProducer).
        self._guard_index = self.DeclareCacheEntry(
            description="guarded velocities",
            value_producer=WeakValueProducer(
                lambda: AbstractValue.Make(_GuardValue()), self._calc_guard),
            prerequisites_of_calc=inputs).cache_index()
        ticket = {self.cache_entry_ticket(self._guard_index)}
        self.DeclareVectorOutputPort("vel", NUM_JOINTS, self._calc_vel,
                                     prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("min_distance", 1,
                                     self._calc_min_distance,
                                     prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("active", 1, self._calc_active,
                                     prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort(
            "closest_pair", 7, self._calc_closest_pair,
            prerequisites_of_calc=ticket | {
                self.input_port_ticket(self._query.get_index())})

    def safety_distance(self) -> float:
        return self._safety

    def _eval(self, context) -> _GuardValue:
        return self.get_cache_entry(self._guard_index).Eval(context)

    def _calc_vel(self, context, output):
        output.SetFromVector(self._eval(context).vel)

    def _calc_min_distance(self, context, output):
        output.SetAtIndex(0, self._eval(context).min_distance)

    def _calc_active(self, context, output):
        output.SetAtIndex(0, self._eval(context).active)

    def _calc_closest_pair(self, context, output):
        value = self._eval(context)
        closest = np.zeros(7)
        closest[0] = value.min_distance
        if value.nearest is not None:
            query = self._query.Eval(context)
            pair = value.nearest
            closest[1:4] = query.GetPoseInWorld(pair.id_A) @ pair.p_ACa
            closest[4:] = query.GetPoseInWorld(pair.id_B) @ pair.p_BCb
            closest[1:] *= MM_PER_M
        output.SetFromVector(closest)

    def _calc_guard(self, context, abstract_value):
        value = abstract_value.get_mutable_value()
        vel = self._vel.Eval(context)
        query = self._query.Eval(context)
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(
            self._influence / MM_PER_M)
        if not pairs:
            value.vel[:] = vel
            value.min_distance = self._influence
            value.nearest = None
            value.active = 0
            return
        th = self._th.Eval(context)
        if not value.geometries:
            self._learn_geometries(value, query.inspector())
        rows = np.empty((len(pairs), NUM_JOINTS + 1))
        violated, value.min_distance, nearest = _kernels.damper_rows(
            self._chain, th, pairs, value.geometries, self._safety,
            self._rate, vel, rows)
        value.nearest = pairs[nearest]
        if not violated:
            value.vel[:] = vel
            value.active = 0
            return
        # A pair no joint can move (a link that only turns about a vertical
        # axis above a table) constrains nothing.
        rows = rows[np.abs(rows[:, 1:]).max(axis=1) > _IMMOVABLE]
        active = rows[:, 1:] @ vel < rows[:, 0] - _TOLERANCE
        sequence = self._y_jacob.Eval(context)
        while active.sum() <= MAX_ACTIVE_CONSTRAINTS:
            qdot = self._jinv.solve_constrained(sequence, th, rows[active])
            violated = ~active & (rows[:, 1:] @ qdot
                                  < rows[:, 0] - _TOLERANCE)
            if not violated.any():
                # Nearly dependent rows (a small obstacle among several
                # links) are met only approximately by the damped solve:
                # what still approaches too fast is slowed down whole.
                scale = _within_dampers(rows, qdot)
                value.vel[:] = scale * qdot
                value.active = int(active.sum()) if scale > 0 else -1
                return
            active |= violated
        value.vel[:] = 0.0
        value.active = -1

    def _learn_geometries(self, value, inspector):
        """Per proximity geometry, what damper_rows reads of it: the last
        joint that moves it (−1: none) and its pose X_CG (12) in that
        joint's child body C."""
        for geometry in inspector.GetAllGeometryIds(Role.kProximity):
            body = self._plant.GetBodyFromFrameId(
                inspector.GetFrameId(geometry))
            carrier = self._carriers.get(body.index())
            if carrier is None:
                known = np.zeros(13)
                known[0] = -1.0
            else:
                joint, X_CB = carrier
                known = np.r_[joint, _frame(
                    X_CB @ inspector.GetPoseInFrame(geometry))]
            value.geometries[geometry] = known


def _within_dampers(rows, qdot) -> float:
    """The largest α in [0, 1] with every damper row · (α q̇) ≥ bound where
    the bound is ≤ 0 (a gap that may close slowly), and row · (α q̇) ≥ 0
    where it is > 0 (a gap already under the safety distance: at least no
    closer)."""
    rate = rows[:, 1:] @ qdot
    bound = np.minimum(rows[:, 0], 0.0)
    scale = 1.0
    for r, b in zip(rate, bound):
        if r < b - _TOLERANCE:
            scale = min(scale, b / r if b < 0 else 0.0)
    return scale


def _frame(X) -> np.ndarray:
    """A RigidTransform as the kernels' 12 values (R row-major, then p)."""
    M = X.GetAsMatrix34()
    return np.r_[M[:, :3].ravel(), M[:, 3]]


def _serial_chain(plant):
    """The PA10's joints as damper_rows reads them, and per body the joints
    move: body index -> (its last joint, its pose in that joint's child
    body). Joint j's parent frame is in joint j−1's child body (the first
    one's, in the world: the base is welded)."""
    context = plant.CreateDefaultContext()
    chain = []
    carriers = {}
    children = []
    for column, name in enumerate(JOINT_NAMES):
        joint = plant.GetJointByName(name)
        if joint.velocity_start() != column:
            raise ValueError(f"guard: joint {name} must be velocity "
                             f"{column} of the plant")
        X_PF = joint.frame_on_parent().GetFixedPoseInBodyFrame()
        if column == 0:
            X_PF = joint.parent_body().EvalPoseInWorld(context) @ X_PF
        elif joint.parent_body().index() != children[-1].index():
            raise ValueError(f"guard: joint {name} must follow "
                             f"{JOINT_NAMES[column - 1]} in a serial chain")
        X_MC = joint.frame_on_child().GetFixedPoseInBodyFrame().inverse()
        chain.append(np.r_[_frame(X_PF), joint.revolute_axis(), _frame(X_MC)])
        children.append(joint.child_body())
        # At the default positions: the bodies welded to this child body.
        X_WC = joint.child_body().EvalPoseInWorld(context)
        for body in plant.GetBodiesKinematicallyAffectedBy([joint.index()]):
            X_WB = plant.get_body(body).EvalPoseInWorld(context)
            carriers[body] = (column, X_WC.InvertAndCompose(X_WB))
    return np.concatenate(chain), carriers
