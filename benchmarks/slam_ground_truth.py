"""SLAM against independent ground truth: the raw Intel Research Lab log and Kümmerle's relations.

The log is ``laser/kuemmerle/intel.clf.bz2`` of the shared data (all 13631 scans of the raw
CARMEN log with the robot's raw wheel odometry, read as a bzip2 stream), the ground truth its
``intel.relations``: 2984 relative poses verified by hand (Kümmerle et al., "On measuring the
accuracy of SLAM algorithms", Autonomous Robots 27(4), 2009). Each row is one trajectory of
the log's scans, judged by the metric of that paper as Cartographer's
``compute_relations_metrics`` computes it (``seeknav.slam.metrics.relation_errors``):

- the raw wheel odometry of the log;
- seeknav's laser odometry (``seeknav odom``: PLICP scan to scan);
- seeknav's pose-graph SLAM (``seeknav slam``, the default method);
- seeknav's Rao-Blackwellized particle filter (``seeknav slam --method gmapping``; it moves on
  the laser odometry, ``RbpfOptions.laser_odometry``).

Each seeknav run is a fresh process (its peak memory is its own) that first runs 30 scans to
load numba's cached kernels. ms per scan is the wall time of the run over the scans; CPU ms
per scan is the process CPU time of the whole call (reading the log and writing the outputs
too), the steadier figure on a shared machine, and the one the speed target is checked on.
The published figures beside them are Cartographer's (Hess et al., "Real-time loop closure in
2D LIDAR SLAM", ICRA 2016, Table I) and Graph Mapping's (Kümmerle et al. 2009).

Targets (issue #17): graph SLAM <= 0.020 m and <= 0.40 deg mean absolute error, no relation off
by more than 0.5 m; RBPF <= 0.030 m; <= 8 ms per scan and peak memory under 1 GB.

The particle filter's outcome on this log depends on its seed (the proposal and resampling
draw from it), so it runs once per ``--seeds`` entry, each a row, and its target is checked on
every seed.

Run: ``python benchmarks/slam_ground_truth.py [--methods graph,gmapping,odom] [--max-scans N] [--seeds 0,1,2,3,4]``.
"""

from __future__ import annotations

import common  # noqa: F401  (one thread, before numpy)

import argparse  # noqa: E402
import multiprocessing  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402
import tempfile  # noqa: E402

import numpy as np  # noqa: E402

from common import RESULTS_DIR, machine, write_result  # noqa: E402
from seeknav.data import data_path  # noqa: E402
from seeknav.io.laserlog import read_laser_records  # noqa: E402
from seeknav.io.relations import read_relations  # noqa: E402
from seeknav.io.tum import read_tum  # noqa: E402
from seeknav.slam.metrics import relation_errors  # noqa: E402

PUBLISHED = [
    {"name": "Cartographer (Hess et al. 2016, Table I)", "translation_m": (0.0229, 0.0239), "rotation_deg": (0.453, 1.335)},
    {"name": "Graph Mapping (Kümmerle et al. 2009)", "translation_m": (0.031, 0.026), "rotation_deg": (1.3, 4.7)},
]
TARGETS = {"graph_translation_m": 0.020, "graph_rotation_deg": 0.40, "graph_max_m": 0.5, "gmapping_translation_m": 0.030,
           "ms_per_scan": 8.0, "peak_memory_mb": 1024.0}


def _child(method: str, log: Path, out: Path, max_scans: int | None, seed: int) -> tuple[dict, float, float]:
    """One run in a fresh process: a 30-scan warm-up, then the timed run; returns its report,
    the CPU seconds of the call and the process's peak memory (MB)."""
    if method == "odom":
        from seeknav.cli.odom import run_odometry as run
        kwargs: dict = {}
    else:
        from seeknav.cli.slam import run_slam as run
        kwargs = {"method": method, "seed": seed}
    run(log, out.with_name(out.name + "-warmup"), max_scans=30, show_progress=False, **kwargs)
    cpu = time.process_time()
    started = time.perf_counter()
    report = run(log, out, max_scans=max_scans, show_progress=False, **kwargs)
    report.setdefault("wall_time_s", time.perf_counter() - started)
    from seeknav.cli.slam import peak_memory_mb

    return report, time.process_time() - cpu, peak_memory_mb()


def _run(method: str, log: Path, out: Path, max_scans: int | None, seed: int) -> tuple[dict, float, float]:
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(_child, method, log, out, max_scans, seed).result()


