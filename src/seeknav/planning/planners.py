"""Global planners on a :class:`~seeknav.planning.costmap.Costmap`, chosen by name.

A planner turns a start and a goal (map frame, metres) into a :class:`PlannedPath`, or raises
a typed failure (:mod:`seeknav.planning.errors`):

- :class:`~seeknav.planning.errors.StartOutsideMap` / :class:`~seeknav.planning.errors.GoalOutsideMap`;
- :class:`~seeknav.planning.errors.EmptyMap` when no cell of the costmap is traversable;
- :class:`~seeknav.planning.errors.StartOccupied` when the start is on a lethal cell (a start
  in the inflated zone or in unknown space is allowed: the robot must be able to leave it,
  see :func:`escape_costs`);
- :class:`~seeknav.planning.errors.GoalOccupied` when the goal cell cannot be entered (an
  obstacle, its inscribed zone, or unknown space under the ``"lethal"`` policy);
- :class:`~seeknav.planning.errors.NoPathFound` when nothing joins them.

The registry :data:`PLANNERS` maps names to classes: ``astar`` (A*, Hart, Nilsson & Raphael
1968, octile heuristic) and ``dijkstra``. Both search the 8-connected grid without corner
cutting (see :mod:`seeknav.planning.grid_search`) and return the same optimal cost.
:func:`make_planner` builds one by name; :func:`register_planner` adds one.

Paths are then smoothed by :func:`smooth_path` (line-of-sight shortcutting that never raises
the worst cost along the path) unless ``smooth=False``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seeknav.planning.costmap import INSCRIBED, LETHAL, Costmap
from seeknav.planning.errors import (
    EmptyMap,
    GoalOccupied,
    GoalOutsideMap,
    NoPathFound,
    StartOccupied,
    StartOutsideMap,
    UnknownPlanner,
)
from seeknav.planning.grid_search import astar_grid, dijkstra_grid

__all__ = [
    "PlannedPath",
    "GlobalPlanner",
    "GridPlanner",
    "AStarPlanner",
    "DijkstraPlanner",
    "PLANNERS",
    "make_planner",
    "register_planner",
    "smooth_path",
    "escape_costs",
    "path_length",
]


def path_length(points: ArrayLike) -> float:
    """Length (m) of an ``(N, 2)`` polyline."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


@dataclass(frozen=True, slots=True, eq=False)
class PlannedPath:
    """A global plan in the ``map`` frame.

    Attributes
    ----------
    points
        ``(N, 2)`` waypoints, metres, map frame, from the start to the goal (the smoothed path
        when smoothing is on); the first is the start position, the last the goal position.
    cells
        ``(M, 2)`` the grid cells ``(row, col)`` the search found, start to goal.
    cost
        The search's path cost in metres (step lengths weighted by the cells' costs).
    expanded
        Cells the search expanded.
    planner
        The planner's registry name.
    """

    points: NDArray[np.float64]
    cells: NDArray[np.int64]
    cost: float
    expanded: int
    planner: str

    @property
    def length(self) -> float:
        """Length of :attr:`points`, metres."""
        return path_length(self.points)


class GlobalPlanner(Protocol):
    """What a global planner offers: a name and ``plan``."""

    name: str

    def plan(self, costmap: Costmap, start: ArrayLike, goal: ArrayLike) -> PlannedPath:
        """A path from ``start`` to ``goal`` (``(2,)`` map points, metres) or a typed failure."""
        ...


