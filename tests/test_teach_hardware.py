"""Teaching on the real-arm path: `pa10drake driver --emulate` with its arm
left away from the scenario's angles, `pa10drake hw --teach` with no page,
pad or sensor: nothing moves, Enter records where the arm is, and the file
replays with `pa10drake sim` and `pa10drake hw` as it is."""

import numpy as np

from pydrake.math import RollPitchYaw

from test_hardware_processes import NEEDS_NAMESPACE, in_namespace, pa10drake
from test_still_start import LEFT_AT_DEG

from pa10drake.scenario import LoadScenario, Waypoints
from pa10drake.station import StartHandFrame

pytestmark = NEEDS_NAMESPACE


def hw_with_enter(tmp_path, scenario, *args, seconds=3.0):
    """The driver's arm at LEFT_AT_DEG, `pa10drake hw SCENARIO ARGS` for
    ``seconds`` with one Enter typed; (the log, hw's output)."""
    log = tmp_path / "hw.npz"
    start = " ".join(f"{q:g}" for q in LEFT_AT_DEG)
    result = in_namespace(
        f"{pa10drake('driver', '--emulate', '--duration', '60')} "
        f"--initial-positions-deg {start} > {tmp_path}/driver.out 2>&1 & "
        f"DRIVER=$!; sleep 1; (sleep 1; echo) | "
        f"{pa10drake('hw', scenario, '--duration', str(seconds), '--log', str(log), *args)}"
        f"; RC=$?; kill $DRIVER; wait; exit $RC", timeout=240)
    assert result.returncode == 0, result.stdout + result.stderr
    return np.load(log), result.stdout + result.stderr


def test_teaching_on_the_real_arm_moves_nothing_and_replays_anywhere(
        tmp_path):
    taught = tmp_path / "taught.yaml"
    log, out = hw_with_enter(tmp_path, "diagrams/pose_teleop.yaml",
                             "--teach", str(taught))
    hand = log["frame"][:, 9:]
    moved = np.linalg.norm(hand - hand[0], axis=1).max()
    print(f"hand moved {moved:.4f} mm while teaching")
    assert moved < 1.0
    assert "taught pose 1:" in out, out
    replay = LoadScenario(taught)
    assert isinstance(replay.target, Waypoints)
    assert len(replay.target.poses) == 1
    # Taught where the arm was (not the scenario's angles), and starting
    # there.
    np.testing.assert_allclose(replay.initial_joint_angles_deg, LEFT_AT_DEG,
                               atol=0.01)
    X = StartHandFrame(replay)
    np.testing.assert_allclose(replay.target.poses[0].xyz_mm,
                               X.translation() * 1000.0, atol=0.05)
    np.testing.assert_allclose(
        replay.target.poses[0].rpy_deg,
        np.rad2deg(RollPitchYaw(X.rotation()).vector()), atol=0.01)
    # Replayed on the real-arm path (the arm where it was left) and in
    # simulation, as written.
    log, out = hw_with_enter(tmp_path, str(taught))
    hand = log["frame"][:, 9:]
    assert np.linalg.norm(hand - hand[0], axis=1).max() < 1.0
    result = in_namespace(pa10drake("sim", str(taught), "--no-meshcat",
                                    "--duration", "2"))
    assert result.returncode == 0, result.stderr
