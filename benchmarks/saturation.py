#!/usr/bin/env python3
"""jinv's saturation in the null space: the task scale it reaches, and what
it costs.

* scale: at random postures away from singularities, hand velocities
  beyond what the joints can do at once: the task scale jinv reaches
  (saturation in the null space), the scale of the unsaturated solution
  scaled whole (jinv before it), and the largest scale any joint
  velocities within the speed limits reach (a linear program, Clarabel);
* cost: ns per jinv_solve call where nothing saturates (the unchanged
  path) and where joints saturate, best of alternating repeats; and µs per
  1 ms step over the first 250 steps of the default tour (nothing
  saturates) beside a far target at 3 m/s (saturating throughout).
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from pydrake.solvers import ClarabelSolver, MathematicalProgram

sys.path.insert(0, str(Path(__file__).parent))
from step_cost import per_step_us  # noqa: E402

from pa10drake import _kernels  # noqa: E402
from pa10drake.frames import pack_sequence  # noqa: E402
from pa10drake.pa10 import VELOCITY_LIMITS  # noqa: E402
from pa10drake.scenario import LoadScenario  # noqa: E402
from pa10drake.station import MakeRmrcDiagram  # noqa: E402
from pa10drake.systems import ForwardKinematics  # noqa: E402

ROW_SCALE = np.r_[1.0, 1.0, 1.0, 200.0, 200.0, 200.0]
# The default start, a target 0.9 m away at up to 3 m/s: jinv saturates for
# the first quarter second (the default waypoints never ask that much).
FAR_TARGET = ("{meshcat: false, frm_ctrl: {v_m: 3000}, target: {poses: "
              "[{xyz_mm: [100, 900, 900], rpy_deg: [0, 0, 150]}]}}")
THRESHOLD, MAX_DAMPING = 20.0, 20.0


def jacobian(fk, context, q):
    fk.GetInputPort("th").FixValue(context, q)
    return fk.GetOutputPort("jacob").Eval(context).reshape(6, 7).copy()


def solve(sequence):
    qdot = np.empty(7)
    spectrum = np.empty(14)
    scale, count, held = _kernels.jinv_solve(
        sequence, ROW_SCALE, 1.0 / VELOCITY_LIMITS, THRESHOLD ** -2,
        MAX_DAMPING ** 2, 6, qdot, spectrum, None, None, 0.2)
    return qdot, scale, spectrum[7 + count - 1] if count else 0.0


def optimum(A, b):
    program = MathematicalProgram()
    qdot = program.NewContinuousVariables(7)
    s = program.NewContinuousVariables(1)[0]
    program.AddLinearEqualityConstraint(np.c_[A, -b], np.zeros(6),
                                        np.r_[qdot, s])
    program.AddBoundingBoxConstraint(-VELOCITY_LIMITS, VELOCITY_LIMITS, qdot)
    program.AddBoundingBoxConstraint(0.0, 1.0, s)
    program.AddLinearCost([-1.0], [s])
    return ClarabelSolver().Solve(program).GetSolution(s)


def cases(count, seed, saturating):
    """(sequence, A, b) at random postures, nothing damped; saturating or
    not."""
    rng = np.random.default_rng(seed)
    fk = ForwardKinematics()
    context = fk.CreateDefaultContext()
    found = []
    while len(found) < count:
        J = jacobian(fk, context, rng.uniform(-1.5, 1.5, 7))
        v = rng.normal(size=6)
        size = rng.uniform(200, 2000) if saturating else rng.uniform(5, 50)
        b = np.r_[v[:3] / np.linalg.norm(v[:3]) * size,
                  v[3:] * size / 1000.0]
        sequence = pack_sequence(b, J)
        _, _, damping = solve(sequence)
        free = np.linalg.pinv(J * ROW_SCALE[:, None]) @ (b * ROW_SCALE)
        over = np.max(np.abs(free) / VELOCITY_LIMITS) > 1.0
        if damping == 0.0 and over == saturating:
            found.append((sequence, J * ROW_SCALE[:, None], b * ROW_SCALE,
                          free))
    return found


def scales(count):
    at_optimum, reached, whole_scaled, gains = 0, 0, 0, []
    for sequence, A, b, free in cases(count, 1, saturating=True):
        _, scale, _ = solve(sequence)
        whole = min(1.0, 1.0 / np.max(np.abs(free) / VELOCITY_LIMITS))
        best = optimum(A, b)
        at_optimum += abs(scale - best) <= 1e-6
        reached += scale == 1.0
        whole_scaled += whole < 1.0
        gains.append(scale - whole)
    print(f"scale, {count} saturating cases: at the optimum (within 1e-6) "
          f"{at_optimum}; the whole task (scale 1) reached in {reached} (scaling the "
          f"unsaturated solution whole: in none, {whole_scaled} scaled); scale gained "
          f"over scaling whole: median {np.median(gains):.3f}, largest "
          f"{max(gains):.3f}")


def ns_per_call(sequences, repeats):
    qdot, spectrum = np.empty(7), None
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for sequence in sequences:
            _kernels.jinv_solve(sequence, ROW_SCALE, 1.0 / VELOCITY_LIMITS,
                                THRESHOLD ** -2, MAX_DAMPING ** 2, 6, qdot,
                                spectrum, None, None, 0.2)
        best = min(best, (time.perf_counter() - start) / len(sequences))
    return best * 1e9


def costs(repeats, steps):
    free = [c[0] for c in cases(200, 2, saturating=False)]
    saturating = [c[0] for c in cases(200, 3, saturating=True)]
    times = {"free": [], "saturating": []}
    for _ in range(repeats):
        times["free"].append(ns_per_call(free, 3))
        times["saturating"].append(ns_per_call(saturating, 3))
    print(f"jinv_solve, ns per call (best of {repeats} alternating): "
          f"nothing saturating {min(times['free']):.0f}, saturating "
          f"{min(times['saturating']):.0f}")
    tour = MakeRmrcDiagram(LoadScenario(text="{meshcat: false}"))
    hard = MakeRmrcDiagram(LoadScenario(text=FAR_TARGET))
    steps_us = {"tour": [], "hard": []}
    for _ in range(repeats):
        steps_us["tour"].append(per_step_us(tour, steps))
        steps_us["hard"].append(per_step_us(hard, steps))
    print(f"step, µs per 1 ms step (median of {repeats} alternating runs of "
          f"the first {steps}): the default tour (nothing saturates) "
          f"{np.median(steps_us['tour']):.1f}, a far target at v_m 3000 "
          f"mm/s (joints saturating from the first step) "
          f"{np.median(steps_us['hard']):.1f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--cases", type=int, default=100,
                        help="saturating cases for the scale (default 100)")
    parser.add_argument("--runs", type=int, default=7,
                        help="alternating runs of each cost (default 7)")
    parser.add_argument("--steps", type=int, default=250,
                        help="steps per diagram run (default 250)")
    args = parser.parse_args()
    scales(args.cases)
    costs(args.runs, args.steps)


if __name__ == "__main__":
    main()
