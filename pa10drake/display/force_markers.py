"""The force on the tool drawn in Meshcat: the measured force and the force
loop's reference as arrows at the sensor, and their state in words."""

from typing import NamedTuple

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.geometry import Cylinder, MeshcatCone, Rgba
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem, ValueProducer

from pa10drake.frames import transform_from_frame
from pa10drake.force.protective_stop import FORCE, RUNNING, TORQUE
from pa10drake.force.wrench_conditioner import (
    NOT_FINITE, OK, STALE, STATUS_TEXT, TARING)

CONTROL_FRAMES = ("world", "tool")
# A force below this draws no arrow (its direction would be noise).
HIDE_BELOW_N = 1.0
# The status button is rewritten at most this often (s): a label changing
# at every publish could not be read.
LABEL_PERIOD = 0.25
# An arrow is redrawn once its origin or its tip has moved this far (m),
# so that a reading's noise does not crowd the websocket.
DRAW_TOLERANCE = 5e-4

FORCE_COLOUR = Rgba(1.0, 0.5, 0.0, 1.0)
NOT_OK_COLOUR = Rgba(0.55, 0.55, 0.55, 1.0)
STOPPED_COLOUR = Rgba(0.9, 0.05, 0.05, 1.0)
REFERENCE_COLOUR = Rgba(0.2, 0.4, 1.0, 0.35)

# The status button's label starts with one of these; a label left by an
# earlier run (or another Context) is found by them and replaced.
STATUS_PREFIXES = ("force:", "PROTECTIVE STOP:")
_STOP_TEXT = {FORCE: "PROTECTIVE STOP: force above limit",
              TORQUE: "PROTECTIVE STOP: torque above limit"}
_NOT_OK_TEXT = {
    STALE: "force: sensor stale — force loop holds",
    NOT_FINITE: "force: sensor reading not finite — force loop holds",
    TARING: "force: taring"}


def StatusLine(status, stopped=RUNNING, force_n=0.0, reference_n=None) -> str:
    """The force loop's state in words: the protective stop, else the
    conditioner's status, else the measured force ``force_n`` (N) and, when
    not None, the reference's ``reference_n`` (N), to 0.1 N."""
    if stopped != RUNNING:
        return _STOP_TEXT[stopped]
    if status != OK:
        return _NOT_OK_TEXT[status]
    if reference_n is None:
        return f"force: {force_n:.1f} N"
    return f"force: {force_n:.1f} N (ref {reference_n:.1f} N)"


class _ArrowSent(NamedTuple):
    shown: bool
    colour: Rgba = None
    p_W: np.ndarray = None
    v_W: np.ndarray = None
    head_scale: float = None


class _Arrow:
    """An arrow at ``path`` (Meshcat has none): the pose on ``path`` (origin
    at the arrow's foot, z along it), a unit cylinder from z 0 to 1 under
    ``path``/shaft scaled along z to the shaft's length, and a cone at the
    tip (``path``/head), scaled down whole for an arrow shorter than two
    heads. Scale and pose sit on different paths: Meshcat's SetTransform
    resets a path's scale."""

    def __init__(self, meshcat, path, *, shaft_radius, head_radius,
                 head_length, colour):
        self._path = path
        self._head_length = head_length
        # The colour goes to the paths holding the geometry: Meshcat sends a
        # new browser a path's properties before its children's objects.
        self._parts = (f"{path}/shaft/body", f"{path}/head/cone")
        meshcat.SetObject(self._parts[0], Cylinder(shaft_radius, 1.0), colour)
        meshcat.SetTransform(self._parts[0], RigidTransform([0, 0, 0.5]))
        # MeshcatCone's point is at its origin, its base toward +z: turned
        # about x to point along the arrow from its tip.
        meshcat.SetObject(self._parts[1], MeshcatCone(
            head_length, head_radius, head_radius), colour)
        meshcat.SetProperty(path, "visible", False)

    def draw(self, meshcat, sent, t, p_W=None, v_W=None, colour=None):
        """Shows the arrow from ``p_W`` along ``v_W`` (m, world) in
        ``colour``, or hides it (``p_W`` None), sending Meshcat only what
        differs from ``sent`` (what the last call returned; None: nothing
        sent yet). Returns what is drawn now."""
        path = self._path
        shown = p_W is not None
        if sent is None or shown != sent.shown:
            meshcat.SetProperty(path, "visible", shown, t)
        if not shown:
            return (_ArrowSent(False) if sent is None
                    else sent._replace(shown=False))
        if sent is None or sent.colour is not colour:
            rgba = [colour.r(), colour.g(), colour.b(), colour.a()]
            for part in self._parts:
                meshcat.SetProperty(part, "color", rgba, t)
        if (sent is not None and sent.p_W is not None
                and np.linalg.norm(p_W - sent.p_W) <= DRAW_TOLERANCE
                and np.linalg.norm(v_W - sent.v_W) <= DRAW_TOLERANCE):
            return sent._replace(shown=True, colour=colour)
        length = np.linalg.norm(v_W)
        head_scale = min(1.0, length / (2 * self._head_length))
        meshcat.SetTransform(path, RigidTransform(
            RotationMatrix.MakeFromOneVector(v_W, 2), p_W), t)
        meshcat.SetProperty(f"{path}/shaft", "scale", [
            1.0, 1.0, length - head_scale * self._head_length], t)
        meshcat.SetTransform(f"{path}/head", RigidTransform(
            RotationMatrix.MakeXRotation(np.pi), [0, 0, length]), t)
        if sent is None or head_scale != sent.head_scale:
            meshcat.SetProperty(self._parts[1], "scale", [head_scale] * 3, t)
        return _ArrowSent(True, colour, p_W, v_W, head_scale)


