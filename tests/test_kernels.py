"""The compiled per-step arithmetic (pa10drake._kernels) against independent
numpy and Drake computations, over sizes and cases the diagram alone does
not reach (other joint counts, up to m_max rows, rank-deficient tasks,
half-turn rotation errors, starts outside narrowed limits), and its refusals
of wrong buffers."""

import numpy as np
import pytest

from pydrake.common.eigen_geometry import AngleAxis
from pydrake.geometry import Box, Capsule, Cylinder, Sphere
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable

from pa10drake import _kernels
from pa10drake.pa10 import ACCELERATION_LIMITS, POSITION_LIMITS, \
    VELOCITY_LIMITS, MakePa10Model, stopping_speed
from pa10drake.systems import CollisionGuard, JacobianInverse
from pa10drake.rmrc.frame_controller import PARAMETERS as FRAME_CONTROL
from pa10drake.rmrc.jacobian_inverse import default_row_scale

THRESHOLD, MAX_DAMPING = 20.0, 20.0


# ------------------------------------------------------------------ jinv --

def svd_damped_solve(A, b):
    """Damped least squares through numpy's SVD: σ/(σ² + λ²) per direction,
    λ² = λ_max² (1 − σ²/σ₀²) below σ₀."""
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    damping = MAX_DAMPING ** 2 * np.maximum(0.0, 1.0 - s ** 2 / THRESHOLD ** 2)
    qdot = Vt.T @ (s / (s ** 2 + damping) * (U.T @ b))
    keep = s ** 2 > 1e-12 * max(s.max() ** 2, 1.0)
    return qdot, s, damping, Vt[keep]


def within_limits(primary, secondary, limits):
    """The documented speed limiting: within the limits, the sum; else the
    primary part, scaled whole only when alone too fast, plus the largest
    share of the secondary part (found by bisection) that keeps every joint
    within its limit."""
    if np.all(np.abs(primary + secondary) <= limits):
        return primary + secondary, 1.0
    scale = 1.0 / max(1.0, np.max(np.abs(primary) / limits))
    primary = primary * scale
    low, high = 0.0, 1.0
    for _ in range(80):
        middle = 0.5 * (low + high)
        if np.all(np.abs(primary + middle * secondary) <= limits):
            low = middle
        else:
            high = middle
    return primary + low * secondary, scale


def exact_solve(A, b):
    """The minimum-norm solution, undamped, numpy's SVD: the reduced primary
    task while saturating (damped only where σ² < 1e-12 of the sum of A's
    squared entries: a direction lost)."""
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    lost = max(1e-12 * np.sum(A ** 2), 1e-300)  # σ², relative to A's size
    damping = MAX_DAMPING ** 2 * np.maximum(0.0, 1.0 - s ** 2 / lost)
    qdot = Vt.T @ (s / (s ** 2 + damping) * (U.T @ b))
    keep = s ** 2 > 1e-12 * max(s.max() ** 2, 1.0)
    return qdot, s, damping, Vt[keep]


def strict_solve(primary, secondary, held, speed, solve=svd_damped_solve):
    """q̇ for primary rows (by ``solve``) then secondary rows in their null
    space, the held joints' columns out and their speeds on the right; the
    primary part and the whole, and the primary's singular values and
    dampings."""
    free = ~held
    qdot = np.where(held, speed, 0.0)
    A, b = primary[:, 1:][:, free], primary[:, 0] - primary[:, 1:] @ qdot
    qdot[free], sigma, damping, basis = solve(A, b)
    whole = qdot.copy()
    if len(secondary):
        A2 = secondary[:, 1:][:, free]
        residual = secondary[:, 0] - secondary[:, 1:] @ qdot
        z, _, _, _ = svd_damped_solve(A2 - (A2 @ basis.T) @ basis, residual)
        whole[free] += z - basis.T @ (basis @ z)
    return qdot, whole, sigma, damping


def largest_scale(q0, q1, held, limits):
    """The largest s in [0, 1] with q0 + s (q1 − q0) within the limits on
    the free joints, and the joint that sets it (None: s = 1); s −1 when
    none."""
    lowest, highest, critical = 0.0, 1.0, None
    for c in np.flatnonzero(~held):
        dq = q1[c] - q0[c]
        if dq == 0.0:
            if abs(q0[c]) > limits[c]:
                return -1.0, None
            continue
        ends = sorted(((-limits[c] - q0[c]) / dq, (limits[c] - q0[c]) / dq))
        lowest = max(lowest, ends[0])
        if ends[1] < highest:
            highest, critical = ends[1], c
    return (highest, critical) if lowest <= highest else (-1.0, None)


