"""Gamepad teleoperation: the mapping and deadzone, and in Chromium, with a
pad injected into the Meshcat page, the dead-man rule, the frames, the stop
and a page that stops reporting."""

import time

import numpy as np
import pytest

from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from browser import chromium
from gamepad_page import (
    INIT_SCRIPT, connect_pad, pad_event_times, schedule_pad, set_pad,
    unplug_pad_later)

from pa10drake.scenario import LoadScenario
from pa10drake.station import BuildRmrcDiagram
from pa10drake.teleop.gamepad_target import (
    BACK, BUTTON_B, DPAD_LEFT, DPAD_RIGHT, LEFT_BUMPER, LEFT_TRIGGER, LEFT_X,
    LEFT_Y, MOVING, NO_PAD, NO_PAGE, NUM_BUTTONS, PAGES, RELEASED,
    RIGHT_TRIGGER,
    RIGHT_X, RIGHT_Y, STOPPED, UNCHANGED, PadTwist, RadialDeadzone)


def pad(axes=None, buttons=None):
    a, b = np.zeros(4), np.zeros(NUM_BUTTONS)
    for k, v in (axes or {}).items():
        a[k] = v
    for k, v in (buttons or {}).items():
        b[k] = v
    return a, b


def test_radial_deadzone_is_zero_inside_and_keeps_the_direction():
    assert RadialDeadzone(0.07, -0.07, 0.1) == (0.0, 0.0)
    # Continuous at the edge, full at the rim, the direction unchanged.
    assert np.hypot(*RadialDeadzone(0.1001, 0.0, 0.1)) < 1e-3
    x, y = RadialDeadzone(0.6, 0.8, 0.1)
    assert np.hypot(x, y) == pytest.approx(1.0)
    assert np.arctan2(y, x) == pytest.approx(np.arctan2(0.8, 0.6))
    x, y = RadialDeadzone(0.3, 0.4, 0.1)  # half-way out: (0.5 - 0.1) / 0.9
    assert np.hypot(x, y) == pytest.approx(0.4 / 0.9)


@pytest.mark.parametrize("control, twist", [
    (dict(axes={LEFT_Y: -1.0}), [1, 0, 0, 0, 0, 0]),     # left stick up: +x
    (dict(axes={LEFT_X: -1.0}), [0, 1, 0, 0, 0, 0]),     # left: +y
    (dict(buttons={RIGHT_TRIGGER: 1.0}), [0, 0, 1, 0, 0, 0]),  # +z
    (dict(buttons={LEFT_TRIGGER: 0.5}), [0, 0, -0.5, 0, 0, 0]),  # analog
    (dict(buttons={DPAD_RIGHT: 1.0}), [0, 0, 0, 1, 0, 0]),  # +roll
    (dict(buttons={DPAD_LEFT: 1.0}), [0, 0, 0, -1, 0, 0]),
    (dict(axes={RIGHT_Y: -1.0}), [0, 0, 0, 0, 1, 0]),    # right up: +pitch
    (dict(axes={RIGHT_X: -1.0}), [0, 0, 0, 0, 0, 1]),    # right left: +yaw
    (dict(axes={LEFT_Y: 0.05, RIGHT_X: -0.08}), [0] * 6),  # in the deadzone
])
def test_pad_twist_maps_each_control_to_its_axis(control, twist):
    np.testing.assert_allclose(PadTwist(*pad(**control)), twist, atol=1e-12)


def test_one_unchanged_reading_drives_half_a_second_on_the_real_arm():
    from pa10drake.teleop.add_teleop import MaxUnchangedSeconds
    simulated = LoadScenario("diagrams/gamepad_teleop.yaml")
    real = LoadScenario("diagrams/gamepad_teleop.yaml",
                        text="{arm: !HardwareArm {}}")
    assert MaxUnchangedSeconds(simulated) == 3.0
    assert MaxUnchangedSeconds(real) == 0.5
    chosen = LoadScenario("diagrams/gamepad_teleop.yaml", text=(
        "{arm: !HardwareArm {}, target: !GamepadTeleop "
        "{max_unchanged_s: 2.0}}"))
    assert MaxUnchangedSeconds(chosen) == 2.0


SCENARIO = "diagrams/gamepad_teleop.yaml"
# The unchanging-page hold sooner than the scenario's 3 s.
SOONER = "{target: !GamepadTeleop {max_unchanged_s: 1.5}}"


