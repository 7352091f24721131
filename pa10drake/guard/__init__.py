"""The collision guard: the arm's distances to itself and the scenario's
obstacles, turned into bounds on the joint velocities jinv solves for."""

from pa10drake.guard.collision_guard import CollisionGuard

__all__ = [
    "CollisionGuard",
]
