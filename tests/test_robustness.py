"""The worst moments of an RMRC loop: singular postures, unreachable
targets, joint limits, garbage, and the long run."""

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, seed, settings, strategies as st

from pydrake.systems.analysis import Simulator

from pa10drake.frames import compose_frames, frame_from_transform
from pa10drake.pa10 import POSITION_LIMITS, VELOCITY_LIMITS
from pa10drake.scenario import (
    DynamicArm, JointLimits, KinematicArm, LoadScenario, Pose, Posture)
from pa10drake.station import BuildRmrcDiagram
from pa10drake.systems import ForwardKinematics, FrameController, JacobianInverse

# CI runs a fixed, derandomized sample. `make soak` runs 10,000 closed-loop
# examples as ten processes of PA10_SOAK=1000, each with its own seed
# PA10_SOAK_SEED.
SOAK_EXAMPLES = int(os.environ.get("PA10_SOAK", "0"))
SOAK = SOAK_EXAMPLES > 0
SOAK_SEED = int(os.environ.get("PA10_SOAK_SEED", "0"))
COUNTS = {}


@pytest.fixture(scope="module", autouse=True)
def report_counts():
    yield
    for name, (tried, violations) in sorted(COUNTS.items()):
        print(f"\n{name}: {tried} examples tried, {violations} violations")


def count(name, violated):
    tried, violations = COUNTS.get(name, (0, 0))
    COUNTS[name] = (tried + 1, violations + int(violated))


def run(scenario, duration):
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(duration)
    context = simulator.get_context()

    def log(name):
        return build.loggers[name].FindLog(context)

    return (log("th").sample_times(), log("th").data(), log("vel").data(),
            log("state").data()[0], log("frame").data())


ARMS = {"kinematic": KinematicArm, "dynamic": DynamicArm}


def unguarded(scenario):
    """Without the collision guard and its table: the long and random runs
    here test RMRC itself (random bases would put the default table through
    the arm). Far from everything the guard changes no bit of q̇
    (test_collision), so the default tour's figures are the guarded ones."""
    scenario.obstacles = []
    scenario.collision = None


def bare_scenario(q0_deg, target, kind="kinematic"):
    scenario = LoadScenario()
    scenario.arm = ARMS[kind]()
    scenario.initial_joint_angles_deg = list(q0_deg)
    scenario.base_in_world = Pose()
    scenario.tool = Pose()
    scenario.target.poses = [target]
    scenario.obstacles = []  # the default table is under the default base
    return scenario


def within_limits(th):
    return np.all(np.abs(th) <= POSITION_LIMITS[:, None] + 1e-12)


def speeds(t, th):
    return np.abs(np.diff(th, axis=1)) / np.diff(t)


def test_singular_start_reaches_a_lateral_target_smoothly():
    # q = 0: the arm straight up, a singular posture.
    scenario = bare_scenario([0] * 7, Pose(xyz_mm=[300, 0, 1200]))
    t, th, vel, state, _ = run(scenario, 8.0)
    assert state[-1] == 1.0
    assert np.all(np.isfinite(vel))
    assert np.all(np.abs(vel) <= VELOCITY_LIMITS[:, None] * (1 + 1e-9))
    # Smooth: the commanded joint velocity changes by at most 0.1 rad/s in
    # any 1 ms step (no jumps as the singularity is left).
    jump = np.abs(np.diff(vel, axis=1)).max()
    print(f"singular start: largest step change of q̇ {jump:.4f} rad/s")
    assert jump < 0.1


def test_unreachable_target_rests_stretched_toward_it():
    target = Pose(xyz_mm=[3000, 0, 800], rpy_deg=[0, 90, 0])  # 3 m away
    scenario = bare_scenario([0, 30, 0, 60, 0, 30, 0], target)
    t, th, vel, state, frame = run(scenario, 15.0)
    last_second = t > t[-1] - 1.0
    mean_speed = speeds(t, th)[:, last_second[1:]].mean()
    print(f"boundary: mean joint speed over the last second {mean_speed:.2e}"
          f" rad/s, E1 {np.rad2deg(th[3, -1]):.2f} deg")
    assert mean_speed < 0.05
    assert state[-1] == 0.0
    assert within_limits(th)
    assert abs(th[3, -1]) < np.deg2rad(2.0)       # the elbow straight
    # Pointing at the target: the hand lies on the line from the shoulder.
    shoulder = np.array([0, 0, 317.0])
    to_target = np.array([3000, 0, 800.0]) - shoulder
    to_hand = frame[9:, -1] - shoulder
    cosine = to_hand @ to_target / np.linalg.norm(to_hand) / np.linalg.norm(
        to_target)
    assert cosine > 0.999