class PadSession:
    """The gamepad scenario at real time, its page in Chromium with an
    injected pad, and a record of (wall clock, frm_ctrl's hand speed, mm/s,
    the pad as Meshcat's server holds it) at every step."""

    def __init__(self, page, text=SOONER):
        self.meshcat = Meshcat()
        self.build = BuildRmrcDiagram(LoadScenario(SCENARIO, text=text),
                                      self.meshcat, log=True)
        self.simulator = Simulator(self.build.diagram)
        self.target = self.build.systems.move
        frm_ctrl = self.build.systems.frm_ctrl
        self.commands = []

        def monitor(context):
            vel = frm_ctrl.GetOutputPort("vel").Eval(
                frm_ctrl.GetMyContextFromRoot(context))
            pad = self.meshcat.GetGamepad()
            self.commands.append((time.time(), np.linalg.norm(vel[:3]),
                                  (pad.index, tuple(pad.button_values))))
            return EventStatus.DidNothing()

        self.simulator.set_monitor(monitor)
        self.simulator.Initialize()
        self.page = page
        page.add_init_script(INIT_SCRIPT)
        page.goto(self.meshcat.web_url())

    def run_for(self, seconds, step=0.01):
        context = self.simulator.get_context()
        end = context.get_time() + seconds
        while context.get_time() < end - 1e-9:
            start = time.monotonic()
            self.simulator.AdvanceTo(context.get_time() + step)
            time.sleep(max(0.0, step - (time.monotonic() - start)))

    def status(self):
        return self.target.status(self.target.GetMyContextFromRoot(
            self.simulator.get_context()))

    def time(self):
        return self.simulator.get_context().get_time()

    def log(self):
        return self.build.LogArrays(self.simulator.get_context())

    def stopped_after(self, wall_time):
        """Seconds from ``wall_time`` until the hand speed frm_ctrl
        commands was below 1 mm/s (0.5 % of v_m)."""
        for t, speed, _ in self.commands:
            if t >= wall_time and speed < 1.0:
                return t - wall_time
        return np.inf

    def received_after(self, wall_time):
        """The wall clock at which Meshcat's server first held a pad other
        than the one it held at ``wall_time``: the page's change received."""
        before = None
        for t, _, pad in self.commands:
            if t < wall_time:
                before = pad
            elif pad != before:
                return t
        return np.inf


def hand_motion(log, t0, t1):
    """The hand's displacement (mm) and mean velocity (mm/s) between
    simulated times t0 and t1."""
    t, hand = log["t"], log["frame"][:, 9:]
    i, j = np.minimum(np.searchsorted(t, [t0, t1]), t.size - 1)
    return hand[j] - hand[i], (hand[j] - hand[i]) / (t[j] - t[i])


@pytest.fixture
def browser_page():
    sync_playwright = pytest.importorskip(
        "playwright.sync_api", reason="needs playwright (the test extra)"
    ).sync_playwright
    if chromium() is None:
        pytest.skip("no Chromium here (apt-get install chromium)")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=chromium(), args=["--no-sandbox", "--disable-gpu"])
        # Small: software WebGL renders every frame of the page, on the
        # cores the diagram runs on.
        yield browser.new_page(viewport={"width": 160, "height": 120})
        browser.close()


def driving(page, axes):
    """A PadSession whose pad, plugged in, holds ``axes`` and the dead-man
    button: the hand moving."""
    session = PadSession(page)
    session.run_for(1.0)
    connect_pad(session.page)
    set_pad(session.page, axes=axes, buttons={LEFT_BUMPER: 1.0})
    session.run_for(0.4)
    assert session.status() == MOVING
    return session


