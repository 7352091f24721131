"""The log contract: every signal the diagram exports by name and `--log`
records, declared once, by the capability that adds it.

MakeRmrcDiagram exports each signal present in its scenario as an output
port of that name (and, with ``log=True``, records it in a vector logger
``log_<name>``); ``pa10drake sim|hw --log F.npz`` writes each as an array
of that name, beside ``t``; the ``--log`` help and docs/command.md list the
same names (tests/test_log_contract.py holds them equal). No pydrake here:
the command's ``--help`` reads it.
"""

import dataclasses
from collections.abc import Callable

# The capabilities, in the order the help and the npz list them, and what
# makes each present in a diagram (the systems AddRmrc returned).
CAPABILITIES = {
    "rmrc": lambda systems: True,
    "collision guard": lambda systems: systems.guard is not None,
    "wrist sensor": lambda systems: systems.force is not None,
    "force task": lambda systems: (systems.force is not None
                                   and systems.force.controller is not None),
}


@dataclasses.dataclass(frozen=True)
class LoggedSignal:
    """``name``'s values per sample: ``columns`` numbers (1: the npz holds
    an array of N, else N×columns), what they are, the capability that adds
    the signal, and the port it is, from AddRmrc's systems."""
    name: str
    columns: int
    meaning: str
    capability: str
    port: Callable


SIGNALS = (
    LoggedSignal("th", 7, "joint angles (rad)", "rmrc",
                 lambda s: s.arm_ports.display_th),
    LoggedSignal("vel", 7, "the joint velocities the arm is sent (rad/s)",
                 "rmrc", lambda s: s.command()),
    LoggedSignal("frame", 12, "the tool frame in the world (mm)", "rmrc",
                 lambda s: s.coord_trans.GetOutputPort("out")),
    LoggedSignal("target", 12, "the target frame (mm)", "rmrc",
                 lambda s: s.move.GetOutputPort("frame")),
    LoggedSignal("state", 1, "frm_ctrl's state", "rmrc",
                 lambda s: s.frm_ctrl.GetOutputPort("state")),
    LoggedSignal("diagnostics", 13, "jinv's diagnostics", "rmrc",
                 lambda s: s.jinv.GetOutputPort("diagnostics")),
    LoggedSignal("min_distance", 1, "the smallest distance of a checked "
                 "pair (mm)", "collision guard",
                 lambda s: s.guard.GetOutputPort("min_distance")),
    LoggedSignal("active_constraints", 1, "the guard's active constraints",
                 "collision guard", lambda s: s.guard.GetOutputPort("active")),
    LoggedSignal("guard_state", 7, "the guard's mode and the pairs it "
                 "holds", "collision guard",
                 lambda s: s.guard.GetOutputPort("state")),
    LoggedSignal("wrench_raw", 6, "the sensor's reading (sensor frame)",
                 "wrist sensor",
                 lambda s: s.force.sensor.GetOutputPort("wrench")),
    LoggedSignal("wrench", 6, "the conditioned wrench (sensor frame)",
                 "wrist sensor",
                 lambda s: s.force.conditioner.GetOutputPort("wrench")),
    LoggedSignal("force_status", 1, "the conditioning's status",
                 "wrist sensor",
                 lambda s: s.force.conditioner.GetOutputPort("status")),
    LoggedSignal("stopped", 1, "force_stop's latch (1: stopped)",
                 "wrist sensor",
                 lambda s: s.force.stop.GetOutputPort("stopped")),
    LoggedSignal("force", 6, "the measured wrench in the task's control "
                 "frame at the tool point", "force task",
                 lambda s: s.force.controller.GetOutputPort("wrench")),
    LoggedSignal("wrench_ref", 6, "the task's reference wrench, the same "
                 "frame", "force task",
                 lambda s: s.force.controller.GetOutputPort("wrench_ref")),
    LoggedSignal("force_vel", 6, "the force loop's hand velocity (world, "
                 "mm/s and rad/s)", "force task",
                 lambda s: s.force.controller.GetOutputPort("vel")),
)

NAMES = tuple(signal.name for signal in SIGNALS)
# Arrays the npz holds besides the signals: the sample times, and with the
# guard the names of the pairs guard_state's indices refer to.
EXTRA_ARRAYS = ("t", "guard_pairs")


def PresentSignals(systems) -> list[LoggedSignal]:
    """The signals of the capabilities ``systems`` (AddRmrc's) has."""
    return [signal for signal in SIGNALS
            if CAPABILITIES[signal.capability](systems)]


def LogHelp() -> str:
    """The ``--log`` help: the arrays, by capability."""
    groups = {name: [s.name for s in SIGNALS if s.capability == name]
              for name in CAPABILITIES}
    return ("write the arrays t, " + ", ".join(groups["rmrc"])
            + "; with the collision guard " + ", ".join(
                groups["collision guard"])
            + " (and guard_pairs, the names of its pairs); with the wrist "
            "sensor also " + ", ".join(groups["wrist sensor"])
            + ", and with a force task " + ", ".join(groups["force task"]))