def _metric(stamps, poses, rel) -> dict:
    e = relation_errors(stamps, poses, rel.t1, rel.t2, rel.expected, max_dt=0.1)
    k = e.worst()
    return {**e.summary(), "worst_line": int(rel.lines[k]) if k is not None else None}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", default="odom,graph,gmapping", help="comma-separated: odom, graph, gmapping")
    parser.add_argument("--max-scans", type=int, default=None, help="only the first N scans (default: all)")
    parser.add_argument("--seeds", default="0,1,2,3,4", help="comma-separated seeds of the particle filter, one row "
                        "each (its outcome depends on the seed; the target is checked on every one; default: 0-4)")
    args = parser.parse_args(argv)
    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    except ValueError:
        parser.error(f"--seeds: comma-separated integers, got {args.seeds!r}")
    log = data_path("laser", "kuemmerle", "intel.clf.bz2")
    rel = read_relations(data_path("laser", "kuemmerle", "intel.relations"))
    _, records = read_laser_records(log, max_scans=args.max_scans)
    stamps = np.array([r.stamp for r in records])
    rows = [{"name": "raw wheel odometry", "method": "wheel",
             **_metric(stamps, [r.odometry.odom_T_base for r in records], rel)}]
    if rows[0]["used"] == 0:
        parser.error(f"no relation lies within the first {len(records)} scans: give --max-scans 400 or more")
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="seeknav-gt-") as tmp:
        runs = [(m, seed) for m in filter(None, args.methods.split(",")) for seed in (seeds if m == "gmapping" else [0])]
        for method, seed in runs:
            print(f"{method} (seed {seed}) ...", flush=True)
            out = Path(tmp) / f"{method}-{seed}"
            report, cpu, peak = _run(method, log, out, args.max_scans, seed)
            t, poses = read_tum(out / "trajectory.tum")
            name = {"odom": "seeknav laser odometry (PLICP)", "graph": "seeknav graph SLAM",
                    "gmapping": f"seeknav RBPF (GMapping), seed {seed}"}[method]
            row = {"name": name, "method": method, "seed": seed,
                   **_metric(t, poses, rel), "scans": len(poses),
                   "ms_per_scan": 1e3 * float(report.get("wall_time_s", float("nan"))) / len(poses),
                   "cpu_ms_per_scan": 1e3 * cpu / len(poses), "peak_memory_mb": peak}
            slam = report.get("slam")
            if isinstance(slam, dict):
                row["loop_closures"] = {k: slam[k] for k in ("loop_attempts", "loop_accepted", "loop_rejected",
                                                              "loop_edges") if k in slam}
            rows.append(row)
    result = {"benchmark": "slam_ground_truth", "log": str(log), "relations": len(rel), "scans": len(records),
              "machine": machine(), "rows": rows, "published": PUBLISHED, "targets": TARGETS,
              "seconds": time.perf_counter() - started}
    result["target_check"] = _targets(rows)
    write_result(RESULTS_DIR / "slam_ground_truth.json", result)
    (RESULTS_DIR / "slam_ground_truth.md").write_text(_markdown(result))
    print(_markdown(result))
    return 0


def _targets(rows: list[dict]) -> dict:
    by = {r["method"]: r for r in rows}
    check = {}
    if "graph" in by:
        g = by["graph"]
        check["graph translation <= 0.020 m"] = g["translation_m"]["mean"] <= TARGETS["graph_translation_m"]
        check["graph rotation <= 0.40 deg"] = g["rotation_deg"]["mean"] <= TARGETS["graph_rotation_deg"]
        check["graph: no relation over 0.5 m"] = g["over_0.5m"] == 0
        check["graph <= 8 ms per scan (CPU)"] = g["cpu_ms_per_scan"] <= TARGETS["ms_per_scan"]
        check["graph peak memory < 1 GB"] = g["peak_memory_mb"] < TARGETS["peak_memory_mb"]
    rbpf = [r for r in rows if r["method"] == "gmapping"]
    if rbpf:
        seeds = ", ".join(str(r["seed"]) for r in rbpf)
        check[f"RBPF translation <= 0.030 m (every seed: {seeds})"] = all(
            r["translation_m"]["mean"] <= TARGETS["gmapping_translation_m"] for r in rbpf)
    return check


def _markdown(result: dict) -> str:
    m = result["machine"]
    lines = [
        "# SLAM against independent ground truth (raw Intel log, Kümmerle's relations)", "",
        f"Machine: {m.get('platform', '')}, {m.get('cpu', '')}, one thread. {result['scans']} scans of "
        f"`intel.clf.bz2`, {result['relations']} relations. Mean ± sample std of the absolute relation error "
        "(Kümmerle et al. 2009, as Cartographer computes it); ms per scan is wall time, CPU ms the process "
        "CPU time of the whole call.", "",
        "| trajectory | translation (m) | rotation (deg) | over 0.5 m | used / skipped | ms per scan | CPU ms per scan "
        "| peak memory (MB) | loop closures (edges / verified / tried) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        t, a = r["translation_m"], r["rotation_deg"]
        lc = r.get("loop_closures")
        closures = "-"
        if lc:
            verified = lc["loop_attempts"] - sum(v for k, v in lc["loop_rejected"].items() if k != "uncorroborated")
            closures = f"{lc['loop_accepted']} / {verified} / {lc['loop_attempts']}"
        ms = f"{r['ms_per_scan']:.2f}" if "ms_per_scan" in r else "-"
        cpu = f"{r['cpu_ms_per_scan']:.2f}" if "cpu_ms_per_scan" in r else "-"
        mem = f"{r['peak_memory_mb']:.0f}" if "peak_memory_mb" in r else "-"
        lines.append(f"| {r['name']} | {t['mean']:.4f} ± {t['std']:.4f} | {a['mean']:.3f} ± {a['std']:.3f} | "
                     f"{r['over_0.5m']} | {r['used']} / {r['skipped']} | {ms} | {cpu} | {mem} | {closures} |")
    for p in result["published"]:
        (tm, ts), (am, as_) = p["translation_m"], p["rotation_deg"]
        lines.append(f"| {p['name']} (published) | {tm} ± {ts} | {am} ± {as_} | | | | | | |")
    lines += ["", "| target | met |", "|---|---|"]
    lines += [f"| {k} | {'yes' if v else 'no'} |" for k, v in result["target_check"].items()]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())