def saturated_in_null_space(primary, secondary, limits):
    """Saturation in the null space (Flacco et al. 2015, algorithm 1 with
    the task scaling): the joint that limits the primary task's scale most
    held at its limit, the task solved again (exactly) with the others
    while it keeps its rank; the best scale's held joints, the secondary
    part then yielding (bisection). Returns q̇ and the primary's scale."""
    n = primary.shape[1] - 1
    held, speed = np.zeros(n, bool), np.zeros(n)
    best = (-1.0, held.copy(), speed.copy())
    alone = np.zeros((0, n + 1))
    for _ in range(n + 1):
        q1, _, _, damping = strict_solve(primary, alone, held, speed,
                                         exact_solve)
        unscaled = primary.copy()
        unscaled[:, 0] = 0.0
        q0, _, _, _ = strict_solve(unscaled, alone, held, speed, exact_solve)
        if np.any(damping > 0) or len(damping) < len(primary):
            break
        scale, critical = largest_scale(q0, q1, held, limits)
        if scale > best[0]:
            best = (scale, held.copy(), speed.copy())
        if critical is None:
            break
        held[critical] = True
        speed[critical] = limits[critical] * (1 if q1[critical] > q0[critical]
                                              else -1)
    scale, held, speed = best
    primary = primary.copy()
    primary[:, 0] *= scale
    part, whole, _, _ = strict_solve(primary, secondary, held, speed,
                                     exact_solve)
    low, high = 0.0, 1.0
    for _ in range(80):
        middle = 0.5 * (low + high)
        if np.all(np.abs(part + middle * (whole - part)) <= limits):
            low = middle
        else:
            high = middle
    return part + low * (whole - part), scale


def reference_jinv(table, row_scale, limits, primary_rows):
    """The documented jinv, written with numpy's SVD: weighted (all rows
    primary) or strict (the rest solved in the primary null space); within
    the speed limits as it is, else saturation in the null space where the
    primary task is solved exactly (no more rows than joints, nothing
    damped) when that scales the task less, else the primary part scaled
    whole only when alone too fast and the secondary part yielding first;
    returns q̇, the singular values and the scale the primary part took."""
    scaled = table * row_scale[:, None]
    primary = scaled[:primary_rows][scaled[:primary_rows].any(axis=1)]
    secondary = scaled[primary_rows:][scaled[primary_rows:].any(axis=1)]
    n = table.shape[1] - 1
    if not len(primary):
        return np.zeros(n), np.zeros(0), 1.0
    none = np.zeros(n, bool)
    qdot, whole, sigma, damping = strict_solve(primary, secondary, none,
                                               np.zeros(n))
    if np.all(np.abs(whole) <= limits):
        return whole, sigma, 1.0
    scaled, whole_scale = within_limits(qdot, whole - qdot, limits)
    if not np.any(damping > 0) and len(primary) <= n:
        limited, scale = saturated_in_null_space(primary, secondary, limits)
        if scale > whole_scale:
            return limited, sigma, scale
    return scaled, sigma, whole_scale


def random_table(rng, rows, n, zero_rows=0, rank=None):
    A = rng.normal(size=(rows, n)) * rng.choice([1.0, 300.0], size=(rows, 1))
    if rank is not None:  # rows that are combinations of `rank` rows
        A = rng.normal(size=(rows, rank)) @ A[:rank]
    b = rng.normal(size=rows) * 5.0
    table = np.c_[b, A]
    table[rng.choice(rows, size=zero_rows, replace=False)] = 0.0
    return table


CASES = [  # rows, n, zero rows, rank, primary rows (rows: weighted)
    (1, 7, 0, None, 1), (6, 7, 0, None, 6), (13, 7, 7, None, 13),
    (13, 7, 0, None, 13), (7, 7, 0, None, 7), (40, 7, 5, None, 40),
    (100, 7, 0, None, 100), (6, 7, 0, 4, 6), (4, 3, 0, None, 4),
    (12, 9, 2, None, 12), (20, 15, 0, 8, 20),
    (13, 7, 0, None, 6), (13, 7, 3, None, 6), (10, 7, 0, 3, 3),
    (100, 7, 20, None, 6), (9, 9, 0, None, 4), (6, 7, 0, 4, 4),
]