@pytest.mark.parametrize("kind", ["kinematic", "dynamic"])
def test_target_beyond_a_joint_limit_stops_short(kind):
    # The target lies where S1 would have to turn to 190 deg (limit 177).
    q_target = np.deg2rad([190, 30, 0, 60, 0, 30, 0])
    fk = ForwardKinematics()
    context = fk.CreateDefaultContext()
    fk.GetInputPort("th").FixValue(context, q_target)
    frame = fk.GetOutputPort("frame").Eval(context)
    R = frame[:9].reshape(3, 3)
    from pydrake.math import RollPitchYaw, RotationMatrix
    rpy = np.rad2deg(RollPitchYaw(RotationMatrix(R)).vector())
    target = Pose(xyz_mm=frame[9:].tolist(), rpy_deg=rpy.tolist())
    scenario = bare_scenario([170, 30, 0, 60, 0, 30, 0], target, kind)
    t, th, vel, state, _ = run(scenario, 6.0)
    assert within_limits(th)
    assert th[0].max() <= POSITION_LIMITS[0]
    last_second = t > t[-1] - 1.0
    v = speeds(t, th)[:, last_second[1:]]
    # Stopped, without oscillation: slow, and S1 no longer reversing.
    reversals = np.count_nonzero(np.diff(np.sign(np.diff(th[0, last_second])))
                                 != 0)
    print(f"{kind} joint limit: S1 ends {np.rad2deg(th[0, -1]):.3f} deg, "
          f"mean speed {v.mean():.2e} rad/s, S1 reversals {reversals}")
    assert v.mean() < 0.05
    assert reversals <= 2
    assert state[-1] == 0.0


def test_garbage_joint_task_holds_the_arm_still():
    scenario = LoadScenario()
    scenario.mixer.joint = [1.0] * 7
    build = BuildRmrcDiagram(scenario, log=True)
    context = build.diagram.CreateDefaultContext()
    source = build.systems.joint_task
    source.get_mutable_source_value(
        source.GetMyMutableContextFromRoot(context)).set_value(
            np.full(7, np.nan))
    Simulator(build.diagram, context).AdvanceTo(0.5)
    th = build.loggers["th"].FindLog(context).data()
    assert np.all(np.isfinite(th))
    np.testing.assert_array_equal(th[:, -1], scenario.initial_positions())


def test_nan_angles_raise_an_error_naming_system_and_port():
    fk = ForwardKinematics()
    context = fk.CreateDefaultContext()
    fk.GetInputPort("th").FixValue(context, np.full(7, np.inf))
    with pytest.raises(RuntimeError, match="pa10fk: input port 'th'"):
        fk.GetOutputPort("jacob").Eval(context)


# Component properties: cheap, so thousands of examples even in CI.
finite = st.floats(-1e4, 1e4, allow_nan=False)


@settings(max_examples=3000, derandomize=True, deadline=None)
@given(st.lists(finite, min_size=104, max_size=104),
       st.lists(st.sampled_from([0.0, 1e-9, 0.01, 1.0, 100.0]), min_size=13,
                max_size=13))
def test_jinv_output_always_finite_and_within_speed_limits(values, weights):
    table = np.array(values).reshape(13, 8) * np.array(weights)[:, None]
    qdot = JacobianInverse().solve(table.reshape(-1))
    violated = not (np.all(np.isfinite(qdot)) and np.all(
        np.abs(qdot) <= VELOCITY_LIMITS * (1 + 1e-12)))
    count("jinv random sequences", violated)
    assert not violated


@settings(max_examples=2000, derandomize=True, deadline=None)
@given(st.lists(finite, min_size=104, max_size=104),
       st.lists(st.sampled_from([0.0, 1e-9, 0.01, 1.0, 100.0]), min_size=13,
                max_size=13),
       st.lists(st.floats(-1.05, 1.05), min_size=7, max_size=7),
       st.sampled_from(["weighted", "strict"]))
def test_jinv_with_joint_limits_keeps_every_bound(values, weights, where,
                                                  priority):
    limits = POSITION_LIMITS - np.deg2rad(1.0)
    q = np.array(where) * limits   # some beyond the limits
    table = np.array(values).reshape(13, 8) * np.array(weights)[:, None]
    jinv = JacobianInverse(priority=priority, position_limits=limits)
    qdot = jinv.solve(table.reshape(-1), q)
    toward_upper = np.maximum((limits - q) / 0.2, 0.0)
    toward_lower = np.minimum((-limits - q) / 0.2, 0.0)
    violated = not (
        np.all(np.isfinite(qdot))
        and np.all(np.abs(qdot) <= VELOCITY_LIMITS * (1 + 1e-12))
        and np.all(qdot <= toward_upper + 1e-12)
        and np.all(qdot >= toward_lower - 1e-12))
    count("jinv with joint limits, random sequences and angles", violated)
    assert not violated


