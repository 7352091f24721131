"""frm_ctrl's arrival on the axes it drives: the axes another task drives
(the force loop's) do not hold up a waypoint."""

import numpy as np
import pytest

from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.analysis import Simulator

from pa10drake.frames import frame_from_rotation_position
from pa10drake.scenario import LoadScenario
from pa10drake.station import BuildRmrcDiagram
from pa10drake.systems import FrameController


def state(frm_ctrl, ref, cur):
    context = frm_ctrl.CreateDefaultContext()
    frm_ctrl.GetInputPort("ref_frm").FixValue(context, ref)
    frm_ctrl.GetInputPort("cur_frm").FixValue(context, cur)
    return frm_ctrl.GetOutputPort("state").Eval(context)[0]


def test_arrival_leaves_out_the_axes_weighted_zero():
    down = RotationMatrix(RollPitchYaw(np.pi, 0.0, 0.3)).matrix()
    cur = frame_from_rotation_position(down, [900.0, 500.0, 300.0])
    ref = frame_from_rotation_position(down, [900.0, 500.0, 250.0])
    assert state(FrameController(), ref, cur) == 0.0
    # World z left out: arrived.
    assert state(FrameController(arrival_weights=[1, 1, 0, 1, 1, 1]),
                 ref, cur) == 1.0
    # The tool's z points down the world's: the same in the tool's axes.
    assert state(FrameController(arrival_weights=[1, 1, 0, 1, 1, 1],
                                 arrival_frame="tool"), ref, cur) == 1.0
    assert state(FrameController(arrival_weights=[0, 0, 1, 1, 1, 1],
                                 arrival_frame="tool"), ref, cur) == 0.0
    # An error on a weighted axis still holds it up.
    turned = frame_from_rotation_position(
        RotationMatrix(RollPitchYaw(np.pi, 0.0, 0.4)).matrix(),
        [900.0, 500.0, 250.0])
    assert state(FrameController(arrival_weights=[1, 1, 0, 1, 1, 1]),
                 turned, cur) == 0.0


def test_arrival_weights_are_checked_and_a_refusal_keeps_the_old():
    with pytest.raises(ValueError, match="arrival_weights must be 6"):
        FrameController(arrival_weights=[1, 1, 1])
    with pytest.raises(ValueError, match="arrival_frame must be"):
        FrameController(arrival_frame="base")
    frm_ctrl = FrameController()
    context = frm_ctrl.CreateDefaultContext()
    frm_ctrl.set_arrival_weights(context, [1, 1, 0, 1, 1, 1])
    with pytest.raises(ValueError, match=">= 0"):
        frm_ctrl.set_arrival_weights(context, [1, 1, -1, 1, 1, 1])
    np.testing.assert_array_equal(frm_ctrl.get_arrival_weights(context),
                                  [1, 1, 0, 1, 1, 1])


def test_orientation_waypoints_advance_under_hand_guiding():
    # The force loop drives x y z (nobody pushes: the dynamic arm holds
    # where its servo leaves it), frm_ctrl the orientation through two
    # waypoints at the start's position: both are reached.
    start = LoadScenario(text="{arm: !DynamicArm {}}")
    build = BuildRmrcDiagram(start)
    context = build.diagram.CreateDefaultContext()
    coord_trans = build.systems.coord_trans
    hand = coord_trans.GetOutputPort("out").Eval(
        coord_trans.GetMyContextFromRoot(context))
    rpy = np.rad2deg(RollPitchYaw(RotationMatrix(
        hand[:9].reshape(3, 3))).vector())
    xyz = hand[9:].tolist()
    poses = [{"xyz_mm": xyz, "rpy_deg": (rpy + [0.0, 0.0, turn]).tolist()}
             for turn in (15.0, -15.0)]
    scenario = LoadScenario(text=(
        "{arm: !DynamicArm {}, target: !Waypoints {poses: %s}, "
        "force_task: !HandGuiding {axes: [1, 1, 1, 0, 0, 0]}}" % poses))
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(12.0)
    log = build.LogArrays(simulator.get_context())
    last = frame_from_rotation_position(RotationMatrix(RollPitchYaw(
        np.deg2rad(poses[1]["rpy_deg"]))).matrix(), xyz)
    np.testing.assert_allclose(log["target"][-1], last, atol=1e-9)
    R = log["frame"][-1, :9].reshape(3, 3)
    turned = np.rad2deg(np.arccos(np.clip(
        (np.trace(R @ last[:9].reshape(3, 3).T) - 1) / 2, -1, 1)))
    arrivals = np.count_nonzero(np.diff(log["state"]) > 0.5)
    print(f"arrivals {arrivals}; {turned:.3f}° from the second waypoint; "
          f"the hand {np.linalg.norm(log['frame'][-1, 9:] - xyz):.2f} mm "
          f"from the start")
    assert arrivals >= 2
    assert turned < 0.5
