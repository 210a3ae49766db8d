"""Typed failures of the planners and behaviours (after Nav2's planner error codes).

Every failure derives from :class:`PlanningError`, itself a :class:`~seeknav.errors.SeeknavError`,
so a caller can catch the family in one place or one case precisely.
"""

from __future__ import annotations

from seeknav.errors import SeeknavError

__all__ = [
    "PlanningError",
    "StartOccupied",
    "GoalOccupied",
    "NoPathFound",
    "StartOutsideMap",
    "GoalOutsideMap",
    "EmptyMap",
    "UnknownPlanner",
]


class PlanningError(SeeknavError):
    """Root of the failures of :mod:`seeknav.planning`."""


class StartOccupied(PlanningError):
    """The start lies on an obstacle (a lethal cell of the costmap)."""


class GoalOccupied(PlanningError):
    """The goal lies on an obstacle, in its inflated zone, or in space the policy forbids."""


class NoPathFound(PlanningError):
    """No traversable path joins the start and the goal."""


class StartOutsideMap(PlanningError):
    """The start is outside the costmap."""


class GoalOutsideMap(PlanningError):
    """The goal is outside the costmap."""


class EmptyMap(PlanningError):
    """The costmap has no traversable cell at all (nothing known to be free)."""


class UnknownPlanner(PlanningError, ValueError):
    """A planner or behaviour name that no registry knows."""