@pytest.mark.parametrize("rows, n, zero_rows, rank, primary_rows", CASES)
def test_jinv_solve_matches_numpy_svd(rows, n, zero_rows, rank,
                                      primary_rows):
    rng = np.random.default_rng(rows * 100 + n + primary_rows)
    limits = rng.uniform(0.5, 3.0, n)
    for _ in range(20):
        table = random_table(rng, rows, n, zero_rows, rank)
        row_scale = rng.choice([1.0, 200.0], size=rows)
        expected, sigma, expected_scale = reference_jinv(table, row_scale,
                                                         limits,
                                         primary_rows)
        qdot = np.empty(n)
        spectrum = np.empty(2 * n)
        scale, count, _ = _kernels.jinv_solve(
            table.ravel(), row_scale, 1.0 / limits, THRESHOLD ** -2,
            MAX_DAMPING ** 2, primary_rows, qdot, spectrum, None, None, 1.0)
        # The Gram matrix squares the condition number: where singular
        # values are exactly zero (rank-deficient tasks), their directions
        # come out at √ε·σ_max instead, a part in 10⁵ of the damped answer.
        tolerance = 1e-7 if rank is None else 1e-5
        assert np.linalg.norm(qdot - expected) <= tolerance * np.linalg.norm(
            expected)
        # Without the spectrum, a task far from singular (every σ ≥ σ₀) is
        # solved by Cholesky instead: the same answer.
        undamped = np.empty(n)
        _kernels.jinv_solve(table.ravel(), row_scale, 1.0 / limits,
                            THRESHOLD ** -2, MAX_DAMPING ** 2, primary_rows,
                            undamped, None, None, None, 1.0)
        assert np.linalg.norm(undamped - expected) <= (
            tolerance * np.linalg.norm(expected))
        assert count == min(len(sigma), n)
        np.testing.assert_allclose(np.sqrt(spectrum[:count]), sigma[:count],
                                   rtol=1e-8, atol=1e-7 * sigma.max())
        assert np.all(spectrum[count:n] == 0.0)
        assert scale == pytest.approx(expected_scale, rel=tolerance)


def test_jinv_solve_near_singular_is_accurate_and_damped():
    # Singular values from 1e4 down to 1e-3: the eigen solve of the Gram
    # matrix keeps the small ones to the rounding of the large.
    rng = np.random.default_rng(3)
    U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    V, _ = np.linalg.qr(rng.normal(size=(7, 7)))
    sigma = np.array([1e4, 3e3, 500.0, 40.0, 5.0, 1e-3])
    A = U @ np.diag(sigma) @ V[:6]
    table = np.c_[rng.normal(size=6), A]
    expected, _, _ = reference_jinv(table, np.ones(6), np.full(7, 1e9), 6)
    qdot, spectrum = np.empty(7), np.empty(14)
    _kernels.jinv_solve(table.ravel(), np.ones(6), np.full(7, 1e-9),
                        THRESHOLD ** -2, MAX_DAMPING ** 2, 6, qdot, spectrum,
                        None, None, 1.0)
    np.testing.assert_allclose(qdot, expected, rtol=1e-9)
    np.testing.assert_allclose(np.sqrt(spectrum[:5]), sigma[:5], rtol=1e-9)
    assert np.sqrt(spectrum[5]) < 1e-2
    # The direction of σ = 1e-3 is damped to nearly nothing: bounded.
    assert np.abs(qdot).max() < 1.0


def test_jinv_solve_nonfinite_table_gives_zero_and_a_fault():
    table = np.zeros((6, 8))
    table[2, 3] = np.nan
    qdot = np.ones(7)
    scale, count, clamped = _kernels.jinv_solve(
        table.ravel(), np.ones(6), 1.0 / VELOCITY_LIMITS, 1.0, 1.0, 6, qdot,
        None, None, None, 1.0)
    assert (scale, count, clamped) == (0.0, -1, 0)
    assert np.all(qdot == 0.0)


def test_jacobian_inverse_uses_the_strict_kernel_path():
    rng = np.random.default_rng(5)
    jinv = JacobianInverse(priority="strict")
    table = random_table(rng, 13, 7)
    expected, _, _ = reference_jinv(table, default_row_scale(13),
                                 VELOCITY_LIMITS, 6)
    np.testing.assert_allclose(jinv.solve(table.ravel()), expected,
                               rtol=1e-8)


# -------------------------------------------------------------- frm_ctrl --

