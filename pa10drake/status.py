"""Why the arm is held, in words: for the terminal running `pa10drake sim`
or `hw`, and a label in the Meshcat page."""

import sys

import numpy as np

from pa10drake.lcmtypes import lcmt_pa10_status
from pa10drake.rmrc.move_command import MoveCommand
from pa10drake.teach.path_target import PathTarget
from pa10drake.pa10 import JOINT_NAMES, POSITION_LIMITS
from pa10drake.guard.collision_guard import (
    HOLDS, MODE_WORDS, PASSES, RECOVERS, PairWords)
from pa10drake.teleop.gamepad_target import (
    MOVING, STATUS_LABELS, GamepadTarget)
from pa10drake.display.limit_markers import (
    AT_LIMIT, DRIVER_OFF, DRIVER_REFUSING, DRIVER_STOPPING, DriverState,
    JointStates)

# The page's status button starts with this (its label is the words).
PAGE_PREFIX = "arm: "
# The page's short words for the guard's modes (any other: stopped).
GUARD_LABELS = {HOLDS: "holds", RECOVERS: "pushes out"}
# The driver's fault codes in words.
FAULT_WORDS = {
    getattr(lcmt_pa10_status, name): name.lower().replace("_", " ")
    for name in dir(lcmt_pa10_status)
    if name.startswith(("REJECTED_", "FAULT_")) and name != "FAULT_NONE"}


