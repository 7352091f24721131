"""The RMRC components of DESIGN.md §5, each on its own: seed names, ports,
defaults, services and their refusals, Context independence, and behaviour
checked against independent computations (numpy, Drake's RigidTransform and
AngleAxis, hand-written closed loops)."""

import numpy as np
import pytest

from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.analysis import Simulator

from pa10drake.frames import (
    IDENTITY_FRAME, frame_from_transform, pack_sequence, transform_from_frame,
    unpack_sequence)
from pa10drake.pa10 import POSITION_LIMITS, VELOCITY_LIMITS
from pa10drake.systems import (
    ArmSimulator, CoordinateTransform, ForwardKinematics, FrameController,
    JacobianInverse, JacobianTransform, JointIntegrator, JointJacobian, Mixer,
    MoveCommand)


# ---------------------------------------------------------------- helpers --

def rotation(rpy):
    return RollPitchYaw(rpy).ToRotationMatrix().matrix()


def frame_of(R, p_mm):
    return np.r_[np.asarray(R, dtype=float).reshape(-1), p_mm]


def exp_rotation(w):
    """exp([w]x), through Drake's AngleAxis (independent of the package)."""
    angle = np.linalg.norm(w)
    if angle == 0.0:
        return np.eye(3)
    return RotationMatrix(AngleAxis(angle, w / angle)).matrix()


def log_rotation(R):
    """axis · angle of R, through Drake's AngleAxis."""
    aa = RotationMatrix(R).ToAngleAxis()
    return aa.axis() * aa.angle()


def random_frame(rng, scale_mm=500.0):
    return frame_of(rotation(rng.uniform(-np.pi, np.pi, 3)),
                    rng.uniform(-scale_mm, scale_mm, 3))


RPY = RollPitchYaw(0.4, -0.3, 1.2).ToRotationMatrix().matrix()
SOME_FRAME = frame_of(RPY, [100.0, -200.0, 300.0])

# Frames every frame-taking service must refuse, with words of the reason.
BAD_FRAMES = [
    (np.zeros(11), "expected 12 values"),
    (np.r_[IDENTITY_FRAME[:10], np.nan, 0.0], "non-finite"),
    (np.r_[np.inf, IDENTITY_FRAME[1:]], "non-finite"),
    (np.r_[RPY.reshape(-1) * 1.001, 0, 0, 0], "not orthonormal"),
    (np.zeros(12), "not orthonormal"),
    (np.r_[[1, 0, 0, 0, 1, 0, 0, 0, -1.0], 0, 0, 0], "reflection"),
]
BAD_FRAME_IDS = ["short", "nan", "inf", "scaled", "zero", "reflection"]


@pytest.fixture(scope="module")
def fk():
    return ForwardKinematics()


def fk_jacobian(fk, q):
    context = fk.CreateDefaultContext()
    fk.GetInputPort("th").FixValue(context, q)
    return fk.GetOutputPort("jacob").Eval(context).reshape(6, 7).copy()


def scaled_jacobian(J):
    """J with angular rows in mm (k_pr = 200 mm per rad): the units in which
    "far from singular" is judged below."""
    return np.diag([1, 1, 1, 200.0, 200.0, 200.0]) @ J


# ------------------------------------------------ names, ports, no-arg ctor --

COMPONENTS = [
    ("frm_ctrl", FrameController, {"ref_frm": 12, "cur_frm": 12},
     {"vel": 6, "state": 1}),
    ("tr_jacob", JacobianTransform, {"vel": 6, "jacob": 42},
     {"y_jacob": 48}),
    ("coord_trans", CoordinateTransform, {"in": 12}, {"out": 12}),
    ("mixer", Mixer, {"cartesian": 48, "joint": 56}, {"out": 104}),
    ("jinv", JacobianInverse, {"y_jacob": 13 * 8},
     {"vel": 7, "diagnostics": 13}),
    ("j_jacob", JointJacobian, {"vel": 7}, {"y_jacob": 56}),
    ("move", MoveCommand, {"state": 1}, {"frame": 12}),
    ("vel_7dof", ArmSimulator, {"vel": 7}, {"th": 7, "th2": 7}),
    # Dynamic: the plant's applied forces in, its reaction forces out
    # (abstract: size 0).
    ("vel_7dof", lambda: ArmSimulator(mode="dynamic"),
     {"vel": 7, "applied_spatial_force": 0},
     {"th": 7, "th2": 7, "reaction_forces": 0}),
    ("integrator", JointIntegrator, {"vel": 7},
     {"position": 7, "state": 14}),
]
COMPONENT_IDS = ["frm_ctrl", "tr_jacob", "coord_trans", "mixer", "jinv",
                 "j_jacob", "move", "vel_7dof-kinematic", "vel_7dof-dynamic",
                 "integrator"]


@pytest.mark.parametrize("name, make, inputs, outputs", COMPONENTS,
                         ids=COMPONENT_IDS)
def test_seed_name_and_ports(name, make, inputs, outputs):
    system = make()
    assert system.get_name() == name
    assert {system.get_input_port(i).get_name()
            for i in range(system.num_input_ports())} == set(inputs)
    assert {system.get_output_port(i).get_name()
            for i in range(system.num_output_ports())} == set(outputs)
    for port, size in inputs.items():
        assert system.GetInputPort(port).size() == size, port
    for port, size in outputs.items():
        assert system.GetOutputPort(port).size() == size, port
    system.CreateDefaultContext()


@pytest.mark.parametrize("make, port, output", [
    (FrameController, "ref_frm", "vel"),
    (JacobianTransform, "jacob", "y_jacob"),
    (CoordinateTransform, "in", "out"),
    (JacobianInverse, "y_jacob", "vel"),
    (JointJacobian, "vel", "y_jacob"),
], ids=["frm_ctrl", "tr_jacob", "coord_trans", "jinv", "j_jacob"])
def test_unconnected_input_raises_naming_the_port(make, port, output):
    system = make()
    context = system.CreateDefaultContext()
    with pytest.raises(RuntimeError, match=port):
        system.GetOutputPort(output).Eval(context)


# ---------------------------------------------------------------- frm_ctrl --

def ctrl_eval(ctrl, context, ref, cur):
    ctrl.GetInputPort("ref_frm").FixValue(context, ref)
    ctrl.GetInputPort("cur_frm").FixValue(context, cur)
    return (ctrl.GetOutputPort("vel").Eval(context).copy(),
            ctrl.GetOutputPort("state").Eval(context)[0])


def combined_error(ref, cur, k_pr):
    """|[p_ref − p_cur; k_pr · angle(R_ref R_curᵀ)]| (mm), and its parts."""
    e_p = ref[9:] - cur[9:]
    e_r = k_pr * log_rotation(ref[:9].reshape(3, 3)
                              @ cur[:9].reshape(3, 3).T)
    return np.linalg.norm(np.r_[e_p, e_r]), e_p, e_r


def close_loop(ctrl, context, ref, cur, dt, steps):
    """Integrates the current frame from vel (Euler in position, exact
    exp(ω dt) in rotation, ω in the base frame). Returns per step (before
    moving): the frame, vel and state."""
    cur = np.array(cur, dtype=float)
    frames, vels, states = [], [], []
    for _ in range(steps):
        vel, state = ctrl_eval(ctrl, context, ref, cur)
        frames.append(cur.copy())
        vels.append(vel)
        states.append(state)
        R = exp_rotation(vel[3:] * dt) @ cur[:9].reshape(3, 3)
        cur = frame_of(R, cur[9:] + vel[:3] * dt)
    return np.array(frames), np.array(vels), np.array(states)


def test_frm_ctrl_defaults():
    ctrl = FrameController()
    context = ctrl.CreateDefaultContext()
    assert ctrl.get_param(context) == (1.0, 200.0, 200.0)
    assert ctrl.tolerance() == pytest.approx(1.0)


