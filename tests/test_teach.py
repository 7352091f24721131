"""Teach by showing, through the command and its files: `pa10drake sim
--teach OUT.yaml` while scripted pushes guide the dynamic arm, then
`pa10drake sim OUT.yaml` on the kinematic arm, judged on the replay's
logged joint angles."""

import os
import pty
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from pydrake.geometry import Meshcat
from pydrake.math import RollPitchYaw, RotationMatrix

from pa10drake.pa10 import FLANGE_FRAME_NAME, POSITION_LIMITS, VELOCITY_LIMITS
from pa10drake.plotting import PathDistance
from pa10drake.scenario import LoadScenario, Path as PathTarget, Waypoints
from pa10drake.station import BuildRmrcDiagram, MakeModel

REPO = Path(__file__).resolve().parent.parent
PA10DRAKE = [sys.executable, "-m", "pa10drake.cli"]
KINEMATIC = "{arm: !KinematicArm {}}"

# Hand guiding on the dynamic arm, the target holding the start's pose (the
# axes the force loop leaves to it hold still), the default table.
START = "{xyz_mm: [950, 500, 400], rpy_deg: [0, 0, 75]}"
GUIDED = f"""
arm: !DynamicArm {{}}
initial_hand_pose: {START}
target: !Waypoints {{poses: [{START}]}}
force_task: !HandGuiding {{}}
"""
# A person's pushes on the tool: along x, then up and across, then back
# down; each starting the hand from rest.
PATH_PUSHES = """
duration: 6.0
pushes:
- {t0_s: 0.5, duration_s: 1.0, force_n: [10, 0, 0]}
- {t0_s: 1.8, duration_s: 1.0, force_n: [0, 8, 4]}
- {t0_s: 3.2, duration_s: 1.2, force_n: [-6, 0, -5]}
teach: {path_every_mm: 5, path_every_deg: 2}
"""


def run(*args, timeout=300, **kwargs):
    result = subprocess.run(PA10DRAKE + [str(a) for a in args],
                            capture_output=True, text=True, timeout=timeout,
                            cwd=REPO, **kwargs)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout + result.stderr


def hand_frames(scenario_file, th):
    """The tool frames (N × 4 × 4, mm) of logged joint angles, by the
    scenario's own model."""
    scenario = LoadScenario(scenario_file, text=KINEMATIC)
    plant = MakeModel(scenario).plant
    context = plant.CreateDefaultContext()
    flange = plant.GetFrameByName(FLANGE_FRAME_NAME)
    X_FT = scenario.tool.transform()
    frames = []
    for q in th:
        plant.SetPositions(context, q)
        X = flange.CalcPoseInWorld(context) @ X_FT
        M = X.GetAsMatrix4()
        M[:3, 3] *= 1000.0
        frames.append(M)
    return np.array(frames)


def pose_matrix(pose):
    M = np.eye(4)
    M[:3, :3] = RotationMatrix(RollPitchYaw(np.deg2rad(pose.rpy_deg))).matrix()
    M[:3, 3] = pose.xyz_mm
    return M


def angle_deg(R_a, R_b):
    return np.rad2deg(np.arccos(np.clip((np.trace(R_a.T @ R_b) - 1) / 2,
                                        -1, 1)))


def smoothed_speed(t, points, window_s=0.1):
    """The hand's speed (mm/s) over ``window_s`` windows."""
    step = max(int(round(window_s / np.median(np.diff(t)))), 1)
    return np.linalg.norm(points[step:] - points[:-step], axis=1) / (
        t[step:] - t[:-step])


def check_limits(log):
    th, vel = log["th"], log["vel"]
    assert np.all(np.abs(th) <= POSITION_LIMITS + 1e-9)
    assert np.all(np.abs(vel) <= VELOCITY_LIMITS + 1e-9)
    if "min_distance" in log:
        assert log["min_distance"].min() >= 20.0 - 1e-6


