"""force_markers: the force arrows and the status button in Meshcat, read
back from Meshcat's scene tree."""

import msgpack
import numpy as np
import pytest

from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.analysis import Simulator

from pa10drake.frames import frame_from_transform
from pa10drake.display.force_markers import (
    FORCE_COLOUR, NOT_OK_COLOUR, STATUS_PREFIXES, STOPPED_COLOUR,
    ForceMarkers, StatusLine)
from pa10drake.force.protective_stop import FORCE, RUNNING, TORQUE
from pa10drake.force.wrench_conditioner import (
    NOT_FINITE, OK, STALE, TARING)

PREFIX = "pa10disp/force"
MEASURED, REFERENCE = f"{PREFIX}/measured", f"{PREFIX}/reference"
# The tool frame in the world, and the tool 120 mm beyond the flange,
# turned 90° about its axis.
X_WT = RigidTransform(RollPitchYaw(0.3, -0.5, 1.1), [0.6, -0.2, 0.9])
X_ST = RigidTransform(RotationMatrix.MakeZRotation(np.pi / 2), [0, 0, 0.12])


@pytest.fixture(scope="module")
def shared_meshcat():
    return Meshcat()


@pytest.fixture
def meshcat(shared_meshcat):
    yield shared_meshcat
    shared_meshcat.Delete()
    shared_meshcat.DeleteAddedControls()


def sensor_in_world():
    """X_WS from X_WT and X_ST, by hand."""
    R_WT, R_ST = X_WT.rotation().matrix(), X_ST.rotation().matrix()
    R_WS = R_WT @ R_ST.T
    return R_WS, X_WT.translation() - R_WS @ X_ST.translation()


def run(meshcat, until=0.0, *, wrench=(0, 0, 10, 0, 0, 0), wrench_ref=None,
        status=OK, stopped=None, **options):
    """A ForceMarkers with fixed inputs, simulated to ``until``; returns
    (system, simulator)."""
    markers = ForceMarkers(meshcat, tool=frame_from_transform(X_ST),
                           **options)
    context = markers.CreateDefaultContext()
    fix(markers, context, frame=frame_from_transform(X_WT), wrench=wrench,
        wrench_ref=wrench_ref, status=[status],
        stopped=None if stopped is None else [stopped])
    simulator = Simulator(markers, context)
    simulator.AdvanceTo(until)
    return markers, simulator


def fix(markers, context, **values):
    for name, value in values.items():
        if value is not None:
            markers.GetInputPort(name).FixValue(context, np.asarray(
                value, dtype=float))


def transform(meshcat, path):
    return np.reshape(msgpack.unpackb(meshcat._GetPackedTransform(path))[
        "matrix"], (4, 4)).T


def value(meshcat, path, name):
    return msgpack.unpackb(meshcat._GetPackedProperty(path, name))["value"]


def tip_and_axis(meshcat, path):
    """The arrow's foot, tip and unit direction in the world, as Meshcat
    would draw them, with the shaft's length and the head's scale."""
    X_WA = transform(meshcat, path)
    X_AH = transform(meshcat, f"{path}/head")
    foot, axis = X_WA[:3, 3], X_WA[:3, 2]
    tip = (X_WA @ X_AH)[:3, 3]
    shaft = value(meshcat, f"{path}/shaft", "scale")
    head = value(meshcat, f"{path}/head/cone", "scale")
    return foot, tip, axis, shaft, head


def status_buttons(meshcat):
    return [name for name in meshcat.GetButtonNames()
            if name.startswith(STATUS_PREFIXES)]


def rgba(colour):
    return pytest.approx([colour.r(), colour.g(), colour.b(), colour.a()])


def test_measured_arrow_starts_at_the_sensor_along_the_force(meshcat):
    f_S = np.array([3.0, -4.0, 12.0])  # 13 N: a 130 mm arrow
    run(meshcat, wrench=[*f_S, 0.5, 0.2, -0.1])
    R_WS, p_WS = sensor_in_world()
    f_W = R_WS @ f_S
    foot, tip, axis, shaft, head = tip_and_axis(meshcat, MEASURED)
    assert value(meshcat, MEASURED, "visible") is True
    np.testing.assert_allclose(foot, p_WS, atol=1e-6)
    np.testing.assert_allclose(axis, f_W / 13.0, atol=1e-6)
    np.testing.assert_allclose(tip, p_WS + f_W / 100.0, atol=1e-6)
    # The shaft up to the head's 25 mm base, the head full size.
    assert shaft == pytest.approx([1, 1, 0.13 - 0.025], abs=1e-9)
    assert head == pytest.approx([1, 1, 1])
    for part in ("shaft/body", "head/cone"):
        assert value(meshcat, f"{MEASURED}/{part}", "color") == rgba(
            FORCE_COLOUR)
    # No reference connected: none drawn, none in words.
    assert value(meshcat, REFERENCE, "visible") is False
    assert status_buttons(meshcat) == ["force: 13.0 N"]


