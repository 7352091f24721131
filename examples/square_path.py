#!/usr/bin/env python3
"""Trace a square in the world frame with the PA10's tool.

The corners are waypoints in the world frame, around the default start pose;
move advances to the next corner when frm_ctrl reports arrival. Prints, per
edge, the time taken and how far the tool strayed from the straight edge.
"""

import argparse

import numpy as np

from pydrake.systems.analysis import Simulator

from pa10drake.scenario import LoadScenario, Pose, Waypoints
from pa10drake.station import MakeRmrcDiagram


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--side", type=float, default=200.0,
                        help="side of the square (mm), default 200")
    parser.add_argument("--plot", metavar="F.png", help="plot the run")
    args = parser.parse_args()

    scenario = LoadScenario()
    # The square in the world's y-z plane, in front of the start pose.
    x, y, z = 950.0, 520.0, 450.0
    h = args.side / 2
    corners = [(y - h, z - h), (y + h, z - h), (y + h, z + h), (y - h, z + h),
               (y - h, z - h)]
    scenario.target = Waypoints(
        poses=[Pose(xyz_mm=[x, cy, cz], rpy_deg=[0.0, 0.0, 75.0])
               for cy, cz in corners],
        dwell_time=0.0)
    scenario.duration = 40.0
    diagram = MakeRmrcDiagram(scenario, log=True)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(scenario.duration)
    context = simulator.get_context()

    def log(name):
        return diagram.GetSubsystemByName(f"log_{name}").FindLog(context)

    t = log("state").sample_times()
    state = log("state").data()[0]
    p = log("frame").data()[9:].T
    arrivals = np.flatnonzero(np.diff(state) > 0.5) + 1
    print(f"square of side {args.side:.0f} mm at x = {x:.0f} mm (world)")
    # The first arrival is at the first corner, from the start pose.
    for k in range(1, min(len(arrivals), len(corners))):
        a, b = arrivals[k - 1], arrivals[k]
        start = np.array([x, *corners[k - 1]])
        end = np.array([x, *corners[k]])
        edge = (end - start) / np.linalg.norm(end - start)
        offsets = p[a:b] - start
        deviation = np.linalg.norm(offsets - np.outer(offsets @ edge, edge),
                                   axis=1).max()
        print(f"edge {k}: {t[b] - t[a]:5.2f} s, max deviation from the "
              f"straight edge {deviation:.3f} mm")
    print(f"corners reached: {len(arrivals)} of {len(corners)}")
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(5, 5))
        ax.plot(p[:, 1], p[:, 2], label="tool path")
        ax.plot(*np.array(corners).T, "k--", lw=0.8, label="square")
        ax.set_xlabel("world y (mm)")
        ax.set_ylabel("world z (mm)")
        ax.set_aspect("equal")
        ax.legend()
        fig.savefig(args.plot, dpi=90)
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
