"""jinv that keeps to the joint limits (``position_limits``, scenario
``jinv: {joint_limits: true}``): the bounds on each joint's speed, the
re-solve with the others when a joint is held, and the closed loop reaching
a pose through the redundancy that plain jinv stops short of."""

import numpy as np
import pytest

from pydrake.math import RollPitchYaw, RotationMatrix

from pa10drake.frames import pack_sequence
from pa10drake.pa10 import POSITION_LIMITS, VELOCITY_LIMITS
from pa10drake.scenario import JointLimits, LoadScenario, Pose
from pa10drake.systems import ForwardKinematics, JacobianInverse
from pa10drake.rmrc.jacobian_inverse import DIAGNOSTICS_NAMES, \
    DiagnosticsNames, default_row_scale

D = {name: i for i, name in enumerate(DIAGNOSTICS_NAMES)}

from test_kernels import svd_damped_solve
from test_robustness import bare_scenario, run, speeds

TAU = 0.2
LIMITS = POSITION_LIMITS - np.deg2rad(1.0)


def jacobian(q):
    fk = ForwardKinematics()
    context = fk.CreateDefaultContext()
    fk.GetInputPort("th").FixValue(context, q)
    return fk.GetOutputPort("jacob").Eval(context).reshape(6, 7)


def speed_bounds(q):
    return (np.minimum((-LIMITS - q) / TAU, 0.0),
            np.maximum((LIMITS - q) / TAU, 0.0))


def test_ports_and_refusals():
    assert not JacobianInverse().HasInputPort("th")
    jinv = JacobianInverse(position_limits=LIMITS)
    assert jinv.HasInputPort("th")
    np.testing.assert_array_equal(jinv.position_limits(), LIMITS)
    assert JacobianInverse().position_limits() is None
    with pytest.raises(ValueError, match="position_limits must be 7"):
        JacobianInverse(position_limits=LIMITS[:6])
    with pytest.raises(ValueError, match="position_limits must be 7"):
        JacobianInverse(position_limits=-LIMITS)
    with pytest.raises(ValueError, match="limit_time_constant"):
        JacobianInverse(position_limits=LIMITS, limit_time_constant=0.0)
    with pytest.raises(ValueError, match="pass th"):
        jinv.solve(np.zeros(13 * 8))


def test_far_from_the_limits_nothing_changes():
    rng = np.random.default_rng(1)
    plain = JacobianInverse(rows=6)
    limited = JacobianInverse(rows=6, position_limits=LIMITS)
    for _ in range(20):
        q = rng.uniform(-0.5, 0.5, 7) * LIMITS
        b = np.r_[rng.uniform(-50, 50, 3), rng.uniform(-0.1, 0.1, 3)]
        sequence = pack_sequence(b, jacobian(q))
        np.testing.assert_array_equal(limited.solve(sequence, q),
                                      plain.solve(sequence))


def test_near_a_limit_the_joint_is_held_and_the_others_take_over():
    rng = np.random.default_rng(2)
    jinv = JacobianInverse(rows=6, position_limits=LIMITS)
    held_cases = 0
    for _ in range(200):
        q = rng.uniform(-0.6, 0.6, 7) * LIMITS
        joint = rng.integers(7)
        q[joint] = rng.choice([-1, 1]) * LIMITS[joint] * rng.uniform(0.97, 1.0)
        J = jacobian(q)
        b = np.r_[rng.uniform(-100, 100, 3), rng.uniform(-0.3, 0.3, 3)]
        qdot = jinv.solve(pack_sequence(b, J), q)
        low, high = speed_bounds(q)
        assert np.all(qdot <= high + 1e-12) and np.all(qdot >= low - 1e-12)
        assert np.all(np.abs(qdot) <= VELOCITY_LIMITS * (1 + 1e-12))
        # Joints at a bound are held there; the rest solve what is left of
        # the task, exactly as the damped solve of the reduced problem
        # (when the task was not scaled down).
        held = np.isclose(qdot, high, rtol=0, atol=1e-12) | np.isclose(
            qdot, low, rtol=0, atol=1e-12)
        diagnostics = jinv.diagnostics(pack_sequence(b, J), q)
        reported = diagnostics[D["limit_held"]]
        # (A scaled task moves held joints off a bound.)
        unscaled = (np.max(np.abs(qdot) / VELOCITY_LIMITS) < 1 - 1e-9
                    and diagnostics[D["velocity_scale"]] == 1.0)
        if unscaled:
            assert reported == np.count_nonzero(held)
        if held.any() and unscaled:
            held_cases += 1
            scale = np.r_[1.0, 1.0, 1.0, 200.0, 200.0, 200.0]
            A = (J * scale[:, None])[:, ~held]
            rhs = (b - J[:, held] @ qdot[held]) * scale
            free, _, _, _ = svd_damped_solve(A, rhs)
            np.testing.assert_allclose(qdot[~held], free, rtol=1e-6,
                                       atol=1e-9)
    assert held_cases > 30


