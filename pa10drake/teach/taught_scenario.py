"""The scenario a teaching run writes: the taught poses or path as the
target, in the scenario it was taught in."""

import copy
import dataclasses

import numpy as np

from pydrake.common.yaml import yaml_dump_typed
from pydrake.math import RollPitchYaw, RotationMatrix

from pa10drake.teach.path_target import CombinedLengths
from pa10drake.scenario import (
    ForceSensor, JointTeleop, JointVelocities, Path, Pose, PressAndSlide,
    Scenario, Teach, Waypoints)

# A contact part of a path is this many path poses and seconds at least.
MIN_CONTACT_POSES, MIN_CONTACT_S = 3, 0.5
# Replayed presses settle this long (s) after contact before sliding.
CONTACT_SETTLE_S = 0.5
# The slowest frm_ctrl v_m (mm/s) a replay of taught waypoints is given.
MIN_REPLAY_SPEED_MM_S = 10.0


def PoseOfFrame(frame) -> Pose:
    """A 12-value frame (world, mm) as a scenario Pose."""
    rpy = RollPitchYaw(RotationMatrix.ProjectToRotationMatrix(
        frame[:9].reshape(3, 3))).vector()
    return Pose(xyz_mm=[round(float(v), 4) for v in frame[9:]],
                rpy_deg=[round(float(v), 5) for v in np.rad2deg(rpy)])


def PoseWords(frame) -> str:
    """"[x y z] mm, [r p y] deg" of a frame, to a tenth."""
    pose = PoseOfFrame(frame)
    return ("[" + " ".join(f"{v:.1f}" for v in pose.xyz_mm) + "] mm, ["
            + " ".join(f"{v:.1f}" for v in pose.rpy_deg) + "] deg")


@dataclasses.dataclass
class ContactPart:
    """Where a taught path pressed: its poses ``first``..``last`` (path
    indices), the pressing ``axis`` (x y z -x -y -z, world) and the force
    (N, the mean the sensor read on that axis)."""
    first: int
    last: int
    axis: str
    force_n: float


def FindContact(path, contact_n) -> ContactPart | None:
    """The part of ``path`` (TaughtPoses) where the wrist sensor read more
    than ``contact_n`` across the direction of travel (a push along it is
    the person guiding; across it, a surface) for 0.5 s at least (the
    longest such part), its mean force over time above ``contact_n`` on one
    world axis; or None."""
    if len(path) < MIN_CONTACT_POSES or path[0].force is None:
        return None
    points = np.array([pose.frame[9:] for pose in path])
    forces = np.array([pose.force for pose in path])
    ahead = np.r_[points[1:], points[-1:]] - np.r_[points[:1], points[:-1]]
    length = np.linalg.norm(ahead, axis=1, keepdims=True)
    direction = np.divide(ahead, length, out=np.zeros_like(ahead),
                          where=length > 1e-9)
    across = forces - np.sum(forces * direction, axis=1,
                             keepdims=True) * direction
    touching = np.linalg.norm(across, axis=1) > contact_n
    # The longest run of poses in contact: a turn while guiding in the air
    # reads across the travel for a moment, a surface all along.
    edges = np.flatnonzero(np.diff(np.r_[0, touching.astype(int), 0]))
    runs = [(path[b - 1].t - path[a].t, a, b - 1)
            for a, b in zip(edges[::2], edges[1::2])]
    if not runs:
        return None
    duration, first, last = max(runs)
    if duration < MIN_CONTACT_S or last - first + 1 < MIN_CONTACT_POSES:
        return None
    # The pressing axis: where the force across the travel is largest;
    # the force its mean over the part's time (each pose holds the mean
    # since the one before: the part's own intervals are those after its
    # first pose).
    axis = int(np.argmax(np.abs(across[first:last + 1].mean(axis=0))))
    intervals = np.diff([pose.t for pose in path[first:last + 1]])
    mean = intervals @ forces[first + 1:last + 1] / intervals.sum()
    if abs(mean[axis]) <= contact_n:
        return None
    # The surface pushes the tool back: the tool pressed the other way.
    name = ("-" if mean[axis] > 0 else "") + "xyz"[axis]
    return ContactPart(first, last, name, float(abs(mean[axis])))


def _shown_times(path, peak_speed) -> np.ndarray:
    """The path's times from its first pose (s): as taught, each step
    slowed to the tool point's peak speed (averaged over 0.25 s) where it
    was faster: a jolt of the arm under a sudden push is not a speed the
    person showed."""
    points = np.array([pose.frame[9:] for pose in path])
    steps = np.diff([pose.t for pose in path])
    if peak_speed > 0:
        steps = np.maximum(steps, np.linalg.norm(np.diff(points, axis=0),
                                                 axis=1) / peak_speed)
    return np.r_[0.0, np.cumsum(steps)]


