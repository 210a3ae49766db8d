"""The pose-graph back end on the shared g2o benchmark graphs, beside GTSAM's own solver.

For ``intel.g2o`` and ``CSAIL.g2o`` (``$SEEKNAV_DATA/laser/posegraph_g2o``): the final
chi-square error (sum of e^T Omega e over the edges, without robust kernels, so the numbers
compare) and the time of

- seeknav's back end (``seeknav.slam.posegraph.optimize``, GTSAM Levenberg-Marquardt with a
  graduated non-convexity with the odometry edges as known inliers, so that false loop closures are switched off), and
- GTSAM's plain Levenberg-Marquardt on the same factors, written directly against GTSAM,

in the same run, medians over repeats. Writes ``benchmarks/results/posegraph.json``.

Usage::

    .venv/bin/python benchmarks/posegraph.py [--repeats 5]
"""

from __future__ import annotations

import common  # noqa: F401  (one thread)

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import gtsam  # noqa: E402

from common import RESULTS_DIR, machine, write_result  # noqa: E402
from seeknav.data import data_path  # noqa: E402
from seeknav.geometry import Pose2  # noqa: E402
from seeknav.io.g2o import read_g2o  # noqa: E402
from seeknav.slam.posegraph import chi2, optimize, to_gtsam  # noqa: E402

RESULTS = RESULTS_DIR / "posegraph.json"


def gtsam_plain(graph) -> tuple[dict[int, Pose2], float]:
    """Plain GTSAM on the same factors: Gaussian between factors, default Levenberg-Marquardt."""
    factors, values, _ = to_gtsam(graph)
    start = time.perf_counter()
    result = gtsam.LevenbergMarquardtOptimizer(factors, values, gtsam.LevenbergMarquardtParams()).optimize()
    seconds = time.perf_counter() - start
    return {k: Pose2(result.atPose2(k).x(), result.atPose2(k).y(), result.atPose2(k).theta()) for k in graph.nodes}, seconds


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    rows = []
    for name in ("intel", "CSAIL"):
        graph = read_g2o(data_path("laser", "posegraph_g2o", f"{name}.g2o"))
        ours, theirs = [], []
        for _ in range(args.repeats):
            r = optimize(graph, robust="gnc")
            ours.append(r.seconds)
            poses, seconds = gtsam_plain(graph)
            theirs.append(seconds)
        rows.append({
            "graph": name,
            "nodes": len(graph.nodes),
            "edges": len(graph.edges),
            "initial_chi2": r.initial_chi2,
            "seeknav_chi2": r.final_chi2,
            "seeknav_iterations": r.iterations,
            "seeknav_s_median": statistics.median(ours),
            "gtsam_lm_chi2": chi2(graph, poses),
            "gtsam_lm_s_median": statistics.median(theirs),
            "time_ratio": statistics.median(ours) / statistics.median(theirs),
        })
    write_result(args.out, {"benchmark": "posegraph", "repeats": args.repeats, "rows": rows, "machine": machine()})
    print("| graph | nodes / edges | initial chi2 | seeknav chi2 (GNC) | GTSAM LM chi2 | seeknav time | GTSAM LM time | ratio |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['graph']} | {r['nodes']} / {r['edges']} | {r['initial_chi2']:.4g} | {r['seeknav_chi2']:.3f} "
              f"| {r['gtsam_lm_chi2']:.3f} | {1e3 * r['seeknav_s_median']:.0f} ms | {1e3 * r['gtsam_lm_s_median']:.0f} ms "
              f"| {r['time_ratio']:.2f}x |")
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
