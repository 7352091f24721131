"""The real arm's side of the diagram: pa10vel (the specification's
real-arm velocity control) and, inside it, the status receiver and the
command sender, over LCM to the driver process (pa10drake.driver)."""

from pa10drake.hardware.command_sender import Pa10CommandSender
from pa10drake.hardware.pa10vel import Pa10Hardware
from pa10drake.hardware.status_receiver import Pa10StatusReceiver

__all__ = [
    "Pa10CommandSender", "Pa10Hardware", "Pa10StatusReceiver",
]
