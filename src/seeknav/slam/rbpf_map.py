"""The maps of a particle filter's particles as copy-on-write tiles of one shared pool.

A Rao-Blackwellized particle filter for grid SLAM (Grisetti et al. 2007) carries one occupancy
grid per particle. Copying every grid at every resampling costs ``N`` full maps of memory and
time; most of a particle's map, though, is the same as its siblings': they descend from one
ancestor and differ only where they have seen something since they split.

:class:`SharedTileMaps` keeps all ``N`` maps as square tiles of ``T x T`` log-odds cells in one
pool, ``pool[tile, channel, row, col]`` (``float32``; the channels are the log-odds and, as
GMapping keeps them, the sum and count of the beam end points that hit each cell). Each particle has a small table of tile indices
``table[particle, tile_row, tile_col]`` (``int32``, ``-1`` for a tile that no beam has touched:
unknown, log-odds 0). A tile may be listed by several particles; ``refcount[tile]`` counts them.

- **Resampling** copies tables, not tiles: the new particle ``i`` takes ``table[indices[i]]``;
  reference counts are recounted and tiles nobody lists return to the free list. Cost:
  ``N x tiles_in_table x 4`` bytes, no cell is copied.
- **Writing** a cell (ray tracing a scan) first makes its tile private: a tile listed by more
  than one particle is copied into a free tile (copy on write), a missing tile is taken from
  the free list zero-filled. Only the tiles a scan touches are ever copied.

Memory: ``distinct_tiles x 4 x T^2 x 4`` bytes for the cells, plus ``N x tile_rows x tile_cols x 4``
for the tables. Right after a resampling the ``N`` maps cost one map plus the tables; between
resamplings each particle adds at most the tiles its scans touched (a few per scan for a
4 m scanner with 1.6 m tiles); tiles of lineages that die are reused. Compare
:meth:`SharedTileMaps.memory` with ``N x`` a dense map in :class:`TileMemory`.

The log-odds updates are those of :class:`~seeknav.slam.grid.OccupancyGrid` (the same
:class:`~seeknav.slam.grid.LogOddsModel`, the same Bresenham traversal as its ``_trace``
kernel), so :meth:`SharedTileMaps.grid` of one particle equals the dense grid the same scans
would give. ``_trace`` itself is not reused: it writes one dense array, and here every cell
write goes through the tile table and may have to copy the tile first.

References
----------
.. [1] G. Grisetti, C. Stachniss, W. Burgard, "Improved techniques for grid mapping with
   Rao-Blackwellized particle filters", IEEE Transactions on Robotics 23(1), 2007 (section V
   on the memory of the per-particle maps; GMapping shares them through a tree of scans).
.. [2] S. Thrun, W. Burgard, D. Fox, *Probabilistic Robotics*, MIT Press 2005, section 9.2
   (the log-odds inverse sensor model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from seeknav.slam.grid import LogOddsModel, OccupancyGrid

__all__ = ["SharedTileMaps", "TileMemory", "CHANNELS"]

LOGODDS, SUM_X, SUM_Y, HITS = 0, 1, 2, 3
CHANNELS = 4
"""Channels of a tile: log-odds, the sums of the hit end points' positions inside the cell
(cell units, x then y) and the number of hits (GMapping's per-cell mean hit point, which gives
the matcher sub-cell precision)."""


@dataclass(frozen=True, slots=True)
class TileMemory:
    """What the shared maps hold, in tiles and bytes.

    Attributes
    ----------
    particles
        Number of particle maps.
    distinct_tiles
        Tiles listed by at least one particle.
    listed_tiles
        Tiles summed over the particles' tables (what ``N`` private maps would need).
    pool_tiles
        Tiles allocated in the pool (in use or free).
    tile_bytes
        Bytes of one tile.
    table_bytes
        Bytes of all tile tables.
    pool_bytes
        Bytes of the pool (``pool_tiles x tile_bytes``).
    dense_bytes
        Bytes ``N`` dense ``float32`` grids of the tables' extent would take.
    """

    particles: int
    distinct_tiles: int
    listed_tiles: int
    pool_tiles: int
    tile_bytes: int
    table_bytes: int
    pool_bytes: int
    dense_bytes: int

    @property
    def in_use_bytes(self) -> int:
        """Bytes of the distinct tiles plus the tables."""
        return self.distinct_tiles * self.tile_bytes + self.table_bytes


# --------------------------------------------------------------------------- kernels
@numba.njit(cache=True, nogil=True, inline="always")
def tile_of(table, p, row, col, shift):  # pragma: no cover - jit
    """Pool index of the tile holding global cell ``(row, col)`` of map ``p``, -1 if none."""
    if row < 0 or col < 0:
        return -1
    tr = row >> shift
    tc = col >> shift
    if tr >= table.shape[1] or tc >= table.shape[2]:
        return -1
    return table[p, tr, tc]


@numba.njit(cache=True, nogil=True, inline="always")
def cell_value(pool, table, p, row, col, shift):  # pragma: no cover - jit
    """Log-odds of global cell ``(row, col)`` in particle ``p``'s map (0 where unknown)."""
    t = tile_of(table, p, row, col, shift)
    if t < 0:
        return 0.0
    mask = (1 << shift) - 1
    return pool[t, LOGODDS, row & mask, col & mask]


