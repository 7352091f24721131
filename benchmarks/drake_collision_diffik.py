#!/usr/bin/env python3
"""Drake's own differential IK with its collision constraint, on our PA10.

MakeDrakeCollisionDiffIk builds, for one of our scenarios, Drake's
DifferentialInverseKinematicsSystem (pydrake.multibody.inverse_kinematics)
closed into a loop with a 1 ms integrator, on a SceneGraphCollisionChecker
of the very geometry our collision guard watches: the PA10 parsed by
AddPa10 at the scenario's base_in_world, the tool capsule and the
scenario's obstacles (AddPa10CollisionWorld), the same unchecked pairs
(FilterPa10Collisions). The benchmarks set our guard beside it: the cost of
a 1 ms step (step_cost.py) and the quality of the paths (path_quality.py).

Run as a script, it prints the median wall time per 1 ms step on
step_cost's guarded figure, then drives the flange toward a point under the
table top and reports where it ends, the smallest clearance on the way and
whether it stalled.
"""

import argparse
import contextlib
import ctypes
import dataclasses
import logging
import os
import platform
import statistics
import sys
import time

import numpy as np

from pydrake.common.value import AbstractValue, Value
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsSystem as DiffIk)
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.tree import FixedOffsetFrame
from pydrake.planning import (
    CollisionCheckerParams, DofMask, JointLimits, RobotDiagramBuilder,
    SceneGraphCollisionChecker)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BusValue, DiagramBuilder
from pydrake.systems.primitives import (
    ConstantValueSource, ConstantVectorSource, DiscreteTimeIntegrator)

from pa10drake.pa10 import (
    ACCELERATION_LIMITS, FLANGE_FRAME_NAME, NUM_JOINTS, POSITION_LIMITS,
    VELOCITY_LIMITS, AddPa10, AddPa10CollisionWorld, FilterPa10Collisions)
from pa10drake.scenario import (
    Box, CollisionParams, LoadScenario, Obstacle, Pose)
from pa10drake.station import ObstacleGeometries

DIFF_IK_NAME = "drake_diff_ik"
INTEGRATOR_NAME = "integrator"
TOOL_FRAME_NAME = "tool"
# The primary cost's weight: Drake advises about 100 times the joint
# centering cost's, so that centering only picks among equal solutions.
CARTESIAN_QP_WEIGHT = 100.0
# The pull (1/s) toward the start posture in the Jacobian's null space:
# weak (a 10 s time constant), so the motion stays near the minimum-norm
# one (gain 0) of our figure without a joint task, yet the redundancy does
# not drift.
POSTURE_GAIN = 0.1
# A bound on distances far beyond any pair in the PA10's reach: the checker
# takes only finite influence distances.
CLEARANCE_HORIZON = 10.0