def test_the_pad_drives_the_hand_only_while_the_deadman_button_is_held(
        browser_page):
    session = PadSession(browser_page)
    session.run_for(1.0)
    assert session.status() == NO_PAD
    connect_pad(session.page)
    set_pad(session.page, axes={LEFT_Y: -1.0})  # full forward, no dead-man
    session.run_for(0.5)
    assert session.status() == RELEASED
    set_pad(session.page, buttons={LEFT_BUMPER: 1.0})
    session.run_for(0.3)
    assert session.status() == MOVING
    moving_from = session.time()
    session.run_for(0.5)
    moving_to = session.time()
    schedule_pad(session.page, 0.2, buttons={LEFT_BUMPER: 0.0})
    session.run_for(0.7)
    assert session.status() == RELEASED
    # The tool frame (BACK), the right trigger: along the tool's z.
    set_pad(session.page, axes={LEFT_Y: 0.0}, buttons={BACK: 1.0})
    session.run_for(0.1)
    set_pad(session.page, buttons={BACK: 0.0, RIGHT_TRIGGER: 0.5,
                                   LEFT_BUMPER: 1.0})
    session.run_for(0.3)
    tool_from = session.time()
    session.run_for(0.8)
    tool_to = session.time()
    schedule_pad(session.page, 0.2, buttons={LEFT_BUMPER: 0.0})
    session.run_for(0.7)
    log = session.log()
    # Held still before the dead-man button, then +x at v_m (200 mm/s).
    still, _ = hand_motion(log, 0.0, moving_from - 0.3)
    assert np.abs(still).max() < 0.05
    _, velocity = hand_motion(log, moving_from, moving_to)
    np.testing.assert_allclose(velocity, [200.0, 0.0, 0.0], atol=2.0)
    # Released: stopped (how soon: the latency test below).
    after, _ = hand_motion(log, moving_to + 0.45, tool_from - 0.5)
    assert np.abs(after).max() < 0.05
    # Half the right trigger in the tool frame: 100 mm/s along the tool's z.
    i = np.searchsorted(log["t"], tool_from)
    z_tool = log["frame"][i, :9].reshape(3, 3)[:, 2]
    _, velocity = hand_motion(log, tool_from, tool_to)
    np.testing.assert_allclose(velocity, 100.0 * z_tool, atol=2.0)
    after, _ = hand_motion(log, tool_to + 0.45, session.time())
    assert np.abs(after).max() < 0.05


def test_stop_button_an_unchanging_page_and_a_closed_page_hold_the_hand(
        browser_page):
    session = driving(browser_page, {LEFT_X: -0.6})
    set_pad(session.page, buttons={BUTTON_B: 1.0})
    session.run_for(0.2)
    set_pad(session.page, buttons={BUTTON_B: 0.0})
    session.run_for(0.3)
    assert session.status() == STOPPED  # the dead-man button still held
    stopped_at = session.time()
    session.run_for(0.5)
    set_pad(session.page, buttons={LEFT_BUMPER: 0.0})
    session.run_for(0.2)
    set_pad(session.page, buttons={LEFT_BUMPER: 1.0})  # pressed again: moves
    session.run_for(0.2)
    assert session.status() == MOVING
    # Then nothing changes in the page for longer than max_unchanged_s.
    session.run_for(1.6)
    assert session.status() == UNCHANGED
    frozen_at = session.time()
    session.run_for(0.5)
    log = session.log()
    held, _ = hand_motion(log, stopped_at, stopped_at + 0.5)
    assert np.abs(held).max() < 0.05
    held, _ = hand_motion(log, frozen_at, frozen_at + 0.5)
    assert np.abs(held).max() < 0.05
    # Moved along +y (left stick left) while it moved.
    moved, _ = hand_motion(log, stopped_at + 0.9, frozen_at - 0.1)
    assert moved[1] > 50.0 and abs(moved[0]) < 0.05 * moved[1]
    # No page: holds.
    set_pad(session.page, buttons={LEFT_BUMPER: 0.0})
    session.run_for(0.1)
    set_pad(session.page, buttons={LEFT_BUMPER: 1.0})
    session.run_for(0.2)
    assert session.status() == MOVING
    session.page.close()
    session.run_for(0.3)
    assert session.status() == NO_PAGE
    closed_at = session.time()
    session.run_for(0.5)
    held, _ = hand_motion(session.log(), closed_at, session.time())
    assert np.abs(held).max() < 0.05


