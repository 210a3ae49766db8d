"""Frontier-based exploration (Yamauchi 1997).

A *frontier cell* is a known-free cell (log-odds below 0 and not occupied) with an unknown
4-neighbour. :func:`find_frontiers` groups them into 8-connected clusters
(``scipy.ndimage.label``) and keeps those of at least ``min_size`` cells.

:class:`FrontierExplorer` builds a map from the scans it is given and drives to frontiers
until none is left, as a non-blocking state machine (``tick`` once per control step):

1. **sweep**: turn 360 degrees in place (at the start and on arrival at each frontier), so
   the 240-degree laser sees all around;
2. **select**: one Dijkstra expansion from the robot over the costmap gives the path cost to
   every cell; a frontier's target is its reachable cell nearest to the cluster centroid (or,
   when no cell of the cluster can be entered, the reachable cell within ``approach_radius``
   of the centroid cheapest to reach). The frontier with the lowest
   ``path_cost - gain_weight * frontier_length`` wins: a long frontier (much unknown space
   behind it) is worth a longer drive. Frontiers with no reachable target are marked
   *unreachable* and never retried (unless the costmap's provisional marks were in the way:
   with none left to try, those are dropped and the frontiers judged again);
3. **travel** there with a :class:`~seeknav.planning.navigator.Navigator`. If the frontier
   disappears on the way (seen from afar), select again; if navigation fails, mark the target
   unreachable; a target the robot reached (and swept from) is marked *visited*, so a
   frontier that cannot be resolved from there is not retried;
4. **done** when no frontier is left to try.

Coverage (known-free and known area of the map, m^2) is recorded after every scan.

The map frame is the frame of the poses given: a caller that localizes with odometry gives
``map_T_base = map_T_odom @ odom_T_base``.

References
----------
B. Yamauchi, "A frontier-based approach for autonomous exploration", IEEE CIRA 1997.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from seeknav.geometry import Pose2
from seeknav.planning.behaviors import Spin
from seeknav.planning.costmap import INSCRIBED, Costmap, CostmapParams
from seeknav.planning.follower import STOP, PurePursuitParams, VelocityCommand
from seeknav.planning.grid_search import cost_to_go
from seeknav.planning.navigator import Navigator, NavigatorParams
from seeknav.planning.planners import escape_costs
from seeknav.sensors.laser import LaserScan
from seeknav.slam.grid import OccupancyGrid

__all__ = ["Frontier", "find_frontiers", "frontier_mask", "ExplorationParams", "FrontierExplorer", "ExploreTick",
           "CoverageSample"]

_FOUR = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)
_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True, slots=True, eq=False)
class Frontier:
    """One cluster of frontier cells.

    Attributes
    ----------
    cells
        ``(K, 2)`` cells ``(row, col)`` of the grid the frontier was found on.
    centroid
        ``(2,)`` mean position of the cells, metres, map frame.
    length
        ``K * resolution``, metres: a measure of the unknown space behind it.
    """

    cells: NDArray[np.int64]
    centroid: NDArray[np.float64]
    length: float

    @property
    def size(self) -> int:
        return int(self.cells.shape[0])


def frontier_mask(grid: OccupancyGrid) -> NDArray[np.bool_]:
    """``(rows, cols)``: True on the frontier cells of ``grid`` (free, with an unknown 4-neighbour).

    Cells outside the grid count as unknown (a map that ends at a free cell has a frontier there).
    """
    known = grid.known_mask()
    free = known & (grid.logodds < 0) & ~grid.occupied_mask()
    unknown = np.pad(~known, 1, constant_values=True)
    near_unknown = ndimage.binary_dilation(unknown, structure=_FOUR)[1:-1, 1:-1]
    return free & near_unknown


def find_frontiers(grid: OccupancyGrid, *, min_size: int = 5) -> list[Frontier]:
    """The frontiers of ``grid`` with at least ``min_size`` cells, largest first.

    Parameters
    ----------
    grid
        The map (not changed).
    min_size
        Smallest cluster kept, cells (smaller ones are noise: gaps between beams).

    Returns
    -------
    list of Frontier

    Examples
    --------
    >>> occ = -np.ones((10, 10)); occ[:, :5] = 100; occ[1:9, 1:5] = 0  # walls, free, unknown
    >>> fs = find_frontiers(OccupancyGrid.from_occupancy(occ, resolution=0.1), min_size=3)
    >>> [(f.size, round(float(f.centroid[0]), 2)) for f in fs]
    [(8, 0.45)]
    """
    if min_size < 1:
        raise ValueError(f"min_size must be >= 1, got {min_size}")
    mask = frontier_mask(grid)
    labels, n = ndimage.label(mask, structure=_EIGHT)
    if n == 0:
        return []
    rows, cols = np.nonzero(labels)
    ids = labels[rows, cols]
    order = np.argsort(ids, kind="stable")
    rows, cols, ids = rows[order], cols[order], ids[order]
    splits = np.flatnonzero(np.diff(ids)) + 1
    out: list[Frontier] = []
    for r, c in zip(np.split(rows, splits), np.split(cols, splits)):
        if r.size < min_size:
            continue
        cells = np.column_stack((r, c)).astype(np.int64)
        centroid = grid.cell_to_world(cells).mean(axis=0)
        out.append(Frontier(cells=cells, centroid=centroid, length=r.size * grid.resolution))
    out.sort(key=lambda f: -f.size)
    return out


@dataclass(frozen=True, slots=True)
class ExplorationParams:
    """Options of :class:`FrontierExplorer` (SI units).

    Parameters
    ----------
    min_frontier_size
        Smallest frontier kept, cells.
    gain_weight
        Metres of path a metre of frontier is worth in the selection cost.
    approach_radius
        How far from a frontier's centroid its target may be when no frontier cell can be
        entered, metres.
    mark_radius
        Targets within this distance of an unreachable or visited mark are not tried again, m.
    arrive_tolerance
        Goal tolerance when driving to a frontier, metres.
    sweep
        Turn 360 degrees at the start and on arrival at each frontier.
    sweep_turn_rate
        Turn rate of the sweep, rad/s.
    recheck_period
        How often the frontier being approached is checked for still existing, seconds.
    """

    min_frontier_size: int = 6
    gain_weight: float = 0.5
    approach_radius: float = 0.5
    mark_radius: float = 0.35
    arrive_tolerance: float = 0.25
    sweep: bool = True
    sweep_turn_rate: float = 0.8
    recheck_period: float = 1.0


@dataclass(frozen=True, slots=True)
class CoverageSample:
    """Map coverage at one time: known-free and known area of the map, m^2."""

    stamp: float
    free_m2: float
    known_m2: float


@dataclass(frozen=True, slots=True)
class ExploreTick:
    """One explorer tick: the status, the command to send, the state and the current target."""

    status: Literal["running", "done"]
    command: VelocityCommand
    state: str
    target: NDArray[np.float64] | None = None


class FrontierExplorer:
    """Explore by driving to frontiers until none is left (module docs).

    Parameters
    ----------
    resolution
        Cell size of the map the explorer builds, metres.
    costmap
        Robot radius, inflation (the unknown-space policy is forced to ``"lethal"``: the
        explorer only drives through space it has seen).
    params
        Frontier selection and sweeps.
    navigator, follower
        Options of the navigator that drives to each frontier (its goal tolerance is replaced
        by ``params.arrive_tolerance``).
    planner
        Name of the global planner.
    """

    def __init__(
        self,
        *,
        resolution: float = 0.05,
        costmap: CostmapParams = CostmapParams(),
        params: ExplorationParams = ExplorationParams(),
        navigator: NavigatorParams = NavigatorParams(),
        follower: PurePursuitParams = PurePursuitParams(),
        planner: str = "astar",
    ) -> None:
        from dataclasses import replace

        self.params = params
        self.map = OccupancyGrid(resolution=resolution, origin=(0.0, 0.0), shape=(1, 1))
        self._started = False
        self.costmap = Costmap(self.map, params=replace(costmap, unknown="lethal"))
        self.navigator = Navigator(self.costmap, planner=planner, follower=follower,
                                   params=replace(navigator, goal_tolerance=params.arrive_tolerance))
        self.state = "sweeping" if params.sweep else "selecting"
        self.target: NDArray[np.float64] | None = None
        self.frontiers: list[Frontier] = []
        self.unreachable: list[NDArray[np.float64]] = []
        self.visited: list[NDArray[np.float64]] = []
        self.coverage: list[CoverageSample] = []
        self.targets: list[tuple[float, NDArray[np.float64]]] = []
        self._sweep: Spin | None = None
        self._t_check = -math.inf
        self._cost_weight = float(getattr(self.navigator.planner, "cost_weight", 3.0))

    @property
    def done(self) -> bool:
        return self.state == "done"

    # ----------------------------------------------------------------- the tick
    def tick(
        self,
        *,
        now: float,
        map_T_base: Pose2,
        scan: LaserScan | None = None,
        map_T_laser: Pose2 | None = None,
        v_now: float = 0.0,
    ) -> ExploreTick:
        """One control step; never blocks (see :meth:`Navigator.tick` for the arguments)."""
        if scan is not None:
            if map_T_laser is None:
                raise ValueError("a scan needs its map_T_laser")
            if not self._started:
                self.map.origin = (map_T_base.x, map_T_base.y)
                self._started = True
            self.map.integrate_scan(scan, map_T_laser)
            self.costmap.set_static(self.map)
            known = self.map.known_mask()
            free = known & (self.map.logodds < 0)
            a = self.map.resolution ** 2
            self.coverage.append(CoverageSample(now, float(free.sum() * a), float(known.sum() * a)))
        if not self._started:
            return ExploreTick("running", STOP, "waiting")
        if self.state == "done":
            return ExploreTick("done", STOP, "done")
        if self.state == "sweeping":
            if self._sweep is None:
                self._sweep = Spin(turn_rate=self.params.sweep_turn_rate)
                self._sweep.start(map_T_base, now)
            status, cmd = self._sweep.tick(map_T_base, now)
            if status == "running":
                return ExploreTick("running", cmd, "sweeping", self.target)
            self._sweep = None
            if self.target is not None:
                self.visited.append(self.target)  # been there, looked around: never again
            self.state = "selecting"
        if self.state == "selecting":
            target = self._select(map_T_base)
            if target is None:
                self.state = "done"
                self.target = None
                return ExploreTick("done", STOP, "done")
            self.target = target
            self.targets.append((now, target))
            self.navigator.set_goal(target, now=now)
            self._t_check = now
            self.state = "travelling"
        # travelling
        assert self.target is not None
        tick = self.navigator.tick(now=now, map_T_base=map_T_base, scan=scan, map_T_laser=map_T_laser, v_now=v_now)
        if tick.status == "succeeded":
            if self.params.sweep:
                self.state = "sweeping"
                return ExploreTick("running", STOP, "sweeping", self.target)
            self.visited.append(self.target)
            self.state = "selecting"
            return ExploreTick("running", STOP, "selecting", self.target)
        if tick.status == "failed":
            self.unreachable.append(self.target)
            self.state = "selecting"
            return ExploreTick("running", STOP, "selecting", self.target)
        # a recovery runs to its end (a robot backing away from a pane it touched that turned to
        # a new target where it stood touched the pane again): the frontier is checked after
        if now - self._t_check >= self.params.recheck_period and self.navigator.state != "recovering":
            self._t_check = now
            if not self._frontier_near(self.target):
                self.navigator.cancel()
                self.state = "selecting"
                return ExploreTick("running", STOP, "selecting", self.target)
        return ExploreTick("running", tick.command, "travelling", self.target)

    # ----------------------------------------------------------------- selection
    def _marked(self, xy: NDArray[np.float64]) -> bool:
        r = self.params.mark_radius
        return any(math.dist(xy, m) < r for m in self.unreachable + self.visited)

    def _frontier_near(self, xy: NDArray[np.float64]) -> bool:
        """True while a frontier cell (of a kept cluster) lies within ``approach_radius`` of ``xy``."""
        fs = find_frontiers(self.map, min_size=self.params.min_frontier_size)
        r = self.params.approach_radius
        for f in fs:
            if (np.linalg.norm(self.map.cell_to_world(f.cells) - xy, axis=1) <= r).any():
                return True
        return False

    def _select(self, map_T_base: Pose2) -> NDArray[np.float64] | None:
        """The next target; where none is left with the costmap's provisional marks
        (:meth:`~seeknav.planning.costmap.Costmap.set_provisional_marks`), they are dropped and
        the frontiers judged again. Frontiers found unreachable are kept as such (never retried)
        only when judged without provisional marks."""
        sure = len(self.costmap.provisional_marks) == 0
        target = self._select_on(map_T_base, keep_unreachable=sure)
        if target is None and not sure and self.costmap.drop_provisional_marks():
            target = self._select_on(map_T_base, keep_unreachable=True)
        return target

    def _select_on(self, map_T_base: Pose2, *, keep_unreachable: bool) -> NDArray[np.float64] | None:
        p = self.params
        cm = self.costmap
        self.frontiers = find_frontiers(self.map, min_size=p.min_frontier_size)
        if not self.frontiers:
            return None
        cost = cm.cost
        start = cm.world_to_cell(map_T_base.translation)[0]
        if not cm.contains(start[None])[0]:
            return None
        dist = cost_to_go(escape_costs(cm, start), start, cost_weight=self._cost_weight) * cm.resolution
        if np.isfinite(dist).sum() < 20:
            return None  # the robot is boxed in: nothing can be judged from here
        best: tuple[float, NDArray[np.float64]] | None = None
        rows, cols = cost.shape
        for f in self.frontiers:
            if self._marked(f.centroid):
                continue
            cells = f.cells
            d = dist[cells[:, 0], cells[:, 1]]
            ok = np.isfinite(d) & (cost[cells[:, 0], cells[:, 1]] < INSCRIBED)
            target_cell = None
            if ok.any():
                cand = cells[ok]
                centre = cm.world_to_cell(f.centroid)[0]
                target_cell = cand[np.argmin(np.hypot(*(cand - centre).T))]
            else:
                centre = cm.world_to_cell(f.centroid)[0]
                k = int(math.ceil(p.approach_radius / cm.resolution))
                r0, r1 = max(0, centre[0] - k), min(rows, centre[0] + k + 1)
                c0, c1 = max(0, centre[1] - k), min(cols, centre[1] + k + 1)
                window = dist[r0:r1, c0:c1]
                if window.size and np.isfinite(window).any():
                    rr, cc = np.unravel_index(np.argmin(window), window.shape)
                    target_cell = np.array([r0 + rr, c0 + cc])
            if target_cell is None:
                if keep_unreachable:
                    self.unreachable.append(f.centroid)
                continue
            xy = cm.cell_to_world(target_cell)[0]
            if self._marked(xy):
                continue
            score = float(dist[target_cell[0], target_cell[1]]) - p.gain_weight * f.length
            if best is None or score < best[0]:
                best = (score, xy)
        return None if best is None else best[1]
