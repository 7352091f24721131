#!/usr/bin/env python3
"""Path quality: pa10drake beside Drake's differential IK integrator.

A fixed suite of targets and paths (straight lines, a square, large
reorientations, passes near singularities, targets at the limits) is run
through

  pa10drake: the specification's figure (AddRmrc, kinematic arm, frm_ctrl
      with k_pv 1 s, v_m 200 mm/s, k_pr 200 mm, tolerance 1 mm; waypoints
      through move with dwell 0), and
  Drake DiffIK: DifferentialInverseKinematicsIntegrator on MakePa10Plant()
      with the PA10 VELOCITY_LIMITS and POSITION_LIMITS as joint velocity and
      position limits, the nominal posture = the start posture, time step
      1 ms (open loop on its own integrated state).

Both use the flange as the end effector (tool and base_in_world identity),
the same start posture per case and 1 ms steps.

What DiffIK is fed: NOT the target directly. A small LeafSystem in this
file (ReferenceGenerator, discrete state = the reference pose) produces a
smoothly moving desired pose on X_AE_desired that mirrors frm_ctrl: each
step it moves the reference toward the target by the combined error
e = [p_t - p_ref (mm); k_pr log(R_t R_refᵀ)] times 1/k_pv, scaled down to
|e|/k_pv = v_m when faster (k_pv 1 s, v_m 200 mm/s, k_pr 200 mm): a
first-order approach with the hand speed capped at v_m. (frm_ctrl applies
the same law to the measured hand; here the reference is open loop and
DiffIK tracks it, one step behind.) For the square the generator advances to
the next corner when DiffIK's hand is within frm_ctrl's arrival rule
(combined error ≤ 1 mm, i.e. within 1 mm and 0.005 rad), the same rule by
which pa10drake's move advances; there is no per-corner timeout in either.

The suite (start posture 0 30 0 90 0 60 0 deg unless named; positions in
the base frame, the flange there at 641 0 387 mm pointing down):
  3 straight lines of 300, 292 and 392 mm at fixed orientation;
  a square of side 200 mm in the y-z plane (corners in sequence, back to
  the start);
  rotations of 90° and 150° about world x, position fixed;
  two wrist passes through W1 = 0: from the start posture (W1 60° → −45°;
  at W1 = 0 the 7-joint Jacobian is still well conditioned), and at S2 = 0
  (W1 40° → −40°: with S1 ∥ S3 and E2 ∥ W2 the arm is nearly singular);
  from q = 0 (straight up, singular) to 300 0 1200 mm;
  from S1 = 170° to the flange pose of S1 = 190°: the pose needs S1 past
  its 177° limit along the obvious path, but the redundancy (S3, E2, W2)
  can reach it within the limits;
  a pose that needs E1 = 145° (limit 137°: the wrist too close to the
  shoulder; unreachable, no redundancy helps);
  a target 3 m away (unreachable).

Metrics per case and solver:
  t reach    first time within 1 mm and 0.01 rad of the (last) target, or
             "—" if never within the time budget (15 s; 30 s for the square);
  dev        max distance (mm) of the hand from the straight segment
             start→target (for the square: from the edge being traced; each
             edge starts where the last corner was judged reached, up to
             1 mm away from it, so about 1 mm is the floor there);
  q̇/lim      peak joint speed as a fraction of its limit, max over joints
             of |Δq_i/Δt| / limit_i;
  lim hits   steps with any joint within 1e-6 rad of its software limit;
  fail       "not reached", "NaN" or "limit exceeded" (beyond a position
             limit by 1e-9 rad or a speed limit by 1e-6 relative).
A second table gives where each run ended (final errors), the peak hand
speed (mm/s; the reference is capped at v_m = 200), the joint speed over
the last 0.1 s (at rest or still creeping), the smallest |W1| and the
smallest singular value of the 6×7 Jacobian along the way (angular rows
times k_pr = 200 mm/rad, so mm/rad; jinv damps below 20), and DiffIK's
logged status changes ("stuck", "no solution"). The summary line counts
cases reached and failures for each solver; two targets (E1 145°, 3 m) are
unreachable by design, so "not reached" is the expected outcome there.

Then the obstacle cases (skipped with --no-obstacles), in the default
scenario's world (its base, 150 mm tool and table, the collision guard at
20 mm, influence 100 mm), each a target for the tool point at the start
orientation: under the table top (straight below the start, and 300 mm
aside), behind a wall (a 300 × 40 × 400 mm box across the straight path)
and beside the shoulder (the forearm folds toward the upper arm). Through

  pa10drake: the default figure with its collision guard (AddRmrc,
      kinematic arm, waypoint with dwell 0), and
  Drake DiffIK + collision: DifferentialInverseKinematicsSystem with its
      CollisionConstraint on the same geometry (drake_collision_diffik.py),
      its target held on desired_cartesian_poses;

both judged on the same model (the Drake diagram's tool frame and
collision checker, every 1 ms step): t reach (tool point within 1 mm of
the goal: the target, or under the table the point 20 mm above the top),
final error to the goal, the smallest clearance among all checked pairs
along the way, a stall (at rest, under 0.1 mm/s for 0.2 s, short of the
goal; where), and Drake's "QP failed" count.

Runs in about four minutes on two cores (budgets scale with
--budget-scale; the obstacle cases run 10 s each).
"""

