"""A person at the controls: no bursts when the simulation falls behind,
the pages' stop and home buttons."""

import time

import numpy as np
import pytest

from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from pa10drake.cli import _run
from pa10drake.scenario import LoadScenario
from pa10drake.station import MakeRmrcDiagram

S1 = "S1 (rad/s)"


def held_input_travel(drop_lag, stall_s=0.5, hold_s=1.0):
    """Joint teleop at real time: the machine stalls for ``stall_s`` (the
    simulation falls that far behind), then S1's slider is held at 0.5
    rad/s for ``hold_s`` of wall time. Returns S1's travel (rad)."""
    scenario = LoadScenario("diagrams/joint_teleop.yaml")
    scenario.duration = 3.0
    meshcat = Meshcat()
    diagram = MakeRmrcDiagram(scenario, meshcat)
    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(1.0)
    arm = diagram.GetSubsystemByName("vel_7dof")
    events = {}

    def monitor(context):
        now = time.monotonic()
        if "stalled" not in events and context.get_time() >= 0.3:
            time.sleep(stall_s)
            events["stalled"] = True
            events["pressed"] = time.monotonic()
            meshcat.SetSliderValue(S1, 0.5)
        elif "pressed" in events and "released" not in events and \
                now - events["pressed"] >= hold_s:
            events["released"] = now
            meshcat.SetSliderValue(S1, 0.0)
            events["th_released"] = arm.GetOutputPort("th").Eval(
                arm.GetMyContextFromRoot(context))[0]
        return EventStatus.DidNothing()

    simulator.set_monitor(monitor)
    simulator.Initialize()
    move = diagram.GetSubsystemByName("move")
    _run(simulator, scenario, move, move.GetMyContextFromRoot(
        simulator.get_context()), drop_lag=drop_lag)
    th = arm.GetOutputPort("th").Eval(arm.GetMyContextFromRoot(
        simulator.get_context()))
    assert th[0] == pytest.approx(events["th_released"], abs=1e-3)
    return th[0]


def test_a_held_input_moves_the_arm_no_longer_than_it_was_held():
    # Dropping the lag: 1 s of wall time held moves S1 at most 0.5 rad
    # (plus a step); catching up (Drake's pacing, as the scripted tours
    # do) would run 1.5 s of simulated time in that second.
    assert held_input_travel(drop_lag=True) <= 0.5 * 1.0 + 0.01
    assert held_input_travel(drop_lag=False) > 0.5 * 1.3