def rotation(rpy):
    return RollPitchYaw(rpy).ToRotationMatrix().matrix()


def drake_log(R):
    aa = RotationMatrix(R).ToAngleAxis()
    return aa.axis() * aa.angle()


@pytest.mark.parametrize("angle", [1e-10, 1e-6, 0.3, 2.0, 2.7, 2.9,
                                   np.pi - 1e-4, np.pi - 1e-9])
def test_frame_control_rotation_error_matches_drake_angle_axis(angle):
    rng = np.random.default_rng(int(angle * 1e3))
    for _ in range(10):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R_cur = rotation(rng.uniform(-np.pi, np.pi, 3))
        R_ref = RotationMatrix(AngleAxis(angle, axis)).matrix() @ R_cur
        ref = np.r_[R_ref.reshape(-1), 0.0, 0.0, 0.0]
        cur = np.r_[R_cur.reshape(-1), 0.0, 0.0, 0.0]
        vel = np.empty(6)
        # k_pv 1, no saturation: vel[3:] is the rotation error log itself.
        _kernels.frame_control(ref, cur, FRAME_CONTROL.vector(
            k_pv=1.0, v_m=1e9, k_pr=200.0), 1.0, vel)
        np.testing.assert_allclose(vel[3:], drake_log(R_ref @ R_cur.T),
                                   atol=1e-9)
        np.testing.assert_allclose(vel[3:], angle * axis, atol=1e-8)


def test_frame_control_exact_half_turn_is_a_half_turn_about_the_axis():
    for axis in np.eye(3).tolist() + [[0.6, 0.8, 0.0], [0.0, -0.6, 0.8]]:
        axis = np.asarray(axis)
        R = RotationMatrix(AngleAxis(np.pi, axis)).matrix()
        vel = np.empty(6)
        _kernels.frame_control(np.r_[R.reshape(-1), 0, 0, 0],
                               np.r_[np.eye(3).reshape(-1), 0, 0, 0],
                               FRAME_CONTROL.vector(k_pv=1.0, v_m=1e9,
                                                    k_pr=200.0), 1.0, vel)
        assert np.linalg.norm(vel[3:]) == pytest.approx(np.pi)
        assert abs(vel[3:] @ axis) == pytest.approx(np.pi)  # ±axis


# ------------------------------------------------------------ integrator --

def reference_step(q, v_prev, v, q_max, v_max, a_max, dt):
    """vel_7dof's documented step, in numpy."""
    v = np.zeros_like(v) if not np.isfinite(v).all() else v
    v = np.clip(v, -v_max, v_max)
    if a_max is not None:
        v = np.clip(v, v_prev - a_max * dt, v_prev + a_max * dt)
        v = np.minimum(v, stopping_speed(q_max - q, a_max, dt))
        v = np.maximum(v, -stopping_speed(q_max + q, a_max, dt))
    q_next = np.clip(q + dt * v, np.minimum(-q_max, q), np.maximum(q_max, q))
    return q_next, (q_next - q) / dt


@pytest.mark.parametrize("accelerated", [False, True])
def test_integrate_joints_matches_numpy(accelerated):
    rng = np.random.default_rng(7 + accelerated)
    q_max = POSITION_LIMITS - 0.05
    a_max = ACCELERATION_LIMITS if accelerated else None
    for _ in range(300):
        # Some starts beyond the narrowed limits, some commands past them.
        q = rng.uniform(-1.02, 1.02) * POSITION_LIMITS
        v_prev = rng.uniform(-1, 1, 7) * VELOCITY_LIMITS
        v = rng.uniform(-2, 2, 7) * VELOCITY_LIMITS
        if rng.random() < 0.1:
            v[rng.integers(7)] = rng.choice([np.nan, np.inf])
        dt = rng.choice([1e-3, 5e-3])
        q_next, v_next = np.empty(7), np.empty(7)
        _kernels.integrate_joints(q, v_prev, v, q_max, VELOCITY_LIMITS, a_max,
                                  dt, q_next, v_next)
        expected_q, expected_v = reference_step(q, v_prev, v, q_max,
                                                VELOCITY_LIMITS, a_max, dt)
        np.testing.assert_allclose(q_next, expected_q, rtol=0, atol=1e-15)
        np.testing.assert_allclose(v_next, expected_v, rtol=1e-9, atol=1e-9)


