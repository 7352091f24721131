"""pa10fk: frame against the DH model, Jacobian against finite differences,
the tool service and Context independence."""

from pathlib import Path

import numpy as np
import pytest

from pydrake.geometry import Meshcat
from pydrake.lcm import DrakeLcm
from pydrake.math import RollPitchYaw, RotationMatrix

from dh_model import dh_flange_pose, rotation_angle, rotation_log
from pa10drake.frames import (
    IDENTITY_FRAME, compose_frames, frame_from_transform)
from pa10drake.pa10 import POSITION_LIMITS
from pa10drake.scenario import (
    GamepadTeleop, JointTeleop, LoadScenario, PoseTeleop)
from pa10drake.station import BuildRmrcDiagram
from pa10drake.systems import ForwardKinematics

# The specification's example tool: 150 mm along flange z, Ry(pi) Rz(pi/4).
R_TOOL = (RotationMatrix.MakeYRotation(np.pi)
          @ RotationMatrix.MakeZRotation(np.pi / 4)).matrix()
SPEC_TOOL = np.r_[R_TOOL.reshape(-1), 0.0, 0.0, 150.0]


@pytest.fixture(scope="module")
def fk():
    return ForwardKinematics()


def evaluate(fk, context, q):
    fk.GetInputPort("th").FixValue(context, q)
    return (fk.GetOutputPort("frame").Eval(context).copy(),
            fk.GetOutputPort("jacob").Eval(context).reshape(6, 7).copy())


def test_ports_and_name(fk):
    assert fk.get_name() == "pa10fk"
    assert fk.GetInputPort("th").size() == 7
    assert fk.GetOutputPort("frame").size() == 12
    assert fk.GetOutputPort("jacob").size() == 42
    context = fk.CreateDefaultContext()
    np.testing.assert_array_equal(fk.get_tool(context), IDENTITY_FRAME)


def test_unconnected_input_raises(fk):
    context = fk.CreateDefaultContext()
    with pytest.raises(RuntimeError, match="th"):
        fk.GetOutputPort("frame").Eval(context)


def test_nonfinite_angles_raise_naming_system_and_port(fk):
    context = fk.CreateDefaultContext()
    with pytest.raises(RuntimeError, match="pa10fk.*'th'"):
        evaluate(fk, context, np.r_[0.0, np.nan, 0, 0, 0, 0, 0])


def test_frame_matches_dh_model(fk):
    context = fk.CreateDefaultContext()
    frame, _ = evaluate(fk, context, np.zeros(7))
    np.testing.assert_allclose(frame[9:], [0, 0, 1327.0], atol=1e-9)
    rng = np.random.default_rng(7)
    for _ in range(200):
        q = rng.uniform(-POSITION_LIMITS, POSITION_LIMITS)
        frame, _ = evaluate(fk, context, q)
        T = dh_flange_pose(q)
        np.testing.assert_allclose(frame[9:], T[:3, 3], atol=1e-6)
        R = frame[:9].reshape(3, 3)
        assert rotation_angle(R.T @ T[:3, :3]) < 1e-9


def finite_difference_jacobian(fk, context, q, h=1e-6):
    J = np.zeros((6, 7))
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        plus, _ = evaluate(fk, context, q + dq)
        minus, _ = evaluate(fk, context, q - dq)
        J[:3, i] = (plus[9:] - minus[9:]) / (2 * h)
        R_plus = plus[:9].reshape(3, 3)
        R_minus = minus[:9].reshape(3, 3)
        J[3:, i] = rotation_log(R_plus @ R_minus.T) / (2 * h)
    return J


@pytest.mark.parametrize("tool", [IDENTITY_FRAME, SPEC_TOOL])
def test_jacobian_matches_finite_differences(fk, tool):
    context = fk.CreateDefaultContext()
    fk.set_tool(context, tool)
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = rng.uniform(-0.8 * POSITION_LIMITS, 0.8 * POSITION_LIMITS)
        _, J = evaluate(fk, context, q)
        J_fd = finite_difference_jacobian(fk, context, q)
        # Linear rows in mm/s per rad/s, angular rows in rad/s per rad/s.
        np.testing.assert_allclose(J[:3], J_fd[:3], atol=1e-4)
        np.testing.assert_allclose(J[3:], J_fd[3:], atol=1e-7)


