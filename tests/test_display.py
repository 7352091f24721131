"""pa10disp and slider in Meshcat; the live page and a replay rendered in
headless Chromium."""

import os
import re
import subprocess
import sys
import time

import msgpack
import numpy as np
import pytest

from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator

from browser import arm_blue_pixels, chromium, screenshot, screenshot_until
from pa10drake.pa10 import JOINT_NAMES, VELOCITY_LIMITS
from pa10drake.scenario import JointVelocities, LoadScenario
from pa10drake.frames import frame_from_transform
from pa10drake.station import (
    BuildRmrcDiagram, MakeModel, MakeRmrcDiagram, StartHandFrame)
from pa10drake.systems import (
    SPEC_DEFAULT_CHANNEL, Pa10Display, PoseSliders, VelocitySliders)
from pa10drake.lcmtypes import lcmt_pa10_status
from pa10drake.display.limit_markers import (
    AT_LIMIT, DRIVER_COLOURS, DRIVER_OFF, DRIVER_REFUSING, DRIVER_RUNNING,
    DRIVER_STOPPING, JOINT_COLOURS, SPEED_LIMITED, DriverState)

needs_chromium = pytest.mark.skipif(
    chromium() is None and not os.environ.get("CI"),
    reason="no Chromium here (apt-get install chromium); CI installs it")

ARM_SHOWN_PIXELS = 500  # of the arm's blue; the whole arm in view has ~3000


def shows_the_arm(png):
    return arm_blue_pixels(png) > ARM_SHOWN_PIXELS


@pytest.fixture(scope="module")
def meshcat():
    return Meshcat()


def click(meshcat, button):
    # The message a browser sends when a button is pressed (msgpack map).
    name = button.encode()
    meshcat._InjectWebsocketMessage(
        b"\x82\xa4type\xa6button\xa4name" + bytes([0xa0 | len(name)]) + name)


def wait_for_clicks(meshcat, button, count):
    deadline = time.monotonic() + 5
    while (meshcat.GetButtonClicks(button) < count
           and time.monotonic() < deadline):
        time.sleep(0.01)


def test_sliders_default_channels(meshcat):
    sliders = VelocitySliders(meshcat)
    assert sliders.get_name() == "slider"
    assert sliders.labels() == [f"{name} (rad/s)" for name in JOINT_NAMES]
    out = sliders.GetOutputPort("out")
    assert out.size() == 7
    context = sliders.CreateDefaultContext()
    np.testing.assert_array_equal(out.Eval(context), np.zeros(7))
    meshcat.DeleteAddedControls()


def test_sliders_values_reach_out_and_stop_zeroes(meshcat):
    sliders = VelocitySliders(meshcat)
    simulator = Simulator(sliders)
    context = simulator.get_mutable_context()
    out = sliders.GetOutputPort("out")
    meshcat.SetSliderValue("E1 (rad/s)", 1.5)
    meshcat.SetSliderValue("W2 (rad/s)", -3.0)
    # Beyond the range: clamped to 1 rad/s.
    meshcat.SetSliderValue("S1 (rad/s)", 5.0)
    simulator.AdvanceTo(0.01)
    np.testing.assert_allclose(out.Eval(context),
                               [1.0, 0, 0, 1.5, 0, 0, -3.0])
    click(meshcat, "stop")
    wait_for_clicks(meshcat, "stop", 1)
    simulator.AdvanceTo(0.02)
    np.testing.assert_array_equal(out.Eval(context), np.zeros(7))
    simulator.AdvanceTo(0.2)
    for label in sliders.labels():
        assert meshcat.GetSliderValue(label) == 0.0
    meshcat.SetSliderValue("E2 (rad/s)", 0.5)
    simulator.AdvanceTo(0.25)
    np.testing.assert_allclose(out.Eval(context), [0, 0, 0, 0, 0.5, 0, 0])
    meshcat.DeleteAddedControls()