def reference_servo_step(command, measured, servo, tau, dt, gain, limits):
    """servo_step in numpy: the first-order reference, exactly over dt,
    and the conditional, bounded integral."""
    q, v, integral = servo[:7], servo[7:14], servo[14:]
    u = command[7:]
    error = q - measured[:7]
    held = np.abs(error + integral) >= limits
    integral = np.where(held, integral,
                        np.clip(integral + gain * dt * error, -limits, limits))
    decay = np.exp(-dt / tau)
    q = q + dt * u + (v - u) * tau * (1 - decay)
    v = u + (v - u) * decay
    return np.r_[q, v, integral], np.r_[q + integral, v], (u - v) / tau


def test_servo_step_matches_numpy():
    rng = np.random.default_rng(11)
    limits = rng.uniform(1e-3, 1e-2, 7)
    for _ in range(300):
        command = np.r_[rng.uniform(-1, 1, 7), rng.uniform(-2, 2, 7)]
        measured = rng.uniform(-1, 1, 14)
        servo = np.r_[measured[:7] + rng.normal(0, 5e-3, 7),
                      rng.uniform(-2, 2, 7), rng.uniform(-1.2, 1.2, 7) * limits]
        expected = reference_servo_step(command, measured, servo, 0.015,
                                        1e-3, 10.0, limits)
        desired, acceleration = np.empty(14), np.empty(7)
        _kernels.servo_step(command, measured, servo, 0.015, 1e-3, 10.0,
                            limits, desired, acceleration)
        for got, want in zip((servo, desired, acceleration), expected):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)


# ---------------------------------------------------------------- guard --

def drake_damper_rows(plant, plant_context, inspector, witness, geometries,
                      safety, rate):
    """[bound, ∂ḋ/∂q̇] per pair from Drake's translational Jacobians of the
    kernel's witness points and normal (mm/s, mm per rad)."""
    rows = []
    world = plant.world_frame()
    for w in witness:
        d, p_A, p_B = w[1], w[2:5] / 1000, w[5:8] / 1000
        normal = (p_A - p_B) / (d / 1000)
        row = np.zeros(plant.num_velocities())
        for geometry, point, sign in zip(geometries[int(w[0])], (p_A, p_B),
                                         (1.0, -1.0)):
            body = plant.GetBodyFromFrameId(inspector.GetFrameId(geometry))
            p_BC = body.EvalPoseInWorld(plant_context).inverse() @ point
            J = plant.CalcJacobianTranslationalVelocity(
                plant_context, JacobianWrtVariable.kV, body.body_frame(),
                p_BC, world, world)
            row += sign * (normal @ J)
        rows.append(np.r_[-(d - safety) * rate, 1000 * row])
    return np.array(rows).reshape(-1, plant.num_velocities() + 1)


def point_distances(points, shape):
    """Signed distances (m) of points (k × 3, in the shape's frame) to a
    Drake Sphere, Capsule, Box or Cylinder, in closed form."""
    if isinstance(shape, Box):
        h = np.array([shape.width(), shape.depth(), shape.height()]) / 2
        outside = np.linalg.norm(points - np.clip(points, -h, h), axis=1)
        return np.where(outside > 0, outside,
                        np.max(np.abs(points) - h, axis=1))
    if isinstance(shape, Cylinder):
        side = np.hypot(points[:, 0], points[:, 1]) - shape.radius()
        cap = np.abs(points[:, 2]) - shape.length() / 2
        outside = np.hypot(np.maximum(side, 0), np.maximum(cap, 0))
        return np.where((side > 0) | (cap > 0), outside,
                        np.maximum(side, cap))
    half = shape.length() / 2 if isinstance(shape, Capsule) else 0.0
    core = np.clip(points[:, 2], -half, half)
    along = np.column_stack([np.zeros_like(core), np.zeros_like(core), core])
    return np.linalg.norm(points - along, axis=1) - shape.radius()


def sampled_distance(inspector, pair, poses, samples=20001):
    """The signed distance (mm) of a pair whose first shape is a sphere or
    capsule, by 20,001 points along that shape's core, and its error bound:
    never below the true distance, above it by at most half the points'
    spacing (a signed distance changes no faster than the point moves)."""
    (a, b), (X_WA, X_WB) = pair, poses
    shape_a = inspector.GetShape(a)
    half = shape_a.length() / 2 if isinstance(shape_a, Capsule) else 0.0
    core = np.linspace(-half, half, samples)
    points = np.column_stack([np.zeros(samples), np.zeros(samples), core])
    in_b = (X_WB.inverse() @ X_WA).multiply(points.T).T
    return (1000 * (point_distances(in_b, inspector.GetShape(b)).min()
                    - shape_a.radius()), 1000 * half / (samples - 1))


