"""Why the arm is held, in words: for the terminal running `pa10drake sim`
or `hw`, and a label in the Meshcat page."""

import sys

import numpy as np

from pa10drake.lcmtypes import lcmt_pa10_status
from pa10drake.pa10 import JOINT_NAMES, POSITION_LIMITS
from pa10drake.systems.gamepad_target import MOVING
from pa10drake.systems.limit_markers import (
    AT_LIMIT, DRIVER_OFF, DRIVER_REFUSING, DRIVER_STOPPING, DriverState,
    JointStates)

# The page's status button starts with this (its label is the words).
PAGE_PREFIX = "arm: "
# The driver's fault codes in words.
FAULT_WORDS = {
    getattr(lcmt_pa10_status, name): name.lower().replace("_", " ")
    for name in dir(lcmt_pa10_status)
    if name.startswith(("REJECTED_", "FAULT_")) and name != "FAULT_NONE"}


class ArmStatus:
    """Reads a built RMRC diagram's systems and says what holds the arm:
    a joint at its limit, the collision guard (which pair, how close), a
    target out of reach (by how much), the driver refusing or stopping
    (why), the gamepad holding. ``check(t)`` prints one line per change
    (a reason that starts or ends, not every step) and, with ``meshcat``,
    labels a button in the page with the current reasons."""

    def __init__(self, diagram, context, scenario, workspace, meshcat=None,
                 out=None):
        self._context = context
        self._out = out if out is not None else sys.stdout
        self._meshcat = meshcat
        self._workspace = workspace
        self._systems = {system.get_name(): system
                         for system in diagram.GetSystems()}
        limits = scenario.jinv.joint_limits
        self._held_margin = 0.0 if limits is None else np.deg2rad(
            limits.margin_deg)
        self._safety = (scenario.collision.safety_distance_mm
                        if scenario.collision is not None else None)
        # The target's reach matters when the hand follows it.
        self._target_name = next(
            (name for name in ("press_slide", "pose_slider", "gamepad",
                               "move") if name in self._systems), None) \
            if np.any(scenario.mixer.cartesian) else None
        self._shown = {}
        self._label = None

    def _port(self, system_name, port_name):
        system = self._systems[system_name]
        return system.GetOutputPort(port_name).Eval(
            system.GetMyContextFromRoot(self._context))

    def reasons(self) -> dict:
        """{key: words} of what holds the arm now; the key changes only
        when the reason does (not with a distance)."""
        reasons = {}
        arm_name = "vel_7dof" if "vel_7dof" in self._systems else "pa10vel"
        arm = self._systems[arm_name]
        arm_context = arm.GetMyContextFromRoot(self._context)
        th = arm.GetOutputPort("th").Eval(arm_context)
        vel = arm.GetInputPort("vel").Eval(arm_context)
        states = JointStates(th, vel, self._held_margin)
        for name, state, angle, limit in zip(JOINT_NAMES, states, th,
                                             POSITION_LIMITS):
            if state == AT_LIMIT:
                reasons[f"limit {name}"] = (
                    f"{name} held at its limit ({np.rad2deg(angle):+.1f}°, "
                    f"limit ±{np.rad2deg(limit):.0f}°)")
        if "guard" in self._systems:
            active = self._port("guard", "active")[0]
            if active != 0:
                guard = self._systems["guard"]
                pairs = guard.holding_pairs(guard.GetMyContextFromRoot(
                    self._context))
                verb = ("stopped the arm" if active < 0
                        else "holds the arm back")
                which = ", ".join(f"{a} and {b}" for a, b, _ in pairs) or \
                    "angles not finite"
                apart = "; ".join(f"{a} and {b} {d:.1f} mm apart"
                                  for a, b, d in pairs) or \
                    "the angles are not finite"
                reasons[f"guard {verb} {which}"] = (
                    f"the collision guard {verb}: {apart} (safety "
                    f"{self._safety:g} mm)")
        if self._target_name is not None:
            target = self._port(self._target_name, "frame")
            short = self._workspace.shortfall(target[9:])
            if short > 0:
                reasons["reach"] = (
                    f"target out of reach by {short:.0f} mm (the arm reaches "
                    f"{self._workspace.reach:.0f} mm from the shoulder, above "
                    f"z = {self._workspace.floor:.0f} mm)")
        if "gamepad" in self._systems:
            pad = self._systems["gamepad"]
            pad_context = pad.GetMyContextFromRoot(self._context)
            status = pad.status(pad_context)
            if status != MOVING:
                reasons[f"gamepad {status}"] = pad.StatusText(pad_context)
        if arm_name == "pa10vel":
            fresh, state, fault = self._port("pa10vel", "driver_state")
            driver = DriverState([fresh, state, fault])
            if driver == DRIVER_REFUSING:
                reasons[f"driver refusing {int(fault)}"] = (
                    f"the driver refuses commands: "
                    f"{FAULT_WORDS.get(int(fault), 'fault')}")
            elif driver == DRIVER_STOPPING:
                reasons["driver stopping"] = (
                    "the driver is stopping the arm (commands stale, or "
                    "it is exiting)")
            elif driver == DRIVER_OFF:
                reasons["driver off"] = "no session with the driver: the " \
                    "arm is stopped"
        return reasons

    def check(self, t):
        reasons = self.reasons()
        for key, words in reasons.items():
            if key not in self._shown:
                print(f"t = {t:.3f} s: {words}", file=self._out, flush=True)
        for key, words in self._shown.items():
            if key not in reasons:
                print(f"t = {t:.3f} s: over: {words}", file=self._out,
                      flush=True)
        # Each reason keeps the words it started with (its distance then).
        self._shown = {key: self._shown.get(key, words)
                       for key, words in reasons.items()}
        if self._meshcat is not None:
            self._label_page("; ".join(self._shown.values())
                             or "nothing holds it")

    def _label_page(self, words):
        label = PAGE_PREFIX + words
        if label == self._label:
            return
        if self._label is not None:
            self._meshcat.DeleteButton(self._label, strict=False)
        self._meshcat.AddButton(label)
        self._label = label
