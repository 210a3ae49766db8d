"""Grid SLAM on real logs: seeknav's pose-graph SLAM and its GMapping (RBPF) against the corrected Radish poses.

The Radish *corrected* CARMEN logs (``$SEEKNAV_DATA/laser/radish_corrected``) carry the
SLAM-corrected pose as their odometry (PROVENANCE.md), so the odometry is first corrupted
with a seeded noise model and written as a new log; ``seeknav slam`` (the same code path as
the command, :func:`seeknav.cli.slam.run_slam`) runs on that log, and its trajectory is
measured against the corrected poses with :func:`seeknav.slam.metrics.evaluate_trajectory`
(Kümmerle et al. 2009 relative error over consecutive pairs, *local*, and 1000 random pairs,
*global*; the ATE after SE(2) alignment). Poses are matched by scan index (some logs repeat
their stamps). The corrupted odometry, measured the same way, is the floor to beat. The same
corrupted logs also go through ``seeknav slam --method gmapping`` (30 particles) on the logs of
``--gmapping-logs`` (all by default), reported beside the graph method with its time ratio.

Noise model (per step between consecutive scans, reference increment ``(dx, dy, dth)`` in the
previous base frame, ``d = hypot(dx, dy)``; one ``numpy`` Generator seeded by ``--seed``)::

    scale      = 1 + SCALE_BIAS + N(0, SCALE_NOISE)              SCALE_BIAS = 5 %, SCALE_NOISE = 1 %
    dx', dy'   = scale * (dx, dy) + N(0, XY_NOISE^2 * d)          XY_NOISE = 0.01 m per sqrt(m)
    dth'       = (1 + TURN_BIAS) * dth + HEADING_DRIFT * d
                 + N(0, TH_NOISE_M^2 * d + TH_NOISE_RAD^2 * |dth|)
                                                                  TURN_BIAS = 2 %, HEADING_DRIFT = 1.5 deg/m,
                                                                  TH_NOISE_M = 0.5 deg per sqrt(m),
                                                                  TH_NOISE_RAD = 2 deg per sqrt(rad)

Every trajectory (the reference, the corrupted odometry, seeknav's) is also judged without a
reference by :func:`seeknav.slam.metrics.revisit_consistency`: each scan's points (within
8 m) against the scans taken within 5 m of it after at least 10 m of travel, as placed by the
trajectory; the median point-to-surface distance and the share within 3 cm; and by
:func:`~seeknav.slam.metrics.consecutive_consistency`, each scan against the one before it.
Where seeknav's trajectory is more consistent than the reference, the reference's own error
bounds how closely any estimate can agree with it. The *reference audit* lists the consecutive
pairs where the scans contradict the reference's step and not seeknav's (under the
reference's relative pose the two scans lie more than 5 cm apart, median point-to-surface,
under seeknav's less than 2 cm) and counts the reverse; the global error is also given over
the random pairs whose span holds no such step.

The Mines URG-04LX log (raw wheel odometry, no reference) gives the map picture
(``results/slam.mines.png``), the loop closures found and the consistency at revisited places
of the odometry and of seeknav's trajectory. The pose graphs ``intel.g2o`` and
``CSAIL.g2o`` give the back end's final chi-square and time beside GTSAM's plain
Levenberg-Marquardt (the rows of ``benchmarks/posegraph.py``).

Runs on one thread. Each SLAM run is its own process (after a 30-scan warm-up there, so that
numba's cached kernels are loaded outside the timed run), so its peak memory is its own.
Writes ``benchmarks/results/slam.json`` and ``slam.md``.

Usage::

    .venv/bin/python benchmarks/slam.py [--seed 0] [--logs intel,csail] [--gmapping-logs intel] [--max-scans N]
"""

from __future__ import annotations

import common  # noqa: F401  (one thread; before numpy)

import argparse  # noqa: E402
import math  # noqa: E402
import multiprocessing  # noqa: E402
import shutil  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from common import RESULTS_DIR, machine, write_result  # noqa: E402
from seeknav.cli.slam import run_slam  # noqa: E402
from seeknav.data import data_path  # noqa: E402
from seeknav.geometry import Pose2  # noqa: E402
from seeknav.io.atomic import write_text_atomic  # noqa: E402
from seeknav.io.carmen import format_flaser  # noqa: E402
from seeknav.io.laserlog import read_laser_log  # noqa: E402
from seeknav.io.tum import read_tum  # noqa: E402
from seeknav.slam.metrics import (  # noqa: E402
    consecutive_consistency,
    evaluate_trajectory,
    relative_errors,
    revisit_consistency,
)

