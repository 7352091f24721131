"""The specification's components, one Drake LeafSystem per file."""

from pa10drake.systems.forward_kinematics import ForwardKinematics

__all__ = ["ForwardKinematics"]