def test_frm_ctrl_unsaturated_velocity_is_error_over_time_constant():
    ctrl = FrameController()
    context = ctrl.CreateDefaultContext()
    ctrl.set_param(context, 0.5, 200.0, 150.0)
    assert ctrl.get_param(context) == (0.5, 200.0, 150.0)
    rng = np.random.default_rng(1)
    for _ in range(10):
        cur = random_frame(rng)
        dR = exp_rotation(rng.uniform(-0.1, 0.1, 3))
        ref = frame_of(dR @ cur[:9].reshape(3, 3),
                       cur[9:] + rng.uniform(-20, 20, 3))
        vel, _ = ctrl_eval(ctrl, context, ref, cur)
        # Unsaturated, k_pr cancels: ω = log(R_ref R_curᵀ) / k_pv.
        np.testing.assert_allclose(vel[:3], (ref[9:] - cur[9:]) / 0.5,
                                   atol=1e-9)
        np.testing.assert_allclose(vel[3:], log_rotation(dR) / 0.5,
                                   atol=1e-9)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_frm_ctrl_rotation_error_direction(axis, sign):
    ctrl = FrameController()
    context = ctrl.CreateDefaultContext()
    w = np.zeros(3)
    w[axis] = sign * 0.01
    R_cur = rotation([0.3, 0.7, -1.1])
    cur = frame_of(R_cur, [10.0, 20.0, 900.0])
    # The target is the current frame turned by 0.01 rad about a base axis.
    ref = frame_of(exp_rotation(w) @ R_cur, cur[9:])
    vel, _ = ctrl_eval(ctrl, context, ref, cur)
    np.testing.assert_allclose(vel[:3], 0.0, atol=1e-12)
    np.testing.assert_allclose(vel[3:], w / 1.0, atol=1e-10)
    # Swapping target and current reverses the rotation.
    vel, _ = ctrl_eval(ctrl, context, cur, ref)
    np.testing.assert_allclose(vel[3:], -w, atol=1e-10)


@pytest.mark.parametrize("k_pv", [1.0, 0.5])
def test_frm_ctrl_unsaturated_error_decays_with_time_constant(k_pv):
    ctrl = FrameController()
    context = ctrl.CreateDefaultContext()
    ctrl.set_param(context, k_pv, 1e6, 200.0)
    ref = frame_of(rotation([0.2, -0.4, 0.9]), [350.0, -120.0, 800.0])
    direction = np.array([2.0, -1.0, 2.0]) / 3.0
    cur = frame_of(exp_rotation([0.0, 0.05, 0.05]) @ ref[:9].reshape(3, 3),
                   ref[9:] - 50.0 * direction)
    dt = 1e-3
    steps = int(round(k_pv / dt))
    frames, _, _ = close_loop(ctrl, context, ref, cur, dt, steps + 1)
    errors = np.array([combined_error(ref, f, 200.0)[0] for f in frames])
    assert errors[0] == pytest.approx(np.hypot(50.0, 200 * 0.05 * np.sqrt(2)))
    assert np.all(np.diff(errors) < 0)
    # After one time constant: e^-1 of the start (Euler at 1 ms is ~0.1 %).
    assert errors[steps] / errors[0] == pytest.approx(np.exp(-1), rel=0.05)
    assert errors[steps // 2] / errors[0] == pytest.approx(np.exp(-0.5),
                                                           rel=0.05)
    # Position and rotation decay together (straight line, geodesic).
    _, e_p, e_r = combined_error(ref, frames[steps], 200.0)
    assert np.linalg.norm(e_p) / 50.0 == pytest.approx(np.exp(-1), rel=0.05)
    assert np.linalg.norm(e_r) / (200 * 0.05 * np.sqrt(2)) == pytest.approx(
        np.exp(-1), rel=0.05)


@pytest.mark.parametrize("params", [(1.0, 200.0, 200.0), (0.5, 150.0, 100.0)])
def test_frm_ctrl_saturated_speed_is_v_m(params):
    k_pv, v_m, k_pr = params
    ctrl = FrameController()
    context = ctrl.CreateDefaultContext()
    ctrl.set_param(context, k_pv, v_m, k_pr)
    ref = frame_of(rotation([0.1, 0.2, 0.3]), [500.0, 200.0, 700.0])
    direction = np.array([1.0, 2.0, -2.0]) / 3.0
    cur = frame_of(exp_rotation([0.0, 0.0, 0.8]) @ ref[:9].reshape(3, 3),
                   ref[9:] - 1000.0 * direction)
    dt = 1e-3
    frames, vels, states = close_loop(ctrl, context, ref, cur, dt, 1001)
    e0 = combined_error(ref, frames[0], k_pr)[0]
    assert e0 == pytest.approx(np.hypot(1000.0, 0.8 * k_pr))
    checked = 0
    for frame, vel in zip(frames, vels):
        e, e_p, e_r = combined_error(ref, frame, k_pr)
        if e / k_pv <= v_m * 1.01:
            continue
        combined_speed = np.linalg.norm(np.r_[vel[:3], k_pr * vel[3:]])
        assert combined_speed == pytest.approx(v_m, rel=1e-9)
        # Direction kept: along the error.
        np.testing.assert_allclose(np.r_[vel[:3], k_pr * vel[3:]],
                                   v_m * np.r_[e_p, e_r] / e, atol=1e-8)
        checked += 1
    assert checked == len(frames)   # saturated all the way
    assert not np.any(states)
    # The combined error falls at v_m (straight line and geodesic).
    e_end = combined_error(ref, frames[-1], k_pr)[0]
    assert e0 - e_end == pytest.approx(v_m * 1.0, rel=1e-3)


def test_frm_ctrl_state_flips_within_tolerance_in_closed_loop():
    ctrl = FrameController()
    context = ctrl.CreateDefaultContext()
    ctrl.set_param(context, 0.2, 200.0, 200.0)
    ref = frame_of(rotation([0.0, 0.5, 0.0]), [400.0, 0.0, 900.0])
    cur = frame_of(exp_rotation([0.02, 0.0, 0.0]) @ ref[:9].reshape(3, 3),
                   ref[9:] + [30.0, -30.0, 20.0])
    frames, _, states = close_loop(ctrl, context, ref, cur, 1e-3, 1200)
    errors = np.array([combined_error(ref, f, 200.0)[0] for f in frames])
    tolerance = ctrl.tolerance()
    clear = np.abs(errors - tolerance) > 1e-9
    np.testing.assert_array_equal(states[clear],
                                  (errors[clear] <= tolerance).astype(float))
    assert states[0] == 0.0 and states[-1] == 1.0


@pytest.mark.parametrize("p_err, angle, expected", [
    (0.6, 0.7 / 200, 1.0),    # combined 0.92 mm
    (0.8, 0.8 / 200, 0.0),    # each part < 1 mm, combined 1.13 mm
    (0.0, 1.2 / 200, 0.0),    # rotation alone
    (1.2, 0.0, 0.0),          # position alone
    (0.0, 0.0, 1.0),
])
def test_frm_ctrl_state_uses_combined_error(p_err, angle, expected):
    ctrl = FrameController()
    context = ctrl.CreateDefaultContext()
    R = rotation([0.3, -0.2, 0.1])
    cur = frame_of(R, [100.0, 200.0, 300.0])
    ref = frame_of(exp_rotation([0.0, angle, 0.0]) @ R,
                   cur[9:] + [0.0, 0.0, p_err])
    _, state = ctrl_eval(ctrl, context, ref, cur)
    assert state == expected


def test_frm_ctrl_tolerance_is_a_constructor_argument():
    ctrl = FrameController(tolerance=5.0)
    context = ctrl.CreateDefaultContext()
    cur = SOME_FRAME
    near = np.r_[cur[:9], cur[9:] + [4.0, 0, 0]]
    far = np.r_[cur[:9], cur[9:] + [6.0, 0, 0]]
    assert ctrl_eval(ctrl, context, near, cur)[1] == 1.0
    assert ctrl_eval(ctrl, context, far, cur)[1] == 0.0
    with pytest.raises(ValueError, match="tolerance"):
        FrameController(tolerance=0.0)
    with pytest.raises(ValueError, match="k_pv"):
        FrameController(k_pv=-1.0)


