#!/usr/bin/env python3
"""Where a step of the figure spends its time, callback by callback.

Wraps every Python callback of the figure's systems (output calculations,
cache entries, discrete updates) in a timer before the diagram is built,
runs the kinematic figure of step_cost.py, and prints each callback's own
time per 1 ms step (the time of callbacks it evaluates in turn taken out),
how often it runs per step, and what is left: the Simulator and Drake's
framework in C++. A callback's own time includes Drake's work to reach the
callbacks it evaluates (the dispatch, not their bodies); the timers add
about 0.2 µs per callback.
"""

import argparse
import collections
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from step_cost import make_figure, per_step_us  # noqa: E402

from pa10drake import systems  # noqa: E402
from pa10drake.systems.joint_integrator import JointIntegrator  # noqa: E402

SYSTEMS = [systems.MoveCommand, systems.FrameController,
           systems.CoordinateTransform, systems.ForwardKinematics,
           systems.JacobianTransform, systems.Mixer, systems.JacobianInverse,
           systems.JointJacobian, JointIntegrator]

own_seconds = collections.Counter()
calls = collections.Counter()
_nested = []  # per active callback: the time of the callbacks inside it


def timed(function, key):
    def wrapper(self, *args):
        _nested.append(0.0)
        start = time.perf_counter()
        try:
            return function(self, *args)
        finally:
            elapsed = time.perf_counter() - start
            own_seconds[key] += elapsed - _nested.pop()
            calls[key] += 1
            if _nested:
                _nested[-1] += elapsed
    return wrapper


def instrument():
    for cls in SYSTEMS:
        for name, member in list(vars(cls).items()):
            if callable(member) and (name.startswith("_calc")
                                     or name == "_update"):
                setattr(cls, name, timed(member, f"{cls.__name__}.{name}"))


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--steps", type=int, default=5000)
    args = parser.parse_args()
    instrument()
    figure = make_figure()
    per_step_us(figure, 500)  # warm-up
    own_seconds.clear()
    calls.clear()
    total = per_step_us(figure, args.steps)
    print(f"{'callback':42} {'µs/step':>8} {'calls/step':>11}")
    for key, seconds in own_seconds.most_common():
        print(f"{key:42} {seconds / args.steps * 1e6:8.1f} "
              f"{calls[key] / args.steps:11.2f}")
    inside = sum(own_seconds.values()) / args.steps * 1e6
    print(f"{'all callbacks':42} {inside:8.1f}")
    print(f"{'framework (C++) and timers':42} {total - inside:8.1f}")
    print(f"{'step':42} {total:8.1f}")


if __name__ == "__main__":
    main()
