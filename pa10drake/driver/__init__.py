"""The PA10 driver process: a 1 kHz loop between LCM and the arm that owns
all the safety logic (watchdog, speed, acceleration and position limits,
command validation, sessions, a clean stop on SIGINT/SIGTERM).

The arm is a pluggable ``Pa10Backend``. Only the emulator (``EmulatedPa10``)
is shipped: the vendor's commercial 1 ms library is not available here. Run
it with ``pa10drake driver --emulate`` (``pa10drake.driver.main``), and an
owner's backend with ``--backend MODULE:CLASS|NAME`` (``plugins``: the
entry-point group ``pa10drake.backends``), checked against the contract with
``--check-backend`` (``conformance``); docs/real_arm.md, "Writing a
backend", is the contract in words.
"""

from pa10drake.driver.backend import BackendFault, JointReading, Pa10Backend
from pa10drake.driver.driver import (
    ACCELERATION_LIMITS, BRAKING_MARGIN, COMMAND_CHANNEL, DEFAULT_RATE,
    DEFAULT_TIMEOUT, STATUS_CHANNEL, DriverCore, LcmDriverLoop)
from pa10drake.driver.emulator import EmulatedPa10

__all__ = [
    "ACCELERATION_LIMITS", "BRAKING_MARGIN", "BackendFault",
    "COMMAND_CHANNEL", "DEFAULT_RATE", "DEFAULT_TIMEOUT", "DriverCore",
    "EmulatedPa10", "JointReading", "LcmDriverLoop", "Pa10Backend",
    "STATUS_CHANNEL",
]