GARBAGE = [
    np.r_[SOME_FRAME[:9], np.nan, 0.0, 0.0],
    np.r_[np.nan, SOME_FRAME[1:]],
    np.r_[SOME_FRAME[:11], np.inf],
    np.r_[SOME_FRAME[:9] * 1.01, SOME_FRAME[9:]],
    np.r_[-SOME_FRAME[:9], SOME_FRAME[9:]],          # det = −1
    np.zeros(12),
]


@pytest.mark.parametrize("garbage", GARBAGE,
                         ids=["nan-p", "nan-R", "inf-p", "scaled-R",
                              "reflection", "zeros"])
@pytest.mark.parametrize("which", ["ref_frm", "cur_frm"])
def test_frm_ctrl_garbage_gives_zero_velocity_and_state_zero(garbage, which):
    ctrl = FrameController()
    context = ctrl.CreateDefaultContext()
    good = np.r_[SOME_FRAME[:9], SOME_FRAME[9:] + [0.1, 0, 0]]
    # Sanity: the good pair is within tolerance (state would be 1), and a
    # pair with an error would move.
    assert ctrl_eval(ctrl, context, good, SOME_FRAME)[1] == 1.0
    other = np.r_[SOME_FRAME[:9], SOME_FRAME[9:] + [50.0, 0, 0]]
    assert np.any(ctrl_eval(ctrl, context, other, SOME_FRAME)[0] != 0)
    for partner in (SOME_FRAME, other):
        ref, cur = ((garbage, partner) if which == "ref_frm"
                    else (partner, garbage))
        vel, state = ctrl_eval(ctrl, context, ref, cur)
        np.testing.assert_array_equal(vel, np.zeros(6))
        assert state == 0.0


@pytest.mark.parametrize("params, name", [
    ((0.0, 200.0, 200.0), "k_pv"),
    ((-1.0, 200.0, 200.0), "k_pv"),
    ((np.nan, 200.0, 200.0), "k_pv"),
    ((np.inf, 200.0, 200.0), "k_pv"),
    (("abc", 200.0, 200.0), "k_pv"),
    ((1.0, 0.0, 200.0), "v_m"),
    ((1.0, -5.0, 200.0), "v_m"),
    ((1.0, np.nan, 200.0), "v_m"),
    ((1.0, 200.0, 0.0), "k_pr"),
    ((1.0, 200.0, -np.inf), "k_pr"),
    ((1.0, 200.0, None), "k_pr"),
])
def test_frm_ctrl_set_param_refusals_keep_old_values(params, name):
    ctrl = FrameController()
    context = ctrl.CreateDefaultContext()
    ctrl.set_param(context, 0.5, 100.0, 150.0)
    with pytest.raises(ValueError, match=f"set_param.*{name}"):
        ctrl.set_param(context, *params)
    assert ctrl.get_param(context) == (0.5, 100.0, 150.0)


def test_frm_ctrl_contexts_are_independent():
    ctrl = FrameController()
    a = ctrl.CreateDefaultContext()
    b = ctrl.CreateDefaultContext()
    ctrl.set_param(a, 0.25, 300.0, 100.0)
    assert ctrl.get_param(b) == (1.0, 200.0, 200.0)
    ref = np.r_[SOME_FRAME[:9], SOME_FRAME[9:] + [10.0, 0, 0]]
    np.testing.assert_allclose(ctrl_eval(ctrl, a, ref, SOME_FRAME)[0][:3],
                               [40.0, 0, 0])
    np.testing.assert_allclose(ctrl_eval(ctrl, b, ref, SOME_FRAME)[0][:3],
                               [10.0, 0, 0])


# ---------------------------------------------------------------- tr_jacob --

def tr_eval(tr, context, vel, jacob):
    tr.GetInputPort("vel").FixValue(context, vel)
    tr.GetInputPort("jacob").FixValue(context, jacob.reshape(-1))
    return tr.GetOutputPort("y_jacob").Eval(context).copy()


def test_tr_jacob_default_is_identity():
    tr = JacobianTransform()
    context = tr.CreateDefaultContext()
    np.testing.assert_array_equal(tr.get_trans(context), IDENTITY_FRAME)
    rng = np.random.default_rng(2)
    vel = rng.normal(size=6)
    J = rng.normal(size=(6, 7))
    out = tr_eval(tr, context, vel, J).reshape(6, 8)
    np.testing.assert_array_equal(out[:, 0], vel)
    np.testing.assert_array_equal(out[:, 1:], J)


def test_tr_jacob_rotates_linear_and_angular_rows():
    tr = JacobianTransform()
    context = tr.CreateDefaultContext()
    rng = np.random.default_rng(3)
    for _ in range(5):
        T = random_frame(rng)
        tr.set_trans(context, T)
        np.testing.assert_array_equal(tr.get_trans(context), T)
        R = T[:9].reshape(3, 3)
        vel = rng.normal(size=6) * 50
        J = rng.normal(size=(6, 7)) * 300
        out = tr_eval(tr, context, vel, J)
        block = np.zeros((6, 6))
        block[:3, :3] = R
        block[3:, 3:] = R
        expected = np.column_stack([vel, block @ J]).reshape(-1)
        np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-9)
        # Same rows through the package's own unpacking.
        b, _ = unpack_sequence(out)
        np.testing.assert_array_equal(b, vel)
        # The translation of the frame plays no part.
        tr.set_trans(context, np.r_[T[:9], 1e4, -2e3, 5.0])
        np.testing.assert_array_equal(tr_eval(tr, context, vel, J), out)


@pytest.mark.parametrize("bad, words", BAD_FRAMES, ids=BAD_FRAME_IDS)
def test_tr_jacob_set_trans_refusals_keep_old(bad, words):
    tr = JacobianTransform()
    context = tr.CreateDefaultContext()
    tr.set_trans(context, SOME_FRAME)
    vel, J = np.arange(6.0), np.arange(42.0).reshape(6, 7)
    before = tr_eval(tr, context, vel, J)
    with pytest.raises(ValueError, match=f"set_trans.*{words}"):
        tr.set_trans(context, bad)
    np.testing.assert_array_equal(tr.get_trans(context), SOME_FRAME)
    np.testing.assert_array_equal(tr_eval(tr, context, vel, J), before)


def test_tr_jacob_contexts_are_independent():
    tr = JacobianTransform()
    a = tr.CreateDefaultContext()
    b = tr.CreateDefaultContext()
    tr.set_trans(a, SOME_FRAME)
    np.testing.assert_array_equal(tr.get_trans(b), IDENTITY_FRAME)
    vel, J = np.arange(6.0), np.arange(42.0).reshape(6, 7)
    np.testing.assert_array_equal(tr_eval(tr, b, vel, J).reshape(6, 8)[:, 1:],
                                  J)
    assert not np.allclose(tr_eval(tr, a, vel, J), tr_eval(tr, b, vel, J))


# ------------------------------------------------------------- coord_trans --

def coord_eval(ct, context, frame):
    ct.GetInputPort("in").FixValue(context, frame)
    return ct.GetOutputPort("out").Eval(context).copy()


def test_coord_trans_default_is_identity():
    ct = CoordinateTransform()
    context = ct.CreateDefaultContext()
    np.testing.assert_array_equal(ct.get_trans(context), IDENTITY_FRAME)
    np.testing.assert_allclose(coord_eval(ct, context, SOME_FRAME),
                               SOME_FRAME, atol=1e-12)


def test_coord_trans_matches_rigid_transform_composition():
    ct = CoordinateTransform()
    context = ct.CreateDefaultContext()
    rng = np.random.default_rng(4)
    for _ in range(10):
        T = random_frame(rng, 2000.0)
        frame_in = random_frame(rng)
        ct.set_trans(context, T)
        X_WB = transform_from_frame(T)
        X_BT = transform_from_frame(frame_in)
        expected = frame_from_transform(X_WB @ X_BT)
        np.testing.assert_allclose(coord_eval(ct, context, frame_in),
                                   expected, atol=1e-9)


