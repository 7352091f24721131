#!/usr/bin/env python3
"""How the per-step cost grows with the stacked rows and with the arms.

* rows: a diagram of a stacked sequence (rows × 8, random full-rank rows,
  changing every step) → jinv → the kinematic arm's integrator, for rows
  from 6 up to m_max = 100;
* arms: 1, 2, 4 and 8 complete RMRC figures (kinematic arm, default tour)
  in one diagram.

Prints µs per 1 ms step (median of alternating runs) and the cost per row
or per arm.
"""

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

from pydrake.systems.framework import DiagramBuilder, LeafSystem

sys.path.insert(0, str(Path(__file__).parent))
from step_cost import per_step_us  # noqa: E402

from pa10drake.scenario import LoadScenario  # noqa: E402
from pa10drake.station import AddRmrc  # noqa: E402
from pa10drake.systems import JacobianInverse, JointIntegrator  # noqa: E402


class TurningSequence(LeafSystem):
    """A stacked sequence that changes every step (so jinv recomputes):
    random full-rank rows, their task velocities turning with time."""

    def __init__(self, rows, seed=0):
        super().__init__()
        rng = np.random.default_rng(seed)
        self._table = np.column_stack([rng.normal(size=rows),
                                       rng.normal(size=(rows, 7)) * 300.0])
        self.DeclareVectorOutputPort(
            "y_jacob", rows * 8, self._calc,
            prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output):
        table = output.get_mutable_value().reshape(self._table.shape)
        table[:] = self._table
        table[:, 0] *= np.cos(context.get_time())


def rows_diagram(rows, seed=0):
    builder = DiagramBuilder()
    source = builder.AddSystem(TurningSequence(rows, seed))
    jinv = builder.AddSystem(JacobianInverse(rows=rows))
    arm = builder.AddSystem(JointIntegrator())
    builder.Connect(source.get_output_port(), jinv.GetInputPort("y_jacob"))
    builder.Connect(jinv.GetOutputPort("vel"), arm.GetInputPort("vel"))
    return builder.Build()


def arms_diagram(count):
    builder = DiagramBuilder()
    for k in range(count):
        AddRmrc(builder, LoadScenario(), prefix=f"arm{k + 1}/")
    return builder.Build()


def median_cost(diagram, steps, runs):
    per_step_us(diagram, steps // 4)  # warm-up
    return statistics.median(per_step_us(diagram, steps) for _ in range(runs))


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()

    print("rows  µs/step  µs/row")
    for rows in (6, 13, 25, 50, 100):
        cost = median_cost(rows_diagram(rows), args.steps, args.runs)
        print(f"{rows:4d} {cost:8.1f} {cost / rows:7.2f}")
    print("arms  µs/step  µs/arm")
    for count in (1, 2, 4, 8):
        cost = median_cost(arms_diagram(count), args.steps, args.runs)
        print(f"{count:4d} {cost:8.1f} {cost / count:7.1f}")


if __name__ == "__main__":
    main()
