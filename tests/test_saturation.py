"""jinv's saturation in the null space (Flacco, De Luca, Khatib, IEEE T-RO
2015) against a brute-force optimum: the largest task scale any joint
velocities within the speed limits achieve, a linear program Drake solves."""

import numpy as np
import pytest

from pydrake.solvers import ClarabelSolver, MathematicalProgram

from pa10drake import _kernels
from pa10drake.frames import pack_sequence
from pa10drake.pa10 import VELOCITY_LIMITS
from pa10drake.systems import ForwardKinematics, JacobianInverse
from pa10drake.rmrc.jacobian_inverse import DIAGNOSTICS_NAMES

D = {name: i for i, name in enumerate(DIAGNOSTICS_NAMES)}
ROW_SCALE = np.r_[1.0, 1.0, 1.0, 200.0, 200.0, 200.0]  # jinv's (mm per rad)


def jacobian(q):
    fk = ForwardKinematics()
    context = fk.CreateDefaultContext()
    fk.GetInputPort("th").FixValue(context, q)
    return fk.GetOutputPort("jacob").Eval(context).reshape(6, 7).copy()


def largest_task_scale(J, b, limits):
    """max s such that J q̇ = s b with |q̇| within the limits."""
    program = MathematicalProgram()
    qdot = program.NewContinuousVariables(7)
    scale = program.NewContinuousVariables(1)[0]
    program.AddLinearEqualityConstraint(
        np.c_[J, -b], np.zeros(6), np.r_[qdot, scale])
    program.AddBoundingBoxConstraint(-limits, limits, qdot)
    program.AddBoundingBoxConstraint(0.0, 1.0, scale)
    program.AddLinearCost([-1.0], [scale])
    result = ClarabelSolver().Solve(program)
    assert result.is_success()
    return result.GetSolution(scale)


def saturating_cases(count, seed):
    """Random postures away from singularities and hand velocities beyond
    what the joints can do at once."""
    rng = np.random.default_rng(seed)
    jinv = JacobianInverse(rows=6)
    while count:
        q = rng.uniform(-1.5, 1.5, 7)
        J = jacobian(q)
        v = rng.normal(size=6)
        b = np.r_[v[:3] / np.linalg.norm(v[:3]) * rng.uniform(200, 2000),
                  v[3:] * rng.uniform(0.2, 3.0)]
        sequence = pack_sequence(b, J)
        diagnostics = jinv.diagnostics(sequence)
        if diagnostics[D["damping"]] > 0:
            continue  # near a singularity: damped, scaled whole
        free = np.linalg.pinv(J * ROW_SCALE[:, None]) @ (b * ROW_SCALE)
        if np.max(np.abs(free) / VELOCITY_LIMITS) <= 1.0:
            continue  # within the limits: nothing to saturate
        plain = jinv.solve(np.r_[sequence])
        yield J, b, sequence, jinv, plain, diagnostics
        count -= 1


def test_saturation_in_the_null_space_reaches_the_largest_task_scale():
    exact = behind = 0
    worst = 0.0
    gained = []
    for J, b, sequence, jinv, qdot, diagnostics in saturating_cases(60, 1):
        scale = diagnostics[D["velocity_scale"]]
        # The hand moves along b, scaled, whatever the joints did.
        np.testing.assert_allclose(J @ qdot, scale * b,
                                   atol=1e-7 * np.abs(b).max())
        assert np.all(np.abs(qdot) <= VELOCITY_LIMITS * (1 + 1e-12))
        optimum = largest_task_scale(J * ROW_SCALE[:, None], b * ROW_SCALE,
                                     VELOCITY_LIMITS)
        assert scale <= optimum + 1e-6  # no scale beyond the optimum
        # Scaling the unsaturated solution whole (jinv before saturation in
        # the null space): never better.
        free = np.linalg.pinv(J * ROW_SCALE[:, None]) @ (b * ROW_SCALE)
        whole = min(1.0, 1.0 / np.max(np.abs(free) / VELOCITY_LIMITS))
        assert scale >= whole - 1e-9
        gained.append(scale - whole)
        if abs(scale - optimum) <= 1e-6:
            exact += 1
        else:
            behind += 1
            worst = max(worst, optimum - scale)
    print(f"\n  saturation in the null space, 60 saturating cases: "
          f"{exact} at the optimum scale (within 1e-6), {behind} behind it "
          f"(by at most {worst:.3f}); over scaling the whole vector the "
          f"scale gained up to {max(gained):.3f} (median "
          f"{np.median(gained):.3f})")
    assert exact >= 0.9 * (exact + behind)
    assert max(gained) > 0.1


