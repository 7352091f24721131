"""slider: joint velocities (or any values) from Meshcat sliders."""

import numpy as np

from pydrake.systems.framework import BasicVector, EventStatus

from pa10drake.pa10 import JOINT_NAMES, VELOCITY_LIMITS
from pa10drake.teleop.reset_sliders import ResetSliders

# The specification's channel: label, min, max, step, panel size (the last
# sized the old GUI's window; Meshcat ignores it).
SPEC_DEFAULT_CHANNEL = ("data", -10.0, 10.0, 0.1, 100)
STOP_BUTTON = "stop"
SCALE_BUTTON = "fine / coarse"
HOME_BUTTON = "home (start posture)"
# Homing: joint error (rad) decays at this rate (1/s), each joint capped at
# a quarter of its speed limit, done within HOME_TOLERANCE (rad).
HOME_GAIN = 1.0
HOME_SPEED_FRACTION = 0.25
HOME_TOLERANCE = np.deg2rad(0.05)
# Steps that are binary fractions: the browser and Drake round a value to
# k · step, exact for these, so a box never shows 0.30000000000000004.
COARSE_STEP = 1 / 64  # rad/s
FINE_STEP = 1 / 512  # rad/s
FINE_SPAN = 1 / 8  # of each speed limit


def DefaultChannels(*, fine=False):
    """Seven channels "S1 (rad/s)" .. "W2 (rad/s)", each ranged to the
    joint's speed limit in steps of 1/64 rad/s; ``fine``: "S1 (rad/s,
    fine)" .., ranged to an eighth of it in steps of 1/512 rad/s."""
    span, step, mode = ((FINE_SPAN, FINE_STEP, ", fine") if fine
                        else (1.0, COARSE_STEP, ""))
    return [(f"{name} (rad/s{mode})", -high, high, step)
            for name, limit in zip(JOINT_NAMES, VELOCITY_LIMITS)
            for high in [np.floor(limit * span / step) * step]]


def _checked_channels(channels):
    checked = []
    labels = set()
    for i, channel in enumerate(channels):
        if not 4 <= len(channel) <= 5:
            raise ValueError(f"slider: channel {i} must be (label, min, max,"
                             f" step[, size]), got {channel!r}")
        label, low, high, step = channel[:4]
        if not isinstance(label, str) or not label or label in labels:
            raise ValueError(f"slider: channel {i} needs a new non-empty "
                             f"label, got {label!r}")
        low, high, step = float(low), float(high), float(step)
        if not (np.isfinite([low, high, step]).all() and low < high
                and 0 < step <= high - low):
            raise ValueError(f"slider: channel {label!r} needs min < max and "
                             f"0 < step <= max - min, got {channel!r}")
        if label in (STOP_BUTTON, SCALE_BUTTON, HOME_BUTTON):
            raise ValueError(f"slider: {label!r} names a button")
        labels.add(label)
        checked.append((label, low, high, step))
    if not checked:
        raise ValueError("slider: need at least one channel")
    return checked


def _zeros(channels):
    return np.array([min(max(0.0, low), high) for _, low, high, _ in channels])