def MakeDrakeCollisionDiffIk(scenario, *, step=1e-3):
    """Drake's DifferentialInverseKinematicsSystem driving the PA10 of
    ``scenario`` to its first target, as (diagram, make_context).

    The recipe: LeastSquaresCost tracking the tool frame (flange∘tool,
    a FixedOffsetFrame "pa10::tool") in the world; JointCenteringCost toward
    the start posture (POSTURE_GAIN); JointVelocityLimitConstraint with
    VELOCITY_LIMITS, slowed near POSITION_LIMITS by Drake's default margins
    (zero at 0.0025 rad, full from 0.1 rad); CollisionConstraint with the
    scenario's safety and influence distances (CollisionParams' defaults
    when the scenario has none); CartesianVelocityLimitConstraint.

    The target goes in the way Drake offers for a pose to be held: a
    constant BusValue {"pa10::tool": X_WT} on ``desired_cartesian_poses``,
    which Drake turns into a desired velocity K_VX · error / Δt, clamped per
    component to Vd_TG_limit. With K_VX = Δt / k_pv and Vd_TG_limit v_m per
    axis and v_m / k_pr per rotation axis (the scenario's frm_ctrl values)
    that is frm_ctrl's approach: the error over k_pv, capped — but capped
    per axis, where frm_ctrl caps the norm of the combined error, so on a
    diagonal the tool may move up to √3 v_m. The Cartesian velocity limit
    constraint uses the same limit, as Drake's documentation advises.

    The loop: the commanded velocity goes to a DiscreteTimeIntegrator
    (q ← q + step · v every ``step``) whose output is the system's position;
    this is what Drake's DifferentialInverseKinematicsController does inside,
    without its passive-dof selector and angle wrapping (all seven joints
    are commanded, none wraps). One QP (OSQP) per step. ``make_context()``
    is a fresh root context at the start posture.

    OSQP prints a line to the C stdout on most steps and Drake passes no
    option to stop it: wrap runs in ``silenced_solver_output()``."""
    collision = scenario.collision or CollisionParams()
    start = scenario.initial_positions()
    X_FT = scenario.tool.transform()
    robot_builder = RobotDiagramBuilder(time_step=0.0)
    plant = robot_builder.plant()
    instance = AddPa10(plant, X_WB=scenario.base_in_world.transform())
    # Drake tracks frames of the plant by name: the tool point needs one.
    tool_frame = plant.AddFrame(FixedOffsetFrame(
        TOOL_FRAME_NAME, plant.GetFrameByName(FLANGE_FRAME_NAME, instance),
        X_FT))
    AddPa10CollisionWorld(plant, instance, tool=X_FT,
                          obstacles=ObstacleGeometries(scenario))
    plant.Finalize()
    FilterPa10Collisions(plant, robot_builder.scene_graph(), instance)
    checker = SceneGraphCollisionChecker(CollisionCheckerParams(
        model=robot_builder.Build(), robot_model_instances=[instance],
        # Only edge checks (planning) use the step; the constructor needs one.
        edge_step_size=0.05,
        env_collision_padding=0.0, self_collision_padding=0.0))

    frm_ctrl = scenario.frm_ctrl
    speed_limit = SpatialVelocity(
        w=np.full(3, frm_ctrl.v_m / frm_ctrl.k_pr),
        v=np.full(3, frm_ctrl.v_m / 1000.0))
    limits = JointLimits(
        position_lower=-POSITION_LIMITS, position_upper=POSITION_LIMITS,
        velocity_lower=-VELOCITY_LIMITS, velocity_upper=VELOCITY_LIMITS,
        acceleration_lower=-ACCELERATION_LIMITS,
        acceleration_upper=ACCELERATION_LIMITS)
    recipe = DiffIk.Recipe()
    recipe.AddIngredient(DiffIk.LeastSquaresCost(
        DiffIk.LeastSquaresCost.Config(
            cartesian_qp_weight=CARTESIAN_QP_WEIGHT)))
    recipe.AddIngredient(DiffIk.JointCenteringCost(
        DiffIk.JointCenteringCost.Config(posture_gain=POSTURE_GAIN)))
    recipe.AddIngredient(DiffIk.JointVelocityLimitConstraint(
        DiffIk.JointVelocityLimitConstraint.Config(), limits))
    recipe.AddIngredient(DiffIk.CollisionConstraint(
        DiffIk.CollisionConstraint.Config(
            safety_distance=collision.safety_distance_mm / 1000.0,
            influence_distance=collision.influence_distance_mm / 1000.0)))
    recipe.AddIngredient(DiffIk.CartesianVelocityLimitConstraint(
        DiffIk.CartesianVelocityLimitConstraint.Config(
            V_next_TG_limit=speed_limit.get_coeffs())))

    builder = DiagramBuilder()
    diff_ik = builder.AddNamedSystem(DIFF_IK_NAME, DiffIk(
        recipe=recipe, task_frame="world", collision_checker=checker,
        active_dof=DofMask(NUM_JOINTS, True), time_step=step,
        K_VX=step / frm_ctrl.k_pv, Vd_TG_limit=speed_limit))
    integrator = builder.AddNamedSystem(
        INTEGRATOR_NAME, DiscreteTimeIntegrator(NUM_JOINTS, step))
    desired_poses = BusValue()
    desired_poses.Set(tool_frame.scoped_name().get_full(),
                      Value(scenario.target.poses[0].transform()))
    target = builder.AddNamedSystem(
        "target", ConstantValueSource(AbstractValue.Make(desired_poses)))
    nominal = builder.AddNamedSystem("nominal_posture",
                                     ConstantVectorSource(start))
    builder.Connect(target.get_output_port(),
                    diff_ik.get_input_port_desired_cartesian_poses())
    builder.Connect(nominal.get_output_port(),
                    diff_ik.get_input_port_nominal_posture())
    builder.Connect(diff_ik.get_output_port_commanded_velocity(),
                    integrator.get_input_port())
    builder.Connect(integrator.get_output_port(),
                    diff_ik.get_input_port_position())
    diagram = builder.Build()
    diagram.set_name("drake_collision_diffik")

    def make_context():
        context = diagram.CreateDefaultContext()
        integrator.set_integral_value(
            integrator.GetMyMutableContextFromRoot(context), start)
        return context

    return diagram, make_context