def test_fine_sliders_range_an_eighth_of_the_limits_in_exact_steps(meshcat):
    sliders = VelocitySliders(meshcat)
    simulator = Simulator(sliders)
    context = simulator.get_mutable_context()
    out = sliders.GetOutputPort("out")
    meshcat.SetSliderValue("S1 (rad/s)", 0.3)
    simulator.AdvanceTo(0.01)
    assert out.Eval(context)[0] == 0.296875  # 19/64: the nearest step
    click(meshcat, "fine / coarse")
    wait_for_clicks(meshcat, "fine / coarse", 1)
    # From the click on zero; then fine sliders, starting at zero.
    simulator.AdvanceTo(0.02)
    np.testing.assert_array_equal(out.Eval(context), np.zeros(7))
    simulator.AdvanceTo(0.1)
    assert sliders.is_fine(context)
    assert sliders.labels() == [f"{name} (rad/s, fine)"
                                for name in JOINT_NAMES]
    np.testing.assert_array_equal(out.Eval(context), np.zeros(7))
    # Each ranged to an eighth of its speed limit (in 1/512 rad/s steps).
    for label, limit in zip(sliders.labels(), VELOCITY_LIMITS):
        high = meshcat.SetSliderValue(label, 10.0)
        assert limit / 8 - 1 / 512 < high <= limit / 8
    meshcat.SetSliderValue("E2 (rad/s, fine)", 0.1)
    simulator.AdvanceTo(0.11)
    assert out.Eval(context)[4] == 0.099609375  # 51/512
    # Every value a step can give prints as short as its step.
    for k in range(-64, 65):
        value = meshcat.SetSliderValue("S1 (rad/s, fine)", k / 512 + 1e-7)
        assert value == k / 512 and len(repr(value)) <= 12
    click(meshcat, "fine / coarse")
    wait_for_clicks(meshcat, "fine / coarse", 2)
    simulator.AdvanceTo(0.2)
    assert not sliders.is_fine(context)
    assert sliders.labels()[0] == "S1 (rad/s)"
    assert meshcat.SetSliderValue("S1 (rad/s)", 10.0) == 1.0
    meshcat.DeleteAddedControls()


def test_pose_sliders_keep_typed_values_to_exact_steps(meshcat):
    from pydrake.math import RigidTransform
    PoseSliders(meshcat, frame_from_transform(RigidTransform([0.6, 0, 0.9])))
    assert meshcat.SetSliderValue("z (mm)", 236.7) == 236.75
    assert repr(meshcat.GetSliderValue("z (mm)")) == "236.75"
    meshcat.DeleteAddedControls()


def test_sliders_take_the_specification_channel(meshcat):
    sliders = VelocitySliders(meshcat, channels=[SPEC_DEFAULT_CHANNEL])
    assert sliders.labels() == ["data"]
    assert sliders.GetOutputPort("out").size() == 1
    meshcat.SetSliderValue("data", 7.3)
    context = sliders.CreateDefaultContext()
    np.testing.assert_allclose(sliders.GetOutputPort("out").Eval(context),
                               [7.3])
    meshcat.DeleteAddedControls()
    for bad, words in [([("x", 1, -1, 0.1)], "min < max"),
                       ([("x", -1, 1)], "label, min, max"),
                       ([("x", -1, 1, 0.1), ("x", -2, 2, 0.1)], "new"),
                       ([], "at least one")]:
        with pytest.raises(ValueError, match=words):
            VelocitySliders(meshcat, channels=bad)
        meshcat.DeleteAddedControls()


def test_joint_teleop_sliders_drive_the_arm(meshcat):
    scenario = LoadScenario("diagrams/joint_teleop.yaml")
    build = BuildRmrcDiagram(scenario, meshcat, log=True)
    simulator = Simulator(build.diagram)
    meshcat.SetSliderValue("E2 (rad/s)", 1.0)
    simulator.AdvanceTo(1.0)
    th = build.loggers["th"].FindLog(simulator.get_context()).data()
    q0 = scenario.initial_positions()
    moved = th[:, -1] - q0
    # E2 turned at the slider's 1 rad/s; no other joint moved.
    assert moved[4] == pytest.approx(1.0, abs=0.01)
    np.testing.assert_allclose(np.delete(moved, 4), 0.0, atol=1e-9)
    meshcat.DeleteAddedControls()


