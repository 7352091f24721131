#!/usr/bin/env python3
"""Per-step cost of the RMRC diagram beside Drake's own differential IK.

In one process, in alternating runs, measures the median wall time per 1 ms
step of:

  (a) the specification's figure (MakeRmrcDiagram) with the kinematic arm
      and no display;
  (b) Drake's DifferentialInverseKinematicsIntegrator on MakePa10Plant(),
      the PA10 speed and position limits, the same start and target, 1 ms
      steps (a QP per step, in C++);
  (c) the framework's floor: nine pass-through Python systems in a loop,
      one of them a 1 ms discrete update (the shape of the figure with no
      arithmetic);

  (d) the figure with the collision guard, in a world of a table under the
      base and three boxes beside the path (drake_collision_diffik's
      GUARD_OBSTACLES; within the guard's influence distance all along: the
      table and two pairs of links);
  (e) Drake's DifferentialInverseKinematicsSystem with its
      CollisionConstraint on the same geometry, start and target
      (drake_collision_diffik.py: one QP per step, in C++);

then the same figure with the dynamic arm, with the Meshcat display on and
with jinv keeping to the joint limits, and

  (i) the figure replaying a taught path (a !Path target: a loop of 120
      poses around the start, 6 s, the hand led along it);
  (j) Drake's DifferentialInverseKinematicsIntegrator following the same
      path (the same path system, without the lead, as its desired pose);

and prints the table and the ratios a/b, a/c, d/a, d/e and i/j.
"""

import argparse
import platform
import statistics
import time

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsIntegrator,
    DifferentialInverseKinematicsParameters)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantValueSource

from pa10drake.pa10 import (
    FLANGE_FRAME_NAME, POSITION_LIMITS, VELOCITY_LIMITS, MakePa10Plant)
from pa10drake.frames import frame_from_transform, transform_from_frame
from pa10drake.scenario import (
    DynamicArm, JointLimits, KinematicArm, LoadScenario, Path, Pose)
from pa10drake.station import MakeRmrcDiagram, StartHandFrame
from pa10drake.teach.path_target import PathTarget

from drake_collision_diffik import (
    GUARD_OBSTACLES, MakeDrakeCollisionDiffIk, silenced_solver_output)

STEP = 1e-3


def figure_scenario(kind="kinematic", guard=False):
    """Default start, flange as the tool, base at the origin, one target;
    without the collision guard unless ``guard`` (then GUARD_OBSTACLES)."""
    scenario = LoadScenario()
    scenario.arm = {"kinematic": KinematicArm, "dynamic": DynamicArm}[kind]()
    scenario.obstacles = GUARD_OBSTACLES if guard else []
    if not guard:
        scenario.collision = None
    scenario.base_in_world = Pose()
    scenario.tool = Pose()
    scenario.target.poses = [Pose(xyz_mm=[650.0, 250.0, 500.0],
                                  rpy_deg=[180.0, 0.0, 0.0])]
    return scenario


def make_figure(kind="kinematic", meshcat=None, joint_limits=False,
                guard=False):
    scenario = figure_scenario(kind, guard)
    scenario.jinv.joint_limits = JointLimits() if joint_limits else None
    return MakeRmrcDiagram(scenario, meshcat)


def make_drake_diff_ik():
    scenario = figure_scenario()
    plant = MakePa10Plant()
    params = DifferentialInverseKinematicsParameters(7, 7)
    params.set_joint_velocity_limits((-VELOCITY_LIMITS, VELOCITY_LIMITS))
    params.set_joint_position_limits((-POSITION_LIMITS, POSITION_LIMITS))
    params.set_nominal_joint_position(scenario.initial_positions())
    builder = DiagramBuilder()
    integrator = builder.AddSystem(DifferentialInverseKinematicsIntegrator(
        plant, plant.world_frame(), plant.GetFrameByName(FLANGE_FRAME_NAME),
        STEP, params))
    target = builder.AddSystem(ConstantValueSource(AbstractValue.Make(
        scenario.target.poses[0].transform())))
    builder.Connect(target.get_output_port(),
                    integrator.GetInputPort("X_AE_desired"))
    diagram = builder.Build()

    def make_context():
        context = diagram.CreateDefaultContext()
        integrator.SetPositions(
            integrator.GetMyMutableContextFromRoot(context),
            scenario.initial_positions())
        return context

    return diagram, make_context