def _replay_duration(frames, scenario, dwell) -> float:
    """Time enough (s) for frm_ctrl to reach each of ``frames`` in turn
    from the taught start: per step of frm_ctrl's combined length d, the
    travel at v_m, the exponential approach to its tolerance, the dwell;
    and two seconds."""
    params = scenario.frm_ctrl
    total = 2.0
    for d in CombinedLengths(frames, params.k_pr):
        total += d / params.v_m + params.k_pv * np.log(
            max(d, params.tolerance) / (0.5 * params.tolerance)) + dwell
    return float(np.ceil(total))


def TaughtScenario(scenario: Scenario, record, *, contact_n=None):
    """The scenario that replays ``record`` (a TeachRecord): ``scenario``'s
    arm, base, tool, obstacles, collision settings and limits, starting
    at the taught start, its target the taught path (a !Path, when one was
    recorded) or the taught poses (!Waypoints, frm_ctrl's v_m no faster
    than the hand was shown); no force task, sensor, pushes or teleop
    target, unless the path pressed on a surface: then from just before
    the contact, a !PressAndSlide with the taught force along the path's
    contact part. Returns (scenario, words: what it holds)."""
    taught = copy.deepcopy(scenario)
    taught.teach = None
    taught.force_task = None
    taught.force_sensor = None
    taught.pushes = []
    taught.initial_hand_pose = None
    if isinstance(taught.joint_task, JointTeleop):
        taught.joint_task = JointVelocities()
    start = record.rest
    path = record.path
    settings = scenario.teach or Teach()
    contact = FindContact(path, settings.contact_n if contact_n is None
                          else contact_n)
    if contact is not None:
        before = path[max(contact.first - 1, 0)]
        start = before
        path = path[contact.first:contact.last + 1]
        sensor = scenario.force_sensor or ForceSensor()
        taught.force_sensor = dataclasses.replace(sensor)
        taught.force_task = PressAndSlide(
            force_n=round(contact.force_n, 3), axis=contact.axis,
            frame="world", contact_n=min(settings.contact_n,
                                         0.5 * contact.force_n),
            settle_s=CONTACT_SETTLE_S, slide_mm=[0.0, 0.0, 0.0])
    if start is not None:
        taught.initial_joint_angles_deg = [
            round(float(v), 5) for v in np.rad2deg(start.th)]
    if len(path) >= 2:
        times = _shown_times(path, record.peak_speed)
        taught.target = Path(
            poses=[PoseOfFrame(pose.frame) for pose in path],
            times_s=[round(float(t), 4) for t in times])
        if contact is None:
            # The path, and frm_ctrl's settling at its end.
            taught.duration = float(np.ceil(
                times[-1] + 5.0 * scenario.frm_ctrl.k_pv + 3.0))
        else:
            # The tare, the approach (from just above the contact), the
            # settling, the path, and two seconds: not a long hold at its
            # end before the back-off.
            task = taught.force_task
            approach = (np.linalg.norm(path[0].frame[9:] - start.frame[9:])
                        + 5.0) / task.approach_speed_mm_s
            taught.duration = float(np.ceil(
                (taught.force_sensor.tare_at_s or 0.0) + approach
                + task.settle_s + times[-1] + 2.0))
        words = f"a path of {len(path)} poses over {times[-1]:.1f} s"
        if contact is not None:
            words += (f", pressing {contact.force_n:.1f} N along "
                      f"{contact.axis}")
        return taught, words
    poses = record.poses
    if not poses:
        return None, "nothing taught"
    waypoints = Waypoints(poses=[PoseOfFrame(pose.frame) for pose in poses])
    taught.target = waypoints
    shown = max(record.peak_speed, MIN_REPLAY_SPEED_MM_S)
    taught.frm_ctrl = dataclasses.replace(
        scenario.frm_ctrl, v_m=round(min(scenario.frm_ctrl.v_m,
                                         float(np.ceil(shown))), 1))
    frames = ([start.frame] if start is not None else []) + \
        [pose.frame for pose in poses]
    taught.duration = _replay_duration(frames, taught, waypoints.dwell_time)
    return taught, (f"{len(poses)} pose{'s' if len(poses) != 1 else ''}, "
                    f"no faster than "
                    f"{taught.frm_ctrl.v_m:g} mm/s")


def WriteTaughtScenario(filename, taught: Scenario, header: str) -> None:
    """Writes ``taught`` as a complete scenario YAML, ``header`` (lines)
    as comments first."""
    text = yaml_dump_typed(taught)
    comments = "".join(f"# {line}\n" for line in header.splitlines())
    with open(filename, "w") as f:
        f.write(comments + text)
