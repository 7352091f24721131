"""guard: jinv's joint velocities kept clear of obstacles and of the arm
itself."""

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Capsule, Cylinder, Role, Sphere
from pydrake.solvers import ClarabelSolver, MathematicalProgram
from pydrake.systems.framework import LeafSystem

from pa10drake import _kernels
from pa10drake.pa10 import JOINT_NAMES, NUM_JOINTS, TOOL_BODY_NAME
from pa10drake.rmrc.cache import WeakValueProducer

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
# A pair deeper than this inside the safety distance (mm) goes to the
# recovery's solve; shallower ones (a lagging arm's overshoot) to the
# re-solve's push-out rows.
RECOVERY_DEPTH_MM = 1.0
# A pair whose distance no joint changes by this much per radian (mm/rad)
# is not pushed out (that would take over a radian per mm: a shoulder link
# turning about its own axis inside an obstacle); it is kept from coming
# closer.
RECOVERABLE_MM_PER_RAD = 1.0
# The recovery's damping of its push-out ((mm/rad)², jinv's largest
# damping squared): a pair whose distance changes by ρ mm per rad is pushed
# out at ρ²/(ρ² + 20²) of its rate (99 % for an arm link's 200 mm/rad), by
# the joints that move it most, not by full-speed turns of joints that
# barely do.
_PUSH_DAMPING = 20.0 ** 2
_SOLVER_TOLERANCE = 1e-6  # mm/s: the recovery's answers checked to this
# A damper counts as holding when its rate is within this share of its
# bound (or of 1 mm/s).
_HOLDING_SHARE = 1e-3

# The guard's ``state`` modes (the first value).
PASSES, HOLDS, RECOVERS = 0, 1, 2
STOPPED_NO_MOTION, STOPPED_NOT_FINITE, STOPPED_SOLVER = -1, -2, -3
MODE_WORDS = {
    HOLDS: "holds the arm back",
    RECOVERS: "pushes the arm out of the safety distance",
    STOPPED_NO_MOTION: "stopped the arm: every motion brings a pair closer "
                       "than its damper allows",
    STOPPED_NOT_FINITE: "stopped the arm: the joint angles are not finite",
    STOPPED_SOLVER: "stopped the arm: the recovery's solve failed",
}
# How many of the held pairs ``state`` reports.
STATE_PAIRS = 3


# The kernel's shape kinds (its clearance_rows).
_SPHERE, _CAPSULE, _BOX, _CYLINDER = range(4)


class _Guarded:
    """One evaluation: the guarded velocities, the least distance (mm), the
    constraint row count (see ``active``), clearance_rows' witness rows
    with the row of the least distance (-1: none), the witness rows of the
    dampers that hold (empty when ``vel`` passed), and the mode (PASSES,
    HOLDS, RECOVERS or a STOPPED_* reason; by default PASSES or HOLDS as
    ``active`` says)."""

    __slots__ = ("vel", "min_distance", "active", "witness", "nearest",
                 "holding", "mode")

    def __init__(self, vel, min_distance, active, witness, nearest,
                 holding=(), mode=None):
        self.vel = vel
        self.min_distance = min_distance
        self.active = active
        self.witness = witness
        self.nearest = nearest
        self.holding = holding
        self.mode = mode if mode is not None else (
            PASSES if active == 0 else HOLDS)


class _GuardValue:
    """The cache entry's value: the latest _Guarded, and the rows and
    witness arrays clearance_rows writes into (the _Guarded refers to
    them)."""

    def __init__(self, rows_shape, witness_shape):
        self.guarded = None
        self.rows = np.empty(rows_shape)
        self.witness = np.empty(witness_shape)