def path_scenario():
    """figure_scenario's, its target a !Path: a loop of 120 poses around the
    start's hand pose (100 mm across, the yaw swinging 10°), 6 s."""
    scenario = figure_scenario()
    X = StartHandFrame(scenario)
    p0 = X.translation() * 1000.0
    rpy0 = np.rad2deg(RollPitchYaw(X.rotation()).vector())
    angles = np.linspace(0.0, 2 * np.pi, 121)
    scenario.target = Path(poses=[Pose(
        xyz_mm=(p0 + [50 * np.sin(a), 50 * (1 - np.cos(a)),
                      15 * np.sin(2 * a)]).tolist(),
        rpy_deg=(rpy0 + [0.0, 0.0, 10.0 * np.sin(a)]).tolist())
        for a in angles], times_s=np.linspace(0.0, 6.0, 121).tolist())
    return scenario


def make_path_figure():
    return MakeRmrcDiagram(path_scenario())


class FrameToPose(LeafSystem):
    """A 12-value frame (mm) as the RigidTransform DiffIK takes."""

    def __init__(self):
        super().__init__()
        self._frame = self.DeclareVectorInputPort("frame", 12)
        self.DeclareAbstractOutputPort(
            "X", lambda: AbstractValue.Make(RigidTransform()), self._calc)

    def _calc(self, context, output):
        output.set_value(transform_from_frame(self._frame.Eval(context)))


def make_drake_diff_ik_on_path():
    scenario = path_scenario()
    target = scenario.target
    frames = [frame_from_transform(pose.transform()) for pose in target.poses]
    plant = MakePa10Plant()
    params = DifferentialInverseKinematicsParameters(7, 7)
    params.set_joint_velocity_limits((-VELOCITY_LIMITS, VELOCITY_LIMITS))
    params.set_joint_position_limits((-POSITION_LIMITS, POSITION_LIMITS))
    params.set_nominal_joint_position(scenario.initial_positions())
    builder = DiagramBuilder()
    integrator = builder.AddSystem(DifferentialInverseKinematicsIntegrator(
        plant, plant.world_frame(), plant.GetFrameByName(FLANGE_FRAME_NAME),
        STEP, params))
    # DiffIK tracks the pose it is given: the path without frm_ctrl's lead.
    path = builder.AddSystem(PathTarget(frames, target.times_s, k_pv=1e-12,
                                        period=STEP))
    pose = builder.AddSystem(FrameToPose())
    builder.Connect(path.GetOutputPort("frame"), pose.GetInputPort("frame"))
    builder.Connect(pose.GetOutputPort("X"),
                    integrator.GetInputPort("X_AE_desired"))
    diagram = builder.Build()

    def make_context():
        context = diagram.CreateDefaultContext()
        integrator.SetPositions(
            integrator.GetMyMutableContextFromRoot(context),
            scenario.initial_positions())
        return context

    return diagram, make_context


class PassThrough(LeafSystem):
    def __init__(self):
        super().__init__()
        self._u = self.DeclareVectorInputPort("u", 7)
        self.DeclareVectorOutputPort("y", 7, self._calc)

    def _calc(self, context, output):
        output.SetFromVector(self._u.Eval(context))


class Holder(LeafSystem):
    def __init__(self):
        super().__init__()
        self._u = self.DeclareVectorInputPort("u", 7)
        state = self.DeclareDiscreteState(7)
        self.DeclarePeriodicDiscreteUpdateEvent(STEP, 0.0, self._update)
        self.DeclareStateOutputPort("y", state)

    def _update(self, context, discrete_state):
        discrete_state.set_value(0, self._u.Eval(context) * 0.999 + 1e-3)


def make_floor(n=9):
    builder = DiagramBuilder()
    holder = builder.AddSystem(Holder())
    previous = holder.get_output_port()
    for _ in range(n - 1):
        system = builder.AddSystem(PassThrough())
        builder.Connect(previous, system.get_input_port())
        previous = system.get_output_port()
    builder.Connect(previous, holder.get_input_port())
    return builder.Build()