@pytest.mark.parametrize("bad, words", BAD_FRAMES, ids=BAD_FRAME_IDS)
def test_coord_trans_set_trans_refusals_keep_old(bad, words):
    ct = CoordinateTransform()
    context = ct.CreateDefaultContext()
    ct.set_trans(context, SOME_FRAME)
    before = coord_eval(ct, context, IDENTITY_FRAME)
    np.testing.assert_allclose(before, SOME_FRAME, atol=1e-12)
    with pytest.raises(ValueError, match=f"set_trans.*{words}"):
        ct.set_trans(context, bad)
    np.testing.assert_array_equal(ct.get_trans(context), SOME_FRAME)
    np.testing.assert_array_equal(coord_eval(ct, context, IDENTITY_FRAME),
                                  before)


def test_coord_trans_contexts_are_independent():
    ct = CoordinateTransform()
    a = ct.CreateDefaultContext()
    b = ct.CreateDefaultContext()
    ct.set_trans(a, SOME_FRAME)
    np.testing.assert_array_equal(ct.get_trans(b), IDENTITY_FRAME)
    np.testing.assert_allclose(coord_eval(ct, b, IDENTITY_FRAME),
                               IDENTITY_FRAME, atol=1e-12)
    np.testing.assert_allclose(coord_eval(ct, a, IDENTITY_FRAME), SOME_FRAME,
                               atol=1e-12)


# ------------------------------------------------------------------- mixer --

def test_mixer_defaults():
    mixer = Mixer()
    context = mixer.CreateDefaultContext()
    assert mixer.get_keys() == ["cartesian", "joint"]
    assert mixer.get_weight(context, "cartesian") == [1.0] * 6
    assert mixer.get_weight(context, "joint") == [0.0] * 7
    assert mixer.get_weight(context, "bogus") == []


def test_mixer_says_jinv_its_row_layout():
    # The hand's rows first (mm, then rad), the joint rows in rad: jinv's
    # rows, primary rows and row scale follow from the mixer's tasks.
    from pa10drake.rmrc.jacobian_inverse import default_row_scale
    plain, force = Mixer(), Mixer(force_weight=[0, 0, 1, 0, 0, 0])
    assert (plain.rows(), plain.hand_rows()) == (13, 6)
    assert (force.rows(), force.hand_rows()) == (19, 12)
    np.testing.assert_array_equal(plain.row_scale(150.0),
                                  default_row_scale(13, 150.0))
    hand = [1.0] * 3 + [150.0] * 3
    np.testing.assert_array_equal(force.row_scale(150.0),
                                  hand + hand + [150.0] * 7)


def random_sequences(rng):
    return rng.normal(size=48) * 10, rng.normal(size=56) * 10


def mixer_eval(mixer, context, cartesian=None, joint=None):
    if cartesian is not None:
        mixer.GetInputPort("cartesian").FixValue(context, cartesian)
    if joint is not None:
        mixer.GetInputPort("joint").FixValue(context, joint)
    return mixer.GetOutputPort("out").Eval(context).copy()


def test_mixer_weights_each_row_b_and_a_alike():
    mixer = Mixer()
    context = mixer.CreateDefaultContext()
    rng = np.random.default_rng(5)
    cartesian, joint = random_sequences(rng)
    # Defaults: the Cartesian rows as they are, the joint rows zero.
    out = mixer_eval(mixer, context, cartesian, joint).reshape(13, 8)
    np.testing.assert_array_equal(out[:6], cartesian.reshape(6, 8))
    np.testing.assert_array_equal(out[6:], 0.0)
    w_c = rng.uniform(0, 2, 6)
    w_j = rng.uniform(0, 2, 7)
    mixer.set_weight(context, "cartesian", list(w_c))
    mixer.set_weight(context, "joint", w_j)
    np.testing.assert_array_equal(mixer.get_weight(context, "cartesian"), w_c)
    np.testing.assert_array_equal(mixer.get_weight(context, "joint"), w_j)
    out = mixer_eval(mixer, context)
    expected = np.vstack([cartesian.reshape(6, 8) * w_c[:, None],
                          joint.reshape(7, 8) * w_j[:, None]]).reshape(-1)
    np.testing.assert_allclose(out, expected, rtol=1e-15)


def test_mixer_scalar_weight_sets_all_rows():
    mixer = Mixer()
    context = mixer.CreateDefaultContext()
    rng = np.random.default_rng(6)
    cartesian, joint = random_sequences(rng)
    mixer.set_weight(context, "joint", 0.5)
    mixer.set_weight(context, "cartesian", 2)
    assert mixer.get_weight(context, "joint") == [0.5] * 7
    assert mixer.get_weight(context, "cartesian") == [2.0] * 6
    out = mixer_eval(mixer, context, cartesian, joint)
    np.testing.assert_allclose(out, np.r_[2 * cartesian, 0.5 * joint])


def test_mixer_unconnected_input_contributes_zero_rows():
    mixer = Mixer()
    rng = np.random.default_rng(7)
    cartesian, joint = random_sequences(rng)
    only_cartesian = mixer.CreateDefaultContext()
    mixer.set_weight(only_cartesian, "joint", 1.0)
    out = mixer_eval(mixer, only_cartesian, cartesian=cartesian)
    np.testing.assert_array_equal(out[:48], cartesian)
    np.testing.assert_array_equal(out[48:], 0.0)
    only_joint = mixer.CreateDefaultContext()
    mixer.set_weight(only_joint, "joint", 1.0)
    out = mixer_eval(mixer, only_joint, joint=joint)
    np.testing.assert_array_equal(out[:48], 0.0)
    np.testing.assert_array_equal(out[48:], joint)
    nothing = mixer.CreateDefaultContext()
    np.testing.assert_array_equal(mixer_eval(mixer, nothing), np.zeros(104))


@pytest.mark.parametrize("name, weight, words", [
    ("bogus", 1.0, "unknown task 'bogus'"),
    ("Cartesian", 1.0, "unknown task"),
    ("cartesian", [1.0] * 5, "'cartesian' takes 1 or 6"),
    ("cartesian", [], "'cartesian' takes 1 or 6"),
    ("joint", [1.0] * 8, "'joint' takes 1 or 7"),
    ("cartesian", -1.0, "'cartesian' must be finite and >= 0"),
    ("joint", [0, 0, 0, -0.1, 0, 0, 0], "'joint' must be finite and >= 0"),
    ("cartesian", np.nan, "'cartesian' must be finite"),
    ("joint", [np.inf] * 7, "'joint' must be finite"),
    ("cartesian", "abc", "'cartesian' must be numbers"),
])
def test_mixer_set_weight_refusals_keep_old(name, weight, words):
    mixer = Mixer()
    context = mixer.CreateDefaultContext()
    mixer.set_weight(context, "cartesian", [1, 2, 3, 4, 5, 6])
    mixer.set_weight(context, "joint", 0.25)
    with pytest.raises(ValueError, match=f"set_weight.*{words}"):
        mixer.set_weight(context, name, weight)
    assert mixer.get_weight(context, "cartesian") == [1, 2, 3, 4, 5, 6]
    assert mixer.get_weight(context, "joint") == [0.25] * 7


def test_mixer_contexts_are_independent():
    mixer = Mixer()
    a = mixer.CreateDefaultContext()
    b = mixer.CreateDefaultContext()
    mixer.set_weight(a, "joint", 1.0)
    mixer.set_weight(a, "cartesian", 0.0)
    assert mixer.get_weight(b, "joint") == [0.0] * 7
    assert mixer.get_weight(b, "cartesian") == [1.0] * 6
    cartesian, joint = random_sequences(np.random.default_rng(8))
    np.testing.assert_array_equal(mixer_eval(mixer, a, cartesian, joint),
                                  np.r_[np.zeros(48), joint])
    np.testing.assert_array_equal(mixer_eval(mixer, b, cartesian, joint),
                                  np.r_[cartesian, np.zeros(56)])


# -------------------------------------------------------------------- jinv --