def positions(diagram, context) -> np.ndarray:
    """The joint angles (rad) in the diagram's root ``context``."""
    integrator = diagram.GetSubsystemByName(INTEGRATOR_NAME)
    return integrator.get_output_port().Eval(
        integrator.GetMyContextFromRoot(context)).copy()


def tool_pose(diagram, q) -> RigidTransform:
    """The tool frame (flange∘tool) in the world at angles ``q``."""
    plant = diagram.GetSubsystemByName(DIFF_IK_NAME).plant()
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, q)
    return plant.GetFrameByName(TOOL_FRAME_NAME).CalcPoseInWorld(
        plant_context)


def clearance_mm(diagram, q) -> float:
    """The smallest signed distance (mm) at angles ``q`` among the pairs the
    collision constraint watches (arm and tool against the obstacles, links
    against non-adjacent links), however far."""
    checker = diagram.GetSubsystemByName(DIFF_IK_NAME).collision_checker()
    return 1000.0 * float(np.min(checker.CalcRobotClearance(
        q, CLEARANCE_HORIZON).distances()))


@contextlib.contextmanager
def silenced_solver_output():
    """Sends what C code prints on the process's stdout to /dev/null
    meanwhile (OSQP's "Polishing not needed" on every solve)."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        yield
    finally:
        # C's stdout buffer must empty into /dev/null, not after the restore.
        ctypes.CDLL(None).fflush(None)
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


# ------------------------------------------------------------------ main

# The guarded figure's world (step_cost's (d) and (e)): the base at the
# origin on a table (top at z = 0), three boxes beside the path.
GUARD_OBSTACLES = [
    Obstacle(name="table", shape=Box(size_mm=[1600.0, 1400.0, 50.0]),
             pose=Pose(xyz_mm=[300.0, 100.0, -25.0])),
    Obstacle(name="box1", shape=Box(size_mm=[200.0, 200.0, 200.0]),
             pose=Pose(xyz_mm=[900.0, -400.0, 300.0])),
    Obstacle(name="box2", shape=Box(size_mm=[150.0, 300.0, 150.0]),
             pose=Pose(xyz_mm=[-500.0, 300.0, 400.0])),
    Obstacle(name="box3", shape=Box(size_mm=[200.0, 100.0, 400.0]),
             pose=Pose(xyz_mm=[300.0, 700.0, 300.0])),
]
FIGURE_TARGET = Pose(xyz_mm=[650.0, 250.0, 500.0], rpy_deg=[180.0, 0.0, 0.0])
UNDER_THE_TABLE = Pose(xyz_mm=[650.0, 0.0, -100.0], rpy_deg=[180.0, 0.0, 0.0])
# At rest: the tool point slower than STALL_SPEED (mm/s) for STALL_TIME (s);
# stalled: at rest more than 1 mm (in x and y) from the point above the
# target. (The joints may still turn: the centering acts in the null space.)
STALL_SPEED = 0.1
STALL_TIME = 0.2


def guarded_figure_scenario(target: Pose):
    scenario = LoadScenario()
    scenario.obstacles = GUARD_OBSTACLES
    scenario.base_in_world = Pose()
    scenario.tool = Pose()
    scenario.target.poses = [target]
    return scenario


def per_step_us(diagram, make_context, steps, step):
    """Microseconds per step of ``steps`` steps from a fresh start."""
    simulator = Simulator(diagram, make_context())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(steps * step)
    return (time.perf_counter() - start) / steps * 1e6


class _QpFailureCounter(logging.Handler):
    """Counts Drake's "QP failed to solve, returning zero velocity"."""

    def __init__(self):
        super().__init__(logging.WARNING)
        self.count = 0

    def emit(self, record):
        self.count += "QP failed" in record.getMessage()


