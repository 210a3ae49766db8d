"""Costmaps for planning: an occupancy grid turned into traversal costs for a round robot.

A :class:`Costmap` has two layers, as Nav2's layered costmap does:

- the **static layer**, a copy of the map (an :class:`~seeknav.slam.grid.OccupancyGrid`: the
  map made by exploration or SLAM, or a map_server file). It changes only through
  :meth:`Costmap.set_static`, e.g. when the map being built has grown;
- the **obstacle layer**, a second occupancy grid over the same cells, fed by the live laser
  (:meth:`Costmap.update_from_scan`) with a fast inverse sensor model: one hit marks a cell, a
  few beams through it clear it again. It sees what the map does not (a box put down after the
  map was made) and forgets what went away.

A third, **mark layer** holds points the caller marks (:meth:`Costmap.mark_points`), e.g.
where the robot ran into something the laser cannot see; the laser never clears it. Marks may
be **provisional** (:meth:`Costmap.set_provisional_marks`): where such an obstacle probably goes
on (a pane touched once may be longer than what the touch proves). They are lethal like the
others until :meth:`Costmap.drop_provisional_marks` drops them, which a planner does when they
leave no way to the goal (:meth:`seeknav.planning.navigator.Navigator`).

A cell is **lethal** when any layer says occupied. Costs are Nav2's ``uint8`` scale: with
``d`` the distance (m) from a cell centre to the nearest lethal cell centre and ``r`` the
robot radius,

- ``LETHAL`` (254) on an obstacle (``d = 0``);
- ``INSCRIBED`` (253) for ``0 < d <= r``: the robot's centre there means a collision;
- ``252 * exp(-cost_scaling * (d - r))`` (rounded down) for ``r < d <= inflation_radius``:
  the decaying cost that keeps paths away from obstacles;
- ``FREE`` (0) beyond ``inflation_radius``.

**Unknown space** (cells no beam of either layer touched) follows
:attr:`CostmapParams.unknown`:

- ``"lethal"`` (default): unknown cells get ``UNKNOWN`` (255) and are never traversed; the
  planner only routes through space it has seen (the safe choice for a map that is complete,
  and what frontier exploration needs: its goals are known free cells);
- ``"free"``: unknown cells cost like free space (Nav2's ``allow_unknown``), inflation aside;
- ``"penalized"``: unknown cells cost ``unknown_cost`` (< 253): traversable, but a path
  through known space is preferred.

Unknown cells are never inflated: they are not obstacles.

References
----------
S. Macenski, D. Tsai, M. Feinberg, "Spatio-temporal voxel layer: a view on robot perception
for the dynamic world", IJARS 2020 (layered costmaps and their cost scale); D. V. Lu,
D. Hershberger, W. D. Smart, "Layered costmaps for context-sensitive navigation", IROS 2014.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from seeknav.geometry import Pose2
from seeknav.sensors.laser import LaserScan
from seeknav.slam.grid import LogOddsModel, OccupancyGrid

__all__ = [
    "Costmap",
    "CostmapParams",
    "FREE",
    "INSCRIBED",
    "LETHAL",
    "UNKNOWN",
    "MAX_NON_OBSTACLE",
    "OBSTACLE_LAYER_MODEL",
]

FREE = 0
"""Cost of a cell far from every obstacle."""
MAX_NON_OBSTACLE = 252
"""The highest cost of a traversable, inflated cell."""
INSCRIBED = 253
"""Cost of a cell within the robot radius of an obstacle: not traversable."""
LETHAL = 254
"""Cost of an obstacle cell."""
UNKNOWN = 255
"""Cost of an unknown cell under the ``"lethal"`` unknown-space policy: not traversable."""

UnknownPolicy = Literal["lethal", "free", "penalized"]

OBSTACLE_LAYER_MODEL = LogOddsModel(p_hit=0.95, p_miss=0.3, clamp=(-2.0, 3.0), free_below=0.3, occupied_above=0.65)
"""The obstacle layer's inverse sensor model: one hit marks a cell occupied (log-odds 2.9),
three beams through it clear it (3 - 3 * 0.85 < logit(0.65))."""


@dataclass(frozen=True, slots=True)
class CostmapParams:
    """How a costmap turns occupancy into cost.

    Parameters
    ----------
    robot_radius
        Radius of the robot's circular footprint, metres (the inscribed radius).
    inflation_radius
        Distance from an obstacle beyond which a cell costs nothing, metres (>= robot_radius).
    cost_scaling
        Decay rate of the inflated cost, 1/m.
    unknown
        Unknown-space policy: ``"lethal"``, ``"free"`` or ``"penalized"`` (module docs).
    unknown_cost
        Cost of an unknown cell under ``"penalized"`` (1..252).
    obstacle_max_range
        Scan readings beyond this range (m) do not mark the obstacle layer.
    """

    robot_radius: float = 0.22
    inflation_radius: float = 0.6
    cost_scaling: float = 6.0
    unknown: UnknownPolicy = "lethal"
    unknown_cost: int = 200
    obstacle_max_range: float = 3.5

    def __post_init__(self) -> None:
        if not self.robot_radius >= 0:
            raise ValueError(f"robot_radius must be >= 0, got {self.robot_radius}")
        if not self.inflation_radius >= self.robot_radius:
            raise ValueError(
                f"inflation_radius ({self.inflation_radius}) must be >= robot_radius ({self.robot_radius})"
            )
        if not self.cost_scaling > 0:
            raise ValueError(f"cost_scaling must be > 0, got {self.cost_scaling}")
        if self.unknown not in ("lethal", "free", "penalized"):
            raise ValueError(f"unknown must be 'lethal', 'free' or 'penalized', got {self.unknown!r}")
        if not 1 <= int(self.unknown_cost) <= MAX_NON_OBSTACLE:
            raise ValueError(f"unknown_cost must be in 1..{MAX_NON_OBSTACLE}, got {self.unknown_cost}")


def _pad_to(grid: OccupancyGrid, origin: tuple[float, float], shape: tuple[int, int]) -> None:
    """Pad ``grid`` (in place) so it covers ``origin`` / ``shape`` exactly (same resolution)."""
    res = grid.resolution
    left = int(round((grid.origin[0] - origin[0]) / res))
    bottom = int(round((grid.origin[1] - origin[1]) / res))
    rows, cols = grid.shape
    top = shape[0] - rows - bottom
    right = shape[1] - cols - left
    if min(left, bottom, top, right) < 0:
        raise ValueError("internal: a costmap layer is larger than the union of the layers")
    if left or bottom or top or right:
        grid.logodds = np.pad(grid.logodds, ((bottom, top), (left, right)))
    grid.origin = origin


def _align(a: OccupancyGrid, b: OccupancyGrid) -> None:
    """Pad two grids of the same resolution (in place) to the union of their extents."""
    res = a.resolution
    ax0, ay0, ax1, ay1 = a.bounds
    bx0, by0, bx1, by1 = b.bounds
    x0, y0 = min(ax0, bx0), min(ay0, by0)
    cols = int(round((max(ax1, bx1) - x0) / res))
    rows = int(round((max(ay1, by1) - y0) / res))
    for g in (a, b):
        _pad_to(g, (x0, y0), (rows, cols))


class Costmap:
    """A two-layer costmap (static map + live obstacle layer) in the ``map`` frame.

    Cells are ``(row, col)`` of the static grid (rows grow with y), exactly as in
    :class:`~seeknav.slam.grid.OccupancyGrid`; the costmap grows when the map or a scan does.

    Parameters
    ----------
    static
        The map. It is copied: the costmap never changes its input.
    params
        Robot radius, inflation and the unknown-space policy.

    Examples
    --------
    >>> grid = OccupancyGrid.from_occupancy(np.zeros((20, 20)), resolution=0.1)
    >>> grid.logodds[10, 10] = 4.0
    >>> cm = Costmap(grid, params=CostmapParams(robot_radius=0.2, inflation_radius=0.5))
    >>> int(cm.cost[10, 10]), int(cm.cost[10, 12]), int(cm.cost[10, 19])
    (254, 253, 0)
    """

    def __init__(self, static: OccupancyGrid, *, params: CostmapParams = CostmapParams()) -> None:
        self.params = params
        self._static = static.copy()
        self._obstacles = OccupancyGrid(
            resolution=static.resolution, origin=static.origin, shape=static.shape, model=OBSTACLE_LAYER_MODEL
        )
        self._marks = np.zeros((0, 2))
        self._provisional = np.zeros((0, 2))
        self._cost: NDArray[np.uint8] | None = None
        self._distance: NDArray[np.float64] | None = None

    # ----------------------------------------------------------------- layers
    @property
    def static(self) -> OccupancyGrid:
        """The static layer (a copy of the map given; do not modify it)."""
        return self._static

    @property
    def obstacles(self) -> OccupancyGrid:
        """The obstacle layer fed by :meth:`update_from_scan`."""
        return self._obstacles

    def set_static(self, grid: OccupancyGrid) -> None:
        """Replace the static layer by a copy of ``grid`` (same resolution), keeping the obstacle layer."""
        if not math.isclose(grid.resolution, self._static.resolution):
            raise ValueError(f"resolution {grid.resolution} differs from the costmap's {self._static.resolution}")
        self._static = grid.copy()
        _align(self._static, self._obstacles)
        self._invalidate()

    def update_from_scan(self, scan: LaserScan, map_T_laser: Pose2) -> None:
        """Mark and clear the obstacle layer with one scan taken from ``map_T_laser``.

        Readings beyond ``params.obstacle_max_range`` only clear. Invalid readings change nothing.
        """
        limit = self.params.obstacle_max_range
        if scan.range_max > limit:
            with np.errstate(invalid="ignore"):
                far = scan.ranges >= limit
            if far.any():
                ranges = np.where(far, np.inf, scan.ranges)
                scan = LaserScan(ranges=ranges, angle_min=scan.angle_min, angle_increment=scan.angle_increment,
                                 range_min=scan.range_min, range_max=limit, stamp=scan.stamp, frame_id=scan.frame_id)
        self._obstacles.integrate_scan(scan, map_T_laser, max_clear_range=min(scan.range_max, limit))
        _align(self._static, self._obstacles)
        self._invalidate()

    def mark_points(self, points: ArrayLike) -> None:
        """Mark the cells under ``(N, 2)`` map points as obstacles in the **mark layer**, which
        the laser never clears: for obstacles the robot ran into but the laser cannot see (a
        glass pane). :meth:`clear_marks` forgets them."""
        p = self._checked_marks(points)
        if p.size:
            self._marks = np.vstack((self._marks, p))
            self._invalidate()

    def set_provisional_marks(self, points: ArrayLike) -> None:
        """Replace the provisional marks by ``(N, 2)`` map points: lethal like :meth:`mark_points`'
        until :meth:`drop_provisional_marks` (where an unseen obstacle probably goes on)."""
        self._provisional = self._checked_marks(points)
        self._invalidate()

    def drop_provisional_marks(self) -> bool:
        """Forget the provisional marks; True when there were any (the costs then changed)."""
        had = len(self._provisional) > 0
        self._provisional = np.zeros((0, 2))
        if had:
            self._invalidate()
        return had

    def _checked_marks(self, points: ArrayLike) -> NDArray[np.float64]:
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        if not np.isfinite(p).all():
            raise ValueError("mark_points needs finite points")
        if p.size:
            self._obstacles.grow_to_include(p, margin=0.5)
            _align(self._static, self._obstacles)
        return p

    @property
    def marks(self) -> NDArray[np.float64]:
        """``(N, 2)`` the points of the mark layer, metres, map frame (provisional ones aside)."""
        return self._marks.copy()

    @property
    def provisional_marks(self) -> NDArray[np.float64]:
        """``(N, 2)`` the provisional marks, metres, map frame."""
        return self._provisional.copy()

    def clear_marks(self) -> None:
        """Forget the mark layer, provisional marks included."""
        self._marks = np.zeros((0, 2))
        self._provisional = np.zeros((0, 2))
        self._invalidate()

    def clear_obstacle_layer(self) -> None:
        """Forget everything the obstacle layer has seen (Nav2's clear-costmap recovery)."""
        self._obstacles.logodds[:] = 0.0
        self._invalidate()

    def _invalidate(self) -> None:
        self._cost = None
        self._distance = None

    # ----------------------------------------------------------------- geometry
    @property
    def resolution(self) -> float:
        return self._static.resolution

    @property
    def origin(self) -> tuple[float, float]:
        return self._static.origin

    @property
    def shape(self) -> tuple[int, int]:
        return self._static.shape

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return self._static.bounds

    def world_to_cell(self, points: ArrayLike) -> NDArray[np.int64]:
        """``(N, 2)`` map points (m) to ``(N, 2)`` cells ``(row, col)`` (may lie outside)."""
        return self._static.world_to_cell(points)

    def cell_to_world(self, cells: ArrayLike) -> NDArray[np.float64]:
        """``(N, 2)`` cells ``(row, col)`` to the ``(N, 2)`` map points of their centres (m)."""
        return self._static.cell_to_world(cells)

    def contains(self, cells: ArrayLike) -> NDArray[np.bool_]:
        return self._static.contains(cells)

    # ----------------------------------------------------------------- costs
    def lethal_mask(self) -> NDArray[np.bool_]:
        """``(rows, cols)``: True where either layer says occupied, or a mark lies."""
        lethal = self._static.occupied_mask() | self._obstacles.occupied_mask()
        cells = self._mark_cells()
        lethal[cells[:, 0], cells[:, 1]] = True
        return lethal

    def _mark_cells(self) -> NDArray[np.int64]:
        """``(M, 2)`` the cells under the marks, provisional ones included, inside the grid."""
        cells = self.world_to_cell(np.vstack((self._marks, self._provisional)))
        return cells[self.contains(cells)]

    def known_mask(self) -> NDArray[np.bool_]:
        """``(rows, cols)``: True where either layer has seen the cell."""
        known = self._static.known_mask() | self._obstacles.known_mask()
        cells = self._mark_cells()
        known[cells[:, 0], cells[:, 1]] = True
        return known

    @property
    def distance(self) -> NDArray[np.float64]:
        """``(rows, cols)`` distance (m) from each cell centre to the nearest lethal cell centre
        (``inf`` when there is none)."""
        if self._distance is None:
            self._compute()
        assert self._distance is not None
        return self._distance

    @property
    def cost(self) -> NDArray[np.uint8]:
        """``(rows, cols)`` ``uint8`` costs on Nav2's scale (module docs). Read-only."""
        if self._cost is None:
            self._compute()
        assert self._cost is not None
        return self._cost

    def _compute(self) -> None:
        p = self.params
        lethal = self.lethal_mask()
        if lethal.any():
            d = ndimage.distance_transform_edt(~lethal) * self.resolution
        else:
            d = np.full(self.shape, np.inf)
        with np.errstate(over="ignore"):
            decay = np.floor(MAX_NON_OBSTACLE * np.exp(-p.cost_scaling * np.maximum(d - p.robot_radius, 0.0)))
        cost = np.where(d <= p.inflation_radius, decay, 0.0).astype(np.uint8)
        cost[d <= p.robot_radius] = INSCRIBED
        cost[lethal] = LETHAL
        unknown = ~self.known_mask()
        if p.unknown == "lethal":
            cost[unknown & ~lethal] = UNKNOWN
        elif p.unknown == "penalized":
            sel = unknown & (cost < INSCRIBED)
            cost[sel] = np.maximum(cost[sel], np.uint8(p.unknown_cost))
        cost.setflags(write=False)
        d.setflags(write=False)
        self._cost = cost
        self._distance = d

    def traversable_mask(self) -> NDArray[np.bool_]:
        """``(rows, cols)``: True where the robot's centre may be (cost below ``INSCRIBED``)."""
        return self.cost < INSCRIBED

    def cost_at(self, points: ArrayLike) -> NDArray[np.int64]:
        """Costs under ``(N, 2)`` map points; points outside the map get ``UNKNOWN`` (or 0 under
        the ``"free"`` policy)."""
        cells = self.world_to_cell(points)
        inside = self.contains(cells)
        outside_cost = 0 if self.params.unknown == "free" else (
            UNKNOWN if self.params.unknown == "lethal" else self.params.unknown_cost)
        out = np.full(cells.shape[0], outside_cost, dtype=np.int64)
        out[inside] = self.cost[cells[inside, 0], cells[inside, 1]]
        return out

    def distance_at(self, points: ArrayLike) -> NDArray[np.float64]:
        """Distance (m) to the nearest lethal cell under ``(N, 2)`` map points (``inf`` outside)."""
        cells = self.world_to_cell(points)
        inside = self.contains(cells)
        out = np.full(cells.shape[0], np.inf)
        out[inside] = self.distance[cells[inside, 0], cells[inside, 1]]
        return out