RADISH = ("intel", "acapulco", "belgioioso", "csail", "freiburg-101", "orebro", "seattle")
NOISE = {
    "SCALE_BIAS": 0.05, "SCALE_NOISE": 0.01, "XY_NOISE_m_per_sqrt_m": 0.01, "TURN_BIAS": 0.02,
    "HEADING_DRIFT_deg_per_m": 1.5, "TH_NOISE_deg_per_sqrt_m": 0.5, "TH_NOISE_deg_per_sqrt_rad": 2.0,
}
TARGETS = {"intel_local_m": 0.02, "intel_local_deg": 0.5, "intel_global_m": 0.10, "other_local_m": 0.04,
           "ms_per_scan": 15.0, "gmapping_ms_per_scan": 30.0, "peak_memory_mb": 2048.0}
GMAPPING_PARTICLES = 30  # RbpfOptions' default, what ``seeknav slam --method gmapping`` runs


def corrupt(reference: list[Pose2], rng: np.random.Generator) -> list[Pose2]:
    """The corrupted odometry of the module docstring, starting at the first reference pose."""
    n = NOISE
    drift = math.radians(n["HEADING_DRIFT_deg_per_m"])
    th_m = math.radians(n["TH_NOISE_deg_per_sqrt_m"])
    th_rad = math.radians(n["TH_NOISE_deg_per_sqrt_rad"])
    out = [reference[0]]
    for a, b in zip(reference[:-1], reference[1:]):
        inc = a.between(b)
        d = math.hypot(inc.x, inc.y)
        scale = 1.0 + n["SCALE_BIAS"] + rng.normal(0.0, n["SCALE_NOISE"])
        xy = scale * np.array([inc.x, inc.y]) + rng.normal(0.0, n["XY_NOISE_m_per_sqrt_m"] * math.sqrt(d), size=2)
        th = ((1.0 + n["TURN_BIAS"]) * inc.theta + drift * d
              + rng.normal(0.0, math.sqrt(th_m**2 * d + th_rad**2 * abs(inc.theta))))
        out.append(out[-1] @ Pose2(xy[0], xy[1], th))
    return out


def write_corrupted_log(name: str, path: Path, rng: np.random.Generator, max_scans: int | None):
    """The Radish log with its odometry corrupted (FLASER lines only); returns the reference
    poses and the corrupted odometry."""
    recs = list(read_laser_log(data_path("laser", "radish_corrected", f"{name}-corrected.log.gz")))
    if max_scans:
        recs = recs[:max_scans]
    ref = [r.logged_pose for r in recs]
    odo = corrupt(ref, rng)
    offset = recs[0].base_T_laser.x
    lines = [f"# {name}: odometry corrupted by seeknav benchmarks/slam.py", f"PARAM robot_frontlaser_offset {offset:.6f}",
             f"PARAM robot_front_laser_max {recs[0].scan.range_max:.6f}"]
    for r, o in zip(recs, odo):
        lines.append(format_flaser(r.scan, r.logged_pose @ r.base_T_laser, o))
    write_text_atomic(path, "\n".join(lines) + "\n")
    return ref, odo, [r.base_points() for r in recs]


def _consistency(points: list[np.ndarray], poses: list[Pose2]) -> dict:
    """:func:`revisit_consistency` (with the module docstring's settings) and
    :func:`consecutive_consistency`, as a report row."""
    return {**revisit_consistency(points, poses, min_travel=10.0, radius=5.0, max_range=8.0).summary(),
            "consecutive": consecutive_consistency(points, poses, max_range=8.0).summary()}


def _errors(estimate, reference, seed: int) -> dict:
    idx = np.arange(len(reference), dtype=float)
    e = evaluate_trajectory(idx, estimate, idx, reference, rng=np.random.default_rng(seed))
    return {"local_m": e.local_translation_m.mean, "local_m_std": e.local_translation_m.std,
            "local_deg": e.local_rotation_deg.mean, "local_deg_std": e.local_rotation_deg.std,
            "global_m": e.global_translation_m.mean, "global_m_std": e.global_translation_m.std,
            "global_deg": e.global_rotation_deg.mean, "ate_rmse_m": e.ate_rmse_m}