@dataclasses.dataclass
class UnderTheTable:
    final_tool_mm: np.ndarray
    min_clearance_mm: float
    stopped_at: float | None  # s, since the tool is at rest; None: moving
    stalled: bool  # stopped short of the point above the target
    qp_failures: int


def run_under_the_table(duration, step) -> UnderTheTable:
    scenario = guarded_figure_scenario(UNDER_THE_TABLE)
    diagram, make_context = MakeDrakeCollisionDiffIk(scenario, step=step)
    context = make_context()
    simulator = Simulator(diagram, context)
    counter = _QpFailureCounter()
    drake_logger = logging.getLogger("drake")
    drake_logger.addHandler(counter)
    q = positions(diagram, context)
    min_clearance = clearance_mm(diagram, q)
    tool_mm = tool_pose(diagram, q).translation() * 1000.0
    still_since = stopped_at = None
    for k in range(1, round(duration / step) + 1):
        simulator.AdvanceTo(k * step)
        q = positions(diagram, context)
        min_clearance = min(min_clearance, clearance_mm(diagram, q))
        tool_next_mm = tool_pose(diagram, q).translation() * 1000.0
        moving = np.linalg.norm(tool_next_mm - tool_mm) / step >= STALL_SPEED
        tool_mm = tool_next_mm
        if moving:
            still_since = stopped_at = None
        elif still_since is None:
            still_since = k * step
        elif stopped_at is None and k * step - still_since >= STALL_TIME:
            stopped_at = still_since
    drake_logger.removeHandler(counter)
    off_target = np.linalg.norm(tool_mm[:2] - UNDER_THE_TABLE.xyz_mm[:2])
    return UnderTheTable(
        final_tool_mm=tool_mm, min_clearance_mm=min_clearance,
        stopped_at=stopped_at,
        stalled=stopped_at is not None and off_target > 1.0,
        qp_failures=counter.count)


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--steps", type=int, default=2000,
                        help="steps per timed run (default 2000)")
    parser.add_argument("--runs", type=int, default=5,
                        help="timed runs (default 5)")
    parser.add_argument("--duration", type=float, default=6.0,
                        help="seconds toward the point under the table "
                             "(default 6)")
    args = parser.parse_args()
    step = 1e-3

    diagram, make_context = MakeDrakeCollisionDiffIk(
        guarded_figure_scenario(FIGURE_TARGET), step=step)
    with silenced_solver_output():
        per_step_us(diagram, make_context, args.steps, step)  # warm-up
        samples = [per_step_us(diagram, make_context, args.steps, step)
                   for _ in range(args.runs)]
        table = run_under_the_table(args.duration, step)
    print(f"machine: {platform.processor() or platform.machine()}, "
          f"{platform.python_implementation()} {platform.python_version()}; "
          f"{args.runs} runs of {args.steps} steps of 1 ms")
    print(f"Drake DiffIK system + collision constraint, guarded figure: "
          f"median {statistics.median(samples):.1f} µs/step "
          f"(min {min(samples):.1f}, max {max(samples):.1f})")
    x, y, z = table.final_tool_mm
    stopped = ("the tool still moving at the end" if table.stopped_at is None
               else f"the tool at rest from t = {table.stopped_at:.3f} s")
    print(f"target {UNDER_THE_TABLE.xyz_mm} mm (table top z = 0), "
          f"{args.duration:g} s: tool ends at ({x:.1f}, {y:.1f}, {z:.1f}) mm, "
          f"smallest clearance {table.min_clearance_mm:.3f} mm "
          f"(safety {CollisionParams().safety_distance_mm:g} mm); {stopped}; "
          f"stalled: {'yes' if table.stalled else 'no'}; "
          f"QP failures: {table.qp_failures}")


if __name__ == "__main__":
    main()
