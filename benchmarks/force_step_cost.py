#!/usr/bin/env python3
"""Per-step cost of the force loop: the press-and-slide diagram beside the
plain dynamic arm, in the same run.

In one process, in alternating runs, the median wall time per 1 ms step of
``diagrams/press_and_slide.yaml`` (the dynamic arm, Drake's contact, the
collision guard with the table touchable) built three ways:

  (f) the plain dynamic arm: no sensor, no force loop, following the same
      slide as a waypoint (in the air, 12 mm above the table);
  (g) the same with the wrist sensor: ft_sensor, ft_cond and force_stop,
      no force loop;
  (h) press and slide: the sensor, force_ctrl through the mixer, the tool
      pressing 10 N on the table (contact) while it slides;

each timed over the steps from 2 s on (after the tare and the contact: the
tool is sliding in (h)), and prints the table and the ratios h/f and g/f.
"""

import argparse
import platform
import statistics
import time
from pathlib import Path

from pydrake.systems.analysis import Simulator

from pa10drake.scenario import LoadScenario, Pose, Waypoints
from pa10drake.station import MakeRmrcDiagram, StartHandFrame

SCENARIO = Path(__file__).resolve().parent.parent / "diagrams" / \
    "press_and_slide.yaml"
WARM_UP = 2.0  # s simulated before the timed steps


def scenarios():
    press = LoadScenario(SCENARIO)
    press.meshcat = False
    sensor = LoadScenario(SCENARIO)
    sensor.meshcat = False
    sensor.force_task = None
    start = StartHandFrame(sensor).translation() * 1000.0
    slide = Waypoints(poses=[Pose(
        xyz_mm=list(start + press.force_task.slide_mm),
        rpy_deg=[0.0, 0.0, 75.0])])
    sensor.frm_ctrl.v_m = press.force_task.slide_speed_mm_s
    sensor.target = slide
    plain = LoadScenario(SCENARIO)
    plain.meshcat = False
    plain.force_task = None
    plain.force_sensor = None
    plain.frm_ctrl.v_m = press.force_task.slide_speed_mm_s
    plain.target = slide
    return {"(f) dynamic arm, no sensor": plain,
            "(g) dynamic arm + wrist sensor": sensor,
            "(h) press and slide (contact)": press}


def per_step_us(diagram, steps):
    simulator = Simulator(diagram)
    simulator.AdvanceTo(WARM_UP)
    start = time.perf_counter()
    simulator.AdvanceTo(WARM_UP + steps * 1e-3)
    return (time.perf_counter() - start) / steps * 1e6


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--steps", type=int, default=2000,
                        help="timed steps per run (default 2000)")
    parser.add_argument("--runs", type=int, default=5,
                        help="alternating runs of each (default 5)")
    args = parser.parse_args()
    diagrams = {name: MakeRmrcDiagram(scenario)
                for name, scenario in scenarios().items()}
    samples = {name: [] for name in diagrams}
    for _ in range(args.runs):
        for name, diagram in diagrams.items():
            samples[name].append(per_step_us(diagram, args.steps))
    median = {name: statistics.median(v) for name, v in samples.items()}
    print(f"machine: {platform.processor() or platform.machine()}, "
          f"{platform.python_implementation()} {platform.python_version()}; "
          f"{args.runs} alternating runs of {args.steps} steps of 1 ms "
          f"after {WARM_UP:g} s")
    print(f"{'case':34} {'median µs/step':>15} {'min':>8} {'max':>8}")
    for name, values in samples.items():
        print(f"{name:34} {median[name]:15.1f} {min(values):8.1f} "
              f"{max(values):8.1f}")
    f, g, h = median.values()
    print(f"ratio h/f (press and slide / plain dynamic arm): {h / f:.2f}")
    print(f"ratio g/f (wrist sensor / plain dynamic arm): {g / f:.2f}")


if __name__ == "__main__":
    main()
