"""A* on random 1000 x 1000 grids with obstacles: seeknav's numba A* beside a plain-Python
heapq A* and scikit-image's MCP, in the same run, on the same grids.

Each grid is free space with 400 random axis-aligned rectangles (5 to 60 cells a side, about
a third of the area) as obstacles; the start and goal are near opposite corners (grids where
no path joins them are drawn again). Planners, on one thread:

- ``seeknav.planning.grid_search.astar_grid``: 8-connected, octile heuristic, binary heap with
  decrease-key and a plateau stack for ties at the minimum f,
  numba, **no corner cutting** (a diagonal needs both side cells free);
- a heapq A* in plain Python with the same rules (so its costs must equal seeknav's);
- ``skimage.graph.MCP_Geometric`` (Dijkstra-like minimum cost path, C/Cython), stopped at the
  goal; it lets diagonals cut corners, so its costs can be lower. Its geometric cost of a step
  is ``length * (c_a + c_b) / 2``: with cost 1 on free cells, the path length.

Reports median times, the ratios, and the path costs. Writes ``benchmarks/results/planning.json``
and ``planning.md`` (the Markdown table, with the machine) and prints the table. Needs
``pip install -e .[bench]`` (scikit-image).

Usage::

    .venv/bin/python benchmarks/planning.py [--grids 5] [--repeats 5] [--python-grids 2] [--seed 0]
"""

from __future__ import annotations

import common  # noqa: F401  (sets one thread for numba, OpenMP and BLAS before they load)

import argparse  # noqa: E402
import heapq  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from common import RESULTS_DIR, machine, write_result  # noqa: E402
from seeknav.io.atomic import write_text_atomic  # noqa: E402
from seeknav.planning.grid_search import astar_grid  # noqa: E402

RESULTS = RESULTS_DIR / "planning.json"
N = 1000
SQRT2 = math.sqrt(2.0)


def random_grid(rng: np.random.Generator, n: int = N, rectangles: int = 400) -> np.ndarray:
    grid = np.zeros((n, n), np.uint8)
    for _ in range(rectangles):
        r, c = rng.integers(0, n, 2)
        h, w = rng.integers(5, 61, 2)
        grid[r:r + h, c:c + w] = 254
    grid[:20, :20] = 0
    grid[-20:, -20:] = 0
    return grid