def mixer_layout(b, A):
    """13 rows as the mixer emits them with default weights: the Cartesian
    task, then 7 zero joint rows."""
    return pack_sequence(np.r_[b, np.zeros(7)],
                         np.vstack([A, np.zeros((7, 7))]))


def jinv_eval(jinv, context, sequence):
    jinv.GetInputPort("y_jacob").FixValue(context, sequence)
    return jinv.GetOutputPort("vel").Eval(context).copy()


def far_from_singular_postures(fk, count, seed=9):
    rng = np.random.default_rng(seed)
    found = []
    while len(found) < count:
        q = rng.uniform(-0.8 * POSITION_LIMITS, 0.8 * POSITION_LIMITS)
        J = fk_jacobian(fk, q)
        if np.linalg.svd(scaled_jacobian(J), compute_uv=False)[-1] > 100.0:
            found.append((q, J))
    return found


def test_jinv_is_the_minimum_norm_solution_when_unsaturated(fk):
    jinv = JacobianInverse()
    context = jinv.CreateDefaultContext()
    rng = np.random.default_rng(10)
    for q, J in far_from_singular_postures(fk, 8):
        b = np.r_[rng.uniform(-30, 30, 3), rng.uniform(-0.05, 0.05, 3)]
        expected = np.linalg.pinv(J) @ b
        assert np.all(np.abs(expected) < VELOCITY_LIMITS)   # unsaturated
        qdot = jinv_eval(jinv, context, mixer_layout(b, J))
        np.testing.assert_allclose(J @ qdot, b,
                                   atol=1e-6 * np.linalg.norm(b))
        np.testing.assert_allclose(qdot, expected,
                                   atol=1e-6 * np.linalg.norm(expected))


def test_jinv_random_full_rank_task():
    jinv = JacobianInverse(rows=6)
    context = jinv.CreateDefaultContext()
    rng = np.random.default_rng(11)
    for _ in range(10):
        A = np.vstack([rng.normal(size=(3, 7)) * 400,
                       rng.normal(size=(3, 7))])
        b = np.r_[rng.normal(size=3) * 10, rng.normal(size=3) * 0.02]
        expected = np.linalg.pinv(A) @ b
        assert np.all(np.abs(expected) < VELOCITY_LIMITS)
        qdot = jinv_eval(jinv, context, pack_sequence(b, A))
        np.testing.assert_allclose(A @ qdot, b, atol=1e-6 * np.linalg.norm(b))
        np.testing.assert_allclose(qdot, expected,
                                   atol=1e-6 * np.linalg.norm(expected))


def test_jinv_keeps_the_hand_direction_within_the_velocity_limits(fk):
    # Saturation in the null space: joints held at their limits, the task
    # scaled only by what no joint can take, its direction kept; never less
    # than scaling the unsaturated solution whole.
    jinv = JacobianInverse()
    context = jinv.CreateDefaultContext()
    rng = np.random.default_rng(12)
    for q, J in far_from_singular_postures(fk, 6, seed=13):
        b = np.r_[rng.uniform(-3000, 3000, 3), rng.uniform(-3, 3, 3)]
        unscaled = np.linalg.pinv(J) @ b
        ratio = np.max(np.abs(unscaled) / VELOCITY_LIMITS)
        assert ratio > 1.5                                   # saturated
        qdot = jinv_eval(jinv, context, mixer_layout(b, J))
        assert np.all(np.abs(qdot) <= VELOCITY_LIMITS * (1 + 1e-12))
        assert np.max(np.abs(qdot) / VELOCITY_LIMITS) == pytest.approx(1.0)
        hand = J @ qdot
        scale = hand @ b / (b @ b)
        np.testing.assert_allclose(hand, scale * b,
                                   atol=1e-9 * np.abs(b).max())
        assert 1.0 / ratio - 1e-9 <= scale <= 1.0


def test_jinv_bounded_at_the_singular_zero_posture(fk):
    jinv = JacobianInverse()
    context = jinv.CreateDefaultContext()
    J = fk_jacobian(fk, np.zeros(7))
    assert np.linalg.matrix_rank(J, tol=1e-9) < 6
    rng = np.random.default_rng(14)
    for scale in (1.0, 100.0, 1e6):
        for _ in range(5):
            b = scale * np.r_[rng.normal(size=3) * 30, rng.normal(size=3)]
            qdot = jinv_eval(jinv, context, mixer_layout(b, J))
            assert np.all(np.isfinite(qdot))
            assert np.all(np.abs(qdot) <= VELOCITY_LIMITS * (1 + 1e-12))
    # Straight up, stretching further up is impossible: no motion, no blow-up.
    qdot = jinv_eval(jinv, context, mixer_layout([0, 0, 50.0, 0, 0, 0], J))
    np.testing.assert_allclose(qdot, 0.0, atol=1e-9)
    # A feasible direction (sideways) is still followed.
    b = np.array([30.0, 0, 0, 0, 0, 0])
    qdot = jinv_eval(jinv, context, mixer_layout(b, J))
    np.testing.assert_allclose(J @ qdot, b, atol=1e-6 * 30)


@pytest.mark.parametrize("b", [
    [0, 0, 30.0, 0, 0, 0],
    [15.0, 0, 26.0, 0, 0, 0],                 # along the stretched arm
    [10.0, -20.0, 30.0, 0.05, 0.02, -0.1],
])
def test_jinv_continuous_through_the_elbow_singularity(fk, b):
    jinv = JacobianInverse()
    context = jinv.CreateDefaultContext()
    b = np.asarray(b)
    outputs = []
    for e1 in np.deg2rad(np.linspace(-2.0, 2.0, 401)):   # passes 0 exactly
        q = np.deg2rad([0, 30, 0, 0, 0, 30, 0])
        q[3] = e1
        outputs.append(jinv_eval(jinv, context,
                                 mixer_layout(b, fk_jacobian(fk, q))))
    outputs = np.array(outputs)
    assert np.all(np.isfinite(outputs))
    assert np.all(np.abs(outputs) <= VELOCITY_LIMITS * (1 + 1e-12))
    # An undamped pseudo-inverse jumps by about 2 rad/s across E1 = 0; a
    # smooth inverse changes by little per 0.01° step.
    assert np.max(np.abs(np.diff(outputs, axis=0))) < 0.02
    # Away from the singularity the task is still followed.
    q = np.deg2rad([0, 30, 0, 20, 0, 30, 0])
    J = fk_jacobian(fk, q)
    qdot = jinv_eval(jinv, context, mixer_layout(b, J))
    np.testing.assert_allclose(J @ qdot, b, atol=1e-3 * np.linalg.norm(b))


@pytest.mark.parametrize("where", [0, 5, 47, 60, 103])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_jinv_nonfinite_input_gives_zero(fk, where, value):
    jinv = JacobianInverse()
    context = jinv.CreateDefaultContext()
    J = fk_jacobian(fk, np.deg2rad([10, 30, -20, 60, 15, 40, 5]))
    sequence = mixer_layout([20.0, 0, 0, 0, 0, 0], J)
    assert np.any(jinv_eval(jinv, context, sequence) != 0)
    sequence[where] = value
    np.testing.assert_array_equal(jinv_eval(jinv, context, sequence),
                                  np.zeros(7))


def test_jinv_constructor_refusals():
    JacobianInverse(rows=100)
    with pytest.raises(ValueError, match="rows"):
        JacobianInverse(rows=101)
    with pytest.raises(ValueError, match="rows"):
        JacobianInverse(rows=0)
    with pytest.raises(ValueError, match="n_size"):
        JacobianInverse(n_size=0)
    with pytest.raises(ValueError, match="rows"):
        JacobianInverse(rows=150, m_max=120)
    assert JacobianInverse(rows=150, m_max=200).GetInputPort(
        "y_jacob").size() == 150 * 8


@pytest.mark.parametrize("q_deg", [[10, 30, -20, 60, 15, 40, 5],
                                   [0, 0, 0, 0, 0, 0, 0]])
