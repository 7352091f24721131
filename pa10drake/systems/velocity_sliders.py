"""slider: joint velocities (or any values) from Meshcat sliders."""

import numpy as np

from pa10drake.pa10 import JOINT_NAMES, VELOCITY_LIMITS
from pa10drake.systems.reset_sliders import ResetSliders

# The specification's channel: label, min, max, step, panel size (the last
# sized the old GUI's window; Meshcat ignores it).
SPEC_DEFAULT_CHANNEL = ("data", -10.0, 10.0, 0.1, 100)
STOP_BUTTON = "stop"


def DefaultChannels():
    """Seven channels named S1..W2, each ranged to the joint's speed limit."""
    return [(name, -float(limit), float(limit), 0.01)
            for name, limit in zip(JOINT_NAMES, VELOCITY_LIMITS)]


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
        if label == STOP_BUTTON:
            raise ValueError(f"slider: {STOP_BUTTON!r} names the stop button")
        labels.add(label)
        checked.append((label, low, high, step))
    if not checked:
        raise ValueError("slider: need at least one channel")
    return checked


class VelocitySliders(ResetSliders):
    """Meshcat sliders, one per channel, on one output vector.

    .. pydrake_system::

        name: slider
        output_ports:
        - out

    ``out`` has one value per channel (seven by default: S1..W2 in rad/s,
    each ranged to its speed limit), read from the sliders at every
    evaluation. A channel is (label, min, max, step[, size]) as in the
    specification; the slider carries the label. The "stop" button sets every
    slider to zero (clamped into its range); from the click on, ``out`` reads
    zero until the sliders have been reset.
    """

    def __init__(self, meshcat, channels=None, *, poll_period=0.05):
        channels = _checked_channels(
            DefaultChannels() if channels is None else channels)
        zeros = np.array([min(max(0.0, low), high)
                          for _, low, high, _ in channels])
        super().__init__(meshcat, channels, zeros, STOP_BUTTON,
                         poll_period=poll_period)
        self.set_name("slider")
        self._zeros = zeros
        self._out = self.DeclareVectorOutputPort(
            "out", len(channels), self._calc_out,
            prerequisites_of_calc={self.time_ticket(), self.xd_ticket()})

    def _calc_out(self, context, output):
        output.SetFromVector(self._zeros if self.reset_pending(context)
                             else self.slider_values())