class _Sent:
    """What this system last sent Meshcat: the arrows' _ArrowSent and the
    status button's label (None: nothing yet)."""

    def __init__(self):
        self.reset()

    def reset(self):
        self.measured = self.reference = self.label = None


class ForceMarkers(LeafSystem):
    """Arrows of the measured and the reference force at the wrist sensor,
    and a status button saying what the force loop does.

    .. pydrake_system::

        name: force_markers
        input_ports:
        - frame
        - wrench
        - wrench_ref (optional)
        - status
        - stopped (optional)

    ``frame`` (12, mm) is the tool frame T in the world; ``tool`` (12, mm)
    the tool frame in the flange frame S, at whose origin the sensor sits:
    X_WS = X_WT · tool⁻¹. ``wrench`` (6, N and N·m; ft_cond's ``wrench``)
    is the external wrench on the tool, about the flange origin, in S;
    ``wrench_ref`` (6) the force loop's reference, in ``control_frame``
    ("world": the world's axes; "tool": T's, turning with the tool);
    ``status`` (1) ft_cond's (OK, STALE, NOT_FINITE, TARING); ``stopped``
    (1) force_stop's (RUNNING, FORCE, TORQUE).

    Every ``publish_period`` an arrow of the measured force (``prefix``/
    measured) starts at the sensor's origin, ``newtons_per_metre`` N to the
    metre: orange, grey while ``status`` is not OK, red once ``stopped``;
    with ``wrench_ref`` connected and ``show_reference``, a translucent blue
    arrow of the reference force (``prefix``/reference) from the same
    point. A force below HIDE_BELOW_N, or not finite, is not drawn. Every
    LABEL_PERIOD a button in the control panel is labelled with StatusLine
    (e.g. "force: 9.8 N (ref 10.0 N)"), replaced when its text changes;
    a status button already in the panel (one of STATUS_PREFIXES) is
    replaced too, so there is one per Meshcat. What was sent last is kept
    in the Context (a cache entry that is only scratch) and only changes are
    sent; the initialization event sends everything again.
    """

    def __init__(self, meshcat, *, tool, control_frame="world",
                 prefix="pa10disp/force", publish_period=1 / 32,
                 newtons_per_metre=100.0, show_reference=True):
        super().__init__()
        self.set_name("force_markers")
        if control_frame not in CONTROL_FRAMES:
            raise ValueError(f"force_markers: control_frame must be one of "
                             f"{CONTROL_FRAMES}, got {control_frame!r}")
        for name, value in (("publish_period", publish_period),
                            ("newtons_per_metre", newtons_per_metre)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"force_markers: {name} must be > 0, got "
                                 f"{value}")
        self._meshcat = meshcat
        self._X_TS = transform_from_frame(tool, "force_markers tool").inverse()
        self._in_tool = control_frame == "tool"
        self._metres_per_newton = 1.0 / newtons_per_metre
        self._frame = self.DeclareVectorInputPort("frame", 12)
        self._wrench = self.DeclareVectorInputPort("wrench", 6)
        self._wrench_ref = self.DeclareVectorInputPort("wrench_ref", 6)
        self._status = self.DeclareVectorInputPort("status", 1)
        self._stopped = self.DeclareVectorInputPort("stopped", 1)
        self._measured = _Arrow(meshcat, f"{prefix}/measured",
                                shaft_radius=0.004, head_radius=0.010,
                                head_length=0.025, colour=FORCE_COLOUR)
        # Wider than the measured arrow, which shows through it.
        self._reference = _Arrow(
            meshcat, f"{prefix}/reference", shaft_radius=0.007,
            head_radius=0.015, head_length=0.03,
            colour=REFERENCE_COLOUR) if show_reference else None
        # The allocator must not refer to the system (see cache.py).
        self._sent_index = self.DeclareCacheEntry(
            description="what was last sent to Meshcat",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(_Sent()),
                calc=lambda context, value: None),
            prerequisites_of_calc={self.nothing_ticket()}).cache_index()
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._draw)
        self.DeclarePeriodicPublishEvent(max(LABEL_PERIOD, publish_period),
                                         0.0, self._write_status)
        self.DeclareInitializationPublishEvent(self._start)

    def _sent(self, context) -> _Sent:
        return self.get_cache_entry(self._sent_index).Eval(context)

    def _start(self, context):
        self._sent(context).reset()
        self._draw(context)
        self._write_status(context)

    def _states(self, context):
        """(status, stopped) as ints, or ValueError for an unknown one."""
        status = self._status.Eval(context)[0]
        if status not in STATUS_TEXT:
            raise ValueError(f"force_markers: status must be one of "
                             f"{sorted(STATUS_TEXT)}, got {status}")
        stopped = (self._stopped.Eval(context)[0]
                   if self._stopped.HasValue(context) else RUNNING)
        if stopped not in (RUNNING, *_STOP_TEXT):
            raise ValueError(f"force_markers: stopped must be one of "
                             f"{[RUNNING, *_STOP_TEXT]}, got {stopped}")
        return int(status), int(stopped)

    def _arrow(self, p_W, f_W):
        """The arrow (foot, vector in m) of the force ``f_W`` (N) at
        ``p_W``, or (None, None) when it is not drawn."""
        force = np.linalg.norm(f_W)
        if not force >= HIDE_BELOW_N:  # also a force that is not finite
            return None, None
        return p_W, f_W * self._metres_per_newton

    def _draw(self, context):
        t = context.get_time()
        sent = self._sent(context)
        X_WT = transform_from_frame(self._frame.Eval(context),
                                    "force_markers frame")
        X_WS = X_WT @ self._X_TS
        p_WS = X_WS.translation()
        status, stopped = self._states(context)
        colour = (STOPPED_COLOUR if stopped != RUNNING
                  else NOT_OK_COLOUR if status != OK else FORCE_COLOUR)
        sent.measured = self._measured.draw(
            self._meshcat, sent.measured, t,
            *self._arrow(p_WS, X_WS.rotation() @ self._wrench.Eval(
                context)[:3]), colour=colour)
        if self._reference is None:
            return
        p_W = v_W = None
        if self._wrench_ref.HasValue(context):
            f_C = self._wrench_ref.Eval(context)[:3]
            p_W, v_W = self._arrow(
                p_WS, X_WT.rotation() @ f_C if self._in_tool else f_C)
        sent.reference = self._reference.draw(
            self._meshcat, sent.reference, t, p_W, v_W,
            colour=REFERENCE_COLOUR)

    def _write_status(self, context):
        status, stopped = self._states(context)
        reference_n = (np.linalg.norm(self._wrench_ref.Eval(context)[:3])
                       if self._wrench_ref.HasValue(context) else None)
        text = StatusLine(status, stopped,
                          np.linalg.norm(self._wrench.Eval(context)[:3]),
                          reference_n)
        sent = self._sent(context)
        if text == sent.label:
            return
        # Nothing sent yet from this Context: any status button is stale.
        old = ([name for name in self._meshcat.GetButtonNames()
                if name.startswith(STATUS_PREFIXES)] if sent.label is None
               else [sent.label])
        for name in old:
            self._meshcat.DeleteButton(name, strict=False)
        self._meshcat.AddButton(text)
        sent.label = text