def test_spec_tool_is_flange_then_tool_and_contexts_independent(fk):
    with_tool = fk.CreateDefaultContext()
    without_tool = fk.CreateDefaultContext()
    fk.set_tool(with_tool, SPEC_TOOL)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-POSITION_LIMITS, POSITION_LIMITS)
        flange, _ = evaluate(fk, without_tool, q)
        tool, _ = evaluate(fk, with_tool, q)
        np.testing.assert_allclose(tool, compose_frames(flange, SPEC_TOOL),
                                   atol=1e-9)
        np.testing.assert_allclose(flange[9:], dh_flange_pose(q)[:3, 3],
                                   atol=1e-6)
    # At q = 0 the tool points straight down from 1477 mm.
    tool, _ = evaluate(fk, with_tool, np.zeros(7))
    np.testing.assert_allclose(tool[9:], [0, 0, 1477.0], atol=1e-9)
    np.testing.assert_allclose(tool[:9], SPEC_TOOL[:9], atol=1e-12)
    np.testing.assert_array_equal(fk.get_tool(without_tool), IDENTITY_FRAME)


@pytest.mark.parametrize("bad, words", [
    (np.zeros(12), "not orthonormal"),
    (np.r_[IDENTITY_FRAME[:9], 0, np.nan, 0], "non-finite"),
    (IDENTITY_FRAME[:9], "expected 12 values"),
    (np.r_[RollPitchYaw(0.1, 0.2, 0.3).ToRotationMatrix().matrix().reshape(-1)
           * 1.001, 0, 0, 0], "not orthonormal"),
])
def test_bad_tool_is_refused_and_old_tool_kept(fk, bad, words):
    context = fk.CreateDefaultContext()
    fk.set_tool(context, SPEC_TOOL)
    before, _ = evaluate(fk, context, np.full(7, 0.2))
    with pytest.raises(ValueError, match=f"set_tool.*{words}"):
        fk.set_tool(context, bad)
    np.testing.assert_array_equal(fk.get_tool(context), SPEC_TOOL)
    after, _ = evaluate(fk, context, np.full(7, 0.2))
    np.testing.assert_array_equal(after, before)


def test_cloned_context_has_its_own_plant_context(fk):
    a = fk.CreateDefaultContext()
    frame_a, _ = evaluate(fk, a, np.zeros(7))
    b = a.Clone()
    frame_b, _ = evaluate(fk, b, np.full(7, 0.5))
    np.testing.assert_array_equal(fk.GetOutputPort("frame").Eval(a), frame_a)
    assert not np.allclose(frame_a, frame_b)


DIAGRAMS = Path(__file__).parent.parent / "diagrams"


@pytest.mark.parametrize("source", [None] + sorted(
    p.name for p in DIAGRAMS.glob("*.yaml")))
def test_every_scenario_sets_the_specification_tool_in_pa10fk(source):
    # What a user gets: the tool pa10fk holds in a diagram built from the
    # embedded default or a file in diagrams/, against Ry(π)·Rz(π/4) built
    # here from elementary rotations.
    scenario = LoadScenario(DIAGRAMS / source) if source else LoadScenario()
    np.testing.assert_allclose(frame_from_transform(scenario.tool.transform()),
                               SPEC_TOOL, atol=1e-12)
    teleop = isinstance(scenario.joint_task, JointTeleop) or isinstance(
        scenario.target, (PoseTeleop, GamepadTeleop))
    meshcat = Meshcat() if teleop else None  # the page's controls need one
    build = BuildRmrcDiagram(scenario, meshcat, lcm=DrakeLcm("memq://"))
    pa10fk = build.systems.pa10fk
    context = pa10fk.GetMyContextFromRoot(build.diagram.CreateDefaultContext())
    np.testing.assert_allclose(pa10fk.get_tool(context), SPEC_TOOL,
                               atol=1e-12)
