#!/usr/bin/env python3
"""One world target, two base placements: coord_trans and tr_jacob at work.

The same target frame, given in the world frame, is reached by a PA10 bolted
down at two different places. The diagram is the same; only the
base-in-world frame given to coord_trans and tr_jacob differs. The joint
angles differ, the world pose of the tool does not.
"""

import argparse

import numpy as np

from pydrake.systems.analysis import Simulator

from pa10drake.scenario import LoadScenario, Pose, Waypoints
from pa10drake.station import MakeRmrcDiagram


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=15.0,
                        help="simulated seconds per placement, default 15")
    args = parser.parse_args()

    target = Pose(xyz_mm=[900.0, 450.0, 450.0], rpy_deg=[0.0, 0.0, 0.0])
    placements = {
        "base A": Pose(xyz_mm=[400.0, 200.0, 100.0], rpy_deg=[0.0, 0.0, 30.0]),
        # Both bolted to the default table's top (z = 100 mm).
        "base B": Pose(xyz_mm=[1300.0, 900.0, 100.0],
                       rpy_deg=[0.0, 0.0, -120.0]),
    }
    for name, base in placements.items():
        scenario = LoadScenario()
        scenario.base_in_world = base
        scenario.target = Waypoints(poses=[target])
        scenario.duration = args.duration
        diagram = MakeRmrcDiagram(scenario)
        simulator = Simulator(diagram)
        simulator.AdvanceTo(scenario.duration)
        context = simulator.get_context()
        arm = diagram.GetSubsystemByName("vel_7dof")
        coord_trans = diagram.GetSubsystemByName("coord_trans")
        q = arm.GetOutputPort("th").Eval(arm.GetMyContextFromRoot(context))
        frame = coord_trans.GetOutputPort("out").Eval(
            coord_trans.GetMyContextFromRoot(context))
        error = np.linalg.norm(frame[9:] / 1000.0
                               - target.transform().translation()) * 1000.0
        print(f"{name} at {base.xyz_mm} mm, yaw {base.rpy_deg[2]:.0f} deg:")
        print(f"  joint angles (deg) {np.rad2deg(q).round(1).tolist()}")
        print(f"  tool in world (mm) {frame[9:].round(2).tolist()}, "
              f"error {error:.3f} mm")


if __name__ == "__main__":
    main()