def test_a_start_beyond_a_limit_is_not_pushed_back():
    jinv = JacobianInverse(rows=6, position_limits=LIMITS)
    q = np.deg2rad([176.8, 30, 0, 60, 0, 30, 0])  # S1 beyond 176°
    J = jacobian(q)
    # A task S1 alone would do outward: S1 held still, not moved back.
    outward = jinv.solve(pack_sequence(0.5 * J[:, 0], J), q)
    assert outward[0] == 0.0
    # Inward is free.
    inward = jinv.solve(pack_sequence(-0.5 * J[:, 0], J), q)
    assert inward[0] < -0.1


def test_nonfinite_angles_give_zero():
    jinv = JacobianInverse(rows=6, position_limits=LIMITS)
    q = np.zeros(7)
    q[3] = np.nan
    sequence = pack_sequence(np.ones(6), jacobian(np.full(7, 0.3)))
    assert np.all(jinv.solve(sequence, q) == 0.0)
    assert jinv.diagnostics(sequence, q)[D["fault"]] == 1.0


def test_scenario_refuses_bad_joint_limit_settings():
    # (Bad margins and time constants: test_rmrc's field-naming test.)
    with pytest.raises(ValueError, match="mapping was expected.* 3"):
        LoadScenario(data="jinv: {joint_limits: 3}\n")
    with pytest.raises(ValueError, match="limit_margin_deg"):
        LoadScenario(data="jinv: {joint_limits: {limit_margin_deg: 1}}\n")


def pose_of(q_deg):
    fk = ForwardKinematics()
    context = fk.CreateDefaultContext()
    fk.GetInputPort("th").FixValue(context, np.deg2rad(q_deg))
    frame = fk.GetOutputPort("frame").Eval(context)
    rpy = RollPitchYaw(RotationMatrix(frame[:9].reshape(3, 3))).vector()
    return Pose(xyz_mm=frame[9:].tolist(), rpy_deg=np.rad2deg(rpy).tolist())


@pytest.mark.parametrize("kind", ["kinematic", "dynamic"])
def test_a_pose_past_a_joint_limit_is_reached_through_the_redundancy(kind):
    # The pose of S1 = 190° (limit 177°) from S1 = 170°: plain jinv stops
    # short against the limit (test_robustness); with the limits it turns
    # S3, E2 and W2 instead and arrives.
    scenario = bare_scenario([170, 30, 0, 60, 0, 30, 0],
                             pose_of([190, 30, 0, 60, 0, 30, 0]), kind)
    scenario.jinv.joint_limits = JointLimits()
    t, th, vel, state, _ = run(scenario, 8.0)
    arrived = np.flatnonzero(state == 1.0)
    assert arrived.size, "never arrived"
    assert state[-1] == 1.0
    margin_limit = POSITION_LIMITS - np.deg2rad(
        scenario.jinv.joint_limits.margin_deg)
    # The dynamic arm's servo settles onto its reference through its
    # integral action: to within a microradian, not to the bit.
    slack = 1e-9 if kind == "kinematic" else 1e-6
    assert np.all(np.abs(th) <= margin_limit[:, None] + slack)
    assert np.all(speeds(t, th) <= VELOCITY_LIMITS[:, None] * (1 + 1e-9))
    print(f"{kind} with joint limits: arrived at {t[arrived[0]]:.2f} s, "
          f"S1 at most {np.rad2deg(th[0].max()):.3f} deg")


def test_diagnostics_of_another_joint_count():
    # n_size 9: nine singular values, then the six named entries.
    jinv = JacobianInverse(n_size=9, rows=9, velocity_limits=np.ones(9),
                           position_limits=np.full(9, 2.0))
    names = DiagnosticsNames(9)
    assert jinv.GetOutputPort("diagnostics").size() == len(names) == 15
    rng = np.random.default_rng(4)
    table = np.c_[rng.normal(size=9), rng.normal(size=(9, 9)) * 300]
    out = dict(zip(names, jinv.diagnostics(table.ravel(), np.zeros(9))))
    sigma = np.linalg.svd(table[:, 1:] * default_row_scale(9)[:, None],
                          compute_uv=False)
    np.testing.assert_allclose([out[f"sigma_{i + 1}"] for i in range(9)],
                               sigma, rtol=1e-8)
    assert out["condition"] == pytest.approx(sigma[0] / sigma[-1], rel=1e-6)
    assert out["fault"] == 0.0 and out["limit_held"] == 0.0


def test_joint_velocity_bounds_are_the_ones_the_solve_keeps():
    # The collision guard's recovery bounds its joints with
    # joint_velocity_bounds: they must be the compiled solve's own.
    rng = np.random.default_rng(31)
    jinv = JacobianInverse(rows=6, position_limits=LIMITS)
    touched = 0
    for _ in range(200):
        q = rng.uniform(-1.0, 1.0, 7) * LIMITS
        J = jacobian(q)
        b = np.r_[rng.uniform(-3000, 3000, 3), rng.uniform(-6, 6, 3)]
        qdot = jinv.solve(pack_sequence(b, J), q)
        low, high = jinv.joint_velocity_bounds(q)
        assert np.all(qdot >= low - 1e-12) and np.all(qdot <= high + 1e-12)
        touched += np.any(np.isclose(qdot, low, rtol=0, atol=1e-12)
                          | np.isclose(qdot, high, rtol=0, atol=1e-12))
    assert touched > 150
    np.testing.assert_array_equal(
        JacobianInverse().joint_velocity_bounds(), (-VELOCITY_LIMITS,
                                                    VELOCITY_LIMITS))