def test_jinv_zero_rows_are_ignored(fk, q_deg):
    J = fk_jacobian(fk, np.deg2rad(q_deg))
    b = np.array([20.0, -10.0, 5.0, 0.02, -0.03, 0.01])
    thirteen = JacobianInverse()
    six = JacobianInverse(rows=6)
    full = jinv_eval(thirteen, thirteen.CreateDefaultContext(),
                     mixer_layout(b, J))
    alone = jinv_eval(six, six.CreateDefaultContext(), pack_sequence(b, J))
    # The same solution (through AᵀA rather than A Aᵀ: roundoff apart).
    np.testing.assert_allclose(full, alone, rtol=1e-10, atol=1e-12)
    assert np.any(alone != 0)


def test_jinv_joint_task_alone_gives_the_joint_velocities():
    jinv = JacobianInverse()
    context = jinv.CreateDefaultContext()
    qdot_wanted = np.array([0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7])
    sequence = pack_sequence(np.r_[np.zeros(6), qdot_wanted],
                             np.vstack([np.zeros((6, 7)), np.eye(7)]))
    np.testing.assert_allclose(jinv_eval(jinv, context, sequence),
                               qdot_wanted, rtol=1e-12)


def test_jinv_weighted_least_squares_of_cartesian_and_joint_tasks(fk):
    jinv = JacobianInverse()
    context = jinv.CreateDefaultContext()
    (q, J), = far_from_singular_postures(fk, 1, seed=15)
    b = np.array([20.0, -10.0, 5.0, 0.02, -0.03, 0.01])
    qdot_joint = np.array([0.1, -0.1, 0.2, 0.0, 0.1, -0.2, 0.1])
    w = 0.3
    A = np.vstack([J, w * np.eye(7)])
    rhs = np.r_[b, w * qdot_joint]
    # Independent: weighted least squares, rad rows weighed at 200 mm/rad.
    S = np.diag([1, 1, 1] + [200.0] * 10)
    expected = np.linalg.lstsq(S @ A, S @ rhs, rcond=None)[0]
    assert np.all(np.abs(expected) < VELOCITY_LIMITS)
    qdot = jinv_eval(jinv, context, pack_sequence(rhs, A))
    np.testing.assert_allclose(qdot, expected, rtol=1e-6, atol=1e-9)


def test_jinv_joint_task_exact_from_weight_0_1_and_damped_below(fk):
    # Documented: the joint task's null-space direction has singular value
    # about 200 w, so from w = σ₀ / 200 = 0.1 it is solved exactly; below,
    # it is damped like a near-singular direction (same direction, less).
    jinv = JacobianInverse()
    context = jinv.CreateDefaultContext()
    (q, J), = far_from_singular_postures(fk, 1, seed=15)
    qdot_joint = np.array([0.1, -0.1, 0.2, 0.0, 0.1, -0.2, 0.1])
    S = np.diag([1, 1, 1] + [200.0] * 10)
    for w in (0.1, 0.3):
        A = np.vstack([J, w * np.eye(7)])
        rhs = np.r_[np.zeros(6), w * qdot_joint]
        expected = np.linalg.lstsq(S @ A, S @ rhs, rcond=None)[0]
        assert np.linalg.norm(expected) > 0.01  # a real null-space motion
        qdot = jinv_eval(jinv, context, pack_sequence(rhs, A))
        np.testing.assert_allclose(qdot, expected, rtol=1e-6, atol=1e-9)
    w = 0.02
    A = np.vstack([J, w * np.eye(7)])
    rhs = np.r_[np.zeros(6), w * qdot_joint]
    expected = np.linalg.lstsq(S @ A, S @ rhs, rcond=None)[0]
    qdot = jinv_eval(jinv, context, pack_sequence(rhs, A))
    ratio = np.linalg.norm(qdot) / np.linalg.norm(expected)
    cosine = qdot @ expected / np.linalg.norm(qdot) / np.linalg.norm(expected)
    assert 0.01 < ratio < 0.2 and cosine > 0.99


# ----------------------------------------------------------------- j_jacob --

def test_j_jacob_rows_are_velocity_and_unit_vector():
    jj = JointJacobian()
    context = jj.CreateDefaultContext()
    vel = np.array([0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7])
    jj.GetInputPort("vel").FixValue(context, vel)
    table = jj.GetOutputPort("y_jacob").Eval(context).reshape(7, 8)
    for i in range(7):
        e_i = np.zeros(7)
        e_i[i] = 1.0
        np.testing.assert_array_equal(table[i], np.r_[vel[i], e_i])


# -------------------------------------------------------------------- move --

HOME = np.r_[IDENTITY_FRAME[:9], 0.0, 0.0, 1327.0]


def waypoint_frames():
    return [frame_of(rotation([0, np.pi / 2 * k / 3, 0]),
                     [100.0 * k, -50.0 * k, 1000.0]) for k in range(3)]


def test_move_default_target_is_the_zero_pose_flange(fk):
    move = MoveCommand()
    context = move.CreateDefaultContext()
    frame = move.GetOutputPort("frame").Eval(context)
    fk_context = fk.CreateDefaultContext()
    fk.GetInputPort("th").FixValue(fk_context, np.zeros(7))
    np.testing.assert_allclose(frame, fk.GetOutputPort("frame").Eval(
        fk_context), atol=1e-9)
    assert move.waypoint_index(context) == -1


def test_move_com_move_sets_the_output():
    move = MoveCommand()
    context = move.CreateDefaultContext()
    move.com_move(context, SOME_FRAME)
    np.testing.assert_array_equal(move.GetOutputPort("frame").Eval(context),
                                  SOME_FRAME)
    other = frame_of(rotation([0.1, 0.2, 0.3]), [1.0, 2.0, 3.0])
    move.com_move(context, other)
    np.testing.assert_array_equal(move.GetOutputPort("frame").Eval(context),
                                  other)


@pytest.mark.parametrize("bad, words", BAD_FRAMES, ids=BAD_FRAME_IDS)
def test_move_com_move_refusals_keep_old(bad, words):
    move = MoveCommand()
    context = move.CreateDefaultContext()
    move.com_move(context, SOME_FRAME)
    with pytest.raises(ValueError, match=f"com_move.*{words}"):
        move.com_move(context, bad)
    np.testing.assert_array_equal(move.GetOutputPort("frame").Eval(context),
                                  SOME_FRAME)


def test_move_set_waypoints_refusals_keep_old():
    move = MoveCommand()
    context = move.CreateDefaultContext()
    waypoints = waypoint_frames()
    move.set_waypoints(context, waypoints)
    bad = [waypoints[0], np.r_[IDENTITY_FRAME[:9] * 2, 0, 0, 0]]
    with pytest.raises(ValueError, match="set_waypoints.*1.*not orthonormal"):
        move.set_waypoints(context, bad)
    with pytest.raises(ValueError, match="set_waypoints.*at least one"):
        move.set_waypoints(context, [])
    with pytest.raises(ValueError, match="set_waypoints.*non-finite"):
        move.set_waypoints(context, [np.r_[IDENTITY_FRAME[:9], np.nan, 0, 0]])
    np.testing.assert_array_equal(move.waypoints(context),
                                  np.array(waypoints))
    assert move.waypoint_index(context) == 0
    np.testing.assert_array_equal(move.GetOutputPort("frame").Eval(context),
                                  waypoints[0])
    with pytest.raises(ValueError, match="dwell_time"):
        MoveCommand(dwell_time=-1.0)


def test_move_output_is_not_direct_feedthrough_from_state():
    move = MoveCommand(waypoints=waypoint_frames())
    state = move.GetInputPort("state").get_index()
    frame = move.GetOutputPort("frame").get_index()
    assert not move.HasDirectFeedthrough(input_port=state, output_port=frame)
    assert not move.HasAnyDirectFeedthrough()
    # Changing the input does not change the output until an update runs.
    context = move.CreateDefaultContext()
    move.GetInputPort("state").FixValue(context, [0.0])
    before = move.GetOutputPort("frame").Eval(context).copy()
    move.GetInputPort("state").FixValue(context, [1.0])
    np.testing.assert_array_equal(move.GetOutputPort("frame").Eval(context),
                                  before)
    # ... and a discrete update (arrival, dwell 0) moves to the next one.
    update = move.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(update)
    np.testing.assert_array_equal(move.GetOutputPort("frame").Eval(context),
                                  waypoint_frames()[1])


