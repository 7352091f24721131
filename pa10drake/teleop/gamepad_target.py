"""gamepad: the target hand frame from a gamepad in the Meshcat page."""

import numpy as np

from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from pa10drake.frames import frame_from_rotation_position, validate_frame

# The browser's standard gamepad layout (the W3C Gamepad "standard"
# mapping: an Xbox or PlayStation pad).
LEFT_X, LEFT_Y, RIGHT_X, RIGHT_Y = range(4)
BUTTON_A, BUTTON_B, BUTTON_X, BUTTON_Y = range(4)
LEFT_BUMPER, RIGHT_BUMPER, LEFT_TRIGGER, RIGHT_TRIGGER = range(4, 8)
BACK, START = 8, 9
DPAD_UP, DPAD_DOWN, DPAD_LEFT, DPAD_RIGHT = range(12, 16)
NUM_AXES, NUM_BUTTONS = 4, 17
PRESSED = 0.5  # a button's value from which it counts as held
# A hand whose frame changes by less than AT_REST between polls (mm, and
# rotation entries) for REST_S (s) has come to rest: long enough that a
# real arm's measurements, which can arrive late, show its coasting.
AT_REST = 0.01
REST_S = 0.2

# What the pad is doing (the ``status`` output), in words for the page and
# the terminal.
NO_PAD, NO_PAGE, RELEASED, STOPPED, UNCHANGED, MOVING, PAGES = range(7)
STATUS_WORDS = {
    NO_PAD: "gamepad: none seen (press a button on the pad in the page)",
    NO_PAGE: "gamepad: no page open; holding",
    RELEASED: "gamepad: dead-man button released; holding",
    STOPPED: "gamepad: stop pressed; holding until the dead-man button is "
             "released and pressed again",
    UNCHANGED: "gamepad: no change from the page for {s:g} s; holding "
               "until the dead-man button is released and pressed again",
    MOVING: "gamepad: driving the hand ({frame} frame)",
    PAGES: "gamepad: more than one page open (which pad would drive is not "
           "known); holding until only one is open and the dead-man button "
           "is pressed again",
}
# The same, short enough for a label in the page's control panel.
STATUS_LABELS = {
    NO_PAD: "pad: none (press a button)",
    NO_PAGE: "pad: no page",
    RELEASED: "pad: dead-man released",
    STOPPED: "pad: stopped (press LB again)",
    UNCHANGED: "pad: no change (press LB again)",
    MOVING: "pad: driving",
    PAGES: "pad: 2+ pages (close one)",
}
FRAMES = ("world", "tool")

# The discrete state: [status, tool frame (0/1), frame button held (0/1),
# the latched status (STOPPED, UNCHANGED or 0), time of the last change,
# capturing (0/1: stopped, the target follows the hand until it comes to
# rest), the time the hand was last seen moving, turned (0/1: the pad was
# turning the hand when it stopped), the twist (6: mm/s, rad/s, in the
# control frame), the hold frame (12: the pose held, its rotation the
# orientation last commanded), the hand at the last poll while capturing
# (12), the last reading (NUM_AXES + NUM_BUTTONS)].
(_STATUS, _TOOL, _FRAME_HELD, _LATCHED, _CHANGED, _CAPTURING, _MOVED,
 _TURNED) = range(8)
_TWIST = slice(8, 14)
_HOLD = slice(14, 26)
_LAST = slice(26, 38)
_READING = slice(38, 38 + NUM_AXES + NUM_BUTTONS)


def RadialDeadzone(x, y, deadzone):
    """A stick's (x, y) with a radial deadzone: zero within ``deadzone`` of
    the centre, then rising from 0 to 1 along the same direction, so small
    motions stay fine and diagonals are not distorted."""
    radius = np.hypot(x, y)
    if radius <= deadzone:
        return 0.0, 0.0
    scale = min(1.0, (radius - deadzone) / (1.0 - deadzone)) / radius
    return x * scale, y * scale


def PadTwist(axes, buttons, deadzone=0.1) -> np.ndarray:
    """The pad's twist, each entry in [-1, 1]: [x y z roll pitch yaw].

    Left stick up/down: +x/-x, left/right: +y/-y; right trigger +z, left
    trigger -z; right stick left/right: +yaw/-yaw (about z), up/down:
    +pitch/-pitch (about y); D-pad right/left: +roll/-roll (about x). Both
    sticks have a radial deadzone."""
    lx, ly = RadialDeadzone(axes[LEFT_X], axes[LEFT_Y], deadzone)
    rx, ry = RadialDeadzone(axes[RIGHT_X], axes[RIGHT_Y], deadzone)
    # The browser's stick axes are +1 to the right and +1 down.
    return np.array([
        -ly, -lx, buttons[RIGHT_TRIGGER] - buttons[LEFT_TRIGGER],
        float(buttons[DPAD_RIGHT] > PRESSED) -
        float(buttons[DPAD_LEFT] > PRESSED),
        -ry, -rx])


