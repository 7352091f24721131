#!/usr/bin/env python3
"""Teach by showing from Python: push the simulated arm's tool along a
path, record it, and replay it on the kinematic arm.

The dynamic arm under hand guiding is pushed by scripted forces (a person's
hand, in simulation); the diagram's TeachRecorder (``teach=True``) records
the hand's path and, at the pauses, a pose as the page's button would.
TaughtScenario turns the record into the scenario `--teach` writes; the
replay's hand is then compared with the taught path.
"""

import argparse

import numpy as np

from pydrake.systems.analysis import Simulator

from pa10drake.plotting import PathDistance
from pa10drake.scenario import LoadScenario
from pa10drake.station import BuildRmrcDiagram
from pa10drake.teach.taught_scenario import (
    PoseWords, TaughtScenario, WriteTaughtScenario)

START = "{xyz_mm: [950, 500, 400], rpy_deg: [0, 0, 75]}"
TEACHING = f"""
arm: !DynamicArm {{}}
initial_hand_pose: {START}
target: !Waypoints {{poses: [{START}]}}
force_task: !HandGuiding {{}}
duration: 5.0
pushes:
- {{t0_s: 0.5, duration_s: 1.0, force_n: [10, 0, 0]}}
- {{t0_s: 2.0, duration_s: 1.0, force_n: [0, 8, 6]}}
teach: {{path_every_mm: 5, path_every_deg: 2}}
"""


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", metavar="F.yaml",
                        help="also write the replay scenario here")
    args = parser.parse_args()

    scenario = LoadScenario(data=TEACHING)
    build = BuildRmrcDiagram(scenario, teach=True)
    simulator = Simulator(build.diagram)
    recorder = build.teach
    context = recorder.GetMyContextFromRoot(simulator.get_context())
    for pause in (0.3, 1.9, 4.9):  # a pose at each pause
        simulator.AdvanceTo(pause)
        number, pose = recorder.RecordPose(context)
        print(f"taught pose {number}: {PoseWords(pose.frame)}")
    simulator.AdvanceTo(scenario.duration)
    record = recorder.Finish(context)

    replay, words = TaughtScenario(scenario, record)
    print(f"taught: {words}")
    if args.out:
        WriteTaughtScenario(args.out, replay, "taught by "
                            "examples/teach_and_replay.py")
        print(f"written to {args.out}")

    replay.arm = LoadScenario(text="{arm: !KinematicArm {}}").arm
    build = BuildRmrcDiagram(replay, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(replay.duration)
    hand = build.LogArrays(simulator.get_context())["frame"][:, 9:]
    taught = np.array([pose.xyz_mm for pose in replay.target.poses])
    print(f"replay on the kinematic arm: at most "
          f"{PathDistance(hand, taught).max():.3f} mm from the taught path, "
          f"{np.linalg.norm(hand[-1] - taught[-1]):.3f} mm from its end")


if __name__ == "__main__":
    main()
