"""press_slide: the target of a press-and-slide task."""

import numpy as np

from pydrake.systems.framework import LeafSystem

from pa10drake.frames import frame_from_transform


class PressAndSlidePath(LeafSystem):
    """The hand's target while it presses on a surface and slides on it.

    .. pydrake_system::

        name: press_slide
        input_ports:
        - contact_time
        output_ports:
        - frame

    ``frame`` (12, world, mm) is ``start`` (a RigidTransform, the hand's
    start pose) until ``settle_s`` after ``contact_time`` (1, s: when
    force_ctrl met the surface, NaN before: discrete state there, so nothing
    feeds back); then its position moves by ``slide_mm`` (3, world) at
    ``speed_mm_s`` and stops there.
    """

    def __init__(self, start, *, slide_mm=(200.0, 0.0, 0.0), speed_mm_s=20.0,
                 settle_s=1.0):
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
        self._contact_time = self.DeclareVectorInputPort("contact_time", 1)
        self.DeclareVectorOutputPort("frame", 12, self._calc_frame)

    def _calc_frame(self, context, output):
        frame = output.get_mutable_value()
        frame[:] = self._start
        since = (context.get_time() - self._contact_time.Eval(context)[0]
                 - self._settle)
        if since > 0 and self._length > 0:  # NaN before contact: no slide
            travelled = min(since * self._speed, self._length)
            frame[9:] += self._slide * (travelled / self._length)