def test_scale_and_a_short_arrow(meshcat):
    # 1.5 N at 10 N/m: 150 mm; 2 N at 100 N/m: 20 mm, shorter than two
    # heads, so the head is half of it.
    run(meshcat, wrench=[1.5, 0, 0, 0, 0, 0], newtons_per_metre=10.0)
    foot, tip, *_ = tip_and_axis(meshcat, MEASURED)
    assert np.linalg.norm(tip - foot) == pytest.approx(0.15, abs=1e-9)
    meshcat.Delete()
    run(meshcat, wrench=[0, 2, 0, 0, 0, 0])
    foot, tip, axis, shaft, head = tip_and_axis(meshcat, MEASURED)
    assert np.linalg.norm(tip - foot) == pytest.approx(0.02, abs=1e-9)
    assert shaft[2] == pytest.approx(0.01)
    assert head == pytest.approx([0.4] * 3)


@pytest.mark.parametrize("control_frame", ["world", "tool"])
def test_reference_arrow_in_the_control_frame(meshcat, control_frame):
    f_C = np.array([0.0, 6.0, -8.0])
    run(meshcat, wrench=[0, 0, 9.8, 0, 0, 0], wrench_ref=[*f_C, 0, 0, 0],
        control_frame=control_frame)
    R_WC = (X_WT.rotation().matrix() if control_frame == "tool"
            else np.eye(3))
    _, p_WS = sensor_in_world()
    foot, tip, axis, _, _ = tip_and_axis(meshcat, REFERENCE)
    assert value(meshcat, REFERENCE, "visible") is True
    np.testing.assert_allclose(foot, p_WS, atol=1e-6)
    np.testing.assert_allclose(axis, R_WC @ f_C / 10.0, atol=1e-6)
    np.testing.assert_allclose(tip, p_WS + R_WC @ f_C / 100.0, atol=1e-6)
    assert status_buttons(meshcat) == ["force: 9.8 N (ref 10.0 N)"]


def test_no_reference_arrow_unless_shown(meshcat):
    run(meshcat, wrench_ref=[0, 0, 10, 0, 0, 0], show_reference=False)
    assert not meshcat.HasPath(REFERENCE)
    assert status_buttons(meshcat) == ["force: 10.0 N (ref 10.0 N)"]


def test_a_force_below_a_newton_or_not_finite_is_hidden(meshcat):
    markers, simulator = run(meshcat, wrench=[0.6, 0.7, 0, 5, 5, 5],
                             wrench_ref=[0, 0, 0.9, 0, 0, 0])
    assert value(meshcat, MEASURED, "visible") is False
    assert value(meshcat, REFERENCE, "visible") is False
    assert status_buttons(meshcat) == ["force: 0.9 N (ref 0.9 N)"]
    context = simulator.get_mutable_context()
    fix(markers, context, wrench=[0, 0, 2, 0, 0, 0])
    simulator.AdvanceTo(0.05)
    assert value(meshcat, MEASURED, "visible") is True
    fix(markers, context, wrench=[np.nan, 0, 0, 0, 0, 0])
    simulator.AdvanceTo(0.1)
    assert value(meshcat, MEASURED, "visible") is False


@pytest.mark.parametrize("status, stopped, colour, text", [
    (OK, None, FORCE_COLOUR, "force: 5.0 N"),
    (OK, RUNNING, FORCE_COLOUR, "force: 5.0 N"),
    (STALE, None, NOT_OK_COLOUR, "force: sensor stale — force loop holds"),
    (NOT_FINITE, None, NOT_OK_COLOUR,
     "force: sensor reading not finite — force loop holds"),
    (TARING, None, NOT_OK_COLOUR, "force: taring"),
    (OK, FORCE, STOPPED_COLOUR, "PROTECTIVE STOP: force above limit"),
    (STALE, TORQUE, STOPPED_COLOUR, "PROTECTIVE STOP: torque above limit"),
])
def test_colour_and_words_follow_the_status(meshcat, status, stopped,
                                            colour, text):
    run(meshcat, wrench=[5, 0, 0, 0, 0, 0], status=status, stopped=stopped)
    assert value(meshcat, f"{MEASURED}/shaft/body", "color") == rgba(colour)
    assert value(meshcat, f"{MEASURED}/head/cone", "color") == rgba(colour)
    assert status_buttons(meshcat) == [text]
    meshcat.GetButtonClicks(text)  # raises for a button that is not there


