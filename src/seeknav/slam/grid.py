"""Occupancy grids in log-odds, laser ray tracing into them, and the likelihood field.

The grid is the map of grid SLAM and of the planners. Cell ``(row, col)`` covers the square
``[x0 + col * res, x0 + (col + 1) * res) x [y0 + row * res, y0 + (row + 1) * res)`` of the
``map`` frame: rows grow with y, as ROS ``nav_msgs/OccupancyGrid`` stores them (row 0 is
the bottom of the map, at the grid's origin).

Scans are integrated with the inverse sensor model of Thrun et al., *Probabilistic
Robotics* (9.2): along each beam the cells before the end point become more likely free,
the end cell more likely occupied; a beam with no return (``+inf`` or beyond
``range_max``) only clears, up to ``max_clear_range``. Invalid readings (NaN, 0, below
``range_min``) change nothing. The grid grows when a scan reaches beyond it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from seeknav.geometry import Pose2
from seeknav.limits import check_cells
from seeknav.sensors.laser import LaserScan

__all__ = ["OccupancyGrid", "LogOddsModel", "logit", "FREE", "OCCUPIED", "UNKNOWN"]

FREE = 0
"""ROS occupancy value of a free cell."""
OCCUPIED = 100
"""ROS occupancy value of an occupied cell."""
UNKNOWN = -1
"""ROS occupancy value of a cell never seen."""


def logit(p: float) -> float:
    """The log-odds ``log(p / (1 - p))`` of a probability in (0, 1)."""
    return math.log(p / (1.0 - p))


@dataclass(frozen=True, slots=True)
class LogOddsModel:
    """The inverse sensor model: log-odds increments and bounds.

    ``p_hit`` and ``p_miss`` are the occupancy probabilities that one beam ending in a cell,
    or passing through it, implies; ``clamp`` bounds the log-odds so the map can still change.
    """

    p_hit: float = 0.7
    p_miss: float = 0.4
    clamp: tuple[float, float] = (-4.0, 4.0)
    free_below: float = 0.3
    occupied_above: float = 0.65

    @property
    def l_hit(self) -> float:
        return logit(self.p_hit)

    @property
    def l_miss(self) -> float:
        return logit(self.p_miss)


@numba.njit(cache=True, nogil=True)
def _trace(
    logodds: NDArray[np.float32],
    c0: float,
    r0: float,
    cols: NDArray[np.float64],
    rows: NDArray[np.float64],
    hit: NDArray[np.bool_],
    l_hit: float,
    l_miss: float,
    lo: float,
    hi: float,
) -> None:
    """Bresenham from the sensor cell to each end cell (continuous cell coordinates)."""
    n_rows, n_cols = logodds.shape
    x0 = int(math.floor(c0))
    y0 = int(math.floor(r0))
    for k in range(cols.shape[0]):
        x1 = int(math.floor(cols[k]))
        y1 = int(math.floor(rows[k]))
        dx = abs(x1 - x0)
        dy = -abs(y1 - y0)
        sx = 1 if x0 < x1 else -1
        sy = 1 if y0 < y1 else -1
        err = dx + dy
        x = x0
        y = y0
        while x != x1 or y != y1:
            if 0 <= x < n_cols and 0 <= y < n_rows:
                v = logodds[y, x] + l_miss
                logodds[y, x] = lo if v < lo else v
            e2 = 2 * err
            if e2 >= dy:
                err += dy
                x += sx
            if e2 <= dx:
                err += dx
                y += sy
        if 0 <= x1 < n_cols and 0 <= y1 < n_rows:
            v = logodds[y1, x1] + (l_hit if hit[k] else l_miss)
            if v > hi:
                v = hi
            elif v < lo:
                v = lo
            logodds[y1, x1] = v


class OccupancyGrid:
    """A log-odds occupancy grid of the plane.

    Parameters
    ----------
    resolution
        Cell size, metres.
    origin
        ``(x, y)`` of the lower-left corner of cell ``(0, 0)`` in the map frame, metres.
    shape
        ``(rows, cols)``.
    model
        The inverse sensor model.

    Examples
    --------
    >>> grid = OccupancyGrid(resolution=0.05, origin=(-1.0, -1.0), shape=(40, 40))
    >>> grid.world_to_cell(np.array([[0.0, 0.0]]))
    array([[20, 20]])
    """

    def __init__(
        self,
        *,
        resolution: float,
        origin: tuple[float, float] = (0.0, 0.0),
        shape: tuple[int, int] = (1, 1),
        model: LogOddsModel | None = None,
    ) -> None:
        if not resolution > 0:
            raise ValueError(f"resolution must be > 0, got {resolution}")
        rows, cols = int(shape[0]), int(shape[1])
        if rows < 1 or cols < 1:
            raise ValueError(f"shape must be positive, got {shape}")
        check_cells(rows, cols, field="grid")
        self.resolution = float(resolution)
        self.origin = (float(origin[0]), float(origin[1]))
        self.model = model or LogOddsModel()
        self.logodds = np.zeros((rows, cols), dtype=np.float32)

    # ----------------------------------------------------------------- construction
    @classmethod
    def covering(
        cls, bounds: tuple[float, float, float, float], *, resolution: float, model: LogOddsModel | None = None
    ) -> "OccupancyGrid":
        """An empty grid covering ``(xmin, ymin, xmax, ymax)``."""
        xmin, ymin, xmax, ymax = bounds
        cols = max(1, math.ceil((xmax - xmin) / resolution))
        rows = max(1, math.ceil((ymax - ymin) / resolution))
        return cls(resolution=resolution, origin=(xmin, ymin), shape=(rows, cols), model=model)

    @classmethod
    def from_occupancy(
        cls, values: ArrayLike, *, resolution: float, origin: tuple[float, float] = (0.0, 0.0),
        model: LogOddsModel | None = None,
    ) -> "OccupancyGrid":
        """A grid from ROS occupancy values (-1 unknown, 0..100), rows growing with y."""
        occ = np.asarray(values)
        if occ.ndim != 2:
            raise ValueError(f"occupancy values must be 2-D, got shape {occ.shape}")
        grid = cls(resolution=resolution, origin=origin, shape=occ.shape, model=model)
        p = np.clip(occ.astype(np.float64) / 100.0, 0.01, 0.99)
        lo, hi = grid.model.clamp
        grid.logodds[:] = np.where(occ < 0, 0.0, np.clip(np.log(p / (1 - p)), lo, hi))
        return grid

    def copy(self) -> "OccupancyGrid":
        out = OccupancyGrid(resolution=self.resolution, origin=self.origin, shape=self.shape, model=self.model)
        out.logodds[:] = self.logodds
        return out

    # ----------------------------------------------------------------- geometry
    @property
    def shape(self) -> tuple[int, int]:
        return self.logodds.shape  # type: ignore[return-value]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the grid, metres."""
        rows, cols = self.shape
        x0, y0 = self.origin
        return (x0, y0, x0 + cols * self.resolution, y0 + rows * self.resolution)

    def world_to_cell(self, points: ArrayLike) -> NDArray[np.int64]:
        """``(N, 2)`` map points to ``(N, 2)`` integer cells ``(row, col)`` (may lie outside)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        col = np.floor((p[:, 0] - self.origin[0]) / self.resolution).astype(np.int64)
        row = np.floor((p[:, 1] - self.origin[1]) / self.resolution).astype(np.int64)
        return np.column_stack((row, col))

    def cell_to_world(self, cells: ArrayLike) -> NDArray[np.float64]:
        """``(N, 2)`` cells ``(row, col)`` to the ``(N, 2)`` map points of their centres."""
        c = np.asarray(cells, dtype=float).reshape(-1, 2)
        x = self.origin[0] + (c[:, 1] + 0.5) * self.resolution
        y = self.origin[1] + (c[:, 0] + 0.5) * self.resolution
        return np.column_stack((x, y))

    def contains(self, cells: ArrayLike) -> NDArray[np.bool_]:
        c = np.asarray(cells).reshape(-1, 2)
        rows, cols = self.shape
        return (c[:, 0] >= 0) & (c[:, 0] < rows) & (c[:, 1] >= 0) & (c[:, 1] < cols)

    def grow_to_include(self, points: ArrayLike, *, margin: float = 2.0) -> None:
        """Enlarge the grid (keeping its content) so that ``(N, 2)`` points fall inside it."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        if p.size == 0:
            return
        xmin, ymin, xmax, ymax = self.bounds
        lo = p.min(axis=0)
        hi = p.max(axis=0)
        if lo[0] >= xmin and lo[1] >= ymin and hi[0] < xmax and hi[1] < ymax:
            return
        res = self.resolution
        add_left = max(0, math.ceil((xmin - lo[0] + margin) / res)) if lo[0] < xmin else 0
        add_bottom = max(0, math.ceil((ymin - lo[1] + margin) / res)) if lo[1] < ymin else 0
        add_right = max(0, math.ceil((hi[0] - xmax + margin) / res)) if hi[0] >= xmax else 0
        add_top = max(0, math.ceil((hi[1] - ymax + margin) / res)) if hi[1] >= ymax else 0
        rows, cols = self.shape
        check_cells(rows + add_bottom + add_top, cols + add_left + add_right, field="grid")
        self.logodds = np.pad(self.logodds, ((add_bottom, add_top), (add_left, add_right)))
        self.origin = (self.origin[0] - add_left * res, self.origin[1] - add_bottom * res)

    # ----------------------------------------------------------------- updates
    def integrate_scan(
        self, scan: LaserScan, map_T_laser: Pose2, *, max_clear_range: float | None = None
    ) -> None:
        """Trace one scan taken from ``map_T_laser`` into the grid.

        Valid readings mark their end cell occupied and the cells before it free; no-return
        readings clear up to ``max_clear_range`` (default: the scan's ``range_max``, capped at
        10 m); other invalid readings are ignored.
        """
        valid = scan.valid_mask()
        no_return = scan.no_return_mask()
        clear = min(scan.range_max, 10.0) if max_clear_range is None else float(max_clear_range)
        use = valid | (no_return & (clear > 0))
        if not use.any():
            return
        r = np.where(valid, scan.ranges, clear)[use]
        a = scan.angles[use]
        ends = map_T_laser.transform_points(np.column_stack((r * np.cos(a), r * np.sin(a))))
        self.grow_to_include(np.vstack((ends, [[map_T_laser.x, map_T_laser.y]])))
        res = self.resolution
        x0, y0 = self.origin
        lo, hi = self.model.clamp
        _trace(
            self.logodds,
            (map_T_laser.x - x0) / res,
            (map_T_laser.y - y0) / res,
            (ends[:, 0] - x0) / res,
            (ends[:, 1] - y0) / res,
            valid[use],
            self.model.l_hit,
            self.model.l_miss,
            lo,
            hi,
        )

    # ----------------------------------------------------------------- views
    def probability(self) -> NDArray[np.float64]:
        """``(rows, cols)`` occupancy probabilities (0.5 where unknown)."""
        return 1.0 / (1.0 + np.exp(-self.logodds.astype(np.float64)))

    def known_mask(self) -> NDArray[np.bool_]:
        """True for cells that some beam touched."""
        return self.logodds != 0.0

    def occupied_mask(self) -> NDArray[np.bool_]:
        return self.probability() > self.model.occupied_above

    def free_mask(self) -> NDArray[np.bool_]:
        return self.known_mask() & (self.probability() < self.model.free_below)

    def to_occupancy(self) -> NDArray[np.int8]:
        """ROS ``nav_msgs/OccupancyGrid`` values: -1 unknown, 0..100 occupancy percent."""
        occ = np.round(self.probability() * 100.0).astype(np.int8)
        occ[~self.known_mask()] = UNKNOWN
        return occ

    def likelihood_field(self, *, sigma: float = 0.1, max_distance: float = 1.0) -> NDArray[np.float64]:
        """Per cell, ``exp(-d^2 / (2 sigma^2))`` with ``d`` the distance (m) to the nearest
        occupied cell, capped at ``max_distance`` (Thrun et al. 6.4): the endpoint model that
        scan matchers and particle weights use."""
        occupied = self.occupied_mask()
        if not occupied.any():
            return np.zeros(self.shape)
        d = ndimage.distance_transform_edt(~occupied) * self.resolution
        d = np.minimum(d, max_distance)
        return np.exp(-0.5 * (d / sigma) ** 2)

    def distance_field(self) -> NDArray[np.float64]:
        """Per cell, the distance (m) to the nearest occupied cell (``inf`` when none)."""
        occupied = self.occupied_mask()
        if not occupied.any():
            return np.full(self.shape, np.inf)
        return ndimage.distance_transform_edt(~occupied) * self.resolution
