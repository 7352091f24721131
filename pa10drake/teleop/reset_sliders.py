"""Meshcat sliders with a button that puts them back: the part slider and
pose_slider share."""

from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem


class ResetSliders(LeafSystem):
    """A LeafSystem base: Meshcat sliders (label, min, max, step), each
    starting at its reset value, and a button that puts every slider back
    there. The button's click count seen so far is discrete state, polled
    every ``poll_period``; between a click and the next poll
    ``reset_pending`` is true, so an output can read the reset values at
    once. Subclasses declare the outputs."""

    def __init__(self, meshcat, sliders, reset_values, button, *,
                 poll_period=0.05):
        super().__init__()
        self._meshcat = meshcat
        self._labels = [label for label, *_ in sliders]
        self._reset_values = list(reset_values)
        self._button = button
        for (label, low, high, step), value in zip(sliders,
                                                   self._reset_values):
            meshcat.AddSlider(label, low, high, step, value)
        meshcat.AddButton(button)
        self._clicks_index = self.DeclareDiscreteState(BasicVector([0.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(poll_period, 0.0,
                                                self._poll_button)

    def labels(self):
        return list(self._labels)

    def slider_values(self, labels=None):
        """The values of the sliders ``labels`` (by default the current
        ones)."""
        return [self._meshcat.GetSliderValue(label)
                for label in (self._labels if labels is None else labels)]

    def replace_sliders(self, sliders, reset_values):
        """Deletes the current sliders and adds ``sliders`` (label, min,
        max, step), each starting at its reset value, which the button
        restores from then on."""
        for label in self._labels:
            self._meshcat.DeleteSlider(label)
        self._labels = [label for label, *_ in sliders]
        self._reset_values = list(reset_values)
        for (label, low, high, step), value in zip(sliders,
                                                   self._reset_values):
            self._meshcat.AddSlider(label, low, high, step, value)

    def reset_pending(self, context) -> bool:
        seen = context.get_discrete_state(self._clicks_index).get_value()[0]
        return self._meshcat.GetButtonClicks(self._button) > seen

    def _poll_button(self, context, discrete_state):
        if not self.reset_pending(context):
            return EventStatus.DidNothing()
        for label, value in zip(self._labels, self._reset_values):
            self._meshcat.SetSliderValue(label, value)
        discrete_state.get_mutable_vector(self._clicks_index).SetAtIndex(
            0, self._meshcat.GetButtonClicks(self._button))
        return EventStatus.Succeeded()