class ArmStatus:
    """Reads a built RMRC diagram (BuildRmrcDiagram's: its exported ports
    and its systems' services) and says what holds the arm:
    a joint at its limit, the collision guard (which pair, how close), a
    target out of reach (by how much), the driver refusing or stopping
    (why), the gamepad holding. ``check(t)`` prints one line per change
    (a reason that starts or ends, not every step) and, with ``meshcat``,
    shows each current reason as a button in the page, labelled with it."""

    def __init__(self, build, context, scenario, workspace, meshcat=None,
                 out=None):
        self._diagram = build.diagram
        self._systems = build.systems
        self._context = context
        self._diagram_context = build.diagram.GetMyContextFromRoot(context)
        self._out = out if out is not None else sys.stdout
        self._meshcat = meshcat
        self._workspace = workspace
        limits = scenario.jinv.joint_limits
        self._held_margin = 0.0 if limits is None else np.deg2rad(
            limits.margin_deg)
        self._safety = (scenario.collision.safety_distance_mm
                        if scenario.collision is not None else None)
        # The target's reach matters when the hand follows it.
        self._follows_target = bool(np.any(scenario.mixer.cartesian))
        self._hardware = self._diagram.HasOutputPort("driver_state")
        self._shown = {}
        self._labels = []

    def _port(self, name):
        """The diagram's exported output ``name`` now."""
        return self._diagram.GetOutputPort(name).Eval(self._diagram_context)

    def reasons(self) -> dict:
        """{(kind, detail): (words, label)} of what holds the arm now: the
        words for the terminal, a short label for the page. The key changes
        only when the reason does (not with a distance); a kind holds one
        reason at a time (a joint's limit, the guard, the reach, the pad,
        the driver)."""
        reasons = {}
        th = self._port("th")
        vel = self._port("vel")
        states = JointStates(th, vel, self._held_margin)
        for name, state, angle, limit in zip(JOINT_NAMES, states, th,
                                             POSITION_LIMITS):
            if state == AT_LIMIT:
                reasons[(f"limit {name}", "")] = (
                    f"{name} held at its limit ({np.rad2deg(angle):+.1f}°, "
                    f"limit ±{np.rad2deg(limit):.0f}°)",
                    f"{name} at its limit")
        guard = self._systems.guard
        if guard is not None:
            guard_context = guard.GetMyContextFromRoot(self._context)
            mode = guard.mode(guard_context)
            if mode != PASSES:
                pairs = guard.holding_pairs(guard_context)
                which = ", ".join(f"{a} and {b}" for a, b, _ in pairs)
                apart = "; ".join(PairWords(*pair) for pair in pairs)
                first = (f"{pairs[0][0]}–{pairs[0][1].split('/')[-1]}"
                         if pairs else "")
                heading = self._heading()
                reasons[("guard", f"{mode} {which} {heading}")] = (
                    f"the collision guard {MODE_WORDS[mode]}"
                    + (f": {apart}" if apart else "")
                    + f" (safety {self._safety:g} mm)"
                    + (f", on the way to {heading}" if heading else ""),
                    f"guard {GUARD_LABELS.get(mode, 'stopped')}"
                    + (f": {first}" if first else ""))
        if self._follows_target:
            target = self._port("target")
            short = self._workspace.shortfall(target[9:])
            if short > 0:
                reasons[("reach", "")] = (
                    f"target out of reach by {short:.1f} mm (the arm reaches "
                    f"{self._workspace.reach:.0f} mm from the shoulder, above "
                    f"z = {self._workspace.floor:.0f} mm)",
                    "target out of reach")
        pad = self._systems.move
        if isinstance(pad, GamepadTarget):
            pad_context = pad.GetMyContextFromRoot(self._context)
            status = pad.status(pad_context)
            if status != MOVING:
                reasons[("gamepad", status)] = (pad.StatusText(pad_context),
                                                STATUS_LABELS[status])
        if self._hardware:
            fresh, state, fault = self._port("driver_state")
            driver = DriverState([fresh, state, fault])
            if driver == DRIVER_REFUSING and \
                    int(state) == lcmt_pa10_status.FAULT:
                reasons[("driver", "fault")] = (
                    "the driver faulted (FAULT latches: zero velocity "
                    "until the driver restarts): "
                    + (self._driver_message() or "no reason given"),
                    "driver FAULT")
            elif driver == DRIVER_REFUSING:
                reason = FAULT_WORDS.get(int(fault), "fault")
                reasons[("driver", f"refusing {int(fault)}")] = (
                    f"the driver refuses commands: {reason}",
                    f"driver: {reason}")
            elif driver == DRIVER_STOPPING:
                reasons[("driver", "stopping")] = (
                    "the driver is stopping the arm (commands stale, or "
                    "it is exiting)", "driver stopping")
            elif driver == DRIVER_OFF:
                reasons[("driver", "off")] = (
                    "no session with the driver: the arm is stopped",
                    "driver: no session")
        return reasons

    def _heading(self) -> str:
        """The waypoint ("waypoint 2/3 [x y z] mm") or path pose the target
        is heading for, or ""."""
        move = self._systems.move
        move_context = move.GetMyContextFromRoot(self._context)
        if isinstance(move, PathTarget):
            return move.ProgressText(move_context)
        if not isinstance(move, MoveCommand) or not self._follows_target:
            return ""
        index = move.waypoint_index(move_context)
        if index < 0:
            return ""
        waypoints = move.waypoints(move_context)
        xyz = " ".join(f"{v:.0f}" for v in waypoints[index][9:])
        return f"waypoint {index + 1}/{len(waypoints)} [{xyz}] mm"

    def _driver_message(self) -> str:
        """The words of the driver's latest status (its ``message``: why
        it faulted)."""
        arm = self._systems.arm
        return arm.driver_message(arm.GetMyContextFromRoot(self._context))

    def check(self, t):
        reasons = self.reasons()
        for key, (words, _) in reasons.items():
            if key not in self._shown:
                print(f"t = {t:.3f} s: {words}", file=self._out, flush=True)
        kinds = {kind for kind, _ in reasons}
        for (kind, detail), (words, _) in self._shown.items():
            # A reason replaced by another of its kind needs no "over".
            if (kind, detail) not in reasons and kind not in kinds:
                print(f"t = {t:.3f} s: over: {words}", file=self._out,
                      flush=True)
        # Each reason keeps the words it started with (its distance then).
        self._shown = {key: self._shown.get(key, reason)
                       for key, reason in reasons.items()}
        if self._meshcat is not None:
            self._label_page([label for _, label in self._shown.values()]
                             or ["nothing holds it"])

    def _label_page(self, labels):
        """One button per reason, its label the reason (Meshcat's control
        panel holds about 40 characters)."""
        labels = [PAGE_PREFIX + label for label in labels]
        if labels == self._labels:
            return
        for label in self._labels:
            self._meshcat.DeleteButton(label, strict=False)
        for label in labels:
            self._meshcat.AddButton(label)
        self._labels = labels
