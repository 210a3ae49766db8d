"""A* and Dijkstra on cost grids: optimal costs (checked against scipy's csgraph Dijkstra),
agreement between the two, and no corner cutting."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra as csgraph_dijkstra

from seeknav.planning.grid_search import astar_grid, cost_to_go, dijkstra_grid

SQRT2 = math.sqrt(2.0)


def reference_costs(cost: np.ndarray, start: tuple[int, int], *, cost_weight: float) -> np.ndarray:
    """Costs from ``start`` to every cell by scipy's Dijkstra on an explicit graph with the
    same rules (8-connected, enter cells < 253, no corner cutting)."""
    rows, cols = cost.shape
    ok = cost < 253
    src, dst, w = [], [], []
    for r in range(rows):
        for c in range(cols):
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    if dr == dc == 0:
                        continue
                    vr, vc = r + dr, c + dc
                    if not (0 <= vr < rows and 0 <= vc < cols) or not ok[vr, vc]:
                        continue
                    if dr and dc and not (ok[vr, c] and ok[r, vc]):
                        continue
                    step = SQRT2 if dr and dc else 1.0
                    src.append(r * cols + c)
                    dst.append(vr * cols + vc)
                    w.append(step * (1.0 + cost_weight * cost[vr, vc] / 252.0))
    graph = coo_matrix((w, (src, dst)), shape=(rows * cols, rows * cols)).tocsr()
    return csgraph_dijkstra(graph, indices=start[0] * cols + start[1]).reshape(rows, cols)


def random_grid(rng: np.random.Generator, shape=(30, 40), density=0.25) -> np.ndarray:
    grid = rng.integers(0, 120, size=shape).astype(np.uint8)
    grid[rng.random(shape) < density] = 254
    return grid


@pytest.mark.parametrize("seed", range(6))
def test_astar_is_optimal_on_random_grids(seed: int) -> None:
    rng = np.random.default_rng(seed)
    grid = random_grid(rng)
    free = np.argwhere(grid < 253)
    start, goal = (tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 2, replace=False))
    weight = float(rng.choice([0.0, 2.0]))
    ref = reference_costs(grid, start, cost_weight=weight)
    a = astar_grid(grid, start, goal, cost_weight=weight)
    d = dijkstra_grid(grid, start, goal, cost_weight=weight)
    if math.isinf(ref[goal]):
        assert not a.found and not d.found
        return
    assert a.cost == pytest.approx(ref[goal], rel=1e-9)
    assert d.cost == pytest.approx(ref[goal], rel=1e-9)
    # the path itself has that cost, starts and ends right and only uses free, adjacent cells
    cells = a.cells
    assert tuple(cells[0]) == start and tuple(cells[-1]) == goal
    steps = np.abs(np.diff(cells, axis=0))
    assert steps.max() <= 1 and (steps.sum(axis=1) > 0).all()
    assert (grid[cells[1:, 0], cells[1:, 1]] < 253).all()
    length = np.where(steps.sum(axis=1) == 2, SQRT2, 1.0)
    walked = float((length * (1 + weight * grid[cells[1:, 0], cells[1:, 1]] / 252.0)).sum())
    assert walked == pytest.approx(a.cost, rel=1e-9)
    # the heuristic saves work
    assert a.expanded <= d.expanded


def test_cost_to_go_matches_reference() -> None:
    rng = np.random.default_rng(42)
    grid = random_grid(rng, shape=(20, 25))
    start = tuple(int(v) for v in np.argwhere(grid < 253)[0])
    ref = reference_costs(grid, start, cost_weight=1.5)
    got = cost_to_go(grid, start, cost_weight=1.5)
    np.testing.assert_array_equal(np.isinf(got), np.isinf(ref))
    fin = np.isfinite(ref)
    np.testing.assert_allclose(got[fin], ref[fin], rtol=1e-9)


def test_no_diagonal_squeeze_between_two_blocked_cells() -> None:
    # . X
    # X .   a diagonal move from (0,0) to (1,1) would pass between the two blocked cells
    grid = np.zeros((2, 2), np.uint8)
    grid[0, 1] = grid[1, 0] = 254
    assert not astar_grid(grid, (0, 0), (1, 1)).found
    assert not dijkstra_grid(grid, (0, 0), (1, 1)).found


def test_no_clipping_of_one_blocked_corner() -> None:
    # a single obstacle cell next to the diagonal: the path goes round it, 2 straight steps
    grid = np.zeros((3, 3), np.uint8)
    grid[1, 0] = 254
    path = astar_grid(grid, (0, 0), (1, 1))
    assert path.cost == pytest.approx(2.0)
    assert path.cells.tolist() == [[0, 0], [0, 1], [1, 1]]
    free = astar_grid(np.zeros((3, 3), np.uint8), (0, 0), (1, 1))
    assert free.cost == pytest.approx(SQRT2)


def test_blocked_goal_and_walled_off_goal_are_not_found() -> None:
    grid = np.zeros((10, 10), np.uint8)
    grid[:, 5] = 254
    assert not astar_grid(grid, (0, 0), (9, 9)).found
    grid[3, 3] = 253
    assert not astar_grid(grid, (0, 0), (3, 3)).found


def test_bad_arguments_raise() -> None:
    with pytest.raises(ValueError, match="uint8"):
        astar_grid(np.zeros((3, 3)), (0, 0), (1, 1))
    with pytest.raises(ValueError, match="outside"):
        astar_grid(np.zeros((3, 3), np.uint8), (0, 0), (5, 1))


@pytest.mark.parametrize("seed", range(4))
def test_astar_is_optimal_on_open_ground_with_rectangles(seed: int) -> None:
    # open ground with a few walls: long plateaus of equal f (the plateau stack) and many
    # cheaper second routes to open cells (the heap's decrease-key)
    rng = np.random.default_rng(100 + seed)
    grid = np.zeros((45, 60), np.uint8)
    for _ in range(6):
        r, c = rng.integers(0, 45), rng.integers(0, 60)
        grid[r:r + rng.integers(1, 12), c:c + rng.integers(1, 12)] = 254
    if seed % 2:
        grid[grid == 0] = rng.integers(0, 200, size=int((grid == 0).sum())).astype(np.uint8)
    weight = 0.0 if seed < 2 else 2.5
    start, goal = (0, 0), (44, 59)
    grid[start] = grid[goal] = 0
    ref = reference_costs(grid, start, cost_weight=weight)
    a = astar_grid(grid, start, goal, cost_weight=weight)
    d = dijkstra_grid(grid, start, goal, cost_weight=weight)
    assert math.isfinite(ref[goal])
    assert a.cost == pytest.approx(ref[goal], rel=1e-12)
    assert d.cost == pytest.approx(ref[goal], rel=1e-12)
    steps = np.abs(np.diff(a.cells, axis=0))
    length = np.where(steps.sum(axis=1) == 2, SQRT2, 1.0)
    walked = float((length * (1 + weight * grid[a.cells[1:, 0], a.cells[1:, 1]] / 252.0)).sum())
    assert walked == pytest.approx(a.cost, rel=1e-12)
    np.testing.assert_allclose(cost_to_go(grid, start, cost_weight=weight)[np.isfinite(ref)],
                               ref[np.isfinite(ref)], rtol=1e-12)