def test_pose_sliders_start_at_the_frame_follow_the_sliders_and_go_home(
        meshcat):
    from pydrake.math import RigidTransform, RollPitchYaw
    start = frame_from_transform(RigidTransform(
        RollPitchYaw(np.deg2rad([170.0, -20.0, 33.3])), [0.6, -0.2, 0.9]))
    sliders = PoseSliders(meshcat, start)
    assert sliders.get_name() == "pose_slider"
    simulator = Simulator(sliders)
    context = simulator.get_mutable_context()
    frame = sliders.GetOutputPort("frame")
    # At the start frame, to half the sliders' 0.25 mm and 0.25° steps.
    np.testing.assert_allclose(frame.Eval(context)[9:], start[9:], atol=0.05)
    np.testing.assert_allclose(frame.Eval(context)[:9], start[:9],
                               atol=np.deg2rad(0.1))
    meshcat.SetSliderValue("x (mm)", 750.0)
    meshcat.SetSliderValue("yaw (deg)", -90.0)
    simulator.AdvanceTo(0.01)
    moved = frame.Eval(context)
    assert moved[9] == pytest.approx(750.0)
    expected = RollPitchYaw(np.deg2rad([170.0, -20.0, -90.0])
                            ).ToRotationMatrix().matrix()
    np.testing.assert_allclose(moved[:9], expected.reshape(-1),
                               atol=np.deg2rad(0.1))
    click(meshcat, "home")
    wait_for_clicks(meshcat, "home", 1)
    simulator.AdvanceTo(0.02)
    np.testing.assert_allclose(frame.Eval(context)[9:], start[9:], atol=0.05)
    simulator.AdvanceTo(0.2)
    assert meshcat.GetSliderValue("x (mm)") == pytest.approx(600.0)
    meshcat.DeleteAddedControls()


def test_pose_teleop_moves_the_hand_to_the_sliders(meshcat):
    scenario = LoadScenario("diagrams/pose_teleop.yaml")
    build = BuildRmrcDiagram(scenario, meshcat, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(1.0)
    context = simulator.get_context()

    def log(name):
        return build.loggers[name].FindLog(context).data()

    start = frame_from_transform(StartHandFrame(scenario))
    # Untouched sliders: the arm waits (settling only the sliders' rounding).
    assert np.abs(log("frame")[9:] - start[9:, None]).max() < 0.1
    meshcat.SetSliderValue("z (mm)", meshcat.GetSliderValue("z (mm)") - 100)
    meshcat.SetSliderValue("yaw (deg)",
                           meshcat.GetSliderValue("yaw (deg)") + 20)
    simulator.AdvanceTo(9.0)
    frame, target = log("frame")[:, -1], log("target")[:, -1]
    assert target[11] == pytest.approx(start[11] - 100, abs=0.05)
    assert log("state")[0, -1] == 1.0   # arrived
    assert np.linalg.norm(frame[9:] - target[9:]) < 1.0
    meshcat.DeleteAddedControls()


def band(meshcat, name):
    """(visible, [r, g, b, a] or None) of a limit band in the scene tree."""
    path = f"pa10disp/limits/{name}"
    visible = msgpack.unpackb(meshcat._GetPackedProperty(path, "visible"))[
        "value"]
    packed = meshcat._GetPackedProperty(path, "color")
    colour = msgpack.unpackb(packed)["value"] if packed else None
    return visible, colour


def rgba(colour):
    return pytest.approx([colour.r(), colour.g(), colour.b(), colour.a()])


def test_the_arm_shows_joints_held_at_a_limit_or_at_a_speed_limit(meshcat):
    # A joint task folding E1 toward its 137° limit and asking W2 for 10
    # rad/s: jinv scales the command until W2 runs at its 2π rad/s (amber
    # band); E1 and W2 reach their limits (red); reversed, both clear.
    scenario = LoadScenario()
    scenario.mixer.cartesian = [0.0] * 6
    scenario.mixer.joint = [1.0] * 7
    scenario.joint_task = JointVelocities(velocity=[0, 0, 0, 1.0, 0, 0, 10.0])
    build = BuildRmrcDiagram(scenario, meshcat)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(0.2)
    assert band(meshcat, "W2") == (True, rgba(JOINT_COLOURS[SPEED_LIMITED]))
    for name in ("S1", "S2", "S3", "E1", "E2", "W1"):
        assert not band(meshcat, name)[0], name
    simulator.AdvanceTo(2.5)
    assert band(meshcat, "E1") == (True, rgba(JOINT_COLOURS[AT_LIMIT]))
    # W2 too, at its 255° limit since 0.7 s.
    assert band(meshcat, "W2") == (True, rgba(JOINT_COLOURS[AT_LIMIT]))
    # The band sits at the elbow, around E1's axis.
    arm = build.systems.arm
    th = arm.GetOutputPort("th").Eval(
        arm.GetMyContextFromRoot(simulator.get_context()))
    assert np.rad2deg(th[3]) == pytest.approx(137.0, abs=0.01)
    plant = MakeModel(scenario).plant
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, th)
    X_WE1 = plant.GetJointByName("E1").frame_on_child().CalcPoseInWorld(
        plant_context)
    X_WBand = np.reshape(msgpack.unpackb(meshcat._GetPackedTransform(
        "pa10disp/limits/E1"))["matrix"], (4, 4)).T
    np.testing.assert_allclose(X_WBand[:3, 3], X_WE1.translation(),
                               atol=1e-9)
    axis = X_WE1.rotation() @ plant.GetJointByName("E1").revolute_axis()
    np.testing.assert_allclose(X_WBand[:3, 2], axis, atol=1e-9)
    source = build.systems.joint_task
    source.get_mutable_source_value(source.GetMyMutableContextFromRoot(
        simulator.get_mutable_context())).set_value(
            np.array([0, 0, 0, -0.5, 0, 0, -0.5]))
    simulator.AdvanceTo(3.0)
    for name in JOINT_NAMES:
        assert not band(meshcat, name)[0], name
    assert not band(meshcat, "driver")[0]  # no driver in a simulation
    meshcat.Delete()


