"""What the builders' adders provide: the ports AddRmrc wires, by role."""

import dataclasses

from pydrake.systems.framework import InputPort, OutputPort


@dataclasses.dataclass
class ArmPorts:
    """What an arm adder provides."""
    system: object  # ArmSimulator or Pa10Hardware
    vel: InputPort  # the joint velocity command
    th: OutputPort  # angles for pa10fk, the tasks and jinv
    display_th: OutputPort  # angles for pa10disp
    # The model's SceneGraph's query when the arm holds it (the dynamic arm
    # steps the model's plant, its contacts from that SceneGraph); else
    # None, and the SceneGraph joins the diagram posed from display_th.
    query_object: OutputPort | None = None


@dataclasses.dataclass
class JointTaskPorts:
    """What a joint-task adder provides: j_jacob's joint velocities, and
    the task's input for the arm's angles (None if it takes none)."""
    system: object
    vel: OutputPort
    th: InputPort | None


@dataclasses.dataclass
class TargetPorts:
    """What a target adder provides: frm_ctrl's target frame, and move's
    input for frm_ctrl's state (None for sliders, which do not advance);
    the input for the current hand frame of a target that starts (or holds)
    where the hand is (else None)."""
    system: object  # MoveCommand, PoseSliders, PressAndSlidePath, GamepadTarget
    frame: OutputPort
    state: InputPort | None
    cur_frm: InputPort | None = None