@numba.njit(cache=True, nogil=True, inline="always")
def cell_hit_mean(pool, table, p, row, col, shift):  # pragma: no cover - jit
    """Mean position of the beam end points that hit cell ``(row, col)``, in cell units inside
    the cell (``0.5, 0.5`` is its centre, also where no beam ended): ``(col_frac, row_frac)``."""
    t = tile_of(table, p, row, col, shift)
    if t < 0:
        return 0.5, 0.5
    mask = (1 << shift) - 1
    n = pool[t, HITS, row & mask, col & mask]
    if n <= 0.0:
        return 0.5, 0.5
    return pool[t, SUM_X, row & mask, col & mask] / n, pool[t, SUM_Y, row & mask, col & mask] / n


@numba.njit(cache=True, nogil=True)
def _writable(pool, table, refcount, free, n_free, p, tr, tc):  # pragma: no cover - jit
    """Index of a tile that particle ``p`` alone lists at ``(tr, tc)``: copy on write."""
    t = table[p, tr, tc]
    if t >= 0 and refcount[t] == 1:
        return t
    n_free[0] -= 1
    new = free[n_free[0]]
    if t >= 0:
        pool[new] = pool[t]
        refcount[t] -= 1
    else:
        pool[new] = 0.0
    refcount[new] = 1
    table[p, tr, tc] = new
    return new


@numba.njit(cache=True, nogil=True)
def _tiles_needed(table, refcount, p, c0, r0, cols, rows, shift):  # pragma: no cover - jit
    """Upper bound on the tiles particle ``p`` must allocate to trace these beams: the tiles of
    the beams' bounding box that are missing or shared."""
    cmin = c0
    cmax = c0
    rmin = r0
    rmax = r0
    for k in range(cols.shape[0]):
        cmin = min(cmin, cols[k])
        cmax = max(cmax, cols[k])
        rmin = min(rmin, rows[k])
        rmax = max(rmax, rows[k])
    need = 0
    for tr in range(int(math.floor(rmin)) >> shift, (int(math.floor(rmax)) >> shift) + 1):
        for tc in range(int(math.floor(cmin)) >> shift, (int(math.floor(cmax)) >> shift) + 1):
            t = table[p, tr, tc]
            if t < 0 or refcount[t] > 1:
                need += 1
    return need


@numba.njit(cache=True, nogil=True)
def _trace_tiles(pool, table, refcount, free, n_free, shift, poses, first, xs, ys, hit,
                 x0, y0, res, l_hit, l_miss, lo, hi):  # pragma: no cover - jit
    """Trace beams into particle maps ``first, first + 1, ...`` (Bresenham, as ``grid._trace``).

    ``poses`` are ``(N, 3)`` laser poses in the map frame, ``xs, ys`` the ``(B,)`` beam end
    points in the laser frame. Returns the first particle not traced (``N`` when all are): the
    caller grows the pool when the free tiles may not suffice and calls again from there.
    """
    n = poses.shape[0]
    nb = xs.shape[0]
    cols = np.empty(nb)
    rows = np.empty(nb)
    mask = (1 << shift) - 1
    for p in range(first, n):
        c, s = math.cos(poses[p, 2]), math.sin(poses[p, 2])
        c0 = (poses[p, 0] - x0) / res
        r0 = (poses[p, 1] - y0) / res
        for k in range(nb):
            cols[k] = (c * xs[k] - s * ys[k] + poses[p, 0] - x0) / res
            rows[k] = (s * xs[k] + c * ys[k] + poses[p, 1] - y0) / res
        if _tiles_needed(table, refcount, p, c0, r0, cols, rows, shift) > n_free[0]:
            return p
        xa = int(math.floor(c0))
        ya = int(math.floor(r0))
        for k in range(nb):
            x1 = int(math.floor(cols[k]))
            y1 = int(math.floor(rows[k]))
            dx = abs(x1 - xa)
            dy = -abs(y1 - ya)
            sx = 1 if xa < x1 else -1
            sy = 1 if ya < y1 else -1
            err = dx + dy
            x = xa
            y = ya
            last_tr = -1
            last_tc = -1
            t = -1
            while True:
                tr = y >> shift
                tc = x >> shift
                if tr != last_tr or tc != last_tc:
                    t = _writable(pool, table, refcount, free, n_free, p, tr, tc)
                    last_tr = tr
                    last_tc = tc
                if x == x1 and y == y1:
                    v = pool[t, LOGODDS, y & mask, x & mask] + (l_hit if hit[k] else l_miss)
                    if v > hi:
                        v = hi
                    elif v < lo:
                        v = lo
                    pool[t, LOGODDS, y & mask, x & mask] = v
                    if hit[k]:
                        pool[t, SUM_X, y & mask, x & mask] += cols[k] - x1
                        pool[t, SUM_Y, y & mask, x & mask] += rows[k] - y1
                        pool[t, HITS, y & mask, x & mask] += 1.0
                    break
                v = pool[t, LOGODDS, y & mask, x & mask] + l_miss
                pool[t, LOGODDS, y & mask, x & mask] = lo if v < lo else v
                e2 = 2 * err
                if e2 >= dy:
                    err += dy
                    x += sx
                if e2 <= dx:
                    err += dx
                    y += sy
    return n


