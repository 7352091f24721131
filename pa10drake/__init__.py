"""Resolved motion rate control for the Mitsubishi PA10-7C as a Drake diagram."""

__version__ = "0.1.0"