def test_driver_states_map_to_the_ring_colours():
    Status = lcmt_pa10_status
    cases = [([0, Status.RUNNING, 0], DRIVER_OFF),  # stale status
             ([1, Status.WAITING, 0], DRIVER_OFF),
             ([1, Status.IDLE, 0], DRIVER_OFF),
             ([1, Status.RUNNING, 0], DRIVER_RUNNING),
             ([1, Status.STOPPING, 0], DRIVER_STOPPING),
             ([1, Status.RUNNING, Status.REJECTED_NOT_FINITE],
              DRIVER_REFUSING),
             ([1, Status.FAULT, Status.REJECTED_DRIVER_FAULT],
              DRIVER_REFUSING)]
    for driver_state, expected in cases:
        assert DriverState(driver_state) == expected, driver_state
    assert len({str(DRIVER_COLOURS[state]) for state in
                (DRIVER_OFF, DRIVER_RUNNING, DRIVER_STOPPING,
                 DRIVER_REFUSING)}) == 4


def test_teleop_needs_meshcat():
    with pytest.raises(ValueError, match="target: !PoseTeleop needs Meshcat"):
        MakeRmrcDiagram(LoadScenario("diagrams/pose_teleop.yaml"))
    with pytest.raises(ValueError,
                       match="joint_task: !JointTeleop needs Meshcat"):
        MakeRmrcDiagram(LoadScenario("diagrams/joint_teleop.yaml"))
    with pytest.raises(ValueError, match="Joystick"):
        LoadScenario(data="target: !Joystick {}\n")


def test_display_draws_arm_target_tool_and_trail(meshcat):
    scenario = LoadScenario()
    build = BuildRmrcDiagram(scenario, meshcat)
    display = build.display
    assert display.GetInputPort("th").size() == 7
    Simulator(build.diagram).AdvanceTo(3.0)
    for path in ("pa10disp/arm", "pa10disp/target/x", "pa10disp/tool/z",
                 "pa10disp/trail/1"):
        assert meshcat.HasPath(path), path