# --------------------------------------------------------------------------- the maps
class SharedTileMaps:
    """``count`` occupancy grids (log-odds) sharing copy-on-write tiles.

    Parameters
    ----------
    count
        Number of maps (particles).
    resolution
        Cell size, metres.
    tile_size
        Cells per tile side; a power of two.
    model
        The inverse sensor model (increments and clamps), as :class:`OccupancyGrid` uses it.

    Notes
    -----
    Cell ``(row, col)`` covers ``[x0 + col res, x0 + (col + 1) res) x [y0 + row res, ...)``
    with ``(x0, y0)`` = :attr:`origin`, rows growing with y, as in :class:`OccupancyGrid`. The
    tables grow (by whole tiles, the origin moving left/down) to hold what is traced.

    Examples
    --------
    >>> maps = SharedTileMaps(count=3, resolution=0.1, tile_size=8)
    >>> poses = np.zeros((3, 3))
    >>> maps.integrate(poses, np.array([[0.5, 0.0]]), np.array([True]))  # a 0.5 m beam: one tile
    >>> m = maps.memory(); (m.distinct_tiles, m.listed_tiles)  # three private copies
    (3, 3)
    >>> maps.resample(np.array([0, 0, 0]))
    >>> m = maps.memory(); (m.distinct_tiles, m.listed_tiles)  # one tile, listed three times
    (1, 3)
    """

    def __init__(self, *, count: int, resolution: float, tile_size: int = 32,
                 model: LogOddsModel | None = None) -> None:
        if count < 1:
            raise ValueError(f"count must be >= 1, got {count}")
        if not resolution > 0:
            raise ValueError(f"resolution must be > 0, got {resolution}")
        if tile_size < 2 or tile_size & (tile_size - 1):
            raise ValueError(f"tile_size must be a power of two >= 2, got {tile_size}")
        self.count = int(count)
        self.resolution = float(resolution)
        self.tile_size = int(tile_size)
        self.shift = int(tile_size).bit_length() - 1
        self.model = model or LogOddsModel()
        self.origin = (0.0, 0.0)
        self._placed = False
        self.table = np.full((self.count, 1, 1), -1, dtype=np.int32)
        self.pool = np.zeros((0, CHANNELS, tile_size, tile_size), dtype=np.float32)
        self.refcount = np.zeros(0, dtype=np.int32)
        self._free = np.zeros(0, dtype=np.int32)
        self._n_free = np.zeros(1, dtype=np.int64)

    # ----------------------------------------------------------------- geometry
    @property
    def tile_metres(self) -> float:
        return self.tile_size * self.resolution

    def ensure_covers(self, xmin: float, ymin: float, xmax: float, ymax: float) -> None:
        """Grow the tables so that the box ``[xmin, xmax] x [ymin, ymax]`` (metres) lies inside."""
        tm = self.tile_metres
        if not self._placed:
            self.origin = (math.floor(xmin / tm) * tm, math.floor(ymin / tm) * tm)
            self._placed = True
        x0, y0 = self.origin
        _, n_tr, n_tc = self.table.shape
        left = max(0, math.ceil((x0 - xmin) / tm))
        bottom = max(0, math.ceil((y0 - ymin) / tm))
        right = max(0, math.floor((xmax - x0) / tm) + 1 - n_tc)
        top = max(0, math.floor((ymax - y0) / tm) + 1 - n_tr)
        if left or bottom or right or top:
            self.table = np.pad(self.table, ((0, 0), (bottom, top), (left, right)), constant_values=-1)
            self.origin = (x0 - left * tm, y0 - bottom * tm)

    # ----------------------------------------------------------------- pool
    def _grow_pool(self, extra: int) -> None:
        old = self.pool.shape[0]
        new = max(2 * old, old + int(extra), 64)
        pool = np.zeros((new, CHANNELS, self.tile_size, self.tile_size), dtype=np.float32)
        pool[:old] = self.pool
        self.pool = pool
        self.refcount = np.concatenate((self.refcount, np.zeros(new - old, dtype=np.int32)))
        self._rebuild_free()

    def _rebuild_free(self) -> None:
        free = np.flatnonzero(self.refcount == 0).astype(np.int32)[::-1]
        self._free = np.ascontiguousarray(free)
        self._n_free[0] = free.size

    # ----------------------------------------------------------------- filter operations
    def resample(self, indices: NDArray[np.integer]) -> None:
        """Particle ``i`` becomes a copy of particle ``indices[i]`` (tables copied, tiles shared)."""
        idx = np.asarray(indices, dtype=np.int64)
        if idx.shape != (self.count,) or (idx.size and (idx.min() < 0 or idx.max() >= self.count)):
            raise ValueError(f"indices must be {self.count} particle indices, got shape {idx.shape}")
        self.table = np.ascontiguousarray(self.table[idx])
        listed = self.table[self.table >= 0]
        self.refcount = np.bincount(listed, minlength=self.pool.shape[0]).astype(np.int32)
        self._rebuild_free()

    def integrate(self, map_T_laser: NDArray[np.float64], points: NDArray[np.float64],
                  hit: NDArray[np.bool_]) -> None:
        """Trace one scan into every particle's map.

        Parameters
        ----------
        map_T_laser
            ``(N, 3)`` laser pose ``x, y, theta`` of each particle in the map frame.
        points
            ``(B, 2)`` beam end points in the laser frame, metres.
        hit
            ``(B,)`` True where the beam hit something (the end cell becomes more occupied);
            False for a beam that only clears (no return, traced up to its end point).
        """
        poses = np.ascontiguousarray(map_T_laser, dtype=np.float64).reshape(self.count, 3)
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if pts.shape[0] == 0:
            return
        reach = float(np.sqrt((pts**2).sum(axis=1)).max()) + 2 * self.resolution
        self.ensure_covers(poses[:, 0].min() - reach, poses[:, 1].min() - reach,
                           poses[:, 0].max() + reach, poses[:, 1].max() + reach)
        m = self.model
        lo, hi = m.clamp
        xs = np.ascontiguousarray(pts[:, 0])
        ys = np.ascontiguousarray(pts[:, 1])
        hits = np.ascontiguousarray(hit, dtype=np.bool_)
        first = 0
        while first < self.count:
            first = _trace_tiles(self.pool, self.table, self.refcount, self._free, self._n_free,
                                 self.shift, poses, first, xs, ys, hits, self.origin[0],
                                 self.origin[1], self.resolution, m.l_hit, m.l_miss, lo, hi)
            if first < self.count:
                self._grow_pool(self.table.shape[1] * self.table.shape[2])

    # ----------------------------------------------------------------- views
    def grid(self, particle: int) -> OccupancyGrid:
        """Particle ``particle``'s map as a dense :class:`OccupancyGrid` (cropped to its tiles)."""
        table = self.table[particle]
        t = self.tile_size
        known = np.argwhere(table >= 0)
        if known.size == 0:
            return OccupancyGrid(resolution=self.resolution, origin=self.origin, shape=(1, 1), model=self.model)
        (r0, c0), (r1, c1) = known.min(axis=0), known.max(axis=0) + 1
        sub = table[r0:r1, c0:c1]
        tiles = np.where(sub[..., None, None] >= 0, self.pool[np.maximum(sub, 0), LOGODDS], np.float32(0.0))
        dense = tiles.transpose(0, 2, 1, 3).reshape((r1 - r0) * t, (c1 - c0) * t)
        origin = (self.origin[0] + c0 * self.tile_metres, self.origin[1] + r0 * self.tile_metres)
        grid = OccupancyGrid(resolution=self.resolution, origin=origin, shape=dense.shape, model=self.model)
        grid.logodds[:] = dense
        return grid

    def memory(self) -> TileMemory:
        """How many tiles and bytes the maps take, and what private dense maps would take."""
        listed = self.table[self.table >= 0]
        tile_bytes = CHANNELS * self.tile_size**2 * 4
        _, n_tr, n_tc = self.table.shape
        return TileMemory(
            particles=self.count,
            distinct_tiles=int(np.unique(listed).size),
            listed_tiles=int(listed.size),
            pool_tiles=int(self.pool.shape[0]),
            tile_bytes=tile_bytes,
            table_bytes=int(self.table.nbytes),
            pool_bytes=int(self.pool.nbytes),
            dense_bytes=self.count * n_tr * n_tc * tile_bytes,
        )
