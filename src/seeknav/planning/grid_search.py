"""Shortest paths on 8-connected cost grids: A* (Hart, Nilsson & Raphael 1968) and Dijkstra.

The search works on a ``(rows, cols)`` ``uint8`` cost grid on the scale of
:mod:`seeknav.planning.costmap`. Cells with cost ``>= blocked_from`` (``INSCRIBED`` by default)
cannot be entered. Moving from a cell into a neighbour costs the step length in cells
(1 straight, sqrt(2) diagonal) times ``1 + cost_weight * c / 252``, with ``c`` the cost of the
cell entered; path costs are reported in cells (multiply by the resolution for metres).

**Corner cutting.** A diagonal move is allowed only when *both* cells it passes between (the
two 4-neighbours it shares with the target) can be entered: the robot never squeezes
diagonally between two blocked cells nor clips the corner of one blocked cell. This matches
a plain Python 8-connected A* that checks the two side cells; it differs from
scikit-image's ``MCP`` (which lets diagonals cut corners), so MCP costs can be lower.

**Heuristic.** A* uses the octile distance ``max(dr, dc) + (sqrt(2) - 1) min(dr, dc)``, the
exact cost of the shortest move sequence on an empty grid. Every step costs at least its
length, so it is admissible and consistent: A* returns an optimal path, with the same cost as
Dijkstra. Ties in ``f = g + h`` go to the larger ``g`` (the node nearer the goal), which keeps
the number of expanded cells small on open ground.

**Open list.** A binary heap on arrays keyed on ``(f, h)``, with *decrease-key* through an
index array (each cell is in the heap at most once: a cheaper route to an open cell moves its
entry up instead of pushing a second one, so no outdated entries are popped; on the benchmark
grids lazy deletion popped about one stale entry per expansion). In front of it, a *plateau
stack*: a neighbour whose ``f`` equals the ``f`` of the last entry taken from the heap (within
``1e-9`` cells, for rounding) is as cheap as anything open, so, with a consistent heuristic,
expanding it next is still optimal; it goes on a LIFO stack that is emptied before the heap is
touched again (the last pushed, the deepest, first). On open ground most of A*'s expansions lie
on such plateaus, and they skip the heap. Dijkstra (no heuristic) never uses the stack. The
kernel is compiled with numba (``cache=True``), so only the first call in a fresh environment
pays the compilation.

References
----------
P. E. Hart, N. J. Nilsson, B. Raphael, "A formal basis for the heuristic determination of
minimum cost paths", IEEE Trans. Systems Science and Cybernetics 4(2), 1968.
E. W. Dijkstra, "A note on two problems in connexion with graphs", Numer. Math. 1, 1959.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["GridPath", "astar_grid", "dijkstra_grid", "cost_to_go", "octile"]

SQRT2 = math.sqrt(2.0)
_COST_SCALE = 252.0
_TIE_EPS = 1e-9  # f within this (cells) of the heap's minimum counts as a tie (float rounding)


def octile(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """Octile distance (in cells) between ``(N, 2)`` (or ``(2,)``) cells ``a`` and ``b``."""
    d = np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))
    return np.max(d, axis=-1) + (SQRT2 - 1.0) * np.min(d, axis=-1)


@numba.njit(cache=True, nogil=True, inline="always")
def _less(fa, ha, fb, hb):  # pragma: no cover - jit
    return fa < fb or (fa == fb and ha < hb)


@numba.njit(cache=True, nogil=True, inline="always")
def _sift_up(hk, hv, pos, i, f, h, v):  # pragma: no cover - jit
    """Put the entry (f, h, v) at heap slot ``i`` or above: parents with larger keys move down."""
    while i > 0:
        q = (i - 1) // 2
        if _less(f, h, hk[q, 0], hk[q, 1]):
            hk[i, 0] = hk[q, 0]
            hk[i, 1] = hk[q, 1]
            w = hv[q]
            hv[i] = w
            pos[w] = i
            i = q
        else:
            break
    hk[i, 0] = f
    hk[i, 1] = h
    hv[i] = v
    pos[v] = i


@numba.njit(cache=True, nogil=True)
def _search(cost, start, goal, blocked_from, cost_weight, use_heuristic):  # pragma: no cover - jit
    """Best-first search; returns (g, parent, expanded, found). ``goal < 0`` expands everything.

    Works on the grid padded with one ring of blocked cells, so neighbours need no bounds
    checks; ``start``, ``goal``, ``g`` and ``parent`` use the padded grid's flat indices.
    """
    rows, cols = cost.shape
    pc = cols + 2
    n = (rows + 2) * pc
    free = np.zeros(n, dtype=np.uint8)  # 0 blocked, else 1 + cell cost
    for r in range(rows):
        base = (r + 1) * pc + 1
        for c in range(cols):
            v = cost[r, c]
            if v < blocked_from:
                free[base + c] = v + 1
    g = np.full(n, np.inf)
    parent = np.empty(n, dtype=np.int32)  # read only along the path, where it was written
    parent[start] = -1
    cap = 4096
    hk = np.empty((cap, 2))  # (f, h) of each heap entry, side by side in memory
    hv = np.empty(cap, dtype=np.int32)
    scap = 1024
    stack = np.empty(scap, dtype=np.int32)
    s = start
    t = goal
    gr = goal // pc if goal >= 0 else 0
    gc = goal % pc if goal >= 0 else 0
    heur = use_heuristic and goal >= 0
    h0 = 0.0
    if heur:
        dr = abs(s // pc - gr)
        dc = abs(s % pc - gc)
        h0 = max(dr, dc) + (SQRT2 - 1.0) * min(dr, dc)
    g[s] = 0.0
    hk[0, 0] = h0
    hk[0, 1] = h0
    hv[0] = s
    size = 1
    expanded = 0
    found = False
    offs = (-pc, pc, -1, 1, -pc - 1, -pc + 1, pc - 1, pc + 1)
    side_a = (0, 0, 0, 0, -pc, -pc, pc, pc)
    side_b = (0, 0, 0, 0, -1, 1, -1, 1)
    drs = (-1, 1, 0, 0, -1, -1, 1, 1)
    dcs = (0, 0, -1, 1, -1, 1, -1, 1)
    scale = cost_weight / _COST_SCALE
    fmin = h0  # f of the last entry taken from the heap
    top = 0  # entries on the plateau stack
    pos = np.full(n, -1, dtype=np.int32)  # where each cell sits in the heap, -1 when not there
    pos[s] = 0
    while size > 0 or top > 0:
        if top > 0:
            top -= 1
            u = stack[top]
        else:
            u = hv[0]
            fmin = hk[0, 0]
            pos[u] = -1
            size -= 1
            if size > 0:
                # pop: move the hole down to a leaf along the smaller children, then sift the
                # last entry up from there (Floyd's bottom-up variant: fewer comparisons)
                i = 0
                while True:
                    c = 2 * i + 1
                    if c >= size:
                        break
                    if c + 1 < size and _less(hk[c + 1, 0], hk[c + 1, 1], hk[c, 0], hk[c, 1]):
                        c += 1
                    hk[i, 0] = hk[c, 0]
                    hk[i, 1] = hk[c, 1]
                    w = hv[c]
                    hv[i] = w
                    pos[w] = i
                    i = c
                _sift_up(hk, hv, pos, i, hk[size, 0], hk[size, 1], hv[size])
        if free[u] == 255:
            continue  # expanded already (it went on the plateau stack after entering the heap)
        gu = g[u]
        free[u] = 255
        expanded += 1
        if u == t:
            found = True
            break
        ur = u // pc
        uc = u - ur * pc
        for k in range(8):
            v = u + offs[k]
            fv = free[v]
            if fv == 0 or fv == 255:
                continue
            step = 1.0
            if k >= 4:
                if free[u + side_a[k]] == 0 or free[u + side_b[k]] == 0:
                    continue
                step = SQRT2
            nd = gu + step * (1.0 + scale * (fv - 1))
            if nd < g[v]:
                g[v] = nd
                parent[v] = u
                h = 0.0
                if heur:
                    dr = abs(ur + drs[k] - gr)
                    dc = abs(uc + dcs[k] - gc)
                    h = max(dr, dc) + (SQRT2 - 1.0) * min(dr, dc)
                f = nd + h
                if heur and f <= fmin + _TIE_EPS:
                    # f as low as the heap's minimum: expand it next, without the heap
                    if top == scap:
                        scap *= 2
                        ns = np.empty(scap, dtype=np.int32)
                        ns[:top] = stack[:top]
                        stack = ns
                    stack[top] = v
                    top += 1
                    continue
                i = pos[v]
                if i < 0:  # not in the heap: push; else decrease its key in place
                    if size == cap:
                        cap *= 2
                        nk = np.empty((cap, 2))
                        nv = np.empty(cap, dtype=np.int32)
                        nk[:size] = hk[:size]
                        nv[:size] = hv[:size]
                        hk = nk
                        hv = nv
                    i = size
                    size += 1
                _sift_up(hk, hv, pos, i, f, h, v)
    return g, parent, expanded, found


@numba.njit(cache=True, nogil=True)
def _trace_back(parent, goal):  # pragma: no cover - jit
    n = 0
    u = goal
    while u >= 0:
        n += 1
        u = parent[u]
    out = np.empty(n, dtype=np.int64)
    u = goal
    for i in range(n - 1, -1, -1):
        out[i] = u
        u = parent[u]
    return out


@dataclass(frozen=True, slots=True, eq=False)
class GridPath:
    """A path found on a cost grid.

    Attributes
    ----------
    cells
        ``(N, 2)`` int64 cells ``(row, col)`` from start to goal, both included; ``(0, 2)``
        when no path was found.
    cost
        Path cost in cells (``inf`` when no path was found).
    expanded
        How many cells the search expanded.
    """

    cells: NDArray[np.int64]
    cost: float
    expanded: int

    @property
    def found(self) -> bool:
        return self.cells.shape[0] > 0


def _check(cost: ArrayLike, cell: ArrayLike, what: str) -> tuple[NDArray[np.uint8], int]:
    """The grid as a C-contiguous uint8 array and the cell's flat index in the *padded* grid."""
    grid = np.ascontiguousarray(cost)
    if grid.ndim != 2 or grid.dtype != np.uint8:
        raise ValueError(f"cost must be a (rows, cols) uint8 array, got {grid.dtype} {grid.shape}")
    r, c = (int(v) for v in np.asarray(cell).reshape(2))
    rows, cols = grid.shape
    if not (0 <= r < rows and 0 <= c < cols):
        raise ValueError(f"{what} cell {(r, c)} is outside the {rows}x{cols} grid")
    return grid, (r + 1) * (cols + 2) + c + 1