@settings(max_examples=2000, derandomize=True, deadline=None)
@given(st.lists(st.floats(-np.pi, np.pi), min_size=7, max_size=7),
       st.lists(st.floats(-np.pi, np.pi), min_size=7, max_size=7),
       st.floats(0.05, 5.0), st.floats(1.0, 2000.0), st.floats(1.0, 1000.0))
def test_frm_ctrl_speed_never_exceeds_v_m(q_ref, q_cur, k_pv, v_m, k_pr):
    fk = ForwardKinematics()
    fk_context = fk.CreateDefaultContext()
    frames = []
    for q in (q_ref, q_cur):
        fk.GetInputPort("th").FixValue(fk_context, q)
        frames.append(fk.GetOutputPort("frame").Eval(fk_context).copy())
    ctrl = FrameController()
    context = ctrl.CreateDefaultContext()
    ctrl.set_param(context, k_pv, v_m, k_pr)
    ctrl.GetInputPort("ref_frm").FixValue(context, frames[0])
    ctrl.GetInputPort("cur_frm").FixValue(context, frames[1])
    vel = ctrl.GetOutputPort("vel").Eval(context)
    combined = np.linalg.norm(np.r_[vel[:3], k_pr * vel[3:]])
    violated = not (np.all(np.isfinite(vel)) and combined <= v_m * (1 + 1e-9))
    count("frm_ctrl random frames and gains", violated)
    assert not violated


# One diagram per arm mode, reused: each example gets a fresh Context and
# sets its base, tool, gains, weights and target through the services (their
# values live in the Context), as a Monte-Carlo user would.
_CLOSED_LOOP_BUILDS = {}


def closed_loop_build(kind, joint_limits):
    key = (kind, joint_limits)
    if key not in _CLOSED_LOOP_BUILDS:
        scenario = LoadScenario()
        unguarded(scenario)
        scenario.arm = ARMS[kind]()
        scenario.jinv.joint_limits = JointLimits() if joint_limits else None
        _CLOSED_LOOP_BUILDS[key] = BuildRmrcDiagram(scenario, log=True)
    return _CLOSED_LOOP_BUILDS[key]



# The closed loop: random reachable targets, bases, tools, gains, weights.
CLOSED_LOOP_EXAMPLES = SOAK_EXAMPLES if SOAK else 150
angle = st.floats(-180.0, 180.0)


@seed(SOAK_SEED)
@settings(max_examples=CLOSED_LOOP_EXAMPLES, derandomize=not SOAK,
          deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    dq=st.lists(st.floats(-0.6, 0.6), min_size=7, max_size=7),
    base_xyz=st.lists(st.floats(-2000, 2000), min_size=3, max_size=3),
    base_rpy=st.lists(angle, min_size=3, max_size=3),
    tool_xyz=st.lists(st.floats(-200, 200), min_size=3, max_size=3),
    tool_rpy=st.lists(angle, min_size=3, max_size=3),
    k_pv=st.floats(0.1, 3.0), v_m=st.floats(20.0, 500.0),
    k_pr=st.floats(50.0, 500.0),
    joint_weight=st.sampled_from([0.0, 0.05, 0.3, 1.0]),
    joint_velocity=st.lists(st.floats(-1.0, 1.0), min_size=7, max_size=7),
    kind=st.sampled_from(["kinematic", "kinematic", "dynamic"]),
    joint_limits=st.booleans(),
)
def test_closed_loop_never_nan_never_past_a_limit(
        dq, base_xyz, base_rpy, tool_xyz, tool_rpy, k_pv, v_m, k_pr,
        joint_weight, joint_velocity, kind, joint_limits):
    build = closed_loop_build(kind, joint_limits)
    systems = build.systems
    root = build.diagram.CreateDefaultContext()

    def context_of(system):
        return system.GetMyMutableContextFromRoot(root)

    X_WB = frame_from_transform(
        Pose(xyz_mm=base_xyz, rpy_deg=base_rpy).transform())
    tool = frame_from_transform(
        Pose(xyz_mm=tool_xyz, rpy_deg=tool_rpy).transform())
    for system in (systems.coord_trans, systems.tr_jacob):
        system.set_trans(context_of(system), X_WB)
    systems.pa10fk.set_tool(context_of(systems.pa10fk), tool)
    systems.frm_ctrl.set_param(context_of(systems.frm_ctrl), k_pv, v_m, k_pr)
    systems.mixer.set_weight(context_of(systems.mixer), "joint", joint_weight)
    systems.joint_task.get_mutable_source_value(
        context_of(systems.joint_task)).set_value(np.asarray(joint_velocity))
    q0 = LoadScenario().initial_positions()
    q_target = np.clip(q0 + dq, -POSITION_LIMITS, POSITION_LIMITS)
    fk = ForwardKinematics(tool=tool)
    fk_context = fk.CreateDefaultContext()
    fk.GetInputPort("th").FixValue(fk_context, q_target)
    systems.move.com_move(context_of(systems.move), compose_frames(
        X_WB, fk.GetOutputPort("frame").Eval(fk_context)))
    Simulator(build.diagram, root).AdvanceTo(0.4)
    log = build.loggers["th"].FindLog(root)
    th = log.data()
    vel = build.loggers["vel"].FindLog(root).data()
    violated = not (
        np.all(np.isfinite(th)) and np.all(np.isfinite(vel))
        and within_limits(th)
        and np.all(speeds(log.sample_times(), th)
                   <= VELOCITY_LIMITS[:, None] * (1 + 1e-9))
        and np.all(np.abs(vel) <= VELOCITY_LIMITS[:, None] * (1 + 1e-9)))
    count(f"closed loop ({f'soak, seed {SOAK_SEED}' if SOAK else 'CI sample'})",
          violated)
    assert not violated


