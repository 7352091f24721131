"""Solver diagnostics, strict task priority, the posture and elbow tasks."""

import numpy as np
import pytest

from pydrake.systems.analysis import Simulator

from dh_model import dh_flange_pose, rotation_log
from pa10drake.frames import compose_frames, frame_from_transform, pack_sequence
from pa10drake.pa10 import VELOCITY_LIMITS
from pa10drake.scenario import LoadScenario, Posture
from pa10drake.station import BuildRmrcDiagram
from pa10drake.systems import (
    ElbowSwivel, ForwardKinematics, JacobianInverse, PostureTask)
from pa10drake.rmrc.jacobian_inverse import (
    DIAGNOSTICS_NAMES, DIAGNOSTICS_SIZE)

S = np.diag([1, 1, 1] + [200.0] * 10)  # jinv's row scale (mm per rad)
D = {name: i for i, name in enumerate(DIAGNOSTICS_NAMES)}


def jacobian(q):
    fk = ForwardKinematics()
    context = fk.CreateDefaultContext()
    fk.GetInputPort("th").FixValue(context, q)
    return fk.GetOutputPort("jacob").Eval(context).reshape(6, 7).copy()


def test_diagnostics_match_an_independent_svd():
    rng = np.random.default_rng(4)
    for priority in ("weighted", "strict"):
        jinv = JacobianInverse(priority=priority)
        for _ in range(20):
            q = rng.uniform(-1.5, 1.5, 7)
            J = jacobian(q)
            w = rng.uniform(0.1, 1.0)
            A = np.vstack([J, w * np.eye(7)])
            b = np.r_[rng.normal(size=6), w * rng.normal(size=7) * 0.1]
            out = jinv.diagnostics(pack_sequence(b, A))
            assert out.size == DIAGNOSTICS_SIZE
            task = S @ A if priority == "weighted" else S[:6, :6] @ J
            sigma = np.linalg.svd(task, compute_uv=False)
            np.testing.assert_allclose(out[:sigma.size], sigma, rtol=1e-8,
                                       atol=1e-8 * sigma[0])
            assert out[D["condition"]] == pytest.approx(sigma[0] / sigma[-1],
                                                        rel=1e-6)
            assert out[D["manipulability"]] == pytest.approx(np.prod(sigma),
                                                             rel=1e-6)
            assert out[D["fault"]] == 0.0


def test_diagnostics_report_damping_scale_and_fault():
    jinv = JacobianInverse()
    J0 = jacobian(np.zeros(7))  # straight up: singular
    b = np.array([0, 0, 50.0, 0, 0, 0])
    seq = np.r_[pack_sequence(b, J0), np.zeros(56)]
    out = jinv.diagnostics(seq)
    assert out[D["damping"]] > 0 and out[D["sigma_6"]] < 1e-6
    J = jacobian(np.deg2rad([0, 30, 0, 90, 0, 60, 0]))
    fast = np.r_[pack_sequence([5000.0, 0, 0, 0, 0, 0], J), np.zeros(56)]
    out = jinv.diagnostics(fast)
    qdot = jinv.solve(fast)
    assert 0 < out[D["velocity_scale"]] < 1
    assert np.max(np.abs(qdot) / VELOCITY_LIMITS) == pytest.approx(1.0)
    assert out[D["damping"]] == 0.0
    bad = fast.copy()
    bad[3] = np.nan
    assert jinv.diagnostics(bad)[D["fault"]] == 1.0


def test_diagnostics_are_logged_by_sim(tmp_path):
    scenario = LoadScenario()
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(0.2)
    log = build.loggers["diagnostics"].FindLog(simulator.get_context()).data()
    assert log.shape[0] == DIAGNOSTICS_SIZE
    assert np.all(log[D["sigma_1"]] > 0)


def test_strict_priority_solves_the_hand_task_exactly():
    jinv = JacobianInverse(priority="strict")
    rng = np.random.default_rng(8)
    tried = 0
    while tried < 20:
        J = jacobian(rng.uniform(-1.2, 1.2, 7))
        b = rng.normal(size=6) * 2
        secondary = rng.normal(size=7) * 0.05
        alone_seq = np.r_[pack_sequence(b, J), np.zeros(56)]
        both_seq = np.r_[pack_sequence(b, J),
                         pack_sequence(secondary, np.eye(7))]
        # Only postures away from singularity, requests within the limits.
        if any(jinv.diagnostics(seq)[D["velocity_scale"]] < 1.0
               or jinv.diagnostics(seq)[D["limit_held"]] > 0
               or jinv.diagnostics(seq)[D["damping"]] > 0
               for seq in (alone_seq, both_seq)):
            continue
        tried += 1
        alone = jinv.solve(alone_seq)
        both = jinv.solve(both_seq)
        np.testing.assert_allclose(J @ both, J @ alone, atol=1e-9)
        assert np.linalg.norm(both - alone) > 1e-3  # the null space moved
    with pytest.raises(ValueError, match="priority"):
        JacobianInverse(priority="bogus")
    with pytest.raises(ValueError, match="primary_rows"):
        JacobianInverse(priority="strict", primary_rows=13)


def dh_jacobian(q, h=1e-6):
    """The flange Jacobian (mm/s and rad/s per rad/s, base frame) of the
    independent DH model, by central differences."""
    J = np.zeros((6, 7))
    for j in range(7):
        step = np.eye(7)[j] * h
        plus, minus = dh_flange_pose(q + step), dh_flange_pose(q - step)
        J[:3, j] = (plus[:3, 3] - minus[:3, 3]) / (2 * h)
        J[3:, j] = rotation_log(plus[:3, :3] @ minus[:3, :3].T) / (2 * h)
    return J


