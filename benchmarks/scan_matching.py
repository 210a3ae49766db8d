"""Scan matching on real logs: seeknav's PLICP beside a textbook point-to-point ICP.

Pairs of consecutive key scans of the Radish corrected CARMEN logs (their SLAM-corrected
poses are the reference; PROVENANCE.md) are matched with the initial guess perturbed from
the reference by up to 0.3 m (uniform in a disc) and up to 15 degrees (uniform), seeded.
Methods, in the same run on the same pairs and guesses:

- ``seeknav match_scans``: PLICP (Censi 2008), checked against the reference's free space,
  plus the coarse correlative search when that check fails, and a robust (Cauchy-weighted,
  point-to-segment) polish of the fit kept (:func:`seeknav.laser.plicp.match_scans`);
- ``seeknav plicp``: PLICP alone from the guess;
- ``p2p icp``: point-to-point ICP with a SciPy cKDTree and an SVD step, as PythonRobotics
  writes it (nearest neighbour, Kabsch/Umeyama, stop when the error change < 1e-4).

A pair *converged* when the result is within 5 cm and 1 degree of the reference. Because the
reference carries errors of that order itself, the table also gives each method's result
from the exact reference guess and the fraction of perturbed runs that end within 5 cm / 1
degree of that (the basin of convergence, free of the reference's noise).

The Mines URG-04LX log (682 beams, no reference) gives the time per match of 682-beam scans
(scan-to-scan, wheel odometry guess) and the self-reported convergence. Last, laser
odometry over the Intel log with its wheel odometry corrupted (a per-step scale error of
10 % and a heading error of 10 % of the turn plus 0.5 degree per step, seeded) is compared
with that wheel odometry on the consecutive relative error against the reference.

Runs on one thread (NUMBA/OMP/OPENBLAS/MKL threads = 1, set before the imports). Writes
``benchmarks/results/scan_matching.json`` and ``.md``.

Usage::

    .venv/bin/python benchmarks/scan_matching.py [--seed 0] [--max-pairs N] [--logs intel,csail]
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

from seeknav.data import data_path  # noqa: E402
from seeknav.geometry import Pose2  # noqa: E402
from seeknav.io.laserlog import read_laser_log  # noqa: E402
from seeknav.laser.odometry import LaserOdometry, relative_errors  # noqa: E402
from seeknav.laser.plicp import match_scans, plicp  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
RADISH = ("intel", "acapulco", "belgioioso", "csail", "freiburg-101", "orebro", "seattle")
TOL_XY = 0.05
TOL_TH = math.radians(1.0)


# --------------------------------------------------------------------------- the peer
def icp_point_to_point(ref_pts: np.ndarray, cur_pts: np.ndarray, guess: Pose2, *, max_iter: int = 100,
                       eps: float = 1e-4) -> tuple[Pose2, bool]:
    """Textbook point-to-point ICP (PythonRobotics' ``icp_matching`` with a SciPy KD-tree)."""
    tree = cKDTree(ref_pts)
    H = guess.as_matrix()
    prev_err = math.inf
    for _ in range(max_iter):
        moved = cur_pts @ H[:2, :2].T + H[:2, 2]
        dist, idx = tree.query(moved)
        err = float(np.mean(dist))
        if abs(prev_err - err) < eps:
            return Pose2.from_matrix(H), True
        prev_err = err
        matched = ref_pts[idx]
        mc, rc = moved.mean(axis=0), matched.mean(axis=0)
        W = (moved - mc).T @ (matched - rc)
        U, _, Vt = np.linalg.svd(W)
        R = Vt.T @ U.T
        if np.linalg.det(R) < 0:
            Vt[1] *= -1
            R = Vt.T @ U.T
        t = rc - R @ mc
        step = np.eye(3)
        step[:2, :2], step[:2, 2] = R, t
        H = step @ H
    return Pose2.from_matrix(H), False


# --------------------------------------------------------------------------- helpers
def perturbation(rng: np.random.Generator) -> Pose2:
    r = 0.3 * math.sqrt(rng.uniform())
    a = rng.uniform(0.0, 2.0 * math.pi)
    return Pose2(r * math.cos(a), r * math.sin(a), math.radians(rng.uniform(-15.0, 15.0)))


def err(a: Pose2, b: Pose2) -> tuple[float, float]:
    e = a.between(b)
    return math.hypot(e.x, e.y), abs(e.theta)


def close(a: Pose2, b: Pose2) -> bool:
    et, er = err(a, b)
    return et <= TOL_XY and er <= TOL_TH


def timed(fn, *args, **kw):
    t0 = time.perf_counter()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t0


def radish_pairs(name: str, max_pairs: int | None):
    recs = list(read_laser_log(data_path("laser", "radish_corrected", f"{name}-corrected.log.gz")))
    pairs = []
    for a, b in zip(recs[:-1], recs[1:]):
        truth = (a.logged_pose @ a.base_T_laser).between(b.logged_pose @ b.base_T_laser)
        pairs.append((a.scan, b.scan, truth))
    return pairs[:max_pairs] if max_pairs else pairs, recs


def warm_up(pairs) -> None:
    ref, cur, truth = pairs[0]
    plicp(ref, cur, initial_guess=truth)
    match_scans(ref, cur, initial_guess=truth @ Pose2(0.3, 0.0, 0.2))


# --------------------------------------------------------------------------- the runs
def run_radish(name: str, rng: np.random.Generator, max_pairs: int | None) -> dict:
    pairs, _ = radish_pairs(name, max_pairs)
    warm_up(pairs)
    guesses = [truth @ perturbation(rng) for _, _, truth in pairs]
    methods = {
        "seeknav match_scans": lambda r, c, g: match_scans(r, c, initial_guess=g).ref_T_cur,
        "seeknav plicp": lambda r, c, g: plicp(r, c, initial_guess=g).ref_T_cur,
        "p2p icp": lambda r, c, g: icp_point_to_point(r.points(), c.points(), g)[0],
    }
    out = {"pairs": len(pairs), "beams": len(pairs[0][0]),
           "reference_step_median_m": statistics.median(math.hypot(t.x, t.y) for _, _, t in pairs),
           "reference_step_median_deg": math.degrees(statistics.median(abs(t.theta) for _, _, t in pairs)),
           "methods": {}}
    for label, fn in methods.items():
        exact = [fn(r, c, t) for r, c, t in pairs]
        results, times = [], []
        for (r, c, t), g in zip(pairs, guesses):
            res, dt = timed(fn, r, c, g)
            results.append(res)
            times.append(dt)
        e = np.array([err(t, x) for (_, _, t), x in zip(pairs, results)])
        ex = np.array([err(t, x) for (_, _, t), x in zip(pairs, exact)])
        out["methods"][label] = {
            "converged_vs_reference": float(np.mean([close(t, x) for (_, _, t), x in zip(pairs, results)])),
            "converged_vs_own_exact_start": float(np.mean([close(a, b) for a, b in zip(exact, results)])),
            "exact_start_within_tolerance": float(np.mean([close(t, x) for (_, _, t), x in zip(pairs, exact)])),
            "median_error_m": float(np.median(e[:, 0])),
            "median_error_deg": float(np.degrees(np.median(e[:, 1]))),
            "exact_start_median_error_m": float(np.median(ex[:, 0])),
            "exact_start_median_error_deg": float(np.degrees(np.median(ex[:, 1]))),
            "time_per_match_ms_median": 1e3 * statistics.median(times),
            "time_per_match_ms_mean": 1e3 * statistics.fmean(times),
        }
    return out


def run_mines(max_pairs: int | None) -> dict:
    recs = list(read_laser_log(data_path("laser", "urg04lx_mines", "exp2.dat")))
    if max_pairs:
        recs = recs[: max_pairs + 1]
    lo = recs[0].base_T_laser.inverse()
    out = {"pairs": len(recs) - 1, "beams": len(recs[0].scan), "methods": {}}
    for label, fn in (("seeknav match_scans", match_scans), ("seeknav plicp", plicp)):
        fn(recs[0].scan, recs[1].scan)
        times, ok = [], 0
        for a, b in zip(recs[:-1], recs[1:]):
            guess = lo @ a.odometry.odom_T_base.between(b.odometry.odom_T_base) @ a.base_T_laser
            res, dt = timed(fn, a.scan, b.scan, initial_guess=guess)
            times.append(dt)
            ok += res.converged
        out["methods"][label] = {"self_reported_converged": ok / (len(recs) - 1),
                                 "time_per_match_ms_median": 1e3 * statistics.median(times),
                                 "time_per_match_ms_mean": 1e3 * statistics.fmean(times)}
    times = []
    for a, b in zip(recs[:-1], recs[1:]):
        guess = lo @ a.odometry.odom_T_base.between(b.odometry.odom_T_base) @ a.base_T_laser
        _, dt = timed(icp_point_to_point, a.scan.points(), b.scan.points(), guess)
        times.append(dt)
    out["methods"]["p2p icp"] = {"time_per_match_ms_median": 1e3 * statistics.median(times),
                                 "time_per_match_ms_mean": 1e3 * statistics.fmean(times)}
    return out


def run_corrupted_odometry(rng: np.random.Generator, max_pairs: int | None) -> dict:
    _, recs = radish_pairs("intel", None)
    if max_pairs:
        recs = recs[: max_pairs + 1]
    ref = [r.logged_pose for r in recs]
    wheel = [ref[0]]
    for a, b in zip(recs[:-1], recs[1:]):
        inc = a.odometry.odom_T_base.between(b.odometry.odom_T_base)
        scale = 1.0 + rng.normal(0.0, 0.10)
        th = inc.theta * (1.0 + rng.normal(0.0, 0.10)) + math.radians(rng.normal(0.0, 0.5))
        wheel.append(wheel[-1] @ Pose2(inc.x * scale, inc.y * scale, th))
    odo = LaserOdometry(base_T_laser=recs[0].base_T_laser, start=ref[0])
    laser = [odo.update(r.scan, w).odom_T_base for r, w in zip(recs, wheel)]
    lt, lr = relative_errors(laser, ref)
    wt, wr = relative_errors(wheel, ref)
    return {
        "scans": len(recs),
        "laser": {"translation_mean_m": statistics.fmean(lt), "rotation_mean_deg": math.degrees(statistics.fmean(lr)),
                  "translation_median_m": statistics.median(lt), "rotation_median_deg": math.degrees(statistics.median(lr))},
        "wheel": {"translation_mean_m": statistics.fmean(wt), "rotation_mean_deg": math.degrees(statistics.fmean(wr)),
                  "translation_median_m": statistics.median(wt), "rotation_median_deg": math.degrees(statistics.median(wr))},
        "ratio_translation_mean": statistics.fmean(lt) / statistics.fmean(wt),
        "ratio_rotation_mean": statistics.fmean(lr) / statistics.fmean(wr),
        "laser_fallbacks": odo.failures,
    }


def machine() -> dict:
    return {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
            "numba": numba.__version__, "threads": 1, "cpu_count": os.cpu_count()}


def markdown(report: dict) -> str:
    lines = ["# Scan matching on real logs", "",
             f"Machine: {report['machine']['platform']}, {report['machine']['processor']}, one thread. "
             f"Seed {report['seed']}. Perturbation: up to 0.3 m and 15 deg; converged = within 5 cm and 1 deg.", "",
             "| log | beams | pairs | method | converged vs reference | basin (vs own exact start) | "
             "median error (cm / deg) | exact-start median (cm / deg) | ms per match (median) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, r in report["radish"].items():
        for label, m in r["methods"].items():
            lines.append(f"| {name} | {r['beams']} | {r['pairs']} | {label} | {100 * m['converged_vs_reference']:.1f} % | "
                         f"{100 * m['converged_vs_own_exact_start']:.1f} % | {100 * m['median_error_m']:.1f} / "
                         f"{m['median_error_deg']:.2f} | {100 * m['exact_start_median_error_m']:.1f} / "
                         f"{m['exact_start_median_error_deg']:.2f} | {m['time_per_match_ms_median']:.2f} |")
    t = report["totals"]
    lines += ["", "## All Radish pairs", "", "| method | converged vs reference | basin | ms per match (median) |",
              "|---|---|---|---|"]
    for label, m in t["methods"].items():
        lines.append(f"| {label} | {100 * m['converged_vs_reference']:.1f} % | {100 * m['basin']:.1f} % | "
                     f"{m['time_ms_median']:.2f} |")
    lines += ["", f"Ratios (p2p icp / seeknav match_scans): time {t['ratio_time_p2p_over_match']:.2f}, "
              f"converged vs reference {t['ratio_converged_match_over_p2p']:.2f}x more for seeknav.", "",
              "## Mines URG-04LX (682 beams, wheel-odometry guess)", "", "| method | self-reported converged | ms per match (median / mean) |",
              "|---|---|---|"]
    for label, m in report["mines"]["methods"].items():
        conv = m.get("self_reported_converged")
        lines.append(f"| {label} | {'' if conv is None else f'{100 * conv:.1f} %'} | "
                     f"{m['time_per_match_ms_median']:.2f} / {m['time_per_match_ms_mean']:.2f} |")
    c = report["corrupted_odometry"]
    lines += ["", "## Laser odometry with corrupted wheel odometry (Intel)", "",
              "| | mean relative translation error (cm) | mean relative rotation error (deg) |", "|---|---|---|",
              f"| wheel (corrupted) | {100 * c['wheel']['translation_mean_m']:.2f} | {c['wheel']['rotation_mean_deg']:.2f} |",
              f"| laser odometry | {100 * c['laser']['translation_mean_m']:.2f} | {c['laser']['rotation_mean_deg']:.2f} |",
              f"| ratio laser / wheel | {c['ratio_translation_mean']:.2f} | {c['ratio_rotation_mean']:.2f} |", ""]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-pairs", type=int, default=None, help="at most N pairs per log (default: all)")
    parser.add_argument("--logs", default=",".join(RADISH), help="comma-separated Radish log names")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    report = {"seed": args.seed, "machine": machine(), "radish": {}}
    for name in args.logs.split(","):
        print(f"radish {name} ...", flush=True)
        report["radish"][name] = run_radish(name, rng, args.max_pairs)
    totals: dict = {"methods": {}}
    for label in ("seeknav match_scans", "seeknav plicp", "p2p icp"):
        n = sum(r["pairs"] for r in report["radish"].values())
        conv = sum(r["methods"][label]["converged_vs_reference"] * r["pairs"] for r in report["radish"].values()) / n
        basin = sum(r["methods"][label]["converged_vs_own_exact_start"] * r["pairs"] for r in report["radish"].values()) / n
        tmed = statistics.median(r["methods"][label]["time_per_match_ms_median"] for r in report["radish"].values())
        totals["methods"][label] = {"pairs": n, "converged_vs_reference": conv, "basin": basin, "time_ms_median": tmed}
    m = totals["methods"]
    totals["ratio_time_p2p_over_match"] = m["p2p icp"]["time_ms_median"] / m["seeknav match_scans"]["time_ms_median"]
    totals["ratio_converged_match_over_p2p"] = (m["seeknav match_scans"]["converged_vs_reference"]
                                                / max(m["p2p icp"]["converged_vs_reference"], 1e-9))
    report["totals"] = totals
    print("mines ...", flush=True)
    report["mines"] = run_mines(args.max_pairs)
    print("corrupted odometry ...", flush=True)
    report["corrupted_odometry"] = run_corrupted_odometry(rng, args.max_pairs)
    RESULTS.mkdir(parents=True, exist_ok=True)
    from seeknav.io.atomic import write_json_atomic, write_text_atomic

    write_json_atomic(RESULTS / "scan_matching.json", report)
    md = markdown(report)
    write_text_atomic(RESULTS / "scan_matching.md", md)
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