def _run_in_child(log: Path, out: Path, method: str, seed: int, max_scans: int | None = None) -> tuple[dict, float]:
    """In a fresh process: a short warm-up run (numba loads its cached kernels), then the timed
    ``run_slam``; returns its report and the process CPU time of the call."""
    run_slam(log, out.with_name(out.name + "-warmup"), method=method, seed=seed, max_scans=30, show_progress=False)
    cpu = time.process_time()
    report = run_slam(log, out, method=method, seed=seed, max_scans=max_scans, show_progress=False)
    return report, time.process_time() - cpu


def _in_child(*args) -> tuple[dict, float]:
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(_run_in_child, *args).result()


def _run_method(log: Path, out: Path, method: str, ref: list[Pose2], seed: int,
                points: list[np.ndarray]) -> tuple[dict, dict, float, list[Pose2]]:
    """One ``run_slam`` in its own process (so that its peak memory is its own): its report,
    the errors of its trajectory, the process CPU time per scan of the whole call (reading,
    SLAM and writing the outputs; less sensitive than the wall time to other work on a
    shared machine) and the trajectory."""
    report, cpu = _in_child(log, out, method, seed)
    _, est = read_tum(out / "trajectory.tum")
    if len(est) != len(ref):
        raise RuntimeError(f"{log.name} ({method}): {len(est)} poses for {len(ref)} scans")
    return report, {**_errors(est, ref, seed), "revisits": _consistency(points, est)}, 1e3 * cpu / len(ref), est


CONTRADICTED_M, AGREEING_M = 0.05, 0.02  # the reference audit's thresholds (module docstring)


def reference_audit(points: list[np.ndarray], ref: list[Pose2], est: list[Pose2], seed: int) -> dict:
    """The consecutive steps where the scans contradict the reference and not ``est`` (and the
    reverse count), and the global error of ``est`` over random pairs spanning none of them."""
    def step(poses: list[Pose2], k: int) -> float:
        return consecutive_consistency(points[k:k + 2], poses[k:k + 2]).distance_m.median

    contradicted, reverse = [], 0
    for k in range(len(ref) - 1):
        r, e = step(ref, k), step(est, k)
        if r > CONTRADICTED_M and e < AGREEING_M:
            contradicted.append(k)
        elif e > CONTRADICTED_M and r < AGREEING_M:
            reverse += 1
    n = len(ref)
    pairs = np.random.default_rng(seed).integers(0, n, size=(20000, 2))
    pairs = np.sort(pairs[pairs[:, 0] != pairs[:, 1]], axis=1)
    bad = np.asarray(contradicted, dtype=np.int64)
    # pair (i, j) spans step k when i <= k < j
    spans = np.searchsorted(bad, pairs[:, 1], side="left") - np.searchsorted(bad, pairs[:, 0], side="left")
    clean = pairs[spans == 0][:1000]
    t, r = relative_errors(est, ref, clean)
    return {"contradicted_reference_steps": contradicted, "contradicted_seeknav_steps": reverse,
            "clean_pairs": int(len(clean)), "clean_global_m": float(t.mean()) if len(t) else None,
            "clean_global_deg": float(np.degrees(r).mean()) if len(r) else None}


def run_radish(name: str, seed: int, work: Path, max_scans: int | None, gmapping: bool) -> dict:
    rng = np.random.default_rng([seed, RADISH.index(name) if name in RADISH else 99])
    log = work / f"{name}-corrupted.log"
    ref, odo, points = write_corrupted_log(name, log, rng, max_scans)
    report, errors, cpu_ms, est = _run_method(log, work / name, "graph", ref, seed, points)
    row = {"scans": len(ref), "odometry": {**_errors(odo, ref, seed), "revisits": _consistency(points, odo)},
           "reference_revisits": _consistency(points, ref), "graph": errors,
           "reference_audit": reference_audit(points, ref, est, seed),
           "ms_per_scan": 1e3 * report["mean_s_per_scan"], "cpu_ms_per_scan": cpu_ms,
           "wall_time_s": report["wall_time_s"], "peak_memory_mb": report["peak_memory_mb"], "slam": report["slam"]}
    if gmapping:
        g_report, g_errors, g_cpu, _ = _run_method(log, work / f"{name}-gmapping", "gmapping", ref, seed, points)
        row["gmapping"] = {**g_errors, "particles": GMAPPING_PARTICLES, "ms_per_scan": 1e3 * g_report["mean_s_per_scan"],
                           "cpu_ms_per_scan": g_cpu, "wall_time_s": g_report["wall_time_s"],
                           "peak_memory_mb": g_report["peak_memory_mb"],
                           "ratio_to_graph": g_report["mean_s_per_scan"] / max(report["mean_s_per_scan"], 1e-12)}
    return row