def _segment_cells(costmap: Costmap, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.int64]:
    """Cells under the segment ``a -> b`` (sampled at a quarter cell)."""
    n = max(2, int(math.ceil(np.linalg.norm(b - a) / (0.25 * costmap.resolution))) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return costmap.world_to_cell(a + t * (b - a))


def escape_costs(costmap: Costmap, start_cell: ArrayLike) -> NDArray[np.uint8]:
    """The costmap's costs, with a way out for a robot that stands in the inscribed zone.

    When the start cell costs ``INSCRIBED`` (the robot's centre is within its radius of an
    obstacle, e.g. after a bump or as the map sharpened), every neighbour may be inscribed
    too and no search could leave. The inscribed cells connected to the start and within
    ``robot_radius`` of it are given the highest traversable cost (252), so the search can
    leave by the cheapest way; lethal and unknown cells stay blocked.

    Returns
    -------
    ndarray
        ``(rows, cols)`` uint8 costs (the costmap's own array when no change is needed).
    """
    from scipy import ndimage

    cost = costmap.cost
    r, c = (int(v) for v in np.asarray(start_cell).reshape(2))
    if cost[r, c] != INSCRIBED:
        return cost
    k = int(math.ceil(costmap.params.robot_radius / costmap.resolution)) + 1
    r0, r1 = max(0, r - k), min(cost.shape[0], r + k + 1)
    c0, c1 = max(0, c - k), min(cost.shape[1], c + k + 1)
    window = cost[r0:r1, c0:c1] == INSCRIBED
    labels, _ = ndimage.label(window, structure=np.ones((3, 3), bool))
    mine = labels == labels[r - r0, c - c0]
    out = cost.copy()
    out[r0:r1, c0:c1][mine] = 252
    return out


def smooth_path(points: ArrayLike, costmap: Costmap, *, max_cost: int | None = None) -> NDArray[np.float64]:
    """Shorten a grid path by line-of-sight shortcuts (string pulling).

    From each kept waypoint, walk forward along the path while the straight segment to the
    next waypoint crosses no cell costlier than the worst cell of the part it replaces (and
    none at or above ``max_cost``, default ``INSCRIBED``); keep the last waypoint that passed. Shortcuts thus never bring the path closer to
    an obstacle than the grid path already came.

    Parameters
    ----------
    points
        ``(N, 2)`` waypoints, metres, map frame.
    costmap
        The costmap the path was planned on.
    max_cost
        Cells at or above this cost are never crossed by a shortcut.

    Returns
    -------
    ndarray
        ``(K, 2)`` waypoints, ``K <= N``, same start and end.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p) <= 2:
        return p.copy()
    limit = INSCRIBED if max_cost is None else int(max_cost)
    cost = costmap.cost
    cells = costmap.world_to_cell(p)
    inside = costmap.contains(cells)
    own = np.full(len(p), LETHAL, dtype=np.int64)
    own[inside] = cost[cells[inside, 0], cells[inside, 1]]
    out = [p[0]]
    i = 0
    n = len(p)
    while i < n - 1:
        best = i + 1
        worst = int(own[i])
        # walk forward while the straight segment i -> j stays acceptable
        for j in range(i + 2, n):
            worst = max(worst, int(own[j - 1]), int(own[j]))
            seg = _segment_cells(costmap, p[i], p[j])
            if not costmap.contains(seg).all():
                break
            c = cost[seg[:, 0], seg[:, 1]].astype(np.int64)
            c = c[1:]  # the start cell may sit in the inflated zone: judge the segment beyond it
            if (c >= limit).any() or c.max(initial=0) > worst:
                break
            best = j
        out.append(p[best])
        i = best
    return np.array(out)


@dataclass
class GridPlanner:
    """A planner that searches the costmap's cells (8-connected, no corner cutting).

    Parameters
    ----------
    cost_weight
        How strongly inflated costs lengthen a step (0: shortest path in free space).
    smooth
        Shortcut the grid path with :func:`smooth_path`.
    heuristic
        Use the octile heuristic (A*) or none (Dijkstra).
    """

    name: str = "astar"
    cost_weight: float = 3.0
    smooth: bool = True
    heuristic: bool = True
    _search: Callable = field(default=astar_grid, repr=False)

    def __post_init__(self) -> None:
        if not self.cost_weight >= 0:
            raise ValueError(f"cost_weight must be >= 0, got {self.cost_weight}")
        self._search = astar_grid if self.heuristic else dijkstra_grid

    def plan(self, costmap: Costmap, start: ArrayLike, goal: ArrayLike) -> PlannedPath:
        """A path from ``start`` to ``goal``, ``(2,)`` map points in metres (see module docs)."""
        s = np.asarray(start, dtype=float).reshape(-1)[:2]
        t = np.asarray(goal, dtype=float).reshape(-1)[:2]
        if not (np.isfinite(s).all() and np.isfinite(t).all()):
            raise ValueError(f"start and goal must be finite, got {s} and {t}")
        cells = costmap.world_to_cell(np.vstack((s, t)))
        inside = costmap.contains(cells)
        xmin, ymin, xmax, ymax = costmap.bounds
        box = f"[{xmin:.2f}, {xmax:.2f}] x [{ymin:.2f}, {ymax:.2f}] m"
        if not inside[0]:
            raise StartOutsideMap(f"start ({s[0]:.2f}, {s[1]:.2f}) is outside the map {box}")
        if not inside[1]:
            raise GoalOutsideMap(f"goal ({t[0]:.2f}, {t[1]:.2f}) is outside the map {box}")
        cost = costmap.cost
        if not (cost < INSCRIBED).any():
            raise EmptyMap("the map has no traversable cell (nothing is known to be free)")
        (sr, sc), (gr, gc) = cells
        if cost[sr, sc] == LETHAL:
            raise StartOccupied(f"start ({s[0]:.2f}, {s[1]:.2f}) is on an obstacle")
        if cost[gr, gc] >= INSCRIBED:
            what = {LETHAL: "on an obstacle", INSCRIBED: "within the robot radius of an obstacle"}.get(
                int(cost[gr, gc]), "in unknown space")
            raise GoalOccupied(f"goal ({t[0]:.2f}, {t[1]:.2f}) is {what}")
        found = self._search(escape_costs(costmap, (sr, sc)), (sr, sc), (gr, gc), cost_weight=self.cost_weight)
        if not found.found:
            raise NoPathFound(
                f"no path from ({s[0]:.2f}, {s[1]:.2f}) to ({t[0]:.2f}, {t[1]:.2f}) "
                f"({found.expanded} cells searched)"
            )
        pts = costmap.cell_to_world(found.cells)
        pts[0] = s
        pts[-1] = t
        if self.smooth:
            pts = smooth_path(pts, costmap)
        return PlannedPath(points=pts, cells=found.cells, cost=found.cost * costmap.resolution,
                           expanded=found.expanded, planner=self.name)


def AStarPlanner(*, cost_weight: float = 3.0, smooth: bool = True) -> GridPlanner:
    """A* with the octile heuristic (Hart, Nilsson & Raphael 1968)."""
    return GridPlanner(name="astar", cost_weight=cost_weight, smooth=smooth, heuristic=True)


def DijkstraPlanner(*, cost_weight: float = 3.0, smooth: bool = True) -> GridPlanner:
    """Dijkstra's uniform-cost search (Dijkstra 1959): A* without the heuristic."""
    return GridPlanner(name="dijkstra", cost_weight=cost_weight, smooth=smooth, heuristic=False)


PLANNERS: dict[str, Callable[..., GlobalPlanner]] = {"astar": AStarPlanner, "dijkstra": DijkstraPlanner}
"""Planner name -> factory taking keyword-only options."""


def register_planner(name: str, factory: Callable[..., GlobalPlanner]) -> None:
    """Add a planner to :data:`PLANNERS` (a name already there is replaced)."""
    PLANNERS[name] = factory


def make_planner(name: str, **options: object) -> GlobalPlanner:
    """The planner registered as ``name``, built with ``options``.

    Raises
    ------
    UnknownPlanner
        For a name :data:`PLANNERS` does not hold.
    """
    try:
        factory = PLANNERS[name]
    except KeyError:
        raise UnknownPlanner(f"unknown planner {name!r} (known: {', '.join(sorted(PLANNERS))})") from None
    return factory(**options)