def per_step_us(diagram, steps, make_context=None):
    """Microseconds per step of ``steps`` 1 ms steps from a fresh start."""
    context = (make_context or diagram.CreateDefaultContext)()
    simulator = Simulator(diagram, context)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(steps * STEP)
    return (time.perf_counter() - start) / steps * 1e6


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--steps", type=int, default=2000,
                        help="steps per run (default 2000)")
    parser.add_argument("--runs", type=int, default=7,
                        help="alternating runs of each (default 7)")
    parser.add_argument("--no-extras", action="store_true",
                        help="skip the dynamic-arm and display rows")
    args = parser.parse_args()

    figure = make_figure()
    guarded = make_figure(guard=True)
    floor = make_floor()
    diff_ik, diff_ik_context = make_drake_diff_ik()
    collision_diff_ik, collision_diff_ik_context = MakeDrakeCollisionDiffIk(
        figure_scenario(guard=True), step=STEP)
    cases = {
        "(a) figure, kinematic arm": lambda: per_step_us(figure, args.steps),
        "(b) Drake DiffIK integrator": lambda: per_step_us(
            diff_ik, args.steps, diff_ik_context),
        "(c) floor: 9 Python systems": lambda: per_step_us(floor, args.steps),
        "(d) figure + collision guard": lambda: per_step_us(
            guarded, args.steps),
        "(e) Drake DiffIK + collision": lambda: per_step_us(
            collision_diff_ik, args.steps, collision_diff_ik_context),
    }
    if not args.no_extras:
        from pydrake.geometry import Meshcat
        dynamic = make_figure("dynamic")
        displayed = make_figure(meshcat=Meshcat())
        limited = make_figure(joint_limits=True)
        cases["figure, dynamic arm"] = lambda: per_step_us(dynamic, args.steps)
        cases["figure, kinematic + display"] = lambda: per_step_us(
            displayed, args.steps)
        cases["figure, kinematic + joint limits"] = lambda: per_step_us(
            limited, args.steps)
    path_figure = make_path_figure()
    path_diff_ik, path_diff_ik_context = make_drake_diff_ik_on_path()
    cases["(i) figure on a taught path"] = lambda: per_step_us(
        path_figure, args.steps)
    cases["(j) Drake DiffIK on the path"] = lambda: per_step_us(
        path_diff_ik, args.steps, path_diff_ik_context)
    samples = {name: [] for name in cases}
    with silenced_solver_output():  # OSQP prints on every solve
        for name, run in cases.items():  # warm-up
            run()
        for _ in range(args.runs):
            for name, run in cases.items():
                samples[name].append(run())
    median = {name: statistics.median(v) for name, v in samples.items()}
    print(f"machine: {platform.processor() or platform.machine()}, "
          f"{platform.python_implementation()} {platform.python_version()}; "
          f"{args.runs} alternating runs of {args.steps} steps of 1 ms")
    print(f"{'case':34} {'median µs/step':>15} {'min':>8} {'max':>8}")
    for name, values in samples.items():
        print(f"{name:34} {median[name]:15.1f} {min(values):8.1f} "
              f"{max(values):8.1f}")
    a = median["(a) figure, kinematic arm"]
    b = median["(b) Drake DiffIK integrator"]
    c = median["(c) floor: 9 Python systems"]
    print(f"ratio a/b (figure / Drake DiffIK): {a / b:.2f}")
    print(f"ratio a/c (figure / framework floor): {a / c:.2f}")
    d = median["(d) figure + collision guard"]
    e = median["(e) Drake DiffIK + collision"]
    print(f"ratio d/a (guarded / unguarded figure): {d / a:.2f}")
    print(f"ratio d/e (guarded figure / Drake DiffIK + collision): "
          f"{d / e:.2f}")
    i = median["(i) figure on a taught path"]
    j = median["(j) Drake DiffIK on the path"]
    print(f"ratio i/j (figure / Drake DiffIK, both on the path): {i / j:.2f}")


if __name__ == "__main__":
    main()