def random_world(rng):
    """A moved base, a tool, and obstacles of every kind the scenario has."""
    base = RigidTransform(RollPitchYaw(rng.uniform(-0.5, 0.5, 3)),
                          rng.uniform(-0.3, 0.3, 3))
    tool = RigidTransform(RollPitchYaw(rng.uniform(-1, 1, 3)),
                          [0.0, 0.0, rng.uniform(0.06, 0.2)])
    shapes = [Box(*rng.uniform(0.05, 0.4, 3)), Sphere(rng.uniform(0.03, 0.2)),
              Cylinder(rng.uniform(0.03, 0.2), rng.uniform(0.05, 0.5)),
              Box(*rng.uniform(0.05, 0.4, 3))]
    obstacles = [(f"obstacle{i}", shape, base @ RigidTransform(
        RollPitchYaw(rng.uniform(-3, 3, 3)), rng.uniform(-0.8, 0.8, 3)))
        for i, shape in enumerate(shapes)]
    return MakePa10Model(base_in_world=base, tool=tool, obstacles=obstacles)


@pytest.mark.parametrize("seed", range(4))
def test_clearance_rows_against_sampling_drake_and_its_jacobians(seed):
    """The guard's distances, witness points and rows at random postures of
    random worlds (a moved base, a tool, boxes, a sphere, a cylinder): the
    distances against a sampled reference (within its error bound) and against
    SceneGraph's ComputeSignedDistancePairwiseClosestPoints (the same pairs;
    the same distance to 0.1 mm where apart, Drake's GJK being approximate;
    where they overlap, the kernel's deepest-point depth is never deeper
    than Drake's penetration depth), the witness points on the shapes'
    surfaces, and the rows against Drake's Jacobians of those points."""
    rng = np.random.default_rng(seed)
    model = random_world(rng)
    plant, scene_graph = model.plant, model.scene_graph
    influence, safety, rate = 150.0, 20.0, 5.0
    guard = CollisionGuard(plant, scene_graph, JacobianInverse(),
                           safety_distance=safety,
                           influence_distance=influence)
    inspector = scene_graph.model_inspector()
    geometries = guard._pair_geometries
    plant_context = plant.CreateDefaultContext()
    graph_context = scene_graph.CreateDefaultContext()
    rows = np.empty((len(geometries), 8))
    witness = np.empty((len(geometries), 8))
    compared = {"apart": 0, "overlapping": 0}
    worst = {"sampled": 0.0, "drake": 0.0}
    for _ in range(25):
        q = rng.uniform(-0.9, 0.9, 7) * POSITION_LIMITS
        plant.SetPositions(plant_context, q)
        scene_graph.get_source_pose_port(plant.get_source_id()).FixValue(
            graph_context, plant.get_geometry_pose_output_port().Eval(
                plant_context))
        query = scene_graph.get_query_output_port().Eval(graph_context)
        vel = rng.uniform(-1, 1, 7)
        count, violated, nearest, least = _kernels.clearance_rows(
            guard._chain, q, guard._shapes, guard._pairs, influence, safety,
            rate, vel, rows, witness)
        # Pairs by their two geometries, in either order.
        ours = {frozenset(geometries[int(w[0])]): w for w in witness[:count]}
        drake = {frozenset((pair.id_A, pair.id_B)): 1000 * pair.distance
                 for pair in query.ComputeSignedDistancePairwiseClosestPoints(
                     influence / 1000)}
        borderline = {pair for pair, d in [*drake.items(), *(
            (pair, w[1]) for pair, w in ours.items())]
            if abs(d - influence) < 0.1}
        assert set(ours) - borderline == set(drake) - borderline
        for pair, w in ours.items():
            d = w[1]
            key = geometries[int(w[0])]  # the kernel's order: A, B
            poses = [query.GetPoseInWorld(g) for g in key]
            sampled, error = sampled_distance(inspector, key, poses)
            assert -1e-9 <= sampled - d <= error + 1e-9
            worst["sampled"] = max(worst["sampled"], sampled - d)
            # The witness points: d apart, and where the shapes are apart on
            # each surface.
            for geometry, X_WG, point in zip(key, poses, (w[2:5], w[5:8])):
                local = X_WG.inverse() @ (point / 1000)
                assert d <= 0 or abs(point_distances(
                    local[None], inspector.GetShape(geometry))[0]) < 1e-9
            assert np.linalg.norm(w[2:5] - w[5:8]) == pytest.approx(
                abs(d), abs=1e-9)
            if pair in drake:
                if d > 0:
                    # Both are distances between points on the surfaces:
                    # the kernel's is never the longer.
                    assert d <= drake[pair] + 1e-6
                    worst["drake"] = max(worst["drake"], drake[pair] - d)
                    compared["apart"] += 1
                else:
                    assert drake[pair] <= d + 0.01
                    compared["overlapping"] += 1
        apart = witness[:count][np.abs(witness[:count, 1]) > 1e-3]
        expected = drake_damper_rows(plant, plant_context, inspector, apart,
                                     geometries, safety, rate)
        np.testing.assert_allclose(
            rows[:count][np.abs(witness[:count, 1]) > 1e-3], expected,
            rtol=1e-9, atol=1e-9)
        movable = np.abs(rows[:count, 1:]).max(axis=1, initial=0) > 1e-6
        assert violated == np.sum(
            movable & (rows[:count, 1:] @ vel < rows[:count, 0] - 1e-9))
        assert nearest == (int(np.argmin(witness[:count, 1])) if count
                           else -1)
        assert least == (witness[nearest, 1] if count else influence)
    print(f"seed {seed}: {compared} pairs; sampled reference above the "
          f"kernel by at most {worst['sampled']:.1e} mm, Drake apart by at "
          f"most {worst['drake']:.3f} mm")
    assert compared["apart"] > 20