import argparse
import dataclasses
import logging
import math
import re
import time

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsIntegrator,
    DifferentialInverseKinematicsParameters)
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from pa10drake.frames import frame_from_transform
from pa10drake.pa10 import (
    FLANGE_FRAME_NAME, JOINT_NAMES, POSITION_LIMITS, VELOCITY_LIMITS,
    MakePa10Plant)
from pa10drake.scenario import (
    Box, CollisionParams, JointLimits, KinematicArm, LoadScenario, Obstacle,
    Pose, Waypoints)
from pa10drake.station import AddRmrc, StartHandFrame

from drake_collision_diffik import (
    MakeDrakeCollisionDiffIk, clearance_mm, positions, silenced_solver_output,
    tool_pose)

STEP = 1e-3
K_PV, V_M, K_PR, TOLERANCE = 1.0, 200.0, 200.0, 1.0
REACH_MM, REACH_RAD = 1.0, 0.01
NEAR_LIMIT = 1e-6
START_DEG = [0.0, 30.0, 0.0, 90.0, 0.0, 60.0, 0.0]

_PLANT = MakePa10Plant()
_PLANT_CONTEXT = _PLANT.CreateDefaultContext()
_FLANGE = _PLANT.GetFrameByName(FLANGE_FRAME_NAME)


def fk(q) -> RigidTransform:
    """The flange in the base (= world) frame, metres."""
    _PLANT.SetPositions(_PLANT_CONTEXT, np.asarray(q, float))
    return _PLANT.CalcRelativeTransform(_PLANT_CONTEXT, _PLANT.world_frame(),
                                        _FLANGE)


def min_singular_value(q) -> float:
    """σ_min of the 6×7 flange Jacobian, angular rows × k_pr (mm/rad)."""
    _PLANT.SetPositions(_PLANT_CONTEXT, np.asarray(q, float))
    J = _PLANT.CalcJacobianSpatialVelocity(
        _PLANT_CONTEXT, JacobianWrtVariable.kQDot, _FLANGE, [0, 0, 0],
        _PLANT.world_frame(), _PLANT.world_frame())
    J = np.vstack([J[:3] * K_PR, J[3:] * 1000.0])
    return float(np.linalg.svd(J, compute_uv=False)[-1])


def moved(X: RigidTransform, dp_mm=(0, 0, 0), axis=(1, 0, 0),
          angle_deg=0.0) -> RigidTransform:
    """X translated by dp (mm, world) and rotated about a world axis
    through its own origin."""
    a = np.asarray(axis, float)
    R = RotationMatrix(AngleAxis(np.deg2rad(angle_deg), a / np.linalg.norm(a)))
    return RigidTransform(R @ X.rotation(),
                          X.translation() + np.asarray(dp_mm) / 1000.0)


@dataclasses.dataclass
class Case:
    name: str
    start_deg: list
    targets: list          # RigidTransforms (m), in order
    budget: float = 15.0   # s
    reachable: bool = True