class CollisionGuard(LeafSystem):
    """Keeps the arm (and its tool) at least a safety distance from the
    obstacles and from itself.

    .. pydrake_system::

        name: guard
        input_ports:
        - vel
        - y_jacob
        - th
        output_ports:
        - vel
        - min_distance
        - active
        - closest_pair
        - shown_pair
        - state

    ``vel`` (7, rad/s) is jinv's solution for the mixer's sequence
    ``y_jacob`` at the arm's angles ``th``. The pairs checked are the
    collision candidates of ``scene_graph``, the SceneGraph ``plant`` (a
    Pa10Model's) is registered with: its proximity shapes and collision
    filters decide (obstacles against the arm and tool, links against
    non-adjacent links), read once at construction. Every evaluation takes
    the signed distances d (mm) of the pairs within ``influence_distance``,
    computed in one compiled call from ``th`` (the serial chain's
    kinematics; every arm shape is a capsule, obstacles are spheres,
    capsules, boxes or cylinders; tests compare them with SceneGraph's
    ComputeSignedDistancePairwiseClosestPoints), and for each a velocity
    damper on its rate: ḋ ≥ −(d − d_s) / τ
    (d_s the safety distance, τ ``time_constant``), which lets a gap close
    ever more slowly and never past d_s, and pushes back out of it. When
    ``vel`` keeps every damper it passes unchanged (to the bit); otherwise
    the violated dampers become rows ḋ = −(d − d_s) / τ of the highest
    priority and jinv solves again with the task below them
    (``JacobianInverse.solve_constrained``): the part of the motion that
    does not approach continues, the hand slides along the obstacle.
    Repeated while another damper is violated, up to MAX_ACTIVE_CONSTRAINTS
    rows; what the (damped) solve leaves approaching too fast is then
    scaled down whole.

    A pair deeper than RECOVERY_DEPTH_MM inside the safety distance (the
    real arm started there, or a scenario that allows it), or dampers the
    re-solve cannot meet, go to the recovery's solve instead (a small
    quadratic program, Clarabel): no pair under the safety distance comes
    closer, no other gap closes faster than its damper, every joint within
    its speed (and joint-limit) bounds, and within those the push-out rate
    (d_s − d) / τ of the pairs under the safety distance first, the task
    after it. So the arm backs out, then goes on toward the target. The
    output is zero only when the angles are not finite or that solve fails.
    ``min_distance`` (1, mm) is the smallest d, the influence distance when no pair is
    within it; ``active`` (1) the number of rows of the re-solve (0 when
    ``vel`` passed unchanged; −1 when the arm was stopped);
    ``shown_pair`` (7, mm) is the same for the nearest pair the re-solve
    holds when it holds one, else the closest pair: what the display draws
    (with the spec's tool the closest pair is often the tool beside the
    W1 housing, inside the wrist, while the table holds the arm).
    ``closest_pair`` (7, mm) [d, witness point on A, witness point on B]
    (world frame) of the pair at ``min_distance``, the points zero when no
    pair is within the influence distance. ``state`` (7) [mode, then
    (pair, d) of up to STATE_PAIRS pairs the guard holds, nearest first]:
    mode PASSES, HOLDS, RECOVERS or a STOPPED_* reason (MODE_WORDS), pair
    an index into checked_pairs() (−1: none), d in mm. Angles that are not
    finite stop the arm.
    """

    def __init__(self, plant, scene_graph, jinv, *,
                 safety_distance=DEFAULT_SAFETY_DISTANCE_MM,
                 influence_distance=DEFAULT_INFLUENCE_DISTANCE_MM,
                 time_constant=DEFAULT_DAMPER_TIME_CONSTANT,
                 touchable=()):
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
        self._jinv = jinv
        self._safety = float(safety_distance)
        self._influence = float(influence_distance)
        self._rate = 1.0 / float(time_constant)
        self._chain, carriers = _serial_chain(plant)
        (self._shapes, self._pairs, self._pair_geometries,
         self._pair_bodies, self._pair_labels) = _checked_pairs(
            plant, scene_graph.model_inspector(), carriers,
            frozenset(touchable))
        self._rows_shape = (len(self._pairs), NUM_JOINTS + 1)
        self._witness_shape = (len(self._pairs), 8)
        self._vel = self.DeclareVectorInputPort("vel", NUM_JOINTS)
        self._y_jacob = self.DeclareVectorInputPort(
            "y_jacob", jinv.GetInputPort("y_jacob").size())
        self._th = self.DeclareVectorInputPort("th", NUM_JOINTS)
        # One evaluation a step, the velocities' and the diagnostics'. The
        # index, not the CacheEntry, and an allocator that does not hold
        # self (see WeakValueProducer).
        shapes = self._rows_shape, self._witness_shape
        self._guard_index = self.DeclareCacheEntry(
            description="guard",
            value_producer=WeakValueProducer(
                lambda: AbstractValue.Make(_GuardValue(*shapes)),
                self._calc_guard),
            prerequisites_of_calc={self.all_input_ports_ticket()}
        ).cache_index()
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
            prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort(
            "shown_pair", 7, self._calc_shown_pair,
            prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort(
            "state", 1 + 2 * STATE_PAIRS, self._calc_state,
            prerequisites_of_calc=ticket)
        self._solver = ClarabelSolver()

    def safety_distance(self) -> float:
        return self._safety

    def checked_pairs(self) -> list[tuple[str, str]]:
        """The body names of each pair the guard checks (the SceneGraph's
        collision candidates), in the kernel's order."""
        return list(self._pair_bodies)

    def nearest_bodies(self, context) -> tuple[str, str] | None:
        """The bodies of the pair at ``min_distance`` in ``context``, or
        None when no pair is within the influence distance."""
        guarded = self._eval(context)
        if guarded.nearest < 0:
            return None
        return self._pair_bodies[int(guarded.witness[guarded.nearest, 0])]

    def pair_labels(self) -> list[tuple[str, str]]:
        """The names holding_pairs gives each checked pair, in the
        kernel's order (the indices ``state`` reports)."""
        return list(self._pair_labels)

    def mode(self, context) -> int:
        """PASSES, HOLDS, RECOVERS or a STOPPED_* reason in ``context``."""
        return self._eval(context).mode

    def holding_pairs(self, context) -> list[tuple[str, str, float]]:
        """The pairs whose dampers hold the arm back (or stopped it) in
        ``context``, as (name, name, distance in mm), nearest first, each
        pair of names once (a link of two capsules: the nearer); a body's
        name, an obstacle's geometry name ("obstacle/table")."""
        guarded = self._eval(context)
        nearest = {}  # a body's shapes are one pair of names
        for pair, d in guarded.witness[list(guarded.holding)][:, :2].tolist():
            labels = self._pair_labels[int(pair)]
            nearest[labels] = min(d, nearest.get(labels, np.inf))
        return [(*labels, d) for labels, d in sorted(
            nearest.items(), key=lambda item: item[1])]

    def pairs_within_safety(self, th) -> list[tuple[str, str, float]]:
        """The checked pairs closer than the safety distance at the angles
        ``th`` (rad), as (name, name, distance in mm; below 0: inside),
        nearest first; names as holding_pairs'."""
        th = np.asarray(th, dtype=float)
        if th.shape != (NUM_JOINTS,) or not np.all(np.isfinite(th)):
            raise ValueError(f"guard: the angles must be {NUM_JOINTS} finite "
                             f"values, got {th}")
        witness = np.empty(self._witness_shape)
        count, _, _, _ = _kernels.clearance_rows(
            self._chain, th, self._shapes, self._pairs, self._influence,
            self._safety, self._rate, np.zeros(NUM_JOINTS),
            np.empty(self._rows_shape), witness)
        close = [(int(pair), d) for pair, d in witness[:count, :2].tolist()
                 if d < self._safety]
        return [(*self._pair_labels[pair], d)
                for pair, d in sorted(close, key=lambda row: row[1])]

    def _eval(self, context) -> _Guarded:
        return self.get_cache_entry(self._guard_index).Eval(context).guarded

    def _calc_vel(self, context, output):
        output.SetFromVector(self._eval(context).vel)

    def _calc_min_distance(self, context, output):
        output.SetAtIndex(0, self._eval(context).min_distance)

    def _calc_active(self, context, output):
        output.SetAtIndex(0, self._eval(context).active)

    def _calc_closest_pair(self, context, output):
        guarded = self._eval(context)
        closest = np.zeros(7)
        closest[0] = guarded.min_distance
        if guarded.nearest >= 0:
            closest[1:] = guarded.witness[guarded.nearest, 2:]
        output.SetFromVector(closest)

    def _calc_shown_pair(self, context, output):
        guarded = self._eval(context)
        if not len(guarded.holding):
            self._calc_closest_pair(context, output)
            return
        rows = guarded.witness[list(guarded.holding)]
        nearest = rows[np.argmin(rows[:, 1])]
        output.SetFromVector(np.r_[nearest[1], nearest[2:]])

    def _calc_state(self, context, output):
        guarded = self._eval(context)
        state = np.full(1 + 2 * STATE_PAIRS, -1.0)
        state[0] = guarded.mode
        state[2::2] = 0.0
        rows = guarded.witness[list(guarded.holding)]
        rows = rows[np.argsort(rows[:, 1], kind="stable")][:STATE_PAIRS]
        state[1:1 + 2 * len(rows)] = rows[:, :2].ravel()
        output.SetFromVector(state)

    def _calc_guard(self, context, abstract_value):
        value = abstract_value.get_mutable_value()
        value.guarded = self._guarded(context, value.rows, value.witness)

    def _guarded(self, context, rows, witness) -> _Guarded:
        """The guard's evaluation; clearance_rows writes into ``rows`` and
        ``witness`` (the result refers to ``witness``)."""
        vel = self._vel.Eval(context)
        th = self._th.Eval(context)
        count, violated, nearest, min_distance = _kernels.clearance_rows(
            self._chain, th, self._shapes, self._pairs, self._influence,
            self._safety, self._rate, vel, rows, witness)
        if count < 0:  # angles not finite: stop
            return _Guarded(np.zeros(NUM_JOINTS), min_distance, -1, witness,
                            -1, mode=STOPPED_NOT_FINITE)
        if not violated:
            return _Guarded(vel, min_distance, 0, witness, nearest)
        rows = rows[:count]
        # A pair no joint can move (a link that only turns about a vertical
        # axis above a table) constrains nothing.
        movable = np.flatnonzero(np.abs(rows[:, 1:]).max(axis=1) > _IMMOVABLE)
        rows = rows[movable]
        pushable = _pushable(rows)
        rows[(rows[:, 0] > 0) & ~pushable, 0] = 0.0
        sequence = self._y_jacob.Eval(context)
        if np.any(pushable & (rows[:, 0] > RECOVERY_DEPTH_MM * self._rate)):
            return self._recovered(rows, movable, vel, th, witness,
                                   min_distance, nearest)
        active = rows[:, 1:] @ vel < rows[:, 0] - _TOLERANCE
        while active.sum() <= MAX_ACTIVE_CONSTRAINTS:
            qdot = self._jinv.solve_constrained(sequence, th, rows[active])
            violated = ~active & (rows[:, 1:] @ qdot
                                  < rows[:, 0] - _TOLERANCE)
            if not violated.any():
                # Nearly dependent rows (a small obstacle among several
                # links) are met only approximately by the damped solve:
                # what still approaches too fast is slowed down whole.
                scale = _within_dampers(rows, qdot)
                if scale > 0:
                    return _Guarded(scale * qdot, min_distance,
                                    int(active.sum()), witness, nearest,
                                    movable[active])
                break
            active |= violated
        return self._recovered(rows, movable, vel, th, witness,
                               min_distance, nearest)

    def _recovered(self, rows, movable, vel, th, witness, min_distance,
                   nearest) -> _Guarded:
        """The recovery's solve (see the class): ``rows`` the movable
        pairs' dampers [bound, row], ``movable`` their witness rows,
        ``vel`` jinv's velocities."""
        # (A pair the joints cannot push out has its bound at 0 here.)
        inside = rows[:, 0] > 0
        lower = np.where(inside, 0.0, rows[:, 0])
        low, high = self._jinv.joint_velocity_bounds(th)
        R, push = rows[inside, 1:], rows[inside, 0]
        n = NUM_JOINTS
        # First the push-out the dampers and bounds allow, then the motion
        # nearest jinv's that keeps at least that push-out.
        pushing = self._solve(np.eye(n) * _PUSH_DAMPING + R.T @ R,
                              -R.T @ push, rows[:, 1:], lower, low, high)
        if pushing is not None and inside.any():
            rate = R @ pushing
            rows_out = np.r_[rows[:, 1:], R]
            lower_out = np.r_[lower, rate - _SOLVER_TOLERANCE * (
                1.0 + np.abs(rate))]
        else:
            rows_out, lower_out = rows[:, 1:], lower
        solution = None if pushing is None else self._solve(
            np.eye(n), -vel, rows_out, lower_out, low, high)
        if solution is None:
            return _Guarded(np.zeros(n), min_distance, -1, witness, nearest,
                            movable, mode=STOPPED_SOLVER)
        rate = rows[:, 1:] @ solution
        tight = inside | (rate < lower + _HOLDING_SHARE * np.maximum(
            1.0, -lower))
        if not np.any(np.abs(solution) > 1e-9):
            return _Guarded(np.zeros(n), min_distance, -1, witness, nearest,
                            movable[tight], mode=STOPPED_NO_MOTION)
        return _Guarded(solution, min_distance, int(tight.sum()), witness,
                        nearest, movable[tight],
                        mode=RECOVERS if inside.any() else HOLDS)

    def _solve(self, hessian, gradient, rows, lower, low, high):
        """argmin ½ q̇ᵀ H q̇ + gᵀ q̇ with rows q̇ ≥ lower and low ≤ q̇ ≤ high
        (Clarabel), checked to _SOLVER_TOLERANCE; None when it fails."""
        program = MathematicalProgram()
        qdot = program.NewContinuousVariables(NUM_JOINTS, "qdot")
        program.AddQuadraticCost(2.0 * hessian, 2.0 * gradient, qdot,
                                 is_convex=True)
        # (Clarabel wants a finite upper bound: the fastest the joints
        # could open each gap, never reached.)
        fastest = np.abs(rows) @ np.maximum(-low, high) + 1.0
        program.AddLinearConstraint(rows, lower, np.maximum(fastest, lower),
                                    qdot)
        program.AddBoundingBoxConstraint(low, high, qdot)
        result = self._solver.Solve(program)
        if not result.is_success():
            return None
        solution = np.clip(result.GetSolution(qdot), low, high)
        if np.any(rows @ solution < lower - _SOLVER_TOLERANCE * (
                1.0 + np.abs(lower))):
            return None
        return solution


def _pushable(rows) -> np.ndarray:
    """Which damper rows are of pairs under the safety distance that the
    joints can push out (RECOVERABLE_MM_PER_RAD)."""
    return (rows[:, 0] > 0) & (np.linalg.norm(rows[:, 1:], axis=1)
                               >= RECOVERABLE_MM_PER_RAD)


def PairWords(a, b, distance) -> str:
    """A pair's clearance in words, an arm body first: "link4 is 31.0 mm
    inside obstacle 'ball'", "link5 and tool overlap by 3.0 mm", "link3 is
    12.0 mm from link6"."""
    if a.startswith("obstacle/"):
        a, b = b, a
    obstacle = b.startswith("obstacle/")
    if obstacle:
        b = f"obstacle '{b.split('/', 1)[1]}'"
    if distance >= 0:
        return f"{a} is {distance:.1f} mm from {b}"
    if obstacle:
        return f"{a} is {-distance:.1f} mm inside {b}"
    return f"{a} and {b} overlap by {-distance:.1f} mm"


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
    """The PA10's joints as clearance_rows reads them, and per body the
    joints move: body index -> (its last joint, its pose in that joint's
    child body). Joint j's parent frame is in joint j−1's child body (the first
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


def _shape_values(shape, name) -> tuple[int, list[float]]:
    """The kernel's kind and sizes (m) of a proximity shape."""
    if isinstance(shape, Sphere):
        return _SPHERE, [shape.radius(), 0.0, 0.0]
    if isinstance(shape, Capsule):
        return _CAPSULE, [shape.radius(), shape.length() / 2, 0.0]
    if isinstance(shape, Box):
        return _BOX, [shape.width() / 2, shape.depth() / 2,
                      shape.height() / 2]
    if isinstance(shape, Cylinder):
        return _CYLINDER, [shape.radius(), shape.length() / 2, 0.0]
    raise ValueError(f"guard: geometry {name} is a {type(shape).__name__}; "
                     f"the guard checks spheres, capsules, boxes and "
                     f"cylinders")


def _checked_pairs(plant, inspector, carriers, touchable):
    """What clearance_rows reads of the model: per proximity geometry its
    carrier joint (-1: none moves it), its pose (in that joint's child body,
    else in the world), kind and sizes; per collision candidate the two
    geometries' rows, a sphere or capsule first; and the candidates'
    GeometryIds, body names and labels (the body's name, or for a shape
    fixed in the world its geometry's, "obstacle/table") in that order; the
    tool's pairs with a ``touchable`` geometry left out."""
    context = plant.CreateDefaultContext()
    index = {}
    shapes = []
    for geometry in inspector.GetAllGeometryIds(Role.kProximity):
        name = inspector.GetName(geometry)
        body = plant.GetBodyFromFrameId(inspector.GetFrameId(geometry))
        X_BG = inspector.GetPoseInFrame(geometry)
        carrier = carriers.get(body.index())
        if carrier is None:
            joint, X = -1, body.EvalPoseInWorld(context) @ X_BG
        else:
            joint, X_CB = carrier
            X = X_CB @ X_BG
        kind, sizes = _shape_values(inspector.GetShape(geometry), name)
        label = name if body.index() == plant.world_body().index() \
            else body.name()
        index[geometry] = (len(shapes), kind, body.name(), label)
        shapes.append(np.r_[joint, _frame(X), kind, sizes])
    pairs, geometries, bodies, labels = [], [], [], []
    for a, b in sorted(inspector.GetCollisionCandidates(),
                       key=lambda pair: (index[pair[0]][0], index[pair[1]][0])):
        if index[a][1] not in (_SPHERE, _CAPSULE):
            a, b = b, a
        (row_a, kind_a, body_a, label_a), (row_b, _, body_b, label_b) = \
            index[a], index[b]
        if TOOL_BODY_NAME in (body_a, body_b) and touchable & {
                inspector.GetName(a), inspector.GetName(b)}:
            continue
        if kind_a not in (_SPHERE, _CAPSULE):
            raise ValueError(
                f"guard: {inspector.GetName(a)} and {inspector.GetName(b)} "
                f"are both boxes or cylinders; give one of them a sphere or "
                f"capsule shape, or filter the pair out")
        pairs.append((row_a, row_b))
        geometries.append((a, b))
        bodies.append((body_a, body_b))
        labels.append((label_a, label_b))
    return (np.array(shapes, dtype=float).reshape(-1, 17),
            np.array(pairs, dtype=float).reshape(-1, 2), geometries, bodies,
            labels)