def test_scripted_pushes_teach_a_path_the_kinematic_arm_replays(tmp_path):
    scenario = tmp_path / "guide.yaml"
    scenario.write_text(GUIDED + PATH_PUSHES)
    taught = tmp_path / "taught.yaml"
    out = run("sim", scenario, "--no-meshcat", "--teach", taught, "--log",
              tmp_path / "teach.npz", stdin=subprocess.DEVNULL)
    assert f"written to {taught}" in out
    replay = LoadScenario(taught)
    assert isinstance(replay.target, PathTarget)
    assert replay.force_task is None and replay.pushes == []
    assert replay.teach is None
    # The same world: arm, tool, obstacles, collision settings.
    original = LoadScenario(scenario)
    for name in ("arm", "tool", "obstacles", "collision", "jinv",
                 "base_in_world"):
        assert getattr(replay, name) == getattr(original, name), name
    poses = replay.target.poses
    print(f"taught {len(poses)} poses over {replay.target.times_s[-1]} s")
    assert len(poses) > 30

    run("sim", taught, "--no-meshcat", "--scenario-text", KINEMATIC,
        "--log", tmp_path / "replay.npz", "--plot", tmp_path / "replay.png")
    log = np.load(tmp_path / "replay.npz")
    check_limits(log)
    frames = hand_frames(taught, log["th"])
    points = np.array([p.xyz_mm for p in poses])
    distance = PathDistance(frames[:, :3, 3], points)
    end = np.linalg.norm(frames[-1, :3, 3] - points[-1])
    turned = angle_deg(frames[-1, :3, :3], pose_matrix(poses[-1])[:3, :3])
    # Covered to its end: the hand passes near every pose, in order.
    nearest = [int(np.argmin(np.linalg.norm(frames[:, :3, 3] - p, axis=1)))
               for p in points]
    passed = [np.linalg.norm(frames[k, :3, 3] - p)
              for k, p in zip(nearest, points)]
    print(f"replay: {distance.max():.3f} mm from the taught path at most, "
          f"end {end:.4f} mm and {turned:.4f} deg off, every pose passed "
          f"within {max(passed):.3f} mm")
    assert distance.max() < 2.0
    assert max(passed) < 2.0
    assert np.all(np.diff(nearest) >= 0)
    assert end < 1.0 and turned < 0.5
    # Never faster than shown (the hand's speed over 0.1 s).
    teach_log = np.load(tmp_path / "teach.npz")
    shown = smoothed_speed(teach_log["t"], teach_log["frame"][:, 9:]).max()
    replayed = smoothed_speed(log["t"], frames[:, :3, 3]).max()
    print(f"speed shown {shown:.1f} mm/s, replayed {replayed:.1f} mm/s")
    assert replayed <= shown * 1.02
    assert (tmp_path / "replay.png").stat().st_size > 10_000
    # A pose the guard would not allow (a ball on the path where it is
    # furthest from the start) is named when the replay reaches for it.
    far = points[np.argmax(np.linalg.norm(points - points[0], axis=1))]
    ball = (f"{{obstacles: [{{name: ball, shape: !Sphere {{radius_mm: 30}}, "
            f"pose: {{xyz_mm: {far.tolist()}}}}}], arm: !KinematicArm {{}}}}")
    held = run("sim", taught, "--no-meshcat", "--scenario-text", ball)
    said = [line for line in held.splitlines() if "collision guard" in line]
    print("\n".join(said))
    assert any("obstacle 'ball'" in line and "on the way to path pose " in
               line for line in said)
    # The page draws the path as a line, its ends as triads.
    meshcat = Meshcat()
    BuildRmrcDiagram(LoadScenario(taught, text=KINEMATIC), meshcat)
    assert meshcat.HasPath("/target_poses/path/1")
    assert meshcat.HasPath(f"/target_poses/path/{len(poses) - 1}")
    assert meshcat.HasPath("/target_poses/poses/2")


def read_lines(stream, lines):
    for line in iter(stream.readline, ""):
        lines.append((time.monotonic(), line.rstrip("\n")))