class VelocitySliders(ResetSliders):
    """Meshcat sliders, one per channel, on one output vector.

    .. pydrake_system::

        name: slider
        input_ports:
        - th (optional)
        output_ports:
        - out

    ``out`` has one value per channel, read from the sliders at every
    evaluation. A channel is (label, min, max, step[, size]) as in the
    specification; the slider carries the label. By default seven channels,
    S1..W2 in rad/s (DefaultChannels), each ranged to its speed limit, and a
    "fine / coarse" button that swaps them for sliders ranged to an eighth
    of the limit in eight times smaller steps (about 0.002 rad/s per pixel
    on S1..S3, where the full range gives 0.02), and back; each swap starts
    the new sliders at zero. The "stop" button sets every slider to zero
    (clamped into its range); from a click on either button, ``out`` reads
    zero until the sliders have been reset. With ``home`` (7 joint angles,
    rad; the default channels only) and the arm's angles on ``th``, a
    "home (start posture)" button drives the joints back there at up to a
    quarter of their speed limits; "stop" or a slider moved ends it.
    """

    def __init__(self, meshcat, channels=None, *, home=None,
                 poll_period=0.05):
        self._scales = None
        if channels is None:
            self._scales = [DefaultChannels(), DefaultChannels(fine=True)]
            channels = self._scales[0]
        channels = _checked_channels(channels)
        super().__init__(meshcat, channels, _zeros(channels), STOP_BUTTON,
                         poll_period=poll_period)
        self.set_name("slider")
        self._zeros = _zeros(channels)
        prerequisites = {self.time_ticket(), self.xd_ticket()}
        if self._scales is not None:
            meshcat.AddButton(SCALE_BUTTON)
            # [fine (0/1), the button's clicks seen].
            self._scale_index = self.DeclareDiscreteState(
                BasicVector([0.0, 0.0]))
            self.DeclarePeriodicDiscreteUpdateEvent(poll_period, 0.0,
                                                    self._poll_scale)
        self._home = None
        if home is not None:
            if self._scales is None:
                raise ValueError("slider: home needs the default channels")
            self._home = np.asarray(home, dtype=float)
            meshcat.AddButton(HOME_BUTTON)
            # [homing (0/1), the button's clicks seen].
            self._home_index = self.DeclareDiscreteState(
                BasicVector([0.0, 0.0]))
            self.DeclarePeriodicDiscreteUpdateEvent(poll_period, 0.0,
                                                    self._poll_home)
        self._th = self.DeclareVectorInputPort("th", len(channels))
        prerequisites.add(self._th.ticket())
        self._out = self.DeclareVectorOutputPort(
            "out", len(channels), self._calc_out,
            prerequisites_of_calc=prerequisites)

    def is_fine(self, context) -> bool:
        """Whether the default channels are the fine ones in ``context``."""
        return (self._scales is not None and context.get_discrete_state(
            self._scale_index).get_value()[0] > 0.5)

    def _scale_pending(self, context) -> bool:
        if self._scales is None:
            return False
        seen = context.get_discrete_state(self._scale_index).get_value()[1]
        return self._meshcat.GetButtonClicks(SCALE_BUTTON) > seen

    def _poll_scale(self, context, discrete_state):
        if not self._scale_pending(context):
            return EventStatus.DidNothing()
        fine = not self.is_fine(context)
        channels = self._scales[int(fine)]
        self.replace_sliders(channels, _zeros(channels))
        discrete_state.get_mutable_vector(self._scale_index).SetFromVector(
            [float(fine), self._meshcat.GetButtonClicks(SCALE_BUTTON)])
        return EventStatus.Succeeded()

    def homing(self, context) -> bool:
        """Whether the joints are being driven home in ``context``."""
        if self._home is None:
            return False
        homing, seen = context.get_discrete_state(
            self._home_index).get_value()
        return bool(homing) or self._meshcat.GetButtonClicks(
            HOME_BUTTON) > seen

    def _poll_home(self, context, discrete_state):
        homing, seen = context.get_discrete_state(
            self._home_index).get_value()
        clicks = self._meshcat.GetButtonClicks(HOME_BUTTON)
        if clicks > seen:
            homing = 1.0
            for label in self.labels():
                self._meshcat.SetSliderValue(label, 0.0)
        elif homing and (self.reset_pending(context)
                         or np.any(self.slider_values())
                         or not self._th.HasValue(context)
                         or np.abs(self._home - self._th.Eval(
                             context)).max() < HOME_TOLERANCE):
            homing = 0.0
        discrete_state.get_mutable_vector(self._home_index).SetFromVector(
            [homing, clicks])
        return EventStatus.Succeeded()

    def _calc_out(self, context, output):
        if self.reset_pending(context) or self._scale_pending(context):
            output.SetFromVector(self._zeros)
            return
        if self.homing(context) and self._th.HasValue(context):
            cap = HOME_SPEED_FRACTION * VELOCITY_LIMITS
            output.SetFromVector(np.clip(HOME_GAIN * (
                self._home - self._th.Eval(context)), -cap, cap))
            return
        labels = ([label for label, *_ in self._scales[int(
            self.is_fine(context))]] if self._scales is not None else None)
        output.SetFromVector(self.slider_values(labels))