def suite() -> list[Case]:
    q0 = np.deg2rad(START_DEG)
    X0 = fk(q0)
    s = START_DEG
    corners = [moved(X0, d) for d in
               ((0, 200, 0), (0, 200, 200), (0, 0, 200), (0, 0, 0))]
    q_up = [0.0] * 7
    q_near_limit = [170.0, 30.0, 0.0, 90.0, 0.0, 60.0, 0.0]
    return [
        Case("line +y 300 mm", s, [moved(X0, (0, 300, 0))]),
        Case("line −x+z 292 mm", s, [moved(X0, (-250, 0, 150))]),
        Case("line diagonal 392 mm", s, [moved(X0, (-160, -320, 160))]),
        Case("square 200 mm (y–z)", s, corners, budget=30.0),
        Case("rotate 90° about x", s, [moved(X0, axis=(1, 0, 0),
                                             angle_deg=90)]),
        Case("rotate 150° about x", s, [moved(X0, axis=(1, 0, 0),
                                              angle_deg=150)]),
        Case("wrist W1 60° → −45°", s,
             [fk(np.deg2rad([0, 30, 0, 90, 0, -45, 0]))]),
        Case("wrist W1 40° → −40° at S2 = 0", [0, 0, 0, 90, 0, 40, 0],
             [fk(np.deg2rad([0, 0, 0, 90, 0, -40, 0]))]),
        Case("from q = 0, lateral", q_up,
             [RigidTransform(np.array([0.3, 0.0, 1.2]))]),
        Case("S1 170° → 190° pose", q_near_limit,
             [fk(np.deg2rad([190, 30, 0, 90, 0, 60, 0]))]),
        Case("needs E1 145° (limit 137°)", s,
             [fk(np.deg2rad([0, 45, 0, 145, 0, -10, 0]))], reachable=False),
        Case("3 m away", s, [RigidTransform(
            RotationMatrix.MakeYRotation(np.pi / 2), [3.0, 0.0, 0.8])],
             reachable=False),
    ]


# ---------------------------------------------------------------- pa10drake

def run_pa10drake(case: Case, joint_limits=False):
    """(t, q N×7, hand positions N×3 mm, rotations N×3×3, target index N).
    With ``joint_limits``, jinv keeps to the joint limits (scenario
    ``jinv: {joint_limits: {}}``)."""
    scenario = LoadScenario()
    scenario.jinv.joint_limits = JointLimits() if joint_limits else None
    scenario.initial_joint_angles_deg = list(case.start_deg)
    scenario.base_in_world = Pose()
    scenario.tool = Pose()
    scenario.target = Waypoints(poses=[], dwell_time=0.0)
    scenario.arm = KinematicArm()
    scenario.obstacles = []  # free space, as for Drake's DiffIK here
    scenario.collision = None
    scenario.meshcat = False
    scenario.time_step = STEP
    scenario.frm_ctrl.k_pv, scenario.frm_ctrl.v_m = K_PV, V_M
    scenario.frm_ctrl.k_pr, scenario.frm_ctrl.tolerance = K_PR, TOLERANCE
    builder = DiagramBuilder()
    s = AddRmrc(builder, scenario)
    log_th = LogVectorOutput(s.arm.GetOutputPort("th"), builder, STEP)
    log_frame = LogVectorOutput(s.coord_trans.GetOutputPort("out"), builder,
                                STEP)
    log_target = LogVectorOutput(s.move.GetOutputPort("frame"), builder, STEP)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    frames = [frame_from_transform(X) for X in case.targets]
    s.move.set_waypoints(s.move.GetMyMutableContextFromRoot(context), frames)
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(case.budget)
    th = log_th.FindLog(context)
    frame = log_frame.FindLog(context).data().T
    target = log_target.FindLog(context).data().T
    index = np.argmin(np.linalg.norm(
        target[:, None, :] - np.array(frames)[None], axis=2), axis=1)
    return (th.sample_times(), th.data().T, frame[:, 9:],
            frame[:, :9].reshape(-1, 3, 3), index, {})


# ------------------------------------------------------------- Drake DiffIK