def wait_for(lines, text, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for _, line in list(lines):
            if text in line:
                return line
        time.sleep(0.05)
    raise AssertionError(f"{text!r} not said within {timeout_s} s: "
                         + "\n".join(line for _, line in lines))


def test_waypoints_taught_with_enter_in_a_terminal_replay_within_1_mm(
        tmp_path):
    # The pushes move the hand; Enter in the pauses records where it is,
    # and `undo` drops a pose not meant.
    scenario = tmp_path / "guide.yaml"
    scenario.write_text(GUIDED + """
duration: 9.0
pushes:
- {t0_s: 1.0, duration_s: 1.0, force_n: [10, 0, 0]}
- {t0_s: 3.5, duration_s: 1.0, force_n: [0, 8, 6]}
- {t0_s: 6.0, duration_s: 1.0, force_n: [-8, -6, 0]}
""")
    taught = tmp_path / "taught.yaml"
    master, slave = pty.openpty()
    process = subprocess.Popen(
        PA10DRAKE + ["sim", str(scenario), "--no-meshcat", "--rate", "1",
                     "--teach", str(taught)],
        stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, cwd=REPO)
    os.close(slave)
    lines = []
    threading.Thread(target=read_lines, args=(process.stdout, lines),
                     daemon=True).start()
    try:
        wait_for(lines, "sim: running", 120)
        started = time.monotonic()
        for at_s, typed in ((3.0, "\n"), (5.5, "\n"), (5.8, "\n"),
                            (6.0, "undo\n"), (8.5, "\n")):
            time.sleep(max(0.0, started + at_s - time.monotonic()))
            os.write(master, typed.encode())
        assert process.wait(timeout=120) == 0
        time.sleep(0.2)
    finally:
        process.kill()
        os.close(master)
    said = [line for _, line in lines if "taught pose" in line]
    print("\n".join(said))
    assert any("dropped taught pose 3" in line for line in said)
    replay = LoadScenario(taught)
    assert isinstance(replay.target, Waypoints)
    poses = replay.target.poses
    assert len(poses) == 3
    # Each said as it was recorded (the last time, for a number dropped
    # and taught again), as the file has it.
    for number, pose in enumerate(poses, start=1):
        line = [line for line in said
                if f"taught pose {number}: " in line][-1]
        xyz = line.split("[")[1].split("]")[0].split()
        np.testing.assert_allclose([float(v) for v in xyz], pose.xyz_mm,
                                   atol=0.06)
    run("sim", taught, "--no-meshcat", "--scenario-text", KINEMATIC,
        "--log", tmp_path / "replay.npz")
    log = np.load(tmp_path / "replay.npz")
    check_limits(log)
    frames = hand_frames(taught, log["th"])
    k_last = 0
    for number, pose in enumerate(poses, start=1):
        M = pose_matrix(pose)
        error = np.linalg.norm(frames[:, :3, 3] - M[:3, 3], axis=1)
        k = k_last + int(np.argmin(error[k_last:]))
        turned = angle_deg(frames[k, :3, :3], M[:3, :3])
        print(f"pose {number}: passed within {error[k]:.3f} mm and "
              f"{turned:.3f} deg at t = {log['t'][k]:.2f} s")
        assert error[k] < 1.0 and turned < 0.5
        k_last = k
    # No faster than the hand was shown.
    assert replay.frm_ctrl.v_m <= 200.0
    shown = replay.frm_ctrl.v_m
    replayed = smoothed_speed(log["t"], frames[:, :3, 3]).max()
    assert replayed <= shown * 1.02


CONTACT = f"""
arm: !DynamicArm {{}}
duration: 7.0
obstacles:
- {{name: table, shape: !Box {{size_mm: [1600, 1400, 50]}},
   pose: {{xyz_mm: [700, 300, 75]}}}}
- {{name: box, shape: !Box {{size_mm: [400, 300, 100]}},
   pose: {{xyz_mm: [1000, 500, 150]}}, touch: true}}
initial_hand_pose: {{xyz_mm: [900, 500, 210], rpy_deg: [0, 0, 75]}}
target: !Waypoints {{poses: [{{xyz_mm: [900, 500, 210], rpy_deg: [0, 0, 75]}}]}}
# The arm presses 10 N down (the box pushes back up), the person guides.
force_task: !HandGuiding {{wrench_ref: [0, 0, 10, 0, 0, 0],
                          damping: [100, 100, 400, 2, 2, 2]}}
pushes:
- {{t0_s: 1.5, duration_s: 2.0, force_n: [8, 0, 0]}}
- {{t0_s: 2.8, duration_s: 1.0, force_n: [0, 6, 0]}}
teach: {{path_every_mm: 5, path_every_deg: 2}}
"""


def test_a_path_taught_on_a_box_replays_as_a_press_with_the_taught_force(
        tmp_path):
    scenario = tmp_path / "contact.yaml"
    scenario.write_text(CONTACT)
    taught = tmp_path / "taught.yaml"
    out = run("sim", scenario, "--no-meshcat", "--teach", taught, "--log",
              tmp_path / "teach.npz", stdin=subprocess.DEVNULL)
    print(out)
    replay = LoadScenario(taught)
    task = replay.force_task
    assert task is not None and task.axis == "-z"
    assert isinstance(replay.target, PathTarget)
    # The taught force: the mean the sensor read while sliding.
    teach_log = np.load(tmp_path / "teach.npz")
    t, force, hand = teach_log["t"], teach_log["force"], \
        teach_log["frame"][:, 9:]
    sliding = (t > 1.8) & (t < 3.7)
    print(f"taught force {task.force_n} N; the sensor read "
          f"{force[sliding, 2].mean():.2f} N while sliding")
    assert task.force_n == pytest.approx(force[sliding, 2].mean(), abs=0.5)

    run("sim", taught, "--no-meshcat", "--log", tmp_path / "replay.npz")
    log = np.load(tmp_path / "replay.npz")
    check_limits(log)
    t, force, hand = log["t"], log["force"], log["frame"][:, 9:]
    points = np.array([p.xyz_mm for p in replay.target.poses])
    speed = np.r_[0, np.linalg.norm(np.diff(hand, axis=0), axis=1)
                  / np.diff(t)]
    pressing = (speed > 5.0) & (force[:, 2] > 0.5 * task.force_n) & (
        t < replay.duration)
    error = force[pressing, 2] - task.force_n
    rms = np.sqrt(np.mean(error ** 2))
    across = PathDistance(np.c_[hand[pressing, :2], np.zeros(pressing.sum())],
                          np.c_[points[:, :2], np.zeros(len(points))])
    print(f"replay: pressed while sliding over {pressing.sum()} steps, force "
          f"RMS error {rms:.3f} N, mean {force[pressing, 2].mean():.2f} N; "
          f"{across.max():.2f} mm from the taught path (x, y)")
    assert pressing.sum() > 1000
    assert rms < 1.0
    # On the dynamic arm, against the box's friction: its servo lags most
    # where the taught path turns.
    assert across.max() < 4.0
    # Along the whole taught contact part.
    assert np.linalg.norm(hand[pressing][-1, :2] - points[-1, :2]) < 5.0


@pytest.mark.parametrize("target, refused", [
    ("!Path {poses: []}", "target: poses: a path needs at least one pose"),
    ("!Path {poses: [{xyz_mm: [900, 500, 400]}, {xyz_mm: [950, 500, 400]}], "
     "times_s: [1.0, 0.5]}", "target: times_s must be 2 times"),
    ("!Path {poses: [{xyz_mm: [900, 500, 400]}], speed_mm_s: -5}",
     "target: speed_mm_s must be > 0"),
])
def test_a_bad_path_is_refused_naming_the_field(target, refused):
    result = subprocess.run(
        PA10DRAKE + ["sim", "--no-meshcat", "--scenario-text",
                     f"{{target: {target}}}"],
        capture_output=True, text=True, timeout=120, cwd=REPO)
    assert result.returncode == 2
    assert refused in result.stderr, result.stderr


def test_a_teach_file_that_cannot_be_written_is_refused_before_the_run():
    result = subprocess.run(
        PA10DRAKE + ["sim", "--no-meshcat", "--teach", "/no/such/dir/t.yaml"],
        capture_output=True, text=True, timeout=120, cwd=REPO)
    assert result.returncode == 2
    assert "--teach /no/such/dir/t.yaml: cannot write there" in result.stderr
    assert "running" not in result.stderr


def test_teach_settings_are_checked():
    result = subprocess.run(
        PA10DRAKE + ["sim", "--no-meshcat", "--teach", "/dev/null",
                     "--scenario-text", "{teach: {path_every_mm: 0}}"],
        capture_output=True, text=True, timeout=120, cwd=REPO)
    assert result.returncode == 2
    assert "scenario: teach: path_every_mm must be > 0" in result.stderr
    # teach: without --teach records nothing, and says so.
    result = subprocess.run(
        PA10DRAKE + ["sim", "diagrams/teach.yaml", "--duration", "0.1"],
        capture_output=True, text=True, timeout=120, cwd=REPO,
        stdin=subprocess.DEVNULL)
    assert result.returncode == 0, result.stderr
    assert "teach: settings record only with --teach OUT.yaml" in \
        result.stderr
