"""press_slide: the target of a press-and-slide task."""

import numpy as np

from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from pa10drake.frames import frame_from_transform

# The discrete state: when contact was first reported (NaN: not yet).
_NOT_YET = np.nan


class PressAndSlidePath(LeafSystem):
    """The hand's target while it presses on a surface and slides on it.

    .. pydrake_system::

        name: press_slide
        input_ports:
        - contact
        output_ports:
        - frame

    ``frame`` (12, world, mm) is ``start`` (a RigidTransform, the hand's
    start pose) until ``settle_s`` after ``contact`` (1, force_ctrl's)
    first reads 1; then its position moves by ``slide_mm`` (3, world) at
    ``speed_mm_s`` and stops there. Contact is latched in discrete state
    (every ``period``), so ``frame`` does not feed through from
    ``contact``. ``contact_time`` reads it.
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
        self._start = frame_from_transform(start)
        self._slide = slide
        self._length = float(np.linalg.norm(slide))
        self._speed = float(speed_mm_s)
        self._settle = float(settle_s)
        self._contact_time = self.DeclareDiscreteState(
            BasicVector([_NOT_YET]))
        self._contact = self.DeclareVectorInputPort("contact", 1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "frame", 12, self._calc_frame, prerequisites_of_calc={
                self.time_ticket(),
                self.discrete_state_ticket(self._contact_time)})

    def contact_time(self, context) -> float:
        """When contact was first reported (s), NaN before."""
        return context.get_discrete_state(self._contact_time).GetAtIndex(0)

    def _update(self, context, discrete_state):
        if np.isnan(self.contact_time(context)) and \
                self._contact.Eval(context)[0] >= 0.5:
            discrete_state.get_mutable_vector(self._contact_time).SetAtIndex(
                0, context.get_time())
        return EventStatus.Succeeded()

    def _calc_frame(self, context, output):
        frame = self._start.copy()
        since = context.get_time() - self.contact_time(context) - self._settle
        if since > 0 and self._length > 0:  # NaN before contact: no slide
            travelled = min(since * self._speed, self._length)
            frame[9:] += self._slide * (travelled / self._length)
        output.SetFromVector(frame)