def run_move(move, context, state, times):
    move.GetInputPort("state").FixValue(context, [state])
    simulator = Simulator(move, context)
    simulator.Initialize()
    indices, frames = [], []
    for t in times:
        simulator.AdvanceTo(t)
        indices.append(move.waypoint_index(context))
        frames.append(move.GetOutputPort("frame").Eval(context).copy())
    return indices, frames


@pytest.mark.parametrize("loop", [False, True])
def test_move_advances_after_dwell_and_stops_or_wraps(loop):
    waypoints = waypoint_frames()
    move = MoveCommand(waypoints=waypoints, dwell_time=0.05, loop=loop)
    context = move.CreateDefaultContext()
    times = [0.04, 0.06, 0.09, 0.12, 0.145, 0.17, 0.3]
    indices, frames = run_move(move, context, 1.0, times)
    # Arrival is latched at the first tick; each waypoint is held for the
    # dwell time (plus at most a couple of 1 ms ticks) before the next.
    expected = [0, 1, 1, 2, 2] + ([0, None] if loop else [2, 2])
    for t, index, frame, want in zip(times, indices, frames, expected):
        if want is None:
            continue
        assert index == want, f"t = {t}"
        np.testing.assert_array_equal(frame, waypoints[want])


def test_move_stays_while_not_arrived():
    waypoints = waypoint_frames()
    move = MoveCommand(waypoints=waypoints, dwell_time=0.0)
    context = move.CreateDefaultContext()
    indices, frames = run_move(move, context, 0.0, [0.01, 0.3])
    assert indices == [0, 0]
    np.testing.assert_array_equal(frames[-1], waypoints[0])


def test_move_arrival_must_last_the_dwell_time():
    waypoints = waypoint_frames()
    move = MoveCommand(waypoints=waypoints, dwell_time=0.05)
    context = move.CreateDefaultContext()
    simulator = Simulator(move, context)
    state = move.GetInputPort("state")
    # Arrived for 30 ms, then away, then arrived again: the dwell restarts.
    state.FixValue(context, [1.0])
    simulator.AdvanceTo(0.03)
    state.FixValue(context, [0.0])
    simulator.AdvanceTo(0.04)
    state.FixValue(context, [1.0])
    simulator.AdvanceTo(0.08)
    assert move.waypoint_index(context) == 0
    simulator.AdvanceTo(0.1)
    assert move.waypoint_index(context) == 1


def test_move_com_move_stops_following_waypoints():
    move = MoveCommand(waypoints=waypoint_frames(), dwell_time=0.0)
    context = move.CreateDefaultContext()
    move.com_move(context, SOME_FRAME)
    assert move.waypoint_index(context) == -1
    indices, frames = run_move(move, context, 1.0, [0.05])
    assert indices == [-1]
    np.testing.assert_array_equal(frames[0], SOME_FRAME)


def test_move_contexts_are_independent():
    move = MoveCommand()
    a = move.CreateDefaultContext()
    b = move.CreateDefaultContext()
    move.com_move(a, SOME_FRAME)
    move.set_waypoints(b, waypoint_frames())
    c = move.CreateDefaultContext()
    np.testing.assert_array_equal(move.GetOutputPort("frame").Eval(a),
                                  SOME_FRAME)
    np.testing.assert_array_equal(move.GetOutputPort("frame").Eval(b),
                                  waypoint_frames()[0])
    np.testing.assert_array_equal(move.GetOutputPort("frame").Eval(c), HOME)
    assert len(move.waypoints(a)) == 0 and len(move.waypoints(c)) == 0


# ---------------------------------------------------- vel_7dof (kinematic) --

def run_arm(arm, context, vel, steps, dt=1e-3, every=1):
    """Angles (th) at t = 0, every·dt, ... up to steps·dt."""
    arm.GetInputPort("vel").FixValue(context, vel)
    simulator = Simulator(arm, context)
    simulator.Initialize()
    out = [arm.GetOutputPort("th").Eval(context).copy()]
    for k in range(every, steps + 1, every):
        simulator.AdvanceTo(k * dt)
        th = arm.GetOutputPort("th").Eval(context).copy()
        np.testing.assert_array_equal(arm.GetOutputPort("th2").Eval(context),
                                      th)
        out.append(th)
    return np.array(out)


Q0 = np.array([0.1, -0.2, 0.3, 0.4, -0.5, 0.6, -0.7])


def test_arm_kinematic_integrates_exactly():
    arm = ArmSimulator(initial_positions=Q0)
    assert arm.mode() == "kinematic" and arm.plant() is None
    context = arm.CreateDefaultContext()
    vel = np.array([0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7])
    th = run_arm(arm, context, vel, 500)
    for n in (0, 1, 7, 100, 333, 500):
        np.testing.assert_allclose(th[n], Q0 + n * 1e-3 * vel, rtol=0,
                                   atol=1e-12)


def test_arm_kinematic_time_step():
    arm = ArmSimulator(time_step=0.01)
    context = arm.CreateDefaultContext()
    vel = np.full(7, 0.3)
    th = run_arm(arm, context, vel, 100, dt=0.01, every=10)
    np.testing.assert_allclose(th[-1], 100 * 0.01 * vel, atol=1e-12)


def test_arm_kinematic_speed_is_clipped_to_the_limits():
    arm = ArmSimulator()
    context = arm.CreateDefaultContext()
    signs = np.array([1, -1, 1, -1, 1, -1, 1.0])
    th = run_arm(arm, context, 3.0 * signs * VELOCITY_LIMITS, 200)
    np.testing.assert_allclose(th[-1], 0.2 * signs * VELOCITY_LIMITS,
                               atol=1e-12)
    speeds = np.abs(np.diff(th, axis=0)) / 1e-3
    assert np.all(speeds <= VELOCITY_LIMITS * (1 + 1e-9))


@pytest.mark.parametrize("joint", range(7))
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_arm_kinematic_stops_exactly_at_the_software_limit(joint, sign):
    q0 = np.zeros(7)
    q0[joint] = sign * (POSITION_LIMITS[joint] - 0.05)
    arm = ArmSimulator(initial_positions=q0)
    context = arm.CreateDefaultContext()
    vel = np.zeros(7)
    vel[joint] = sign * VELOCITY_LIMITS[joint]
    th = run_arm(arm, context, vel, 120)
    assert np.all(np.abs(th[:, joint]) <= POSITION_LIMITS[joint])
    assert th[-1, joint] == sign * POSITION_LIMITS[joint]
    # The other joints never moved.
    others = np.arange(7) != joint
    np.testing.assert_array_equal(th[:, others], 0.0)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_arm_kinematic_nonfinite_command_holds_still(bad):
    arm = ArmSimulator(initial_positions=Q0)
    context = arm.CreateDefaultContext()
    vel = np.full(7, 0.5)
    vel[2] = bad
    th = run_arm(arm, context, vel, 50)
    np.testing.assert_array_equal(th, np.tile(Q0, (len(th), 1)))


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_arm_refuses_initial_positions_outside_the_limits(mode):
    q = np.zeros(7)
    q[3] = np.deg2rad(138.0)
    with pytest.raises(ValueError, match="joint 3.*outside"):
        ArmSimulator(mode=mode, initial_positions=q)
    with pytest.raises(ValueError, match="7 finite"):
        ArmSimulator(mode=mode, initial_positions=np.zeros(6))
    with pytest.raises(ValueError, match="7 finite"):
        ArmSimulator(mode=mode, initial_positions=np.r_[np.nan, np.zeros(6)])
    arm = ArmSimulator(mode=mode, initial_positions=Q0)
    context = arm.CreateDefaultContext()
    with pytest.raises(ValueError, match="joint 3.*outside"):
        arm.set_positions(context, q)
    np.testing.assert_allclose(arm.GetOutputPort("th").Eval(context), Q0,
                               atol=1e-12)