# ------------------------------------------------------------- refusals --

def test_kernels_refuse_wrong_buffers_by_name():
    frame = np.r_[np.eye(3).reshape(-1), 0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="in: expected 12 values, got 11"):
        _kernels.compose_frame(frame, frame[:11], np.empty(12))
    with pytest.raises(TypeError, match="in: expected float64"):
        _kernels.compose_frame(frame, frame.astype(np.float32), np.empty(12))
    read_only = np.empty(12)
    read_only.flags.writeable = False
    with pytest.raises(TypeError, match="out: expected a contiguous writable"):
        _kernels.compose_frame(frame, frame, read_only)
    with pytest.raises(ValueError, match="y_jacob: expected 104 values"):
        _kernels.jinv_solve(np.zeros(103), np.ones(13), np.ones(7), 1.0, 1.0,
                            13, np.empty(7), None, None, None, 1.0)
    with pytest.raises(ValueError, match="primary_rows must be in"):
        _kernels.jinv_solve(np.zeros(104), np.ones(13), np.ones(7), 1.0, 1.0,
                            0, np.empty(7), None, None, None, 1.0)
    with pytest.raises(ValueError, match="do not fit"):
        _kernels.weight_rows(np.empty(104), 10, 8, np.ones(7), np.ones(56))
    with pytest.raises(ValueError, match="X_BF: expected a 3 x 4"):
        _kernels.tool_kinematics(np.zeros((4, 4)), np.zeros((6, 7)), frame,
                                 np.empty(12), np.empty(42))
    with pytest.raises(ValueError, match="jacob: expected 6 x n values"):
        _kernels.jacobian_rows(frame, np.zeros(6), np.zeros(43),
                               np.empty(48))
    with pytest.raises(ValueError, match="jacob: expected 6 x n values"):
        _kernels.tool_kinematics(np.zeros((3, 4)), np.zeros((6, 7)), frame,
                                 np.empty(12), np.empty(41))
    with pytest.raises(ValueError, match="at least one joint"):
        _kernels.jinv_solve(np.zeros(13), np.ones(13), np.ones(0), 1.0, 1.0,
                            13, np.empty(0), None, None, None, 1.0)
    with pytest.raises(TypeError, match="takes 5 arguments"):
        _kernels.frame_control(frame, frame)
    with pytest.raises(ValueError, match="chain: expected n x 27 values"):
        _kernels.clearance_rows(np.zeros(26), np.zeros(1), np.zeros(0),
                                np.zeros(0), 100.0, 20.0, 10.0, np.zeros(1),
                                np.empty(0), np.empty(0))
    capsule = np.r_[-1.0, np.eye(3).ravel(), np.zeros(3), 1, 0.05, 0.1, 0]
    box = np.r_[-1.0, np.eye(3).ravel(), np.zeros(3), 2, 0.1, 0.1, 0.1]
    with pytest.raises(ValueError, match="shapes: expected m x 17"):
        _kernels.clearance_rows(np.zeros(27), np.zeros(1), capsule[:16],
                                np.zeros(0), 100.0, 20.0, 10.0, np.zeros(1),
                                np.empty(0), np.empty(0))
    with pytest.raises(ValueError, match="pair 0: a shape index out of "
                                         "range, or its first not a sphere"):
        _kernels.clearance_rows(np.zeros(27), np.zeros(1), np.r_[capsule, box],
                                np.array([1.0, 0.0]), 100.0, 20.0, 10.0,
                                np.zeros(1), np.empty(2), np.empty(8))
    with pytest.raises(ValueError, match="pair 0: a shape index out of"):
        _kernels.clearance_rows(np.zeros(27), np.zeros(1), np.r_[capsule, box],
                                np.array([0.0, 2.0]), 100.0, 20.0, 10.0,
                                np.zeros(1), np.empty(2), np.empty(8))
    # Angles not finite: no rows, no distance.
    count, violated, nearest, least = _kernels.clearance_rows(
        np.r_[np.eye(3).ravel(), np.zeros(3), 0, 0, 1, np.eye(3).ravel(),
              np.zeros(3)], np.array([np.nan]), np.r_[capsule, box],
        np.array([0.0, 1.0]), 100.0, 20.0, 10.0, np.zeros(1), np.empty(2),
        np.empty(8))
    assert (count, violated, nearest) == (-1, 0, -1) and np.isnan(least)
    with pytest.raises(ValueError, match="witness_out: expected 8 values"):
        _kernels.clearance_rows(np.zeros(27), np.zeros(1), np.r_[capsule, box],
                                np.array([0.0, 1.0]), 100.0, 20.0, 10.0,
                                np.zeros(1), np.empty(2), np.empty(7))


