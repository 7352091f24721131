"""press_slide: the target of a press-and-slide task."""

import numpy as np

from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from pa10drake.frames import frame_from_transform
from pa10drake.force.admittance_controller import RUNNING

# The discrete state: the start frame (12, world, mm), then the time the
# force loop has pressed with the reading OK (s).
_START, _PRESSED = slice(0, 12), 12


class PressAndSlidePath(LeafSystem):
    """The hand's target while it presses on a surface and slides on it.

    .. pydrake_system::

        name: press_slide
        input_ports:
        - cur_frm (optional)
        - phase
        output_ports:
        - frame

    ``frame`` (12, world, mm) is the start pose: the hand where it is when
    the simulation is initialized (``cur_frm`` then: on the real arm, the
    driver's measured pose; without ``cur_frm``, ``start``, a
    RigidTransform), so the approach starts where the tool is. Once
    force_ctrl's ``phase`` has read RUNNING (in contact, the reading OK)
    for ``settle_s``, its position moves by ``slide_mm`` (3, world) at
    ``speed_mm_s`` and stops there; the slide pauses while the phase is
    anything else (the loop holding for its sensor, backing off), so the
    arm does not slide on with the force unwatched. The start and the time
    pressed are discrete state, updated every ``period``.
    """

    def __init__(self, start, *, slide_mm=(200.0, 0.0, 0.0), speed_mm_s=20.0,
                 settle_s=1.0, period=1e-3):
        super().__init__()
        self.set_name("press_slide")
        slide = np.asarray(slide_mm, dtype=float).reshape(-1)
        if slide.shape != (3,) or not np.all(np.isfinite(slide)):
            raise ValueError(f"press_slide: slide_mm must be 3 finite "
                             f"numbers, got {slide_mm}")
        for name, value in (("slide_speed_mm_s", speed_mm_s),
                            ("settle_s", settle_s)):
            if not (np.isfinite(value) and value >= 0) or (
                    name == "slide_speed_mm_s" and value == 0):
                raise ValueError(f"press_slide: {name} must be "
                                 f"{'> 0' if name != 'settle_s' else '>= 0'}"
                                 f", got {value}")
        self._slide = slide
        self._length = float(np.linalg.norm(slide))
        self._speed = float(speed_mm_s)
        self._settle = float(settle_s)
        self._period = float(period)
        self._state_index = self.DeclareDiscreteState(BasicVector(
            np.r_[frame_from_transform(start), 0.0]))
        self._cur_frm = self.DeclareVectorInputPort("cur_frm", 12)
        self._phase = self.DeclareVectorInputPort("phase", 1)
        self.DeclareInitializationDiscreteUpdateEvent(self._start_here)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._advance)
        self.DeclareVectorOutputPort(
            "frame", 12, self._calc_frame,
            prerequisites_of_calc={self.xd_ticket()})

    def _start_here(self, context, discrete_state):
        if not self._cur_frm.HasValue(context):
            return EventStatus.DidNothing()
        discrete_state.get_mutable_value(self._state_index)[_START] = \
            self._cur_frm.Eval(context)
        return EventStatus.Succeeded()

    def _advance(self, context, discrete_state):
        if self._phase.Eval(context)[0] != RUNNING:
            return EventStatus.DidNothing()
        discrete_state.get_mutable_value(self._state_index)[_PRESSED] += \
            self._period
        return EventStatus.Succeeded()

    def _calc_frame(self, context, output):
        state = context.get_discrete_state(self._state_index).get_value()
        frame = output.get_mutable_value()
        frame[:] = state[_START]
        sliding = state[_PRESSED] - self._settle
        if sliding > 0 and self._length > 0:
            travelled = min(sliding * self._speed, self._length)
            frame[9:] += self._slide * (travelled / self._length)