def test_arm_dynamic_accepts_any_start_inside_the_software_limits():
    q = np.zeros(7)
    q[3] = np.deg2rad(136.8)
    assert abs(q[3]) < POSITION_LIMITS[3]
    arm = ArmSimulator(mode="dynamic", initial_positions=q)
    context = arm.CreateDefaultContext()
    np.testing.assert_allclose(arm.GetOutputPort("th").Eval(context), q,
                               atol=1e-12)


def test_arm_bogus_mode_is_refused():
    with pytest.raises(ValueError, match="mode.*bogus"):
        ArmSimulator(mode="bogus")


def test_arm_contexts_are_independent():
    arm = ArmSimulator()
    a = arm.CreateDefaultContext()
    b = arm.CreateDefaultContext()
    arm.set_positions(a, Q0)
    np.testing.assert_array_equal(arm.GetOutputPort("th").Eval(a), Q0)
    np.testing.assert_array_equal(arm.GetOutputPort("th").Eval(b),
                                  np.zeros(7))


# ------------------------------------------------------ vel_7dof (dynamic) --

def test_arm_dynamic_follows_the_integrated_command():
    q0 = np.deg2rad([0, 30, 0, 60, 0, 30, 0])
    vel = np.array([0.2, 0.2, -0.2, 0.3, 0.5, -0.5, 0.5])
    arm = ArmSimulator(mode="dynamic", initial_positions=q0)
    assert arm.mode() == "dynamic" and arm.plant() is not None
    context = arm.CreateDefaultContext()
    th = run_arm(arm, context, vel, 500, every=10)
    t = np.arange(len(th)) * 0.01
    commanded = q0 + t[:, None] * vel
    # Every joint moved at least 5.7° while lagging less than 3°.
    assert np.max(np.abs(th - commanded)) < np.deg2rad(3.0)
    np.testing.assert_allclose(th[-1] - q0, 0.5 * vel, atol=np.deg2rad(3.0))


def test_arm_dynamic_holds_still_under_gravity():
    # The servo's feed-forward carries gravity and its integral action takes
    # back what is left (tests/test_servo.py: pushes, steps, paths).
    q0 = np.deg2rad([0, 45, 0, 45, 0, 0, 0])
    arm = ArmSimulator(mode="dynamic", initial_positions=q0)
    context = arm.CreateDefaultContext()
    th = run_arm(arm, context, np.zeros(7), 300, every=50)
    np.testing.assert_allclose(th, np.tile(q0, (len(th), 1)), atol=1e-6)


def test_arm_dynamic_never_passes_a_limit_or_a_speed_limit():
    q0 = np.deg2rad([0, 0, 0, 120, 0, 0, 0])
    arm = ArmSimulator(mode="dynamic", initial_positions=q0)
    context = arm.CreateDefaultContext()
    vel = np.zeros(7)
    vel[3] = VELOCITY_LIMITS[3]          # E1 toward +137° at full speed
    th = run_arm(arm, context, vel, 600)
    assert th[-1, 3] > np.deg2rad(135.0)     # it got there
    assert np.all(np.abs(th) <= POSITION_LIMITS)
    speeds = np.abs(np.diff(th, axis=0)) / 1e-3
    assert np.all(speeds <= VELOCITY_LIMITS)


def test_arm_dynamic_full_speed_on_all_joints_stays_within_speed_limits():
    q0 = np.deg2rad([0, -30, 0, 30, 0, 0, 0])
    arm = ArmSimulator(mode="dynamic", initial_positions=q0)
    context = arm.CreateDefaultContext()
    signs = np.array([1, 1, -1, 1, 1, -1, 1.0])
    th = run_arm(arm, context, 2.0 * signs * VELOCITY_LIMITS, 400)
    speeds = np.abs(np.diff(th, axis=0)) / 1e-3
    assert np.all(speeds <= VELOCITY_LIMITS)
    # It does go fast: every joint above half its limit at the end.
    assert np.all(speeds[-1] > 0.5 * VELOCITY_LIMITS)
    assert np.all(np.abs(th) <= POSITION_LIMITS)


def test_arm_dynamic_set_positions_puts_the_arm_at_rest():
    arm = ArmSimulator(mode="dynamic")
    context = arm.CreateDefaultContext()
    q = np.deg2rad([10, 20, 30, 40, 50, 60, 70])
    arm.set_positions(context, q)
    np.testing.assert_allclose(arm.GetOutputPort("th").Eval(context), q,
                               atol=1e-12)
    other = arm.CreateDefaultContext()
    np.testing.assert_allclose(arm.GetOutputPort("th").Eval(other),
                               np.zeros(7), atol=1e-12)


# --------------------------------------------------------- JointIntegrator --

def run_integrator(integrator, context, vel, steps):
    integrator.GetInputPort("vel").FixValue(context, vel)
    simulator = Simulator(integrator, context)
    simulator.Initialize()
    states = [integrator.GetOutputPort("state").Eval(context).copy()]
    for k in range(1, steps + 1):
        simulator.AdvanceTo(k * 1e-3)
        states.append(integrator.GetOutputPort("state").Eval(context).copy())
        np.testing.assert_array_equal(
            integrator.GetOutputPort("position").Eval(context),
            states[-1][:7])
    return np.array(states)


def test_integrator_state_is_position_and_applied_velocity():
    integrator = JointIntegrator(initial_positions=Q0)
    context = integrator.CreateDefaultContext()
    vel = np.array([0.5, -3.0, 0.2, 0.0, 10.0, -1.0, 1.0])
    states = run_integrator(integrator, context, vel, 20)
    applied = np.clip(vel, -VELOCITY_LIMITS, VELOCITY_LIMITS)
    np.testing.assert_allclose(states[-1, :7], Q0 + 0.02 * applied,
                               atol=1e-12)
    np.testing.assert_allclose(states[-1, 7:], applied, atol=1e-9)


def test_integrator_refuses_positions_outside_the_limits():
    q = np.zeros(7)
    q[5] = -np.deg2rad(166.0)
    with pytest.raises(ValueError, match="joint 5.*outside"):
        JointIntegrator(initial_positions=q)
    integrator = JointIntegrator()
    context = integrator.CreateDefaultContext()
    with pytest.raises(ValueError, match="joint 5.*outside"):
        integrator.set_positions(context, q)
    np.testing.assert_array_equal(
        integrator.GetOutputPort("position").Eval(context), np.zeros(7))
    with pytest.raises(ValueError, match="time_step"):
        JointIntegrator(period=0.0)


def test_integrator_acceleration_limited_braking_stops_at_the_limit():
    a_max = np.full(7, 8.0)
    q0 = np.zeros(7)
    q0[3] = POSITION_LIMITS[3] - 0.3
    integrator = JointIntegrator(initial_positions=q0,
                                 acceleration_limits=a_max)
    context = integrator.CreateDefaultContext()
    vel = np.zeros(7)
    vel[3] = 5.0
    states = run_integrator(integrator, context, vel, 800)
    q, v = states[:, 3], states[:, 10]
    assert np.all(q <= POSITION_LIMITS[3])
    assert q[-1] == pytest.approx(POSITION_LIMITS[3], abs=1e-6)
    assert np.max(v) <= VELOCITY_LIMITS[3]
    assert np.max(v) > 1.0                   # it sped up before braking
    # Speeding up is bounded by a_max (the ramp from rest) ...
    dv = np.diff(v)
    assert np.all(dv <= a_max[3] * 1e-3 * (1 + 1e-9))
    # ... and so is braking, to the last step.
    assert np.all(np.abs(dv) <= a_max[3] * 1e-3 * (1 + 1e-6))


def test_integrator_contexts_are_independent():
    integrator = JointIntegrator()
    a = integrator.CreateDefaultContext()
    b = integrator.CreateDefaultContext()
    integrator.set_positions(a, Q0)
    np.testing.assert_array_equal(
        integrator.GetOutputPort("position").Eval(b), np.zeros(7))
    np.testing.assert_array_equal(
        integrator.GetOutputPort("position").Eval(a), Q0)
