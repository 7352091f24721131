#!/usr/bin/env python3
"""Change the hand speed limit v_m at run time through frm_ctrl's service.

The arm starts toward a far target at the default v_m = 200 mm/s; after two
seconds, set_param lowers v_m on the running Context and the hand slows at
once. Prints the hand speed before and after.
"""

import argparse

import numpy as np

from pydrake.systems.analysis import Simulator

from pa10drake.scenario import LoadScenario, Pose, Waypoints
from pa10drake.station import MakeRmrcDiagram


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--v-m", type=float, default=50.0,
                        help="the new speed limit (mm/s), default 50")
    parser.add_argument("--switch-at", type=float, default=2.0,
                        help="when to change it (s), default 2")
    args = parser.parse_args()

    scenario = LoadScenario()
    scenario.target = Waypoints(poses=[Pose(xyz_mm=[950.0, 120.0, 540.0],
                                            rpy_deg=[0.0, 0.0, 75.0])])
    diagram = MakeRmrcDiagram(scenario, log=True)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    frm_ctrl = diagram.GetSubsystemByName("frm_ctrl")
    frm_ctrl_context = frm_ctrl.GetMyMutableContextFromRoot(context)

    simulator.AdvanceTo(args.switch_at)
    k_pv, v_m, k_pr = frm_ctrl.get_param(frm_ctrl_context)
    frm_ctrl.set_param(frm_ctrl_context, k_pv, args.v_m, k_pr)
    simulator.AdvanceTo(args.switch_at + 2.0)

    log = diagram.GetSubsystemByName("log_frame").FindLog(context)
    t = log.sample_times()
    p = log.data()[9:].T
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)

    def speed_at(time):
        return speed[np.searchsorted(t, time) - 1]

    print(f"v_m {v_m:.0f} mm/s: hand speed at t = {args.switch_at - 0.5:.1f} "
          f"s is {speed_at(args.switch_at - 0.5):.1f} mm/s")
    print(f"set_param(v_m = {args.v_m:.0f}) at t = {args.switch_at:.1f} s")
    print(f"v_m {args.v_m:.0f} mm/s: hand speed at t = "
          f"{args.switch_at + 0.5:.1f} s is "
          f"{speed_at(args.switch_at + 0.5):.1f} mm/s")
    print(f"now: k_pv, v_m, k_pr = {frm_ctrl.get_param(frm_ctrl_context)}")


if __name__ == "__main__":
    main()