def heapq_astar(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> float:
    """Plain Python A*: 8-connected, octile heuristic, heapq, no corner cutting. Returns the cost."""
    rows, cols = blocked.shape
    free = (~blocked).tolist()
    g = {start: 0.0}
    closed = set()
    gr, gc = goal

    def h(r: int, c: int) -> float:
        dr, dc = abs(r - gr), abs(c - gc)
        return max(dr, dc) + (SQRT2 - 1.0) * min(dr, dc)

    moves = [(-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0),
             (-1, -1, SQRT2), (-1, 1, SQRT2), (1, -1, SQRT2), (1, 1, SQRT2)]
    heap = [(h(*start), -0.0, start)]
    while heap:
        _, _, u = heapq.heappop(heap)
        if u in closed:
            continue
        closed.add(u)
        if u == goal:
            return g[u]
        ur, uc = u
        gu = g[u]
        for dr, dc, step in moves:
            vr, vc = ur + dr, uc + dc
            if not (0 <= vr < rows and 0 <= vc < cols) or not free[vr][vc]:
                continue
            if dr and dc and not (free[vr][uc] and free[ur][vc]):
                continue
            v = (vr, vc)
            nd = gu + step
            if nd < g.get(v, math.inf):
                g[v] = nd
                heapq.heappush(heap, (nd + h(vr, vc), -nd, v))
    return math.inf


def mcp_cost(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> float:
    from skimage.graph import MCP_Geometric

    costs = np.where(blocked, np.inf, 1.0)
    mcp = MCP_Geometric(costs, fully_connected=True)
    cum, _ = mcp.find_costs([start], [goal], find_all_ends=True)
    return float(cum[goal])


def timed(fn, *args, repeats: int) -> tuple[list[float], object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn(*args)
        times.append(time.perf_counter() - t0)
    return times, out


def markdown(result: dict) -> str:
    """The benchmark's Markdown table: median times, speed-ups, path costs, the machine."""
    m = result["machine"]
    rows = result["per_grid"]
    ratio = statistics.mean(r["seeknav_cost"] / r["mcp_cost"] for r in rows)
    py = result["heapq_astar_ms_median"]
    py_ms = "n/a" if py is None else f"{py:.0f}"
    sp = "n/a" if result["speedup_over_heapq"] is None else f"{result['speedup_over_heapq']:.1f}x"
    py_rows = [r for r in rows if r["heapq_cost"] is not None]
    n_py = len(py_rows)
    py_ratio = f"{statistics.mean(r['heapq_cost'] / r['mcp_cost'] for r in py_rows):.4f}" if py_rows else "n/a"
    met = "yes" if result["seeknav_astar_ms_median"] <= result["target_ms"] else "no"
    lines = [
        f"# A* on random {result['grid'][0]} x {result['grid'][1]} grids",
        "",
        (f"Machine: {m['platform']}, {m['cpu']}, one thread. Seed {result['seed']}; {result['grids']} grids "
         f"(about a third of the area in random rectangles), start {tuple(result['start'])}, goal "
         f"{tuple(result['goal'])}; seeknav and MCP {result['repeats']} runs per grid, the plain Python A* one run "
         f"on {n_py} grids. Medians over all runs. seeknav and the heapq A* never cut a corner with a diagonal "
         "(both side cells must be free), so their costs are equal; MCP lets diagonals cut corners, so its "
         "costs can be lower."),
        "",
        "| planner | median ms | speed-up of seeknav | path cost / MCP's |",
        "|---|---|---|---|",
        (f"| seeknav A* (numba, octile heuristic, binary heap) | {result['seeknav_astar_ms_median']:.1f} | 1.0x | "
         f"{ratio:.4f} |"),
        f"| heapq A* (plain Python, same rules) | {py_ms} | {sp} | {py_ratio} |",
        (f"| scikit-image MCP_Geometric (corner cutting) | {result['skimage_mcp_ms_median']:.0f} | "
         f"{result['speedup_over_mcp']:.1f}x | 1.0000 |"),
        "",
        (f"Target: seeknav median <= {result['target_ms']:.0f} ms: {met} "
         f"({result['seeknav_astar_ms_median']:.1f} ms)."),
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--grids", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=5, help="runs of seeknav and MCP per grid")
    parser.add_argument("--python-grids", type=int, default=2, help="grids the plain Python A* runs on (slow)")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    start, goal = (5, 5), (N - 6, N - 6)
    t0 = time.perf_counter()
    astar_grid(np.zeros((4, 4), np.uint8), (0, 0), (3, 3))  # compile or load the cache
    warmup_s = time.perf_counter() - t0
    grids, rejected = [], 0
    while len(grids) < args.grids:  # keep grids where the goal can be reached
        grid = random_grid(rng)
        if astar_grid(grid, start, goal).found:
            grids.append(grid)
        else:
            rejected += 1

    sk_t, py_t, mcp_t = [], [], []
    rows = []
    for k, grid in enumerate(grids):
        blocked = grid >= 253
        t, path = timed(astar_grid, grid, start, goal, repeats=args.repeats)
        sk_t += t
        t, mcp = timed(mcp_cost, blocked, start, goal, repeats=args.repeats)
        mcp_t += t
        py = None
        if k < args.python_grids:
            t, py = timed(heapq_astar, blocked, start, goal, repeats=1)
            py_t += t
            assert abs(py - path.cost) < 1e-6 * path.cost, (py, path.cost)
        rows.append({"grid": k, "obstacle_fraction": round(float(blocked.mean()), 4), "seeknav_cost": path.cost,
                     "heapq_cost": py, "mcp_cost": mcp, "seeknav_expanded": path.expanded})
    med = {name: statistics.median(t) for name, t in (("seeknav", sk_t), ("mcp", mcp_t), ("heapq", py_t)) if t}
    result = {
        "benchmark": "planning",
        "grid": [N, N],
        "grids": args.grids,
        "repeats": args.repeats,
        "seed": args.seed,
        "start": start,
        "goal": goal,
        "warmup_s": warmup_s,
        "seeknav_astar_ms_median": 1e3 * med["seeknav"],
        "skimage_mcp_ms_median": 1e3 * med["mcp"],
        "heapq_astar_ms_median": 1e3 * med["heapq"] if "heapq" in med else None,
        "speedup_over_mcp": med["mcp"] / med["seeknav"],
        "speedup_over_heapq": med["heapq"] / med["seeknav"] if "heapq" in med else None,
        "target_ms": 50.0,
        "corner_cutting": {"seeknav": False, "heapq": False, "mcp": True},
        "grids_rejected_unsolvable": rejected,
        "per_grid": rows,
        "machine": machine(),
    }
    write_result(args.out, result)
    md = markdown(result)
    write_text_atomic(args.out.with_suffix(".md"), md)
    print(md, end="")
    print(f"wrote {args.out} and {args.out.with_suffix('.md')}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