class ReferenceGenerator(LeafSystem):
    """The desired flange pose for DiffIK: frm_ctrl's law applied to a
    reference (discrete state) instead of the measured hand.

    Input ``q`` (7, DiffIK's joint positions: used only to decide arrival at
    a waypoint that is not the last). Outputs ``X_AE_desired`` (abstract
    RigidTransform, metres) and ``index`` (1, the current waypoint). State:
    the reference frame (12, mm) and the waypoint index."""

    def __init__(self, X_start: RigidTransform, targets, *, k_pv=K_PV,
                 v_m=V_M, k_pr=K_PR, tolerance=TOLERANCE, period=STEP):
        super().__init__()
        self.set_name("reference")
        self._targets = [(X.rotation().matrix().copy(),
                          X.translation() * 1000.0) for X in targets]
        self._k_pv, self._v_m, self._k_pr = k_pv, v_m, k_pr
        self._tolerance, self._dt = tolerance, period
        self._plant = MakePa10Plant()
        self._plant_context = self._plant.CreateDefaultContext()
        self._flange = self._plant.GetFrameByName(FLANGE_FRAME_NAME)
        self._q = self.DeclareVectorInputPort("q", 7)
        self._xd = self.DeclareDiscreteState(
            BasicVector(np.r_[frame_from_transform(X_start), 0.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareAbstractOutputPort(
            "X_AE_desired", lambda: AbstractValue.Make(RigidTransform()),
            self._calc_pose, prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort(
            "index", 1, lambda c, out: out.SetAtIndex(
                0, c.get_discrete_state(self._xd).GetAtIndex(12)),
            prerequisites_of_calc={self.xd_ticket()})

    def _error(self, R_t, p_t, R, p):
        """frm_ctrl's combined error pieces: position (mm), rotation log
        (rad, world), norm (mm)."""
        aa = RotationMatrix(R_t @ R.T).ToAngleAxis()
        w = aa.axis() * aa.angle()
        dp = p_t - p
        return dp, w, math.sqrt(dp @ dp + (self._k_pr ** 2) * (w @ w))

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._xd).get_value()
        R, p, index = x[:9].reshape(3, 3), x[9:12], int(x[12])
        if index < len(self._targets) - 1:
            self._plant.SetPositions(self._plant_context,
                                     self._q.Eval(context))
            X = self._plant.CalcRelativeTransform(
                self._plant_context, self._plant.world_frame(), self._flange)
            R_t, p_t = self._targets[index]
            if self._error(R_t, p_t, X.rotation().matrix(),
                           X.translation() * 1000.0)[2] <= self._tolerance:
                index += 1
        R_t, p_t = self._targets[index]
        dp, w, norm = self._error(R_t, p_t, R, p)
        gain = 1.0 / self._k_pv
        if norm * gain > self._v_m:
            gain = self._v_m / norm
        angle = np.linalg.norm(w)
        if angle > 0:
            R = RotationMatrix(AngleAxis(angle * gain * self._dt,
                                         w / angle)).matrix() @ R
            R = RotationMatrix.ProjectToRotationMatrix(R).matrix()
        p = p + dp * gain * self._dt
        discrete_state.get_mutable_vector(self._xd).SetFromVector(
            np.r_[R.reshape(-1), p, index])

    def _calc_pose(self, context, output):
        x = context.get_discrete_state(self._xd).get_value()
        output.set_value(RigidTransform(
            RotationMatrix(x[:9].reshape(3, 3)), x[9:12] / 1000.0))


class _DrakeLogCounter(logging.Handler):
    """Counts Drake's log messages (DiffIK reports status changes there)."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.messages = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def run_diff_ik(case: Case):
    q0 = np.deg2rad(case.start_deg)
    plant = MakePa10Plant()
    params = DifferentialInverseKinematicsParameters(7, 7)
    params.set_joint_velocity_limits((-VELOCITY_LIMITS, VELOCITY_LIMITS))
    params.set_joint_position_limits((-POSITION_LIMITS, POSITION_LIMITS))
    params.set_nominal_joint_position(q0)
    builder = DiagramBuilder()
    integrator = builder.AddSystem(DifferentialInverseKinematicsIntegrator(
        plant, plant.world_frame(), plant.GetFrameByName(FLANGE_FRAME_NAME),
        STEP, params))
    reference = builder.AddSystem(ReferenceGenerator(fk(q0), case.targets))
    builder.Connect(reference.GetOutputPort("X_AE_desired"),
                    integrator.GetInputPort("X_AE_desired"))
    builder.Connect(integrator.GetOutputPort("joint_positions"),
                    reference.GetInputPort("q"))
    log_q = LogVectorOutput(integrator.GetOutputPort("joint_positions"),
                            builder, STEP)
    log_index = LogVectorOutput(reference.GetOutputPort("index"), builder,
                                STEP)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    integrator.SetPositions(integrator.GetMyMutableContextFromRoot(context),
                            q0)
    counter = _DrakeLogCounter()
    drake_logger = logging.getLogger("drake")
    drake_logger.addHandler(counter)
    propagate, drake_logger.propagate = drake_logger.propagate, False
    try:
        Simulator(diagram, context).AdvanceTo(case.budget)
    finally:
        drake_logger.removeHandler(counter)
        drake_logger.propagate = propagate
    log = log_q.FindLog(context)
    t, q = log.sample_times(), log.data().T
    p = np.empty((len(t), 3))
    R = np.empty((len(t), 3, 3))
    for k, qk in enumerate(q):
        if np.all(np.isfinite(qk)):
            X = fk(qk)
            p[k], R[k] = X.translation() * 1000.0, X.rotation().matrix()
        else:
            p[k], R[k] = np.nan, np.nan
    index = log_index.FindLog(context).data()[0].astype(int)
    return t, q, p, R, index, {"messages": counter.messages}


# ------------------------------------------------------------------ metrics

def segment_distance(P, a, b):
    ab = b - a
    length2 = ab @ ab
    s = np.zeros(len(P)) if length2 == 0 else np.clip(
        (P - a) @ ab / length2, 0.0, 1.0)
    return np.linalg.norm(P - a - s[:, None] * ab, axis=1)


def rotation_angle(R_t, R):
    """Angle (rad) between R_t and each R (N×3×3)."""
    c = (np.einsum("ij,nij->n", R_t, R) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))


def metrics(case: Case, run):
    t, q, p, R, index, extra = run
    start = fk(np.deg2rad(case.start_deg)).translation() * 1000.0
    ends = [X.translation() * 1000.0 for X in case.targets]
    starts = [start] + ends[:-1]
    finite = np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(p), axis=1)
    deviation = 0.0
    for j in range(len(ends)):
        mask = (index == j) & finite
        if mask.any():
            deviation = max(deviation, segment_distance(
                p[mask], starts[j], ends[j]).max())
    X_last = case.targets[-1]
    position_error = np.linalg.norm(p - X_last.translation() * 1000.0, axis=1)
    angle_error = rotation_angle(X_last.rotation().matrix(), R)
    at_target = ((index == len(ends) - 1) & finite
                 & (position_error <= REACH_MM) & (angle_error <= REACH_RAD))
    reached = np.flatnonzero(at_target)
    t_reach = t[reached[0]] if reached.size else None
    speed = np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None]
    speed_fraction = speed / VELOCITY_LIMITS
    peak = np.nanmax(speed_fraction) if speed.size else 0.0
    hits = int(np.count_nonzero(np.any(
        np.abs(q[1:]) >= POSITION_LIMITS - NEAR_LIMIT, axis=1)))
    failure = []
    if t_reach is None:
        failure.append("not reached")
    if not finite.all():
        failure.append("NaN")
    excess = np.abs(q[finite]) - POSITION_LIMITS
    if excess.size and excess.max() > 1e-9:
        joint = JOINT_NAMES[int(np.argmax(excess.max(axis=0)))]
        failure.append(f"limit exceeded ({joint} by {excess.max():.1e} rad)")
    worst = np.nanmax(speed_fraction, initial=0.0)
    if worst > 1.0 + 1e-6:
        joint = JOINT_NAMES[int(np.nanargmax(np.nanmax(speed_fraction,
                                                       axis=0)))]
        failure.append(f"limit exceeded ({joint} speed {worst:.4f}×)")
    last = np.flatnonzero(finite)[-1]
    sampled = q[finite][::20]
    hand_speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
    return {
        "hand_speed": np.nanmax(hand_speed, initial=0.0),
        "t_reach": t_reach, "deviation": deviation, "peak": peak,
        "hits": hits, "failure": ", ".join(failure),
        "final_mm": position_error[last],
        "final_deg": np.rad2deg(angle_error[last]),
        "min_w1_deg": np.rad2deg(np.abs(q[finite, 5]).min()),
        "min_sigma": min(min_singular_value(qk) for qk in sampled),
        "final_speed": (speed_fraction[-100:].max()
                        if len(speed_fraction) >= 100 else float("nan")),
        "messages": extra.get("messages", []),
    }


def status_summary(messages):
    """DiffIK's logged status changes as intervals: "stuck 0.00–2.10 s"."""
    parts, current, since = [], None, None
    for message in messages:
        match = re.search(r'status:"([^"]+)" at time ([0-9.e+-]+?)\.?$',
                          message)
        again = re.search(r"finding solutions again at time ([0-9.e+-]+?)"
                          r"\.?$", message)
        if match:
            if current is not None:
                parts.append(f"{current} {since:.2f}–{float(match[2]):.2f} s")
            current, since = match[1], float(match[2])
        elif again and current is not None:
            parts.append(f"{current} {since:.2f}–{float(again[1]):.2f} s")
            current = None
        else:
            parts.append(message.replace("|", "/")[:60])
    if current is not None:
        parts.append(f"{current} from {since:.2f} s")
    if len(parts) > 3:
        parts = [parts[0], f"{len(parts) - 2} more changes", parts[-1]]
    return "; ".join(parts) or "—"


# ---------------------------------------------------------------- obstacles

@dataclasses.dataclass
class ObstacleCase:
    """A target for the tool point (world, mm; the start orientation) in
    the default scenario's world (its base, tool and table) plus
    ``obstacles``; ``goal_mm`` is where the tool point can end: the target
    itself, or its reachable stand-in (above the table top at the safety
    distance)."""
    name: str
    target_mm: list
    goal_mm: list
    obstacles: list = dataclasses.field(default_factory=list)
    budget: float = 10.0


def obstacle_suite() -> list[ObstacleCase]:
    # The default start: the tool point at (955, 520, 337) mm, pointing
    # down; the table top at z = 100 mm, the base at (400, 200, 100).
    wall = Obstacle(name="wall", shape=Box(size_mm=[300.0, 40.0, 400.0]),
                    pose=Pose(xyz_mm=[955.0, 330.0, 300.0]))
    return [
        ObstacleCase("under the table top", [955.0, 520.0, 0.0],
                     [955.0, 520.0, 120.0]),
        ObstacleCase("under the table, 300 mm aside", [955.0, 220.0, 0.0],
                     [955.0, 220.0, 120.0]),
        ObstacleCase("behind a wall", [955.0, 150.0, 337.0],
                     [955.0, 150.0, 337.0], obstacles=[wall]),
        ObstacleCase("beside the shoulder", [620.0, 330.0, 450.0],
                     [620.0, 330.0, 450.0]),
    ]


def obstacle_scenario(case: ObstacleCase):
    """The default scenario (base, tool, table, collision guard) with the
    case's obstacles and target, kinematic arm, no display."""
    scenario = LoadScenario()
    scenario.obstacles = scenario.obstacles + case.obstacles
    scenario.arm = KinematicArm()
    scenario.meshcat = False
    rpy = RollPitchYaw(StartHandFrame(scenario).rotation()).vector()
    scenario.target = Waypoints(poses=[Pose(
        xyz_mm=list(case.target_mm), rpy_deg=list(np.rad2deg(rpy)))],
        dwell_time=0.0)
    return scenario


def joint_path(diagram, context, read_q, budget):
    """q at every 1 ms step of a run of ``budget`` seconds (N×7)."""
    simulator = Simulator(diagram, context)
    path = [read_q()]
    for k in range(1, round(budget / STEP) + 1):
        simulator.AdvanceTo(k * STEP)
        path.append(read_q())
    return np.array(path)


def run_guarded(case: ObstacleCase):
    scenario = obstacle_scenario(case)
    builder = DiagramBuilder()
    s = AddRmrc(builder, scenario)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    th = s.arm.GetOutputPort("th")
    arm_context = s.arm.GetMyContextFromRoot(context)
    return joint_path(diagram, context, lambda: th.Eval(arm_context).copy(),
                      case.budget), 0


def run_drake_collision(case: ObstacleCase):
    diagram, make_context = MakeDrakeCollisionDiffIk(
        obstacle_scenario(case), step=STEP)
    context = make_context()
    counter = _DrakeLogCounter()
    drake_logger = logging.getLogger("drake")
    drake_logger.addHandler(counter)
    propagate, drake_logger.propagate = drake_logger.propagate, False
    try:
        with silenced_solver_output():
            path = joint_path(diagram, context,
                              lambda: positions(diagram, context),
                              case.budget)
    finally:
        drake_logger.removeHandler(counter)
        drake_logger.propagate = propagate
    return path, sum("QP failed" in m for m in counter.messages)


def obstacle_metrics(case: ObstacleCase, path, qp_failures, judge):
    """Time to reach the goal (tool point within REACH_MM), the final
    error, the smallest clearance of the whole path, and where it came to
    rest short of the goal (a stall), all measured on ``judge`` (one of
    Drake's collision DiffIK diagrams of the case: its tool frame and its
    collision checker, the same for both solvers)."""
    tool = np.array([tool_pose(judge, q).translation() * 1000.0
                     for q in path])
    clearance = min(clearance_mm(judge, q) for q in path)
    error = np.linalg.norm(tool - np.asarray(case.goal_mm), axis=1)
    reached = np.flatnonzero(error <= REACH_MM)
    speed = np.linalg.norm(np.diff(tool, axis=0), axis=1) / STEP
    # At rest: slower than 0.1 mm/s over the last 0.2 s and beyond the goal.
    rest = round(0.2 / STEP)
    stalled = bool(error[-1] > REACH_MM and speed[-rest:].max() < 0.1)
    return {"t_reach": STEP * reached[0] if reached.size else None,
            "final_mm": error[-1], "clearance": clearance,
            "stalled": stalled, "qp_failures": qp_failures,
            "end_mm": tool[-1]}


# ------------------------------------------------------------------ report

def fmt_time(x):
    return "—" if x is None else f"{x:.2f} s"


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |",
             "|" + "|".join("---" if i == 0 else "---:"
                            for i in range(len(header))) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def report_obstacles(ours):
    """The obstacle cases through the guarded figure and Drake's collision
    DiffIK, as a table."""
    safety = CollisionParams().safety_distance_mm
    solvers = {ours: run_guarded, "Drake DiffIK + collision":
               run_drake_collision}
    rows = []
    for case in obstacle_suite():
        judge, _ = MakeDrakeCollisionDiffIk(obstacle_scenario(case))
        m, n = (obstacle_metrics(case, *run(case), judge)
                for run in solvers.values())

        def stall(r):
            return ("yes, at ({:.0f}, {:.0f}, {:.0f})".format(*r["end_mm"])
                    if r["stalled"] else "no")
        rows.append([case.name, fmt_time(m["t_reach"]), fmt_time(n["t_reach"]),
                     f"{m['final_mm']:.1f}", f"{n['final_mm']:.1f}",
                     f"{m['clearance']:.2f}", f"{n['clearance']:.2f}",
                     stall(m), stall(n), str(n["qp_failures"])])
    a, b = solvers
    print(f"Obstacles (the default scenario's base, tool and table, guard "
          f"{safety:g} mm; goal: the target or, under the table, the point "
          f"{safety:g} mm above the top; {obstacle_suite()[0].budget:g} s)\n")
    print(table(["case", f"t reach {a}", f"t reach {b}",
                 f"final err mm {a}", f"final err mm {b}",
                 f"min clearance mm {a}", f"min clearance mm {b}",
                 f"stalled {a}", f"stalled {b}", "Drake QP failures"], rows))
    print()


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--only", metavar="TEXT",
                        help="run only the cases whose name contains TEXT")
    parser.add_argument("--budget-scale", type=float, default=1.0,
                        help="multiply every case's time budget (default 1)")
    parser.add_argument("--joint-limits", action="store_true",
                        help="run pa10drake with jinv keeping to the joint "
                             "limits (jinv: {joint_limits: true})")
    parser.add_argument("--no-obstacles", action="store_true",
                        help="skip the obstacle cases")
    args = parser.parse_args()

    cases = [c for c in suite() if not args.only or args.only in c.name]
    if not cases:
        parser.error(f"no case name contains {args.only!r}")
    ours = "pa10drake+limits" if args.joint_limits else "pa10drake"
    solvers = {ours: lambda case: run_pa10drake(case, args.joint_limits),
               "Drake DiffIK": run_diff_ik}
    results = []
    wall = {name: 0.0 for name in solvers}
    steps = 0
    for case in cases:
        case.budget *= args.budget_scale
        row = {}
        for name, run in solvers.items():
            start = time.perf_counter()
            output = run(case)
            wall[name] += time.perf_counter() - start
            row[name] = metrics(case, output)
        steps += round(case.budget / STEP)
        results.append((case, row))

    a, b = solvers
    print(f"{len(cases)} cases, 1 ms steps, flange as end effector; "
          f"budget 15 s per case (square 30 s) × {args.budget_scale:g}\n")
    header = ["case", f"t reach {a}", f"t reach {b}", f"dev mm {a}",
              f"dev mm {b}", f"q̇/lim {a}", f"q̇/lim {b}", f"lim hits {a}",
              f"lim hits {b}", f"fail {a}", f"fail {b}"]
    rows = []
    for case, row in results:
        m, n = row[a], row[b]
        rows.append([case.name, fmt_time(m["t_reach"]), fmt_time(n["t_reach"]),
                     f"{m['deviation']:.2f}", f"{n['deviation']:.2f}",
                     f"{m['peak']:.3f}", f"{n['peak']:.3f}",
                     str(m["hits"]), str(n["hits"]),
                     m["failure"] or "—", n["failure"] or "—"])
    print(table(header, rows))
    print()
    header = ["case", f"final err {a}", f"final err {b}",
              f"hand peak mm/s {a}", f"hand peak mm/s {b}",
              f"q̇/lim last 0.1 s {a}", f"q̇/lim last 0.1 s {b}",
              f"min abs(W1) {a}", f"min abs(W1) {b}",
              f"min σ mm/rad {a}", f"min σ mm/rad {b}", "DiffIK status log"]
    rows = []
    for case, row in results:
        m, n = row[a], row[b]
        rows.append([case.name,
                     f"{m['final_mm']:.2f} mm, {m['final_deg']:.2f}°",
                     f"{n['final_mm']:.2f} mm, {n['final_deg']:.2f}°",
                     f"{m['hand_speed']:.0f}", f"{n['hand_speed']:.0f}",
                     f"{m['final_speed']:.4f}", f"{n['final_speed']:.4f}",
                     f"{m['min_w1_deg']:.1f}°", f"{n['min_w1_deg']:.1f}°",
                     f"{m['min_sigma']:.1f}", f"{n['min_sigma']:.1f}",
                     status_summary(n["messages"])])
    print(table(header, rows))
    print()
    if not args.no_obstacles:
        report_obstacles(ours)
    by_design = sum(not c.reachable for c, _ in results)
    for name in solvers:
        reached = sum(r[name]["t_reach"] is not None for _, r in results)
        failed = [c for c, r in results if r[name]["failure"]]
        expected = sum(not c.reachable for c in failed)
        print(f"{name}: reached {reached} of {len(results)} cases; "
              f"failures {len(failed)} ({expected} of them on the "
              f"{by_design} targets unreachable by design); "
              f"wall {wall[name]:.1f} s for {steps} steps "
              f"({wall[name] / steps * 1e6:.0f} µs/step: build, simulate, "
              f"logs and their evaluation)")


if __name__ == "__main__":
    main()