def _run(cost, start, goal, *, blocked_from: int, cost_weight: float, heuristic: bool) -> GridPath:
    grid, s = _check(cost, start, "start")
    _, t = _check(grid, goal, "goal")
    if not cost_weight >= 0:
        raise ValueError(f"cost_weight must be >= 0, got {cost_weight}")
    g, parent, expanded, found = _search(grid, s, t, int(blocked_from), float(cost_weight), heuristic)
    if not found:
        return GridPath(np.zeros((0, 2), dtype=np.int64), math.inf, int(expanded))
    flat = _trace_back(parent, t)
    pc = grid.shape[1] + 2
    return GridPath(np.column_stack((flat // pc - 1, flat % pc - 1)), float(g[t]), int(expanded))


def astar_grid(
    cost: ArrayLike, start: ArrayLike, goal: ArrayLike, *, blocked_from: int = 253, cost_weight: float = 0.0
) -> GridPath:
    """A* from ``start`` to ``goal`` on an 8-connected ``uint8`` cost grid.

    Parameters
    ----------
    cost
        ``(rows, cols)`` uint8 cell costs (0 free .. 252, ``>= blocked_from`` blocked).
    start, goal
        ``(row, col)`` cells. The start may be blocked (the robot may stand in the inflated
        zone and must be able to leave it); a blocked goal is never reached.
    blocked_from
        The lowest cost that cannot be entered.
    cost_weight
        Weight of the cell cost in the step cost (0: shortest path on the free cells).

    Returns
    -------
    GridPath
        The optimal path (``found`` False when none exists).

    Examples
    --------
    >>> grid = np.zeros((5, 5), np.uint8); grid[1:4, 2] = 254
    >>> p = astar_grid(grid, (2, 0), (2, 4))
    >>> p.cells[[0, -1]].tolist(), round(p.cost, 4)
    ([[2, 0], [2, 4]], 6.8284)
    """
    return _run(cost, start, goal, blocked_from=blocked_from, cost_weight=cost_weight, heuristic=True)


def dijkstra_grid(
    cost: ArrayLike, start: ArrayLike, goal: ArrayLike, *, blocked_from: int = 253, cost_weight: float = 0.0
) -> GridPath:
    """Dijkstra from ``start`` to ``goal``: :func:`astar_grid` without the heuristic."""
    return _run(cost, start, goal, blocked_from=blocked_from, cost_weight=cost_weight, heuristic=False)


def cost_to_go(
    cost: ArrayLike, start: ArrayLike, *, blocked_from: int = 253, cost_weight: float = 0.0
) -> NDArray[np.float64]:
    """``(rows, cols)`` cost (in cells) of the cheapest path from ``start`` to every cell
    (``inf`` where unreachable): one full Dijkstra expansion, as frontier selection needs."""
    grid, s = _check(cost, start, "start")
    g, _, _, _ = _search(grid, s, -1, int(blocked_from), float(cost_weight), False)
    rows, cols = grid.shape
    return np.ascontiguousarray(g.reshape(rows + 2, cols + 2)[1:-1, 1:-1])