def run_mines(work: Path, max_scans: int | None) -> dict:
    log = data_path("laser", "urg04lx_mines", "exp2.dat")
    report, _ = _in_child(log, work / "mines", "graph", 0, max_scans)
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(work / "mines" / "map.png", RESULTS_DIR / "slam.mines.png")
    recs = list(read_laser_log(log))[:max_scans]
    _, est = read_tum(work / "mines" / "trajectory.tum")
    if len(est) != len(recs):
        raise RuntimeError(f"mines: {len(est)} poses for {len(recs)} scans")
    points = [r.base_points() for r in recs]
    return {"scans": report["scans"], "ms_per_scan": 1e3 * report["mean_s_per_scan"],
            "peak_memory_mb": report["peak_memory_mb"], "slam": report["slam"], "map_picture": "slam.mines.png",
            "revisits": {"odometry": _consistency(points, [r.odometry.odom_T_base for r in recs]),
                         "graph": _consistency(points, est)}}


def run_g2o() -> list[dict]:
    from posegraph import gtsam_plain

    from seeknav.io.g2o import read_g2o
    from seeknav.slam.posegraph import chi2, optimize

    rows = []
    for name in ("intel", "CSAIL"):
        graph = read_g2o(data_path("laser", "posegraph_g2o", f"{name}.g2o"))
        r = optimize(graph, robust="gnc")
        poses, seconds = gtsam_plain(graph)
        rows.append({"graph": name, "nodes": len(graph.nodes), "edges": len(graph.edges), "initial_chi2": r.initial_chi2,
                     "seeknav_chi2": r.final_chi2, "seeknav_s": r.seconds, "gtsam_lm_chi2": chi2(graph, poses),
                     "gtsam_lm_s": seconds})
    return rows