def test_strict_priority_keeps_the_hand_velocity_under_the_speed_limits():
    # The secondary task yields first: with the speed limits active, the
    # hand moves as it would without the secondary task, limits included.
    jinv = JacobianInverse(priority="strict")
    rng = np.random.default_rng(13)
    cases = {"at a limit, hand unscaled": 0, "primary scaled": 0, "free": 0}
    for _ in range(200):
        q = rng.uniform(-1.5, 1.5, 7)
        J = dh_jacobian(q)
        v = rng.normal(size=6)
        b = np.r_[v[:3] / np.linalg.norm(v[:3]) * rng.uniform(0, 50),
                  v[3:] * 0.05]
        if rng.uniform() < 0.2:
            b *= 40  # a hand request beyond the speed limits
        joint = 0.3 * rng.normal(size=7) * VELOCITY_LIMITS
        alone_seq = np.r_[pack_sequence(b, J), np.zeros(56)]
        both_seq = np.r_[pack_sequence(b, J),
                         pack_sequence(0.3 * joint, 0.3 * np.eye(7))]
        if jinv.diagnostics(alone_seq)[D["damping"]] > 0:
            continue  # near a singularity the hand task is damped anyway
        alone, both = jinv.solve(alone_seq), jinv.solve(both_seq)
        assert np.all(np.abs(both) <= VELOCITY_LIMITS * (1 + 1e-12))
        np.testing.assert_allclose(
            J @ both, J @ alone,
            atol=1e-9 * max(1.0, np.abs(J @ alone).max()))
        at_a_limit = np.max(np.abs(both) / VELOCITY_LIMITS) > 1 - 1e-9
        if jinv.diagnostics(both_seq)[D["velocity_scale"]] < 1.0:
            cases["primary scaled"] += 1
        elif at_a_limit:
            cases["at a limit, hand unscaled"] += 1
        else:
            cases["free"] += 1
    print(f"\n  strict priority under speed limits: {cases}")
    assert (cases["at a limit, hand unscaled"] >= 10
            and cases["primary scaled"] >= 10)


def hand_and_posture_errors(posture_on):
    scenario = LoadScenario()
    scenario.jinv.priority = "strict"
    # A nominal posture the arm can reach by self-motion alone: a step
    # along the null space of the (tool-point) Jacobian at the start.
    q0 = scenario.initial_positions()
    _, _, Vt = np.linalg.svd(jacobian(q0))
    scenario.joint_task = Posture(
        nominal_deg=np.rad2deg(q0 + 0.5 * Vt[-1]).tolist(), gain=0.2)
    scenario.mixer.joint = [1.0 if posture_on else 0.0] * 7
    q0 = scenario.initial_positions()
    fk = ForwardKinematics(tool=scenario.tool.transform())
    context = fk.CreateDefaultContext()
    fk.GetInputPort("th").FixValue(context, q0 + [0.05, -0.05, 0, 0.08, 0, 0,
                                                  0])
    target = compose_frames(frame_from_transform(
                                scenario.base_in_world.transform()),
                            fk.GetOutputPort("frame").Eval(context))
    build = BuildRmrcDiagram(scenario, log=True)
    root = build.diagram.CreateDefaultContext()
    move = build.systems.move
    move.com_move(move.GetMyMutableContextFromRoot(root), target)
    Simulator(build.diagram, root).AdvanceTo(3.0)
    frame = build.loggers["frame"].FindLog(root).data()
    th = build.loggers["th"].FindLog(root).data()
    hand = np.linalg.norm(frame[9:] - target[9:, None], axis=0)
    posture = np.linalg.norm(
        th - np.deg2rad(scenario.joint_task.nominal_deg)[:, None], axis=0)
    return hand, posture


def test_posture_task_under_strict_priority_leaves_the_hand_alone():
    hand_on, posture_on = hand_and_posture_errors(True)
    hand_off, posture_off = hand_and_posture_errors(False)
    # Equal to within 1e-6 of the starting error: what is left is the
    # second-order effect of a different joint path over 1 ms steps.
    difference = np.abs(hand_on - hand_off).max()
    print(f"strict priority: hand error differs by at most {difference:.2e} "
          f"mm ({difference / hand_on[0]:.1e} of the start error "
          f"{hand_on[0]:.1f} mm); posture error {posture_on[0]:.3f} → "
          f"{posture_on[-1]:.3f} rad (off: → {posture_off[-1]:.3f})")
    assert difference < 1e-6 * hand_on[0]
    assert hand_on[-1] < 0.1 * hand_on[0]
    assert posture_on[-1] < 0.8 * posture_on[0]
    assert posture_on[-1] < posture_off[-1] - 0.05


def test_posture_task_refuses_bad_values():
    with pytest.raises(ValueError, match="nominal"):
        PostureTask(nominal=np.full(7, 4.0))
    with pytest.raises(ValueError, match="gain"):
        PostureTask(gain=0.0)


def test_elbow_scenario_swings_the_elbow_with_the_hand_still():
    scenario = LoadScenario("diagrams/elbow_swing.yaml")
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(10.0)
    context = simulator.get_context()
    th = build.loggers["th"].FindLog(context).data()
    frame = build.loggers["frame"].FindLog(context).data()
    target = frame_from_transform(scenario.target.poses[0].transform())
    swivel = [ElbowSwivel.SwivelAngle(th[:, k])
              for k in range(0, th.shape[1], 50)]
    swing = np.rad2deg(np.ptp(swivel))
    hand = np.linalg.norm(frame[9:] - target[9:, None], axis=0).max()
    print(f"elbow swing {swing:.1f} deg, hand within {hand:.3f} mm")
    assert swing >= 60.0
    assert hand <= 1.0