def test_the_pad_keeps_the_orientation_last_commanded_at_the_workspace_edge(
        browser_page):
    # Full +x for 4 s, no rotation asked: from x = 955 mm past the reach,
    # where the least squares gives up orientation for position (the arm
    # stretched). The target keeps the start's orientation throughout, and
    # once the stick is centred the tool turns back to it (slowly, the arm
    # stretched: to a tenth of the worst in 5 s).
    session = PadSession(browser_page, text="{target: !GamepadTeleop "
                                            "{max_unchanged_s: 10.0}}")
    session.run_for(1.0)
    connect_pad(session.page)
    set_pad(session.page, axes={LEFT_Y: -1.0}, buttons={LEFT_BUMPER: 1.0})
    session.run_for(4.0)
    set_pad(session.page, axes={LEFT_Y: 0.0})
    session.run_for(5.0)
    log = session.log()
    T = log["target"][:, :9].reshape(-1, 3, 3)
    np.testing.assert_allclose(T, T[:1].repeat(len(T), axis=0), atol=1e-9)
    R = log["frame"][:, :9].reshape(-1, 3, 3)
    turned = np.rad2deg(np.arccos(np.clip(
        (np.trace(R @ R[0].T, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    x = log["frame"][:, 9]
    print(f"pushed {x.max() - x[0]:.0f} mm along x; the tool turned "
          f"{turned.max():.2f}° at most, {turned[-1]:.2f}° at the end")
    assert x.max() - x[0] > 300.0
    assert turned[-1] < 0.15 * turned.max()


def test_a_second_page_holds_the_hand_until_one_is_left_and_pressed_again(
        browser_page):
    session = driving(browser_page, {LEFT_X: -0.6})
    other = browser_page.context.browser.new_page()
    other.goto(session.meshcat.web_url())
    session.run_for(0.5)
    assert session.status() == PAGES
    opened_at = session.time()
    session.run_for(0.5)
    other.close()
    session.run_for(0.3)
    assert session.status() == PAGES  # the dead-man button still held
    set_pad(session.page, buttons={LEFT_BUMPER: 0.0})
    session.run_for(0.2)
    set_pad(session.page, buttons={LEFT_BUMPER: 1.0})
    session.run_for(0.2)
    assert session.status() == MOVING
    log = session.log()
    held, _ = hand_motion(log, opened_at + 0.1, opened_at + 1.0)
    assert np.abs(held).max() < 0.05


def test_an_unplugged_pad_holds_the_hand(browser_page):
    session = driving(browser_page, {LEFT_Y: -1.0})
    unplug_pad_later(session.page, 0.2)
    session.run_for(0.6)
    assert session.status() == NO_PAD
    unplugged_at = session.time()
    session.run_for(0.5)
    held, _ = hand_motion(session.log(), unplugged_at, session.time())
    assert np.abs(held).max() < 0.05


@pytest.mark.realtime
def test_releasing_or_unplugging_the_pad_stops_the_hand_within_100_ms(
        browser_page):
    # Wall-clock: run on a quiet machine (CI runs the realtime tests alone).
    session = driving(browser_page, {LEFT_Y: -1.0})
    for _ in range(3):
        schedule_pad(session.page, 0.2, buttons={LEFT_BUMPER: 0.0})
        session.run_for(0.6)
        set_pad(session.page, buttons={LEFT_BUMPER: 1.0})
        session.run_for(0.4)
    # B, three times (each re-armed by releasing and pressing the dead-man
    # button).
    for _ in range(3):
        schedule_pad(session.page, 0.2, buttons={BUTTON_B: 1.0})
        session.run_for(0.6)
        set_pad(session.page, buttons={BUTTON_B: 0.0, LEFT_BUMPER: 0.0})
        session.run_for(0.1)
        set_pad(session.page, buttons={LEFT_BUMPER: 1.0})
        session.run_for(0.4)
    unplug_pad_later(session.page, 0.2)
    session.run_for(0.6)
    changes = pad_event_times(session.page)
    latencies = [session.stopped_after(t) for t in changes]
    received = [session.received_after(t) for t in changes]
    ours = [session.stopped_after(t) for t in received]
    print(f"from the page's change to a still hand (s): release "
          f"{np.round(latencies[:3], 3)}, B {np.round(latencies[3:6], 3)}, "
          f"unplug {np.round(latencies[6:], 3)}; from the server's receipt: "
          f"{np.round(ours, 3)}")
    assert len(latencies) == 7, latencies
    # As the page's stop buttons: from the server's receipt to a still hand
    # is the diagram's (a 10 ms poll, then one step), 100 ms at the 95th
    # percentile; from the page's change to the server is the browser's
    # (its next frame of software WebGL, on the same two cores).
    assert np.percentile(ours, 95) < 0.1 and max(ours) < 0.15, ours
    assert np.percentile(latencies, 95) < 0.3, latencies