def test_the_issues_case_a_task_the_null_space_can_take_is_not_scaled():
    # Found by searching random postures: a hand velocity whose plain
    # solution drives one joint just past its speed limit, which the
    # null space takes over in full.
    for J, b, sequence, jinv, qdot, diagnostics in saturating_cases(400, 5):
        free = np.linalg.pinv(J * ROW_SCALE[:, None]) @ (b * ROW_SCALE)
        ratio = np.max(np.abs(free) / VELOCITY_LIMITS)
        optimum = largest_task_scale(J * ROW_SCALE[:, None], b * ROW_SCALE,
                                     VELOCITY_LIMITS)
        if 1.0 < ratio < 1.05 and optimum == pytest.approx(1.0, abs=1e-9):
            break
    else:
        pytest.fail("no such case among 400")
    assert diagnostics[D["velocity_scale"]] == 1.0
    assert diagnostics[D["limit_held"]] >= 1
    np.testing.assert_allclose(J @ qdot, b, atol=1e-7 * np.abs(b).max())


def test_nothing_saturating_changes_no_bit():
    # Within the speed limits the solve is the one without any limits.
    rng = np.random.default_rng(7)
    compared = 0
    # Strict with a joint task; weighted with the hand's six rows alone
    # (with joint rows, thirteen rows for seven joints, weighted mixing
    # never saturates in the null space: it scales the whole vector).
    for primary_rows, joint_weight in ((6, 0.3), (13, None)):
        for _ in range(200):
            q = rng.uniform(-1.5, 1.5, 7)
            J = jacobian(q)
            b = np.r_[rng.normal(size=3) * 100, rng.normal(size=3) * 0.3]
            joint = (np.zeros(56) if joint_weight is None else pack_sequence(
                rng.normal(size=7) * 0.2, np.eye(7) * joint_weight))
            sequence = np.r_[pack_sequence(b, J), joint]
            limited, unlimited = np.empty(7), np.empty(7)
            for out, inverse_limits in ((limited, 1.0 / VELOCITY_LIMITS),
                                        (unlimited, np.zeros(7))):
                _kernels.jinv_solve(
                    sequence, np.r_[ROW_SCALE, [200.0] * 7], inverse_limits,
                    20.0 ** -2, 20.0 ** 2, primary_rows, out, None, None,
                    None, 0.2)
            if np.all(np.abs(unlimited) <= VELOCITY_LIMITS):
                assert limited.tobytes() == unlimited.tobytes()
                compared += 1
    assert compared > 200


def test_strict_priority_holds_while_saturating():
    # A secondary joint task never changes the hand's velocity, saturation
    # included: it yields to the bounds first.
    strict = JacobianInverse(priority="strict")
    rng = np.random.default_rng(11)
    saturated = 0
    for J, b, sequence, _, _, _ in saturating_cases(60, 11):
        joint = rng.normal(size=7) * VELOCITY_LIMITS * 0.5
        alone = strict.solve(np.r_[sequence, np.zeros(56)])
        both = strict.solve(np.r_[sequence,
                                  pack_sequence(joint, 0.3 * np.eye(7))])
        np.testing.assert_allclose(J @ both, J @ alone,
                                   atol=1e-7 * np.abs(J @ alone).max())
        assert np.all(np.abs(both) <= VELOCITY_LIMITS * (1 + 1e-12))
        saturated += strict.diagnostics(
            np.r_[sequence, np.zeros(56)])[D["limit_held"]] > 0
    assert saturated >= 30