def _reading(gamepad):
    """The pad's first axes and buttons as one vector (missing ones 0), or
    None without a pad (the page sends an empty one when it is unplugged)."""
    if gamepad.index is None or not (gamepad.axes or gamepad.button_values):
        return None
    reading = np.zeros(NUM_AXES + NUM_BUTTONS)
    axes = np.asarray(gamepad.axes, dtype=float)[:NUM_AXES]
    buttons = np.asarray(gamepad.button_values, dtype=float)[:NUM_BUTTONS]
    reading[:axes.size] = axes
    reading[NUM_AXES:NUM_AXES + buttons.size] = buttons
    return np.nan_to_num(np.clip(reading, -1.0, 1.0))


def _rotation(rotation_vector):
    """exp of a rotation vector (rad), Rodrigues."""
    angle = np.linalg.norm(rotation_vector)
    if angle < 1e-12:
        return np.eye(3)
    k = rotation_vector / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


class GamepadTarget(LeafSystem):
    """The hand driven by a gamepad in the Meshcat page, as frm_ctrl's
    target.

    .. pydrake_system::

        name: gamepad
        input_ports:
        - cur_frm
        output_ports:
        - frame
        - status

    Every ``poll_period`` it reads ``meshcat.GetGamepad()``: the sticks,
    triggers and D-pad give a twist (PadTwist), scaled to
    ``max_speed_mm_s`` and ``max_angular_speed`` (rad/s), in the world frame
    or the tool's (the BACK button switches). ``frame`` (12, world, mm) is
    the hand's current frame ``cur_frm`` moved by that twist times
    ``lookahead`` (s; frm_ctrl's k_pv), so frm_ctrl commands the twist
    itself; its orientation is the one last commanded (the hand's while
    the pad turns it, else the one held), so a hand that drifts in turn
    while it travels (near the edge of the workspace) is turned back. When
    the pad stops driving, ``frame`` follows the hand until it comes to
    rest (it moves less than AT_REST between polls for REST_S), then holds
    that pose: nothing pulls a coasting arm back. At first it holds the
    hand where it is when the simulation is initialized (``cur_frm`` then:
    on the real arm, the driver's measured pose), or ``frame`` without
    ``cur_frm``: the arm moves only when someone drives it.

    The hand moves only while the dead-man button (``deadman_button``, the
    left bumper; ``deadman=False``: no such rule) is held. It holds still
    with no pad, with no page open, after the stop button (B) until the
    dead-man button is pressed again, and when the page has sent no change
    for ``max_unchanged_s``: Meshcat's page sends the pad only when a value
    changes, so a page that stopped (closed, hidden, frozen) looks like a
    steady hand; after that time one unchanged reading drives no further
    until the dead-man button is pressed again. With more than one page
    open it holds too, until one page is left and the dead-man button is
    pressed again: each page reports its own pad and Meshcat keeps
    whichever came last, so which person would drive is not known.
    ``status`` is one of NO_PAD, NO_PAGE, RELEASED, STOPPED, UNCHANGED,
    MOVING, PAGES (StatusText in words).
    """

    def __init__(self, meshcat, frame, *, max_speed_mm_s=200.0,
                 max_angular_speed=1.0, lookahead=1.0, deadzone=0.1,
                 deadman=True, deadman_button=LEFT_BUMPER,
                 stop_button=BUTTON_B, frame_button=BACK,
                 control_frame="world", max_unchanged_s=3.0,
                 poll_period=0.01):
        super().__init__()
        self.set_name("gamepad")
        frame = validate_frame(frame, "gamepad frame")
        for name, value in (("max_speed_mm_s", max_speed_mm_s),
                            ("max_angular_speed", max_angular_speed),
                            ("lookahead", lookahead),
                            ("max_unchanged_s", max_unchanged_s),
                            ("poll_period", poll_period)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"gamepad: {name} must be > 0, got {value}")
        if not (np.isfinite(deadzone) and 0 <= deadzone < 1):
            raise ValueError(f"gamepad: deadzone must be in [0, 1), got "
                             f"{deadzone}")
        for name, button in (("deadman_button", deadman_button),
                             ("stop_button", stop_button),
                             ("frame_button", frame_button)):
            if button not in range(NUM_BUTTONS):
                raise ValueError(f"gamepad: {name} must be a button 0..."
                                 f"{NUM_BUTTONS - 1}, got {button!r}")
        if control_frame not in FRAMES:
            raise ValueError(f"gamepad: frame must be 'world' or 'tool', got "
                             f"{control_frame!r}")
        self._meshcat = meshcat
        self._scale = np.r_[np.full(3, max_speed_mm_s),
                            np.full(3, max_angular_speed)]
        self._lookahead = float(lookahead)
        self._deadzone = float(deadzone)
        self._deadman = bool(deadman)
        self._buttons = (deadman_button, stop_button, frame_button)
        self._max_unchanged = float(max_unchanged_s)
        initial = np.zeros(_READING.stop)
        initial[_STATUS] = NO_PAD
        initial[_TOOL] = FRAMES.index(control_frame)
        initial[_HOLD] = frame
        self._state_index = self.DeclareDiscreteState(BasicVector(initial))
        self.DeclarePeriodicDiscreteUpdateEvent(poll_period, 0.0, self._poll)
        self.DeclareInitializationDiscreteUpdateEvent(self._hold_start)
        self._cur_frm = self.DeclareVectorInputPort("cur_frm", 12)
        self.DeclareVectorOutputPort(
            "frame", 12, self._calc_frame,
            prerequisites_of_calc={self.xd_ticket(),
                                   self._cur_frm.ticket()})
        self.DeclareVectorOutputPort(
            "status", 1, self._calc_status,
            prerequisites_of_calc={self.xd_ticket()})

    def status(self, context) -> int:
        return int(self._state(context)[_STATUS])

    def StatusText(self, context) -> str:
        """The pad's status in words."""
        state = self._state(context)
        return STATUS_WORDS[int(state[_STATUS])].format(
            s=self._max_unchanged, frame=FRAMES[int(state[_TOOL])])

    def _state(self, context):
        return context.get_discrete_state(self._state_index).get_value()

    def _hold_start(self, context, discrete_state):
        if not self._cur_frm.HasValue(context):
            return EventStatus.DidNothing()
        discrete_state.get_mutable_value(self._state_index)[_HOLD] = \
            self._cur_frm.Eval(context)
        return EventStatus.Succeeded()

    def _poll(self, context, discrete_state):
        old = self._state(context)
        new = old.copy()
        reading = _reading(self._meshcat.GetGamepad())
        deadman, stop, frame_button = self._buttons
        t = context.get_time()
        if reading is None:
            status = NO_PAD
        else:
            axes, buttons = reading[:NUM_AXES], reading[NUM_AXES:]
            if np.any(reading != old[_READING]) or old[_STATUS] == NO_PAD:
                new[_CHANGED] = t
            new[_READING] = reading
            held = buttons[deadman] > PRESSED or not self._deadman
            frame_held = buttons[frame_button] > PRESSED
            if frame_held and not old[_FRAME_HELD]:
                new[_TOOL] = 1.0 - old[_TOOL]
            new[_FRAME_HELD] = frame_held
            twist = PadTwist(axes, buttons, self._deadzone)
            if buttons[stop] > PRESSED:
                new[_LATCHED] = STOPPED
            elif not held or not (self._deadman or np.any(twist)):
                # Released (without the dead-man rule: sticks centred):
                # the next press moves again (with one page open).
                new[_LATCHED] = 0.0
            elif t - new[_CHANGED] > self._max_unchanged and np.any(twist):
                new[_LATCHED] = new[_LATCHED] or UNCHANGED
            pages = self._meshcat.GetNumActiveConnections()
            if pages > 1:
                # Each page sends its own pad; Meshcat keeps the latest.
                new[_LATCHED] = PAGES
            if pages == 0:
                status = NO_PAGE
            elif new[_LATCHED]:
                status = int(new[_LATCHED])
            elif not held:
                status = RELEASED
            else:
                status = MOVING
            new[_TWIST] = twist * self._scale
        new[_STATUS] = status
        new[_CAPTURING] = 0.0
        if status == MOVING and (np.any(new[_TWIST][3:])
                                 or np.any(old[_TWIST][3:])):
            # Turning: the orientation held from here on is the hand's.
            new[_HOLD][:9] = self._cur_frm.Eval(context)[:9]
        if status != MOVING:
            new[_TWIST] = 0.0
            # A stopped hand still coasts (the step under way, a real arm's
            # lag): the target is the hand itself until it comes to rest,
            # then where it rests; its orientation the one last commanded
            # (the hand's, if the pad was turning it).
            if old[_STATUS] == MOVING or old[_CAPTURING]:
                cur = self._cur_frm.Eval(context)
                if old[_STATUS] == MOVING:
                    new[_MOVED] = t
                    new[_TURNED] = float(np.any(old[_TWIST][3:]))
                elif np.abs(cur - old[_LAST]).max() > AT_REST:
                    new[_MOVED] = t
                new[_CAPTURING] = t - new[_MOVED] < REST_S
                new[_LAST] = cur
                new[_HOLD] = self._held(cur, new)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(
            new)
        return EventStatus.Succeeded()

    @staticmethod
    def _held(cur, state):
        """The hand ``cur`` with the orientation last commanded."""
        return cur if state[_TURNED] else np.r_[state[_HOLD][:9], cur[9:]]

    def _calc_frame(self, context, output):
        state = self._state(context)
        if state[_STATUS] != MOVING:
            output.SetFromVector(
                self._held(self._cur_frm.Eval(context), state)
                if state[_CAPTURING] else state[_HOLD])
            return
        cur = self._cur_frm.Eval(context)
        twist = state[_TWIST] * self._lookahead
        # Turning, from the hand's orientation; else the one held.
        R = (cur if np.any(twist[3:]) else state[_HOLD])[:9].reshape(3, 3)
        if state[_TOOL]:
            twist = np.r_[R @ twist[:3], R @ twist[3:]]
        output.SetFromVector(frame_from_rotation_position(
            _rotation(twist[3:]) @ R, cur[9:] + twist[:3]))

    def _calc_status(self, context, output):
        output.SetAtIndex(0, self._state(context)[_STATUS])
