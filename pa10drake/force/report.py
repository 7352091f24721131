"""The force loop in the terminal running `pa10drake sim|hw`: its changes
as they happen (ForceEvents), `reset` typed there (ResetCommand), the
back-off at the end of press and slide (Retract), and its lines in the
run's summary (PrintForceSummary)."""

import sys

import numpy as np

from pa10drake.force.add_force_loop import ForceAxes
from pa10drake.force.admittance_controller import ENDED, RETRACTED
from pa10drake.force.wrench_conditioner import NOT_FINITE, OK, STALE, TARING
from pa10drake.scenario import PressAndSlide


class ForceEvents:
    """Prints, as they happen, the wrist sensor's changes of status (the
    force loop holding for a stale or non-finite reading) and a protective
    stop, one line per change."""

    def __init__(self, build, context, scenario):
        force = build.systems.force
        self._conditioner = force.conditioner
        self._stop = force.stop
        self._conditioner_context = self._conditioner.GetMyContextFromRoot(
            context)
        self._stop_context = self._stop.GetMyContextFromRoot(context)
        self._task = None
        if isinstance(scenario.force_task, PressAndSlide):
            self._task = force.controller
            self._task_context = self._task.GetMyContextFromRoot(context)
        self._status = None
        self._stopped = ""
        self._phase = None

    def check(self, t):
        status = int(self._conditioner.GetOutputPort("status").Eval(
            self._conditioner_context)[0])
        if status != self._status:
            words = {
                OK: "ok; the force loop runs",
                TARING: "taring (keep the arm at rest); the force loop "
                        "waits",
                STALE: "reading stale (none within the timeout); the force "
                       "loop holds (zero)",
                NOT_FINITE: "reading not finite; the force loop holds "
                            "(zero)"}[status]
            print(f"t = {t:.3f} s: force sensor {words}", flush=True)
            self._status = status
        if self._task is not None:
            phase = self._task.phase(self._task_context)
            if phase != self._phase:
                print(f"t = {t:.3f} s: press and slide: "
                      f"{self._task.PhaseText(self._task_context)}",
                      flush=True)
                self._phase = phase
        reason = self._stop.reason(self._stop_context)
        if reason != self._stopped:
            print(f"pa10drake: {reason}; the arm is stopped until reset"
                  if reason else f"t = {t:.3f} s: protective stop reset",
                  file=sys.stderr, flush=True)
            self._stopped = reason


def ResetCommand(build, context) -> dict:
    """The terminal's ``reset``: resets a protective stop, as the page's
    button does (for pa10drake.terminal.TerminalCommands)."""
    stop = build.systems.force.stop
    stop_context = stop.GetMyContextFromRoot(context)

    def reset(t):
        if stop.reason(stop_context):
            stop.reset(stop_context)
            print(f"t = {t:.3f} s: protective stop reset from the terminal",
                  flush=True)
        else:
            print(f"t = {t:.3f} s: reset: no protective stop to reset",
                  flush=True)

    return {"reset": ("resets a protective stop", reset)}


def Retract(simulator, build, context, scenario, events):
    """Ends press and slide: the tool backs off retract_mm along the
    pressing axis before the run ends (so the arm is not left pressing)."""
    task = scenario.force_task
    controller = build.systems.force.controller
    controller_context = controller.GetMyContextFromRoot(context)
    controller.retract(controller_context)
    start = t = context.get_time()
    # The back-off at the approach speed, and a second for the arm to lag.
    limit = start + task.retract_mm / task.approach_speed_mm_s + 1.0
    for checker in events:
        checker.check(t)
    while controller.phase(controller_context) not in (RETRACTED, ENDED) \
            and t < limit:
        t += 0.01
        simulator.AdvanceTo(t)
        for checker in events:
            checker.check(t)
    if controller.phase(controller_context) not in (RETRACTED, ENDED):
        print(f"press and slide: not backed off {task.retract_mm:g} mm "
              f"within {limit - start:.1f} s", file=sys.stderr, flush=True)


def PrintForceSummary(arrays, scenario):
    """The wrist sensor's run in a few lines: readings held back, the
    protective stop, and with a force task the force error in contact."""
    status = arrays["force_status"]
    print(f"force sensor: {np.count_nonzero(status == STALE)} steps stale, "
          f"{np.count_nonzero(status == NOT_FINITE)} not finite, "
          f"{np.count_nonzero(status == TARING)} taring (the force loop "
          f"holds in all of them); largest external force "
          f"{np.linalg.norm(arrays['wrench'][:, :3], axis=1).max():.1f} N")
    stopped = arrays["stopped"]
    if np.any(stopped > 0):
        print(f"protective stop from t = "
              f"{arrays['t'][np.argmax(stopped > 0)]:.3f} s")
    if "force" not in arrays:
        return
    axes = ForceAxes(scenario.force_task) > 0
    error = (arrays["force"] - arrays["wrench_ref"])[:, axes]
    reference = arrays["wrench_ref"][:, axes]
    # In contact: the reference is met within half of it, from the first
    # time on (hand guiding: the push is the contact).
    magnitude = np.abs(reference).max(axis=1)
    touching = np.abs(arrays["force"][:, axes]).max(axis=1) > 0.5 * \
        np.maximum(magnitude, 1.0)
    if not np.any(touching):
        print("force task: no contact")
        return
    # Up to the run's duration: press and slide's back-off comes after it.
    t = arrays["t"]
    first = np.argmax(touching)
    last = max(first + 1, np.searchsorted(t, scenario.duration, "right"))
    window = error[first:last]
    end = t[last - 1]
    print(f"force task: contact at t = {t[first]:.3f} s; force "
          f"error while in contact (measured − reference on the force "
          f"axes): RMS {np.sqrt(np.mean(window ** 2)):.2f}, largest "
          f"{np.abs(window).max():.2f} (N, N·m); the last second RMS "
          f"{np.sqrt(np.mean(error[(t > end - 1) & (t <= end)] ** 2)):.2f}")