def test_the_status_button_changes_a_few_times_a_second(meshcat):
    markers, simulator = run(meshcat, wrench=[10, 0, 0, 0, 0, 0])
    context = simulator.get_mutable_context()
    fix(markers, context, wrench=[12, 0, 0, 0, 0, 0])
    simulator.AdvanceTo(0.2)
    foot, tip, *_ = tip_and_axis(meshcat, MEASURED)
    assert np.linalg.norm(tip - foot) == pytest.approx(0.12)  # drawn now
    assert status_buttons(meshcat) == ["force: 10.0 N"]  # said at 0.25 s
    simulator.AdvanceTo(0.26)
    assert status_buttons(meshcat) == ["force: 12.0 N"]
    fix(markers, context, status=[STALE])
    simulator.AdvanceTo(0.51)
    assert status_buttons(meshcat) == [
        "force: sensor stale — force loop holds"]
    assert value(meshcat, f"{MEASURED}/shaft/body", "color") == rgba(
        NOT_OK_COLOUR)
    # A new run (another Context here) replaces the button it finds.
    run(meshcat, wrench=[0, 0, 3, 0, 0, 0])
    assert status_buttons(meshcat) == ["force: 3.0 N"]


class CountingMeshcat:
    """A Meshcat that records each call that would send something."""

    def __init__(self, meshcat):
        self._meshcat = meshcat
        self.sent = []

    def __getattr__(self, name):
        method = getattr(self._meshcat, name)

        def call(*args, **kwargs):
            if not name.startswith("Get"):
                self.sent.append((name, args[0]))
            return method(*args, **kwargs)
        return call


def test_nothing_is_sent_while_nothing_changes(meshcat):
    counting = CountingMeshcat(meshcat)
    markers, simulator = run(counting, wrench=[4, 5, 6, 0, 0, 0],
                             wrench_ref=[0, 0, 10, 0, 0, 0])
    assert ("AddButton", "force: 8.8 N (ref 10.0 N)") in counting.sent
    counting.sent.clear()
    simulator.AdvanceTo(1.0)
    assert counting.sent == []
    # A change well below DRAW_TOLERANCE's 0.5 mm of arrow: still nothing.
    context = simulator.get_mutable_context()
    fix(markers, context, wrench=[4, 5, 6.01, 0, 0, 0])
    simulator.AdvanceTo(1.2)
    assert counting.sent == []
    # A change in colour only: only the colours.
    fix(markers, context, stopped=[FORCE])
    simulator.AdvanceTo(1.3)
    assert sorted(counting.sent) == [
        ("AddButton", "PROTECTIVE STOP: force above limit"),
        ("DeleteButton", "force: 8.8 N (ref 10.0 N)"),
        ("SetProperty", f"{MEASURED}/head/cone"),
        ("SetProperty", f"{MEASURED}/shaft/body")]


def test_status_line_words():
    assert StatusLine(OK, RUNNING, 9.8123, 10.0) == (
        "force: 9.8 N (ref 10.0 N)")
    assert StatusLine(OK, force_n=0.04) == "force: 0.0 N"
    assert StatusLine(TARING, FORCE) == "PROTECTIVE STOP: force above limit"


def test_bad_options_and_inputs_raise(meshcat):
    tool = frame_from_transform(X_ST)
    for bad, words in [(dict(control_frame="flange"), "control_frame"),
                       (dict(newtons_per_metre=0.0), "newtons_per_metre"),
                       (dict(publish_period=-1.0), "publish_period")]:
        with pytest.raises(ValueError, match=words):
            ForceMarkers(meshcat, tool=tool, **bad)
    with pytest.raises(ValueError, match="force_markers tool"):
        ForceMarkers(meshcat, tool=np.zeros(12))
    with pytest.raises(ValueError, match="status must be one of"):
        run(meshcat, status=7)
    with pytest.raises(ValueError, match="stopped must be one of"):
        run(meshcat, stopped=np.nan)
    markers = ForceMarkers(meshcat, tool=tool)
    assert markers.get_name() == "force_markers"
    context = markers.CreateDefaultContext()
    markers.GetInputPort("status").FixValue(context, [OK])
    with pytest.raises(RuntimeError, match="frame"):
        Simulator(markers, context).AdvanceTo(0.0)