def test_default_tour_looped_for_an_hour_does_not_drift():
    scenario = LoadScenario()
    unguarded(scenario)
    scenario.target.loop = True
    # An hour of simulated time at a 10 ms control step (360,000 steps).
    scenario.time_step = 0.01
    duration = 3600.0
    t, th, vel, state, frame = run(scenario, duration)
    arrivals = np.flatnonzero(np.diff(state) > 0.5) + 1
    waypoints = np.array([frame_from_transform(w.transform())
                          for w in scenario.target.poses])
    n = len(waypoints)
    loops = len(arrivals) // n
    errors = []
    for k, i in enumerate(arrivals):
        errors.append(np.linalg.norm(frame[9:, i] - waypoints[k % n, 9:]))
    # The tool frame at each waypoint, loop after loop: its spread.
    spread = 0.0
    for k in range(n):
        at_k = frame[:, arrivals[k:loops * n:n]]
        spread = max(spread, np.ptp(at_k[9:], axis=1).max(),
                     200.0 * np.ptp(at_k[:9], axis=1).max())
    first = th[:, arrivals[:n]]
    last = th[:, arrivals[(loops - 1) * n:loops * n]]
    joint_drift = np.abs(last - first).max()
    print(f"hour loop: {loops} loops, {len(arrivals)} arrivals, worst tool "
          f"error at arrival {max(errors):.3f} mm, tool frame spread at the "
          f"waypoints over all loops {spread:.3f} mm; posture drift between "
          f"first and last loop {np.rad2deg(joint_drift):.1f} deg (RMRC "
          f"without a posture task wanders in the null space)")
    # Without joint limits in jinv the wandering arm spends much of the hour
    # with a joint clipped at its limit by the arm (56 % of the steps;
    # saturation in the null space, using the null space more, drifts
    # there sooner than scaling the whole vector did: 69 loops, against
    # 109); with jinv: {joint_limits: {}} none and 137 loops either way.
    assert loops >= 60
    assert max(errors) <= scenario.frm_ctrl.tolerance
    assert spread <= 2 * scenario.frm_ctrl.tolerance
    assert within_limits(th)


def test_posture_task_stops_the_null_space_drift():
    # The looped tour for ten minutes, with and without the posture task
    # (strict priority, nominal = the start posture).
    drifts = {}
    for posture in (False, True):
        scenario = LoadScenario()
        unguarded(scenario)
        scenario.target.loop = True
        scenario.time_step = 0.01
        if posture:
            scenario.joint_task = Posture(
                nominal_deg=list(scenario.initial_joint_angles_deg), gain=0.5)
            scenario.jinv.priority = "strict"
            scenario.mixer.joint = [1.0] * 7
        t, th, vel, state, frame = run(scenario, 600.0)
        arrivals = np.flatnonzero(np.diff(state) > 0.5) + 1
        n = len(scenario.target.poses)
        loops = len(arrivals) // n
        assert loops >= 15
        drifts[posture] = np.rad2deg(np.abs(
            th[:, arrivals[(loops - 1) * n:loops * n]]
            - th[:, arrivals[:n]]).max())
    print(f"posture drift over ten minutes: {drifts[False]:.1f} deg without "
          f"the posture task, {drifts[True]:.4f} deg with it")
    assert drifts[False] > 10.0
    assert drifts[True] < 0.5
