"""Teaching from the page, the pad and the terminal: what a person presses
to record or drop a pose, said in the terminal and drawn in the page."""

import sys

import numpy as np

from pa10drake.display.taught_markers import (
    DeleteTaughtPose, DrawTaughtPath, DrawTaughtPose)
from pa10drake.teach.taught_scenario import PoseOfFrame, PoseWords
from pa10drake.teleop.gamepad_target import BUTTON_A, BUTTON_X, PRESSED

RECORD_BUTTON = "teach: record pose (pad A, Enter)"
DROP_BUTTON = "teach: drop last pose (pad X, undo)"
PAD_RECORD, PAD_DROP = BUTTON_A, BUTTON_X
# The page's line of the path is extended at most this often (s).
PATH_REDRAW_S = 0.25


def _short_words(number, frame) -> str:
    """The page's label of a taught pose (its control panel holds about 45
    characters)."""
    pose = PoseOfFrame(frame)
    xyz = " ".join(f"{v:.0f}" for v in pose.xyz_mm)
    rpy = " ".join(f"{v:.0f}" for v in pose.rpy_deg)
    return f"taught pose {number}: [{xyz}] mm, [{rpy}] deg"


class TeachControls:
    """The person's side of teaching during `pa10drake sim|hw --teach`:
    the page's record and drop buttons, the pad's A (record) and X (drop),
    and the terminal's Enter and ``undo`` (``commands()``, for the run's
    TerminalCommands) act on ``build``'s TeachRecorder; ``check(t)`` (the
    run's loop) takes the page's and the pad's presses, says each pose in
    the terminal and the page, and draws the poses and the path there."""

    def __init__(self, build, context, meshcat=None, out=None):
        self._recorder = build.teach
        self._context = self._recorder.GetMyContextFromRoot(context)
        self._meshcat = meshcat
        self._out = out if out is not None else sys.stdout
        self._clicks = {RECORD_BUTTON: 0, DROP_BUTTON: 0}
        self._pad = np.zeros(2, dtype=bool)
        self._label = None
        self._path_drawn = (0, -np.inf)  # poses drawn, when
        self._path_said = False
        if meshcat is not None:
            for name in self._clicks:
                meshcat.AddButton(name)

    def commands(self) -> dict:
        """The terminal's lines for TerminalCommands: Enter records a pose,
        ``undo`` drops the last."""
        return {"": ("records the hand's pose", self.record),
                "undo": ("drops the last pose recorded", self.drop)}

    def record(self, t):
        number, pose = self._recorder.RecordPose(self._context)
        print(f"t = {t:.3f} s: taught pose {number}: "
              f"{PoseWords(pose.frame)}", file=self._out, flush=True)
        if self._meshcat is not None:
            DrawTaughtPose(self._meshcat, number, pose.frame)
            self._set_label(_short_words(number, pose.frame))

    def drop(self, t):
        dropped = self._recorder.DropLastPose(self._context)
        if dropped is None:
            print(f"t = {t:.3f} s: no taught pose to drop", file=self._out,
                  flush=True)
            return
        number, _ = dropped
        print(f"t = {t:.3f} s: dropped taught pose {number}",
              file=self._out, flush=True)
        if self._meshcat is not None:
            DeleteTaughtPose(self._meshcat, number)
            self._set_label(f"dropped taught pose {number}")
            # The path lost the pose too: drawn anew.
            path = self._recorder.record(self._context).path
            self._path_drawn = (DrawTaughtPath(
                self._meshcat, [pose.frame for pose in path]), t)

    def _set_label(self, label):
        if self._label is not None:
            self._meshcat.DeleteButton(self._label, strict=False)
        self._meshcat.AddButton(label)
        self._label = label

    def check(self, t):
        """Takes the page's and the pad's presses since the last check; says
        when the path starts; extends the page's line of the path."""
        if self._meshcat is not None:
            for name, action in ((RECORD_BUTTON, self.record),
                                 (DROP_BUTTON, self.drop)):
                clicks = self._meshcat.GetButtonClicks(name)
                for _ in range(clicks - self._clicks[name]):
                    action(t)
                self._clicks[name] = clicks
            self._check_pad(t)
        self._say_path(t)

    def _check_pad(self, t):
        gamepad = self._meshcat.GetGamepad()
        values = list(gamepad.button_values) if gamepad.index is not None \
            else []
        held = np.array([len(values) > b and values[b] > PRESSED
                         for b in (PAD_RECORD, PAD_DROP)])
        pressed = held & ~self._pad
        self._pad = held
        if pressed[0]:
            self.record(t)
        if pressed[1]:
            self.drop(t)

    def _say_path(self, t):
        if not self._recorder.records_path():
            return
        path = self._recorder.record(self._context).path
        if path and not self._path_said:
            print(f"t = {t:.3f} s: the hand moves; recording its path",
                  file=self._out, flush=True)
            self._path_said = True
        drawn, when = self._path_drawn
        if self._meshcat is not None and len(path) > drawn and \
                t - when >= PATH_REDRAW_S:
            self._path_drawn = (DrawTaughtPath(
                self._meshcat, [pose.frame for pose in path], drawn), t)

    def Finish(self):
        """Ends the path (TeachRecorder.Finish), draws it whole and returns
        the record."""
        record = self._recorder.Finish(self._context)
        if self._meshcat is not None:
            DrawTaughtPath(self._meshcat, [pose.frame for pose in record.path],
                           self._path_drawn[0])
        return record