def markdown(report: dict) -> str:
    m = report["machine"]
    lines = ["# Grid SLAM on real logs (seeknav graph method and GMapping)", "",
             f"Machine: {m['platform']}, {m['cpu']}, one thread. Seed {report['seed']}. "
             "Odometry corrupted as benchmarks/slam.py documents (5 % scale bias, 1.5 deg/m heading drift, "
             "2 % turn bias, random noise per metre and per radian). Errors against the corrected Radish poses "
             "(a GMapping output, not independent ground truth): mean of Kümmerle's relative error, local = "
             "consecutive scans, global = 1000 random pairs.", "",
             "| log | scans | odometry local (cm / deg) | graph local (cm / deg) | odometry global (m) | "
             "graph global (m) | graph ATE RMSE (m) | ms per scan | loop closures (accepted / tried) | peak memory (MB) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, r in report["radish"].items():
        o, g, s = r["odometry"], r["graph"], r["slam"]
        lines.append(f"| {name} | {r['scans']} | {100 * o['local_m']:.2f} / {o['local_deg']:.2f} | "
                     f"{100 * g['local_m']:.2f} / {g['local_deg']:.2f} | {o['global_m']:.2f} | {g['global_m']:.3f} | "
                     f"{g['ate_rmse_m']:.3f} | {r['ms_per_scan']:.1f} | {s['loop_accepted']} / {s['loop_attempts']} | "
                     f"{r['peak_memory_mb']:.0f} |")
    gm = {name: r["gmapping"] for name, r in report["radish"].items() if "gmapping" in r}
    if gm:
        lines += ["", f"## GMapping (RBPF, {GMAPPING_PARTICLES} particles) on the same corrupted logs", "",
                  "| log | local (cm / deg) | global (m) | ATE RMSE (m) | ms per scan | CPU ms per scan | "
                  "ratio to graph (wall) | peak memory (MB) |", "|---|---|---|---|---|---|---|---|"]
        for name, g in gm.items():
            lines.append(f"| {name} | {100 * g['local_m']:.2f} / {g['local_deg']:.2f} | {g['global_m']:.3f} | "
                         f"{g['ate_rmse_m']:.3f} | {g['ms_per_scan']:.1f} | {g['cpu_ms_per_scan']:.1f} | "
                         f"{g['ratio_to_graph']:.2f} | {g['peak_memory_mb']:.0f} |")
    lines += ["", "## How well the scans agree (no reference needed)", "",
              "Placed by each trajectory: *revisits*, each scan's points against the scans within 5 m of it after "
              "at least 10 m of travel; *consecutive*, each scan's points against the scan before it. Median "
              "point-to-surface distance and share within 3 cm. A trajectory more consistent than the reference "
              "cannot be expected to agree with the reference better than the reference's own error.", "",
              "| log | scans compared | reference | corrupted odometry | seeknav graph | seeknav GMapping |",
              "|---|---|---|---|---|---|"]

    def cell(c: dict | None) -> str:
        if c is None:
            return ""
        return "no revisit" if c["median_m"] is None else f"{100 * c['median_m']:.2f} cm / {100 * c['within_3cm']:.1f} %"

    for name, r in report["radish"].items():
        rows = (r.get("reference_revisits"), r["odometry"].get("revisits"), r["graph"].get("revisits"),
                r.get("gmapping", {}).get("revisits"))
        for label, pick in (("revisits", lambda c: c), ("consecutive", lambda c: c["consecutive"])):
            lines.append(f"| {name} | {label} | " + " | ".join(cell(None if c is None else pick(c)) for c in rows) + " |")
    audits = {name: r["reference_audit"] for name, r in report["radish"].items() if "reference_audit" in r}
    if audits:
        lines += ["", "## Reference audit", "",
                  f"Consecutive steps where the scans contradict the reference (scans more than {100 * CONTRADICTED_M:.0f} cm "
                  f"apart under its step, less than {100 * AGREEING_M:.0f} cm under seeknav's), the reverse count, and "
                  "seeknav's global error over random pairs whose span holds no contradicted step.", "",
                  "| log | contradicted reference steps | contradicted seeknav steps | graph global (m / deg), all pairs "
                  "| graph global (m / deg), pairs spanning none | pairs |", "|---|---|---|---|---|---|"]
        for name, a in audits.items():
            g = report["radish"][name]["graph"]
            steps = a["contradicted_reference_steps"]
            shown = ", ".join(str(k) for k in steps[:8]) + (", ..." if len(steps) > 8 else "")
            clean = "" if a["clean_global_m"] is None else f"{a['clean_global_m']:.3f} / {a['clean_global_deg']:.2f}"
            lines.append(f"| {name} | {len(steps)} ({shown}) | {a['contradicted_seeknav_steps']} | "
                         f"{g['global_m']:.3f} / {g['global_deg']:.2f} | {clean} | {a['clean_pairs']} |")
    t = report["targets"]
    lines += ["", "ms per scan is wall time inside `run_slam` (SLAM and map building); CPU ms per scan is the "
              "process CPU time of the whole call (reading the log and writing the outputs too), the steadier "
              "figure on a shared machine.", "",
              "Targets: Intel local <= 2 cm and 0.5 deg, global <= 0.10 m; other logs local <= 4 cm; "
              "<= 15 ms per scan (graph), <= 30 ms (GMapping, 30 particles); peak memory <= 2 GB.", "",
              "| target | value | met |", "|---|---|---|"]
    for row in report["target_check"]:
        lines.append(f"| {row['target']} | {row['value']:.4g} (limit {row['limit']:.4g}) | {'yes' if row['met'] else 'no'} |")
    del t
    if "mines" in report:
        mi = report["mines"]
        lines += ["", "## Mines URG-04LX (exp2.dat, raw wheel odometry, no reference)", "",
                  f"{mi['scans']} scans, {mi['ms_per_scan']:.1f} ms per scan, {mi['slam']['keyframes']} keyframes, "
                  f"{mi['slam']['loop_accepted']} loop closures accepted of {mi['slam']['loop_attempts']} tried; "
                  f"map: `{mi['map_picture']}`."]
        if "revisits" in mi:
            rv = mi["revisits"]
            lines += ["", f"Consistency at revisited places: wheel odometry {cell(rv['odometry'])}, "
                      f"seeknav graph {cell(rv['graph'])}; consecutive scans: wheel odometry "
                      f"{cell(rv['odometry']['consecutive'])}, seeknav graph {cell(rv['graph']['consecutive'])} "
                      "(median distance / share within 3 cm)."]
    if report.get("g2o"):
        lines += ["", "## Back end on the g2o graphs", "",
                  "| graph | nodes / edges | initial chi2 | seeknav chi2 (GNC) | GTSAM LM chi2 | seeknav s | GTSAM LM s |",
                  "|---|---|---|---|---|---|---|"]
        for r in report["g2o"]:
            lines.append(f"| {r['graph']} | {r['nodes']} / {r['edges']} | {r['initial_chi2']:.4g} | {r['seeknav_chi2']:.3f} | "
                         f"{r['gtsam_lm_chi2']:.3f} | {r['seeknav_s']:.3f} | {r['gtsam_lm_s']:.3f} |")
    return "\n".join(lines) + "\n"


def target_check(report: dict) -> list[dict]:
    rows = []
    t = TARGETS
    for name, r in report["radish"].items():
        g = r["graph"]
        if name == "intel":
            rows += [{"target": "intel local m", "value": g["local_m"], "limit": t["intel_local_m"]},
                     {"target": "intel local deg", "value": g["local_deg"], "limit": t["intel_local_deg"]},
                     {"target": "intel global m", "value": g["global_m"], "limit": t["intel_global_m"]}]
        else:
            rows.append({"target": f"{name} local m", "value": g["local_m"], "limit": t["other_local_m"]})
    scans = sum(r["scans"] for r in report["radish"].values())
    ms = sum(r["ms_per_scan"] * r["scans"] for r in report["radish"].values()) / max(scans, 1)
    rows.append({"target": "ms per scan (all Radish scans)", "value": ms, "limit": t["ms_per_scan"]})
    gm = [r for r in report["radish"].values() if "gmapping" in r]
    if gm:
        g_scans = sum(r["scans"] for r in gm)
        g_ms = sum(r["gmapping"]["ms_per_scan"] * r["scans"] for r in gm) / max(g_scans, 1)
        rows.append({"target": f"gmapping ms per scan ({GMAPPING_PARTICLES} particles, its Radish scans)", "value": g_ms,
                     "limit": t["gmapping_ms_per_scan"]})
    peak = max([r["peak_memory_mb"] for r in report["radish"].values()] + [report.get("mines", {}).get("peak_memory_mb", 0)])
    rows.append({"target": "peak memory MB (graph)", "value": peak, "limit": t["peak_memory_mb"]})
    if gm:
        rows.append({"target": "peak memory MB (gmapping)", "value": max(r["gmapping"]["peak_memory_mb"] for r in gm),
                     "limit": t["peak_memory_mb"]})
    for row in rows:
        row["met"] = bool(row["value"] <= row["limit"])
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--logs", default=",".join(RADISH), help="comma-separated Radish log names")
    parser.add_argument("--max-scans", type=int, default=None, help="at most N scans per log (default: all)")
    parser.add_argument("--gmapping-logs", default=",".join(RADISH),
                        help="comma-separated Radish logs to also run --method gmapping on ('' for none)")
    parser.add_argument("--no-mines", action="store_true")
    parser.add_argument("--no-g2o", action="store_true")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    report: dict = {"benchmark": "slam", "seed": args.seed, "noise_model": NOISE, "targets": TARGETS,
                    "machine": machine(), "radish": {}}
    with tempfile.TemporaryDirectory(prefix="seeknav-slam-bench-") as tmp:
        work = Path(tmp)
        # compile the numba kernels once, outside the timed runs
        gmapping = set(filter(None, args.gmapping_logs.split(",")))
        for name in args.logs.split(","):
            print(f"radish {name} ...", flush=True)
            report["radish"][name] = run_radish(name, args.seed, work, args.max_scans, gmapping=name in gmapping)
        if not args.no_mines:
            print("mines ...", flush=True)
            report["mines"] = run_mines(work, args.max_scans)
    if not args.no_g2o:
        print("g2o ...", flush=True)
        report["g2o"] = run_g2o()
    report["target_check"] = target_check(report)
    report["seconds"] = time.perf_counter() - started
    write_result(RESULTS_DIR / "slam.json", report)
    md = markdown(report)
    write_text_atomic(RESULTS_DIR / "slam.md", md)
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
