"""The interface between the PA10 driver and the arm it drives."""

import abc
from typing import NamedTuple

import numpy as np


class JointReading(NamedTuple):
    """One reading of the arm's joints (S1..W2)."""
    positions: np.ndarray
    """Joint angles (rad)."""
    velocities: np.ndarray
    """Joint velocities (rad/s) as the servo reports or estimates them."""
    fault: str = ""
    """Empty while the arm is healthy; else why it stopped (a protective
    stop, an amplifier error), in words."""


class BackendFault(RuntimeError):
    """The arm cannot be read or commanded."""


class Pa10Backend(abc.ABC):
    """The arm as the driver sees it: joint angles in, joint velocities out.

    The driver calls ``read()`` then ``write_velocities()`` once per tick
    (1 kHz); all safety logic (watchdog, speed, acceleration and position
    limiting, command validation) lives in the driver, so a backend only
    moves the arm and reports what the arm's own controller enforces.

    A backend for the real PA10-7C would wrap the vendor's 1 ms servo
    library, Life Robotics' PA-10 high-speed control software. That library
    is commercial and not available here, so no vendor backend is shipped:
    the project ships only ``EmulatedPa10`` (pa10drake.driver.emulator),
    which simulates the arm's servo. A vendor backend subclasses this class
    and raises ``BackendFault`` (or reports ``JointReading.fault``) on any
    error of the arm's controller; ``pa10drake driver --backend
    MODULE:CLASS`` runs it, ``--check-backend`` checks it against this
    contract, and docs/real_arm.md ("Writing a backend") gives the units,
    signs, call order and timing budget.
    """

    @property
    @abc.abstractmethod
    def position_limits(self) -> np.ndarray:
        """The software limits (rad), symmetric about zero, that the arm's
        controller enforces."""

    @property
    @abc.abstractmethod
    def velocity_limits(self) -> np.ndarray:
        """The speed limits (rad/s) that the arm's controller enforces."""

    @property
    @abc.abstractmethod
    def tracking_time_constant(self) -> float:
        """How long (s) the servo lags behind a velocity command: the time
        constant of its first-order velocity tracking. The driver brakes on
        ``q + tracking_time_constant · v``, where the lagging arm comes to
        rest once the command is zero."""

    @abc.abstractmethod
    def read(self) -> JointReading:
        """The joints now."""

    @abc.abstractmethod
    def write_velocities(self, velocities: np.ndarray) -> None:
        """Commands joint velocities (rad/s), held until the next call."""

    def close(self) -> None:
        """Releases the arm; the driver calls it once, at exit."""
