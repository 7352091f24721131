"""The display: pa10disp (the specification's 3-D display) and the marks
it draws in Meshcat: the guard's pairs and the joints' limits (markers,
limit_markers), the wrist sensor's wrench (force_markers)."""

from pa10drake.display.force_markers import ForceMarkers
from pa10drake.display.markers import Pa10Markers
from pa10drake.display.pa10disp import Pa10Display

__all__ = [
    "ForceMarkers", "Pa10Display", "Pa10Markers",
]