def test_display_works_alone_with_any_meshcat():
    other = Meshcat()
    display = Pa10Display(other)
    context = display.CreateDefaultContext()
    display.GetInputPort("th").FixValue(context, np.full(7, 0.3))
    Simulator(display, context).AdvanceTo(0.1)
    assert other.HasPath("pa10disp/arm")
    assert other.HasPath("pa10disp/tool")


def run_cli(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "pa10drake.cli", *args],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def test_sim_record_writes_a_replay_and_exits(tmp_path):
    replay = tmp_path / "replay.html"
    process = run_cli("sim", "--duration", "3", "--record", str(replay))
    stdout, stderr = process.communicate(timeout=300)
    assert process.returncode == 0, stderr
    assert "Meshcat: http://" in stdout
    html = replay.read_text()
    # Self-contained: the viewer's script is inline, nothing is fetched.
    assert "<script" in html and "http://" not in html.split(
        "<script", 1)[1][:200]
    assert "animation" in html.lower() or "recording" in html.lower()
    assert len(html) > 100_000


@needs_chromium
def test_replay_renders_the_arm_in_chromium(tmp_path):
    replay = tmp_path / "replay.html"
    process = run_cli("sim", "--duration", "3", "--rate", "0", "--record",
                      str(replay))
    _, stderr = process.communicate(timeout=300)
    assert process.returncode == 0, stderr
    shot = screenshot_until(replay.as_uri(), tmp_path / "replay.png",
                            shows_the_arm)
    blue = arm_blue_pixels(shot)
    assert blue > ARM_SHOWN_PIXELS, f"only {blue} arm-blue pixels in the replay"


def band_red_pixels(png):
    """Pixels of a limit band's red (rgba 0.9 0.05 0.05, shaded); the arm
    and its marks have none but the thin x axes of the triads."""
    import matplotlib.image
    image = matplotlib.image.imread(str(png))[..., :3]
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return int(np.count_nonzero((r > 0.45) & (r > g + 0.3) & (r > b + 0.25)))


@needs_chromium
def test_a_joint_at_its_limit_shows_red_in_chromium(tmp_path):
    # The page as it stands after E1 has been folded to its limit, and
    # after the same run with E1 left alone: only the first shows the band.
    shots = {}
    for name, speed in (("held", 1.0), ("free", 0.0)):
        meshcat = Meshcat()
        scenario = LoadScenario()
        scenario.mixer.cartesian = [0.0] * 6
        scenario.mixer.joint = [1.0] * 7
        scenario.joint_task = JointVelocities(
            velocity=[0, 0, 0, speed, 0, 0, 0])
        scenario.target.poses = []  # no target triad
        Simulator(MakeRmrcDiagram(scenario, meshcat)).AdvanceTo(2.0)
        page = tmp_path / f"{name}.html"
        page.write_text(meshcat.StaticHtml())
        shots[name] = screenshot_until(page.as_uri(), tmp_path / f"{name}.png",
                                       shows_the_arm)
        assert shows_the_arm(shots[name]), name
    held, free = (band_red_pixels(shots[k]) for k in ("held", "free"))
    print(f"band-red pixels: {held} with E1 at its limit, {free} without")
    assert held > 100 and free < 20


@needs_chromium
def test_live_page_renders_the_arm_in_chromium(tmp_path):
    process = run_cli("sim", "--duration", "300")
    try:
        line = process.stdout.readline()
        url = re.search(r"Meshcat: (http://\S+)", line).group(1)
        # A user opens the page once the run is under way: the browser must
        # get the whole scene then, not only what is sent after it joined.
        time.sleep(4.0)
        shot = screenshot_until(url, tmp_path / "live.png", shows_the_arm)
    finally:
        process.kill()
        process.communicate()
    blue = arm_blue_pixels(shot)
    assert blue > ARM_SHOWN_PIXELS, (
        f"only {blue} arm-blue pixels on the live page")


@needs_chromium
def test_blank_page_has_no_arm_blue(tmp_path):
    # The pixel test can fail: a page without the arm has none of its blue.
    page = tmp_path / "blank.html"
    page.write_text("<html><body style='background:#ccc'></body></html>")
    shot = screenshot(page.as_uri(), tmp_path / "blank.png")
    assert arm_blue_pixels(shot) == 0