def test_jinv_solve_refuses_a_time_constant_not_above_zero():
    qdot = np.empty(7)
    with pytest.raises(ValueError, match="limit_time_constant must be > 0, "
                                         "got -0.5"):
        _kernels.jinv_solve(np.zeros(8), np.ones(1), np.ones(7), 1.0, 1.0, 1,
                            qdot, None, np.zeros(7), np.ones(7), -0.5)


def test_saturating_with_joints_held_at_a_position_limit_never_scales_less():
    # Joints held at a position limit can leave no scale of the task within
    # the others' speed limits: then the whole vector is scaled, as without
    # saturation in the null space (here k = 0.2).
    table = np.array([[-0.7, -2 / 3, 1.0, 0.0], [5.0, 0.0, 0.0, 1.0]])
    qdot = np.empty(3)
    scale, _, held = _kernels.jinv_solve(
        table.ravel(), np.ones(2), np.ones(3), 4.0, 1.0, 2, qdot, None,
        np.array([0.7, 1.999, 0.0]), np.array([1.0, 2.0, 10.0]), 1.0)
    assert scale == pytest.approx(0.2)
    np.testing.assert_allclose(qdot, [0.06, -0.1, 1.0], atol=1e-12)
    # Random tasks with joints near their limits: never a smaller scale
    # than scaling the whole vector.
    rng = np.random.default_rng(21)
    n, limits = 7, np.full(7, 1.0)
    position_limits = np.full(7, 2.0)
    checked = 0
    for _ in range(400):
        table = np.c_[rng.normal(size=6) * 30, rng.normal(size=(6, n)) * 10]
        th = rng.uniform(-2.0, 2.0, n)
        th[rng.integers(n)] = 1.999
        saturated, unsaturated = np.empty(n), np.empty(n)
        scale, _, _ = _kernels.jinv_solve(
            table.ravel(), np.ones(6), 1.0 / limits, THRESHOLD ** -2,
            MAX_DAMPING ** 2, 6, saturated, None, th, position_limits, 0.2)
        # The same with the speed limits far away: what is then scaled.
        _kernels.jinv_solve(
            table.ravel(), np.ones(6), 1e-9 / limits, THRESHOLD ** -2,
            MAX_DAMPING ** 2, 6, unsaturated, None, th, position_limits, 0.2)
        ratio = np.max(np.abs(unsaturated) / limits)
        if ratio <= 1.0:
            continue
        checked += 1
        assert 1.0 / ratio - 1e-9 <= scale <= 1.0
        assert np.all(np.abs(saturated) <= limits * (1 + 1e-12))
        assert np.all(np.isfinite(saturated))
    assert checked > 100
